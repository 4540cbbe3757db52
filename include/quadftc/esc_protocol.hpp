#pragma once
/// @file esc_protocol.hpp
/// @brief ESC output stages: rotor speed -> the word a timer (or timer-DMA) sends to one ESC.
///
/// One compile-time interface, two implementations (no virtual dispatch):
///   PulseEsc<Scalar>  1-2 ms PWM, OneShot125, Multishot: a pulse whose width commands
///                     throttle; Word = timer compare ticks.
///   DshotEsc<Scalar>  DShot300 / DShot600: a 16-bit digital frame; Word = the frame, sent
///                     bit by bit by a timer whose compare values come from a DMA buffer.
/// Each has: Word stop() (the ESC's true zero: disarmed / motor stop), Word command(speed,
/// Status*) (armed), EscConfigError config_error(), Status status(), protocol().
/// esc_words() applies an ArmingOutput (arming.hpp) to four rotor speeds through either.
///
/// Rotor speed to command (docs/integration.md, "ESC protocols"): every protocol maps the
/// rotor speed Omega (rpm, the unit of RotorOutput and the presets) by a straight line,
/// command = slope * Omega + offset, clamped to the protocol's armed range:
///   PWM:        pulse [us] in [min_us, max_us] within 1000-2000 us, at 50-490 Hz;
///   OneShot125: pulse [us] within 125-250 us;
///   Multishot:  pulse [us] within 5-25 us; calibration: the paper's eq. (35) line
///               (presets::paper_pwm(): 9.857e-4 us/rpm, 4.584 us);
///   DShot:      throttle value in 48-2047 (0 = motor stop; 1-47 are special commands,
///               never produced here).
/// A calibration maps speed to what the ESC does only if it was measured with that ESC
/// (thrust stand or ESC telemetry); linear_calibration() only spreads the speed range over
/// the command range.
///
/// DShot frame (the DShot protocol as published by its authors and used by BLHeli_32 /
/// Bluejay): 11-bit value, 1 telemetry-request bit, then a 4-bit checksum
/// crc = (v ^ v >> 4 ^ v >> 8) & 0xF of the 12 upper bits v; sent MSB first, each bit a
/// high pulse of 3/4 (one) or 3/8 (zero) of the bit time (300 or 600 kbit/s).
///
/// Bad data: a non-finite speed gives the lowest armed command and Status::bad_command;
/// a command outside the armed range is clamped with Status::output_clamped. Bad
/// configuration is rejected, not replaced: config_error() names it, status() is
/// Status::bad_params, and stop() and command() both send nothing (Word 0: no pulse, an
/// all-zero DShot frame), which no ESC reads as throttle.
/// Eigen-free, templated on Scalar, no heap, noexcept.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "quadftc/arming.hpp"
#include "quadftc/params.hpp"
#include "quadftc/status.hpp"

namespace quadftc {

enum class EscProtocol : std::uint8_t { pwm, oneshot125, multishot, dshot300, dshot600 };

enum class EscConfigError : std::uint8_t {
  none,
  protocol,     ///< a DShot protocol given to PulseEsc or a pulse protocol to DshotEsc
  timer_clock,  ///< non-finite, non-positive or above 216 MHz
  frame_rate,   ///< outside the protocol's frame rates
  pulse_range,  ///< stop <= min < max violated, or outside the protocol's window
  calibration,  ///< slope non-positive or non-finite, offset non-finite
  timer_ticks,  ///< the frame or bit period does not fit a 16-bit timer, or too coarse
};

/// A pulse protocol: pulse = clamp(slope * speed + offset, min_us, max_us).
template <typename Scalar>
struct PulseEscParams {
  EscProtocol protocol = EscProtocol::multishot;
  Scalar stop_us = Scalar(0);           ///< the ESC's zero (disarmed)
  Scalar min_us = Scalar(0);            ///< lowest armed pulse
  Scalar max_us = Scalar(0);            ///< full throttle
  Scalar slope_us_per_rpm = Scalar(0);  ///< calibration line
  Scalar offset_us = Scalar(0);
  Scalar timer_clock_hz = Scalar(0);  ///< counter clock after the prescaler
  Scalar frame_hz = Scalar(0);        ///< pulses per second
};

/// A DShot protocol: throttle = clamp(round(slope * speed + offset), 48, 2047).
template <typename Scalar>
struct DshotEscParams {
  EscProtocol protocol = EscProtocol::dshot600;
  Scalar slope_per_rpm = Scalar(0);  ///< throttle steps per rpm
  Scalar offset = Scalar(0);         ///< throttle value at 0 rpm
  Scalar timer_clock_hz = Scalar(0);
  bool telemetry = false;  ///< set the telemetry-request bit in every frame
  /// Bidirectional DShot: inverted checksums (dshot_frame()); the ESC answers each frame with
  /// its speed (esc_telemetry.hpp). The timer channel's polarity must be inverted too.
  bool bidirectional = false;
};

/// slope, offset spreading [0, speed_full_rpm] over [lo, hi] (lo at 0 rpm, hi at full).
template <typename Scalar>
struct LinearCalibration {
  Scalar slope;
  Scalar offset;
};
template <typename Scalar>
[[nodiscard]] constexpr LinearCalibration<Scalar> linear_calibration(Scalar lo, Scalar hi,
                                                                     Scalar speed_full_rpm) noexcept {
  return LinearCalibration<Scalar>{(hi - lo) / speed_full_rpm, lo};
}

namespace esc_presets {

/// 1-2 ms PWM at 400 Hz on a 2 MHz timer count; full throttle at speed_full_rpm.
template <typename Scalar>
[[nodiscard]] constexpr PulseEscParams<Scalar> pwm(Scalar speed_full_rpm) noexcept {
  const LinearCalibration<Scalar> c = linear_calibration(Scalar(1000), Scalar(2000), speed_full_rpm);
  return PulseEscParams<Scalar>{EscProtocol::pwm, Scalar(1000), Scalar(1000), Scalar(2000), c.slope, c.offset,
                                Scalar(2e6), Scalar(400)};
}
/// OneShot125 at 2 kHz on a 54 MHz timer count; full throttle at speed_full_rpm.
template <typename Scalar>
[[nodiscard]] constexpr PulseEscParams<Scalar> oneshot125(Scalar speed_full_rpm) noexcept {
  const LinearCalibration<Scalar> c = linear_calibration(Scalar(125), Scalar(250), speed_full_rpm);
  return PulseEscParams<Scalar>{EscProtocol::oneshot125, Scalar(125), Scalar(125), Scalar(250), c.slope, c.offset,
                                Scalar(54e6), Scalar(2000)};
}
/// Multishot at 4 kHz with the eq. (35) line and clock of `eq35` (presets::paper_pwm()).
template <typename Scalar>
[[nodiscard]] constexpr PulseEscParams<Scalar> multishot(const PwmParams<Scalar>& eq35) noexcept {
  return PulseEscParams<Scalar>{EscProtocol::multishot, Scalar(5), Scalar(5), Scalar(25), eq35.slope_us_per_rpm,
                                eq35.offset_us, eq35.timer_clock_hz, Scalar(4000)};
}
/// DShot300 / DShot600 (protocol) on a timer count of timer_clock_hz; throttle 48 at 0 rpm,
/// 2047 at speed_full_rpm.
template <typename Scalar>
[[nodiscard]] constexpr DshotEscParams<Scalar> dshot(EscProtocol protocol, Scalar timer_clock_hz,
                                                     Scalar speed_full_rpm) noexcept {
  const LinearCalibration<Scalar> c = linear_calibration(Scalar(48), Scalar(2047), speed_full_rpm);
  return DshotEscParams<Scalar>{protocol, c.slope, c.offset, timer_clock_hz, false, false};
}

}  // namespace esc_presets

namespace detail {
template <typename Scalar>
[[nodiscard]] constexpr bool finite_positive(Scalar x) noexcept {
  return x > Scalar(0) && x < Scalar(1e30);  // false for NaN and +inf
}
}  // namespace detail

template <typename Scalar>
[[nodiscard]] inline EscConfigError validate(const PulseEscParams<Scalar>& p) noexcept {
  Scalar window_lo = Scalar(0), window_hi = Scalar(0), frame_lo = Scalar(0), frame_hi = Scalar(0);
  switch (p.protocol) {
    case EscProtocol::pwm:
      window_lo = Scalar(1000), window_hi = Scalar(2000), frame_lo = Scalar(50), frame_hi = Scalar(490);
      break;
    case EscProtocol::oneshot125:
      window_lo = Scalar(125), window_hi = Scalar(250), frame_lo = Scalar(50), frame_hi = Scalar(4000);
      break;
    case EscProtocol::multishot:
      window_lo = Scalar(5), window_hi = Scalar(25), frame_lo = Scalar(50), frame_hi = Scalar(32000);
      break;
    default:
      return EscConfigError::protocol;
  }
  if (!(detail::finite_positive(p.timer_clock_hz) && p.timer_clock_hz <= Scalar(216e6))) {
    return EscConfigError::timer_clock;
  }
  if (!(p.frame_hz >= frame_lo && p.frame_hz <= frame_hi)) return EscConfigError::frame_rate;
  if (!(p.stop_us >= window_lo && p.stop_us <= p.min_us && p.min_us < p.max_us && p.max_us <= window_hi)) {
    return EscConfigError::pulse_range;
  }
  if (!(detail::finite_positive(p.slope_us_per_rpm) && p.offset_us > -Scalar(1e30) && p.offset_us < Scalar(1e30))) {
    return EscConfigError::calibration;
  }
  // The frame period must fit TIM3's 16-bit auto-reload and hold the longest pulse.
  const Scalar period_ticks = p.timer_clock_hz / p.frame_hz;
  const Scalar max_ticks = p.max_us * p.timer_clock_hz / Scalar(1e6);
  if (!(period_ticks <= Scalar(65536) && max_ticks < period_ticks && max_ticks >= Scalar(100))) {
    return EscConfigError::timer_ticks;
  }
  return EscConfigError::none;
}

/// DShot bit rate [bit/s]; 0 for a pulse protocol.
[[nodiscard]] constexpr std::uint32_t dshot_bit_rate(EscProtocol p) noexcept {
  return p == EscProtocol::dshot600 ? 600000u : p == EscProtocol::dshot300 ? 300000u : 0u;
}

template <typename Scalar>
[[nodiscard]] inline EscConfigError validate(const DshotEscParams<Scalar>& p) noexcept {
  const std::uint32_t rate = dshot_bit_rate(p.protocol);
  if (rate == 0u) return EscConfigError::protocol;
  if (!(detail::finite_positive(p.timer_clock_hz) && p.timer_clock_hz <= Scalar(216e6))) {
    return EscConfigError::timer_clock;
  }
  if (!(detail::finite_positive(p.slope_per_rpm) && p.offset > -Scalar(1e30) && p.offset < Scalar(1e30))) {
    return EscConfigError::calibration;
  }
  // At least 20 counts per bit (duty resolution), at most 16 bits, and the rounded bit time
  // within 2 % of the protocol's.
  const Scalar ticks = p.timer_clock_hz / static_cast<Scalar>(rate);
  const Scalar rounded = std::floor(ticks + Scalar(0.5));
  if (!(rounded >= Scalar(20) && rounded <= Scalar(65535) && std::fabs(rounded - ticks) <= Scalar(0.02) * ticks)) {
    return EscConfigError::timer_ticks;
  }
  return EscConfigError::none;
}

/// The 16-bit DShot frame of an 11-bit value (0 stop, 1-47 commands, 48-2047 throttle;
/// higher bits are dropped) and the telemetry-request bit. bidirectional: the checksum
/// inverted, which tells the ESC to answer every frame with its speed on the same wire
/// (esc_telemetry.hpp); the timer then sends the frame inverted (idle high).
[[nodiscard]] constexpr std::uint16_t dshot_frame(std::uint16_t value, bool telemetry,
                                                  bool bidirectional = false) noexcept {
  const unsigned v = ((static_cast<unsigned>(value) & 0x7FFu) << 1u) | (telemetry ? 1u : 0u);
  const unsigned crc = (v ^ (v >> 4u) ^ (v >> 8u) ^ (bidirectional ? 0xFu : 0u)) & 0xFu;
  return static_cast<std::uint16_t>((v << 4u) | crc);
}

constexpr std::uint16_t dshot_throttle_min = 48u;
constexpr std::uint16_t dshot_throttle_max = 2047u;
/// Bits of a frame, and the low (zero-duty) slots the DMA buffer appends to end the frame.
constexpr std::size_t dshot_frame_bits = 16u;
constexpr std::size_t dshot_reset_slots = 2u;

/// The timer-DMA buffer of N channels: slot k of channel c at index k * N + c (the order a
/// timer's DMA burst writes CCR1..CCRN at each update), 16 bit slots then the reset slots.
template <std::size_t N>
struct DshotDmaBuffer {
  std::array<std::uint32_t, (dshot_frame_bits + dshot_reset_slots) * N> duty{};
};

/// Pulse protocols (PWM, OneShot125, Multishot). Word = compare ticks of the timer.
template <typename Scalar>
class PulseEsc {
 public:
  using Word = std::uint32_t;
  using Params = PulseEscParams<Scalar>;

  explicit PulseEsc(const Params& p) noexcept : p_(p), error_(validate(p)) {
    if (error_ == EscConfigError::none) {
      ticks_per_us_ = p_.timer_clock_hz / Scalar(1e6);
      stop_ = to_ticks(p_.stop_us);
      period_ = static_cast<std::uint32_t>(std::floor(p_.timer_clock_hz / p_.frame_hz + Scalar(0.5)));
    }
  }

  [[nodiscard]] EscProtocol protocol() const noexcept { return p_.protocol; }
  [[nodiscard]] EscConfigError config_error() const noexcept { return error_; }
  [[nodiscard]] Status status() const noexcept {
    return error_ == EscConfigError::none ? Status::ok : Status::bad_params;
  }
  [[nodiscard]] const Params& params() const noexcept { return p_; }
  /// Timer counts per frame (auto-reload + 1); 0 for a rejected configuration.
  [[nodiscard]] std::uint32_t period_ticks() const noexcept { return period_; }

  /// The ESC's zero: the stop pulse (0 = no pulse for a rejected configuration).
  [[nodiscard]] Word stop() const noexcept { return stop_; }

  /// Pulse width [us] of an armed command, clamped to [min_us, max_us]; NaN -> min_us.
  [[nodiscard]] Scalar pulse_us(Scalar speed_rpm, Status* status = nullptr) const noexcept {
    Status s = Status::ok;
    Scalar pulse = p_.min_us;
    if (!(speed_rpm > -Scalar(1e30) && speed_rpm < Scalar(1e30))) {
      s |= Status::bad_command;
    } else {
      const Scalar raw = p_.slope_us_per_rpm * speed_rpm + p_.offset_us;
      pulse = raw < p_.min_us ? p_.min_us : raw > p_.max_us ? p_.max_us : raw;
      if (pulse != raw) s |= Status::output_clamped;
    }
    if (status != nullptr) *status |= s;
    return pulse;
  }

  /// Armed command: compare ticks of pulse_us(speed_rpm), rounded half up.
  [[nodiscard]] Word command(Scalar speed_rpm, Status* status = nullptr) const noexcept {
    if (error_ != EscConfigError::none) {
      if (status != nullptr) *status |= Status::bad_params;
      return 0u;
    }
    return to_ticks(pulse_us(speed_rpm, status));
  }

 private:
  // pulse_us in [stop_us, max_us], checked to fit below a 16-bit period: the cast is defined.
  [[nodiscard]] Word to_ticks(Scalar pulse_us) const noexcept {
    return static_cast<Word>(pulse_us * ticks_per_us_ + Scalar(0.5));
  }

  Params p_;
  EscConfigError error_;
  Scalar ticks_per_us_ = Scalar(0);
  Word stop_ = 0u;
  std::uint32_t period_ = 0u;
};

/// DShot300 / DShot600. Word = the 16-bit frame.
template <typename Scalar>
class DshotEsc {
 public:
  using Word = std::uint32_t;
  using Params = DshotEscParams<Scalar>;

  explicit DshotEsc(const Params& p) noexcept : p_(p), error_(validate(p)) {
    if (error_ == EscConfigError::none) {
      const std::uint32_t rate = dshot_bit_rate(p_.protocol);
      bit_ticks_ = static_cast<std::uint32_t>(std::floor(p_.timer_clock_hz / static_cast<Scalar>(rate) + Scalar(0.5)));
      one_ticks_ = (3u * bit_ticks_ + 2u) / 4u;  // 3/4 of the bit, rounded half up
      zero_ticks_ = (3u * bit_ticks_ + 4u) / 8u;  // 3/8 of the bit, rounded half up
    }
  }

  [[nodiscard]] EscProtocol protocol() const noexcept { return p_.protocol; }
  [[nodiscard]] EscConfigError config_error() const noexcept { return error_; }
  [[nodiscard]] Status status() const noexcept {
    return error_ == EscConfigError::none ? Status::ok : Status::bad_params;
  }
  [[nodiscard]] const Params& params() const noexcept { return p_; }
  /// Timer counts per bit (auto-reload + 1) and the compare values of a one and a zero bit;
  /// all 0 for a rejected configuration.
  [[nodiscard]] std::uint32_t bit_ticks() const noexcept { return bit_ticks_; }
  [[nodiscard]] std::uint32_t one_ticks() const noexcept { return one_ticks_; }
  [[nodiscard]] std::uint32_t zero_ticks() const noexcept { return zero_ticks_; }

  /// Motor stop: value 0 (telemetry bit clear), frame 0x0000 (0x000F bidirectional).
  [[nodiscard]] Word stop() const noexcept { return dshot_frame(0u, false, p_.bidirectional); }

  /// Armed throttle value in [48, 2047]; NaN -> 48.
  [[nodiscard]] std::uint16_t throttle(Scalar speed_rpm, Status* status = nullptr) const noexcept {
    Status s = Status::ok;
    std::uint16_t value = dshot_throttle_min;
    if (!(speed_rpm > -Scalar(1e30) && speed_rpm < Scalar(1e30))) {
      s |= Status::bad_command;
    } else {
      const Scalar raw = p_.slope_per_rpm * speed_rpm + p_.offset;
      const Scalar lo = Scalar(dshot_throttle_min), hi = Scalar(dshot_throttle_max);
      const Scalar c = raw < lo ? lo : raw > hi ? hi : raw;
      if (c != raw) s |= Status::output_clamped;
      value = static_cast<std::uint16_t>(c + Scalar(0.5));  // c in [48, 2047]: defined
      if (value > dshot_throttle_max) value = dshot_throttle_max;
    }
    if (status != nullptr) *status |= s;
    return value;
  }

  /// Armed command: the frame of throttle(speed_rpm) with the configured telemetry bit.
  [[nodiscard]] Word command(Scalar speed_rpm, Status* status = nullptr) const noexcept {
    if (error_ != EscConfigError::none) {
      if (status != nullptr) *status |= Status::bad_params;
      return 0u;
    }
    return dshot_frame(throttle(speed_rpm, status), p_.telemetry, p_.bidirectional);
  }

  /// The DMA buffer of N frames (Word values, low 16 bits used), MSB first, then the reset
  /// slots at duty 0. A rejected configuration fills every slot with 0 (line low).
  template <std::size_t N>
  void fill(const std::array<Word, N>& frames, DshotDmaBuffer<N>& buffer) const noexcept {
    for (std::size_t bit = 0; bit < dshot_frame_bits; ++bit) {
      const unsigned shift = static_cast<unsigned>(dshot_frame_bits - 1u - bit);
      for (std::size_t c = 0; c < N; ++c) {
        buffer.duty[bit * N + c] = ((frames[c] >> shift) & 1u) != 0u ? one_ticks_ : zero_ticks_;
      }
    }
    for (std::size_t k = dshot_frame_bits * N; k < buffer.duty.size(); ++k) buffer.duty[k] = 0u;
  }

 private:
  Params p_;
  EscConfigError error_;
  std::uint32_t bit_ticks_ = 0u, one_ticks_ = 0u, zero_ticks_ = 0u;
};

/// The words of N ESCs for one step: stop() for all when the motors are off, otherwise
/// command() of scaled_speed(speed, idle_speed, collective_scale) for each (arming.hpp).
template <class Esc, typename Scalar, std::size_t N>
[[nodiscard]] std::array<typename Esc::Word, N> esc_words(const Esc& esc, const ArmingOutput<Scalar>& arming,
                                                          const std::array<Scalar, N>& speed_rpm,
                                                          Scalar idle_speed_rpm, Status* status = nullptr) noexcept {
  std::array<typename Esc::Word, N> words{};
  for (std::size_t s = 0; s < N; ++s) {
    words[s] = arming.motors_on ? esc.command(scaled_speed(speed_rpm[s], idle_speed_rpm, arming.collective_scale), status)
                                : esc.stop();
  }
  return words;
}

}  // namespace quadftc
