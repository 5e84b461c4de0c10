#pragma once
// PNG input/output for the grayscale images of ASL datasets, through libpng's simplified API.
// Kept in core so that a dataset can be validated and streamed without OpenCV (DESIGN.md: core
// uses no OpenCV).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "quadvio/core/downward.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio {

/// Size read from a PNG's header without decoding the pixels. Returns false with `error` set when
/// the file is missing, is not a PNG, or its header is damaged.
bool readPngSize(const std::string& path, int* width, int* height, std::string* error);

/// Decodes a PNG (any colour type and bit depth) to 8-bit gray through libpng's simplified API.
/// Throws DatasetError naming the file when it cannot be read or decoded. For a stream of images
/// (a dataset's) use a PngGrayReader: its fast path is ~2x faster once its buffers are warm, and
/// a one-shot use of it is slower than libpng (fresh pages: 5.8 against 2.1 ms, bench_image_io).
GrayImage readPngGray(const std::string& path);

/// The fast path alone, one-shot: nullopt when the file is not 8-bit gray and non-interlaced,
/// carries a chunk that may change the gray mapping, or is damaged (missing, truncated, CRC or
/// zlib error).
std::optional<GrayImage> readPngGrayFast(const std::string& path);

/// readPngGray for a stream of images. 8-bit gray, non-interlaced files (what ASL datasets hold)
/// take a fast path: libdeflate inflates, png_unfilter.cpp reverses the row filters; every other
/// file, and any file the fast path finds damaged, goes to readPngGray (same pixels, libpng's
/// error messages). Buffers are kept between images: the file's bytes, the inflated rows, and the
/// pixel buffers of images the caller has released (a small pool; a buffer is reused once no
/// GrayImage refers to it). One reader per thread.
class PngGrayReader {
 public:
  GrayImage read(const std::string& path);
  std::optional<GrayImage> readFast(const std::string& path);  ///< as readPngGrayFast

 private:
  static constexpr size_t kPoolSize = 8;
  std::shared_ptr<std::vector<std::uint8_t>> buffer(size_t size);
  std::vector<unsigned char> file_, joined_, raw_;
  std::vector<std::shared_ptr<std::vector<std::uint8_t>>> pool_;
};

/// Reverses the PNG row filters (spec section 9) of h rows of 8-bit one-sample pixels: `raw` holds
/// h rows of a filter-type byte and w bytes, `out` receives w*h bytes. False for a filter type
/// above 4. The fast path's core, public for its tests.
bool unfilterPngGray8(const unsigned char* raw, size_t w, size_t h, unsigned char* out);

/// Writes an 8-bit gray PNG. Throws Error naming the file on failure.
void writePngGray(const std::string& path, const GrayImage& image);
/// Writes an 8-bit RGB PNG (the colour downward camera's cam2 images; readPngGray reads them
/// back as their luminance). Throws Error naming the file on failure.
void writePngRgb(const std::string& path, const RgbImage& image);

}  // namespace quadvio
