// hwall::eval touch metrics on synthetic sessions whose answers are known by construction
// (the same definitions the benchmark and the session report use; docs/session_report.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <functional>
#include <string>
#include <vector>

#include "hwall/eval/touch_metrics.hpp"

namespace {

using hwall::eval::MetricsParams;
using hwall::eval::SessionSeries;
using hwall::eval::TouchMetrics;

constexpr std::int64_t kHold = 2, kApproach = 1, kDoor = 3, kWall = 1, kDoorKind = 2;

MetricsParams params(double threshold_N = 3.0) {
  MetricsParams p;
  p.hold_mode = kHold;
  p.door_mode = kDoor;
  p.wall_kind = kWall;
  p.door_kind = kDoorKind;
  p.contact_threshold_N = threshold_N;
  return p;
}

double ramp(double t, double t0, double t1) { return std::clamp((t - t0) / (t1 - t0), 0.0, 1.0); }

// One wall touch (target 7, yaw 0, contact point c) from 0 to 4 s: the board arrives at 1 s,
// the palm touches at 2 s and pushes 0 -> 20 N over 0.4 s, holds to 2.8 s, lets go by 3.2 s;
// the board gives f / k along -n; the controller detects `delay_s` after the force first
// reaches the threshold. Optional: a force spike at spike_t_s (two samples of spike_N).
struct WallSession {
  double k_N_per_m = 20000.0;
  double delay_s = 0.004;
  double threshold_N = 3.0;
  double spike_N = 0.0;
  double spike_t_s = 2.003;
  double detected_at_s = NAN;  // when the controller calls contact (default: crossing + delay)
  Eigen::Vector3d contact{0.8, 0.1, 0.4};
  Eigen::Vector3d board_offset{0.0, 0.001, 0.0};  // the board sits 1 mm beside the point (in-plane)

  double force(double t) const {
    double f = (t >= 2.0 && t < 3.2) ? 20.0 * (ramp(t, 2.0, 2.4) - ramp(t, 2.8, 3.2)) : 0.0;
    if (spike_N > 0.0 && t >= spike_t_s - 1e-9 && t < spike_t_s + 0.002 - 1e-9) f = spike_N;
    return f;
  }
  // The first truth sample of the push (no spike) at or above the threshold.
  double crossing() const {
    for (int i = 2000; i < 2400; ++i) {
      const double t = i * 1e-3;
      if (20.0 * ramp(t, 2.0, 2.4) >= threshold_N) return t;
    }
    return NAN;
  }

  double detectedAt() const { return std::isfinite(detected_at_s) ? detected_at_s : crossing() + delay_s; }

  SessionSeries make() const {
    SessionSeries s;
    const Eigen::Vector3d n(1.0, 0.0, 0.0);
    for (int i = 0; i <= 4000; ++i) {
      const double t = i * 1e-3;
      s.truth.t_s.push_back(t);
      s.truth.f_normal_N.push_back(force(t));
      s.truth.in_contact.push_back(t >= 2.0 && t < 3.2);
      s.truth.p_BasePalm_m.push_back(contact + (t >= 2.0 && t < 3.2 ? 0.0 : 0.3) * n);
    }
    for (int i = 0; i <= 400; ++i) {
      const double t = i * 1e-2;
      const bool detected = t >= detectedAt() && t < 3.2;
      const double f = force(t);
      s.status.t_s.push_back(t);
      s.status.mode.push_back(detected ? kHold : kApproach);
      s.status.target_id.push_back(7);
      s.status.reachable.push_back(1);
      s.status.in_contact.push_back(detected);
      s.status.board_arrived.push_back(t >= 1.0);
      s.status.normal_force_N.push_back(f + 0.1);
      s.status.normal_force_static_N.push_back(1.05 * f);
      s.status.p_BasePanelRef_m.push_back(contact + board_offset);
      s.status.p_BasePanel_m.push_back(contact + board_offset - f / k_N_per_m * n);
      s.status.n_BasePanelRef.push_back(n);
      s.status.panel_speed_mps.push_back(t < 1.0 ? 0.2 : 0.0);
      s.status.door_angle_rad.push_back(0.0);
      s.status.door_displacement_m.push_back(0.0);
      s.status.contact_time_s.push_back(t >= detectedAt() ? detectedAt() : -1.0);
    }
    for (int i = 0; i <= 400; ++i) {
      s.target.t_s.push_back(i * 1e-2);
      s.target.kind.push_back(kWall);
      s.target.target_id.push_back(7);
      s.target.p_BaseContact_m.push_back(contact);
      s.target.door_stiffness_N_per_m.push_back(0.0);
      s.target.door_damping_Ns_per_m.push_back(0.0);
    }
    return s;
  }
};

TouchMetrics onlyTouch(const SessionSeries& s, const MetricsParams& p) {
  const hwall::eval::SessionMetrics m = hwall::eval::analyseSession(s, p);
  EXPECT_EQ(m.touches.size(), 1u);
  return m.touches.empty() ? TouchMetrics{} : m.touches.front();
}

TEST(TouchMetrics, ParamsWithoutTheMessageConstantsAreRefused) {
  EXPECT_FALSE(hwall::eval::validateMetricsParams(MetricsParams{}).empty());
  EXPECT_TRUE(hwall::eval::validateMetricsParams(params()).empty());
  MetricsParams even = params();
  even.force_median_samples = 4;
  EXPECT_FALSE(hwall::eval::validateMetricsParams(even).empty());
  EXPECT_THROW(hwall::eval::analyseSession(WallSession{}.make(), MetricsParams{}), std::invalid_argument);
}

TEST(TouchMetrics, MedianFilterRemovesTwoSampleSpikesAndPassesMonotoneSignals) {
  const std::vector<double> ramp_values = {0, 1, 2, 3, 4, 5, 6, 6, 6};
  EXPECT_EQ(hwall::eval::medianFilter(ramp_values, 5), ramp_values);
  const std::vector<double> spiky = {1, 1, 1, 9, 9, 1, 1, 1};
  for (double v : hwall::eval::medianFilter(spiky, 5)) EXPECT_EQ(v, 1.0);
}

TEST(TouchMetrics, MedianFilterRefusesAWindowThatIsNotCentred) {
  // A negative or even window has no centre: refused, never read out of the vector.
  for (int samples : {-3, 0, 4}) {
    EXPECT_THROW(hwall::eval::medianFilter({1.0, 2.0, 3.0}, samples), std::invalid_argument) << samples;
  }
}

TEST(TouchMetrics, DetectionDelayIsTheControllerOnsetMinusTheMedianCrossing) {
  for (double threshold : {3.0, 5.02}) {
    WallSession w;
    w.threshold_N = threshold;
    const TouchMetrics t = onlyTouch(w.make(), params(threshold));
    EXPECT_TRUE(t.touched);
    EXPECT_DOUBLE_EQ(t.contact_onset_s, 2.0);
    EXPECT_NEAR(t.threshold_crossed_s, w.crossing(), 1e-9);
    EXPECT_NEAR(t.detection_delay_ms, 4.0, 1e-6);
  }
}

TEST(TouchMetrics, AContactCalledAtThePalmsImpactCountsFromTheImpact) {
  // The palm strikes (30 N for 2 ms at 2.003 s), the controller calls contact at 2.008 s,
  // the push's median passes 3 N only at 2.06 s: 5 ms from the impact, not -52 ms.
  WallSession w;
  w.spike_N = 30.0;
  w.detected_at_s = 2.008;
  const TouchMetrics t = onlyTouch(w.make(), params());
  EXPECT_NEAR(t.threshold_crossed_raw_s, 2.003, 1e-9);
  EXPECT_NEAR(t.threshold_crossed_s, w.crossing(), 1e-9);
  EXPECT_NEAR(t.detection_delay_ms, 5.0, 1e-6);
  bool noted = false;
  for (const std::string& note : t.notes) noted = noted || note.find("detected at the palm's impact") != std::string::npos;
  EXPECT_TRUE(noted);
  // Called before the hand touched: still negative (a contact without the hand), no note.
  w.detected_at_s = 1.95;
  const TouchMetrics early = onlyTouch(w.make(), params());
  EXPECT_NEAR(early.detection_delay_ms, 1e3 * (1.95 - w.crossing()), 1e-6);
  for (const std::string& note : early.notes) EXPECT_EQ(note.find("impact"), std::string::npos) << note;
  // Called during the contact but before any force reached the threshold (no spike): negative too.
  WallSession soft;
  soft.detected_at_s = 2.01;
  const TouchMetrics before_force = onlyTouch(soft.make(), params());
  EXPECT_LT(before_force.detection_delay_ms, 0.0);
}

TEST(TouchMetrics, AnImpactSpikeIsNeitherTheCrossingNorThePeak) {
  WallSession w;
  w.spike_N = 30.0;
  const TouchMetrics t = onlyTouch(w.make(), params());
  EXPECT_NEAR(t.detection_delay_ms, 4.0, 1e-6);
  EXPECT_GT(t.threshold_crossed_s, w.spike_t_s + 0.002);
  EXPECT_DOUBLE_EQ(t.peak_force_true_raw_N, 30.0);
  EXPECT_DOUBLE_EQ(t.peak_force_true_N, 20.0);
  // Only the spike above the threshold: no crossing, and a note says why.
  const TouchMetrics only_spike = onlyTouch(w.make(), params(25.0));
  EXPECT_TRUE(std::isnan(only_spike.threshold_crossed_s));
  EXPECT_TRUE(std::isnan(only_spike.detection_delay_ms));
  bool noted = false;
  for (const std::string& note : only_spike.notes) noted = noted || note.find("only in spikes") != std::string::npos;
  EXPECT_TRUE(noted);
}

TEST(TouchMetrics, BoardInPlaceSpeedAndColocationComeFromTheLastStatusBeforeTheOnset) {
  WallSession w;
  SessionSeries s = w.make();
  // The status at the onset (2.00 s) already feels the hand: it must not count.
  s.status.panel_speed_mps[200] = 0.5;
  s.status.p_BasePanel_m[200] += Eigen::Vector3d(-0.01, 0.0, 0.0);
  const TouchMetrics t = onlyTouch(s, params());
  EXPECT_EQ(t.in_place, 1);
  EXPECT_DOUBLE_EQ(t.contact_speed_mps, 0.0);
  EXPECT_NEAR(t.colocation_mm, 1.0, 1e-9);
  EXPECT_NEAR(t.colocation_inplane_mm, 1.0, 1e-9);
  EXPECT_NEAR(t.colocation_normal_mm, 0.0, 1e-9);
  EXPECT_NEAR(t.palm_to_contact_point_mm, 0.0, 1e-9);
}

TEST(TouchMetrics, StiffnessFitAndDeflectionOverStillHoldSamples) {
  WallSession w;
  SessionSeries s = w.make();
  const TouchMetrics clean = onlyTouch(s, params());
  EXPECT_NEAR(clean.stiffness_N_per_m, w.k_N_per_m, 1e-6 * w.k_N_per_m);
  EXPECT_NEAR(clean.deflection_mm, 1.0, 1e-9);  // 20 N / 20 kN/m
  // A ringing board (moving, 5 mm deep) right after the detection: not in the fit.
  for (std::size_t i = 0; i < s.status.size(); ++i) {
    if (s.status.mode[i] == kHold && s.status.t_s[i] < 2.1) {
      s.status.p_BasePanel_m[i] -= Eigen::Vector3d(0.005, 0.0, 0.0);
      s.status.panel_speed_mps[i] = 0.2;
    }
  }
  const TouchMetrics ringing = onlyTouch(s, params());
  EXPECT_NEAR(ringing.stiffness_N_per_m, w.k_N_per_m, 1e-6 * w.k_N_per_m);
  EXPECT_NEAR(ringing.deflection_mm, 1.0, 1e-9);
  EXPECT_GT(ringing.deflection_max_mm, 5.0);
}

TEST(TouchMetrics, ForceRmsOfTheEstimatorsOverStaticHolds) {
  const hwall::eval::SessionMetrics m = hwall::eval::analyseSession(WallSession{}.make(), params());
  EXPECT_NEAR(m.force_rms_observer_N, 0.1, 1e-9);
  EXPECT_GT(m.quasi_static_samples, 0);
  EXPECT_GT(m.force_rms_static_N, 0.0);
  EXPECT_LE(m.force_rms_static_N, 1.0);
}

// A door (k 100 N/m, undamped): the hand swings it 0.2 m at the contact point in 2 s, the
// true force k dx plus `offset_N`.
SessionSeries doorSession(double offset_N) {
  SessionSeries s;
  const auto dx = [](double t) { return 0.2 * ramp(t, 0.6, 2.6); };
  for (int i = 0; i <= 4000; ++i) {
    const double t = i * 1e-3;
    const bool contact = t >= 0.5 && t < 3.0;
    s.truth.t_s.push_back(t);
    s.truth.f_normal_N.push_back(contact ? 100.0 * dx(t) + offset_N * ramp(t, 0.5, 0.6) : 0.0);
    s.truth.in_contact.push_back(contact);
    s.truth.p_BasePalm_m.push_back(Eigen::Vector3d(0.85, 0.1, 0.45));
  }
  for (int i = 0; i <= 400; ++i) {
    const double t = i * 1e-2;
    s.status.t_s.push_back(t);
    s.status.mode.push_back(kDoor);
    s.status.target_id.push_back(3);
    s.status.reachable.push_back(1);
    s.status.in_contact.push_back(t >= 0.51 && t < 3.0);
    s.status.board_arrived.push_back(1);
    s.status.normal_force_N.push_back(0.0);
    s.status.normal_force_static_N.push_back(0.0);
    s.status.p_BasePanel_m.push_back(Eigen::Vector3d(0.85, 0.1, 0.45));
    s.status.p_BasePanelRef_m.push_back(Eigen::Vector3d(0.85, 0.1, 0.45));
    s.status.n_BasePanelRef.push_back(Eigen::Vector3d::UnitX());
    s.status.panel_speed_mps.push_back(0.0);
    s.status.door_angle_rad.push_back(dx(t) / 0.5);
    s.status.door_displacement_m.push_back(dx(t));
    s.status.contact_time_s.push_back(t >= 0.51 ? 0.51 : -1.0);
    s.target.t_s.push_back(t);
    s.target.kind.push_back(kDoorKind);
    s.target.target_id.push_back(3);
    s.target.p_BaseContact_m.push_back(Eigen::Vector3d(0.85, 0.1, 0.45));
    s.target.door_stiffness_N_per_m.push_back(100.0);
    s.target.door_damping_Ns_per_m.push_back(0.0);
  }
  return s;
}

TEST(TouchMetrics, DoorErrorAgainstTheDoorLaw) {
  for (double offset : {1.0, 0.2}) {
    const TouchMetrics t = onlyTouch(doorSession(offset), params());
    EXPECT_DOUBLE_EQ(t.door_stiffness_N_per_m, 100.0);
    EXPECT_NEAR(t.door_error_max_N, offset, 1e-2 * offset);
    // Smallest k dx where 5 % of it exceeds 0.5 N: > 10 N; the largest relative error there.
    EXPECT_GT(t.door_error_pct, 0.0);
    EXPECT_LE(t.door_error_pct, 100.0 * 1.01 * offset / 10.0);
    EXPECT_EQ(t.door_within_tolerance, offset <= 0.5 ? 1 : 0);
    EXPECT_NEAR(t.door_max_deg, 0.4 * 180.0 / M_PI, 1e-9);
  }
}

TEST(TouchMetrics, TouchesAreSegmentedByTargetAndStretchedToTheirContact) {
  SessionSeries s = WallSession{}.make();
  // From 3.0 s another target: the contact (until 3.2 s) stays with target 7.
  for (std::size_t i = 0; i < s.target.size(); ++i) {
    if (s.target.t_s[i] >= 3.0) s.target.target_id[i] = 8;
  }
  const std::vector<hwall::eval::TouchWindow> w = hwall::eval::touchWindows(s, params());
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].target_id, 7);
  EXPECT_NEAR(w[0].t_end_s, 3.2, 1e-9);
  EXPECT_EQ(w[1].target_id, 8);
  // A kind that is not a wall or a door is no touch.
  for (std::int64_t& kind : s.target.kind) kind = 0;
  EXPECT_TRUE(hwall::eval::touchWindows(s, params()).empty());
}

TEST(TouchMetrics, PercentileIsNearestRankOverFiniteValues) {
  EXPECT_DOUBLE_EQ(hwall::eval::percentile({3.0, 1.0, 2.0, NAN}, 0.5), 2.0);
  EXPECT_DOUBLE_EQ(hwall::eval::percentile({0.0, 0.08, 0.0}, 0.99), 0.08);
  EXPECT_DOUBLE_EQ(hwall::eval::percentile({5.0}, 0.0), 5.0);
  EXPECT_TRUE(std::isnan(hwall::eval::percentile({}, 0.5)));
}

TEST(TouchMetrics, TriangularWindowKeepsTheImpulseOfContactFlicker) {
  std::vector<double> t, f;
  for (int i = 0; i < 200; ++i) {
    t.push_back(i * 1e-3);
    f.push_back(20.0);
  }
  f[100] = 17.0, f[101] = 17.0, f[102] = 0.0, f[103] = 46.0;
  std::vector<double> at(t.begin() + 60, t.begin() + 140);
  for (double v : hwall::eval::triangularMeanAt(t, f, at, 0.010)) EXPECT_LT(std::abs(v - 20.0), 0.6);
  EXPECT_TRUE(std::isnan(hwall::eval::triangularMeanAt(t, f, {0.5}, 0.010)[0]));
}

}  // namespace
