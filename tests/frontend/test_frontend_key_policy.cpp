// The frontend's option files follow the backend's key policy (docs/config.md, "Key policy").
#include "../config_key_policy.hpp"
#include "quadvio/frontend/landing_pad.hpp"
#include "quadvio/frontend/road_detector.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"

namespace quadvio::frontend {
namespace {

template <typename Options>
std::string printed(const std::string& path) {
  return test::printedValues(Options::loadFile(path));
}

std::string roadDetector(const std::string& path) {
  const RoadDetectorOptions o = RoadDetectorOptions::loadFile(path);
  return test::printedValues(o.tau_r, o.tau_b, o.gaussian_sigma_px, o.downsample, o.hough_votes,
                             o.hough_theta_deg, o.max_angle_deg, o.parallel_deg, o.merge_px,
                             o.border_ratio, o.barrier_ratio, o.ratio_tolerance, o.min_omega_px);
}

class FrontendKeyPolicy : public ::testing::TestWithParam<test::KeyPolicyCase> {};

TEST_P(FrontendKeyPolicy, EveryKeyOptionalDefaultsAreTheShippedFileUnknownKeysAndTypesFail) {
  test::expectKeyPolicy(GetParam());
}

INSTANTIATE_TEST_SUITE_P(
    ShippedFiles, FrontendKeyPolicy,
    ::testing::Values(test::KeyPolicyCase{"config/frontend/down_camera.yaml",
                                          printed<LandingPadTrackerOptions>, "{}\n"},
                      test::KeyPolicyCase{"config/frontend/road.yaml", roadDetector, "{}\n"},
                      // Variants for other cameras and inputs list only the keys they change.
                      test::KeyPolicyCase{"config/frontend/book_376x240.yaml",
                                          printed<FrontendOptions>, std::nullopt},
                      test::KeyPolicyCase{"config/frontend/sim_features.yaml",
                                          printed<FrontendOptions>, std::nullopt}),
    test::keyPolicyCaseName);

}  // namespace
}  // namespace quadvio::frontend
