#pragma once
/// @file sim/motors.hpp
/// @brief First-order rotor speed lag with separate spin-up and spin-down time constants,
/// speed limits, and a zero-order hold of the speed command.
///
/// Conventions: speeds in the unit of the thrust coefficient (rpm for the paper's presets),
/// squared speeds in that unit squared; time constants in seconds. Rotor s follows
///   Omega_dot = (Omega_cmd - Omega) / tau,  tau = tau_up if Omega_cmd > Omega else tau_down,
/// as the Gazebo multicopter motor model does (its default 12.5 ms up / 25 ms down). With a
/// held command the direction cannot change within a step, so the exponential update below
/// is the exact solution.

#include <cmath>

#include "quadftc/mixer.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// Rotor lag and limits.
template <typename Scalar>
struct MotorParams {
  Scalar time_constant_up_s;    ///< lag when speeding up
  Scalar time_constant_down_s;  ///< lag when slowing down
  Scalar speed_min;             ///< lowest speed the ESC holds [rpm]
  Scalar speed_max;             ///< highest speed the rotor reaches [rpm]
};

/// Gazebo's default lags with the given speed range.
template <typename Scalar>
[[nodiscard]] constexpr MotorParams<Scalar> gazebo_motor_lag(Scalar speed_min, Scalar speed_max) noexcept {
  MotorParams<Scalar> p{};
  p.time_constant_up_s = Scalar(0.0125);
  p.time_constant_down_s = Scalar(0.025);
  p.speed_min = speed_min;
  p.speed_max = speed_max;
  return p;
}

/// N rotors with first-order lag.
/// Invariant: every speed and command stays finite and inside [speed_min, speed_max].
template <typename Scalar, int N>
class RotorBank {
 public:
  using Vector = RotorVector<Scalar, N>;

  explicit RotorBank(const MotorParams<Scalar>& params) noexcept
      : params_(params), speed_(Vector::Constant(params.speed_min)), command_(Vector::Constant(params.speed_min)) {}

  /// Hold a new command, given as squared speeds (the allocator's output). Values are
  /// clamped to the speed range; a non-finite value is replaced by the minimum speed and
  /// reported as Status::bad_command.
  [[nodiscard]] Status command_squared(const Vector& omega_sq) noexcept {
    Status status = Status::ok;
    for (int s = 0; s < N; ++s) {
      const Scalar v = omega_sq(s);
      if (!std::isfinite(v)) {
        command_(s) = params_.speed_min;
        status |= Status::bad_command;
        continue;
      }
      command_(s) = clamp(std::sqrt(v > Scalar(0) ? v : Scalar(0)), params_.speed_min, params_.speed_max);
    }
    return status;
  }

  /// Set the speeds and commands directly (initial condition, e.g. hover).
  /// Scale the held command by factor >= 0 per rotor, after the limits (a motor that cannot
  /// reach its command: plant.hpp's motor faults). A non-finite or negative factor stops it.
  void scale_command(const Vector& factor) noexcept {
    for (int s = 0; s < N; ++s) command_(s) *= factor(s) >= Scalar(0) ? factor(s) : Scalar(0);
  }

  void reset(const Vector& speed) noexcept {
    for (int s = 0; s < N; ++s) {
      speed_(s) = std::isfinite(speed(s)) ? clamp(speed(s), params_.speed_min, params_.speed_max) : params_.speed_min;
    }
    command_ = speed_;
  }

  /// Advance the lag by dt [s] under the held command (exact solution).
  void advance(Scalar dt) noexcept {
    if (!(dt > Scalar(0))) return;
    if (dt != cached_dt_) {
      cached_dt_ = dt;
      gain_up_ = Scalar(1) - std::exp(-dt / params_.time_constant_up_s);
      gain_down_ = Scalar(1) - std::exp(-dt / params_.time_constant_down_s);
    }
    for (int s = 0; s < N; ++s) {
      const Scalar error = command_(s) - speed_(s);
      speed_(s) += (error > Scalar(0) ? gain_up_ : gain_down_) * error;
    }
  }

  [[nodiscard]] const Vector& speed() const noexcept { return speed_; }
  [[nodiscard]] const Vector& command() const noexcept { return command_; }
  [[nodiscard]] Vector speed_squared() const noexcept { return speed_.cwiseAbs2(); }
  [[nodiscard]] const MotorParams<Scalar>& params() const noexcept { return params_; }

 private:
  MotorParams<Scalar> params_;
  Vector speed_;
  Vector command_;
  Scalar cached_dt_ = Scalar(-1);
  Scalar gain_up_ = Scalar(0);
  Scalar gain_down_ = Scalar(0);
};

}  // namespace quadftc::sim
