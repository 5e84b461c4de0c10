#pragma once
// How a subcommand is bound (commands.hpp) and the closed-loop options `sim` and `compare`
// share, registered once.
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "commands.hpp"

namespace quadvio::apps {

/// Binds subcommand `sub`: `declare` registers its options on a shared `Options`, and the
/// command returned runs `run` on them once the command line is parsed.
template <typename Options>
Command bindCommand(CLI::App& sub, void (*declare)(CLI::App& sub, Options& o),
                    int (*run)(const Options& o)) {
  auto o = std::make_shared<Options>();
  declare(sub, *o);
  return [o, run] { return run(*o); };
}

/// The closed loop's options on the command line of `sim` and `compare`.
struct FlightCliOptions {
  std::string controller = "nested_saturation";
  double latency_ms = -1.0;                  ///< < 0: one period of the estimator's camera
  std::string mode = "features";             ///< camera simulation (parseCameraMode)
  std::string frontend_config;               ///< empty: the camera mode's file in config/frontend/
  int render_threads = 1;                    ///< images mode: same images with 1 or 2
  int threads = 1;                           ///< 2: the estimator stack on its own thread
  std::string faults_file;                   ///< appended to the scenario's faults
  const CLI::Option* mode_option = nullptr;  ///< --mode, to tell whether it was given
};

/// --controller, --latency-ms, --mode, --frontend-config, --render-threads, --threads and
/// --faults.
void addFlightOptions(CLI::App& sub, FlightCliOptions& o);

}  // namespace quadvio::apps
