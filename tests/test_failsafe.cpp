// Tests of failsafe.hpp: each IMU fault detected (failed transfer, dead bus 0xFFFF and
// 0x0000, stuck words, temperature out of range and non-finite, missed data-ready,
// identity check), the hold -> escalation -> disarm ladder at the configured counts, the
// recovery after good samples, and rejected configurations. Counts are from the default
// policy: hold 3, land after that, disarm after 4000, stuck at 50, recover after 1000.

#include "quadftc/failsafe.hpp"

#include <cstdint>
#include <limits>

#include "test_support.hpp"

namespace {

using quadftc::FailsafeAction;
using quadftc::FailsafeConfig;
using quadftc::FailsafeConfigError;
using quadftc::ImuFailsafe;
using quadftc::ImuFault;
using quadftc::Status;

template <typename Scalar>
class FailsafeTest : public ::testing::Test {
 protected:
  using Words = typename ImuFailsafe<Scalar>::RawWords;
  ImuFailsafe<Scalar> f{};
  std::uint16_t counter = 0;
  // A live sample: accel z near 2048 LSB (1 g at +-16 g), noise in the other words.
  Words live() {
    ++counter;
    return Words{static_cast<std::uint16_t>(counter & 7u), static_cast<std::uint16_t>(3u + (counter & 3u)), 2048u,
                 1200u, static_cast<std::uint16_t>(counter * 7u), 0xFFFEu, 1u};
  }
  quadftc::FailsafeVerdict good() { return f.sample(live(), Scalar(30), true); }
};
TYPED_TEST_SUITE(FailsafeTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(FailsafeTest, LiveSamplesAreClean) {
  EXPECT_EQ(quadftc::validate(FailsafeConfig<TypeParam>{}), FailsafeConfigError::none);
  EXPECT_EQ(this->f.status(), Status::ok);
  for (int i = 0; i < 2000; ++i) {
    const auto v = this->good();
    ASSERT_EQ(v.action, FailsafeAction::none);
    ASSERT_EQ(v.faults, ImuFault::none);
  }
}

TYPED_TEST(FailsafeTest, EachSampleFaultIsDetected) {
  using S = TypeParam;
  using W = typename ImuFailsafe<S>::RawWords;
  W ones;
  ones.fill(0xFFFFu);
  W zeros{};
  EXPECT_EQ(this->f.sample(this->live(), S(30), false).faults, ImuFault::transfer);
  EXPECT_TRUE(has(this->f.sample(ones, S(30), true).faults, ImuFault::dead_bus));
  EXPECT_TRUE(has(this->f.sample(zeros, S(30), true).faults, ImuFault::dead_bus));
  EXPECT_EQ(this->f.sample(this->live(), S(150), true).faults, ImuFault::out_of_range);
  EXPECT_EQ(this->f.sample(this->live(), S(-50), true).faults, ImuFault::out_of_range);
  EXPECT_EQ(this->f.sample(this->live(), std::numeric_limits<S>::quiet_NaN(), true).faults, ImuFault::non_finite);
  EXPECT_EQ(this->f.missed_deadline().faults, ImuFault::data_ready_timeout);
  EXPECT_EQ(this->f.identity_check(false).faults, ImuFault::identity);
}

TYPED_TEST(FailsafeTest, StuckAfterFiftyIdenticalSamples) {
  using S = TypeParam;
  const auto w = this->live();
  // Samples 1..49 identical: not yet stuck; the 50th identical one is.
  for (int i = 1; i < 50; ++i) ASSERT_EQ(this->f.sample(w, S(30), true).faults, ImuFault::none) << i;
  EXPECT_EQ(this->f.sample(w, S(30), true).faults, ImuFault::stuck);
  // One changed word ends it.
  EXPECT_EQ(this->good().faults, ImuFault::none);
}

TYPED_TEST(FailsafeTest, HoldThenLandThenDisarm) {
  // Bad samples 1-3: hold; 4-4000: land (the escalation); 4001 on: disarm.
  for (int i = 1; i <= 3; ++i) {
    const auto v = this->f.sample(this->live(), TypeParam(30), false);
    EXPECT_EQ(v.action, FailsafeAction::hold) << i;
    EXPECT_EQ(v.bad_in_row, i);
  }
  for (int i = 4; i <= 4000; ++i) {
    ASSERT_EQ(this->f.missed_deadline().action, FailsafeAction::land) << i;
  }
  EXPECT_EQ(this->f.missed_deadline().action, FailsafeAction::disarm);
}

TYPED_TEST(FailsafeTest, ShortGlitchRecoversAtOnce) {
  for (int i = 0; i < 3; ++i) static_cast<void>(this->f.missed_deadline());
  EXPECT_EQ(this->f.current(), FailsafeAction::hold);
  EXPECT_EQ(this->good().action, FailsafeAction::none);
}

TYPED_TEST(FailsafeTest, EscalationLatchesUntilRecoverSamples) {
  for (int i = 0; i < 4; ++i) static_cast<void>(this->f.missed_deadline());
  ASSERT_EQ(this->f.current(), FailsafeAction::land);
  for (int i = 1; i < 1000; ++i) ASSERT_EQ(this->good().action, FailsafeAction::land) << i;
  EXPECT_EQ(this->good().action, FailsafeAction::none);  // the 1000th good sample in a row
  // A bad sample inside the recovery restarts the count.
  for (int i = 0; i < 4; ++i) static_cast<void>(this->f.missed_deadline());
  for (int i = 0; i < 500; ++i) static_cast<void>(this->good());
  static_cast<void>(this->f.missed_deadline());
  for (int i = 0; i < 999; ++i) static_cast<void>(this->good());
  EXPECT_EQ(this->f.current(), FailsafeAction::land);
  EXPECT_EQ(this->good().action, FailsafeAction::none);
}

TYPED_TEST(FailsafeTest, IdentityFailureEscalatesWithoutHold) {
  EXPECT_EQ(this->f.identity_check(true).action, FailsafeAction::none);
  EXPECT_EQ(this->f.identity_check(false).action, FailsafeAction::land);
}

TYPED_TEST(FailsafeTest, DisarmEscalationIsConfigurable) {
  FailsafeConfig<TypeParam> c{};
  c.escalation = FailsafeAction::disarm;
  c.hold_max_samples = 0;
  ImuFailsafe<TypeParam> m(c);
  EXPECT_EQ(m.missed_deadline().action, FailsafeAction::disarm);  // first bad sample
}

TYPED_TEST(FailsafeTest, RejectedConfigurationsDisarm) {
  using S = TypeParam;
  const FailsafeConfig<S> base{};
  FailsafeConfig<S> c = base;
  c.escalation = FailsafeAction::hold;
  EXPECT_EQ(quadftc::validate(c), FailsafeConfigError::escalation);
  c = base, c.disarm_after_samples = 3;  // not above the hold count
  EXPECT_EQ(quadftc::validate(c), FailsafeConfigError::disarm_after_samples);
  c = base, c.stuck_samples = 1;
  EXPECT_EQ(quadftc::validate(c), FailsafeConfigError::stuck_samples);
  c = base, c.recover_samples = 0;
  EXPECT_EQ(quadftc::validate(c), FailsafeConfigError::recover_samples);
  c = base, c.temperature_min_c = S(90), c.temperature_max_c = S(80);
  EXPECT_EQ(quadftc::validate(c), FailsafeConfigError::temperature_range);
  c = base, c.temperature_max_c = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(quadftc::validate(c), FailsafeConfigError::temperature_range);
  const ImuFailsafe<S> m(c);
  EXPECT_EQ(m.status(), Status::bad_params);
  EXPECT_EQ(m.current(), FailsafeAction::disarm);
}

}  // namespace
