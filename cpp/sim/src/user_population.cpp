#include "hwall/sim/user_population.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

namespace hwall::sim {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
// The user stands this far in front of the contact point (the benchmarks' touch script).
constexpr double kStandOff_m = 0.45;
constexpr double kLook_s = 0.3;
// The palm drive's damping ratio of the scenario default (600 N/m, 40 N s/m on a 0.45 kg palm).
constexpr double kPalmMass_kg = 0.45;
const double kPalmDampingRatio = 40.0 / (2.0 * std::sqrt(600.0 * kPalmMass_kg));

void check(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("PopulationParams: " + what);
}

std::string v3(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s.precision(9);
  s << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return s.str();
}

}  // namespace

std::vector<QuickUser> drawQuickUsers(const PopulationParams& p, const hwall::map::ReachabilityLookup& map) {
  check(p.count >= 1, "count must be >= 1");
  check(p.reach_min_s >= kHumanReachMin_s && p.reach_min_s <= p.reach_max_s && p.reach_max_s <= kHumanReachMax_s,
        "reach_min_s <= reach_max_s within the human range 0.4..1.0 s");
  check(p.lead_min_s > 0.0 && p.lead_min_s <= p.lead_max_s, "0 < lead_min_s <= lead_max_s");
  check(p.height_min_m >= 1.0 && p.height_min_m <= p.height_max_m && p.height_max_m <= 2.3,
        "1.0 <= height_min_m <= height_max_m <= 2.3 (the scenario's body range)");
  check(p.hip_fraction > 0.0 && p.hip_fraction < p.head_fraction && p.head_fraction <= 1.0,
        "0 < hip_fraction < head_fraction <= 1");
  check(p.yaw_max_rad >= 0.0 && p.yaw_max_rad <= 90.0 * kDeg, "yaw_max_rad in 0..pi/2");
  check(p.plane_min_m > 0.0 && p.plane_min_m <= p.plane_max_m, "0 < plane_min_m <= plane_max_m");
  check(p.offset_max_m >= 0.0, "offset_max_m >= 0");
  check(p.push_min_N > 0.0 && p.push_min_N <= p.push_max_N, "0 < push_min_N <= push_max_N");
  check(p.palm_stiffness_min_N_per_m > 0.0 && p.palm_stiffness_min_N_per_m <= p.palm_stiffness_max_N_per_m,
        "0 < palm_stiffness_min_N_per_m <= palm_stiffness_max_N_per_m");
  std::mt19937_64 rng(p.seed);
  const auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  std::vector<QuickUser> users;
  for (int i = 0; i < p.count; ++i) {
    QuickUser u;
    u.id = i;
    u.height_m = uniform(p.height_min_m, p.height_max_m);
    u.reach_s = uniform(p.reach_min_s, p.reach_max_s);
    u.lead_s = uniform(p.lead_min_s, p.lead_max_s);
    u.push_N = uniform(p.push_min_N, p.push_max_N);
    // Log-uniform: the stiffness range spans a decade.
    u.palm_stiffness_N_per_m = std::exp(uniform(std::log(p.palm_stiffness_min_N_per_m), std::log(p.palm_stiffness_max_N_per_m)));
    u.palm_damping_Ns_per_m = kPalmDampingRatio * 2.0 * std::sqrt(u.palm_stiffness_N_per_m * kPalmMass_kg);
    u.hip_wall = p.hip_wall_every >= 1.0 && std::fmod(static_cast<double>(i), p.hip_wall_every) == 0.0;
    bool found = false;
    for (int attempt = 0; attempt < 1000 && !found; ++attempt) {
      const double yaw = uniform(-p.yaw_max_rad, p.yaw_max_rad);
      const double d = uniform(p.plane_min_m, p.plane_max_m);
      const double s = uniform(-p.offset_max_m, p.offset_max_m);
      const double z_base = u.hip_wall ? p.hip_wall_z_base_m
                                       : uniform(p.hip_fraction * u.height_m, p.head_fraction * u.height_m) - p.base_height_m;
      const Eigen::Vector3d n(std::cos(yaw), std::sin(yaw), 0.0);
      const Eigen::Vector3d t(-std::sin(yaw), std::cos(yaw), 0.0);
      Eigen::Vector3d c = d * n + s * t;
      c.z() = z_base;
      if (!map.lookup(yaw, c).reachable) continue;
      u.wall_yaw_rad = yaw;
      u.p_BaseContact_m = c;
      found = true;
    }
    if (!found) throw std::runtime_error("drawQuickUsers: no reachable contact point in 1000 draws for user " + std::to_string(i));
    users.push_back(u);
  }
  return users;
}

QuickUserScript quickUserScenario(const QuickUser& u, double settle_s, double base_height_m) {
  const Eigen::Vector3d n(std::cos(u.wall_yaw_rad), std::sin(u.wall_yaw_rad), 0.0);
  const Eigen::Vector3d p_World = u.p_BaseContact_m + Eigen::Vector3d(0.0, 0.0, base_height_m);
  const Eigen::Vector3d spot = p_World + kStandOff_m * n;
  QuickUserScript out;
  out.target_s = settle_s;
  out.contact_s = settle_s + u.lead_s;
  out.reach_s = out.contact_s - u.reach_s;
  const double first_stand_s = out.reach_s - kLook_s;
  if (!(first_stand_s > 0.0)) throw std::invalid_argument("quickUserScenario: the target's lead is shorter than look + reach");
  std::ostringstream y;
  y.precision(9);
  y << "name: quick_user_" << u.id << "\n";
  y << "body: {height_m: " << u.height_m << "}\n";
  y << "palm: {stiffness_N_per_m: " << u.palm_stiffness_N_per_m << ", damping_Ns_per_m: " << u.palm_damping_Ns_per_m << "}\n";
  y << "start: {x_m: " << spot.x() << ", y_m: " << spot.y() << ", yaw_deg: " << (u.wall_yaw_rad / kDeg + 180.0) << "}\n";
  y << "actions:\n";
  y << "  - stand: {duration_s: " << first_stand_s << "}\n";
  y << "  - look: {at: " << v3(p_World) << ", duration_s: " << kLook_s << "}\n";
  y << "  - reach: {to: " << v3(p_World) << ", palm_normal: " << v3(-n) << ", duration_s: " << u.reach_s << "}\n";
  y << "  - push: {force_N: [[0.0, 0.0], [0.4, " << u.push_N << "], [0.9, " << u.push_N << "]], direction: " << v3(-n)
    << ", max_travel_m: 0.05}\n";
  y << "  - release: {distance_m: 0.12, duration_s: 0.3}\n";
  y << "  - lower: {duration_s: 0.5}\n";
  out.scenario = parseScenarioString(y.str(), "quick user " + std::to_string(u.id));
  return out;
}

double boardSpeedTowardPalm(const Eigen::Isometry3d& X_BasePanel, const Eigen::Vector3d& v_BasePanel_mps,
                            const Eigen::Vector3d& p_BasePalm_m, double half_width_m, double half_height_m) {
  const Eigen::Vector3d p = X_BasePanel.inverse() * p_BasePalm_m;
  const Eigen::Vector3d nearest(std::clamp(p.x(), -half_width_m, half_width_m), std::clamp(p.y(), -half_height_m, half_height_m),
                                0.0);
  Eigen::Vector3d d = p - nearest;
  if (d.norm() < 1e-9) d = Eigen::Vector3d::UnitZ();
  return v_BasePanel_mps.dot(X_BasePanel.linear() * d.normalized());
}

hwall::control::HapticTarget wallTargetOf(const QuickUser& user) {
  hwall::control::HapticTarget target;
  target.kind = hwall::control::TargetKind::kStaticWall;
  target.target_id = static_cast<std::uint32_t>(user.id + 1);
  target.wall_yaw_rad = user.wall_yaw_rad;
  target.sample_index = -1;
  target.p_BaseContact_m = user.p_BaseContact_m;
  return target;
}

}  // namespace hwall::sim
