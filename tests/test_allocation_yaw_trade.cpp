// Tests of "yaw traded for thrust" in allocation.hpp (docs/allocation.md): with thrust
// ranked above yaw, a collective that the zero-yaw-torque direction cannot reach is held by
// giving up yaw torque. Hand solutions on the unit vehicle (rho = 1, l = 1, kappa = 0.5,
// range [0, 10]) with rotor 1 at alpha_1 = beta_1 = 0.5, and the paper testbed with rotor 1
// at 0.7 (the zero-yaw ceiling 4 x 0.7 x rho x Omega_max^2 < m g).
//
// Unit vehicle, rotor 1 at 0.5, zero roll/pitch torque: T_1 = T_3 gives Omega_1 = 2 Omega_3,
// T_2 = T_4 gives Omega_2 = Omega_4 = b, so U = 2 Omega_3 + 2 b and
// tau_psi = 0.5 (-0.5 Omega_1 + b - Omega_3 + b) = b - Omega_3.
// Zero yaw: b = Omega_3, Omega_1 = 2 Omega_3 <= 10, so U <= 20 (Omega = (10, 5, 5, 5)).
// Yaw free: Omega_3 <= 5 and b <= 10, so U <= 30 (Omega = (10, 10, 5, 10), tau_psi = 5).

#include <array>

#include "quadftc/allocation.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::AllocatorParams;
using quadftc::AxisPriority;
using quadftc::Mat4;
using quadftc::Status;
using quadftc::Vec4;
using quadftc::test::per_type;

template <typename Scalar>
class YawTradeTest : public ::testing::Test {
 protected:
  static Mat4<Scalar> unit_mixer() {
    return quadftc::mixer_matrix<Scalar, 4>(quadftc::plus_frame<Scalar>(Scalar(1)), Scalar(1), Scalar(0.5));
  }
  static Vec4<Scalar> rotor1(Scalar k) { return Vec4<Scalar>(k, Scalar(1), Scalar(1), Scalar(1)); }
  static Mat4<Scalar> unit_faulted() {
    return quadftc::faulted_effectiveness<Scalar, 4>(unit_mixer(), rotor1(Scalar(0.5)), rotor1(Scalar(0.5)));
  }
  // Yaw traded for thrust on (AllocatorParams::trade_yaw_for_thrust): the expectations of
  // the thrust-over-yaw cases below are the traded ones.
  static quadftc::Allocator<Scalar> unit_allocator(AxisPriority p) {
    AllocatorParams<Scalar> params{Scalar(0), Scalar(10), p};
    params.trade_yaw_for_thrust = true;
    return quadftc::Allocator<Scalar>(params);
  }
  /// Both entry points: B given, and the fault factors with M^-1 (rank-one solve).
  static std::array<quadftc::Allocation<Scalar>, 2> both(AxisPriority p, const Vec4<Scalar>& w) {
    const auto alloc = unit_allocator(p);
    const quadftc::MixerInverse<Scalar> inv(unit_mixer());
    return {alloc.allocate(unit_faulted(), w),
            alloc.allocate(unit_faulted(), inv, rotor1(Scalar(0.5)), rotor1(Scalar(0.5)), w)};
  }
};
TYPED_TEST_SUITE(YawTradeTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

template <typename Scalar>
void expect_vec_near(const Vec4<Scalar>& a, const Vec4<Scalar>& b, Scalar tol) {
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a(i), b(i), tol) << "component " << i;
}

TYPED_TEST(YawTradeTest, ThrustAboveZeroYawCeilingIsHeldByTheSmallestYawTorque) {
  using S = TypeParam;
  const S tol = per_type<S>(2e-5, 1e-11);
  // U = 24 > 20: Omega_3 + b = 12 with Omega_3 <= 5 and b <= 10, tau_psi = 12 - 2 Omega_3 in
  // [2, 8]; the smallest is 2: Omega = (10, 7, 5, 7).
  for (const AxisPriority p : {AxisPriority::roll_pitch_thrust_yaw, AxisPriority::thrust_roll_pitch_yaw}) {
    for (const auto& a : this->both(p, Vec4<S>(S(24), S(0), S(0), S(0)))) {
      expect_vec_near<S>(a.omega_sq, Vec4<S>(S(10), S(7), S(5), S(7)), tol);
      expect_vec_near<S>(a.unallocated, Vec4<S>(S(0), S(0), S(0), S(-2)), tol);
      EXPECT_EQ(a.status, Status::yaw_reduced | Status::rotor_saturated);
      EXPECT_EQ(a.saturated, 0b0001u);
    }
  }
  // Yaw ranked above thrust: yaw 0 kept, U = 20.
  for (const auto& a : this->both(AxisPriority::roll_pitch_yaw_thrust, Vec4<S>(S(24), S(0), S(0), S(0)))) {
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(10), S(5), S(5), S(5)), tol);
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(4), S(0), S(0), S(0)), tol);
    EXPECT_EQ(a.status, Status::thrust_reduced | Status::rotor_saturated);
  }
}

TYPED_TEST(YawTradeTest, YawDemandOutsideTheThrustKeepingIntervalGetsItsNearestEnd) {
  using S = TypeParam;
  const S tol = per_type<S>(2e-5, 1e-11);
  // tau_psi = -1 is outside [2, 8]: the nearest end, 2.
  for (const auto& a : this->both(AxisPriority::roll_pitch_thrust_yaw, Vec4<S>(S(24), S(0), S(0), S(-1)))) {
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(10), S(7), S(5), S(7)), tol);
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(0), S(0), S(0), S(-3)), tol);
    EXPECT_EQ(a.status, Status::yaw_reduced | Status::rotor_saturated);
  }
  // tau_psi = 3 is inside: the exact solution Omega_3 = 4.5, Omega_1 = 9, b = 7.5 fits.
  for (const auto& a : this->both(AxisPriority::roll_pitch_thrust_yaw, Vec4<S>(S(24), S(0), S(0), S(3)))) {
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(9), S(7.5), S(4.5), S(7.5)), tol);
    EXPECT_EQ(a.status, Status::ok);
  }
}

TYPED_TEST(YawTradeTest, SuspendedTradeKeepsTheZeroYawCeilingForThatCallOnly) {
  using S = TypeParam;
  const S tol = per_type<S>(2e-5, 1e-11);
  const auto alloc = this->unit_allocator(AxisPriority::roll_pitch_thrust_yaw);
  const quadftc::MixerInverse<S> inv(this->unit_mixer());
  const Vec4<S> k = this->rotor1(S(0.5));
  const Vec4<S> w(S(24), S(0), S(0), S(0));
  // Suspended: the zero-yaw fit, U = 20 at Omega = (10, 5, 5, 5), as with the trade off.
  for (const auto& a : {alloc.allocate(this->unit_faulted(), w, quadftc::YawTrade::suspended),
                        alloc.allocate(this->unit_faulted(), inv, k, k, w, quadftc::YawTrade::suspended)}) {
    expect_vec_near<S>(a.omega_sq, Vec4<S>(S(10), S(5), S(5), S(5)), tol);
    expect_vec_near<S>(a.unallocated, Vec4<S>(S(4), S(0), S(0), S(0)), tol);
    EXPECT_EQ(a.status, Status::thrust_reduced | Status::rotor_saturated);
  }
  // The next call as configured trades again: (10, 7, 5, 7), tau_psi = 2.
  const auto traded = alloc.allocate(this->unit_faulted(), w);
  expect_vec_near<S>(traded.omega_sq, Vec4<S>(S(10), S(7), S(5), S(7)), tol);
  EXPECT_EQ(traded.status, Status::yaw_reduced | Status::rotor_saturated);
  // With the trade off in the parameters, as_configured does not trade either.
  AllocatorParams<S> off{S(0), S(10), AxisPriority::roll_pitch_thrust_yaw};
  off.trade_yaw_for_thrust = false;
  const auto a = quadftc::Allocator<S>(off).allocate(this->unit_faulted(), w);
  expect_vec_near<S>(a.omega_sq, Vec4<S>(S(10), S(5), S(5), S(5)), tol);
}

TEST(YawTradeDefaults, TheTradeIsOnByDefault) {
  EXPECT_TRUE(AllocatorParams<float>{}.trade_yaw_for_thrust);
  EXPECT_TRUE(AllocatorParams<double>{}.trade_yaw_for_thrust);
}

TYPED_TEST(YawTradeTest, ThrustBeyondEveryYawTorqueStopsAtTheYawFreeCeiling) {
  using S = TypeParam;
  const S tol = per_type<S>(2e-5, 1e-11);
  // U = 34 > 30: U = 30 at Omega = (10, 10, 5, 10), tau_psi = 5.
  for (const AxisPriority p : {AxisPriority::roll_pitch_thrust_yaw, AxisPriority::thrust_roll_pitch_yaw}) {
    for (const auto& a : this->both(p, Vec4<S>(S(34), S(0), S(0), S(0)))) {
      expect_vec_near<S>(a.omega_sq, Vec4<S>(S(10), S(10), S(5), S(10)), tol);
      expect_vec_near<S>(a.unallocated, Vec4<S>(S(4), S(0), S(0), S(-5)), tol);
      EXPECT_EQ(a.status, Status::thrust_reduced | Status::yaw_reduced | Status::rotor_saturated);
      EXPECT_EQ(a.saturated, 0b1011u);
    }
  }
}

TYPED_TEST(YawTradeTest, PaperTestbedHoversWithRotorOneAtSevenTenths) {
  using S = TypeParam;
  const auto v = quadftc::presets::paper_testbed<S>();
  const Mat4<S> m = quadftc::plus_mixer(v);
  const Vec4<S> k = this->rotor1(S(0.7));
  const Mat4<S> b = quadftc::faulted_effectiveness<S, 4>(m, k, k);
  const quadftc::MixerInverse<S> inv(m);
  const S hi = v.rotor_speed_max * v.rotor_speed_max;
  const S weight = v.mass_kg * v.gravity_mps2;
  // Zero-yaw ceiling: Omega = (Omega_3 / 0.7, Omega_3, Omega_3, Omega_3), Omega_1 <= hi,
  // U = rho (0.7 hi + 3 x 0.7 hi) = 4 x 0.7 x rho x hi, below m g on the paper testbed.
  const S ceiling = S(4) * S(0.7) * v.thrust_coeff * hi;
  ASSERT_LT(ceiling, weight);
  const Vec4<S> hover(weight, S(0), S(0), S(0));
  const S force_tol = per_type<S>(1e-4, 1e-10) * weight;
  AllocatorParams<S> keep_params = quadftc::allocator_params(v, AxisPriority::roll_pitch_thrust_yaw);
  keep_params.trade_yaw_for_thrust = true;
  const quadftc::Allocator<S> keep(keep_params);
  for (const auto& a : {keep.allocate(b, hover), keep.allocate(b, inv, k, k, hover)}) {
    const Vec4<S> achieved = b * a.omega_sq;
    EXPECT_NEAR(achieved(0), weight, force_tol);  // thrust kept
    EXPECT_NEAR(achieved(1), S(0), force_tol * v.arm_length_m);
    EXPECT_NEAR(achieved(2), S(0), force_tol * v.arm_length_m);
    EXPECT_GT(std::abs(achieved(3)), S(0));  // paid for with yaw torque
    EXPECT_EQ(a.status, Status::yaw_reduced | Status::rotor_saturated);
  }
  const quadftc::Allocator<S> yaw_first(quadftc::allocator_params(v, AxisPriority::roll_pitch_yaw_thrust));
  const auto a = yaw_first.allocate(b, hover);
  EXPECT_NEAR((b * a.omega_sq)(0), ceiling, force_tol);  // the zero-yaw ceiling
  EXPECT_EQ(a.status, Status::thrust_reduced | Status::rotor_saturated);
}

}  // namespace
