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
/// The forward chain (in the 1 kHz step) costs one sqrt, two clamps and two multiply-adds
/// per rotor: the reciprocals of the inverse maps are computed once, at construction.
///
/// Bad data: a negative or non-finite squared speed gives the minimum speed and
/// Status::bad_command; a speed outside [min, max] is clamped with Status::output_clamped.
/// Bad parameters (PwmParams::validate(speed_min, speed_max): non-positive or non-finite
/// slope or clock, non-finite offset, limits not 0 <= min < max, a negative pulse at the
/// minimum speed, or a tick count that would not fit 32 bits) are refused, never replaced
/// (docs/design.md §10): every parameter stays 0, so every command is speed 0, pulse 0 us,
/// 0 ticks (no pulse: an ESC does not arm); status() and every command report
/// Status::bad_params, and config_errors() names the fields.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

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
    ticks_per_us_ = clock_hz_ / Scalar(1e6);
    us_per_tick_ = Scalar(1) / ticks_per_us_;
    rpm_per_us_ = Scalar(1) / slope_;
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
    out.compare_ticks.fill(to_ticks(pulse_width_us(speed_min_)));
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

  /// The whole chain for one rotor.
  [[nodiscard]] RotorCommand<Scalar> command(Scalar speed_sq) const noexcept {
    RotorCommand<Scalar> c;
    c.status = Status::ok;
    c.speed = speed_from_squared(speed_sq, &c.status);
    c.pulse_width_us = pulse_width_us(c.speed);
    c.compare_ticks = to_ticks(c.pulse_width_us);  // in range: the speed is clamped
    return c;
  }

  /// The whole chain for N rotors.
  template <int N>
  [[nodiscard]] RotorCommands<Scalar, N> command(const Eigen::Matrix<Scalar, N, 1>& speed_sq) const noexcept {
    static_assert(N > 0 && N <= 32, "rotor output: between 1 and 32 rotors");
    RotorCommands<Scalar, N> out;
    out.clamped = 0;
    out.status = status_;
    for (int s = 0; s < N; ++s) {
      const RotorCommand<Scalar> c = command(speed_sq(s));
      out.speed(s) = c.speed;
      out.pulse_width_us(s) = c.pulse_width_us;
      out.compare_ticks[static_cast<std::size_t>(s)] = c.compare_ticks;
      if (has(c.status, Status::output_clamped | Status::bad_command)) {
        out.clamped |= std::uint32_t{1} << static_cast<unsigned>(s);
      }
      out.status |= c.status;
    }
    return out;
  }

  // Inverse maps (analysis, logging, telemetry; not clamped).

  /// Timer compare ticks -> pulse width [us].
  [[nodiscard]] Scalar pulse_width_from_ticks(std::uint32_t ticks) const noexcept {
    return static_cast<Scalar>(ticks) * us_per_tick_;
  }
  /// Pulse width [us] -> speed, the inverse of eq. (35).
  [[nodiscard]] Scalar speed_from_pulse_width(Scalar pulse_us) const noexcept {
    return (pulse_us - offset_) * rpm_per_us_;
  }
  /// Speed -> squared speed.
  [[nodiscard]] static constexpr Scalar squared(Scalar speed) noexcept { return speed * speed; }

 private:
  [[nodiscard]] std::uint32_t to_ticks(Scalar pulse_us) const noexcept {
    // pulse_us is in the checked range, so the product is in [0, 4e9): the cast is defined.
    return static_cast<std::uint32_t>(pulse_us * ticks_per_us_ + Scalar(0.5));
  }

  PwmField errors_ = PwmField::none;
  Scalar slope_ = Scalar(0);
  Scalar offset_ = Scalar(0);
  Scalar clock_hz_ = Scalar(0);
  Scalar speed_min_ = Scalar(0);
  Scalar speed_max_ = Scalar(0);
  Scalar ticks_per_us_ = Scalar(0);
  Scalar us_per_tick_ = Scalar(0);
  Scalar rpm_per_us_ = Scalar(0);
  Status status_ = Status::ok;
};

using RotorOutputf = RotorOutput<float>;
using RotorOutputd = RotorOutput<double>;

}  // namespace quadftc
