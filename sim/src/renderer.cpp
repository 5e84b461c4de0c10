#include "quadvio/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <thread>

#include "quadvio/core/error.hpp"

namespace quadvio::sim {

namespace {

constexpr int kTile = 8;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

}  // namespace

/// A visible rectangle in the camera frame as linear forms of the bearing d = (x, y, 1):
/// inverse depth W = A.d, S = s W = B.d, T = t W = C.d (s, t: surface coordinates in metres).
struct Renderer::QuadC {
  float A[3], B[3], C[3];
  float size_u, size_v;
  float c;  ///< n . p0 in C (< 0: the camera is on the visible side)
  float texels_per_m;
  float lod_k4;  ///< (texels_per_m * pixel angle)^4 / c^2, see shade()
  const Texture* texture;
  float lo[2], hi[2];                    ///< bounds of the projected (near-clipped) polygon
  std::vector<Eigen::Vector2f> polygon;  ///< projected polygon, counter-clockwise
};

Renderer::Renderer(const Scene& scene, const calib::PinholeRadtan& camera, RenderOptions options)
    : scene_(scene), camera_(camera), options_(options) {
  if (camera_.width <= 0 || camera_.height <= 0) {
    throw Error("Renderer: the camera needs a positive width and height");
  }
  if (!(camera_.fx > 0.0) || !(camera_.fy > 0.0)) {
    throw Error("Renderer: the camera needs positive focal lengths");
  }
  if (!(options_.z_near_m > 0.0)) {
    throw Error("Renderer: z_near_m must be positive");
  }
  const int w = camera_.width;
  const int h = camera_.height;
  bx_.assign(static_cast<size_t>(w) * h, kNaN);
  by_.assign(static_cast<size_t>(w) * h, kNaN);
  linear_bearing_ = camera_.k1 == 0.0 && camera_.k2 == 0.0 && camera_.p1 == 0.0 &&
                    camera_.p2 == 0.0 && camera_.k3 == 0.0;
  // Without distortion the bearing is affine in the pixel: y = (v - cy) / fy,
  // x = (u - cx - skew y) / fx. The table then holds exactly what bearing() computes.
  bearing_x_u_ = static_cast<float>(1.0 / camera_.fx);
  bearing_x_v_ = static_cast<float>(-camera_.skew / (camera_.fx * camera_.fy));
  bearing_x_0_ =
      static_cast<float>((camera_.skew * camera_.cy / camera_.fy - camera_.cx) / camera_.fx);
  bearing_y_v_ = static_cast<float>(1.0 / camera_.fy);
  bearing_y_0_ = static_cast<float>(-camera_.cy / camera_.fy);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (linear_bearing_) {
        bx_[static_cast<size_t>(v) * w + u] = bearing_x_u_ * static_cast<float>(u) +
                                              bearing_x_v_ * static_cast<float>(v) + bearing_x_0_;
        by_[static_cast<size_t>(v) * w + u] = bearing_y_v_ * static_cast<float>(v) + bearing_y_0_;
        continue;
      }
      const Eigen::Vector2d px(u, v);
      const auto b = camera_.unproject(px);
      // Keep only bearings that project back onto their pixel (no fold-over of the polynomial).
      if (b && (camera_.project(*b) - px).norm() < 1e-3) {
        bx_[static_cast<size_t>(v) * w + u] = static_cast<float>(b->x());
        by_[static_cast<size_t>(v) * w + u] = static_cast<float>(b->y());
      }
    }
  }
  tiles_x_ = (w + kTile - 1) / kTile;
  tiles_y_ = (h + kTile - 1) / kTile;
  tile_lo_.assign(static_cast<size_t>(tiles_x_) * tiles_y_ * 2, 0.0f);
  tile_hi_.assign(static_cast<size_t>(tiles_x_) * tiles_y_ * 2, -1.0f);  // empty
  for (int ty = 0; ty < tiles_y_; ++ty) {
    for (int tx = 0; tx < tiles_x_; ++tx) {
      float lo[2] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
      float hi[2] = {-std::numeric_limits<float>::max(), -std::numeric_limits<float>::max()};
      float pitch = 0.0f;
      bool any = false;
      for (int v = ty * kTile; v < std::min(h, (ty + 1) * kTile); ++v) {
        for (int u = tx * kTile; u < std::min(w, (tx + 1) * kTile); ++u) {
          const size_t i = static_cast<size_t>(v) * w + u;
          if (std::isnan(bx_[i])) {
            continue;
          }
          any = true;
          lo[0] = std::min(lo[0], bx_[i]);
          lo[1] = std::min(lo[1], by_[i]);
          hi[0] = std::max(hi[0], bx_[i]);
          hi[1] = std::max(hi[1], by_[i]);
          // Largest step to a neighbour bounds how far a sub-pixel sample can move.
          if (u + 1 < w && !std::isnan(bx_[i + 1])) {
            pitch = std::max(pitch, std::abs(bx_[i + 1] - bx_[i]) + std::abs(by_[i + 1] - by_[i]));
          }
          if (v + 1 < h && !std::isnan(bx_[i + w])) {
            pitch = std::max(pitch, std::abs(bx_[i + w] - bx_[i]) + std::abs(by_[i + w] - by_[i]));
          }
        }
      }
      if (!any) {
        continue;
      }
      const size_t t = 2 * (static_cast<size_t>(ty) * tiles_x_ + tx);
      const float margin = 0.5f * pitch + 1e-6f;
      tile_lo_[t] = lo[0] - margin;
      tile_lo_[t + 1] = lo[1] - margin;
      tile_hi_[t] = hi[0] + margin;
      tile_hi_[t + 1] = hi[1] + margin;
    }
  }
  pixel_angle_ = static_cast<float>(1.0 / std::sqrt(camera_.fx * camera_.fy));
}

namespace {

/// Texture value and inverse depth of the nearest rectangle along bearing (x, y, 1), or -1.
template <typename QuadT>
int nearest(const std::vector<const QuadT*>& candidates, float x, float y, float w_max,
            float* w_best) {
  int best = -1;
  float wb = 0.0f;
  for (size_t k = 0; k < candidates.size(); ++k) {
    const QuadT& q = *candidates[k];
    const float W = q.A[0] * x + q.A[1] * y + q.A[2];
    if (!(W > wb) || W > w_max) {
      continue;
    }
    const float S = q.B[0] * x + q.B[1] * y + q.B[2];
    const float T = q.C[0] * x + q.C[1] * y + q.C[2];
    if (S >= 0.0f && T >= 0.0f && S <= q.size_u * W && T <= q.size_v * W) {
      wb = W;
      best = static_cast<int>(k);
    }
  }
  *w_best = wb;
  return best;
}

/// log2 for mip selection: exponent plus a quadratic in the mantissa; monotonic, continuous,
/// within 0.01 of log2 (the lod only chooses how much to blur).
inline float fastLog2(float x) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  const float e = static_cast<float>(static_cast<int>((bits >> 23) & 255u) - 127);
  bits = (bits & 0x007FFFFFu) | 0x3F800000u;
  float m = 0.0f;
  std::memcpy(&m, &bits, sizeof m);
  const float f = m - 1.0f;
  return e + f * (1.3465f - 0.3465f * f);
}

template <typename QuadT>
inline __attribute__((always_inline)) float shade(const QuadT& q, float x, float y, float W,
                                                  float lod_bias) {
  const float inv = 1.0f / W;
  const float s = (q.B[0] * x + q.B[1] * y + q.B[2]) * inv;
  const float t = (q.C[0] * x + q.C[1] * y + q.C[2]) * inv;
  // Footprint of the pixel on the surface: z * pixel angle across the ray (z = 1 / W), stretched
  // by 1 / cos(incidence) = |d| / (|c| W) along it; the geometric mean of the two picks the mip
  // level: lod = log2(K / (W sqrt(cos))) = log2(K^4 |d|^2 / (c^2 W^6)) / 4, K = texels/m * angle.
  const float d2 = x * x + y * y + 1.0f;
  const float z3 = inv * inv * inv;  // no second division
  const float lod = 0.25f * fastLog2(q.lod_k4 * d2 * (z3 * z3)) + lod_bias;
  return q.texture->sampleMipmapped(s * q.texels_per_m, t * q.texels_per_m, lod);
}

std::uint8_t toPixel(float v) {
  return static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
}

/// shade() for kChannels = 1 (gray) or 3 (R G B: the same footprint and mip level per channel).
template <int kChannels, typename QuadT>
inline __attribute__((always_inline)) void shadeN(const QuadT& q, float x, float y, float W,
                                                  float lod_bias, float* out) {
  if constexpr (kChannels == 1) {
    out[0] = shade(q, x, y, W, lod_bias);
  } else {
    const float inv = 1.0f / W;
    const float s = (q.B[0] * x + q.B[1] * y + q.B[2]) * inv;
    const float t = (q.C[0] * x + q.C[1] * y + q.C[2]) * inv;
    const float d2 = x * x + y * y + 1.0f;
    const float z3 = inv * inv * inv;
    const float lod = 0.25f * fastLog2(q.lod_k4 * d2 * (z3 * z3)) + lod_bias;
    q.texture->sampleMipmappedRgb(s * q.texels_per_m, t * q.texels_per_m, lod, out);
  }
}

}  // namespace

GrayImage Renderer::render(const SE3& T_W_C, DepthImage* depth) const {
  GrayImage image;
  image.width = camera_.width;
  image.height = camera_.height;
  image.pixels = renderPixels<1>(T_W_C, depth);
  return image;
}

RgbImage Renderer::renderRgb(const SE3& T_W_C, GrayImage* gray, DepthImage* depth) const {
  RgbImage image;
  image.width = camera_.width;
  image.height = camera_.height;
  auto rgb = renderPixels<3>(T_W_C, depth);
  if (gray != nullptr) {
    // Luminance (0.299, 0.587, 0.114) in 8-bit fixed point: (77 R + 150 G + 29 B + 128) / 256.
    auto g = std::make_shared<std::vector<std::uint8_t>>(rgb->size() / 3);
    const std::uint8_t* p = rgb->data();
    for (size_t i = 0; i < g->size(); ++i, p += 3) {
      (*g)[i] = static_cast<std::uint8_t>((77 * p[0] + 150 * p[1] + 29 * p[2] + 128) >> 8);
    }
    gray->width = image.width;
    gray->height = image.height;
    gray->pixels = std::move(g);
  }
  image.pixels = std::move(rgb);
  return image;
}

template <int kChannels>
std::shared_ptr<std::vector<std::uint8_t>> Renderer::renderPixels(const SE3& T_W_C,
                                                                  DepthImage* depth) const {
  const int w = camera_.width;
  const int h = camera_.height;
  const SE3 T_C_W = T_W_C.inverse();
  const Mat3 R_C_W = T_C_W.rotationMatrix();
  const double z_near = options_.z_near_m;
  const float w_max = static_cast<float>(1.0 / z_near);

  // Rectangles in the camera frame, back faces culled, near-clipped and projected.
  std::vector<QuadC> quads;
  quads.reserve(scene_.quads().size());
  for (const Quad& sq : scene_.quads()) {
    const Vec3 p0 = T_C_W * sq.origin_W;
    const Vec3 u = R_C_W * sq.axis_u_W;
    const Vec3 v = R_C_W * sq.axis_v_W;
    const Vec3 n = u.cross(v);
    const double c = n.dot(p0);
    if (!(c < -1e-12)) {
      continue;
    }
    const Vec3 corners[4] = {p0, p0 + sq.size_u_m * u, p0 + sq.size_u_m * u + sq.size_v_m * v,
                             p0 + sq.size_v_m * v};
    std::vector<Vec3> clipped;
    for (int i = 0; i < 4; ++i) {
      const Vec3& a = corners[i];
      const Vec3& b = corners[(i + 1) % 4];
      const bool a_in = a.z() >= z_near;
      const bool b_in = b.z() >= z_near;
      if (a_in) {
        clipped.push_back(a);
      }
      if (a_in != b_in) {
        clipped.push_back(a + (z_near - a.z()) / (b.z() - a.z()) * (b - a));
      }
    }
    if (clipped.size() < 3) {
      continue;
    }
    QuadC q;
    const Vec3 A = n / c;
    const Vec3 B = u - u.dot(p0) * A;
    const Vec3 C = v - v.dot(p0) * A;
    for (int k = 0; k < 3; ++k) {
      q.A[k] = static_cast<float>(A[k]);
      q.B[k] = static_cast<float>(B[k]);
      q.C[k] = static_cast<float>(C[k]);
    }
    q.size_u = static_cast<float>(sq.size_u_m);
    q.size_v = static_cast<float>(sq.size_v_m);
    q.c = static_cast<float>(c);
    q.texels_per_m = static_cast<float>(sq.texels_per_m);
    const double k = sq.texels_per_m * pixel_angle_;
    q.lod_k4 = static_cast<float>(k * k * k * k / (c * c));
    q.texture = scene_.textures()[static_cast<size_t>(sq.texture)].get();
    q.lo[0] = q.lo[1] = std::numeric_limits<float>::max();
    q.hi[0] = q.hi[1] = -std::numeric_limits<float>::max();
    for (const Vec3& p : clipped) {
      const Eigen::Vector2f xy(static_cast<float>(p.x() / p.z()),
                               static_cast<float>(p.y() / p.z()));
      q.polygon.push_back(xy);
      q.lo[0] = std::min(q.lo[0], xy.x());
      q.lo[1] = std::min(q.lo[1], xy.y());
      q.hi[0] = std::max(q.hi[0], xy.x());
      q.hi[1] = std::max(q.hi[1], xy.y());
    }
    double area = 0.0;
    for (size_t i = 0; i < q.polygon.size(); ++i) {
      const auto& a = q.polygon[i];
      const auto& b = q.polygon[(i + 1) % q.polygon.size()];
      area += static_cast<double>(a.x()) * b.y() - static_cast<double>(b.x()) * a.y();
    }
    if (area < 0.0) {
      std::reverse(q.polygon.begin(), q.polygon.end());
    }
    quads.push_back(std::move(q));
  }

  // Candidates per tile: bounding boxes overlap and no polygon edge separates the tile. A
  // rectangle that covers the whole tile hides every candidate whose plane lies behind it over
  // the tile (inverse depth is linear in the bearing, so its bounds are at the tile's corners);
  // if it hides all others, the tile needs no depth or inside tests at all.
  const size_t num_tiles = static_cast<size_t>(tiles_x_) * tiles_y_;
  std::vector<size_t> offsets(num_tiles + 1, 0);
  std::vector<std::uint8_t> single_cover(num_tiles, 0);
  std::vector<const QuadC*> candidates;
  struct Candidate {
    const QuadC* quad;
    float w_min, w_max;
    bool covers;
  };
  std::vector<Candidate> tile_candidates;
  for (size_t t = 0; t < num_tiles; ++t) {
    offsets[t] = candidates.size();
    const float lx = tile_lo_[2 * t], ly = tile_lo_[2 * t + 1];
    const float hx = tile_hi_[2 * t], hy = tile_hi_[2 * t + 1];
    if (hx < lx) {
      continue;
    }
    tile_candidates.clear();
    const float cx[4] = {lx, hx, lx, hx};
    const float cy[4] = {ly, ly, hy, hy};
    for (const QuadC& q : quads) {
      if (q.hi[0] < lx || q.lo[0] > hx || q.hi[1] < ly || q.lo[1] > hy) {
        continue;
      }
      bool separated = false;
      bool covers = true;
      const size_t m = q.polygon.size();
      for (size_t i = 0; i < m && !separated; ++i) {
        const Eigen::Vector2f& a = q.polygon[i];
        const Eigen::Vector2f e = q.polygon[(i + 1) % m] - a;
        // Counter-clockwise edges: cross(e, p - a) < 0 means p is outside this edge.
        int outside = 0;
        for (int k = 0; k < 4; ++k) {
          outside += e.x() * (cy[k] - a.y()) - e.y() * (cx[k] - a.x()) < 0.0f ? 1 : 0;
        }
        separated = outside == 4;
        covers = covers && outside == 0;
      }
      if (separated) {
        continue;
      }
      Candidate c{&q, std::numeric_limits<float>::max(), -std::numeric_limits<float>::max(),
                  covers};
      for (int k = 0; k < 4; ++k) {
        const float W = q.A[0] * cx[k] + q.A[1] * cy[k] + q.A[2];
        c.w_min = std::min(c.w_min, W);
        c.w_max = std::max(c.w_max, W);
      }
      tile_candidates.push_back(c);
    }
    // The nearest-for-sure covering rectangle, if any.
    float front_w = 0.0f;
    const QuadC* front = nullptr;
    for (const Candidate& c : tile_candidates) {
      if (c.covers && c.w_min > front_w) {
        front_w = c.w_min;
        front = c.quad;
      }
    }
    for (const Candidate& c : tile_candidates) {
      if (c.quad == front || c.w_max >= front_w) {
        candidates.push_back(c.quad);
      }
    }
    single_cover[t] = front != nullptr && candidates.size() - offsets[t] == 1 ? 1 : 0;
  }
  offsets[num_tiles] = candidates.size();

  // Pass 1: nearest rectangle at every pixel centre.
  const size_t n_px = static_cast<size_t>(w) * h;
  std::vector<int> hit(n_px, -1);  // index into quads
  std::vector<float> inv_depth(n_px, 0.0f);
  std::vector<const QuadC*> local;
  auto visibility = [&](int ty) {
    for (int tx = 0; tx < tiles_x_; ++tx) {
      const size_t t = static_cast<size_t>(ty) * tiles_x_ + tx;
      if (offsets[t] == offsets[t + 1]) {
        continue;
      }
      if (single_cover[t] != 0) {
        const QuadC& q = *candidates[offsets[t]];
        const int k = static_cast<int>(&q - quads.data());
        for (int v = ty * kTile; v < std::min(h, (ty + 1) * kTile); ++v) {
          if (linear_bearing_) {
            // Same arithmetic as the table, without reading it.
            const float fv = static_cast<float>(v);
            const float y = bearing_y_v_ * fv + bearing_y_0_;
            for (int u = tx * kTile; u < std::min(w, (tx + 1) * kTile); ++u) {
              const size_t i = static_cast<size_t>(v) * w + u;
              const float x =
                  bearing_x_u_ * static_cast<float>(u) + bearing_x_v_ * fv + bearing_x_0_;
              hit[i] = k;
              inv_depth[i] = q.A[0] * x + q.A[1] * y + q.A[2];
            }
            continue;
          }
          for (int u = tx * kTile; u < std::min(w, (tx + 1) * kTile); ++u) {
            const size_t i = static_cast<size_t>(v) * w + u;
            if (!std::isnan(bx_[i])) {
              hit[i] = k;
              inv_depth[i] = q.A[0] * bx_[i] + q.A[1] * by_[i] + q.A[2];
            }
          }
        }
        continue;
      }
      local.assign(candidates.begin() + static_cast<std::ptrdiff_t>(offsets[t]),
                   candidates.begin() + static_cast<std::ptrdiff_t>(offsets[t + 1]));
      for (int v = ty * kTile; v < std::min(h, (ty + 1) * kTile); ++v) {
        for (int u = tx * kTile; u < std::min(w, (tx + 1) * kTile); ++u) {
          const size_t i = static_cast<size_t>(v) * w + u;
          if (std::isnan(bx_[i])) {
            continue;
          }
          float wb = 0.0f;
          const int k = nearest(local, bx_[i], by_[i], w_max, &wb);
          if (k >= 0) {
            hit[i] = static_cast<int>(local[static_cast<size_t>(k)] - quads.data());
            inv_depth[i] = wb;
          }
        }
      }
    }
  };

  // Pass 2: shading; silhouette pixels get four sub-pixel samples.
  auto pixels = std::make_shared<std::vector<std::uint8_t>>(n_px * kChannels, options_.background);
  std::vector<std::uint8_t>& out = *pixels;
  const float bg = static_cast<float>(options_.background);
  auto put = [&](size_t i, const QuadC& q, float x, float y, float W) {
    float c[kChannels];
    shadeN<kChannels>(q, x, y, W, 0.0f, c);
    for (int ch = 0; ch < kChannels; ++ch) out[i * kChannels + ch] = toPixel(c[ch]);
  };
  std::vector<const QuadC*> local_aa;
  auto shading = [&](int ty) {
    for (int v = ty * kTile; v < std::min(h, (ty + 1) * kTile); ++v) {
      const bool inner_row = v % kTile != 0 && v % kTile != kTile - 1 && v + 1 < h;
      for (int u = 0; u < w; ++u) {
        const size_t i = static_cast<size_t>(v) * w + u;
        if (std::isnan(bx_[i])) {
          continue;
        }
        const int k = hit[i];
        bool edge = false;
        // Inside a tile that one rectangle covers alone, every 4-neighbour sees the same
        // rectangle: no silhouette there, no need to look.
        const int uu = u % kTile;
        const bool inner = inner_row && uu != 0 && uu != kTile - 1 && u + 1 < w &&
                           single_cover[static_cast<size_t>(ty) * tiles_x_ + u / kTile] != 0;
        if (options_.antialias_edges && !inner) {
          // A silhouette: the neighbour sees another rectangle at another depth (creases where two
          // rectangles meet, e.g. wall and floor, are continuous and left alone).
          const float wi = inv_depth[i];
          auto jump = [&](size_t j) {
            return hit[j] != k && std::abs(inv_depth[j] - wi) > 0.02f * std::max(inv_depth[j], wi);
          };
          edge = (u > 0 && jump(i - 1)) || (u + 1 < w && jump(i + 1)) ||
                 (v > 0 && jump(i - static_cast<size_t>(w))) ||
                 (v + 1 < h && jump(i + static_cast<size_t>(w)));
        }
        if (!edge) {
          if (k >= 0) {
            put(i, quads[static_cast<size_t>(k)], bx_[i], by_[i], inv_depth[i]);
          }
          continue;
        }
        // Bearing derivatives by differences to valid neighbours (one-sided at the border).
        auto diff = [&](size_t a, size_t b, float scale, float* dx, float* dy) {
          if (std::isnan(bx_[a]) || std::isnan(bx_[b])) {
            return false;
          }
          *dx = (bx_[b] - bx_[a]) * scale;
          *dy = (by_[b] - by_[a]) * scale;
          return true;
        };
        float dxu = 0, dyu = 0, dxv = 0, dyv = 0;
        const size_t il = u > 0 ? i - 1 : i, ir = u + 1 < w ? i + 1 : i;
        const size_t iu = v > 0 ? i - static_cast<size_t>(w) : i;
        const size_t id = v + 1 < h ? i + static_cast<size_t>(w) : i;
        const bool ok_u = diff(il, ir, 1.0f / static_cast<float>(ir - il), &dxu, &dyu);
        const bool ok_v =
            diff(iu, id, static_cast<float>(w) / static_cast<float>(id - iu), &dxv, &dyv);
        if (!ok_u || !ok_v) {
          if (k >= 0) {
            put(i, quads[static_cast<size_t>(k)], bx_[i], by_[i], inv_depth[i]);
          }
          continue;
        }
        const size_t t = static_cast<size_t>(v / kTile) * tiles_x_ + static_cast<size_t>(u / kTile);
        local_aa.assign(candidates.begin() + static_cast<std::ptrdiff_t>(offsets[t]),
                        candidates.begin() + static_cast<std::ptrdiff_t>(offsets[t + 1]));
        float sum[kChannels] = {};
        for (int s = 0; s < 4; ++s) {
          const float du = (s & 1) ? 0.25f : -0.25f;
          const float dv = (s & 2) ? 0.25f : -0.25f;
          const float x = bx_[i] + du * dxu + dv * dxv;
          const float y = by_[i] + du * dyu + dv * dyv;
          float wb = 0.0f;
          const int kk = nearest(local_aa, x, y, w_max, &wb);
          // Each sample stands for a quarter pixel: one mip level finer.
          float c[kChannels];
          if (kk >= 0) {
            shadeN<kChannels>(*local_aa[static_cast<size_t>(kk)], x, y, wb, -1.0f, c);
          } else {
            for (int ch = 0; ch < kChannels; ++ch) c[ch] = bg;
          }
          for (int ch = 0; ch < kChannels; ++ch) sum[ch] += c[ch];
        }
        for (int ch = 0; ch < kChannels; ++ch) out[i * kChannels + ch] = toPixel(0.25f * sum[ch]);
      }
    }
  };

  // Band by band, shading lagging one band behind visibility (it looks one row ahead), so that
  // the per-pixel buffers of the bands in flight stay in cache.
  for (int ty = 0; ty < tiles_y_; ++ty) {
    visibility(ty);
    if (ty > 0) {
      shading(ty - 1);
    }
  }
  shading(tiles_y_ - 1);

  if (depth != nullptr) {
    depth->width = w;
    depth->height = h;
    depth->z_m.assign(n_px, kNaN);
    for (size_t i = 0; i < n_px; ++i) {
      if (hit[i] >= 0) {
        depth->z_m[i] = 1.0f / inv_depth[i];
      }
    }
  }
  return pixels;
}

StereoRenderer::StereoRenderer(const Scene& scene, const calib::StereoRig& rig,
                               RenderOptions options, int threads)
    : rig_(rig),
      left_(scene, rig.cam0, options),
      right_(scene, rig.cam1, options),
      threads_(threads) {
  if (threads != 1 && threads != 2) {
    throw Error("StereoRenderer: threads must be 1 or 2, got " + std::to_string(threads));
  }
}

StereoFrame StereoRenderer::render(Timestamp t_ns, const SE3& T_W_B) const {
  const SE3 T_W_C0 = T_W_B * rig_.T_B_C0;
  const SE3 T_W_C1 = T_W_C0 * rig_.T_C0_C1;
  StereoFrame frame;
  frame.t_ns = t_ns;
  if (threads_ == 2) {
    // Renderer::render is const and reads only the scene and its own tables. An exception on
    // either thread is rethrown here, after the join.
    std::exception_ptr right_error;
    std::thread right([&] {
      try {
        frame.right = right_.render(T_W_C1);
      } catch (...) {
        right_error = std::current_exception();
      }
    });
    try {
      frame.left = left_.render(T_W_C0);
    } catch (...) {
      right.join();
      throw;
    }
    right.join();
    if (right_error) std::rethrow_exception(right_error);
  } else {
    frame.left = left_.render(T_W_C0);
    frame.right = right_.render(T_W_C1);
  }
  return frame;
}

}  // namespace quadvio::sim
