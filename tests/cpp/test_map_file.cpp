// Tests of the .hwmap reader, writer and validation (hwall/map/map_file.hpp,
// docs/map_format.md), the format's one implementation: the golden file (the bytes every
// map written so far has in its form; tests/python/test_mapfile.py holds the same one and
// drives this code through the bindings), round trips, every refusal rule, and atomic writes.
#include "hwall/map/map_file.hpp"

#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

using hwall::map::decodeMapFile;
using hwall::map::encodeMapFile;
using hwall::map::MapData;
using hwall::map::MapFileError;
using hwall::map::readMapFile;
using hwall::map::validateMapData;
using hwall::map::writeMapFile;
using Code = hwall::map::MapFileErrorCode;
using Bytes = std::vector<std::uint8_t>;
using Json = nlohmann::json;
namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.141592653589793;  // the double nearest pi (just below it)

// ---- the golden map: the same map and bytes as tests/python/test_mapfile.py --------------

const char* const kGoldenBuildJson =
    R"({ "solver": "ipopt", "seed": 7, "w": ")"
    "\xc3\xbc"
    R"(", "note": "h\u00e9 \u2603 \ud83d\ude00 \"q\"\n\t\u007f\\", "tol": 1e-8, )"
    R"("big": 18446744073709551615, "neg": -3, "nested": {"z": [], "a": [true, false, null, 1.5e300, -0.0]}, )"
    R"("edges": [1e16, 1234567890123456.0, 0.0001, 0.00001234, 5e-324, 1.7976931348623157e308, 100.0, 2.5] })";

const char* const kGoldenHex =
    "4857414c4c4d4150010000000b030000ec030000000000007b226275696c64223a7b22626967223a3138343436373434"
    "3037333730393535313631352c226564676573223a5b31652b31362c313233343536373839303132333435362e302c30"
    "2e303030312c312e323334652d30352c35652d3332342c312e37393736393331333438363233313537652b3330382c31"
    "30302e302c322e355d2c226e6567223a2d332c226e6573746564223a7b2261223a5b747275652c66616c73652c6e756c"
    "6c2c312e35652b3330302c2d302e305d2c227a223a5b5d7d2c226e6f7465223a22685c7530306539205c753236303320"
    "5c75643833645c7564653030205c22715c225c6e5c745c75303037665c5c222c2273656564223a372c22736f6c766572"
    "223a2269706f7074222c22746f6c223a31652d30382c2277223a225c7530306663227d2c2267726964223a7b2264223a"
    "7b22636f756e74223a322c226f726967696e5f6d223a302e332c2273706163696e675f6d223a302e30357d2c227a223a"
    "7b22636f756e74223a332c226f726967696e5f6d223a2d302e32352c2273706163696e675f6d223a302e3132357d7d2c"
    "22696e74657276616c5f636f756e74223a372c226d617267696e73223a7b226a6f696e745f6c696d69745f6d61726769"
    "6e5f726164223a302e303334392c226c6f6f6b75705f6d617267696e5f6d223a302e30317d2c226e6f64655f636f756e"
    "74223a31382c22726f626f74223a7b22626173655f6672616d65223a22696977615f6c696e6b5f30222c226e616d6522"
    "3a226b756b615f6c62725f696977615f375f72383030222c2270616e656c5f6672616d65223a2270616e656c222c2274"
    "6f6f6c223a226877616c6c5f626f6172645f343030783330307835222c22757264665f736861323536223a2230313233"
    "343536373839616263646566303132333435363738396162636465663031323334353637383961626364656630313233"
    "343536373839616263646566227d2c22726f6c6c5f66726565223a66616c73652c227961775f73616d706c65735f7261"
    "64223a5b2d302e373835333938313633333937343438332c31652d30352c302e315d7d00000000000000000000000000"
    "010000000200000004000000040000000500000005000000050000000500000005000000060000000600000006000000"
    "060000000600000006000000060000000700000000000000000000000000e0bf000000000000e03f0000000000000080"
    "0000000000000000000000000000f4bf000000000000e8bf9a9999999999b93f0080e03779c3414376830df4f521843e"
    "8dedb5a0f7c6903e555555555555d5bf555555555555e53f00000000000000c00000000000000840e9ed9dfd";

Bytes fromHex(const std::string& hex) {
  Bytes out;
  for (std::size_t q = 0; q + 1 < hex.size(); q += 2) {
    out.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(q, 2), nullptr, 16)));
  }
  return out;
}

const Bytes& golden() {
  static const Bytes bytes = fromHex(kGoldenHex);
  return bytes;
}

MapData goldenMap() {
  MapData map;
  map.format_version = hwall::map::kMapFormatVersion;
  map.robot.robot_name = "kuka_lbr_iiwa_7_r800";
  map.robot.tool_name = "hwall_board_400x300x5";
  map.robot.urdf_sha256 = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
  map.robot.base_frame = "iiwa_link_0";
  map.robot.panel_frame = "panel";
  map.yaw_samples_rad = {-0.7853981633974483, 1e-05, 0.1};
  map.d_grid = {0.3, 0.05, 2};
  map.z_grid = {-0.25, 0.125, 3};
  map.roll_free = false;
  map.lookup_margin_m = 0.01;
  map.joint_limit_margin_rad = 0.0349;
  map.build_settings_json = kGoldenBuildJson;
  // 18 nodes; node 3 holds two intervals, nodes 1, 2, 5, 10, 17 one each.
  std::vector<std::vector<std::pair<double, double>>> nodes(18);
  nodes[1] = {{-0.5, 0.5}};
  nodes[2] = {{-0.0, 0.0}};
  nodes[3] = {{-1.25, -0.75}, {0.1, 1e16}};
  nodes[5] = {{1.5e-07, 2.5e-07}};
  nodes[10] = {{-1.0 / 3.0, 2.0 / 3.0}};
  nodes[17] = {{-2.0, 3.0}};
  map.node_begin.push_back(0);
  for (const auto& node : nodes) {
    for (const auto& [lo, hi] : node) {
      map.intervals_m.push_back(lo);
      map.intervals_m.push_back(hi);
    }
    map.node_begin.push_back(static_cast<std::uint32_t>(map.intervals_m.size() / 2));
  }
  return map;
}

// Bitwise equality (so -0.0 and 0.0 differ) of everything in two maps.
void expectSameMap(const MapData& a, const MapData& b) {
  const auto bits = [](const std::vector<double>& v) {
    std::vector<std::uint64_t> out(v.size());
    if (!v.empty()) std::memcpy(out.data(), v.data(), v.size() * sizeof(double));
    return out;
  };
  EXPECT_EQ(a.format_version, b.format_version);
  EXPECT_EQ(a.robot.robot_name, b.robot.robot_name);
  EXPECT_EQ(a.robot.tool_name, b.robot.tool_name);
  EXPECT_EQ(a.robot.urdf_sha256, b.robot.urdf_sha256);
  EXPECT_EQ(a.robot.base_frame, b.robot.base_frame);
  EXPECT_EQ(a.robot.panel_frame, b.robot.panel_frame);
  EXPECT_EQ(bits(a.yaw_samples_rad), bits(b.yaw_samples_rad));
  EXPECT_EQ(a.d_grid.origin_m, b.d_grid.origin_m);
  EXPECT_EQ(a.d_grid.spacing_m, b.d_grid.spacing_m);
  EXPECT_EQ(a.d_grid.count, b.d_grid.count);
  EXPECT_EQ(a.z_grid.origin_m, b.z_grid.origin_m);
  EXPECT_EQ(a.z_grid.spacing_m, b.z_grid.spacing_m);
  EXPECT_EQ(a.z_grid.count, b.z_grid.count);
  EXPECT_EQ(a.roll_free, b.roll_free);
  EXPECT_EQ(a.lookup_margin_m, b.lookup_margin_m);
  EXPECT_EQ(a.joint_limit_margin_rad, b.joint_limit_margin_rad);
  EXPECT_EQ(a.build_settings_json, b.build_settings_json);
  EXPECT_EQ(a.node_begin, b.node_begin);
  EXPECT_EQ(bits(a.intervals_m), bits(b.intervals_m));
  EXPECT_EQ(a.refinement.subdivisions, b.refinement.subdivisions);
  EXPECT_EQ(a.refinement.cells, b.refinement.cells);
  EXPECT_EQ(a.refinement.line_begin, b.refinement.line_begin);
  EXPECT_EQ(bits(a.refinement.intervals_m), bits(b.refinement.intervals_m));
}

// The code of the MapFileError `action` throws; fails the test if it throws nothing.
Code errorCode(const std::function<void()>& action, std::string* message = nullptr) {
  try {
    action();
  } catch (const MapFileError& error) {
    if (message != nullptr) *message = error.what();
    return error.code();
  }
  ADD_FAILURE() << "no MapFileError thrown";
  return Code::kWriteFailed;
}

Code decodeCode(const Bytes& bytes, std::string* message = nullptr) {
  return errorCode([&] { decodeMapFile(bytes, "test.hwmap"); }, message);
}

// ---- files ---------------------------------------------------------------------------

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "hwall_map_file_XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::set<std::string> listing() const {
    std::set<std::string> names;
    for (const auto& entry : fs::directory_iterator(path_)) names.insert(entry.path().filename().string());
    return names;
  }

 private:
  fs::path path_;
};

Bytes readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void writeBytes(const std::string& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// ---- building files with a correct checksum -----------------------------------------

// CRC-32/ISO-HDLC, bit by bit: an independent check of the polynomial zlib's crc32 uses.
std::uint32_t crc32Reference(const std::uint8_t* data, std::size_t size) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t q = 0; q < size; ++q) {
    crc ^= data[q];
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

std::uint32_t getU32(const Bytes& b, std::size_t at) {
  return static_cast<std::uint32_t>(b[at]) | (static_cast<std::uint32_t>(b[at + 1]) << 8) |
         (static_cast<std::uint32_t>(b[at + 2]) << 16) | (static_cast<std::uint32_t>(b[at + 3]) << 24);
}

void appendU32(Bytes& b, std::uint32_t v) {
  for (int q = 0; q < 4; ++q) b.push_back(static_cast<std::uint8_t>(v >> (8 * q)));
}

void appendF64(Bytes& b, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof(bits));
  for (int q = 0; q < 8; ++q) b.push_back(static_cast<std::uint8_t>(bits >> (8 * q)));
}

struct Parts {
  std::string header;
  std::vector<std::uint32_t> node_begin;
  std::vector<double> intervals;
  std::uint32_t version = 1;
  std::string magic = "HWALLMAP";
  std::uint8_t header_pad = 0;
  std::uint8_t array_pad = 0;
  bool override_header_length = false;
  std::uint32_t header_length = 0;
};

Parts goldenParts() {
  const MapData map = goldenMap();
  const Bytes& g = golden();
  Parts parts;
  parts.header.assign(reinterpret_cast<const char*>(g.data()) + 24, getU32(g, 12));
  parts.node_begin = map.node_begin;
  parts.intervals = map.intervals_m;
  return parts;
}

// A file of the given parts with a right length field and checksum, so that the check
// under test (not the CRC) is what refuses it.
Bytes assemble(const Parts& parts) {
  Bytes out(parts.magic.begin(), parts.magic.end());
  appendU32(out, parts.version);
  appendU32(out, parts.override_header_length ? parts.header_length
                                              : static_cast<std::uint32_t>(parts.header.size()));
  for (int q = 0; q < 8; ++q) out.push_back(0);  // file length, below
  out.insert(out.end(), parts.header.begin(), parts.header.end());
  while (out.size() % 8 != 0) out.push_back(parts.header_pad);
  for (const std::uint32_t v : parts.node_begin) appendU32(out, v);
  while (out.size() % 8 != 0) out.push_back(parts.array_pad);
  for (const double v : parts.intervals) appendF64(out, v);
  const std::uint64_t length = out.size() + 4;
  for (int q = 0; q < 8; ++q) out[16 + static_cast<std::size_t>(q)] = static_cast<std::uint8_t>(length >> (8 * q));
  appendU32(out, crc32Reference(out.data(), out.size()));
  return out;
}

Bytes withHeader(const std::function<void(Json&)>& edit) {
  Parts parts = goldenParts();
  Json header = Json::parse(parts.header);
  edit(header);
  parts.header = header.dump();  // nlohmann's own (non-canonical) form: readers accept it
  return assemble(parts);
}

Bytes withRawHeader(const std::function<std::string(std::string)>& edit) {
  Parts parts = goldenParts();
  parts.header = edit(parts.header);
  return assemble(parts);
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  if (at == std::string::npos) throw std::runtime_error("test bug: '" + from + "' not in header");
  return text.replace(at, from.size(), to);
}

// ---- golden file and round trips -----------------------------------------------------

TEST(MapFile, WriterProducesTheGoldenBytes) {
  EXPECT_EQ(encodeMapFile(goldenMap()), golden());
}

TEST(MapFile, GoldenFileDecodesToTheGoldenMap) {
  const MapData decoded = decodeMapFile(golden(), "golden.hwmap");
  MapData expected = goldenMap();
  // The build settings come back in canonical form: sorted keys, no spaces, ASCII escapes.
  EXPECT_EQ(decoded.build_settings_json.rfind(
                R"({"big":18446744073709551615,"edges":[1e+16,1234567890123456.0,0.0001,1.234e-05,5e-324,)"
                R"(1.7976931348623157e+308,100.0,2.5],"neg":-3,)",
                0),
            0u);
  EXPECT_NE(decoded.build_settings_json.find(R"("w":"\u00fc")"), std::string::npos);
  EXPECT_EQ(Json::parse(decoded.build_settings_json), Json::parse(kGoldenBuildJson));
  expected.build_settings_json = decoded.build_settings_json;
  expectSameMap(decoded, expected);
  EXPECT_TRUE(std::signbit(decoded.intervals_m[2]));  // -0.0 survives
}

TEST(MapFile, CanonicalMapJsonIsTheHeadersForm) {
  // Sorted keys, no spaces, repr-like floats (fixed for exponents -4 .. 15), ASCII escapes.
  EXPECT_EQ(hwall::map::canonicalMapJson(R"({ "b": 100.0, "a": [1e15, 1e16, 1e-5, 0.0001, -0.0, 7], "c": "\u00fc\n" })"),
            R"({"a":[1000000000000000.0,1e+16,1e-05,0.0001,-0.0,7],"b":100.0,"c":"\u00fc\n"})");
  // The form decodeMapFile returns for build_settings_json.
  const MapData decoded = decodeMapFile(golden(), "golden.hwmap");
  EXPECT_EQ(hwall::map::canonicalMapJson(kGoldenBuildJson), decoded.build_settings_json);
  EXPECT_EQ(hwall::map::canonicalMapJson(decoded.build_settings_json), decoded.build_settings_json);
  EXPECT_EQ(errorCode([] { hwall::map::canonicalMapJson("{'a': 1}"); }), Code::kHeaderNotJson);
  EXPECT_EQ(errorCode([] { hwall::map::canonicalMapJson(R"({"a": 1, "a": 2})"); }), Code::kHeaderNotJson);
  EXPECT_EQ(errorCode([] { hwall::map::canonicalMapJson(R"({"a": 1e999})"); }), Code::kNonFinite);
}

TEST(MapFile, ChecksumIsCrc32IsoHdlc) {
  const Bytes& g = golden();
  EXPECT_EQ(getU32(g, g.size() - 4), crc32Reference(g.data(), g.size() - 4));
  const std::string check = "123456789";  // the standard check value of CRC-32/ISO-HDLC
  EXPECT_EQ(crc32Reference(reinterpret_cast<const std::uint8_t*>(check.data()), check.size()), 0xCBF43926u);
}

TEST(MapFile, FileRoundTripIsExactAndRewriteIsByteIdentical) {
  TempDir dir;
  const std::string path = dir.file("golden.hwmap");
  writeMapFile(path, goldenMap());
  EXPECT_EQ(readBytes(path), golden());
  const MapData read_back = readMapFile(path);
  const std::string again = dir.file("again.hwmap");
  writeMapFile(again, read_back);
  EXPECT_EQ(readBytes(again), golden());
  expectSameMap(readMapFile(again), read_back);
}

TEST(MapFile, EmptyNodesAndYawPiRoundTrip) {
  for (const bool empty : {true, false}) {
    MapData map = goldenMap();
    if (empty) {
      std::fill(map.node_begin.begin(), map.node_begin.end(), 0u);
      map.intervals_m.clear();
    } else {
      map.yaw_samples_rad = {0.0, 1.0, kPi};  // pi itself is inside (-pi, pi]
    }
    const MapData decoded = decodeMapFile(encodeMapFile(map), "map");
    map.build_settings_json = decoded.build_settings_json;
    expectSameMap(decoded, map);
  }
}

// ---- in-memory validation --------------------------------------------------------------

struct DataCase {
  const char* name;
  std::function<void(MapData&)> mutate;
  Code code;
};

TEST(MapFile, ValidateMapDataRefusesEachBrokenRule) {
  const std::vector<DataCase> cases = {
      {"format_version", [](MapData& m) { m.format_version = 0; }, Code::kUnknownVersion},
      {"empty_name", [](MapData& m) { m.robot.robot_name.clear(); }, Code::kBadValue},
      {"bad_utf8_frame", [](MapData& m) { m.robot.base_frame = "iiwa\xff"; }, Code::kBadValue},
      {"overlong_utf8", [](MapData& m) { m.robot.tool_name = "\xc0\xaf"; }, Code::kBadValue},
      {"sha", [](MapData& m) { m.robot.urdf_sha256 = "xyz"; }, Code::kBadValue},
      {"sha_uppercase", [](MapData& m) { m.robot.urdf_sha256 = std::string(64, 'A'); }, Code::kBadValue},
      {"yaw_empty", [](MapData& m) { m.yaw_samples_rad.clear(); }, Code::kBadYawSamples},
      {"yaw_nan", [](MapData& m) { m.yaw_samples_rad[1] = kNaN; }, Code::kNonFinite},
      {"yaw_order", [](MapData& m) { m.yaw_samples_rad = {0.0, 2.0, 1.0}; }, Code::kBadYawSamples},
      {"yaw_minus_pi", [](MapData& m) { m.yaw_samples_rad = {-kPi, 0.0, 1.0}; }, Code::kBadYawSamples},
      {"yaw_above_pi", [](MapData& m) { m.yaw_samples_rad = {0.0, 1.0, 3.2}; }, Code::kBadYawSamples},
      {"grid_nan", [](MapData& m) { m.d_grid.origin_m = kNaN; }, Code::kNonFinite},
      {"grid_spacing", [](MapData& m) { m.z_grid.spacing_m = 0.0; }, Code::kBadGrid},
      {"grid_count", [](MapData& m) { m.z_grid.count = 1; }, Code::kBadGrid},
      {"grid_last_inf", [](MapData& m) { m.d_grid = {1e308, 1e308, 2}; }, Code::kBadGrid},
      {"margin_inf", [](MapData& m) { m.lookup_margin_m = kInf; }, Code::kNonFinite},
      {"margin_negative", [](MapData& m) { m.joint_limit_margin_rad = -0.1; }, Code::kBadValue},
      {"build_not_json", [](MapData& m) { m.build_settings_json = "{'a': 1}"; }, Code::kHeaderNotJson},
      {"build_empty", [](MapData& m) { m.build_settings_json.clear(); }, Code::kHeaderNotJson},
      {"build_not_object", [](MapData& m) { m.build_settings_json = "[1]"; }, Code::kHeaderWrongType},
      {"build_duplicate", [](MapData& m) { m.build_settings_json = R"({"a":1,"a":2})"; }, Code::kHeaderNotJson},
      {"build_overflow", [](MapData& m) { m.build_settings_json = R"({"a":1e999})"; }, Code::kNonFinite},
      {"node_begin_size", [](MapData& m) { m.node_begin.pop_back(); }, Code::kCountMismatch},
      {"intervals_odd", [](MapData& m) { m.intervals_m.pop_back(); }, Code::kCountMismatch},
      {"node_begin_first", [](MapData& m) { m.node_begin[0] = 1; }, Code::kBadNodeBegin},
      {"node_begin_decreasing", [](MapData& m) { m.node_begin[4] = 1; }, Code::kBadNodeBegin},
      {"node_begin_end",
       [](MapData& m) { m.intervals_m.resize(m.intervals_m.size() - 2); }, Code::kBadNodeBegin},
      {"interval_nan", [](MapData& m) { m.intervals_m[9] = kNaN; }, Code::kNonFinite},
      {"interval_inverted", [](MapData& m) { m.intervals_m[0] = 1.0; }, Code::kInvertedInterval},
      {"interval_touching", [](MapData& m) { m.intervals_m[5] = 0.1; }, Code::kUnsortedIntervals},
      {"interval_overlapping", [](MapData& m) { m.intervals_m[5] = 0.2; }, Code::kUnsortedIntervals},
      {"interval_unsorted",
       [](MapData& m) {
         std::swap(m.intervals_m[4], m.intervals_m[6]);
         std::swap(m.intervals_m[5], m.intervals_m[7]);
       },
       Code::kUnsortedIntervals},
  };
  EXPECT_NO_THROW(validateMapData(goldenMap()));
  for (const DataCase& c : cases) {
    MapData map = goldenMap();
    c.mutate(map);
    std::string message;
    EXPECT_EQ(errorCode([&] { validateMapData(map); }, &message), c.code) << c.name << ": " << message;
    EXPECT_EQ(message.rfind("map data: ", 0), 0u) << message;
    EXPECT_EQ(errorCode([&] { encodeMapFile(map); }), c.code) << c.name;
  }
}

TEST(MapFile, MessagesSayWhereAndHowToFix) {
  MapData map = goldenMap();
  map.intervals_m[5] = 0.1;  // node 3 = (0, 1, 0): [-1.25, 0.1] touches [0.1, 1e16]
  std::string message;
  errorCode([&] { validateMapData(map); }, &message);
  EXPECT_NE(message.find("node (i, j, k) = (0, 1, 0)"), std::string::npos) << message;
  EXPECT_NE(message.find("merge"), std::string::npos) << message;
  EXPECT_NE(message.find("fix the code that built the MapData"), std::string::npos) << message;
  map = goldenMap();
  map.format_version = 0;
  errorCode([&] { validateMapData(map); }, &message);
  EXPECT_NE(message.find("kMapFormatVersion"), std::string::npos) << message;
}

// ---- refusing files --------------------------------------------------------------------

TEST(MapFile, TruncationAtEveryOffsetIsReportedAsTruncation) {
  const Bytes& g = golden();
  for (std::size_t size = 0; size < g.size(); ++size) {
    std::string message;
    EXPECT_EQ(decodeCode(Bytes(g.begin(), g.begin() + static_cast<std::ptrdiff_t>(size)), &message),
              Code::kTruncated)
        << "size " << size << ": " << message;
    EXPECT_NE(message.find("test.hwmap"), std::string::npos) << message;
  }
}

TEST(MapFile, EverySingleByteFlipIsRefused) {
  const Bytes& g = golden();
  for (std::size_t offset = 0; offset < g.size(); ++offset) {
    for (const std::uint8_t mask : {std::uint8_t{0x01}, std::uint8_t{0x80}}) {
      Bytes bad = g;
      bad[offset] ^= mask;
      EXPECT_THROW(decodeMapFile(bad, "flip"), MapFileError) << "offset " << offset;
    }
  }
}

TEST(MapFile, AFlippedByteInEachRegionGetsItsCode) {
  const Bytes& g = golden();
  const std::size_t h = getU32(g, 12);
  const std::size_t a = (24 + h + 7) / 8 * 8;
  const std::size_t b = (a + 4 * 19 + 7) / 8 * 8;
  const auto flipped = [&](std::size_t offset, std::uint8_t mask) {
    Bytes bad = g;
    bad[offset] ^= mask;
    return bad;
  };
  EXPECT_EQ(decodeCode(flipped(3, 0xFF)), Code::kBadMagic);
  EXPECT_EQ(decodeCode(flipped(9, 0xFF)), Code::kUnknownVersion);
  EXPECT_EQ(decodeCode(flipped(13, 0xFF)), Code::kChecksumMismatch);  // header length
  EXPECT_EQ(decodeCode(flipped(17, 0xFF)), Code::kTruncated);         // file length: more
  EXPECT_EQ(decodeCode(flipped(17, 0x01)), Code::kTrailingBytes);     // file length: less
  EXPECT_EQ(decodeCode(flipped(24 + h / 2, 0xFF)), Code::kChecksumMismatch);
  EXPECT_EQ(decodeCode(flipped(24 + h, 0xFF)), Code::kChecksumMismatch);  // header padding
  EXPECT_EQ(decodeCode(flipped(a + 8, 0xFF)), Code::kChecksumMismatch);   // node_begin
  EXPECT_EQ(decodeCode(flipped(b - 1, 0xFF)), Code::kChecksumMismatch);   // array padding
  EXPECT_EQ(decodeCode(flipped(b + 20, 0xFF)), Code::kChecksumMismatch);  // intervals
  EXPECT_EQ(decodeCode(flipped(g.size() - 2, 0xFF)), Code::kChecksumMismatch);
  std::string message;
  decodeCode(flipped(b + 20, 0xFF), &message);
  EXPECT_NE(message.find("corrupt"), std::string::npos) << message;
}

TEST(MapFile, PrefixRules) {
  Bytes longer = golden();
  longer.push_back(0);
  EXPECT_EQ(decodeCode(longer), Code::kTrailingBytes);
  EXPECT_EQ(decodeCode(Bytes{'H', 'W', '!'}), Code::kBadMagic);
  EXPECT_EQ(decodeCode(Bytes(100, 0)), Code::kBadMagic);
  EXPECT_EQ(decodeCode(Bytes{}), Code::kTruncated);
  Parts parts = goldenParts();
  parts.version = 3;
  std::string message;
  EXPECT_EQ(decodeCode(assemble(parts), &message), Code::kUnknownVersion);
  EXPECT_NE(message.find("update hwall"), std::string::npos) << message;
  // Version 2 is known: a version 1 header under it lacks the refinement key.
  parts.version = 2;
  EXPECT_EQ(decodeCode(assemble(parts), &message), Code::kHeaderMissingKey);
  EXPECT_NE(message.find("\"refinement\" is missing"), std::string::npos) << message;
  parts.version = 0;
  EXPECT_EQ(decodeCode(assemble(parts)), Code::kUnknownVersion);
  parts = goldenParts();
  parts.magic = "HWALLMAQ";
  EXPECT_EQ(decodeCode(assemble(parts)), Code::kBadMagic);
  parts = goldenParts();
  parts.override_header_length = true;
  parts.header_length = 1u << 31;
  EXPECT_EQ(decodeCode(assemble(parts)), Code::kSizeMismatch);
  Bytes tiny = {'H', 'W', 'A', 'L', 'L', 'M', 'A', 'P', 1, 0, 0, 0, 0, 0, 0, 0, 24, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(decodeCode(tiny), Code::kSizeMismatch);
}

TEST(MapFile, LayoutRules) {
  Parts parts = goldenParts();
  parts.header_pad = 0x20;
  EXPECT_EQ(decodeCode(assemble(parts)), Code::kBadPadding);
  parts = goldenParts();
  parts.array_pad = 1;
  EXPECT_EQ(decodeCode(assemble(parts)), Code::kBadPadding);
  parts = goldenParts();
  parts.intervals.push_back(4.0);
  parts.intervals.push_back(5.0);
  EXPECT_EQ(decodeCode(assemble(parts)), Code::kSizeMismatch);
  parts = goldenParts();
  parts.intervals.resize(parts.intervals.size() - 2);
  EXPECT_EQ(decodeCode(assemble(parts)), Code::kSizeMismatch);
  EXPECT_NO_THROW(decodeMapFile(assemble(goldenParts()), "reassembled"));
}

TEST(MapFile, HeaderJsonRules) {
  const auto raw = [](const std::string& from, const std::string& to) {
    return withRawHeader([&](std::string text) { return replaced(std::move(text), from, to); });
  };
  EXPECT_EQ(decodeCode(withRawHeader([](std::string) { return std::string("{not json"); })), Code::kHeaderNotJson);
  EXPECT_EQ(decodeCode(withRawHeader([](std::string t) { return "\xEF\xBB\xBF" + t; })), Code::kHeaderNotJson);
  EXPECT_EQ(decodeCode(withRawHeader([](std::string t) { return "/* c */" + t; })), Code::kHeaderNotJson);
  EXPECT_EQ(decodeCode(withRawHeader([](std::string t) { return t + " {}"; })), Code::kHeaderNotJson);
  std::string bad_utf8_message;
  EXPECT_EQ(decodeCode(raw("\"ipopt\"", "\"ip\xffpt\""), &bad_utf8_message), Code::kHeaderNotJson);
  EXPECT_EQ(bad_utf8_message.find('\xff'), std::string::npos) << "what() must stay valid UTF-8";
  EXPECT_NE(bad_utf8_message.find("\\xff"), std::string::npos) << bad_utf8_message;
  EXPECT_EQ(decodeCode(raw("\"ipopt\"", R"("\ud800")")), Code::kHeaderNotJson);
  std::string message;
  EXPECT_EQ(decodeCode(raw(R"({"big")", R"({"neg":1,"big")"), &message), Code::kHeaderNotJson);
  EXPECT_NE(message.find("twice"), std::string::npos) << message;
  EXPECT_EQ(decodeCode(raw("\"seed\":7", "\"seed\":NaN")), Code::kHeaderNotJson);
  EXPECT_EQ(decodeCode(raw("\"seed\":7", "\"seed\":" + std::string(65, '[') + std::string(65, ']'))),
            Code::kHeaderNotJson);
  EXPECT_EQ(decodeCode(withRawHeader([](std::string t) { return "[" + t + "]"; })), Code::kHeaderWrongType);
  EXPECT_EQ(decodeCode(raw(R"("yaw_samples_rad":[)", R"("yaw_samples_rad":[1e400,)")), Code::kNonFinite);
  EXPECT_EQ(decodeCode(raw("\"seed\":7", "\"seed\":-1e999")), Code::kNonFinite);
  EXPECT_EQ(decodeCode(raw("\"seed\":7", "\"seed\":1" + std::string(400, '0'))), Code::kNonFinite);
  // Valid but not canonical JSON is accepted.
  EXPECT_NO_THROW(decodeMapFile(withRawHeader([](std::string t) { return "\n " + t + " \t"; }), "ws"));
  EXPECT_NO_THROW(decodeMapFile(withHeader([](Json&) {}), "nlohmann dump"));
}

// JSON pointer-like paths of every header key, in schema order.
const std::vector<std::string> kSchemaPaths = {
    "/robot", "/robot/name", "/robot/tool", "/robot/urdf_sha256", "/robot/base_frame",
    "/robot/panel_frame", "/yaw_samples_rad", "/grid", "/grid/d", "/grid/d/origin_m",
    "/grid/d/spacing_m", "/grid/d/count", "/grid/z", "/grid/z/origin_m", "/grid/z/spacing_m",
    "/grid/z/count", "/roll_free", "/margins", "/margins/lookup_margin_m",
    "/margins/joint_limit_margin_rad", "/node_count", "/interval_count", "/build"};

Json wrongTypeFor(const std::string& path) {
  if (path == "/robot" || path == "/grid/d") return Json::array();
  if (path.rfind("/robot/", 0) == 0) return 1;
  if (path == "/yaw_samples_rad" || path == "/grid" || path == "/margins" || path == "/grid/z") return "x";
  if (path.size() > 6 && path.substr(path.size() - 6) == "/count") return 2.0;
  if (path == "/node_count") return 18.0;
  if (path == "/interval_count") return true;
  if (path == "/roll_free") return 0;
  if (path == "/build") return "{}";
  return "0.5";  // the float keys
}

TEST(MapFile, HeaderSchemaRules) {
  for (const std::string& path : kSchemaPaths) {
    const Json::json_pointer pointer(path);
    std::string dotted = path.substr(1);
    std::replace(dotted.begin(), dotted.end(), '/', '.');
    std::string message;
    EXPECT_EQ(decodeCode(withHeader([&](Json& h) { h[pointer.parent_pointer()].erase(pointer.back()); }), &message),
              Code::kHeaderMissingKey)
        << path;
    EXPECT_NE(message.find("\"" + dotted + "\" is missing"), std::string::npos) << message;
    EXPECT_EQ(decodeCode(withHeader([&](Json& h) { h[pointer] = wrongTypeFor(path); })), Code::kHeaderWrongType)
        << path;
  }
  EXPECT_EQ(decodeCode(withHeader([](Json& h) { h["yaw_samples_rad"][1] = "0"; })), Code::kHeaderWrongType);
  EXPECT_EQ(decodeCode(withHeader([](Json& h) { h["yaw_samples_rad"][1] = true; })), Code::kHeaderWrongType);
  EXPECT_EQ(decodeCode(withHeader([](Json& h) { h["created_utc"] = "2025-01-01T00:00:00Z"; })),
            Code::kHeaderUnknownKey);
  EXPECT_EQ(decodeCode(withHeader([](Json& h) { h["robot"]["colour"] = "orange"; })), Code::kHeaderUnknownKey);
  EXPECT_EQ(decodeCode(withHeader([](Json& h) { h["grid"]["d"]["unit"] = "m"; })), Code::kHeaderUnknownKey);
  EXPECT_NO_THROW(decodeMapFile(withHeader([](Json& h) { h["yaw_samples_rad"] = {-1, 0, 1}; }), "int yaw"));
}

struct HeaderCase {
  const char* name;
  std::function<void(Json&)> edit;
  Code code;
};

TEST(MapFile, HeaderValueAndCountRules) {
  const std::vector<HeaderCase> cases = {
      {"empty_name", [](Json& h) { h["robot"]["name"] = ""; }, Code::kBadValue},
      {"empty_panel_frame", [](Json& h) { h["robot"]["panel_frame"] = ""; }, Code::kBadValue},
      {"sha_short", [](Json& h) { h["robot"]["urdf_sha256"] = std::string(63, '0'); }, Code::kBadValue},
      {"negative_margin", [](Json& h) { h["margins"]["lookup_margin_m"] = -0.001; }, Code::kBadValue},
      {"yaw_empty", [](Json& h) { h["yaw_samples_rad"] = Json::array(); }, Code::kBadYawSamples},
      {"yaw_repeated", [](Json& h) { h["yaw_samples_rad"] = {-0.5, 0.1, 0.1}; }, Code::kBadYawSamples},
      {"yaw_minus_pi", [](Json& h) { h["yaw_samples_rad"] = {-kPi, 0.0, 0.1}; }, Code::kBadYawSamples},
      {"spacing_zero", [](Json& h) { h["grid"]["d"]["spacing_m"] = 0.0; }, Code::kBadGrid},
      {"spacing_negative", [](Json& h) { h["grid"]["z"]["spacing_m"] = -0.125; }, Code::kBadGrid},
      {"count_one", [](Json& h) { h["grid"]["d"]["count"] = 1; }, Code::kBadGrid},
      {"count_negative", [](Json& h) { h["grid"]["z"]["count"] = -3; }, Code::kBadGrid},
      {"count_huge", [](Json& h) { h["grid"]["z"]["count"] = std::int64_t{1} << 31; }, Code::kBadGrid},
      {"count_very_negative", [](Json& h) { h["grid"]["z"]["count"] = -(std::int64_t{1} << 31) - 1; },
       Code::kBadGrid},
      {"node_count_wrong", [](Json& h) { h["node_count"] = 17; }, Code::kCountMismatch},
      {"node_count_negative", [](Json& h) { h["node_count"] = -18; }, Code::kCountMismatch},
      {"interval_count_negative", [](Json& h) { h["interval_count"] = -1; }, Code::kCountMismatch},
      {"interval_count_too_big", [](Json& h) { h["interval_count"] = std::uint64_t{1} << 32; },
       Code::kCountMismatch},
      {"interval_count_off_by_one", [](Json& h) { h["interval_count"] = 8; }, Code::kSizeMismatch},
  };
  for (const HeaderCase& c : cases) {
    std::string message;
    EXPECT_EQ(decodeCode(withHeader(c.edit), &message), c.code) << c.name << ": " << message;
  }
}

TEST(MapFile, ArrayRules) {
  const auto withArrays = [](const std::function<void(Parts&)>& edit) {
    Parts parts = goldenParts();
    edit(parts);
    return assemble(parts);
  };
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.node_begin[0] = 1; })), Code::kBadNodeBegin);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.node_begin[4] = 1; })), Code::kBadNodeBegin);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.node_begin[18] = 6; })), Code::kBadNodeBegin);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.node_begin[18] = 8; })), Code::kBadNodeBegin);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.intervals[2] = kNaN; })), Code::kNonFinite);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.intervals[5] = kInf; })), Code::kNonFinite);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.intervals[0] = -kInf; })), Code::kNonFinite);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.intervals[8] = 3e-7; })), Code::kInvertedInterval);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.intervals[5] = 0.1; })), Code::kUnsortedIntervals);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) { p.intervals[5] = 0.2; })), Code::kUnsortedIntervals);
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) {
              std::swap(p.intervals[4], p.intervals[6]);
              std::swap(p.intervals[5], p.intervals[7]);
            })),
            Code::kUnsortedIntervals);
  // The first bad interval decides: interval 0 inverted before interval 1's NaN.
  EXPECT_EQ(decodeCode(withArrays([](Parts& p) {
              p.intervals[0] = 9.0;
              p.intervals[2] = kNaN;
            })),
            Code::kInvertedInterval);
  // A single point [a, a] is a valid interval.
  EXPECT_NO_THROW(decodeMapFile(withArrays([](Parts& p) { p.intervals[8] = p.intervals[9] = 2e-7; }), "point"));
}

TEST(MapFile, MissingFileAndDirectory) {
  TempDir dir;
  std::string message;
  const std::string missing = dir.file("nope.hwmap");
  EXPECT_EQ(errorCode([&] { readMapFile(missing); }, &message), Code::kFileNotFound);
  EXPECT_NE(message.find(missing), std::string::npos) << message;
  try {
    readMapFile(missing);
  } catch (const MapFileError& error) {
    EXPECT_EQ(error.path(), missing);
    const std::runtime_error& base = error;  // usable as a std::runtime_error
    EXPECT_NE(std::string(base.what()).find("no such file"), std::string::npos);
  }
  EXPECT_EQ(errorCode([&] { readMapFile(dir.file("")); }), Code::kIoError);
  writeBytes(dir.file("cut.hwmap"), Bytes(golden().begin(), golden().begin() + 500));
  EXPECT_EQ(errorCode([&] { readMapFile(dir.file("cut.hwmap")); }, &message), Code::kTruncated);
  EXPECT_NE(message.find(dir.file("cut.hwmap")), std::string::npos) << message;
  EXPECT_NE(message.find("500 bytes"), std::string::npos) << message;
}

TEST(MapFile, ErrorCodeNamesAreDistinctSnakeCase) {
  std::set<std::string> names;
  for (int c = static_cast<int>(Code::kFileNotFound); c <= static_cast<int>(Code::kWriteFailed); ++c) {
    const std::string name = hwall::map::toString(static_cast<Code>(c));
    EXPECT_TRUE(names.insert(name).second) << name;
    EXPECT_EQ(name.find_first_not_of("abcdefghijklmnopqrstuvwxyz_"), std::string::npos) << name;
  }
  EXPECT_EQ(names.size(), 23u);
  EXPECT_STREQ(hwall::map::toString(Code::kChecksumMismatch), "checksum_mismatch");
}

// ---- atomic writes -----------------------------------------------------------------

TEST(MapFile, InvalidMapLeavesTheTargetUntouched) {
  TempDir dir;
  const std::string target = dir.file("map.hwmap");
  writeMapFile(target, goldenMap());
  MapData bad = goldenMap();
  bad.intervals_m[3] = kNaN;
  std::string message;
  EXPECT_EQ(errorCode([&] { writeMapFile(target, bad); }, &message), Code::kNonFinite);
  EXPECT_NE(message.find("nothing was written"), std::string::npos) << message;
  EXPECT_EQ(readBytes(target), golden());
  EXPECT_EQ(dir.listing(), std::set<std::string>{"map.hwmap"});
}

TEST(MapFile, FailedRenameLeavesNoTemporary) {
  TempDir dir;
  // The target is a non-empty directory: the temporary file is written, the rename fails.
  const std::string target = dir.file("map.hwmap");
  fs::create_directory(target);
  writeBytes(target + "/keep", Bytes{1, 2, 3});
  std::string message;
  EXPECT_EQ(errorCode([&] { writeMapFile(target, goldenMap()); }, &message), Code::kWriteFailed);
  EXPECT_NE(message.find(target), std::string::npos) << message;
  EXPECT_EQ(dir.listing(), std::set<std::string>{"map.hwmap"});
  EXPECT_EQ(readBytes(target + "/keep"), (Bytes{1, 2, 3}));
}

TEST(MapFile, UnwritableDirectoryFailsCleanly) {
  TempDir dir;
  writeBytes(dir.file("file"), Bytes{7});
  EXPECT_EQ(errorCode([&] { writeMapFile(dir.file("file") + "/map.hwmap", goldenMap()); }), Code::kWriteFailed);
  EXPECT_EQ(errorCode([&] { writeMapFile(dir.file("no/such/dir/map.hwmap"), goldenMap()); }), Code::kWriteFailed);
  EXPECT_EQ(dir.listing(), std::set<std::string>{"file"});
}

TEST(MapFile, ReplacedFileKeepsItsModeAndNewFileFollowsTheUmask) {
  TempDir dir;
  const std::string target = dir.file("map.hwmap");
  writeMapFile(target, goldenMap());
  const mode_t umask_now = ::umask(022);
  ::umask(umask_now);
  struct stat info {};
  ASSERT_EQ(::stat(target.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0666 & ~umask_now);
  ASSERT_EQ(::chmod(target.c_str(), 0600), 0);
  writeMapFile(target, goldenMap());
  ASSERT_EQ(::stat(target.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
}

}  // namespace

// ---- format version 2: the refinement section ----------------------------------------------

// The golden map with cells 1 and 5 (of 3 yaws x 1 x 2 = 6) refined 2 x 2: 5 sub-lines each.
MapData refinedGoldenMap() {
  MapData map = goldenMap();
  map.build_settings_json = hwall::map::canonicalMapJson(map.build_settings_json);  // as read back
  map.format_version = hwall::map::kMapFormatVersionRefined;
  map.refinement.subdivisions = 2;
  map.refinement.cells = {1, 5};
  const std::vector<std::vector<std::pair<double, double>>> lines = {
      {{-0.4, 0.4}}, {}, {{-1.0, -0.5}, {0.25, 0.75}}, {{0.0, 0.0}}, {},
      {}, {{-2.0, 2.5}}, {}, {{1e-3, 2e-3}}, {{-0.1, 0.1}}};
  map.refinement.line_begin.push_back(0);
  for (const auto& line : lines) {
    for (const auto& [lo, hi] : line) {
      map.refinement.intervals_m.push_back(lo);
      map.refinement.intervals_m.push_back(hi);
    }
    map.refinement.line_begin.push_back(static_cast<std::uint32_t>(map.refinement.intervals_m.size() / 2));
  }
  return map;
}

TEST(MapFile, SubLineSlotsSkipTheFourCorners) {
  using hwall::map::MapRefinement;
  for (std::int32_t r = 2; r <= 6; ++r) {
    std::int32_t expected = 0;
    for (std::int32_t a = 0; a <= r; ++a) {
      for (std::int32_t b = 0; b <= r; ++b) {
        const bool corner = (a == 0 || a == r) && (b == 0 || b == r);
        EXPECT_EQ(MapRefinement::subLineSlot(a, b, r), corner ? -1 : expected) << r << " " << a << " " << b;
        if (!corner) ++expected;
      }
    }
    MapRefinement ref;
    ref.subdivisions = r;
    EXPECT_EQ(static_cast<std::int32_t>(ref.linesPerCell()), expected);
  }
}

TEST(MapFile, RefinedMapRoundTripsAsVersion2AndAMapWithoutStaysVersion1) {
  const MapData map = refinedGoldenMap();
  const Bytes bytes = encodeMapFile(map);
  EXPECT_EQ(bytes[8], 2);
  const MapData back = decodeMapFile(bytes, "refined");
  expectSameMap(back, map);
  EXPECT_EQ(encodeMapFile(back), bytes);
  // The base part is the golden map's; without the section the bytes are the golden file's.
  MapData base = back;
  base.refinement = hwall::map::MapRefinement{};
  base.format_version = hwall::map::kMapFormatVersion;
  EXPECT_EQ(encodeMapFile(base), golden());
  // Every truncation and every single byte flip of a version 2 file is refused.
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const Bytes cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_NE(errorCode([&] { decodeMapFile(cut, "cut"); }), Code::kWriteFailed) << n;
    Bytes flipped = bytes;
    flipped[n] ^= 0x10;
    EXPECT_NE(errorCode([&] { decodeMapFile(flipped, "flip"); }), Code::kWriteFailed) << n;
  }
}

TEST(MapFile, RefinementRules) {
  const std::vector<DataCase> cases = {
      {"v1_with_refinement", [](MapData& m) { m.format_version = 1; }, Code::kUnknownVersion},
      {"v2_without", [](MapData& m) { m.refinement = hwall::map::MapRefinement{}; }, Code::kUnknownVersion},
      {"subdivisions_1", [](MapData& m) { m.refinement.subdivisions = 1; }, Code::kBadRefinement},
      {"subdivisions_17", [](MapData& m) { m.refinement.subdivisions = 17; }, Code::kBadRefinement},
      {"cells_unsorted", [](MapData& m) { m.refinement.cells = {5, 1}; }, Code::kBadRefinement},
      {"cells_repeated", [](MapData& m) { m.refinement.cells = {1, 1}; }, Code::kBadRefinement},
      {"cell_beyond", [](MapData& m) { m.refinement.cells = {1, 6}; }, Code::kBadRefinement},
      {"line_begin_short", [](MapData& m) { m.refinement.line_begin.pop_back(); }, Code::kBadRefinement},
      {"line_begin_decreasing", [](MapData& m) { m.refinement.line_begin[2] = 0; }, Code::kBadRefinement},
      {"line_begin_end", [](MapData& m) { m.refinement.line_begin.back() += 1; }, Code::kBadRefinement},
      {"odd_intervals", [](MapData& m) { m.refinement.intervals_m.push_back(1.0); }, Code::kBadRefinement},
      {"inverted", [](MapData& m) { m.refinement.intervals_m[0] = 0.5; }, Code::kInvertedInterval},
      {"nan", [](MapData& m) { m.refinement.intervals_m[1] = kNaN; }, Code::kNonFinite},
      {"touching", [](MapData& m) { m.refinement.intervals_m[3] = 0.25; }, Code::kUnsortedIntervals},
  };
  for (const DataCase& c : cases) {
    MapData map = refinedGoldenMap();
    c.mutate(map);
    std::string message;
    EXPECT_EQ(errorCode([&] { validateMapData(map); }, &message), c.code) << c.name << ": " << message;
    EXPECT_EQ(errorCode([&] { encodeMapFile(map); }), c.code) << c.name;
  }
  // A sub-line's error names the refined cell and the sub-node.
  MapData map = refinedGoldenMap();
  map.refinement.intervals_m[0] = 0.5;
  std::string message;
  errorCode([&] { validateMapData(map); }, &message);
  EXPECT_NE(message.find("refined cell (i, j, k) = (0, 0, 1) sub-line (a, b) = (0, 1)"), std::string::npos) << message;
}
