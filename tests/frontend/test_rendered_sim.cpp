// The frontend and the book's VO on rendered simulator flights (issue 5's sim checks): the
// vehicle flies the shipped hover and square scenarios under truth feedback in the Bullet world,
// every camera trigger is rendered through the book's rig, and the frontend's output is held
// against the exact ground truth and the rendered depth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>

#include "quadvio/calib/rig_io.hpp"
#include "quadvio/control/flight_controller.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"
#include "quadvio/frontend/stereo_tracker.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/scenario.hpp"
#include "test_util.hpp"

using namespace quadvio;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct FlightFigures {
  std::vector<double> rel_trans_m, rel_rot_deg, epipolar_px, depth_rel_err_at_2m;
  double distance_m = 0.0, drift_m = 0.0, drift_deg = 0.0;
  int frames = 0, lost = 0;
  // Left-image tracks against the truth: each track's point is the scene's surface on the ray
  // of its first pixel; later pixels are compared with that point's exact projection. Errors
  // [px] by the track's age in frames (bucket upper bounds kAgeBuckets).
  std::vector<std::vector<double>> track_err_px;
};
constexpr int kAgeBuckets[] = {1, 5, 20, 50, 100, 200, 400, 1000000};
constexpr int kNumAgeBuckets = sizeof(kAgeBuckets) / sizeof(kAgeBuckets[0]);

// The options shipped for the book's 376 x 240 rig (LK window and pyramid scaled to the image).
frontend::FrontendOptions bookRigOptions() {
  return frontend::FrontendOptions::loadFile(std::string(QUADVIO_SOURCE_DIR) +
                                             "/config/frontend/book_376x240.yaml");
}

// Flies `scenario` for `duration_s` with truth feedback and runs the frontend on every frame.
FlightFigures fly(const std::string& scenario, double duration_s,
                  const frontend::FrontendOptions& options) {
  const std::string cfg = std::string(QUADVIO_SOURCE_DIR) + "/config";
  const sim::Scenario sc = sim::loadScenario(cfg + "/scenarios/" + scenario + ".yaml");
  sim::SimulatorConfig simc = sc.simulatorConfig(sc.seed);
  const sim::Scene scene = sim::makeIndoorRoom(sim::SceneOptions{});
  for (const auto& b : scene.collisionBoxes())
    simc.scene_boxes.push_back({b.T_W_box, b.half_extents_m});
  const calib::StereoRig rig = calib::loadStereoRig(sc.sensors.camera.rig_file);
  const sim::StereoRenderer renderer(scene, rig);
  const sim::Renderer left_depth(scene, rig.cam0);
  frontend::StereoFrontend fe(rig, options, simc.initial_T_W_B);
  const frontend::RigProjections P = frontend::rigProjections(rig);
  control::FlightController ctl(control::loadFlightControllerConfig(cfg + "/controllers/pd.yaml"),
                                sc.vehicle);
  sim::Simulator sim(simc);

  struct Sink : sim::SensorSink {
    control::AttitudeState att;
    bool have_att = false;
    std::vector<sim::TrueState> frames;
    void onAttitude(const AttitudeSample& s) override {
      att = {s.t_ns, s.q_W_B, s.omega_B_rad_s};
      have_att = true;
    }
    void onCameraTrigger(const sim::TrueState& s) override { frames.push_back(s); }
  } sink;

  FlightFigures f;
  f.track_err_px.resize(kNumAgeBuckets);
  std::map<std::uint64_t, Vec3> track_point_W;  // per track id: its surface point, or none
  std::set<std::uint64_t> track_no_point;
  std::optional<SE3> prev_vo, prev_gt;
  Vec3 last_p = simc.initial_T_W_B.translation();
  SE3 first_gt, first_vo;
  bool started = false;
  sim::RotorSpeeds cmd = sim.rotorSpeeds();
  while (sim.now() < fromSeconds(duration_s)) {
    const sim::ScenarioSetpoint& sp = sc.setpointAt(toSeconds(sim.now()));
    if (sink.have_att) {
      StateEstimate e;
      e.t_ns = sim.now();
      e.T_W_B = sim.truth().T_W_B;
      e.v_W_m_s = sim.truth().v_W_m_s;
      e.status = StateEstimate::Status::kTracking;
      cmd = ctl.update(sim.now(), e, sink.att, {sp.p_W_m, sp.yaw_rad}).rotor_speed_rad_s;
    }
    sim.step(cmd, &sink);
    for (const sim::TrueState& s : sink.frames) {
      const StereoFrame frame = renderer.render(s.t_ns, s.T_W_B);
      const frontend::FrontendOutput out = fe.process(frame);
      ++f.frames;
      // Only in flight (above 0.3 m): on the floor the cameras see the floor a few cm away.
      if (s.T_W_B.translation().z() < 0.3) continue;
      const SE3& vo = out.vo.measurement.T_W_B;
      if (out.vo.measurement.status == VoMeasurement::Status::kLost) ++f.lost;
      if (!started) {
        first_gt = s.T_W_B;
        first_vo = vo;
        started = true;
      }
      f.distance_m += (s.T_W_B.translation() - last_p).norm();
      last_p = s.T_W_B.translation();
      if (prev_vo) {
        const SE3 d_vo = prev_vo->inverse() * vo, d_gt = prev_gt->inverse() * s.T_W_B;
        const SE3 e = d_gt.inverse() * d_vo;
        f.rel_trans_m.push_back(e.translation().norm());
        f.rel_rot_deg.push_back(logSO3(e.quaternion()).norm() * 180 / M_PI);
      }
      prev_vo = vo;
      prev_gt = s.T_W_B;
      // Stereo matches: epipolar error; triangulated depth against the rendered depth.
      sim::DepthImage depth;
      const SE3 T_W_C0 = s.T_W_B * rig.T_B_C0;
      for (const FeatureTrack& t : out.tracks.features) {
        auto it = track_point_W.find(t.id);
        if (it == track_point_W.end()) {
          if (track_no_point.count(t.id)) continue;
          const std::optional<Vec3> ray_C = rig.cam0.unproject(t.left_px);
          const auto hit = ray_C ? scene.intersect(T_W_C0.translation(),
                                                   (T_W_C0.rotationMatrix() * *ray_C).normalized())
                                 : std::nullopt;
          if (!hit) {
            track_no_point.insert(t.id);
            continue;
          }
          track_point_W.emplace(t.id, hit->p_W);
          continue;  // its first frame here: no error by construction
        }
        const Vec3 p_C = T_W_C0.inverse() * it->second;
        if (!(p_C.z() > 0.05)) continue;
        const double e = (rig.cam0.project(p_C) - t.left_px).norm();
        int b = 0;
        while (b + 1 < kNumAgeBuckets && t.age > kAgeBuckets[b]) ++b;
        f.track_err_px[b].push_back(e);
      }
      if (f.frames % 10 == 0) left_depth.render(T_W_C0, &depth);
      for (const FeatureTrack& t : out.tracks.features) {
        if (!t.right_px) continue;
        if (const auto e = frontend::epipolarErrorPx(rig, t.left_px, *t.right_px)) {
          f.epipolar_px.push_back(*e);
        }
        if (depth.width == 0) continue;
        const auto X_B = frontend::triangulateInBody(rig, P, t.left_px, *t.right_px);
        if (!X_B) continue;
        const double z = (rig.T_B_C0.inverse() * *X_B).z();
        const int u = static_cast<int>(std::lround(t.left_px.x()));
        const int v = static_cast<int>(std::lround(t.left_px.y()));
        if (u < 0 || v < 0 || u >= depth.width || v >= depth.height) continue;
        const double z_true = depth.at(u, v);
        if (std::isfinite(z_true) && z_true > 1.8 && z_true < 2.2) {
          f.depth_rel_err_at_2m.push_back(std::abs(z - z_true) / z_true);
        }
      }
    }
    sink.frames.clear();
  }
  const SE3 gt_rel = first_gt.inverse() * *prev_gt;
  const SE3 vo_rel = first_vo.inverse() * *prev_vo;
  const SE3 e = gt_rel.inverse() * vo_rel;
  f.drift_m = e.translation().norm();
  f.drift_deg = logSO3(e.quaternion()).norm() * 180 / M_PI;
  return f;
}

void report(const char* name, const FlightFigures& f) {
  std::printf(
      "[ figures  ] %s: %d frames (%d lost), flown %.2f m; per-frame VO error median %.3f mm, "
      "%.4f deg; drift %.1f mm (%.2f %% of distance), %.3f deg (%.4f deg/m); epipolar median "
      "%.3f px, %.1f %% within 1 px; depth at 2 m: median %.2f %% (%zu points)\n",
      name, f.frames, f.lost, f.distance_m, median(f.rel_trans_m) * 1e3, median(f.rel_rot_deg),
      f.drift_m * 1e3, 100 * f.drift_m / std::max(f.distance_m, 1e-9), f.drift_deg,
      f.drift_deg / std::max(f.distance_m, 1e-9), median(f.epipolar_px),
      100.0 *
          std::count_if(f.epipolar_px.begin(), f.epipolar_px.end(),
                        [](double e) { return e <= 1.0; }) /
          std::max<size_t>(f.epipolar_px.size(), 1),
      100 * median(f.depth_rel_err_at_2m), f.depth_rel_err_at_2m.size());
}

}  // namespace

// Issue 5's targets, asserted as it states them: per-frame VO error below 2 mm and 0.05 deg
// (median), drift over the square below 1 % of the distance and 0.1 deg/m, stereo matches within
// 1 px of their epipolar lines, triangulated depth within 2 % at 2 m. Measured figures in
// docs/frontend.md.
// Do tracks drift? On the 60 s hover each left-image track is held against the exact projection
// of the surface point its first pixel saw (the renderer's scene, ray cast): the error by the
// track's age shows whether KLT's frame-to-frame chain walks away from the point: without the
// reference refinement, and with the rig's shipped settings (tracker.reference_refine_max_px 1
// px), which should stop it. QUADVIO_TEST_REFERENCE_REFINE_PX replaces the shipped value in the
// second run (measurements: docs/results/frontend.md).
TEST(FrontendOnRenderedSim, HoverTracksAgainstTheTruthByAge) {
  ASSERT_GT(bookRigOptions().tracker.reference_refine_max_px, 0.0);
  double old_median[2] = {0.0, 0.0};
  for (int run = 0; run < 2; ++run) {
    frontend::FrontendOptions o = bookRigOptions();
    if (run == 0) o.tracker.reference_refine_max_px = 0.0;
    if (const char* r = std::getenv("QUADVIO_TEST_REFERENCE_REFINE_PX"); r && run == 1) {
      o.tracker.reference_refine_max_px = std::atof(r);
    }
    const FlightFigures f = fly("hover", 60.0, o);
    std::vector<double> young, old;  // up to 20 frames old; over 200
    int prev = 0;
    for (int b = 0; b < kNumAgeBuckets; ++b) {
      std::vector<double> e = f.track_err_px[b];
      if (e.empty()) continue;
      double ss = 0.0;
      for (double x : e) ss += x * x;
      const double rms = std::sqrt(ss / static_cast<double>(e.size()));
      std::sort(e.begin(), e.end());
      std::printf(
          "[ figures  ] hover tracks (reference_refine_max_px %.2f) aged %d-%d frames: %zu "
          "samples, error rms %.3f px, median %.3f px, 95th %.3f px\n",
          o.tracker.reference_refine_max_px, prev + 1, kAgeBuckets[b], e.size(), rms,
          e[e.size() / 2], e[e.size() * 95 / 100]);
      if (kAgeBuckets[b] <= 20) young.insert(young.end(), e.begin(), e.end());
      if (prev >= 200) old.insert(old.end(), e.begin(), e.end());
      prev = kAgeBuckets[b];
    }
    ASSERT_GT(young.size(), 1000u);
    ASSERT_GT(old.size(), 1000u);
    std::sort(young.begin(), young.end());
    std::sort(old.begin(), old.end());
    std::printf(
        "[ figures  ] hover tracks (reference_refine_max_px %.2f): up to 20 frames old median "
        "%.3f px, 95th %.3f px; over 200 frames median %.3f px\n",
        o.tracker.reference_refine_max_px, young[young.size() / 2], young[young.size() * 95 / 100],
        old[old.size() / 2]);
    // Young tracks: the tracker's own error on rendered images, well under the window's 0.5 px
    // (measured: median 0.10 px, 95th percentile 0.9-1.1 px; the tail was not analysed: a first
    // pixel on a depth edge, where the ray cast may find the other surface, is one candidate).
    EXPECT_LT(young[young.size() / 2], 0.2);
    EXPECT_LT(young[young.size() * 95 / 100], 2.0);
    old_median[run] = old[old.size() / 2];
  }
  // The chain drifts (old tracks' median error grows); the reference holds it near the young
  // tracks' (measured 0.25 -> 0.11 px).
  EXPECT_LT(old_median[1], 0.7 * old_median[0]);
}

TEST(FrontendOnRenderedSim, Hover) {
  const FlightFigures f = fly("hover", 25.0, bookRigOptions());
  report("hover", f);
  ASSERT_GT(f.rel_trans_m.size(), 200u);
  EXPECT_LT(median(f.rel_trans_m), 2e-3);
  EXPECT_LT(median(f.rel_rot_deg), 0.05);
  EXPECT_EQ(f.lost, 0);
  // The epipolar check (7.1) keeps only matches within 1 px.
  ASSERT_FALSE(f.epipolar_px.empty());
  EXPECT_LE(*std::max_element(f.epipolar_px.begin(), f.epipolar_px.end()), 1.0 + 1e-9);
}

TEST(FrontendOnRenderedSim, Square) {
  const FlightFigures f = fly("square", 50.0, bookRigOptions());
  report("square", f);
  ASSERT_GT(f.distance_m, 8.0);
  EXPECT_LT(median(f.rel_trans_m), 2e-3);
  EXPECT_LT(median(f.rel_rot_deg), 0.05);
  EXPECT_EQ(f.lost, 0);
  EXPECT_LT(f.drift_m / f.distance_m, 0.01);
  EXPECT_LT(f.drift_deg / f.distance_m, 0.1);
  ASSERT_FALSE(f.epipolar_px.empty());
  EXPECT_LE(*std::max_element(f.epipolar_px.begin(), f.epipolar_px.end()), 1.0 + 1e-9);
  // Triangulated depth of stereo matches at 2 m (1.8-2.2 m) against the rendered depth.
  ASSERT_GT(f.depth_rel_err_at_2m.size(), 20u);
  EXPECT_LT(median(f.depth_rel_err_at_2m), 0.02);
}

// The book's VO as printed (plain (7.11), no refinement, frame-to-frame chain (7.20)) and the
// keyframe variant, on the same tracks, for comparison: the refinement must do better per frame.
TEST(FrontendOnRenderedSim, SquareBookLiteralAndKeyframeVo) {
  frontend::FrontendOptions o = bookRigOptions();
  o.vo.reference_mode = "previous_frame";
  o.vo.weighting = "none";
  o.vo.refinement = "none";
  const FlightFigures book = fly("square", 50.0, o);
  report("square, book-literal VO", book);
  frontend::FrontendOptions keyframe = bookRigOptions();
  keyframe.vo.reference_mode = "keyframe";
  const FlightFigures kf = fly("square", 50.0, keyframe);
  report("square, keyframe reference with refinement", kf);
  EXPECT_LT(median(kf.rel_trans_m), median(book.rel_trans_m));
  EXPECT_LT(median(kf.rel_rot_deg), median(book.rel_rot_deg));
}
