// libFuzzer target, differential: our PNG fast path (core/src/image_io.cpp: chunk walk, libdeflate
// inflate, png_unfilter.cpp) against libpng's simplified API (readPngGray) on the same file.
// Whenever the fast path decodes, libpng must decode too and give the same size and pixels; the
// fast path may decline (nullopt) what it does not handle, and then PngGrayReader::read must agree
// with readPngGray (same pixels, or both throw DatasetError). Any disagreement aborts.
// Input: one flag byte, then the file. Flag bit 0: rewrite every chunk's CRC before writing, so
// that mutations get past the CRC checks of both decoders and reach the inflate and unfilter code.
#include <cstdio>
#include <optional>

#include "fuzz_util.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/image_io.hpp"

namespace {

std::uint32_t crc32(const unsigned char* p, size_t n) {
  std::uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

void fixCrcs(std::string* file) {
  size_t pos = 8;
  auto* b = reinterpret_cast<unsigned char*>(file->data());
  while (pos + 12 <= file->size()) {
    const std::uint32_t len = (std::uint32_t{b[pos]} << 24) | (std::uint32_t{b[pos + 1]} << 16) |
                              (std::uint32_t{b[pos + 2]} << 8) | std::uint32_t{b[pos + 3]};
    if (len > file->size() - pos - 12) return;
    const std::uint32_t c = crc32(b + pos + 4, len + 4);
    unsigned char* out = b + pos + 8 + len;
    out[0] = static_cast<unsigned char>(c >> 24);
    out[1] = static_cast<unsigned char>(c >> 16);
    out[2] = static_cast<unsigned char>(c >> 8);
    out[3] = static_cast<unsigned char>(c);
    pos += 12 + len;
  }
}

bool same(const quadvio::GrayImage& a, const quadvio::GrayImage& b) {
  return a.width == b.width && a.height == b.height && *a.pixels == *b.pixels;
}

[[noreturn]] void disagree(const char* what) {
  std::fprintf(stderr, "PNG fast path and libpng disagree: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  if (size < 1) return 0;
  std::string file(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1) fixCrcs(&file);
  const std::string path = quadvio::fuzz::scratchDir() + "/image.png";
  quadvio::fuzz::writeFile(path, file);

  static quadvio::PngGrayReader reader;  // kept: its buffer pool is part of what is tested
  const std::optional<quadvio::GrayImage> fast = reader.readFast(path);
  std::optional<quadvio::GrayImage> lib;
  try {
    lib = quadvio::readPngGray(path);
  } catch (const quadvio::DatasetError&) {
  }
  if (fast && !lib) disagree("fast path decodes, libpng fails");
  if (fast && !same(*fast, *lib)) disagree("different pixels");
  std::optional<quadvio::GrayImage> streamed;
  try {
    streamed = reader.read(path);
  } catch (const quadvio::DatasetError&) {
  }
  if (streamed.has_value() != lib.has_value()) disagree("PngGrayReader::read and readPngGray");
  if (streamed && !same(*streamed, *lib)) disagree("PngGrayReader::read pixels");
  return 0;
}
