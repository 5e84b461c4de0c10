#pragma once
// The book's Kalman filter (§7.1.5, §7.2.3.2): the 9-state constant-acceleration model per axis
// x = [x x' x'' y y' y'' z z' z''] (7.25)/(7.29), x[k+1] = Phi x[k] + w (7.44), fused with the VO
// position, the IMU acceleration in W and the ultrasonic altitude, z = [x_vo x_a,imu y_vo y_a,imu
// z_vo z_a,imu z_as] (7.26), z = H x + v (7.45), predict/update as in the equations after (7.45).
// Asynchronous: each measurement predicts the state to its own time with Phi(dt), dt the actual
// step in ns, then updates with its own rows of H (R is diagonal, so sequential scalar updates
// equal the joint update).
#include <string>

#include "quadvio/backend/filters/book_filter_inputs.hpp"

namespace quadvio::backend {

struct KalmanFilterOptions {
  /// The book's w and v (§7.2.4) are per-step covariances at its 13 Hz rate (OpenCV's
  /// processNoiseCov = w I). Q is applied per unit time: Q(dt) = diag(w) dt * reference_rate_hz,
  /// which equals the book's Q for dt = 1/13 s whatever our measurement rates are.
  double reference_rate_hz = 13.0;
  double w_position_m2 = 0.150;         ///< Q of x, y, z per reference step
  double w_velocity_m2_s2 = 0.150;      ///< Q of the velocities per reference step
  double w_acceleration_m2_s4 = 0.150;  ///< Q of the accelerations per reference step
  double v_vo_m2 = 0.100;               ///< R of each VO position coordinate
  double v_accel_m2_s4 = 0.100;         ///< R of each IMU acceleration coordinate, per sample
  double v_ultrasonic_m2 = 0.100;       ///< R of z_as
  /// P at the first VO: position, velocity, acceleration variances (each axis).
  double p0_position_m2 = 0.100;
  double p0_velocity_m2_s2 = 1.0;
  double p0_acceleration_m2_s4 = 1.0;
  /// Not estimated (the attitude comes from the attitude sensor): the variance the output
  /// covariance states for the rotation block.
  double attitude_std_deg = 0.5;
  /// How the IMU acceleration enters: "per_sample" updates the acceleration states with every
  /// IMU sample (R = v_accel_m2_s4 each); "per_vo" is the book's synchronous model (7.45): one
  /// measurement vector z[k] = [x a_x y a_y z a_z] per vision step, the acceleration being the
  /// mean of the IMU samples since the previous step, with R = v_accel_m2_s4 once per step.
  std::string accel_update = "per_sample";

  /// Reads a `kalman:` mapping; an omitted key takes the default above (docs/config.md, "Key
  /// policy").
  static KalmanFilterOptions fromConfig(const ConfigNode& node);
  std::string describe() const;
};

class KalmanFilter final : public BookFilterBase {
 public:
  using Vector9 = Eigen::Matrix<double, 9, 1>;
  using Matrix9 = Eigen::Matrix<double, 9, 9>;

  KalmanFilter(const KalmanFilterOptions& options, const BookFilterInputOptions& inputs);

  std::string name() const override { return "kalman"; }
  std::string describe() const override;
  const KalmanFilterOptions& options() const { return options_; }

  /// The state (7.29) and its covariance at the last measurement (no prediction to later times).
  const Vector9& state() const { return x_; }
  const Matrix9& covariance() const { return P_; }

  /// Phi(dt): block-diagonal A_{x,y,z} of (7.31) with T = dt.
  static Matrix9 transition(double dt_s);
  /// Q(dt) as described at KalmanFilterOptions.
  static Matrix9 processNoise(const KalmanFilterOptions& o, double dt_s);

 protected:
  void onAccel(Timestamp t_ns, const Vec3& a_W_m_s2) override;
  void onHeight(Timestamp t_ns, double z_W_m) override;
  void onVo(Timestamp t_ns, const Vec3& p_W_m, bool after_loss) override;
  FilterOutput outputAt(Timestamp t_ns) const override;
  double altitudeForGate(Timestamp t_ns) const override;

 private:
  void predictTo(Timestamp t_ns);
  /// Scalar update of state element `index` with measurement z of variance r (Joseph form).
  void updateScalar(int index, double z, double r);

  KalmanFilterOptions options_;
  Timestamp t_ns_ = 0;
  Vector9 x_ = Vector9::Zero();
  Matrix9 P_ = Matrix9::Zero();
  Vec3 last_a_W_ = Vec3::Zero();     // before initialisation: seeds the acceleration states
  Vec3 accel_sum_W_ = Vec3::Zero();  // accel_update per_vo: IMU accelerations since the last VO
  int accel_count_ = 0;
};

}  // namespace quadvio::backend
