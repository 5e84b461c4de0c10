// libFuzzer target: the strict YAML config reader (core/src/config.cpp, ConfigNode): parse the
// text, then read every key of every mapping (to depth 4) with each typed getter. Each getter
// either returns or throws ConfigError; anything else escaping (a YAML::Exception, a
// std::out_of_range, a crash) is a finding.
#include "fuzz_util.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace {

template <typename F>
void attempt(F&& f) {
  try {
    f();
  } catch (const quadvio::ConfigError&) {
  }
}

void walk(const quadvio::ConfigNode& n, int depth) {
  std::vector<std::string> keys;
  attempt([&] { keys = n.keys(); });
  attempt([&] { n.requireOnlyKeys({"a", "b", "rate_hz"}); });
  for (const std::string& k : keys) {
    attempt([&] { (void)n.has(k); });
    attempt([&] { (void)n.getDouble(k); });
    attempt([&] { (void)n.getDouble(k, 0.0, 1.0); });
    attempt([&] { (void)n.getInt(k); });
    attempt([&] { (void)n.getInt(k, -5, 5); });
    attempt([&] { (void)n.getBool(k); });
    attempt([&] { (void)n.getString(k); });
    attempt([&] { (void)n.getChoice(k, {"x", "y"}); });
    attempt([&] { (void)n.getDoubleList(k); });
    attempt([&] { (void)n.getDoubleList(k, 3); });
    attempt([&] { (void)n.getMatrix(k, 2, 2); });
    attempt([&] { (void)n.getMatrix(k, 4, 4); });
    attempt([&] { (void)n.getDoubleOr(k, 1.0); });
    attempt([&] { (void)n.getIntOr(k, 1); });
    attempt([&] { (void)n.getBoolOr(k, true); });
    attempt([&] { (void)n.getStringOr(k, "s"); });
    attempt([&] { (void)n.where(k); });
    if (depth < 4) {
      attempt([&] { walk(n.child(k), depth + 1); });
      attempt([&] {
        for (const quadvio::ConfigNode& c : n.childList(k)) walk(c, depth + 1);
      });
    }
  }
  attempt([&] { (void)n.getDoubleOr("missing", 2.0); });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    walk(quadvio::ConfigNode::fromString(text, "fuzz.yaml"), 0);
  } catch (const quadvio::ConfigError&) {
  }
  return 0;
}
