#pragma once
// Strict YAML configuration access. Every read names what it wants; a missing key, a value of
// the wrong type, a non-finite number or a value out of range throws ConfigError with the file,
// the line and the full key path, e.g.
//   config/imu.yaml:4: key 'imu.rate_hz': expected a number in [1, 100000], got -3
// The key policy of every option reader (docs/config.md, "Key policy"): each option key is
// optional and read with a get*Or() whose fallback is the option struct's default in code, and
// that default equals the shipped file; a key that is present is checked like a required one
// (type, range); requireOnlyKeys() rejects unknown keys. get*() without Or is for what a file
// cannot do without (the `estimator:` selector, calibration and data files).
#include <Eigen/Core>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace quadvio {

class ConfigNode {
 public:
  /// Loads a YAML file. OpenCV's "%YAML:1.0" first line (used by ASL sensor.yaml files) is
  /// accepted. Throws ConfigError naming the file (and line) when it cannot be read or parsed.
  static ConfigNode loadFile(const std::string& path);
  /// Parses YAML text; `source_name` stands for the file in messages.
  static ConfigNode fromString(const std::string& text, const std::string& source_name);
  /// Loads a file whose only top-level key is `section` and returns that section (an empty
  /// mapping when the file omits it).
  static ConfigNode loadFileSection(const std::string& path, const std::string& section);

  ConfigNode(const ConfigNode&);
  ConfigNode& operator=(const ConfigNode&);
  ~ConfigNode();

  bool has(const std::string& key) const;
  /// A mapping below this one. Throws if missing or not a mapping.
  ConfigNode child(const std::string& key) const;
  /// child(), or an empty mapping at that path when the key is missing: an omitted section
  /// reads as one whose every key is omitted.
  ConfigNode childOrEmpty(const std::string& key) const;
  /// A list of mappings below this one (e.g. set-points); element i has path "key[i]". An
  /// empty list is allowed. Throws if missing, not a list, or an element is not a mapping.
  std::vector<ConfigNode> childList(const std::string& key) const;
  /// Keys of this mapping, in file order.
  std::vector<std::string> keys() const;
  /// Throws naming the first key not in `allowed` (catches misspelt keys).
  void requireOnlyKeys(const std::vector<std::string>& allowed) const;

  double getDouble(const std::string& key, double min = -std::numeric_limits<double>::infinity(),
                   double max = std::numeric_limits<double>::infinity()) const;
  std::int64_t getInt(const std::string& key,
                      std::int64_t min = std::numeric_limits<std::int64_t>::min(),
                      std::int64_t max = std::numeric_limits<std::int64_t>::max()) const;
  bool getBool(const std::string& key) const;
  std::string getString(const std::string& key) const;
  /// A string that must be one of `choices`.
  std::string getChoice(const std::string& key, const std::vector<std::string>& choices) const;
  /// A list of numbers; `expected_size` 0 accepts any non-empty length.
  std::vector<double> getDoubleList(const std::string& key, size_t expected_size = 0) const;
  /// A rows x cols matrix written as a flat row-major list, a list of rows, or the ASL/OpenCV
  /// form {rows: r, cols: c, data: [...]}.
  Eigen::MatrixXd getMatrix(const std::string& key, int rows, int cols) const;

  double getDoubleOr(const std::string& key, double fallback,
                     double min = -std::numeric_limits<double>::infinity(),
                     double max = std::numeric_limits<double>::infinity()) const;
  std::int64_t getIntOr(const std::string& key, std::int64_t fallback,
                        std::int64_t min = std::numeric_limits<std::int64_t>::min(),
                        std::int64_t max = std::numeric_limits<std::int64_t>::max()) const;
  bool getBoolOr(const std::string& key, bool fallback) const;
  std::string getStringOr(const std::string& key, const std::string& fallback) const;
  /// getChoice() when the key is present, else `fallback` (not checked against `choices`).
  std::string getChoiceOr(const std::string& key, const std::string& fallback,
                          const std::vector<std::string>& choices) const;

  /// "file:line: key 'a.b'" for messages about `key` below this node.
  std::string where(const std::string& key) const;
  const std::string& file() const { return file_; }
  /// Dotted path of this node from the document root ("" for the root).
  const std::string& path() const { return path_; }

 private:
  ConfigNode(std::string file, std::string path, std::unique_ptr<YAML::Node> node);
  YAML::Node value(const std::string& key) const;  // throws when missing
  std::string fullKey(const std::string& key) const;
  std::string keyText(const YAML::Node& key) const;  // throws for a list or mapping as a key
  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;

  std::string file_;
  std::string path_;
  std::unique_ptr<YAML::Node> node_;
};

}  // namespace quadvio
