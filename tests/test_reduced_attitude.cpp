// Tests of reduced_attitude.hpp: the relaxed-hover equilibrium of the X450 after the loss
// of each rotor, solved here by Newton's method on the rigid-body equations (independent
// of the law: thrust balance and omega x (J omega + h_r) = tau(f) with omega = r n_bar),
// is the law's steady state in closed loop on the simulated plant (gyroscopic terms, motor
// lag); a perturbed start returns to it; bad inputs give finite outputs and status bits;
// the switching wrapper and the rotor-speed loss check follow their contracts.

#include "quadftc/reduced_attitude.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/sim/plant.hpp"
#include "quadftc/sim/spinning_flight.hpp"
#include "test_support.hpp"

namespace {

using quadftc::Mat4;
using quadftc::Quat;
using quadftc::Vec3;
using quadftc::Vec4;

struct Airframe {
  double m, g, rho, kappa, jr, arm;
  Eigen::Vector3d j;
};
Airframe x450() { return {2.0843, 9.8, 1.6575e-5, 1.4232e-7, 1.287e-4, 0.225, {0.01731, 0.01977, 0.03026}}; }

struct Equilibrium {
  Eigen::Vector4d sq;  // squared rotor speeds
  double r = 0.0;      // spin rate about n [rad/s]
  Eigen::Vector3d n;   // primary axis, body
  bool ok = false;
};

// Quad X in PX4 order (1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW).
Equilibrium solve_equilibrium(const Airframe& a, int lost, double tilt_rad, double r_guess) {
  const double s2 = a.arm / std::sqrt(2.0);
  const double x[4] = {s2, -s2, s2, -s2}, y[4] = {s2, -s2, -s2, s2}, sg[4] = {1, 1, -1, -1};
  Eigen::Vector3d away(-x[lost], -y[lost], 0.0);
  away.normalize();
  const Eigen::Vector3d n = std::sin(tilt_rad) * away - std::cos(tilt_rad) * Eigen::Vector3d::UnitZ();
  int rem[3], k = 0;
  for (int s = 0; s < 4; ++s) {
    if (s != lost) rem[k++] = s;
  }
  const auto residual = [&](const Eigen::Vector4d& u) {
    Eigen::Vector3d tau = Eigen::Vector3d::Zero();
    double total = 0.0, hz = 0.0;
    for (int i = 0; i < 3; ++i) {
      const int s = rem[i];
      const double f = a.rho * u(i);
      tau += Eigen::Vector3d(-y[s] * f, x[s] * f, sg[s] * a.kappa * u(i));
      total += f;
      hz -= a.jr * sg[s] * std::sqrt(std::max(u(i), 0.0));  // CCW spin vector along -z_B
    }
    const Eigen::Vector3d w = u(3) * n;
    Eigen::Vector4d res;
    res(0) = (total * (-n.z()) - a.m * a.g) / (a.m * a.g);
    res.tail<3>() = w.cross(a.j.cwiseProduct(w) + Eigen::Vector3d(0, 0, hz)) - tau;
    return res;
  };
  const double third = a.m * a.g / (3.0 * a.rho);
  Eigen::Vector4d u(third, third, third, r_guess);
  for (int it = 0; it < 60; ++it) {
    const Eigen::Vector4d f0 = residual(u);
    Eigen::Matrix4d jac;
    for (int j = 0; j < 4; ++j) {
      Eigen::Vector4d du = u;
      const double h = 1e-6 * std::max(1.0, std::abs(u(j)));
      du(j) += h;
      jac.col(j) = (residual(du) - f0) / h;
    }
    u -= jac.fullPivLu().solve(f0);
  }
  Equilibrium e;
  e.sq.setZero();
  for (int i = 0; i < 3; ++i) e.sq(rem[i]) = u(i);
  e.r = u(3);
  e.n = n;
  e.ok = residual(u).norm() < 1e-9 && u.head<3>().minCoeff() > 0.0;
  return e;
}

// Closed loop: plant (X450, rotor inertia, 20 ms lag, ESC dead zone), law through
// AttitudeLoop::step_state with the true state, started at `x0` with rotor speeds `speed0`.
struct HoldResult {
  Eigen::Vector4d speed;
  Eigen::Vector3d rate;
  double axis_error_rad;
  double altitude_error_m;
};

HoldResult fly(int lost, double tilt, const quadftc::sim::RigidBodyState<double>& x0, const Vec4<double>& speed0,
               double seconds) {
  const auto v = quadftc::presets::rflysim_x450<double>();
  const Mat4<double> mix = quadftc::x_mixer(v);
  auto pp = quadftc::sim::plant_params<double>(v, mix, 4, 0.3);
  pp.body.rotor_inertia_kgm2 = quadftc::presets::rflysim_x450_rotor_inertia_kgm2<double>();
  pp.motors.time_constant_up_s = pp.motors.time_constant_down_s = 0.02;
  pp.motors.speed_min = 0.0;
  quadftc::sim::FaultSchedule<double, 4> faults{};
  faults.rotor[static_cast<std::size_t>(lost)] = quadftc::sim::complete_loss<double>(0.0);
  quadftc::sim::Plant<double, 4> plant(pp, faults);
  plant.reset(x0, speed0);
  auto gains = quadftc::default_reduced_attitude_gains<double>();
  gains.tilt_rad = tilt;
  const quadftc::ReducedAttitude<double> law(v, gains, mix, pp.body.rotor_inertia_kgm2, lost);
  auto ap = quadftc::allocator_params<double>(v);
  ap.omega_sq_min = 0.0;
  quadftc::AttitudeLoop<double, quadftc::ReducedAttitude<double>> loop(
      law, ap, quadftc::RotorOutput<double>(quadftc::presets::rflysim_x450_pwm<double>(), 0.0, v.rotor_speed_max));
  quadftc::Setpoint<double> sp;
  sp.attitude = Quat<double>::Identity();
  sp.position_z_m = x0.position_m.z();
  const double stop_sq = v.rotor_speed_min * v.rotor_speed_min;
  const int steps = static_cast<int>(seconds * 1000.0);
  for (int k = 0; k < steps; ++k) {
    const auto& x = plant.state();
    const quadftc::VehicleState<double> st{x.attitude, x.body_rate_rad_s, x.position_m.z(), x.velocity_mps.z()};
    const auto out = loop.step_state(st, sp, 1e-3);
    Vec4<double> applied = out.omega_sq;
    for (int s = 0; s < 4; ++s) {
      if (applied(s) < stop_sq) applied(s) = 0.0;
    }
    (void)plant.command(applied);
    plant.step(1e-3);
  }
  const auto& y = plant.state();
  const Vec3<double> axis = quadftc::rotation_matrix<double>(y.attitude) * loop.controller().primary_axis();
  return {plant.rotors().speed(), y.body_rate_rad_s, std::acos(std::min(1.0, -axis.z())),
          y.position_m.z() - x0.position_m.z()};
}

constexpr double kTilt = 15.0 * 3.14159265358979323846 / 180.0;

quadftc::sim::RigidBodyState<double> equilibrium_state(const Equilibrium& e) {
  quadftc::sim::RigidBodyState<double> x0;
  x0.position_m = Vec3<double>(0, 0, -10);
  x0.attitude = Quat<double>::FromTwoVectors(e.n, Vec3<double>(0, 0, -1));  // n_bar points up
  x0.body_rate_rad_s = e.r * e.n;
  return x0;
}

TEST(ReducedAttitude, AnalyticEquilibriumIsTheClosedLoopSteadyStateForEachRotor) {
  for (int lost = 0; lost < 4; ++lost) {
    // CCW rotors 1, 2 lost: the CW pair dominates the drag, the body spins CCW (r > 0).
    const Equilibrium e = solve_equilibrium(x450(), lost, kTilt, lost < 2 ? 30.0 : -30.0);
    ASSERT_TRUE(e.ok) << "rotor " << lost + 1;
    EXPECT_EQ(e.sq(lost), 0.0);
    const HoldResult h = fly(lost, kTilt, equilibrium_state(e), e.sq.cwiseSqrt(), 5.0);
    for (int s = 0; s < 4; ++s) {
      EXPECT_NEAR(h.speed(s), std::sqrt(e.sq(s)), 2.0) << "rotor " << lost + 1 << ", speed " << s + 1;
    }
    EXPECT_NEAR(h.rate.dot(e.n), e.r, 0.05) << "rotor " << lost + 1;
    EXPECT_LT(h.axis_error_rad, 1e-3);
    EXPECT_LT(std::abs(h.altitude_error_m), 0.01);
    // Several rev/s, below the MPU-9250's 2000 deg/s on the body z axis.
    EXPECT_GT(std::abs(e.r), 2.0 * 2.0 * 3.14159265358979323846);
    EXPECT_LT(std::abs(h.rate.z()), 34.9);
  }
}

TEST(ReducedAttitude, PerturbedStartReturnsToTheEquilibrium) {
  const Equilibrium e = solve_equilibrium(x450(), 0, kTilt, 30.0);
  ASSERT_TRUE(e.ok);
  quadftc::sim::RigidBodyState<double> x0 = equilibrium_state(e);
  x0.attitude = x0.attitude * Quat<double>(Eigen::AngleAxisd(0.1, Vec3<double>::UnitX()));  // 5.7 deg off
  x0.body_rate_rad_s *= 0.8;                                                                // 20 % slow
  const HoldResult h = fly(0, kTilt, x0, e.sq.cwiseSqrt(), 8.0);
  EXPECT_LT(h.axis_error_rad, 0.5 * 3.14159265358979323846 / 180.0);
  EXPECT_NEAR(h.rate.dot(e.n), e.r, 0.05 * std::abs(e.r));
  EXPECT_LT(std::abs(h.altitude_error_m), 0.1);
}

template <typename Scalar>
class ReducedAttitudeTyped : public ::testing::Test {};
TYPED_TEST_SUITE(ReducedAttitudeTyped, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(ReducedAttitudeTyped, LevelHoverDemandUsesThreeRotorsAndZeroForTheLostOne) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const Mat4<S> mix = quadftc::x_mixer(v);
  quadftc::ReducedAttitude<S> law(v, quadftc::default_reduced_attitude_gains<S>(), mix, S(0), 2);
  EXPECT_EQ(law.status(), quadftc::Status::ok);
  // Primary axis: unit, tilted 20 deg from -z_B toward the rotor opposite motor 3 (motor 4, rear-right).
  const Vec3<S> n = law.primary_axis();
  EXPECT_NEAR(static_cast<double>(n.norm()), 1.0, 1e-6);
  EXPECT_NEAR(static_cast<double>(-n.z()), std::cos(20.0 * 3.14159265358979323846 / 180.0), 1e-5);
  EXPECT_LT(static_cast<double>(n.x()), 0.0);
  EXPECT_GT(static_cast<double>(n.y()), 0.0);
  // At n_bar = up, at rest, at the altitude setpoint: thrust m g / cos(tilt) along -z_B.
  quadftc::VehicleState<S> st{Quat<S>::FromTwoVectors(n, Vec3<S>(S(0), S(0), S(-1))), Vec3<S>::Zero(), S(-10), S(0)};
  quadftc::Setpoint<S> sp{Quat<S>::Identity(), S(-10)};
  const auto out = law.compute(st, sp);
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
  EXPECT_NEAR(static_cast<double>(out.wrench(0)),
              static_cast<double>(v.mass_kg * v.gravity_mps2) / std::cos(20.0 * 3.14159265358979323846 / 180.0),
              21.74 * static_cast<double>(quadftc::test::per_type<S>(1e-6, 1e-12)));
  // The wrench is M x with x(lost) = 0: solving M x = w gives back a zero for rotor 3.
  const Vec4<S> x = mix.fullPivLu().solve(out.wrench);
  EXPECT_NEAR(static_cast<double>(x(2)), 0.0, static_cast<double>(v.rotor_speed_max * v.rotor_speed_max) * 1e-5);
}

TYPED_TEST(ReducedAttitudeTyped, BadInputsGiveFiniteOutputsAndStatusBits) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const Mat4<S> mix = quadftc::x_mixer(v);
  quadftc::ReducedAttitude<S> law(v, quadftc::default_reduced_attitude_gains<S>(), mix, S(1e-4), 0);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  quadftc::VehicleState<S> st{Quat<S>(nan, S(0), S(0), S(0)), Vec3<S>(nan, S(1), S(2)), nan, S(0)};
  quadftc::Setpoint<S> sp{Quat<S>(S(0), S(0), S(0), S(0)), nan};
  const auto out = law.compute(st, sp);
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
  EXPECT_TRUE(quadftc::has(out.status, quadftc::Status::bad_state));
  EXPECT_TRUE(quadftc::has(out.status, quadftc::Status::bad_setpoint));
  // Upside down: the collective's up component is bounded (tilt_limited), output finite.
  quadftc::VehicleState<S> inverted{Quat<S>(S(0), S(1), S(0), S(0)), Vec3<S>::Zero(), S(-10), S(0)};
  const auto o2 = law.compute(inverted, quadftc::Setpoint<S>{Quat<S>::Identity(), S(-10)});
  EXPECT_TRUE(quadftc::all_finite(o2.wrench));
  EXPECT_TRUE(quadftc::has(o2.status, quadftc::Status::tilt_limited));
  // Bad configuration is reported, not replaced: bad_params, hover thrust, zero torque.
  auto g = quadftc::default_reduced_attitude_gains<S>();
  g.k_rate_per_s = S(-1);
  quadftc::ReducedAttitude<S> bad(v, g, mix, S(0), 0);
  EXPECT_TRUE(quadftc::has(bad.status(), quadftc::Status::bad_params));
  const auto o3 = bad.compute(inverted, quadftc::Setpoint<S>{Quat<S>::Identity(), S(-10)});
  EXPECT_TRUE(quadftc::has(o3.status, quadftc::Status::bad_params));
  EXPECT_EQ(o3.wrench.template tail<3>(), Vec3<S>::Zero());
  quadftc::ReducedAttitude<S> bad_rotor(v, quadftc::default_reduced_attitude_gains<S>(), mix, S(0), 7);
  EXPECT_TRUE(quadftc::has(bad_rotor.status(), quadftc::Status::bad_params));
  Mat4<S> nan_mix = mix;
  nan_mix(0, 0) = nan;
  quadftc::ReducedAttitude<S> bad_mix(v, quadftc::default_reduced_attitude_gains<S>(), nan_mix, S(0), 1);
  EXPECT_TRUE(quadftc::has(bad_mix.status(), quadftc::Status::bad_params));
  EXPECT_TRUE(quadftc::all_finite(bad_mix.compute(inverted, quadftc::Setpoint<S>{Quat<S>::Identity(), S(-10)}).wrench));
}

TYPED_TEST(ReducedAttitudeTyped, SwitchFollowsTheDetectionInput) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const Mat4<S> mix = quadftc::x_mixer(v);
  using Normal = quadftc::NominalBackstepping<S>;
  quadftc::RotorLossSwitch<S, Normal> sw(Normal(v, quadftc::presets::tuned_gains<S>(), mix),
                                         quadftc::ReducedAttitude<S>(v, quadftc::default_reduced_attitude_gains<S>(),
                                                                     mix, S(0), 0));
  const quadftc::VehicleState<S> level{Quat<S>::Identity(), Vec3<S>::Zero(), S(-10), S(0)};
  const quadftc::Setpoint<S> sp{Quat<S>::Identity(), S(-10)};
  EXPECT_FALSE(sw.reduced_active());
  const auto normal = sw.compute(level, sp);
  sw.set_complete_loss(3);
  EXPECT_TRUE(sw.reduced_active());
  EXPECT_EQ(sw.reduced().lost_rotor(), 3);
  const auto reduced = sw.compute(level, sp);
  // Level hover: the normal law asks for no torque, the reduced one tilts toward n_bar.
  EXPECT_LT(static_cast<double>(normal.wrench.template segment<2>(1).norm()), 1e-6);
  EXPECT_GT(static_cast<double>(reduced.wrench.template segment<2>(1).norm()), 1e-3);
  sw.set_complete_loss(-1);
  EXPECT_FALSE(sw.reduced_active());
  EXPECT_EQ(sw.status(), quadftc::Status::ok);
  sw.set_complete_loss(9);  // out of range: ignored, reported
  EXPECT_FALSE(sw.reduced_active());
  EXPECT_TRUE(quadftc::has(sw.status(), quadftc::Status::bad_params));
}

TYPED_TEST(ReducedAttitudeTyped, SwitchAllocatesWithTheActiveLaw) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const Mat4<S> mix = quadftc::x_mixer(v);
  using Normal = quadftc::AdaptiveFtc<S>;
  static_assert(quadftc::has_allocate_v<quadftc::RotorLossSwitch<S, Normal>, S>, "switch forwards allocate()");
  quadftc::RotorLossSwitch<S, Normal> sw(
      Normal(v, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(), mix),
      // The reduced law gets a mixer 10 % stronger than the normal law's, so the two modes
      // allocate with different B and the reduced-mode check below tells them apart.
      quadftc::ReducedAttitude<S>(v, quadftc::default_reduced_attitude_gains<S>(), (S(1.1) * mix).eval(), S(0), 2));
  const quadftc::Allocator<S> alloc(quadftc::allocator_params(v));
  const S weight = v.mass_kg * v.gravity_mps2;
  const Vec4<S> w(weight, S(0.01), S(-0.02), S(0.003));
  // Normal law: its rank-one allocation, which equals the LU allocation of its B_hat.
  const auto a = sw.allocate(alloc, w);
  const auto lu = alloc.allocate(sw.effectiveness(), w);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(static_cast<double>(a.omega_sq(i)), static_cast<double>(lu.omega_sq(i)),
                1e-5 * static_cast<double>(v.rotor_speed_max * v.rotor_speed_max));
  }
  // Reduced law: the allocator on the reduced law's effectiveness (its healthy M).
  sw.set_complete_loss(2);
  const auto r = sw.allocate(alloc, w);
  const auto r_direct = alloc.allocate(sw.reduced().effectiveness(), w);
  EXPECT_EQ(r.omega_sq, r_direct.omega_sq);
  EXPECT_EQ(r.status, r_direct.status);
  // Not the normal law's allocation: its weaker M needs 1.1x the squared speeds.
  EXPECT_GT(static_cast<double>((a.omega_sq - r.omega_sq).norm()), 1e-3 * static_cast<double>(a.omega_sq.norm()));
}

TYPED_TEST(ReducedAttitudeTyped, SpeedCheckDetectsAStoppedRotorAfterTheHoldAndItsRecovery) {
  using S = TypeParam;
  quadftc::RotorSpeedLossCheck<S> check(S(0.3), S(0.01), S(300));
  const Vec4<S> cmd = Vec4<S>::Constant(S(555));
  Vec4<S> meas = cmd;
  for (int k = 0; k < 100; ++k) EXPECT_EQ(check.update(cmd, meas, S(1e-3)), -1);
  meas(1) = S(0);
  int detected_at = -1;
  for (int k = 0; k < 50; ++k) {
    if (check.update(cmd, meas, S(1e-3)) == 1 && detected_at < 0) detected_at = k + 1;
  }
  EXPECT_GE(detected_at, 10);  // hold 10 ms at 1 kHz
  EXPECT_LE(detected_at, 11);
  meas(1) = S(555);
  int recovered_at = -1;
  for (int k = 0; k < 50; ++k) {
    if (check.update(cmd, meas, S(1e-3)) == -1 && recovered_at < 0) recovered_at = k + 1;
  }
  EXPECT_GE(recovered_at, 10);
  EXPECT_LE(recovered_at, 11);
  // Idle commands say nothing; bad input holds the state.
  EXPECT_EQ(check.update(Vec4<S>::Constant(S(100)), Vec4<S>::Zero(), S(1)), -1);
  EXPECT_EQ(check.update(cmd, Vec4<S>::Constant(std::numeric_limits<S>::quiet_NaN()), S(1e-3)), -1);
}

// The thrust-to-weight a quad X needs to hover on three rotors in this relaxed hover:
// 4 x (largest rotor force) / (m g) at the equilibrium, for the X450 and for the paper's
// testbed (Table 1, "+" numbers used on an X of the same arm: the geometry the paper does
// not fly, so this is an estimate of the class, recorded for docs/rotor_loss.md).
TEST(ReducedAttitude, ThrustToWeightNeededOnThreeRotors) {
  const Airframe a = x450();
  const Equilibrium e = solve_equilibrium(a, 0, kTilt, 30.0);
  ASSERT_TRUE(e.ok);
  const double tw = 4.0 * a.rho * e.sq.maxCoeff() / (a.m * a.g);
  ::testing::Test::RecordProperty("x450_tw_needed_tilt15", std::to_string(tw));
  EXPECT_LT(tw, 6.7);  // the X450 has it
  const Airframe paper{0.308, 9.80665, 5.21e-9 * 3600.0 / (4.0 * 3.14159265358979323846 * 3.14159265358979323846),
                       4.75e-11 * 3600.0 / (4.0 * 3.14159265358979323846 * 3.14159265358979323846), 0.0, 0.115,
                       {1.04e-3, 9.75e-4, 1.60e-3}};
  double best = 1e9;
  for (int step = 1; step <= 8; ++step) {
    const double tilt_deg = 5.0 * step;
    const Equilibrium p = solve_equilibrium(paper, 0, tilt_deg * 3.14159265358979323846 / 180.0, 60.0);
    if (p.ok) best = std::min(best, 4.0 * paper.rho * p.sq.maxCoeff() / (paper.m * paper.g));
  }
  ::testing::Test::RecordProperty("paper_tw_needed_best", std::to_string(best));
  std::printf("thrust-to-weight needed on three rotors: X450 (15 deg) %.2f, paper testbed (best tilt 5-40 deg) %.2f\n",
              tw, best);
  EXPECT_GT(best, 1.35);  // the paper's testbed has 1.35: it cannot hover on three rotors
}

}  // namespace

// Capture from the non-spinning hover (docs/capture.md): the X450 study's closed loop
// (sim/spinning_flight.hpp: plant with rotor gyroscopic terms, 20 ms lag, ESC dead zone,
// MPU-9250 with gyro clipping, Madgwick filter, measured-speed detection), loss at t = 5 s
// from 10 m hover. Bounds: the targets listed in docs/capture.md (altitude loss <= 1.5 m,
// back within 0.5 m in 3 s, thrust-axis rms <= 5 deg), tightened toward what the law
// reaches there (0.02-0.03 m, never outside 0.5 m, 2.2-3.7 deg over 8-15 s).
namespace capture {

quadftc::sim::SpinningMetrics<double> fly_loss(int rotor, double duration_s, double noise, double manoeuvre_rad,
                                               double north_m, Vec4<double>* final_speed, Vec3<double>* final_rate) {
  auto c = quadftc::sim::x450_rotor_loss_config<double>(rotor, 5.0, duration_s, 1);
  c.imu_noise_scale = noise;
  c.manoeuvre_rad = manoeuvre_rad;
  c.manoeuvre_t0_s = 4.0;
  c.manoeuvre_t1_s = 6.0;
  c.target_north_m = north_m;
  c.target_start_s = 20.0;
  quadftc::sim::SpinningFlight<double> f(c);
  const auto m = f.run();
  if (final_speed != nullptr) *final_speed = f.plant().rotors().speed();
  if (final_rate != nullptr) *final_rate = f.plant().state().body_rate_rad_s;
  return m;
}

void expect_captured(const quadftc::sim::SpinningMetrics<double>& m, int rotor, double loss_m, double rms_deg) {
  EXPECT_TRUE(m.finite) << "rotor " << rotor + 1;
  EXPECT_FALSE(m.crashed) << "rotor " << rotor + 1;
  EXPECT_FALSE(m.touched_ground) << "rotor " << rotor + 1;
  EXPECT_EQ(m.detected_rotor, rotor);
  EXPECT_LT(m.altitude_loss_m, loss_m) << "rotor " << rotor + 1;
  EXPECT_GE(m.recovery_time_s, 0.0) << "rotor " << rotor + 1;
  EXPECT_LE(m.recovery_time_s, 3.0) << "rotor " << rotor + 1;
  EXPECT_LT(m.axis_error_rms_rad * 180.0 / 3.14159265358979323846, rms_deg) << "rotor " << rotor + 1;
}

}  // namespace capture

TEST(ReducedAttitudeCapture, LossAtHoverIsCapturedIntoTheRelaxedHoverForEachRotor) {
  const auto v = quadftc::presets::rflysim_x450<double>();
  for (int rotor = 0; rotor < 4; ++rotor) {
    Vec4<double> speed;
    Vec3<double> rate;
    const auto m = capture::fly_loss(rotor, 15.0, 1.0, 0.0, 0.0, &speed, &rate);
    capture::expect_captured(m, rotor, 0.1, 3.0);
    EXPECT_LT(m.horizontal_drift_max_m, 1.0);
    // Spinning with the three remaining rotors running above the lowest running speed, the
    // body z rate inside the gyro range; a counter-clockwise rotor lost: omega_z < 0.
    for (int s = 0; s < 4; ++s) {
      if (s == rotor) {
        EXPECT_LT(speed(s), 1.0);  // stopped (the lag decays to 0)
      } else {
        EXPECT_GT(speed(s), v.rotor_speed_min + 30.0) << "rotor " << rotor + 1 << ", speed " << s + 1;
      }
    }
    EXPECT_GT(std::abs(rate.z()), 25.0);
    EXPECT_LT(std::abs(rate.z()), 34.9);
    EXPECT_EQ(rate.z() < 0.0, rotor < 2);
  }
}

TEST(ReducedAttitudeCapture, CapturedWithThreeTimesTheImuNoiseAndDuringAManoeuvre) {
  for (int rotor = 0; rotor < 4; ++rotor) {
    capture::expect_captured(capture::fly_loss(rotor, 15.0, 3.0, 0.0, 0.0, nullptr, nullptr), rotor, 0.1, 3.0);
    // Loss in the middle of a 10 deg roll manoeuvre (setpoint 4 s to 6 s).
    capture::expect_captured(capture::fly_loss(rotor, 15.0, 1.0, 10.0 * 3.14159265358979323846 / 180.0, 0.0,
                                               nullptr, nullptr),
                             rotor, 0.1, 4.0);
  }
}

TEST(ReducedAttitudeCapture, TranslatesFiveMetresWhileSpinning) {
  for (const int rotor : {0, 2}) {
    Vec4<double> speed;
    const auto m = capture::fly_loss(rotor, 45.0, 1.0, 0.0, 5.0, &speed, nullptr);
    capture::expect_captured(m, rotor, 0.1, 2.0);
    EXPECT_LT(m.horizontal_drift_max_m, 1.5);  // from the moving target
    EXPECT_LT(m.final_position_error_m, 0.2);  // at the 5 m target
  }
}

// After a long spinning phase the state is the relaxed-hover equilibrium the law solved for
// (neighbours at equal speed, docs/capture.md): steady rotor speeds and spin.
TEST(ReducedAttitudeCapture, SettlesAtTheEqualisedNeighbourEquilibrium) {
  Vec4<double> speed;
  Vec3<double> rate;
  const auto m = capture::fly_loss(0, 40.0, 1.0, 0.0, 0.0, &speed, &rate);
  capture::expect_captured(m, 0, 0.1, 1.5);
  EXPECT_NEAR(speed(2), speed(3), 10.0);
  EXPECT_GT(speed(1), 2.0 * speed(2));  // the opposite rotor carries most of the thrust
  EXPECT_NEAR(rate.z(), -32.2, 0.5);    // 16 deg row of docs/capture.md
}

TYPED_TEST(ReducedAttitudeTyped, CaptureConfigurationIsCheckedAndTheCapturePhaseHasNoOppositeRotor) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const Mat4<S> mix = quadftc::x_mixer(v);
  const S jr = quadftc::presets::rflysim_x450_rotor_inertia_kgm2<S>();
  auto g = quadftc::default_reduced_attitude_gains<S>();
  g.tilt_rad = S(16) * quadftc::Constants<S>::deg_to_rad();
  g.capture_exit_rate_rad_s = S(30);
  g.capture_enter_rate_rad_s = S(15);
  for (int lost = 0; lost < 4; ++lost) {
    quadftc::ReducedAttitude<S> law(v, g, mix, jr, lost);
    EXPECT_EQ(law.status(), quadftc::Status::ok) << "lost " << lost;
    // At rest, level: the capture phase; the opposite rotor (index 3 - lost in PX4 quad-X
    // order pairs 1-2, 3-4) is stopped and the thrust is along -z_B.
    const quadftc::VehicleState<S> level{Quat<S>::Identity(), Vec3<S>::Zero(), S(-10), S(0)};
    const auto out = law.compute(level, quadftc::Setpoint<S>{Quat<S>::Identity(), S(-10)});
    EXPECT_TRUE(law.capturing());
    EXPECT_TRUE(quadftc::all_finite(out.wrench));
    const Vec4<S> x = mix.fullPivLu().solve(out.wrench);
    const int opposite = lost ^ 1;
    const double scale = static_cast<double>(v.rotor_speed_max * v.rotor_speed_max) * 1e-4;
    EXPECT_NEAR(static_cast<double>(x(lost)), 0.0, scale);
    EXPECT_NEAR(static_cast<double>(x(opposite)), 0.0, scale);
    EXPECT_NEAR(static_cast<double>(out.wrench(0)), static_cast<double>(v.mass_kg * v.gravity_mps2),
                0.01 * static_cast<double>(v.mass_kg * v.gravity_mps2));
    EXPECT_LT(static_cast<double>((law.primary_axis() + Vec3<S>::UnitZ()).norm()), 1e-6);
    // Spinning fast: the spinning phase, every remaining rotor running.
    const quadftc::VehicleState<S> spinning{Quat<S>::Identity(), Vec3<S>(S(0), S(0), S(lost < 2 ? -32 : 32)), S(-10),
                                           S(0)};
    const auto o2 = law.compute(spinning, quadftc::Setpoint<S>{Quat<S>::Identity(), S(-10)});
    EXPECT_FALSE(law.capturing());
    const Vec4<S> x2 = mix.fullPivLu().solve(o2.wrench);
    for (int s = 0; s < 4; ++s) {
      if (s != lost) {
        EXPECT_GT(static_cast<double>(x2(s)), 0.99 * static_cast<double>(v.rotor_speed_min * v.rotor_speed_min));
      }
    }
    // Non-finite input in the capture mode: finite output, status bit.
    const S nan = std::numeric_limits<S>::quiet_NaN();
    law.reset();
    const quadftc::VehicleState<S> bad{Quat<S>::Identity(), Vec3<S>(nan, S(0), S(0)), nan, S(0)};
    const auto o3 = law.compute(bad, quadftc::Setpoint<S>{Quat<S>::Identity(), S(-10)});
    EXPECT_TRUE(quadftc::all_finite(o3.wrench));
    EXPECT_TRUE(quadftc::has(o3.status, quadftc::Status::bad_state));
  }
  // Bad capture configuration: reported, not replaced.
  const auto bad_with = [&](auto edit) {
    auto b = g;
    edit(b);
    return quadftc::has(quadftc::ReducedAttitude<S>(v, b, mix, jr, 0).status(), quadftc::Status::bad_params);
  };
  using G = quadftc::ReducedAttitudeGains<S>;
  EXPECT_TRUE(bad_with([](G& b) { b.capture_enter_rate_rad_s = S(40); }));  // above the exit rate
  EXPECT_TRUE(bad_with([](G& b) { b.capture_exit_rate_rad_s = S(-1); }));
  EXPECT_TRUE(bad_with([](G& b) { b.spin_force_weight = S(0); }));
  EXPECT_TRUE(bad_with([](G& b) { b.capture_torque_weight = std::numeric_limits<S>::infinity(); }));
  EXPECT_TRUE(bad_with([](G& b) { b.motor_time_constant_s = S(0); }));
  EXPECT_TRUE(bad_with([](G& b) { b.tilt_rad = S(0); }));  // no relaxed hover without tilt
  EXPECT_TRUE(bad_with([](G& b) { b.tilt_rad = S(40) * quadftc::Constants<S>::deg_to_rad(); }));  // a neighbour stops
  EXPECT_FALSE(bad_with([](G&) {}));
}

// The float build of the same closed loop (law, filter, plant in float) captures as well.
TEST(ReducedAttitudeCapture, FloatClosedLoopCapturesTheLossOfMotorOne) {
  auto c = quadftc::sim::x450_rotor_loss_config<float>(0, 5.0F, 15.0F, 1);
  quadftc::sim::SpinningFlight<float> f(c);
  const auto& m = f.run();
  EXPECT_TRUE(m.finite);
  EXPECT_FALSE(m.crashed);
  EXPECT_FALSE(m.touched_ground);
  EXPECT_LT(static_cast<double>(m.altitude_loss_m), 0.1);
  EXPECT_GE(static_cast<double>(m.recovery_time_s), 0.0);
  EXPECT_LE(static_cast<double>(m.recovery_time_s), 3.0);
  EXPECT_LT(static_cast<double>(m.axis_error_rms_rad) * 180.0 / 3.14159265358979323846, 3.0);
}
