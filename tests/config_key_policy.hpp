#pragma once
// The key policy of the option files (docs/config.md, "Key policy"), checked on a shipped file
// line by line: every option key is optional and its default in code equals the shipped value,
// an unknown key is a ConfigError naming file, line and key, a value of the wrong type is a
// ConfigError naming the key. Shared by the backend and frontend tests.
#include <gtest/gtest.h>

#include <functional>
#include <iomanip>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "quadvio/core/error.hpp"
#include "test_util.hpp"

namespace quadvio::test {

struct KeyPolicyCase {
  std::string file;  ///< below the source tree, e.g. "config/estimators/kalman.yaml"
  /// Loads a file and prints every option it sets (at full precision where it matters).
  std::function<std::string(const std::string& path)> describe;
  /// The smallest file that loads (the `estimator:` selector alone, or ""): loading it must give
  /// the shipped file's options. Unset for a variant file that lists only what it changes.
  std::optional<std::string> minimal;
};

/// The values in one line at full precision (a describe() for options without one).
template <typename... Values>
std::string printedValues(const Values&... values) {
  std::ostringstream os;
  os << std::setprecision(17);
  ((os << values << " "), ...);
  return os.str();
}

inline void PrintTo(const KeyPolicyCase& c, std::ostream* os) {
  *os << c.file;
}

/// The test name of a case: the file's name without its extension.
inline std::string keyPolicyCaseName(const ::testing::TestParamInfo<KeyPolicyCase>& info) {
  const std::string name = info.param.file.substr(info.param.file.rfind('/') + 1);
  return name.substr(0, name.find('.'));
}

/// One `key: value` line of a block-style YAML file, with the dotted path of its key.
struct YamlLeaf {
  size_t line = 0;  ///< 0-based
  std::string indent;
  std::string path;
};

inline std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    lines.push_back(text.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return lines;
}

inline std::string joinLines(const std::vector<std::string>& lines) {
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  return text;
}

/// The indented leaves (keys with a value on their line) of a block-style YAML file.
inline std::vector<YamlLeaf> yamlLeaves(const std::vector<std::string>& lines) {
  std::vector<YamlLeaf> leaves;
  std::vector<std::pair<size_t, std::string>> parents;  // (indent, key) of the open mappings
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    const size_t indent = l.find_first_not_of(' ');
    if (indent == std::string::npos || l[indent] == '#') continue;
    const size_t colon = l.find(':', indent);
    if (colon == std::string::npos) continue;
    const std::string key = l.substr(indent, colon - indent);
    std::string value = l.substr(colon + 1);
    value = value.substr(0, value.find('#'));
    value.erase(0, value.find_first_not_of(' '));
    while (!parents.empty() && parents.back().first >= indent) parents.pop_back();
    std::string path;
    for (const auto& p : parents) path += p.second + ".";
    path += key;
    if (value.empty()) {
      parents.emplace_back(indent, key);
    } else if (indent > 0) {
      leaves.push_back({i, l.substr(0, indent), path});
    }
  }
  return leaves;
}

inline void expectKeyPolicy(const KeyPolicyCase& c) {
  SCOPED_TRACE(c.file);
  const std::string shipped_path = std::string(QUADVIO_SOURCE_DIR) + "/" + c.file;
  const std::vector<std::string> lines = splitLines(readFile(shipped_path));
  const std::vector<YamlLeaf> leaves = yamlLeaves(lines);
  ASSERT_FALSE(leaves.empty());
  const std::string shipped = c.describe(shipped_path);
  const auto dir = scratchDir("key_policy");
  const std::string path = (dir / "options.yaml").string();
  const auto describeText = [&](const std::string& text) {
    writeFile(path, text);
    return c.describe(path);
  };
  if (c.minimal) {
    // The defaults in code are the shipped file, and an omitted key (each one alone) takes them.
    EXPECT_EQ(describeText(*c.minimal), shipped) << "defaults in code differ from the file";
    for (const YamlLeaf& leaf : leaves) {
      std::vector<std::string> without = lines;
      without.erase(without.begin() + static_cast<std::ptrdiff_t>(leaf.line));
      EXPECT_EQ(describeText(joinLines(without)), shipped) << "without " << leaf.path;
    }
  }
  // An unknown key beside the first leaf: file, line and dotted key in the message.
  {
    const YamlLeaf& first = leaves.front();
    std::vector<std::string> with = lines;
    with.insert(with.begin() + static_cast<std::ptrdiff_t>(first.line),
                first.indent + "no_such_key: 1");
    const std::string parent = first.path.substr(0, first.path.rfind('.') + 1);
    const std::string expected =
        path + ":" + std::to_string(first.line + 1) + ": key '" + parent + "no_such_key'";
    const std::string e = errorOf<ConfigError>([&] { describeText(joinLines(with)); });
    EXPECT_NE(e.find(expected), std::string::npos) << e << "\nexpected: " << expected;
  }
  // A value of the wrong type (a mapping) for each key: an error naming the key (or, for a
  // matrix, the mapping's first key below it).
  for (const YamlLeaf& leaf : leaves) {
    std::vector<std::string> wrong = lines;
    const std::string key = leaf.path.substr(leaf.path.rfind('.') + 1);
    wrong[leaf.line] = leaf.indent + key + ": {wrong: type}";
    const std::string e = errorOf<ConfigError>([&] { describeText(joinLines(wrong)); });
    EXPECT_NE(e.find("key '" + leaf.path), std::string::npos) << leaf.path << ": " << e;
  }
}

}  // namespace quadvio::test
