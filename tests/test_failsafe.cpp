// Tests of failsafe.hpp: each IMU fault detected (failed transfer, dead bus 0xFFFF and
// 0x0000, stuck words, temperature out of range and non-finite, missed data-ready,
// identity check), the hold -> escalation -> disarm ladder at the configured counts, the
// recovery after good samples, rejected configurations, and the chain failsafe -> arming ->
// DShot words for a sensor that dies while armed. Counts are from the default
// policy: hold 3, land after that, disarm after 4000, stuck at 50, recover after 1000.

#include "quadftc/failsafe.hpp"

#include <array>
#include <cstdint>
#include <limits>
#include <utility>

#include "quadftc/arming.hpp"
#include "quadftc/esc_protocol.hpp"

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

// The three output-side headers as a firmware chains them (firmware/stm32f722/main.cpp):
// failsafe verdict -> arming machine -> DShot words. Armed at 6989.5 rpm (throttle 1046,
// frame 0x82C6, test_esc_protocol.cpp), the sensor dies (every word 0xFFFF): three held
// updates with the same frame, then a 3 s landing from the last good speed down to idle,
// then the zero frame; the recovered sensor needs 1000 good samples and a new request.

namespace {

TEST(FailsafeChain, DeadBusWhileArmedHoldsLandsThenStops) {
  using quadftc::ArmState;
  quadftc::ImuFailsafe<float> fs{};
  quadftc::ArmingStateMachine<float> arm{};
  const quadftc::DshotEsc<float> esc(
      quadftc::esc_presets::dshot<float>(quadftc::EscProtocol::dshot600, 108e6f, 14000.0f));
  const std::array<float, 4> last_good{6989.5f, 6989.5f, 6989.5f, 6989.5f};
  quadftc::ImuFailsafe<float>::RawWords live{};
  quadftc::ImuFailsafe<float>::RawWords dead;
  dead.fill(0xFFFFu);
  std::uint16_t n = 0;
  quadftc::ArmingInputs<float> in{};
  in.dt_s = 0.001f;
  auto update = [&](bool sensor_alive) {
    ++n;
    live[0] = n;  // a live sample changes every time
    live[2] = 2048u;
    const quadftc::FailsafeVerdict v = fs.sample(sensor_alive ? live : dead, 30.0f, true);
    in.failsafe = v.action;
    const quadftc::ArmingOutput<float> o = arm.update(in);
    return std::make_pair(o, quadftc::esc_words(esc, o, last_good, 0.0f));
  };
  for (int i = 0; i < 3010; ++i) static_cast<void>(update(true));  // ESC hold
  in.arm_request = true;
  for (int i = 0; i < 1100; ++i) static_cast<void>(update(true));  // ramp, then armed
  auto r = update(true);
  ASSERT_EQ(r.first.state, ArmState::armed);
  EXPECT_EQ(r.second[0], 0x82C6u);

  for (int i = 1; i <= 3; ++i) {  // hold: the same frame
    r = update(false);
    EXPECT_EQ(r.first.state, ArmState::armed) << i;
    EXPECT_EQ(r.second[0], 0x82C6u) << i;
  }
  r = update(false);  // fourth bad sample: landing starts at scale 1
  EXPECT_EQ(r.first.state, ArmState::landing);
  EXPECT_EQ(r.second[0], 0x82C6u);
  for (int i = 0; i < 1500; ++i) r = update(false);
  // 1.5 s into the 3 s landing: 0.5 x 6989.5 rpm -> 48 + 1999 x 3494.75 / 14000 = 547.0.
  const unsigned throttle = r.second[1] >> 5u;
  EXPECT_GE(throttle, 546u);
  EXPECT_LE(throttle, 548u);
  for (int i = 0; i < 1510; ++i) r = update(false);
  EXPECT_EQ(r.first.state, ArmState::disarmed);
  for (std::uint32_t w : r.second) EXPECT_EQ(w, 0u);

  // Sensor back: the escalation clears after 1000 good samples; arming needs a new edge.
  in.arm_request = false;
  for (int i = 0; i < 998; ++i) r = update(true);
  in.arm_request = true;
  r = update(true);  // the 999th good sample: still latched
  EXPECT_EQ(r.first.refusal, quadftc::ArmRefusal::failsafe);
  in.arm_request = false;
  r = update(true);  // the 1000th clears it
  EXPECT_EQ(fs.current(), quadftc::FailsafeAction::none);
  in.arm_request = true;
  r = update(true);
  EXPECT_EQ(r.first.state, ArmState::ramp);
}

}  // namespace
