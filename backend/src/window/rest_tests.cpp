#include "quadvio/backend/window/rest_tests.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

namespace quadvio::backend::window {

std::string fmtNumber(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

RestCheck checkImuRest(const std::vector<ImuSample>& imu, Timestamp t0_ns, Timestamp t1_ns,
                       const ImuBias& bias, double gravity_m_s2, const RestThresholds& th) {
  RestCheck c;
  Vec3 g = Vec3::Zero(), a = Vec3::Zero();
  int n = 0;
  for (const auto& s : imu) {
    if (s.t_ns < t0_ns || s.t_ns > t1_ns) continue;
    g += s.gyro_rad_s;
    a += s.accel_m_s2;
    ++n;
  }
  if (n < 3) {
    c.reason = th.section + ": " + std::to_string(n) + " IMU samples in the rest window, need 3";
    return c;
  }
  const double rate = (g / n - bias.gyro_rad_s).norm();
  if (rate > th.max_mean_rate_rad_s) {
    c.reason = th.section + ": mean rotation rate " + fmtNumber(rate) + " rad/s above " +
               th.section + ".max_mean_rate_rad_s " + fmtNumber(th.max_mean_rate_rad_s) +
               " (rotating)";
    return c;
  }
  const double g_err = std::abs((a / n - bias.accel_m_s2).norm() - gravity_m_s2);
  if (g_err > th.max_gravity_error_m_s2) {
    c.reason = th.section + ": | |mean accel| - g | = " + fmtNumber(g_err) + " m/s^2 above " +
               th.section + ".max_gravity_error_m_s2 " + fmtNumber(th.max_gravity_error_m_s2) +
               " (accelerating)";
    return c;
  }
  c.at_rest = true;
  return c;
}

RestCheck checkVisualRest(const FrameTracks& ref, const FrameTracks& cur,
                          const RestThresholds& th) {
  RestCheck c;
  std::map<std::uint64_t, Eigen::Vector2d> ref_px;
  for (const auto& ft : ref.features) {
    if (ft.left_px.allFinite()) ref_px[ft.id] = ft.left_px;
  }
  std::vector<double> d;
  for (const auto& ft : cur.features) {
    auto it = ref_px.find(ft.id);
    if (it != ref_px.end() && ft.left_px.allFinite()) d.push_back((ft.left_px - it->second).norm());
  }
  if (static_cast<int>(d.size()) < th.min_features) {
    c.reason = th.section + ": " + std::to_string(d.size()) + " features shared with the frame " +
               fmtNumber(toSeconds(cur.t_ns - ref.t_ns)) + " s before, below " + th.section +
               ".min_features " + std::to_string(th.min_features) + " (parallax not checkable)";
    return c;
  }
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  const double median = d[d.size() / 2];
  if (median > th.max_parallax_px) {
    c.reason = th.section + ": median parallax " + fmtNumber(median) + " px over " +
               fmtNumber(toSeconds(cur.t_ns - ref.t_ns)) + " s above " + th.section +
               ".max_parallax_px " + fmtNumber(th.max_parallax_px) + " (the view moves)";
    return c;
  }
  c.at_rest = true;
  return c;
}

const FrameTracks* restReference(const std::deque<FrameTracks>& recent, Timestamp t_ns,
                                 double window_s) {
  for (const auto& r : recent) {
    const Duration dt = t_ns - r.t_ns;
    if (dt <= fromSeconds(window_s)) {
      return dt >= fromSeconds(0.5 * window_s) ? &r : nullptr;
    }
  }
  return nullptr;
}

}  // namespace quadvio::backend::window
