# For catkin only (catkin_python_setup() in cmake/HwallCatkin.cmake): installs the Python
# package hwall_py into a catkin or colcon workspace's devel and install spaces. pip does not
# read this file: `pip install .` builds through pyproject.toml (scikit-build-core).
from setuptools import find_packages, setup

from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=find_packages(include=["hwall_py", "hwall_py.*"]),
))
