#pragma once
// Each subcommand registers itself on the CLI11 app and returns the callback that runs it.
#include <CLI/CLI.hpp>
#include <functional>

namespace quadvio::apps {

using Command = std::function<int()>;

/// `quadvio dataset-info DIR [--json FILE]`
Command addDatasetInfo(CLI::App& app);

/// `quadvio calibrate --left GLOB [--right GLOB] --board 9x6 --square M --out RIG ...`
Command addCalibrate(CLI::App& app);

/// `quadvio sim --scenario FILE ...`
Command addSim(CLI::App& app);

/// `quadvio compare-controllers --scenario FILE --seeds N ...`
Command addCompareControllers(CLI::App& app);

/// `quadvio compare --scenario FILE --seeds N ...` (or `--cell SCENARIO:SEED:ESTIMATOR`)
Command addCompare(CLI::App& app);

/// `quadvio compare-merge CELL.json... [--json FILE] [--report DIR]`
Command addCompareMerge(CLI::App& app);

/// `quadvio eval --gt FILE --est FILE [--align se3|sim3|posyaw|none] ...`
Command addEval(CLI::App& app);

/// `quadvio run --dataset DIR --out TRAJ.tum ...`
Command addRun(CLI::App& app);

}  // namespace quadvio::apps
