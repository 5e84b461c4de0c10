#include "quadvio/backend/filters/luenberger_observer.hpp"

#include <cmath>
#include <sstream>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

LuenbergerObserverOptions LuenbergerObserverOptions::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"l", "ultrasonic_weight", "accel_offset_gain"});
  const LuenbergerObserverOptions d;
  LuenbergerObserverOptions o;
  const std::vector<double> l =
      node.has("l") ? node.getDoubleList("l", 6) : std::vector<double>(d.l.begin(), d.l.end());
  for (size_t i = 0; i < 6; ++i) {
    if (!(std::abs(l[i]) <= 10.0)) {
      throw ConfigError(node.where("l") + ": l" + std::to_string(i + 1) + " = " +
                        std::to_string(l[i]) + " is outside [-10, 10]");
    }
    o.l[i] = l[i];
  }
  o.ultrasonic_weight = node.getDoubleOr("ultrasonic_weight", d.ultrasonic_weight, 0.0, 1.0);
  o.accel_offset_gain = node.getDoubleOr("accel_offset_gain", d.accel_offset_gain, 0.0, 0.1);
  return o;
}

std::string LuenbergerObserverOptions::describe() const {
  std::ostringstream os;
  os << "luenberger: l1..l6 [" << l[0] << ", " << l[1] << ", " << l[2] << ", " << l[3] << ", "
     << l[4] << ", " << l[5] << "] per vision step, ultrasonic_weight " << ultrasonic_weight
     << ", accel_offset_gain (l7) " << accel_offset_gain << "\n";
  return os.str();
}

LuenbergerObserver::LuenbergerObserver(const LuenbergerObserverOptions& options,
                                       const BookFilterInputOptions& inputs)
    : BookFilterBase(inputs), options_(options), L_(gainMatrix(options.l)), C_(outputMatrix()) {}

std::string LuenbergerObserver::describe() const {
  return options_.describe() + inputOptions().describe();
}

LuenbergerObserver::Matrix9 LuenbergerObserver::stateMatrix(double T) {
  Matrix9 A = Matrix9::Zero();
  for (int a = 0; a < 3; ++a) {
    A.block<3, 3>(3 * a, 3 * a) << 1.0, T, 0.5 * T * T, 0.0, 1.0, T, 0.0, 0.0, 1.0;  // (7.31)
  }
  return A;
}

LuenbergerObserver::Matrix6x9 LuenbergerObserver::outputMatrix() {
  Matrix6x9 C = Matrix6x9::Zero();
  for (int a = 0; a < 3; ++a) {
    C(2 * a, 3 * a) = 1.0;          // position (7.32)
    C(2 * a + 1, 3 * a + 2) = 1.0;  // acceleration
  }
  return C;
}

LuenbergerObserver::Matrix9x6 LuenbergerObserver::gainMatrix(const std::array<double, 6>& l) {
  Matrix9x6 L = Matrix9x6::Zero();
  for (int a = 0; a < 3; ++a) {
    L.block<3, 2>(3 * a, 2 * a) << l[0], l[1], l[2], l[3], l[4], l[5];
  }
  return L;
}

LuenbergerObserver::Matrix9 LuenbergerObserver::errorDynamics(const std::array<double, 6>& l,
                                                              double T_s) {
  return stateMatrix(T_s) - gainMatrix(l) * outputMatrix();
}

Eigen::Matrix4d LuenbergerObserver::errorDynamicsWithOffset(const std::array<double, 6>& l,
                                                            double l7, double T) {
  // Rows: (7.35)-(7.37) with the acceleration output a^ + b^, then the offset's integral.
  Eigen::Matrix4d M;
  M << 1.0 - l[0], T, 0.5 * T * T - l[1], -l[1],  //
      -l[2], 1.0, T - l[3], -l[3],                //
      -l[4], 0.0, 1.0 - l[5], -l[5],              //
      l7, 0.0, 0.0, 1.0;
  return M;
}

void LuenbergerObserver::onAccel(Timestamp /*t_ns*/, const Vec3& a_W_m_s2) {
  accel_sum_ += a_W_m_s2;
  ++accel_count_;
  last_a_W_ = a_W_m_s2;
  have_accel_ = true;
}

Vec3 LuenbergerObserver::fusedPosition(Timestamp t_ns, const Vec3& p_vo) const {
  Vec3 p = p_vo;
  p.z() = heldHeightBlend(t_ns, p_vo.z(), options_.ultrasonic_weight);
  return p;
}

void LuenbergerObserver::onVo(Timestamp t_ns, const Vec3& p_W_m, bool after_loss) {
  const Vec3 p = fusedPosition(t_ns, p_W_m);
  const bool have_mean = accel_count_ > 0;
  // The measured acceleration less the estimated offset: the acceleration output of the model is
  // a^ + b^ (see the header).
  const Vec3 a = (have_mean ? Vec3(accel_sum_ / accel_count_) : last_a_W_) - b_hat_W_m_s2_;
  accel_sum_.setZero();
  accel_count_ = 0;
  if (!initialised() || after_loss) {
    // Start (or restart after a loss: the extrapolation over the gap is not trusted) at the VO
    // position, at rest, with the measured acceleration; e = 0 since x^ matches y.
    markStarted();
    t_k_ns_ = t_ns;
    x_k_.setZero();
    for (int i = 0; i < 3; ++i) {
      x_k_(3 * i) = p[i];
      x_k_(3 * i + 2) = have_accel_ ? a[i] : 0.0;
    }
    e_k_.setZero();
    return;
  }
  // (7.33): x^[k+1] = A(T) x^[k] - L (C x^[k] - y[k]), T = the actual step.
  x_k_ = stateAt(t_ns);
  t_k_ns_ = t_ns;
  Eigen::Matrix<double, 6, 1> y;
  y << p.x(), a.x(), p.y(), a.y(), p.z(), a.z();
  e_k_ = C_ * x_k_ - y;
  if (!have_accel_) {
    for (int i = 0; i < 3; ++i) e_k_(2 * i + 1) = 0.0;  // no IMU yet: no acceleration output
    return;
  }
  // b^[k+1] = b^[k] + l7 (x^[k] - x[k]): a persistent position error means an acceleration offset.
  for (int i = 0; i < 3; ++i) b_hat_W_m_s2_[i] += options_.accel_offset_gain * e_k_(2 * i);
}

LuenbergerObserver::Vector9 LuenbergerObserver::stateAt(Timestamp t_ns) const {
  return stateMatrix(toSeconds(t_ns - t_k_ns_)) * x_k_ - L_ * e_k_;
}

BookFilterBase::FilterOutput LuenbergerObserver::outputAt(Timestamp t_ns) const {
  const Vector9 x = stateAt(t_ns);
  FilterOutput out;
  for (int i = 0; i < 3; ++i) {
    out.p_W_m[i] = x(3 * i);
    out.v_W_m_s[i] = x(3 * i + 1);
  }
  return out;
}

double LuenbergerObserver::altitudeForGate(Timestamp t_ns) const {
  return stateAt(t_ns)(6);
}

}  // namespace quadvio::backend
