#include "quadvio/sim/replay_track.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "quadvio/core/csv.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/sim/trajectory_spline.hpp"

namespace quadvio::sim {

namespace {

constexpr size_t kMinPoses = 4;

/// TUM's and the t,x,y,z files' times: seconds; an integer there is whole seconds (as readTum).
bool parseSecondsStamp(const std::string& token, Timestamp* t) {
  TimeUnit unit = TimeUnit::kSeconds;
  if (!parseTimestamp(token, t, &unit)) return false;
  if (unit == TimeUnit::kNanoseconds && token.find_first_of(".eE") == std::string::npos) {
    return parseTimestamp(token + ".0", t, &unit);
  }
  return true;
}

double wrapAngle(double a) {
  return std::atan2(std::sin(a), std::cos(a));
}

}  // namespace

Track readTrack(const std::string& path) {
  char sep = ' ';
  {
    std::ifstream in(path);
    if (!in) throw DatasetError(path + ": cannot open file");
    std::string line;
    bool any = false;
    while (std::getline(in, line)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
      sep = line.find(',') == std::string::npos ? ' ' : ',';
      any = true;
      break;
    }
    if (!any) {
      throw DatasetError(path + ": no poses; a track needs at least " + std::to_string(kMinPoses));
    }
  }
  const CsvFile f = readCsv(path, sep);
  Track tr;
  tr.file = path;
  size_t first = 0;
  if (!f.rows.empty()) {
    Timestamp t = 0;
    if (!parseTimestamp(f.rows[0].fields[0], &t)) first = 1;  // a header such as "t,x,y,z"
  }
  if (first >= f.rows.size()) {
    throw DatasetError(path + ": no poses; a track needs at least " + std::to_string(kMinPoses));
  }
  const size_t n = f.rows[first].fields.size();
  const std::string where0 = path + ":" + std::to_string(f.rows[first].line);
  if (sep == ',') {
    if (n >= 8) {
      tr.format = "euroc";
    } else if (n == 4) {
      tr.format = "txyz";
    } else {
      throw DatasetError(where0 +
                         ": expected 4 columns (t,x,y,z) or at least 8 (EuRoC ground "
                         "truth: t [ns], p, q w x y z), got " +
                         std::to_string(n));
    }
  } else {
    if (n == 8) {
      tr.format = "tum";
    } else if (n == 4) {
      tr.format = "txyz";
    } else {
      throw DatasetError(where0 +
                         ": expected 8 columns (TUM: t x y z qx qy qz qw) or 4 (t x y z), "
                         "got " +
                         std::to_string(n));
    }
  }
  tr.has_orientation = tr.format != "txyz";
  const size_t values = tr.has_orientation ? 7 : 3;
  for (size_t r = first; r < f.rows.size(); ++r) {
    const CsvRow& row = f.rows[r];
    const std::string where = path + ":" + std::to_string(row.line);
    if (row.fields.size() != n) {
      throw DatasetError(where + ": expected " + std::to_string(n) + " columns as on line " +
                         std::to_string(f.rows[first].line) + ", got " +
                         std::to_string(row.fields.size()));
    }
    Timestamp t = 0;
    const bool ok = tr.format == "euroc" ? parseTimestamp(row.fields[0], &t)
                                         : parseSecondsStamp(row.fields[0], &t);
    if (!ok) {
      throw DatasetError(where + ": expected a time (" +
                         std::string(tr.format == "euroc" ? "ns" : "s") + "), got '" +
                         row.fields[0] + "'");
    }
    double v[7];
    for (size_t i = 0; i < values; ++i) {
      if (!parseDouble(row.fields[i + 1], &v[i]) || !std::isfinite(v[i])) {
        throw DatasetError(where + ": column " + std::to_string(i + 2) +
                           ": expected a finite number, got '" + row.fields[i + 1] + "'");
      }
    }
    Quat q = Quat::Identity();
    if (tr.format == "euroc") q = Quat(v[3], v[4], v[5], v[6]);
    if (tr.format == "tum") q = Quat(v[6], v[3], v[4], v[5]);
    if (std::fabs(q.norm() - 1.0) > 1e-3) {
      throw DatasetError(where + ": quaternion is not unit (norm " + std::to_string(q.norm()) +
                         ")");
    }
    if (!tr.poses.empty() && t <= tr.poses.back().t_ns) {
      throw DatasetError(where + ": time " + formatSeconds(t) +
                         " s does not increase (the pose before, line " +
                         std::to_string(tr.lines.back()) + ", is at " +
                         formatSeconds(tr.poses.back().t_ns) + " s)");
    }
    tr.poses.push_back({t, SE3(q, Vec3(v[0], v[1], v[2]))});
    tr.lines.push_back(row.line);
  }
  if (tr.poses.size() < kMinPoses) {
    throw DatasetError(path + ": " + std::to_string(tr.poses.size()) +
                       " poses; a track needs at least " + std::to_string(kMinPoses));
  }
  return tr;
}

void smoothTrackPositions(Track* track, double sigma_s) {
  if (!(sigma_s >= 0.0) || !std::isfinite(sigma_s)) {
    throw Error("smoothTrackPositions: sigma must be finite and >= 0");
  }
  if (sigma_s == 0.0) return;
  auto& poses = track->poses;
  const Duration reach = fromSeconds(3.0 * sigma_s);
  std::vector<Vec3> out(poses.size());
  size_t lo = 0, hi = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const Timestamp t = poses[i].t_ns;
    while (poses[lo].t_ns < t - reach) ++lo;
    while (hi + 1 < poses.size() && poses[hi + 1].t_ns <= t + reach) ++hi;
    Vec3 sum = Vec3::Zero();
    double w_sum = 0.0;
    for (size_t j = lo; j <= hi; ++j) {
      const double d = toSeconds(poses[j].t_ns - t) / sigma_s;
      const double w = std::exp(-0.5 * d * d);
      sum += w * poses[j].T_W_B.translation();
      w_sum += w;
    }
    out[i] = sum / w_sum;
  }
  for (size_t i = 0; i < poses.size(); ++i) {
    poses[i].T_W_B = SE3(poses[i].T_W_B.quaternion(), out[i]);
  }
}

void scaleTrackTime(Track* track, double time_scale) {
  if (!(time_scale > 0.0) || !std::isfinite(time_scale)) {
    throw Error("scaleTrackTime: time_scale must be positive");
  }
  if (time_scale == 1.0 || track->poses.empty()) return;
  const Timestamp t0 = track->poses.front().t_ns;
  for (size_t i = 0; i < track->poses.size(); ++i) {
    auto& p = track->poses[i];
    p.t_ns =
        t0 + static_cast<Timestamp>(std::llround(static_cast<double>(p.t_ns - t0) / time_scale));
    if (i > 0 && p.t_ns <= track->poses[i - 1].t_ns) {
      throw Error(track->file + ":" + std::to_string(track->lines[i]) +
                  ": poses closer than 1 ns after time_scale");
    }
  }
}

Mat3 flatnessRotation(const Vec3& a_W, double yaw_rad, double gravity_m_s2) {
  // Specific force direction: thrust / m = a_W - g_W with g_W = (0, 0, -g).
  const Vec3 f = a_W + Vec3(0.0, 0.0, gravity_m_s2);
  const double n = f.norm();
  if (!(n > 1e-6) || !std::isfinite(n) || !std::isfinite(yaw_rad)) {
    throw Error("flatnessRotation: no thrust direction (free fall or non-finite input)");
  }
  const Vec3 z_B = f / n;
  // Z-Y-X Euler yaw: x_B is orthogonal to y_C = Rz(yaw) e_y, so the yaw of
  // rollPitchYawFromRotation(R) is yaw_rad exactly.
  const Vec3 y_C(-std::sin(yaw_rad), std::cos(yaw_rad), 0.0);
  Vec3 x_B = y_C.cross(z_B);
  if (!(x_B.norm() > 1e-6)) {
    throw Error("flatnessRotation: the thrust lies along the yaw's y axis (roll of 90 degrees)");
  }
  x_B.normalize();
  Mat3 R;
  R.col(0) = x_B;
  R.col(1) = z_B.cross(x_B);
  R.col(2) = z_B;
  return R;
}

std::vector<StampedPose> flatnessPoses(const std::vector<StampedPose>& positions,
                                       double knot_spacing_s, const YawRule& yaw,
                                       double gravity_m_s2) {
  std::vector<StampedPose> in = positions;
  for (auto& p : in) p.T_W_B = SE3(Quat::Identity(), p.T_W_B.translation());
  const TrajectorySpline spline(in, knot_spacing_s);
  const Duration h = std::max<Duration>(1, fromSeconds(knot_spacing_s) / 4);
  const double kTwoPi = 2.0 * std::acos(-1.0);
  std::vector<StampedPose> out;
  double psi = yaw.yaw_rad;
  for (Timestamp t = spline.startNs(); t <= spline.endNs(); t += h) {
    const Vec3 v = spline.velocityW(t);
    const double dt_s = toSeconds(t - spline.startNs());
    switch (yaw.kind) {
      case YawRule::Kind::kConstant:
        psi = yaw.yaw_rad;
        break;
      case YawRule::Kind::kSinusoid:
        psi = yaw.yaw_rad + yaw.amplitude_rad * std::sin(kTwoPi * dt_s / yaw.period_s);
        break;
      case YawRule::Kind::kVelocity: {
        // Along the horizontal velocity; below min_speed the yaw eases towards it by the
        // fraction (speed / min_speed)^2 per sample, so it holds still while hovering; and it
        // turns at most max_rate (the heading of a slow, turning flight can swing fast).
        const double speed = v.head<2>().norm();
        if (speed > 0.0) {
          const double heading = std::atan2(v.y(), v.x());
          const double w = std::min(1.0, std::pow(speed / yaw.min_speed_m_s, 2));
          const double step_max = yaw.max_rate_rad_s * toSeconds(h);
          psi = wrapAngle(psi + std::clamp(w * wrapAngle(heading - psi), -step_max, step_max));
        }
        break;
      }
    }
    const Mat3 R = flatnessRotation(spline.accelerationW(t), psi, gravity_m_s2);
    out.push_back({t, SE3(Quat(R).normalized(), spline.pose(t).translation())});
  }
  return out;
}

}  // namespace quadvio::sim
