// Tests of esc_protocol.hpp against hand-computed values:
// - DShot frames bit-exact (throttle 0, 48, 1046, 2047, telemetry bit), with the checksum
//   crc = (v ^ v >> 4 ^ v >> 8) & 0xF worked out nibble by nibble in the comments;
// - the timer-DMA buffer duties at a 108 MHz timer clock (DShot600: 180 counts per bit,
//   one = 135, zero = 67.5 -> 68; DShot300: 360, 270, 135);
// - PWM, OneShot125 and Multishot pulse widths and ticks at min, mid and max speed;
// - every rejected configuration, and esc_words() with the arming output.

#include "quadftc/esc_protocol.hpp"

#include <array>
#include <cstdint>
#include <limits>

#include "quadftc/presets.hpp"
#include "quadftc/rotor_output.hpp"
#include "test_support.hpp"

namespace {

using quadftc::DshotDmaBuffer;
using quadftc::DshotEsc;
using quadftc::EscConfigError;
using quadftc::EscProtocol;
using quadftc::PulseEsc;
using quadftc::Status;
namespace esc_presets = quadftc::esc_presets;

// --- DShot frames -------------------------------------------------------------------

TEST(DshotFrame, ZeroIsAllZero) {
  // v = 0 -> crc 0 -> 0x0000.
  EXPECT_EQ(quadftc::dshot_frame(0u, false), 0x0000u);
}

TEST(DshotFrame, Throttle48) {
  // v = 48 << 1 = 96 = 0x060; nibbles 0, 6, 0 -> crc 0 ^ 6 ^ 0 = 6 -> 0x0606.
  EXPECT_EQ(quadftc::dshot_frame(48u, false), 0x0606u);
}

TEST(DshotFrame, Throttle1046) {
  // v = 2092 = 0x82C; nibbles C, 2, 8 -> 1100 ^ 0010 ^ 1000 = 0110 = 6 -> 0x82C6.
  EXPECT_EQ(quadftc::dshot_frame(1046u, false), 0x82C6u);
}

TEST(DshotFrame, Throttle2047) {
  // v = 4094 = 0xFFE; nibbles E, F, F -> E ^ F ^ F = E -> 0xFFEE.
  EXPECT_EQ(quadftc::dshot_frame(2047u, false), 0xFFEEu);
}

TEST(DshotFrame, TelemetryBit) {
  // 1046 + telemetry: v = 0x82D; D ^ 2 ^ 8 = 1101 ^ 0010 ^ 1000 = 0111 = 7 -> 0x82D7.
  EXPECT_EQ(quadftc::dshot_frame(1046u, true), 0x82D7u);
  // 48 + telemetry: v = 0x061; 1 ^ 6 ^ 0 = 7 -> 0x0617.
  EXPECT_EQ(quadftc::dshot_frame(48u, true), 0x0617u);
  // 0 + telemetry: v = 0x001; crc 1 -> 0x0011.
  EXPECT_EQ(quadftc::dshot_frame(0u, true), 0x0011u);
}

TEST(DshotFrame, ValueAbove11BitsIsMasked) {
  // 2048 + 48 = 0x830 & 0x7FF = 48.
  EXPECT_EQ(quadftc::dshot_frame(2096u, false), 0x0606u);
}

// --- DShot ESC -------------------------------------------------------------------------

template <typename Scalar>
class DshotTest : public ::testing::Test {};
TYPED_TEST_SUITE(DshotTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(DshotTest, BitTimingAt108MHz) {
  using S = TypeParam;
  const DshotEsc<S> d600(esc_presets::dshot<S>(EscProtocol::dshot600, S(108e6), S(14000)));
  ASSERT_EQ(d600.config_error(), EscConfigError::none);
  EXPECT_EQ(d600.bit_ticks(), 180u);   // 108e6 / 600e3
  EXPECT_EQ(d600.one_ticks(), 135u);   // 3/4 of 180
  EXPECT_EQ(d600.zero_ticks(), 68u);   // 3/8 of 180 = 67.5, rounded half up
  const DshotEsc<S> d300(esc_presets::dshot<S>(EscProtocol::dshot300, S(108e6), S(14000)));
  ASSERT_EQ(d300.config_error(), EscConfigError::none);
  EXPECT_EQ(d300.bit_ticks(), 360u);
  EXPECT_EQ(d300.one_ticks(), 270u);
  EXPECT_EQ(d300.zero_ticks(), 135u);
}

TYPED_TEST(DshotTest, ThrottleMapAndStop) {
  using S = TypeParam;
  const DshotEsc<S> d(esc_presets::dshot<S>(EscProtocol::dshot600, S(108e6), S(14000)));
  EXPECT_EQ(d.stop(), 0x0000u);
  // Throttle 48 at 0 rpm, 2047 at 14,000 rpm; 6989.5 rpm -> 48 + 1999 * 6989.5 / 14000 =
  // 1046.004 -> 1046.
  EXPECT_EQ(d.throttle(S(0)), 48u);
  EXPECT_EQ(d.command(S(0)), 0x0606u);
  EXPECT_EQ(d.throttle(S(14000)), 2047u);
  EXPECT_EQ(d.command(S(14000)), 0xFFEEu);
  EXPECT_EQ(d.throttle(S(6989.5)), 1046u);
  EXPECT_EQ(d.command(S(6989.5)), 0x82C6u);
  // Out of range is clamped (never a special command 1-47, never above 2047).
  Status s = Status::ok;
  EXPECT_EQ(d.throttle(S(-5000), &s), 48u);
  EXPECT_EQ(s, Status::output_clamped);
  s = Status::ok;
  EXPECT_EQ(d.throttle(S(1e9), &s), 2047u);
  EXPECT_EQ(s, Status::output_clamped);
  s = Status::ok;
  EXPECT_EQ(d.throttle(std::numeric_limits<S>::quiet_NaN(), &s), 48u);
  EXPECT_EQ(s, Status::bad_command);
  s = Status::ok;
  EXPECT_EQ(d.throttle(std::numeric_limits<S>::infinity(), &s), 48u);
  EXPECT_EQ(s, Status::bad_command);
}

TYPED_TEST(DshotTest, TelemetryRequestInEveryArmedFrame) {
  using S = TypeParam;
  quadftc::DshotEscParams<S> p = esc_presets::dshot<S>(EscProtocol::dshot300, S(108e6), S(14000));
  p.telemetry = true;
  const DshotEsc<S> d(p);
  EXPECT_EQ(d.command(S(6989.5)), 0x82D7u);
  EXPECT_EQ(d.command(S(0)), 0x0617u);
  EXPECT_EQ(d.stop(), 0x0000u);  // the stop frame never requests telemetry
}

TYPED_TEST(DshotTest, DmaBufferDuties) {
  using S = TypeParam;
  const DshotEsc<S> d(esc_presets::dshot<S>(EscProtocol::dshot600, S(108e6), S(14000)));
  // Channels: 0x0606, 0xFFEE, 0x0000, 0x82C6.
  const std::array<std::uint32_t, 4> frames{0x0606u, 0xFFEEu, 0x0000u, 0x82C6u};
  DshotDmaBuffer<4> b;
  b.duty.fill(7u);  // the fill must overwrite every slot
  d.fill(frames, b);
  // Bits MSB first, written out by hand from the hex values:
  const char* bits[4] = {"0000011000000110", "1111111111101110", "0000000000000000", "1000001011000110"};
  for (std::size_t c = 0; c < 4; ++c) {
    for (std::size_t k = 0; k < 16; ++k) {
      const std::uint32_t want = bits[c][k] == '1' ? 135u : 68u;
      EXPECT_EQ(b.duty[k * 4 + c], want) << "channel " << c << " bit " << k;
    }
    EXPECT_EQ(b.duty[std::size_t{16} * 4 + c], 0u);  // reset slots: line low
    EXPECT_EQ(b.duty[std::size_t{17} * 4 + c], 0u);
  }
  EXPECT_EQ(b.duty.size(), 72u);
}

TYPED_TEST(DshotTest, RejectedConfigurations) {
  using S = TypeParam;
  const auto base = esc_presets::dshot<S>(EscProtocol::dshot600, S(108e6), S(14000));
  auto p = base;
  p.protocol = EscProtocol::multishot;
  EXPECT_EQ(quadftc::validate(p), EscConfigError::protocol);
  p = base, p.timer_clock_hz = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(quadftc::validate(p), EscConfigError::timer_clock);
  p = base, p.timer_clock_hz = S(300e6);
  EXPECT_EQ(quadftc::validate(p), EscConfigError::timer_clock);
  p = base, p.slope_per_rpm = S(0);
  EXPECT_EQ(quadftc::validate(p), EscConfigError::calibration);
  p = base, p.offset = std::numeric_limits<S>::infinity();
  EXPECT_EQ(quadftc::validate(p), EscConfigError::calibration);
  p = base, p.timer_clock_hz = S(6e6);  // 10 counts per bit: too coarse
  EXPECT_EQ(quadftc::validate(p), EscConfigError::timer_ticks);
  p = base, p.timer_clock_hz = S(13.5e6);  // 22.5 counts: rounded 23 is 2.2 % off
  EXPECT_EQ(quadftc::validate(p), EscConfigError::timer_ticks);
  p = base, p.timer_clock_hz = S(216e6);  // 360 counts: fine
  EXPECT_EQ(quadftc::validate(p), EscConfigError::none);
  // A rejected ESC sends nothing: all-zero words and buffer, bad_params.
  p = base, p.slope_per_rpm = S(-1);
  const DshotEsc<S> d(p);
  EXPECT_EQ(d.status(), Status::bad_params);
  Status s = Status::ok;
  EXPECT_EQ(d.command(S(7000), &s), 0u);
  EXPECT_EQ(s, Status::bad_params);
  DshotDmaBuffer<4> b;
  d.fill(std::array<std::uint32_t, 4>{0xFFFFu, 0xFFFFu, 0xFFFFu, 0xFFFFu}, b);
  for (std::uint32_t v : b.duty) EXPECT_EQ(v, 0u);
}

// --- Pulse protocols ---------------------------------------------------------------------

template <typename Scalar>
class PulseTest : public ::testing::Test {};
TYPED_TEST_SUITE(PulseTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(PulseTest, PwmOneToTwoMilliseconds) {
  using S = TypeParam;
  const PulseEsc<S> e(esc_presets::pwm<S>(S(14000)));
  ASSERT_EQ(e.config_error(), EscConfigError::none);
  EXPECT_EQ(e.period_ticks(), 5000u);  // 2 MHz / 400 Hz
  EXPECT_EQ(e.stop(), 2000u);          // 1000 us at 2 counts per us
  EXPECT_EQ(e.command(S(0)), 2000u);
  EXPECT_EQ(e.command(S(7000)), 3000u);   // 1500 us
  EXPECT_EQ(e.command(S(14000)), 4000u);  // 2000 us
  EXPECT_NEAR(e.pulse_us(S(3500)), S(1250), quadftc::test::per_type<S>(1e-3, 1e-9));
}

TYPED_TEST(PulseTest, OneShot125) {
  using S = TypeParam;
  const PulseEsc<S> e(esc_presets::oneshot125<S>(S(14000)));
  ASSERT_EQ(e.config_error(), EscConfigError::none);
  EXPECT_EQ(e.period_ticks(), 27000u);  // 54 MHz / 2 kHz
  EXPECT_EQ(e.stop(), 6750u);           // 125 us at 54 counts per us
  EXPECT_EQ(e.command(S(0)), 6750u);
  EXPECT_EQ(e.command(S(7000)), 10125u);   // 187.5 us
  EXPECT_EQ(e.command(S(14000)), 13500u);  // 250 us
}

TYPED_TEST(PulseTest, MultishotOnTheEq35Line) {
  using S = TypeParam;
  const PulseEsc<S> e(esc_presets::multishot<S>(quadftc::presets::paper_pwm<S>()));
  ASSERT_EQ(e.config_error(), EscConfigError::none);
  EXPECT_EQ(e.period_ticks(), 27000u);  // 108 MHz / 4 kHz
  EXPECT_EQ(e.stop(), 540u);            // 5 us
  // 0 rpm: 4.584 us is below Multishot's 5 us -> 5 us, clamped.
  Status s = Status::ok;
  EXPECT_EQ(e.command(S(0), &s), 540u);
  EXPECT_EQ(s, Status::output_clamped);
  // 7000 rpm: 9.857e-4 * 7000 + 4.584 = 11.4839 us -> 1240.26 -> 1240.
  EXPECT_EQ(e.command(S(7000)), 1240u);
  // 14,000 rpm: 18.3838 us -> 1985.45 -> 1985.
  EXPECT_EQ(e.command(S(14000)), 1985u);
  // 30,000 rpm: 34.155 us -> 25 us -> 2700, clamped.
  s = Status::ok;
  EXPECT_EQ(e.command(S(30000), &s), 2700u);
  EXPECT_EQ(s, Status::output_clamped);
  // Where the line is inside the Multishot window, the ticks are RotorOutput's (eq. 35).
  const quadftc::RotorOutput<S> ro(quadftc::presets::paper_pwm<S>(), quadftc::presets::paper_testbed<S>());
  for (S rpm : {S(500), S(3000), S(7000), S(11000), S(14000)}) {
    EXPECT_EQ(e.command(rpm), ro.command(rpm * rpm).compare_ticks) << rpm;
  }
}

TYPED_TEST(PulseTest, NonFiniteSpeedGivesLowestArmedPulse) {
  using S = TypeParam;
  const PulseEsc<S> e(esc_presets::pwm<S>(S(14000)));
  Status s = Status::ok;
  EXPECT_EQ(e.command(std::numeric_limits<S>::quiet_NaN(), &s), 2000u);
  EXPECT_EQ(s, Status::bad_command);
}

TYPED_TEST(PulseTest, RejectedConfigurations) {
  using S = TypeParam;
  const auto pwm = esc_presets::pwm<S>(S(14000));
  auto p = pwm;
  p.protocol = EscProtocol::dshot600;
  EXPECT_EQ(quadftc::validate(p), EscConfigError::protocol);
  p = pwm, p.timer_clock_hz = S(0);
  EXPECT_EQ(quadftc::validate(p), EscConfigError::timer_clock);
  p = pwm, p.frame_hz = S(500);  // PWM above 490 Hz
  EXPECT_EQ(quadftc::validate(p), EscConfigError::frame_rate);
  p = pwm, p.frame_hz = S(40);
  EXPECT_EQ(quadftc::validate(p), EscConfigError::frame_rate);
  p = pwm, p.max_us = S(2100);  // outside 1000-2000
  EXPECT_EQ(quadftc::validate(p), EscConfigError::pulse_range);
  p = pwm, p.min_us = S(900);  // below stop
  EXPECT_EQ(quadftc::validate(p), EscConfigError::pulse_range);
  p = pwm, p.slope_us_per_rpm = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(quadftc::validate(p), EscConfigError::calibration);
  p = pwm, p.timer_clock_hz = S(108e6);  // 270,000 counts per frame: no 16-bit timer
  EXPECT_EQ(quadftc::validate(p), EscConfigError::timer_ticks);
  auto os = esc_presets::oneshot125<S>(S(14000));
  os.frame_hz = S(4000);  // 250 us frame cannot hold a 250 us pulse
  EXPECT_EQ(quadftc::validate(os), EscConfigError::timer_ticks);
  os = esc_presets::oneshot125<S>(S(14000)), os.min_us = S(100);
  EXPECT_EQ(quadftc::validate(os), EscConfigError::pulse_range);
  auto ms = esc_presets::multishot<S>(quadftc::presets::paper_pwm<S>());
  ms.max_us = S(30);
  EXPECT_EQ(quadftc::validate(ms), EscConfigError::pulse_range);
  // Rejected: no pulse at all (0 ticks), bad_params.
  const PulseEsc<S> e(ms);
  EXPECT_EQ(e.status(), Status::bad_params);
  EXPECT_EQ(e.stop(), 0u);
  Status s = Status::ok;
  EXPECT_EQ(e.command(S(7000), &s), 0u);
  EXPECT_EQ(s, Status::bad_params);
}

// --- esc_words with the arming output ----------------------------------------------------

TYPED_TEST(PulseTest, EscWordsFollowTheArmingOutput) {
  using S = TypeParam;
  const PulseEsc<S> e(esc_presets::pwm<S>(S(14000)));
  const std::array<S, 4> speed{S(14000), S(7000), S(0), S(14000)};
  quadftc::ArmingOutput<S> off{};
  off.motors_on = false;
  off.collective_scale = S(1);  // ignored when the motors are off
  for (std::uint32_t w : quadftc::esc_words(e, off, speed, S(0))) EXPECT_EQ(w, 2000u);
  quadftc::ArmingOutput<S> half{};
  half.motors_on = true;
  half.collective_scale = S(0.5);
  // scale 0.5 from idle 0: 7000, 3500, 0, 7000 rpm -> 1500, 1250, 1000, 1500 us.
  const auto w = quadftc::esc_words(e, half, speed, S(0));
  EXPECT_EQ(w[0], 3000u);
  EXPECT_EQ(w[1], 2500u);
  EXPECT_EQ(w[2], 2000u);
  EXPECT_EQ(w[3], 3000u);
}

TYPED_TEST(DshotTest, EscWordsStopIsZeroFrame) {
  using S = TypeParam;
  const DshotEsc<S> d(esc_presets::dshot<S>(EscProtocol::dshot600, S(108e6), S(14000)));
  const std::array<S, 4> speed{S(14000), S(14000), S(14000), S(14000)};
  quadftc::ArmingOutput<S> off{};
  for (std::uint32_t w : quadftc::esc_words(d, off, speed, S(0))) EXPECT_EQ(w, 0u);
  quadftc::ArmingOutput<S> on{};
  on.motors_on = true;
  on.collective_scale = S(0);  // first ramp step: idle -> throttle 48
  for (std::uint32_t w : quadftc::esc_words(d, on, speed, S(0))) EXPECT_EQ(w, 0x0606u);
}

}  // namespace
