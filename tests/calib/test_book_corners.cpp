// §5.2.2: the book validates its stereo calibration by reconstructing the four corners C1-C4 of
// the white square around the chessboard (about 1.3 m in front of the rig) from their printed
// pixel pairs. This test triangulates those pairs with the printed rig (5.31)-(5.34) and compares
// the result with the printed 3-D points.
//
// Findings (printed to stdout by the tests):
// - In the left camera's frame (the frame of Pi_l (5.37)) every triangulated corner lies
//   +0.177 m in x from the printed one, i.e. half the 0.3556 m baseline |T| (5.34): the printed
//   points are expressed in a frame centred between the cameras, with the left camera's axes and
//   its origin at the midpoint of the two optical centres (C_left + C_right) / 2, where
//   C_right = -R^T T. That is the same frame as (7.4), which puts the left camera 17.5 cm from the
//   vehicle's centre. The axes are the left camera's: the rectified axes (rotated by half of R's
//   4.5 deg) would move x by about 5 cm at 1.3 m, against the 1.9 mm found.
// - In that mid-baseline frame the triangulated corners (linear (7.5)-(7.9), then refined to the
//   least pixel reprojection error) agree with the printed ones to 1.9 mm in x, 7.4 mm in y and
//   15.5 mm in depth (at most 17.3 mm in norm); the side lengths of the square agree to 5.9 mm.
// Tolerance: 25 mm per point (2% of the 1.3 m range), 3.5 mm in x, and 10 mm per side. Why: at
// Z = 1.3 m with f = 370 px and b = 0.356 m one pixel of disparity is Z^2 / (f b) = 13 mm of
// depth, and the printed pixels are integers (+-0.5 px each, so up to 1 px of disparity) from
// images the book did not undistort in print (it gives no distortion coefficients): even the
// best point leaves 1.7-3.2 px rms reprojection error per corner, so 1-2 px of disparity, 13-26
// mm of depth, is what the printed data can be trusted to. Laterally one pixel is Z / f = 3.5 mm.
#include <gtest/gtest.h>

#include <array>
#include <iostream>

#include "quadvio/calib/triangulation.hpp"

using namespace quadvio;
using namespace quadvio::calib;

namespace {

struct BookCorners {
  Mat3 Kl, Kr, R;
  Vec3 T_m;  // (5.34) is in mm
  ProjectionMatrix Pl, Pr;
  std::array<Eigen::Vector2d, 4> left, right;
  std::array<Vec3, 4> printed;  // m
  BookCorners() {
    Kl << 369.30485, 0.0, 173.42147, 0.0, 372.40078, 139.26367, 0.0, 0.0, 1.0;        // (5.31)
    Kr << 368.41268, 0.0, 200.22282, 0.0, 369.24829, 138.03250, 0.0, 0.0, 1.0;        // (5.32)
    R << 0.9969, 0.0057, -0.0778, -0.0072, 0.9998, -0.0185, 0.07775, 0.0191, 0.9967;  // (5.33)
    T_m = Vec3(-354.9561, 9.3886, -19.6539) / 1000.0;                                 // (5.34)
    Pl << Kl, Vec3::Zero();                                                           // (5.37)
    Pr << Kr * R, Kr * T_m;  // (5.38), with T in m
    left = {Eigen::Vector2d(153, 49), Eigen::Vector2d(324, 53), Eigen::Vector2d(327, 197),
            Eigen::Vector2d(159, 208)};
    right = {Eigen::Vector2d(49, 51), Eigen::Vector2d(221, 41), Eigen::Vector2d(224, 194),
             Eigen::Vector2d(54, 197)};
    printed = {Vec3(-0.2496, -0.3113, 1.3552), Vec3(0.3586, -0.3146, 1.3093),
               Vec3(0.3650, 0.2083, 1.2980), Vec3(-0.2267, 0.2305, 1.3163)};
  }
  // Left-camera frame: the maximum-likelihood point (linear (7.5)-(7.9), then refined).
  Vec3 triangulateInLeft(int i) const {
    const auto lin = triangulateLinear(Pl, Pr, left[i], right[i]);
    EXPECT_TRUE(lin.has_value()) << "C" << i + 1;
    return refineTriangulation(Pl, Pr, left[i], right[i], lin.value_or(Vec3::Zero()));
  }
  // The right camera's centre in the left frame (X_r = R X_l + T => C_r = -R^T T).
  Vec3 rightCentre() const { return -R.transpose() * T_m; }
};

}  // namespace

TEST(BookCorners, PrintedPointsAreInAFrameCentredBetweenTheCameras) {
  const BookCorners b;
  const Vec3 mid = 0.5 * b.rightCentre();
  EXPECT_NEAR(b.rightCentre().norm(), 0.35, 0.01);  // the 35 cm baseline of Fig. 5.12
  for (int i = 0; i < 4; ++i) {
    const Vec3 X_left = b.triangulateInLeft(i);
    const Vec3 d_left = X_left - b.printed[i];
    std::cout << "C" << i + 1 << ": triangulated in the left frame " << X_left.transpose()
              << " m, minus printed " << d_left.transpose() << " m\n";
    // In the left frame every point is off by about half the baseline along x...
    EXPECT_NEAR(d_left.x(), mid.x(), 0.005) << "C" << i + 1;
    EXPECT_GT(d_left.norm(), 0.15) << "C" << i + 1;
    // ...and with the origin moved to the midpoint of the optical centres it agrees.
    const Vec3 d_mid = (X_left - mid) - b.printed[i];
    EXPECT_LT(d_mid.norm(), 0.025) << "C" << i + 1;
  }
}

TEST(BookCorners, TriangulatedCornersMatchThePrintedOnesWithinThePrintedPixelPrecision) {
  const BookCorners b;
  const Vec3 mid = 0.5 * b.rightCentre();
  std::array<Vec3, 4> X;
  double worst = 0.0;
  for (int i = 0; i < 4; ++i) {
    X[i] = b.triangulateInLeft(i) - mid;
    const Vec3 d = X[i] - b.printed[i];
    const double rms_px =
        std::sqrt(reprojectionErrorSq(b.Pl, b.Pr, b.left[i], b.right[i], X[i] + mid) / 4.0);
    std::cout << "C" << i + 1 << ": triangulated (mid-baseline frame) " << X[i].transpose()
              << " m, printed " << b.printed[i].transpose() << " m, difference "
              << (d * 1000.0).transpose() << " mm (|d| " << d.norm() * 1000.0
              << " mm), rms reprojection " << rms_px << " px\n";
    EXPECT_LT(d.norm(), 0.025) << "C" << i + 1;          // 2% of the 1.3 m range, see the header
    EXPECT_LT(std::abs(d.x()), 0.0035) << "C" << i + 1;  // 1 px laterally at 1.3 m
    EXPECT_NEAR(X[i].z(), 1.3, 0.07) << "C" << i + 1;    // "1.3 m in front of the cameras"
    worst = std::max(worst, d.norm());
  }
  std::cout << "worst corner difference " << worst * 1000.0 << " mm\n";
  // Side lengths do not depend on the frame's origin.
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    const double ours = (X[i] - X[j]).norm(), book = (b.printed[i] - b.printed[j]).norm();
    std::cout << "side C" << i + 1 << "C" << j + 1 << ": " << ours << " m, printed " << book
              << " m\n";
    EXPECT_NEAR(ours, book, 0.010) << "C" << i + 1 << "C" << j + 1;
  }
}
