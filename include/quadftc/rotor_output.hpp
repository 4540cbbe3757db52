#pragma once
/// @file rotor_output.hpp
/// @brief Squared rotor speed -> rotor speed -> ESC pulse width -> timer compare ticks.
///
/// Conventions:
/// - Rotor speed is in the unit of the speed limits and of the PWM slope (rpm for the
///   paper presets); squared speed is that unit squared (rpm^2), as the allocator outputs it.
/// - Pulse width in microseconds: P_w = slope * Omega + offset (eq. (35) of the paper).
/// - Compare ticks are counts of the PWM timer clock: ticks = round(P_w * clock_hz * 1e-6),
///   rounded half up, for a timer whose compare register sets the high time of the pulse.
///
/// The forward chain (in the 1 kHz step) costs, per rotor, one VSQRT, a max/min pair and two
/// multiply-adds, without branches: eq. (35) and the tick conversion are folded into one line,
/// ticks = round(k_s Omega + k_0) with k_s = slope * clock * 1e-6 and
/// k_0 = offset * clock * 1e-6 + 1/2, computed once at construction. Only what the step uses
/// is stored; the inverse maps (analysis, telemetry) divide.
///
/// Bad data: a negative or non-finite squared speed gives the minimum speed and
/// Status::bad_command; a speed outside [min, max] is clamped with Status::output_clamped.
/// Bad parameters (PwmParams::validate(speed_min, speed_max): non-positive or non-finite
/// slope or clock, non-finite offset, limits not 0 <= min < max, a negative pulse at the
/// minimum speed, or a tick count that would not fit 32 bits) are refused, never replaced
/// (docs/design.md §10): every parameter stays 0, so every command is speed 0, pulse 0 us,
/// 0 ticks (no pulse: an ESC does not arm); status() and every command report
/// Status::bad_params, and config_errors() names the fields.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "quadftc/params.hpp"
#include "quadftc/presets.hpp"  // kept for callers that reach the presets through this header
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// One rotor's command.
template <typename Scalar>
struct RotorCommand {
  Scalar speed = Scalar(0);           ///< Omega, clamped to [min, max] (rpm for the paper presets)
  Scalar pulse_width_us = Scalar(0);  ///< P_w, eq. (35)
  std::uint32_t compare_ticks = 0u;   ///< P_w in timer clock counts, rounded
  Status status = Status::ok;         ///< output_clamped, bad_command, bad_params
};

/// Commands of N rotors, and the OR of their statuses.
template <typename Scalar, int N>
struct RotorCommands {
  Eigen::Matrix<Scalar, N, 1> speed;
  Eigen::Matrix<Scalar, N, 1> pulse_width_us;
  std::array<std::uint32_t, static_cast<std::size_t>(N)> compare_ticks{};
  std::uint32_t clamped = 0u;  ///< bit s: rotor s was clamped or replaced by the minimum
  Status status = Status::ok;
};

/// Rotor speed to ESC pulse and timer ticks, from PwmParams and the rotor speed limits.
/// Invariant: every output is finite; speeds lie in [speed_min(), speed_max()], pulse
/// widths in [pulse_width_us(speed_min()), pulse_width_us(speed_max())].
template <typename Scalar>
class RotorOutput {
 public:
  /// @param pwm  eq. (35) map and timer clock
  /// @param speed_min, speed_max  rotor speed limits (rpm for the paper presets)
  RotorOutput(const PwmParams<Scalar>& pwm, Scalar speed_min, Scalar speed_max) noexcept
      : errors_(pwm.validate(speed_min, speed_max)) {
    if (!is_valid(errors_)) {
      // Refused: every parameter stays 0, so every command is speed 0, pulse 0 us, 0 ticks.
      status_ = Status::bad_params;
      return;
    }
    slope_ = pwm.slope_us_per_rpm;
    offset_ = pwm.offset_us;
    clock_hz_ = pwm.timer_clock_hz;
    speed_min_ = speed_min;
    speed_max_ = speed_max;
    const Scalar ticks_per_us = clock_hz_ / Scalar(1e6);
    tick_slope_ = slope_ * ticks_per_us;
    tick_offset_ = offset_ * ticks_per_us + Scalar(0.5);
    tick_min_ = to_ticks(pulse_width_us(speed_min_));
    tick_max_ = to_ticks(pulse_width_us(speed_max_));
  }

  /// Limits taken from VehicleParams::rotor_speed_min / rotor_speed_max.
  RotorOutput(const PwmParams<Scalar>& pwm, const VehicleParams<Scalar>& vehicle) noexcept
      : RotorOutput(pwm, vehicle.rotor_speed_min, vehicle.rotor_speed_max) {}

  /// Status::bad_params when the configuration was refused, Status::ok otherwise.
  [[nodiscard]] Status status() const noexcept { return status_; }
  /// The fields PwmParams::validate(speed_min, speed_max) named at construction.
  [[nodiscard]] PwmField config_errors() const noexcept { return errors_; }

  [[nodiscard]] Scalar speed_min() const noexcept { return speed_min_; }
  [[nodiscard]] Scalar speed_max() const noexcept { return speed_max_; }
  /// The parameters in use (all 0 when the configuration was refused).
  [[nodiscard]] PwmParams<Scalar> pwm() const noexcept {
    PwmParams<Scalar> p{};
    p.slope_us_per_rpm = slope_;
    p.offset_us = offset_;
    p.timer_clock_hz = clock_hz_;
    return p;
  }

  /// Every rotor at speed_min(), its pulse and ticks, with status() (bad_params when the
  /// configuration was refused: then speed 0, pulse 0 us, 0 ticks, i.e. no pulse at all).
  /// What AttitudeLoop commands when any stage's configuration is invalid.
  template <int N>
  [[nodiscard]] RotorCommands<Scalar, N> minimum_command() const noexcept {
    static_assert(N > 0 && N <= 32, "rotor output: between 1 and 32 rotors");
    RotorCommands<Scalar, N> out;
    out.speed.setConstant(speed_min_);
    out.pulse_width_us.setConstant(pulse_width_us(speed_min_));
    out.compare_ticks.fill(ticks_from_speed(speed_min_));
    out.clamped = 0u;
    out.status = status_;
    return out;
  }

  /// Squared speed -> speed = sqrt, clamped to [min, max]; bad input -> min.
  [[nodiscard]] Scalar speed_from_squared(Scalar speed_sq, Status* status = nullptr) const noexcept {
    Status s = status_;
    Scalar speed = speed_min_;
    if (!(std::isfinite(speed_sq) && speed_sq >= Scalar(0))) {
      s |= Status::bad_command;
    } else {
      const Scalar raw = std::sqrt(speed_sq);
      speed = clamp(raw, speed_min_, speed_max_);
      if (speed != raw) s |= Status::output_clamped;
    }
    if (status != nullptr) *status |= s;
    return speed;
  }

  /// Speed -> pulse width [us], P_w = slope * Omega + offset (not clamped).
  /// @note Eq. (35) of the paper.
  [[nodiscard]] Scalar pulse_width_us(Scalar speed) const noexcept { return slope_ * speed + offset_; }

  /// Pulse width [us] -> timer compare ticks, rounded half up. Pulses outside the range
  /// of [min, max] speed are clamped to it (Status::output_clamped); NaN gives the minimum.
  [[nodiscard]] std::uint32_t compare_ticks(Scalar pulse_us, Status* status = nullptr) const noexcept {
    const Scalar lo = pulse_width_us(speed_min_), hi = pulse_width_us(speed_max_);
    const Scalar p = clamp(pulse_us, lo, hi);
    if (status != nullptr && p != pulse_us) *status |= Status::output_clamped;
    return to_ticks(p);
  }

  /// The whole chain for one rotor: speed_from_squared, eq. (35), and the ticks of the
  /// folded line (the ticks of the pulse width, up to float rounding of the fold).
  [[nodiscard]] RotorCommand<Scalar> command(Scalar speed_sq) const noexcept {
    RotorCommand<Scalar> c;
    c.status = Status::ok;
    c.speed = speed_from_squared(speed_sq, &c.status);
    c.pulse_width_us = pulse_width_us(c.speed);
    c.compare_ticks = ticks_from_speed(c.speed);  // in range: the speed is clamped
    return c;
  }

  /// The whole chain for N rotors.
  template <int N>
  [[nodiscard]] RotorCommands<Scalar, N> command(const Eigen::Matrix<Scalar, N, 1>& speed_sq) const noexcept {
    static_assert(N > 0 && N <= 32, "rotor output: between 1 and 32 rotors");
    RotorCommands<Scalar, N> out;
    std::uint32_t bad = 0u;
    std::uint32_t clipped = 0u;
    for (int s = 0; s < N; ++s) {
      // The branch-free form of speed_from_squared: x is usable when clamping it to
      // [0, max finite] leaves it unchanged (false for a negative x, infinity and NaN; -0 is
      // a valid zero), so the clamped value is always a valid VSQRT argument; an unusable x
      // takes the minimum speed.
      const Scalar x = speed_sq(s);
      const Scalar safe = detail::clamp_branchless(x, Scalar(0), std::numeric_limits<Scalar>::max());
      const bool usable = safe == x;
      const Scalar raw = detail::sqrt_non_negative(safe);
      const Scalar clamped = detail::clamp_branchless(raw, speed_min_, speed_max_);
      const Scalar speed = usable ? clamped : speed_min_;
      const auto bit = std::uint32_t{1} << static_cast<unsigned>(s);
      bad |= usable ? 0u : bit;
      clipped |= clamped != raw ? bit : 0u;
      out.speed(s) = speed;
      out.pulse_width_us(s) = pulse_width_us(speed);
      out.compare_ticks[static_cast<std::size_t>(s)] = ticks_from_speed(speed);
    }
    clipped &= ~bad;
    out.clamped = bad | clipped;
    out.status = status_;
    if (bad != 0u) out.status |= Status::bad_command;
    if (clipped != 0u) out.status |= Status::output_clamped;
    return out;
  }

  // Inverse maps (analysis, logging, telemetry; not clamped).

  /// Timer compare ticks -> pulse width [us].
  [[nodiscard]] Scalar pulse_width_from_ticks(std::uint32_t ticks) const noexcept {
    return clock_hz_ > Scalar(0) ? static_cast<Scalar>(ticks) * (Scalar(1e6) / clock_hz_) : Scalar(0);
  }
  /// Pulse width [us] -> speed, the inverse of eq. (35).
  [[nodiscard]] Scalar speed_from_pulse_width(Scalar pulse_us) const noexcept {
    return slope_ > Scalar(0) ? (pulse_us - offset_) / slope_ : Scalar(0);
  }
  /// Speed -> squared speed.
  [[nodiscard]] static constexpr Scalar squared(Scalar speed) noexcept { return speed * speed; }

 private:
  [[nodiscard]] std::uint32_t to_ticks(Scalar pulse_us) const noexcept {
    // pulse_us is in the checked range, so the product is in [0, 4e9): the cast is defined.
    return static_cast<std::uint32_t>(pulse_us * (clock_hz_ / Scalar(1e6)) + Scalar(0.5));
  }
  /// Eq. (35) and the tick conversion as one multiply-add (speed in [min, max]), kept in
  /// the ticks of the [min, max] pulse widths: the fold rounds differently from the two-step
  /// conversion and can land one tick outside at the ends of the range. The sum is at least
  /// about 1/2 (pulse_width_us(speed_min) >= 0 is a validated precondition), so the cast is
  /// defined.
  [[nodiscard]] std::uint32_t ticks_from_speed(Scalar speed) const noexcept {
    const auto t = static_cast<std::uint32_t>(speed * tick_slope_ + tick_offset_);
    return std::min(std::max(t, tick_min_), tick_max_);
  }

  Scalar slope_ = Scalar(0);
  Scalar offset_ = Scalar(0);
  Scalar clock_hz_ = Scalar(0);
  Scalar speed_min_ = Scalar(0);
  Scalar speed_max_ = Scalar(0);
  Scalar tick_slope_ = Scalar(0);   ///< slope * clock * 1e-6 [ticks per rpm]
  Scalar tick_offset_ = Scalar(0);  ///< offset * clock * 1e-6 + 1/2 [ticks], rounding half up
  std::uint32_t tick_min_ = 0u;     ///< ticks of pulse_width_us(speed_min)
  std::uint32_t tick_max_ = 0u;     ///< ticks of pulse_width_us(speed_max)
  PwmField errors_ = PwmField::none;
  Status status_ = Status::ok;
};

using RotorOutputf = RotorOutput<float>;
using RotorOutputd = RotorOutput<double>;

}  // namespace quadftc
