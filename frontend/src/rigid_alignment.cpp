#include "quadvio/frontend/rigid_alignment.hpp"

#include <cmath>

namespace quadvio::frontend {

Vec3 bookEulerAngles(const Mat3& R) {
  // Indices are the book's r_{row,col}, 1-based.
  const double theta = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));  // (7.22), see header
  const double c = std::cos(theta);
  const double psi = std::atan2(R(1, 0) / c, R(0, 0) / c);  // (7.23)
  const double phi = std::atan2(R(2, 1) / c, R(2, 2) / c);  // (7.24)
  return Vec3(phi, theta, psi);
}

}  // namespace quadvio::frontend
