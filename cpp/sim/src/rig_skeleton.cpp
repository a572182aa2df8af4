#include "hwall/sim/rig_skeleton.hpp"

#include <dart/dynamics/Inertia.hpp>
#include <dart/dynamics/Joint.hpp>
#include <dart/dynamics/WeldJoint.hpp>
#include <dart/utils/urdf/DartLoader.hpp>

#include <filesystem>
#include <stdexcept>

namespace hwall::sim {

dart::dynamics::SkeletonPtr loadRigSkeleton(const std::string& urdf_path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(urdf_path, ec)) {
    throw std::runtime_error("loadRigSkeleton: URDF file '" + urdf_path +
                             "' does not exist or is not a file (the rig's URDF is "
                             "description/hwall_rig.urdf; `python -m hwall_py.description -o FILE` "
                             "writes one)");
  }

  dart::utils::DartLoader::Options options;
  options.mDefaultRootJointType = dart::utils::DartLoader::RootJointType::FIXED;
  // Frames carry no mass; the loader's default inertia (1 kg) would hang a phantom kilo
  // on the flange and on the board. Not exactly zero: DART warns about (and some of its
  // algorithms divide by) zero masses. 1e-12 kg at 1.4 m is a gravity torque of 1e-11 Nm,
  // far below any tolerance used to compare DART with KDL or Pinocchio.
  constexpr double kFrameMass_kg = 1e-12;
  constexpr double kFrameInertia_kg_m2 = 1e-15;
  options.mDefaultInertia = dart::dynamics::Inertia(
      kFrameMass_kg, Eigen::Vector3d::Zero(), kFrameInertia_kg_m2 * Eigen::Matrix3d::Identity());
  dart::utils::DartLoader loader(options);

  const dart::dynamics::SkeletonPtr skeleton =
      loader.parseSkeleton(dart::common::Uri::createFromPath(std::filesystem::absolute(urdf_path).string()));
  if (!skeleton) {
    throw std::runtime_error("loadRigSkeleton: DART could not load URDF '" + urdf_path +
                             "' (not well-formed XML, not a valid URDF, or a mesh it cannot find; "
                             "DART's own message is on stderr)");
  }
  if (skeleton->getNumBodyNodes() == 0 ||
      skeleton->getRootJoint()->getType() != dart::dynamics::WeldJoint::getStaticType()) {
    throw std::runtime_error("loadRigSkeleton: URDF '" + urdf_path +
                             "' did not give a skeleton welded to the world (root joint type '" +
                             (skeleton->getNumBodyNodes() ? skeleton->getRootJoint()->getType()
                                                          : std::string("none")) +
                             "'); its root link must be 'world' or have no parent joint");
  }
  for (std::size_t i = 0; i < skeleton->getNumJoints(); ++i) {
    skeleton->getJoint(i)->setLimitEnforcement(true);
  }
  return skeleton;
}

}  // namespace hwall::sim
