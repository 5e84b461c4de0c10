// gyroRotationBetween against closed forms: a constant rate (exact), a rate ramp about one axis
// (the midpoint rule integrates it exactly), a bias, partial first and last steps, and the
// spans it must refuse.
#include <gtest/gtest.h>

#include <cmath>

#include "quadvio/core/imu_rotation.hpp"

using namespace quadvio;

namespace {

template <class Rate>
std::vector<ImuSample> samplesAt(Timestamp t0, Timestamp dt, int n, Rate rate) {
  std::vector<ImuSample> s(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    s[static_cast<size_t>(k)].t_ns = t0 + k * dt;
    s[static_cast<size_t>(k)].gyro_rad_s = rate(toSeconds(k * dt));
  }
  return s;
}

double angleBetween(const Quat& a, const Quat& b) {
  return 2.0 * std::asin(std::min(1.0, (a.conjugate() * b).vec().norm()));
}

}  // namespace

TEST(GyroRotationBetween, ConstantRateRampAndBiasMatchClosedForms) {
  const Vec3 w(0.3, -0.2, 0.9);
  const auto constant = samplesAt(1'000'000'000, 5'000'000, 100, [&](double) { return w; });
  // Between samples (partial first and last steps): exactly exp(w T).
  const Timestamp t0 = 1'000'000'000 + 12'345'678, t1 = t0 + 230'000'000;
  const auto q = gyroRotationBetween(constant, t0, t1, Vec3::Zero());
  ASSERT_TRUE(q);
  EXPECT_LT(angleBetween(*q, expSO3(w * toSeconds(t1 - t0))), 1e-12);
  // The bias comes off the rate.
  const Vec3 bias(0.01, 0.02, -0.08);
  const auto biased = samplesAt(1'000'000'000, 5'000'000, 100, [&](double) { return w + bias; });
  const auto qb = gyroRotationBetween(biased, t0, t1, bias);
  ASSERT_TRUE(qb);
  EXPECT_LT(angleBetween(*qb, *q), 1e-12);
  // A ramp about z: the angle is the rate's integral, which the midpoint rule gets exactly.
  const auto ramp =
      samplesAt(0, 5'000'000, 200, [](double t) { return Vec3(0.0, 0.0, 0.5 + 2.0 * t); });
  const Timestamp a = 7'000'000, b = 801'000'000;
  const auto qr = gyroRotationBetween(ramp, a, b, Vec3::Zero());
  ASSERT_TRUE(qr);
  const auto integral = [](double t) { return 0.5 * t + t * t; };
  const double angle = integral(toSeconds(b)) - integral(toSeconds(a));
  EXPECT_LT(angleBetween(*qr, Quat(Eigen::AngleAxisd(angle, Vec3::UnitZ()))), 1e-12);
  // The direction: body vectors at t1 into the body frame at t0 (a positive yaw rate turns the
  // body's x axis towards its y axis, so x at t1 is seen rotated by +angle from t0).
  EXPECT_NEAR((*qr * Vec3::UnitX()).y(), std::sin(angle), 1e-12);
  // Zero span, and spans the samples do not cover.
  EXPECT_LT(angleBetween(*gyroRotationBetween(constant, t0, t0, Vec3::Zero()), Quat::Identity()),
            1e-15);
  EXPECT_FALSE(gyroRotationBetween(constant, t1, t0, Vec3::Zero()));
  EXPECT_FALSE(gyroRotationBetween(constant, 999'000'000, t1, Vec3::Zero()));
  EXPECT_FALSE(gyroRotationBetween(constant, t0, 3'000'000'000, Vec3::Zero()));
  EXPECT_FALSE(gyroRotationBetween({}, t0, t1, Vec3::Zero()));
}
