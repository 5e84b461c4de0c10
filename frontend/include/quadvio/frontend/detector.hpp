#pragma once
// Feature detection of the book's VO (§7.1.4.1): Shi-Tomasi corners found separately in each of
// the image's four quadrants, so that features cover the whole view instead of clustering on the
// most textured region.
#include <opencv2/core.hpp>
#include <ostream>
#include <vector>

namespace quadvio {
class ConfigNode;
}

namespace quadvio::frontend {

struct DetectorOptions {
  int max_corners_per_quadrant = 150;  ///< book: 150 candidates per region
  /// At most this many features per quadrant after detection, existing ones included: the best
  /// candidates (by Shi-Tomasi score) fill each quadrant up to it, and a quadrant that already
  /// holds this many is not searched at all. 0 = keep every candidate (the book). LK's cost grows
  /// with the number of features, so this sets the frontend's speed.
  int max_features_per_quadrant = 60;
  double quality_level = 0.01;    ///< relative to the best corner's Shi-Tomasi score
  double min_distance_px = 10.0;  ///< between any two returned features
  int block_size = 3;             ///< px, side of the Shi-Tomasi averaging window
  int border_px = 8;              ///< no features this close to the image edge
  /// Absolute floor on the corner's smaller structure-tensor eigenvalue, in (grey level / px)^2
  /// (central differences averaged over a 7x7 window). quality_level is relative to the best
  /// corner, so on a black, saturated or flat frame it would accept sensor noise; this does not.
  double min_eigen_value = 4.0;

  /// Reads the keys of a `detector:` mapping; absent keys keep the defaults above, unknown keys
  /// and out-of-range values throw ConfigError.
  static DetectorOptions fromConfig(const ConfigNode& node);
};
std::ostream& operator<<(std::ostream& os, const DetectorOptions& o);

/// Corners in `gray` (CV_8UC1), at least min_distance_px from each other and from any of
/// `existing` (features already tracked), at most max_features_per_quadrant per quadrant with the
/// existing ones counted. Output in pixel coordinates, sub-pixel refined, quadrant by quadrant and
/// best first within a quadrant.
/// Throws quadvio::Error for an empty or non-8-bit image.
std::vector<cv::Point2f> detectQuadrantCorners(const cv::Mat& gray, const DetectorOptions& options,
                                               const std::vector<cv::Point2f>& existing = {});

/// Smaller eigenvalue of the 2x2 structure tensor of central-difference gradients averaged over
/// the (2 half_window + 1)^2 window around `p`, in (grey level / px)^2; 0 outside the image.
double structureMinEigenvalue(const cv::Mat& gray, const cv::Point2f& p, int half_window);

}  // namespace quadvio::frontend
