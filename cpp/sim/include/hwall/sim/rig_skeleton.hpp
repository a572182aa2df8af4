// The rig as a DART skeleton: the start of the simulator (the full DART world of the rig,
// with controllers, sensors and the simulated user, is built on top of this).
#pragma once

#include <dart/dynamics/Skeleton.hpp>

#include <string>

namespace hwall::sim {

// Loads the rig's URDF (description/hwall_rig.urdf) into a DART skeleton such that:
// - the root is welded to the world (DART's URDF loader would otherwise give the cart a
//   floating base and let it fall);
// - every joint's position limits are enforced by the constraint solver (the loader reads
//   them but does not enforce them unless asked);
// - links without <inertial> (pure frames: iiwa_link_ee, panel) get a negligible 1e-12 kg,
//   not the loader's default 1 kg.
// Body nodes and joints keep their URDF names. Throws std::runtime_error naming the file
// and the problem if the file is missing or DART cannot load it.
dart::dynamics::SkeletonPtr loadRigSkeleton(const std::string& urdf_path);

}  // namespace hwall::sim
