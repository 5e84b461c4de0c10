// quadvio sim: one closed-loop flight of a scenario in the Bullet world.
#include <cstdio>
#include <iostream>

#include "cli.hpp"
#include "closed_loop.hpp"
#include "commands.hpp"
#include "config_paths.hpp"
#include "evaluation.hpp"
#include "fault_figures.hpp"
#include "quadvio/core/constants.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

namespace {

struct SimOptions {
  std::string scenario;
  FlightCliOptions flight;
  std::string estimator = "truth";
  long long seed = -1;
  double duration_s = 0.0;
  std::string out_dir;
  std::string save_dataset;
  bool down_camera = false;
  bool quiet = false;
};

int run(const SimOptions& o) {
  ClosedLoopOptions lo;
  lo.scenario = sim::loadScenario(resolveConfig("scenarios", o.scenario));
  lo.controller =
      control::loadFlightControllerConfig(resolveConfig("controllers", o.flight.controller));
  lo.estimator = o.estimator;
  lo.config_dir = configDir();
  lo.seed = o.seed >= 0 ? static_cast<std::uint64_t>(o.seed) : lo.scenario.seed;
  lo.duration_s = o.duration_s;
  // Default latency: one vision period (the book's finding, §7.2.4).
  const double latency_s = o.flight.latency_ms >= 0 ? o.flight.latency_ms * 1e-3
                                                    : defaultLatencyS(lo.scenario, o.estimator);
  lo.estimate_latency_ns = fromSeconds(latency_s);
  lo.save_dataset_dir = o.save_dataset;
  lo.camera_mode = parseCameraMode(o.flight.mode);
  lo.frontend_config = o.flight.frontend_config;
  lo.render_threads = o.flight.render_threads;
  lo.threads = o.flight.threads;
  if (o.down_camera) lo.scenario.sensors.down_camera.enabled = true;
  if (!o.flight.faults_file.empty()) {
    for (const sim::Fault& f : sim::loadFaultFile(o.flight.faults_file))
      lo.scenario.faults.push_back(f);
  }
  for (const sim::Fault& f : lo.scenario.faults) std::cerr << "sim: fault " << f.describe() << "\n";
  if (!o.quiet) {
    lo.progress = [](double t, double d) {
      std::fprintf(stderr, "\rsim: %6.1f / %.1f s", t, d);
      if (t >= d) std::fprintf(stderr, "\n");
    };
  }
  std::cerr << "sim: scenario " << lo.scenario.name << ", controller " << lo.controller.lawName()
            << ", estimator " << lo.estimator << ", seed " << lo.seed << ", latency "
            << latency_s * 1e3 << " ms\n";
  const ClosedLoopResult r = runClosedLoop(lo);
  if (!o.quiet) std::fprintf(stderr, "\n");

  // Steady-state figures after the first 10% (take-off transient).
  const Timestamp from = fromSeconds(0.1 * r.sim_s);
  const control::RunMetrics m =
      control::computeRunMetrics(r.samples, lo.scenario.vehicle.mass_kg, kGravity_m_s2, from);
  std::printf(
      "simulated %.1f s in %.2f s wall (%.0fx real time), %d camera frames%s%s\n", r.sim_s,
      r.wall_s, r.wall_s > 0 ? r.sim_s / r.wall_s : 0.0, r.camera_frames,
      lo.camera_mode == CameraMode::kFeatures
          ? (", " + std::to_string(static_cast<int>(r.mean_features)) + " features each").c_str()
          : "",
      r.crashed ? ", CRASHED" : "");
  std::printf("after %.1f s: x %.4f +- %.4f m, y %.4f +- %.4f m, e_z %.4f +- %.4f m\n",
              toSeconds(from), m.x_mean_m, m.x_std_m, m.y_mean_m, m.y_std_m, m.ez_mean_m,
              m.ez_std_m);
  std::printf("roll std %.3f deg, pitch std %.3f deg, yaw std %.3f deg, effort %.3f N / %.4f N m\n",
              m.roll_std_deg, m.pitch_std_deg, m.yaw_std_deg, m.effort_thrust_N,
              m.effort_torque_N_m);
  if (!r.update_ms.empty()) {
    const auto [med, p99] = medianAndP99(r.update_ms);
    std::printf("estimator update %.2f ms median, %.2f ms p99 (wall)", med, p99);
    const auto stage = [&r](const char* k) {
      const auto it = r.backend_stage_ms.find(k);
      return it == r.backend_stage_ms.end() ? 0.0 : medianAndP99(it->second).first;
    };
    if (!r.backend_stage_ms.empty()) {
      std::printf("; sliding window medians (CPU): build %.2f, solve %.2f, covariance %.2f ms",
                  stage("build"), stage("solve"), stage("covariance"));
    }
    std::printf("\n");
  }
  if (!r.fault_intervals.empty()) {
    std::printf("%s\n", describeFaultFigures(computeFaultFigures(r)).c_str());
  }
  if (r.nonfinite_withheld > 0) {
    std::printf("non-finite estimates withheld from the controller: %d\n", r.nonfinite_withheld);
  }
  if (r.road_stats) {
    const RoadStats& st = *r.road_stats;
    if (st.engaged_at_s < 0) {
      std::printf("road laws: never engaged (no road state ok at or after engage_s)\n");
    } else {
      std::printf(
          "road laws engaged at %.2f s; over %.1f s from %.1f s: lateral %.4f +- %.4f m, "
          "altitude %.4f +- %.4f m, forward %.4f m/s (set-point %.1f px/s = %.4f m/s, "
          "error %.2f %%), along-road drift %.3f m, road frames ok/degraded/lost "
          "%d/%d/%d\n",
          st.engaged_at_s, st.window_s, st.engaged_at_s + lo.scenario.road_following.settle_s,
          st.lateral_mean_m, st.lateral_std_m, st.altitude_mean_m, st.altitude_std_m,
          st.forward_speed_m_s, st.forward_flow_ref_px_s, st.forward_speed_ref_m_s,
          st.forward_speed_error_pct, st.along_drift_m, st.frames_ok, st.frames_degraded,
          st.frames_lost);
    }
  }
  if (!o.out_dir.empty()) {
    writeRunOutputs(o.out_dir, r);
    if (!r.road_log.empty()) {
      try {
        writeRoadFigure(o.out_dir, r);
        std::printf("wrote %s/{road.csv,road.png}\n", o.out_dir.c_str());
      } catch (const Error& e) {
        std::printf("road.png not written: %s\n", e.what());
      }
    }
    std::printf("wrote %s/{groundtruth.tum,groundtruth.csv,estimate.tum,frames.csv,stats.json}\n",
                o.out_dir.c_str());
  }
  if (!o.save_dataset.empty()) std::printf("dataset: %s\n", o.save_dataset.c_str());
  return r.crashed ? 4 : 0;
}

void declareOptions(CLI::App& sub, SimOptions& o) {
  sub.add_option(
         "--scenario", o.scenario,
         "Scenario file, or the name of a shipped one (hover, square, altitude_sweep, "
         "takeoff_land, hall_loop, motor_mismatch, motor_mismatch_esc, tilt_vo, replay_v1_02, "
         "replay_v1_02_flatness, pad_hover, pad_offset, road_hover, road_follow)")
      ->required();
  sub.add_option("--estimator", o.estimator,
                 "State source for the controller: truth, vo, kalman, luenberger, complementary, "
                 "their book variants kalman_book, luenberger_book, complementary_book, "
                 "sliding_window, full_batch, pad, pad_kf (the landing pad on the downward "
                 "camera, chapter 6: pad scenarios), road (the road on the downward camera, §6.3: "
                 "road_hover, road_follow)")
      ->capture_default_str();
  addFlightOptions(sub, o.flight);
  sub.add_option("--seed", o.seed, "Noise seed (default: the scenario's)");
  sub.add_option("--duration", o.duration_s, "Seconds to simulate (default: the scenario's)")
      ->check(CLI::PositiveNumber);
  sub.add_option("--out", o.out_dir,
                 "Write groundtruth.tum, groundtruth.csv, estimate.tum and stats.json here");
  sub.add_option("--save-dataset", o.save_dataset,
                 "Also write the sensor streams as an EuRoC/ASL folder (must not exist or be "
                 "empty)");
  sub.add_flag("--down-camera", o.down_camera,
               "Also render the downward camera (640x480, K of (5.19)) into the saved dataset "
               "as cam2");
  sub.add_flag("-q,--quiet", o.quiet, "No progress line");
}

}  // namespace

Command bindSim(CLI::App& sub) {
  return bindCommand<SimOptions>(sub, declareOptions, run);
}

}  // namespace quadvio::apps
