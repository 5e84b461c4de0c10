// Regression tests for what fuzzing the readers found (tests/fuzz,
// docs/results/reliability_fuzz.md): each feeds the input that crashed or hit undefined behaviour
// and expects the clear error that replaced it.
#include <gtest/gtest.h>

#include <cstring>

#include <filesystem>
#include <string>

#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/image_io.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using quadvio::test::scratchDir;
using quadvio::test::writeFile;

namespace quadvio {
namespace {

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// Writes `bytes` as a PNG file: the fast path declines it, libpng's reader and the streaming
// reader both fail on it (the differential agreement the PNG fuzz target checks).
void expectEveryDecoderRejects(const unsigned char* bytes, size_t n, const std::string& name) {
  const fs::path p = scratchDir("png") / name;
  writeFile(p, std::string(reinterpret_cast<const char*>(bytes), n));
  EXPECT_FALSE(readPngGrayFast(p.string()).has_value());
  EXPECT_THROW(readPngGray(p.string()), DatasetError);
  PngGrayReader reader;
  EXPECT_THROW(reader.read(p.string()), DatasetError);
}

// fuzz_png: a 50-byte file whose IHDR claims 65536 x 32257 pixels made readPngGray allocate its
// 2 GB output buffer (out of memory under the fuzzer, std::bad_alloc or the OOM killer elsewhere).
TEST(FuzzRegression, PngHeaderClaimingMorePixelsThanTheFileCanHoldIsAnError) {
  const unsigned char bytes[] = {0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00,
                                 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52, 0x00, 0x01, 0x00, 0x00,
                                 0x00, 0x00, 0x7e, 0x01, 0x08, 0x00, 0x00, 0x00, 0x00, 0xf2,
                                 0x4e, 0x17, 0x72, 0x00, 0x3d, 0x00, 0x0a, 0x49, 0x44, 0x41,
                                 0x54, 0x78, 0xda, 0x63, 0x68, 0x00, 0x00, 0x00, 0x60, 0x82};
  // As found, its IDAT also claims more bytes than the file has, which the chunk check (below)
  // reports first; with the IDAT's length made to fit (5 bytes and the CRC), the pixel bound.
  const auto readError = [](const unsigned char* b, size_t n, const std::string& name) {
    const fs::path p = scratchDir("png") / name;
    writeFile(p, std::string(reinterpret_cast<const char*>(b), n));
    EXPECT_FALSE(readPngGrayFast(p.string()).has_value());
    PngGrayReader reader;
    EXPECT_THROW(reader.read(p.string()), DatasetError);
    try {
      readPngGray(p.string());
    } catch (const DatasetError& e) {
      EXPECT_TRUE(contains(e.what(), name)) << e.what();
      return std::string(e.what());
    }
    ADD_FAILURE() << "expected a DatasetError";
    return std::string();
  };
  EXPECT_TRUE(contains(readError(bytes, sizeof(bytes), "bomb.png"),
                       "damaged PNG: chunk 'IDAT' at byte 33 declares 3997706 bytes"));
  unsigned char fitting[sizeof(bytes)];
  std::memcpy(fitting, bytes, sizeof(bytes));
  const unsigned char idat_len[4] = {0x00, 0x00, 0x00, 0x05};
  std::memcpy(fitting + 33, idat_len, 4);
  EXPECT_TRUE(contains(readError(fitting, sizeof(fitting), "bomb_fitting.png"),
                       "implausible PNG size 65536x32257 for a file of 50 bytes"));
}

// fuzz_png (session 9): an 82-byte file whose second tEXt chunk declares 0x77000003 bytes made
// libpng allocate 2 GB before it found the file too short (out of memory under the fuzzer). A
// chunk longer than what is left of the file is now an error before libpng sees the file.
TEST(FuzzRegression, PngChunkLongerThanTheFileIsAnErrorBeforeLibpngAllocatesIt) {
  const unsigned char bytes[] = {
      0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48,
      0x44, 0x52, 0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00, 0x04, 0x08, 0x00, 0x00, 0x00,
      0x00, 0x88, 0x6f, 0x11, 0x9f, 0x00, 0x00, 0x00, 0x0a, 0x74, 0x45, 0x58, 0x74, 0x78,
      0xda, 0x63, 0x90, 0xd1, 0xd3, 0xde, 0x11, 0x36, 0x97, 0xde, 0xff, 0xff, 0xff, 0x77,
      0x00, 0x00, 0x03, 0x74, 0x45, 0x58, 0x74, 0x61, 0x00, 0x62, 0xdc, 0x49, 0xa2, 0x3b,
      0x00, 0x44, 0x41, 0xff, 0xff, 0x43, 0x00, 0xd0, 0x60, 0x42, 0x60, 0x82};
  expectEveryDecoderRejects(bytes, sizeof(bytes), "long_text.png");
  const fs::path p = scratchDir("png_message") / "long_text.png";
  writeFile(p, std::string(reinterpret_cast<const char*>(bytes), sizeof(bytes)));
  try {
    readPngGray(p.string());
  } catch (const DatasetError& e) {
    EXPECT_TRUE(contains(e.what(),
                         "long_text.png: damaged PNG: chunk 'tEXt' at byte 55 declares "
                         "1996488707 bytes, the file has 19 left"))
        << e.what();
  }
}

// The same bound on the fast path: a valid gray 8-bit chunk sequence whose IDAT is far too short
// for the claimed 100000 x 100000 pixels is declined before anything of that size is allocated.
TEST(FuzzRegression, PngFastPathDeclinesImpossibleExpansion) {
  const fs::path dir = scratchDir("png");
  GrayImage small;
  small.width = 3;
  small.height = 2;
  small.pixels = std::make_shared<std::vector<std::uint8_t>>(6, 7);
  const fs::path p = dir / "small.png";
  writePngGray(p.string(), small);
  std::string file = quadvio::test::readFile(p);
  ASSERT_TRUE(readPngGrayFast(p.string()).has_value());
  // Rewrite IHDR's size to 100000 x 100000 and its CRC (bytes 16..23, CRC at 29..32).
  const unsigned char size[8] = {0x00, 0x01, 0x86, 0xa0, 0x00, 0x01, 0x86, 0xa0};
  file.replace(16, 8, reinterpret_cast<const char*>(size), 8);
  std::uint32_t c = 0xffffffffu;  // CRC-32 of "IHDR" + data (PNG spec, annex D)
  for (size_t i = 12; i < 29; ++i) {
    c ^= static_cast<unsigned char>(file[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  c ^= 0xffffffffu;
  for (int k = 0; k < 4; ++k)
    file[29 + static_cast<size_t>(k)] = static_cast<char>(c >> (24 - 8 * k));
  writeFile(p, file);
  EXPECT_FALSE(readPngGrayFast(p.string()).has_value());
  EXPECT_THROW(readPngGray(p.string()), DatasetError);
}

// fuzz_png (differential): an IDAT stream split around another chunk (IDAT, tEXt, IDAT) was
// joined and decoded by the fast path, while libpng stops at the tEXt ("Not enough image data").
// The fast path now leaves such a file to libpng: both fail.
TEST(FuzzRegression, PngFastPathAndLibpngAgreeOnNonConsecutiveIdat) {
  const unsigned char bytes[] = {
      0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48,
      0x44, 0x52, 0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00, 0x04, 0x08, 0x00, 0x00, 0x00,
      0x00, 0x88, 0x6f, 0x11, 0x9f, 0x00, 0x00, 0x00, 0x0a, 0x49, 0x44, 0x41, 0x54, 0x78,
      0xda, 0x63, 0x90, 0xd1, 0xd3, 0xde, 0x11, 0x36, 0x97, 0xde, 0xf5, 0x5a, 0xa1, 0x00,
      0x00, 0x00, 0x03, 0x74, 0x45, 0x58, 0x74, 0x61, 0x00, 0x62, 0xdc, 0x49, 0xa2, 0x3b,
      0x00, 0x00, 0x00, 0x1b, 0x49, 0x44, 0x41, 0x54, 0xb1, 0x21, 0x47, 0x28, 0xf0, 0xce,
      0x49, 0xa6, 0x7d, 0x8f, 0x3b, 0x85, 0xf8, 0x76, 0x31, 0xbf, 0x5b, 0x7c, 0xe8, 0x46,
      0x48, 0x14, 0x00, 0x95, 0x61, 0x0b, 0xf8, 0x19, 0xb7, 0x9a, 0x0f, 0x00, 0x00, 0x00,
      0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
  expectEveryDecoderRejects(bytes, sizeof(bytes), "split.png");
}

// fuzz_png (differential): a 5x3 gray image with an ancillary chunk named "sRG[" (not four
// letters) decoded on the fast path; libpng rejects the chunk type. Now both fail.
TEST(FuzzRegression, PngFastPathAndLibpngAgreeOnInvalidChunkName) {
  const unsigned char bytes[] = {
      0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48,
      0x44, 0x52, 0x00, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00, 0x03, 0x08, 0x00, 0x00, 0x00,
      0x00, 0x7e, 0x5d, 0x9a, 0x24, 0x00, 0x00, 0x00, 0x01, 0x73, 0x52, 0x47, 0x5b, 0x00,
      0x35, 0xce, 0xb5, 0xf1, 0x00, 0x00, 0x00, 0x1b, 0x49, 0x44, 0x41, 0x54, 0x78, 0xda,
      0x63, 0x78, 0x72, 0xab, 0xe0, 0x59, 0x11, 0x23, 0xff, 0xa9, 0x25, 0xb7, 0xe4, 0x98,
      0x66, 0x38, 0xe4, 0x48, 0xcc, 0x01, 0x00, 0x51, 0xd3, 0x07, 0xf7, 0xf7, 0x1a, 0xcb,
      0xaf, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
  expectEveryDecoderRejects(bytes, sizeof(bytes), "name.png");
}

// fuzz_config: a list or mapping used as a key ("? [a, b]\n: 1") escaped keys() and
// requireOnlyKeys() as yaml-cpp's TypedBadConversion, which no caller catches.
TEST(FuzzRegression, ConfigKeyThatIsAListIsAConfigError) {
  for (const std::string text : {"? [a, b]\n: 1\n", "x: 1\n{a: 1}: 2\n", "s:\n  ? [c]\n  : 3\n"}) {
    const ConfigNode root = ConfigNode::fromString(text, "keys.yaml");
    const ConfigNode node = root.has("s") ? root.child("s") : root;
    try {
      node.keys();
      FAIL() << "expected a ConfigError for " << text;
    } catch (const ConfigError& e) {
      EXPECT_TRUE(contains(e.what(), "keys.yaml:")) << e.what();
      EXPECT_TRUE(contains(e.what(), "expected a plain name")) << e.what();
    }
    EXPECT_THROW(node.requireOnlyKeys({"x"}), ConfigError) << text;
  }
  // A null key still reads as "null", as before.
  EXPECT_EQ(ConfigNode::fromString("~: 1\n", "null.yaml").keys(), std::vector<std::string>{"null"});
}

// fuzz_asl: resolution [1e10, 480] in a camera sensor.yaml was converted to int (undefined).
TEST(FuzzRegression, AslCameraResolutionOutOfIntRangeIsAConfigError) {
  const fs::path dir = scratchDir("asl");
  for (const std::string res : {"[1e10, 480]", "[752, -1e300]", "[752.5, 480]", "[0, 480]"}) {
    writeFile(dir / "sensor.yaml",
              "T_BS:\n  cols: 4\n  rows: 4\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, "
              "1]\nrate_hz: 20\nresolution: " +
                  res +
                  "\ncamera_model: pinhole\nintrinsics: [458, 457, 367, 248]\n"
                  "distortion_model: radial-tangential\ndistortion_coefficients: [0, 0, 0, 0]\n");
    try {
      readAslCameraYaml((dir / "sensor.yaml").string());
      FAIL() << "expected a ConfigError for " << res;
    } catch (const ConfigError& e) {
      EXPECT_TRUE(contains(e.what(), "sensor.yaml:6: key 'resolution'")) << e.what();
    }
  }
}

// fuzz_asl: IMU times -9e18 then 9e18 ns overflowed the interval (gap) computation.
TEST(FuzzRegression, AslTimestampStepBeyondInt64IsADatasetError) {
  const fs::path mav0 = scratchDir("asl") / "mav0";
  fs::create_directories(mav0 / "imu0");
  writeFile(mav0 / "imu0" / "data.csv",
            "#t,wx,wy,wz,ax,ay,az\n-9000000000000000000,0,0,0,0,0,9.8\n"
            "9000000000000000000,0,0,0,0,0,9.8\n");
  try {
    AslDataset::open(mav0.string());
    FAIL() << "expected a DatasetError";
  } catch (const DatasetError& e) {
    EXPECT_TRUE(contains(e.what(), "imu0/data.csv:3:")) << e.what();
    EXPECT_TRUE(contains(e.what(), "more than 2^63 ns after the previous row's (line 2)"))
        << e.what();
  }
}

// The stereo pairing subtracted a cam0 time from a cam1 time: -9e18 against 9e18 overflowed.
// Now the two frames are simply unmatched.
TEST(FuzzRegression, AslStereoTimesFarApartAreUnmatchedNotOverflowed) {
  const fs::path mav0 = scratchDir("asl") / "mav0";
  GrayImage img;
  img.width = 4;
  img.height = 3;
  img.pixels = std::make_shared<std::vector<std::uint8_t>>(12, 100);
  for (const std::string cam : {"cam0", "cam1"}) {
    fs::create_directories(mav0 / cam / "data");
    writePngGray((mav0 / cam / "data" / "a.png").string(), img);
  }
  writeFile(mav0 / "cam0" / "data.csv", "#t,filename\n-9000000000000000000,a.png\n");
  writeFile(mav0 / "cam1" / "data.csv", "#t,filename\n9000000000000000000,a.png\n");
  const AslDataset ds = AslDataset::open(mav0.string());
  EXPECT_TRUE(ds.stereoPairs().empty());
  EXPECT_EQ(ds.report().frames_unmatched, 2);
}

}  // namespace
}  // namespace quadvio
