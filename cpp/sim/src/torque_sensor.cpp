#include "hwall/sim/torque_sensor.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hwall::sim {

std::vector<std::string> validateTorqueSensorConfig(const TorqueSensorConfig& config, int num_joints) {
  std::vector<std::string> problems;
  if (num_joints <= 0) problems.push_back("num_joints must be > 0, got " + std::to_string(num_joints));
  if (!(std::isfinite(config.noise_sigma_Nm) && config.noise_sigma_Nm >= 0.0)) {
    problems.push_back("noise_sigma_Nm must be finite and >= 0, got " + std::to_string(config.noise_sigma_Nm));
  }
  if (!(std::isfinite(config.resolution_Nm) && config.resolution_Nm >= 0.0)) {
    problems.push_back("resolution_Nm must be finite and >= 0 (0 = no quantisation), got " +
                       std::to_string(config.resolution_Nm));
  }
  if (config.bias_Nm.size() != 0 && config.bias_Nm.size() != num_joints) {
    problems.push_back("bias_Nm has " + std::to_string(config.bias_Nm.size()) + " values; give " +
                       std::to_string(num_joints) + " (one per joint) or none");
  } else if (!config.bias_Nm.allFinite()) {
    problems.push_back("bias_Nm contains a NaN or infinite value");
  }
  return problems;
}

TorqueSensorModel::TorqueSensorModel(const TorqueSensorConfig& config, int num_joints, std::uint64_t seed)
    : config_(config), rng_(seed) {
  const std::vector<std::string> problems = validateTorqueSensorConfig(config, num_joints);
  if (!problems.empty()) {
    std::ostringstream message;
    message << "TorqueSensorModel: bad config:";
    for (const std::string& p : problems) message << "\n  " << p;
    throw std::invalid_argument(message.str());
  }
  bias_Nm_ = config.bias_Nm.size() ? config.bias_Nm : Eigen::VectorXd::Zero(num_joints);
}

void TorqueSensorModel::measure(const Eigen::Ref<const Eigen::VectorXd>& tau_true_Nm,
                                Eigen::VectorXd& tau_measured_Nm) {
  if (tau_true_Nm.size() != bias_Nm_.size()) {
    throw std::invalid_argument("TorqueSensorModel::measure: got " + std::to_string(tau_true_Nm.size()) +
                                " torques for " + std::to_string(bias_Nm_.size()) + " joints");
  }
  tau_measured_Nm.resize(bias_Nm_.size());
  for (Eigen::Index i = 0; i < bias_Nm_.size(); ++i) {
    double reading = tau_true_Nm[i] + bias_Nm_[i];
    if (config_.noise_sigma_Nm > 0.0) reading += config_.noise_sigma_Nm * unit_normal_(rng_);
    if (config_.resolution_Nm > 0.0) reading = config_.resolution_Nm * std::round(reading / config_.resolution_Nm);
    tau_measured_Nm[i] = reading;
  }
}

}  // namespace hwall::sim
