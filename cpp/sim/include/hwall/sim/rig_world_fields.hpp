// The one description of RigWorldConfig's parameters: name (the key in launch_ros1/config/
// sim.yaml, '/' for a nested key, the same as the sim node's ROS parameter), admissible
// range, and a line of documentation. Every reader of a rig configuration is derived from
// it: the YAML file loader (rig_world_yaml.hpp: the benchmarks, the closed-loop harness) and
// the sim node's ROS parameter reader (cpp/nodes/sim_node.cpp), so the two cannot drift:
// a field added here is read by both. validateRigWorldConfig checks every field against the
// range given here (RigWorld refuses a config out of range however it was made).
//
// A visitor is any object with these overloads (each gets the field's description and a
// reference to the field; a const Config gives const references):
//   v(const RigField&, double&)                       a number in [min, max] (open ends as flagged)
//   v(const RigField&, bool&)
//   v(const RigField&, std::uint64_t&)                a non-negative integer
//   v(const RigField&, std::string&)
//   v(const RigField&, Eigen::VectorXd&)              one number per arm joint (7) or none;
//                                                     each element in [min, max]
//   v(const RigField&, std::map<std::string, double>&) {link name: number in [min, max]}
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "hwall/sim/rig_world.hpp"

namespace hwall::sim {

struct RigField {
  const char* name;  // key path, '/' between levels: "torque_sensor/noise_sigma_Nm"
  const char* doc;   // one line: what it is, its unit, an example
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;  // min itself is excluded
  bool max_open = false;  // max itself is excluded
};

// Whether `value` is finite and within the field's range.
inline bool inRange(const RigField& f, double value) {
  if (!std::isfinite(value)) return false;
  if (f.min_open ? !(value > f.min) : !(value >= f.min)) return false;
  if (f.max_open ? !(value < f.max) : !(value <= f.max)) return false;
  return true;
}
// The range as text, e.g. "(0, 0.01]" or ">= 0"; empty when unbounded.
std::string rangeText(const RigField& f);

template <class Config, class Visitor>
void visitRigWorldFields(Config& c, Visitor&& v) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  v(RigField{"urdf_path", "the rig's URDF (description/hwall_rig.urdf or a regenerated rig); required"}, c.urdf_path);
  v(RigField{"time_step_s", "physics step and publishing period, sim time (s)", 0.0, 0.01, true, false}, c.time_step_s);
  v(RigField{"q0_rad", "initial configuration at rest (rad, iiwa_joint_1..7); none: zeros"}, c.q0_rad);
  v(RigField{"joint_damping_Nm_s_rad", "viscous joint friction, tau = -d qdot (N m s/rad per joint); none: zeros",
             0.0, kInf},
    c.joint_damping_Nm_s_rad);
  v(RigField{"joint_coulomb_friction_Nm", "dry joint friction, stiction up to this torque (N m per joint); none: zeros",
             0.0, kInf},
    c.joint_coulomb_friction_Nm);
  v(RigField{"command_timeout_s", "a torque command older than this (sim time, s) is stale: zero torque", 0.0, kInf,
             true, false},
    c.command_timeout_s);
  v(RigField{"torque_sensor/noise_sigma_Nm", "white noise of each joint torque reading (N m)", 0.0, kInf},
    c.torque_sensor.noise_sigma_Nm);
  v(RigField{"torque_sensor/resolution_Nm", "quantisation step of a torque reading (N m; 0: none)", 0.0, kInf},
    c.torque_sensor.resolution_Nm);
  v(RigField{"torque_sensor/bias_Nm", "constant offset of each torque reading (N m per joint); none: zeros"},
    c.torque_sensor.bias_Nm);
  v(RigField{"random_link_mass_error",
             "model error: every link's mass times a factor drawn from [1 - e, 1 + e] (from seed), e.g. 0.1", 0.0, 1.0,
             false, true},
    c.random_link_mass_error);
  v(RigField{"link_mass_scale", "model error: named links' masses times a factor, e.g. {iiwa_link_4: 1.1}", 0.0, kInf,
             true, false},
    c.link_mass_scale);
  v(RigField{"seed", "seed of the torque sensor noise and the random mass error"}, c.seed);
  v(RigField{"self_collision", "collisions between non-adjacent links and between the arm and the cart"},
    c.self_collision);
  v(RigField{"room", "the floor (z = 0) and four walls: they collide, and the camera sees them"}, c.room.enabled);
  // The realism parts (off: the ideal rig, sim_ideal.yaml; docs/simulator.md gives the sources).
  v(RigField{"elastic_joints/enabled", "series-elastic joints: a motor, spring and damper per joint (false: rigid)"},
    c.elastic_joints.enabled);
  v(RigField{"elastic_joints/stiffness_Nm_rad", "joint spring K between motor and link (N m/rad per joint)", 0.0, kInf,
             true, false},
    c.elastic_joints.stiffness_Nm_rad);
  v(RigField{"elastic_joints/damping_Nm_s_rad", "the spring's damper D (N m s/rad per joint); none: zeros", 0.0, kInf},
    c.elastic_joints.damping_Nm_s_rad);
  v(RigField{"elastic_joints/motor_inertia_kg_m2", "motor rotor inertia reflected through the gear, B (kg m^2 per joint)",
             0.0, kInf, true, false},
    c.elastic_joints.motor_inertia_kg_m2);
  v(RigField{"elastic_joints/torque_feedback_gain",
             "the robot's joint torque controller gain K_T: the motor looks 1 + K_T times lighter", 0.0, 100.0},
    c.elastic_joints.torque_feedback_gain);
  v(RigField{"elastic_joints/reported_position", "joint position the robot reports: motor (theta, the iiwa's) or link (q)"},
    c.elastic_joints.reported_position);
  v(RigField{"command_link/enabled", "FRI-like link: delayed, jittered, lossy commands (false: instant)"},
    c.command_link.enabled);
  v(RigField{"command_link/delay_min_s", "shortest delay of a command packet (s)", 0.0, 0.1}, c.command_link.delay_min_s);
  v(RigField{"command_link/delay_max_s", "longest delay of a command packet (s); uniform in [min, max]", 0.0, 0.1},
    c.command_link.delay_max_s);
  v(RigField{"command_link/loss_probability", "probability that a command packet is lost", 0.0, 1.0, false, true},
    c.command_link.loss_probability);
  v(RigField{"torque_rate_limit_Nm_s", "the drives' torque rate limit (N m/s per joint); none: no limit", 0.0, kInf,
             true, false},
    c.torque_rate_limit_Nm_s);
  v(RigField{"safety/enabled", "KUKA safety monitoring: joint torque and Cartesian speed limits stop the arm"},
    c.safety.enabled);
  v(RigField{"safety/joint_torque_limit_Nm", "joint torque monitoring, |measured torque| limit (N m per joint); none: off",
             0.0, kInf, true, false},
    c.safety.joint_torque_limit_Nm);
  v(RigField{"safety/cartesian_speed_limit_mps",
             "Cartesian velocity monitoring of elbow, flange, tool and board (m/s); 0: off", 0.0, kInf},
    c.safety.cartesian_speed_limit_mps);
  v(RigField{"safety/stop_category", "the stop a violation triggers: 0 (brakes at once) or 1 (drives brake, then brakes)",
             0.0, 1.0},
    c.safety.stop_category);
  v(RigField{"safety/stop1_damping_Nm_s_rad", "STOP 1: the drives' braking, joint damping on gravity compensation",
             0.0, kInf, true, false},
    c.safety.stop1_damping_Nm_s_rad);
  v(RigField{"safety/stop1_rest_speed_rad_s", "STOP 1 ends (brakes engage) when every joint is slower than this",
             0.0, kInf, true, false},
    c.safety.stop1_rest_speed_rad_s);
  v(RigField{"safety/stop1_max_duration_s", "STOP 1 ends (brakes engage) at the latest after this (s)", 0.0, 10.0, true,
             false},
    c.safety.stop1_max_duration_s);
  v(RigField{"brakes", "holding brakes: engaged at start-up, reset, stale or bad command, safety stop; "
                       "released by the next valid command"},
    c.brakes);
}

// The names of every field, in visiting order (for messages listing the known keys).
std::vector<std::string> rigWorldFieldNames();

}  // namespace hwall::sim
