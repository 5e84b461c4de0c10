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

  std::map<CLI::App*, quadvio::apps::Command> commands;
  // Each factory adds one subcommand; it is the newest one on the app.
  auto add = [&](quadvio::apps::Command (*factory)(CLI::App&)) {
    quadvio::apps::Command cmd = factory(app);
    commands[app.get_subcommands({}).back()] = std::move(cmd);
  };
  add(&quadvio::apps::addDatasetInfo);
  add(&quadvio::apps::addCalibrate);
  add(&quadvio::apps::addSim);
  add(&quadvio::apps::addCompareControllers);
  add(&quadvio::apps::addCompare);
  add(&quadvio::apps::addCompareMerge);
  add(&quadvio::apps::addRun);
  add(&quadvio::apps::addEval);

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
