// URDF -> KDL::Tree, with urdfdom only.
//
// Why not kdl_parser: on Debian, libkdl_parser.so links ROS's liburdf, which pulls roscpp,
// rosconsole, class_loader and libpython3 into every program that loads it. hwall_core
// (and hwall_py._core) must stay ROS-free, so the small URDF -> KDL step lives here and a
// gtest (tests/cpp/test_urdf_to_kdl.cpp) proves it equal to kdl_parser's on the rig.
#pragma once

#include <stdexcept>
#include <string>

#include <kdl/tree.hpp>

namespace hwall::model {

class UrdfError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses URDF text and builds the KDL tree rooted at the URDF's root link. Fixed joints
// become KDL::Joint::None segments (so frames like `panel` are segments of the tree);
// revolute and continuous joints RotAxis, prismatic TransAxis. Inertias are converted from
// the URDF's inertial frame to the link frame about the centre of mass, as KDL expects.
// Throws UrdfError naming the problem (unparsable XML, floating/planar joints, bad inertia).
KDL::Tree kdlTreeFromUrdf(const std::string& urdf_xml);

}  // namespace hwall::model
