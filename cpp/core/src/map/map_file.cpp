// .hwmap reader, writer and validation (docs/map_format.md), the format's one
// implementation (Python calls it through hwall_py._core). The order of the checks in
// decodeImpl() and validate*() is the documented order.
#include "hwall/map/map_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

namespace hwall::map {

const char* toString(MapFileErrorCode code) {
  switch (code) {
    case MapFileErrorCode::kFileNotFound: return "file_not_found";
    case MapFileErrorCode::kIoError: return "io_error";
    case MapFileErrorCode::kTruncated: return "truncated";
    case MapFileErrorCode::kTrailingBytes: return "trailing_bytes";
    case MapFileErrorCode::kBadMagic: return "bad_magic";
    case MapFileErrorCode::kUnknownVersion: return "unknown_version";
    case MapFileErrorCode::kChecksumMismatch: return "checksum_mismatch";
    case MapFileErrorCode::kHeaderNotJson: return "header_not_json";
    case MapFileErrorCode::kHeaderMissingKey: return "header_missing_key";
    case MapFileErrorCode::kHeaderUnknownKey: return "header_unknown_key";
    case MapFileErrorCode::kHeaderWrongType: return "header_wrong_type";
    case MapFileErrorCode::kNonFinite: return "non_finite";
    case MapFileErrorCode::kBadValue: return "bad_value";
    case MapFileErrorCode::kBadYawSamples: return "bad_yaw_samples";
    case MapFileErrorCode::kBadGrid: return "bad_grid";
    case MapFileErrorCode::kCountMismatch: return "count_mismatch";
    case MapFileErrorCode::kSizeMismatch: return "size_mismatch";
    case MapFileErrorCode::kBadPadding: return "bad_padding";
    case MapFileErrorCode::kBadNodeBegin: return "bad_node_begin";
    case MapFileErrorCode::kInvertedInterval: return "inverted_interval";
    case MapFileErrorCode::kUnsortedIntervals: return "unsorted_intervals";
    case MapFileErrorCode::kBadRefinement: return "bad_refinement";
    case MapFileErrorCode::kWriteFailed: return "write_failed";
  }
  return "unknown_error_code";
}

namespace {
bool decodeUtf8(const std::string& s, std::size_t& pos, std::uint32_t& code_point);

// Messages quote file contents and paths, which may be any bytes; what() stays valid UTF-8
// (for logs, ROS and Python) by writing each ill-formed byte as \xNN.
std::string printableUtf8(const std::string& text) {
  std::string out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t start = pos;
    std::uint32_t code_point;
    if (decodeUtf8(text, pos, code_point)) {
      out.append(text, start, pos - start);
    } else {
      char buffer[16];
      const auto byte = static_cast<unsigned>(static_cast<unsigned char>(text[start]));
      std::snprintf(buffer, sizeof(buffer), "\\x%02x", byte);
      out += buffer;
      pos = start + 1;
    }
  }
  return out;
}
}  // namespace

MapFileError::MapFileError(MapFileErrorCode code, std::string path, const std::string& message)
    : std::runtime_error(printableUtf8(message)), code_(code), path_(std::move(path)) {}

namespace {

using Json = nlohmann::json;
using Code = MapFileErrorCode;

constexpr char kMagic[8] = {'H', 'W', 'A', 'L', 'L', 'M', 'A', 'P'};
constexpr std::size_t kPrefixBytes = 24;  // magic, version, header length, file length
constexpr std::size_t kTrailerBytes = 4;  // CRC-32
constexpr int kMaxJsonNesting = 64;       // arrays/objects; the schema needs 3
// The double nearest to pi is just below pi, so (-pi, pi] in doubles is (-kPi, kPi].
constexpr double kPi = 3.14159265358979323846;

// Who is being checked, for messages: "map file '/a/b.hwmap'", "map data", ...
struct Context {
  std::string path;     // file concerned, may be empty
  std::string subject;  // first words of every message
  std::string fix;      // what to do about content errors: rebuild the map / fix the code
};

[[noreturn]] void fail(Code code, const Context& context, const std::string& problem) {
  throw MapFileError(code, context.path, context.subject + ": " + problem);
}

// ---- numbers ----------------------------------------------------------------------------

// Shortest round-trip decimal, laid out exactly like Python's repr(float) (fixed notation
// for exponents -4 .. 15, else d.ddde+XX): the canonical number form of the header. The
// first writers were Python's, so every map written so far, shipped ones included, holds
// numbers in this form; keeping it keeps a read/re-write of those files byte-identical.
// (std::to_chars' own shortest form and nlohmann's dump differ, e.g. "100" and "1e+15".)
// Finite input only.
std::string formatDouble(double x) {
  if (x == 0.0) return std::signbit(x) ? "-0.0" : "0.0";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), x, std::chars_format::scientific);
  const std::string text(buffer, result.ptr);  // e.g. "-1.2345e+02", "5e-324"
  std::size_t pos = 0;
  std::string sign;
  if (text[pos] == '-') {
    sign = "-";
    ++pos;
  }
  const std::size_t e_pos = text.find('e');
  std::string digits;
  for (std::size_t q = pos; q < e_pos; ++q) {
    if (text[q] != '.') digits.push_back(text[q]);
  }
  const int exponent = std::stoi(text.substr(e_pos + 1));  // x = d.ddd * 10^exponent
  std::string out = sign;
  if (exponent < -4 || exponent >= 16) {
    out += digits[0];
    if (digits.size() > 1) out += "." + digits.substr(1);
    const int magnitude = std::abs(exponent);
    out += exponent < 0 ? "e-" : "e+";
    if (magnitude < 10) out += "0";
    out += std::to_string(magnitude);
  } else if (exponent >= 0) {
    const std::size_t integer_digits = static_cast<std::size_t>(exponent) + 1;
    if (digits.size() <= integer_digits) {
      out += digits + std::string(integer_digits - digits.size(), '0') + ".0";
    } else {
      out += digits.substr(0, integer_digits) + "." + digits.substr(integer_digits);
    }
  } else {
    out += "0." + std::string(static_cast<std::size_t>(-exponent - 1), '0') + digits;
  }
  return out;
}

// A number for a message: exact, and says nan/inf instead of failing.
std::string num(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return formatDouble(x);
}

std::string hex32(std::uint32_t value) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "0x%08x", value);
  return buffer;
}

// ---- little-endian bytes ------------------------------------------------------------------

std::uint32_t getU32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

std::uint64_t getU64(const std::uint8_t* p) {
  return static_cast<std::uint64_t>(getU32(p)) | (static_cast<std::uint64_t>(getU32(p + 4)) << 32);
}

double getF64(const std::uint8_t* p) {
  const std::uint64_t bits = getU64(p);
  double value;
  std::memcpy(&value, &bits, sizeof(value));
  return value;
}

void putU32(std::vector<std::uint8_t>& out, std::uint32_t value) {
  for (int b = 0; b < 4; ++b) out.push_back(static_cast<std::uint8_t>(value >> (8 * b)));
}

void putU64(std::vector<std::uint8_t>& out, std::uint64_t value) {
  for (int b = 0; b < 8; ++b) out.push_back(static_cast<std::uint8_t>(value >> (8 * b)));
}

void putF64(std::vector<std::uint8_t>& out, double value) {
  std::uint64_t bits;
  std::memcpy(&bits, &value, sizeof(bits));
  putU64(out, bits);
}

std::uint64_t align8(std::uint64_t n) { return (n + 7u) & ~static_cast<std::uint64_t>(7u); }

std::uint32_t crc32Of(const std::uint8_t* data, std::size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (size > 0) {
    const std::size_t chunk = std::min<std::size_t>(size, 1u << 30);  // zlib takes uInt
    crc = crc32(crc, data, static_cast<uInt>(chunk));
    data += chunk;
    size -= chunk;
  }
  return static_cast<std::uint32_t>(crc);
}

// ---- strings and JSON ---------------------------------------------------------------------

// Decodes one UTF-8 scalar value at s[pos]; false on ill-formed input (overlong forms,
// surrogates, > U+10FFFF, truncated sequences).
bool decodeUtf8(const std::string& s, std::size_t& pos, std::uint32_t& code_point) {
  const auto byte = [&](std::size_t q) { return static_cast<std::uint8_t>(s[q]); };
  const std::uint8_t b0 = byte(pos);
  std::size_t length;
  std::uint32_t minimum;
  if (b0 < 0x80) {
    code_point = b0;
    pos += 1;
    return true;
  } else if ((b0 & 0xE0) == 0xC0) {
    length = 2, code_point = b0 & 0x1F, minimum = 0x80;
  } else if ((b0 & 0xF0) == 0xE0) {
    length = 3, code_point = b0 & 0x0F, minimum = 0x800;
  } else if ((b0 & 0xF8) == 0xF0) {
    length = 4, code_point = b0 & 0x07, minimum = 0x10000;
  } else {
    return false;
  }
  if (pos + length > s.size()) return false;
  for (std::size_t q = 1; q < length; ++q) {
    const std::uint8_t b = byte(pos + q);
    if ((b & 0xC0) != 0x80) return false;
    code_point = (code_point << 6) | (b & 0x3F);
  }
  if (code_point < minimum || code_point > 0x10FFFF ||
      (code_point >= 0xD800 && code_point <= 0xDFFF)) {
    return false;
  }
  pos += length;
  return true;
}

bool isValidUtf8(const std::string& s) {
  std::size_t pos = 0;
  std::uint32_t code_point;
  while (pos < s.size()) {
    if (!decodeUtf8(s, pos, code_point)) return false;
  }
  return true;
}

// A JSON string in the canonical form's escaping, that of Python's json.dumps(...,
// ensure_ascii=True), which wrote the first maps: the header is pure ASCII. nlohmann's dump
// with ensure_ascii escapes the same characters (", \\, control characters, and everything
// from U+007F up, astral ones as surrogate pairs) the same way (\b \f \n \r \t, else
// lowercase \uXXXX). The string is valid UTF-8 (validated before).
void appendJsonString(const std::string& s, std::string& out) {
  out += Json(s).dump(-1, ' ', /*ensure_ascii=*/true);
}

// Canonical JSON, identical to Python's json.dumps(value, sort_keys=True,
// separators=(",", ":"), ensure_ascii=True, allow_nan=False). nlohmann's object_t is a
// std::map, i.e. keys in byte order, which for UTF-8 is code-point order (Python's order).
void appendCanonicalJson(const Json& value, std::string& out) {
  switch (value.type()) {
    case Json::value_t::null: out += "null"; break;
    case Json::value_t::boolean: out += value.get<bool>() ? "true" : "false"; break;
    case Json::value_t::number_integer: out += std::to_string(value.get<std::int64_t>()); break;
    case Json::value_t::number_unsigned: out += std::to_string(value.get<std::uint64_t>()); break;
    case Json::value_t::number_float: {
      const double x = value.get<double>();
      if (!std::isfinite(x)) throw std::invalid_argument("non-finite number");  // validated before
      out += formatDouble(x);
      break;
    }
    case Json::value_t::string: appendJsonString(value.get_ref<const std::string&>(), out); break;
    case Json::value_t::array: {
      out += '[';
      bool first = true;
      for (const auto& element : value) {
        if (!first) out += ',';
        first = false;
        appendCanonicalJson(element, out);
      }
      out += ']';
      break;
    }
    case Json::value_t::object: {
      out += '{';
      bool first = true;
      for (const auto& item : value.items()) {
        if (!first) out += ',';
        first = false;
        appendJsonString(item.key(), out);
        out += ':';
        appendCanonicalJson(item.value(), out);
      }
      out += '}';
      break;
    }
    case Json::value_t::binary:
    case Json::value_t::discarded:
      throw std::invalid_argument("JSON value of a kind JSON text cannot hold");
  }
}

std::string canonicalJson(const Json& value) {
  std::string out;
  appendCanonicalJson(value, out);
  return out;
}

// Strict parse: UTF-8, no comments, no duplicate keys, nesting <= kMaxJsonNesting.
// A number too large for a double is reported as non-finite (Python reads it as inf).
Json parseJsonStrict(const std::string& text, const Context& context, const std::string& what,
                     const std::string& fix) {
  std::vector<std::set<std::string>> open_objects;
  int nesting = 0;
  std::string problem;  // first structural problem the callback saw
  const Json::parser_callback_t callback = [&](int /*depth*/, Json::parse_event_t event,
                                                Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        open_objects.emplace_back();
        if (++nesting > kMaxJsonNesting && problem.empty()) {
          problem = "it nests deeper than " + std::to_string(kMaxJsonNesting) + " levels";
        }
        break;
      case Json::parse_event_t::array_start:
        if (++nesting > kMaxJsonNesting && problem.empty()) {
          problem = "it nests deeper than " + std::to_string(kMaxJsonNesting) + " levels";
        }
        break;
      case Json::parse_event_t::object_end:
        open_objects.pop_back();
        --nesting;
        break;
      case Json::parse_event_t::array_end: --nesting; break;
      case Json::parse_event_t::key:
        if (!open_objects.back().insert(parsed.get<std::string>()).second && problem.empty()) {
          problem = "key \"" + parsed.get<std::string>() + "\" appears twice in one object";
        }
        break;
      case Json::parse_event_t::value: break;
    }
    return true;
  };
  // nlohmann skips a UTF-8 byte-order mark; JSON text must not start with one (RFC 8259), and
  // Python refuses it.
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) {
    fail(Code::kHeaderNotJson, context, what + " is not valid JSON (it starts with a byte-order mark); " + fix);
  }
  Json value;
  try {
    value = Json::parse(text, callback, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::out_of_range& error) {
    fail(Code::kNonFinite, context,
         what + " holds a number too large for a double (" + error.what() + "); " + fix);
  } catch (const Json::exception& error) {
    fail(Code::kHeaderNotJson, context, what + " is not valid JSON (" + error.what() + "); " + fix);
  }
  if (!problem.empty()) {
    fail(Code::kHeaderNotJson, context, what + " is not acceptable JSON: " + problem + "; " + fix);
  }
  return value;
}

// ---- header schema ------------------------------------------------------------------------

enum class Kind { kObject, kString, kBoolean, kNumber, kInteger, kNumberArray, kAnyObject };

struct Field {
  const char* key;
  Kind kind;
  std::vector<Field> children;  // for kObject
};

const std::vector<Field>& headerSchema(std::uint32_t version) {
  static const std::vector<Field> grid = {
      {"origin_m", Kind::kNumber, {}}, {"spacing_m", Kind::kNumber, {}}, {"count", Kind::kInteger, {}}};
  static const std::vector<Field> schema = {
      {"robot",
       Kind::kObject,
       {{"name", Kind::kString, {}},
        {"tool", Kind::kString, {}},
        {"urdf_sha256", Kind::kString, {}},
        {"base_frame", Kind::kString, {}},
        {"panel_frame", Kind::kString, {}}}},
      {"yaw_samples_rad", Kind::kNumberArray, {}},
      {"grid", Kind::kObject, {{"d", Kind::kObject, grid}, {"z", Kind::kObject, grid}}},
      {"roll_free", Kind::kBoolean, {}},
      {"margins",
       Kind::kObject,
       {{"lookup_margin_m", Kind::kNumber, {}}, {"joint_limit_margin_rad", Kind::kNumber, {}}}},
      {"node_count", Kind::kInteger, {}},
      {"interval_count", Kind::kInteger, {}},
      {"build", Kind::kAnyObject, {}},
  };
  // Version 2: the same keys plus "refinement" (after interval_count, as in the table).
  static const std::vector<Field> schema_refined = [] {
    std::vector<Field> fields = schema;
    const Field refinement = {"refinement",
                              Kind::kObject,
                              {{"subdivisions", Kind::kInteger, {}},
                               {"cell_count", Kind::kInteger, {}},
                               {"interval_count", Kind::kInteger, {}}}};
    fields.insert(fields.end() - 1, refinement);
    return fields;
  }();
  return version == kMapFormatVersionRefined ? schema_refined : schema;
}

const char* kindName(Kind kind) {
  switch (kind) {
    case Kind::kObject:
    case Kind::kAnyObject: return "an object";
    case Kind::kString: return "a string";
    case Kind::kBoolean: return "true or false";
    case Kind::kNumber: return "a number";
    case Kind::kInteger: return "an integer";
    case Kind::kNumberArray: return "an array of numbers";
  }
  return "?";
}

const char* jsonTypeName(const Json& value) {
  if (value.is_number_float()) return "a non-integer number";
  if (value.is_number()) return "an integer";
  if (value.is_boolean()) return "a boolean";
  if (value.is_string()) return "a string";
  if (value.is_array()) return "an array";
  if (value.is_object()) return "an object";
  return "null";
}

bool hasKind(const Json& value, Kind kind) {
  switch (kind) {
    case Kind::kObject:
    case Kind::kAnyObject: return value.is_object();
    case Kind::kString: return value.is_string();
    case Kind::kBoolean: return value.is_boolean();
    case Kind::kNumber: return value.is_number();
    case Kind::kInteger: return value.is_number_integer();  // signed or unsigned, not float
    case Kind::kNumberArray: return value.is_array();
  }
  return false;
}

// Keys in schema order: missing, then wrong type (recursing), then unknown keys.
void checkSchema(const Json& object, const std::vector<Field>& fields, const std::string& prefix,
                 const Context& context, std::uint32_t version) {
  for (const Field& field : fields) {
    const std::string name = prefix + field.key;
    const auto it = object.find(field.key);
    if (it == object.end()) {
      fail(Code::kHeaderMissingKey, context, "header key \"" + name + "\" is missing; " + context.fix);
    }
    if (!hasKind(*it, field.kind)) {
      fail(Code::kHeaderWrongType, context,
           "header key \"" + name + "\" must be " + kindName(field.kind) + ", not " +
               jsonTypeName(*it) + "; " + context.fix);
    }
    if (field.kind == Kind::kNumberArray) {
      for (std::size_t q = 0; q < it->size(); ++q) {
        if (!(*it)[q].is_number()) {
          fail(Code::kHeaderWrongType, context,
               "header key \"" + name + "[" + std::to_string(q) + "]\" must be a number, not " +
                   jsonTypeName((*it)[q]) + "; " + context.fix);
        }
      }
    }
    if (field.kind == Kind::kObject) checkSchema(*it, field.children, name + ".", context, version);
  }
  for (const auto& item : object.items()) {
    const bool known = std::any_of(fields.begin(), fields.end(),
                                   [&](const Field& field) { return item.key() == field.key; });
    if (!known) {
      fail(Code::kHeaderUnknownKey, context,
           "header key \"" + prefix + item.key() +
               "\" is not part of format version " + std::to_string(version) +
               " (a typo, or a file from another writer); " +
               context.fix);
    }
  }
}

// Every number anywhere in a parsed JSON value must be finite (only a float can be not).
bool findNonFinite(const Json& value, std::string& where, const std::string& here) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) {
    where = here;
    return true;
  }
  if (value.is_array()) {
    for (std::size_t q = 0; q < value.size(); ++q) {
      if (findNonFinite(value[q], where, here + "[" + std::to_string(q) + "]")) return true;
    }
  }
  if (value.is_object()) {
    for (const auto& item : value.items()) {
      if (findNonFinite(item.value(), where, here + "." + item.key())) return true;
    }
  }
  return false;
}

// ---- validation ---------------------------------------------------------------------------

void checkName(const std::string& value, const std::string& name, const Context& context) {
  if (value.empty()) {
    fail(Code::kBadValue, context, name + " is empty; " + context.fix);
  }
  if (!isValidUtf8(value)) {
    fail(Code::kBadValue, context, name + " is not valid UTF-8; " + context.fix);
  }
}

void checkGrid(const Grid1D& grid, const std::string& name, const Context& context) {
  if (!std::isfinite(grid.origin_m) || !std::isfinite(grid.spacing_m)) {
    fail(Code::kNonFinite, context,
         name + " grid has origin_m = " + num(grid.origin_m) + ", spacing_m = " + num(grid.spacing_m) +
             "; both must be finite; " + context.fix);
  }
  if (!(grid.spacing_m > 0.0)) {
    fail(Code::kBadGrid, context,
         name + " grid spacing_m = " + num(grid.spacing_m) + " m; it must be > 0; " + context.fix);
  }
  if (grid.count < 2) {
    fail(Code::kBadGrid, context,
         name + " grid count = " + std::to_string(grid.count) +
             "; it must be >= 2 (a lookup interpolates between nodes); " + context.fix);
  }
  if (!std::isfinite(grid.last())) {
    fail(Code::kBadGrid, context,
         name + " grid's last node origin_m + spacing_m * (count - 1) is not finite; " + context.fix);
  }
}

// The parts of a MapData that live in the file's header.
void validateHeaderFields(const MapData& data, const Context& context) {
  if (data.format_version != kMapFormatVersion && data.format_version != kMapFormatVersionRefined) {
    fail(Code::kUnknownVersion, context,
         "format_version is " + std::to_string(data.format_version) + "; this code knows versions " +
             std::to_string(kMapFormatVersion) + " and " + std::to_string(kMapFormatVersionRefined) +
             " only (set format_version to hwall::map::kMapFormatVersion, or "
             "kMapFormatVersionRefined for a map with refinement; in Python "
             "hwall_py.maps.FORMAT_VERSION / FORMAT_VERSION_REFINED)");
  }
  const bool refined_version = data.format_version == kMapFormatVersionRefined;
  if (refined_version == data.refinement.empty()) {
    fail(Code::kUnknownVersion, context,
         refined_version
             ? std::string("format_version is 2 but the map has no refinement; a map without "
                           "refinement is version 1 (set format_version to kMapFormatVersion)")
             : std::string("format_version is 1 but the map has a refinement section; a refined map "
                           "is version 2 (set format_version to kMapFormatVersionRefined)"));
  }
  if (refined_version && (data.refinement.subdivisions < 2 ||
                          data.refinement.subdivisions > MapRefinement::kMaxSubdivisions)) {
    fail(Code::kBadRefinement, context,
         "refinement subdivisions is " + std::to_string(data.refinement.subdivisions) +
             "; it must be 2 .. " + std::to_string(MapRefinement::kMaxSubdivisions) + "; " + context.fix);
  }
  checkName(data.robot.robot_name, "robot.name", context);
  checkName(data.robot.tool_name, "robot.tool", context);
  checkName(data.robot.urdf_sha256, "robot.urdf_sha256", context);
  const std::string& sha = data.robot.urdf_sha256;
  if (sha.size() != 64 || !std::all_of(sha.begin(), sha.end(), [](char c) {
        return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
      })) {
    fail(Code::kBadValue, context,
         "robot.urdf_sha256 \"" + sha +
             "\" is not 64 lowercase hex digits (the SHA-256 of the URDF text; 64 zeros for a "
             "map not built from a URDF); " + context.fix);
  }
  checkName(data.robot.base_frame, "robot.base_frame", context);
  checkName(data.robot.panel_frame, "robot.panel_frame", context);

  const std::vector<double>& yaw = data.yaw_samples_rad;
  if (yaw.empty()) {
    fail(Code::kBadYawSamples, context,
         "yaw_samples_rad is empty; a map needs at least one orientation; " + context.fix);
  }
  for (std::size_t i = 0; i < yaw.size(); ++i) {
    if (!std::isfinite(yaw[i])) {
      fail(Code::kNonFinite, context,
           "yaw_samples_rad[" + std::to_string(i) + "] = " + num(yaw[i]) + "; " + context.fix);
    }
  }
  for (std::size_t i = 0; i < yaw.size(); ++i) {
    if (!(yaw[i] > -kPi && yaw[i] <= kPi)) {
      fail(Code::kBadYawSamples, context,
           "yaw_samples_rad[" + std::to_string(i) + "] = " + num(yaw[i]) +
               " rad is outside (-pi, pi]; wrap it into (-pi, pi]; " + context.fix);
    }
    if (i > 0 && !(yaw[i] > yaw[i - 1])) {
      fail(Code::kBadYawSamples, context,
           "yaw_samples_rad[" + std::to_string(i) + "] = " + num(yaw[i]) + " is not greater than [" +
               std::to_string(i - 1) + "] = " + num(yaw[i - 1]) +
               "; the samples must be strictly increasing; " + context.fix);
    }
  }
  checkGrid(data.d_grid, "d", context);
  checkGrid(data.z_grid, "z", context);

  const std::pair<double, const char*> margins[] = {
      {data.lookup_margin_m, "margins.lookup_margin_m"},
      {data.joint_limit_margin_rad, "margins.joint_limit_margin_rad"}};
  for (const auto& [value, name] : margins) {
    if (!std::isfinite(value)) {
      fail(Code::kNonFinite, context, std::string(name) + " = " + num(value) + "; " + context.fix);
    }
    if (value < 0.0) {
      fail(Code::kBadValue, context,
           std::string(name) + " = " + num(value) + "; a margin must be >= 0; " + context.fix);
    }
  }

  const Json build = parseJsonStrict(data.build_settings_json, context, "build_settings_json",
                                     context.fix);
  if (!build.is_object()) {
    fail(Code::kHeaderWrongType, context,
         std::string("build_settings_json must be a JSON object (\"{}\" if there is nothing to "
                     "record), not ") + jsonTypeName(build) + "; " + context.fix);
  }
  std::string where;
  if (findNonFinite(build, where, "build")) {
    fail(Code::kNonFinite, context, where + " is not a finite number; " + context.fix);
  }
}

// Number of nodes of the grids, or false if it does not fit in 64 bits.
bool nodeCount(const MapData& data, std::uint64_t& count) {
  const std::uint64_t factors[] = {static_cast<std::uint64_t>(data.yaw_samples_rad.size()),
                                   static_cast<std::uint64_t>(data.d_grid.count),
                                   static_cast<std::uint64_t>(data.z_grid.count)};
  count = 1;
  for (const std::uint64_t factor : factors) {
    if (factor != 0 && count > std::numeric_limits<std::uint64_t>::max() / factor) return false;
    count *= factor;
  }
  return true;
}

std::string describeNode(const MapData& data, std::size_t node) {
  const std::size_t nz = static_cast<std::size_t>(data.z_grid.count);
  const std::size_t nd = static_cast<std::size_t>(data.d_grid.count);
  const std::size_t i = node / (nd * nz);
  const auto j = static_cast<std::int32_t>((node / nz) % nd);
  const auto k = static_cast<std::int32_t>(node % nz);
  return "node (i, j, k) = (" + std::to_string(i) + ", " + std::to_string(j) + ", " +
         std::to_string(k) + ") (yaw " + num(data.yaw_samples_rad[i]) + " rad, d " +
         num(data.d_grid.node(j)) + " m, z " + num(data.z_grid.node(k)) + " m)";
}

// node_begin and intervals_m; needs validateHeaderFields to have passed.
void validateArrays(const MapData& data, const Context& context) {
  std::uint64_t node_count = 0;
  if (!nodeCount(data, node_count) || node_count >= std::numeric_limits<std::size_t>::max()) {
    fail(Code::kCountMismatch, context, "the grids have too many nodes to address; " + context.fix);
  }
  if (data.node_begin.size() != node_count + 1) {
    fail(Code::kCountMismatch, context,
         "node_begin has " + std::to_string(data.node_begin.size()) + " entries; the grids (" +
             std::to_string(data.yaw_samples_rad.size()) + " yaw x " + std::to_string(data.d_grid.count) +
             " d x " + std::to_string(data.z_grid.count) + " z = " + std::to_string(node_count) +
             " nodes) need node_count + 1 = " + std::to_string(node_count + 1) + "; " + context.fix);
  }
  if (data.intervals_m.size() % 2 != 0) {
    fail(Code::kCountMismatch, context,
         "intervals_m has " + std::to_string(data.intervals_m.size()) +
             " numbers, an odd count; it holds (lo, hi) pairs; " + context.fix);
  }
  const std::size_t interval_count = data.intervals_m.size() / 2;
  if (interval_count > std::numeric_limits<std::uint32_t>::max()) {
    fail(Code::kCountMismatch, context,
         "intervals_m holds " + std::to_string(interval_count) +
             " intervals, more than node_begin's 32-bit indices can address; " + context.fix);
  }
  if (data.node_begin[0] != 0) {
    fail(Code::kBadNodeBegin, context,
         "node_begin[0] = " + std::to_string(data.node_begin[0]) + "; it must be 0; " + context.fix);
  }
  for (std::size_t n = 0; n < node_count; ++n) {
    if (data.node_begin[n + 1] < data.node_begin[n]) {
      fail(Code::kBadNodeBegin, context,
           "node_begin decreases at entry " + std::to_string(n + 1) + " (" +
               std::to_string(data.node_begin[n]) + " then " + std::to_string(data.node_begin[n + 1]) +
               "); it must be non-decreasing; " + context.fix);
    }
  }
  if (data.node_begin.back() != interval_count) {
    fail(Code::kBadNodeBegin, context,
         "node_begin ends at " + std::to_string(data.node_begin.back()) + " but there are " +
             std::to_string(interval_count) + " intervals; it must end at the interval count; " +
             context.fix);
  }
  for (std::size_t n = 0; n < node_count; ++n) {
    for (std::size_t m = data.node_begin[n]; m < data.node_begin[n + 1]; ++m) {
      const double lo = data.intervals_m[2 * m];
      const double hi = data.intervals_m[2 * m + 1];
      const std::string which = describeNode(data, n) + ", interval " +
                                std::to_string(m - data.node_begin[n]) + " [" + num(lo) + ", " +
                                num(hi) + "] m";
      if (!std::isfinite(lo) || !std::isfinite(hi)) {
        fail(Code::kNonFinite, context, which + " is not finite; " + context.fix);
      }
      if (lo > hi) {
        fail(Code::kInvertedInterval, context,
             which + " has lo > hi; an interval is stored as [lo, hi] with lo <= hi; " + context.fix);
      }
      if (m > data.node_begin[n] && !(lo > data.intervals_m[2 * m - 1])) {
        fail(Code::kUnsortedIntervals, context,
             which + " does not start after the previous one ends (" +
                 num(data.intervals_m[2 * m - 1]) +
                 " m); a node's intervals must be sorted and strictly separated: sort them and "
                 "merge overlapping or touching ones (hwall_py.maps.merge_intervals); " +
                 context.fix);
      }
    }
  }
}

std::string describeSubLine(const MapData& data, std::size_t cell_slot, std::size_t line) {
  const MapRefinement& ref = data.refinement;
  const std::size_t per_cell = ref.linesPerCell();
  const std::size_t cell = ref.cells[cell_slot];
  const std::size_t cz = static_cast<std::size_t>(data.z_grid.count - 1);
  const std::size_t cd = static_cast<std::size_t>(data.d_grid.count - 1);
  const std::size_t i = cell / (cd * cz);
  const auto j = static_cast<std::int32_t>((cell / cz) % cd);
  const auto k = static_cast<std::int32_t>(cell % cz);
  const std::int32_t r = ref.subdivisions;
  std::int32_t a = 0;
  std::int32_t b = 0;
  for (std::int32_t q = 0; q < (r + 1) * (r + 1); ++q) {
    if (MapRefinement::subLineSlot(q / (r + 1), q % (r + 1), r) ==
        static_cast<std::int32_t>(line % per_cell)) {
      a = q / (r + 1);
      b = q % (r + 1);
    }
  }
  return "refined cell (i, j, k) = (" + std::to_string(i) + ", " + std::to_string(j) + ", " +
         std::to_string(k) + ") sub-line (a, b) = (" + std::to_string(a) + ", " + std::to_string(b) +
         ") (d " + num(data.d_grid.node(j) + data.d_grid.spacing_m * a / r) + " m, z " +
         num(data.z_grid.node(k) + data.z_grid.spacing_m * b / r) + " m)";
}

// The refinement section; needs validateArrays to have passed.
void validateRefinement(const MapData& data, const Context& context) {
  const MapRefinement& ref = data.refinement;
  if (ref.empty()) return;
  const std::size_t cell_count = data.cell_count();
  for (std::size_t c = 0; c < ref.cells.size(); ++c) {
    if (ref.cells[c] >= cell_count) {
      fail(Code::kBadRefinement, context,
           "refinement cell " + std::to_string(c) + " has index " + std::to_string(ref.cells[c]) +
               ", beyond the map's " + std::to_string(cell_count) + " cells; " + context.fix);
    }
    if (c > 0 && !(ref.cells[c] > ref.cells[c - 1])) {
      fail(Code::kBadRefinement, context,
           "refinement cells are not strictly increasing at entry " + std::to_string(c) + " (" +
               std::to_string(ref.cells[c - 1]) + " then " + std::to_string(ref.cells[c]) +
               "); list each refined cell once, in increasing order; " + context.fix);
    }
  }
  const std::size_t lines = ref.cells.size() * ref.linesPerCell();
  if (ref.line_begin.size() != lines + 1) {
    fail(Code::kBadRefinement, context,
         "refinement line_begin has " + std::to_string(ref.line_begin.size()) + " entries; " +
             std::to_string(ref.cells.size()) + " cells x " + std::to_string(ref.linesPerCell()) +
             " sub-lines need " + std::to_string(lines + 1) + "; " + context.fix);
  }
  if (ref.intervals_m.size() % 2 != 0) {
    fail(Code::kBadRefinement, context,
         "refinement intervals_m has an odd count of numbers; it holds (lo, hi) pairs; " + context.fix);
  }
  const std::size_t interval_count = ref.intervals_m.size() / 2;
  if (interval_count > std::numeric_limits<std::uint32_t>::max()) {
    fail(Code::kBadRefinement, context,
         "refinement holds more intervals than 32-bit indices address; " + context.fix);
  }
  if (ref.line_begin[0] != 0 || ref.line_begin.back() != interval_count) {
    fail(Code::kBadRefinement, context,
         "refinement line_begin runs " + std::to_string(ref.line_begin[0]) + " .. " +
             std::to_string(ref.line_begin.back()) + "; it must run 0 .. the interval count " +
             std::to_string(interval_count) + "; " + context.fix);
  }
  for (std::size_t n = 0; n < lines; ++n) {
    if (ref.line_begin[n + 1] < ref.line_begin[n]) {
      fail(Code::kBadRefinement, context,
           "refinement line_begin decreases at entry " + std::to_string(n + 1) +
               "; it must be non-decreasing; " + context.fix);
    }
  }
  const std::size_t per_cell = ref.linesPerCell();
  for (std::size_t n = 0; n < lines; ++n) {
    for (std::size_t m = ref.line_begin[n]; m < ref.line_begin[n + 1]; ++m) {
      const double lo = ref.intervals_m[2 * m];
      const double hi = ref.intervals_m[2 * m + 1];
      const auto which = [&] {
        return describeSubLine(data, n / per_cell, n) + ", interval " +
               std::to_string(m - ref.line_begin[n]) + " [" + num(lo) + ", " + num(hi) + "] m";
      };
      if (!std::isfinite(lo) || !std::isfinite(hi)) {
        fail(Code::kNonFinite, context, which() + " is not finite; " + context.fix);
      }
      if (lo > hi) {
        fail(Code::kInvertedInterval, context,
             which() + " has lo > hi; an interval is stored as [lo, hi] with lo <= hi; " + context.fix);
      }
      if (m > ref.line_begin[n] && !(lo > ref.intervals_m[2 * m - 1])) {
        fail(Code::kUnsortedIntervals, context,
             which() + " does not start after the previous one ends; a line's intervals must be "
                       "sorted and strictly separated (hwall_py.maps.merge_intervals); " +
                 context.fix);
      }
    }
  }
}

void validateImpl(const MapData& data, const Context& context) {
  validateHeaderFields(data, context);
  validateArrays(data, context);
  validateRefinement(data, context);
}

// ---- encode / decode -----------------------------------------------------------------------

struct Layout {
  std::uint64_t node_begin_offset = 0;
  std::uint64_t intervals_offset = 0;
  // Version 2 only (else all equal to the end of the intervals): the refined cells, the
  // sub-lines' CSR offsets, padding, the sub-lines' intervals.
  std::uint64_t refined_cells_offset = 0;
  std::uint64_t line_begin_offset = 0;
  std::uint64_t refined_intervals_offset = 0;
  std::uint64_t file_length = 0;
  bool fits = false;  // false if a size overflowed 64 bits
};

// Refinement counts of a version 2 file: cells, sub-lines (cells x lines per cell), intervals.
struct RefinementCounts {
  bool present = false;
  std::uint64_t cells = 0;
  std::uint64_t lines = 0;
  std::uint64_t intervals = 0;
};

Layout layoutFor(std::uint64_t header_length, std::uint64_t node_count, std::uint64_t interval_count,
                 const RefinementCounts& refinement = {}) {
  Layout layout;
  constexpr std::uint64_t kLimit = std::uint64_t{1} << 60;  // far beyond any real map
  if (header_length > kLimit || node_count > kLimit / 8 || interval_count > kLimit / 32) return layout;
  if (refinement.cells > kLimit / 8 || refinement.lines > kLimit / 8 || refinement.intervals > kLimit / 32) {
    return layout;
  }
  layout.node_begin_offset = align8(kPrefixBytes + header_length);
  layout.intervals_offset = align8(layout.node_begin_offset + 4 * (node_count + 1));
  const std::uint64_t intervals_end = layout.intervals_offset + 16 * interval_count;
  if (refinement.present) {
    layout.refined_cells_offset = intervals_end;  // 8-aligned
    layout.line_begin_offset = intervals_end + 4 * refinement.cells;
    layout.refined_intervals_offset = align8(layout.line_begin_offset + 4 * (refinement.lines + 1));
    layout.file_length = layout.refined_intervals_offset + 16 * refinement.intervals + kTrailerBytes;
  } else {
    layout.refined_cells_offset = layout.line_begin_offset = layout.refined_intervals_offset = intervals_end;
    layout.file_length = intervals_end + kTrailerBytes;
  }
  layout.fits = true;
  return layout;
}

std::vector<std::uint8_t> encodeImpl(const MapData& data, const Context& context) {
  validateImpl(data, context);
  Json header = Json::object();
  header["robot"] = {{"name", data.robot.robot_name},
                     {"tool", data.robot.tool_name},
                     {"urdf_sha256", data.robot.urdf_sha256},
                     {"base_frame", data.robot.base_frame},
                     {"panel_frame", data.robot.panel_frame}};
  Json yaw = Json::array();
  for (const double y : data.yaw_samples_rad) yaw.push_back(y);
  header["yaw_samples_rad"] = yaw;
  const auto grid = [](const Grid1D& g) {
    return Json{{"origin_m", g.origin_m}, {"spacing_m", g.spacing_m}, {"count", g.count}};
  };
  header["grid"] = {{"d", grid(data.d_grid)}, {"z", grid(data.z_grid)}};
  header["roll_free"] = data.roll_free;
  header["margins"] = {{"lookup_margin_m", data.lookup_margin_m},
                       {"joint_limit_margin_rad", data.joint_limit_margin_rad}};
  const std::uint64_t node_count = data.node_begin.size() - 1;
  const std::uint64_t interval_count = data.intervals_m.size() / 2;
  header["node_count"] = node_count;
  header["interval_count"] = interval_count;
  header["build"] = parseJsonStrict(data.build_settings_json, context, "build_settings_json", context.fix);
  RefinementCounts refinement;
  if (data.format_version == kMapFormatVersionRefined) {
    refinement.present = true;
    refinement.cells = data.refinement.cells.size();
    refinement.lines = data.refinement.line_begin.size() - 1;
    refinement.intervals = data.refinement.intervals_m.size() / 2;
    header["refinement"] = {{"subdivisions", data.refinement.subdivisions},
                            {"cell_count", refinement.cells},
                            {"interval_count", refinement.intervals}};
  }
  const std::string text = canonicalJson(header);

  const Layout layout = layoutFor(text.size(), node_count, interval_count, refinement);
  if (!layout.fits || text.size() > std::numeric_limits<std::uint32_t>::max()) {
    fail(Code::kCountMismatch, context, "the map is too large for the format; " + context.fix);
  }
  std::vector<std::uint8_t> out;
  out.reserve(static_cast<std::size_t>(layout.file_length));
  for (const char c : kMagic) out.push_back(static_cast<std::uint8_t>(c));
  putU32(out, data.format_version);
  putU32(out, static_cast<std::uint32_t>(text.size()));
  putU64(out, layout.file_length);
  out.insert(out.end(), text.begin(), text.end());
  out.resize(static_cast<std::size_t>(layout.node_begin_offset), 0);
  for (const std::uint32_t begin : data.node_begin) putU32(out, begin);
  out.resize(static_cast<std::size_t>(layout.intervals_offset), 0);
  for (const double value : data.intervals_m) putF64(out, value);
  if (refinement.present) {
    for (const std::uint32_t cell : data.refinement.cells) putU32(out, cell);
    for (const std::uint32_t begin : data.refinement.line_begin) putU32(out, begin);
    out.resize(static_cast<std::size_t>(layout.refined_intervals_offset), 0);
    for (const double value : data.refinement.intervals_m) putF64(out, value);
  }
  putU32(out, crc32Of(out.data(), out.size()));
  return out;
}

const char* const kRebuildFix = "rebuild the map (its writer is broken or the file was edited)";

MapData decodeImpl(const std::uint8_t* bytes, std::size_t size, const Context& context) {
  // 1. Prefix: magic, version, declared length. Nothing else is read before the checksum.
  const std::size_t magic_bytes = std::min(size, sizeof(kMagic));
  if (magic_bytes > 0 && std::memcmp(bytes, kMagic, magic_bytes) != 0) {
    std::string found;
    for (std::size_t q = 0; q < magic_bytes; ++q) {
      char buffer[4];
      std::snprintf(buffer, sizeof(buffer), "%02x", bytes[q]);
      found += buffer;
    }
    fail(Code::kBadMagic, context,
         "does not start with \"HWALLMAP\" (first bytes, hex: " + found +
             "); it is not a hwall map file: give the path of a .hwmap file");
  }
  if (size < kPrefixBytes) {
    fail(Code::kTruncated, context,
         size == 0 ? std::string("the file is empty; copy it again or rebuild the map")
                   : "truncated: only " + std::to_string(size) + " bytes, less than the " +
                         std::to_string(kPrefixBytes) + "-byte prefix; copy it again or rebuild the map");
  }
  const std::uint32_t version = getU32(bytes + 8);
  if (version != kMapFormatVersion && version != kMapFormatVersionRefined) {
    fail(Code::kUnknownVersion, context,
         "format version " + std::to_string(version) + " is not known to this reader (it reads versions " +
             std::to_string(kMapFormatVersion) + " and " + std::to_string(kMapFormatVersionRefined) + "); " +
             (version > kMapFormatVersionRefined
                  ? "the map was written by a newer hwall: update hwall or rebuild the map with this one"
                  : "version 0 does not exist: the file is corrupt; copy it again or rebuild the map"));
  }
  const std::uint32_t header_length = getU32(bytes + 12);
  const std::uint64_t declared_length = getU64(bytes + 16);
  if (size < declared_length) {
    fail(Code::kTruncated, context,
         "truncated: the file has " + std::to_string(size) + " bytes but its prefix declares " +
             std::to_string(declared_length) +
             " (cut short by an interrupted copy or write, or a corrupt length field); copy it "
             "again or rebuild the map");
  }
  if (size > declared_length) {
    fail(Code::kTrailingBytes, context,
         std::to_string(size - declared_length) + " trailing bytes: the file has " + std::to_string(size) +
             " bytes but its prefix declares " + std::to_string(declared_length) +
             " (data appended, a bad copy, or a corrupt length field); copy it again or rebuild the map");
  }
  if (size < kPrefixBytes + kTrailerBytes) {
    fail(Code::kSizeMismatch, context,
         "declares a length of " + std::to_string(size) + " bytes, too short to hold a checksum; " +
             kRebuildFix);
  }
  // 2. Checksum over every byte before the trailer.
  const std::uint32_t stored_crc = getU32(bytes + size - kTrailerBytes);
  const std::uint32_t computed_crc = crc32Of(bytes, size - kTrailerBytes);
  if (stored_crc != computed_crc) {
    fail(Code::kChecksumMismatch, context,
         "checksum mismatch (stored " + hex32(stored_crc) + ", computed " + hex32(computed_crc) +
             "): the file is corrupt (disk or transfer error, or edited by hand); copy it again or "
             "rebuild the map");
  }
  // 3. Header: JSON, schema, values.
  if (header_length > size - kPrefixBytes - kTrailerBytes) {
    fail(Code::kSizeMismatch, context,
         "header length " + std::to_string(header_length) + " runs past the end of the file; " +
             kRebuildFix);
  }
  const std::string text(reinterpret_cast<const char*>(bytes + kPrefixBytes), header_length);
  const Json header = parseJsonStrict(text, context, "the header", kRebuildFix);
  if (!header.is_object()) {
    fail(Code::kHeaderWrongType, context,
         std::string("the header must be a JSON object, not ") + jsonTypeName(header) + "; " + kRebuildFix);
  }
  checkSchema(header, headerSchema(version), "", context, version);
  std::string where;
  if (findNonFinite(header, where, "header")) {
    fail(Code::kNonFinite, context, where + " is not a finite number; " + std::string(kRebuildFix));
  }

  MapData data;
  data.format_version = version;
  const Json& robot = header["robot"];
  data.robot.robot_name = robot["name"].get<std::string>();
  data.robot.tool_name = robot["tool"].get<std::string>();
  data.robot.urdf_sha256 = robot["urdf_sha256"].get<std::string>();
  data.robot.base_frame = robot["base_frame"].get<std::string>();
  data.robot.panel_frame = robot["panel_frame"].get<std::string>();
  for (const Json& yaw : header["yaw_samples_rad"]) data.yaw_samples_rad.push_back(yaw.get<double>());
  const auto readGrid = [&](const Json& g, const std::string& name) {
    Grid1D grid;
    grid.origin_m = g["origin_m"].get<double>();
    grid.spacing_m = g["spacing_m"].get<double>();
    const Json& count = g["count"];
    const bool in_range = count.is_number_unsigned()
                              ? count.get<std::uint64_t>() <= std::numeric_limits<std::int32_t>::max()
                              : count.get<std::int64_t>() >= std::numeric_limits<std::int32_t>::min();
    if (!in_range) {
      fail(Code::kBadGrid, context,
           name + " grid count " + count.dump() + " is out of the 32-bit range; " + kRebuildFix);
    }
    grid.count = static_cast<std::int32_t>(count.get<std::int64_t>());
    return grid;
  };
  data.d_grid = readGrid(header["grid"]["d"], "d");
  data.z_grid = readGrid(header["grid"]["z"], "z");
  data.roll_free = header["roll_free"].get<bool>();
  data.lookup_margin_m = header["margins"]["lookup_margin_m"].get<double>();
  data.joint_limit_margin_rad = header["margins"]["joint_limit_margin_rad"].get<double>();
  data.build_settings_json = canonicalJson(header["build"]);
  RefinementCounts refinement;
  if (version == kMapFormatVersionRefined) {
    const Json& ref = header["refinement"];
    const Json& subdivisions = ref["subdivisions"];
    if (!subdivisions.is_number_unsigned() || subdivisions.get<std::uint64_t>() < 2 ||
        subdivisions.get<std::uint64_t>() > static_cast<std::uint64_t>(MapRefinement::kMaxSubdivisions)) {
      fail(Code::kBadRefinement, context,
           "header refinement.subdivisions " + subdivisions.dump() + " is not in 2 .. " +
               std::to_string(MapRefinement::kMaxSubdivisions) + "; " + kRebuildFix);
    }
    data.refinement.subdivisions = static_cast<std::int32_t>(subdivisions.get<std::uint64_t>());
    const Json& cells = ref["cell_count"];
    const Json& intervals = ref["interval_count"];
    if (!cells.is_number_unsigned() || cells.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max() ||
        !intervals.is_number_unsigned() ||
        intervals.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
      fail(Code::kBadRefinement, context,
           "header refinement.cell_count " + cells.dump() + " or interval_count " + intervals.dump() +
               " is not in 0 .. 2^32 - 1; " + kRebuildFix);
    }
    refinement.present = true;
    refinement.cells = cells.get<std::uint64_t>();
    refinement.lines = refinement.cells * data.refinement.linesPerCell();
    refinement.intervals = intervals.get<std::uint64_t>();
  }
  validateHeaderFields(data, context);

  // 4. Counts and layout.
  std::uint64_t node_count = 0;
  if (!nodeCount(data, node_count)) {
    fail(Code::kCountMismatch, context, "the grids have too many nodes to address; " + std::string(kRebuildFix));
  }
  // nlohmann keeps a non-negative integer as number_unsigned, a negative one as number_integer.
  const Json& header_nodes = header["node_count"];
  if (!header_nodes.is_number_unsigned() || header_nodes.get<std::uint64_t>() != node_count) {
    fail(Code::kCountMismatch, context,
         "header node_count " + header_nodes.dump() + " is not yaw samples x d count x z count = " +
             std::to_string(data.yaw_samples_rad.size()) + " x " + std::to_string(data.d_grid.count) +
             " x " + std::to_string(data.z_grid.count) + " = " + std::to_string(node_count) + "; " +
             kRebuildFix);
  }
  const Json& header_intervals = header["interval_count"];
  if (!header_intervals.is_number_unsigned() ||
      header_intervals.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
    fail(Code::kCountMismatch, context,
         "header interval_count " + header_intervals.dump() +
             " is not in 0 .. 2^32 - 1 (node_begin holds 32-bit indices); " + kRebuildFix);
  }
  const std::uint64_t interval_count = header_intervals.get<std::uint64_t>();
  const Layout layout = layoutFor(header_length, node_count, interval_count, refinement);
  if (!layout.fits || layout.file_length != size) {
    fail(Code::kSizeMismatch, context,
         "the file has " + std::to_string(size) + " bytes but its header (" + std::to_string(node_count) +
             " nodes, " + std::to_string(interval_count) + " intervals" +
             (refinement.present ? ", " + std::to_string(refinement.cells) + " refined cells with " +
                                       std::to_string(refinement.intervals) + " intervals"
                                 : std::string()) +
             ") implies " +
             (layout.fits ? std::to_string(layout.file_length) : std::string("more than 2^60")) + "; " +
             kRebuildFix);
  }
  const std::pair<std::uint64_t, std::uint64_t> paddings[] = {
      {kPrefixBytes + header_length, layout.node_begin_offset},
      {layout.node_begin_offset + 4 * (node_count + 1), layout.intervals_offset},
      {layout.line_begin_offset + 4 * (refinement.lines + 1) * (refinement.present ? 1 : 0),
       layout.refined_intervals_offset}};
  for (const auto& [begin, end] : paddings) {
    for (std::uint64_t q = begin; q < end; ++q) {
      if (bytes[q] != 0) {
        fail(Code::kBadPadding, context,
             "padding byte at offset " + std::to_string(q) + " is " + std::to_string(bytes[q]) +
                 ", not 0; " + kRebuildFix);
      }
    }
  }

  // 5. Arrays.
  data.node_begin.resize(static_cast<std::size_t>(node_count + 1));
  for (std::size_t n = 0; n < data.node_begin.size(); ++n) {
    data.node_begin[n] = getU32(bytes + layout.node_begin_offset + 4 * n);
  }
  data.intervals_m.resize(static_cast<std::size_t>(2 * interval_count));
  for (std::size_t m = 0; m < data.intervals_m.size(); ++m) {
    data.intervals_m[m] = getF64(bytes + layout.intervals_offset + 8 * m);
  }
  validateArrays(data, context);
  if (refinement.present) {
    MapRefinement& ref = data.refinement;
    ref.cells.resize(static_cast<std::size_t>(refinement.cells));
    for (std::size_t c = 0; c < ref.cells.size(); ++c) {
      ref.cells[c] = getU32(bytes + layout.refined_cells_offset + 4 * c);
    }
    ref.line_begin.resize(static_cast<std::size_t>(refinement.lines + 1));
    for (std::size_t n = 0; n < ref.line_begin.size(); ++n) {
      ref.line_begin[n] = getU32(bytes + layout.line_begin_offset + 4 * n);
    }
    ref.intervals_m.resize(static_cast<std::size_t>(2 * refinement.intervals));
    for (std::size_t m = 0; m < ref.intervals_m.size(); ++m) {
      ref.intervals_m[m] = getF64(bytes + layout.refined_intervals_offset + 8 * m);
    }
    validateRefinement(data, context);
  }
  return data;
}

Context fileContext(const std::string& path) {
  return Context{path, "map file '" + path + "'", kRebuildFix};
}

const char* const kDataFix = "fix the code that built the MapData / MapContents";

// ---- atomic write ------------------------------------------------------------------------

// Mode for a new file: what open(..., 0666) would give under the process umask. The umask
// is read from /proc (umask() itself can only be read by changing it, racing other threads).
mode_t newFileMode() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("Umask:", 0) == 0) {
      try {
        return static_cast<mode_t>(0666 & ~std::stoul(line.substr(6), nullptr, 8));
      } catch (const std::exception&) {
        break;
      }
    }
  }
  return 0644;
}

void writeAtomically(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  const std::filesystem::path target(path);
  const std::filesystem::path directory =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::string temp = (directory / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
  const auto failure = [&](const std::string& step, int error_number) {
    return MapFileError(Code::kWriteFailed, path,
                        "cannot write map file '" + path + "': " + step + ": " +
                            std::strerror(error_number) +
                            "; check that the directory exists and is writable and the disk is "
                            "not full (the target was not changed)");
  };
  const int fd = ::mkstemp(temp.data());
  if (fd < 0) throw failure("cannot create a temporary file in '" + directory.string() + "'", errno);
  const auto abandon = [&](const std::string& step) {
    const int error_number = errno;
    ::close(fd);
    ::unlink(temp.c_str());
    return failure(step, error_number);
  };
  struct stat existing {};
  const mode_t mode = ::stat(path.c_str(), &existing) == 0 && S_ISREG(existing.st_mode)
                          ? (existing.st_mode & 07777)
                          : newFileMode();
  if (::fchmod(fd, mode) != 0) throw abandon("cannot set the mode of " + temp);
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw abandon("cannot write " + temp);
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) throw abandon("cannot fsync " + temp);
  if (::close(fd) != 0) {
    const int error_number = errno;
    ::unlink(temp.c_str());
    throw failure("cannot close " + temp, error_number);
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int error_number = errno;
    ::unlink(temp.c_str());
    throw failure("cannot rename " + temp + " to the target", error_number);
  }
  // Make the rename itself durable; the file is already complete either way.
  const int dir_fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

std::vector<std::uint8_t> readWholeFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int error_number = errno;
    if (error_number == ENOENT || error_number == ENOTDIR) {
      throw MapFileError(Code::kFileNotFound, path,
                         "map file '" + path + "': no such file; check the path (relative paths start at the "
                         "working directory) or build the map first");
    }
    throw MapFileError(Code::kIoError, path,
                       "map file '" + path + "': cannot open: " + std::strerror(error_number) +
                           "; check the file's permissions");
  }
  struct stat info {};
  if (::fstat(fd, &info) == 0 && S_ISDIR(info.st_mode)) {
    ::close(fd);
    throw MapFileError(Code::kIoError, path,
                       "map file '" + path + "': is a directory; give the path of a .hwmap file");
  }
  std::vector<std::uint8_t> bytes;
  std::uint8_t buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof(buffer));
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error_number = errno;
      ::close(fd);
      throw MapFileError(Code::kIoError, path,
                         "map file '" + path + "': read error: " + std::strerror(error_number));
    }
    if (n == 0) break;
    bytes.insert(bytes.end(), buffer, buffer + n);
  }
  ::close(fd);
  return bytes;
}

}  // namespace

std::string canonicalMapJson(const std::string& json_text) {
  const Context context{"", "build settings JSON",
                        "give strict JSON (what json.dumps or nlohmann::json::dump write)"};
  const Json value = parseJsonStrict(json_text, context, "the text", context.fix);
  std::string where;
  if (findNonFinite(value, where, "value")) {
    fail(Code::kNonFinite, context, where + " is not a finite number; " + context.fix);
  }
  return canonicalJson(value);
}

void validateMapData(const MapData& data) {
  validateImpl(data, Context{"", "map data", kDataFix});
}

std::vector<std::uint8_t> encodeMapFile(const MapData& data) {
  return encodeImpl(data, Context{"", "map data", kDataFix});
}

MapData decodeMapFile(const std::vector<std::uint8_t>& bytes, const std::string& source_name) {
  return decodeImpl(bytes.data(), bytes.size(), fileContext(source_name));
}

MapData readMapFile(const std::string& path) {
  const std::vector<std::uint8_t> bytes = readWholeFile(path);
  return decodeImpl(bytes.data(), bytes.size(), fileContext(path));
}

void writeMapFile(const std::string& path, const MapData& data) {
  const std::vector<std::uint8_t> bytes =
      encodeImpl(data, Context{path, "map data to write to '" + path + "' (nothing was written)", kDataFix});
  writeAtomically(path, bytes);
}

}  // namespace hwall::map
