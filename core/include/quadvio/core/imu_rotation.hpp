#pragma once
// The body's rotation between two times from the gyro alone: what a frontend needs to predict
// where the features moved (StereoFrame::q_Bprev_B), without any estimator.
#include <optional>
#include <vector>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/core/time.hpp"

namespace quadvio {

/// R_B(t0)_B(t1) as a quaternion (maps body vectors at t1 into the body frame at t0): the product
/// of exp((w_k - bias) dt_k) over the samples in [t0, t1], the rate taken as the mean of the two
/// ends of each step (midpoint rule) and interpolated linearly at t0 and t1. `samples` must be in
/// increasing time. nullopt when they do not cover [t0, t1] or t1 < t0.
std::optional<Quat> gyroRotationBetween(const std::vector<ImuSample>& samples, Timestamp t0_ns,
                                        Timestamp t1_ns, const Vec3& gyro_bias_rad_s);

}  // namespace quadvio
