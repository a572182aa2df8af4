// The map's identity check (hwall/map/map_identity.hpp): the hash must be the map builder's
// (so that a map built from this URDF passes) and every map of another URDF must be refused
// with a message naming both files and both hashes and the rebuild command.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "hwall/map/map_file.hpp"
#include "hwall/map/map_identity.hpp"

namespace {

using hwall::map::mapUrdfMismatch;
using hwall::map::fileSha256;

const std::string kSource = HWALL_SOURCE_DIR;
const std::string kRigUrdf = kSource + "/description/hwall_rig.urdf";
const std::string kShippedMap = kSource + "/maps/iiwa7_board_roll_fixed.hwmap";

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string writeTemp(const std::string& name, const std::string& bytes) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// The rig's URDF with the board 0.4 m from the flange instead of 0.13 m (a longer tool).
std::string longToolUrdf() {
  std::string text = readAll(kRigUrdf);
  const std::string from = "<origin xyz=\"0 0 0.13\" rpy=\"0 0 1.5707963267948966\"/>";
  const std::size_t at = text.find(from);
  if (at == std::string::npos) return "";
  return text.replace(at, from.size(), "<origin xyz=\"0 0 0.4\" rpy=\"0 0 1.5707963267948966\"/>");
}

TEST(Sha256, KnownVectors) {
  // FIPS 180-2 examples (and the empty message).
  EXPECT_EQ(hwall::map::sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(hwall::map::sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(hwall::map::sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(FileSha256, TheShippedMapsBelongToTheShippedUrdf) {
  // The map builder wrote these hashes (hwall_py/mapbuild): the C++ hash must agree.
  const std::string sha = fileSha256(kRigUrdf);
  for (const char* name : {"iiwa7_board_roll_fixed.hwmap", "iiwa7_board_roll_free.hwmap"}) {
    const std::string map_path = kSource + "/maps/" + name;
    const hwall::map::MapData map = hwall::map::readMapFile(map_path);
    EXPECT_EQ(map.robot.urdf_sha256, sha) << map_path;
    EXPECT_EQ(mapUrdfMismatch(map.robot, map_path, kRigUrdf, sha), "");
    EXPECT_NO_THROW(hwall::map::requireMapMatchesUrdf(map, map_path, kRigUrdf));
  }
}

TEST(FileSha256, HashesTheTextAsPythonReadsIt) {
  // Values from Python: hashlib.sha256(open(p, encoding="utf-8").read().encode()).hexdigest()
  // (universal newlines: CRLF and CR read as LF; a BOM is kept).
  const std::string lf = "880553fca8fcea94e325ee2cfb48e5a985cc797f39a14cc6d3cedecfeb2ae4d2";
  EXPECT_EQ(fileSha256(writeTemp("lf.urdf", "a\nb\nc\n")), lf);
  EXPECT_EQ(fileSha256(writeTemp("crlf.urdf", "a\r\nb\rc\n")), lf);
  EXPECT_EQ(fileSha256(writeTemp("bom.urdf", "\xEF\xBB\xBF<robot/>\n")),
            "6b34565344f6d3b5b33d6377fae33d9a31aadbcba027776e1a51c6888f2ce377");
}

TEST(FileSha256, RefusesFilesTheBuilderCouldNotRead) {
  EXPECT_THROW(fileSha256(::testing::TempDir() + "/no_such.urdf"), std::runtime_error);
  for (const std::string& bad : {std::string("\xFF<robot/>"), std::string("<robot>\xC0\xAF</robot>"),
                                 std::string("\xED\xA0\x80"), std::string("abc\xE2\x82")}) {
    const std::string path = writeTemp("bad_utf8.urdf", bad);
    try {
      fileSha256(path);
      ADD_FAILURE() << "accepted non-UTF-8 bytes";
    } catch (const std::runtime_error& error) {
      EXPECT_NE(std::string(error.what()).find("not UTF-8"), std::string::npos) << error.what();
      EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
    }
  }
}

// Each refused case: the message names both files, both hashes, and how to fix it.
void expectRefused(const hwall::map::RobotIdentity& robot, const std::string& urdf_path) {
  const std::string sha = fileSha256(urdf_path);
  const std::string message = mapUrdfMismatch(robot, "the_map.hwmap", urdf_path, sha);
  ASSERT_FALSE(message.empty());
  EXPECT_NE(message.find("the_map.hwmap"), std::string::npos) << message;
  EXPECT_NE(message.find(urdf_path), std::string::npos) << message;
  EXPECT_NE(message.find(sha), std::string::npos) << message;
  EXPECT_NE(message.find(robot.urdf_sha256 == hwall::map::kNoUrdfSha256 ? "all zeros" : robot.urdf_sha256),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("hwall map build --urdf " + urdf_path), std::string::npos) << message;
}

TEST(MapUrdfMismatch, RefusesAnAllZeroHash) {
  hwall::map::RobotIdentity robot{"synthetic", "none", hwall::map::kNoUrdfSha256, "iiwa_link_0", "panel"};
  expectRefused(robot, kRigUrdf);
}

TEST(MapUrdfMismatch, RefusesAnotherRobotsMap) {
  hwall::map::RobotIdentity robot{"other_arm", "other_tool", std::string(63, 'a') + "b", "iiwa_link_0", "panel"};
  expectRefused(robot, kRigUrdf);
}

TEST(MapUrdfMismatch, RefusesTheShippedMapUnderALongerTool) {
  const std::string urdf = longToolUrdf();
  ASSERT_FALSE(urdf.empty()) << "the rig's tool_to_board origin changed: update this test";
  const std::string long_tool = writeTemp("long_tool.urdf", urdf);
  const hwall::map::MapData map = hwall::map::readMapFile(kShippedMap);
  expectRefused(map.robot, long_tool);
  EXPECT_THROW(hwall::map::requireMapMatchesUrdf(map, kShippedMap, long_tool), std::runtime_error);
}

}  // namespace

// ---- collision settings (issue 12) ----------------------------------------------------------

namespace collision_settings {

using hwall::map::MapCollisionSettings;
using hwall::map::mapCollisionMismatch;

hwall::map::MapData withCollision(const std::string& collision_json) {
  hwall::map::MapData map = hwall::map::readMapFile(kShippedMap);
  map.build_settings_json = "{\"builder\":\"test\",\"collision\":" + collision_json + "}";
  return map;
}

const std::string kZeros(64, '0');

TEST(MapCollision, TheShippedMapsMatchTheDefaultSettings) {
  for (const char* name : {"iiwa7_board_roll_fixed.hwmap", "iiwa7_board_roll_free.hwmap"}) {
    const std::string map_path = kSource + "/maps/" + name;
    const hwall::map::MapData map = hwall::map::readMapFile(map_path);
    EXPECT_EQ(mapCollisionMismatch(map, map_path, MapCollisionSettings{}), "") << map_path;
    EXPECT_NO_THROW(hwall::map::requireMapMatchesCollision(map, map_path, MapCollisionSettings{}));
  }
}

TEST(MapCollision, AMapWithoutCollisionCheckingIsRefused) {
  for (const std::string& build : {std::string("null")}) {
    const hwall::map::MapData map = withCollision(build);
    const std::string message = mapCollisionMismatch(map, "old.hwmap", MapCollisionSettings{});
    EXPECT_NE(message.find("old.hwmap"), std::string::npos) << message;
    EXPECT_NE(message.find("without collision checking"), std::string::npos) << message;
    EXPECT_NE(message.find("hwall map build --collision-margin-m 0.01"), std::string::npos) << message;
    EXPECT_THROW(hwall::map::requireMapMatchesCollision(map, "old.hwmap", MapCollisionSettings{}), std::runtime_error);
  }
  hwall::map::MapData no_key = hwall::map::readMapFile(kShippedMap);
  no_key.build_settings_json = "{\"builder\":\"test\"}";
  EXPECT_NE(mapCollisionMismatch(no_key, "m.hwmap", MapCollisionSettings{}).find("without collision"), std::string::npos);
}

TEST(MapCollision, AnotherMarginIsRefused) {
  const hwall::map::MapData map =
      withCollision("{\"policy\":\"hwall-collision-1\",\"margin_m\":0.005,\"keep_out_sha256\":\"" + kZeros + "\"}");
  EXPECT_NE(mapCollisionMismatch(map, "m.hwmap", MapCollisionSettings{}).find("margin of 0.005"), std::string::npos);
  EXPECT_EQ(mapCollisionMismatch(map, "m.hwmap", MapCollisionSettings{0.005, ""}), "");
}

TEST(MapCollision, AnotherPolicyIsRefused) {
  const hwall::map::MapData map =
      withCollision("{\"policy\":\"hwall-collision-0\",\"margin_m\":0.01,\"keep_out_sha256\":\"" + kZeros + "\"}");
  EXPECT_NE(mapCollisionMismatch(map, "m.hwmap", MapCollisionSettings{}).find("hwall-collision-0"), std::string::npos);
}

TEST(MapCollision, KeepOutFilesMustMatch) {
  const std::string text = "keep_out:\n  - name: table\n    center_m: [0.9, 0, -0.45]\n    size_m: [0.8, 1.2, 0.05]\n";
  const std::string path = writeTemp("keep_out_table.yaml", text);
  const std::string sha = hwall::map::sha256Hex(text);
  const hwall::map::MapData with_table =
      withCollision("{\"policy\":\"hwall-collision-1\",\"margin_m\":0.01,\"keep_out_sha256\":\"" + sha + "\"}");
  EXPECT_EQ(mapCollisionMismatch(with_table, "t.hwmap", MapCollisionSettings{0.01, path}), "");
  // The node configured without the table: refused, naming both hashes.
  const std::string message = mapCollisionMismatch(with_table, "t.hwmap", MapCollisionSettings{});
  EXPECT_NE(message.find(sha), std::string::npos) << message;
  EXPECT_NE(message.find("no keep-out file"), std::string::npos) << message;
  // A map without keep-out under a node configured with the table: refused, naming the file.
  const hwall::map::MapData plain =
      withCollision("{\"policy\":\"hwall-collision-1\",\"margin_m\":0.01,\"keep_out_sha256\":\"" + kZeros + "\"}");
  const std::string other = mapCollisionMismatch(plain, "p.hwmap", MapCollisionSettings{0.01, path});
  EXPECT_NE(other.find(path), std::string::npos) << other;
  EXPECT_NE(other.find("--keep-out " + path), std::string::npos) << other;
  // A keep-out file that does not exist is an error of its own.
  EXPECT_THROW(mapCollisionMismatch(plain, "p.hwmap", MapCollisionSettings{0.01, "/nonexistent/keep_out.yaml"}),
               std::runtime_error);
}

}  // namespace collision_settings
