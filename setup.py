# For catkin only (catkin_python_setup() in cmake/HwallCatkin.cmake): installs the Python
# package hwall_py into a catkin or colcon workspace's devel and install spaces. pip does not
# read this file: `pip install .` builds through pyproject.toml (scikit-build-core).
from setuptools import find_packages, setup

from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=find_packages(include=["hwall_py", "hwall_py.*"]),
    # The viewer's page (not Python): without it an install space's `hwall view` has nothing to serve.
    package_data={"hwall_py.view": ["page/*"]},
))
