// Does a reachability map belong to the robot the controller drives? A map is built from one
// URDF (arm, tool, board, mounting) and says so in its header: robot.urdf_sha256, the SHA-256
// of that URDF's text (docs/map_format.md). A map used under another URDF claims points
// reachable that are not (a 0.4 m tool sent the board to a joint limit), so the nodes refuse
// to start unless the map's hash is the hash of the URDF they load.
//
// The hash is the map builder's (hwall_py/mapbuild/kinematics.py: ArmModel): SHA-256 of the
// file read as UTF-8 text with Python's universal newlines (CRLF and CR become LF), encoded
// back to UTF-8. For an LF-only file that is the SHA-256 of its bytes (sha256sum).
#pragma once

#include <stdexcept>
#include <string>

#include "hwall/map/map_data.hpp"

namespace hwall::map {

// 64 zeros: the urdf_sha256 of a map not built from a URDF (synthetic maps).
inline const std::string kNoUrdfSha256(64, '0');

// SHA-256 (64 lowercase hex digits) of `bytes`.
std::string sha256Hex(const std::string& bytes);

// The text the map builder hashes: `bytes` with CRLF and lone CR turned into LF. Throws
// std::invalid_argument if `bytes` is not valid UTF-8 (the builder could not have read it).
std::string urdfTextForHash(const std::string& bytes);

// The map builder's hash of the text file at `path` (robot.urdf_sha256 of a URDF,
// build.collision.keep_out_sha256 of a keep-out YAML: the same rule for both). Throws
// std::runtime_error naming the file (as "the <what> '<path>'") if it cannot be read or is
// not UTF-8 text.
std::string fileSha256(const std::string& path, const std::string& what = "file");

// Empty if the map was built from a URDF whose hash is `urdf_sha256`; otherwise the whole
// message for the operator: both files, both hashes, why the map cannot be used and the
// command that rebuilds it for this URDF.
std::string mapUrdfMismatch(const RobotIdentity& map_robot, const std::string& map_path,
                            const std::string& urdf_path, const std::string& urdf_sha256);

// Throws std::runtime_error(mapUrdfMismatch(...)) when the map does not belong to the URDF.
void requireMapMatchesUrdf(const MapData& map, const std::string& map_path, const std::string& urdf_path);

// ---- collision settings (issue 12) -------------------------------------------------------
// A map is collision-aware: the builder removed what no collision-free configuration reaches,
// with a clearance margin and optional keep-out boxes, and wrote those settings into the
// header's build.collision (docs/map_format.md): policy (the pair rule, with the URDF's
// shapes the collision model; the URDF itself is checked by requireMapMatchesUrdf), margin_m,
// keep_out_sha256 (of the keep-out YAML, hashed like the URDF; 64 zeros for none). A map
// built with other settings promises poses this rig's configuration does not allow (a smaller
// margin, no table), or gives away workspace; a map built without collisions claims poses
// where the arm hits the cart. The nodes refuse both.

// The collision rule the builder applies (hwall_py/description/collision.py: POLICY).
inline const std::string kCollisionPolicy = "hwall-collision-1";

struct MapCollisionSettings {
  double margin_m = 0.01;     // the builder's default clearance
  std::string keep_out_path;  // YAML file of keep-out boxes; empty: none
};

// Empty if the map's build.collision holds these settings; otherwise the whole message: the
// map file, the keep-out file, what differs, and the command that rebuilds the map (or the
// parameters that would match it). Throws std::runtime_error if the keep-out file cannot be
// read.
std::string mapCollisionMismatch(const MapData& map, const std::string& map_path, const MapCollisionSettings& expected);

// Throws std::runtime_error(mapCollisionMismatch(...)) when the settings differ.
void requireMapMatchesCollision(const MapData& map, const std::string& map_path, const MapCollisionSettings& expected);

}  // namespace hwall::map
