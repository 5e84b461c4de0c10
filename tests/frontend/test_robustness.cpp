#include <gtest/gtest.h>

#include <map>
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

std::set<std::uint64_t> idsOf(const FrameTracks& t) {
  std::set<std::uint64_t> s;
  for (const auto& f : t.features) s.insert(f.id);
  return s;
}

size_t shared(const std::set<std::uint64_t>& a, const std::set<std::uint64_t>& b) {
  size_t n = 0;
  for (auto id : a) n += b.count(id);
  return n;
}

void expectFinite(const FrontendOutput& out) {
  EXPECT_TRUE(out.vo.measurement.T_W_B.translation().allFinite());
  EXPECT_TRUE(out.vo.measurement.T_W_B.quaternion().coeffs().allFinite());
  EXPECT_TRUE(out.vo.rpy_rad.allFinite());
  for (const auto& f : out.tracks.features) {
    EXPECT_TRUE(f.left_px.allFinite());
    if (f.right_px) {
      EXPECT_TRUE(f.right_px->allFinite());
    }
  }
}

}  // namespace

TEST(FrontendRobustness, BadFramesAreLostAndTrackingRecoversOnTheNextGoodOne) {
  const std::string dir = test::microDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  const calib::StereoRig rig = test::eurocRig(ds);
  const int w = rig.cam0.width, h = rig.cam0.height;
  StereoFrontend fe(rig, FrontendOptions{});
  size_t next = 0;
  auto good = [&]() { return fe.process(ds.loadStereoFrame(next++)); };

  for (int i = 0; i < 3; ++i) ASSERT_EQ(good().vo.measurement.status, VoMeasurement::Status::kOk);
  FrontendOutput last_good = good();
  ASSERT_EQ(last_good.tracker.status, TrackerStats::Status::kOk);

  struct Bad {
    const char* what;
    GrayImage left, right;
  };
  const std::vector<Bad> bad = {
      {"black", test::constantImage(w, h, 0), test::constantImage(w, h, 0)},
      {"saturated", test::constantImage(w, h, 255), test::constantImage(w, h, 255)},
      {"texture-less ramp", test::rampImage(w, h), test::rampImage(w, h)},
      {"left missing", GrayImage{}, ds.loadStereoFrame(0).right},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.what);
    StereoFrame f = ds.loadStereoFrame(next);
    f.left = b.left;
    f.right = b.right;
    ++next;
    const FrontendOutput out = fe.process(f);
    EXPECT_EQ(out.tracker.status, TrackerStats::Status::kUnusable);
    EXPECT_TRUE(out.tracks.features.empty());
    EXPECT_EQ(out.vo.measurement.status, VoMeasurement::Status::kLost);
    EXPECT_EQ(out.vo.measurement.t_ns, f.t_ns);
    EXPECT_TRUE(out.vo.measurement.T_W_B.matrix() == last_good.vo.measurement.T_W_B.matrix());
    expectFinite(out);
    // Recovery on the next good frame: the old tracks continue (same ids) and the VO measures the
    // motion across the gap (the MAV stands still: close to identity).
    const FrontendOutput rec = good();
    EXPECT_EQ(rec.tracker.status, TrackerStats::Status::kOk);
    EXPECT_GE(rec.tracks.features.size(), 150u);
    EXPECT_GE(shared(idsOf(rec.tracks), idsOf(last_good.tracks)), 150u);
    std::map<std::uint64_t, int> age_before;
    for (const auto& t : last_good.tracks.features) age_before[t.id] = t.age;
    for (const auto& t : rec.tracks.features) {
      if (age_before.count(t.id)) {
        EXPECT_EQ(t.age, age_before[t.id] + 2);  // the bad frame counts
      }
    }
    EXPECT_EQ(rec.vo.measurement.status, VoMeasurement::Status::kOk);
    EXPECT_TRUE(rec.vo.motion_estimated);
    EXPECT_LT(rec.vo.measurement.T_W_B.translation().norm(), 0.02);
    expectFinite(rec);
    last_good = rec;
  }

  {
    SCOPED_TRACE("right missing");
    StereoFrame f = ds.loadStereoFrame(next++);
    f.right = GrayImage{};
    const FrontendOutput out = fe.process(f);
    EXPECT_EQ(out.tracker.status, TrackerStats::Status::kNoStereo);
    EXPECT_GE(out.tracks.features.size(), 150u);  // left tracking goes on
    for (const auto& t : out.tracks.features) EXPECT_FALSE(t.right_px.has_value());
    EXPECT_EQ(out.vo.measurement.status, VoMeasurement::Status::kLost);
    expectFinite(out);
    const FrontendOutput rec = good();
    EXPECT_EQ(rec.tracker.status, TrackerStats::Status::kOk);
    EXPECT_GE(rec.tracker.stereo_matched, 140);  // ~150 of ~220 with the default cap
    EXPECT_EQ(rec.vo.measurement.status, VoMeasurement::Status::kOk);
    EXPECT_LT(rec.vo.measurement.T_W_B.translation().norm(), 0.02);
  }
}

TEST(FrontendRobustness, TooManyBadFramesRestartTracking) {
  const std::string dir = test::microDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  const calib::StereoRig rig = test::eurocRig(ds);
  FrontendOptions o;
  o.tracker.max_bridged_frames = 1;
  StereoFrontend fe(rig, o);
  const FrontendOutput first = fe.process(ds.loadStereoFrame(0));
  for (size_t i = 1; i <= 2; ++i) {
    StereoFrame f = ds.loadStereoFrame(i);
    f.left = f.right = test::constantImage(rig.cam0.width, rig.cam0.height, 0);
    EXPECT_EQ(fe.process(f).tracker.status, TrackerStats::Status::kUnusable);
  }
  const FrontendOutput re = fe.process(ds.loadStereoFrame(3));
  EXPECT_EQ(re.tracker.status, TrackerStats::Status::kOk);
  EXPECT_TRUE(re.tracker.detection_ran);
  EXPECT_EQ(shared(idsOf(re.tracks), idsOf(first.tracks)), 0u);       // fresh ids, never reused
  EXPECT_EQ(re.vo.measurement.status, VoMeasurement::Status::kLost);  // no common reference
  const FrontendOutput ok = fe.process(ds.loadStereoFrame(4));
  EXPECT_EQ(ok.vo.measurement.status, VoMeasurement::Status::kOk);
  EXPECT_LT(ok.vo.measurement.T_W_B.translation().norm(), 0.02);
}

TEST(FrontendRobustness, SameInputSameOutput) {
  const std::string dir = test::microDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  const calib::StereoRig rig = test::eurocRig(ds);
  StereoFrontend a(rig, FrontendOptions{}), b(rig, FrontendOptions{});
  for (size_t i = 0; i < 6; ++i) {
    const StereoFrame f = ds.loadStereoFrame(i);
    const std::vector<std::uint8_t> left = *f.left.pixels, right = *f.right.pixels;
    const FrontendOutput ra = a.process(f), rb = b.process(f);
    EXPECT_TRUE(*f.left.pixels == left && *f.right.pixels == right) << "input image modified";
    ASSERT_EQ(ra.tracks.features.size(), rb.tracks.features.size());
    for (size_t k = 0; k < ra.tracks.features.size(); ++k) {
      EXPECT_EQ(ra.tracks.features[k].id, rb.tracks.features[k].id);
      EXPECT_EQ(ra.tracks.features[k].left_px, rb.tracks.features[k].left_px);
    }
    EXPECT_TRUE(ra.vo.measurement.T_W_B.matrix() == rb.vo.measurement.T_W_B.matrix());
  }
}

TEST(FrontendInput, RejectsMalformedFramesLoudly) {
  const std::string dir = test::microDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  const calib::StereoRig rig = test::eurocRig(ds);
  StereoTracker tracker(rig, TrackerOptions{});
  StereoFrame f = ds.loadStereoFrame(0);
  StereoFrame small = f;
  small.left = test::constantImage(320, 240, 100);
  EXPECT_THROW(tracker.process(small), Error);  // size differs from the rig's
  StereoFrame truncated = f;
  truncated.right.pixels =
      std::make_shared<std::vector<std::uint8_t>>(static_cast<size_t>(rig.cam1.width) * 10, 0);
  EXPECT_THROW(tracker.process(truncated), Error);  // buffer smaller than width*height
  tracker.process(f);
  EXPECT_THROW(tracker.process(f), Error);  // time not after the previous frame's
  calib::StereoRig no_size = rig;
  no_size.cam0.width = 0;
  EXPECT_THROW(StereoTracker(no_size, TrackerOptions{}), Error);
}

TEST(FrontendInput, WrapsImagesWithoutCopying) {
  const GrayImage g = test::constantImage(40, 30, 7);
  const cv::Mat m = wrapGrayImage(g);
  EXPECT_EQ(m.data, g.pixels->data());
  EXPECT_EQ(m.cols, 40);
  EXPECT_EQ(m.rows, 30);
  EXPECT_EQ(m.step, 40u);
  EXPECT_TRUE(wrapGrayImage(GrayImage{}).empty());
}

TEST(FrontendConfig, LoadsPrintsAndRejects) {
  const ConfigNode cfg = ConfigNode::fromString(
      "frontend:\n"
      "  tracker:\n"
      "    min_tracked: 120\n"
      "    epipolar_threshold_px: 0.8\n"
      "    detector:\n"
      "      max_corners_per_quadrant: 75\n"
      "      max_features_per_quadrant: 0\n"
      "    lk_stereo_prior_levels: 2\n"
      "    lk_predicted_levels: 2\n"
      "    temporal_retry_below: 0.25\n"
      "  vo:\n"
      "    ransac_seed: 7\n"
      "    reference_mode: previous_frame\n"
      "    weighting: none\n"
      "    refinement: none\n"
      "    refine_huber_px: 2.5\n",
      "test.yaml");
  const FrontendOptions o = FrontendOptions::fromConfig(cfg.child("frontend"));
  EXPECT_EQ(o.tracker.min_tracked, 120);
  EXPECT_DOUBLE_EQ(o.tracker.epipolar_threshold_px, 0.8);
  EXPECT_EQ(o.tracker.detector.max_corners_per_quadrant, 75);
  EXPECT_EQ(o.vo.ransac_seed, 7u);
  EXPECT_EQ(o.vo.reference_mode, "previous_frame");
  EXPECT_EQ(o.tracker.detector.max_features_per_quadrant, 0);
  EXPECT_EQ(o.tracker.lk_stereo_prior_levels, 2);
  EXPECT_EQ(o.tracker.lk_predicted_levels, 2);
  EXPECT_DOUBLE_EQ(o.tracker.temporal_retry_below, 0.25);
  EXPECT_EQ(o.vo.weighting, "none");
  EXPECT_EQ(o.vo.refinement, "none");
  EXPECT_DOUBLE_EQ(o.vo.refine_huber_px, 2.5);
  const FrontendOptions d;  // absent keys keep the documented defaults
  EXPECT_EQ(o.tracker.lk_window_px, d.tracker.lk_window_px);
  EXPECT_DOUBLE_EQ(o.vo.max_depth_m, d.vo.max_depth_m);
  EXPECT_EQ(d.tracker.detector.max_corners_per_quadrant, 150);  // the book's numbers
  EXPECT_EQ(d.tracker.min_tracked, 150);

  // What it prints is YAML that loads back to the same options.
  std::ostringstream printed;
  printed << o;
  const FrontendOptions back =
      FrontendOptions::fromConfig(ConfigNode::fromString(printed.str(), "printed"));
  std::ostringstream again;
  again << back;
  EXPECT_EQ(printed.str(), again.str());
  EXPECT_NE(printed.str().find("epipolar_threshold_px: 0.8"), std::string::npos);

  // The file form.
  const auto path = test::scratchDir("cfg") / "frontend.yaml";
  test::writeFile(path, "frontend:\n  vo:\n    max_depth_m: 12\n");
  EXPECT_DOUBLE_EQ(FrontendOptions::loadFile(path.string()).vo.max_depth_m, 12.0);

  auto load = [](const std::string& text) {
    return FrontendOptions::fromConfig(ConfigNode::fromString(text, "bad.yaml"));
  };
  EXPECT_THROW(load("tracker:\n  min_trakced: 3\n"), ConfigError);   // misspelt
  EXPECT_THROW(load("tracker:\n  lk_window_px: 2\n"), ConfigError);  // out of range
  EXPECT_THROW(load("tracker:\n  detector:\n    quality_level: x\n"), ConfigError);
  EXPECT_THROW(load("vo:\n  reference_mode: sometimes\n"), ConfigError);
  EXPECT_THROW(load("vo:\n  weighting: some\n"), ConfigError);
  EXPECT_THROW(load("vo:\n  refinement: lm\n"), ConfigError);
  EXPECT_THROW(load("tracker:\n  lk_pyramid_levels: 2\n  lk_predicted_levels: 3\n"), ConfigError);
  EXPECT_THROW(load("tracker:\n  lk_pyramid_levels: 2\n  lk_stereo_prior_levels: 3\n"),
               ConfigError);
  EXPECT_THROW(load("vo:\n  min_depth_m: 5\n  max_depth_m: 1\n"), ConfigError);
  EXPECT_THROW(load("other: 1\n"), ConfigError);
}
