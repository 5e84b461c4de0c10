// The commands' evaluation and output layer (apps/src/evaluation.hpp) against figures worked out
// by hand: RMSE, NEES, ATE after alignment, the settling cut, the failure rule and the formats.
#include "evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "closed_loop.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {
namespace {

// Truth on a circle of radius 1 m at 1 rad/s, one frame every 0.1 s; the estimate `dp` and `dv`
// off the truth.
std::vector<EstimatePair> circle(int frames, const Vec3& dp, const Vec3& dv) {
  std::vector<EstimatePair> pairs;
  for (int k = 0; k < frames; ++k) {
    const double t = 0.1 * k;
    EstimatePair p;
    p.truth.t_ns = fromSeconds(t);
    p.truth.T_W_B =
        SE3(Quat(Eigen::AngleAxisd(t, Vec3::UnitZ())), Vec3(std::cos(t), std::sin(t), 1.0));
    p.truth.v_W_m_s = Vec3(-std::sin(t), std::cos(t), 0.0);
    p.truth.status = StateEstimate::Status::kTracking;
    p.estimate = p.truth;
    p.estimate.T_W_B = SE3(p.truth.T_W_B.quaternion(), p.truth.T_W_B.translation() + dp);
    p.estimate.v_W_m_s += dv;
    pairs.push_back(p);
  }
  return pairs;
}

// Moves the estimate `d` further off.
void shift(EstimatePair& p, const Vec3& d) {
  p.estimate.T_W_B = SE3(p.estimate.T_W_B.quaternion(), p.estimate.T_W_B.translation() + d);
}

TEST(Evaluation, RmseOfAConstantOffsetAndAnAteThatTheAlignmentRemoves) {
  const auto pairs = circle(40, Vec3(0.3, -0.4, 0.0), Vec3(0.0, 0.2, 0.0));
  const EstimateErrors e = estimateErrors(pairs, 0);
  EXPECT_EQ(e.frames, 40);
  EXPECT_FALSE(e.non_finite);
  EXPECT_NEAR(e.pos_rmse_m, 0.5, 1e-12);
  EXPECT_NEAR(e.vel_rmse_mps, 0.2, 1e-12);
  EXPECT_NEAR(e.max_position_error_m, 0.5, 1e-12);
  // A constant translation is what the position-yaw alignment takes out.
  EXPECT_NEAR(e.ate_m, 0.0, 1e-9);
  EXPECT_TRUE(std::isnan(e.nees_pos));  // no covariance
  EXPECT_FALSE(runFailed(e, false));
}

TEST(Evaluation, NeesOfTheStatedCovariance) {
  auto pairs = circle(10, Vec3(0.1, 0.0, 0.2), Vec3::Zero());
  for (EstimatePair& p : pairs) {
    StateEstimate::Covariance P = StateEstimate::Covariance::Identity();
    P.topLeftCorner<3, 3>() = Vec3(0.01, 1.0, 0.04).asDiagonal();
    p.estimate.covariance = P;
  }
  // dp' P^-1 dp = 0.1^2 / 0.01 + 0.2^2 / 0.04 = 2.
  EXPECT_NEAR(estimateErrors(pairs, 0).nees_pos, 2.0, 1e-12);
}

TEST(Evaluation, FramesBeforeTheSettlingTimeOrUninitialisedDoNotCount) {
  auto pairs = circle(30, Vec3(0.1, 0.0, 0.0), Vec3::Zero());
  for (int k = 0; k < 10; ++k) {  // the first second: 5 m off
    shift(pairs[k], Vec3(5.0, 0.0, 0.0));
  }
  pairs[20].estimate.status = StateEstimate::Status::kNotInitialised;
  shift(pairs[20], Vec3(9.0, 0.0, 0.0));
  const EstimateErrors e = estimateErrors(pairs, fromSeconds(1.0));
  EXPECT_EQ(e.frames, 19);
  EXPECT_NEAR(e.pos_rmse_m, 0.1, 1e-12);
  EXPECT_FALSE(runFailed(e, false));
  const EstimateErrors all = estimateErrors(pairs, 0);
  EXPECT_EQ(all.frames, 29);
  EXPECT_TRUE(runFailed(all, false));  // 5.1 m off in the first second
}

TEST(Evaluation, TheFailureRule) {
  EXPECT_FALSE(runFailed(estimateErrors(circle(10, Vec3(2.0, 0, 0), Vec3::Zero()), 0), false));
  EXPECT_TRUE(runFailed(estimateErrors(circle(10, Vec3(2.01, 0, 0), Vec3::Zero()), 0), false));
  EXPECT_TRUE(runFailed(estimateErrors(circle(10, Vec3::Zero(), Vec3::Zero()), 0), true));
  EXPECT_TRUE(runFailed(estimateErrors({}, 0), false));  // never an estimate
  auto pairs = circle(10, Vec3::Zero(), Vec3::Zero());
  shift(pairs[4], Vec3(NAN, 0.0, 0.0));
  const EstimateErrors e = estimateErrors(pairs, 0);
  EXPECT_TRUE(e.non_finite);
  EXPECT_EQ(e.frames, 9);
  EXPECT_TRUE(runFailed(e, false));
  EXPECT_FALSE(estimatesFinite(pairs));
  EXPECT_TRUE(estimatesFinite(circle(3, Vec3::Zero(), Vec3::Zero())));
  // Under three frames there is no ATE (NaN, null in the JSON).
  EXPECT_TRUE(std::isnan(estimateErrors(circle(2, Vec3::Zero(), Vec3::Zero()), 0).ate_m));
}

TEST(Evaluation, NumbersTimingsAndStatusNames) {
  EXPECT_TRUE(jsonNumber(NAN).is_null());
  EXPECT_TRUE(jsonNumber(INFINITY).is_null());
  EXPECT_EQ(jsonNumber(1.5).get<double>(), 1.5);
  EXPECT_TRUE(std::isnan(numberFromJson(nullptr)));
  EXPECT_EQ(numberFromJson(jsonNumber(-2.25)), -2.25);
  EXPECT_EQ(medianAndP99({4.0, 1.0, 3.0, 2.0}), std::make_pair(2.5, 4.0));
  EXPECT_EQ(medianAndP99({}), std::make_pair(0.0, 0.0));
  EXPECT_EQ(medianP99Json({1.0, 2.0, 6.0}).dump(), R"({"median":2.0,"p99":6.0,"mean":3.0})");
  EXPECT_EQ(medianP99Json({}).dump(), R"({"median":0.0,"p99":0.0,"mean":0.0})");
  EXPECT_EQ(statusName(VisionStatus::kOk), "ok");
  EXPECT_EQ(statusName(VisionStatus::kDegraded), "degraded");
  EXPECT_EQ(statusName(VisionStatus::kPredicted), "predicted");
  EXPECT_EQ(statusName(VisionStatus::kLost), "lost");
  std::string names;
  for (const StateEstimate::Status s : kAllStatuses) names += toString(s) + " ";
  EXPECT_EQ(names, "not_initialised tracking degraded lost reinitialising ");
}

TEST(Evaluation, TableRows) {
  EXPECT_EQ(tableRow("estimator", 10, std::vector<std::string>{"a", "bb"}, 5),
            "estimator      a    bb\n");
  EXPECT_EQ(tableRow("kalman", 8, std::vector<double>{1.0, NAN, -0.12346}, 8),
            "kalman     1.0000        -  -0.1235\n");
}

TEST(Evaluation, JsonFiles) {
  const auto dir = std::filesystem::temp_directory_path() / "quadvio_test_evaluation";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "x.json").string();
  nlohmann::ordered_json j;
  j["b"] = 1;
  j["a"] = {1, 2};
  writeJsonFile(path, j, -1);
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  EXPECT_EQ(s.str(), "{\"b\":1,\"a\":[1,2]}\n");
  EXPECT_THROW(writeJsonFile((dir / "no" / "such" / "x.json").string(), j), Error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace quadvio::apps
