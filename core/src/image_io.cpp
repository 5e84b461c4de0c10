#include "quadvio/core/image_io.hpp"

#include <libdeflate.h>
#include <png.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

#include "quadvio/core/error.hpp"

namespace quadvio {

namespace {

// Deflate's largest expansion: a 258-byte match coded in 2 bits.
constexpr size_t kMaxDeflateRatio = 1032;
constexpr unsigned char kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};  // PNG spec 5.2

std::uint32_t be32(const unsigned char* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}

}  // namespace

bool readPngSize(const std::string& path, int* width, int* height, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (error) *error = "cannot open";
    return false;
  }
  // Signature (8 bytes), then the IHDR chunk: length (4), "IHDR" (4), width (4), height (4).
  std::array<unsigned char, 24> h{};
  in.read(reinterpret_cast<char*>(h.data()), static_cast<std::streamsize>(h.size()));
  if (in.gcount() < static_cast<std::streamsize>(h.size())) {
    if (error) *error = "file too short to be a PNG";
    return false;
  }
  if (png_sig_cmp(h.data(), 0, 8) != 0) {
    if (error) *error = "not a PNG (bad signature)";
    return false;
  }
  if (std::memcmp(h.data() + 12, "IHDR", 4) != 0) {
    if (error) *error = "damaged PNG header (no IHDR chunk)";
    return false;
  }
  const std::uint32_t w = be32(h.data() + 16), hh = be32(h.data() + 20);
  if (w == 0 || hh == 0 || w > 100000 || hh > 100000) {
    if (error) *error = "implausible PNG size " + std::to_string(w) + "x" + std::to_string(hh);
    return false;
  }
  *width = static_cast<int>(w);
  *height = static_cast<int>(hh);
  return true;
}

namespace {

bool readWholeFile(const std::string& path, std::vector<unsigned char>* bytes) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f || std::fseek(f.get(), 0, SEEK_END) != 0) return false;
  const long size = std::ftell(f.get());
  if (size < 0 || std::fseek(f.get(), 0, SEEK_SET) != 0) return false;
  bytes->resize(static_cast<size_t>(size));  // reused buffer: no new pages after the first image
  return std::fread(bytes->data(), 1, bytes->size(), f.get()) == bytes->size();
}

// The fast path for what ASL datasets hold: 8-bit gray, not interlaced. Inflate by libdeflate,
// CRCs of the critical chunks checked, our unfiltering (png_unfilter.cpp: libpng has SIMD filters
// only for 3 and 4 bytes per pixel, and its serial Paeth/Average loops were most of its 2 ms per
// EuRoC image). Returns false for anything else and for anything damaged, so that libpng decodes it
// or reports the damage in its words. Chunks that may change how libpng's simplified API maps
// samples to gray (gAMA, iCCP, cHRM, sBIT, tRNS) or any critical chunk besides IHDR/IDAT/IEND also
// send the file to libpng. sRGB (what our writer and the sim's datasets carry) is the simplified
// API's 8-bit output space: no conversion.
// On success `raw` holds h rows of a filter byte and w samples.
bool inflateGray8(const std::vector<unsigned char>& file, std::vector<unsigned char>* joined,
                  std::vector<unsigned char>* raw, size_t* w_out, size_t* h_out) {
  if (file.size() < 8 + 25 + 12 || std::memcmp(file.data(), kSignature, 8) != 0) return false;
  std::uint32_t width = 0, height = 0;
  std::vector<std::pair<const unsigned char*, size_t>> idat;
  bool have_header = false, have_end = false, last_was_idat = false;
  size_t pos = 8;
  while (pos + 12 <= file.size() && !have_end) {
    const std::uint32_t len = be32(&file[pos]);
    if (len > 0x7fffffffu || len > file.size() - pos - 12) return false;
    const unsigned char* type = &file[pos + 4];
    const unsigned char* data = type + 4;
    const bool critical = (type[0] & 0x20) == 0;
    const std::string name(reinterpret_cast<const char*>(type), 4);
    // What libpng rejects before looking at a chunk, left to it (found by tests/fuzz/fuzz_png: a
    // chunk named "sRG[" decoded here and failed in libpng): a type that is not four ASCII letters
    // (PNG spec 5.4), a first chunk other than IHDR (5.6), and chunks beyond libpng's default
    // chunk size limit (PNG_USER_CHUNK_MALLOC_MAX, 8 000 000 bytes; EuRoC images are ~0.4 MB).
    for (int k = 0; k < 4; ++k) {
      const unsigned char ch = type[k];
      if (!((ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z'))) return false;
    }
    if ((pos == 8) != (name == "IHDR") || len > 8000000) return false;
    if (critical && libdeflate_crc32(0, type, len + 4) != be32(data + len)) return false;
    if (name == "IHDR") {
      if (have_header || len != 13) return false;
      width = be32(data);
      height = be32(data + 4);
      // bit depth 8, colour type 0 (gray), compression 0, filter method 0, no interlace
      if (data[8] != 8 || data[9] != 0 || data[10] != 0 || data[11] != 0 || data[12] != 0)
        return false;
      have_header = true;
    } else if (name == "IDAT") {
      // IDATs must be consecutive (PNG spec 5.6); libpng stops at the first other chunk ("Not
      // enough image data"), so a stream split around one is left to libpng to report (a
      // disagreement the differential target tests/fuzz/fuzz_png checks for).
      if (!have_header || (!idat.empty() && !last_was_idat)) return false;
      idat.emplace_back(data, len);
    } else if (name == "IEND") {
      have_end = true;
    } else if (critical || name == "gAMA" || name == "iCCP" || name == "cHRM" || name == "sBIT" ||
               name == "tRNS") {
      return false;
    }
    last_was_idat = name == "IDAT";
    pos += 12 + len;
  }
  if (!have_header || !have_end || idat.empty() || width == 0 || height == 0 || width > 100000 ||
      height > 100000)
    return false;
  const unsigned char* z = idat.front().first;
  size_t z_len = idat.front().second;
  if (idat.size() > 1) {
    joined->clear();
    for (const auto& [p, n] : idat) joined->insert(joined->end(), p, p + n);
    z = joined->data();
    z_len = joined->size();
  }
  const size_t w = width, h = height, stride = w + 1;
  // Deflate expands at most 1032:1 (a 258-byte match in 2 bits); a header claiming more rows
  // than the stream can hold is damaged, and must not make us allocate its size (found by
  // tests/fuzz/fuzz_png: a 51-byte file claiming 65536x32257 pixels).
  if (h * stride > kMaxDeflateRatio * z_len) return false;
  raw->resize(h * stride);
  std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> inflater(
      libdeflate_alloc_decompressor(), &libdeflate_free_decompressor);
  if (!inflater) return false;
  // nullptr for the size out: anything but exactly h rows of filter byte + w samples is an error.
  if (libdeflate_zlib_decompress(inflater.get(), z, z_len, raw->data(), raw->size(), nullptr) !=
      LIBDEFLATE_SUCCESS)
    return false;
  *w_out = w;
  *h_out = h;
  return true;
}

}  // namespace

std::shared_ptr<std::vector<std::uint8_t>> PngGrayReader::buffer(size_t size) {
  // use_count 1: only the pool holds it, and nobody can get it back but through the pool. The
  // last other owner may have let it go on another thread (quadvio run --threads): the acquire
  // fence after reading the count its release decrement wrote orders its reads of the pixels
  // before our writes ([atomics.fences]).
#if defined(__SANITIZE_THREAD__)
  // ThreadSanitizer does not model fences (gcc: -Wtsan), so it would take the reuse for a race:
  // under TSan every image gets a fresh buffer (the same pixels; only the pool is not checked).
  return std::make_shared<std::vector<std::uint8_t>>(size);
#else
  for (auto& b : pool_) {
    if (b.use_count() == 1 && b->size() == size) {
      std::atomic_thread_fence(std::memory_order_acquire);
      return b;
    }
  }
  auto fresh = std::make_shared<std::vector<std::uint8_t>>(size);
  for (auto& b : pool_) {
    if (b.use_count() == 1) return b = fresh;  // a free buffer of another size
  }
  if (pool_.size() < kPoolSize) pool_.push_back(fresh);
  return fresh;
#endif
}

std::optional<GrayImage> PngGrayReader::readFast(const std::string& path) {
  size_t w = 0, h = 0;
  if (!readWholeFile(path, &file_) || !inflateGray8(file_, &joined_, &raw_, &w, &h)) {
    return std::nullopt;
  }
  std::shared_ptr<std::vector<std::uint8_t>> pixels = buffer(w * h);
  if (!unfilterPngGray8(raw_.data(), w, h, pixels->data())) return std::nullopt;
  GrayImage img;
  img.width = static_cast<int>(w);
  img.height = static_cast<int>(h);
  img.pixels = std::move(pixels);
  return img;
}

GrayImage PngGrayReader::read(const std::string& path) {
  if (auto fast = readFast(path)) return std::move(*fast);
  return readPngGray(path);
}

std::optional<GrayImage> readPngGrayFast(const std::string& path) {
  return PngGrayReader().readFast(path);
}

namespace {

// Throws when a chunk before IEND declares more bytes than the file has left: such a file is
// truncated or damaged, which libpng reports too, but only after allocating what the length
// says (tests/fuzz/fuzz_png: a 100-byte file whose tEXt chunk claims 4 GB made libpng allocate
// 2 GB). Files that are not PNG are left to libpng's own message.
void checkPngChunkLengths(const std::string& path) {
  std::vector<unsigned char> file;
  if (!readWholeFile(path, &file) || file.size() < 8 ||
      std::memcmp(file.data(), kSignature, 8) != 0)
    return;
  size_t pos = 8;
  while (pos + 8 <= file.size()) {
    const std::uint64_t len = be32(&file[pos]);
    const std::string type(reinterpret_cast<const char*>(&file[pos + 4]), 4);
    const size_t left = file.size() - pos - 8;
    if (len + 4 > left) {
      throw DatasetError(path + ": damaged PNG: chunk '" + type + "' at byte " +
                         std::to_string(pos) + " declares " + std::to_string(len) +
                         " bytes, the file has " + std::to_string(left) + " left");
    }
    if (type == "IEND") return;
    pos += 12 + static_cast<size_t>(len);
  }
}

}  // namespace

GrayImage readPngGray(const std::string& path) {
  checkPngChunkLengths(path);
  png_image image;
  std::memset(&image, 0, sizeof(image));
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) {
    const std::string msg = image.message;
    png_image_free(&image);
    throw DatasetError(path + ": cannot decode PNG: " + msg);
  }
  image.format = PNG_FORMAT_GRAY;
  if (image.width == 0 || image.height == 0 || image.width > 100000 || image.height > 100000) {
    png_image_free(&image);
    throw DatasetError(path + ": implausible PNG size");
  }
  // The file must be able to hold the pixels: at 1 bit per pixel and deflate's largest expansion,
  // a byte holds at most 8 * 1032 pixels. A damaged header must not make us allocate its size
  // (tests/fuzz/fuzz_png found a 51-byte file claiming 65536x32257 pixels).
  std::error_code ec;
  const std::uintmax_t file_bytes = std::filesystem::file_size(path, ec);
  const std::uint64_t pixels_claimed = std::uint64_t{image.width} * image.height;
  if (ec || pixels_claimed > 8 * kMaxDeflateRatio * file_bytes) {
    png_image_free(&image);
    throw DatasetError(path + ": implausible PNG size " + std::to_string(image.width) + "x" +
                       std::to_string(image.height) + " for a file of " +
                       std::to_string(file_bytes) + " bytes (damaged header)");
  }
  auto pixels = std::make_shared<std::vector<std::uint8_t>>(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, pixels->data(), 0, nullptr)) {
    const std::string msg = image.message;
    png_image_free(&image);
    throw DatasetError(path + ": cannot decode PNG: " + msg);
  }
  GrayImage out;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.pixels = std::move(pixels);
  png_image_free(&image);
  return out;
}

namespace {

/// libpng's simplified API: `pixels` (rows of width samples of `format`, no padding) to path.
void writePng(const std::string& path, int width, int height, png_uint_32 format,
              const void* pixels) {
  png_image image;
  std::memset(&image, 0, sizeof(image));
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(width);
  image.height = static_cast<png_uint_32>(height);
  image.format = format;
  if (!png_image_write_to_file(&image, path.c_str(), 0, pixels, 0, nullptr)) {
    const std::string msg = image.message;
    png_image_free(&image);
    throw Error(path + ": cannot write PNG: " + msg);
  }
  png_image_free(&image);
}

}  // namespace

void writePngGray(const std::string& path, const GrayImage& img) {
  if (img.empty() || img.pixels->size() != static_cast<size_t>(img.width) * img.height) {
    throw Error(path + ": cannot write an empty or inconsistent image");
  }
  writePng(path, img.width, img.height, PNG_FORMAT_GRAY, img.pixels->data());
}

void writePngRgb(const std::string& path, const RgbImage& img) {
  if (img.empty() || img.pixels->size() != 3 * static_cast<size_t>(img.width) * img.height) {
    throw Error(path + ": cannot write an empty or inconsistent colour image");
  }
  writePng(path, img.width, img.height, PNG_FORMAT_RGB, img.pixels->data());
}

}  // namespace quadvio
