// The quadvio command line. Subcommands live in cmd_*.cpp; this file only dispatches and turns
// library errors into a message and a non-zero exit status.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <map>
#include <opencv2/core/utility.hpp>

#include "commands.hpp"
#include "quadvio/core/allocator.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/version.hpp"

int main(int argc, char** argv) {
  // Freed memory stays in the process between estimator updates (core/allocator.hpp says why).
  quadvio::configureAllocatorForSteadyState();
  // One core per run: OpenCV's own thread pool off (speed figures are single-core, and
  // `compare --jobs J` runs J threads of its own).
  cv::setNumThreads(1);
  CLI::App app{
      "quadvio " QUADVIO_VERSION
      " - stereo visual-inertial-ultrasonic state estimation and control for quad-rotors.\n"
      "Docs: docs/ in the source tree (README.md lists them)."};
  app.set_version_flag("--version", std::string("quadvio ") + QUADVIO_VERSION);
  app.require_subcommand(1);
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "Print debug logging");

  // Every subcommand with its one-line purpose, in the order `quadvio --help` lists them.
  struct Subcommand {
    const char* name;
    const char* description;
    quadvio::apps::Command (*bind)(CLI::App& sub);
  };
  const Subcommand subcommands[] = {
      {"dataset-info",
       "Describe an EuRoC/ASL dataset folder: sensors, counts, rates, time span, gaps, "
       "calibration and every problem found while validating it",
       &quadvio::apps::bindDatasetInfo},
      {"calibrate",
       "Calibrate one camera or a stereo pair from chessboard images (Zhang + Ceres LM, stereo "
       "(5.24)-(5.25) + joint refinement, Bouguet rectification) and write a rig file",
       &quadvio::apps::bindCalibrate},
      {"sim",
       "Fly one closed-loop scenario in the Bullet-simulated world (vehicle, IMU, attitude "
       "sensor, ultrasonic altimeter, stereo camera triggers) and log ground truth",
       &quadvio::apps::bindSim},
      {"compare-controllers",
       "Fly a scenario with each of the book's position controllers over several seeds and print "
       "the analogues of Tables 6.1-6.3 (means, standard deviations, Euler-angle MSE) plus control "
       "effort",
       &quadvio::apps::bindCompareControllers},
      {"compare",
       "Fly a scenario once per estimator and seed on identical sensor noise (closed loop), or "
       "replay a recorded motion (--open-loop), and print the analogues of Tables 7.1-7.2 plus "
       "errors against ground truth, update times and failures. --cell runs one cell for "
       "compare-merge (docs/campaigns.md)",
       &quadvio::apps::bindCompare},
      {"compare-merge",
       "Merge cell files of `quadvio compare --cell` into the table, JSON and report one "
       "`quadvio compare` run over the same seeds and estimators gives (docs/campaigns.md)",
       &quadvio::apps::bindCompareMerge},
      {"run",
       "Run the stereo frontend and an estimator on a recorded EuRoC/ASL dataset (real or saved by "
       "quadvio sim) offline and deterministically; write the body trajectory as TUM",
       &quadvio::apps::bindRun},
      {"eval",
       "Compare an estimated trajectory with ground truth: association by time, alignment, ATE "
       "(translation and rotation) and relative errors over sub-trajectories (docs/evaluation.md)",
       &quadvio::apps::bindEval},
  };
  std::map<CLI::App*, quadvio::apps::Command> commands;
  for (const Subcommand& s : subcommands) {
    CLI::App* sub = app.add_subcommand(s.name, s.description);
    commands[sub] = s.bind(*sub);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  spdlog::set_level(verbose ? spdlog::level::debug : spdlog::level::info);
  try {
    for (auto& [sub, cmd] : commands) {
      if (sub->parsed()) return cmd();
    }
  } catch (const quadvio::Error& e) {
    std::cerr << "quadvio: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "quadvio: internal error: " << e.what() << "\n";
    return 3;
  }
  return 1;
}
