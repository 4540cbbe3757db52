// Tests of arming.hpp: every transition (esc_hold -> disarmed -> ramp -> armed -> landing ->
// disarmed, and each disarm cause), every refusal, the ramp and landing scale against
// hand-computed times, the rejected configurations and the dt guard. Expected values are
// worked out by hand in the comments from the default configuration (hold 3 s, ramp 1 s,
// land 3 s, arm tilt 10 deg, crash tilt 60 deg for 0.1 s).

#include "quadftc/arming.hpp"

#include <cmath>
#include <limits>

#include "test_support.hpp"

namespace {

using quadftc::ArmingConfig;
using quadftc::ArmingConfigError;
using quadftc::ArmingInputs;
using quadftc::ArmingOutput;
using quadftc::ArmingStateMachine;
using quadftc::ArmRefusal;
using quadftc::ArmState;
using quadftc::DisarmCause;
using quadftc::FailsafeAction;
using quadftc::Status;

template <typename Scalar>
class ArmingTest : public ::testing::Test {
 protected:
  ArmingStateMachine<Scalar> m{};
  ArmingInputs<Scalar> in{};
  static constexpr Scalar dt = Scalar(0.001);

  ArmingTest() { in.dt_s = dt; }

  ArmingOutput<Scalar> run(int steps) {
    ArmingOutput<Scalar> o{};
    for (int i = 0; i < steps; ++i) o = m.update(in);
    return o;
  }
  // Past the 3 s hold (3000 steps of 1 ms, plus margin for float sums).
  void finish_hold() {
    in.arm_request = false;
    const ArmingOutput<Scalar> o = run(3010);
    ASSERT_EQ(o.state, ArmState::disarmed);
  }
  ArmingOutput<Scalar> request_arm() {
    in.arm_request = false;
    static_cast<void>(m.update(in));
    in.arm_request = true;
    return m.update(in);
  }
};
TYPED_TEST_SUITE(ArmingTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(ArmingTest, DefaultConfigurationIsValid) {
  EXPECT_EQ(quadftc::validate(ArmingConfig<TypeParam>{}), ArmingConfigError::none);
  EXPECT_EQ(this->m.status(), Status::ok);
  EXPECT_EQ(this->m.state(), ArmState::esc_hold);
}

TYPED_TEST(ArmingTest, EscHoldKeepsZeroForThreeSecondsAndRefusesArming) {
  // 2.9 s into the hold: still esc_hold, motors off, scale 0.
  ArmingOutput<TypeParam> o = this->run(2900);
  EXPECT_EQ(o.state, ArmState::esc_hold);
  EXPECT_FALSE(o.motors_on);
  EXPECT_EQ(o.collective_scale, TypeParam(0));
  this->in.arm_request = true;
  o = this->m.update(this->in);
  EXPECT_EQ(o.refusal, ArmRefusal::esc_hold);
  EXPECT_FALSE(o.motors_on);
  // 3.01 s: disarmed; the request held through the end of the hold does not arm.
  o = this->run(110);
  EXPECT_EQ(o.state, ArmState::disarmed);
  EXPECT_EQ(o.refusal, ArmRefusal::request_not_released);
  EXPECT_FALSE(o.motors_on);
}

TYPED_TEST(ArmingTest, RequestOnAtPowerUpMustBeReleased) {
  this->in.arm_request = true;
  ArmingOutput<TypeParam> o = this->run(3010);
  EXPECT_EQ(o.state, ArmState::disarmed);
  EXPECT_EQ(o.refusal, ArmRefusal::request_not_released);
  o = this->request_arm();  // release, then request: arms
  EXPECT_EQ(o.state, ArmState::ramp);
  EXPECT_TRUE(o.armed_now);
}

TYPED_TEST(ArmingTest, CleanRequestArmsThenRampsOverOneSecond) {
  using S = TypeParam;
  this->finish_hold();
  ArmingOutput<S> o = this->request_arm();
  EXPECT_EQ(o.state, ArmState::ramp);
  EXPECT_TRUE(o.motors_on);
  EXPECT_TRUE(o.armed_now);
  EXPECT_EQ(o.refusal, ArmRefusal::none);
  EXPECT_EQ(o.collective_scale, S(0));
  // 250 steps of 1 ms: scale 0.25 (ramp 1 s).
  o = this->run(250);
  EXPECT_FALSE(o.armed_now);
  EXPECT_NEAR(o.collective_scale, S(0.25), quadftc::test::per_type<S>(1e-4, 1e-12));
  o = this->run(500);
  EXPECT_NEAR(o.collective_scale, S(0.75), quadftc::test::per_type<S>(1e-4, 1e-12));
  EXPECT_EQ(o.state, ArmState::ramp);
  o = this->run(260);  // 1.01 s
  EXPECT_EQ(o.state, ArmState::armed);
  EXPECT_EQ(o.collective_scale, S(1));
  // Keeping the switch on stays armed.
  o = this->run(1000);
  EXPECT_EQ(o.state, ArmState::armed);
  EXPECT_EQ(o.collective_scale, S(1));
}

TYPED_TEST(ArmingTest, ScaledSpeedRunsFromIdleToCommand) {
  using S = TypeParam;
  EXPECT_EQ(quadftc::scaled_speed(S(9000), S(1000), S(0)), S(1000));
  EXPECT_EQ(quadftc::scaled_speed(S(9000), S(1000), S(1)), S(9000));
  EXPECT_EQ(quadftc::scaled_speed(S(9000), S(1000), S(0.5)), S(5000));  // 1000 + 0.5 * 8000
}

TYPED_TEST(ArmingTest, RefusesWhenDisarmRequested) {
  this->finish_hold();
  this->in.disarm_request = true;
  const auto o = this->request_arm();
  EXPECT_EQ(o.refusal, ArmRefusal::disarm_requested);
  EXPECT_EQ(o.state, ArmState::disarmed);
  EXPECT_FALSE(o.motors_on);
}

TYPED_TEST(ArmingTest, RefusesWhenLoopConfigurationIsBad) {
  this->finish_hold();
  this->in.loop_config = Status::bad_params;
  const auto o = this->request_arm();
  EXPECT_EQ(o.refusal, ArmRefusal::loop_config);
  EXPECT_FALSE(o.motors_on);
}

TYPED_TEST(ArmingTest, RefusesOnBlockingStepStatusOnly) {
  this->finish_hold();
  for (Status s : {Status::gyro_rejected, Status::accel_rejected, Status::gyro_saturated, Status::bad_dt,
                   Status::bad_state, Status::bad_params, Status::bad_command}) {
    this->in.step_status = s;
    const auto o = this->request_arm();
    EXPECT_EQ(o.refusal, ArmRefusal::step_status) << quadftc::bits(s);
    EXPECT_FALSE(o.motors_on);
  }
  // A saturated rotor on the ground (the law winding up) does not block arming.
  this->in.step_status = Status::rotor_saturated | Status::output_clamped;
  const auto o = this->request_arm();
  EXPECT_EQ(o.state, ArmState::ramp);
}

TYPED_TEST(ArmingTest, RefusesDuringAnyFailsafe) {
  this->finish_hold();
  for (FailsafeAction a : {FailsafeAction::hold, FailsafeAction::land, FailsafeAction::disarm}) {
    this->in.failsafe = a;
    const auto o = this->request_arm();
    EXPECT_EQ(o.refusal, ArmRefusal::failsafe);
    EXPECT_FALSE(o.motors_on);
  }
}

TYPED_TEST(ArmingTest, RefusesWhenNotLevel) {
  using S = TypeParam;
  this->finish_hold();
  // 11 deg: cos = 0.98163 < cos(10 deg) = 0.98481.
  this->in.tilt_cos = std::cos(S(11) * S(3.14159265358979) / S(180));
  auto o = this->request_arm();
  EXPECT_EQ(o.refusal, ArmRefusal::not_level);
  this->in.tilt_cos = std::numeric_limits<S>::quiet_NaN();
  o = this->request_arm();
  EXPECT_EQ(o.refusal, ArmRefusal::not_level);
  // 9 deg arms.
  this->in.tilt_cos = std::cos(S(9) * S(3.14159265358979) / S(180));
  o = this->request_arm();
  EXPECT_EQ(o.state, ArmState::ramp);
}

TYPED_TEST(ArmingTest, RefusalIsReportedWhileHeldAndClearedOnRelease) {
  this->finish_hold();
  this->in.loop_config = Status::bad_params;
  auto o = this->request_arm();
  EXPECT_EQ(o.refusal, ArmRefusal::loop_config);
  // The cause goes away but the request is still the old one: no arming, same reason.
  this->in.loop_config = Status::ok;
  o = this->run(10);
  EXPECT_EQ(o.refusal, ArmRefusal::loop_config);
  EXPECT_EQ(o.state, ArmState::disarmed);
  this->in.arm_request = false;
  o = this->m.update(this->in);
  EXPECT_EQ(o.refusal, ArmRefusal::none);
  o = this->request_arm();
  EXPECT_EQ(o.state, ArmState::ramp);
}

TYPED_TEST(ArmingTest, DisarmOnRequestFromRampAndArmed) {
  this->finish_hold();
  static_cast<void>(this->request_arm());
  this->in.disarm_request = true;
  auto o = this->m.update(this->in);  // from ramp
  EXPECT_EQ(o.disarm, DisarmCause::request);
  EXPECT_EQ(o.state, ArmState::disarmed);
  EXPECT_FALSE(o.motors_on);
  EXPECT_EQ(o.collective_scale, TypeParam(0));
  this->in.disarm_request = false;
  static_cast<void>(this->request_arm());
  o = this->run(1100);
  ASSERT_EQ(o.state, ArmState::armed);
  this->in.disarm_request = true;
  o = this->m.update(this->in);
  EXPECT_EQ(o.disarm, DisarmCause::request);
  EXPECT_FALSE(o.motors_on);
  // The arm switch still on after a disarm does not re-arm.
  this->in.disarm_request = false;
  o = this->run(100);
  EXPECT_EQ(o.state, ArmState::disarmed);
  EXPECT_EQ(o.refusal, ArmRefusal::request_not_released);
}

TYPED_TEST(ArmingTest, CrashTiltDisarmsAfterItsTime) {
  using S = TypeParam;
  this->finish_hold();
  static_cast<void>(this->request_arm());
  ArmingOutput<S> o = this->run(1100);
  ASSERT_EQ(o.state, ArmState::armed);
  // 45 deg (below the 60 deg crash limit): flies on.
  this->in.tilt_cos = std::cos(S(0.785398));
  o = this->run(500);
  EXPECT_EQ(o.state, ArmState::armed);
  // 70 deg for 90 ms: still armed; a level sample resets the crash timer.
  this->in.tilt_cos = std::cos(S(1.22173));
  o = this->run(90);
  EXPECT_EQ(o.state, ArmState::armed);
  this->in.tilt_cos = S(1);
  static_cast<void>(this->m.update(this->in));
  this->in.tilt_cos = std::cos(S(1.22173));
  o = this->run(90);
  EXPECT_EQ(o.state, ArmState::armed);
  // 70 deg for 110 ms in a row: disarmed by the crash limit (0.1 s).
  o = this->run(20);
  EXPECT_EQ(o.state, ArmState::disarmed);
  EXPECT_FALSE(o.motors_on);
}

TYPED_TEST(ArmingTest, CrashCauseIsReportedOnTheDisarmingUpdate) {
  using S = TypeParam;
  this->finish_hold();
  static_cast<void>(this->request_arm());
  this->in.tilt_cos = S(-1);  // inverted
  ArmingOutput<S> o{};
  int steps = 0;
  do {
    o = this->m.update(this->in);
    ++steps;
  } while (o.state != ArmState::disarmed && steps < 1000);
  EXPECT_EQ(o.disarm, DisarmCause::crash_tilt);
  // 0.1 s at 1 ms: the 100th update (101st with float rounding of the sum).
  EXPECT_GE(steps, 100);
  EXPECT_LE(steps, 101);
}

TYPED_TEST(ArmingTest, NonFiniteTiltCountsAsCrash) {
  this->finish_hold();
  static_cast<void>(this->request_arm());
  this->in.tilt_cos = std::numeric_limits<TypeParam>::quiet_NaN();
  const auto o = this->run(150);
  EXPECT_EQ(o.state, ArmState::disarmed);
}

TYPED_TEST(ArmingTest, FailsafeDisarmIsImmediate) {
  this->finish_hold();
  static_cast<void>(this->request_arm());
  this->in.failsafe = FailsafeAction::disarm;
  const auto o = this->m.update(this->in);
  EXPECT_EQ(o.disarm, DisarmCause::failsafe);
  EXPECT_FALSE(o.motors_on);
}

TYPED_TEST(ArmingTest, FailsafeHoldChangesNothing) {
  this->finish_hold();
  static_cast<void>(this->request_arm());
  this->run(1100);
  this->in.failsafe = FailsafeAction::hold;
  const auto o = this->run(100);
  EXPECT_EQ(o.state, ArmState::armed);
  EXPECT_EQ(o.collective_scale, TypeParam(1));
}

TYPED_TEST(ArmingTest, FailsafeLandRampsDownOverThreeSecondsThenDisarms) {
  using S = TypeParam;
  const S tol = quadftc::test::per_type<S>(2e-4, 1e-9);
  this->finish_hold();
  static_cast<void>(this->request_arm());
  ArmingOutput<S> o = this->run(1100);
  ASSERT_EQ(o.state, ArmState::armed);
  this->in.failsafe = FailsafeAction::land;
  o = this->m.update(this->in);
  EXPECT_EQ(o.state, ArmState::landing);
  EXPECT_TRUE(o.motors_on);
  EXPECT_EQ(o.collective_scale, S(1));
  // 1.5 s later: 1 - 1.5 / 3 = 0.5.
  o = this->run(1500);
  EXPECT_NEAR(o.collective_scale, S(0.5), tol);
  // Latched: the failsafe clearing does not resume flight.
  this->in.failsafe = FailsafeAction::none;
  o = this->run(750);
  EXPECT_EQ(o.state, ArmState::landing);
  EXPECT_NEAR(o.collective_scale, S(0.25), tol);
  o = this->run(760);
  EXPECT_EQ(o.state, ArmState::disarmed);
  EXPECT_FALSE(o.motors_on);
  // A disarm request during landing disarms at once.
  static_cast<void>(this->request_arm());
  this->in.failsafe = FailsafeAction::land;
  o = this->m.update(this->in);
  ASSERT_EQ(o.state, ArmState::landing);
  this->in.disarm_request = true;
  o = this->m.update(this->in);
  EXPECT_EQ(o.disarm, DisarmCause::request);
}

TYPED_TEST(ArmingTest, LandingReportsLandedCause) {
  this->finish_hold();
  static_cast<void>(this->request_arm());
  this->run(1100);
  this->in.failsafe = FailsafeAction::land;
  ArmingOutput<TypeParam> o{};
  DisarmCause seen = DisarmCause::none;
  for (int i = 0; i < 4000 && seen == DisarmCause::none; ++i) {
    o = this->m.update(this->in);
    seen = o.disarm;
  }
  EXPECT_EQ(seen, DisarmCause::landed);
}

TYPED_TEST(ArmingTest, LandFromRampStartsAtTheRampScale) {
  using S = TypeParam;
  this->finish_hold();
  static_cast<void>(this->request_arm());
  static_cast<void>(this->run(400));  // scale 0.4
  this->in.failsafe = FailsafeAction::land;
  ArmingOutput<S> o = this->m.update(this->in);
  EXPECT_EQ(o.state, ArmState::landing);
  EXPECT_NEAR(o.collective_scale, S(0.4), quadftc::test::per_type<S>(1e-4, 1e-12));
  o = this->run(600);  // 0.4 - 0.6 / 3 = 0.2
  EXPECT_NEAR(o.collective_scale, S(0.2), quadftc::test::per_type<S>(2e-4, 1e-9));
}

TYPED_TEST(ArmingTest, BadDtDoesNotShortenTheHold) {
  using S = TypeParam;
  // NaN, negative and infinite dt advance nothing; a 1 s dt counts as max_dt_s = 0.02 s.
  for (S bad : {std::numeric_limits<S>::quiet_NaN(), S(-1), std::numeric_limits<S>::infinity()}) {
    this->in.dt_s = bad;
    EXPECT_EQ(this->run(1000).state, ArmState::esc_hold);
  }
  this->in.dt_s = S(1);
  EXPECT_EQ(this->run(149).state, ArmState::esc_hold);  // 149 * 0.02 = 2.98 s
  EXPECT_EQ(this->run(2).state, ArmState::disarmed);    // 3.02 s
}

TYPED_TEST(ArmingTest, EveryBadConfigurationIsRejected) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  struct Case {
    ArmingConfig<S> c;
    ArmingConfigError e;
  };
  ArmingConfig<S> base{};
  Case cases[16] = {};
  int n = 0;
  auto add = [&](ArmingConfig<S> c, ArmingConfigError e) { cases[n++] = Case{c, e}; };
  ArmingConfig<S> c = base;
  c.esc_hold_s = S(1.5);  // below 2 s
  add(c, ArmingConfigError::esc_hold_s);
  c = base, c.esc_hold_s = nan, add(c, ArmingConfigError::esc_hold_s);
  c = base, c.ramp_s = S(0), add(c, ArmingConfigError::ramp_s);
  c = base, c.ramp_s = nan, add(c, ArmingConfigError::ramp_s);
  c = base, c.land_s = S(-1), add(c, ArmingConfigError::land_s);
  c = base, c.arm_tilt_max_rad = S(0), add(c, ArmingConfigError::arm_tilt_max_rad);
  c = base, c.arm_tilt_max_rad = S(1.2), add(c, ArmingConfigError::arm_tilt_max_rad);  // above crash
  c = base, c.crash_tilt_max_rad = S(3.2), add(c, ArmingConfigError::crash_tilt_max_rad);
  c = base, c.crash_tilt_max_rad = nan, add(c, ArmingConfigError::crash_tilt_max_rad);
  c = base, c.crash_time_s = S(-0.1), add(c, ArmingConfigError::crash_time_s);
  c = base, c.max_dt_s = S(0), add(c, ArmingConfigError::max_dt_s);
  c = base, c.max_dt_s = S(0.5), add(c, ArmingConfigError::max_dt_s);
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(quadftc::validate(cases[i].c), cases[i].e) << i;
    ArmingStateMachine<S> machine(cases[i].c);
    EXPECT_EQ(machine.config_error(), cases[i].e);
    EXPECT_EQ(machine.status(), Status::bad_params);
    // Never arms, whatever the inputs and however long.
    ArmingInputs<S> inputs{};
    inputs.dt_s = S(0.01);
    for (int k = 0; k < 2000; ++k) {
      inputs.arm_request = (k % 50) > 25;
      const ArmingOutput<S> o = machine.update(inputs);
      EXPECT_FALSE(o.motors_on);
      if (inputs.arm_request) {
        EXPECT_EQ(o.refusal, ArmRefusal::bad_config);
      }
      if (o.motors_on) break;
    }
  }
}

TEST(ArmingNoHeap, UpdateDoesNotAllocate) {
  quadftc::test::NoHeap guard;
  ArmingStateMachine<float> m{};
  ArmingInputs<float> in{};
  in.dt_s = 0.001f;
  for (int i = 0; i < 5000; ++i) {
    in.arm_request = i > 4000;
    static_cast<void>(m.update(in));
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
