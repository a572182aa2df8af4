// hwall_py._core.eval: the touch metrics of hwall/eval/touch_metrics.hpp for the session
// report (hwall_py/session/report.py). Thin: converts a recording's numpy columns (the
// names of hwall_py.session.record.STREAMS) into the C++ series and the results back; every
// definition lives in hwall_core, where the benchmark uses it too.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "bindings.hpp"
#include "hwall/eval/touch_metrics.hpp"

namespace py = pybind11;

namespace hwall::python {
namespace {

using eval::MetricsParams;
using eval::SessionMetrics;
using eval::SessionSeries;
using eval::TouchMetrics;
using eval::TouchWindow;

py::array column(const py::dict& stream, const char* stream_name, const char* name) {
  if (!stream.contains(name)) {
    throw py::value_error(std::string("touch metrics: the ") + stream_name + " stream lacks the column '" + name +
                          "' (see hwall_py.session.record.STREAMS)");
  }
  return py::reinterpret_borrow<py::object>(stream[name]);
}

std::vector<double> doubles(const py::dict& stream, const char* stream_name, const char* name) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(column(stream, stream_name, name));
  if (!a || a.ndim() != 1) throw py::value_error(std::string("touch metrics: ") + stream_name + "." + name + " must be a 1-D array of numbers");
  return std::vector<double>(a.data(), a.data() + a.size());
}

std::vector<std::int64_t> integers(const py::dict& stream, const char* stream_name, const char* name) {
  const auto a =
      py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(column(stream, stream_name, name));
  if (!a || a.ndim() != 1) throw py::value_error(std::string("touch metrics: ") + stream_name + "." + name + " must be a 1-D array of integers");
  return std::vector<std::int64_t>(a.data(), a.data() + a.size());
}

std::vector<Eigen::Vector3d> points(const py::dict& stream, const char* stream_name, const char* name) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(column(stream, stream_name, name));
  if (!a || a.ndim() != 2 || a.shape(1) != 3) {
    throw py::value_error(std::string("touch metrics: ") + stream_name + "." + name + " must be an (N, 3) array");
  }
  std::vector<Eigen::Vector3d> out(static_cast<std::size_t>(a.shape(0)));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = Eigen::Vector3d(a.at(i, 0), a.at(i, 1), a.at(i, 2));
  return out;
}

SessionSeries makeSeries(const py::dict& status, const py::dict& truth, const py::dict& target) {
  SessionSeries s;
  eval::StatusSeries& st = s.status;
  st.t_s = doubles(status, "status", "t_s");
  st.mode = integers(status, "status", "mode");
  st.target_id = integers(status, "status", "target_id");
  st.reachable = integers(status, "status", "reachable");
  st.in_contact = integers(status, "status", "in_contact");
  st.board_arrived = integers(status, "status", "board_arrived");
  st.normal_force_N = doubles(status, "status", "normal_force_n");
  st.normal_force_static_N = doubles(status, "status", "normal_force_static_n");
  st.p_BasePanel_m = points(status, "status", "p_panel_m");
  st.p_BasePanelRef_m = points(status, "status", "p_ref_m");
  st.n_BasePanelRef = points(status, "status", "n_ref");
  st.panel_speed_mps = doubles(status, "status", "panel_speed_mps");
  st.door_angle_rad = doubles(status, "status", "door_angle_rad");
  st.door_displacement_m = doubles(status, "status", "door_displacement_m");
  st.contact_time_s = doubles(status, "status", "contact_time_s");
  eval::TruthSeries& tr = s.truth;
  tr.t_s = doubles(truth, "truth", "t_s");
  // SimTruth's force is the palm's on the board in panel axes (z = outward normal): the push
  // into the board is -z (touch_metrics.hpp, TruthSeries::f_normal_N).
  for (const Eigen::Vector3d& f : points(truth, "truth", "f_panel_n")) tr.f_normal_N.push_back(-f.z());
  tr.in_contact = integers(truth, "truth", "in_contact");
  tr.p_BasePalm_m = points(truth, "truth", "p_palm_m");
  eval::TargetSeries& tg = s.target;
  tg.t_s = doubles(target, "target", "t_s");
  tg.kind = integers(target, "target", "kind");
  tg.target_id = integers(target, "target", "target_id");
  tg.p_BaseContact_m = points(target, "target", "p_contact_m");
  tg.door_stiffness_N_per_m = doubles(target, "target", "door_k_n_per_m");
  tg.door_damping_Ns_per_m = doubles(target, "target", "door_b_n_s_per_m");
  const auto same = [](std::size_t n, std::initializer_list<std::size_t> sizes) {
    for (std::size_t k : sizes) if (k != n) return false;
    return true;
  };
  if (!same(st.t_s.size(), {st.mode.size(), st.target_id.size(), st.reachable.size(), st.in_contact.size(),
                            st.board_arrived.size(), st.normal_force_N.size(), st.normal_force_static_N.size(),
                            st.p_BasePanel_m.size(), st.p_BasePanelRef_m.size(), st.n_BasePanelRef.size(),
                            st.panel_speed_mps.size(), st.door_angle_rad.size(), st.door_displacement_m.size(),
                            st.contact_time_s.size()}) ||
      !same(tr.t_s.size(), {tr.f_normal_N.size(), tr.in_contact.size(), tr.p_BasePalm_m.size()}) ||
      !same(tg.t_s.size(), {tg.kind.size(), tg.target_id.size(), tg.p_BaseContact_m.size(),
                            tg.door_stiffness_N_per_m.size(), tg.door_damping_Ns_per_m.size()})) {
    throw py::value_error("touch metrics: the columns of a stream differ in length (one row per message)");
  }
  return s;
}

py::array_t<double> toArray(const std::vector<double>& v) { return py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data()); }
py::array_t<bool> toBools(const std::vector<std::int64_t>& v) {
  py::array_t<bool> out(static_cast<py::ssize_t>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) out.mutable_at(static_cast<py::ssize_t>(i)) = v[i] != 0;
  return out;
}
py::object tristate(int v) { return v < 0 ? py::object(py::none()) : py::object(py::bool_(v != 0)); }

}  // namespace

void bindEval(py::module_& root) {
  py::module_ m = root.def_submodule("eval", "touch metrics of a recorded session (hwall/eval/touch_metrics.hpp)");

  py::class_<SessionSeries>(m, "SessionSeries",
                            "The three streams of a recording (dicts of numpy columns named as in "
                            "hwall_py.session.record.STREAMS).")
      .def(py::init(&makeSeries), py::arg("status"), py::arg("truth"), py::arg("target"));

  py::class_<MetricsParams>(m, "MetricsParams", "Every tolerance of the metric definitions (docs/session_report.md).")
      .def(py::init([](std::int64_t hold_mode, std::int64_t door_mode, std::int64_t wall_kind, std::int64_t door_kind,
                       double contact_threshold_n) {
             MetricsParams p;
             p.hold_mode = hold_mode;
             p.door_mode = door_mode;
             p.wall_kind = wall_kind;
             p.door_kind = door_kind;
             p.contact_threshold_N = contact_threshold_n;
             return p;
           }),
           py::arg("hold_mode"), py::arg("door_mode"), py::arg("wall_kind"), py::arg("door_kind"),
           py::arg("contact_threshold_n"))
      .def_readwrite("wall_kind", &MetricsParams::wall_kind)
      .def_readwrite("door_kind", &MetricsParams::door_kind)
      .def_readwrite("hold_mode", &MetricsParams::hold_mode)
      .def_readwrite("door_mode", &MetricsParams::door_mode)
      .def_readwrite("contact_threshold_n", &MetricsParams::contact_threshold_N)
      .def_readwrite("force_median_samples", &MetricsParams::force_median_samples)
      .def_readwrite("status_lag_s", &MetricsParams::status_lag_s)
      .def_readwrite("fit_max_speed_mps", &MetricsParams::fit_max_speed_mps)
      .def_readwrite("fit_min_samples", &MetricsParams::fit_min_samples)
      .def_readwrite("fit_min_force_span_n", &MetricsParams::fit_min_force_span_N)
      .def_readwrite("door_half_window_s", &MetricsParams::door_half_window_s)
      .def_readwrite("door_swing_min_dx_m", &MetricsParams::door_swing_min_dx_m)
      .def_readwrite("door_closing_rate_mps", &MetricsParams::door_closing_rate_mps)
      .def_readwrite("door_tolerance_fraction", &MetricsParams::door_tolerance_fraction)
      .def_readwrite("door_tolerance_n", &MetricsParams::door_tolerance_N)
      .def_readwrite("quasi_static_min_n", &MetricsParams::quasi_static_min_N)
      .def_readwrite("quasi_static_max_n", &MetricsParams::quasi_static_max_N)
      .def_readwrite("quasi_static_speed_mps", &MetricsParams::quasi_static_speed_mps);

  py::class_<TouchMetrics>(m, "TouchMetrics", "The figures of one touch (see TouchMetrics in touch_metrics.hpp).")
      .def_property_readonly("target_id", [](const TouchMetrics& t) { return t.window.target_id; })
      .def_property_readonly("kind", [](const TouchMetrics& t) { return t.window.kind; })
      .def_property_readonly("t_begin_s", [](const TouchMetrics& t) { return t.window.t_begin_s; })
      .def_property_readonly("t_end_s", [](const TouchMetrics& t) { return t.window.t_end_s; })
      .def_property_readonly("reachable", [](const TouchMetrics& t) { return tristate(t.reachable); })
      .def_readonly("touched", &TouchMetrics::touched)
      .def_readonly("contact_onset_s", &TouchMetrics::contact_onset_s)
      .def_property_readonly("in_place", [](const TouchMetrics& t) { return tristate(t.in_place); })
      .def_readonly("contact_speed_mps", &TouchMetrics::contact_speed_mps)
      .def_readonly("colocation_mm", &TouchMetrics::colocation_mm)
      .def_readonly("colocation_normal_mm", &TouchMetrics::colocation_normal_mm)
      .def_readonly("colocation_inplane_mm", &TouchMetrics::colocation_inplane_mm)
      .def_readonly("peak_force_true_n", &TouchMetrics::peak_force_true_N)
      .def_readonly("peak_force_true_raw_n", &TouchMetrics::peak_force_true_raw_N)
      .def_readonly("peak_force_observer_n", &TouchMetrics::peak_force_observer_N)
      .def_readonly("peak_force_static_n", &TouchMetrics::peak_force_static_N)
      .def_readonly("deflection_mm", &TouchMetrics::deflection_mm)
      .def_readonly("deflection_max_mm", &TouchMetrics::deflection_max_mm)
      .def_readonly("stiffness_n_per_m", &TouchMetrics::stiffness_N_per_m)
      .def_readonly("stiffness_samples", &TouchMetrics::stiffness_samples)
      .def_readonly("threshold_crossed_s", &TouchMetrics::threshold_crossed_s)
      .def_readonly("threshold_crossed_raw_s", &TouchMetrics::threshold_crossed_raw_s)
      .def_readonly("detected_s", &TouchMetrics::detected_s)
      .def_readonly("detection_delay_ms", &TouchMetrics::detection_delay_ms)
      .def_readonly("palm_to_contact_point_mm", &TouchMetrics::palm_to_contact_point_mm)
      .def_readonly("door_stiffness_n_per_m", &TouchMetrics::door_stiffness_N_per_m)
      .def_readonly("door_final_deg", &TouchMetrics::door_final_deg)
      .def_readonly("door_max_deg", &TouchMetrics::door_max_deg)
      .def_readonly("door_error_max_n", &TouchMetrics::door_error_max_N)
      .def_readonly("door_error_pct", &TouchMetrics::door_error_pct)
      .def_property_readonly("door_within_tolerance", [](const TouchMetrics& t) { return tristate(t.door_within_tolerance); })
      .def_readonly("notes", &TouchMetrics::notes);

  py::class_<SessionMetrics>(m, "SessionMetrics")
      .def_readonly("touches", &SessionMetrics::touches)
      .def_readonly("contact_speed_p99_mps", &SessionMetrics::contact_speed_p99_mps)
      .def_readonly("detection_delay_max_ms", &SessionMetrics::detection_delay_max_ms)
      .def_readonly("force_rms_observer_n", &SessionMetrics::force_rms_observer_N)
      .def_readonly("force_rms_static_n", &SessionMetrics::force_rms_static_N)
      .def_readonly("quasi_static_samples", &SessionMetrics::quasi_static_samples);

  m.def("analyse_session", [](const SessionSeries& s, const MetricsParams& p) {
    try {
      return eval::analyseSession(s, p);
    } catch (const std::invalid_argument& e) {
      throw py::value_error(e.what());
    }
  }, py::arg("series"), py::arg("params"), "Every touch's figures and the session's (touch_metrics.hpp).");
  m.def("true_force_at_statuses", [](const SessionSeries& s, const MetricsParams& p) { return toArray(eval::trueForceAtStatuses(s, p)); },
        py::arg("series"), py::arg("params"), "The median-filtered true force interpolated at each status (N).");
  m.def("true_contact_at_statuses", [](const SessionSeries& s) { return toBools(eval::trueContactAtStatuses(s)); },
        py::arg("series"), "Whether the truth held at each status is in contact.");
  m.def("deflection_m", [](const SessionSeries& s) { return toArray(eval::deflection_m(s.status)); }, py::arg("series"),
        "n_ref . (p_ref - p) of each status (m): positive into the wall.");
  m.def("stiffness_sample_mask",
        [](const SessionSeries& s, const std::vector<double>& f, const std::vector<std::int64_t>& contact,
           const MetricsParams& p) {
          if (f.size() != s.status.size() || contact.size() != s.status.size())
            throw py::value_error("stiffness_sample_mask: one force and one contact flag per status");
          return toBools(eval::stiffnessSampleMask(s, f, contact, p));
        },
        py::arg("series"), py::arg("f_at_status_n"), py::arg("contact_at_status"), py::arg("params"),
        "Which statuses the wall stiffness fit uses.");
  m.def("triangular_mean_at",
        [](const std::vector<double>& t, const std::vector<double>& v, const std::vector<double>& at, double half_s) {
          if (t.size() != v.size()) throw py::value_error("triangular_mean_at: t_s and values differ in length");
          return toArray(eval::triangularMeanAt(t, v, at, half_s));
        },
        py::arg("t_s"), py::arg("values"), py::arg("at_s"), py::arg("half_window_s"),
        "Triangular-window mean about each time of at_s (the door's true force).");
  m.def("median_filter", [](const std::vector<double>& v, int samples) { return toArray(eval::medianFilter(v, samples)); },
        py::arg("values"), py::arg("samples"), "Centred running median over an odd number of samples (shrinking symmetrically at the ends).");
  m.def("percentile", &eval::percentile, py::arg("values"), py::arg("q"),
        "Nearest-rank percentile (q in [0, 1]) of the finite values; NaN if none.");
}

}  // namespace hwall::python
