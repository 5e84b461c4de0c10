#pragma once
// 8-bit grayscale textures with a mip pyramid, optionally with a colour (RGB) pyramid beside it,
// and the procedural patterns the simulated scene is painted with. Texel (i, j) covers surface
// coordinates [i, i+1) x [j, j+1) / texels_per_m, so its centre is at texel coordinate (i + 0.5, j
// + 0.5); columns run along the surface's u axis, rows along its v axis.
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace quadvio::sim {

struct TextureLevel {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> texels;  ///< row-major, width * height
  /// Colour textures only: row-major R G B interleaved, 3 * width * height (empty otherwise).
  std::vector<std::uint8_t> rgb;
};

class Texture {
 public:
  /// Builds the mip pyramid (2x2 box filter, odd sizes clamp) down to 1 x 1.
  /// Throws quadvio::Error if the size is not positive or does not match texels.size().
  Texture(int width, int height, std::vector<std::uint8_t> texels);
  /// A colour texture: `texels` the gray the gray cameras see, `rgb` (3 * width * height, R G B
  /// interleaved) what a colour camera sees; both get a mip pyramid (the same 2x2 box filter per
  /// channel). Throws quadvio::Error on a size mismatch.
  Texture(int width, int height, std::vector<std::uint8_t> texels, std::vector<std::uint8_t> rgb);

  int width() const { return levels_.front().width; }
  int height() const { return levels_.front().height; }
  int numLevels() const { return static_cast<int>(levels_.size()); }
  /// Row-major texels of mip level i (0 = full size).
  const TextureLevel& level(int i) const { return levels_.at(static_cast<size_t>(i)); }

  /// Bilinear sample of one level at level-0 texel coordinates (x, y); clamps to the edge.
  float sampleBilinear(int level, float x, float y) const;
  /// Mip-mapped sample: `lod` = log2 of the pixel footprint in level-0 texels (clamped to the
  /// pyramid). Blends the two nearest levels in the middle quarter of each octave and uses one
  /// level elsewhere ("brilinear"): continuous, at about half the cost of trilinear filtering.
  float sampleMipmapped(float x, float y, float lod) const;
  /// Whether the texture has colour texels (else the colour samples are the gray ones).
  bool hasColour() const { return has_colour_; }
  /// sampleBilinear / sampleMipmapped per channel into rgb[0..2] (a gray texture gives its gray
  /// three times); the same weights as the gray samples.
  void sampleBilinearRgb(int level, float x, float y, float* rgb) const;
  void sampleMipmappedRgb(float x, float y, float lod, float* rgb) const;

 private:
  struct LevelSampling {
    float scale;           ///< 256 / 2^level: level-0 texel coordinates to 1/256 texels
    float max_fx, max_fy;  ///< the last texel centre, in the same units
  };
  /// The four texels around (x, y) on one level and the weights between them, 1/256 texel.
  struct Footprint {
    int x0, x1, y0;  ///< columns x0, x1 (x1 = x0 at the right edge) and the upper row
    int ax, ay;      ///< weights of x1 and of the lower row, 0..255
    bool has_lower;  ///< the lower row is y0 + 1 (else y0 again: bottom edge)
  };
  Footprint footprint(int level, float x, float y) const;
  /// Bilinear blend of texels a, b (upper row) and c, d (lower row), as a float.
  static float blend(int a, int b, int c, int d, const Footprint& f) {
    const int top = (a << 8) + (b - a) * f.ax;
    const int bottom = (c << 8) + (d - c) * f.ax;
    return static_cast<float>((top << 8) + (bottom - top) * f.ay) * (1.0f / 65536.0f);
  }
  std::vector<TextureLevel> levels_;
  std::vector<LevelSampling> sampling_;  ///< per level, computed once (not per sample)
  float max_lod_ = 0.0f;
  bool has_colour_ = false;
};

// Inline: the renderer calls these once per pixel.
inline Texture::Footprint Texture::footprint(int level, float x, float y) const {
  const TextureLevel& l = levels_[static_cast<size_t>(level)];
  const LevelSampling& m = sampling_[static_cast<size_t>(level)];
  // Fixed point with 8 fractional bits (1/256 texel, far below what corner positions need):
  // integer weights are cheaper than float ones. Texel centres of level L sit at
  // (i + 0.5) * 2^L in level-0 units.
  const float fx = std::clamp(x * m.scale - 128.0f, 0.0f, m.max_fx);
  const float fy = std::clamp(y * m.scale - 128.0f, 0.0f, m.max_fy);
  const int X = static_cast<int>(fx);
  const int Y = static_cast<int>(fy);
  Footprint f;
  f.x0 = X >> 8;
  f.y0 = Y >> 8;
  f.ax = X & 255;
  f.ay = Y & 255;
  f.x1 = f.x0 + 1 < l.width ? f.x0 + 1 : f.x0;
  f.has_lower = f.y0 + 1 < l.height;
  return f;
}

inline float Texture::sampleBilinear(int level, float x, float y) const {
  const TextureLevel& l = levels_[static_cast<size_t>(level)];
  const Footprint f = footprint(level, x, y);
  const std::uint8_t* r0 = l.texels.data() + static_cast<size_t>(f.y0) * l.width;
  const std::uint8_t* r1 = r0 + (f.has_lower ? static_cast<size_t>(l.width) : 0);
  return blend(r0[f.x0], r0[f.x1], r1[f.x0], r1[f.x1], f);
}

inline float Texture::sampleMipmapped(float x, float y, float lod) const {
  lod = std::clamp(lod, 0.0f, max_lod_);
  const int l0 = static_cast<int>(lod);
  const float a = std::clamp(4.0f * (lod - static_cast<float>(l0)) - 1.5f, 0.0f, 1.0f);
  if (a <= 0.0f || l0 + 1 >= numLevels()) {
    return sampleBilinear(l0, x, y);
  }
  if (a >= 1.0f) {
    return sampleBilinear(l0 + 1, x, y);  // the upper level alone: no need to sample both
  }
  const float v0 = sampleBilinear(l0, x, y);
  const float v1 = sampleBilinear(l0 + 1, x, y);
  return v0 + a * (v1 - v0);
}

inline void Texture::sampleBilinearRgb(int level, float x, float y, float* rgb) const {
  const TextureLevel& l = levels_[static_cast<size_t>(level)];
  if (!has_colour_) {
    rgb[0] = rgb[1] = rgb[2] = sampleBilinear(level, x, y);
    return;
  }
  const Footprint f = footprint(level, x, y);
  const std::uint8_t* r0 = l.rgb.data() + 3 * static_cast<size_t>(f.y0) * l.width;
  const std::uint8_t* r1 = r0 + (f.has_lower ? 3 * static_cast<size_t>(l.width) : 0);
  for (int c = 0; c < 3; ++c) {
    const int a0 = 3 * f.x0 + c, a1 = 3 * f.x1 + c;
    rgb[c] = blend(r0[a0], r0[a1], r1[a0], r1[a1], f);
  }
}

inline void Texture::sampleMipmappedRgb(float x, float y, float lod, float* rgb) const {
  lod = std::clamp(lod, 0.0f, max_lod_);
  const int l0 = static_cast<int>(lod);
  const float a = std::clamp(4.0f * (lod - static_cast<float>(l0)) - 1.5f, 0.0f, 1.0f);
  if (a <= 0.0f || l0 + 1 >= numLevels()) {
    sampleBilinearRgb(l0, x, y, rgb);
    return;
  }
  if (a >= 1.0f) {
    sampleBilinearRgb(l0 + 1, x, y, rgb);
    return;
  }
  float v1[3];
  sampleBilinearRgb(l0, x, y, rgb);
  sampleBilinearRgb(l0 + 1, x, y, v1);
  for (int c = 0; c < 3; ++c) rgb[c] += a * (v1[c] - rgb[c]);
}

/// A texture and how it lies on a rectangular surface of size_u_m x size_v_m, with the pattern's
/// strong corners (surface coordinates in metres) that become the scene's landmarks.
struct TexturedSurface {
  std::shared_ptr<const Texture> texture;
  double texels_per_m = 0.0;
  double size_u_m = 0.0;
  double size_v_m = 0.0;
  std::vector<Eigen::Vector2d> corners_m;
};

/// Random gray mosaic: square cells of cell_m, some split into 2 x 2 sub-cells, each cell a
/// uniform random gray level. Corners are the sub-cell grid vertices (not on the border) whose
/// four neighbouring cells differ both across u and across v by at least min_contrast gray levels
/// (sum of the two absolute differences), i.e. L-, T- and X-junctions but not straight edges.
struct MosaicOptions {
  double cell_m = 0.2;
  double subdivide_probability = 0.35;
  int min_contrast = 60;
};
TexturedSurface makeMosaic(double size_u_m, double size_v_m, double texels_per_m,
                           const MosaicOptions& options, std::mt19937& rng);

/// Chessboard of squares_u x squares_v squares of square_m with a light margin of margin_m around
/// it; the square at (0, 0) is dark. Corners: the (squares_u - 1) x (squares_v - 1) inner corners,
/// ordered row by row (v outer, u inner).
TexturedSurface makeChessboard(int squares_u, int squares_v, double square_m, double margin_m,
                               double texels_per_m, std::uint8_t dark = 30,
                               std::uint8_t light = 225);

/// The book's landing pad (§6.1.2): four dark circles of different radii on a light rectangle.
/// Circle centres and radii are in surface metres; the texture is 4 x 4 supersampled so the
/// circles' edges are anti-aliased. Corners: the rectangle's four corners.
struct LandingPadPattern {
  double size_u_m = 0.8;
  double size_v_m = 0.6;
  std::vector<Eigen::Vector2d> circle_centres_m;
  std::vector<double> circle_radii_m;
};
/// The default pattern: circles at the corners of a 0.5 x 0.34 m rectangle centred on the pad,
/// radii 0.05 (u-, v+), 0.06 (u+, v+), 0.07 (u-, v-), 0.08 m (u+, v-): the book's order, smallest
/// upper-left to largest lower-right when v points up.
LandingPadPattern defaultLandingPad();
TexturedSurface makeLandingPad(const LandingPadPattern& pad, double texels_per_m);

/// The book's road model (§6.3.2, Fig. 6.14) along the surface's v axis: road of width_m with red
/// borders of border_m and a blue central barrier of barrier_m: a colour texture whose gray is the
/// luminance (0.299 R + 0.587 G + 0.114 B) of its colours. Optionally a dark patch across the
/// road (shadow, oil: the bad-input case of the road detector) from dark_patch_v_m[0] to [1]
/// along v, of dark_patch_rgb, over the whole width, borders included. The road's surface carries
/// a gray grain (square cells of grain_cell_m, each road_rgb plus a uniform offset in
/// [-grain_amplitude, grain_amplitude] on all three channels, deterministic in grain_seed): the
/// texture the optical flow tracks on the road zone (§6.3.3.3); it stays gray, so the colour
/// segmentation ignores it. Corners: none.
struct RoadPattern {
  double width_m = 1.6;    ///< W, between the outer edges of the red borders
  double length_m = 5.0;   ///< along v
  double border_m = 0.08;  ///< K_r
  double barrier_m = 0.1;  ///< K_b
  Eigen::Vector3i road_rgb = Eigen::Vector3i(200, 200, 200);
  Eigen::Vector3i border_rgb = Eigen::Vector3i(200, 20, 20);
  Eigen::Vector3i barrier_rgb = Eigen::Vector3i(20, 40, 200);
  double grain_cell_m = 0.04;
  int grain_amplitude = 40;  ///< gray levels (0: a uniform road)
  std::uint32_t grain_seed = 6301;
  bool dark_patch = false;
  Eigen::Vector2d dark_patch_v_m = Eigen::Vector2d(0.0, 0.0);  ///< [start, end) along v
  Eigen::Vector3i dark_patch_rgb = Eigen::Vector3i(25, 25, 25);
};
TexturedSurface makeRoad(const RoadPattern& road, double texels_per_m);

/// A photograph (any format OpenCV reads, converted to gray) stretched over width_m; the height
/// follows the aspect ratio. The image's top row lies at v = size_v_m, so the photograph reads
/// upright on a surface whose u points right and v up as seen from its visible side. Corners: up to
/// max_corners Shi-Tomasi corners of the photograph refined with cornerSubPix. Throws
/// quadvio::Error if the file cannot be read.
TexturedSurface makePhotograph(const std::string& path, double width_m, int max_corners = 200);

}  // namespace quadvio::sim
