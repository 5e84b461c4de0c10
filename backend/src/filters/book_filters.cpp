#include "quadvio/backend/filters/book_filters.hpp"

#include "quadvio/backend/filters/complementary_filter.hpp"
#include "quadvio/backend/filters/kalman_filter.hpp"
#include "quadvio/backend/filters/luenberger_observer.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

std::vector<std::string> bookFilterNames() {
  return {"kalman", "luenberger", "complementary"};
}

std::vector<std::string> bookFilterVariantNames() {
  std::vector<std::string> names;
  for (const auto& n : bookFilterNames()) {
    names.push_back(n);
    names.push_back(n + "_book");
  }
  return names;
}

std::string bookFilterKind(const std::string& variant) {
  const std::string suffix = "_book";
  if (variant.size() > suffix.size() &&
      variant.compare(variant.size() - suffix.size(), suffix.size(), suffix) == 0) {
    return variant.substr(0, variant.size() - suffix.size());
  }
  return variant;
}

std::unique_ptr<BookFilterBase> makeBookFilter(const std::string& requested,
                                               const ConfigNode& root) {
  const std::string name = bookFilterKind(requested);
  const std::string in_file = root.getChoice("estimator", bookFilterNames());
  if (in_file != name) {
    throw ConfigError(root.where("estimator") + ": the file configures '" + in_file +
                      "', not the requested '" + requested + "'");
  }
  root.requireOnlyKeys({"estimator", "inputs", name});
  const BookFilterInputOptions inputs =
      BookFilterInputOptions::fromConfig(root.childOrEmpty("inputs"));
  const ConfigNode own = root.childOrEmpty(name);
  if (name == "kalman") {
    return std::make_unique<KalmanFilter>(KalmanFilterOptions::fromConfig(own), inputs);
  }
  if (name == "luenberger") {
    return std::make_unique<LuenbergerObserver>(LuenbergerObserverOptions::fromConfig(own), inputs);
  }
  return std::make_unique<ComplementaryFilter>(ComplementaryFilterOptions::fromConfig(own), inputs);
}

std::unique_ptr<BookFilterBase> makeBookFilter(const ConfigNode& root) {
  return makeBookFilter(root.getChoice("estimator", bookFilterNames()), root);
}

std::unique_ptr<BookFilterBase> loadBookFilter(const std::string& path) {
  return makeBookFilter(ConfigNode::loadFile(path));
}

}  // namespace quadvio::backend
