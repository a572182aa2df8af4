// hwall_py._core bindings of the reachability map: MapData and its parts, the .hwmap file
// reader/writer (map_file.hpp) and the conservative lookup (map_lookup.hpp), vectorised
// over numpy arrays.
//
// Arrays cross the boundary through numpy's Python API and the buffer protocol only (no
// pybind11/numpy.h): every input goes through numpy.asarray(x, float64, order="C") once (no
// copy when it already is one), outputs are numpy.empty arrays written in place. This keeps
// the binding correct whichever numpy (1.x or 2.x) and pybind11 it is built against; old
// pybind11 releases misread numpy 2's dtype layout.
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "hwall/map/map_data.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_lookup.hpp"

namespace py = pybind11;

namespace hwall::python {

namespace {

using map::Grid1D;
using map::LookupBatchOutput;
using map::LookupResult;
using map::LookupRule;
using map::LookupStatus;
using map::MapData;
using map::ReachabilityLookup;
using map::RobotIdentity;
using map::SnapResult;

py::module_ numpy() { return py::module_::import("numpy"); }

std::string shapeText(const std::vector<py::ssize_t>& shape) {
  std::ostringstream text;
  text << "(";
  for (std::size_t a = 0; a < shape.size(); ++a) {
    text << shape[a] << (shape.size() == 1 ? "," : (a + 1 < shape.size() ? ", " : ""));
  }
  text << ")";
  return text.str();
}

// A C-contiguous float64 view of any array-like. Holds the numpy array alive.
struct Float64Input {
  py::object array;
  const double* data = nullptr;
  std::vector<py::ssize_t> shape;

  py::ssize_t size() const {
    py::ssize_t n = 1;
    for (const py::ssize_t s : shape) n *= s;
    return n;
  }
};

Float64Input asFloat64(py::handle value, const char* what) {
  Float64Input input;
  try {
    input.array = numpy().attr("asarray")(value, py::arg("dtype") = "float64", py::arg("order") = "C");
  } catch (py::error_already_set& error) {
    throw py::value_error(std::string(what) + " must be a float array-like: " + error.what());
  }
  const py::buffer_info info = py::reinterpret_borrow<py::buffer>(input.array).request();
  input.data = static_cast<const double*>(info.ptr);
  input.shape.assign(info.shape.begin(), info.shape.end());
  return input;
}

// A new numpy array of `count` elements of `dtype` and its writable data pointer.
template <typename T>
std::pair<py::object, T*> emptyArray(py::ssize_t count, const char* dtype) {
  py::object array = numpy().attr("empty")(count, py::arg("dtype") = dtype);
  const py::buffer_info info = py::reinterpret_borrow<py::buffer>(array).request(true);
  if (info.itemsize != static_cast<py::ssize_t>(sizeof(T))) {
    throw std::logic_error(std::string("numpy dtype ") + dtype + " has an unexpected item size");
  }
  return {array, static_cast<T*>(info.ptr)};
}

py::object vectorToArray(const std::vector<double>& values) {
  auto [array, data] = emptyArray<double>(static_cast<py::ssize_t>(values.size()), "float64");
  std::copy(values.begin(), values.end(), data);
  return array;
}

// The query batch of (yaw, points): points (N, 3); yaw a scalar (stride 0) or (N,).
struct QueryBatch {
  Float64Input yaw;
  Float64Input points;
  std::size_t count = 0;
  std::size_t yaw_stride = 0;
};

QueryBatch queryBatch(py::handle yaw_rad, py::handle points) {
  QueryBatch batch;
  batch.points = asFloat64(points, "points");
  if (batch.points.shape.size() != 2 || batch.points.shape[1] != 3) {
    throw py::value_error("points must have shape (N, 3) (one x, y, z row per query, metres, base frame), got shape " +
                          shapeText(batch.points.shape) +
                          (batch.points.shape.size() == 1 && batch.points.shape[0] == 3
                               ? "; for one point pass [[x, y, z]]"
                               : ""));
  }
  batch.count = static_cast<std::size_t>(batch.points.shape[0]);
  batch.yaw = asFloat64(yaw_rad, "yaw_rad");
  if (batch.yaw.shape.empty()) {
    batch.yaw_stride = 0;
  } else if (batch.yaw.shape.size() == 1 &&
             static_cast<std::size_t>(batch.yaw.shape[0]) == batch.count) {
    batch.yaw_stride = 1;
  } else {
    throw py::value_error("yaw_rad must be a scalar or have shape (N,) = (" + std::to_string(batch.count) +
                          ",) to match points of shape " + shapeText(batch.points.shape) + ", got shape " +
                          shapeText(batch.yaw.shape));
  }
  return batch;
}

double marginOrDefault(const ReachabilityLookup& lookup, const py::object& margin_m) {
  return margin_m.is_none() ? lookup.defaultMarginM() : margin_m.cast<double>();
}

// All result fields as numpy arrays, keyed by the LookupResult field names.
py::dict lookupArrays(std::size_t count, LookupBatchOutput* out) {
  const auto n = static_cast<py::ssize_t>(count);
  py::dict arrays;
  auto status = emptyArray<std::uint8_t>(n, "uint8");
  auto reachable = emptyArray<std::uint8_t>(n, "bool");
  auto sample_index = emptyArray<std::int32_t>(n, "int32");
  auto sample_yaw = emptyArray<double>(n, "float64");
  auto redirection = emptyArray<double>(n, "float64");
  auto d = emptyArray<double>(n, "float64");
  auto s = emptyArray<double>(n, "float64");
  auto z = emptyArray<double>(n, "float64");
  auto distance = emptyArray<double>(n, "float64");
  out->status = status.second;
  out->reachable = reachable.second;
  out->sample_index = sample_index.second;
  out->sample_yaw_rad = sample_yaw.second;
  out->redirection_rad = redirection.second;
  out->d_m = d.second;
  out->s_m = s.second;
  out->z_m = z.second;
  out->boundary_distance_m = distance.second;
  arrays["status"] = status.first;
  arrays["reachable"] = reachable.first;
  arrays["sample_index"] = sample_index.first;
  arrays["sample_yaw_rad"] = sample_yaw.first;
  arrays["redirection_rad"] = redirection.first;
  arrays["d_m"] = d.first;
  arrays["s_m"] = s.first;
  arrays["z_m"] = z.first;
  arrays["boundary_distance_m"] = distance.first;
  return arrays;
}

std::string pathString(const py::handle& path) {
  return py::module_::import("os").attr("fspath")(path).cast<std::string>();
}

// MapFileError reaches Python as hwall_py.maps.mapfile.MapFileError (a ValueError with
// .code and .path, the exception type the Python callers catch), message unchanged.
void translateMapFileError(const map::MapFileError& error) {
  py::object path = error.path().empty() ? py::object(py::none()) : py::object(py::str(error.path()));
  py::object cls;
  try {
    cls = py::module_::import("hwall_py.maps.mapfile").attr("MapFileError");
  } catch (py::error_already_set&) {
    // hwall_py.maps is not importable (a broken install): keep at least the message.
    PyErr_SetString(PyExc_ValueError, error.what());
    return;
  }
  py::object instance = cls(map::toString(error.code()), error.what(), path);
  PyErr_SetObject(cls.ptr(), instance.ptr());
}

// What the array setters say when Python hands them an array MapData cannot hold; the same
// MapFileError (and fix) as the validator's, since for a caller it is the same mistake.
[[noreturn]] void failData(map::MapFileErrorCode code, const std::string& problem) {
  throw map::MapFileError(code, "", "map data: " + problem + "; fix the code that built the MapData / MapContents");
}

// An array of 32-bit unsigned indices (node_begin, and the refinement's cells and line_begin).
std::vector<std::uint32_t> nodeBeginFrom(py::handle value, const std::string& name = "node_begin",
                                         map::MapFileErrorCode code = map::MapFileErrorCode::kBadNodeBegin) {
  py::object array = numpy().attr("asarray")(value);
  const std::string kind = array.attr("dtype").attr("kind").cast<std::string>();
  const auto size = array.attr("size").cast<py::ssize_t>();
  if (size > 0 && kind != "i" && kind != "u") {
    failData(code, name + " must hold integers, not dtype " + py::str(array.attr("dtype")).cast<std::string>());
  }
  if (kind == "u" && size > 0 && array.attr("max")().cast<std::uint64_t>() > 0xFFFFFFFFull) {
    failData(code, name + " holds values above 2^32 - 1");
  }
  py::object as_int64 = numpy().attr("ascontiguousarray")(array.attr("reshape")(-1), py::arg("dtype") = "int64");
  const py::buffer_info info = py::reinterpret_borrow<py::buffer>(as_int64).request();
  const auto* data = static_cast<const std::int64_t*>(info.ptr);
  std::vector<std::uint32_t> node_begin(static_cast<std::size_t>(size));
  for (py::ssize_t n = 0; n < size; ++n) {
    if (data[n] < 0 || data[n] > 0xFFFFFFFFll) {
      failData(code, name + "[" + std::to_string(n) + "] = " + std::to_string(data[n]) +
                         " is outside 0 .. 2^32 - 1");
    }
    node_begin[static_cast<std::size_t>(n)] = static_cast<std::uint32_t>(data[n]);
  }
  return node_begin;
}

std::string resultRepr(const LookupResult& r) {
  std::ostringstream text;
  text << "LookupResult(status=" << map::toString(r.status) << ", reachable=" << (r.reachable ? "True" : "False")
       << ", sample_index=" << r.sample_index << ", sample_yaw_rad=" << r.sample_yaw_rad
       << ", redirection_rad=" << r.redirection_rad << ", d_m=" << r.d_m << ", s_m=" << r.s_m << ", z_m=" << r.z_m
       << ", boundary_distance_m=" << r.boundary_distance_m << ")";
  return text.str();
}

}  // namespace

void bindMap(py::module_& m) {
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const map::MapFileError& error) {
      translateMapFileError(error);
    }
  });

  py::class_<Grid1D>(m, "Grid1D", "A uniform 1-D grid: node k at origin_m + k * spacing_m, k = 0 .. count-1.")
      .def(py::init([](double origin_m, double spacing_m, std::int32_t count) {
             return Grid1D{origin_m, spacing_m, count};
           }),
           py::arg("origin_m"), py::arg("spacing_m"), py::arg("count"))
      .def_readwrite("origin_m", &Grid1D::origin_m)
      .def_readwrite("spacing_m", &Grid1D::spacing_m)
      .def_readwrite("count", &Grid1D::count)
      .def("node", &Grid1D::node, py::arg("k"))
      .def("last", &Grid1D::last)
      .def("nodes", [](const Grid1D& g) {
        std::vector<double> nodes(static_cast<std::size_t>(std::max(g.count, 0)));
        for (std::int32_t k = 0; k < g.count; ++k) nodes[static_cast<std::size_t>(k)] = g.node(k);
        return vectorToArray(nodes);
      })
      .def("__repr__", [](const Grid1D& g) {
        std::ostringstream text;
        text << "Grid1D(origin_m=" << g.origin_m << ", spacing_m=" << g.spacing_m << ", count=" << g.count << ")";
        return text.str();
      });

  py::class_<RobotIdentity>(m, "RobotIdentity", "Which robot, tool and URDF a map was built for.")
      .def(py::init([](std::string robot_name, std::string tool_name, std::string urdf_sha256,
                       std::string base_frame, std::string panel_frame) {
             return RobotIdentity{std::move(robot_name), std::move(tool_name), std::move(urdf_sha256),
                                  std::move(base_frame), std::move(panel_frame)};
           }),
           py::arg("robot_name") = "", py::arg("tool_name") = "", py::arg("urdf_sha256") = "",
           py::arg("base_frame") = "", py::arg("panel_frame") = "")
      .def_readwrite("robot_name", &RobotIdentity::robot_name)
      .def_readwrite("tool_name", &RobotIdentity::tool_name)
      .def_readwrite("urdf_sha256", &RobotIdentity::urdf_sha256)
      .def_readwrite("base_frame", &RobotIdentity::base_frame)
      .def_readwrite("panel_frame", &RobotIdentity::panel_frame);

  py::class_<MapData>(m, "MapData",
                      "In-memory contents of a .hwmap map (C++ hwall::map::MapData). Arrays are copied in "
                      "and out; validate_map_data() applies the file's rules.")
      .def(py::init<>())
      .def_readwrite("format_version", &MapData::format_version)
      .def_readwrite("robot", &MapData::robot)
      .def_readwrite("d_grid", &MapData::d_grid)
      .def_readwrite("z_grid", &MapData::z_grid)
      .def_readwrite("roll_free", &MapData::roll_free)
      .def_readwrite("lookup_margin_m", &MapData::lookup_margin_m)
      .def_readwrite("joint_limit_margin_rad", &MapData::joint_limit_margin_rad)
      .def_readwrite("build_settings_json", &MapData::build_settings_json)
      .def_property(
          "yaw_samples_rad", [](const MapData& d) { return vectorToArray(d.yaw_samples_rad); },
          [](MapData& d, py::handle value) {
            const Float64Input input = asFloat64(value, "yaw_samples_rad");
            if (input.shape.size() != 1) {
              failData(map::MapFileErrorCode::kCountMismatch,
                       "yaw_samples_rad must be 1-D, got shape " + shapeText(input.shape));
            }
            d.yaw_samples_rad.assign(input.data, input.data + input.size());
          })
      .def_property(
          "node_begin",
          [](const MapData& d) {
            auto [array, data] = emptyArray<std::uint32_t>(static_cast<py::ssize_t>(d.node_begin.size()), "uint32");
            std::copy(d.node_begin.begin(), d.node_begin.end(), data);
            return array;
          },
          [](MapData& d, py::handle value) { d.node_begin = nodeBeginFrom(value); })
      .def_property(
          "intervals_m",
          [](const MapData& d) {
            return vectorToArray(d.intervals_m).attr("reshape")(static_cast<py::ssize_t>(d.intervals_m.size() / 2), 2);
          },
          [](MapData& d, py::handle value) {
            const Float64Input input = asFloat64(value, "intervals_m");
            const bool empty = input.size() == 0;
            if (!empty && (input.shape.size() != 2 || input.shape[1] != 2)) {
              failData(map::MapFileErrorCode::kCountMismatch,
                       "intervals_m has shape " + shapeText(input.shape) + "; it must be (interval_count, 2)");
            }
            d.intervals_m.assign(input.data, input.data + input.size());
          })
      // The refinement section (format version 2, docs/map_format.md "Refinement"), flat.
      .def_property(
          "refinement_subdivisions", [](const MapData& d) { return d.refinement.subdivisions; },
          [](MapData& d, std::int32_t r) { d.refinement.subdivisions = r; })
      .def_property(
          "refined_cells",
          [](const MapData& d) {
            const auto& v = d.refinement.cells;
            auto [array, data] = emptyArray<std::uint32_t>(static_cast<py::ssize_t>(v.size()), "uint32");
            std::copy(v.begin(), v.end(), data);
            return array;
          },
          [](MapData& d, py::handle value) {
            d.refinement.cells = nodeBeginFrom(value, "refined_cells", map::MapFileErrorCode::kBadRefinement);
          })
      .def_property(
          "refinement_line_begin",
          [](const MapData& d) {
            const auto& v = d.refinement.line_begin;
            auto [array, data] = emptyArray<std::uint32_t>(static_cast<py::ssize_t>(v.size()), "uint32");
            std::copy(v.begin(), v.end(), data);
            return array;
          },
          [](MapData& d, py::handle value) {
            d.refinement.line_begin =
                nodeBeginFrom(value, "refinement_line_begin", map::MapFileErrorCode::kBadRefinement);
          })
      .def_property(
          "refinement_intervals_m",
          [](const MapData& d) {
            const auto& v = d.refinement.intervals_m;
            return vectorToArray(v).attr("reshape")(static_cast<py::ssize_t>(v.size() / 2), 2);
          },
          [](MapData& d, py::handle value) {
            const Float64Input input = asFloat64(value, "refinement_intervals_m");
            if (input.size() != 0 && (input.shape.size() != 2 || input.shape[1] != 2)) {
              failData(map::MapFileErrorCode::kBadRefinement, "refinement_intervals_m has shape " +
                                                                  shapeText(input.shape) +
                                                                  "; it must be (interval_count, 2)");
            }
            d.refinement.intervals_m.assign(input.data, input.data + input.size());
          })
      .def("cell_count", &MapData::cell_count)
      .def("cell_index", &MapData::cell_index, py::arg("i"), py::arg("j"), py::arg("k"))
      .def_static("sub_line_slot", &map::MapRefinement::subLineSlot, py::arg("a"), py::arg("b"), py::arg("r"),
                  "Slot of refined sub-node (a, b) among a refined cell's stored sub-lines; -1 for a corner.")
      .def("orientation_count", &MapData::orientation_count)
      .def("node_count", &MapData::node_count)
      .def("node_index", &MapData::node_index, py::arg("i"), py::arg("j"), py::arg("k"))
      .def("__repr__", [](const MapData& d) {
        std::ostringstream text;
        text << "MapData(robot=" << d.robot.robot_name << ", yaw samples=" << d.yaw_samples_rad.size()
             << ", d nodes=" << d.d_grid.count << ", z nodes=" << d.z_grid.count
             << ", intervals=" << d.intervals_m.size() / 2 << ")";
        return text.str();
      });

  m.attr("MAP_FORMAT_VERSION") = map::kMapFormatVersion;
  m.attr("MAP_FORMAT_VERSION_REFINED") = map::kMapFormatVersionRefined;
  m.def(
      "map_file_error_codes",
      [] {
        std::vector<std::string> names;
        // The enum is contiguous from kFileNotFound to kWriteFailed (map_file.hpp).
        for (int c = static_cast<int>(map::MapFileErrorCode::kFileNotFound);
             c <= static_cast<int>(map::MapFileErrorCode::kWriteFailed); ++c) {
          names.emplace_back(map::toString(static_cast<map::MapFileErrorCode>(c)));
        }
        return names;
      },
      "Every MapFileError code name (hwall::map::toString), in enum order.");
  m.def("canonical_map_json", &map::canonicalMapJson, py::arg("json_text"),
        "The canonical form a map header stores this JSON in (docs/map_format.md); raises MapFileError.");
  m.def(
      "read_map_file", [](py::handle path) { return map::readMapFile(pathString(path)); }, py::arg("path"),
      "Reads and validates a .hwmap file; raises hwall_py.maps.MapFileError naming the problem.");
  m.def(
      "write_map_file", [](py::handle path, const MapData& data) { map::writeMapFile(pathString(path), data); },
      py::arg("path"), py::arg("data"), "Validates and atomically writes a .hwmap file (C++ writer).");
  m.def("validate_map_data", &map::validateMapData, py::arg("data"),
        "Applies every rule of a map file to an in-memory MapData; raises MapFileError.");
  m.def(
      "encode_map_file",
      [](const MapData& data) {
        const std::vector<std::uint8_t> bytes = map::encodeMapFile(data);
        return py::bytes(reinterpret_cast<const char*>(bytes.data()), bytes.size());
      },
      py::arg("data"), "The bytes of the .hwmap file holding `data` (C++ encoder).");
  m.def(
      "decode_map_file",
      [](const py::bytes& bytes, const std::string& source_name) {
        const std::string text = bytes;
        return map::decodeMapFile(std::vector<std::uint8_t>(text.begin(), text.end()), source_name);
      },
      py::arg("data"), py::arg("source_name") = "<bytes>", "Validates and decodes .hwmap bytes (C++ decoder).");

  py::enum_<LookupStatus>(m, "LookupStatus")
      .value("REACHABLE", LookupStatus::kReachable)
      .value("UNREACHABLE", LookupStatus::kUnreachable)
      .value("OUTSIDE_GRID", LookupStatus::kOutsideGrid)
      .value("INVALID_INPUT", LookupStatus::kInvalidInput);

  py::enum_<LookupRule>(m, "LookupRule", "Which claim a cell makes between its nodes (map_lookup.hpp step 5).")
      .value("INTERPOLATED", LookupRule::kInterpolated)
      .value("FOUR_CORNER", LookupRule::kFourCorner);

  py::class_<LookupResult>(m, "LookupResult", "One lookup's answer (see map_lookup.hpp for the semantics).")
      .def_readonly("status", &LookupResult::status)
      .def_readonly("reachable", &LookupResult::reachable)
      .def_readonly("sample_index", &LookupResult::sample_index)
      .def_readonly("sample_yaw_rad", &LookupResult::sample_yaw_rad)
      .def_readonly("redirection_rad", &LookupResult::redirection_rad)
      .def_readonly("d_m", &LookupResult::d_m)
      .def_readonly("s_m", &LookupResult::s_m)
      .def_readonly("z_m", &LookupResult::z_m)
      .def_readonly("boundary_distance_m", &LookupResult::boundary_distance_m)
      .def("__repr__", &resultRepr);

  py::class_<SnapResult>(m, "SnapResult", "The yaw sample nearest to a wall yaw and the redirection.")
      .def_readonly("sample_index", &SnapResult::sample_index)
      .def_readonly("sample_yaw_rad", &SnapResult::sample_yaw_rad)
      .def_readonly("redirection_rad", &SnapResult::redirection_rad);

  py::class_<ReachabilityLookup>(
      m, "ReachabilityLookup",
      "Conservative lookup in a per-plane map (C++ hwall::map::ReachabilityLookup). Batch methods take "
      "yaw_rad (scalar or (N,)) and points (N, 3) in the base frame, any float array-like, and release the "
      "GIL while they run. margin_m None means the map's lookup_margin_m.")
      .def(py::init<MapData, LookupRule>(), py::arg("map_data"), py::arg("rule") = LookupRule::kInterpolated,
           "Validates the map (MapFileError) and precomputes the cells' claims under `rule`.")
      .def_property_readonly("rule", &ReachabilityLookup::rule)
      .def_property_readonly_static(
          "curvature_safety_factor", [](const py::object&) { return ReachabilityLookup::kCurvatureSafetyFactor; })
      .def_property_readonly_static(
          "step_second_difference_fraction",
          [](const py::object&) { return ReachabilityLookup::kStepSecondDifferenceFraction; })
      .def_property_readonly("map", &ReachabilityLookup::map, py::return_value_policy::copy,
                             "A copy of the map's MapData.")
      .def_property_readonly("default_margin_m", &ReachabilityLookup::defaultMarginM)
      .def_property_readonly_static(
          "normal_horizontal_tolerance",
          [](const py::object&) { return ReachabilityLookup::kNormalHorizontalTolerance; })
      .def_property_readonly("cell_count", [](const ReachabilityLookup& l) { return l.cellBegin().size() - 1; })
      .def_property_readonly("cell_interval_count",
                             [](const ReachabilityLookup& l) { return l.cellIntervals().size() / 2; })
      .def("snap", &ReachabilityLookup::snap, py::arg("yaw_rad"))
      .def(
          "lookup",
          [](const ReachabilityLookup& l, double yaw_rad, const std::vector<double>& p_BasePanel,
             const py::object& margin_m) {
            if (p_BasePanel.size() != 3) {
              throw py::value_error("p_BasePanel must have 3 elements (x, y, z), got " +
                                    std::to_string(p_BasePanel.size()));
            }
            return l.lookup(yaw_rad, Eigen::Vector3d(p_BasePanel[0], p_BasePanel[1], p_BasePanel[2]),
                            marginOrDefault(l, margin_m));
          },
          py::arg("yaw_rad"), py::arg("p_BasePanel"), py::arg("margin_m") = py::none(), "One query.")
      .def(
          "reachable_batch",
          [](const ReachabilityLookup& l, py::handle yaw_rad, py::handle points, const py::object& margin_m) {
            const QueryBatch batch = queryBatch(yaw_rad, points);
            const double margin = marginOrDefault(l, margin_m);
            auto out = emptyArray<std::uint8_t>(static_cast<py::ssize_t>(batch.count), "bool");
            LookupBatchOutput outputs;
            outputs.reachable = out.second;
            {
              py::gil_scoped_release release;
              l.lookupBatch(batch.yaw.data, batch.yaw_stride, batch.points.data, batch.count, margin, outputs);
            }
            return out.first;
          },
          py::arg("yaw_rad"), py::arg("points"), py::arg("margin_m") = py::none(),
          "bool (N,): reachable or not, nothing else (the fast path).")
      .def(
          "lookup_batch",
          [](const ReachabilityLookup& l, py::handle yaw_rad, py::handle points, const py::object& margin_m) {
            const QueryBatch batch = queryBatch(yaw_rad, points);
            const double margin = marginOrDefault(l, margin_m);
            LookupBatchOutput outputs;
            py::dict arrays = lookupArrays(batch.count, &outputs);
            {
              py::gil_scoped_release release;
              l.lookupBatch(batch.yaw.data, batch.yaw_stride, batch.points.data, batch.count, margin, outputs);
            }
            return arrays;
          },
          py::arg("yaw_rad"), py::arg("points"), py::arg("margin_m") = py::none(),
          "dict of (N,) arrays named like LookupResult's fields; status as uint8 LookupStatus values.")
      .def(
          "lookup_pose_batch",
          [](const ReachabilityLookup& l, py::handle X_BasePanel, const py::object& margin_m) {
            const Float64Input poses = asFloat64(X_BasePanel, "X_BasePanel");
            const bool single = poses.shape.size() == 2 && poses.shape[0] == 4 && poses.shape[1] == 4;
            const bool many = poses.shape.size() == 3 && poses.shape[1] == 4 && poses.shape[2] == 4;
            if (!single && !many) {
              throw py::value_error("X_BasePanel must have shape (N, 4, 4) or (4, 4) (homogeneous poses of the "
                                    "panel in the base frame), got shape " +
                                    shapeText(poses.shape));
            }
            const std::size_t count = single ? 1 : static_cast<std::size_t>(poses.shape[0]);
            const double margin = marginOrDefault(l, margin_m);
            LookupBatchOutput outputs;
            py::dict arrays = lookupArrays(count, &outputs);
            {
              py::gil_scoped_release release;
              l.lookupPoseBatch(poses.data, count, margin, outputs);
            }
            return arrays;
          },
          py::arg("X_BasePanel"), py::arg("margin_m") = py::none(),
          "Like lookup_batch, the yaw from each pose's z axis (which must be horizontal); (4, 4) is a batch of one.")
      .def(
          "snap_batch",
          [](const ReachabilityLookup& l, py::handle yaw_rad) {
            const Float64Input yaws = asFloat64(yaw_rad, "yaw_rad");
            if (yaws.shape.size() > 1) {
              throw py::value_error("yaw_rad must be a scalar or 1-D, got shape " + shapeText(yaws.shape));
            }
            const auto count = yaws.size();
            auto index = emptyArray<std::int32_t>(count, "int32");
            auto sample = emptyArray<double>(count, "float64");
            auto redirection = emptyArray<double>(count, "float64");
            {
              py::gil_scoped_release release;
              l.snapBatch(yaws.data, static_cast<std::size_t>(count), index.second, sample.second,
                          redirection.second);
            }
            return py::make_tuple(index.first, sample.first, redirection.first);
          },
          py::arg("yaw_rad"), "(sample_index int32, sample_yaw_rad, redirection_rad), each flat (N,).");
}

}  // namespace hwall::python
