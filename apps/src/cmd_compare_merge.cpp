// quadvio compare-merge: cell files of `quadvio compare --cell` into the table, JSON and report of
// one `quadvio compare` run (docs/campaigns.md); cells of different builds, camera modes,
// configurations or campaigns, duplicates and missing cells are errors naming the files.
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "compare_cells.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

namespace {

using namespace compare_cells;

struct MergeOptions {
  std::vector<std::string> cells;
  std::string json_path;
  std::string report_dir;
};

int merge(const MergeOptions& o) {
  std::vector<Json> cells;
  std::set<std::pair<std::uint64_t, std::string>> seen;
  Json setup, build, config_hash, config_files;
  std::string first_file;
  for (const std::string& path : o.cells) {
    std::ifstream f(path);
    if (!f) throw Error(path + ": cannot read");
    Json c;
    try {
      c = Json::parse(f);
    } catch (const nlohmann::json::exception& e) {
      throw Error(path + ": not JSON (" + e.what() + ")");
    }
    if (!c.is_object() || !c.contains("quadvio_compare_cell")) {
      throw Error(path + ": not a cell file of `quadvio compare --cell` (no quadvio_compare_cell)");
    }
    if (c["quadvio_compare_cell"] != kCellFormat) {
      throw Error(path + ": cell format " + c["quadvio_compare_cell"].dump() +
                  ", this quadvio "
                  "reads " +
                  std::to_string(kCellFormat));
    }
    for (const char* key :
         {"build", "config_hash", "config_files", "setup", "seed", "estimator", "failed", "crashed",
          "max_position_error_m", "figures", "update_ms", "frontend_ms", "series"}) {
      if (!c.contains(key)) throw Error(path + ": key '" + key + "' missing");
    }
    if (first_file.empty()) {
      setup = c["setup"];
      build = c["build"];
      config_hash = c["config_hash"];
      config_files = c["config_files"];
      first_file = path;
    } else if (c["build"] != build) {
      throw Error(path + ": made by quadvio " + c["build"]["version"].get<std::string>() +
                  " (build " + c["build"]["id"].get<std::string>() + "), " + first_file +
                  " by quadvio " + build["version"].get<std::string>() + " (build " +
                  build["id"].get<std::string>() + "): cells of different builds do not merge");
    } else if (c["setup"]["camera_mode"] != setup["camera_mode"]) {
      // The most likely mix-up, named as such: features- and images-mode cells of one scenario.
      throw Error(path + ": a " + c["setup"]["camera_mode"].get<std::string>() + "-mode cell, " +
                  first_file + " is a " + setup["camera_mode"].get<std::string>() +
                  "-mode cell: cells of different camera modes do not merge");
    } else if (c["config_hash"] != config_hash) {
      // Name the files that differ (by role), with both paths.
      std::string diff;
      for (const Json& f : c["config_files"]) {
        const Json* other = nullptr;
        for (const Json& g : config_files)
          if (g["role"] == f["role"]) other = &g;
        if (other == nullptr || (*other)["fnv1a64"] != f["fnv1a64"]) {
          diff += (diff.empty() ? "" : "; ") + f["role"].get<std::string>() + " " +
                  f["path"].get<std::string>() +
                  (other ? " vs " + (*other)["path"].get<std::string>() : " (not in the other)");
        }
      }
      for (const Json& g : config_files) {
        bool found = false;
        for (const Json& f : c["config_files"]) found = found || f["role"] == g["role"];
        if (!found)
          diff += (diff.empty() ? "" : "; ") + g["role"].get<std::string>() + " " +
                  g["path"].get<std::string>() + " (only in " + first_file + ")";
      }
      throw Error(path + ": configuration " + c["config_hash"].get<std::string>() + ", " +
                  first_file + "'s " + config_hash.get<std::string>() +
                  ": cells of different configurations do not merge (differing files: " + diff +
                  ")");
    } else if (c["setup"] != setup) {
      throw Error(path + ": set-up " + c["setup"].dump() + " differs from " + first_file + "'s " +
                  setup.dump() + " (cells of different campaigns)");
    }
    const auto key =
        std::make_pair(c["seed"].get<std::uint64_t>(), c["estimator"].get<std::string>());
    if (!seen.insert(key).second) {
      throw Error(path + ": a second cell for seed " + std::to_string(key.first) + " " +
                  key.second);
    }
    cells.push_back(std::move(c));
  }
  if (cells.empty()) throw Error("compare-merge: no cell files given");
  // Every estimator for every seed, as one compare run has.
  std::set<std::uint64_t> seeds;
  std::set<std::string> names;
  for (const auto& [seed, name] : seen) {
    seeds.insert(seed);
    names.insert(name);
  }
  std::string missing;
  for (std::uint64_t seed : seeds)
    for (const std::string& n : names)
      if (!seen.count({seed, n})) missing += " " + n + ":" + std::to_string(seed);
  if (!missing.empty()) throw Error("compare-merge: cells missing (estimator:seed):" + missing);
  return summarise(std::move(cells), o.json_path, o.report_dir);
}

void declareOptions(CLI::App& sub, MergeOptions& o) {
  sub.add_option("cells", o.cells, "Cell JSON files (every estimator for every seed)")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("--json", o.json_path, "Write the merged figures as JSON");
  sub.add_option("--report", o.report_dir, "Write PNG figures and index.html here");
}

}  // namespace

Command bindCompareMerge(CLI::App& sub) {
  return bindCommand<MergeOptions>(sub, declareOptions, merge);
}

}  // namespace quadvio::apps
