// libFuzzer target: the arming state machine (arming.hpp) and the ESC output stages
// (esc_protocol.hpp) over sequences of arbitrary inputs: switch levels, loop and step
// status words, failsafe actions, tilt (sometimes NaN or out of [-1, 1]), dt (sometimes
// hostile), configurations sometimes hostile. Properties:
// - the motors turn on only on an update with a rising arm edge, no disarm request, a clean
//   loop configuration, no blocking step bit, no failsafe, a level tilt, a valid
//   configuration and at least esc_hold_s of counted time since power-up;
// - never on with a disarm request or FailsafeAction::disarm on the same update;
// - collective_scale in [0, 1], 0 when off;
// - ESC words: stop() when off; when on, PWM / OneShot125 / Multishot ticks inside the
//   configured armed pulse range and DShot frames with a valid checksum and a throttle in
//   48-2047 (never a special command).

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "fuzz_input.hpp"
#include "quadftc/arming.hpp"
#include "quadftc/esc_protocol.hpp"
#include "quadftc/presets.hpp"

namespace {

using quadftc::fuzz::Input;

template <typename Scalar>
quadftc::ArmingConfig<Scalar> config(Input& in) {
  quadftc::ArmingConfig<Scalar> c{};
  if (in.byte() % 4U == 0U) {
    c.esc_hold_s = in.scalar<Scalar>(Scalar(1), Scalar(4));
    c.ramp_s = in.scalar<Scalar>(Scalar(0), Scalar(2));
    c.land_s = in.scalar<Scalar>(Scalar(0), Scalar(4));
    c.arm_tilt_max_rad = in.scalar<Scalar>(Scalar(0), Scalar(1));
    c.crash_tilt_max_rad = in.scalar<Scalar>(Scalar(0), Scalar(3));
    c.crash_time_s = in.scalar<Scalar>(Scalar(0), Scalar(0.5));
    c.max_dt_s = in.scalar<Scalar>(Scalar(0), Scalar(0.2));
  }
  // The shortest hold, the longest counted step and short ramps keep every state reachable
  // in a short input (the hold's 2 s in 20 updates, ramp and landing in 2-3).
  if (in.flag()) {
    c.esc_hold_s = Scalar(2);
    c.max_dt_s = Scalar(0.1);
    c.ramp_s = Scalar(0.2);
    c.land_s = Scalar(0.3);
  }
  return c;
}

template <class Esc, typename Scalar>
bool word_in_range(const Esc& esc, std::uint32_t w, bool on);

template <typename Scalar>
bool word_in_range(const quadftc::PulseEsc<Scalar>& esc, std::uint32_t w, bool on) {
  if (!on) return w == esc.stop();
  const auto& p = esc.params();
  const Scalar per_us = p.timer_clock_hz / Scalar(1e6);
  const auto lo = static_cast<std::uint32_t>(p.min_us * per_us + Scalar(0.5));
  const auto hi = static_cast<std::uint32_t>(p.max_us * per_us + Scalar(0.5));
  return w >= lo && w <= hi && w < esc.period_ticks();
}

template <typename Scalar>
bool word_in_range(const quadftc::DshotEsc<Scalar>& esc, std::uint32_t w, bool on) {
  if (!on) return w == 0u && w == esc.stop();
  if (w > 0xFFFFu) return false;
  const unsigned v = w >> 4u;
  const unsigned crc = (v ^ (v >> 4u) ^ (v >> 8u)) & 0xFu;
  const unsigned throttle = v >> 1u;
  return (w & 0xFu) == crc && throttle >= 48u && throttle <= 2047u;
}

template <typename Scalar, class Esc>
void drive(Input& in, const Esc& esc) {
  const quadftc::ArmingConfig<Scalar> cfg = config<Scalar>(in);
  const bool valid = quadftc::validate(cfg) == quadftc::ArmingConfigError::none;
  quadftc::ArmingStateMachine<Scalar> m(cfg);
  const Scalar arm_cos = valid ? std::cos(cfg.arm_tilt_max_rad) : Scalar(2);
  Scalar elapsed = Scalar(0);  // counted time, as the header documents it
  bool prev_arm = true;
  bool on = false;
  const Scalar hover_rpm = Scalar(7000);
  for (int step = 0; step < 20000 && !in.empty(); ++step) {
    quadftc::ArmingInputs<Scalar> x{};
    const std::uint8_t sw = in.byte();
    x.arm_request = (sw & 1U) != 0U;
    x.disarm_request = (sw & 0x0EU) == 0x0EU;  // rare
    x.loop_config = (sw & 0x30U) == 0x30U ? quadftc::Status::bad_params : quadftc::Status::ok;
    x.step_status = static_cast<quadftc::Status>((sw & 0x40U) != 0U ? in.u32() : 0u);
    // Bit 7: a failsafe byte follows. Three bytes per update most of the time, so that a
    // short input covers many updates.
    x.failsafe = (sw & 0x80U) != 0U ? static_cast<quadftc::FailsafeAction>(in.byte() % 4U)
                                    : quadftc::FailsafeAction::none;
    const std::uint8_t t = in.byte();
    // Half level (within 8 deg), the rest from 73 deg to level, sometimes anything.
    x.tilt_cos = t < 128U   ? Scalar(1) - Scalar(0.01) * static_cast<Scalar>(t) / Scalar(127)
                 : t < 240U ? Scalar(0.3) + Scalar(0.7) * static_cast<Scalar>(t - 128U) / Scalar(111)
                            : in.scalar<Scalar>(Scalar(-1), Scalar(1));
    // One byte: the four speeds (a spread around a level; 255: four arbitrary ones) and the
    // dt (mostly the longest counted step, quick to reach the hold's end; 0: anything).
    const std::uint8_t b = in.byte();
    x.dt_s = b != 0U ? Scalar(0.1) : in.scalar<Scalar>(Scalar(0), Scalar(0.2));
    const quadftc::ArmingOutput<Scalar> o = m.update(x);

    if (valid && x.dt_s > Scalar(0) && std::isfinite(x.dt_s)) elapsed += x.dt_s < cfg.max_dt_s ? x.dt_s : cfg.max_dt_s;
    const bool edge = x.arm_request && !prev_arm;
    prev_arm = x.arm_request;

    QUADFTC_FUZZ_CHECK(o.collective_scale >= Scalar(0) && o.collective_scale <= Scalar(1));
    QUADFTC_FUZZ_CHECK(o.motors_on || o.collective_scale == Scalar(0));
    QUADFTC_FUZZ_CHECK(o.motors_on == (o.state == quadftc::ArmState::ramp || o.state == quadftc::ArmState::armed ||
                                       o.state == quadftc::ArmState::landing));
#ifdef QUADFTC_FUZZ_TRACE
    std::fprintf(stderr, "step %d state %d on %d scale %g refusal %d\n", step, static_cast<int>(o.state),
                 static_cast<int>(o.motors_on), static_cast<double>(o.collective_scale), static_cast<int>(o.refusal));
#endif
    if (o.motors_on && !on) {  // turned on: every condition held on this update
      QUADFTC_FUZZ_CHECK(valid && o.armed_now && edge && !x.disarm_request);
      QUADFTC_FUZZ_CHECK(quadftc::is_ok(x.loop_config));
      QUADFTC_FUZZ_CHECK((quadftc::bits(x.step_status) & cfg.blocking_status) == 0u);
      QUADFTC_FUZZ_CHECK(x.failsafe == quadftc::FailsafeAction::none);
      QUADFTC_FUZZ_CHECK(x.tilt_cos >= arm_cos);
      // The hold counted at least esc_hold_s (float sums may differ by a step's rounding).
      QUADFTC_FUZZ_CHECK(elapsed >= cfg.esc_hold_s * Scalar(0.999));
    }
    if (o.motors_on) {
      QUADFTC_FUZZ_CHECK(!x.disarm_request && x.failsafe != quadftc::FailsafeAction::disarm);
    }
    on = o.motors_on;

    std::array<Scalar, 4> speed{};
    for (std::size_t r = 0; r < 4; ++r) {
      speed[r] = b == 255U ? in.scalar<Scalar>(Scalar(0), Scalar(14000))
                           : hover_rpm * static_cast<Scalar>(b) / Scalar(127) + Scalar(500) * static_cast<Scalar>(r);
    }
    const auto words = quadftc::esc_words(esc, o, speed, Scalar(0));
    for (std::uint32_t w : words) QUADFTC_FUZZ_CHECK(word_in_range(esc, w, o.motors_on));
  }
}

template <typename Scalar>
void run(Input& in) {
  switch (in.byte() % 5U) {
    case 0: drive<Scalar>(in, quadftc::PulseEsc<Scalar>(quadftc::esc_presets::pwm<Scalar>(Scalar(14000)))); break;
    case 1:
      drive<Scalar>(in, quadftc::PulseEsc<Scalar>(quadftc::esc_presets::oneshot125<Scalar>(Scalar(14000))));
      break;
    case 2:
      drive<Scalar>(in, quadftc::PulseEsc<Scalar>(
                            quadftc::esc_presets::multishot<Scalar>(quadftc::presets::paper_pwm<Scalar>())));
      break;
    case 3:
      drive<Scalar>(in, quadftc::DshotEsc<Scalar>(quadftc::esc_presets::dshot<Scalar>(
                            quadftc::EscProtocol::dshot300, Scalar(108e6), Scalar(14000))));
      break;
    default:
      drive<Scalar>(in, quadftc::DshotEsc<Scalar>(quadftc::esc_presets::dshot<Scalar>(
                            quadftc::EscProtocol::dshot600, Scalar(108e6), Scalar(14000))));
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input a(data, size);
  run<float>(a);
  Input b(data, size);
  run<double>(b);
  return 0;
}
