// Tests of indi.hpp: the increment against numbers computed by hand from the equations of
// docs/theory.md section 9 (first step, second step with the rotor model and both filters, the
// rotor-inertia yaw term), the second-order filter's derivative state against the analytic
// steady-state derivative of a sinusoid, closed-loop convergence from a 20 deg tilt and after
// a rotor fault in the simulated testbed, convergence with the torque rows of G off by 0.5x
// and 1.8x, bad input, no heap.

#include "quadftc/indi.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "quadftc/allocation.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/sim/closed_loop.hpp"
#include "quadftc/sim/scenario.hpp"
#include "test_support.hpp"

namespace {

using quadftc::Allocation;
using quadftc::IndiAttitude;
using quadftc::IndiAdaptation;
using quadftc::IndiGains;
using quadftc::LawOutput;
using quadftc::Mat4;
using quadftc::Quat;
using quadftc::SecondOrderLowPass;
using quadftc::Setpoint;
using quadftc::Status;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::VehicleParams;
using quadftc::VehicleState;
using quadftc::test::per_type;

template <typename S>
class IndiTest : public ::testing::Test {
 protected:
  VehicleParams<S> vehicle = quadftc::presets::paper_testbed<S>();
  Mat4<S> M = quadftc::plus_mixer<S>(vehicle);
  // Gains of the hand-derived case: omega_n = (10, 8, 4), zeta = (0.5, 1, 0.7), 25 Hz filter
  // with zeta 0.7, 20 ms rotor model, rpm.
  IndiGains<S> hand_gains(S rotor_inertia = S(0)) const {
    return IndiGains<S>{{S(10), S(8), S(4)},    {S(0.5), S(1), S(0.7)}, S(25), S(0.7), S(0.02), rotor_inertia,
                        S(0.10471975511965976), S(0.05)};
  }
  // q = (cos 0.05, sin 0.05, 0, 0): roll 0.1 rad.
  Quat<S> tilted() const { return Quat<S>(std::cos(S(0.05)), std::sin(S(0.05)), S(0), S(0)); }
  Setpoint<S> level() const { return Setpoint<S>{Quat<S>::Identity(), S(0)}; }
  static Allocation<S> applied(const Vec4<S>& omega_sq) {
    Allocation<S> a;
    a.omega_sq = omega_sq;
    a.unallocated.setZero();
    a.saturated = 0u;
    a.status = Status::ok;
    return a;
  }
};
TYPED_TEST_SUITE(IndiTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

// First step: filters start at the sample (omega_dot_f = 0) and the rotor model at equal
// hover speeds, so G_tau Omega_bar_f = 0 and tau = J nu with nu = -omega_n^2 e - 2 zeta
// omega_n omega, e = 2 r_e. Hand values: e_x = 2 sin 0.05 = 0.0999583385;
// nu = (-11.99583385, 1.6, -0.28); tau = J nu; U = m g / cos(0.1).
TYPED_TEST(IndiTest, FirstStepIsJTimesNu) {
  using S = TypeParam;
  IndiAttitude<S> c(this->vehicle, this->hand_gains(), this->M);
  ASSERT_EQ(c.status(), Status::ok);
  const VehicleState<S> x{this->tilted(), Vec3<S>(S(0.2), S(-0.1), S(0.05)), S(0), S(0)};
  const LawOutput<S> out = c.compute(x, this->level());
  const S tol = per_type<S>(2e-7, 1e-14);
  EXPECT_EQ(out.status, Status::ok);
  EXPECT_NEAR(out.wrench(1), S(-0.0124756672083011), tol);
  EXPECT_NEAR(out.wrench(2), S(0.00156), tol);
  EXPECT_NEAR(out.wrench(3), S(-0.000448), tol);
  EXPECT_NEAR(out.wrench(0), S(3.03561362394500), per_type<S>(2e-6, 1e-12));
  EXPECT_NEAR(c.angular_accel_command()(0), S(-11.9958338541357), per_type<S>(2e-5, 1e-12));
  // g2's tail is J^-1 (the gyro-clip path uses it).
  EXPECT_NEAR(out.g2(1), S(1) / S(1.04e-3), per_type<S>(1e-2, 1e-9));
}

// Reference feed-forward on the first step: nu damps omega - R_e^T omega_d and adds
// R_e^T omega_d_dot (R_e of q_e = q_d^* q, from Eigen here), so with omega = R_e^T omega_d the
// torque is the one of omega = 0 and a constant q_d plus J R_e^T omega_d_dot.
TYPED_TEST(IndiTest, FirstStepFeedsTheReferenceForward) {
  using S = TypeParam;
  const Quat<S> qd = quadftc::from_euler_zyx<S>(S(-0.2), S(0.1), S(0.4));
  const Quat<S> q = qd * this->tilted();
  const quadftc::Mat3<S> ret = (qd.conjugate() * q).toRotationMatrix().transpose();
  Setpoint<S> moving{qd, S(0)};
  moving.body_rate_rad_s = Vec3<S>(S(0.3), S(0.5), S(-0.6));
  moving.body_accel_rad_s2 = Vec3<S>(S(1.5), S(-2.5), S(0.8));
  IndiAttitude<S> a(this->vehicle, this->hand_gains(), this->M);
  IndiAttitude<S> b(this->vehicle, this->hand_gains(), this->M);
  const LawOutput<S> ff = a.compute(VehicleState<S>{q, ret * moving.body_rate_rad_s, S(0), S(0)}, moving);
  const LawOutput<S> still = b.compute(VehicleState<S>{q, Vec3<S>::Zero(), S(0), S(0)}, Setpoint<S>{qd, S(0)});
  ASSERT_EQ(ff.status, Status::ok);
  const Vec3<S> J(this->vehicle.inertia_kgm2[0], this->vehicle.inertia_kgm2[1], this->vehicle.inertia_kgm2[2]);
  const Vec3<S> expected = still.wrench.template tail<3>() + J.cwiseProduct(ret * moving.body_accel_rad_s2);
  EXPECT_LE((ff.wrench.template tail<3>() - expected).norm(), per_type<S>(1e-7, 1e-15));
  // A non-finite reference rate: flagged, used as zero.
  moving.body_rate_rad_s.x() = std::numeric_limits<S>::quiet_NaN();
  IndiAttitude<S> c(this->vehicle, this->hand_gains(), this->M);
  const LawOutput<S> bad = c.compute(VehicleState<S>{q, Vec3<S>::Zero(), S(0), S(0)}, moving);
  EXPECT_TRUE(quadftc::has(bad.status, Status::bad_setpoint));
  EXPECT_LE((bad.wrench - still.wrench).norm(), per_type<S>(1e-7, 1e-15));
}

// Second step, dt = 2 ms: the rotor model moves each speed by (1 - exp(-dt/tau)) toward
// sqrt(omega_sq); both filters take one backward-Euler step from rest,
// y'+ = dt w^2 (u - y) / (1 + 2 zeta w dt + w^2 dt^2), y+ = y + dt y'+, w = 2 pi 25 rad/s;
// tau = G_tau Omega_bar_f + J (nu - omega_dot_f). Numbers from these equations by hand
// (30-digit arithmetic), not from the code.
TYPED_TEST(IndiTest, SecondStepIncrementMatchesHandDerivation) {
  using S = TypeParam;
  IndiAttitude<S> c(this->vehicle, this->hand_gains(), this->M);
  const Vec3<S> w1(S(0.2), S(-0.1), S(0.05));
  const LawOutput<S> out1 = c.compute(VehicleState<S>{this->tilted(), w1, S(0), S(0)}, this->level());
  const Vec4<S> cmd(S(1.5e8), S(1.3e8), S(1.4e8), S(1.6e8));
  ASSERT_EQ(c.adapt(out1, this->applied(cmd), S(0.002)), Status::ok);
  EXPECT_NEAR(c.actuator_omega_sq()(0) / S(145413375.080622), S(1), per_type<S>(1e-6, 1e-12));
  EXPECT_NEAR(c.actuator_omega_sq()(1) / S(143478912.907431), S(1), per_type<S>(1e-6, 1e-12));

  const Vec3<S> w2(S(0.3), S(-0.2), S(0.1));
  const LawOutput<S> out2 = c.compute(VehicleState<S>{this->tilted(), w2, S(0), S(0)}, this->level());
  EXPECT_NEAR(c.gyro_filter().derivative(0), S(3.20750159782571), per_type<S>(2e-5, 1e-11));
  EXPECT_NEAR(c.gyro_filter().derivative(1), S(-3.20750159782571), per_type<S>(2e-5, 1e-11));
  EXPECT_NEAR(c.gyro_filter().derivative(2), S(1.60375079891286), per_type<S>(2e-5, 1e-11));
  EXPECT_NEAR(c.actuator_filter().value(0) / S(144965813.514709), S(1), per_type<S>(1e-6, 1e-12));
  EXPECT_NEAR(c.actuator_filter().value(3) / S(145025043.781829), S(1), per_type<S>(1e-6, 1e-12));
  EXPECT_NEAR(out2.wrench(1), S(-0.0167416290507962), per_type<S>(2e-7, 1e-12));
  EXPECT_NEAR(out2.wrench(2), S(0.00628388778119771), per_type<S>(2e-7, 1e-12));
  EXPECT_NEAR(out2.wrench(3), S(-0.00346218286413173), per_type<S>(2e-7, 1e-12));
}

// Rotor inertia J_r = 2e-5 kg m^2 on the same second step: gamma = J_r c / (2 Omega tau_m
// kappa) = 91.5628667 with the mean filtered speed, and tau_z = G_yaw Omega_bar_f +
// (J_z (nu_z - omega_dot_f,z) + J_r c sum sigma_s Omega_dot_f,s) / (1 + gamma)
// = -3.94036728e-5 N m (hand, 30 digits).
TYPED_TEST(IndiTest, RotorInertiaYawTermMatchesHandDerivation) {
  using S = TypeParam;
  IndiAttitude<S> c(this->vehicle, this->hand_gains(S(2e-5)), this->M);
  ASSERT_EQ(c.status(), Status::ok);
  const LawOutput<S> out1 =
      c.compute(VehicleState<S>{this->tilted(), Vec3<S>(S(0.2), S(-0.1), S(0.05)), S(0), S(0)}, this->level());
  ASSERT_EQ(c.adapt(out1, this->applied(Vec4<S>(S(1.5e8), S(1.3e8), S(1.4e8), S(1.6e8))), S(0.002)), Status::ok);
  const LawOutput<S> out2 =
      c.compute(VehicleState<S>{this->tilted(), Vec3<S>(S(0.3), S(-0.2), S(0.1)), S(0), S(0)}, this->level());
  EXPECT_NEAR(out2.wrench(3), S(-3.94036727626260e-5), per_type<S>(2e-8, 1e-13));
  // Roll and pitch are untouched by the option.
  EXPECT_NEAR(out2.wrench(1), S(-0.0167416290507962), per_type<S>(2e-7, 1e-12));
}

// The derivative state of the low-pass against the analytic derivative of the continuous
// filter's steady-state response to sin(W t): y = |H| sin(W t + arg H), y' = W |H| cos(.),
// H(jW) = w^2 / (w^2 - W^2 + 2 j zeta w W). 5 Hz input, 20 Hz Butterworth, dt = 0.1 ms
// (backward Euler's error is O(w dt) = 1.3 %: tolerance 2 % of the amplitude).
TYPED_TEST(IndiTest, FilterDerivativeMatchesAnalyticSinusoid) {
  using S = TypeParam;
  using F = SecondOrderLowPass<S, 1>;
  const double pi = 3.14159265358979323846;
  const double w = 2.0 * pi * 20.0;
  const double zeta = 0.70710678118654752;
  const double big_w = 2.0 * pi * 5.0;
  const double dt = 1e-4;
  const std::complex<double> h = w * w / std::complex<double>(w * w - big_w * big_w, 2.0 * zeta * w * big_w);
  F f;
  f.initialise(typename F::Vector(S(0)));
  double worst = 0.0;
  double worst_value = 0.0;
  for (int k = 1; k <= 20000; ++k) {
    const double t = k * dt;
    f.step(typename F::Vector(static_cast<S>(std::sin(big_w * t))), static_cast<S>(w), static_cast<S>(zeta),
           static_cast<S>(dt));
    if (t < 1.0) continue;  // transient decays as exp(-zeta w t): below 1e-38 after 1 s
    const double expected_d = big_w * std::abs(h) * std::cos(big_w * t + std::arg(h));
    const double expected_y = std::abs(h) * std::sin(big_w * t + std::arg(h));
    worst = std::max(worst, std::abs(static_cast<double>(f.derivative(0)) - expected_d));
    worst_value = std::max(worst_value, std::abs(static_cast<double>(f.value(0)) - expected_y));
  }
  const double amplitude = big_w * std::abs(h);
  EXPECT_LT(worst, 0.02 * amplitude);
  EXPECT_LT(worst_value, 0.02 * std::abs(h));
  // The derivative really is a derivative: 90 deg ahead of the value, W times larger.
  EXPECT_GT(amplitude, 25.0);
}

// Steady state: a constant input gives y = u and y' = 0 (no offset, no drift).
TYPED_TEST(IndiTest, FilterSettlesOnConstantInput) {
  using S = TypeParam;
  SecondOrderLowPass<S, 3> f;
  f.initialise(Vec3<S>::Zero());
  for (int k = 0; k < 2000; ++k) f.step(Vec3<S>(S(1), S(-2), S(3)), S(125), S(0.7), S(1e-3));
  EXPECT_NEAR(f.value(1), S(-2), per_type<S>(1e-5, 1e-12));
  EXPECT_NEAR(f.derivative(2), S(0), per_type<S>(1e-4, 1e-10));
}

template <typename S>
quadftc::sim::ClosedLoop<S, IndiAttitude<S>> make_loop(quadftc::sim::ScenarioId id, S fault_time_s, S duration_s,
                                                        const IndiAttitude<S>& controller) {
  const auto sc = quadftc::sim::make_scenario<S>(id, fault_time_s, duration_s);
  return quadftc::sim::ClosedLoop<S, IndiAttitude<S>>(quadftc::sim::default_config<S>(sc, 1u), controller);
}

template <typename S>
IndiAttitude<S> tuned(const VehicleParams<S>& v, const Mat4<S>& M) {
  return IndiAttitude<S>(v, quadftc::presets::tuned_indi<S>(), M);
}

// Released at 20 deg roll, healthy: within 2 deg (the metrics' band) and staying, and below
// 0.5 deg at the end of 3 s. The filter (Madgwick), motor lag, noise and rotor limits of the
// simulated testbed are all in the loop.
TYPED_TEST(IndiTest, ConvergesFromTwentyDegreeTilt) {
  using S = TypeParam;
  auto loop = make_loop<S>(quadftc::sim::ScenarioId::no_fault_tilt20, std::numeric_limits<S>::infinity(), S(3),
                           tuned<S>(this->vehicle, this->M));
  loop.run_until(S(3));
  EXPECT_FALSE(loop.ever_non_finite());
  EXPECT_FALSE(loop.ever_out_of_limits());
  EXPECT_FALSE(loop.metrics().diverged());
  EXPECT_TRUE(loop.metrics().recovered());
  EXPECT_LT(loop.last_tilt_deg(), S(0.5));
}

// With the torque rows of G scaled by k_hat (0.5 and 1.8) the increment loop has gain
// 1 / k_hat: docs/theory.md derives stability for 0 < 1/k_hat < 2 in the sampled model
// without lag and a wider range with the filter and motor lag. Checked numerically: still
// converges from 20 deg. (The thrust row stays healthy: U is not incremental.)
TYPED_TEST(IndiTest, ConvergesWithEffectivenessOffByAFactor) {
  using S = TypeParam;
  for (const S scale : {S(0.5), S(1.8)}) {
    IndiAttitude<S> c = tuned<S>(this->vehicle, this->M);
    Mat4<S> g = this->M;
    g.template bottomRows<3>() *= scale;
    ASSERT_EQ(c.set_effectiveness(g), Status::ok);
    auto loop = make_loop<S>(quadftc::sim::ScenarioId::no_fault_tilt20, std::numeric_limits<S>::infinity(), S(4), c);
    loop.run_until(S(4));
    EXPECT_FALSE(loop.ever_non_finite()) << "scale " << scale;
    EXPECT_FALSE(loop.metrics().diverged()) << "scale " << scale;
    EXPECT_TRUE(loop.metrics().recovered()) << "scale " << scale;
    EXPECT_LT(loop.last_tilt_deg(), S(0.5)) << "scale " << scale;
  }
}

// Beyond the Routh bound of docs/theory.md section 9 (k < 7.1 for the preset) the increment
// loop is unstable: with G_tau,hat = 0.1 G (k = 10) the rotors chatter between their limits
// (saturated in most steps), while at k = 5 (inside the bound) they rarely saturate.
TYPED_TEST(IndiTest, IncrementLoopOscillatesBeyondRouthBound) {
  using S = TypeParam;
  const auto saturated_share = [this](S scale) {
    IndiAttitude<S> c = tuned<S>(this->vehicle, this->M);
    Mat4<S> g = this->M;
    g.template bottomRows<3>() *= scale;
    EXPECT_EQ(c.set_effectiveness(g), Status::ok);
    auto loop = make_loop<S>(quadftc::sim::ScenarioId::no_fault_tilt20, std::numeric_limits<S>::infinity(), S(4), c);
    loop.run_until(S(4));
    return loop.metrics().saturated_fraction();
  };
  EXPECT_LT(saturated_share(S(0.2)), S(0.3));
  EXPECT_GT(saturated_share(S(0.1)), S(0.9));
}

// Plain INDI (healthy G, no estimator) after the paper's Experiment 1 fault (rotor 1 at
// alpha = beta = 0.8) and a 40 % loss of rotor 2: back within 2 deg and staying.
TYPED_TEST(IndiTest, RecoversRotorFaultWithoutEstimator) {
  using S = TypeParam;
  auto loop = make_loop<S>(quadftc::sim::ScenarioId::exp1, S(1), S(4), tuned<S>(this->vehicle, this->M));
  loop.run_until(S(4));
  EXPECT_FALSE(loop.metrics().diverged());
  EXPECT_TRUE(loop.metrics().recovered());
  EXPECT_LT(loop.last_tilt_deg(), S(1));

  auto sc = quadftc::sim::make_scenario<S>(quadftc::sim::ScenarioId::exp1, S(1), S(4));
  sc.faults = quadftc::sim::FaultSchedule<S, 4>{};
  sc.faults.rotor[1] = quadftc::sim::step_fault<S>(S(1), S(0.6), S(0.6));
  quadftc::sim::ClosedLoop<S, IndiAttitude<S>> loss(quadftc::sim::default_config<S>(sc, 2u),
                                                     tuned<S>(this->vehicle, this->M));
  loss.run_until(S(4));
  EXPECT_FALSE(loss.metrics().diverged());
  EXPECT_TRUE(loss.metrics().recovered());
  EXPECT_LT(loss.last_tilt_deg(), S(1));
}

// Adaptive INDI with the library's FaultEstimator (Estimation::fault_estimator): after a
// 40 % loss of rotor 2 the report finds that rotor (and only it), G's columns follow the
// estimate, and the attitude is back within 1 deg. Two estimates of G at once are refused.
TYPED_TEST(IndiTest, WithTheFaultEstimatorGFollowsTheReport) {
  using S = TypeParam;
  using Estimated = IndiAttitude<S, quadftc::Estimation::fault_estimator>;
  static_assert(quadftc::detail::has_fault_estimator<Estimated>::value, "observe() and fault_report()");
  static_assert(!quadftc::detail::has_fault_estimator<IndiAttitude<S>>::value, "plain INDI has none");
  const Estimated controller(this->vehicle, quadftc::presets::tuned_indi<S>(), this->M);
  ASSERT_EQ(controller.status(), Status::ok);
  auto sc = quadftc::sim::make_scenario<S>(quadftc::sim::ScenarioId::exp1, S(1), S(3));
  sc.faults = quadftc::sim::FaultSchedule<S, 4>{};
  sc.faults.rotor[1] = quadftc::sim::step_fault<S>(S(1), S(0.6), S(0.6));
  quadftc::sim::ClosedLoop<S, Estimated> loop(quadftc::sim::default_config<S>(sc, 3u), controller);
  loop.run_until(S(3));
  EXPECT_FALSE(loop.metrics().diverged());
  EXPECT_TRUE(loop.metrics().recovered());
  EXPECT_LT(loop.last_tilt_deg(), S(1));
  const quadftc::FaultReport<S>& r = loop.controller().fault_report();
  EXPECT_NEAR(r.theta(1), S(0.4), S(0.05));
  EXPECT_EQ(r.detected, 0b0010u);
  for (int s : {0, 2, 3}) EXPECT_LT(r.theta(s), S(0.05)) << "rotor " << s + 1;
  // G = faulted_effectiveness(M, 1 - theta, 1 - theta_drag) of the last report.
  const Mat4<S>& g = loop.controller().effectiveness();
  for (int s = 0; s < 4; ++s) {
    const S theta = std::clamp(r.theta(s), S(0), S(0.9));  // theta_max of indi_no_adaptation
    const S theta_drag = std::clamp(r.theta_drag(s), S(0), S(0.9));
    EXPECT_NEAR(g(0, s), this->M(0, s) * (S(1) - theta), per_type<S>(1e-6, 1e-12) * this->M(0, s)) << s;
    EXPECT_NEAR(g(3, s), this->M(3, s) * (S(1) - theta_drag), per_type<S>(1e-6, 1e-12) * std::abs(this->M(3, s)));
  }
  const Estimated both(this->vehicle, quadftc::presets::tuned_indi<S>(), this->M, {}, quadftc::presets::tuned_gains<S>(),
                       quadftc::presets::tuned_indi_adaptation<S>());
  EXPECT_TRUE(quadftc::has(both.status(), Status::bad_params));
}

TYPED_TEST(IndiTest, BadInputGivesFiniteOutputAndStatus) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  IndiAttitude<S> c = tuned<S>(this->vehicle, this->M);
  const VehicleState<S> bad{Quat<S>(nan, S(0), S(0), S(0)), Vec3<S>(nan, S(1), inf), nan, nan};
  LawOutput<S> out = c.compute(bad, this->level());
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
  const Setpoint<S> bad_sp{Quat<S>(S(0), S(0), S(0), S(0)), nan};
  out = c.compute(VehicleState<S>{Quat<S>::Identity(), Vec3<S>::Zero(), S(0), S(0)}, bad_sp);
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_setpoint));
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
  // Huge finite rates: bounded, finite.
  const S huge = std::numeric_limits<S>::max() / S(4);
  out = c.compute(VehicleState<S>{Quat<S>::Identity(), Vec3<S>(huge, -huge, huge), S(0), S(0)}, this->level());
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
  EXPECT_TRUE(quadftc::all_finite(out.z));
  // Bad dt: nothing advanced.
  const Vec4<S> before = c.actuator_omega_sq();
  EXPECT_EQ(c.adapt(out, this->applied(Vec4<S>::Constant(S(1e8))), nan), Status::bad_dt);
  EXPECT_EQ(c.adapt(out, this->applied(Vec4<S>::Constant(S(1e8))), S(-1e-3)), Status::bad_dt);
  EXPECT_EQ(c.adapt(out, this->applied(Vec4<S>::Constant(S(1e8))), S(1)), Status::bad_dt);
  EXPECT_EQ(c.actuator_omega_sq(), before);
  // Non-finite or negative applied squared speed: that rotor's model held.
  EXPECT_TRUE(quadftc::has(c.adapt(out, this->applied(Vec4<S>(nan, S(-1), S(1e8), inf)), S(1e-3)),
                           Status::bad_command));
  EXPECT_EQ(c.actuator_omega_sq()(0), before(0));
  EXPECT_TRUE(quadftc::all_finite(c.actuator_omega_sq()));
  // Bad G, bad fault estimate, bad measurement: kept, reported.
  Mat4<S> g = this->M;
  g(1, 1) = nan;
  EXPECT_EQ(c.set_effectiveness(g), Status::bad_params);
  EXPECT_TRUE(quadftc::all_finite(c.effectiveness()));
  EXPECT_EQ(c.set_fault_estimate(Vec4<S>::Constant(S(0.95)), Vec4<S>::Zero()), Status::bad_params);
  // A reply that did not arrive (NaN, negative) is no bad command: that rotor's model stands in.
  EXPECT_EQ(c.set_measured_omega_sq(Vec4<S>(S(1), nan, S(1), S(1))), Status::telemetry_missing);
  EXPECT_EQ(c.set_measured_omega_sq(Vec4<S>(S(1), S(1), S(-1), S(1))), Status::telemetry_missing);
  EXPECT_EQ(c.set_measured_omega_sq(Vec4<S>(S(1), S(1), S(1), S(1e13))),
            Status::telemetry_missing | Status::bad_command);
  out = c.compute(VehicleState<S>{Quat<S>::Identity(), Vec3<S>::Zero(), S(0), S(0)}, this->level());
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
}

// Configuration is refused, never replaced: each invalid field alone is named by validate(),
// the law reports bad_params and outputs the refused command (zero wrench, rotors at minimum).
TYPED_TEST(IndiTest, EveryInvalidFieldIsNamedAndRefused) {
  using S = TypeParam;
  using quadftc::IndiAdaptationField;
  using quadftc::IndiGainsField;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const IndiGains<S> good = quadftc::presets::tuned_indi<S>();
  ASSERT_TRUE(quadftc::is_valid(good.validate()));
  struct GainCase {
    void (*spoil)(IndiGains<S>&, S);
    IndiGainsField field;
  };
  const GainCase gain_cases[] = {
      {[](IndiGains<S>& g, S) { g.bandwidth_rad_s[1] = S(0); }, IndiGainsField::bandwidth_rad_s},
      {[](IndiGains<S>& g, S n) { g.damping[2] = n; }, IndiGainsField::damping},
      {[](IndiGains<S>& g, S) { g.filter_cutoff_hz = S(2e4); }, IndiGainsField::filter_cutoff_hz},
      {[](IndiGains<S>& g, S) { g.filter_damping = S(0.05); }, IndiGainsField::filter_damping},
      {[](IndiGains<S>& g, S) { g.motor_time_constant_s = S(0); }, IndiGainsField::motor_time_constant_s},
      {[](IndiGains<S>& g, S) { g.rotor_inertia_kgm2 = S(-1e-6); }, IndiGainsField::rotor_inertia_kgm2},
      {[](IndiGains<S>& g, S n) { g.speed_unit_rad_s = n; }, IndiGainsField::speed_unit_rad_s},
      {[](IndiGains<S>& g, S) { g.speed_deficit_time_s = S(0); }, IndiGainsField::speed_deficit_time_s},
      {[](IndiGains<S>& g, S n) { g.speed_deficit_time_s = n; }, IndiGainsField::speed_deficit_time_s},
      {[](IndiGains<S>& g, S) { g.telemetry_delay_steps = -1; }, IndiGainsField::telemetry_delay_steps},
      {[](IndiGains<S>& g, S) { g.telemetry_delay_steps = 5; }, IndiGainsField::telemetry_delay_steps},
  };
  const VehicleState<S> x{this->tilted(), Vec3<S>(S(0.1), S(0), S(0)), S(0), S(0)};
  for (const GainCase& gc : gain_cases) {
    IndiGains<S> g = good;
    gc.spoil(g, nan);
    EXPECT_EQ(g.validate(), gc.field);
    IndiAttitude<S> c(this->vehicle, g, this->M);
    EXPECT_EQ(c.status(), Status::bad_params);
    const LawOutput<S> out = c.compute(x, this->level());
    EXPECT_EQ(out.status, Status::bad_params);
    EXPECT_EQ(out.wrench, Vec4<S>::Zero());
  }
  const IndiAdaptation<S> good_a = quadftc::presets::tuned_indi_adaptation<S>();
  ASSERT_TRUE(quadftc::is_valid(good_a.validate()));
  struct AdaptCase {
    void (*spoil)(IndiAdaptation<S>&, S);
    IndiAdaptationField field;
  };
  const AdaptCase adapt_cases[] = {
      {[](IndiAdaptation<S>& a, S) { a.rate_rho = S(1); }, IndiAdaptationField::rate_rho},
      {[](IndiAdaptation<S>& a, S n) { a.rate_kappa = n; }, IndiAdaptationField::rate_kappa},
      {[](IndiAdaptation<S>& a, S) { a.min_excitation_omega_sq = S(0); }, IndiAdaptationField::min_excitation_omega_sq},
      {[](IndiAdaptation<S>& a, S) { a.theta_max = S(-0.1); }, IndiAdaptationField::theta_max},
  };
  for (const AdaptCase& ac : adapt_cases) {
    IndiAdaptation<S> a = good_a;
    ac.spoil(a, nan);
    EXPECT_EQ(a.validate(), ac.field);
    IndiAttitude<S> c(this->vehicle, good, this->M, {}, quadftc::presets::tuned_gains<S>(), a);
    EXPECT_EQ(c.status(), Status::bad_params);
    EXPECT_EQ(c.compute(x, this->level()).wrench, Vec4<S>::Zero());
  }
  // A non-finite mixer is refused the same way.
  Mat4<S> bad_m = this->M;
  bad_m(0, 0) = nan;
  IndiAttitude<S> c(this->vehicle, good, bad_m);
  EXPECT_EQ(c.status(), Status::bad_params);
  EXPECT_EQ(c.compute(x, this->level()).wrench, Vec4<S>::Zero());
}

// set_fault_estimate builds G = faulted_effectiveness(M, 1 - theta_rho, 1 - theta_kappa).
TYPED_TEST(IndiTest, FaultEstimateScalesColumns) {
  using S = TypeParam;
  IndiAttitude<S> c = tuned<S>(this->vehicle, this->M);
  ASSERT_EQ(c.set_fault_estimate(Vec4<S>(S(0.2), S(0), S(0), S(0)), Vec4<S>(S(0.1), S(0), S(0), S(0))), Status::ok);
  EXPECT_NEAR(c.effectiveness()(2, 0), S(0.8) * this->M(2, 0), per_type<S>(1e-15, 1e-20));
  EXPECT_NEAR(c.effectiveness()(3, 0), S(0.9) * this->M(3, 0), per_type<S>(1e-17, 1e-22));
  EXPECT_EQ(c.effectiveness()(2, 2), this->M(2, 2));
  EXPECT_EQ(c.theta_rho_hat()(0), S(0.2));
  c.reset();
  EXPECT_NEAR(c.effectiveness()(2, 0), S(0.8) * this->M(2, 0), per_type<S>(1e-15, 1e-20));
}

TYPED_TEST(IndiTest, NoHeapUse) {
  using S = TypeParam;
  IndiAttitude<S> c(this->vehicle, this->hand_gains(S(1e-5)), this->M, {}, quadftc::presets::tuned_gains<S>(),
                    quadftc::presets::tuned_indi_adaptation<S>());
  const quadftc::Allocator<S> alloc(quadftc::allocator_params<S>(this->vehicle));
  const VehicleState<S> x{this->tilted(), Vec3<S>(S(0.1), S(0), S(0)), S(0), S(0)};
  quadftc::test::NoHeap guard;
  for (int k = 0; k < 3; ++k) {
    const LawOutput<S> out = c.compute(x, this->level());
    const Allocation<S> a = alloc.allocate(c.effectiveness(), out.wrench);
    (void)c.adapt(out, a, S(1e-3));
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
