// PNG row unfiltering for 8-bit, one-sample pixels (PNG spec, section 9). Compiled with
// -fno-split-paths under GCC (core/CMakeLists.txt): at -O3 that pass turns the Paeth selections
// back into branches, which mispredict on image data (2.0 against 0.56 ms per 752x480 Paeth image).
#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <utility>
#include <vector>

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
