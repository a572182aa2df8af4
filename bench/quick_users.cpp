// Quick users (issue 11, deliverable 6): a seeded population of users across the range people
// span (hwall::sim::drawQuickUsers: reaches 0.5 to 0.8 s, the target appearing 1.2 to 1.8 s
// before contact, heights 1.5 to 1.95 m, contact points from hip to head height and hip-height
// walls at base z 0.04 m, wall yaws between the map's samples, push forces, hand stiffness 300
// to 3000 N/m), each touching one wall once on a fresh closed loop whose board first waits at
// the previous user's wall (the first user's: the last one's), on the realistic rig (launch_ros1/config/sim.yaml) and the ideal rig
// (sim_ideal.yaml) in the same run. Per user, from DART's truth, at the palm's first contact
// with the board (judged on the board as it was the tick before: the touch itself moves it):
//   v_toward  the board's true velocity toward the palm (hwall::sim::boardSpeedTowardPalm: from
//             the board's nearest point to the palm; over the face, the normal on the palm's
//             side): what the hand meets; v_total its whole speed;
//   in_place  status().board_arrived held the tick before (the board was there first);
//   col       |true panel origin - contact point|;
// and whether the controller reported a contact (onset), SAFE_STOPped, and its mode at the end.
// Figures: quick_contact_speed_max_mps (max v_toward over ALL users; a user whose palm never
// touched the board is counted in quick_never_touched, not in the max),
// quick_board_in_place_first_pct, and the same with ideal_ on the ideal rig.
//
// The population is drawn from a seed (hwall::sim::PopulationParams::seed, 11 by default): --seeds
// takes one or a comma-separated list, a population of --users users per seed; each seed's
// figures are printed as comments ("# seed S: ...") and the figures lines are over every user of
// every seed (safety must hold for every user: the max is over all of them).
//
//   build/bench/bench_quick_users [--users N] [--seeds S1,S2,...] [--rig-only real|ideal] [--trace ID]
//                                 [--set FIELD=VALUE]...
// --set changes a ControllerConfig field on both rigs for an investigation and says so; the
// figures that count are those of the demo's configuration (no --set).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <dart/collision/CollisionObject.hpp>
#include <dart/collision/CollisionResult.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/simulation/World.hpp>

#include "hwall/testing/demo_rig.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/sim/user_population.hpp"

namespace {

using hwall::control::Mode;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDeg = M_PI / 180.0;

struct UserResult {
  bool touched = false;
  double v_toward_mps = kNaN;
  double v_total_mps = kNaN;
  double v_normal_mps = kNaN;  // along the board's normal (toward the user's side)
  bool in_place = false;
  double col_mm = kNaN;
  bool onset = false;       // the controller reported a contact after the reach started
  bool safe_stop = false;
  hwall::control::Fault safe_stop_fault = hwall::control::Fault::kNone;
  double safe_stop_s = kNaN;  // after the target appeared
  Mode end_mode = Mode::kIdle;
  double board_speed_max_mps = 0.0;
  // Diagnostics at the first touch (the tick before, as v_toward): why the board met the hand
  // at that speed.
  double hand_speed_mps = kNaN;        // |v_palm|
  double hand_toward_mps = kNaN;       // the palm's speed along -n (toward the board)
  double ref_toward_mps = kNaN;        // the reference's speed along n (finite difference)
  double separation_m = kNaN;          // status.separation_m
  double limit_mps = kNaN;             // status.approach_speed_limit_mps
  Mode mode_at_touch = Mode::kIdle;
  double goal_error_mm = kNaN;         // the board's distance to its goal: still travelling?
  double p_PanelPalm_x_mm = kNaN, p_PanelPalm_y_mm = kNaN, p_PanelPalm_z_mm = kNaN;  // where the palm met the board
  double worst_excess_mps = kNaN;      // max over the last 0.3 s of (true toward - limit)
  double min_scale_s = kNaN;           // time before the touch the limit first fell below the board's speed
  // Why a palm never touched: the controller's stall report, its collision reaction, how far the
  // board ended from its goal, and the palm's nearest approach to the board's face (its
  // height over the face's plane where it was within the outline; mm, nan: never over it).
  bool ever_stalled = false;
  bool ever_collision = false;
  double end_goal_error_mm = kNaN;
  double palm_min_height_mm = kNaN;
  // The observer's whole force on the board (|F_Base|, what the collision reaction judges)
  // while nothing touches the board (no palm, no forearm, for 0.1 s: the estimate's decay),
  // with the reference at rest and moving (faster than contact_moving_speed_mps).
  double free_force_rest_max_N = 0.0;
  double free_force_moving_max_N = 0.0;
  // At the moving maximum: when (after the target), the board's and the reference's speeds (m/s),
  // the fastest joint (rad/s) and the mode.
  double free_moving_t_s = kNaN, free_moving_board_mps = kNaN, free_moving_ref_mps = kNaN, free_moving_qdot_rad_s = kNaN;
  Mode free_moving_mode = Mode::kIdle;
  // At the at-rest maximum: when (after the target; negative: before it), the mode, the board's
  // speed, whether the collision reaction held the board, and every contact DART reported on a
  // rig body in that step (the bodies' names).
  double free_rest_t_s = kNaN, free_rest_board_mps = kNaN;
  Mode free_rest_mode = Mode::kIdle;
  bool free_rest_collision = false;
  std::string free_rest_contacts;
  bool free_collision = false;  // the collision reaction held the board while nothing touched it
  // Onsets with nothing on the board (no palm, no forearm for 0.1 s), from the run's start: the
  // collision reaction's (a false collision stop) and the contact logic's (a false HOLD).
  int false_collisions = 0, false_contacts = 0;
  double first_false_s = kNaN;  // the first one's time after the target (negative: before it)
};

// Every contact DART reported in the last step on a body of the rig's arm ("a-b" names).
std::string rigContacts(const hwall::sim::ClosedLoop& loop) {
  std::string out;
  const auto& skel = loop.rig().skeleton();
  for (const auto& c : loop.rig().world()->getLastCollisionResult().getContacts()) {
    const auto* s1 = c.collisionObject1->getShapeFrame()->asShapeNode();
    const auto* s2 = c.collisionObject2->getShapeFrame()->asShapeNode();
    if (!s1 || !s2) continue;
    const auto* b1 = s1->getBodyNodePtr().get();
    const auto* b2 = s2->getBodyNodePtr().get();
    if (b1->getSkeleton() != skel && b2->getSkeleton() != skel) continue;
    const std::string pair = b1->getName() + "-" + b2->getName();
    if (out.find(pair) == std::string::npos) out += (out.empty() ? "" : " ") + pair;
  }
  return out.empty() ? "none" : out;
}

int g_trace_user = -1;  // --trace ID: a 10 ms trace of that user's approach

// Each user's run starts with the board held at the previous user's wall (streamed from t = 0
// for kSettle_s: the board travels there from the home pose and waits), as in a session where
// one touch follows another; then this user's target appears lead_s before the contact.
constexpr double kSettle_s = 2.5;

UserResult runUser(const hwall::sim::QuickUser& u, const hwall::sim::QuickUser& previous,
                   const hwall::sim::ClosedLoopConfig& config, const hwall::model::RobotModel& model,
                   std::shared_ptr<const hwall::map::ReachabilityLookup> map) {
  hwall::sim::QuickUserScript script = hwall::sim::quickUserScenario(u, kSettle_s);
  hwall::sim::ClosedLoop loop(config, model, std::move(map), std::move(script.scenario));
  const hwall::control::HapticTarget target = hwall::sim::wallTargetOf(u);
  loop.streamTarget(hwall::sim::wallTargetOf(previous));
  UserResult r;
  bool sent = false;
  double last_onset_s = loop.status().contact_time_s;
  hwall::sim::LoopTruth prev = loop.truth();
  bool prev_arrived = false;
  hwall::control::ControllerStatus prev_st = loop.status();
  Eigen::Vector3d prev_ref = prev_st.X_BasePanelRef.translation();
  double prev_ref_toward = 0.0;
  double worst_excess = -std::numeric_limits<double>::infinity();
  double first_binding_s = kNaN;
  double touch_s = kNaN;
  double last_touch_s = -1.0;
  while (!loop.finished()) {
    if (!sent && loop.time_s() >= script.target_s - 1e-9) {
      loop.streamTarget(target);
      sent = true;
    }
    loop.tick();
    const hwall::sim::LoopTruth& truth = loop.truth();
    const hwall::control::ControllerStatus& st = loop.status();
    if (st.mode == Mode::kSafeStop && !r.safe_stop) {
      r.safe_stop = true;
      r.safe_stop_fault = st.fault;
      r.safe_stop_s = truth.t_s - script.target_s;
    }
    if (st.contact_time_s != last_onset_s) {
      last_onset_s = st.contact_time_s;
      if (st.contact_time_s >= script.reach_s) r.onset = true;
    }
    r.board_speed_max_mps = std::max(r.board_speed_max_mps, truth.v_BasePanel_mps.norm());
    const Eigen::Vector3d n_now = truth.X_BasePanel.linear().col(2);
    const double dt = loop.config().controller.tick_s;
    const double ref_toward = (st.X_BasePanelRef.translation() - prev_ref).dot(n_now) / dt;
    prev_ref = st.X_BasePanelRef.translation();
    if (!r.touched && truth.t_s >= script.reach_s - 0.5) {
      const double toward = truth.v_BasePanel_mps.dot(n_now);
      if (std::isfinite(st.approach_speed_limit_mps)) {
        worst_excess = std::max(worst_excess, toward - st.approach_speed_limit_mps);
        if (!std::isfinite(first_binding_s) && toward > st.approach_speed_limit_mps) first_binding_s = truth.t_s;
      }
    }
    // The trace runs on for 0.6 s after the first touch (what the touch led to: a SAFE_STOP?).
    if (u.id == g_trace_user && (!r.touched || truth.t_s < touch_s + 0.6) &&
        truth.t_s >= (std::getenv("HWALL_TRACE_SETTLE") ? 0.0 : script.target_s) &&
        std::fmod(truth.t_s - script.target_s + 1e-9, 0.01) < dt) {
      const Eigen::Vector3d p_PanelPalm = truth.X_BasePanel.inverse() * truth.p_BasePalm_m;
      std::printf("# trace %d t %.3f mode %-8s sep %7.1f lim %7.1f board_n %7.1f ref_n %7.1f |v| %6.1f hand_n %7.1f palm_P "
                  "%6.0f %6.0f %6.0f goal_err %6.1f arrived %d\n",
                  u.id, truth.t_s, hwall::control::toString(st.mode), 1e3 * st.separation_m, 1e3 * st.approach_speed_limit_mps,
                  1e3 * truth.v_BasePanel_mps.dot(n_now), 1e3 * ref_toward, 1e3 * truth.v_BasePanel_mps.norm(),
                  -1e3 * truth.v_BasePalm_mps.dot(n_now), 1e3 * p_PanelPalm.x(), 1e3 * p_PanelPalm.y(), 1e3 * p_PanelPalm.z(),
                  1e3 * st.goal_error_m, st.board_arrived ? 1 : 0);
      double qdot_fraction = 0.0;
      for (int j = 0; j < model.numJoints(); ++j)
        qdot_fraction = std::max(qdot_fraction, std::abs(loop.state().qdot_rad_s[j]) / model.limits().velocity_rad_s[j]);
      if (r.touched)
        std::printf("#   after the touch: f_perp %.1f N, contact %d, palm on board %d, qdot max %.2f of its limit\n",
                    st.wrench.normal_force_N, st.in_contact ? 1 : 0, truth.palm_on_board ? 1 : 0, qdot_fraction);
      if (std::getenv("HWALL_TRACE_SETTLE"))
        std::printf("#   observer |F| %.1f N, f_perp %.1f N, contact %d, collision %d, palm on board %d, forearm on board %d, "
                    "rig contacts: %s\n", st.wrench.F_Base.head<3>().norm(), st.wrench.normal_force_N, st.in_contact ? 1 : 0,
                    st.collision ? 1 : 0, truth.palm_on_board ? 1 : 0, truth.forearm_on_board ? 1 : 0, rigContacts(loop).c_str());
      if (std::getenv("HWALL_TRACE_SETTLE")) {
        const hwall::sim::RigState& rs = loop.rig().state();
        std::printf("#   rig: age %.4f held %d lost %llu clamped %d rate_limited %d stale %d brakes %d, tau_applied - tau_measured max %.2f N m\n",
                    rs.command_age_s, rs.command_held ? 1 : 0, static_cast<unsigned long long>(rs.commands_lost),
                    rs.command_clamped ? 1 : 0, rs.command_rate_limited ? 1 : 0, rs.command_stale ? 1 : 0, rs.brakes_engaged ? 1 : 0,
                    (rs.tau_applied_Nm - rs.tau_measured_Nm).cwiseAbs().maxCoeff());
        const Eigen::VectorXd& c = loop.torqueCommand_Nm();
        std::printf("#   tau_cmd %.2f %.2f %.2f %.2f %.2f %.2f %.2f | applied %.2f %.2f %.2f %.2f %.2f %.2f %.2f | qdot_max %.2f\n",
                    c[0], c[1], c[2], c[3], c[4], c[5], c[6], rs.tau_applied_Nm[0], rs.tau_applied_Nm[1], rs.tau_applied_Nm[2],
                    rs.tau_applied_Nm[3], rs.tau_applied_Nm[4], rs.tau_applied_Nm[5], rs.tau_applied_Nm[6],
                    loop.state().qdot_rad_s.cwiseAbs().maxCoeff());
      }
      if (std::getenv("HWALL_TRACE_BASE"))
        std::printf("#   base: palm %.3f %.3f %.3f board %.3f %.3f %.3f contact %.3f %.3f %.3f on %d\n", truth.p_BasePalm_m.x(),
                    truth.p_BasePalm_m.y(), truth.p_BasePalm_m.z(), truth.X_BasePanel.translation().x(),
                    truth.X_BasePanel.translation().y(), truth.X_BasePanel.translation().z(), u.p_BaseContact_m.x(),
                    u.p_BaseContact_m.y(), u.p_BaseContact_m.z(), truth.palm_on_board ? 1 : 0);
    }
    if (!r.touched && truth.palm_on_board && truth.t_s >= script.reach_s) {
      r.hand_speed_mps = prev.v_BasePalm_mps.norm();
      r.hand_toward_mps = -prev.v_BasePalm_mps.dot(prev.X_BasePanel.linear().col(2));
      r.ref_toward_mps = prev_ref_toward;
      r.separation_m = prev_st.separation_m;
      r.limit_mps = prev_st.approach_speed_limit_mps;
      r.mode_at_touch = prev_st.mode;
      r.goal_error_mm = 1e3 * prev_st.goal_error_m;
      const Eigen::Vector3d p_PanelPalm = prev.X_BasePanel.inverse() * truth.p_BasePalm_m;
      r.p_PanelPalm_x_mm = 1e3 * p_PanelPalm.x();
      r.p_PanelPalm_y_mm = 1e3 * p_PanelPalm.y();
      r.p_PanelPalm_z_mm = 1e3 * p_PanelPalm.z();
      r.worst_excess_mps = worst_excess;
      r.min_scale_s = std::isfinite(first_binding_s) ? truth.t_s - first_binding_s : kNaN;
      r.touched = true;
      touch_s = truth.t_s;
      r.v_toward_mps = hwall::sim::boardSpeedTowardPalm(prev.X_BasePanel, prev.v_BasePanel_mps, truth.p_BasePalm_m);
      r.v_normal_mps = prev.v_BasePanel_mps.dot(prev.X_BasePanel.linear().col(2));
      r.v_total_mps = prev.v_BasePanel_mps.norm();
      r.in_place = prev_arrived;
      r.col_mm = 1e3 * (prev.X_BasePanel.translation() - u.p_BaseContact_m).norm();
    }
    r.ever_stalled = r.ever_stalled || st.goal_stalled;
    r.ever_collision = r.ever_collision || st.collision;
    {
      const Eigen::Vector3d p_PanelPalm = truth.X_BasePanel.inverse() * truth.p_BasePalm_m;
      if (truth.t_s >= script.reach_s && std::abs(p_PanelPalm.x()) <= 0.2 && std::abs(p_PanelPalm.y()) <= 0.15)
        r.palm_min_height_mm = std::isfinite(r.palm_min_height_mm) ? std::min(r.palm_min_height_mm, 1e3 * p_PanelPalm.z())
                                                                   : 1e3 * p_PanelPalm.z();
      if (truth.palm_on_board || truth.forearm_on_board) last_touch_s = truth.t_s;
      const double ref_speed_mps = (st.X_BasePanelRef.translation() - prev_st.X_BasePanelRef.translation()).norm() / dt;
      const bool free_now = truth.t_s - last_touch_s > 0.1;
      const bool collision_onset = st.collision && !prev_st.collision;
      const bool contact_onset = st.in_contact && !prev_st.in_contact;
      if (free_now && (collision_onset || contact_onset)) {
        r.false_collisions += collision_onset ? 1 : 0;
        r.false_contacts += contact_onset ? 1 : 0;
        if (!std::isfinite(r.first_false_s)) r.first_false_s = truth.t_s - script.target_s;
      }
      if (st.wrench.valid && free_now && truth.t_s > 0.5) {
        const double f_N = st.wrench.F_Base.head<3>().norm();
        double& slot = ref_speed_mps > loop.config().controller.contact_moving_speed_mps ? r.free_force_moving_max_N
                                                                                         : r.free_force_rest_max_N;
        if (&slot == &r.free_force_moving_max_N && f_N > slot) {
          r.free_moving_t_s = truth.t_s - script.target_s;
          r.free_moving_board_mps = truth.v_BasePanel_mps.norm();
          r.free_moving_ref_mps = ref_speed_mps;
          r.free_moving_qdot_rad_s = loop.state().qdot_rad_s.cwiseAbs().maxCoeff();
          r.free_moving_mode = st.mode;
        }
        if (&slot == &r.free_force_rest_max_N && f_N > slot) {
          r.free_rest_t_s = truth.t_s - script.target_s;
          r.free_rest_board_mps = truth.v_BasePanel_mps.norm();
          r.free_rest_mode = st.mode;
          r.free_rest_collision = st.collision;
          r.free_rest_contacts = rigContacts(loop);
        }
        slot = std::max(slot, f_N);
        r.free_collision = r.free_collision || st.collision;
      }
    }
    prev = truth;
    prev_arrived = st.board_arrived;
    prev_st = st;
    prev_ref_toward = ref_toward;
  }
  r.end_mode = loop.status().mode;
  r.end_goal_error_mm = 1e3 * loop.status().goal_error_m;
  return r;
}

struct PopulationResult {
  std::vector<UserResult> users;
  double collision_threshold_N = kNaN, collision_threshold_moving_N = kNaN;
  double wall_s = 0.0;
  double sim_s = 0.0;
};

PopulationResult runPopulation(const std::vector<hwall::sim::QuickUser>& users, const hwall::sim::ClosedLoopConfig& config) {
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
  auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
  PopulationResult out;
  out.collision_threshold_N = config.controller.collision_threshold_N;
  out.collision_threshold_moving_N = config.controller.collision_threshold_moving_N;
  const auto begin = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < users.size(); ++i) {
    const hwall::sim::QuickUser& previous = users[(i + users.size() - 1) % users.size()];
    out.users.push_back(runUser(users[i], previous, config, model, map));
    out.sim_s += hwall::sim::quickUserScenario(users[i], kSettle_s).scenario.duration_s();
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  return out;
}

void printFigures(const char* prefix, const char* label, const PopulationResult& res) {
  double v_max = kNaN, v_total_max = kNaN;
  int touched = 0, in_place = 0, onsets = 0, safe_stops = 0;
  for (const UserResult& r : res.users) {
    if (r.touched) {
      ++touched;
      const double v = std::max(0.0, r.v_toward_mps);
      v_max = std::isfinite(v_max) ? std::max(v_max, v) : v;
      v_total_max = std::isfinite(v_total_max) ? std::max(v_total_max, r.v_total_mps) : r.v_total_mps;
    }
    in_place += r.in_place ? 1 : 0;
    onsets += r.onset ? 1 : 0;
    safe_stops += r.safe_stop ? 1 : 0;
  }
  const int n = static_cast<int>(res.users.size());
  std::printf("%squick_contact_speed_max_mps: %.4f   (%s rig: max over the %d users whose palm touched the board of the "
              "board's true speed toward the hand the tick before; target <= 0.05)\n",
              prefix, v_max, label, touched);
  std::printf("%squick_contact_speed_total_max_mps: %.4f   (the board's whole speed then)\n", prefix, v_total_max);
  std::printf("%squick_board_in_place_first_pct: %.1f   (board_arrived before the palm's first touch, of all %d users)\n",
              prefix, n > 0 ? 100.0 * in_place / n : kNaN, n);
  std::printf("%squick_never_touched: %d   (users whose palm never touched the board)\n", prefix, n - touched);
  std::printf("%squick_contact_detected: %d   (users whose touch the controller reported)\n", prefix, onsets);
  std::printf("%squick_safe_stops: %d\n", prefix, safe_stops);
  double rest_max = 0.0, moving_max = 0.0;
  for (const UserResult& r : res.users) {
    rest_max = std::max(rest_max, r.free_force_rest_max_N);
    moving_max = std::max(moving_max, r.free_force_moving_max_N);
  }
  int false_collisions = 0, false_contacts = 0;
  for (const UserResult& r : res.users) {
    false_collisions += r.false_collisions;
    false_contacts += r.false_contacts;
  }
  std::printf("%squick_false_collisions: %d   (collision reaction onsets with no palm or forearm on the board for 0.1 s)\n",
              prefix, false_collisions);
  std::printf("%squick_false_contacts: %d   (contact onsets, the same)\n", prefix, false_contacts);
  std::printf("%squick_observer_free_force_rest_max_N: %.2f   (|F_Base| with nothing on the board, reference at rest; "
              "collision_threshold_N %.1f)\n", prefix, rest_max, res.collision_threshold_N);
  std::printf("%squick_observer_free_force_moving_max_N: %.2f   (the same, reference moving; collision_threshold_moving_N "
              "%.1f)\n", prefix, moving_max, res.collision_threshold_moving_N);
  std::printf("# %s rig: %.1f s sim in %.1f s wall\n", label, res.sim_s, res.wall_s);
}

void printUsers(const std::vector<hwall::sim::QuickUser>& users, const PopulationResult& real_res,
                const PopulationResult& ideal_res) {
  std::printf("# per user (realistic | ideal): v_toward / v_total at the first touch (mm/s), in_place, col (mm), "
              "onset, safe_stop, end mode\n");
  std::printf("#  id height_m reach_s lead_s yaw_deg   x_m    y_m    z_m  hip push_N hand_N_per_m | real: v_tow  v_tot "
              "in col_mm on ss end | ideal: v_tow v_tot in col_mm on ss end\n");
  const auto cells = [](const std::vector<UserResult>& v, std::size_t i) {
    char buf[160];
    if (i >= v.size()) return std::string("(not run)");
    const UserResult& r = v[i];
    std::snprintf(buf, sizeof buf, "%7.1f %6.1f %-2s %6.2f %-2s %-2s %-9s", 1e3 * r.v_toward_mps, 1e3 * r.v_total_mps,
                  r.in_place ? "y" : "n", r.col_mm, r.onset ? "y" : "n", r.safe_stop ? "y" : "n",
                  hwall::control::toString(r.end_mode));
    return std::string(buf);
  };
  for (std::size_t i = 0; i < users.size(); ++i) {
    const hwall::sim::QuickUser& u = users[i];
    std::printf("# %3d %6.2f %7.3f %6.3f %7.1f %6.3f %6.3f %6.3f %-3s %6.1f %8.0f | %s | %s\n", u.id, u.height_m,
                u.reach_s, u.lead_s, u.wall_yaw_rad / kDeg, u.p_BaseContact_m.x(), u.p_BaseContact_m.y(),
                u.p_BaseContact_m.z(), u.hip_wall ? "yes" : "no", u.push_N, u.palm_stiffness_N_per_m,
                cells(real_res.users, i).c_str(), cells(ideal_res.users, i).c_str());
  }
  std::printf("# diagnostics at the first touch (the tick before): hand |v| and toward the board, the board's true speed "
              "toward the palm, along its normal (n) and its reference's along it (mm/s), status separation (mm) and speed limit (mm/s), mode, the "
              "goal error (mm: still travelling?), the palm on the panel (x, y, z mm; board +-200 x +-150; z < 0: behind it), the worst "
              "true-minus-limit over the reach (mm/s), how long before the touch the board first beat the limit (s)\n");
  const auto diag = [](const char* rig, const std::vector<UserResult>& v) {
    for (std::size_t i = 0; i < v.size(); ++i) {
      const UserResult& r = v[i];
      if (!r.touched) continue;
      std::printf("# %s %3zu hand %6.0f %6.0f | board %6.1f n %6.1f ref %6.1f | sep %7.1f lim %7.1f | %-8s goal_err %6.1f | "
                  "palm %6.0f %6.0f %6.0f | excess %6.1f since %6.3f\n",
                  rig, i, 1e3 * r.hand_speed_mps, 1e3 * r.hand_toward_mps, 1e3 * r.v_toward_mps, 1e3 * r.v_normal_mps,
                  1e3 * r.ref_toward_mps,
                  1e3 * r.separation_m, 1e3 * r.limit_mps, hwall::control::toString(r.mode_at_touch), r.goal_error_mm,
                  r.p_PanelPalm_x_mm, r.p_PanelPalm_y_mm, r.p_PanelPalm_z_mm, 1e3 * r.worst_excess_mps, r.min_scale_s);
    }
  };
  const auto stops = [](const char* rig, const std::vector<UserResult>& v) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (v[i].safe_stop)
        std::printf("# %s %3zu SAFE_STOP %.3f s after the target: %s\n", rig, i, v[i].safe_stop_s,
                    hwall::control::toString(v[i].safe_stop_fault));
  };
  stops("real ", real_res.users);
  stops("ideal", ideal_res.users);
  const auto untouched = [](const char* rig, const std::vector<UserResult>& v) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (!v[i].touched)
        std::printf("# %s %3zu never touched: end %s, goal_err %.1f mm, stalled %s, collision %s, palm's lowest over the face "
                    "%.0f mm (nan: never over it), onset %s\n",
                    rig, i, hwall::control::toString(v[i].end_mode), v[i].end_goal_error_mm, v[i].ever_stalled ? "y" : "n",
                    v[i].ever_collision ? "y" : "n", v[i].palm_min_height_mm, v[i].onset ? "y" : "n");
  };
  untouched("real ", real_res.users);
  untouched("ideal", ideal_res.users);
  const auto forces = [](const char* rig, const std::vector<UserResult>& v) {
    for (std::size_t i = 0; i < v.size(); ++i)
      std::printf("# %s %3zu observer |F| free: rest %.2f N, moving %.2f N (at %.3f s after the target, board %.3f m/s, "
                  "reference %.3f m/s, fastest joint %.2f rad/s, %s)\n",
                  rig, i, v[i].free_force_rest_max_N, v[i].free_force_moving_max_N, v[i].free_moving_t_s,
                  v[i].free_moving_board_mps, v[i].free_moving_ref_mps, v[i].free_moving_qdot_rad_s,
                  hwall::control::toString(v[i].free_moving_mode));
  };
  forces("real ", real_res.users);
  for (std::size_t i = 0; i < real_res.users.size(); ++i) {
    const UserResult& v = real_res.users[i];
    std::printf("# real  %3zu at-rest max %.2f N at %.3f s after the target, %s, board %.3f m/s, collision %s (any while free: %s), "
                "rig contacts: %s; false collisions %d, false contacts %d (first at %.3f s after the target)\n", i,
                v.free_force_rest_max_N, v.free_rest_t_s, hwall::control::toString(v.free_rest_mode), v.free_rest_board_mps,
                v.free_rest_collision ? "y" : "n", v.free_collision ? "y" : "n", v.free_rest_contacts.c_str(), v.false_collisions,
                v.false_contacts, v.first_false_s);
  }
  forces("ideal", ideal_res.users);
  diag("real ", real_res.users);
  diag("ideal", ideal_res.users);
}

}  // namespace

int main(int argc, char** argv) {
  hwall::sim::PopulationParams params;
  std::string rig_only;
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> overrides;  // --set FIELD=VALUE: a ControllerConfig field, for investigations
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--users") == 0 && i + 1 < argc) {
      params.count = std::atoi(argv[++i]);
    } else if ((std::strcmp(argv[i], "--seed") == 0 || std::strcmp(argv[i], "--seeds") == 0) && i + 1 < argc) {
      // One seed or a comma-separated list: a population per seed, the figures over all.
      for (const char* p = argv[++i]; *p;) {
        char* end = nullptr;
        seeds.push_back(std::strtoull(p, &end, 10));
        if (end == p) {
          std::fprintf(stderr, "bench_quick_users: --seeds wants numbers separated by commas (got '%s')\n", argv[i]);
          return 2;
        }
        p = *end == ',' ? end + 1 : end;
      }
    } else if (std::strcmp(argv[i], "--trace") == 0 && i + 1 < argc) {
      g_trace_user = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--set") == 0 && i + 1 < argc) {
      overrides.push_back(argv[++i]);
    } else if (std::strcmp(argv[i], "--rig-only") == 0 && i + 1 < argc) {
      rig_only = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s [--users N (default 20)] [--seeds S1,S2,... (default 11: PopulationParams::seed)] "
                           "[--rig-only real|ideal] [--trace ID] [--set FIELD=VALUE]...\n", argv[0]);
      return 2;
    }
  }
  if (params.count < 1 || (!rig_only.empty() && rig_only != "real" && rig_only != "ideal")) {
    std::fprintf(stderr, "bench_quick_users: --users wants N >= 1, --rig-only real or ideal\n");
    return 2;
  }
  if (seeds.empty()) seeds.push_back(params.seed);
  try {
    hwall::sim::ClosedLoopConfig real = hwall::bench::demoLoopConfig();
    hwall::sim::ClosedLoopConfig ideal = hwall::bench::idealLoopConfig();
    hwall::bench::applyControllerOverrides(overrides, {&real.controller, &ideal.controller}, " (both rigs)");
    if (rig_only != "ideal") hwall::bench::printRig("quick users, realistic", real.rig);
    if (rig_only != "real") hwall::bench::printIdealRig("quick users, ideal", ideal.rig);
    PopulationResult real_all, ideal_all;
    for (const std::uint64_t seed : seeds) {
      params.seed = seed;
      std::vector<hwall::sim::QuickUser> users;
      {
        const hwall::map::ReachabilityLookup map(hwall::map::readMapFile(real.map_path));
        users = hwall::sim::drawQuickUsers(params, map);
      }
      std::printf("# quick users: %d, seed %llu: reach %.1f..%.1f s, target %.1f..%.1f s before contact, height %.2f..%.2f "
                  "m, contact from %.2f to %.2f of the height (every %gth a hip wall at base z %.2f m), yaw within +-%.0f "
                  "deg, push %.0f..%.0f N, hand %.0f..%.0f N/m\n",
                  params.count, static_cast<unsigned long long>(params.seed), params.reach_min_s, params.reach_max_s,
                  params.lead_min_s, params.lead_max_s, params.height_min_m, params.height_max_m, params.hip_fraction,
                  params.head_fraction, params.hip_wall_every, params.hip_wall_z_base_m, params.yaw_max_rad / kDeg,
                  params.push_min_N, params.push_max_N, params.palm_stiffness_min_N_per_m, params.palm_stiffness_max_N_per_m);
      PopulationResult real_res, ideal_res;
      if (rig_only != "ideal") real_res = runPopulation(users, real);
      if (rig_only != "real") ideal_res = runPopulation(users, ideal);
      printUsers(users, real_res, ideal_res);
      char prefix[64];
      std::snprintf(prefix, sizeof prefix, "# seed %llu: ", static_cast<unsigned long long>(seed));
      if (rig_only != "ideal") printFigures(prefix, "realistic", real_res);
      if (rig_only != "real") printFigures((std::string(prefix) + "ideal_").c_str(), "ideal", ideal_res);
      const auto append = [](PopulationResult& all, const PopulationResult& one) {
        all.users.insert(all.users.end(), one.users.begin(), one.users.end());
        if (!one.users.empty()) {
          all.collision_threshold_N = one.collision_threshold_N;
          all.collision_threshold_moving_N = one.collision_threshold_moving_N;
        }
        all.wall_s += one.wall_s;
        all.sim_s += one.sim_s;
      };
      append(real_all, real_res);
      append(ideal_all, ideal_res);
    }
    std::string list;
    for (const std::uint64_t seed : seeds) list += (list.empty() ? "" : ",") + std::to_string(seed);
    std::printf("# over all %zu seed(s) (%s), %d users each: every user counts\n", seeds.size(), list.c_str(), params.count);
    if (rig_only != "ideal") printFigures("", "realistic", real_all);
    if (rig_only != "real") printFigures("ideal_", "ideal", ideal_all);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_quick_users: %s\n", e.what());
    return 1;
  }
  return 0;
}
