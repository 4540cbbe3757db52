// Tests of allocation.hpp against independent references: round trips from random in-range
// squared speeds, the + frame inverse written out by hand, saturation cases solved by hand
// on a unit vehicle (rho = 1, l = 1, kappa = 0.5, range [0, 10]), optimality conditions of
// the fitted gains, and a rotor-loss case whose three-rotor solution is computed by hand.

#include "quadftc/allocation.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <limits>
#include <random>
#include <type_traits>

#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::AllocatorParams;
using quadftc::AxisPriority;
using quadftc::Mat4;
using quadftc::Status;
using quadftc::Vec4;
using quadftc::has;
using quadftc::test::per_type;

constexpr std::array<AxisPriority, 3> kPriorities{AxisPriority::roll_pitch_thrust_yaw,
                                                  AxisPriority::roll_pitch_yaw_thrust,
                                                  AxisPriority::thrust_roll_pitch_yaw};

// The thrust-over-yaw expectations in this file are those with yaw traded for thrust
// (AllocatorParams::trade_yaw_for_thrust, on by default; set here so the expectations do not
// depend on the default).
template <typename Scalar>
AllocatorParams<Scalar> traded(AllocatorParams<Scalar> p) {
  p.trade_yaw_for_thrust = true;
  return p;
}

template <typename Scalar>
class AllocationTest : public ::testing::Test {
 protected:
  std::mt19937 rng{7031u};
  Scalar uniform(double lo, double hi) {
    std::uniform_real_distribution<double> u(lo, hi);
    return static_cast<Scalar>(u(rng));
  }
  Vec4<Scalar> uniform4(double lo, double hi) {
    return Vec4<Scalar>(uniform(lo, hi), uniform(lo, hi), uniform(lo, hi), uniform(lo, hi));
  }
  /// Paper testbed (+ frame when frame == 0, X frame otherwise) with a random fault.
  Mat4<Scalar> random_faulted(int frame) {
    const auto v = quadftc::presets::paper_testbed<Scalar>();
    const Mat4<Scalar> m = frame == 0 ? quadftc::plus_mixer(v) : quadftc::x_mixer(v);
    return quadftc::faulted_effectiveness<Scalar, 4>(m, uniform4(0.1, 1.0), uniform4(0.1, 1.0));
  }
  /// Unit vehicle: rho = 1, l = 1, kappa = 0.5, + frame.
  static Mat4<Scalar> unit_plus() {
    return quadftc::mixer_matrix<Scalar, 4>(quadftc::plus_frame<Scalar>(Scalar(1)), Scalar(1), Scalar(0.5));
  }
  // Yaw traded for thrust on (AllocatorParams::trade_yaw_for_thrust): the expectations of
  // the thrust-over-yaw cases below are the traded ones.
  static quadftc::Allocator<Scalar> unit_allocator(AxisPriority p) {
    AllocatorParams<Scalar> params{Scalar(0), Scalar(10), p};
    params.trade_yaw_for_thrust = true;
    return quadftc::Allocator<Scalar>(params);
  }
};
TYPED_TEST_SUITE(AllocationTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

constexpr double kHi = 14000.0 * 14000.0;  // paper's squared-speed ceiling [rpm^2]

template <typename Scalar>
void expect_vec_near(const Vec4<Scalar>& a, const Vec4<Scalar>& b, Scalar tol) {
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a(i), b(i), tol) << "component " << i;
}


/// Brute-force references (double, Eigen's own inverse): the interval of collective U for
/// which B^-1 (U, tau_phi, tau_theta, tau_psi) lies in [lo, hi]^4, and the largest U over a
/// grid of 1601 yaw torques spanning twice the yaw reach (a lower bound of the true largest U).
struct UInterval {
  double lo, hi;
  bool feasible;
};
inline UInterval thrust_interval(const Eigen::Matrix4d& inv, double tau_phi, double tau_theta, double tau_psi,
                          double lo, double hi);
template <typename Scalar>
UInterval thrust_interval(const Mat4<Scalar>& b, double /*unused*/, double tau_phi, double tau_theta,
                          double tau_psi, double lo, double hi) {
  const Eigen::Matrix4d inv = b.template cast<double>().inverse();
  return thrust_interval(inv, tau_phi, tau_theta, tau_psi, lo, hi);
}
inline UInterval thrust_interval(const Eigen::Matrix4d& inv, double tau_phi, double tau_theta, double tau_psi,
                          double lo, double hi) {
  UInterval u{-1e300, 1e300, true};
  for (int s = 0; s < 4; ++s) {
    const double* row = inv.data() + s;  // column-major: entry (s, j) at row[4 j]
    const double rest = row[4] * tau_phi + row[8] * tau_theta + row[12] * tau_psi;
    const double c = row[0];
    if (std::abs(c) < 1e-300) {
      u.feasible = u.feasible && rest >= lo && rest <= hi;
      continue;
    }
    const double a = (lo - rest) / c, z = (hi - rest) / c;
    u.lo = std::max(u.lo, std::min(a, z));
    u.hi = std::min(u.hi, std::max(a, z));
  }
  u.feasible = u.feasible && u.lo <= u.hi;
  return u;
}
template <typename Scalar>
double max_thrust_any_yaw(const Mat4<Scalar>& b, double tau_phi, double tau_theta, double lo, double hi) {
  const double reach = double(b.row(3).cwiseAbs().sum()) * hi;
  const Eigen::Matrix4d inv = b.template cast<double>().inverse();
  double best = -1e300;
  for (int k = -800; k <= 800; ++k) {
    const UInterval u = thrust_interval(inv, tau_phi, tau_theta, reach * k / 400.0, lo, hi);
    if (u.feasible) best = std::max(best, u.hi);
  }
  return best;
}

// detail::max_gain, the saturation fit's pairwise bound: the largest gain g in [0, 1] for which
// a collective shift k puts every rotor of base + g dir + k t into [lo, hi] (k moves only the
// rotors it is given a reciprocal for: shift_reciprocals leaves out t_s = 0 and any |t_s| at or
// below 1e-4 max |t|). Reference: bisection in double on that feasibility (the k-intervals of
// the moved rotors intersect, the others fit alone), which is convex in g and holds at g = 0
// for a base in range. Random instances, a third with one rotor the shift does not move.
TYPED_TEST(AllocationTest, MaxGainIsTheLargestGainWithAFeasibleShift) {
  using S = TypeParam;
  const double lo = 1.0e4, hi = kHi;
  const auto feasible = [&](const Vec4<S>& base, const Vec4<S>& dir, const Vec4<S>& t, const Vec4<S>& inv_t,
                            double g) {
    double k_lo = -1e300, k_hi = 1e300;
    for (int s = 0; s < 4; ++s) {
      const double x = double(base(s)) + g * double(dir(s));
      if (inv_t(s) == S(0)) {
        if (x < lo || x > hi) return false;
        continue;
      }
      const double a = (lo - x) / double(t(s)), b = (hi - x) / double(t(s));
      k_lo = std::max(k_lo, std::min(a, b));
      k_hi = std::min(k_hi, std::max(a, b));
    }
    return k_lo <= k_hi;
  };
  int limited = 0;
  const int instances = 3000;
  for (int n = 0; n < instances; ++n) {
    const Vec4<S> base = this->uniform4(lo, hi);
    const Vec4<S> dir = this->uniform4(-1.0, 1.0) * (this->uniform(0.1, 2.0) * S(hi));
    Vec4<S> t = this->uniform4(-1.0, 1.0) * S(1e4);
    if (n % 3 == 0) t(n % 4) = S(0);
    const Vec4<S> inv_t = quadftc::detail::shift_reciprocals(t);
    const S gain = quadftc::detail::max_gain(base, dir, inv_t, S(lo), S(hi));
    ASSERT_TRUE(feasible(base, dir, t, inv_t, 0.0)) << n;
    double a = 1.0;  // the largest feasible gain
    if (!feasible(base, dir, t, inv_t, 1.0)) {
      a = 0.0;
      double b = 1.0;
      for (int it = 0; it < 80; ++it) (feasible(base, dir, t, inv_t, 0.5 * (a + b)) ? a : b) = 0.5 * (a + b);
      ++limited;
    }
    const double tol = std::is_same<S, float>::value ? 2e-4 : 1e-9;
    EXPECT_NEAR(double(gain), a, tol) << n;
  }
  std::printf("%d of %d instances limited below 1\n", limited, instances);
  EXPECT_GT(limited, instances / 2);
}

TYPED_TEST(AllocationTest, StructuredSolveMatchesHandInverseOfPlusFrame) {
  using S = TypeParam;
  const auto v = quadftc::presets::paper_testbed<S>();
  const Mat4<S> m = quadftc::plus_mixer(v);
  const double rho = 5.21e-9, kappa = 4.75e-11, l = 0.115;
  for (int trial = 0; trial < 20; ++trial) {
    const Vec4<S> w(this->uniform(1.0, 4.0), this->uniform(-0.05, 0.05), this->uniform(-0.05, 0.05),
                    this->uniform(-0.005, 0.005));
    const double u = double(w(0)), tp = double(w(1)), tt = double(w(2)), ty = double(w(3));
    // Hand inverse of docs/design.md §4's M (rotor 1 front, 2 right, 3 rear, 4 left).
    const Vec4<S> hand(S(u / (4 * rho) + tt / (2 * l * rho) - ty / (4 * kappa)),
                       S(u / (4 * rho) - tp / (2 * l * rho) + ty / (4 * kappa)),
                       S(u / (4 * rho) - tt / (2 * l * rho) - ty / (4 * kappa)),
                       S(u / (4 * rho) + tp / (2 * l * rho) + ty / (4 * kappa)));
    const auto r = quadftc::solve_structured(m, w);
    EXPECT_EQ(r.status, Status::ok);
    const S scale = hand.cwiseAbs().maxCoeff();
    expect_vec_near<S>(r.omega_sq, hand, per_type<S>(1e-5, 1e-12) * scale);
  }
}

TYPED_TEST(AllocationTest, SolveRoundTripAndStructuredEqualsGeneric) {
  using S = TypeParam;
  for (int frame = 0; frame < 2; ++frame) {
    for (int trial = 0; trial < 300; ++trial) {
      const Mat4<S> b = this->random_faulted(frame);
      const Vec4<S> omega = this->uniform4(0.0, kHi);
      const Vec4<S> w = b * omega;
      const auto s = quadftc::solve_structured(b, w);
      const auto g = quadftc::solve_generic(b, w);
      ASSERT_EQ(s.status, Status::ok);
      ASSERT_EQ(g.status, Status::ok);
      const S tol = per_type<S>(2e-4, 1e-11) * S(kHi);
      expect_vec_near<S>(s.omega_sq, omega, tol);
      expect_vec_near<S>(g.omega_sq, omega, tol);
      expect_vec_near<S>(s.omega_sq, g.omega_sq, tol);
    }
  }
}

TYPED_TEST(AllocationTest, AdmissibleFaultsStayAboveDocumentedPivotAndDeterminantRatios) {
  using S = TypeParam;
  // docs/allocation.md: for alpha, beta in [0.1, 1] the relative pivots stay >= 3.2e-2 and
  // |det(D B)| >= 5.6e-3 (+ and X frames); check a grid at 0.03 and 5e-3.
  const std::array<S, 4> levels{S(0.1), S(0.4), S(0.7), S(1)};
  const auto v = quadftc::presets::paper_testbed<S>();
  for (int frame = 0; frame < 2; ++frame) {
    const Mat4<S> m = frame == 0 ? quadftc::plus_mixer(v) : quadftc::x_mixer(v);
    int failures = 0;
    for (unsigned code = 0; code < (1u << 16); ++code) {
      Vec4<S> alpha, beta;
      for (unsigned s = 0; s < 4; ++s) {
        alpha(static_cast<int>(s)) = levels[(code >> (2 * s)) & 3u];
        beta(static_cast<int>(s)) = levels[(code >> (8 + 2 * s)) & 3u];
      }
      const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m, alpha, beta);
      if (!quadftc::detail::factor_structured(b, S(0.03)).regular) ++failures;
      if (quadftc::solve_generic(b, Vec4<S>::UnitX().eval(), S(5e-3)).status != Status::ok) ++failures;
    }
    EXPECT_EQ(failures, 0) << "frame " << frame;
  }
}

TYPED_TEST(AllocationTest, FeasibleDemandIsAllocatedExactlyByEveryPriority) {
  using S = TypeParam;
  for (const AxisPriority p : kPriorities) {
    const quadftc::Allocator<S> alloc(traded(AllocatorParams<S>{S(0), S(kHi), p}));
    for (int frame = 0; frame < 2; ++frame) {
      for (int trial = 0; trial < 200; ++trial) {
        const Mat4<S> b = this->random_faulted(frame);
        const Vec4<S> omega = this->uniform4(0.02 * kHi, 0.98 * kHi);
        const Vec4<S> w = b * omega;
        const auto a = alloc.allocate(b, w);
        ASSERT_EQ(a.status, Status::ok) << quadftc::bits(a.status);
        EXPECT_EQ(a.saturated, 0u);
        expect_vec_near<S>(a.omega_sq, omega, per_type<S>(2e-4, 1e-11) * S(kHi));
        const Vec4<S> scale = b.cwiseAbs().rowwise().sum() * S(kHi);
        for (int i = 0; i < 4; ++i) EXPECT_LE(std::abs(a.unallocated(i)), per_type<S>(1e-4, 1e-11) * scale(i));
      }
    }
  }
}

// Hand solutions on the unit vehicle (rho = 1, l = 1, kappa = 0.5, range [0, 10]):
// Omega_1 = U/4 + tau_theta/2 - tau_psi/2, Omega_2 = U/4 - tau_phi/2 + tau_psi/2,
// Omega_3 = U/4 - tau_theta/2 - tau_psi/2, Omega_4 = U/4 + tau_phi/2 + tau_psi/2.

TYPED_TEST(AllocationTest, YawGivenUpBeforeThrust) {
  using S = TypeParam;
  const Mat4<S> b = this->unit_plus();
  const Vec4<S> w(S(32), S(0), S(0), S(6));  // exact: (5, 11, 5, 11)
  const S tol = per_type<S>(1e-5, 1e-12);
  {
    // Thrust kept at 32 (mean 8), yaw scaled to fit: 8 + 3h = 10, h = 2/3.
    const auto a = this->unit_allocator(AxisPriority::roll_pitch_thrust_yaw).allocate(b, w);
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(6), S(10), S(6), S(10)), tol);
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(0), S(0), S(0), S(2)), tol);  // yaw 4 of 6
    EXPECT_EQ(a.status, Status::yaw_reduced | Status::rotor_saturated);
    EXPECT_EQ(a.saturated, 0b1010u);
  }
  {
    // Yaw before thrust: full yaw (5, 11, 5, 11), then collective shifted down by 1 per rotor.
    const auto a = this->unit_allocator(AxisPriority::roll_pitch_yaw_thrust).allocate(b, w);
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(4), S(10), S(4), S(10)), tol);
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(4), S(0), S(0), S(0)), tol);
    EXPECT_EQ(a.status, Status::thrust_reduced | Status::rotor_saturated);
    EXPECT_EQ(a.saturated, 0b1010u);
  }
  {
    const auto a = this->unit_allocator(AxisPriority::thrust_roll_pitch_yaw).allocate(b, w);
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(6), S(10), S(6), S(10)), tol);
    EXPECT_EQ(a.status, Status::yaw_reduced | Status::rotor_saturated);
  }
}

TYPED_TEST(AllocationTest, CollectiveShiftedToKeepRollPitch) {
  using S = TypeParam;
  const Mat4<S> b = this->unit_plus();
  const Vec4<S> w(S(36), S(4), S(0), S(0));  // exact: (9, 7, 9, 11)
  const S tol = per_type<S>(1e-5, 1e-12);
  {
    // Yaw before thrust: roll 4 kept, yaw 0 kept, U lowered to 32.
    const auto a = this->unit_allocator(AxisPriority::roll_pitch_yaw_thrust).allocate(b, w);
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(8), S(6), S(8), S(10)), tol);  // roll 4 kept, U = 32
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(4), S(0), S(0), S(0)), tol);
    EXPECT_EQ(a.status, Status::thrust_reduced | Status::rotor_saturated);
    EXPECT_EQ(a.saturated, 0b1000u);
  }
  {
    // Thrust before yaw: U = 36 and roll 4 kept by a yaw torque y: rotors 1, 3 at 9 - y/2,
    // rotor 4 at 11 + y/2 <= 10 needs y <= -2, rotors 1, 3 <= 10 need y >= -2: y = -2.
    const auto a = this->unit_allocator(AxisPriority::roll_pitch_thrust_yaw).allocate(b, w);
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(10), S(6), S(10), S(10)), tol);
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(0), S(0), S(0), S(2)), tol);
    EXPECT_EQ(a.status, Status::yaw_reduced | Status::rotor_saturated);
    EXPECT_EQ(a.saturated, 0b1101u);
  }
  // Thrust first: U = 36 kept (mean 9), roll scaled: 9 + 2g = 10, g = 1/2.
  const auto a = this->unit_allocator(AxisPriority::thrust_roll_pitch_yaw).allocate(b, w);
  expect_vec_near<S>(a.omega_sq, Vec4<S>(S(9), S(8), S(9), S(10)), tol);
  expect_vec_near<S>(a.unallocated, Vec4<S>(S(0), S(2), S(0), S(0)), tol);
  EXPECT_EQ(a.status, Status::roll_pitch_reduced | Status::rotor_saturated);
  EXPECT_EQ(a.saturated, 0b1000u);
}

TYPED_TEST(AllocationTest, RollPitchScaledWhenSpreadExceedsRange) {
  using S = TypeParam;
  const Mat4<S> b = this->unit_plus();
  const Vec4<S> w(S(20), S(24), S(0), S(2));  // exact: (4, -6, 4, 18)
  const S tol = per_type<S>(1e-5, 1e-12);
  {
    // Roll spread 24 > 10: g = 5/12 -> (5, 0, 5, 10); yaw would push rotor 4 over: h = 0.
    const auto a = this->unit_allocator(AxisPriority::roll_pitch_thrust_yaw).allocate(b, w);
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(5), S(0), S(5), S(10)), tol);
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(0), S(14), S(0), S(2)), tol);
    EXPECT_EQ(a.status, Status::roll_pitch_reduced | Status::yaw_reduced | Status::rotor_saturated);
    EXPECT_EQ(a.saturated, 0b1010u);
  }
  {
    // Yaw before thrust: full yaw, collective lowered by 4: (3, 0, 3, 10).
    const auto a = this->unit_allocator(AxisPriority::roll_pitch_yaw_thrust).allocate(b, w);
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(3), S(0), S(3), S(10)), tol);
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(4), S(14), S(0), S(0)), tol);
    EXPECT_EQ(a.status, Status::roll_pitch_reduced | Status::thrust_reduced | Status::rotor_saturated);
  }
}

TYPED_TEST(AllocationTest, PitchSignAndNegativeThrust) {
  using S = TypeParam;
  const Mat4<S> b = this->unit_plus();
  const auto alloc = this->unit_allocator(AxisPriority::roll_pitch_thrust_yaw);
  const S tol = per_type<S>(1e-5, 1e-12);
  // Nose-up pitch speeds up the front rotor: (7, 5, 3, 5), feasible.
  const auto up = alloc.allocate(b, Vec4<S>(S(20), S(0), S(4), S(0)));
  expect_vec_near<S>(up.omega_sq, Vec4<S>(S(7), S(5), S(3), S(5)), tol);
  EXPECT_EQ(up.status, Status::ok);
  // Negative collective cannot be produced: all rotors at the minimum.
  const auto neg = alloc.allocate(b, Vec4<S>(S(-4), S(0), S(0), S(0)));
  expect_vec_near<S>(neg.omega_sq, Vec4<S>::Zero(), tol);
  EXPECT_EQ(neg.status, Status::thrust_reduced | Status::rotor_saturated);
  EXPECT_EQ(neg.saturated, 0b1111u);
}

TYPED_TEST(AllocationTest, FaultedSaturationKeepsDemandDirectionsAndActiveLimits) {
  using S = TypeParam;
  const S hi = S(kHi);
  const S speed_tol = per_type<S>(1e-4, 1e-10) * hi;
  for (const AxisPriority p : kPriorities) {
    const quadftc::Allocator<S> alloc(traded(AllocatorParams<S>{S(0), hi, p}));
    for (int frame = 0; frame < 2; ++frame) {
      for (int trial = 0; trial < 300; ++trial) {
        const Mat4<S> b = this->random_faulted(frame);
        const bool with_yaw = trial % 2 == 0;
        const Vec4<S> w(this->uniform(0.0, 6.0), this->uniform(-0.4, 0.4), this->uniform(-0.4, 0.4),
                        with_yaw ? this->uniform(-0.06, 0.06) : S(0));
        const auto a = alloc.allocate(b, w);
        ASSERT_FALSE(has(a.status, Status::allocation_singular));
        const Vec4<S> achieved = b * a.omega_sq;
        expect_vec_near<S>(a.unallocated, w - achieved, per_type<S>(1e-6, 1e-13));
        const Vec4<S> scale = b.cwiseAbs().rowwise().sum() * hi;
        // Roll/pitch achieved is a multiple in [0, 1] of the demand (direction kept).
        const S cross = achieved(1) * w(2) - achieved(2) * w(1);
        EXPECT_LE(std::abs(cross), per_type<S>(1e-4, 1e-10) * scale(1) * scale(2));
        EXPECT_GE(achieved(1) * w(1) + achieved(2) * w(2), -per_type<S>(1e-4, 1e-10) * scale(1) * scale(2));
        // Yaw achieved is a multiple in [0, 1] of the demand -- unless thrust ranks above yaw
        // and yaw torque was traded for collective thrust (docs/allocation.md "Yaw traded for
        // thrust"); then U is at least what the best yaw torque of a brute-force search allows.
        const S yaw_tol = per_type<S>(1e-4, 1e-10) * scale(3);
        const bool yaw_in_segment = std::abs(achieved(3)) <= std::abs(w(3)) + yaw_tol &&
                                    achieved(3) * w(3) >= -yaw_tol * std::abs(w(3));
        if (p == AxisPriority::roll_pitch_yaw_thrust) {
          EXPECT_TRUE(yaw_in_segment) << achieved(3) << " of " << w(3);
        } else if (!yaw_in_segment) {
          // Thrust first fits U at zero roll/pitch; roll/pitch first fits U around the
          // roll/pitch it achieved.
          const bool thrust_first = p == AxisPriority::thrust_roll_pitch_yaw;
          const double u_best = max_thrust_any_yaw(b, thrust_first ? 0.0 : double(achieved(1)),
                                                   thrust_first ? 0.0 : double(achieved(2)), 0.0, double(hi));
          EXPECT_GE(double(achieved(0)), std::min(double(w(0)), u_best) - double(per_type<S>(1e-3, 1e-8)) * double(scale(0)))
              << "priority " << int(p) << " w " << w.transpose() << " achieved " << achieved.transpose() << " omega "
              << a.omega_sq.transpose() << " status " << quadftc::bits(a.status);
        }
        if (p == AxisPriority::roll_pitch_thrust_yaw && !with_yaw && has(a.status, Status::roll_pitch_reduced)) {
          // Optimality of the roll/pitch gain with a free collective shift at zero yaw: a
          // slightly larger roll/pitch fits no collective.
          const double grow = std::is_same<S, float>::value ? 1.01 : 1.0001;
          EXPECT_FALSE(thrust_interval(b, 0.0, grow * double(achieved(1)), grow * double(achieved(2)), 0.0, 0.0,
                                       double(hi))
                           .feasible);
        }
        if (p == AxisPriority::roll_pitch_thrust_yaw && has(a.status, Status::yaw_reduced)) {
          // Yaw fitted without a shift: some rotor is on a limit.
          EXPECT_TRUE(a.omega_sq.minCoeff() <= speed_tol || a.omega_sq.maxCoeff() >= hi - speed_tol);
        }
        if (p != AxisPriority::roll_pitch_yaw_thrust && !has(a.status, Status::thrust_reduced)) {
          EXPECT_NEAR(achieved(0), w(0), per_type<S>(1e-4, 1e-10) * scale(0));
        }
      }
    }
  }
}

TYPED_TEST(AllocationTest, RotorLossFallbackGivesUpYawAndHoldsThrustRollPitch) {
  using S = TypeParam;
  Mat4<S> b = this->unit_plus();
  b.col(0).setZero();  // rotor 1 lost and estimated lost (alpha_1 = beta_1 = 0)
  // Hand solution with rotors 2-4 only: Omega = (0, 20, 5, 30) gives U = 55, tau_phi = 10,
  // tau_theta = -5 (rear rotor), tau_psi = 0.5 (20 - 5 + 30) = 22.5.
  const Vec4<S> w(S(55), S(10), S(-5), S(0));
  const auto alloc = quadftc::Allocator<S>(traded(AllocatorParams<S>{S(0), S(100), AxisPriority::roll_pitch_thrust_yaw}));
  const auto a = alloc.allocate(b, w);
  EXPECT_TRUE(has(a.status, Status::allocation_singular));
  EXPECT_TRUE(has(a.status, Status::yaw_reduced));
  // lambda = 1e-4 damping biases the solution by about that relative amount.
  expect_vec_near<S>(a.omega_sq, Vec4<S>(S(0), S(20), S(5), S(30)), S(0.05));
  EXPECT_NEAR(a.unallocated(0), S(0), S(0.02));
  EXPECT_NEAR(a.unallocated(1), S(0), S(0.02));
  EXPECT_NEAR(a.unallocated(2), S(0), S(0.02));
  EXPECT_NEAR(a.unallocated(3), S(-22.5), S(0.05));
  // The plain solves flag it too and stay finite.
  const auto s = quadftc::solve_structured(b, w);
  const auto g = quadftc::solve_generic(b, w);
  EXPECT_EQ(s.status, Status::allocation_singular);
  EXPECT_EQ(g.status, Status::allocation_singular);
  EXPECT_TRUE(quadftc::all_finite(s.omega_sq));
  EXPECT_TRUE(quadftc::all_finite(g.omega_sq));
}

TYPED_TEST(AllocationTest, SingularAndNonFiniteEffectivenessGiveFiniteInRangeCommands) {
  using S = TypeParam;
  const S hi = S(kHi);
  const quadftc::Allocator<S> alloc(traded(AllocatorParams<S>{S(1e6), hi, AxisPriority::roll_pitch_thrust_yaw}));
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  std::array<Mat4<S>, 7> cases;
  for (auto& c : cases) c = this->random_faulted(0);
  cases[0].col(2) *= S(1e-6);        // column nearly scaled to zero
  cases[1].col(3).setZero();         // rotor 4 lost
  cases[2](1, 1) = nan;
  cases[3](3, 2) = inf;
  cases[4].setZero();
  cases[5].setConstant(nan);
  cases[6].row(3).setZero();         // no yaw authority at all
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const Vec4<S> w(S(3), S(0.01), S(-0.01), S(0.001));
    const auto a = alloc.allocate(cases[k], w);
    EXPECT_TRUE(has(a.status, Status::allocation_singular)) << "case " << k;
    EXPECT_TRUE(quadftc::all_finite(a.omega_sq)) << "case " << k;
    EXPECT_TRUE(quadftc::all_finite(a.unallocated)) << "case " << k;
    EXPECT_GE(a.omega_sq.minCoeff(), S(1e6)) << "case " << k;
    EXPECT_LE(a.omega_sq.maxCoeff(), hi) << "case " << k;
    const auto s = quadftc::solve_structured(cases[k], w);
    const auto g = quadftc::solve_generic(cases[k], w);
    EXPECT_EQ(s.status, Status::allocation_singular) << "case " << k;
    EXPECT_EQ(g.status, Status::allocation_singular) << "case " << k;
    EXPECT_TRUE(quadftc::all_finite(s.omega_sq) && quadftc::all_finite(g.omega_sq)) << "case " << k;
  }
}

TYPED_TEST(AllocationTest, AnyDemandGivesFiniteInRangeCommand) {
  using S = TypeParam;
  const S lo = S(4e6), hi = S(kHi);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  const S big = std::numeric_limits<S>::max();
  const std::array<S, 9> specials{nan, inf, -inf, big, -big, S(1e30), S(-1e30), S(0), S(-1)};
  std::uniform_int_distribution<int> pick(0, 12);
  for (const AxisPriority p : kPriorities) {
    const quadftc::Allocator<S> alloc(traded(AllocatorParams<S>{lo, hi, p}));
    for (int trial = 0; trial < 400; ++trial) {
      const Mat4<S> b = this->random_faulted(trial % 2);
      Vec4<S> w;
      bool any_nonfinite = false;
      for (int i = 0; i < 4; ++i) {
        const int k = pick(this->rng);
        w(i) = k < 9 ? specials[static_cast<std::size_t>(k)] : this->uniform(-1e3, 1e3);
        any_nonfinite = any_nonfinite || !std::isfinite(w(i));
      }
      const auto a = alloc.allocate(b, w);
      ASSERT_TRUE(quadftc::all_finite(a.omega_sq)) << trial;
      ASSERT_TRUE(quadftc::all_finite(a.unallocated)) << trial;
      EXPECT_GE(a.omega_sq.minCoeff(), lo);
      EXPECT_LE(a.omega_sq.maxCoeff(), hi);
      EXPECT_EQ(has(a.status, Status::bad_demand), any_nonfinite);
    }
  }
}

TYPED_TEST(AllocationTest, HugeFiniteDemandGivesSameCommandAsModeratelyInfeasibleOne) {
  using S = TypeParam;
  const S hi = S(kHi);
  const S tol = per_type<S>(1e-4, 1e-10) * hi;
  for (const AxisPriority p : kPriorities) {
    const quadftc::Allocator<S> alloc(traded(AllocatorParams<S>{S(0), hi, p}));
    for (int trial = 0; trial < 50; ++trial) {
      const Mat4<S> b = this->random_faulted(trial % 2);
      // Every component far outside its reach, so both demands are infeasible on every axis.
      const S sign_r = trial % 3 == 0 ? S(-1) : S(1), sign_y = trial % 5 == 0 ? S(-1) : S(1);
      const Vec4<S> dir(this->uniform(1.0, 2.0), sign_r * this->uniform(0.5, 1.0), this->uniform(-1.0, -0.5),
                        sign_y * this->uniform(0.1, 0.2));
      // 20 N and 20 N m are far beyond the testbed's reach (4 N, 0.23 N m, 0.04 N m).
      const auto moderate = alloc.allocate(b, S(20) * dir);
      const auto huge = alloc.allocate(b, S(1e30) * dir);
      expect_vec_near<S>(huge.omega_sq, moderate.omega_sq, tol);
    }
  }
}

// Invalid limits or priority are refused, never replaced: each field alone is named by
// validate(), status() reports bad_params and allocate() commands no thrust at all with the
// whole (finite) demand unallocated.
TYPED_TEST(AllocationTest, InvalidParamsAreRefused) {
  using S = TypeParam;
  using quadftc::AllocatorParamsField;
  const Mat4<S> b = this->unit_plus();
  const S nan = std::numeric_limits<S>::quiet_NaN();
  struct Case {
    AllocatorParams<S> p;
    AllocatorParamsField field;
  };
  const Case cases[] = {
      {AllocatorParams<S>{nan, S(10), AxisPriority::roll_pitch_thrust_yaw}, AllocatorParamsField::omega_sq_min},
      {AllocatorParams<S>{S(-1), S(10), AxisPriority::roll_pitch_thrust_yaw}, AllocatorParamsField::omega_sq_min},
      {AllocatorParams<S>{S(10), S(2), AxisPriority::roll_pitch_thrust_yaw}, AllocatorParamsField::omega_sq_max},
      {AllocatorParams<S>{S(0), S(10), static_cast<AxisPriority>(200)}, AllocatorParamsField::priority},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(quadftc::validate(c.p), static_cast<std::uint8_t>(c.field));
    const quadftc::Allocator<S> alloc(c.p);
    EXPECT_EQ(alloc.status(), Status::bad_params);
    const Vec4<S> w(S(20), S(1), nan, S(0));
    const auto a = alloc.allocate(b, w);
    EXPECT_EQ(a.status, Status::bad_params);
    EXPECT_EQ(a.omega_sq, Vec4<S>::Zero());
    EXPECT_EQ(a.unallocated, Vec4<S>(S(20), S(1), S(0), S(0)));
  }
  EXPECT_EQ(quadftc::validate(AllocatorParams<S>{S(0), S(10), AxisPriority::roll_pitch_thrust_yaw}), 0u);
  EXPECT_EQ(quadftc::Allocator<S>(AllocatorParams<S>{S(0), S(10), AxisPriority::roll_pitch_thrust_yaw}).status(),
            Status::ok);
  // The vehicle helper squares the rotor speed range.
  const auto params = quadftc::allocator_params(quadftc::presets::paper_testbed<S>());
  EXPECT_EQ(params.omega_sq_min, S(0));
  EXPECT_EQ(params.omega_sq_max, S(14000) * S(14000));
  EXPECT_EQ(params.priority, AxisPriority::roll_pitch_thrust_yaw);
}

TYPED_TEST(AllocationTest, NoHeap) {
  using S = TypeParam;
  const Mat4<S> b = this->random_faulted(1);
  Mat4<S> singular = b;
  singular.col(0).setZero();
  const Vec4<S> w(S(3), S(0.3), S(-0.2), S(0.05));
  const quadftc::Allocator<S> alloc(quadftc::allocator_params(quadftc::presets::paper_testbed<S>()));
  quadftc::test::NoHeap guard;
  const auto a = alloc.allocate(b, w);
  const auto a2 = alloc.allocate(singular, w);
  const auto s = quadftc::solve_structured(b, w);
  const auto g = quadftc::solve_generic(singular, w);
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_TRUE(quadftc::all_finite(a.omega_sq) && quadftc::all_finite(a2.omega_sq));
  EXPECT_TRUE(quadftc::all_finite(s.omega_sq) && quadftc::all_finite(g.omega_sq));
}

}  // namespace
