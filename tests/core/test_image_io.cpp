#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <random>

#include "quadvio/core/error.hpp"
#include "quadvio/core/image_io.hpp"
#include "test_util.hpp"

using namespace quadvio;

TEST(ImageIo, PngRoundTrip) {
  GrayImage img;
  img.width = 37;
  img.height = 11;
  auto px = std::make_shared<std::vector<std::uint8_t>>(37 * 11);
  for (size_t i = 0; i < px->size(); ++i) (*px)[i] = static_cast<std::uint8_t>((i * 7) & 0xff);
  img.pixels = px;
  const auto dir = quadvio::test::scratchDir("png");
  const std::string path = (dir / "a.png").string();
  writePngGray(path, img);
  int w = 0, h = 0;
  std::string err;
  ASSERT_TRUE(readPngSize(path, &w, &h, &err)) << err;
  EXPECT_EQ(w, 37);
  EXPECT_EQ(h, 11);
  const GrayImage back = readPngGray(path);
  EXPECT_EQ(*back.pixels, *img.pixels);
}

TEST(ImageIo, BadFilesFailWithTheFileName) {
  const auto dir = quadvio::test::scratchDir("png_bad");
  quadvio::test::writeFile(dir / "fake.png",
                           "GIF89a this is not a png file, but it is long enough");
  int w, h;
  std::string err;
  EXPECT_FALSE(readPngSize((dir / "fake.png").string(), &w, &h, &err));
  EXPECT_NE(err.find("not a PNG"), std::string::npos);
  EXPECT_FALSE(readPngSize((dir / "none.png").string(), &w, &h, &err));
  try {
    readPngGray((dir / "fake.png").string());
    FAIL();
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("fake.png"), std::string::npos);
  }
  EXPECT_THROW(writePngGray((dir / "empty.png").string(), GrayImage{}), Error);
}

namespace {

std::vector<std::string> pngsIn(const std::string& dir) {
  std::vector<std::string> out;
  if (!std::filesystem::is_directory(dir)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".png") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

// The fast path (8-bit gray) gives libpng's pixels on every image of the real recording, and
// takes the fast path on all of them (EuRoC stores them uncompressed with Paeth/Average rows).
TEST(ImageIo, FastPathMatchesLibpngOnEurocImages) {
  const std::string dir = quadvio::test::microDataset() + "/mav0/cam0/data";
  QUADVIO_REQUIRE_DATA(dir);
  const auto files = pngsIn(dir);
  ASSERT_GT(files.size(), 50u);
  for (size_t i = 0; i < files.size(); i += 3) {
    const auto fast = readPngGrayFast(files[i]);
    ASSERT_TRUE(fast.has_value()) << files[i];
    const GrayImage ref = readPngGray(files[i]);  // libpng
    ASSERT_EQ(fast->width, ref.width);
    ASSERT_EQ(fast->height, ref.height);
    ASSERT_EQ(*fast->pixels, *ref.pixels) << files[i];
  }
}

// OpenCV's sample PNGs: zlib-compressed 8-bit gray ones go through the fast path (several IDAT
// chunks, all five filters); 1-bit, colour and gamma-tagged ones through libpng. Either way
// the reader gives libpng's pixels.
TEST(ImageIo, ReaderMatchesLibpngOnOpencvSamples) {
  const std::string dir = quadvio::test::opencvSamples();
  QUADVIO_REQUIRE_DATA(dir + "/aloeGT.png");
  int fast_count = 0, fallback_count = 0;
  PngGrayReader reader;
  for (const std::string& f : pngsIn(dir)) {
    const GrayImage ref = readPngGray(f);  // libpng
    const GrayImage img = reader.read(f);
    ASSERT_EQ(img.width, ref.width) << f;
    ASSERT_EQ(img.height, ref.height) << f;
    ASSERT_EQ(*img.pixels, *ref.pixels) << f;
    (readPngGrayFast(f) ? fast_count : fallback_count) += 1;
  }
  EXPECT_TRUE(readPngGrayFast(dir + "/aloeGT.png").has_value());
  EXPECT_TRUE(readPngGrayFast(dir + "/basketball1.png").has_value());
  EXPECT_FALSE(readPngGrayFast(dir + "/aloeL.png").has_value());  // colour: libpng
  EXPECT_GE(fast_count, 4);
  EXPECT_GE(fallback_count, 4);
}

// Our own writer's files (the sim's datasets): sRGB-tagged, zlib-compressed, libpng's adaptive
// filters, IDAT split every 8 KiB.
TEST(ImageIo, FastPathDecodesMultiChunkCompressedFiles) {
  GrayImage img;
  img.width = 301;
  img.height = 203;
  auto px = std::make_shared<std::vector<std::uint8_t>>(301 * 203);
  std::mt19937 rng(7);
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {  // smooth regions, edges and noise: every filter wins
      const int v = (y < 60)    ? (x + y)
                    : (y < 120) ? ((x / 13 + y / 7) % 2) * 200
                                : static_cast<int>(rng() % 256);
      (*px)[static_cast<size_t>(y) * 301 + static_cast<size_t>(x)] =
          static_cast<std::uint8_t>(v & 0xff);
    }
  }
  img.pixels = px;
  const auto dir = quadvio::test::scratchDir("png_multi");
  const std::string path = (dir / "m.png").string();
  writePngGray(path, img);
  const auto fast = readPngGrayFast(path);
  ASSERT_TRUE(fast.has_value());
  EXPECT_EQ(*fast->pixels, *img.pixels);
}

// Damage the fast path finds (CRC, truncation) goes to libpng, whose error names the file.
TEST(ImageIo, DamagedFilesFailThroughLibpngWithTheFileName) {
  GrayImage img;
  img.width = 64;
  img.height = 48;
  auto px = std::make_shared<std::vector<std::uint8_t>>(64 * 48, 90);
  for (size_t i = 0; i < px->size(); i += 5) (*px)[i] = 200;
  img.pixels = px;
  const auto dir = quadvio::test::scratchDir("png_damaged");
  const std::string good = (dir / "good.png").string();
  writePngGray(good, img);
  const std::string bytes = quadvio::test::readFile(good);
  ASSERT_TRUE(readPngGrayFast(good).has_value());
  std::string flipped = bytes;
  flipped[bytes.size() - 20] = static_cast<char>(flipped[bytes.size() - 20] ^ 0x40);  // in IDAT
  quadvio::test::writeFile(dir / "crc.png", flipped);
  quadvio::test::writeFile(dir / "short.png", bytes.substr(0, bytes.size() / 2));
  PngGrayReader reader;
  for (const char* name : {"crc.png", "short.png"}) {
    const std::string path = (dir / name).string();
    EXPECT_FALSE(readPngGrayFast(path).has_value()) << name;
    try {
      reader.read(path);
      ADD_FAILURE() << name << " decoded";
    } catch (const DatasetError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(readPngGrayFast((dir / "missing.png").string()).has_value());
}

// The two-row unfilter against the spec's formulas, one byte at a time, for every pair of filter
// types, odd and even row counts and widths down to one pixel.
TEST(ImageIo, UnfilterMatchesTheSpecsFormulas) {
  auto reference = [](const std::vector<unsigned char>& raw, size_t w, size_t h) {
    std::vector<unsigned char> out(w * h);
    for (size_t r = 0; r < h; ++r) {
      const int f = raw[r * (w + 1)];
      for (size_t x = 0; x < w; ++x) {
        const int a = x > 0 ? out[r * w + x - 1] : 0;
        const int b = r > 0 ? out[(r - 1) * w + x] : 0;
        const int c = (x > 0 && r > 0) ? out[(r - 1) * w + x - 1] : 0;
        const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
        const int paeth = (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
        const int pred = f == 0 ? 0 : f == 1 ? a : f == 2 ? b : f == 3 ? (a + b) / 2 : paeth;
        out[r * w + x] = static_cast<unsigned char>((raw[r * (w + 1) + 1 + x] + pred) & 0xff);
      }
    }
    return out;
  };
  std::mt19937 rng(11);
  // Heights around the 24- and 8-row wavefronts and the two-row tail; widths below, at and
  // above the 8-pixel transposes.
  for (size_t w : {1u, 2u, 3u, 7u, 8u, 9u, 17u, 752u}) {
    for (size_t h : {1u, 2u, 3u, 8u, 9u, 23u, 24u, 25u, 33u, 50u, 71u}) {
      for (const int filters : {0, 1, 2}) {  // pairs as below, random, all Paeth
        std::vector<unsigned char> raw(h * (w + 1));
        for (auto& v : raw) v = static_cast<unsigned char>(rng() % 256);
        for (size_t r = 0; r < h; ++r) {  // 50 rows: all 25 (even row, odd row) filter pairs
          const size_t k = r / 2;
          raw[r * (w + 1)] =
              static_cast<unsigned char>(filters == 2   ? 4
                                         : filters == 1 ? rng() % 5
                                                        : (r % 2 == 0 ? k / 5 % 5 : k % 5));
        }
        std::vector<unsigned char> out(w * h, 0);
        ASSERT_TRUE(unfilterPngGray8(raw.data(), w, h, out.data()));
        EXPECT_EQ(out, reference(raw, w, h)) << w << "x" << h << " filters " << filters;
      }
    }
  }
  std::vector<unsigned char> bad = {5, 1, 2};
  std::vector<unsigned char> out(2);
  EXPECT_FALSE(unfilterPngGray8(bad.data(), 2, 1, out.data()));
}
