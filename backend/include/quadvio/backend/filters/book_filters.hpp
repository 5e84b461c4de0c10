#pragma once
// Factory for the book's three filters (§7.2) from config/estimators/{kalman,luenberger,
// complementary}.yaml. A file holds `estimator: NAME`, the shared `inputs:` mapping and the
// filter's own mapping (keys in docs/config.md).
#include <memory>
#include <string>
#include <vector>

#include "quadvio/backend/filters/book_filter_inputs.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::backend {

/// "kalman", "luenberger", "complementary": the filter kinds (a file's `estimator:` value).
std::vector<std::string> bookFilterNames();
/// The names of the shipped files: each kind and its `<kind>_book` variant (the book's §7.2
/// filters as printed: VO position and IMU acceleration only, the book's gains, no offset state;
/// config/estimators/<kind>_book.yaml, docs/estimators.md).
std::vector<std::string> bookFilterVariantNames();
/// The kind of a variant name: "kalman_book" -> "kalman"; a kind maps to itself.
std::string bookFilterKind(const std::string& variant);

/// Builds the filter `name` (a kind or a variant) from a file's root node. Throws ConfigError if
/// the file's `estimator:` is not `name`'s kind, on unknown or missing keys and on out-of-range
/// values.
std::unique_ptr<BookFilterBase> makeBookFilter(const std::string& name, const ConfigNode& root);
/// The same, the name read from the root's `estimator:` key.
std::unique_ptr<BookFilterBase> makeBookFilter(const ConfigNode& root);
/// Loads a config/estimators/*.yaml file and builds its filter.
std::unique_ptr<BookFilterBase> loadBookFilter(const std::string& path);

}  // namespace quadvio::backend
