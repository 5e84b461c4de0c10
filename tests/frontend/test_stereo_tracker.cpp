#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <opencv2/calib3d.hpp>
#include <set>
#include <sstream>

#include "frontend_fixtures.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::frontend;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Epipolar distance computed independently of the tracker: OpenCV's undistortPoints and the
// essential matrix from the rig's extrinsics, distance in cam1 pixels of the pinhole image.
class IndependentEpipolar {
 public:
  explicit IndependentEpipolar(const calib::StereoRig& rig) : rig_(rig) {
    const SE3 T_C1_C0 = rig.T_C0_C1.inverse();
    E_ = hat(T_C1_C0.translation()) * T_C1_C0.rotationMatrix();
  }
  double operator()(const Eigen::Vector2d& l, const Eigen::Vector2d& r) const {
    const Vec3 x0 = undistort(rig_.cam0, l), x1 = undistort(rig_.cam1, r);
    const Vec3 line = E_ * x0;
    return std::abs(x1.dot(line)) / std::hypot(line.x() / rig_.cam1.fx, line.y() / rig_.cam1.fy);
  }

 private:
  static Vec3 undistort(const calib::PinholeRadtan& c, const Eigen::Vector2d& px) {
    const cv::Matx33d K(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    const std::vector<double> D = {c.k1, c.k2, c.p1, c.p2, c.k3};
    std::vector<cv::Point2d> in = {cv::Point2d(px.x(), px.y())}, out;
    cv::undistortPoints(
        in, out, K, D, cv::noArray(), cv::noArray(),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));
    return Vec3(out[0].x, out[0].y, 1.0);
  }
  calib::StereoRig rig_;
  Mat3 E_;
};

struct SnippetFigures {
  double min_tracked = 0, median_tracked = 0, min_matched = 0, median_matched = 0;
  double median_epipolar_px = 0, max_epipolar_px = 0;
  int matches = 0, vo_ok = 0, vo_lost = 0;
  double median_inliers = 0, drift_mm = 0, drift_deg = 0;
};

// Runs the frontend over the 95 frames of the standing MAV, checking ids and ages on the way.
SnippetFigures runSnippet(const AslDataset& ds, const FrontendOptions& options) {
  const calib::StereoRig rig = test::eurocRig(ds);
  const IndependentEpipolar epi(rig);
  StereoFrontend fe(rig, options);
  std::vector<double> counts, matched, epi_errors, inliers;
  std::map<std::uint64_t, int> last_age;
  std::map<std::uint64_t, size_t> last_frame;
  SnippetFigures fig;
  FrontendOutput out;
  for (size_t i = 0; i < ds.stereoPairs().size(); ++i) {
    out = fe.process(ds.loadStereoFrame(i));
    const auto& f = out.tracks.features;
    EXPECT_GE(f.size(), 150u) << "frame " << i;
    EXPECT_EQ(out.tracker.status, TrackerStats::Status::kOk) << "frame " << i;
    counts.push_back(static_cast<double>(f.size()));
    matched.push_back(out.tracker.stereo_matched);
    std::set<std::uint64_t> ids;
    for (const FeatureTrack& t : f) {
      EXPECT_TRUE(ids.insert(t.id).second) << "duplicate id " << t.id;
      // Stable ids: a feature seen in the previous frame is one frame older now.
      if (last_frame.count(t.id) && last_frame[t.id] + 1 == i) {
        EXPECT_EQ(t.age, last_age[t.id] + 1);
      } else {
        EXPECT_EQ(t.age, 0) << "id " << t.id << " reappeared";
      }
      last_age[t.id] = t.age;
      last_frame[t.id] = i;
      if (t.right_px) epi_errors.push_back(epi(t.left_px, *t.right_px));
    }
    fig.vo_ok += out.vo.measurement.status == VoMeasurement::Status::kOk ? 1 : 0;
    fig.vo_lost += out.vo.measurement.status == VoMeasurement::Status::kLost ? 1 : 0;
    if (i > 0) inliers.push_back(out.vo.measurement.inliers);
    EXPECT_TRUE(out.vo.measurement.T_W_B.translation().allFinite());
  }
  fig.min_tracked = *std::min_element(counts.begin(), counts.end());
  fig.median_tracked = median(counts);
  fig.min_matched = *std::min_element(matched.begin(), matched.end());
  fig.median_matched = median(matched);
  fig.matches = static_cast<int>(epi_errors.size());
  fig.median_epipolar_px = median(epi_errors);
  fig.max_epipolar_px = *std::max_element(epi_errors.begin(), epi_errors.end());
  fig.median_inliers = median(inliers);
  const SE3& T = out.vo.measurement.T_W_B;  // W = body at the first frame; the MAV stands still
  fig.drift_mm = 1e3 * T.translation().norm();
  fig.drift_deg = angularDistance(T.quaternion(), Quat::Identity()) * 180.0 / M_PI;
  std::cout << "[ figures  ] reference_mode " << options.vo.reference_mode << ", weighting "
            << options.vo.weighting << ", refinement " << options.vo.refinement
            << ": tracked features per frame min " << fig.min_tracked << ", median "
            << fig.median_tracked << "; stereo matches min " << fig.min_matched << ", median "
            << fig.median_matched << "\n[ figures  ] epipolar error of " << fig.matches
            << " matches (independent check): median " << fig.median_epipolar_px << " px, max "
            << fig.max_epipolar_px << " px\n[ figures  ] VO " << fig.vo_ok
            << "/95 frames ok, median inliers " << fig.median_inliers << ", drift over the snippet "
            << fig.drift_mm << " mm, " << fig.drift_deg << " deg\n";
  return fig;
}

}  // namespace

TEST(StereoFrontendEuroc, TracksEpipolarAndDriftOnTheStandingMav) {
  const std::string dir = test::microDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  ASSERT_EQ(ds.stereoPairs().size(), 95u);
  const SnippetFigures fig = runSnippet(ds, FrontendOptions{});
  RecordProperty("median_epipolar_px", std::to_string(fig.median_epipolar_px));
  RecordProperty("vo_drift_mm", std::to_string(fig.drift_mm));
  RecordProperty("vo_drift_deg", std::to_string(fig.drift_deg));
  // The tracker's own check (1 px) and the independent one agree up to undistortion round-off.
  EXPECT_LE(fig.max_epipolar_px, 1.0 + 1e-3);
  EXPECT_LT(fig.median_epipolar_px, 0.5);
  // Issue 5 asks for >= 150 tracked features (asserted per frame in runSnippet); of the ~220
  // the default cap keeps (60 per quadrant), about 150 are matched in the right image (measured
  // min 149): guard that level.
  EXPECT_GE(fig.min_matched, 140.0);
  EXPECT_LT(fig.drift_mm, 20.0);  // issue 5: below 2 cm
  EXPECT_LT(fig.drift_deg, 0.5);  // and 0.5 deg over the snippet
  EXPECT_EQ(fig.vo_ok, 95);
}

TEST(StereoFrontendEuroc, KeyframeReferenceAndTheBooksLiteralVo) {
  // The default chains frame to frame (7.20), 94 links over the snippet. The keyframe reference
  // (one link per keyframe) with the default refinement; then the book's literal VO (unweighted
  // (7.11), no refinement), whose drift is a random walk: both held to the 2 cm / 0.5 deg
  // (docs/frontend.md).
  const std::string dir = test::microDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  FrontendOptions o;
  o.vo.reference_mode = "keyframe";
  const SnippetFigures fig = runSnippet(ds, o);
  EXPECT_LT(fig.drift_mm, 20.0);
  EXPECT_LT(fig.drift_deg, 0.5);
  EXPECT_EQ(fig.vo_lost, 0);
  o.vo.reference_mode = "previous_frame";
  o.vo.weighting = "none";
  o.vo.refinement = "none";
  const SnippetFigures book = runSnippet(ds, o);
  EXPECT_LT(book.drift_mm, 20.0);
  EXPECT_LT(book.drift_deg, 0.5);
  EXPECT_EQ(book.vo_lost, 0);
}

namespace {

// Two left frames of a pure camera rotation (a real EuRoC image warped by K R K^-1 on a pinhole
// rig without distortion), and the body rotation the gyro would give for it.
struct TurnPair {
  calib::StereoRig rig;
  StereoFrame first, second;
  cv::Matx33d H;  // maps a pixel of the first frame to the second
  Quat q_Bprev_B;
};

TurnPair turnPair(const AslDataset& ds, double yaw_deg) {
  TurnPair p;
  p.rig = test::eurocRig(ds);
  calib::PinholeRadtan& c = p.rig.cam0;
  c.k1 = c.k2 = c.p1 = c.p2 = c.k3 = 0.0;
  const Mat3 R_Ccur_Cprev = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Vec3::UnitY()).matrix();
  Mat3 K;
  K << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1;
  const Mat3 H = K * R_Ccur_Cprev * K.inverse();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) p.H(r, k) = H(r, k);
  const StereoFrame f = ds.loadStereoFrame(0);
  const cv::Mat left = wrapGrayImage(f.left);
  cv::Mat warped;
  cv::warpPerspective(left, warped, cv::Mat(p.H), left.size(), cv::INTER_LINEAR);
  p.first.t_ns = f.t_ns;
  p.first.left = f.left;
  p.second.t_ns = f.t_ns + 50'000'000;
  p.second.left = test::grayFromMat(warped);
  // The camera turned by R_Ccur_Cprev: the body by R_Bprev_Bcur = R_B_C R_Cprev_Ccur R_B_C^T.
  const Mat3 R_B_C = p.rig.T_B_C0.rotationMatrix();
  p.q_Bprev_B = Quat(R_B_C * R_Ccur_Cprev.transpose() * R_B_C.transpose());
  return p;
}

struct TurnResult {
  TrackerStats stats;
  size_t first_features = 0;
  double max_error_px = 0.0;  // of the surviving tracks against H
  int correct = 0;            // surviving tracks within 1 px of H's answer
};

TurnResult trackTurn(const TurnPair& p, const TrackerOptions& o, std::optional<Quat> prior) {
  StereoTracker tracker(p.rig, o);
  const FrameTracks a = tracker.process(p.first);
  StereoFrame second = p.second;
  second.q_Bprev_B = prior;
  const FrameTracks b = tracker.process(second);
  TurnResult r;
  r.stats = tracker.lastStats();
  r.first_features = a.features.size();
  std::map<std::uint64_t, Eigen::Vector2d> before;
  for (const auto& f : a.features) before[f.id] = f.left_px;
  for (const auto& f : b.features) {
    const auto it = before.find(f.id);
    if (it == before.end()) continue;  // detected in the second frame
    const cv::Vec3d h = p.H * cv::Vec3d(it->second.x(), it->second.y(), 1.0);
    const Eigen::Vector2d expected(h[0] / h[2], h[1] / h[2]);
    const double e = (f.left_px - expected).norm();
    r.max_error_px = std::max(r.max_error_px, e);
    r.correct += e < 1.0 ? 1 : 0;
  }
  return r;
}

}  // namespace

TEST(StereoTrackerGyroPrior, ARotationPriorTracksAFastTurnOnOneLevelAndABadOneFallsBack) {
  // issue 22: with the gyro's rotation the temporal LK starts where the turn moved each feature
  // and needs lk_predicted_levels only. A 4 deg turn moves the features by ~32 px, beyond the
  // reach of the full-resolution level alone (0 levels above it here, to make that plain).
  const std::string dir = test::microDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  const TurnPair p = turnPair(ds, 4.0);
  TrackerOptions o;  // features detected in the second frame are left out by their ids
  o.lk_predicted_levels = 0;

  const TurnResult good = trackTurn(p, o, p.q_Bprev_B);
  const int n = static_cast<int>(good.first_features);
  ASSERT_GT(n, 100);
  EXPECT_EQ(good.stats.temporal_predicted, n);
  EXPECT_LT(good.stats.temporal_predicted_retried, n / 10)
      << "the prior should leave almost nothing for the full pyramid";
  EXPECT_GE(good.correct, static_cast<int>(0.9 * n));
  EXPECT_LT(good.max_error_px, 0.5);

  // No prior: the whole pyramid from the old positions, as without a gyro. It loses tracks and
  // keeps some wrong ones (the forward-backward check starts at the origin).
  const TurnResult none = trackTurn(p, o, std::nullopt);
  EXPECT_EQ(none.stats.temporal_predicted, 0);
  EXPECT_LT(none.correct, good.correct);

  // A prior that says "no turn": every feature fails on one level and is tracked again on the
  // whole pyramid from the same start: as good as no prior.
  const TurnResult bad = trackTurn(p, o, Quat::Identity());
  EXPECT_GT(bad.stats.temporal_predicted_retried, static_cast<int>(0.8 * n));
  EXPECT_GE(bad.correct, none.correct - n / 20);
  std::printf(
      "[ figures ] 4 deg turn, %d features: within 1 px %d with the gyro prior (%d retried on "
      "the pyramid), %d with a wrong prior (%d retried), %d without; max error %.3f / %.3f / "
      "%.3f px\n",
      n, good.correct, good.stats.temporal_predicted_retried, bad.correct,
      bad.stats.temporal_predicted_retried, none.correct, good.max_error_px, bad.max_error_px,
      none.max_error_px);
}
