#pragma once
// The book's Luenberger observer (§7.2.3.1): x^[k+1] = A x^[k] - L (C x^[k] - y[k]) (7.33)-(7.34),
// per axis (7.35)-(7.43), on the model (7.27)-(7.32) with outputs y = [x x'' y y'' z z''] (7.30;
// the printed y' is C_y's y'').
//
// The gains l1..l6 are per step: the book's were used at its 13 Hz vision rate (T = 1/13 s; note
// l2 = 0.005 and l4 = 0.100 are T^2/2 and T for T = 0.1 s). So the observer steps once per usable
// VO measurement, with T = the actual time since the previous step (int64 ns), and y[k] = (VO
// position, altitude blended with the ultrasonic, mean of the IMU accelerations in W since the
// previous step). Stepping at the IMU's 200 Hz with the same gains would make l4 = 0.1 twenty
// times T: each noisy acceleration sample would move the velocity by 0.1 s worth of it instead
// of T's worth, and l1, l3 would act 15 times per book step. Between steps the output is
// A(t - t_k) x^[k] - L e[k], which equals x^[k+1] when t reaches the next step.
//
// Added to the book (docs/estimators.md, "Accelerometer offsets"): an estimate b^ of the offset of
// the measured acceleration (accelerometer bias, gravity leaking through attitude error), which
// the book's model lacks: the acceleration output is a^ + b^ and b^[k+1] = b^[k] + l7 (x^[k] -
// x[k]), an integral of the position error. The book's l1..l6 are unchanged; l7 = 0 is exactly the
// book's observer. With the book's l3 an offset b otherwise costs (l1/l3 - T/2) b = 10.5 b of
// velocity error, which in the closed loop pushed the vehicle metres off its setpoint.
#include <array>
#include <string>

#include "quadvio/backend/filters/book_filter_inputs.hpp"

namespace quadvio::backend {

struct LuenbergerObserverOptions {
  /// l1..l6 of L_{x,y,z} (§7.2.4): the same for the three axes, as in the book.
  std::array<double, 6> l = {0.210, 0.005, 0.020, 0.100, 0.000, 0.300};
  /// z position output: (1 - w) z_vo + w z_as with the latest ultrasonic height (if not older
  /// than inputs.ultrasonic.max_age_s); 0.5 weights them equally, like the Kalman filter's equal
  /// v. 0 ignores the ultrasonic.
  double ultrasonic_weight = 0.5;
  /// l7: per-step gain of the acceleration-offset estimate on the position error [1/s^2]; 0 = the
  /// book's observer without it.
  double accel_offset_gain = 0.001;

  /// Reads a `luenberger:` mapping; an omitted key takes the default above (docs/config.md, "Key
  /// policy").
  static LuenbergerObserverOptions fromConfig(const ConfigNode& node);
  std::string describe() const;
};

class LuenbergerObserver final : public BookFilterBase {
 public:
  using Vector9 = Eigen::Matrix<double, 9, 1>;
  using Matrix9 = Eigen::Matrix<double, 9, 9>;
  using Matrix9x6 = Eigen::Matrix<double, 9, 6>;
  using Matrix6x9 = Eigen::Matrix<double, 6, 9>;

  LuenbergerObserver(const LuenbergerObserverOptions& options,
                     const BookFilterInputOptions& inputs);

  std::string name() const override { return "luenberger"; }
  std::string describe() const override;
  const LuenbergerObserverOptions& options() const { return options_; }

  /// A of (7.31) with step T, C of (7.32), L of §7.2.3.1.
  static Matrix9 stateMatrix(double T_s);
  static Matrix6x9 outputMatrix();
  static Matrix9x6 gainMatrix(const std::array<double, 6>& l);
  /// Error dynamics e[k+1] = (A - L C) e[k] of §7.2.3.1.
  static Matrix9 errorDynamics(const std::array<double, 6>& l, double T_s);
  /// Error dynamics of one axis with the acceleration-offset state, e = (x, x', x'', b):
  /// the book's 3x3 block of A - LC with the offset entering through the acceleration output, and
  /// e_b[k+1] = e_b[k] + l7 e_x[k]. l7 = 0 leaves the offset's eigenvalue at 1 (not estimated).
  static Eigen::Matrix4d errorDynamicsWithOffset(const std::array<double, 6>& l, double l7,
                                                 double T_s);
  /// The current acceleration-offset estimate b^ in W [m/s^2].
  const Vec3& accelOffsetEstimate() const { return b_hat_W_m_s2_; }

 protected:
  void onAccel(Timestamp t_ns, const Vec3& a_W_m_s2) override;
  void onVo(Timestamp t_ns, const Vec3& p_W_m, bool after_loss) override;
  FilterOutput outputAt(Timestamp t_ns) const override;
  double altitudeForGate(Timestamp t_ns) const override;

 private:
  Vector9 stateAt(Timestamp t_ns) const;
  Vec3 fusedPosition(Timestamp t_ns, const Vec3& p_vo) const;

  LuenbergerObserverOptions options_;
  Matrix9x6 L_;
  Matrix6x9 C_;
  Timestamp t_k_ns_ = 0;                                                   // time of the last step
  Vector9 x_k_ = Vector9::Zero();                                          // x^[k]
  Eigen::Matrix<double, 6, 1> e_k_ = Eigen::Matrix<double, 6, 1>::Zero();  // C x^[k] - y[k]
  Vec3 accel_sum_ = Vec3::Zero();  // IMU accelerations since the last step
  int accel_count_ = 0;
  Vec3 last_a_W_ = Vec3::Zero();
  bool have_accel_ = false;
  Vec3 b_hat_W_m_s2_ = Vec3::Zero();  // acceleration-offset estimate (kept across restarts)
};

}  // namespace quadvio::backend
