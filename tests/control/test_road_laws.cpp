// The road laws of §6.3.4: the corrected altitude gains of (6.131), the stability conditions the
// book states after (6.132), (6.138) and (6.145) against Routh-Hurwitz and the roots of the
// linearised closed loops, and the cascade flying QuadModel on an exact image-based state (a
// road along +y_W, the state computed from the truth at 15 Hz) and on a lost one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "poly.hpp"
#include "quad_model.hpp"
#include "quadvio/control/road_controller.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::control;

namespace {
constexpr double kG = 9.81;
constexpr double kF = 615.33303;  // down camera f_x (5.19)
constexpr double kW = 1.52;       // the road's border centre lines
const double kKim = roadKim(kF, kW);

VehicleParams xFlyer() {
  return loadVehicleParams(std::string(QUADVIO_SOURCE_DIR) + "/config/vehicles/x_flyer.yaml");
}
RoadLawParams shipped() {
  return RoadLawParams::loadFile(std::string(QUADVIO_SOURCE_DIR) + "/config/controllers/road.yaml");
}

/// Closed-loop polynomials of the linearised subsystems (highest power first); c = f / z.
std::vector<double> longitudinalPoly(double kp_theta, double kd_theta, double kp_y) {
  // v' = g theta, theta'' = -kd theta' - kp (theta - theta_ref), theta_ref = -k1 c v:
  // s^3 + kd s^2 + kp s + kp kp_y with kp_y = g k1 c (the book prints k_p^y k_p^y).
  return {1.0, kd_theta, kp_theta, kp_theta * kp_y};
}
std::vector<double> lateralPoly(double kp_phi, double kd_phi, double kp_x, double kd_x) {
  // x'' = g phi (the road's right), phi'' = -kd phi' - kp (phi - phi_ref), phi_ref = -kd_x x' -
  // kp_x x with kp_x = k1 c, kd_x = k2 c (6.144): s^4 + kd s^3 + kp s^2 + kp g kd_x s + kp g kp_x.
  return {1.0, kd_phi, kp_phi, kp_phi * kG * kd_x, kp_phi * kG * kp_x};
}
bool bookLongitudinalCondition(double kp_theta, double kd_theta, double kp_y) {
  return kp_theta > 0 && kd_theta > 0 && kp_y > 0 && kd_theta > kp_y;
}
bool bookLateralCondition(double kp_phi, double kd_phi, double kp_x, double kd_x) {
  // The book's condition with its normalised chain (g absorbed into k_p^x, k_d^x).
  const double Kp = kG * kp_x, Kd = kG * kd_x;
  return kp_phi > 0 && kd_phi > 0 && Kp > 0 && Kd > 0 && kd_phi > Kd &&
         kp_phi > kd_phi * kd_phi * Kp / (Kd * (kd_phi - Kd));
}

}  // namespace

TEST(RoadLaws, ShippedFileEqualsTheDefaults) {
  const RoadLawParams a = shipped();
  const RoadLawParams b;
  EXPECT_EQ(a.attitude_rate_hz, b.attitude_rate_hz);
  EXPECT_EQ(a.altitude_kp_1_s2, b.altitude_kp_1_s2);
  EXPECT_EQ(a.altitude_kd_1_s, b.altitude_kd_1_s);
  EXPECT_EQ(a.max_climb_acc_m_s2, b.max_climb_acc_m_s2);
  EXPECT_EQ(a.yaw_k1_1_s2, b.yaw_k1_1_s2);
  EXPECT_EQ(a.yaw_k2_1_s, b.yaw_k2_1_s);
  EXPECT_EQ(a.longitudinal_k1_rad_s_px, b.longitudinal_k1_rad_s_px);
  EXPECT_EQ(a.longitudinal_ki_rad_px, b.longitudinal_ki_rad_px);
  EXPECT_EQ(a.longitudinal_kii_rad_px_s, b.longitudinal_kii_rad_px_s);
  EXPECT_EQ(a.lateral_ki_rad_px_s, b.lateral_ki_rad_px_s);
  EXPECT_NEAR(a.max_integral_tilt_rad, b.max_integral_tilt_rad, 1e-15);
  EXPECT_EQ(a.pitch.kp_1_s2, b.pitch.kp_1_s2);
  EXPECT_EQ(a.pitch.kv_1_s, b.pitch.kv_1_s);
  EXPECT_EQ(a.lateral_k1_rad_px, b.lateral_k1_rad_px);
  EXPECT_EQ(a.lateral_k2_rad_s_px, b.lateral_k2_rad_s_px);
  EXPECT_EQ(a.roll.kp_1_s2, b.roll.kp_1_s2);
  EXPECT_EQ(a.roll.kv_1_s, b.roll.kv_1_s);
  EXPECT_NEAR(a.max_tilt_rad, b.max_tilt_rad, 1e-15);
  EXPECT_THROW(RoadLawParams::fromConfig(ConfigNode::fromString("{attitude_hz: 500, x: 1}", "t")),
               ConfigError);
}

// (6.131) corrected: with k1^omega = kp / K_im and 1/omega = K_im z, the law's acceleration is
// -kp (z - z_ref) - kd z' for any z; the printed k1^omega = K_im kp is off by K_im^2.
TEST(RoadLaws, AltitudeGainsCorrectedGiveTheMetricPd) {
  RoadLawParams p;
  p.max_climb_acc_m_s2 = 9.0;
  const double m = 1.35;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> z(1.5, 3.0), v(-0.5, 0.5);
  for (int i = 0; i < 50; ++i) {
    const double zi = z(rng), zr = z(rng), vi = v(rng);
    const double u = roadAltitudeThrust(p, m, kG, kKim, kKim * zi, kKim * vi, kKim * zr, 0.0, 0.0);
    const double acc = u / m - kG;
    const double want = -p.altitude_kp_1_s2 * (zi - zr) - p.altitude_kd_1_s * vi;
    if (std::abs(want) < p.max_climb_acc_m_s2) {
      EXPECT_NEAR(acc, want, 1e-9);
    }
  }
  // Tilt compensation (6.128): divided by cos(theta) cos(phi).
  const double u0 = roadAltitudeThrust(p, m, kG, kKim, kKim * 2, 0, kKim * 2, 0.1, -0.05);
  EXPECT_NEAR(u0, m * kG / (std::cos(0.1) * std::cos(0.05)), 1e-9);
  // The printed gain would give a loop K_im^2 ~ 1e-6 times too slow.
  EXPECT_LT(kKim * kKim, 1e-5);
}

TEST(RoadLaws, ShippedGainsMeetTheBooksConditionsAndAreHurwitz) {
  const RoadLawParams p = shipped();
  // Altitude and yaw: s^2 + kd s + kp, s^2 + k2 s + k1.
  for (const auto& c : {std::vector<double>{1.0, p.altitude_kd_1_s, p.altitude_kp_1_s2},
                        std::vector<double>{1.0, p.yaw_k2_1_s, p.yaw_k1_1_s2}}) {
    EXPECT_TRUE(test::routhHurwitz(c));
    EXPECT_LT(test::maxRealPart(test::polyRoots(c)), 0.0);
  }
  // Longitudinal and lateral at the flight altitude's f / z, and at 1.5 and 3 m.
  for (double z : {1.5, 2.32, 3.0}) {
    const double c = kF / z;
    const double kp_y = kG * p.longitudinal_k1_rad_s_px * c;
    const auto lon = longitudinalPoly(p.pitch.kp_1_s2, p.pitch.kv_1_s, kp_y);
    EXPECT_TRUE(bookLongitudinalCondition(p.pitch.kp_1_s2, p.pitch.kv_1_s, kp_y)) << z;
    EXPECT_TRUE(test::routhHurwitz(lon)) << z;
    EXPECT_LT(test::maxRealPart(test::polyRoots(lon)), 0.0) << z;
    // With our integral term (not the book's): s^4 + kd s^3 + kp s^2 + kp kp_y s + kp ki_y.
    const double ki_y = kG * p.longitudinal_ki_rad_px * c;
    const std::vector<double> lon_i{1.0, p.pitch.kv_1_s, p.pitch.kp_1_s2, p.pitch.kp_1_s2 * kp_y,
                                    p.pitch.kp_1_s2 * ki_y};
    EXPECT_TRUE(test::routhHurwitz(lon_i)) << z;
    EXPECT_LT(test::maxRealPart(test::polyRoots(lon_i)), 0.0) << z;
    // And with the distance's integral (kii): s^5 + kd s^4 + kp s^3 + kp kp_y s^2 + kp ki_y s +
    // kp kii_y.
    const double kii_y = kG * p.longitudinal_kii_rad_px_s * c;
    const std::vector<double> lon_ii{1.0,
                                     p.pitch.kv_1_s,
                                     p.pitch.kp_1_s2,
                                     p.pitch.kp_1_s2 * kp_y,
                                     p.pitch.kp_1_s2 * ki_y,
                                     p.pitch.kp_1_s2 * kii_y};
    EXPECT_GT(kii_y, 0.0);
    EXPECT_TRUE(test::routhHurwitz(lon_ii)) << z;
    EXPECT_LT(test::maxRealPart(test::polyRoots(lon_ii)), 0.0) << z;
    const double kp_x = p.lateral_k1_rad_px * c, kd_x = p.lateral_k2_rad_s_px * c;
    const auto lat = lateralPoly(p.roll.kp_1_s2, p.roll.kv_1_s, kp_x, kd_x);
    EXPECT_TRUE(bookLateralCondition(p.roll.kp_1_s2, p.roll.kv_1_s, kp_x, kd_x)) << z;
    EXPECT_TRUE(test::routhHurwitz(lat)) << z;
    EXPECT_LT(test::maxRealPart(test::polyRoots(lat)), 0.0) << z;
    // With our integral of varsigma: s^5 + kd s^4 + kp s^3 + kp g kd_x s^2 + kp g kp_x s +
    // kp g ki_x.
    const double ki_x = p.lateral_ki_rad_px_s * c;
    std::vector<double> lat_i = lat;              // the chain times s ...
    lat_i.push_back(p.roll.kp_1_s2 * kG * ki_x);  // ... plus the integral's constant
    EXPECT_GT(ki_x, 0.0);
    EXPECT_TRUE(test::routhHurwitz(lat_i)) << z;
    EXPECT_LT(test::maxRealPart(test::polyRoots(lat_i)), 0.0) << z;
    std::printf(
        "[ figures  ] road laws at z = %.2f m: slowest poles longitudinal %.3f (with the "
        "integrals %.3f), lateral %.3f (%.3f) 1/s\n",
        z, test::maxRealPart(test::polyRoots(lon)), test::maxRealPart(test::polyRoots(lon_ii)),
        test::maxRealPart(test::polyRoots(lat)), test::maxRealPart(test::polyRoots(lat_i)));
  }
}

// The book's conditions after (6.138) and (6.145) are exactly Routh-Hurwitz for these chains:
// random gains, both ways.
TEST(RoadLaws, BooksConditionsAreExactlyHurwitz) {
  std::mt19937 rng(19);
  std::uniform_real_distribution<double> lg(-2.0, 2.5);
  int lon_stable = 0, lon_unstable = 0, lat_stable = 0, lat_unstable = 0;
  for (int i = 0; i < 4000; ++i) {
    const double a = std::pow(10.0, lg(rng)), b = std::pow(10.0, lg(rng)),
                 c = std::pow(10.0, lg(rng) - 1.0), d = std::pow(10.0, lg(rng) - 1.0);
    const bool lon = test::routhHurwitz(longitudinalPoly(a, b, c));
    ASSERT_EQ(lon, bookLongitudinalCondition(a, b, c)) << a << " " << b << " " << c;
    (lon ? lon_stable : lon_unstable)++;
    const bool lat = test::routhHurwitz(lateralPoly(a, b, c, d));
    ASSERT_EQ(lat, bookLateralCondition(a, b, c, d)) << a << " " << b << " " << c << " " << d;
    (lat ? lat_stable : lat_unstable)++;
  }
  // Both outcomes occur (the test can fail).
  EXPECT_GT(lon_stable, 100);
  EXPECT_GT(lon_unstable, 100);
  EXPECT_GT(lat_stable, 100);
  EXPECT_GT(lat_unstable, 100);
}

// The implemented laws linearise to the polynomials above: d(theta_ref)/dV, d(phi_ref)/d(.), and
// the body mapping at road angle 0 and 0.3 rad.
TEST(RoadLaws, LawsLineariseToTheStatedPolynomials) {
  const RoadLawParams p = shipped();
  const double h = 1e-3;
  const double dth =
      (roadForwardTiltReference(p, h, 0) - roadForwardTiltReference(p, -h, 0)) / (2 * h);
  EXPECT_NEAR(dth, -p.longitudinal_k1_rad_s_px, 1e-12);
  const double dphi_s =
      (roadLateralTiltReference(p, h, 0, 0) - roadLateralTiltReference(p, -h, 0, 0)) / (2 * h);
  const double dphi_r =
      (roadLateralTiltReference(p, 0, h, 0) - roadLateralTiltReference(p, 0, -h, 0)) / (2 * h);
  EXPECT_NEAR(dphi_s, -p.lateral_k1_rad_px, 1e-12);
  EXPECT_NEAR(dphi_r, -p.lateral_k2_rad_s_px, 1e-12);
  // The integrals' contributions add unchanged.
  EXPECT_NEAR(roadLateralTiltReference(p, 0, 0, 0, 0.01), 0.01, 1e-15);
  EXPECT_NEAR(roadForwardTiltReference(p, 0, 0, -0.02), -0.02, 1e-15);
  // Body mapping: aligned, pitch is the forward reference and roll the lateral one; turned by a,
  // the wanted acceleration keeps its direction on the ground.
  const Eigen::Vector2d aligned = roadTiltToBody(p, 0.05, -0.03, 0.0);
  EXPECT_NEAR(aligned.y(), 0.05, 1e-15);
  EXPECT_NEAR(aligned.x(), -0.03, 1e-15);
  const double a = 0.3;
  const Eigen::Vector2d turned = roadTiltToBody(p, 0.05, 0.0, a);
  // Forward along the road = body x cos a plus body right... acceleration in body (x fwd, y left)
  // is (g theta, -g phi); rotated back by the body's heading it must be along the road.
  const Eigen::Vector2d acc_B(turned.y(), -turned.x());
  const Eigen::Vector2d road_dir_B(std::cos(a), -std::sin(a));
  EXPECT_NEAR(acc_B.normalized().dot(road_dir_B), 1.0, 1e-12);
  EXPECT_NEAR(acc_B.norm(), 0.05, 1e-12);
}

namespace {

/// The exact image-based state of a road along +y_W with its barrier at x_W = 0.
RoadState exactState(Timestamp t, const test::QuadState& x) {
  RoadState s;
  s.t_ns = t;
  s.status = VisionStatus::kOk;
  s.K_im_1_px_m = kKim;
  const double z = x.p_W.z();
  s.inv_omega_1_px = kKim * z;
  s.inv_omega_rate_1_px_s = kKim * x.v_W.z();
  s.varsigma_px = kF * x.p_W.x() / z;
  s.varsigma_rate_px_s = kF * x.v_W.x() / z;
  s.forward_flow_px_s = kF * x.v_W.y() / z;
  s.road_angle_rad = wrapAngle(rollPitchYawFromRotation(x.q_W_B.toRotationMatrix()).z() - M_PI / 2);
  s.flow_valid = true;
  return s;
}

struct RoadRun {
  double lateral_m, along_m, z_m, yaw_rad, v_forward_m_s, max_tilt_deg;
  bool finite;
};

/// `lost`: the state says lost; `with_range`: it carries the altimeter's exact height and rate;
/// `controller_mass_scale`: the controller believes the vehicle this much heavier (a thrust
/// mismatch the open-loop hover thrust cannot hold).
/// `attitude_bias_rad`: the attitude sensor's roll and pitch read this much high (a standing
/// error the position-like terms must take up); `params`: the laws (default the shipped ones).
RoadRun flyRoad(test::QuadState x, const RoadSetpoint& sp, double duration_s, bool lost,
                bool with_range = false, double controller_mass_scale = 1.0,
                const Eigen::Vector2d& attitude_bias_rad = Eigen::Vector2d::Zero(),
                const RoadLawParams& params = shipped()) {
  const VehicleParams v = xFlyer();
  VehicleParams believed = v;
  believed.mass_kg *= controller_mass_scale;
  RoadFlightController fc(params, believed);
  const Quat q_bias = Quat(Eigen::AngleAxisd(attitude_bias_rad.y(), Vec3::UnitY())) *
                      Quat(Eigen::AngleAxisd(attitude_bias_rad.x(), Vec3::UnitX()));
  test::QuadModel model(v, kG);
  RoadState state;
  RoadRun r{0, 0, 0, 0, 0, 0, true};
  const Duration dt = fromMilliseconds(1);
  const Duration vision = static_cast<Duration>(1e9 / 15.0);
  Timestamp next_vision = 0;
  for (Timestamp t = 0; t < fromSeconds(duration_s); t += dt) {
    if (t >= next_vision) {
      state = exactState(t, x);
      if (lost) state.status = VisionStatus::kLost;
      state.range_valid = with_range;
      state.range_height_m = with_range ? x.p_W.z() : 0.0;
      state.range_rate_m_s = with_range ? x.v_W.z() : 0.0;
      next_vision += vision;
    }
    AttitudeState att;
    att.t_ns = t;
    att.q_W_B = x.q_W_B * q_bias;
    att.omega_B_rad_s = x.omega_B;
    const FlightCommand c = fc.update(t, state, att, sp);
    model.step(&x, c.rotor_speed_rad_s, 1e-3);
    const Vec3 rpy = rollPitchYawFromRotation(x.q_W_B.toRotationMatrix());
    r.max_tilt_deg =
        std::max(r.max_tilt_deg, std::max(std::abs(rpy.x()), std::abs(rpy.y())) * 180 / M_PI);
    r.finite = r.finite && x.p_W.allFinite() && std::isfinite(c.thrust_cmd_N);
  }
  r.lateral_m = x.p_W.x();
  r.along_m = x.p_W.y();
  r.z_m = x.p_W.z();
  r.yaw_rad = rollPitchYawFromRotation(x.q_W_B.toRotationMatrix()).z();
  r.v_forward_m_s = x.v_W.y();
  return r;
}

test::QuadState hoverAt(const Vec3& p, double yaw) {
  test::QuadState x;
  x.p_W = p;
  x.q_W_B = Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
  const VehicleParams v = xFlyer();
  const double w = std::sqrt(v.mass_kg * kG / (4 * v.thrust_coeff));
  x.rotor_rad_s = Eigen::Vector4d::Constant(w);
  return x;
}

}  // namespace

// From 0.3 m beside the barrier, 0.2 m low and turned 10 deg: the laws bring varsigma, 1/omega
// and the road angle to their set-points and the forward flow speed to 120 px/s.
TEST(RoadLaws, CascadeConvergesOnAnExactImageState) {
  const double z_ref = 2.3;
  RoadSetpoint sp;
  sp.inv_omega_1_px = kKim * z_ref;
  sp.forward_flow_px_s = 120.0;
  const RoadRun r = flyRoad(hoverAt(Vec3(0.3, 0.0, 2.1), M_PI / 2 + 0.17), sp, 25.0, false);
  std::printf(
      "[ figures  ] road cascade after 25 s: lateral %.4f m, z %.4f m, yaw err %.3f deg, "
      "forward %.4f m/s (want %.4f), max tilt %.2f deg\n",
      r.lateral_m, r.z_m, (r.yaw_rad - M_PI / 2) * 180 / M_PI, r.v_forward_m_s, 120.0 * z_ref / kF,
      r.max_tilt_deg);
  EXPECT_TRUE(r.finite);
  EXPECT_LT(std::abs(r.lateral_m), 0.02);
  EXPECT_NEAR(r.z_m, z_ref, 0.01);
  EXPECT_NEAR(r.yaw_rad, M_PI / 2, 0.01);
  EXPECT_NEAR(r.v_forward_m_s, 120.0 * z_ref / kF, 0.02 * 120.0 * z_ref / kF);
  EXPECT_LT(r.max_tilt_deg, 11.0);
}

// An attitude sensor reading 0.5 deg high in roll and pitch: the vehicle must tilt that much
// the other way to hold the PD's zero, so the book's PD (6.143) stands off the barrier by
// b / (k1 f/z) and our distance PD (ki) off its start by b / (ki f/z); the integrals (ours, not
// the book's) take the bias up and bring both back.
TEST(RoadLaws, IntegralsTakeUpAStandingAttitudeBias) {
  const double z = 2.3;
  RoadSetpoint sp;
  sp.inv_omega_1_px = kKim * z;
  const Eigen::Vector2d bias(0.5 * M_PI / 180, 0.5 * M_PI / 180);
  const test::QuadState start = hoverAt(Vec3(0.0, 0.0, z), M_PI / 2);
  RoadLawParams pd = shipped();
  pd.lateral_ki_rad_px_s = 0.0;
  pd.longitudinal_kii_rad_px_s = 0.0;
  const RoadRun without = flyRoad(start, sp, 40.0, false, false, 1.0, bias, pd);
  const RoadRun with = flyRoad(start, sp, 40.0, false, false, 1.0, bias);
  const RoadLawParams p = shipped();
  const double c = kF / z;
  const double lateral_pred = std::tan(bias.x()) / (p.lateral_k1_rad_px * c);
  const double along_pred = std::tan(bias.y()) / (p.longitudinal_ki_rad_px * c);
  std::printf(
      "[ figures  ] attitude bias 0.5 deg, 40 s: lateral %.4f m, along %.4f m without the "
      "integrals (predicted %.4f, %.4f m); %.4f, %.4f m with them\n",
      without.lateral_m, without.along_m, lateral_pred, along_pred, with.lateral_m, with.along_m);
  EXPECT_TRUE(without.finite && with.finite);
  // Without: the standing offsets, of the predicted size (signs depend on the bias' sense).
  EXPECT_NEAR(std::abs(without.lateral_m), lateral_pred, 0.15 * lateral_pred);
  EXPECT_NEAR(std::abs(without.along_m), along_pred, 0.15 * along_pred);
  // With: under a tenth of them, and the altitude as before.
  EXPECT_LT(std::abs(with.lateral_m), 0.1 * lateral_pred);
  EXPECT_LT(std::abs(with.along_m), 0.1 * along_pred);
  EXPECT_NEAR(with.z_m, z, 0.01);
}

// The integrals grow under a standing error, and a lost stretch clears them: the first reference
// after the road is back is that of a fresh controller (no wound-up tilt carried over the gap).
TEST(RoadLaws, ALostStretchClearsTheIntegrals) {
  const VehicleParams v = xFlyer();
  RoadSetpoint sp;
  sp.inv_omega_1_px = kKim * 2.3;
  RoadState s;
  s.status = VisionStatus::kOk;
  s.K_im_1_px_m = kKim;
  s.inv_omega_1_px = kKim * 2.3;
  s.varsigma_px = 40.0;        // 15 cm right of the barrier
  s.forward_flow_px_s = 10.0;  // creeping forward
  s.flow_valid = true;
  AttitudeState att;
  att.q_W_B = Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  const auto feed = [&](RoadFlightController& fc, Timestamp t, VisionStatus status) {
    s.t_ns = t;
    s.status = status;
    att.t_ns = t;
    return fc.update(t, s, att, sp);
  };
  const Duration frame = static_cast<Duration>(1e9 / 15.0);
  RoadFlightController fc(shipped(), v);
  Timestamp t = 0;
  const FlightCommand first = feed(fc, t, VisionStatus::kOk);
  FlightCommand c = first;
  for (int k = 1; k <= 150; ++k) c = feed(fc, t += frame, VisionStatus::kOk);  // 10 s
  // Both integrals have pushed the references beyond the PD's (towards the barrier, backwards).
  EXPECT_GT(std::abs(c.rpy_ref_rad.x()), std::abs(first.rpy_ref_rad.x()) + 1e-3);
  EXPECT_GT(std::abs(c.rpy_ref_rad.y()), 1e-3);
  for (int k = 0; k < 5; ++k) feed(fc, t += frame, VisionStatus::kLost);
  const FlightCommand back = feed(fc, t += frame, VisionStatus::kOk);
  RoadFlightController fresh(shipped(), v);
  const FlightCommand ref = feed(fresh, 0, VisionStatus::kOk);
  EXPECT_NEAR(back.rpy_ref_rad.x(), ref.rpy_ref_rad.x(), 1e-12);
  EXPECT_NEAR(back.rpy_ref_rad.y(), ref.rpy_ref_rad.y(), 1e-12);
}

// A lost state: level attitude and hover thrust, the yaw rate damped; no NaN.
TEST(RoadLaws, LostStateHoldsLevelAndAltitude) {
  RoadSetpoint sp;
  sp.inv_omega_1_px = kKim * 2.3;
  const RoadRun r = flyRoad(hoverAt(Vec3(0.3, 0.0, 2.3), M_PI / 2), sp, 3.0, true);
  EXPECT_TRUE(r.finite);
  EXPECT_LT(r.max_tilt_deg, 0.5);
  EXPECT_NEAR(r.z_m, 2.3, 0.05);
  EXPECT_NEAR(r.lateral_m, 0.3, 0.01);
}

// The road lost with a 1 % thrust mismatch: the hover thrust alone climbs (as the Bullet vehicle
// did over road_follow_dark's patch); on the altimeter the PD holds the altitude where the road
// was lost, up to its steady offset g d / ((1 + d) kp) = 2.4 cm for d = 1 %, still level.
TEST(RoadLaws, LostStateHoldsTheAltitudeOnTheAltimeter) {
  RoadSetpoint sp;
  sp.inv_omega_1_px = kKim * 2.3;
  const test::QuadState start = hoverAt(Vec3(0.3, 0.0, 2.3), M_PI / 2);
  const RoadRun open = flyRoad(start, sp, 3.0, true, false, 1.01);
  const RoadRun held = flyRoad(start, sp, 3.0, true, true, 1.01);
  std::printf(
      "[ figures  ] road lost 3 s, controller mass +1 %%: z %.3f m on the hover thrust, "
      "%.3f m on the altimeter (from 2.3 m)\n",
      open.z_m, held.z_m);
  EXPECT_GT(open.z_m, 2.3 + 0.3);  // 0.01 g for 3 s: about 0.44 m up
  EXPECT_TRUE(held.finite);
  EXPECT_NEAR(held.z_m, 2.3, 0.05);
  EXPECT_LT(held.max_tilt_deg, 0.5);
  EXPECT_NEAR(held.lateral_m, 0.3, 0.01);
}
