// hwall::sim::TorqueSensorModel: reading = quantise(true torque + bias + Gaussian noise), with
// the configured statistics, reproducible from its seed, and clear errors for bad configs.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "hwall/sim/torque_sensor.hpp"

namespace {

using hwall::sim::TorqueSensorConfig;
using hwall::sim::TorqueSensorModel;

Eigen::VectorXd trueTorques() {
  Eigen::VectorXd tau(7);
  tau << 12.3, -45.6, 0.0, 7.89, -0.012, 3.3333, -1.0;
  return tau;
}

TEST(TorqueSensor, IdealSensorReadsTheTrueTorque) {
  TorqueSensorModel sensor(TorqueSensorConfig{}, 7, 1);
  Eigen::VectorXd reading;
  sensor.measure(trueTorques(), reading);
  EXPECT_EQ(reading, trueTorques());
}

TEST(TorqueSensor, BiasIsAddedPerJoint) {
  TorqueSensorConfig config;
  config.bias_Nm = Eigen::VectorXd::LinSpaced(7, -0.3, 0.3);
  TorqueSensorModel sensor(config, 7, 1);
  Eigen::VectorXd reading;
  sensor.measure(trueTorques(), reading);
  EXPECT_LT((reading - trueTorques() - config.bias_Nm).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(TorqueSensor, NoiseHasTheConfiguredMeanAndSigmaAndIsUncorrelatedInTime) {
  TorqueSensorConfig config;
  config.noise_sigma_Nm = 0.2;
  TorqueSensorModel sensor(config, 7, 42);
  const int n = 20000;
  Eigen::VectorXd reading, previous_error = Eigen::VectorXd::Zero(7);
  Eigen::ArrayXd sum = Eigen::ArrayXd::Zero(7), sum_sq = Eigen::ArrayXd::Zero(7), lag1 = Eigen::ArrayXd::Zero(7);
  for (int k = 0; k < n; ++k) {
    sensor.measure(trueTorques(), reading);
    const Eigen::ArrayXd error = (reading - trueTorques()).array();
    sum += error;
    sum_sq += error * error;
    lag1 += error * previous_error.array();
    previous_error = error.matrix();
  }
  const Eigen::ArrayXd mean = sum / n;
  const Eigen::ArrayXd sigma = (sum_sq / n - mean * mean).sqrt();
  for (int j = 0; j < 7; ++j) {
    // 5-sigma bands of the estimators for n samples.
    EXPECT_NEAR(mean[j], 0.0, 5.0 * 0.2 / std::sqrt(n)) << j;
    EXPECT_NEAR(sigma[j], 0.2, 5.0 * 0.2 / std::sqrt(2.0 * n)) << j;
    EXPECT_NEAR(lag1[j] / n / (0.2 * 0.2), 0.0, 5.0 / std::sqrt(n)) << j;
  }
}

TEST(TorqueSensor, QuantisationRoundsToTheResolution) {
  TorqueSensorConfig config;
  config.resolution_Nm = 0.05;
  config.bias_Nm = Eigen::VectorXd::Constant(7, 0.01);
  TorqueSensorModel sensor(config, 7, 1);
  Eigen::VectorXd reading;
  sensor.measure(trueTorques(), reading);
  for (int j = 0; j < 7; ++j) {
    EXPECT_NEAR(std::remainder(reading[j], 0.05), 0.0, 1e-12) << reading[j];
    EXPECT_LE(std::abs(reading[j] - (trueTorques()[j] + 0.01)), 0.025 + 1e-12) << j;
  }
  EXPECT_DOUBLE_EQ(reading[0], 12.30);  // 12.31 -> 12.30
  EXPECT_DOUBLE_EQ(reading[3], 7.90);   // 7.90 -> 7.90
  EXPECT_DOUBLE_EQ(reading[4], 0.0);    // -0.002 -> 0
}

TEST(TorqueSensor, SameSeedSameReadingsOtherSeedOtherReadings) {
  TorqueSensorConfig config;
  config.noise_sigma_Nm = 0.1;
  TorqueSensorModel a(config, 7, 5), b(config, 7, 5), c(config, 7, 6);
  Eigen::VectorXd ra, rb, rc;
  a.measure(trueTorques(), ra);
  b.measure(trueTorques(), rb);
  c.measure(trueTorques(), rc);
  EXPECT_EQ(ra, rb);
  EXPECT_NE(ra, rc);
  a.reseed(5);
  a.measure(trueTorques(), ra);
  EXPECT_EQ(ra, rb);
}

TEST(TorqueSensor, BadConfigListsEveryProblem) {
  TorqueSensorConfig config;
  config.noise_sigma_Nm = -1.0;
  config.resolution_Nm = NAN;
  config.bias_Nm = Eigen::VectorXd::Zero(3);
  try {
    TorqueSensorModel sensor(config, 7, 1);
    FAIL() << "a bad config was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("noise_sigma_Nm"), std::string::npos) << message;
    EXPECT_NE(message.find("resolution_Nm"), std::string::npos) << message;
    EXPECT_NE(message.find("bias_Nm has 3 values"), std::string::npos) << message;
  }
  TorqueSensorModel sensor(TorqueSensorConfig{}, 7, 1);
  Eigen::VectorXd reading;
  EXPECT_THROW(sensor.measure(Eigen::VectorXd::Zero(6), reading), std::invalid_argument);
}

}  // namespace
