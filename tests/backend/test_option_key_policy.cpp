// The backend's option files follow the one key policy (docs/config.md, "Key policy"): every key
// optional with the shipped value as the default in code, unknown keys and wrong types errors.
#include "../config_key_policy.hpp"
#include "quadvio/backend/filters/book_filters.hpp"
#include "quadvio/backend/pad/pad_estimator.hpp"
#include "quadvio/backend/road/road_estimator.hpp"
#include "quadvio/backend/sliding_window.hpp"

namespace quadvio::backend {
namespace {

std::string bookFilter(const std::string& path) {
  const auto f = loadBookFilter(path);
  return f->describe() + f->inputOptions().imu_gate.describe();
}

std::string pad(const std::string& path) {
  const PadEstimatorOptions o = loadPadEstimatorOptions(path);
  PadEstimatorOptions k = o;
  k.mode = "kalman";  // describe() prints the kalman section in kalman mode only
  return o.describe() + k.describe();
}

std::string road(const std::string& path) {
  const RoadEstimatorOptions o = loadRoadEstimatorOptions(path);
  const UltrasonicOptions& u = o.ultrasonic;
  return test::printedValues(o.centre_width_m, o.rate_filter_tau_s, o.hold_s, o.flow_max_age_s,
                             o.use_degraded, o.attitude_max_age_s, u.enabled, u.t_B_U_m.transpose(),
                             u.floor_z_W_m, u.min_range_m, u.max_range_m, u.max_tilt_deg,
                             u.max_innovation_m, u.relock_after_samples, u.relock_consistency_m,
                             u.max_age_s);
}

class BackendKeyPolicy : public ::testing::TestWithParam<test::KeyPolicyCase> {};

TEST_P(BackendKeyPolicy, EveryKeyOptionalDefaultsAreTheShippedFileUnknownKeysAndTypesFail) {
  test::expectKeyPolicy(GetParam());
}

const auto kSlidingWindow = [](const std::string& p) {
  return loadSlidingWindowOptions(p).describe();
};

INSTANTIATE_TEST_SUITE_P(
    ShippedFiles, BackendKeyPolicy,
    ::testing::Values(
        test::KeyPolicyCase{"config/estimators/sliding_window.yaml", kSlidingWindow,
                            "estimator: sliding_window\n"},
        test::KeyPolicyCase{"config/estimators/full_batch.yaml", kSlidingWindow, std::nullopt},
        test::KeyPolicyCase{"config/estimators/kalman.yaml", bookFilter, "estimator: kalman\n"},
        test::KeyPolicyCase{"config/estimators/luenberger.yaml", bookFilter,
                            "estimator: luenberger\n"},
        test::KeyPolicyCase{"config/estimators/complementary.yaml", bookFilter,
                            "estimator: complementary\n"},
        test::KeyPolicyCase{"config/estimators/kalman_book.yaml", bookFilter, std::nullopt},
        test::KeyPolicyCase{"config/estimators/pad.yaml", pad, "estimator: pad\n"},
        test::KeyPolicyCase{"config/estimators/pad_kf.yaml", pad, std::nullopt},
        test::KeyPolicyCase{"config/estimators/road.yaml", road, "estimator: road\n"}),
    test::keyPolicyCaseName);

}  // namespace
}  // namespace quadvio::backend
