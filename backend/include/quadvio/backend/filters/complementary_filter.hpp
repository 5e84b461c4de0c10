#pragma once
// The book's complementary filter (§7.2.3.3): v^ = G(s) v_D + (1 - G(s)) v_I (7.46), G(s) =
// alpha / (s + alpha), alpha = 1/tau = 2 pi f_c, v_D the differentiated VO position, v_I the
// integrated IMU acceleration in W. Discretised with the book's exactly complementary pair (7.47),
// G1(z) = (1-b) z^-1 / (1 - b z^-1), G2(z) = (1 - z^-1) / (1 - b z^-1), b = exp(-T/tau), stepping
// once per usable VO measurement with T = the actual time since the previous one:
//   x^_D[k+1] = b x^_D[k] + (1 - b) (p[k] - p[k-1]) / T[k-1]   intended (7.49), see below
//   x^_I[k+1] = b x^_I[k] + (v_I[k+1] - v_I[k])                 G2 on v_I, the intended (7.48)
//   v^[k+1]   = x^_I[k+1] + x^_D[k+1]                           (7.50)
// (7.49) as printed, b x^_D + (x[k] + x[k-1]) T, integrates a sum of positions (units m s, grows
// without bound): the intended term is G1 applied to the backward difference of the position. The
// printed (7.48), b x^_I + (1 - b) x_I, would be G1 (a low-pass) on v_I, so x^_I + x^_D would not
// be complementary; G2 of (7.47) is applied instead. v_I[k+1] - v_I[k] is the integral of the
// 200 Hz accelerations over the step (trapezoid), so the IMU is used at its own rate, and between
// steps the output runs the same recursion to the query time.
#include <string>

#include "quadvio/backend/filters/book_filter_inputs.hpp"

namespace quadvio::backend {

struct ComplementaryFilterOptions {
  /// f_c of (7.47); the book gives none. 0.5 Hz: the differentiated 13 Hz VO is averaged over
  /// ~4 frames while an accelerometer offset b only biases the velocity by b tau = b * 0.32 s.
  double cutoff_hz = 0.5;
  /// z position: (1 - w) z_vo + w z_as, as LuenbergerObserverOptions::ultrasonic_weight.
  double ultrasonic_weight = 0.5;

  /// Reads a `complementary:` mapping; an omitted key takes the default above (docs/config.md, "Key
  /// policy").
  static ComplementaryFilterOptions fromConfig(const ConfigNode& node);
  std::string describe() const;
};

class ComplementaryFilter final : public BookFilterBase {
 public:
  ComplementaryFilter(const ComplementaryFilterOptions& options,
                      const BookFilterInputOptions& inputs);

  std::string name() const override { return "complementary"; }
  std::string describe() const override;
  const ComplementaryFilterOptions& options() const { return options_; }
  double timeConstantS() const { return tau_s_; }

 protected:
  void onAccel(Timestamp t_ns, const Vec3& a_W_m_s2) override;
  void onVo(Timestamp t_ns, const Vec3& p_W_m, bool after_loss) override;
  FilterOutput outputAt(Timestamp t_ns) const override;
  double altitudeForGate(Timestamp t_ns) const override;

 private:
  Vec3 velocityAt(Timestamp t_ns) const;
  /// v_I(t) - v_I(t_k): accelerations integrated since the last step, held to t_ns.
  Vec3 deltaVAt(Timestamp t_ns) const;

  ComplementaryFilterOptions options_;
  double tau_s_;
  Timestamp t_k_ns_ = 0;
  Vec3 p_k_ = Vec3::Zero();    // position output at step k (VO, z blended with ultrasonic)
  Vec3 u_D_k_ = Vec3::Zero();  // (p[k] - p[k-1]) / T[k-1]
  Vec3 x_D_k_ = Vec3::Zero();
  Vec3 x_I_k_ = Vec3::Zero();
  Vec3 dv_ = Vec3::Zero();  // integral of a_W from t_k to t_int
  Timestamp t_int_ns_ = 0;
  Vec3 last_a_W_ = Vec3::Zero();
  bool have_accel_ = false;
};

}  // namespace quadvio::backend
