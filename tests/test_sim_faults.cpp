// Tests of sim/faults.hpp: the schedules alpha_s(t), beta_s(t) against their definitions
// (step at t_af, linear ramp, speed loss k -> k^2, complete loss, intermittent on/off,
// piecewise-linear knots), with the expected values worked out by hand in the comments.

#include "quadftc/sim/faults.hpp"

#include "test_support.hpp"

namespace {

using quadftc::test::per_type;
using quadftc::sim::FaultSchedule;

template <typename Scalar>
class SimFaultsTest : public ::testing::Test {};
TYPED_TEST_SUITE(SimFaultsTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(SimFaultsTest, StepRampSpeedLossAndCompleteLoss) {
  using S = TypeParam;
  FaultSchedule<S, 4> f;
  f.rotor[0] = quadftc::sim::step_fault<S>(S(5), S(0.8), S(0.8));
  f.rotor[1] = quadftc::sim::ramp_fault<S>(S(4), S(2), S(0.7), S(0.85));
  f.rotor[2] = quadftc::sim::speed_loss<S>(S(6), S(0.8));
  f.rotor[3] = quadftc::sim::complete_loss<S>(S(7));
  EXPECT_EQ(f.first_fault_time(), S(4));
  // Before every onset: healthy.
  EXPECT_EQ(f.alpha(S(3.9)), (quadftc::RotorVector<S, 4>::Ones()));
  EXPECT_EQ(f.beta(S(3.9)), (quadftc::RotorVector<S, 4>::Ones()));
  // Step: 1 just before t_af, 0.8 from t_af on.
  EXPECT_EQ(f.alpha(S(4.999))(0), S(1));
  EXPECT_EQ(f.alpha(S(5))(0), S(0.8));
  // Ramp: halfway at t_af + 1 s, (1 + 0.7) / 2 and (1 + 0.85) / 2; final after 2 s.
  EXPECT_NEAR(f.alpha(S(5))(1), S(0.85), per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(f.beta(S(5))(1), S(0.925), per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(f.alpha(S(9))(1), S(0.7), per_type<S>(1e-6, 1e-14));
  // Speed loss to 80 %: 64 % of thrust and torque (eq. 12).
  EXPECT_NEAR(f.alpha(S(6))(2), S(0.64), per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(f.beta(S(6))(2), S(0.64), per_type<S>(1e-6, 1e-14));
  EXPECT_EQ(f.alpha(S(7))(3), S(0));
  EXPECT_EQ(f.beta(S(7))(3), S(0));
  // No fault at all.
  const FaultSchedule<S, 4> none{};
  EXPECT_FALSE(std::isfinite(none.first_fault_time()));
  EXPECT_EQ(none.alpha(S(1e6)), (quadftc::RotorVector<S, 4>::Ones()));
}

TYPED_TEST(SimFaultsTest, RampValueAtGivenTimes) {
  using S = TypeParam;
  // Ramp from t = 2 s over 4 s to alpha = 0.6, beta = 0.8: alpha(t) = 1 - 0.4 (t - 2) / 4.
  const auto f = quadftc::sim::ramp_fault<S>(S(2), S(4), S(0.6), S(0.8));
  EXPECT_EQ(f.alpha_at(S(1.999)), S(1));
  EXPECT_NEAR(f.alpha_at(S(3)), S(0.9), per_type<S>(1e-6, 1e-14));   // 1 - 0.4 / 4
  EXPECT_NEAR(f.beta_at(S(3)), S(0.95), per_type<S>(1e-6, 1e-14));   // 1 - 0.2 / 4
  EXPECT_NEAR(f.alpha_at(S(5)), S(0.7), per_type<S>(1e-6, 1e-14));   // 1 - 0.4 x 3 / 4
  EXPECT_NEAR(f.alpha_at(S(6)), S(0.6), per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(f.alpha_at(S(60)), S(0.6), per_type<S>(1e-6, 1e-14));
}

TYPED_TEST(SimFaultsTest, IntermittentSwitchesOnAndOff) {
  using S = TypeParam;
  // From t = 1 s: faulted for 0.5 s, healthy for 0.75 s, period 1.25 s.
  const auto f = quadftc::sim::intermittent_fault<S>(S(1), S(0.5), S(0.75), S(0.7), S(0.9));
  EXPECT_EQ(f.alpha_at(S(0.99)), S(1));
  EXPECT_EQ(f.alpha_at(S(1.0)), S(0.7));
  EXPECT_EQ(f.beta_at(S(1.2)), S(0.9));
  EXPECT_EQ(f.alpha_at(S(1.6)), S(1));    // healthy part of period 0
  EXPECT_EQ(f.alpha_at(S(2.2)), S(1));
  EXPECT_EQ(f.alpha_at(S(2.3)), S(0.7));  // period 1 starts at 2.25 s
  EXPECT_EQ(f.alpha_at(S(2.7)), S(0.7));
  EXPECT_EQ(f.alpha_at(S(2.8)), S(1));
  EXPECT_EQ(f.alpha_at(S(1.0) + S(10) * S(1.25) + S(0.25)), S(0.7));  // period 10, faulted part
  // A schedule with one: onset is its start.
  FaultSchedule<S, 4> sched;
  sched.rotor[2] = f;
  EXPECT_EQ(sched.first_fault_time(), S(1));
}

TYPED_TEST(SimFaultsTest, PiecewiseLinearInterpolatesBetweenKnots) {
  using S = TypeParam;
  using K = quadftc::sim::FaultKnot<S>;
  // Healthy until 1 s, down to (0.8, 0.9) at 2 s, held to 3 s, step to (0.5, 0.5) at 3 s,
  // back up to healthy at 5 s.
  const K knots[] = {K{S(1), S(1), S(1)},   K{S(2), S(0.8), S(0.9)}, K{S(3), S(0.8), S(0.9)},
                     K{S(3), S(0.5), S(0.5)}, K{S(5), S(1), S(1)}};
  const auto f = quadftc::sim::piecewise_fault<S>(knots, 5);
  EXPECT_EQ(f.start_s, S(1));
  EXPECT_EQ(f.alpha_at(S(0.5)), S(1));
  EXPECT_NEAR(f.alpha_at(S(1.5)), S(0.9), per_type<S>(1e-6, 1e-14));   // halfway 1 -> 0.8
  EXPECT_NEAR(f.beta_at(S(1.5)), S(0.95), per_type<S>(1e-6, 1e-14));   // halfway 1 -> 0.9
  EXPECT_NEAR(f.alpha_at(S(2.5)), S(0.8), per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(f.alpha_at(S(2.999)), S(0.8), per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(f.alpha_at(S(3)), S(0.5), per_type<S>(1e-6, 1e-14));     // the step
  EXPECT_NEAR(f.alpha_at(S(4.5)), S(0.875), per_type<S>(1e-6, 1e-14)); // 0.5 + 0.75 x 0.5
  EXPECT_EQ(f.alpha_at(S(9)), S(1));
  // More knots than the capacity: only the first kMaxFaultKnots are kept.
  K many[quadftc::sim::kMaxFaultKnots + 3];
  for (int i = 0; i < quadftc::sim::kMaxFaultKnots + 3; ++i) many[i] = K{S(i), S(0.5), S(0.5)};
  EXPECT_EQ(quadftc::sim::piecewise_fault<S>(many, quadftc::sim::kMaxFaultKnots + 3).knot_count,
            quadftc::sim::kMaxFaultKnots);
}

}  // namespace
