#include "cli.hpp"

namespace quadvio::apps {

void addFlightOptions(CLI::App& sub, FlightCliOptions& o) {
  sub.add_option("--controller", o.controller,
                 "Position controller: pd, nested_saturation (book §7.2.4), backstepping, "
                 "sliding_mode, or a controller YAML file")
      ->capture_default_str();
  sub.add_option("--latency-ms", o.latency_ms,
                 "Delay of each estimate before the controller sees it (default: one period of "
                 "the estimator's camera)");
  o.mode_option =
      sub.add_option("--mode", o.mode,
                     "Camera simulation: features (landmark projections with pixel noise) or "
                     "images (rendered stereo pairs through the real frontend and book VO)")
          ->check(CLI::IsMember({"features", "images"}))
          ->capture_default_str();
  sub.add_option("--frontend-config", o.frontend_config,
                 "Frontend options file: the book VO's, and in images mode the tracker's "
                 "(default: config/frontend/sim_features.yaml in features mode, "
                 "book_376x240.yaml in images mode)")
      ->check(CLI::ExistingFile);
  sub.add_option("--render-threads", o.render_threads,
                 "Images mode: 2 renders the right camera on a second thread (same images and "
                 "figures, about twice the rendering speed on two free cores)")
      ->check(CLI::Range(1, 2))
      ->capture_default_str();
  sub.add_option("--threads", o.threads,
                 "2: the frontend and the estimator on their own thread beside the simulator and "
                 "the renderer, waited for only when an estimate is due (the same flight and "
                 "figures as 1)")
      ->check(CLI::Range(1, 2))
      ->capture_default_str();
  sub.add_option("--faults", o.faults_file,
                 "Sensor faults file (config/faults/*.yaml) added to the scenario's `faults:` "
                 "(docs/reliability.md)")
      ->check(CLI::ExistingFile);
}

}  // namespace quadvio::apps
