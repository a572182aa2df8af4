# rosdep keys hwall needs that rosdep's own lists (base.yaml) lack. To use them:
#   echo "yaml file://$PWD/deps/rosdep.yaml" > /etc/ros/rosdep/sources.list.d/50-hwall.list
#   rosdep update
# (docs/building.md). DART 6.12+, its URDF loader, and the ikfast headers dart/dart.hpp needs.
libdart-all-dev:
  debian: [libdart-all-dev, libdart-external-ikfast-dev, libdart-utils-urdf-dev]
  ubuntu: [libdart-all-dev, libdart-external-ikfast-dev, libdart-utils-urdf-dev]
