#pragma once
// Tracks to replay (issue 15, item 5): reading TUM, EuRoC ground-truth CSV and plain t,x,y,z
// files with errors that name file and line; smoothing noisy positions; playing a track faster
// or slower; and the orientation of a positions-only track by differential flatness: a
// quad-rotor's thrust is along z_B, so z_B is the direction of a_W - g_W (the specific force;
// m a = R f e_3 + m g, the model behind the book's (6.13)-(6.15)), and the yaw is free.
#include <string>
#include <vector>

#include "quadvio/core/constants.hpp"
#include "quadvio/core/trajectory_io.hpp"

namespace quadvio::sim {

/// A track as read: stamped positions and, when the format has them, orientations.
struct Track {
  std::string file;
  std::string format;  ///< "tum", "euroc" or "txyz"
  bool has_orientation = false;
  std::vector<StampedPose> poses;  ///< identity rotations when !has_orientation
  std::vector<int> lines;          ///< per pose, its 1-based line in the file
};

/// Reads a track. The format follows from the first data line: commas and 8 or more columns is
/// an EuRoC ground-truth CSV (t [ns], p [m], q w x y z, further columns ignored); commas and 4
/// columns is t [s], x, y, z [m]; blanks and 8 columns is TUM (t [s] x y z qx qy qz qw); blanks
/// and 4 columns is t x y z. Lines starting with '#' and blank lines are skipped, and so is a
/// first line that is not numeric (a header). Throws DatasetError naming file and line for a
/// wrong column count, a bad number, a non-unit quaternion or a time that does not increase, and
/// naming the file for fewer than 4 poses.
Track readTrack(const std::string& path);

/// Gaussian smoothing of the positions over time (sigma_s; kernel cut at 3 sigma and
/// renormalised at the ends, so a constant or linear motion is unchanged in the middle).
/// sigma_s = 0 leaves the track as it is.
void smoothTrackPositions(Track* track, double sigma_s);

/// Plays the track `time_scale` times as fast: t' = t0 + (t - t0) / time_scale, so durations
/// divide by time_scale, velocities multiply by it and accelerations by its square.
void scaleTrackTime(Track* track, double time_scale);

/// How the yaw of a flatness replay is chosen.
struct YawRule {
  enum class Kind { kConstant, kVelocity, kSinusoid };
  Kind kind = Kind::kConstant;
  double yaw_rad =
      0.0;  ///< constant; velocity: until the speed first exceeds min_speed; sinusoid: centre
  double amplitude_rad = 0.0;  ///< sinusoid
  double period_s = 10.0;      ///< sinusoid
  double min_speed_m_s = 0.2;  ///< velocity: below this horizontal speed the yaw is held
  double max_rate_rad_s = 1.5707963267948966;  ///< velocity: the yaw turns at most this fast
};

/// The rotation R_W_B with z_B along a_W - g_W (g_W = (0, 0, -g)) and the yaw `yaw_rad`: x_B is
/// the heading (cos yaw, sin yaw, 0) made orthogonal to z_B (y_B = z_B x heading, normalised).
/// Throws quadvio::Error when a_W - g_W is zero (free fall) or along the heading.
Mat3 flatnessRotation(const Vec3& a_W, double yaw_rad, double gravity_m_s2 = kGravity_m_s2);

/// The flatness orientation of a positions-only path: fits the positions with a TrajectorySpline
/// of knot_spacing_s, and returns poses every knot_spacing_s / 4 over its span with the spline's
/// positions and flatnessRotation of its acceleration and the yaw rule's heading, ready for a
/// TrajectorySpline of the same knot spacing (which then reproduces these positions).
std::vector<StampedPose> flatnessPoses(const std::vector<StampedPose>& positions,
                                       double knot_spacing_s, const YawRule& yaw,
                                       double gravity_m_s2 = kGravity_m_s2);

}  // namespace quadvio::sim
