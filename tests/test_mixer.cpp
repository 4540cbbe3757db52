// Tests of mixer.hpp against independent references: docs/design.md §4's matrix written out by
// hand, entry signs derived from rotor positions, and per-rotor forces and torques summed
// with cross products (r x F) in the test.

#include "quadftc/mixer.hpp"

#include <array>
#include <cmath>
#include <random>

#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::Mat4;
using quadftc::RotorPlacement;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::test::per_type;

/// Bitwise-equal coefficients (exact, as the matrix of docs/design.md §4 is built from the same products).
template <typename A, typename B>
bool same(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  return (a.array() == b.array()).all();
}

template <typename Scalar>
class MixerTest : public ::testing::Test {
 protected:
  std::mt19937 rng{20260105u};
  Scalar uniform(double lo, double hi) {
    std::uniform_real_distribution<double> u(lo, hi);
    return static_cast<Scalar>(u(rng));
  }
  Vec4<Scalar> uniform4(double lo, double hi) {
    return Vec4<Scalar>(uniform(lo, hi), uniform(lo, hi), uniform(lo, hi), uniform(lo, hi));
  }
};
TYPED_TEST_SUITE(MixerTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(MixerTest, PlusPresetEqualsDesignMatrixExactly) {
  using S = TypeParam;
  // Table 1 values, written here rather than read from the preset.
  const S rho = S(5.21e-9), kappa = S(4.75e-11), l = S(0.115);
  Mat4<S> expected;
  expected << rho, rho, rho, rho,       //
      S(0), -l * rho, S(0), l * rho,    //
      l * rho, S(0), -l * rho, S(0),    //
      -kappa, kappa, -kappa, kappa;
  const Mat4<S> m = quadftc::plus_mixer(quadftc::presets::paper_testbed<S>());
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) EXPECT_EQ(m(i, j), expected(i, j)) << "entry (" << i << ", " << j << ")";
  }
}

TYPED_TEST(MixerTest, PlusFrameGeometryAndSpinDirections) {
  using S = TypeParam;
  const auto r = quadftc::plus_frame<S>(S(0.2));
  // Rotor 1 front, 2 right, 3 rear, 4 left; 1 and 3 clockwise (-1), 2 and 4 counter-clockwise.
  const std::array<std::array<S, 3>, 4> expected{{{S(0.2), S(0), S(-1)},
                                                  {S(0), S(0.2), S(1)},
                                                  {S(-0.2), S(0), S(-1)},
                                                  {S(0), S(-0.2), S(1)}}};
  for (std::size_t s = 0; s < 4; ++s) {
    EXPECT_EQ(r[s].x_m, expected[s][0]);
    EXPECT_EQ(r[s].y_m, expected[s][1]);
    EXPECT_EQ(r[s].yaw_sign, expected[s][2]);
  }
}

TYPED_TEST(MixerTest, XFrameFromGeometry) {
  using S = TypeParam;
  const S rho = S(5.21e-9), kappa = S(4.75e-11), arm = S(0.115);
  const S a = arm / std::sqrt(S(2));
  // PX4 quad_x: 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW.
  // Position signs (x forward, y right) and spin written independently of the header.
  const std::array<int, 4> x_sign{+1, -1, +1, -1};
  const std::array<int, 4> y_sign{+1, -1, -1, +1};
  const std::array<int, 4> ccw{+1, +1, -1, -1};
  const auto placements = quadftc::x_frame<S>(arm);
  const Mat4<S> m = quadftc::mixer_matrix<S, 4>(placements, rho, kappa);
  const S tol = per_type<S>(1e-6, 1e-14);
  for (int s = 0; s < 4; ++s) {
    const auto su = static_cast<std::size_t>(s);
    EXPECT_NEAR(placements[su].x_m, S(x_sign[su]) * a, tol * arm);
    EXPECT_NEAR(placements[su].y_m, S(y_sign[su]) * a, tol * arm);
    // Distance from the centre is the arm length.
    EXPECT_NEAR(std::hypot(placements[su].x_m, placements[su].y_m), arm, tol * arm);
    EXPECT_EQ(m(0, s), rho);
    // Roll torque -y T: a rotor on the right (+y) pushes that side up and rolls left (< 0).
    EXPECT_NEAR(m(1, s), -S(y_sign[su]) * rho * a, tol * rho * a);
    // Pitch torque x T: a front rotor lifts the nose (> 0).
    EXPECT_NEAR(m(2, s), S(x_sign[su]) * rho * a, tol * rho * a);
    // Counter-clockwise rotor: drag yaws the body clockwise from above, +z in FRD.
    EXPECT_EQ(m(3, s), S(ccw[su]) * kappa);
  }
  // x_mixer(params) is the same matrix.
  auto v = quadftc::presets::paper_testbed<S>();
  EXPECT_TRUE(same(quadftc::x_mixer(v), m));
}

TYPED_TEST(MixerTest, HealthyFaultIsTheMixer) {
  using S = TypeParam;
  const Mat4<S> m = quadftc::plus_mixer(quadftc::presets::paper_testbed<S>());
  const Vec4<S> ones = Vec4<S>::Ones();
  EXPECT_TRUE(same(quadftc::faulted_effectiveness<S, 4>(m, ones, ones), m));
  const Mat4<S> mx = quadftc::x_mixer(quadftc::presets::paper_testbed<S>());
  EXPECT_TRUE(same(quadftc::faulted_effectiveness<S, 4>(mx, ones, ones), mx));
}

TYPED_TEST(MixerTest, FaultedWrenchEqualsSumOfRotorForcesAndTorques) {
  using S = TypeParam;
  const S rho = S(5.21e-9), kappa = S(4.75e-11), arm = S(0.115);
  const S tol = per_type<S>(1e-5, 1e-12);
  for (int frame = 0; frame < 2; ++frame) {
    const auto rotors = frame == 0 ? quadftc::plus_frame<S>(arm) : quadftc::x_frame<S>(arm);
    const Mat4<S> m = quadftc::mixer_matrix<S, 4>(rotors, rho, kappa);
    for (int trial = 0; trial < 50; ++trial) {
      const Vec4<S> alpha = this->uniform4(0.1, 1.0), beta = this->uniform4(0.1, 1.0);
      const Vec4<S> omega_sq = this->uniform4(0.0, 14000.0 * 14000.0);
      const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m, alpha, beta);
      const Vec4<S> w = quadftc::wrench<S, 4>(b, omega_sq);
      // Independent reference: force F_s = (0, 0, -alpha rho Omega^2) at r_s = (x, y, 0), FRD.
      Vec3<S> force = Vec3<S>::Zero(), torque = Vec3<S>::Zero();
      for (std::size_t s = 0; s < 4; ++s) {
        const auto i = static_cast<Eigen::Index>(s);
        const Vec3<S> r(rotors[s].x_m, rotors[s].y_m, S(0));
        const Vec3<S> f(S(0), S(0), -alpha(i) * rho * omega_sq(i));
        force += f;
        torque += r.cross(f);
        torque.z() += rotors[s].yaw_sign * beta(i) * kappa * omega_sq(i);
      }
      const S u_scale = S(4) * rho * S(14000.0 * 14000.0);
      EXPECT_NEAR(w(0), -force.z(), tol * u_scale);
      EXPECT_NEAR(w(1), torque.x(), tol * u_scale * arm);
      EXPECT_NEAR(w(2), torque.y(), tol * u_scale * arm);
      EXPECT_NEAR(w(3), torque.z(), tol * u_scale * kappa / rho);
      EXPECT_EQ(force.x(), S(0));
      EXPECT_EQ(force.y(), S(0));
    }
  }
}

TYPED_TEST(MixerTest, FaultScalesOnlyItsOwnEntries) {
  using S = TypeParam;
  const Mat4<S> m = quadftc::plus_mixer(quadftc::presets::paper_testbed<S>());
  const Vec4<S> alpha(S(0.8), S(1), S(1), S(1));
  const Vec4<S> beta(S(1), S(0.5), S(1), S(1));
  const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m, alpha, beta);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(b(i, 0), S(0.8) * m(i, 0));  // eq. (15): rho row and torques
  EXPECT_EQ(b(3, 0), m(3, 0));                                      // beta_1 = 1
  EXPECT_EQ(b(3, 1), S(0.5) * m(3, 1));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(b(i, 1), m(i, 1));
  EXPECT_TRUE(same(b.template rightCols<2>(), m.template rightCols<2>()));
  // Speed loss k = 0.9 on rotor 3: alpha = beta = k^2 gives the wrench of speed k Omega.
  const S k = S(0.9);
  const Vec4<S> k2(S(1), S(1), k * k, S(1));
  const Vec4<S> omega(S(11000), S(12000), S(13000), S(12500));
  const Vec4<S> slowed(omega(0), omega(1), k * omega(2), omega(3));
  const Vec4<S> w_fault = quadftc::wrench<S, 4>(quadftc::faulted_effectiveness<S, 4>(m, k2, k2),
                                                omega.cwiseProduct(omega));
  const Vec4<S> w_slow = quadftc::wrench<S, 4>(m, slowed.cwiseProduct(slowed));
  EXPECT_LE((w_fault - w_slow).cwiseAbs().maxCoeff(), per_type<S>(1e-5, 1e-13) * w_slow.cwiseAbs().maxCoeff());
}

TYPED_TEST(MixerTest, HexarotorFromGeometryIsBalancedAtEqualSpeeds) {
  using S = TypeParam;
  // Six rotors 60 deg apart, alternating spin: equal speeds give thrust and no torque.
  std::array<RotorPlacement<S>, 6> hex{};
  for (std::size_t s = 0; s < 6; ++s) {
    const S angle = S(s) * quadftc::Constants<S>::pi() / S(3);
    hex[s] = {S(0.25) * std::cos(angle), S(0.25) * std::sin(angle), s % 2 == 0 ? S(1) : S(-1)};
  }
  const S rho = S(1e-5), kappa = S(2e-7);
  const quadftc::Effectiveness<S, 6> m = quadftc::mixer_matrix<S, 6>(hex, rho, kappa);
  const quadftc::RotorVector<S, 6> speeds = quadftc::RotorVector<S, 6>::Constant(S(1e4));
  const Vec4<S> w = quadftc::wrench<S, 6>(m, speeds);
  EXPECT_NEAR(w(0), S(6) * rho * S(1e4), per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(w(1), S(0), per_type<S>(1e-7, 1e-15));
  EXPECT_NEAR(w(2), S(0), per_type<S>(1e-7, 1e-15));
  EXPECT_NEAR(w(3), S(0), per_type<S>(1e-9, 1e-17));
}

TYPED_TEST(MixerTest, NoHeap) {
  using S = TypeParam;
  const auto vehicle = quadftc::presets::paper_testbed<S>();
  const Vec4<S> alpha = this->uniform4(0.1, 1.0), beta = this->uniform4(0.1, 1.0);
  const Vec4<S> omega_sq = this->uniform4(0.0, 1e8);
  quadftc::test::NoHeap guard;
  const Mat4<S> m = quadftc::plus_mixer(vehicle);
  const Mat4<S> mx = quadftc::x_mixer(vehicle);
  const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m + mx, alpha, beta);
  const Vec4<S> w = quadftc::wrench<S, 4>(b, omega_sq);
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_TRUE(quadftc::all_finite(w));
}

}  // namespace
