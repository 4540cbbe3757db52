// Tests of fault_estimator.hpp: the synchronised filter's derivative against the analytic
// derivative of a filtered sinusoid, the filtered regressor against a numerically integrated
// rigid body (sim::RigidBody) with known faults, recovery of the faults and nuisances from an
// open-loop excitation, detection timing and hysteresis, the independent model's confidence,
// complete loss from telemetry, sustained jumps and the nuisance hold after them, no heap use,
// bad input, and bad configuration: every field of FaultEstimatorParams made invalid alone is
// named by validate() and refused by the estimator and by an AdaptiveFtc carrying it
// (docs/design.md §10).

#include "quadftc/fault_estimator.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/allocation.hpp"

#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/sim/rigid_body.hpp"
#include "test_support.hpp"

namespace {

using quadftc::FaultEstimator;
using quadftc::FaultEstimatorField;
using quadftc::FaultEstimatorParams;
using quadftc::FaultModel;
using quadftc::Mat4;
using quadftc::Status;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::VehicleParams;
using quadftc::test::per_type;

template <typename S>
class FaultEstimatorTest : public ::testing::Test {
 protected:
  VehicleParams<S> vehicle = quadftc::presets::paper_testbed<S>();
  Mat4<S> M = quadftc::plus_mixer(vehicle);

  static FaultEstimatorParams<S> no_lag() {
    FaultEstimatorParams<S> p;
    p.motor_time_constant_up_s = S(0);
    p.motor_time_constant_down_s = S(0);
    return p;
  }

  // Open-loop excitation of a free rigid body (true mass mass_true_kg) with true effectiveness
  // eta (coupled) from t = fault_time_s, torque bias b: trimmed hover speeds plus sinusoids of
  // `amplitude` x hover squared speed at four frequencies, zero-order held at 1 kHz; the
  // estimator sees the exact gyro and specific force and the held squared speeds.
  struct Flight {
    S mass_true_kg;
    Vec4<S> eta;
    Vec3<S> bias_nm;
    S fault_time_s;
    S amplitude;
  };
  template <class OnStep>
  void fly(FaultEstimator<S>& est, const Flight& f, S duration_s, const OnStep& on_step) {
    const quadftc::sim::RigidBody<S> body(quadftc::sim::RigidBodyParams<S>{
        f.mass_true_kg, Vec3<S>(vehicle.inertia_kgm2[0], vehicle.inertia_kgm2[1], vehicle.inertia_kgm2[2]),
        vehicle.gravity_mps2});
    quadftc::sim::RigidBodyState<S> x;
    x.attitude = quadftc::Quat<S>::Identity();
    const S dt = S(1e-3);
    const S w_hover = f.mass_true_kg * vehicle.gravity_mps2 / (S(4) * vehicle.thrust_coeff);
    const S freq_hz[4] = {S(1.1), S(1.7), S(2.3), S(3.1)};
    const int steps = static_cast<int>(duration_s / dt + S(0.5));
    Vec4<S> held = Vec4<S>::Constant(w_hover);
    for (int k = 0; k < steps; ++k) {
      const S t = S(k) * dt;
      const Vec4<S> eta = t >= f.fault_time_s ? f.eta : Vec4<S>::Ones();
      const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(M, eta, eta);
      Vec4<S> trim_w;
      trim_w << f.mass_true_kg * vehicle.gravity_mps2, -f.bias_nm;
      Vec4<S> w_cmd = b.inverse() * trim_w;
      for (int s = 0; s < 4; ++s) {
        w_cmd(s) += f.amplitude * w_hover * std::sin(S(2) * quadftc::Constants<S>::pi() * freq_hz[s] * t);
      }
      Vec4<S> wrench = b * held;
      wrench.template tail<3>() += f.bias_nm;
      // The instant t: gyro and specific force from the speeds held over the last step.
      const Vec3<S> force = body.specific_force_body(x, wrench);
      const Status st = est.update(x.body_rate_rad_s, force, w_cmd, dt);
      EXPECT_EQ(st, Status::ok);
      on_step(t, x, wrench, held);
      held = w_cmd;
      Vec4<S> next = b * held;
      next.template tail<3>() += f.bias_nm;
      for (int i = 0; i < 4; ++i) x = body.step(x, next, next, dt / S(4));
    }
  }
};
TYPED_TEST_SUITE(FaultEstimatorTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

// Steady-state response to omega_x = A sin(w t): the derivative state equals
// A w |H(jw)| cos(w t + arg H(jw)), H(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2).
TYPED_TEST(FaultEstimatorTest, FilterDerivativeMatchesAnalyticDerivative) {
  using S = TypeParam;
  FaultEstimatorParams<S> p = this->no_lag();
  p.filter_natural_hz = S(15);
  FaultEstimator<S> est(this->vehicle, this->M, p);
  const double w = 2.0 * 3.14159265358979323846 * 3.0;
  const double amp = 2.0;
  const double wn = 2.0 * 3.14159265358979323846 * 15.0;
  const double zeta = static_cast<double>(p.filter_damping);
  const std::complex<double> jw(0.0, w);
  const std::complex<double> h = wn * wn / (jw * jw + 2.0 * zeta * wn * jw + wn * wn);
  const S dt = S(1e-3);
  double worst = 0.0;
  for (int k = 0; k <= 3000; ++k) {
    const double t = static_cast<double>(k) * 1e-3;
    const Vec3<S> gyro(static_cast<S>(amp * std::sin(w * t)), S(0), S(0));
    ASSERT_EQ(est.update(gyro, Vec3<S>(S(0), S(0), S(-9.8)), Vec4<S>::Constant(S(1.45e8)), dt), Status::ok);
    if (k < 1000) continue;  // start-up transient gone (decay time 1 / (zeta wn) = 15 ms)
    const double rate = static_cast<double>(est.measured_wrench()(1)) / static_cast<double>(this->vehicle.inertia_kgm2[0]);
    const double expected = amp * w * std::abs(h) * std::cos(w * t + std::arg(h));
    worst = std::max(worst, std::abs(rate - expected));
  }
  std::printf("filter derivative: worst error %.3g rad/s^2 of amplitude %.3g\n", worst, amp * w * std::abs(h));
  EXPECT_LT(worst, static_cast<double>(per_type<S>(2e-3, 5e-4)) * amp * w);
}

// With the true effectiveness the filtered model reproduces the filtered rigid-body wrench
// (gyroscopic term included) up to the sample-and-hold error; the healthy model does not.
TYPED_TEST(FaultEstimatorTest, RegressorMatchesRigidBody) {
  using S = TypeParam;
  FaultEstimatorParams<S> p = this->no_lag();
  p.scale_prior_std = S(0);  // nuisances known: c = 1, b = 0
  p.bias_prior_std = S(0);
  p.fault_prior_std = S(0);  // and the estimate held at healthy: a pure model check
  p.fault_initial_std = S(0);
  p.scale_walk_std = S(0);
  p.bias_walk_std = S(0);
  p.fault_walk_std = S(0);
  p.fault_jump_std = S(0);
  FaultEstimator<S> est(this->vehicle, this->M, p);
  const Vec4<S> eta(S(0.8), S(1), S(0.9), S(1));
  typename TestFixture::Flight f{this->vehicle.mass_kg, eta, Vec3<S>::Zero(), S(0), S(0.1)};
  S worst_true = S(0), worst_healthy = S(0);
  this->fly(est, f, S(2), [&](S t, const auto&, const Vec4<S>&, const Vec4<S>&) {
    if (t < S(0.2)) return;
    const Vec4<S> y = est.measured_wrench();
    const Vec4<S> e_true = (y - est.model_wrench(eta, eta)).cwiseQuotient(est.row_reference());
    const Vec4<S> e_healthy = (y - est.model_wrench(Vec4<S>::Ones(), Vec4<S>::Ones())).cwiseQuotient(est.row_reference());
    worst_true = std::max(worst_true, e_true.cwiseAbs().maxCoeff());
    worst_healthy = std::max(worst_healthy, e_healthy.cwiseAbs().maxCoeff());
  });
  std::printf("normalised model error: true eta %.3g, healthy %.3g\n", static_cast<double>(worst_true),
              static_cast<double>(worst_healthy));
  EXPECT_LT(worst_true, S(2e-3));
  EXPECT_GT(worst_healthy, S(0.1));
}

// Mass error and CG-offset torque from take-off, faults on two rotors from 1 s, with a rich
// excitation: at one operating point fault and nuisances are interchangeable; the excitation
// and the time structure separate them. Exact data: exact recovery.
TYPED_TEST(FaultEstimatorTest, RecoversFaultsAndNuisancesFromExcitation) {
  using S = TypeParam;
  FaultEstimator<S> est(this->vehicle, this->M, this->no_lag());
  const Vec4<S> eta(S(0.8), S(1), S(1), S(0.85));
  const S mass_true = S(1.2) * this->vehicle.mass_kg;
  const Vec3<S> bias(S(0.004), S(-0.003), S(0.0005));
  typename TestFixture::Flight f{mass_true, eta, bias, S(1), S(0.15)};
  // 40 s: the common-mode anchor (docs/theory.md §11.14) is a prior on the smallest estimate,
  // and on a short record it still shows in the torque bias it trades with (pitch bias off
  // by 6.6e-4 after 20 s, 4.8e-4 after 40 s, 2.6e-4 after 80 s).
  this->fly(est, f, S(40), [](S, const auto&, const Vec4<S>&, const Vec4<S>&) {});
  const auto& r = est.report();
  std::printf("theta %.4f %.4f %.4f %.4f, c %.4f, b %.5f %.5f %.5f\n", static_cast<double>(r.theta(0)),
              static_cast<double>(r.theta(1)), static_cast<double>(r.theta(2)), static_cast<double>(r.theta(3)),
              static_cast<double>(r.thrust_scale), static_cast<double>(r.torque_bias_nm(0)),
              static_cast<double>(r.torque_bias_nm(1)), static_cast<double>(r.torque_bias_nm(2)));
  for (int s = 0; s < 4; ++s) EXPECT_NEAR(r.theta(s), S(1) - eta(s), S(0.01)) << s;
  EXPECT_NEAR(r.thrust_scale, this->vehicle.mass_kg / mass_true, S(0.01));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.torque_bias_nm(i), bias(i), S(6e-4)) << i;  // 0.6 % of the row reference
  EXPECT_EQ(r.detected, 0x9u);  // rotors 1 and 4
  // thrust_scale_for(theta): the scale that makes M_0 diag(1 - theta) W_f the true thrust per
  // model mass, (m / m_true) M_0 diag(eta) W_f (docs/theory.md §11.13), for thetas other than the fit.
  const Vec4<S> wf = est.filtered_omega_sq();
  const S truth = this->vehicle.mass_kg / mass_true * this->M.row(0).dot(eta.cwiseProduct(wf));
  for (const Vec4<S>& theta : {Vec4<S>(Vec4<S>::Zero()), Vec4<S>(S(1) - eta(0), S(0), S(0), S(1) - eta(3)),
                               Vec4<S>(S(0.3), S(0.1), S(0), S(0))}) {
    const S given = this->M.row(0).dot((Vec4<S>::Ones() - theta).cwiseProduct(wf));
    EXPECT_NEAR(est.thrust_scale_for(theta) * given, truth, S(0.01) * truth) << theta.transpose();
  }
  // No thrust to scale (every theta 1) or a non-finite theta: the filter's c, finite.
  const S c = est.parameters()(FaultEstimator<S>::kScale);
  EXPECT_EQ(est.thrust_scale_for(Vec4<S>::Ones()), c);
  EXPECT_EQ(est.thrust_scale_for(Vec4<S>::Constant(std::numeric_limits<S>::quiet_NaN())), c);
}

// Nuisances from take-off, a step fault at 3 s: the time structure attributes the step to the
// rotor within a few filter time constants; detection within 100 ms, no other rotor.
TYPED_TEST(FaultEstimatorTest, StepFaultDetectedOnTheRightRotor) {
  using S = TypeParam;
  for (int rotor = 0; rotor < 4; ++rotor) {
    FaultEstimator<S> est(this->vehicle, this->M, this->no_lag());
    Vec4<S> eta = Vec4<S>::Ones();
    eta(rotor) = S(0.8);
    const S onset = S(3);
    typename TestFixture::Flight f{S(1.3) * this->vehicle.mass_kg, eta, Vec3<S>(S(0.003), S(0.002), S(0)), onset,
                                   S(0.02)};
    S within = std::numeric_limits<S>::infinity();
    S max_healthy = S(0);
    bool early_detection = false;
    this->fly(est, f, S(4), [&](S t, const auto&, const Vec4<S>&, const Vec4<S>&) {
      const auto& r = est.report();
      for (int s = 0; s < 4; ++s) {
        if (s != rotor && t > S(0.2)) max_healthy = std::max(max_healthy, r.theta(s));
      }
      if (t < onset && r.detected != 0u) early_detection = true;
      if (t >= onset && std::abs(r.theta(rotor) - S(0.2)) <= S(0.03) && !(within < S(1e9))) within = t - onset;
    });
    const auto& r = est.report();
    std::printf("rotor %d: within 0.03 after %.3f s, detected at +%.3f s, max healthy %.4f\n", rotor + 1,
                static_cast<double>(within), static_cast<double>(r.detect_time_s(rotor) - onset),
                static_cast<double>(max_healthy));
    EXPECT_FALSE(early_detection);
    EXPECT_EQ(r.detected, 1u << rotor);
    EXPECT_LE(r.detect_time_s(rotor) - onset, S(0.1));
    EXPECT_LE(within, S(0.2));
    EXPECT_LE(max_healthy, S(0.03));
    EXPECT_NEAR(r.theta(rotor), S(0.2), S(0.03));
  }
}

// The correction every N-th step (docs/theory.md §11.11): the parameters change on one step in
// N once the filters have settled; a step fault is still found within 0.1 s on the right rotor,
// the healthy rotors stay below 0.03; and, because each correction's rows weigh as the N
// samples it stands for, the faulted rotor's posterior std after the fault is that of the
// every-step filter (information per second kept; without the weighting the interval-N filter
// would believe its measurements N times less: std 7 % and 17 % above it at N = 4 and 16,
// measured). No start-up window here: its nuisances forget at every correction, so what the
// faults learn during it is per correction, not per second.
TYPED_TEST(FaultEstimatorTest, DecimatedCorrectionKeepsDetectionAndConfidence) {
  using S = TypeParam;
  const int rotor = 2;
  const S onset = S(3);
  Vec4<S> eta = Vec4<S>::Ones();
  eta(rotor) = S(0.8);
  typename TestFixture::Flight f{S(1.3) * this->vehicle.mass_kg, eta, Vec3<S>(S(0.003), S(0.002), S(0)), onset,
                                 S(0.02)};
  S std_every_step = S(0);
  for (const int n : {1, 4, 16}) {
    FaultEstimatorParams<S> p = this->no_lag();
    p.correction_interval = n;
    p.startup_s = S(0);  // the start-up's forgetting is per correction (see above)
    FaultEstimator<S> est(this->vehicle, this->M, p);
    S within = std::numeric_limits<S>::infinity();
    S max_healthy = S(0);
    int changed = 0;
    int counted = 0;
    typename FaultEstimator<S>::ParamVec last = est.parameters();
    this->fly(est, f, S(4), [&](S t, const auto&, const Vec4<S>&, const Vec4<S>&) {
      const auto& r = est.report();
      for (int s = 0; s < 4; ++s) {
        if (s != rotor && t > S(0.2)) max_healthy = std::max(max_healthy, r.theta(s));
      }
      if (t >= onset && std::abs(r.theta(rotor) - S(0.2)) <= S(0.03) && !(within < S(1e9))) within = t - onset;
      if (t >= S(1) && t < S(1.096)) {  // 96 steps, filters settled, before the fault
        ++counted;
        if (est.parameters() != last) ++changed;
      }
      last = est.parameters();
    });
    const auto& r = est.report();
    const S sd = std::sqrt(est.covariance()(rotor, rotor));
    if (n == 1) std_every_step = sd;
    std::printf("interval %2d: parameters changed on %d of %d steps, within 0.03 after %.3f s, detected at "
                "+%.3f s, max healthy %.4f, posterior std %.5f\n",
                n, changed, counted, static_cast<double>(within), static_cast<double>(r.detect_time_s(rotor) - onset),
                static_cast<double>(max_healthy), static_cast<double>(sd));
    EXPECT_EQ(changed, counted / n) << n;
    EXPECT_EQ(r.detected, 1u << rotor) << n;
    EXPECT_LE(r.detect_time_s(rotor) - onset, S(0.1)) << n;
    EXPECT_LE(within, S(0.2)) << n;
    EXPECT_LE(max_healthy, S(0.03)) << n;
    EXPECT_NEAR(r.theta(rotor), S(0.2), S(0.03)) << n;
    EXPECT_NEAR(sd / std_every_step, S(1), S(0.05)) << n;
  }
}

// With N > 1 the report follows the correction by one step (docs/theory.md §11.11), so that no
// step pays for both: on the step whose parameters changed, the report is still the previous
// one; on the next it is the new estimates projected onto Theta. With N = 1 the report is the
// step's own. Equal loss (no isolation), so the reference is clamp(p_s, 0, theta_max).
TYPED_TEST(FaultEstimatorTest, DecimatedReportFollowsTheCorrectionByOneStep) {
  using S = TypeParam;
  const int rotor = 1;
  Vec4<S> eta = Vec4<S>::Ones();
  eta(rotor) = S(0.75);
  typename TestFixture::Flight f{this->vehicle.mass_kg, eta, Vec3<S>::Zero(), S(1), S(0.02)};
  for (const int n : {1, 4}) {
    FaultEstimatorParams<S> p = this->no_lag();
    p.correction_interval = n;
    FaultEstimator<S> est(this->vehicle, this->M, p);
    const auto projected = [&](const typename FaultEstimator<S>::ParamVec& q) {
      Vec4<S> t;
      for (int s = 0; s < 4; ++s) t(s) = std::min(std::max(q(s), S(0)), p.theta_max);
      return t;
    };
    typename FaultEstimator<S>::ParamVec last = est.parameters();
    Vec4<S> last_theta = est.report().theta;
    bool due = false;
    int corrections = 0, visible = 0, next_step = 0, mismatched = 0;
    this->fly(est, f, S(2), [&](S, const auto&, const Vec4<S>&, const Vec4<S>&) {
      const auto& r = est.report();
      ASSERT_FALSE(r.unequal_loss);
      const bool changed = est.parameters() != last;
      if (due) {
        ++next_step;
        if (r.theta != projected(last)) ++mismatched;
      }
      if (changed) {
        ++corrections;
        if (projected(est.parameters()) != projected(last)) ++visible;  // the report has to move
        if (n == 1 && r.theta != projected(est.parameters())) ++mismatched;
        if (n > 1 && r.theta != last_theta) ++mismatched;
      }
      due = n > 1 && changed;
      last = est.parameters();
      last_theta = r.theta;
    });
    std::printf("interval %d: %d corrections (%d move the report), report checked on the next step %d\n", n,
                corrections, visible, next_step);
    EXPECT_GT(visible, 100) << n;
    EXPECT_EQ(mismatched, 0) << n;
    EXPECT_EQ(next_step, n > 1 ? corrections : 0) << n;
  }
}

// The independent model: a drag-only fault on rotor 1 with roll/pitch excitation: the thrust
// parts stay healthy; the drag parts of rotors 1 and 3 (same spin) cannot be told apart by the
// yaw row alone, so they are regularised toward the (healthy) coupled values and reported
// with lower confidence than the thrust parts.
TYPED_TEST(FaultEstimatorTest, IndependentModelReportsUnseenDragAsLowConfidence) {
  using S = TypeParam;
  FaultEstimatorParams<S> p = this->no_lag();
  p.model = FaultModel::independent;
  FaultEstimator<S> est(this->vehicle, this->M, p);
  EXPECT_EQ(est.parameter_count(), 12);
  typename TestFixture::Flight f{this->vehicle.mass_kg, Vec4<S>::Ones(), Vec3<S>::Zero(), S(0), S(0.05)};
  this->fly(est, f, S(3), [](S, const auto&, const Vec4<S>&, const Vec4<S>&) {});
  const auto& r = est.report();
  for (int s = 0; s < 4; ++s) {
    EXPECT_LT(r.theta(s), S(0.01));
    EXPECT_LT(r.theta_drag(s), S(0.01));
    EXPECT_LT(r.confidence_drag(s), r.confidence(s)) << s;
  }
  std::printf("confidence thrust %.3f, drag %.3f\n", static_cast<double>(r.confidence(0)),
              static_cast<double>(r.confidence_drag(0)));
  EXPECT_GT(r.confidence.minCoeff(), S(0.9));
}

// The report's isolation QP (docs/theory.md §11.7), detail::nearest_non_negative: on random
// instances its answer is feasible, lies on p + span(n0, n1), and no feasible point of a fine
// grid over every x that could do better is nearer 0 (the grid is the reference: it knows
// nothing of active sets or multipliers). When it finds nothing, the grid finds no feasible
// point either.
TYPED_TEST(FaultEstimatorTest, IsolationQpFindsTheNearestFeasiblePoint) {
  using S = TypeParam;
  std::mt19937 rng{2024u};
  std::uniform_real_distribution<double> offset(-0.4, 0.6), direction(-1.0, 1.0);
  int found = 0, on_a_bound = 0, empty = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Vec4<S> pv, n0, n1;
    for (int s = 0; s < 4; ++s) {
      pv(s) = static_cast<S>(offset(rng));
      n0(s) = static_cast<S>(direction(rng));
      n1(s) = static_cast<S>(direction(rng));
    }
    Vec4<S> t = Vec4<S>::Constant(S(7));
    const bool ok = quadftc::detail::nearest_non_negative(pv, n0, n1, t);
    // The reference, in double: x on a 241 x 241 grid over |x_j| <= R, where R bounds every x
    // with |p + N x| <= reach (through the smallest singular value of N = [n0 n1]): reach is
    // |t| when a point was found, so the box holds every x that could do better (and at least
    // |p| + 1).
    const Eigen::Matrix<double, 4, 2> N = (Eigen::Matrix<double, 4, 2>() << n0.template cast<double>(),
                                           n1.template cast<double>()).finished();
    const Eigen::Vector4d p = pv.template cast<double>();
    const double sigma = Eigen::JacobiSVD<Eigen::Matrix<double, 4, 2>>(N).singularValues()(1);
    ASSERT_GT(sigma, 1e-3) << trial;
    const double reach = std::max(p.norm() + 1.0, ok ? static_cast<double>(t.norm()) : 0.0);
    const double radius = (reach + p.norm()) / sigma;
    // Then twice a 41 x 41 grid over +-2 cells around the best feasible point so far.
    double grid_best = std::numeric_limits<double>::infinity();
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    double half = radius;
    for (const int side : {241, 41, 41}) {
      const Eigen::Vector2d around = centre;
      for (int a = 0; a < side; ++a) {
        for (int b = 0; b < side; ++b) {
          const Eigen::Vector2d x = around + half * Eigen::Vector2d(2.0 * a / (side - 1) - 1.0, 2.0 * b / (side - 1) - 1.0);
          const Eigen::Vector4d c = p + N * x;
          if (c.minCoeff() >= 0.0 && c.squaredNorm() < grid_best) {
            grid_best = c.squaredNorm();
            centre = x;
          }
        }
      }
      half = 4.0 * half / (side - 1);
    }
    if (!ok) {
      EXPECT_EQ(t, Vec4<S>::Constant(S(7))) << trial;  // unchanged
      EXPECT_EQ(grid_best, std::numeric_limits<double>::infinity()) << trial;
      ++empty;
      continue;
    }
    ++found;
    const Eigen::Vector4d td = t.template cast<double>();
    const double tol = static_cast<double>(per_type<S>(2e-5, 1e-9));
    EXPECT_GE(td.minCoeff(), -1e-4) << trial;
    // On p + span(N): the least-squares residual of t - p in N's columns.
    const Eigen::Vector2d x = N.colPivHouseholderQr().solve(td - p);
    EXPECT_LT((p + N * x - td).norm(), tol) << trial;
    EXPECT_LE(td.squaredNorm(), grid_best + tol) << trial;
    if (td.minCoeff() < 1e-6) ++on_a_bound;
  }
  std::printf("isolation QP: %d found (%d with an active constraint), %d without a feasible point\n", found,
              on_a_bound, empty);
  // The instances exercise every branch: interior, active constraints and empty sets.
  EXPECT_GT(on_a_bound, 20);
  EXPECT_GT(found - on_a_bound, 5);
  EXPECT_GT(empty, 5);
}

// Measured speed ~0 while commanded: complete loss flagged from telemetry at once.
TYPED_TEST(FaultEstimatorTest, TelemetryFlagsCompleteLoss) {
  using S = TypeParam;
  FaultEstimator<S> est(this->vehicle, this->M);
  const Vec4<S> w = Vec4<S>::Constant(est.hover_omega_sq());
  const Vec3<S> f(S(0), S(0), -this->vehicle.gravity_mps2);
  Vec4<S> speed = w.cwiseSqrt();
  for (int k = 0; k < 10; ++k) ASSERT_EQ(est.update_measured(Vec3<S>::Zero(), f, w, speed, S(1e-3)), Status::ok);
  EXPECT_EQ(est.report().complete_loss, 0u);
  speed(2) = S(0);
  (void)est.update_measured(Vec3<S>::Zero(), f, w, speed, S(1e-3));
  EXPECT_EQ(est.report().complete_loss, 1u << 2);
  // Allocation reports a thrust shortfall: authority exceeded.
  (void)est.update_measured(Vec3<S>::Zero(), f, w, speed, S(1e-3), Status::thrust_reduced | Status::yaw_reduced);
  EXPECT_TRUE(est.report().authority_exceeded);
  EXPECT_TRUE(est.report().yaw_limited);
}

// docs/theory.md §11.24: the speed floor is a bound. Four plant motors, each a first-order
// lag at the ends and inside of the admitted range (the model's time constants times 1/8 to 8,
// up and down apart), follow one random command sequence (level jumps and 1 % jitter); no
// reply of theirs falls below the floor, whatever their lag. A motor that reaches only
// sqrt(0.9) of its command falls short by 0.1 once the floor has caught up.
TYPED_TEST(FaultEstimatorTest, SpeedFloorBoundsEveryAdmittedLag) {
  using S = TypeParam;
  FaultEstimator<S> est(this->vehicle, this->M);
  const FaultEstimatorParams<S> p{};
  const S h = S(1e-3);
  const S hover = std::sqrt(est.hover_omega_sq());
  const Vec3<S> f(S(0), S(0), -this->vehicle.gravity_mps2);
  // Plant time constants (up, down) as factors on the model's.
  const std::array<std::array<double, 2>, 4> lag{{{8.0, 0.125}, {1.0, 1.0}, {8.0, 8.0}, {0.125, 3.0}}};
  const auto gain = [h](double tau) { return 1.0 - std::exp(-static_cast<double>(h) / tau); };
  std::array<double, 4> speed{};
  std::mt19937 rng(11u);
  std::uniform_real_distribution<double> level(0.3, 1.5), jitter(-0.01, 0.01), coin(0.0, 1.0);
  Vec4<double> command = Vec4<double>::Constant(static_cast<double>(hover));
  for (int s = 0; s < 4; ++s) speed[static_cast<std::size_t>(s)] = command(s);
  S worst = -1;
  for (int k = 0; k < 4000; ++k) {
    Vec4<S> measured;
    for (int s = 0; s < 4; ++s) measured(s) = static_cast<S>(speed[static_cast<std::size_t>(s)]);
    const Vec4<S> applied = command.cwiseAbs2().cast<S>();
    (void)est.update_measured(Vec3<S>::Zero(), f, applied, measured, h);
    if (k > 0) worst = std::max(worst, est.speed_shortfall().maxCoeff());
    // The plant moves over the interval under the command just applied.
    for (int s = 0; s < 4; ++s) {
      const auto u = static_cast<std::size_t>(s);
      const double e = command(s) - speed[u];
      const double tau = e > 0.0 ? lag[u][0] * static_cast<double>(p.motor_time_constant_up_s)
                                 : lag[u][1] * static_cast<double>(p.motor_time_constant_down_s);
      speed[u] += gain(tau) * e;
    }
    for (int s = 0; s < 4; ++s) {
      command(s) = coin(rng) < 0.02 ? level(rng) * static_cast<double>(hover) : command(s) * (1.0 + jitter(rng));
    }
  }
  std::printf("largest shortfall of a motor of admitted lag: %.3g\n", static_cast<double>(worst));
  EXPECT_LE(worst, S(1e-4));
  // Rotor 2 reaches sqrt(0.9) of a steady command: its shortfall is 0.1, the others' none.
  command = Vec4<double>::Constant(static_cast<double>(hover));
  for (int k = 0; k < 2000; ++k) {
    for (int s = 0; s < 4; ++s) {
      const auto u = static_cast<std::size_t>(s);
      const double target = s == 1 ? std::sqrt(0.9) * command(s) : command(s);
      speed[u] += gain(static_cast<double>(p.motor_time_constant_down_s)) * (target - speed[u]);
    }
    Vec4<S> measured;
    for (int s = 0; s < 4; ++s) measured(s) = static_cast<S>(speed[static_cast<std::size_t>(s)]);
    (void)est.update_measured(Vec3<S>::Zero(), f, command.cwiseAbs2().cast<S>(), measured, h);
  }
  std::printf("motor at sqrt(0.9) of its command: shortfall (%.4f, %.4f, %.4f, %.4f)\n",
              static_cast<double>(est.speed_shortfall()(0)), static_cast<double>(est.speed_shortfall()(1)),
              static_cast<double>(est.speed_shortfall()(2)), static_cast<double>(est.speed_shortfall()(3)));
  EXPECT_NEAR(est.speed_shortfall()(1), S(0.1), S(1e-3));
  for (int s : {0, 2, 3}) EXPECT_NEAR(est.speed_shortfall()(s), S(0), S(1e-3));
  // Without telemetry there is none.
  (void)est.update(Vec3<S>::Zero(), f, command.cwiseAbs2().cast<S>(), h);
  EXPECT_EQ(est.speed_shortfall(), Vec4<S>::Zero());
}

// Sustained jumps and the nuisance hold (docs/theory.md §11.20). The single-sample jump test
// is switched off (jump_threshold 1e6), so only the CUSUM of the NIS above jump_drift can
// raise the faults' variance: a 10 % loss of rotor 1 must do so within 50 ms of onset, and
// never before it; with jump_evidence also out of reach there is no jump at all. A jump shows
// as a step down of a healthy rotor's confidence (0.929 -> 0.895 here, where it otherwise
// changes by less than 0.001 a step: the open-loop excitation re-informs it at once).
// From the jump, c and b (parameters 4-7) stay exactly as they were for the synchronised
// filter's settling time, 4 / (zeta wn) = 60.0 ms at the defaults, and move again after it,
// while the faulted rotor's estimate moves during the hold.
TYPED_TEST(FaultEstimatorTest, SustainedInnovationsJumpAndHoldTheNuisances) {
  using S = TypeParam;
  const S onset = S(3);
  const S settle = S(4) / (S(0.7071067811865476) * S(2) * quadftc::Constants<S>::pi() * S(15));
  for (const bool cusum : {true, false}) {
    FaultEstimatorParams<S> p = this->no_lag();
    p.jump_threshold = S(1e6);
    if (!cusum) p.jump_evidence = S(1e6);
    FaultEstimator<S> est(this->vehicle, this->M, p);
    ASSERT_EQ(est.status(), Status::ok);
    Vec4<S> eta = Vec4<S>::Ones();
    eta(0) = S(0.9);
    typename TestFixture::Flight f{this->vehicle.mass_kg, eta, Vec3<S>(S(0.003), S(0.002), S(0.001)), onset, S(0.02)};
    S jump_t = S(-1), theta_at_jump = S(0);
    Vec4<S> nuisance_at_jump = Vec4<S>::Zero();
    S prev_conf = S(0);
    S held_for = S(0), moved_after = S(0), theta_moved = S(0);
    bool early_jump = false;
    int window_wrong = 0;
    // During the hold P is a Schmidt filter's: positive semi-definite, and the block of c and b
    // changes by their random walk alone (diagonal + walk^2 dt, off-diagonal unchanged).
    typename FaultEstimator<S>::ParamMat prev_cov = est.covariance();
    S worst_eigen = S(1), worst_block = S(0);
    const S dt = S(1e-3);
    const S walk[4] = {p.scale_walk_std * p.scale_walk_std * dt, p.bias_walk_std * p.bias_walk_std * dt,
                       p.bias_walk_std * p.bias_walk_std * dt, p.bias_walk_std * p.bias_walk_std * dt};
    this->fly(est, f, S(3.4), [&](S t, const auto&, const Vec4<S>&, const Vec4<S>&) {
      const auto& r = est.report();
      const S conf = r.confidence(2);
      const Vec4<S> nuisance = est.parameters().template segment<4>(4);
      const auto& cov = est.covariance();
      if (jump_t >= S(0) && r.time_s - jump_t < settle - S(1e-4)) {
        const Eigen::Matrix<S, 8, 8> p8 = cov.template topLeftCorner<8, 8>();
        const S scale = p8.diagonal().maxCoeff();
        worst_eigen = std::min(worst_eigen, Eigen::SelfAdjointEigenSolver<Eigen::Matrix<S, 8, 8>>(p8).eigenvalues()(0) / scale);
        for (int i = 0; i < 4; ++i) {
          for (int j = 0; j < 4; ++j) {
            const S expected = prev_cov(4 + i, 4 + j) + (i == j ? walk[i] : S(0));
            worst_block = std::max(worst_block, std::abs(cov(4 + i, 4 + j) - expected));
          }
        }
      }
      prev_cov = cov;
      if (jump_t < S(0) && t > S(1.1) && conf < prev_conf - S(0.02)) {
        if (t < onset) early_jump = true;
        jump_t = r.time_s;
        theta_at_jump = est.parameters()(0);
        nuisance_at_jump = nuisance;
      } else if (jump_t >= S(0)) {
        const S since = r.time_s - jump_t;
        const bool same = nuisance == nuisance_at_jump;
        if (since < settle - S(1e-4) && same) held_for = since;
        if (since < settle - S(1e-4)) theta_moved = std::max(theta_moved, std::abs(est.parameters()(0) - theta_at_jump));
        if (since > settle + S(1e-4) && !same && moved_after == S(0)) moved_after = since;
      }
      // settling_after_jump() is that window: from the jump for the filter's settling time.
      const S since = jump_t >= S(0) ? r.time_s - jump_t : S(-1);
      if (std::abs(since - settle) > S(1e-4) && est.settling_after_jump() != (since >= S(0) && since < settle)) {
        ++window_wrong;
      }
      prev_conf = conf;
    });
    std::printf("cusum %s: jump %.3f s after onset; c, b held for %.4f s (settling %.4f s), moving again %.4f s "
                "after the jump; rotor 1 moved %.4f during the hold; P's smallest eigenvalue / largest variance "
                "%.2e, block of c and b off its walk by %.2e\n",
                cusum ? "on" : "off", static_cast<double>(jump_t - onset), static_cast<double>(held_for),
                static_cast<double>(settle), static_cast<double>(moved_after), static_cast<double>(theta_moved),
                static_cast<double>(worst_eigen), static_cast<double>(worst_block));
    EXPECT_FALSE(early_jump);
    EXPECT_EQ(window_wrong, 0);
    if (!cusum) {
      EXPECT_LT(jump_t, S(0));
      continue;
    }
    ASSERT_GE(jump_t, onset);
    EXPECT_LE(jump_t - onset, S(0.05));
    EXPECT_GE(held_for, settle - S(0.002));
    EXPECT_GT(moved_after, S(0));
    EXPECT_LE(moved_after, settle + S(0.01));
    EXPECT_GE(theta_moved, S(0.02));
    EXPECT_GE(worst_eigen, -S(10) * std::numeric_limits<S>::epsilon());
    EXPECT_EQ(worst_block, S(0));
  }
}

// FaultReport::time_s (and detect_time_s with it) over a long flight: a plain float sum of
// 4 ms steps is 0.052 s off after 180 s (0.31 s at 1 ms); the estimator's compensated sum
// stays within float's resolution at 180 s.
TYPED_TEST(FaultEstimatorTest, ClockKeepsTimeOverLongFlights) {
  using S = TypeParam;
  FaultEstimator<S> est(this->vehicle, this->M, FaultEstimatorParams<S>{});
  ASSERT_EQ(est.status(), Status::ok);
  const Vec4<S> w = Vec4<S>::Constant(est.hover_omega_sq());
  const Vec3<S> f(S(0), S(0), -this->vehicle.gravity_mps2);
  const S dt = S(0.004);
  constexpr long kSteps = 45000;  // 180 s
  for (long k = 0; k < kSteps; ++k) ASSERT_EQ(est.update(Vec3<S>::Zero(), f, w, dt), Status::ok);
  const double expected = static_cast<double>(kSteps) * static_cast<double>(dt);
  std::printf("time_s %.6f after %ld steps of %.4f s (expected %.6f)\n", static_cast<double>(est.report().time_s), kSteps,
              static_cast<double>(dt), expected);
  EXPECT_NEAR(static_cast<double>(est.report().time_s), expected, 1e-4);
}

TYPED_TEST(FaultEstimatorTest, BadInputHoldsState) {
  using S = TypeParam;
  FaultEstimator<S> est(this->vehicle, this->M);
  EXPECT_EQ(est.status(), Status::ok);
  const Vec4<S> w = Vec4<S>::Constant(est.hover_omega_sq());
  const Vec3<S> f(S(0), S(0), -this->vehicle.gravity_mps2);
  for (int k = 0; k < 50; ++k) ASSERT_EQ(est.update(Vec3<S>(S(0.1), S(0), S(0)), f, S(0.9) * w, S(1e-3)), Status::ok);
  const auto before = est.parameters();
  const auto cov = est.covariance();
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  EXPECT_EQ(est.update(Vec3<S>(nan, S(0), S(0)), f, w, S(1e-3)), Status::estimator_held);
  EXPECT_EQ(est.update(Vec3<S>::Zero(), Vec3<S>(S(0), inf, S(0)), w, S(1e-3)), Status::estimator_held);
  EXPECT_EQ(est.update(Vec3<S>::Zero(), f, Vec4<S>(nan, S(1), S(1), S(1)), S(1e-3)), Status::estimator_held);
  EXPECT_EQ(est.update(Vec3<S>::Zero(), f, w, S(0)), Status::bad_dt);
  EXPECT_EQ(est.update(Vec3<S>::Zero(), f, w, S(-1e-3)), Status::bad_dt);
  EXPECT_EQ(est.update(Vec3<S>::Zero(), f, w, nan), Status::bad_dt);
  EXPECT_EQ(est.update(Vec3<S>::Zero(), f, w, S(1)), Status::bad_dt);
  EXPECT_EQ(est.parameters(), before);
  EXPECT_EQ(est.covariance(), cov);
  const auto& r = est.report();
  EXPECT_TRUE(quadftc::all_finite(r.theta) && quadftc::all_finite(r.confidence) && std::isfinite(r.thrust_scale) &&
              quadftc::all_finite(r.torque_bias_nm) && quadftc::all_finite(r.detect_time_s));
  // Telemetry replies that did not arrive (NaN, negative) are no bad input: the motor model
  // stands in for those rotors, the update runs, and the report names them.
  const S t_before = est.report().time_s;
  EXPECT_EQ(est.update_measured(Vec3<S>::Zero(), f, w, Vec4<S>::Constant(nan), S(1e-3)), Status::telemetry_missing);
  EXPECT_EQ(est.report().telemetry_missing, 0xFu);
  EXPECT_NEAR(est.report().time_s - t_before, S(1e-3), S(1e-6));
  EXPECT_EQ(est.update_measured(Vec3<S>::Zero(), f, w, Vec4<S>(S(-1), S(100), S(100), S(100)), S(1e-3)),
            Status::telemetry_missing);
  EXPECT_EQ(est.report().telemetry_missing, 0x1u);
  EXPECT_TRUE(quadftc::all_finite(est.parameters()) && quadftc::all_finite(est.filtered_omega_sq()));
  // Huge but finite speeds: outputs stay finite and in the box.
  (void)est.update(Vec3<S>::Zero(), f, Vec4<S>::Constant(S(1e30)), S(1e-3));
  (void)est.update(Vec3<S>::Zero(), f, Vec4<S>::Constant(S(0)), S(1e-3));
  EXPECT_TRUE(quadftc::all_finite(est.parameters()));
  EXPECT_GE(est.report().theta.minCoeff(), S(0));
  EXPECT_LE(est.report().theta.maxCoeff(), est.params().theta_max);
  // Bad settings are refused, not replaced (docs/design.md §10): the estimator keeps them
  // as given for logs, and reports the refusal.
  FaultEstimatorParams<S> bad;
  bad.filter_natural_hz = nan;
  bad.theta_max = S(1);
  EXPECT_EQ(bad.validate(), FaultEstimatorField::filter_natural_hz | FaultEstimatorField::theta_max);
  FaultEstimator<S> rejected(this->vehicle, this->M, bad);
  EXPECT_EQ(rejected.status(), Status::bad_params);
  EXPECT_EQ(rejected.params().theta_max, S(1));
}

// The refused report: the default FaultReport, written out field by field.
template <typename S>
void expect_refused_report(const quadftc::FaultReport<S>& r, const std::string& what) {
  EXPECT_EQ(r.theta, Vec4<S>::Zero()) << what;
  EXPECT_EQ(r.theta_drag, Vec4<S>::Zero()) << what;
  EXPECT_EQ(r.confidence, Vec4<S>::Zero()) << what;
  EXPECT_EQ(r.confidence_drag, Vec4<S>::Zero()) << what;
  EXPECT_EQ(r.detect_time_s, Vec4<S>::Constant(S(-1))) << what;
  EXPECT_EQ(r.thrust_scale, S(1)) << what;
  EXPECT_EQ(r.torque_bias_nm, Vec3<S>::Zero()) << what;
  EXPECT_EQ(r.time_s, S(0)) << what;
  EXPECT_EQ(r.detected, 0u) << what;
  EXPECT_EQ(r.complete_loss, 0u) << what;
  EXPECT_EQ(r.low_confidence, 0u) << what;
  EXPECT_FALSE(r.authority_exceeded) << what;
  EXPECT_FALSE(r.yaw_limited) << what;
}

static_assert(quadftc::is_valid(FaultEstimatorParams<float>{}.validate()), "defaults must validate");
static_assert(quadftc::is_valid(FaultEstimatorParams<double>{}.validate()), "defaults must validate");
constexpr FaultEstimatorField spoiled_model_validation() {
  FaultEstimatorParams<float> p{};
  p.model = static_cast<FaultModel>(7);
  return p.validate();
}
static_assert(spoiled_model_validation() == FaultEstimatorField::model, "validate() is constexpr");

// Every field made invalid alone: validate() names exactly that field (or group), field_name()
// names it, the estimator refuses (bad_params, no update runs, the report stays the refused
// default while valid data arrive, with a fault, telemetry and a saturated allocation that a
// working estimator would all report), and an AdaptiveFtc carrying those settings refuses too:
// bad_params, the zero wrench, nothing adapts.
TYPED_TEST(FaultEstimatorTest, EveryInvalidFieldIsNamedAndRefused) {
  using S = TypeParam;
  using F = FaultEstimatorField;
  using P = FaultEstimatorParams<S>;
  struct Case {
    F field;
    const char* name;
    void (*spoil)(P&);
  };
  const Case cases[] = {
      {F::model, "model", [](P& p) { p.model = static_cast<FaultModel>(7); }},
      {F::filter_natural_hz, "filter_natural_hz", [](P& p) { p.filter_natural_hz = S(0); }},
      {F::filter_natural_hz, "filter_natural_hz", [](P& p) { p.filter_natural_hz = std::numeric_limits<S>::quiet_NaN(); }},
      {F::filter_damping, "filter_damping", [](P& p) { p.filter_damping = S(-0.7); }},
      {F::motor_time_constants, "motor_time_constants", [](P& p) { p.motor_time_constant_up_s = S(-0.01); }},
      {F::motor_time_constants, "motor_time_constants", [](P& p) { p.motor_time_constant_down_s = std::numeric_limits<S>::infinity(); }},
      {F::thrust_noise_std, "thrust_noise_std", [](P& p) { p.thrust_noise_std = S(0); }},
      {F::torque_noise_std, "torque_noise_std", [](P& p) { p.torque_noise_std = std::numeric_limits<S>::quiet_NaN(); }},
      {F::fault_prior_std, "fault_prior_std", [](P& p) { p.fault_prior_std = S(-0.1); }},
      {F::fault_prior_std, "fault_prior_std", [](P& p) { p.fault_prior_std = std::numeric_limits<S>::infinity(); }},
      {F::fault_initial_std, "fault_initial_std", [](P& p) { p.fault_initial_std = S(0.2); }},  // > prior 0.1
      {F::fault_initial_std, "fault_initial_std", [](P& p) { p.fault_initial_std = S(-0.01); }},
      {F::fault_walk_std, "fault_walk_std", [](P& p) { p.fault_walk_std = S(-1); }},
      {F::fault_jump_std, "fault_jump_std", [](P& p) { p.fault_jump_std = std::numeric_limits<S>::quiet_NaN(); }},
      {F::jump_threshold, "jump_threshold", [](P& p) { p.jump_threshold = S(0); }},
      {F::jump_drift, "jump_drift", [](P& p) { p.jump_drift = S(0); }},
      {F::jump_drift, "jump_drift", [](P& p) { p.jump_drift = std::numeric_limits<S>::quiet_NaN(); }},
      {F::jump_evidence, "jump_evidence", [](P& p) { p.jump_evidence = S(-1); }},
      {F::jump_evidence, "jump_evidence", [](P& p) { p.jump_evidence = std::numeric_limits<S>::infinity(); }},
      {F::startup_s, "startup_s", [](P& p) { p.startup_s = S(-1); }},
      {F::scale_prior_std, "scale_prior_std", [](P& p) { p.scale_prior_std = std::numeric_limits<S>::infinity(); }},
      {F::scale_walk_std, "scale_walk_std", [](P& p) { p.scale_walk_std = S(-1e-3); }},
      {F::bias_prior_std, "bias_prior_std", [](P& p) { p.bias_prior_std = std::numeric_limits<S>::quiet_NaN(); }},
      {F::bias_walk_std, "bias_walk_std", [](P& p) { p.bias_walk_std = S(-1e-3); }},
      {F::coupling_std, "coupling_std", [](P& p) { p.coupling_std = S(0); }},
      {F::common_mode_std, "common_mode_std", [](P& p) { p.common_mode_std = S(0); }},
      {F::common_mode_std, "common_mode_std", [](P& p) { p.common_mode_std = std::numeric_limits<S>::quiet_NaN(); }},
      {F::unequal_common_mode_std, "unequal_common_mode_std", [](P& p) { p.unequal_common_mode_std = S(0); }},
      {F::unequal_common_mode_std, "unequal_common_mode_std",
       [](P& p) { p.unequal_common_mode_std = std::numeric_limits<S>::quiet_NaN(); }},
      {F::unequal_max_noise_scale, "unequal_max_noise_scale", [](P& p) { p.unequal_max_noise_scale = S(0.9); }},
      {F::unequal_max_noise_scale, "unequal_max_noise_scale",
       [](P& p) { p.unequal_max_noise_scale = std::numeric_limits<S>::infinity(); }},
      {F::theta_max, "theta_max", [](P& p) { p.theta_max = S(1); }},
      {F::theta_max, "theta_max", [](P& p) { p.theta_max = S(0); }},
      {F::scale_min, "scale_min", [](P& p) { p.scale_min = S(0); }},
      {F::scale_min, "scale_min", [](P& p) { p.scale_min = S(1.2); }},
      {F::scale_max, "scale_max", [](P& p) { p.scale_max = S(0.9); }},
      {F::scale_max, "scale_max", [](P& p) { p.scale_max = std::numeric_limits<S>::infinity(); }},
      {F::bias_max, "bias_max", [](P& p) { p.bias_max = S(-1); }},
      {F::max_dt_s, "max_dt_s", [](P& p) { p.max_dt_s = S(0); }},
      {F::detection_thresholds, "detection_thresholds", [](P& p) { p.release_threshold = S(0.2); }},  // > detect 0.1
      {F::detection_thresholds, "detection_thresholds", [](P& p) { p.release_threshold = S(-0.01); }},
      {F::detection_thresholds, "detection_thresholds", [](P& p) { p.detect_threshold = S(0.95); }},  // > theta_max 0.9
      {F::detection_thresholds, "detection_thresholds", [](P& p) { p.detect_threshold = std::numeric_limits<S>::quiet_NaN(); }},
      {F::detection_thresholds, "detection_thresholds", [](P& p) { p.theta_max = S(0.05); }},  // below detect 0.1
      {F::persistence_s, "persistence_s", [](P& p) { p.persistence_s = std::numeric_limits<S>::quiet_NaN(); }},
      {F::min_confidence, "min_confidence", [](P& p) { p.min_confidence = S(1.5); }},
      {F::loss_theta_fraction, "loss_theta_fraction", [](P& p) { p.loss_theta_fraction = S(0); }},
      {F::loss_theta_fraction, "loss_theta_fraction", [](P& p) { p.loss_theta_fraction = S(1.01); }},
      {F::loss_speed_fraction, "loss_speed_fraction", [](P& p) { p.loss_speed_fraction = S(1); }},
      {F::unequal_threshold, "unequal_threshold", [](P& p) { p.unequal_threshold = S(0); }},
      {F::unequal_threshold, "unequal_threshold", [](P& p) { p.unequal_threshold = std::numeric_limits<S>::infinity(); }},
      {F::noise_adapt_time_s, "noise_adapt_time_s", [](P& p) { p.noise_adapt_time_s = S(-1); }},
      {F::noise_max_scale, "noise_max_scale", [](P& p) { p.noise_max_scale = S(0.5); }},
      {F::noise_max_scale, "noise_max_scale", [](P& p) { p.noise_max_scale = std::numeric_limits<S>::quiet_NaN(); }},
      {F::speed_deficit_time_s, "speed_deficit_time_s", [](P& p) { p.speed_deficit_time_s = S(0); }},
      {F::telemetry_delay_steps, "telemetry_delay_steps", [](P& p) { p.telemetry_delay_steps = -1; }},
      {F::telemetry_delay_steps, "telemetry_delay_steps", [](P& p) { p.telemetry_delay_steps = 5; }},
      {F::correction_interval, "correction_interval", [](P& p) { p.correction_interval = 0; }},
      {F::correction_interval, "correction_interval", [](P& p) { p.correction_interval = P::kMaxCorrectionInterval + 1; }},
  };
  // Valid data for every estimator: hover speeds with 10 % less specific force than they
  // model, rotor 2's telemetry at zero, the allocation short in thrust and yaw.
  const S w_hover = this->vehicle.mass_kg * this->vehicle.gravity_mps2 / (S(4) * this->vehicle.thrust_coeff);
  const Vec4<S> w = Vec4<S>::Constant(w_hover);
  Vec4<S> speed = w.cwiseSqrt();
  speed(1) = S(0);
  const Vec3<S> f(S(0), S(0), S(-0.9) * this->vehicle.gravity_mps2);
  const Vec3<S> gyro(S(0.05), S(-0.02), S(0.01));
  const Status alloc = Status::thrust_reduced | Status::yaw_reduced;
  const auto feed = [&](FaultEstimator<S>& est, Status expected, const std::string& what) {
    for (int k = 0; k < 200; ++k) {
      ASSERT_EQ(est.update(gyro, f, w, S(1e-3), alloc), expected) << what;
      ASSERT_EQ(est.update_measured(gyro, f, w, speed, S(1e-3), alloc), expected) << what;
    }
  };
  // The same data change a working estimator's report: the refusal checks below can fail.
  {
    FaultEstimator<S> working(this->vehicle, this->M);
    EXPECT_GT(working.report().confidence.minCoeff(), S(0));
    feed(working, Status::ok, "working");
    EXPECT_GT(working.report().time_s, S(0));
    EXPECT_EQ(working.report().complete_loss & 0x2u, 0x2u);
    EXPECT_TRUE(working.report().authority_exceeded && working.report().yaw_limited);
  }
  const quadftc::Setpoint<S> setpoint{quadftc::Quat<S>::Identity(), S(0)};
  const quadftc::VehicleState<S> tilted{quadftc::from_euler_zyx<S>(S(0.3), S(0.1), S(0)),
                                        Vec3<S>(S(0.2), S(0), S(0)), S(0), S(0)};
  for (const Case& k : cases) {
    P p{};
    k.spoil(p);
    const std::string what = k.name;
    EXPECT_EQ(p.validate(), k.field) << what;
    EXPECT_STREQ(quadftc::field_name(p.validate()), k.name);
    FaultEstimator<S> est(this->vehicle, this->M, p);
    EXPECT_EQ(est.status(), Status::bad_params) << what;
    expect_refused_report(est.report(), what + " (constructed)");
    feed(est, Status::bad_params, what);
    est.interrupt();
    est.reset();
    EXPECT_EQ(est.update(gyro, f, w, S(1e-3)), Status::bad_params) << what;
    expect_refused_report(est.report(), what + " (after updates)");
    EXPECT_FALSE(est.started()) << what;
    EXPECT_FALSE(est.ready()) << what;
    EXPECT_EQ(est.covariance(), FaultEstimator<S>::ParamMat::Zero()) << what;
    EXPECT_EQ(est.measured_wrench(), Vec4<S>::Zero()) << what;
    EXPECT_TRUE(quadftc::all_finite(est.model_wrench(Vec4<S>::Ones(), Vec4<S>::Ones()))) << what;
    // An AdaptiveFtc carrying these settings (either method) refuses.
    for (const auto method : {quadftc::AdaptationMethod::gradient, quadftc::AdaptationMethod::composite}) {
      quadftc::AdaptiveOptions<S> o{};
      o.method = method;
      o.estimator = p;
      EXPECT_EQ(o.validate(), quadftc::AdaptiveOptionsField::estimator) << what;
      quadftc::AdaptiveFtc<S> ftc(this->vehicle, quadftc::presets::tuned_gains<S>(),
                                  quadftc::presets::tuned_adaptation<S>(), this->M, {}, o);
      EXPECT_EQ(ftc.status(), Status::bad_params) << what;
      EXPECT_EQ(ftc.estimator().status(), Status::bad_params) << what;
      EXPECT_EQ(ftc.observe(gyro, f, w, S(1e-3), alloc), Status::bad_params) << what;
      const quadftc::LawOutput<S> out = ftc.compute(tilted, setpoint);
      EXPECT_EQ(out.status, Status::bad_params) << what;
      EXPECT_EQ(out.wrench, Vec4<S>::Zero()) << what;
      EXPECT_EQ(out.z, Vec4<S>::Zero()) << what;
      quadftc::Allocation<S> a;
      a.omega_sq = w;
      a.saturated = 0u;
      EXPECT_EQ(ftc.adapt(out, a, S(1e-3)), Status::bad_params) << what;
      EXPECT_EQ(ftc.theta_rho_hat(), Vec4<S>::Zero()) << what;
      expect_refused_report(ftc.fault_report(), what + " (AdaptiveFtc)");
    }
  }
}

// The edges of every range are valid, and a working estimator accepts data with them.
TYPED_TEST(FaultEstimatorTest, RangeEdgesAreValid) {
  using S = TypeParam;
  FaultEstimatorParams<S> p;
  p.model = FaultModel::independent;
  p.motor_time_constant_up_s = S(0);
  p.motor_time_constant_down_s = S(0);
  p.fault_prior_std = S(0.05);
  p.fault_initial_std = S(0.05);  // = prior
  p.fault_walk_std = S(0);
  p.fault_jump_std = S(0);
  p.startup_s = S(0);
  p.scale_prior_std = S(0);
  p.scale_walk_std = S(0);
  p.bias_prior_std = S(0);
  p.bias_walk_std = S(0);
  p.scale_min = S(1);
  p.scale_max = S(1);
  p.bias_max = S(0);
  p.theta_max = S(0.5);
  p.detect_threshold = S(0.5);  // = theta_max
  p.release_threshold = S(0.5);  // = detect
  p.persistence_s = S(0);
  p.min_confidence = S(1);
  p.loss_theta_fraction = S(1);
  p.loss_speed_fraction = S(0);
  p.correction_interval = FaultEstimatorParams<S>::kMaxCorrectionInterval;
  EXPECT_TRUE(quadftc::is_valid(p.validate())) << quadftc::field_name(p.validate());
  EXPECT_STREQ(quadftc::field_name(p.validate()), "none");
  p.release_threshold = S(0);
  p.min_confidence = S(0);
  EXPECT_TRUE(quadftc::is_valid(p.validate())) << quadftc::field_name(p.validate());
  FaultEstimator<S> est(this->vehicle, this->M, p);
  EXPECT_EQ(est.status(), Status::ok);
  const Vec3<S> f(S(0), S(0), -this->vehicle.gravity_mps2);
  EXPECT_EQ(est.update(Vec3<S>::Zero(), f, Vec4<S>::Constant(est.hover_omega_sq()), S(1e-3)), Status::ok);
  EXPECT_GT(est.report().time_s, S(0));
}

// A vehicle that VehicleParams::validate() rejects (also in a field the estimator does not
// read) or a non-finite mixer: refused the same way.
TYPED_TEST(FaultEstimatorTest, InvalidVehicleOrMixerIsRefused) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  VehicleParams<S> no_arm = this->vehicle;
  no_arm.arm_length_m = S(0);
  VehicleParams<S> no_mass = this->vehicle;
  no_mass.mass_kg = nan;
  VehicleParams<S> flat = this->vehicle;
  flat.inertia_kgm2[2] = S(0);
  Mat4<S> bad_mixer = this->M;
  bad_mixer(3, 2) = nan;
  const Vec3<S> f(S(0), S(0), -this->vehicle.gravity_mps2);
  const Vec4<S> w = Vec4<S>::Constant(S(1.45e8));
  const struct {
    const VehicleParams<S>* v;
    const Mat4<S>* m;
    const char* what;
  } cases[] = {{&no_arm, &this->M, "arm length"}, {&no_mass, &this->M, "mass"}, {&flat, &this->M, "inertia"},
               {&this->vehicle, &bad_mixer, "mixer"}};
  for (const auto& k : cases) {
    FaultEstimator<S> est(*k.v, *k.m);
    EXPECT_EQ(est.status(), Status::bad_params) << k.what;
    for (int i = 0; i < 50; ++i) EXPECT_EQ(est.update(Vec3<S>(S(0.1), S(0), S(0)), f, w, S(1e-3)), Status::bad_params);
    expect_refused_report(est.report(), k.what);
    EXPECT_EQ(est.hover_omega_sq(), S(0)) << k.what;
    EXPECT_TRUE(quadftc::all_finite(est.model_wrench(Vec4<S>::Ones(), Vec4<S>::Ones()))) << k.what;
  }
}

TYPED_TEST(FaultEstimatorTest, NoHeapUse) {
  using S = TypeParam;
  FaultEstimatorParams<S> p;
  p.model = FaultModel::independent;
  FaultEstimator<S> est(this->vehicle, this->M, p);
  const Vec4<S> w = Vec4<S>::Constant(est.hover_omega_sq());
  const Vec3<S> f(S(0), S(0), -this->vehicle.gravity_mps2);
  quadftc::test::NoHeap guard;
  for (int k = 0; k < 5; ++k) (void)est.update(Vec3<S>(S(0.1), S(0.2), S(0)), f, w, S(1e-3));
  (void)est.update_measured(Vec3<S>::Zero(), f, w, w.cwiseSqrt(), S(1e-3));
  const Vec4<S> h = est.model_wrench(Vec4<S>::Ones(), Vec4<S>::Ones());
  EXPECT_TRUE(quadftc::all_finite(h));
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
