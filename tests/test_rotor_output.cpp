// Tests of rotor_output.hpp: eq. (35) at hand-computed points, tick rounding at the paper's
// 108 MHz timer clock, round trips of the inverse maps, clamping, monotonicity, bad input,
// bad parameters and heap use. Expected values are computed by hand in the comments.

#include "quadftc/rotor_output.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::PwmParams;
using quadftc::RotorOutput;
using quadftc::Status;
using quadftc::Vec4;
using quadftc::test::per_type;

template <typename Scalar>
class RotorOutputTest : public ::testing::Test {
 protected:
  // Paper map: P_w = 9.857e-4 Omega + 4.584, 108 MHz timer, 0..14,000 rpm.
  RotorOutput<Scalar> out{quadftc::presets::paper_pwm<Scalar>(), quadftc::presets::paper_testbed<Scalar>()};
  std::mt19937 rng{35u};
};
// The empty third argument keeps clang -Wgnu-zero-variadic-macro-arguments quiet.
TYPED_TEST_SUITE(RotorOutputTest, quadftc::test::Scalars, );

TYPED_TEST(RotorOutputTest, PaperPresetIsValid) {
  EXPECT_EQ(this->out.status(), Status::ok);
  EXPECT_EQ(this->out.speed_min(), TypeParam(0));
  EXPECT_EQ(this->out.speed_max(), TypeParam(14000));
}

TYPED_TEST(RotorOutputTest, Eq35AtHandComputedPoints) {
  using S = TypeParam;
  const S tol = per_type<S>(2e-5, 1e-12);
  // 0 rpm: P = 4.584 us; 4.584 * 108 = 495.072 ticks -> 495.
  auto c0 = this->out.command(S(0));
  EXPECT_EQ(c0.speed, S(0));
  EXPECT_NEAR(c0.pulse_width_us, S(4.584), tol);
  EXPECT_EQ(c0.compare_ticks, 495u);
  EXPECT_EQ(c0.status, Status::ok);
  // 7000 rpm: 9.857e-4 * 7000 = 6.8999, P = 11.4839 us; * 108 = 1240.2612 -> 1240.
  auto c1 = this->out.command(S(7000) * S(7000));
  EXPECT_NEAR(c1.speed, S(7000), per_type<S>(1e-3, 1e-9));
  EXPECT_NEAR(c1.pulse_width_us, S(11.4839), tol);
  EXPECT_EQ(c1.compare_ticks, 1240u);
  EXPECT_EQ(c1.status, Status::ok);
  // 14000 rpm: 13.7998 + 4.584 = 18.3838 us; * 108 = 1985.4504 -> 1985.
  auto c2 = this->out.command(S(14000) * S(14000));
  EXPECT_NEAR(c2.speed, S(14000), per_type<S>(1e-3, 1e-9));
  EXPECT_NEAR(c2.pulse_width_us, S(18.3838), tol);
  EXPECT_EQ(c2.compare_ticks, 1985u);
  EXPECT_EQ(c2.status, Status::ok);
  // The paper's identification range 7..19 us maps back to about 2,451 .. 14,625 rpm.
  EXPECT_NEAR(this->out.speed_from_pulse_width(S(7)), S((7.0 - 4.584) / 9.857e-4), per_type<S>(2e-2, 1e-8));
}

TYPED_TEST(RotorOutputTest, TickRoundingAt108MHz) {
  using S = TypeParam;
  // One tick is 1 / 108 us. Pulses just below and above a half tick round down and up.
  for (const double target : {1000.49, 1000.51, 1500.45, 1500.55, 1985.0, 600.02}) {
    const double pulse = target / 108.0;
    const auto expected = static_cast<std::uint32_t>(std::floor(target + 0.5));
    EXPECT_EQ(this->out.compare_ticks(static_cast<S>(pulse)), expected) << target;
    // Through the whole chain, from the squared speed that gives this pulse.
    const double speed = (pulse - 4.584) / 9.857e-4;
    const auto c = this->out.command(static_cast<S>(speed * speed));
    EXPECT_EQ(c.compare_ticks, expected) << target;
  }
}

TYPED_TEST(RotorOutputTest, InverseMapsRoundTrip) {
  using S = TypeParam;
  std::uniform_real_distribution<double> u(0.0, 14000.0);
  for (int i = 0; i < 500; ++i) {
    const S speed = static_cast<S>(u(this->rng));
    const S speed_sq = RotorOutput<S>::squared(speed);
    EXPECT_NEAR(speed_sq, speed * speed, S(0));
    const auto c = this->out.command(speed_sq);
    EXPECT_NEAR(c.speed, speed, per_type<S>(2e-3, 1e-9));
    // pulse -> speed is the exact inverse of eq. (35).
    EXPECT_NEAR(this->out.speed_from_pulse_width(c.pulse_width_us), c.speed, per_type<S>(2e-2, 1e-8));
    // ticks -> pulse is within half a tick of the pulse that produced them.
    EXPECT_LE(std::abs(this->out.pulse_width_from_ticks(c.compare_ticks) - c.pulse_width_us),
              S(0.5) / S(108) + per_type<S>(2e-6, 1e-12));
  }
  // ticks -> pulse -> ticks is the identity over the whole output range.
  for (std::uint32_t t = 495; t <= 1985; ++t) {
    ASSERT_EQ(this->out.compare_ticks(this->out.pulse_width_from_ticks(t)), t);
  }
}

TYPED_TEST(RotorOutputTest, ClampsToTheSpeedLimits) {
  using S = TypeParam;
  // A custom range 2000..12000 rpm.
  RotorOutput<S> o(quadftc::presets::paper_pwm<S>(), S(2000), S(12000));
  ASSERT_EQ(o.status(), Status::ok);
  auto hi = o.command(S(13000) * S(13000));
  EXPECT_EQ(hi.speed, S(12000));
  EXPECT_TRUE(quadftc::has(hi.status, Status::output_clamped));
  EXPECT_FALSE(quadftc::has(hi.status, Status::bad_command));
  auto lo = o.command(S(1000) * S(1000));
  EXPECT_EQ(lo.speed, S(2000));
  EXPECT_TRUE(quadftc::has(lo.status, Status::output_clamped));
  // 2000 rpm -> 1.9714 + 4.584 = 6.5554 us -> 707.98 ticks -> 708.
  EXPECT_EQ(lo.compare_ticks, 708u);
  // Exactly on a limit is not clamping.
  EXPECT_EQ(o.command(S(12000) * S(12000)).status, Status::ok);
  // Pulses outside the output range are clamped to it.
  Status s = Status::ok;
  EXPECT_EQ(o.compare_ticks(S(100), &s), o.compare_ticks(o.pulse_width_us(S(12000))));
  EXPECT_TRUE(quadftc::has(s, Status::output_clamped));
}

TYPED_TEST(RotorOutputTest, MonotoneInTheSquaredSpeed) {
  using S = TypeParam;
  auto prev = this->out.command(S(0));
  // Sweep beyond the maximum: everything non-decreasing, saturating at 14,000 rpm.
  for (int i = 1; i <= 3000; ++i) {
    const S speed_sq = S(i) * S(80000);  // up to 2.4e8 rpm^2 (15,492 rpm)
    const auto c = this->out.command(speed_sq);
    ASSERT_GE(c.speed, prev.speed);
    ASSERT_GE(c.pulse_width_us, prev.pulse_width_us);
    ASSERT_GE(c.compare_ticks, prev.compare_ticks);
    prev = c;
  }
  EXPECT_EQ(prev.speed, S(14000));
  EXPECT_EQ(prev.compare_ticks, 1985u);
}

TYPED_TEST(RotorOutputTest, BadCommandGivesMinimumSpeed) {
  using S = TypeParam;
  RotorOutput<S> o(quadftc::presets::paper_pwm<S>(), S(1500), S(14000));
  for (const S bad : {S(-1), -std::numeric_limits<S>::infinity(), std::numeric_limits<S>::infinity(),
                      std::numeric_limits<S>::quiet_NaN()}) {
    const auto c = o.command(bad);
    EXPECT_EQ(c.speed, S(1500)) << bad;
    EXPECT_TRUE(std::isfinite(c.pulse_width_us));
    EXPECT_EQ(c.compare_ticks, o.compare_ticks(o.pulse_width_us(S(1500))));
    EXPECT_TRUE(quadftc::has(c.status, Status::bad_command));
  }
  // Negative zero is a valid zero command.
  EXPECT_FALSE(quadftc::has(this->out.command(-S(0)).status, Status::bad_command));
}

TYPED_TEST(RotorOutputTest, VectorFormReportsPerRotor) {
  using S = TypeParam;
  const Vec4<S> speed_sq(S(7000) * S(7000), S(-4), S(15000) * S(15000), S(0));
  quadftc::RotorCommands<S, 4> c;
  {
    quadftc::test::NoHeap guard;
    c = this->out.command(speed_sq);
    EXPECT_EQ(guard.allocations(), 0u);
  }
  EXPECT_EQ(c.compare_ticks[0], 1240u);
  EXPECT_EQ(c.compare_ticks[1], 495u);   // bad command -> minimum (0 rpm)
  EXPECT_EQ(c.compare_ticks[2], 1985u);  // clamped to 14,000 rpm
  EXPECT_EQ(c.compare_ticks[3], 495u);
  EXPECT_EQ(c.clamped, 0b0110u);
  EXPECT_TRUE(quadftc::has(c.status, Status::bad_command));
  EXPECT_TRUE(quadftc::has(c.status, Status::output_clamped));
  EXPECT_FALSE(quadftc::has(c.status, Status::bad_params));
  EXPECT_TRUE(quadftc::all_finite(c.speed));
  EXPECT_TRUE(quadftc::all_finite(c.pulse_width_us));
}

// Invalid configuration is refused, never replaced (docs/design.md §10): validate() names
// the field, status() and every command carry bad_params, and every command is speed 0,
// pulse 0 us, 0 ticks (no pulse at all).
TYPED_TEST(RotorOutputTest, FoldedTicksStayInTheTicksOfThePulseRange) {
  // The step converts speed to ticks with one multiply-add (eq. 35 folded into the timer
  // conversion); it rounds differently from pulse_width_us then compare_ticks, which is the
  // reference here. Over random valid maps the commanded ticks must lie in the reference
  // ticks of the [min, max] pulses, also at the two ends, and be within one tick of the
  // reference for the same speed.
  using S = TypeParam;
  std::mt19937 gen(20261218u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int checked = 0;
  for (int k = 0; k < 20000; ++k) {
    PwmParams<S> pwm{};
    pwm.slope_us_per_rpm = S(1e-5 + u(gen) * 1e-2);
    pwm.offset_us = S(-10.0 + u(gen) * 1010.0);
    pwm.timer_clock_hz = S(1e6 + u(gen) * 2e8);
    const S smin = S(u(gen) * 5000.0), smax = S(u(gen) * 30000.0);
    const RotorOutput<S> ro(pwm, smin, smax);
    if (ro.status() != Status::ok) continue;
    const std::uint32_t t_lo = ro.compare_ticks(ro.pulse_width_us(ro.speed_min()));
    const std::uint32_t t_hi = ro.compare_ticks(ro.pulse_width_us(ro.speed_max()));
    const S lo2 = ro.speed_min() * ro.speed_min(), hi2 = ro.speed_max() * ro.speed_max();
    const Vec4<S> sq(lo2, hi2, S(u(gen)) * hi2, S(2) * hi2);
    const auto c = ro.template command<4>(sq);
    for (int s = 0; s < 4; ++s) {
      const std::uint32_t t = c.compare_ticks[static_cast<std::size_t>(s)];
      ASSERT_GE(t, t_lo) << "map " << k << " rotor " << s;
      ASSERT_LE(t, t_hi) << "map " << k << " rotor " << s;
      const std::uint32_t ref = ro.compare_ticks(ro.pulse_width_us(c.speed(s)));
      ASSERT_LE(t > ref ? t - ref : ref - t, 1u) << "map " << k << " rotor " << s;
    }
    ++checked;
  }
  EXPECT_GT(checked, 5000);
}

TYPED_TEST(RotorOutputTest, BadParametersAreRefusedAndReported) {
  using S = TypeParam;
  using quadftc::PwmField;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const PwmParams<S> paper = quadftc::presets::paper_pwm<S>();
  struct Case {
    S slope, offset, clock;
    S min, max;
    PwmField named;
  };
  const Case cases[] = {
      {S(0), S(4.584), S(108e6), S(0), S(14000), PwmField::slope_us_per_rpm},      // zero slope
      {S(-1e-3), S(4.584), S(108e6), S(0), S(14000), PwmField::slope_us_per_rpm},  // negative slope
      {nan, S(4.584), S(108e6), S(0), S(14000), PwmField::slope_us_per_rpm},       // NaN slope
      {S(9.857e-4), nan, S(108e6), S(0), S(14000), PwmField::offset_us},           // NaN offset
      {S(9.857e-4), S(4.584), S(0), S(0), S(14000), PwmField::timer_clock_hz},     // zero clock
      {S(9.857e-4), S(4.584), S(-1), S(0), S(14000), PwmField::timer_clock_hz},    // negative clock
      {S(9.857e-4), S(4.584), S(108e6), S(14000), S(0), PwmField::speed_range},    // min > max
      {S(9.857e-4), S(4.584), S(108e6), S(-10), S(14000), PwmField::speed_range},  // negative min
      {S(9.857e-4), S(-10), S(108e6), S(0), S(14000), PwmField::pulse_range},      // negative pulse at min
      {S(9.857e-4), S(4.584), S(1e18), S(0), S(14000), PwmField::pulse_range},     // ticks overflow 32 bits
  };
  for (const Case& k : cases) {
    PwmParams<S> pwm{};
    pwm.slope_us_per_rpm = k.slope;
    pwm.offset_us = k.offset;
    pwm.timer_clock_hz = k.clock;
    EXPECT_EQ(pwm.validate(k.min, k.max), k.named) << quadftc::field_name(k.named);
    RotorOutput<S> o(pwm, k.min, k.max);
    EXPECT_EQ(o.status(), Status::bad_params);
    EXPECT_EQ(o.config_errors(), k.named);
    const PwmParams<S> used = o.pwm();
    EXPECT_EQ(used.slope_us_per_rpm, S(0));
    EXPECT_EQ(used.timer_clock_hz, S(0));
    EXPECT_EQ(used.offset_us, S(0));
    for (const S sq : {S(0), S(5e7), S(1e9), S(-1), nan}) {
      const auto c = o.command(sq);
      EXPECT_EQ(c.speed, S(0));
      EXPECT_EQ(c.pulse_width_us, S(0));
      EXPECT_EQ(c.compare_ticks, 0u);
      EXPECT_TRUE(quadftc::has(c.status, Status::bad_params));
    }
    const auto all = o.template minimum_command<4>();
    EXPECT_EQ(all.compare_ticks, (std::array<std::uint32_t, 4>{}));
    EXPECT_EQ(all.status, Status::bad_params);
  }
  // A single bad field is not replaced by the paper's value: the whole map is refused.
  PwmParams<S> one_bad = paper;
  one_bad.slope_us_per_rpm = S(0);
  RotorOutput<S> o(one_bad, S(0), S(14000));
  EXPECT_EQ(o.status(), Status::bad_params);
  EXPECT_NE(o.pwm().slope_us_per_rpm, paper.slope_us_per_rpm);
  EXPECT_EQ(o.command(S(1e8)).compare_ticks, 0u);
}

// The minimum command of a valid map: every rotor at speed_min, its eq. (35) pulse,
// hand-computed ticks, no flags.
TYPED_TEST(RotorOutputTest, MinimumCommandIsTheLowerLimit) {
  using S = TypeParam;
  PwmParams<S> pwm = quadftc::presets::paper_pwm<S>();
  RotorOutput<S> o(pwm, S(1000), S(14000));
  EXPECT_EQ(o.status(), Status::ok);
  const auto c = o.template minimum_command<4>();
  const double pulse = 9.857e-4 * 1000.0 + 4.584;  // eq. (35) [us]
  const auto ticks = static_cast<std::uint32_t>(std::lround(pulse * 108.0));
  for (int s = 0; s < 4; ++s) {
    EXPECT_EQ(c.speed(s), S(1000));
    EXPECT_NEAR(static_cast<double>(c.pulse_width_us(s)), pulse, 1e-5);
    EXPECT_EQ(c.compare_ticks[static_cast<std::size_t>(s)], ticks);
  }
  EXPECT_EQ(c.status, Status::ok);
  EXPECT_EQ(c.clamped, 0u);
}

}  // namespace
