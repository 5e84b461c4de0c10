// Speed of IMU preintegration and of the IMU factor (analytic vs the AutoDiff reference).
//   build-backend/bench/bench_imu
#include <benchmark/benchmark.h>

#include <memory>
#include <random>

#include "backend_test_util.hpp"
#include "imu_factor_reference.hpp"
#include "quadvio/backend/factors/imu_factor.hpp"
#include "quadvio/backend/factors/range_factor.hpp"
#include "quadvio/backend/imu_preintegration.hpp"

#include "bench_main.hpp"

namespace {

using namespace quadvio;
using namespace quadvio::backend;

std::vector<ImuSample> samples(int n) {
  std::mt19937_64 rng(1);
  const quadvio::test::SmoothTrajectory traj;
  return quadvio::test::simulateImu(traj, 0, static_cast<Duration>(n - 1) * 5'000'000, 5'000'000,
                                    ImuBias{}, quadvio::test::eurocNoise(), &rng);
}

// range(0): samples per interval (200 Hz), range(1): 0 = Euler, 1 = midpoint.
void BM_Preintegrate(benchmark::State& state) {
  const auto s = samples(static_cast<int>(state.range(0)));
  PreintegrationOptions o;
  o.method = state.range(1) == 0 ? ImuIntegrationMethod::kEuler : ImuIntegrationMethod::kMidpoint;
  for (auto _ : state) {
    ImuPreintegration p(quadvio::test::eurocNoise(), ImuBias{}, o);
    for (const auto& x : s) p.integrate(x);
    benchmark::DoNotOptimize(p.covariance().data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Preintegrate)->ArgsProduct({{21, 101, 201}, {0, 1}});

void BM_Reintegrate(benchmark::State& state) {
  ImuPreintegration p(quadvio::test::eurocNoise(), ImuBias{});
  for (const auto& x : samples(static_cast<int>(state.range(0)))) p.integrate(x);
  ImuBias b;
  for (auto _ : state) {
    b.gyro_rad_s.x() += 1e-6;
    p.reintegrate(b);
    benchmark::DoNotOptimize(p.deltaR().coeffs().data());
  }
}
BENCHMARK(BM_Reintegrate)->Arg(21)->Arg(201);

struct FactorInput {
  ImuPreintegration pre{quadvio::test::eurocNoise(), ImuBias{}};
  double pose_i[7], pose_j[7], bias_i[6] = {1e-3, -1e-3, 2e-3, 0.01, 0.02, -0.01};
  Vec3 v_i = Vec3(0.3, -0.2, 0.1), v_j;
  FactorInput() {
    for (const auto& x : samples(21)) pre.integrate(x);  // 0.1 s, a 10 Hz keyframe interval
    const SE3 T_i(expSO3(Vec3(0.1, -0.2, 0.3)), Vec3(1, 2, 3));
    const NavState j = pre.predict(T_i, v_i, biasFromBlock(bias_i));
    poseToBlock(T_i, pose_i);
    poseToBlock(j.T_W_B, pose_j);
    v_j = j.v_W + Vec3(0.01, 0, 0);
  }
};

void evaluateFactor(benchmark::State& state, const ceres::CostFunction& f, bool jacobians) {
  FactorInput in;
  const double* params[5] = {in.pose_i, in.v_i.data(), in.bias_i, in.pose_j, in.v_j.data()};
  double r[9], j0[63], j1[27], j2[54], j3[63], j4[27];
  double* jac[5] = {j0, j1, j2, j3, j4};
  for (auto _ : state) {
    f.Evaluate(params, r, jacobians ? jac : nullptr);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(j0);
  }
}

void BM_ImuFactorAnalytic(benchmark::State& state) {
  FactorInput in;
  std::unique_ptr<ImuFactor> f(ImuFactor::Create(in.pre));
  evaluateFactor(state, *f, state.range(0) != 0);
}
BENCHMARK(BM_ImuFactorAnalytic)->Arg(0)->Arg(1);

void BM_ImuFactorAutoDiff(benchmark::State& state) {
  FactorInput in;
  std::unique_ptr<ceres::CostFunction> f(
      quadvio::test::ImuFactorReference::Create(in.pre, in.pre.sqrtInformation()));
  evaluateFactor(state, *f, state.range(0) != 0);
}
BENCHMARK(BM_ImuFactorAutoDiff)->Arg(0)->Arg(1);

void BM_RangeFactor(benchmark::State& state) {
  RangeSample z;
  z.range_m = 1.0;
  const SE3 T_B_U(Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())), Vec3(0, 0, -0.1));
  std::unique_ptr<RangeFactor> f(RangeFactor::Create(z, 50.0, T_B_U));
  double pose[7];
  poseToBlock(SE3(expSO3(Vec3(0.05, -0.04, 1.0)), Vec3(0.1, 0.2, 1.1)), pose);
  const double* params[1] = {pose};
  double r, j[7];
  double* jac[1] = {j};
  for (auto _ : state) {
    f->Evaluate(params, &r, jac);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(j);
  }
}
BENCHMARK(BM_RangeFactor);

}  // namespace

QUADVIO_BENCHMARK_MAIN()
