// A constant-velocity Kalman filter on a 3-D point, white-acceleration process noise of
// spectral density q (m^2/s^3) and isotropic position measurements of standard deviation
// sigma (m). The three axes are independent with the same noise, so they share one 2 x 2
// covariance (position, velocity).
#pragma once

#include <Eigen/Core>

namespace hwall::tracking {

class ConstantVelocityKalman {
 public:
  ConstantVelocityKalman(double accel_psd_m2_s3, double meas_sigma_m) : q_(accel_psd_m2_s3), r_(meas_sigma_m * meas_sigma_m) {}

  bool initialised() const { return initialised_; }
  void reset() { initialised_ = false; }
  // Starts a track at a measurement, velocity zero (its variance: a hand's speed, 1 m/s).
  void initialise(double t_s, const Eigen::Vector3d& z_m);
  // Predicts to t_s (t_s >= time(); an earlier t_s is ignored) and updates with z_m.
  void update(double t_s, const Eigen::Vector3d& z_m);
  // The state at time(); and predicted to t_s (the covariance is not changed).
  double time() const { return t_s_; }
  const Eigen::Vector3d& position() const { return p_; }
  const Eigen::Vector3d& velocity() const { return v_; }
  Eigen::Vector3d positionAt(double t_s) const { return p_ + (t_s - t_s_) * v_; }
  // The innovation's distance for z_m at t_s (the prediction there minus z).
  double innovation(double t_s, const Eigen::Vector3d& z_m) const { return (positionAt(t_s) - z_m).norm(); }
  double positionVariance() const { return P_(0, 0); }

 private:
  void predict(double t_s);
  double q_, r_;
  bool initialised_ = false;
  double t_s_ = 0.0;
  Eigen::Vector3d p_ = Eigen::Vector3d::Zero(), v_ = Eigen::Vector3d::Zero();
  Eigen::Matrix2d P_ = Eigen::Matrix2d::Identity();
};

}  // namespace hwall::tracking
