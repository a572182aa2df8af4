#include "hwall/eval/touch_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace hwall::eval {
namespace {

// Index of the last sample stamped at or before t (-1: none yet).
long heldIndex(const std::vector<double>& t_s, double t) {
  return static_cast<long>(std::upper_bound(t_s.begin(), t_s.end(), t) - t_s.begin()) - 1;
}
// Index of the last sample stamped strictly before t (-1: none).
long indexBefore(const std::vector<double>& t_s, double t) {
  return static_cast<long>(std::lower_bound(t_s.begin(), t_s.end(), t) - t_s.begin()) - 1;
}

// numpy.median: the mean of the two middle values for an even count.
double medianOf(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const std::size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + static_cast<long>(n / 2), v.end());
  const double upper = v[n / 2];
  if (n % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + static_cast<long>(n / 2)));
}

// n_ref . (p_ref - p) of status i: positive when the board gave way into the wall.
double deflectionAt(const StatusSeries& st, std::size_t i) {
  return st.n_BasePanelRef[i].dot(st.p_BasePanelRef_m[i] - st.p_BasePanel_m[i]);
}

double medianPeriod_s(const std::vector<double>& t_s) {
  if (t_s.size() < 2) return kNaN;
  std::vector<double> d(t_s.size() - 1);
  for (std::size_t i = 0; i + 1 < t_s.size(); ++i) d[i] = t_s[i + 1] - t_s[i];
  return medianOf(std::move(d));
}

// numpy.gradient(y, x): second-order central differences inside, first-order at the ends.
std::vector<double> gradient(const std::vector<double>& y, const std::vector<double>& x) {
  const std::size_t n = y.size();
  std::vector<double> g(n, 0.0);
  if (n < 2) return g;
  g[0] = (y[1] - y[0]) / (x[1] - x[0]);
  g[n - 1] = (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2]);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double hd = x[i] - x[i - 1], hs = x[i + 1] - x[i];
    g[i] = (hs * hs * y[i + 1] + (hd * hd - hs * hs) * y[i] - hd * hd * y[i - 1]) / (hs * hd * (hd + hs));
  }
  return g;
}

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// (onset, end) of the true contact runs; end is the first sample out of contact (or the
// last sample when the recording ends in contact).
std::vector<std::pair<double, double>> contactEpisodes(const TruthSeries& tr) {
  std::vector<std::pair<double, double>> out;
  const std::size_t n = tr.size();
  std::size_t i = 0;
  while (i < n) {
    std::size_t j = i;
    while (j < n && (tr.in_contact[j] != 0) == (tr.in_contact[i] != 0)) ++j;
    if (tr.in_contact[i]) out.emplace_back(tr.t_s[i], tr.t_s[std::min(j, n - 1)]);
    i = j;
  }
  return out;
}

double lastTime_s(const SessionSeries& s) {
  double t = -std::numeric_limits<double>::infinity();
  bool any = false;
  for (const std::vector<double>* v : {&s.status.t_s, &s.truth.t_s, &s.target.t_s}) {
    if (!v->empty()) {
      t = std::max(t, v->back());
      any = true;
    }
  }
  return any ? t : 0.0;
}

void doorFigures(TouchMetrics& m, const SessionSeries& s, const std::vector<double>& k_values,
                 const std::vector<double>& b_values, const std::vector<std::size_t>& c_idx, const MetricsParams& p) {
  const StatusSeries& st = s.status;
  if (!k_values.empty()) m.door_stiffness_N_per_m = medianOf(k_values);
  const double damping = b_values.empty() ? 0.0 : medianOf(b_values);
  if (!c_idx.empty()) {
    m.door_final_deg = st.door_angle_rad[c_idx.back()] * 180.0 / M_PI;
    double max_rad = -std::numeric_limits<double>::infinity();
    for (std::size_t i : c_idx) max_rad = std::max(max_rad, st.door_angle_rad[i]);
    m.door_max_deg = max_rad * 180.0 / M_PI;
  }
  std::vector<double> dx, t;
  std::vector<bool> swing;
  bool any = false;
  for (std::size_t i : c_idx) {
    dx.push_back(st.door_displacement_m[i]);
    t.push_back(st.t_s[i]);
    swing.push_back(st.mode[i] == p.door_mode && st.door_displacement_m[i] > p.door_swing_min_dx_m);
    any = any || swing.back();
  }
  if (!any) {
    m.notes.push_back("the door did not swing while touched");
    return;
  }
  const std::vector<double> rate = gradient(dx, t);
  any = false;
  for (std::size_t k = 0; k < swing.size(); ++k) {
    swing[k] = swing[k] && rate[k] > -p.door_closing_rate_mps;
    any = any || swing[k];
  }
  if (!any) {
    m.notes.push_back("the door did not open while touched");
    return;
  }
  // Only statuses whose whole force window lies in the swing: at the release the window
  // would mean the hand's last push with its letting go, while the door has barely moved
  // (the closer, not the law, takes over then); likewise the tap that starts the swing.
  {
    const std::vector<bool> opening = swing;
    std::size_t lo = 0, hi = 0;  // opening[lo, hi) is the window of status k
    for (std::size_t k = 0; k < swing.size(); ++k) {
      while (t[lo] < t[k] - p.door_half_window_s) ++lo;
      while (hi < t.size() && t[hi] <= t[k] + p.door_half_window_s) ++hi;
      const bool whole = t[k] - p.door_half_window_s >= t.front() && t[k] + p.door_half_window_s <= t.back();
      swing[k] = opening[k] && whole && std::all_of(opening.begin() + lo, opening.begin() + hi, [](bool b) { return b; });
    }
    if (std::none_of(swing.begin(), swing.end(), [](bool b) { return b; })) {
      m.notes.push_back("the door's swing was shorter than its force window");
      return;
    }
  }
  const std::vector<double> f = triangularMeanAt(s.truth.t_s, s.truth.f_normal_N, t, p.door_half_window_s);
  int no_truth = 0;
  for (std::size_t k = 0; k < swing.size(); ++k) {
    if (swing[k] && !std::isfinite(f[k])) {
      swing[k] = false;
      ++no_truth;
    }
  }
  if (no_truth > 0) {
    m.notes.push_back(std::to_string(no_truth) + " door swing statuses had no truth samples within " +
                      num(1e3 * p.door_half_window_s) + " ms and were left out");
  }
  double error_max = -1.0, pct_max = -1.0;
  bool within = true, counted = false;
  for (std::size_t k = 0; k < swing.size(); ++k) {
    if (!swing[k]) continue;
    counted = true;
    const double spring_N = m.door_stiffness_N_per_m * dx[k];
    const double error_N = std::abs(f[k] - (spring_N + damping * rate[k]));
    error_max = std::max(error_max, error_N);
    if (spring_N * p.door_tolerance_fraction > p.door_tolerance_N) pct_max = std::max(pct_max, 100.0 * error_N / spring_N);
    if (error_N > std::max(p.door_tolerance_fraction * spring_N, p.door_tolerance_N)) within = false;
  }
  if (!counted) return;
  m.door_error_max_N = error_max;
  if (pct_max >= 0.0) m.door_error_pct = pct_max;
  m.door_within_tolerance = within ? 1 : 0;
}

}  // namespace

std::vector<std::string> validateMetricsParams(const MetricsParams& p) {
  std::vector<std::string> problems;
  if (p.hold_mode < 0 || p.door_mode < 0 || p.hold_mode == p.door_mode) {
    problems.push_back("hold_mode and door_mode must be the message's HOLD and DOOR values (HapticStatus.HOLD, "
                       "HapticStatus.DOOR), got " + std::to_string(p.hold_mode) + " and " + std::to_string(p.door_mode));
  }
  if (p.wall_kind < 0 || p.door_kind < 0 || p.wall_kind == p.door_kind) {
    problems.push_back("wall_kind and door_kind must be the target message's STATIC_WALL and DOOR values, got " +
                       std::to_string(p.wall_kind) + " and " + std::to_string(p.door_kind));
  }
  if (!(p.contact_threshold_N > 0.0)) problems.push_back("contact_threshold_N must be > 0, got " + num(p.contact_threshold_N));
  if (p.force_median_samples < 1 || p.force_median_samples % 2 == 0) {
    problems.push_back("force_median_samples must be odd and >= 1, got " + std::to_string(p.force_median_samples));
  }
  if (!(p.door_half_window_s > 0.0)) problems.push_back("door_half_window_s must be > 0, got " + num(p.door_half_window_s));
  if (p.fit_min_samples < 2) problems.push_back("fit_min_samples must be >= 2");
  return problems;
}

std::vector<double> medianFilter(const std::vector<double>& values, int samples) {
  // Near the ends the window shrinks on both sides (it stays centred and odd), so that a
  // monotone signal passes unchanged there too.
  if (samples < 1 || samples % 2 == 0) {
    throw std::invalid_argument("medianFilter: samples must be odd and >= 1 (a centred window), got " +
                                std::to_string(samples));
  }
  const long n = static_cast<long>(values.size());
  std::vector<double> out(values.size());
  std::vector<double> window;
  for (long i = 0; i < n; ++i) {
    const long h = std::min<long>({samples / 2, i, n - 1 - i});
    window.assign(values.begin() + (i - h), values.begin() + (i + h + 1));
    std::nth_element(window.begin(), window.begin() + h, window.end());
    out[static_cast<std::size_t>(i)] = window[static_cast<std::size_t>(h)];
  }
  return out;
}

std::vector<double> interpolate(const std::vector<double>& t_s, const std::vector<double>& v,
                                const std::vector<double>& at_s) {
  std::vector<double> out(at_s.size(), kNaN);
  if (t_s.empty()) return out;
  for (std::size_t k = 0; k < at_s.size(); ++k) {
    const double t = at_s[k];
    if (t <= t_s.front()) {
      out[k] = v.front();
    } else if (t >= t_s.back()) {
      out[k] = v.back();
    } else {
      const std::size_t j = static_cast<std::size_t>(std::upper_bound(t_s.begin(), t_s.end(), t) - t_s.begin());
      const double t0 = t_s[j - 1], t1 = t_s[j];
      out[k] = t1 > t0 ? v[j - 1] + (v[j] - v[j - 1]) * (t - t0) / (t1 - t0) : v[j];
    }
  }
  return out;
}

std::vector<double> triangularMeanAt(const std::vector<double>& t_s, const std::vector<double>& values,
                                     const std::vector<double>& at_s, double half_window_s) {
  const double step_s = t_s.size() > 1 ? medianPeriod_s(t_s) : 1.0;
  std::vector<double> out(at_s.size(), kNaN);
  for (std::size_t k = 0; k < at_s.size(); ++k) {
    // Edges half a sample wide, so that rounding of the sample times does not take a sample
    // on one side and drop its mirror on the other.
    const auto lo = std::lower_bound(t_s.begin(), t_s.end(), at_s[k] - half_window_s - 0.5 * step_s) - t_s.begin();
    const auto hi = std::upper_bound(t_s.begin(), t_s.end(), at_s[k] + half_window_s + 0.5 * step_s) - t_s.begin();
    if (hi <= lo) continue;
    double sum = 0.0, weights = 0.0;
    for (auto j = lo; j < hi; ++j) {
      const double w = std::max(0.0, 1.0 - std::abs(t_s[static_cast<std::size_t>(j)] - at_s[k]) / (half_window_s + step_s));
      sum += w * values[static_cast<std::size_t>(j)];
      weights += w;
    }
    out[k] = sum / weights;
  }
  return out;
}

std::vector<double> trueForceAtStatuses(const SessionSeries& s, const MetricsParams& p) {
  return interpolate(s.truth.t_s, medianFilter(s.truth.f_normal_N, p.force_median_samples), s.status.t_s);
}

std::vector<std::int64_t> trueContactAtStatuses(const SessionSeries& s) {
  std::vector<std::int64_t> out(s.status.size(), 0);
  for (std::size_t i = 0; i < s.status.size(); ++i) {
    const long h = heldIndex(s.truth.t_s, s.status.t_s[i]);
    out[i] = h >= 0 && s.truth.in_contact[static_cast<std::size_t>(h)] ? 1 : 0;
  }
  return out;
}

std::vector<double> deflection_m(const StatusSeries& st) {
  std::vector<double> d(st.size());
  for (std::size_t i = 0; i < st.size(); ++i) d[i] = deflectionAt(st, i);
  return d;
}

std::vector<std::int64_t> stiffnessSampleMask(const SessionSeries& s, const std::vector<double>& f_at_status_N,
                                              const std::vector<std::int64_t>& contact_at_status,
                                              const MetricsParams& p) {
  std::vector<std::int64_t> out(s.status.size(), 0);
  for (std::size_t i = 0; i < s.status.size(); ++i) {
    out[i] = contact_at_status[i] && s.status.mode[i] == p.hold_mode && f_at_status_N[i] >= p.contact_threshold_N &&
                     s.status.panel_speed_mps[i] <= p.fit_max_speed_mps
                 ? 1
                 : 0;
  }
  return out;
}

double percentile(std::vector<double> values, double q) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const std::size_t rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::min(values.size() - 1, rank == 0 ? 0 : rank - 1)];
}

std::vector<TouchWindow> touchWindows(const SessionSeries& s, const MetricsParams& p) {
  const TargetSeries& tg = s.target;
  const double t_last = lastTime_s(s);
  std::vector<TouchWindow> windows;
  std::map<std::int64_t, std::size_t> by_id;
  std::size_t i = 0;
  while (i < tg.size()) {
    std::size_t j = i;
    while (j < tg.size() && tg.target_id[j] == tg.target_id[i] && tg.kind[j] == tg.kind[i]) ++j;
    if (tg.kind[i] == p.wall_kind || tg.kind[i] == p.door_kind) {
      const double t_end = j < tg.size() ? tg.t_s[j] : t_last;
      const auto found = by_id.find(tg.target_id[i]);
      if (found != by_id.end()) {
        windows[found->second].t_end_s = t_end;
      } else {
        by_id[tg.target_id[i]] = windows.size();
        windows.push_back(TouchWindow{tg.target_id[i], tg.kind[i], tg.t_s[i], t_end});
      }
    }
    i = j;
  }
  // A contact that began inside a touch belongs to it until it ends.
  for (const auto& [onset, end] : contactEpisodes(s.truth)) {
    for (TouchWindow& w : windows) {
      if (w.t_begin_s <= onset && onset < w.t_end_s) w.t_end_s = std::max(w.t_end_s, end);
    }
  }
  return windows;
}

TouchMetrics analyseTouch(const SessionSeries& s, const TouchWindow& w, const MetricsParams& p) {
  const StatusSeries& st = s.status;
  const TruthSeries& tr = s.truth;
  const TargetSeries& tg = s.target;
  TouchMetrics m;
  m.window = w;
  std::vector<std::size_t> tg_idx, tr_idx, s_idx;
  for (std::size_t i = 0; i < tg.size(); ++i)
    if (tg.target_id[i] == w.target_id && tg.kind[i] == w.kind) tg_idx.push_back(i);
  for (std::size_t i = 0; i < tr.size(); ++i)
    if (tr.t_s[i] >= w.t_begin_s && tr.t_s[i] <= w.t_end_s) tr_idx.push_back(i);
  for (std::size_t i = 0; i < st.size(); ++i)
    if (st.target_id[i] == w.target_id && st.t_s[i] >= w.t_begin_s && st.t_s[i] <= w.t_end_s + p.status_lag_s)
      s_idx.push_back(i);

  if (s_idx.empty()) {
    m.notes.push_back("no status refers to this target");
  } else {
    double reachable = 0.0;
    m.peak_force_observer_N = m.peak_force_static_N = -std::numeric_limits<double>::infinity();
    for (std::size_t i : s_idx) {
      reachable += st.reachable[i] ? 1.0 : 0.0;
      m.peak_force_observer_N = std::max(m.peak_force_observer_N, st.normal_force_N[i]);
      m.peak_force_static_N = std::max(m.peak_force_static_N, st.normal_force_static_N[i]);
    }
    m.reachable = reachable / static_cast<double>(s_idx.size()) > 0.5 ? 1 : 0;
  }

  // The target message of this touch in force at time t (its first before any).
  std::vector<double> tg_t;
  for (std::size_t i : tg_idx) tg_t.push_back(tg.t_s[i]);
  const auto targetAt = [&](double t) { return tg_idx[static_cast<std::size_t>(std::max(0L, heldIndex(tg_t, t)))]; };

  // Closest approach of the true palm to the target's predicted contact point.
  if (!tr_idx.empty() && !tg_idx.empty()) {
    double gap_m = std::numeric_limits<double>::infinity();
    for (std::size_t i : tr_idx) gap_m = std::min(gap_m, (tr.p_BasePalm_m[i] - tg.p_BaseContact_m[targetAt(tr.t_s[i])]).norm());
    m.palm_to_contact_point_mm = 1e3 * gap_m;
  }

  double onset_s = kNaN;
  for (const auto& [onset, end] : contactEpisodes(tr)) {
    if (w.t_begin_s <= onset && onset < w.t_end_s) {
      onset_s = onset;
      break;
    }
  }
  if (!std::isfinite(onset_s)) return m;
  m.touched = true;
  m.contact_onset_s = onset_s;

  const std::vector<double> f_med = medianFilter(tr.f_normal_N, p.force_median_samples);
  m.peak_force_true_N = m.peak_force_true_raw_N = -std::numeric_limits<double>::infinity();
  bool raw_crossed = false;
  for (std::size_t i : tr_idx) {
    m.peak_force_true_raw_N = std::max(m.peak_force_true_raw_N, tr.f_normal_N[i]);
    m.peak_force_true_N = std::max(m.peak_force_true_N, f_med[i]);
    if (!raw_crossed && tr.f_normal_N[i] >= p.contact_threshold_N) m.threshold_crossed_raw_s = tr.t_s[i];
    raw_crossed = raw_crossed || tr.f_normal_N[i] >= p.contact_threshold_N;
    if (!std::isfinite(m.threshold_crossed_s) && f_med[i] >= p.contact_threshold_N) m.threshold_crossed_s = tr.t_s[i];
  }

  // The board before the hand: the last status stamped before the true onset.
  const long before = indexBefore(st.t_s, onset_s);
  if (before >= 0 && st.target_id[static_cast<std::size_t>(before)] == w.target_id) {
    const std::size_t i = static_cast<std::size_t>(before);
    m.in_place = st.board_arrived[i] ? 1 : 0;
    m.contact_speed_mps = st.panel_speed_mps[i];
    if (!tg_idx.empty()) {
      const Eigen::Vector3d e = st.p_BasePanel_m[i] - tg.p_BaseContact_m[targetAt(onset_s)];
      const Eigen::Vector3d& n = st.n_BasePanelRef[i];
      m.colocation_mm = 1e3 * e.norm();
      m.colocation_normal_mm = 1e3 * n.dot(e);
      m.colocation_inplane_mm = 1e3 * (e - n * n.dot(e)).norm();
    }
  } else {
    m.in_place = 0;
    m.notes.push_back("no status of this target before the contact onset");
  }

  // Detection: the controller's onset (its state time) of the first status in contact.
  if (raw_crossed && !std::isfinite(m.threshold_crossed_s)) {
    m.notes.push_back("the true force passed " + num(p.contact_threshold_N) + " N only in spikes of at most " +
                      std::to_string(p.force_median_samples / 2) + " samples (the " +
                      std::to_string(p.force_median_samples) + "-sample median stays below)");
  }
  long detected = -1;
  for (std::size_t i : s_idx) {
    if (st.in_contact[i]) {
      detected = static_cast<long>(i);
      break;
    }
  }
  if (detected >= 0) {
    const std::size_t j = static_cast<std::size_t>(detected);
    m.detected_s = st.contact_time_s[j] >= 0.0 ? st.contact_time_s[j] : st.t_s[j];
    if (!raw_crossed) m.notes.push_back("contact detected but the true force never reached " + num(p.contact_threshold_N) + " N");
  } else if (raw_crossed) {
    m.notes.push_back("the controller never detected the contact");
  }
  // The delay counts from the push's threshold crossing (its median). A controller that
  // called contact earlier, during the true contact and after the raw force had passed the
  // threshold, detected the palm's impact (a real force of 1 to 2 ms, which the median
  // removes): its delay counts from that impact. Before the hand, or before any raw force
  // above the threshold, the delay stays negative: a contact called without the force.
  double reference_s = m.threshold_crossed_s;
  if (m.detected_s < m.threshold_crossed_s && m.detected_s >= onset_s && m.threshold_crossed_raw_s <= m.detected_s) {
    reference_s = m.threshold_crossed_raw_s;
    m.notes.push_back("detected at the palm's impact (the raw true force passed " + num(p.contact_threshold_N) +
                      " N at " + num(m.threshold_crossed_raw_s) + " s, its median only at " +
                      num(m.threshold_crossed_s) + " s)");
  }
  m.detection_delay_ms = 1e3 * (m.detected_s - reference_s);

  // Deflection over the statuses in true contact.
  std::vector<std::size_t> c_idx;
  std::vector<double> c_t;
  for (std::size_t i : s_idx) {
    const long h = heldIndex(tr.t_s, st.t_s[i]);
    if (h >= 0 && tr.in_contact[static_cast<std::size_t>(h)]) {
      c_idx.push_back(i);
      c_t.push_back(st.t_s[i]);
    }
  }
  const std::vector<double> f_at = interpolate(tr.t_s, f_med, c_t);
  if (!c_idx.empty()) {
    std::size_t peak = 0;
    double d_max = -std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < c_idx.size(); ++k) {
      const double d = deflectionAt(st, c_idx[k]);
      d_max = std::max(d_max, d);
      if (f_at[k] > f_at[peak]) peak = k;
    }
    m.deflection_mm = 1e3 * deflectionAt(st, c_idx[peak]);
    m.deflection_max_mm = 1e3 * d_max;
  }
  if (w.kind == p.wall_kind) {
    // Least squares d = c + f / k over the still HOLD samples at or above the threshold.
    double sf = 0, sd = 0, sff = 0, sfd = 0, f_min = std::numeric_limits<double>::infinity(), f_max = -f_min;
    int n = 0;
    for (std::size_t k = 0; k < c_idx.size(); ++k) {
      const std::size_t i = c_idx[k];
      if (!(st.mode[i] == p.hold_mode && f_at[k] >= p.contact_threshold_N && st.panel_speed_mps[i] <= p.fit_max_speed_mps))
        continue;
      const double f = f_at[k], d = deflectionAt(st, i);
      sf += f; sd += d; sff += f * f; sfd += f * d; ++n;
      f_min = std::min(f_min, f);
      f_max = std::max(f_max, f);
    }
    m.stiffness_samples = n;
    if (n >= p.fit_min_samples && f_max - f_min >= p.fit_min_force_span_N) {
      const double mean_f = sf / n, mean_d = sd / n;
      const double slope = (sfd - n * mean_f * mean_d) / (sff - n * mean_f * mean_f);
      m.stiffness_N_per_m = slope > 0.0 ? 1.0 / slope : std::numeric_limits<double>::infinity();
    }
  } else {
    std::vector<double> k_values, b_values;
    for (std::size_t i : tg_idx) {
      k_values.push_back(tg.door_stiffness_N_per_m[i]);
      b_values.push_back(tg.door_damping_Ns_per_m[i]);
    }
    doorFigures(m, s, k_values, b_values, c_idx, p);
  }
  return m;
}

SessionMetrics analyseSession(const SessionSeries& s, const MetricsParams& p) {
  const std::vector<std::string> problems = validateMetricsParams(p);
  if (!problems.empty()) {
    std::string message = "touch metrics: bad MetricsParams:";
    for (const std::string& problem : problems) message += "\n  " + problem;
    throw std::invalid_argument(message);
  }
  SessionMetrics out;
  std::vector<double> speeds, delays;
  for (const TouchWindow& w : touchWindows(s, p)) {
    out.touches.push_back(analyseTouch(s, w, p));
    const TouchMetrics& t = out.touches.back();
    if (t.touched) speeds.push_back(t.contact_speed_mps);
    delays.push_back(t.detection_delay_ms);
  }
  out.contact_speed_p99_mps = percentile(speeds, 0.99);
  out.detection_delay_max_ms = percentile(delays, 1.0);
  // The estimators' error over static holds in true contact.
  const std::vector<double> f_at = trueForceAtStatuses(s, p);
  const std::vector<std::int64_t> contact = trueContactAtStatuses(s);
  double sum_observer = 0.0, sum_static = 0.0;
  for (std::size_t i = 0; i < s.status.size(); ++i) {
    if (!(contact[i] && s.status.mode[i] == p.hold_mode && f_at[i] >= p.quasi_static_min_N &&
          f_at[i] <= p.quasi_static_max_N && s.status.panel_speed_mps[i] <= p.quasi_static_speed_mps))
      continue;
    sum_observer += std::pow(s.status.normal_force_N[i] - f_at[i], 2);
    sum_static += std::pow(s.status.normal_force_static_N[i] - f_at[i], 2);
    ++out.quasi_static_samples;
  }
  if (out.quasi_static_samples > 0) {
    out.force_rms_observer_N = std::sqrt(sum_observer / out.quasi_static_samples);
    out.force_rms_static_N = std::sqrt(sum_static / out.quasi_static_samples);
  }
  return out;
}

}  // namespace hwall::eval
