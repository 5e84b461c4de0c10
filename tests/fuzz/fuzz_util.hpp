#pragma once
// Shared by the libFuzzer targets: a private scratch folder per process (the readers take paths),
// and the split of one input into files.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

namespace quadvio::fuzz {

/// A folder made once per process under $TMPDIR (or /tmp).
inline const std::string& scratchDir() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp && *tmp ? tmp : "/tmp") + "/quadvio_fuzz_XXXXXX";
    if (!mkdtemp(templ.data())) std::abort();
    return templ;
  }();
  return dir;
}

inline void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) std::abort();  // the harness, not the library under test
}

/// Splits the input at lines holding only "===" (the seed files mark their sections so).
inline std::vector<std::string> sections(const std::uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> out;
  size_t pos = 0;
  while (true) {
    const size_t sep = text.find("\n===\n", pos);
    if (sep == std::string::npos) {
      out.push_back(text.substr(pos));
      return out;
    }
    out.push_back(text.substr(pos, sep + 1 - pos));
    pos = sep + 5;
  }
}

}  // namespace quadvio::fuzz
