// A population of quick simulated users (issue 11, deliverable 6), drawn at random from a seed
// across the range people span, each touching one static wall once:
//   - reach durations 0.5 to 0.8 s: the fast half of human reaches (0.4 to 1.0 s,
//     scenario.hpp's kHumanReachMin_s/kHumanReachMax_s, from reference/iiwa7_r800.md);
//   - the target appearing 1.2 to 1.8 s before the palm's contact (about 1.5 s: a VR side that
//     predicts the touch from gaze and palm);
//   - body heights 1.5 to 1.95 m (scaled UserBodyParams), contact points from hip height
//     (0.53 of the height) to head height (0.93 of it) in the world, plus walls at hip height
//     with the contact point at base z 0.04 m (world 0.88 m: the case that stalled in issue 11);
//   - places: wall yaws anywhere in -35..35 deg (between the map's yaw samples, so the
//     controller snaps and redirects), plane distances 0.65 to 0.90 m from the base, in-plane
//     offsets -0.25 to 0.25 m; only contact points the map calls reachable are kept (redrawn);
//   - push forces 10 to 40 N, hand (palm drive) stiffness 300 to 3000 N/m with the drive's
//     damping ratio kept at the scenario default's (600 N/m, 40 N s/m, 0.45 kg: 1.22).
// quickUserScenario() turns one user into a scenario (the user stands at the wall, looks,
// reaches, pushes, releases, lowers the hand) with the time the target appears.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/sim/scenario.hpp"

namespace hwall::sim {

struct PopulationParams {
  std::uint64_t seed = 11;
  int count = 20;                  // users, >= 1
  double reach_min_s = 0.5, reach_max_s = 0.8;
  double lead_min_s = 1.2, lead_max_s = 1.8;    // target appears this long before contact
  double height_min_m = 1.5, height_max_m = 1.95;
  double hip_fraction = 0.53, head_fraction = 0.93;  // contact heights, of the body height
  double hip_wall_every = 5;       // every n-th user gets a hip-height wall at base z hip_wall_z_base_m
  double hip_wall_z_base_m = 0.04;
  double yaw_max_rad = 35.0 * 3.14159265358979323846 / 180.0;
  double plane_min_m = 0.65, plane_max_m = 0.90;
  double offset_max_m = 0.25;
  double push_min_N = 10.0, push_max_N = 40.0;
  double palm_stiffness_min_N_per_m = 300.0, palm_stiffness_max_N_per_m = 3000.0;
  double base_height_m = 0.84;     // iiwa_link_0 above the floor (the cart)
};

struct QuickUser {
  int id = 0;
  double height_m = 1.75;
  double reach_s = 0.7;
  double lead_s = 1.5;
  double wall_yaw_rad = 0.0;
  Eigen::Vector3d p_BaseContact_m = Eigen::Vector3d::Zero();
  bool hip_wall = false;
  double push_N = 30.0;
  double palm_stiffness_N_per_m = 600.0;
  double palm_damping_Ns_per_m = 40.0;
};

// Throws std::invalid_argument naming a bad parameter, std::runtime_error if the map rejects
// too many draws (1000 per user).
std::vector<QuickUser> drawQuickUsers(const PopulationParams& params, const hwall::map::ReachabilityLookup& map);

// The user's wall as the VR side sends it: a static wall, target id = the user's id + 1, its
// yaw and contact point, no sample index (the controller snaps).
hwall::control::HapticTarget wallTargetOf(const QuickUser& user);

struct QuickUserScript {
  Scenario scenario;
  double target_s = 0.0;   // the VR side streams the target from here on
  double reach_s = 0.0;    // the reach starts
  double contact_s = 0.0;  // the reach ends (the palm meets the wall's plane)
};
// settle_s: the controller holds the home pose first (the board starts there).
QuickUserScript quickUserScenario(const QuickUser& user, double settle_s = 0.5, double base_height_m = 0.84);

// The board's speed toward the palm (what the hand meets, judged from DART's truth): the board's
// linear velocity along the unit vector from its nearest point to the palm, the board being the
// half_width x half_height rectangle about the panel origin (description/hwall_rig.urdf's 0.4 x
// 0.3 m board). A palm over the board's face gives the face's normal on the palm's side: a palm
// that went through the wall before the board came and meets the board's back on its way out
// is behind it, and a board moving toward the user then moves away from that palm.
double boardSpeedTowardPalm(const Eigen::Isometry3d& X_BasePanel, const Eigen::Vector3d& v_BasePanel_mps,
                            const Eigen::Vector3d& p_BasePalm_m, double half_width_m = 0.2, double half_height_m = 0.15);

}  // namespace hwall::sim
