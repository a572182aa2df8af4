// Quick users (issue 11, deliverable 6): a seeded population of users across the range people
// span (hwall::sim::drawQuickUsers: reaches 0.5 to 0.8 s, the target appearing 1.2 to 1.8 s
// before contact, heights 1.5 to 1.95 m, contact points from hip to head height and hip-height
// walls at base z 0.04 m, wall yaws between the map's samples, push forces, hand stiffness 300
// to 3000 N/m), each touching one wall once on a fresh closed loop whose board first waits at
// the previous user's wall (the first user's: the last one's), on the realistic rig (launch_ros1/config/sim.yaml) and the ideal rig
// (sim_ideal.yaml) in the same run. Per user, from DART's truth, at the palm's first contact
// with the board (judged on the board as it was the tick before: the touch itself moves it):
//   v_toward  the board's true velocity along its normal toward the user (the hand's side):
//             what the hand meets; v_total its whole speed;
//   in_place  status().board_arrived held the tick before (the board was there first);
//   col       |true panel origin - contact point|;
// and whether the controller reported a contact (onset), SAFE_STOPped, and its mode at the end.
// Figures: quick_contact_speed_max_mps (max v_toward over ALL users; a user whose palm never
// touched the board is counted in quick_never_touched, not in the max),
// quick_board_in_place_first_pct, and the same with ideal_ on the ideal rig.
//
//   build/bench/bench_quick_users [--users N] [--seed S] [--rig-only real|ideal]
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

#include "bench_rig.hpp"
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
  bool in_place = false;
  double col_mm = kNaN;
  bool onset = false;       // the controller reported a contact after the reach started
  bool safe_stop = false;
  Mode end_mode = Mode::kIdle;
  double board_speed_max_mps = 0.0;
};

hwall::control::HapticTarget wallOf(const hwall::sim::QuickUser& u) {
  hwall::control::HapticTarget target;
  target.kind = hwall::control::TargetKind::kStaticWall;
  target.target_id = static_cast<std::uint32_t>(u.id + 1);
  target.wall_yaw_rad = u.wall_yaw_rad;
  target.sample_index = -1;
  target.p_BaseContact_m = u.p_BaseContact_m;
  return target;
}

// Each user's run starts with the board held at the previous user's wall (streamed from t = 0
// for kSettle_s: the board travels there from the home pose and waits), as in a session where
// one touch follows another; then this user's target appears lead_s before the contact.
constexpr double kSettle_s = 2.5;

UserResult runUser(const hwall::sim::QuickUser& u, const hwall::sim::QuickUser& previous,
                   const hwall::sim::ClosedLoopConfig& config, const hwall::model::RobotModel& model,
                   std::shared_ptr<const hwall::map::ReachabilityLookup> map) {
  hwall::sim::QuickUserScript script = hwall::sim::quickUserScenario(u, kSettle_s);
  hwall::sim::ClosedLoop loop(config, model, std::move(map), std::move(script.scenario));
  const hwall::control::HapticTarget target = wallOf(u);
  loop.streamTarget(wallOf(previous));
  UserResult r;
  bool sent = false;
  double last_onset_s = loop.status().contact_time_s;
  hwall::sim::LoopTruth prev = loop.truth();
  bool prev_arrived = false;
  while (!loop.finished()) {
    if (!sent && loop.time_s() >= script.target_s - 1e-9) {
      loop.streamTarget(target);
      sent = true;
    }
    loop.tick();
    const hwall::sim::LoopTruth& truth = loop.truth();
    const hwall::control::ControllerStatus& st = loop.status();
    if (st.mode == Mode::kSafeStop) r.safe_stop = true;
    if (st.contact_time_s != last_onset_s) {
      last_onset_s = st.contact_time_s;
      if (st.contact_time_s >= script.reach_s) r.onset = true;
    }
    r.board_speed_max_mps = std::max(r.board_speed_max_mps, truth.v_BasePanel_mps.norm());
    if (!r.touched && truth.palm_on_board && truth.t_s >= script.reach_s) {
      r.touched = true;
      const Eigen::Vector3d n = prev.X_BasePanel.linear().col(2);  // toward the user
      r.v_toward_mps = prev.v_BasePanel_mps.dot(n);
      r.v_total_mps = prev.v_BasePanel_mps.norm();
      r.in_place = prev_arrived;
      r.col_mm = 1e3 * (prev.X_BasePanel.translation() - u.p_BaseContact_m).norm();
    }
    prev = truth;
    prev_arrived = st.board_arrived;
  }
  r.end_mode = loop.status().mode;
  return r;
}

struct PopulationResult {
  std::vector<UserResult> users;
  double wall_s = 0.0;
  double sim_s = 0.0;
};

PopulationResult runPopulation(const std::vector<hwall::sim::QuickUser>& users, const hwall::sim::ClosedLoopConfig& config) {
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
  auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
  PopulationResult out;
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
  std::printf("# %s rig: %.1f s sim in %.1f s wall\n", label, res.sim_s, res.wall_s);
}

}  // namespace

int main(int argc, char** argv) {
  hwall::sim::PopulationParams params;
  std::string rig_only;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--users") == 0 && i + 1 < argc) {
      params.count = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
      params.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--rig-only") == 0 && i + 1 < argc) {
      rig_only = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s [--users N (default 20)] [--seed S (default 11)] [--rig-only real|ideal]\n", argv[0]);
      return 2;
    }
  }
  if (params.count < 1 || (!rig_only.empty() && rig_only != "real" && rig_only != "ideal")) {
    std::fprintf(stderr, "bench_quick_users: --users wants N >= 1, --rig-only real or ideal\n");
    return 2;
  }
  try {
    const hwall::sim::ClosedLoopConfig real = hwall::bench::demoLoopConfig();
    const hwall::sim::ClosedLoopConfig ideal = hwall::bench::idealLoopConfig();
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
    if (rig_only != "ideal") {
      hwall::bench::printRig("quick users, realistic", real.rig);
      real_res = runPopulation(users, real);
    }
    if (rig_only != "real") {
      hwall::bench::printIdealRig("quick users, ideal", ideal.rig);
      ideal_res = runPopulation(users, ideal);
    }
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
    if (rig_only != "ideal") printFigures("", "realistic", real_res);
    if (rig_only != "real") printFigures("ideal_", "ideal", ideal_res);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_quick_users: %s\n", e.what());
    return 1;
  }
  return 0;
}
