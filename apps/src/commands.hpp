#pragma once
// Each subcommand declares its options on its CLI11 subcommand (main.cpp creates it, with its
// name and description) and returns the callback that runs it.
#include <CLI/CLI.hpp>
#include <functional>

namespace quadvio::apps {

using Command = std::function<int()>;

/// `quadvio dataset-info DIR [--json FILE]`
Command bindDatasetInfo(CLI::App& sub);

/// `quadvio calibrate --left GLOB [--right GLOB] --board 9x6 --square M --out RIG ...`
Command bindCalibrate(CLI::App& sub);

/// `quadvio sim --scenario FILE ...`
Command bindSim(CLI::App& sub);

/// `quadvio compare-controllers --scenario FILE --seeds N ...`
Command bindCompareControllers(CLI::App& sub);

/// `quadvio compare --scenario FILE --seeds N ...` (or `--cell SCENARIO:SEED:ESTIMATOR`)
Command bindCompare(CLI::App& sub);

/// `quadvio compare-merge CELL.json... [--json FILE] [--report DIR]`
Command bindCompareMerge(CLI::App& sub);

/// `quadvio eval --gt FILE --est FILE [--align se3|sim3|posyaw|none] ...`
Command bindEval(CLI::App& sub);

/// `quadvio run --dataset DIR --out TRAJ.tum ...`
Command bindRun(CLI::App& sub);

}  // namespace quadvio::apps
