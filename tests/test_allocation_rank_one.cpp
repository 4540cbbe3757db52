// Tests of the rank-one (Sherman-Morrison) allocation solve of allocation.hpp against
// independent references: the residual B x - w of B(alpha, beta) built by mixer.hpp, the LU
// and generic 4 x 4 solves, the matrix determinant lemma det(B) = det(M) prod(alpha) (1 + q^T c)
// evaluated with Eigen's determinant in double, and hand-made cases where the documented
// threshold must send the solve to the LU path.

#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "quadftc/allocation.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::AllocatorParams;
using quadftc::AxisPriority;
using quadftc::Mat4;
using quadftc::MixerInverse;
using quadftc::Status;
using quadftc::Vec4;
using quadftc::has;
using quadftc::test::per_type;

constexpr double kHi = 14000.0 * 14000.0;  // paper's squared-speed ceiling [rpm^2]

template <typename Scalar>
class RankOneTest : public ::testing::Test {
 protected:
  std::mt19937 rng{4242u};
  Scalar uniform(double lo, double hi) {
    std::uniform_real_distribution<double> u(lo, hi);
    return static_cast<Scalar>(u(rng));
  }
  Vec4<Scalar> uniform4(double lo, double hi) {
    return Vec4<Scalar>(uniform(lo, hi), uniform(lo, hi), uniform(lo, hi), uniform(lo, hi));
  }
  /// frame 0: "+", 1: "X", 2: four rotors at random places with random yaw signs.
  Mat4<Scalar> mixer(int frame) {
    const auto v = quadftc::presets::paper_testbed<Scalar>();
    if (frame == 0) return quadftc::plus_mixer(v);
    if (frame == 1) return quadftc::x_mixer(v);
    std::array<quadftc::RotorPlacement<Scalar>, 4> rotors{};
    for (auto& r : rotors) {
      r.x_m = uniform(-0.2, 0.2);
      r.y_m = uniform(-0.2, 0.2);
      r.yaw_sign = uniform(-1.0, 1.0) < Scalar(0) ? Scalar(-1) : Scalar(1);
    }
    return quadftc::mixer_matrix<Scalar, 4>(rotors, v.thrust_coeff, v.torque_coeff);
  }
};
TYPED_TEST_SUITE(RankOneTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

/// M^-1 e4 and the denominator 1 + q^T c, in double, from Eigen's own inverse.
template <typename Scalar>
double reference_denominator(const Mat4<Scalar>& m, const Vec4<Scalar>& alpha, const Vec4<Scalar>& beta) {
  const Eigen::Matrix4d md = m.template cast<double>().eval();
  const Eigen::Vector4d c = md.inverse().col(3);
  double d = 1.0;
  for (int s = 0; s < 4; ++s) d += md(3, s) * (double(beta(s)) - double(alpha(s))) / double(alpha(s)) * c(s);
  return d;
}

/// Relative condition of B against the row scales (for the tolerance of random M).
template <typename Scalar>
double scaled_condition(const Mat4<Scalar>& b) {
  const Eigen::Matrix4d bd = b.template cast<double>().eval();
  const Eigen::Vector4d d = bd.cwiseAbs().rowwise().sum().cwiseInverse();
  const Eigen::Matrix4d a = d.asDiagonal() * bd;
  return a.norm() * a.inverse().norm();
}

TYPED_TEST(RankOneTest, AgreesWithLuAndGenericSolveOnRandomFaults) {
  using S = TypeParam;
  int compared = 0;
  for (int frame = 0; frame < 3; ++frame) {
    for (int trial = 0; trial < 300; ++trial) {
      const Mat4<S> m = this->mixer(frame);
      const MixerInverse<S> inv(m);
      if (!inv.regular) continue;  // a random placement can be (nearly) singular
      const Vec4<S> alpha = this->uniform4(0.1, 1.0);
      const Vec4<S> beta = this->uniform4(0.1, 1.0);
      const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m, alpha, beta);
      const double cond = scaled_condition(b);
      if (frame == 2 && cond > 1e3) continue;  // rounding of any solve grows with it
      const Vec4<S> omega = this->uniform4(0.0, kHi);
      const Vec4<S> w = b * omega;
      const auto r = quadftc::solve_rank_one(b, inv, alpha, beta, w);
      const auto lu = quadftc::solve_structured(b, w);
      const auto g = quadftc::solve_generic(b, w);
      ASSERT_EQ(r.status, Status::ok) << "frame " << frame << " trial " << trial;
      ASSERT_TRUE(quadftc::detail::rank_one_pieces(inv, alpha, beta, quadftc::default_rank_one_threshold<S>())
                      .regular);
      const S tol = per_type<S>(2e-4, 1e-11) * S(kHi) * S(frame == 2 ? cond : 1.0);
      for (int i = 0; i < 4; ++i) {
        EXPECT_NEAR(r.omega_sq(i), omega(i), tol) << "frame " << frame << " trial " << trial;
        if (lu.status == Status::ok) {
          EXPECT_NEAR(r.omega_sq(i), lu.omega_sq(i), tol);
        }
        if (g.status == Status::ok) {
          EXPECT_NEAR(r.omega_sq(i), g.omega_sq(i), tol);
        }
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 700);
}

TYPED_TEST(RankOneTest, PlusAndXDenominatorIsQuarterSumOfBetaOverAlphaAndMatchesDeterminantLemma) {
  using S = TypeParam;
  // docs/allocation.md "Rank-one solve": rows of M orthogonal, so 1 + q^T c =
  // (1/4) sum beta_s / alpha_s >= 0.1 for alpha, beta in [0.1, 1].
  for (int frame = 0; frame < 2; ++frame) {
    const Mat4<S> m = this->mixer(frame);
    for (int trial = 0; trial < 200; ++trial) {
      const Vec4<S> alpha = this->uniform4(0.1, 1.0);
      const Vec4<S> beta = this->uniform4(0.1, 1.0);
      double quarter_sum = 0.0;
      for (int s = 0; s < 4; ++s) quarter_sum += 0.25 * double(beta(s)) / double(alpha(s));
      const double lemma = quadftc::faulted_effectiveness<S, 4>(m, alpha, beta).template cast<double>().determinant() /
                           (m.template cast<double>().determinant() * double(alpha.prod()));
      const double denom = reference_denominator(m, alpha, beta);
      EXPECT_NEAR(denom, quarter_sum, 1e-4 * quarter_sum);
      EXPECT_NEAR(lemma, quarter_sum, 1e-3 * quarter_sum);
      EXPECT_GE(quarter_sum, 0.1);
    }
  }
}

TYPED_TEST(RankOneTest, SmallDenominatorFallsBackToTheLuPath) {
  using S = TypeParam;
  const Mat4<S> m = this->mixer(2);  // a frame whose yaw row can cancel the update
  const MixerInverse<S> inv(m);
  ASSERT_TRUE(inv.regular);
  const Eigen::Vector4d c = m.template cast<double>().inverse().col(3);
  int fell_back = 0;
  for (const double target : {0.0, 1e-5, -5e-4}) {
    // alpha, beta of rotors 1-3 random; beta_4 chosen so that 1 + q^T c = target.
    const Vec4<S> alpha = this->uniform4(0.3, 1.0);
    Vec4<S> beta = this->uniform4(0.3, 1.0);
    double partial = 1.0;
    for (int s = 0; s < 3; ++s) partial += double(m(3, s)) * (double(beta(s)) - double(alpha(s))) / double(alpha(s)) * c(s);
    beta(3) = S(double(alpha(3)) * (1.0 + (target - partial) / (double(m(3, 3)) * c(3))));
    ASSERT_LT(std::abs(reference_denominator(m, alpha, beta) - target), 2e-4);
    const auto pieces = quadftc::detail::rank_one_pieces(inv, alpha, beta, quadftc::default_rank_one_threshold<S>());
    EXPECT_FALSE(pieces.regular) << "target " << target;
    const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m, alpha, beta);
    const Vec4<S> w(S(3), S(0.01), S(-0.02), S(0.001));
    const auto r = quadftc::solve_rank_one(b, inv, alpha, beta, w);
    const auto lu = quadftc::solve_structured(b, w);
    EXPECT_EQ(r.status, lu.status);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(r.omega_sq(i), lu.omega_sq(i));  // the LU path itself
    EXPECT_TRUE(quadftc::all_finite(r.omega_sq));
    ++fell_back;
  }
  EXPECT_EQ(fell_back, 3);
}

TYPED_TEST(RankOneTest, LostRotorNonFiniteFactorsAndSingularMixerFallBack) {
  using S = TypeParam;
  const Mat4<S> m = this->mixer(0);
  const MixerInverse<S> inv(m);
  const Vec4<S> w(S(3), S(0.01), S(-0.02), S(0.001));
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const std::array<std::array<Vec4<S>, 2>, 4> cases{{
      {Vec4<S>(S(0), S(1), S(1), S(1)), Vec4<S>(S(0), S(1), S(1), S(1))},       // rotor 1 lost
      {Vec4<S>(S(1), S(5e-4), S(1), S(1)), Vec4<S>::Ones()},                    // alpha_2 below 1e-3
      {Vec4<S>(nan, S(1), S(1), S(1)), Vec4<S>::Ones()},                        // non-finite alpha
      {Vec4<S>::Ones(), Vec4<S>(S(1), S(1), nan, S(1))},                        // non-finite beta
  }};
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const Vec4<S>& alpha = cases[k][0];
    const Vec4<S>& beta = cases[k][1];
    EXPECT_FALSE(quadftc::detail::rank_one_pieces(inv, alpha, beta, quadftc::default_rank_one_threshold<S>()).regular)
        << "case " << k;
    const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m, alpha, beta);
    const auto r = quadftc::solve_rank_one(b, inv, alpha, beta, w);
    const auto lu = quadftc::solve_structured(b, w);
    EXPECT_EQ(r.status, lu.status) << "case " << k;
    EXPECT_TRUE(quadftc::all_finite(r.omega_sq)) << "case " << k;
  }
  // Rotor 1 lost: the LU path flags it singular.
  const Mat4<S> lost = quadftc::faulted_effectiveness<S, 4>(m, cases[0][0], cases[0][1]);
  EXPECT_EQ(quadftc::solve_rank_one(lost, inv, cases[0][0], cases[0][1], w).status, Status::allocation_singular);
  // A mixer with two equal columns has no inverse: every solve takes the LU path.
  Mat4<S> twin = m;
  twin.col(1) = twin.col(0);
  const MixerInverse<S> twin_inv(twin);
  EXPECT_FALSE(twin_inv.regular);
  EXPECT_FALSE(quadftc::detail::rank_one_pieces(twin_inv, Vec4<S>::Ones().eval(), Vec4<S>::Ones().eval(),
                                                quadftc::default_rank_one_threshold<S>())
                   .regular);
  EXPECT_EQ(quadftc::solve_rank_one(twin, twin_inv, Vec4<S>::Ones().eval(), Vec4<S>::Ones().eval(), w).status,
            Status::allocation_singular);
}

TYPED_TEST(RankOneTest, AllocatorWithFaultFactorsMatchesAllocatorWithMatrix) {
  using S = TypeParam;
  const S hi = S(kHi);
  for (const AxisPriority p : {AxisPriority::roll_pitch_thrust_yaw, AxisPriority::roll_pitch_yaw_thrust,
                               AxisPriority::thrust_roll_pitch_yaw}) {
    const quadftc::Allocator<S> alloc(AllocatorParams<S>{S(0), hi, p});
    int same_status = 0, total = 0;
    for (int frame = 0; frame < 2; ++frame) {
      const Mat4<S> m = this->mixer(frame);
      const MixerInverse<S> inv(m);
      for (int trial = 0; trial < 200; ++trial) {
        const Vec4<S> alpha = this->uniform4(0.1, 1.0);
        const Vec4<S> beta = this->uniform4(0.1, 1.0);
        const Vec4<S> w(this->uniform(0.0, 6.0), this->uniform(-0.3, 0.3), this->uniform(-0.3, 0.3),
                        this->uniform(-0.05, 0.05));
        const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m, alpha, beta);
        const auto a = alloc.allocate(b, inv, alpha, beta, w);
        const auto ref = alloc.allocate(b, w);
        for (int i = 0; i < 4; ++i) EXPECT_NEAR(a.omega_sq(i), ref.omega_sq(i), per_type<S>(1e-3, 1e-9) * hi);
        EXPECT_FALSE(has(a.status, Status::allocation_singular));
        same_status += a.status == ref.status ? 1 : 0;
        ++total;
      }
    }
    // The reduced-axis bits test |unallocated| against a rounding-level tolerance, so a
    // demand exactly on a limit may flip one; the rest must agree.
    EXPECT_GE(same_status, total - total / 50);
  }
}

TYPED_TEST(RankOneTest, ValidateNamesEveryWrongAllocatorField) {
  using S = TypeParam;
  using F = quadftc::AllocatorParamsField;
  const auto bit = [](F f) { return static_cast<std::uint8_t>(f); };
  const S nan = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(quadftc::validate(AllocatorParams<S>{S(0), S(10), AxisPriority::roll_pitch_thrust_yaw}), 0u);
  EXPECT_EQ(quadftc::validate(AllocatorParams<S>{S(-1), S(10), AxisPriority::roll_pitch_thrust_yaw}), bit(F::omega_sq_min));
  EXPECT_EQ(quadftc::validate(AllocatorParams<S>{nan, S(10), AxisPriority::roll_pitch_thrust_yaw}), bit(F::omega_sq_min));
  EXPECT_EQ(quadftc::validate(AllocatorParams<S>{S(10), S(2), AxisPriority::roll_pitch_thrust_yaw}), bit(F::omega_sq_max));
  EXPECT_EQ(quadftc::validate(AllocatorParams<S>{S(0), nan, AxisPriority::roll_pitch_thrust_yaw}), bit(F::omega_sq_max));
  EXPECT_EQ(quadftc::validate(AllocatorParams<S>{S(0), S(10), static_cast<AxisPriority>(7)}), bit(F::priority));
  EXPECT_EQ(quadftc::validate(AllocatorParams<S>{nan, S(-3), static_cast<AxisPriority>(7)}),
            bit(F::omega_sq_min) | bit(F::omega_sq_max) | bit(F::priority));
}

TYPED_TEST(RankOneTest, NoHeap) {
  using S = TypeParam;
  const Mat4<S> m = this->mixer(1);
  const MixerInverse<S> inv(m);
  const quadftc::Allocator<S> alloc(quadftc::allocator_params(quadftc::presets::paper_testbed<S>()));
  const Vec4<S> alpha(S(0.7), S(1), S(1), S(1));
  const Vec4<S> lost(S(0), S(1), S(1), S(1));
  const Vec4<S> w(S(3.5), S(0.3), S(-0.2), S(0.05));
  const Mat4<S> b_faulted = quadftc::faulted_effectiveness<S, 4>(m, alpha, alpha);
  const Mat4<S> b_lost = quadftc::faulted_effectiveness<S, 4>(m, lost, lost);
  quadftc::test::NoHeap guard;
  const auto a = alloc.allocate(b_faulted, inv, alpha, alpha, w);
  const auto b = alloc.allocate(b_lost, inv, lost, lost, w);
  const auto r = quadftc::solve_rank_one(b_faulted, inv, alpha, alpha, w);
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_TRUE(quadftc::all_finite(a.omega_sq) && quadftc::all_finite(b.omega_sq) && quadftc::all_finite(r.omega_sq));
}

}  // namespace
