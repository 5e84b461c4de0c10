// PNG row unfiltering for 8-bit, one-sample pixels (PNG spec, section 9). With SSE2, rows go 24
// at a time on a diagonal wavefront (WavefrontRows: PngGrayReader reads a 752x480 EuRoC image in
// 0.30 ms of CPU, 0.83 ms with the scalar two-row loop alone; bench_image_io); the scalar loops
// below take the remaining rows and builds without SSE2. Compiled with -fno-split-paths under GCC
// (core/CMakeLists.txt): at -O3 that pass turns the scalar Paeth selections back into branches,
// which mispredict on image data.
#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "quadvio/core/image_io.hpp"

namespace quadvio {
namespace {

// Predictor of filter F from the left (a), upper (b) and upper-left (c) bytes.
template <int F>
inline int predict(int a, int b, int c) {
  if constexpr (F == 0) {
    return 0;
  } else if constexpr (F == 1) {
    return a;
  } else if constexpr (F == 2) {
    return b;
  } else if constexpr (F == 3) {
    return (a + b) >> 1;
  } else {  // Paeth, written for conditional moves
    const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
    const int bc = pb <= pc ? b : c;
    return pa <= std::min(pb, pc) ? a : bc;
  }
}

template <int F>
void oneRow(const unsigned char* s, const unsigned char* up, unsigned char* d, size_t w) {
  int a = 0, c = 0;
  for (size_t x = 0; x < w; ++x) {
    const int b = up[x];
    a = (s[x] + predict<F>(a, b, c)) & 0xff;
    d[x] = static_cast<unsigned char>(a);
    c = b;
  }
}

// Two rows at once, the second one pixel behind the first (its upper and upper-left bytes are
// then done): two independent dependency chains the CPU overlaps. Sub, Average and Paeth are
// serial along a row, so one row alone waits on each byte's latency.
template <int F0, int F1>
void twoRows(const unsigned char* s0, const unsigned char* s1, const unsigned char* up,
             unsigned char* d0, unsigned char* d1, size_t w) {
  int a0 = (s0[0] + predict<F0>(0, up[0], 0)) & 0xff;
  d0[0] = static_cast<unsigned char>(a0);
  int c0 = up[0], a1 = 0, c1 = 0;
  for (size_t x = 1; x < w; ++x) {
    const int b0 = up[x];
    const int n0 = (s0[x] + predict<F0>(a0, b0, c0)) & 0xff;
    const int b1 = d0[x - 1];
    const int n1 = (s1[x - 1] + predict<F1>(a1, b1, c1)) & 0xff;
    d0[x] = static_cast<unsigned char>(n0);
    d1[x - 1] = static_cast<unsigned char>(n1);
    a0 = n0;
    c0 = b0;
    a1 = n1;
    c1 = b1;
  }
  d1[w - 1] = static_cast<unsigned char>((s1[w - 1] + predict<F1>(a1, d0[w - 1], c1)) & 0xff);
}

#if defined(__SSE2__)
// 8G rows at once on a diagonal wavefront, one row per 16-bit SSE2 lane (G registers of eight):
// at step x lane l unfilters pixel x - l of row l. Its upper byte is lane l-1's output one step
// before and its upper-left byte the upper byte of one step before, so the serial Sub, Average
// and Paeth chains of 8G rows advance together, the G registers' chains independent within a
// step; each lane picks its row's filter by mask. The skewed input and output go through 8x8
// transposes straight from and into the rows (bytes outside a row read as 0 and are not
// written); a lane not yet started is held at zero (the left bytes of pixel 0).
template <int G>
class WavefrontRows {
 public:
  static constexpr size_t kRows = 8 * G;

  explicit WavefrontRows(size_t w) : w_(w) {}

  void run(const unsigned char* raw, size_t raw_stride, const unsigned char* up, unsigned char* out,
           size_t out_stride) {
    bool all_paeth = true;
    for (size_t l = 0; l < kRows; ++l) all_paeth = all_paeth && raw[l * raw_stride] == 4;
    if (all_paeth) {
      runAs<true>(raw, raw_stride, up, out, out_stride);
    } else {
      runAs<false>(raw, raw_stride, up, out, out_stride);
    }
  }

 private:
  // kPaeth: every row is Paeth (EuRoC's images mostly), so no per-lane filter selection.
  template <bool kPaeth>
  void runAs(const unsigned char* raw, size_t raw_stride, const unsigned char* up,
             unsigned char* out, size_t out_stride) {
    alignas(16) std::int16_t mask[G][5][8];
    for (size_t l = 0; l < kRows; ++l) {
      const unsigned char f = raw[l * raw_stride];
      for (int k = 0; k < 5; ++k) mask[l / 8][k][l % 8] = f == k ? -1 : 0;
      rows_in_[l] = raw + l * raw_stride + 1;
      rows_out_[l] = out + l * out_stride;
    }
    __m128i m[G][5];
    for (int g = 0; g < G; ++g) {
      for (int k = 1; k < 5; ++k) m[g][k] = load(mask[g][k]);
    }
    const __m128i zero = _mm_setzero_si128(), low = _mm_set1_epi16(0xff);
    __m128i a[G], b_prev[G];
    for (int g = 0; g < G; ++g) a[g] = b_prev[g] = zero;
    const size_t steps = w_ + kRows - 1;
    for (size_t x0 = 0; x0 < steps; x0 += 8) {
      __m128i s[G][8], res[G][8];
      // Inside every row (the middle of the image): no bounds to check.
      const bool inside = x0 + 1 >= kRows && x0 + 8 <= w_;
      for (int g = 0; g < G; ++g) {
        if (inside) {
          transposeIn<false>(g, x0, s[g]);
        } else {
          transposeIn<true>(g, x0, s[g]);
        }
      }
      for (size_t k = 0; k < 8; ++k) {
        const size_t x = x0 + k;
        __m128i b[G];  // from the previous step's outputs, before any is updated
        b[0] = _mm_insert_epi16(_mm_slli_si128(a[0], 2), x < w_ ? up[x] : 0, 0);
        for (int g = 1; g < G; ++g)
          b[g] = _mm_or_si128(_mm_slli_si128(a[g], 2), _mm_srli_si128(a[g - 1], 14));
        for (int g = 0; g < G; ++g) {
          const __m128i c = b_prev[g];
          // Paeth (PNG spec 9.4) on 16-bit lanes; |v| as max(v, -v).
          const __m128i pa = absEpi16(_mm_sub_epi16(b[g], c), zero);
          const __m128i pb = absEpi16(_mm_sub_epi16(a[g], c), zero);
          const __m128i pc =
              absEpi16(_mm_sub_epi16(_mm_add_epi16(a[g], b[g]), _mm_add_epi16(c, c)), zero);
          const __m128i take_c = _mm_cmpgt_epi16(pb, pc);
          const __m128i bc = _mm_or_si128(_mm_and_si128(take_c, c), _mm_andnot_si128(take_c, b[g]));
          const __m128i not_a = _mm_cmpgt_epi16(pa, _mm_min_epi16(pb, pc));
          const __m128i paeth =
              _mm_or_si128(_mm_and_si128(not_a, bc), _mm_andnot_si128(not_a, a[g]));
          const __m128i avg = _mm_srli_epi16(_mm_add_epi16(a[g], b[g]), 1);
          const __m128i pred =
              kPaeth
                  ? paeth
                  : _mm_or_si128(
                        _mm_or_si128(_mm_and_si128(m[g][4], paeth), _mm_and_si128(m[g][3], avg)),
                        _mm_or_si128(_mm_and_si128(m[g][1], a[g]), _mm_and_si128(m[g][2], b[g])));
          __m128i n = _mm_and_si128(_mm_add_epi16(s[g][k], pred), low);
          __m128i bg = b[g];
          if (x < kRows) {  // lanes l > x have not started
            const __m128i on = started(g, x);
            n = _mm_and_si128(n, on);
            bg = _mm_and_si128(bg, on);
          }
          res[g][k] = n;
          a[g] = n;
          b_prev[g] = bg;
        }
      }
      for (int g = 0; g < G; ++g) {
        if (inside) {
          transposeOut<false>(g, x0, res[g]);
        } else {
          transposeOut<true>(g, x0, res[g]);
        }
      }
    }
  }

  static __m128i load(const std::int16_t* p) {
    return _mm_load_si128(reinterpret_cast<const __m128i*>(p));
  }
  static __m128i absEpi16(__m128i v, __m128i zero) {
    return _mm_max_epi16(v, _mm_sub_epi16(zero, v));
  }
  // Register g's lanes l = 8g + j <= x all ones, the others zero.
  static __m128i started(int g, size_t x) {
    alignas(16) std::int16_t m[8];
    for (size_t j = 0; j < 8; ++j) m[j] = 8 * static_cast<size_t>(g) + j <= x ? -1 : 0;
    return load(m);
  }

  template <bool kEdge>
  void transposeIn(int g, size_t x0, __m128i s[8]) const {
    __m128i r[8];
    for (size_t j = 0; j < 8; ++j) {
      // Row l from pixel x0 - l; bytes before pixel 0 or past the row's end read as 0.
      const size_t l = 8 * static_cast<size_t>(g) + j;
      if (!kEdge || (x0 >= l && x0 - l + 8 <= w_)) {
        r[j] = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(rows_in_[l] + x0 - l));
      } else {
        alignas(16) unsigned char edge[16] = {};
        for (size_t k = 0; k < 8; ++k) {
          if (x0 + k >= l && x0 + k - l < w_) edge[k] = rows_in_[l][x0 + k - l];
        }
        r[j] = _mm_load_si128(reinterpret_cast<const __m128i*>(edge));
      }
    }
    const __m128i t0 = _mm_unpacklo_epi8(r[0], r[1]), t1 = _mm_unpacklo_epi8(r[2], r[3]);
    const __m128i t2 = _mm_unpacklo_epi8(r[4], r[5]), t3 = _mm_unpacklo_epi8(r[6], r[7]);
    const __m128i u0 = _mm_unpacklo_epi16(t0, t1), u1 = _mm_unpackhi_epi16(t0, t1);
    const __m128i u2 = _mm_unpacklo_epi16(t2, t3), u3 = _mm_unpackhi_epi16(t2, t3);
    const __m128i v[4] = {_mm_unpacklo_epi32(u0, u2), _mm_unpackhi_epi32(u0, u2),
                          _mm_unpacklo_epi32(u1, u3), _mm_unpackhi_epi32(u1, u3)};
    const __m128i zero = _mm_setzero_si128();
    for (size_t k = 0; k < 4; ++k) {  // v[k] holds steps 2k and 2k+1
      s[2 * k] = _mm_unpacklo_epi8(v[k], zero);
      s[2 * k + 1] = _mm_unpackhi_epi8(v[k], zero);
    }
  }

  template <bool kEdge>
  void transposeOut(int g, size_t x0, const __m128i res[8]) {
    // 8x8 transpose of 16-bit lanes: row j of the result = lane j over the eight steps.
    const __m128i a0 = _mm_unpacklo_epi16(res[0], res[1]), a1 = _mm_unpackhi_epi16(res[0], res[1]);
    const __m128i a2 = _mm_unpacklo_epi16(res[2], res[3]), a3 = _mm_unpackhi_epi16(res[2], res[3]);
    const __m128i a4 = _mm_unpacklo_epi16(res[4], res[5]), a5 = _mm_unpackhi_epi16(res[4], res[5]);
    const __m128i a6 = _mm_unpacklo_epi16(res[6], res[7]), a7 = _mm_unpackhi_epi16(res[6], res[7]);
    const __m128i b0 = _mm_unpacklo_epi32(a0, a2), b1 = _mm_unpackhi_epi32(a0, a2);
    const __m128i b2 = _mm_unpacklo_epi32(a1, a3), b3 = _mm_unpackhi_epi32(a1, a3);
    const __m128i b4 = _mm_unpacklo_epi32(a4, a6), b5 = _mm_unpackhi_epi32(a4, a6);
    const __m128i b6 = _mm_unpacklo_epi32(a5, a7), b7 = _mm_unpackhi_epi32(a5, a7);
    const __m128i rows[8] = {_mm_unpacklo_epi64(b0, b4), _mm_unpackhi_epi64(b0, b4),
                             _mm_unpacklo_epi64(b1, b5), _mm_unpackhi_epi64(b1, b5),
                             _mm_unpacklo_epi64(b2, b6), _mm_unpackhi_epi64(b2, b6),
                             _mm_unpacklo_epi64(b3, b7), _mm_unpackhi_epi64(b3, b7)};
    for (size_t j = 0; j < 8; ++j) {
      // Lane l runs l steps behind: its bytes are pixels x0 - l .. x0 - l + 7, of which those
      // before pixel 0 and past the row's end are dropped.
      const size_t l = 8 * static_cast<size_t>(g) + j;
      const __m128i bytes = _mm_packus_epi16(rows[j], rows[j]);
      if (!kEdge || (x0 >= l && x0 - l + 8 <= w_)) {
        _mm_storel_epi64(reinterpret_cast<__m128i*>(rows_out_[l] + x0 - l), bytes);
      } else {
        alignas(16) unsigned char edge[16];
        _mm_store_si128(reinterpret_cast<__m128i*>(edge), bytes);
        for (size_t k = 0; k < 8; ++k) {
          if (x0 + k >= l && x0 + k - l < w_) rows_out_[l][x0 + k - l] = edge[k];
        }
      }
    }
  }

  size_t w_;
  const unsigned char* rows_in_[kRows] = {};  // the filtered bytes of each row (after its type)
  unsigned char* rows_out_[kRows] = {};
};
#endif

using OneRow = void (*)(const unsigned char*, const unsigned char*, unsigned char*, size_t);
using TwoRows = void (*)(const unsigned char*, const unsigned char*, const unsigned char*,
                         unsigned char*, unsigned char*, size_t);

template <int F0, size_t... F1>
constexpr std::array<TwoRows, 5> twoRowsFor(std::index_sequence<F1...>) {
  return {&twoRows<F0, static_cast<int>(F1)>...};
}

}  // namespace

bool unfilterPngGray8(const unsigned char* raw, size_t w, size_t h, unsigned char* out) {
  static constexpr std::array<OneRow, 5> kOne = {&oneRow<0>, &oneRow<1>, &oneRow<2>, &oneRow<3>,
                                                 &oneRow<4>};
  static constexpr std::array<std::array<TwoRows, 5>, 5> kTwo = {
      twoRowsFor<0>(std::make_index_sequence<5>()), twoRowsFor<1>(std::make_index_sequence<5>()),
      twoRowsFor<2>(std::make_index_sequence<5>()), twoRowsFor<3>(std::make_index_sequence<5>()),
      twoRowsFor<4>(std::make_index_sequence<5>())};
  if (w == 0) return true;
  const size_t stride = w + 1;
  for (size_t r = 0; r < h; ++r) {
    if (raw[r * stride] > 4) return false;
  }
  const std::vector<unsigned char> zero_row(w, 0);  // the row above the first
  const unsigned char* zero = zero_row.data();
  size_t r = 0;
#if defined(__SSE2__)
  if (h >= 8) {
    using Wide = WavefrontRows<3>;  // 24 rows: three chains fill the core best (2 and 4 are slower)
    Wide wide(w);
    for (; r + Wide::kRows <= h; r += Wide::kRows)
      wide.run(raw + r * stride, stride, r == 0 ? zero : out + (r - 1) * w, out + r * w, w);
    WavefrontRows<1> eight(w);
    for (; r + WavefrontRows<1>::kRows <= h; r += WavefrontRows<1>::kRows)
      eight.run(raw + r * stride, stride, r == 0 ? zero : out + (r - 1) * w, out + r * w, w);
  }
#endif
  for (; r + 1 < h; r += 2) {
    const unsigned char* up = r == 0 ? zero : out + (r - 1) * w;
    kTwo[raw[r * stride]][raw[(r + 1) * stride]](raw + r * stride + 1, raw + (r + 1) * stride + 1,
                                                 up, out + r * w, out + (r + 1) * w, w);
  }
  if (r < h)
    kOne[raw[r * stride]](raw + r * stride + 1, r == 0 ? zero : out + (r - 1) * w, out + r * w, w);
  return true;
}

}  // namespace quadvio
