#include "quadvio/core/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "quadvio/core/error.hpp"

namespace quadvio {

namespace {

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined()) return "nothing";
  if (n.IsNull()) return "null";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "'" + n.Scalar() + "'";
}

std::string formatNumber(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

ConfigNode::ConfigNode(std::string file, std::string path, std::unique_ptr<YAML::Node> node)
    : file_(std::move(file)), path_(std::move(path)), node_(std::move(node)) {}

ConfigNode::ConfigNode(const ConfigNode& o)
    : file_(o.file_), path_(o.path_), node_(std::make_unique<YAML::Node>(*o.node_)) {}

ConfigNode& ConfigNode::operator=(const ConfigNode& o) {
  if (this != &o) {
    file_ = o.file_;
    path_ = o.path_;
    node_ = std::make_unique<YAML::Node>(*o.node_);
  }
  return *this;
}

ConfigNode::~ConfigNode() = default;

ConfigNode ConfigNode::fromString(const std::string& text_in, const std::string& source_name) {
  std::string text = text_in;
  // OpenCV's FileStorage writes "%YAML:1.0", which is not a valid YAML directive. Blank it but
  // keep the line so that line numbers stay true.
  if (text.rfind("%YAML:", 0) == 0) {
    text.replace(0, text.find('\n') == std::string::npos ? text.size() : text.find('\n'), "");
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source_name + ":" + std::to_string(e.mark.line + 1) +
                      ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) {
    throw ConfigError(source_name + ": expected a YAML mapping at the top level, got " +
                      describe(root));
  }
  return ConfigNode(source_name, "", std::make_unique<YAML::Node>(root));
}

ConfigNode ConfigNode::loadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return fromString(ss.str(), path);
}

std::string ConfigNode::fullKey(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

std::string ConfigNode::where(const std::string& key) const {
  int line = -1;
  if (node_->IsMap()) {
    const YAML::Node n = (*node_)[key];
    if (n.IsDefined()) line = n.Mark().line;
  }
  if (line < 0) line = node_->Mark().line;
  std::string loc = file_;
  if (line >= 0) loc += ":" + std::to_string(line + 1);
  return loc + ": key '" + fullKey(key) + "'";
}

void ConfigNode::fail(const std::string& key, const std::string& reason) const {
  throw ConfigError(where(key) + ": " + reason);
}

bool ConfigNode::has(const std::string& key) const {
  return node_->IsMap() && (*node_)[key].IsDefined() && !(*node_)[key].IsNull();
}

YAML::Node ConfigNode::value(const std::string& key) const {
  if (!has(key)) fail(key, "missing (required)");
  return (*node_)[key];
}

ConfigNode ConfigNode::child(const std::string& key) const {
  YAML::Node n = value(key);
  if (!n.IsMap()) fail(key, "expected a mapping, got " + describe(n));
  return ConfigNode(file_, fullKey(key), std::make_unique<YAML::Node>(n));
}

ConfigNode ConfigNode::loadFileSection(const std::string& path, const std::string& section) {
  const ConfigNode root = loadFile(path);
  root.requireOnlyKeys({section});
  return root.childOrEmpty(section);
}

ConfigNode ConfigNode::childOrEmpty(const std::string& key) const {
  if (has(key)) return child(key);
  return ConfigNode(file_, fullKey(key), std::make_unique<YAML::Node>(YAML::NodeType::Map));
}

std::vector<ConfigNode> ConfigNode::childList(const std::string& key) const {
  if (!node_->IsMap() || !(*node_)[key].IsDefined()) fail(key, "missing (required)");
  const YAML::Node n = (*node_)[key];
  if (n.IsNull()) return {};
  if (!n.IsSequence()) fail(key, "expected a list, got " + describe(n));
  std::vector<ConfigNode> out;
  for (size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsMap()) {
      fail(key, "element " + std::to_string(i) + ": expected a mapping, got " + describe(n[i]));
    }
    out.push_back(ConfigNode(file_, fullKey(key) + "[" + std::to_string(i) + "]",
                             std::make_unique<YAML::Node>(n[i])));
  }
  return out;
}

std::string ConfigNode::keyText(const YAML::Node& key) const {
  // YAML allows lists and mappings as keys ("? [a, b]\n: 1", "{a: 1}: 2"); no quadvio file has
  // one, and reading one as text would throw yaml-cpp's bad conversion past our callers (found
  // with tests/fuzz/fuzz_config).
  if (key.IsNull()) return "null";  // what yaml-cpp's as<std::string>() gave ("~: 1", ": 1")
  if (!key.IsScalar()) {
    const int line = key.Mark().line;
    throw ConfigError(file_ + (line >= 0 ? ":" + std::to_string(line + 1) : std::string()) +
                      ": key " + (path_.empty() ? "at the top level" : "in '" + path_ + "'") +
                      ": expected a plain name, got " + describe(key));
  }
  return key.Scalar();
}

std::vector<std::string> ConfigNode::keys() const {
  std::vector<std::string> out;
  for (const auto& kv : *node_) out.push_back(keyText(kv.first));
  return out;
}

void ConfigNode::requireOnlyKeys(const std::vector<std::string>& allowed) const {
  for (const auto& kv : *node_) {
    const std::string k = keyText(kv.first);
    bool ok = false;
    for (const auto& a : allowed) ok = ok || a == k;
    if (!ok) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      const int line = kv.first.Mark().line;
      throw ConfigError(file_ + (line >= 0 ? ":" + std::to_string(line + 1) : std::string()) +
                        ": key '" + fullKey(k) + "': unknown key (expected one of: " + list + ")");
    }
  }
}

double ConfigNode::getDouble(const std::string& key, double min, double max) const {
  const YAML::Node n = value(key);
  double v = 0.0;
  if (!n.IsScalar()) fail(key, "expected a number, got " + describe(n));
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(key, "expected a number, got " + describe(n));
  }
  if (!std::isfinite(v)) fail(key, "expected a finite number, got " + describe(n));
  if (v < min || v > max) {
    fail(key, "expected a number in [" + formatNumber(min) + ", " + formatNumber(max) + "], got " +
                  formatNumber(v));
  }
  return v;
}

std::int64_t ConfigNode::getInt(const std::string& key, std::int64_t min, std::int64_t max) const {
  const YAML::Node n = value(key);
  std::int64_t v = 0;
  if (!n.IsScalar()) fail(key, "expected an integer, got " + describe(n));
  try {
    v = n.as<std::int64_t>();
  } catch (const YAML::Exception&) {
    fail(key, "expected an integer, got " + describe(n));
  }
  if (v < min || v > max) {
    fail(key, "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
                  "], got " + std::to_string(v));
  }
  return v;
}

bool ConfigNode::getBool(const std::string& key) const {
  const YAML::Node n = value(key);
  if (!n.IsScalar()) fail(key, "expected true or false, got " + describe(n));
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(key, "expected true or false, got " + describe(n));
  }
}

std::string ConfigNode::getString(const std::string& key) const {
  const YAML::Node n = value(key);
  if (!n.IsScalar()) fail(key, "expected a string, got " + describe(n));
  return n.Scalar();
}

std::string ConfigNode::getChoice(const std::string& key,
                                  const std::vector<std::string>& choices) const {
  const std::string v = getString(key);
  std::string list;
  for (const auto& c : choices) {
    if (c == v) return v;
    list += (list.empty() ? "" : ", ") + c;
  }
  fail(key, "expected one of " + list + ", got '" + v + "'");
}

std::vector<double> ConfigNode::getDoubleList(const std::string& key, size_t expected_size) const {
  const YAML::Node n = value(key);
  if (!n.IsSequence()) fail(key, "expected a list of numbers, got " + describe(n));
  std::vector<double> out;
  for (size_t i = 0; i < n.size(); ++i) {
    double v = 0.0;
    try {
      v = n[i].as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "element " + std::to_string(i) + ": expected a number, got " + describe(n[i]));
    }
    if (!std::isfinite(v)) fail(key, "element " + std::to_string(i) + " is not finite");
    out.push_back(v);
  }
  if (out.empty()) fail(key, "expected a non-empty list");
  if (expected_size != 0 && out.size() != expected_size) {
    fail(key, "expected " + std::to_string(expected_size) + " numbers, got " +
                  std::to_string(out.size()));
  }
  return out;
}

Eigen::MatrixXd ConfigNode::getMatrix(const std::string& key, int rows, int cols) const {
  const YAML::Node n = value(key);
  std::vector<double> flat;
  if (n.IsMap()) {
    const ConfigNode m = child(key);
    m.requireOnlyKeys({"rows", "cols", "data", "dt"});
    if (m.getInt("rows") != rows || m.getInt("cols") != cols) {
      fail(key, "expected a " + std::to_string(rows) + "x" + std::to_string(cols) +
                    " matrix, got " + std::to_string(m.getInt("rows")) + "x" +
                    std::to_string(m.getInt("cols")));
    }
    flat = m.getDoubleList("data", static_cast<size_t>(rows * cols));
  } else if (n.IsSequence() && n.size() > 0 && n[0].IsSequence()) {
    if (static_cast<int>(n.size()) != rows) {
      fail(key, "expected " + std::to_string(rows) + " rows, got " + std::to_string(n.size()));
    }
    for (size_t r = 0; r < n.size(); ++r) {
      if (!n[r].IsSequence() || static_cast<int>(n[r].size()) != cols) {
        fail(key, "row " + std::to_string(r) + ": expected " + std::to_string(cols) + " numbers");
      }
      for (size_t c = 0; c < n[r].size(); ++c) {
        double v = 0.0;
        try {
          v = n[r][c].as<double>();
        } catch (const YAML::Exception&) {
          fail(key, "row " + std::to_string(r) + ": expected numbers, got " + describe(n[r][c]));
        }
        if (!std::isfinite(v)) fail(key, "row " + std::to_string(r) + ": non-finite value");
        flat.push_back(v);
      }
    }
  } else {
    flat = getDoubleList(key, static_cast<size_t>(rows * cols));
  }
  Eigen::MatrixXd M(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) M(r, c) = flat[static_cast<size_t>(r * cols + c)];
  return M;
}

double ConfigNode::getDoubleOr(const std::string& key, double fallback, double min,
                               double max) const {
  return has(key) ? getDouble(key, min, max) : fallback;
}
std::int64_t ConfigNode::getIntOr(const std::string& key, std::int64_t fallback, std::int64_t min,
                                  std::int64_t max) const {
  return has(key) ? getInt(key, min, max) : fallback;
}
bool ConfigNode::getBoolOr(const std::string& key, bool fallback) const {
  return has(key) ? getBool(key) : fallback;
}
std::string ConfigNode::getStringOr(const std::string& key, const std::string& fallback) const {
  return has(key) ? getString(key) : fallback;
}
std::string ConfigNode::getChoiceOr(const std::string& key, const std::string& fallback,
                                    const std::vector<std::string>& choices) const {
  return has(key) ? getChoice(key, choices) : fallback;
}

}  // namespace quadvio
