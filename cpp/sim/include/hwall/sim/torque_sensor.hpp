// Model of the iiwa's joint torque sensors: the true transmitted torque plus a constant bias,
// white Gaussian noise and quantisation, in that order (the sensor's strain gauge sees the
// true torque; its offset and noise are analogue; the ADC quantises the sum).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace hwall::sim {

struct TorqueSensorConfig {
  double noise_sigma_Nm = 0.0;  // standard deviation of the white noise of each reading
  Eigen::VectorXd bias_Nm;      // constant offset per joint; empty = no bias
  double resolution_Nm = 0.0;   // quantisation step of a reading; 0 = not quantised
};

// Every problem of `config` for `num_joints` joints, one line each; empty if it is valid.
std::vector<std::string> validateTorqueSensorConfig(const TorqueSensorConfig& config, int num_joints);

class TorqueSensorModel {
 public:
  // Throws std::invalid_argument listing every problem of the config.
  TorqueSensorModel(const TorqueSensorConfig& config, int num_joints, std::uint64_t seed);

  // tau_measured_Nm = quantise(tau_true_Nm + bias + noise). Does not allocate when
  // tau_measured_Nm already has num_joints() rows. tau_true_Nm must have num_joints() rows.
  void measure(const Eigen::Ref<const Eigen::VectorXd>& tau_true_Nm, Eigen::VectorXd& tau_measured_Nm);

  int numJoints() const { return static_cast<int>(bias_Nm_.size()); }
  const TorqueSensorConfig& config() const { return config_; }
  // Restarts the noise sequence (same seed, same readings).
  void reseed(std::uint64_t seed) {
    rng_.seed(seed);
    unit_normal_.reset();  // drop the normal distribution's cached second value
  }

 private:
  TorqueSensorConfig config_;
  Eigen::VectorXd bias_Nm_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_normal_{0.0, 1.0};
};

}  // namespace hwall::sim
