// Accuracy and cost of the two force estimators (hwall/control/force_estimation.hpp) on the
// simulated rig of the demo (demo_rig.hpp: launch_ros1/config/sim.yaml, with its torque sensor
// noise, resolution, joint damping and friction).
//
// The arm holds each of four board poses by joint PD plus gravity compensation (hwall's own
// dynamics). A known force pushes the board at the panel origin, quasi-statically: per push
// a linear ramp 0 -> level in 1.5 s, 1 s hold, ramp down in 1 s, 0.5 s rest; levels 2..40 N;
// three directions per level, mostly into the board (-n, -n tilted 17 deg sideways, -n tilted
// 14 deg down). Truth: f_perp of the applied force about the simulator's panel normal at each
// step. Error: the estimate's f_perp minus the truth, at every tick from the start of the
// ramp up to the end of the ramp down (the rests are excluded: nothing to estimate there).
//
//   build/bench/bench_force_estimation
// Prints force_rms_n_observer, force_rms_n_static (target <= 1 N each), per-level and
// per-pose tables, the worst errors, the static estimate's predicted noise, update costs
// (observer_update_us_p99, static_update_us_p99) and heap allocations per update.
#include <Eigen/QR>
#include <dart/collision/CollisionResult.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "hwall/testing/demo_rig.hpp"
#include "hwall/control/force_estimation.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/rig_world.hpp"

// Heap allocations are counted while g_count_allocations is set.
#include "hwall/testing/count_allocations.hpp"

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDeg = M_PI / 180.0;
constexpr double kRampUp_s = 1.5, kHold_s = 1.0, kRampDown_s = 1.0, kRest_s = 0.5, kSettle_s = 0.8;
const std::vector<double> kLevels_N = {2.0, 5.0, 10.0, 20.0, 30.0, 40.0};

struct Pose {
  const char* name;
  double q_deg[7];
};
// Board normals horizontal (q2 + q4 + q6 = -90 deg with q3 = q5 = 0), at several yaws,
// reaches and heights; away from the wrist singularity (q6 != 0).
const std::vector<Pose> kPoses = {
    {"home, yaw 0", {0, 30, 0, -90, 0, -30, 0}},
    {"home, yaw 30", {30, 30, 0, -90, 0, -30, 0}},
    {"far, yaw -25", {-25, 50, 0, -70, 0, -70, 0}},
    {"low, yaw 15", {15, 10, 0, -110, 0, 10, 0}},
};

struct Direction {
  const char* name;
  double normal, up, tangent;  // components in the panel axes, normalised below
};
const std::vector<Direction> kDirections = {
    {"into", -1.0, 0.0, 0.0},
    {"into+side", -1.0, 0.0, 0.3},
    {"into+down", -1.0, -0.25, 0.0},
};

struct ErrorStats {
  double sum_sq_observer = 0.0, sum_sq_static = 0.0, max_observer = 0.0, max_static = 0.0;
  long count = 0;
  void add(double e_observer, double e_static) {
    sum_sq_observer += e_observer * e_observer;
    sum_sq_static += e_static * e_static;
    max_observer = std::max(max_observer, std::abs(e_observer));
    max_static = std::max(max_static, std::abs(e_static));
    ++count;
  }
  double rmsObserver() const { return std::sqrt(sum_sq_observer / std::max(count, 1L)); }
  double rmsStatic() const { return std::sqrt(sum_sq_static / std::max(count, 1L)); }
};

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  const std::size_t k = std::min(values.size() - 1, static_cast<std::size_t>(p * values.size()));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

double rampLevel(double t_s, double level_N) {
  if (t_s < kRampUp_s) return level_N * t_s / kRampUp_s;
  if (t_s < kRampUp_s + kHold_s) return level_N;
  if (t_s < kRampUp_s + kHold_s + kRampDown_s) return level_N * (1.0 - (t_s - kRampUp_s - kHold_s) / kRampDown_s);
  return 0.0;
}

}  // namespace

int main() {
  const hwall::sim::RigWorldConfig config = hwall::bench::demoRigConfig();
  hwall::bench::printRig("bench_force_estimation", config);
  hwall::sim::RigWorld rig(config);
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.urdf_path);
  hwall::model::DynamicsData dynamics(model);
  hwall::model::RobotData kinematics(model);
  hwall::control::MomentumObserver observer(model, hwall::control::MomentumObserverConfig{});
  hwall::control::StaticWrenchEstimator fixed(model);

  const dart::dynamics::SkeletonPtr& skeleton = rig.skeleton();
  const dart::dynamics::BodyNode* panel = skeleton->getBodyNode("panel");
  const Eigen::Vector3d p_BoardPanel_m = panel->getTransform(skeleton->getBodyNode("board_link")).translation();
  // Joint PD of the hold (N m/rad, N m s/rad): stiff enough that 40 N turns the board < 2 deg.
  Eigen::Matrix<double, 7, 1> kp, kd;
  kp << 1000, 1000, 600, 600, 200, 100, 50;
  kd << 60, 60, 30, 30, 6, 4, 2;

  ErrorStats all;
  std::map<double, ErrorStats> by_level;
  std::vector<ErrorStats> by_pose(kPoses.size());
  ErrorStats on_ramps, on_holds;  // the observer lags on ramps; on holds only noise is left
  std::vector<double> observer_us, static_us;
  observer_us.reserve(400000);  // no reallocation between the timed calls
  static_us.reserve(400000);
  long updates = 0, allocations_observer = 0, allocations_static = 0, contact_steps = 0, invalid = 0;
  double worst_static_noise_N = 0.0;
  Eigen::VectorXd tau(7);

  for (std::size_t p = 0; p < kPoses.size(); ++p) {
    Eigen::VectorXd q_hold(7);
    for (int j = 0; j < 7; ++j) q_hold[j] = kPoses[p].q_deg[j] * kDeg;
    rig.reset(q_hold);
    observer.reset(rig.state().q_rad, rig.state().qdot_rad_s);

    // The plan of this pose: settle, then every (level, direction) push.
    struct Push {
      double level_N;
      std::size_t direction;
    };
    std::vector<Push> pushes;
    for (double level : kLevels_N) {
      for (std::size_t d = 0; d < kDirections.size(); ++d) pushes.push_back({level, d});
    }
    const double push_s = kRampUp_s + kHold_s + kRampDown_s + kRest_s;
    const long steps = std::lround((kSettle_s + push_s * pushes.size()) / config.time_step_s);

    for (long k = 0; k < steps; ++k) {
      const double t_s = k * config.time_step_s;
      const hwall::sim::RigState& s = rig.state();
      // The force of this step, in the current panel axes (world = base axes).
      const Eigen::Matrix3d R_WorldPanel = panel->getWorldTransform().linear();
      Eigen::Vector3d f_World_N = Eigen::Vector3d::Zero();
      double level_N = 0.0;
      bool measuring = false, holding = false;
      if (t_s >= kSettle_s) {
        const std::size_t i = static_cast<std::size_t>((t_s - kSettle_s) / push_s);
        const double t_in_s = t_s - kSettle_s - i * push_s;
        const Direction& d = kDirections[pushes[i].direction];
        const Eigen::Vector3d dir = (d.normal * R_WorldPanel.col(2) + d.up * R_WorldPanel.col(1) +
                                     d.tangent * R_WorldPanel.col(0)).normalized();
        level_N = pushes[i].level_N;
        f_World_N = rampLevel(t_in_s, level_N) * dir;
        measuring = t_in_s < kRampUp_s + kHold_s + kRampDown_s;
        holding = t_in_s >= kRampUp_s && t_in_s < kRampUp_s + kHold_s;
      }

      tau = hwall::model::gravityTorques(model, dynamics, s.q_rad);
      tau.array() += kp.array() * (q_hold - s.q_rad).array() - kd.array() * s.qdot_rad_s.array();
      rig.setJointTorqueCommand(tau);
      rig.applyExternalForce("board_link", f_World_N, p_BoardPanel_m);
      const hwall::sim::RigState& after = rig.step();
      if (rig.world()->getLastCollisionResult().getNumContacts() > 0) ++contact_steps;

      g_allocations = 0;
      g_count_allocations = true;
      const auto t0 = Clock::now();
      const hwall::control::WrenchEstimate& e_observer = observer.update(after.q_rad, after.qdot_rad_s, after.tau_measured_Nm);
      const auto t1 = Clock::now();
      g_count_allocations = false;
      allocations_observer += g_allocations;
      g_allocations = 0;
      g_count_allocations = true;
      const auto t2 = Clock::now();
      const hwall::control::WrenchEstimate& e_static = fixed.update(after.q_rad, after.tau_measured_Nm);
      const auto t3 = Clock::now();
      g_count_allocations = false;
      allocations_static += g_allocations;
      observer_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      static_us.push_back(std::chrono::duration<double, std::micro>(t3 - t2).count());
      ++updates;
      if (!e_observer.valid || !e_static.valid) ++invalid;

      if (measuring) {
        // Truth about the normal after the step (the pose the estimators saw).
        const double truth_N = -panel->getWorldTransform().linear().col(2).dot(f_World_N);
        const double err_observer = e_observer.normal_force_N - truth_N;
        const double err_static = e_static.normal_force_N - truth_N;
        all.add(err_observer, err_static);
        by_level[level_N].add(err_observer, err_static);
        by_pose[p].add(err_observer, err_static);
        (holding ? on_holds : on_ramps).add(err_observer, err_static);
      }
    }
    // What the sensor noise alone gives the static estimate at this pose (1 sigma).
    const Eigen::MatrixXd J = hwall::model::tipJacobian(model, kinematics, rig.state().q_rad);
    const Eigen::MatrixXd P = Eigen::MatrixXd(J.transpose()).completeOrthogonalDecomposition().pseudoInverse();
    const Eigen::Vector3d n = hwall::model::forwardKinematics(model, kinematics, rig.state().q_rad).linear().col(2);
    worst_static_noise_N = std::max(worst_static_noise_N,
                                    config.torque_sensor.noise_sigma_Nm * (n.transpose() * P.topRows<3>()).norm());
  }

  std::printf("# quasi-static pushes: %zu poses x %zu levels x %zu directions, ramps %.1f s up / %.1f s hold / %.1f s down\n",
              kPoses.size(), kLevels_N.size(), kDirections.size(), kRampUp_s, kHold_s, kRampDown_s);
  std::printf("# %-14s %10s %10s %10s %10s\n", "level_N", "rms_obs_N", "rms_sta_N", "max_obs_N", "max_sta_N");
  for (const auto& [level, stats] : by_level) {
    std::printf("# %-14.0f %10.3f %10.3f %10.3f %10.3f\n", level, stats.rmsObserver(), stats.rmsStatic(),
                stats.max_observer, stats.max_static);
  }
  std::printf("# %-14s %10s %10s %10s %10s\n", "pose", "rms_obs_N", "rms_sta_N", "max_obs_N", "max_sta_N");
  for (std::size_t p = 0; p < kPoses.size(); ++p) {
    std::printf("# %-14s %10.3f %10.3f %10.3f %10.3f\n", kPoses[p].name, by_pose[p].rmsObserver(),
                by_pose[p].rmsStatic(), by_pose[p].max_observer, by_pose[p].max_static);
  }
  std::printf("# %-14s %10.3f %10.3f %10.3f %10.3f\n", "ramps", on_ramps.rmsObserver(), on_ramps.rmsStatic(),
              on_ramps.max_observer, on_ramps.max_static);
  std::printf("# %-14s %10.3f %10.3f %10.3f %10.3f\n", "holds", on_holds.rmsObserver(), on_holds.rmsStatic(),
              on_holds.max_observer, on_holds.max_static);
  std::printf("force_rms_n_observer: %.3f\n", all.rmsObserver());
  std::printf("force_rms_n_static: %.3f\n", all.rmsStatic());
  std::printf("force_max_error_n_observer: %.3f\n", all.max_observer);
  std::printf("force_max_error_n_static: %.3f\n", all.max_static);
  std::printf("static_noise_sigma_n_predicted_worst_pose: %.3f\n", worst_static_noise_N);
  std::printf("observer_update_us_p50: %.2f\n", percentile(observer_us, 0.50));
  std::printf("observer_update_us_p99: %.2f\n", percentile(observer_us, 0.99));
  std::printf("static_update_us_p50: %.2f\n", percentile(static_us, 0.50));
  std::printf("static_update_us_p99: %.2f\n", percentile(static_us, 0.99));
  std::printf("observer_update_allocations: %.2f\n", static_cast<double>(allocations_observer) / updates);
  std::printf("static_update_allocations: %.2f\n", static_cast<double>(allocations_static) / updates);
  std::printf("samples: %ld\n", all.count);
  std::printf("invalid_estimates: %ld\n", invalid);
  std::printf("contact_steps: %ld\n", contact_steps);  // board or arm touching something: must be 0
  return 0;
}
