// The momentum observer's free-motion error on the realistic rig (launch_ros1/config/sim.yaml,
// the demo's controller.yaml), split by its sources: the quick-users population's runs (the
// same scripts as bench_quick_users, realistic rig only) and, at every tick, observers beside
// the controller's own, each fed another link-side state or torque:
//   ctrl     the controller's estimate (status().wrench), as configured
//   link     DART's true link-side q, qdot with the measured torques
//   linkT    true link-side q, qdot, the true (noise-free) spring torques
//   linkTp   true link-side q, qdot, the previous sample's true spring torques
//   linkTa   true link-side q, qdot, the mean of this and the previous sample's
//   est3     the filtered derivative (link_velocity_observer_rad_s 0): theta - tau/K,
//            thetadot - K^-1 d(tau)/dt low-passed over 3 ms, measured torques
//   lob<w>   the link-side state observer (link_velocity_observer_rad_s = w), measured torques
// Figures per variant, over the time nothing touches the board (no palm or forearm for 0.1 s,
// from 0.5 s on): the largest f_perp with the reference at rest and moving, the onset channel's
// at rest, |F| at rest and moving, and the ticks over the contact thresholds (3 N at rest, 8 N
// moving).
//   build/bench/bench_observer_free [--users N (default 20)] [--seeds S1,S2,... (default 11)]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "hwall/control/force_estimation.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/sim/user_population.hpp"
#include "hwall/testing/demo_rig.hpp"

namespace {

constexpr int kVariants = 9;
const char* kNames[kVariants] = {"ctrl", "link", "linkT", "linkTp", "linkTa", "est3", "lob100", "lob200", "lob300"};
// lob<w>: a link-side state observer driven by the measured joint torques (the link's input),
// corrected by the link position theta - tau/K: qhat' = vhat + L1 e, vhat' = M^-1 (tau - C vhat - g
// [+ r]) + L2 e, e = q_m - qhat, L1 = 2 w, L2 = w^2; "r": with the momentum observer's last estimate in the model.
struct LinkObserver {
  double w;
  bool with_r;
  Eigen::VectorXd qhat, vhat, q, qdot, tau;
  bool started = false;
  void step(const Eigen::VectorXd& theta, const Eigen::VectorXd& thetadot, const Eigen::VectorXd& tau_m,
            const Eigen::VectorXd& K, const hwall::model::TickDynamics& prev, const Eigen::VectorXd& r, double dt) {
    q = theta - tau_m.cwiseQuotient(K);
    tau = tau_m;
    if (!started) {
      qhat = q;
      vhat = thetadot;
      started = true;
      qdot = vhat;
      return;
    }
    Eigen::VectorXd rhs = tau_m - prev.coriolis_Nm - prev.gravity_Nm;
    if (with_r) rhs += r;
    const Eigen::VectorXd a = prev.M_kg_m2.ldlt().solve(rhs);
    vhat += dt * a;
    qhat += dt * vhat;
    const Eigen::VectorXd e = q - qhat;
    qhat += dt * 2.0 * w * e;
    vhat += dt * w * w * e;
    qdot = vhat;
  }
};
// est<f>: the link side estimated as the controller does (theta - tau/K, thetadot - low-passed
// d(tau)/dt / K over f ms) from the measured torques; "a": the torque the mean of this and the
// previous sample's.
struct LinkEstimate {
  double filter_s;
  bool average;
  Eigen::VectorXd tau_prev, rate, q, qdot, tau;
  bool started = false;
  void step(const Eigen::VectorXd& theta, const Eigen::VectorXd& thetadot, const Eigen::VectorXd& tau_m,
            const Eigen::VectorXd& K, double dt) {
    if (!started) {
      tau_prev = tau_m;
      rate = Eigen::VectorXd::Zero(tau_m.size());
      started = true;
    }
    const double alpha = dt / (filter_s + dt);
    for (int i = 0; i < tau_m.size(); ++i) rate[i] += alpha * ((tau_m[i] - tau_prev[i]) / (K[i] * dt) - rate[i]);
    q = theta - tau_m.cwiseQuotient(K);
    qdot = thetadot - rate;
    tau = average ? Eigen::VectorXd(0.5 * (tau_m + tau_prev)) : tau_m;
    tau_prev = tau_m;
  }
};

struct Stats {
  double fperp_rest = 0, fperp_moving = 0, F_rest = 0, F_moving = 0, onset_rest = 0;
  int over3_rest = 0, over8_moving = 0;
};

}  // namespace

int main(int argc, char** argv) {
  hwall::sim::PopulationParams params;
  std::vector<std::uint64_t> seeds = {11};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--users") && i + 1 < argc) params.count = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) {
      seeds.clear();
      for (char* p = argv[++i]; *p;) {
        char* end = nullptr;
        seeds.push_back(std::strtoull(p, &end, 10));
        p = *end == ',' ? end + 1 : end;
      }
    }
  }
  hwall::sim::ClosedLoopConfig config = hwall::bench::demoLoopConfig();
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
  auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
  hwall::model::TickDynamicsSolver solver(model, config.controller.observer.g_Base_m_s2);
  hwall::model::TickDynamics tick;
  tick.resize(model.numJoints());
  hwall::control::JacobianSquare square, square_e;
  hwall::model::TickDynamics tick_e;
  tick_e.resize(model.numJoints());
  Stats total[kVariants];
  for (std::uint64_t seed : seeds) {
    params.seed = seed;
    const std::vector<hwall::sim::QuickUser> users = hwall::sim::drawQuickUsers(params, *map);
    for (std::size_t i = 0; i < users.size(); ++i) {
      const auto& u = users[i];
      const auto& previous = users[(i + users.size() - 1) % users.size()];
      hwall::sim::QuickUserScript script = hwall::sim::quickUserScenario(u, 2.5);
      hwall::sim::ClosedLoop loop(config, model, map, std::move(script.scenario));
      loop.streamTarget(hwall::sim::wallTargetOf(previous));
      std::vector<std::unique_ptr<hwall::control::MomentumObserver>> obs;
      for (int v = 1; v < kVariants; ++v)
        obs.push_back(std::make_unique<hwall::control::MomentumObserver>(model, config.controller.observer));
      bool sent = false, started = false;
      double last_touch_s = -1.0;
      Eigen::VectorXd tau_prev = loop.rig().state().tau_transmitted_Nm;
      Eigen::Vector3d prev_ref = loop.status().X_BasePanelRef.translation();
      Stats s[kVariants];
      LinkEstimate est[1] = {{0.003, false, {}, {}, {}, {}, {}}};
      LinkObserver lobs[3] = {{100.0, false, {}, {}, {}, {}, {}}, {200.0, false, {}, {}, {}, {}, {}},
                              {300.0, false, {}, {}, {}, {}, {}}};
      hwall::model::TickDynamics prev_tick[3];
      for (auto& t : prev_tick) t.resize(model.numJoints());
      while (!loop.finished()) {
        if (!sent && loop.time_s() >= script.target_s - 1e-9) {
          loop.streamTarget(hwall::sim::wallTargetOf(u));
          sent = true;
        }
        loop.tick();
        const auto& rs = loop.rig().state();
        const auto& st = loop.status();
        const auto& truth = loop.truth();
        if (!solver.compute(rs.q_link_rad, rs.qdot_link_rad_s, tick) || !square.compute(tick.J)) return 1;
        const Eigen::VectorXd tau_avg = 0.5 * (rs.tau_transmitted_Nm + tau_prev);
        const Eigen::VectorXd* taus[4] = {&rs.tau_measured_Nm, &rs.tau_transmitted_Nm, &tau_prev, &tau_avg};
        double fperp[kVariants], F[kVariants], onset[kVariants];
        onset[0] = st.wrench.onset_normal_force_N;
        fperp[0] = st.wrench.normal_force_N;
        for (int e = 0; e < 4; ++e) {
          Eigen::VectorXd *lq, *lqdot, *ltau;
          if (e == 0) {
            LinkEstimate& le = est[e];
            le.step(rs.q_rad, rs.qdot_rad_s, rs.tau_measured_Nm, config.controller.joint_stiffness_Nm_per_rad, 1e-3);
            lq = &le.q; lqdot = &le.qdot; ltau = &le.tau;
          } else {
            LinkObserver& lo = lobs[e - 1];
            lo.step(rs.q_rad, rs.qdot_rad_s, rs.tau_measured_Nm, config.controller.joint_stiffness_Nm_per_rad,
                    prev_tick[e - 1], obs[4 + e]->externalJointTorques_Nm(), 1e-3);
            lq = &lo.q; lqdot = &lo.qdot; ltau = &lo.tau;
          }
          if (!solver.compute(*lq, *lqdot, tick_e) || !square_e.compute(tick_e.J)) return 1;
          if (e > 0) prev_tick[e - 1] = tick_e;
          if (!started) obs[4 + e]->reset(tick_e, *lqdot);
          const auto& w = obs[4 + e]->update(tick_e, square_e, *lqdot, *ltau, 1e-3);
          fperp[5 + e] = w.normal_force_N;
          onset[5 + e] = w.onset_normal_force_N;
          F[5 + e] = w.F_Base.head<3>().norm();
        }
        F[0] = st.wrench.F_Base.head<3>().norm();
        for (int v = 1; v < 5; ++v) {
          if (!started) obs[v - 1]->reset(tick, rs.qdot_link_rad_s);
          const auto& w = obs[v - 1]->update(tick, square, rs.qdot_link_rad_s, *taus[v - 1], 1e-3);
          fperp[v] = w.normal_force_N;
          onset[v] = w.onset_normal_force_N;
          F[v] = w.F_Base.head<3>().norm();
        }
        started = true;
        tau_prev = rs.tau_transmitted_Nm;
        if (truth.palm_on_board || truth.forearm_on_board) last_touch_s = truth.t_s;
        const double ref_speed = (st.X_BasePanelRef.translation() - prev_ref).norm() / 1e-3;
        prev_ref = st.X_BasePanelRef.translation();
        if (truth.t_s - last_touch_s > 0.1 && truth.t_s > 0.5 && st.wrench.valid) {
          const bool moving = ref_speed > config.controller.contact_moving_speed_mps;
          for (int v = 0; v < kVariants; ++v) {
            Stats& x = s[v];
            if (moving) {
              x.fperp_moving = std::max(x.fperp_moving, fperp[v]);
              x.F_moving = std::max(x.F_moving, F[v]);
              x.over8_moving += fperp[v] > 8.0;
            } else {
              x.fperp_rest = std::max(x.fperp_rest, fperp[v]);
              x.onset_rest = std::max(x.onset_rest, onset[v]);
              x.F_rest = std::max(x.F_rest, F[v]);
              x.over3_rest += fperp[v] > 3.0;
            }
          }
        }
      }
      std::printf("# seed %llu user %2zu:", static_cast<unsigned long long>(seed), i);
      for (int v = 0; v < kVariants; ++v) {
        std::printf(" %s fp %.1f/%.1f F %.1f/%.1f n %d/%d |", kNames[v], s[v].fperp_rest, s[v].fperp_moving, s[v].F_rest,
                    s[v].F_moving, s[v].over3_rest, s[v].over8_moving);
        Stats& t = total[v];
        t.fperp_rest = std::max(t.fperp_rest, s[v].fperp_rest);
        t.onset_rest = std::max(t.onset_rest, s[v].onset_rest);
        t.fperp_moving = std::max(t.fperp_moving, s[v].fperp_moving);
        t.F_rest = std::max(t.F_rest, s[v].F_rest);
        t.F_moving = std::max(t.F_moving, s[v].F_moving);
        t.over3_rest += s[v].over3_rest;
        t.over8_moving += s[v].over8_moving;
      }
      std::printf("\n");
      std::fflush(stdout);
    }
  }
  for (int v = 0; v < kVariants; ++v) {
    const char* n = kNames[v];
    std::printf("observer_free_%s_fperp_rest_max_n: %.2f\n", n, total[v].fperp_rest);
    std::printf("observer_free_%s_fperp_moving_max_n: %.2f\n", n, total[v].fperp_moving);
    std::printf("observer_free_%s_onset_rest_max_n: %.2f\n", n, total[v].onset_rest);
    std::printf("observer_free_%s_force_rest_max_n: %.2f\n", n, total[v].F_rest);
    std::printf("observer_free_%s_force_moving_max_n: %.2f\n", n, total[v].F_moving);
    std::printf("observer_free_%s_ticks_over_contact_threshold: %d at rest, %d moving\n", n, total[v].over3_rest,
                total[v].over8_moving);
  }
  return 0;
}
