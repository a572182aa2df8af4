#include "hwall/map/map_identity.hpp"

#include <nlohmann/json.hpp>
#include <openssl/evp.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <sstream>

namespace hwall::map {

std::string sha256Hex(const std::string& bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr) != 1 || length != 32)
    throw std::runtime_error("sha256Hex: OpenSSL's EVP_Digest(SHA-256) failed");
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(64);
  for (unsigned int i = 0; i < length; ++i) {
    hex.push_back(kHex[digest[i] >> 4]);
    hex.push_back(kHex[digest[i] & 0xF]);
  }
  return hex;
}

namespace {

// Offset of the first byte that is not strict UTF-8 (Python's "utf-8" codec: no overlong
// forms, no surrogates, nothing above U+10FFFF), or npos.
std::size_t firstInvalidUtf8(const std::string& s) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  std::size_t i = 0;
  while (i < n) {
    const unsigned c = b[i];
    std::size_t len = 0;
    unsigned lo = 0x80, hi = 0xBF;  // allowed range of the second byte
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;   // overlong
      if (c == 0xED) hi = 0x9F;   // surrogates
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;   // overlong
      if (c == 0xF4) hi = 0x8F;   // above U+10FFFF
    } else {
      return i;
    }
    if (i + len > n) return i;
    if (b[i + 1] < lo || b[i + 1] > hi) return i;
    for (std::size_t k = 2; k < len; ++k)
      if (b[i + k] < 0x80 || b[i + k] > 0xBF) return i;
    i += len;
  }
  return std::string::npos;
}

}  // namespace

std::string urdfTextForHash(const std::string& bytes) {
  const std::size_t bad = firstInvalidUtf8(bytes);
  if (bad != std::string::npos)
    throw std::invalid_argument("not UTF-8 text (invalid byte at offset " + std::to_string(bad) + ")");
  std::string text;
  text.reserve(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (bytes[i] != '\r') {
      text.push_back(bytes[i]);
      continue;
    }
    text.push_back('\n');
    if (i + 1 < bytes.size() && bytes[i + 1] == '\n') ++i;  // CRLF is one newline
  }
  return text;
}

std::string fileSha256(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read the " + what + " '" + path + "' (no such file, or no permission)");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw std::runtime_error("cannot read the " + what + " '" + path + "' (read error)");
  try {
    return sha256Hex(urdfTextForHash(bytes));
  } catch (const std::invalid_argument& error) {
    throw std::runtime_error("the " + what + " '" + path + "' is " + error.what() + ": fix or regenerate the file");
  }
}

std::string mapUrdfMismatch(const RobotIdentity& map_robot, const std::string& map_path,
                            const std::string& urdf_path, const std::string& urdf_sha256) {
  if (map_robot.urdf_sha256 == urdf_sha256) return "";
  std::ostringstream out;
  out << "the reachability map '" << map_path << "' does not belong to the URDF '" << urdf_path << "': ";
  if (map_robot.urdf_sha256 == kNoUrdfSha256)
    out << "its robot.urdf_sha256 is all zeros (a synthetic map, not built from any URDF)";
  else
    out << "it was built from a URDF with SHA-256 " << map_robot.urdf_sha256 << " (robot '" << map_robot.robot_name
        << "', tool '" << map_robot.tool_name << "')";
  out << ", and '" << urdf_path << "' has SHA-256 " << urdf_sha256
      << ". A map of another robot, tool or mounting claims points reachable that this arm cannot reach. "
         "Rebuild the map for this URDF: hwall map build --urdf "
      << urdf_path << " -o <new map>.hwmap (docs/map_builder.md), then pass that map; or pass the URDF the map "
                      "was built from.";
  return out.str();
}

void requireMapMatchesUrdf(const MapData& map, const std::string& map_path, const std::string& urdf_path) {
  const std::string problem = mapUrdfMismatch(map.robot, map_path, urdf_path, fileSha256(urdf_path, "URDF"));
  if (!problem.empty()) throw std::runtime_error(problem);
}

namespace {

std::string rebuildHint(const std::string& map_path, const MapCollisionSettings& expected) {
  std::ostringstream out;
  out << "Rebuild the map with this configuration's settings: hwall map build --collision-margin-m "
      << expected.margin_m;
  if (!expected.keep_out_path.empty()) out << " --keep-out " << expected.keep_out_path;
  out << " -o <new map>.hwmap (docs/map_builder.md), then pass that map; or configure the node as the map was built "
         "(~map_collision_margin_m, ~map_keep_out_file; docs/nodes.md). Map: '"
      << map_path << "'.";
  return out.str();
}

}  // namespace

std::string mapCollisionMismatch(const MapData& map, const std::string& map_path, const MapCollisionSettings& expected) {
  const std::string keep_out_sha =
      expected.keep_out_path.empty() ? kNoUrdfSha256 : [&] {
        try {
          return fileSha256(expected.keep_out_path, "keep-out file");
        } catch (const std::runtime_error&) {
          throw std::runtime_error("cannot read the keep-out file '" + expected.keep_out_path +
                                   "' (~map_keep_out_file): give an existing YAML file, or leave it empty for none");
        }
      }();
  const std::string keep_out_name = expected.keep_out_path.empty() ? "no keep-out file" : "keep-out file '" + expected.keep_out_path + "'";
  nlohmann::json build;
  try {
    build = nlohmann::json::parse(map.build_settings_json.empty() ? std::string("{}") : map.build_settings_json);
  } catch (const nlohmann::json::exception&) {
    return "the reachability map '" + map_path + "' has a build object that is not JSON; rebuild it. " +
           rebuildHint(map_path, expected);
  }
  const auto it = build.is_object() ? build.find("collision") : build.end();
  if (it == build.end() || it->is_null()) {
    return "the reachability map '" + map_path +
           "' was built without collision checking (joint limits only): it claims board poses where the arm, tool "
           "or board hits the cart, the floor or itself (about a fifth of the old maps' claims). " +
           rebuildHint(map_path, expected);
  }
  const nlohmann::json& c = *it;
  std::ostringstream out;
  const auto policy = c.is_object() && c.contains("policy") && c["policy"].is_string() ? c["policy"].get<std::string>() : "";
  if (policy != kCollisionPolicy) {
    out << "the reachability map '" << map_path << "' was built with the collision rule '" << policy
        << "', and this hwall applies '" << kCollisionPolicy << "'. " << rebuildHint(map_path, expected);
    return out.str();
  }
  const bool has_margin = c.contains("margin_m") && c["margin_m"].is_number();
  const double margin = has_margin ? c["margin_m"].get<double>() : std::nan("");
  if (!has_margin || !(std::fabs(margin - expected.margin_m) <= 1e-12)) {
    out << "the reachability map '" << map_path << "' was built with a collision clearance margin of "
        << (has_margin ? std::to_string(margin) + " m" : std::string("(none stored)")) << ", and this node is configured with "
        << expected.margin_m << " m (~map_collision_margin_m): a smaller margin than configured promises poses closer to "
           "the cart and the arm itself than allowed, a larger one gives away workspace. "
        << rebuildHint(map_path, expected);
    return out.str();
  }
  const auto map_sha = c.contains("keep_out_sha256") && c["keep_out_sha256"].is_string()
                           ? c["keep_out_sha256"].get<std::string>() : std::string("(none stored)");
  if (map_sha != keep_out_sha) {
    out << "the reachability map '" << map_path << "' was built with keep-out boxes of SHA-256 " << map_sha
        << (map_sha == kNoUrdfSha256 ? " (none)" : "") << ", and this node is configured with " << keep_out_name
        << " (SHA-256 " << keep_out_sha
        << "): the map would send the board into a keep-out volume, or keep it out of space that is free. "
        << rebuildHint(map_path, expected);
    return out.str();
  }
  return "";
}

void requireMapMatchesCollision(const MapData& map, const std::string& map_path, const MapCollisionSettings& expected) {
  const std::string problem = mapCollisionMismatch(map, map_path, expected);
  if (!problem.empty()) throw std::runtime_error(problem);
}

}  // namespace hwall::map
