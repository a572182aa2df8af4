// The touch metrics of a haptic session, defined once (docs/session_report.md, "Definitions"):
// the benchmark (bench/haptic_controller.cpp) and the session report
// (hwall_py/session/report.py, through hwall_py._core.eval) both compute every per-touch
// figure here, from the same three time series, so that they agree on the same recording:
// - status: the controller's HapticStatus (100 Hz from the node; every tick in the bench),
// - truth: the simulator's SimTruth (1 kHz): the palm's true force and contact,
// - target: the VR side's HapticTarget messages.
// Plain structs of columns (one entry per message, times in sim seconds, sorted), no ROS, no
// DART. Statuses hold until the next one ("at time t" = the last status stamped at or
// before t); the truth is judged through a centred median (DART's contact flickers).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace hwall::eval {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct StatusSeries {
  std::vector<double> t_s;
  std::vector<std::int64_t> mode;       // HapticStatus mode constants (hwall::control::Mode)
  std::vector<std::int64_t> target_id;
  std::vector<std::int64_t> reachable;  // 0 / 1
  std::vector<std::int64_t> in_contact;
  std::vector<std::int64_t> board_arrived;
  std::vector<double> normal_force_N;         // the momentum observer's f_perp
  std::vector<double> normal_force_static_N;  // the static estimator's f_perp
  std::vector<Eigen::Vector3d> p_BasePanel_m;  // measured panel centre (base frame)
  std::vector<Eigen::Vector3d> p_BasePanelRef_m;
  std::vector<Eigen::Vector3d> n_BasePanelRef;  // the reference's board normal
  std::vector<double> panel_speed_mps;
  std::vector<double> door_angle_rad;
  std::vector<double> door_displacement_m;
  std::vector<double> contact_time_s;  // state time of the last contact onset (< 0: none)
  std::size_t size() const { return t_s.size(); }
};

struct TruthSeries {
  std::vector<double> t_s;
  std::vector<double> f_normal_N;  // -f_Panel.z: the palm's push into the board
  std::vector<std::int64_t> in_contact;
  std::vector<Eigen::Vector3d> p_BasePalm_m;
  std::size_t size() const { return t_s.size(); }
};

struct TargetSeries {
  std::vector<double> t_s;
  std::vector<std::int64_t> kind;  // HapticTarget kind: a wall or door (MetricsParams) is a touch; others are not
  std::vector<std::int64_t> target_id;
  std::vector<Eigen::Vector3d> p_BaseContact_m;
  std::vector<double> door_stiffness_N_per_m;
  std::vector<double> door_damping_Ns_per_m;
  std::size_t size() const { return t_s.size(); }
};

struct SessionSeries {
  StatusSeries status;
  TruthSeries truth;
  TargetSeries target;
};

// Every tolerance of the definitions. The mode values are the message's (the caller passes
// HapticStatus.HOLD / DOOR, or hwall::control::Mode); they have no default on purpose.
struct MetricsParams {
  std::int64_t hold_mode = -1;
  std::int64_t door_mode = -1;
  std::int64_t wall_kind = -1;  // HapticTarget.STATIC_WALL (hwall::control::TargetKind::kStaticWall)
  std::int64_t door_kind = -1;  // HapticTarget.DOOR
  double contact_threshold_N = 3.0;  // the controller's contact_threshold_N
  int force_median_samples = 5;      // centred median of the truth (odd)
  double status_lag_s = 0.5;         // statuses of a touch: up to this long after its window
  double fit_max_speed_mps = 0.01;   // stiffness fit: the board nearly still
  int fit_min_samples = 5;
  double fit_min_force_span_N = 3.0;
  double door_half_window_s = 0.010;  // triangular window of the door's true force
  double door_swing_min_dx_m = 1e-3;
  double door_closing_rate_mps = 0.01;
  double door_tolerance_fraction = 0.05;
  double door_tolerance_N = 0.5;
  double quasi_static_min_N = 2.0;
  double quasi_static_max_N = 40.0;
  double quasi_static_speed_mps = 0.01;
};
// Every problem of the params, one line each (empty: valid).
std::vector<std::string> validateMetricsParams(const MetricsParams& p);

struct TouchWindow {
  std::int64_t target_id = 0;
  std::int64_t kind = 0;
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
};

// The touches of a session: one per target_id of a wall or door target, from its first
// message to the next message of another id or kind (the last: the end of the recording),
// stretched to the end of a true contact that began inside it. In order of appearance.
std::vector<TouchWindow> touchWindows(const SessionSeries& s, const MetricsParams& p);

struct TouchMetrics {
  TouchWindow window;
  int reachable = -1;   // most of the touch's statuses said reachable (1/0); -1: no status named it
  bool touched = false;  // a true contact began within the touch
  double contact_onset_s = kNaN;         // first truth sample of the first contact run
  int in_place = -1;                     // board_arrived in the last status before the onset (-1: none)
  double contact_speed_mps = kNaN;       // panel_speed_mps of that status
  double colocation_mm = kNaN;           // |p_panel - p_contact| of that status and the target
  double colocation_normal_mm = kNaN;    // n_ref . (p_panel - p_contact): > 0 in front of the wall
  double colocation_inplane_mm = kNaN;
  double peak_force_true_N = kNaN;       // max of the median-filtered truth over the touch
  double peak_force_true_raw_N = kNaN;   // max of the raw truth (impacts included)
  double peak_force_observer_N = kNaN;
  double peak_force_static_N = kNaN;
  double deflection_mm = kNaN;           // n_ref . (p_ref - p) at the status of the largest true force
  double deflection_max_mm = kNaN;
  double stiffness_N_per_m = kNaN;       // walls: 1 / slope of deflection on true force
  int stiffness_samples = 0;
  double threshold_crossed_s = kNaN;     // first truth sample whose median is >= the threshold
  double threshold_crossed_raw_s = kNaN; // first truth sample whose raw force is >= the threshold
  double detected_s = kNaN;              // contact_time of the first status in contact
  double detection_delay_ms = kNaN;
  double palm_to_contact_point_mm = kNaN;
  double door_stiffness_N_per_m = kNaN;
  double door_final_deg = kNaN;
  double door_max_deg = kNaN;
  double door_error_max_N = kNaN;
  double door_error_pct = kNaN;
  int door_within_tolerance = -1;        // -1: not a door or no swing
  std::vector<std::string> notes;
};

TouchMetrics analyseTouch(const SessionSeries& s, const TouchWindow& window, const MetricsParams& p);

struct SessionMetrics {
  std::vector<TouchMetrics> touches;
  double contact_speed_p99_mps = kNaN;   // nearest-rank p99 over the touched touches
  double detection_delay_max_ms = kNaN;
  double force_rms_observer_N = kNaN;    // static holds in true contact, 2..40 N, board still
  double force_rms_static_N = kNaN;
  int quasi_static_samples = 0;
};

// Every touch of touchWindows(s) and the session figures.
SessionMetrics analyseSession(const SessionSeries& s, const MetricsParams& p);

// ---- the building blocks (also for plots) ----------------------------------------------

// Centred running median over `samples` (odd) consecutive values; within samples / 2 of an
// end the window shrinks symmetrically (to 1 at the ends).
std::vector<double> medianFilter(const std::vector<double>& values, int samples);
// Linear interpolation of (t, v) at `at` (held at the ends, like numpy.interp).
std::vector<double> interpolate(const std::vector<double>& t_s, const std::vector<double>& v,
                                const std::vector<double>& at_s);
// Triangular-window mean of values about each time in at_s: weight 1 - |t - at| /
// (half_window_s + one sample period) within half_window_s (+ half a period); NaN where no
// sample is inside. Keeps the impulse of DART's contact flicker where a median would not.
std::vector<double> triangularMeanAt(const std::vector<double>& t_s, const std::vector<double>& values,
                                     const std::vector<double>& at_s, double half_window_s);
// The true force at each status: the median-filtered truth interpolated at its stamp.
std::vector<double> trueForceAtStatuses(const SessionSeries& s, const MetricsParams& p);
// Whether the truth held at each status (the last sample at or before it) is in contact.
std::vector<std::int64_t> trueContactAtStatuses(const SessionSeries& s);
// Deflection n_ref . (p_ref - p) of each status (m).
std::vector<double> deflection_m(const StatusSeries& st);
// Which statuses measure a wall's stiffness: in true contact, HOLD, force >= threshold,
// board slower than fit_max_speed_mps.
std::vector<std::int64_t> stiffnessSampleMask(const SessionSeries& s, const std::vector<double>& f_at_status_N,
                                              const std::vector<std::int64_t>& contact_at_status,
                                              const MetricsParams& p);
// Nearest-rank percentile (q in [0, 1]) of the finite values; NaN if none.
double percentile(std::vector<double> values, double q);

}  // namespace hwall::eval
