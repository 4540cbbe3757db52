// Tests of adaptive_ftc.hpp: one adaptation step against a hand-computed regressor for the
// "+" frame, B_hat tracking the estimates, the projection set, zero error, saturation
// freezing, bad input, the rank-one allocation of B_hat against the LU one, and along a
// faulted closed loop (sim::RigidBody, unsaturated) the Lyapunov function with the
// theta-tilde terms is non-increasing while V alone is not.

#include "quadftc/adaptive_ftc.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>

#include "quadftc/allocation.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/fault_estimator.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/sim/rigid_body.hpp"
#include "test_support.hpp"

namespace {

using quadftc::AdaptationGains;
using quadftc::AdaptiveFtc;
using quadftc::AdaptiveOptions;
using quadftc::Allocation;
using quadftc::BacksteppingOptions;
using quadftc::Constants;
using quadftc::ControlMode;
using quadftc::LawOutput;
using quadftc::Mat4;
using quadftc::Quat;
using quadftc::SaturationPolicy;
using quadftc::Setpoint;
using quadftc::Status;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::VehicleParams;
using quadftc::VehicleState;
using quadftc::test::per_type;

template <typename S>
class AdaptiveFtcTest : public ::testing::Test {
 protected:
  VehicleParams<S> vehicle = quadftc::presets::paper_testbed<S>();
  Mat4<S> M = quadftc::plus_mixer(vehicle);
  std::mt19937 rng{777u};

  AdaptiveFtc<S> make(const AdaptationGains<S>& a, ControlMode mode = ControlMode::attitude,
                      SaturationPolicy policy = SaturationPolicy::freeze_saturated) {
    BacksteppingOptions<S> o;
    o.mode = mode;
    AdaptiveOptions<S> ao;
    ao.method = quadftc::AdaptationMethod::gradient;  // the paper's law, eqs. (29)-(30)
    ao.saturation = policy;
    return AdaptiveFtc<S>(vehicle, quadftc::presets::tuned_gains<S>(), a, M, o, ao);
  }
  static AdaptationGains<S> gains(S sigma_rho, S sigma_kappa, S lo = S(0), S hi = S(0.9)) {
    return AdaptationGains<S>{{sigma_rho, sigma_rho, sigma_rho, sigma_rho},
                              {sigma_kappa, sigma_kappa, sigma_kappa, sigma_kappa},
                              lo,
                              hi};
  }
  static Allocation<S> applied(const Vec4<S>& omega_sq, std::uint8_t saturated = 0) {
    return Allocation<S>{omega_sq, Vec4<S>::Zero(), saturated, Status::ok};
  }
  // A law output with the given z and g2 (the fields adapt() reads).
  static LawOutput<S> output(const Vec4<S>& z, const Vec4<S>& g2) {
    LawOutput<S> out;
    out.wrench.setZero();
    out.z = z;
    out.g2 = g2;
    out.stabilising.setZero();
    out.error = Quat<S>::Identity();
    out.status = Status::ok;
    return out;
  }
  Vec4<S> g2_at(S r33) const {
    return Vec4<S>(-r33 / vehicle.mass_kg, S(1) / vehicle.inertia_kgm2[0], S(1) / vehicle.inertia_kgm2[1],
                   S(1) / vehicle.inertia_kgm2[2]);
  }
};
TYPED_TEST_SUITE(AdaptiveFtcTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(AdaptiveFtcTest, StartsHealthy) {
  using S = TypeParam;
  AdaptiveFtc<S> ftc = this->make(quadftc::presets::tuned_adaptation<S>());
  EXPECT_EQ(ftc.status(), Status::ok);
  EXPECT_EQ(ftc.theta_rho_hat(), Vec4<S>::Zero());
  EXPECT_EQ(ftc.theta_kappa_hat(), Vec4<S>::Zero());
  EXPECT_EQ(ftc.effectiveness(), this->M);
  // A positive theta_min starts the estimates there.
  AdaptiveFtc<S> lifted = this->make(this->gains(S(1e-3), S(1e-3), S(0.1), S(0.5)));
  EXPECT_EQ(lifted.theta_rho_hat(), Vec4<S>::Constant(S(0.1)));
  EXPECT_NEAR(lifted.effectiveness()(0, 0), S(0.9) * this->vehicle.thrust_coeff, S(1e-3) * this->vehicle.thrust_coeff);
}

// Eqs. (29)-(30) for the "+" frame written out per rotor: rotor 1 front (x = +l), 2 right
// (y = +l), 3 rear, 4 left; yaw signs (-1, +1, -1, +1).
TYPED_TEST(AdaptiveFtcTest, OneStepMatchesHandComputedRegressor) {
  using S = TypeParam;
  const S sr = S(2e-3), sk = S(0.5), dt = S(1e-3);
  AdaptiveFtc<S> ftc = this->make(this->gains(sr, sk), ControlMode::altitude_attitude);
  const S z1 = S(1.0), z2 = S(0.01), z3 = S(-0.012), z4 = S(0.3);
  const S r33 = S(0.9);
  const Vec4<S> om(S(1.4e8), S(1.5e8), S(1.3e8), S(1.45e8));
  const Status st = ftc.adapt(this->output(Vec4<S>(z1, z2, z3, z4), this->g2_at(r33)), this->applied(om), dt);

  const S m = this->vehicle.mass_kg, rho = this->vehicle.thrust_coeff, kap = this->vehicle.torque_coeff;
  const S l = this->vehicle.arm_length_m;
  const S J1 = this->vehicle.inertia_kgm2[0], J2 = this->vehicle.inertia_kgm2[1], J3 = this->vehicle.inertia_kgm2[2];
  // z_A^T g2A M1[:, s] = z1 (-R33/m) rho + z2 (1/J1) (-rho y_s) + z3 (1/J2) (rho x_s)
  const S thrust_part = z1 * (-r33 / m) * rho;
  const S rate1 = -sr * (thrust_part + z3 / J2 * (rho * l)) * om(0);
  const S rate2 = -sr * (thrust_part + z2 / J1 * (-rho * l)) * om(1);
  const S rate3 = -sr * (thrust_part + z3 / J2 * (-rho * l)) * om(2);
  const S rate4 = -sr * (thrust_part + z2 / J1 * (rho * l)) * om(3);
  ASSERT_GT(rate1, S(0));
  ASSERT_GT(rate2, S(0));
  ASSERT_GT(rate3, S(0));
  ASSERT_GT(rate4, S(0));
  const S tol = per_type<S>(1e-6, 1e-14);
  EXPECT_NEAR(ftc.theta_rho_hat()(0), dt * rate1, tol);
  EXPECT_NEAR(ftc.theta_rho_hat()(1), dt * rate2, tol);
  EXPECT_NEAR(ftc.theta_rho_hat()(2), dt * rate3, tol);
  EXPECT_NEAR(ftc.theta_rho_hat()(3), dt * rate4, tol);
  // z_B g2B M2[s] = z4 (1/J3) (sigma_s kappa): rotors 1, 3 (sigma = -1) go up, 2, 4 would
  // go below 0 and are projected onto it.
  EXPECT_NEAR(ftc.theta_kappa_hat()(0), dt * sk * z4 / J3 * kap * om(0), tol);
  EXPECT_NEAR(ftc.theta_kappa_hat()(2), dt * sk * z4 / J3 * kap * om(2), tol);
  EXPECT_EQ(ftc.theta_kappa_hat()(1), S(0));
  EXPECT_EQ(ftc.theta_kappa_hat()(3), S(0));
  // Resting on the healthy lower bound is normal flight, not a flag.
  EXPECT_FALSE(quadftc::has(st, Status::estimate_on_bound));
  EXPECT_FALSE(quadftc::has(st, Status::adaptation_frozen));
  // B_hat follows: column s of M scaled by 1 - theta (first three rows) and 1 - theta_kappa.
  for (int s = 0; s < 4; ++s) {
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(ftc.effectiveness()(r, s), this->M(r, s) * (S(1) - ftc.theta_rho_hat()(s)),
                  per_type<S>(1e-7, 1e-15) * rho);
    }
    EXPECT_NEAR(ftc.effectiveness()(3, s), this->M(3, s) * (S(1) - ftc.theta_kappa_hat()(s)),
                per_type<S>(1e-7, 1e-15) * kap);
  }
}

TYPED_TEST(AdaptiveFtcTest, AttitudeModeIgnoresThrustRow) {
  using S = TypeParam;
  AdaptiveFtc<S> ftc = this->make(this->gains(S(2e-3), S(0.5)));
  // The law in attitude mode gives z1 = 0 whatever p_z, v_z are.
  const VehicleState<S> x{quadftc::from_euler_zyx<S>(S(0.1), S(-0.05), S(0)), Vec3<S>(S(0.2), S(0), S(0)), S(5),
                          S(-3)};
  const LawOutput<S> out = ftc.compute(x, Setpoint<S>{Quat<S>::Identity(), S(0)});
  EXPECT_EQ(out.z(0), S(0));
  (void)ftc.adapt(out, this->applied(Vec4<S>::Constant(S(1.45e8))), S(1e-3));
  // Roll rotors 2 and 4 move in opposite directions: one up, the other held at 0.
  EXPECT_TRUE((ftc.theta_rho_hat()(1) > S(0)) != (ftc.theta_rho_hat()(3) > S(0)));
  EXPECT_TRUE((ftc.theta_rho_hat()(0) > S(0)) != (ftc.theta_rho_hat()(2) > S(0)));
}

TYPED_TEST(AdaptiveFtcTest, ZeroErrorLeavesEstimatesUnchanged) {
  using S = TypeParam;
  AdaptiveFtc<S> ftc = this->make(this->gains(S(2e-3), S(0.5)), ControlMode::altitude_attitude);
  // Move the estimates off the bound first.
  for (int i = 0; i < 50; ++i) {
    (void)ftc.adapt(this->output(Vec4<S>(S(1), S(0), S(0), S(0.3)), this->g2_at(S(1))),
                    this->applied(Vec4<S>::Constant(S(1.45e8))), S(1e-3));
  }
  const Vec4<S> rho = ftc.theta_rho_hat(), kap = ftc.theta_kappa_hat();
  const Mat4<S> b = ftc.effectiveness();
  ASSERT_GT(rho.minCoeff(), S(0));
  // At the setpoint, at rest: z = 0.
  const Quat<S> qd = quadftc::from_euler_zyx<S>(S(0.2), S(0.1), S(-1));
  const LawOutput<S> out = ftc.compute(VehicleState<S>{qd, Vec3<S>::Zero(), S(-1), S(0)}, Setpoint<S>{qd, S(-1)});
  ASSERT_LE(out.z.norm(), per_type<S>(1e-6, 1e-15));
  for (int i = 0; i < 100; ++i) {
    (void)ftc.adapt(this->output(Vec4<S>::Zero(), out.g2), this->applied(Vec4<S>::Constant(S(1.9e8))), S(1e-3));
  }
  EXPECT_EQ(ftc.theta_rho_hat(), rho);
  EXPECT_EQ(ftc.theta_kappa_hat(), kap);
  EXPECT_EQ(ftc.effectiveness(), b);
}

TYPED_TEST(AdaptiveFtcTest, EstimatesNeverLeaveTheta) {
  using S = TypeParam;
  const S lo = S(0.05), hi = S(0.6);
  AdaptiveFtc<S> ftc = this->make(this->gains(S(1), S(50), lo, hi), ControlMode::altitude_attitude);
  std::uniform_real_distribution<double> u(-1.0, 1.0), w(0.0, 1.0);
  int on_bound = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vec4<S> z(S(5 * u(this->rng)), S(5 * u(this->rng)), S(5 * u(this->rng)), S(5 * u(this->rng)));
    const Vec4<S> om(S(2e8 * w(this->rng)), S(2e8 * w(this->rng)), S(2e8 * w(this->rng)), S(2e8 * w(this->rng)));
    const Status st = ftc.adapt(this->output(z, this->g2_at(S(u(this->rng)))), this->applied(om), S(1e-3));
    if (quadftc::has(st, Status::estimate_on_bound)) ++on_bound;
    // The flag says exactly "some estimate sits on theta_max".
    const bool at_hi = ftc.theta_rho_hat().maxCoeff() >= hi || ftc.theta_kappa_hat().maxCoeff() >= hi;
    ASSERT_EQ(quadftc::has(st, Status::estimate_on_bound), at_hi);
    ASSERT_GE(ftc.theta_rho_hat().minCoeff(), lo);
    ASSERT_LE(ftc.theta_rho_hat().maxCoeff(), hi);
    ASSERT_GE(ftc.theta_kappa_hat().minCoeff(), lo);
    ASSERT_LE(ftc.theta_kappa_hat().maxCoeff(), hi);
    ASSERT_TRUE(quadftc::all_finite(ftc.effectiveness()));
  }
  EXPECT_GT(on_bound, 100);  // the gains are large enough to hit theta_max often
  // B_hat keeps every column: (1 - hi) of M at worst.
  for (int s = 0; s < 4; ++s) {
    EXPECT_GE(ftc.effectiveness()(0, s), (S(1) - hi) * this->M(0, s) * S(0.999));
  }
}

TYPED_TEST(AdaptiveFtcTest, SaturatedRotorsFreezeByDefault) {
  using S = TypeParam;
  const LawOutput<S> out = this->output(Vec4<S>(S(1), S(0), S(0), S(0.3)), this->g2_at(S(1)));
  const Allocation<S> sat = this->applied(Vec4<S>::Constant(S(1.96e8)), std::uint8_t{0b0101});
  AdaptiveFtc<S> frozen = this->make(this->gains(S(2e-3), S(0.5)), ControlMode::altitude_attitude);
  const Status st = frozen.adapt(out, sat, S(1e-3));
  EXPECT_TRUE(quadftc::has(st, Status::adaptation_frozen));
  EXPECT_EQ(frozen.theta_rho_hat()(0), S(0));
  EXPECT_EQ(frozen.theta_rho_hat()(2), S(0));
  EXPECT_EQ(frozen.theta_kappa_hat()(0), S(0));
  EXPECT_GT(frozen.theta_rho_hat()(1), S(0));
  EXPECT_GT(frozen.theta_rho_hat()(3), S(0));
  AdaptiveFtc<S> learning =
      this->make(this->gains(S(2e-3), S(0.5)), ControlMode::altitude_attitude, SaturationPolicy::keep_learning);
  const Status st2 = learning.adapt(out, sat, S(1e-3));
  EXPECT_FALSE(quadftc::has(st2, Status::adaptation_frozen));
  EXPECT_GT(learning.theta_rho_hat().minCoeff(), S(0));
  EXPECT_EQ(learning.theta_rho_hat()(1), frozen.theta_rho_hat()(1));
}

// Estimation::none (PaperAdaptiveFtc) is the same gradient law without the estimator: the
// same estimates and B_hat bit for bit along a random sequence (saturated rotors included),
// none of the estimator's members or state, and the composite method refused.
TYPED_TEST(AdaptiveFtcTest, WithoutTheEstimatorTheGradientLawIsUnchanged) {
  using S = TypeParam;
  using Paper = quadftc::PaperAdaptiveFtc<S>;
  static_assert(quadftc::detail::has_fault_estimator<AdaptiveFtc<S>>::value, "default carries the estimator");
  static_assert(!quadftc::detail::has_fault_estimator<Paper>::value, "Estimation::none has no fault_report()");
  EXPECT_GE(sizeof(AdaptiveFtc<S>) + alignof(S), sizeof(Paper) + sizeof(quadftc::FaultEstimator<S>));

  BacksteppingOptions<S> o;
  o.mode = ControlMode::altitude_attitude;
  AdaptiveOptions<S> ao;
  ao.method = quadftc::AdaptationMethod::gradient;
  const AdaptationGains<S> a = this->gains(S(2e-3), S(0.5), S(0), S(0.9));
  AdaptiveFtc<S> with(this->vehicle, quadftc::presets::tuned_gains<S>(), a, this->M, o, ao);
  Paper without(this->vehicle, quadftc::presets::tuned_gains<S>(), a, this->M, o, ao);
  ASSERT_EQ(with.status(), Status::ok);
  ASSERT_EQ(without.status(), Status::ok);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int moved = 0;
  for (int k = 0; k < 500; ++k) {
    const Vec4<S> z(S(u(this->rng)), S(0.05 * u(this->rng)), S(0.05 * u(this->rng)), S(0.3 * u(this->rng)));
    const Vec4<S> om = Vec4<S>::Constant(S(1.4e8)) + S(3e7) * Vec4<S>(S(u(this->rng)), S(u(this->rng)),
                                                                      S(u(this->rng)), S(u(this->rng)));
    const auto saturated = static_cast<std::uint8_t>(k % 7 == 0 ? (k / 7) % 16 : 0);
    const Status s1 = with.adapt(this->output(z, this->g2_at(S(0.95))), this->applied(om, saturated), S(1e-3));
    const Status s2 = without.adapt(this->output(z, this->g2_at(S(0.95))), this->applied(om, saturated), S(1e-3));
    ASSERT_EQ(s1, s2) << "step " << k;
    ASSERT_EQ(with.theta_rho_hat(), without.theta_rho_hat()) << "step " << k;
    ASSERT_EQ(with.theta_kappa_hat(), without.theta_kappa_hat()) << "step " << k;
    ASSERT_EQ(with.effectiveness(), without.effectiveness()) << "step " << k;
    moved += with.theta_rho_hat() != Vec4<S>::Zero() ? 1 : 0;
  }
  EXPECT_GT(moved, 100);  // the sequence exercised the law, not only its lower bound

  ao.method = quadftc::AdaptationMethod::composite;
  const Paper composite(this->vehicle, quadftc::presets::tuned_gains<S>(), a, this->M, o, ao);
  EXPECT_EQ(composite.status(), Status::bad_params);
  EXPECT_EQ(ao.validate(false), quadftc::AdaptiveOptionsField::method);
  EXPECT_EQ(ao.validate(true), quadftc::AdaptiveOptionsField::none);
  EXPECT_EQ(composite.theta_rho_hat(), Vec4<S>::Zero());
  EXPECT_EQ(AdaptiveFtc<S>(this->vehicle, quadftc::presets::tuned_gains<S>(), a, this->M, o, ao).status(), Status::ok);

  // The default method, automatic: the composite law where the estimator is built in, the
  // paper's gradient law where it is not; both builds accept it.
  const AdaptiveOptions<S> defaults{};
  EXPECT_EQ(defaults.method, quadftc::AdaptationMethod::automatic);
  EXPECT_EQ(defaults.validate(false), quadftc::AdaptiveOptionsField::none);
  const AdaptiveFtc<S> full(this->vehicle, quadftc::presets::tuned_gains<S>(), a, this->M, o);
  const Paper paper(this->vehicle, quadftc::presets::tuned_gains<S>(), a, this->M, o);
  EXPECT_EQ(full.status(), Status::ok);
  EXPECT_EQ(paper.status(), Status::ok);
  EXPECT_EQ(full.method(), quadftc::AdaptationMethod::composite);
  EXPECT_TRUE(full.composite());
  EXPECT_EQ(paper.method(), quadftc::AdaptationMethod::gradient);
  EXPECT_FALSE(paper.composite());
}

// docs/theory.md §11.6: a yaw torque the allocator gave up (yaw_reduced) is not a model error,
// so the composite law drops the yaw row's tracking term (theta_kappa_hat holds, flagged as for
// a saturated rotor); keep_learning keeps it, and the paper's gradient law is unchanged.
TYPED_TEST(AdaptiveFtcTest, CompositeDropsTheYawTrackingTermWhenYawIsGivenUp) {
  using S = TypeParam;
  BacksteppingOptions<S> o;
  auto build = [&](quadftc::AdaptationMethod method, SaturationPolicy policy) {
    AdaptiveOptions<S> ao;
    ao.method = method;
    ao.saturation = policy;
    return AdaptiveFtc<S>(this->vehicle, quadftc::presets::tuned_gains<S>(), this->gains(S(2e-3), S(2e-3)), this->M,
                          o, ao);
  };
  // No observe(): the estimator has no data, so only the tracking terms act.
  const LawOutput<S> out = this->output(Vec4<S>(S(0), S(0.2), S(-0.1), S(0.5)), this->g2_at(S(1)));
  Allocation<S> given_up = this->applied(Vec4<S>::Constant(S(1.5e8)));
  given_up.status = Status::yaw_reduced;
  const Allocation<S> delivered = this->applied(Vec4<S>::Constant(S(1.5e8)));
  for (const auto policy : {SaturationPolicy::prediction_only, SaturationPolicy::freeze_saturated}) {
    AdaptiveFtc<S> held = build(quadftc::AdaptationMethod::composite, policy);
    AdaptiveFtc<S> moved = build(quadftc::AdaptationMethod::composite, policy);
    EXPECT_TRUE(quadftc::has(held.adapt(out, given_up, S(1e-3)), Status::adaptation_frozen));
    EXPECT_FALSE(quadftc::has(moved.adapt(out, delivered, S(1e-3)), Status::adaptation_frozen));
    EXPECT_EQ(held.theta_kappa_hat(), Vec4<S>::Zero());
    EXPECT_GT(moved.theta_kappa_hat().maxCoeff(), S(0));
    // The roll and pitch rows still drive theta_rho_hat, the same way in both.
    EXPECT_GT(held.theta_rho_hat().maxCoeff(), S(0));
    EXPECT_EQ(held.theta_rho_hat(), moved.theta_rho_hat());
  }
  AdaptiveFtc<S> learning = build(quadftc::AdaptationMethod::composite, SaturationPolicy::keep_learning);
  (void)learning.adapt(out, given_up, S(1e-3));
  EXPECT_GT(learning.theta_kappa_hat().maxCoeff(), S(0));
  AdaptiveFtc<S> paper = build(quadftc::AdaptationMethod::gradient, SaturationPolicy::freeze_saturated);
  AdaptiveFtc<S> paper_delivered = build(quadftc::AdaptationMethod::gradient, SaturationPolicy::freeze_saturated);
  (void)paper.adapt(out, given_up, S(1e-3));
  (void)paper_delivered.adapt(out, delivered, S(1e-3));
  EXPECT_GT(paper.theta_kappa_hat().maxCoeff(), S(0));
  EXPECT_EQ(paper.theta_kappa_hat(), paper_delivered.theta_kappa_hat());

  // coupling_rate_per_s is checked like the other rates: negative or NaN is refused.
  for (const S bad : {S(-1), std::numeric_limits<S>::quiet_NaN()}) {
    AdaptiveOptions<S> ao;
    ao.coupling_rate_per_s = bad;
    EXPECT_EQ(ao.validate(), quadftc::AdaptiveOptionsField::coupling_rate_per_s);
    EXPECT_STREQ(quadftc::field_name(ao.validate()), "coupling_rate_per_s");
    EXPECT_EQ(AdaptiveFtc<S>(this->vehicle, quadftc::presets::tuned_gains<S>(), this->gains(S(2e-3), S(2e-3)),
                             this->M, o, ao)
                  .status(),
              Status::bad_params);
  }
}

TYPED_TEST(AdaptiveFtcTest, BadInputAndParameters) {
  using S = TypeParam;
  AdaptiveFtc<S> ftc = this->make(this->gains(S(2e-3), S(0.5)), ControlMode::altitude_attitude);
  const LawOutput<S> out = this->output(Vec4<S>(S(1), S(0), S(0), S(0.3)), this->g2_at(S(1)));
  const Allocation<S> a = this->applied(Vec4<S>::Constant(S(1.5e8)));
  const S nan = std::numeric_limits<S>::quiet_NaN();
  for (const S dt : {S(0), S(-1e-3), nan, S(1)}) {
    EXPECT_EQ(ftc.adapt(out, a, dt), Status::bad_dt);
    EXPECT_EQ(ftc.theta_rho_hat(), Vec4<S>::Zero());
  }
  // A non-finite regressor holds that estimate (flagged) and keeps B_hat finite.
  LawOutput<S> bad = out;
  bad.z(0) = nan;
  EXPECT_TRUE(quadftc::has(ftc.adapt(bad, a, S(1e-3)), Status::adaptation_frozen));
  EXPECT_TRUE(quadftc::all_finite(ftc.theta_rho_hat()) && quadftc::all_finite(ftc.effectiveness()));
  // Bad construction: negative / NaN sigma, theta_max >= 1, non-finite mixer. Refused, not
  // replaced (docs/design.md §10): the estimates stay at 0, B_hat is zero (no finite M was
  // given), compute() demands nothing and adapt() changes nothing.
  AdaptationGains<S> g = this->gains(S(-1), nan, S(0), S(1));
  EXPECT_EQ(g.validate(), quadftc::AdaptationGainsField::sigma_rho | quadftc::AdaptationGainsField::sigma_kappa |
                              quadftc::AdaptationGainsField::theta_max);
  Mat4<S> m = this->M;
  m(2, 1) = nan;
  AdaptiveFtc<S> broken(this->vehicle, quadftc::presets::tuned_gains<S>(), g, m);
  EXPECT_EQ(broken.status(), Status::bad_params);
  EXPECT_EQ(broken.theta_max(), S(0));
  EXPECT_EQ(broken.effectiveness(), Mat4<S>::Zero());
  const LawOutput<S> refused = broken.compute(VehicleState<S>{quadftc::from_euler_zyx<S>(S(0.3), S(0), S(0)),
                                                              Vec3<S>::Zero(), S(0), S(0)},
                                              quadftc::Setpoint<S>{quadftc::Quat<S>::Identity(), S(0)});
  EXPECT_EQ(refused.wrench, Vec4<S>::Zero());
  EXPECT_EQ(refused.status, Status::bad_params);
  EXPECT_EQ(broken.adapt(out, a, S(1e-3)), Status::bad_params);
  EXPECT_EQ(broken.theta_rho_hat(), Vec4<S>::Zero());
  EXPECT_EQ(broken.theta_kappa_hat(), Vec4<S>::Zero());
  // Valid gains with a bad mixer alone are refused too; B_hat stays finite.
  AdaptiveFtc<S> bad_mixer(this->vehicle, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(), m);
  EXPECT_EQ(bad_mixer.status(), Status::bad_params);
  EXPECT_TRUE(quadftc::all_finite(bad_mixer.effectiveness()));
}

// Closed loop with a constant fault from t = 0 (alpha = beta = (0.8, 0.9, 1, 1)), level at
// rest at the setpoint, unsaturated allocation: V_a = V + sum theta_tilde^2 / (2 sigma) is
// non-increasing up to the sampling error, while V alone rises (the fault pushes the
// vehicle off the setpoint). Corollary 1: the attitude converges.
TYPED_TEST(AdaptiveFtcTest, LyapunovWithThetaTildeIsNonIncreasing) {
  using S = TypeParam;
  const auto run = [&](S dt, S* worst_increase, S* v_a0, S* v_a_end, S* v_max, Quat<S>* q_end) {
    AdaptiveFtc<S> ftc = this->make(quadftc::presets::tuned_adaptation<S>());
    const quadftc::Allocator<S> alloc(quadftc::AllocatorParams<S>{S(0), S(1e12), quadftc::AxisPriority::roll_pitch_thrust_yaw});
    const Vec4<S> theta_rho(S(0.2), S(0.1), S(0), S(0)), theta_kappa(S(0.2), S(0.1), S(0), S(0));
    const Mat4<S> b_true = quadftc::faulted_effectiveness<S, 4>(this->M, Vec4<S>::Ones() - theta_rho,
                                                                Vec4<S>::Ones() - theta_kappa);
    const quadftc::sim::RigidBody<S> body(quadftc::sim::RigidBodyParams<S>{
        this->vehicle.mass_kg,
        Vec3<S>(this->vehicle.inertia_kgm2[0], this->vehicle.inertia_kgm2[1], this->vehicle.inertia_kgm2[2]),
        this->vehicle.gravity_mps2});
    quadftc::sim::RigidBodyState<S> x;
    x.attitude = Quat<S>::Identity();  // level, at rest: V(0) = 0, V_a(0) = theta_tilde terms
    const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
    *worst_increase = S(0);
    *v_max = S(0);
    S v_prev = S(0);
    S v_plain_prev = S(0);
    const int steps = static_cast<int>(S(8) / dt);
    for (int n = 0; n < steps; ++n) {
      const VehicleState<S> vs{x.attitude, x.body_rate_rad_s, x.position_m.z(), x.velocity_mps.z()};
      const LawOutput<S> out = ftc.compute(vs, sp);
      const S v_a = ftc.lyapunov(out, theta_rho, theta_kappa);
      const S v = ftc.lyapunov(out);
      if (n > 0) *v_max = std::max(*v_max, v - v_plain_prev);
      v_plain_prev = v;
      if (dt == S(1e-3) && (n == 1000 || n == 3000)) {
        std::printf("t = %g s: theta_rho_hat = %.4f %.4f %.4f %.4f, theta_kappa_hat = %.4f %.4f %.4f %.4f\n",
                    static_cast<double>(S(n) * dt), static_cast<double>(ftc.theta_rho_hat()(0)),
                    static_cast<double>(ftc.theta_rho_hat()(1)), static_cast<double>(ftc.theta_rho_hat()(2)),
                    static_cast<double>(ftc.theta_rho_hat()(3)), static_cast<double>(ftc.theta_kappa_hat()(0)),
                    static_cast<double>(ftc.theta_kappa_hat()(1)), static_cast<double>(ftc.theta_kappa_hat()(2)),
                    static_cast<double>(ftc.theta_kappa_hat()(3)));
      }
      if (n == 0) *v_a0 = v_a;
      if (n > 0) *worst_increase = std::max(*worst_increase, v_a - v_prev);
      v_prev = v_a;
      const Allocation<S> a = alloc.allocate(ftc.effectiveness(), out.wrench);
      EXPECT_FALSE(quadftc::has(a.status, Status::rotor_saturated));
      const Vec4<S> w = b_true * a.omega_sq;
      x = body.step(x, w, w, dt);
      (void)ftc.adapt(out, a, dt);
      EXPECT_GE(ftc.theta_rho_hat().minCoeff(), S(0));
      EXPECT_LE(ftc.theta_rho_hat().maxCoeff(), S(0.9));
    }
    *v_a_end = v_prev;
    *q_end = x.attitude;
  };
  S worst1, v0, v_end, v_max;
  Quat<S> q_end;
  run(S(1e-3), &worst1, &v0, &v_end, &v_max, &q_end);
  EXPECT_LT(v_end, S(0.5) * v0);
  // V alone is not monotone: the fault pushes the vehicle off the setpoint.
  EXPECT_GT(v_max, S(1e-3));
  // Sampling error only: it shrinks when the step is halved.
  S worst2, v0b, v_endb, v_maxb;
  Quat<S> q_b;
  run(S(5e-4), &worst2, &v0b, &v_endb, &v_maxb, &q_b);
  EXPECT_LE(worst1, S(1e-4) * v0);
  EXPECT_LE(worst2, S(0.6) * worst1 + S(1e-7) * v0);
  // (q, omega) -> (q_d, 0): within 2 deg after 8 s.
  EXPECT_LT(S(2) * std::atan2(q_end.vec().norm(), std::abs(q_end.w())), S(2) * Constants<S>::deg_to_rad());
  std::printf("V_a(0) = %.6g, V_a(8 s) = %.6g, worst per-step increase %.3g (dt 1 ms), %.3g (dt 0.5 ms)\n",
              static_cast<double>(v0), static_cast<double>(v_end), static_cast<double>(worst1),
              static_cast<double>(worst2));
}

// docs/design.md §7.2-7.3 with Table 2 as published, 1 kHz, true state, rigid body without motor lag,
// from a 0.01 rad roll: (a) without rotor limits the sampled loop is unstable, since
// k T = 4200 / s * 1 ms = 4.2 > 2 makes the rate error grow by |1 - k T| = 3.2 per step;
// (b) with the testbed's 0..14,000 rpm the rotors sit on a limit almost every step, the
// vehicle stays upright and chatters. Printed numbers feed docs/theory.md.
TYPED_TEST(AdaptiveFtcTest, PaperGainsAtOneKilohertz) {
  using S = TypeParam;
  const auto run = [&](S omega_sq_max, int steps, S* final_tilt, S* max_rate) {
    AdaptiveFtc<S> ftc(this->vehicle, quadftc::presets::paper_gains<S>(), quadftc::presets::paper_adaptation<S>(),
                       this->M);
    const quadftc::Allocator<S> alloc(
        quadftc::AllocatorParams<S>{S(0), omega_sq_max, quadftc::AxisPriority::roll_pitch_thrust_yaw});
    const quadftc::sim::RigidBody<S> body(quadftc::sim::RigidBodyParams<S>{
        this->vehicle.mass_kg,
        Vec3<S>(this->vehicle.inertia_kgm2[0], this->vehicle.inertia_kgm2[1], this->vehicle.inertia_kgm2[2]),
        this->vehicle.gravity_mps2});
    quadftc::sim::RigidBodyState<S> x;
    x.attitude = quadftc::from_euler_zyx<S>(S(0.01), S(0), S(0));
    int saturated = 0;
    *max_rate = S(0);
    for (int n = 0; n < steps; ++n) {
      const LawOutput<S> out =
          ftc.compute(VehicleState<S>{x.attitude, x.body_rate_rad_s, S(0), S(0)}, Setpoint<S>{Quat<S>::Identity(), S(0)});
      const Allocation<S> a = alloc.allocate(ftc.effectiveness(), out.wrench);
      if (a.saturated != 0u) ++saturated;
      const Vec4<S> w = this->M * a.omega_sq;
      x = body.step(x, w, w, S(1e-3));
      (void)ftc.adapt(out, a, S(1e-3));
      *max_rate = std::max(*max_rate, x.body_rate_rad_s.norm());
    }
    *final_tilt = quadftc::tilt_angle(x.attitude) * Constants<S>::rad_to_deg();
    return S(saturated) / S(steps);
  };
  S tilt_free, rate_free, tilt_lim, rate_lim;
  // (a) Limits far away: the only clip left is Omega_bar >= 0. Five steps suffice.
  (void)run(S(1e12), 5, &tilt_free, &rate_free);
  EXPECT_GT(rate_free, S(50));  // from rest, |omega| grows ~3x per step
  // (b) The testbed's limits.
  const S frac = run(quadftc::allocator_params(this->vehicle).omega_sq_max, 2000, &tilt_lim, &rate_lim);
  std::printf("paper gains, 1 kHz: no limits |omega| after 5 steps %.3g rad/s; testbed limits: saturated %.1f %% "
              "of steps, tilt after 2 s %.3g deg, max |omega| %.3g rad/s\n",
              static_cast<double>(rate_free), static_cast<double>(S(100) * frac), static_cast<double>(tilt_lim),
              static_cast<double>(rate_lim));
  EXPECT_GT(frac, S(0.9));
  EXPECT_LT(tilt_lim, S(1));
}

// allocate() is the rank-one form of eq. (15) with M^-1 from the constructor: the allocator's
// rank-one allocate with alpha = 1 - theta_rho_hat, beta = 1 - theta_kappa_hat, bit for
// bit, and the LU allocation of B_hat to rounding, while the estimates move through Theta
// (random tracking errors, the applied speeds of each allocation). A refused mixer has no
// inverse: allocate() is then the LU path.
TYPED_TEST(AdaptiveFtcTest, AllocateIsTheRankOneSolveOfBHat) {
  using S = TypeParam;
  AdaptiveFtc<S> ftc = this->make(this->gains(S(10), S(1000)));
  const quadftc::Allocator<S> alloc(quadftc::allocator_params(this->vehicle));
  const S hi = alloc.params().omega_sq_max;
  const S hover = this->vehicle.mass_kg * this->vehicle.gravity_mps2;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto draw = [&](double scale) { return S(scale * u(this->rng)); };
  constexpr int steps = 400;
  int same_status = 0;
  S worst = S(0);
  Vec4<S> theta_seen = Vec4<S>::Zero();
  for (int n = 0; n < steps; ++n) {
    const S thrust = hover + draw(0.3) * hover;
    const S roll = draw(0.2);
    const S pitch = draw(0.2);
    const S yaw = draw(0.02);
    const Vec4<S> w(thrust, roll, pitch, yaw);
    const Vec4<S> alpha = Vec4<S>::Ones() - ftc.theta_rho_hat();
    const Vec4<S> beta = Vec4<S>::Ones() - ftc.theta_kappa_hat();
    const Allocation<S> a = ftc.allocate(alloc, w);
    const Allocation<S> rank_one = alloc.allocate(ftc.effectiveness(), ftc.mixer_inverse(), alpha, beta, w);
    const Allocation<S> lu = alloc.allocate(ftc.effectiveness(), w);
    EXPECT_EQ(a.omega_sq, rank_one.omega_sq);
    EXPECT_EQ(a.unallocated, rank_one.unallocated);
    EXPECT_EQ(a.saturated, rank_one.saturated);
    EXPECT_EQ(a.status, rank_one.status);
    EXPECT_FALSE(quadftc::has(a.status, Status::allocation_singular));
    worst = std::max(worst, (a.omega_sq - lu.omega_sq).cwiseAbs().maxCoeff() / hi);
    same_status += a.status == lu.status && a.saturated == lu.saturated ? 1 : 0;
    const S z1 = draw(0.1);
    const S z2 = draw(0.1);
    const S z3 = draw(0.1);
    (void)ftc.adapt(this->output(Vec4<S>(S(0), z1, z2, z3), this->g2_at(S(1))), a, S(1e-3));
    theta_seen = theta_seen.cwiseMax(ftc.theta_rho_hat() - ftc.theta_kappa_hat()).cwiseMax(ftc.theta_rho_hat());
  }
  std::printf("rank-one vs LU allocation of B_hat: largest difference %.3g of omega_sq_max, same status %d of %d\n",
              static_cast<double>(worst), same_status, steps);
  // Every rotor's estimates left the healthy value, with theta_rho != theta_kappa (alpha != beta).
  EXPECT_GT(theta_seen.minCoeff(), S(0.05));
  EXPECT_LE(worst, per_type<S>(1e-5, 1e-13));
  // As for the allocator's own comparison (test_allocation_rank_one): a demand on a limit may
  // flip a rounding-level reduced-axis bit.
  EXPECT_GE(same_status, steps - steps / 50);

  Mat4<S> bad = this->M;
  bad(0, 0) = std::numeric_limits<S>::quiet_NaN();
  const AdaptiveFtc<S> refused(this->vehicle, quadftc::presets::tuned_gains<S>(),
                               quadftc::presets::tuned_adaptation<S>(), bad);
  EXPECT_FALSE(refused.mixer_inverse().regular);
  const Vec4<S> w(hover, S(0.05), S(-0.05), S(0.01));
  const Allocation<S> r = refused.allocate(alloc, w);
  const Allocation<S> r_lu = alloc.allocate(refused.effectiveness(), w);
  EXPECT_EQ(r.omega_sq, r_lu.omega_sq);
  EXPECT_EQ(r.status, r_lu.status);
}

TYPED_TEST(AdaptiveFtcTest, NoHeapUse) {
  using S = TypeParam;
  AdaptiveFtc<S> ftc = this->make(quadftc::presets::tuned_adaptation<S>());
  const VehicleState<S> x{quadftc::from_euler_zyx<S>(S(0.1), S(-0.2), S(0.3)), Vec3<S>(S(0.1), S(0.2), S(0)), S(0),
                          S(0)};
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  const Allocation<S> a = this->applied(Vec4<S>::Constant(S(1.45e8)));
  const quadftc::Allocator<S> alloc(quadftc::allocator_params(this->vehicle));
  quadftc::test::NoHeap guard;
  const LawOutput<S> out = ftc.compute(x, sp);
  const Status st = ftc.adapt(out, a, S(1e-3));
  const Allocation<S> b = ftc.allocate(alloc, out.wrench);
  const S v = ftc.lyapunov(out, Vec4<S>::Zero(), Vec4<S>::Zero());
  EXPECT_TRUE(std::isfinite(v) && quadftc::all_finite(ftc.effectiveness()) && quadftc::all_finite(b.omega_sq));
  EXPECT_FALSE(quadftc::has(st, Status::bad_dt));
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
