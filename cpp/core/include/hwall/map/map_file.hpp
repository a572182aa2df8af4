// Reading, writing and validating .hwmap files (format: docs/map_format.md).
//
// A .hwmap file is the on-disk form of MapData: a fixed binary prefix, a JSON header, the
// CSR node table and the intervals, closed by a CRC-32. The reader refuses every file that
// is not exactly what a correct writer produces (truncated, corrupt, inconsistent, NaN,
// unsorted intervals, ...) with a MapFileError naming the file, the problem and the fix:
// a map that reads garbage silently would send the board where the arm cannot go.
//
// The writer is canonical: one MapData has exactly one encoding, so a read/re-write round
// trip is byte-identical and files can be compared with cmp. This is the format's only
// implementation: Python (hwall_py.maps) calls it through the bindings (cpp/python/bind_map.cpp).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "hwall/map/map_data.hpp"

namespace hwall::map {

// The format versions this code reads and writes: 1, the base format, and 2, the base
// format plus a refinement section (MapData::refinement, docs/map_format.md "Refinement").
// A MapData without refinement is version 1 (so every map written before stays
// byte-identical), one with refinement version 2.
inline constexpr std::uint32_t kMapFormatVersion = 1;
inline constexpr std::uint32_t kMapFormatVersionRefined = 2;

// Why a map file or a MapData was refused. toString() gives the stable snake_case name,
// the string Python's hwall_py.maps.MapFileError carries as .code. The values are
// contiguous from kFileNotFound to kWriteFailed (the bindings list them by that range).
enum class MapFileErrorCode {
  kFileNotFound,       // "file_not_found": no file at the path
  kIoError,            // "io_error": the file exists but cannot be read (directory, permissions)
  kTruncated,          // "truncated": shorter than its prefix says (or than the prefix itself)
  kTrailingBytes,      // "trailing_bytes": longer than its prefix says
  kBadMagic,           // "bad_magic": does not start with "HWALLMAP": not a map file
  kUnknownVersion,     // "unknown_version": format version this code does not know
  kChecksumMismatch,   // "checksum_mismatch": CRC-32 trailer does not match: corrupt
  kHeaderNotJson,      // "header_not_json": header is not UTF-8 JSON (or has a duplicate key)
  kHeaderMissingKey,   // "header_missing_key": a required header key is absent
  kHeaderUnknownKey,   // "header_unknown_key": a header key that version 1 does not define
  kHeaderWrongType,    // "header_wrong_type": a header value of the wrong JSON type
  kNonFinite,          // "non_finite": NaN or infinity in a number
  kBadValue,           // "bad_value": a value out of its range (empty name, bad hash, margin < 0)
  kBadYawSamples,      // "bad_yaw_samples": empty, outside (-pi, pi] or not strictly increasing
  kBadGrid,            // "bad_grid": grid spacing <= 0, count < 2, or last node not finite
  kCountMismatch,      // "count_mismatch": counts disagree (header, grids, array sizes)
  kSizeMismatch,       // "size_mismatch": file length differs from what the header implies
  kBadPadding,         // "bad_padding": a padding byte is not zero
  kBadNodeBegin,       // "bad_node_begin": node_begin not 0-based, non-decreasing, ending at M
  kInvertedInterval,   // "inverted_interval": an interval with lo > hi
  kUnsortedIntervals,  // "unsorted_intervals": a node's intervals unsorted, overlapping or touching
  kBadRefinement,      // "bad_refinement": refinement section inconsistent (cells, sub-line CSR)
  kWriteFailed,        // "write_failed": the writer could not create, write or rename the file
};

const char* toString(MapFileErrorCode code);

class MapFileError : public std::runtime_error {
 public:
  // `path` is the file concerned, empty for an in-memory MapData; `message` is the whole
  // text of what() (it already names the file, the problem and the fix). what() is valid
  // UTF-8: ill-formed bytes of the message (quoted from a bad file) appear as \xNN.
  MapFileError(MapFileErrorCode code, std::string path, const std::string& message);

  MapFileErrorCode code() const noexcept { return code_; }
  const std::string& path() const noexcept { return path_; }

 private:
  MapFileErrorCode code_;
  std::string path_;
};

// Reads and fully validates a map file (docs/map_format.md, "How a reader validates").
// Throws MapFileError; never returns a map that fails validateMapData.
MapData readMapFile(const std::string& path);

// Validates `data`, then writes it atomically: a temporary file in the target's directory,
// fsync, rename over the target, fsync of the directory. On any failure the target path is
// left as it was (old file or no file) and the temporary file is removed.
void writeMapFile(const std::string& path, const MapData& data);

// Every rule a file's contents must satisfy, applied to an in-memory map (for code that
// builds a MapData). Throws MapFileError with an empty path.
void validateMapData(const MapData& data);

// The same as writeMapFile / readMapFile, on bytes in memory (tests, tools, bindings).
// `source_name` names the bytes in error messages (e.g. a file name or "<buffer>").
std::vector<std::uint8_t> encodeMapFile(const MapData& data);
MapData decodeMapFile(const std::vector<std::uint8_t>& bytes, const std::string& source_name);

// The canonical text (docs/map_format.md, "Canonical form") of the JSON value `json_text`
// holds: the form the header and MapData::build_settings_json are stored and read back in,
// for code that makes a build_settings_json. Throws MapFileError (header_not_json, or
// non_finite for a number beyond the double range) if the text is not strict JSON.
std::string canonicalMapJson(const std::string& json_text);

}  // namespace hwall::map
