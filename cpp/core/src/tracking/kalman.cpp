#include "hwall/tracking/kalman.hpp"

namespace hwall::tracking {

void ConstantVelocityKalman::initialise(double t_s, const Eigen::Vector3d& z_m) {
  initialised_ = true;
  t_s_ = t_s;
  p_ = z_m;
  v_.setZero();
  P_ << r_, 0.0, 0.0, 1.0;
}

void ConstantVelocityKalman::predict(double t_s) {
  const double dt = t_s - t_s_;
  if (!(dt > 0.0)) return;
  p_ += dt * v_;
  Eigen::Matrix2d F;
  F << 1.0, dt, 0.0, 1.0;
  Eigen::Matrix2d Q;
  Q << q_ * dt * dt * dt / 3.0, q_ * dt * dt / 2.0, q_ * dt * dt / 2.0, q_ * dt;
  P_ = F * P_ * F.transpose() + Q;
  t_s_ = t_s;
}

void ConstantVelocityKalman::update(double t_s, const Eigen::Vector3d& z_m) {
  if (!initialised_) {
    initialise(t_s, z_m);
    return;
  }
  predict(t_s);
  const double s = P_(0, 0) + r_;
  const Eigen::Vector2d K(P_(0, 0) / s, P_(1, 0) / s);
  const Eigen::Vector3d y = z_m - p_;
  p_ += K(0) * y;
  v_ += K(1) * y;
  Eigen::Matrix2d IKH = Eigen::Matrix2d::Identity();
  IKH(0, 0) -= K(0);
  IKH(1, 0) -= K(1);
  P_ = IKH * P_;
  P_ = 0.5 * (P_ + P_.transpose());
}

}  // namespace hwall::tracking
