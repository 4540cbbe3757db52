// libFuzzer target: RotorOutput (squared speed -> clamped rpm -> eq. (35) pulse width ->
// timer ticks) with valid and invalid PWM parameters and speed limits. Properties: speeds
// in [speed_min, speed_max], pulse widths in [P(min), P(max)], ticks those of the clamped
// pulse range, everything finite; the single and vector paths agree.

#include <cstddef>
#include <cstdint>

#include "fuzz_input.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/rotor_output.hpp"

namespace {

template <typename Scalar>
void run(quadftc::fuzz::Input& in) {
  quadftc::PwmParams<Scalar> pwm = quadftc::presets::paper_pwm<Scalar>();
  const quadftc::VehicleParams<Scalar> v = quadftc::presets::paper_testbed<Scalar>();
  Scalar smin = v.rotor_speed_min;
  Scalar smax = v.rotor_speed_max;
  if (in.byte() % 4U == 0U) {
    pwm.slope_us_per_rpm = in.scalar<Scalar>(Scalar(1e-5), Scalar(1e-2));
    pwm.offset_us = in.scalar<Scalar>(Scalar(-10), Scalar(1000));
    pwm.timer_clock_hz = in.scalar<Scalar>(Scalar(1e6), Scalar(2e8));
    smin = in.scalar<Scalar>(Scalar(0), Scalar(5000));
    smax = in.scalar<Scalar>(Scalar(0), Scalar(30000));
  }
  const quadftc::RotorOutput<Scalar> out(pwm, smin, smax);
  const Scalar lo = out.speed_min(), hi = out.speed_max();
  // A refused configuration (docs/design.md §10) holds [0, 0]: every command is speed 0.
  const bool refused = quadftc::has(out.status(), quadftc::Status::bad_params);
  QUADFTC_FUZZ_CHECK(std::isfinite(lo) && std::isfinite(hi) && lo >= Scalar(0) && (refused ? hi == lo : lo < hi));
  const Scalar p_lo = out.pulse_width_us(lo), p_hi = out.pulse_width_us(hi);
  QUADFTC_FUZZ_CHECK(std::isfinite(p_lo) && std::isfinite(p_hi) && p_lo >= Scalar(0) && p_lo <= p_hi);
  const std::uint32_t t_lo = out.compare_ticks(p_lo), t_hi = out.compare_ticks(p_hi);
  QUADFTC_FUZZ_CHECK(t_lo <= t_hi);

  for (int step = 0; step < 16 && !in.empty(); ++step) {
    const quadftc::Vec4<Scalar> sq = in.vec4<Scalar>(Scalar(-1e7), Scalar(4e8));
    const quadftc::RotorCommands<Scalar, 4> c = out.template command<4>(sq);
    for (int s = 0; s < 4; ++s) {
      QUADFTC_FUZZ_CHECK(std::isfinite(c.speed(s)) && c.speed(s) >= lo && c.speed(s) <= hi);
      QUADFTC_FUZZ_CHECK(std::isfinite(c.pulse_width_us(s)));
      QUADFTC_FUZZ_CHECK(c.pulse_width_us(s) >= p_lo && c.pulse_width_us(s) <= p_hi);
      const std::uint32_t ticks = c.compare_ticks[static_cast<std::size_t>(s)];
      QUADFTC_FUZZ_CHECK(ticks >= t_lo && ticks <= t_hi);
      const quadftc::RotorCommand<Scalar> one = out.command(sq(s));
      QUADFTC_FUZZ_CHECK(one.speed == c.speed(s) && one.compare_ticks == ticks);
      const bool bad = !(std::isfinite(sq(s)) && sq(s) >= Scalar(0));
      if (bad) QUADFTC_FUZZ_CHECK(quadftc::has(c.status, quadftc::Status::bad_command) && c.speed(s) == lo);
    }
    // An arbitrary pulse request is clamped into the configured range.
    const Scalar pulse = in.scalar<Scalar>(Scalar(-5), Scalar(40));
    const std::uint32_t t = out.compare_ticks(pulse);
    QUADFTC_FUZZ_CHECK(t >= t_lo && t <= t_hi);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  quadftc::fuzz::Input a(data, size);
  run<float>(a);
  quadftc::fuzz::Input b(data, size);
  run<double>(b);
  return 0;
}
