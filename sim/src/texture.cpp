#include "quadvio/sim/texture.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "quadvio/core/error.hpp"

namespace quadvio::sim {

namespace {

int texelCount(double size_m, double texels_per_m, const char* what) {
  if (!(size_m > 0.0) || !(texels_per_m > 0.0)) {
    throw Error(std::string("texture: ") + what + " and texels_per_m must be positive");
  }
  const double n = std::round(size_m * texels_per_m);
  if (n < 1.0 || n > 65536.0) {
    throw Error(std::string("texture: ") + what + " gives " + std::to_string(n) +
                " texels, outside [1, 65536]");
  }
  return static_cast<int>(n);
}

std::uint8_t toByte(double v) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

double luminance(const Eigen::Vector3i& rgb) {
  return 0.299 * rgb.x() + 0.587 * rgb.y() + 0.114 * rgb.z();
}

}  // namespace

namespace {

/// One mip level from the previous: 2x2 box filter per channel, odd sizes clamp.
std::vector<std::uint8_t> downsample(const std::vector<std::uint8_t>& src, int sw, int sh, int dw,
                                     int dh, int channels) {
  std::vector<std::uint8_t> dst(static_cast<size_t>(dw) * dh * channels);
  for (int y = 0; y < dh; ++y) {
    const size_t y0 = static_cast<size_t>(std::min(2 * y, sh - 1)) * sw;
    const size_t y1 = static_cast<size_t>(std::min(2 * y + 1, sh - 1)) * sw;
    for (int x = 0; x < dw; ++x) {
      const size_t x0 = static_cast<size_t>(std::min(2 * x, sw - 1));
      const size_t x1 = static_cast<size_t>(std::min(2 * x + 1, sw - 1));
      for (int c = 0; c < channels; ++c) {
        const int sum = src[(y0 + x0) * channels + c] + src[(y0 + x1) * channels + c] +
                        src[(y1 + x0) * channels + c] + src[(y1 + x1) * channels + c];
        dst[(static_cast<size_t>(y) * dw + x) * channels + c] =
            static_cast<std::uint8_t>((sum + 2) / 4);
      }
    }
  }
  return dst;
}

}  // namespace

Texture::Texture(int width, int height, std::vector<std::uint8_t> texels)
    : Texture(width, height, std::move(texels), {}) {}

Texture::Texture(int width, int height, std::vector<std::uint8_t> texels,
                 std::vector<std::uint8_t> rgb) {
  if (width <= 0 || height <= 0) {
    throw Error("Texture: size must be positive, got " + std::to_string(width) + " x " +
                std::to_string(height));
  }
  if (texels.size() != static_cast<size_t>(width) * static_cast<size_t>(height)) {
    throw Error("Texture: " + std::to_string(texels.size()) + " texels for a " +
                std::to_string(width) + " x " + std::to_string(height) + " texture");
  }
  has_colour_ = !rgb.empty();
  if (has_colour_ && rgb.size() != 3 * texels.size()) {
    throw Error("Texture: " + std::to_string(rgb.size()) + " colour bytes for a " +
                std::to_string(width) + " x " + std::to_string(height) + " texture (3 per texel)");
  }
  levels_.push_back(TextureLevel{width, height, std::move(texels), std::move(rgb)});
  while (levels_.back().width > 1 || levels_.back().height > 1) {
    const TextureLevel& src = levels_.back();
    TextureLevel dst;
    dst.width = (src.width + 1) / 2;
    dst.height = (src.height + 1) / 2;
    dst.texels = downsample(src.texels, src.width, src.height, dst.width, dst.height, 1);
    if (has_colour_) {
      dst.rgb = downsample(src.rgb, src.width, src.height, dst.width, dst.height, 3);
    }
    levels_.push_back(std::move(dst));
  }
  for (size_t i = 0; i < levels_.size(); ++i) {
    const TextureLevel& l = levels_[i];
    sampling_.push_back({256.0f / static_cast<float>(1 << i),
                         256.0f * static_cast<float>(l.width - 1),
                         256.0f * static_cast<float>(l.height - 1)});
  }
  max_lod_ = static_cast<float>(levels_.size() - 1);
}

TexturedSurface makeMosaic(double size_u_m, double size_v_m, double texels_per_m,
                           const MosaicOptions& options, std::mt19937& rng) {
  const int w = texelCount(size_u_m, texels_per_m, "mosaic width");
  const int h = texelCount(size_v_m, texels_per_m, "mosaic height");
  const double sub_m = 0.5 * options.cell_m;
  if (!(options.cell_m > 0.0) || sub_m * texels_per_m < 1.0) {
    throw Error("makeMosaic: cell_m must be positive and at least two texels wide");
  }
  // Sub-cell grid covering the surface; the last row/column may be cut by the border.
  const int nu = static_cast<int>(std::ceil(size_u_m / sub_m - 1e-9));
  const int nv = static_cast<int>(std::ceil(size_v_m / sub_m - 1e-9));
  std::vector<int> value(static_cast<size_t>(nu) * nv, 0);
  std::uniform_int_distribution<int> gray(15, 240);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int cv = 0; cv < (nv + 1) / 2; ++cv) {
    for (int cu = 0; cu < (nu + 1) / 2; ++cu) {
      const bool split = unit(rng) < options.subdivide_probability;
      const int whole = gray(rng);
      for (int k = 0; k < 4; ++k) {
        const int iu = 2 * cu + (k & 1);
        const int iv = 2 * cv + (k >> 1);
        const int g = split ? gray(rng) : whole;
        if (iu < nu && iv < nv) {
          value[static_cast<size_t>(iv) * nu + iu] = g;
        }
      }
    }
  }
  std::vector<std::uint8_t> texels(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    const int iv = std::min(static_cast<int>(((y + 0.5) / texels_per_m) / sub_m), nv - 1);
    for (int x = 0; x < w; ++x) {
      const int iu = std::min(static_cast<int>(((x + 0.5) / texels_per_m) / sub_m), nu - 1);
      texels[static_cast<size_t>(y) * w + x] =
          static_cast<std::uint8_t>(value[static_cast<size_t>(iv) * nu + iu]);
    }
  }
  TexturedSurface out;
  out.texture = std::make_shared<Texture>(w, h, std::move(texels));
  out.texels_per_m = texels_per_m;
  out.size_u_m = size_u_m;
  out.size_v_m = size_v_m;
  // Interior vertices only, at least one sub-cell from the border (cut cells are thinner).
  for (int iv = 1; iv + 1 < nv; ++iv) {
    for (int iu = 1; iu + 1 < nu; ++iu) {
      const int a = value[static_cast<size_t>(iv - 1) * nu + iu - 1];
      const int b = value[static_cast<size_t>(iv - 1) * nu + iu];
      const int c = value[static_cast<size_t>(iv) * nu + iu - 1];
      const int d = value[static_cast<size_t>(iv) * nu + iu];
      const int across_u = std::abs(a - b) + std::abs(c - d);
      const int across_v = std::abs(a - c) + std::abs(b - d);
      // Vertex positions snap to texel boundaries, as the texture itself does.
      const double s = std::round(iu * sub_m * texels_per_m) / texels_per_m;
      const double t = std::round(iv * sub_m * texels_per_m) / texels_per_m;
      if (std::min(across_u, across_v) >= options.min_contrast && s < size_u_m - sub_m &&
          t < size_v_m - sub_m) {
        out.corners_m.emplace_back(s, t);
      }
    }
  }
  return out;
}

TexturedSurface makeChessboard(int squares_u, int squares_v, double square_m, double margin_m,
                               double texels_per_m, std::uint8_t dark, std::uint8_t light) {
  if (squares_u < 2 || squares_v < 2 || !(square_m > 0.0) || margin_m < 0.0) {
    throw Error("makeChessboard: need at least 2 x 2 squares, positive square size, margin >= 0");
  }
  const double size_u = squares_u * square_m + 2.0 * margin_m;
  const double size_v = squares_v * square_m + 2.0 * margin_m;
  const int w = texelCount(size_u, texels_per_m, "chessboard width");
  const int h = texelCount(size_v, texels_per_m, "chessboard height");
  std::vector<std::uint8_t> texels(static_cast<size_t>(w) * h, light);
  for (int y = 0; y < h; ++y) {
    const double t = (y + 0.5) / texels_per_m - margin_m;
    for (int x = 0; x < w; ++x) {
      const double s = (x + 0.5) / texels_per_m - margin_m;
      if (s < 0.0 || t < 0.0 || s >= squares_u * square_m || t >= squares_v * square_m) {
        continue;
      }
      const int iu = static_cast<int>(s / square_m);
      const int iv = static_cast<int>(t / square_m);
      if ((iu + iv) % 2 == 0) {
        texels[static_cast<size_t>(y) * w + x] = dark;
      }
    }
  }
  TexturedSurface out;
  out.texture = std::make_shared<Texture>(w, h, std::move(texels));
  out.texels_per_m = texels_per_m;
  out.size_u_m = size_u;
  out.size_v_m = size_v;
  for (int iv = 1; iv < squares_v; ++iv) {
    for (int iu = 1; iu < squares_u; ++iu) {
      out.corners_m.emplace_back(margin_m + iu * square_m, margin_m + iv * square_m);
    }
  }
  return out;
}

LandingPadPattern defaultLandingPad() {
  LandingPadPattern pad;
  const double cu = 0.5 * pad.size_u_m;
  const double cv = 0.5 * pad.size_v_m;
  pad.circle_centres_m = {{cu - 0.25, cv + 0.17},
                          {cu + 0.25, cv + 0.17},
                          {cu - 0.25, cv - 0.17},
                          {cu + 0.25, cv - 0.17}};
  pad.circle_radii_m = {0.05, 0.06, 0.07, 0.08};
  return pad;
}

TexturedSurface makeLandingPad(const LandingPadPattern& pad, double texels_per_m) {
  if (pad.circle_centres_m.size() != pad.circle_radii_m.size()) {
    throw Error("makeLandingPad: as many circle radii as centres needed");
  }
  const int w = texelCount(pad.size_u_m, texels_per_m, "landing pad width");
  const int h = texelCount(pad.size_v_m, texels_per_m, "landing pad height");
  constexpr int kSuper = 4;
  constexpr double kLight = 240.0;
  constexpr double kDark = 15.0;
  std::vector<std::uint8_t> texels(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      int dark = 0;
      for (int sy = 0; sy < kSuper; ++sy) {
        for (int sx = 0; sx < kSuper; ++sx) {
          const Eigen::Vector2d p((x + (sx + 0.5) / kSuper) / texels_per_m,
                                  (y + (sy + 0.5) / kSuper) / texels_per_m);
          for (size_t i = 0; i < pad.circle_centres_m.size(); ++i) {
            if ((p - pad.circle_centres_m[i]).norm() <= pad.circle_radii_m[i]) {
              ++dark;
              break;
            }
          }
        }
      }
      const double a = static_cast<double>(dark) / (kSuper * kSuper);
      texels[static_cast<size_t>(y) * w + x] = toByte(kLight + a * (kDark - kLight));
    }
  }
  TexturedSurface out;
  out.texture = std::make_shared<Texture>(w, h, std::move(texels));
  out.texels_per_m = texels_per_m;
  out.size_u_m = pad.size_u_m;
  out.size_v_m = pad.size_v_m;
  out.corners_m = {
      {0.0, 0.0}, {pad.size_u_m, 0.0}, {0.0, pad.size_v_m}, {pad.size_u_m, pad.size_v_m}};
  return out;
}

TexturedSurface makeRoad(const RoadPattern& road, double texels_per_m) {
  if (!(road.width_m > 2.0 * road.border_m + road.barrier_m) || road.border_m <= 0.0 ||
      road.barrier_m <= 0.0) {
    throw Error("makeRoad: width_m must exceed two borders plus the barrier, all positive");
  }
  if (road.dark_patch && !(road.dark_patch_v_m[1] > road.dark_patch_v_m[0])) {
    throw Error("makeRoad: the dark patch must end after it starts");
  }
  const int w = texelCount(road.width_m, texels_per_m, "road width");
  const int h = texelCount(road.length_m, texels_per_m, "road length");
  std::vector<Eigen::Vector3i> row(static_cast<size_t>(w));
  const double half = 0.5 * road.width_m;
  for (int x = 0; x < w; ++x) {
    const double s = (x + 0.5) / texels_per_m;
    Eigen::Vector3i c = road.road_rgb;
    if (s < road.border_m || s > road.width_m - road.border_m) {
      c = road.border_rgb;
    } else if (std::abs(s - half) < 0.5 * road.barrier_m) {
      c = road.barrier_rgb;
    }
    row[static_cast<size_t>(x)] = c;
  }
  if (road.grain_amplitude < 0 || !(road.grain_cell_m > 0.0)) {
    throw Error("makeRoad: grain_amplitude must be >= 0 and grain_cell_m positive");
  }
  const int gu = static_cast<int>(std::ceil(road.width_m / road.grain_cell_m)) + 1;
  const int gv = static_cast<int>(std::ceil(road.length_m / road.grain_cell_m)) + 1;
  std::vector<int> grain(static_cast<size_t>(gu) * gv, 0);
  std::mt19937 rng(road.grain_seed);
  std::uniform_int_distribution<int> offset(-road.grain_amplitude, road.grain_amplitude);
  for (int& g : grain) g = offset(rng);
  std::vector<std::uint8_t> texels;
  std::vector<std::uint8_t> rgb;
  texels.reserve(static_cast<size_t>(w) * h);
  rgb.reserve(3 * static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    const double t = (y + 0.5) / texels_per_m;
    const bool dark = road.dark_patch && t >= road.dark_patch_v_m[0] && t < road.dark_patch_v_m[1];
    const int iv = std::min(static_cast<int>(t / road.grain_cell_m), gv - 1);
    for (int x = 0; x < w; ++x) {
      Eigen::Vector3i c = dark ? road.dark_patch_rgb : row[static_cast<size_t>(x)];
      if (!dark && c == road.road_rgb) {
        const int iu =
            std::min(static_cast<int>(((x + 0.5) / texels_per_m) / road.grain_cell_m), gu - 1);
        c += Eigen::Vector3i::Constant(grain[static_cast<size_t>(iv) * gu + iu]);
      }
      texels.push_back(toByte(luminance(c)));
      for (int k = 0; k < 3; ++k) rgb.push_back(toByte(c[k]));
    }
  }
  TexturedSurface out;
  out.texture = std::make_shared<Texture>(w, h, std::move(texels), std::move(rgb));
  out.texels_per_m = texels_per_m;
  out.size_u_m = road.width_m;
  out.size_v_m = road.length_m;
  return out;
}

TexturedSurface makePhotograph(const std::string& path, double width_m, int max_corners) {
  cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) {
    throw Error("makePhotograph: cannot read image '" + path + "'");
  }
  if (!(width_m > 0.0)) {
    throw Error("makePhotograph: width_m must be positive");
  }
  cv::Mat flipped;
  cv::flip(img, flipped, 0);  // top row at v = size_v (see the header)
  TexturedSurface out;
  out.texels_per_m = img.cols / width_m;
  out.size_u_m = width_m;
  out.size_v_m = img.rows / out.texels_per_m;
  if (max_corners > 0) {
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(flipped, corners, max_corners, 0.05, 8.0);
    if (!corners.empty()) {
      cv::cornerSubPix(flipped, corners, cv::Size(4, 4), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
    }
    for (const auto& c : corners) {
      // OpenCV pixel centres are integers; ours are at i + 0.5.
      out.corners_m.emplace_back((c.x + 0.5) / out.texels_per_m, (c.y + 0.5) / out.texels_per_m);
    }
  }
  std::vector<std::uint8_t> texels(flipped.begin<std::uint8_t>(), flipped.end<std::uint8_t>());
  out.texture = std::make_shared<Texture>(flipped.cols, flipped.rows, std::move(texels));
  return out;
}

}  // namespace quadvio::sim
