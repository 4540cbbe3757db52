#pragma once
/// @file arming.hpp
/// @brief Arming and output state machine between the attitude loop and the ESCs.
///
/// States (docs/integration.md, "Arming"):
/// - esc_hold: after power-up every ESC gets its true zero for esc_hold_s, so it finishes
///   its own start-up (most ESCs need a steady zero signal for 2-3 s before they accept
///   throttle). Arm requests are refused (ArmRefusal::esc_hold).
/// - disarmed: every ESC at its zero. A rising edge of the arm request arms when the
///   configuration is clean, the loop's configuration status is ok, the last step's status
///   has no bit of blocking_status, no failsafe is active, no disarm is requested and the
///   vehicle is level (tilt <= arm_tilt_max_rad). Otherwise the refusal is reported. A
///   request already on when the state was entered must be released first.
/// - ramp: the collective scale goes from 0 to 1 over ramp_s (ESC commands from the idle
///   speed to the loop's), then armed.
/// - armed: the loop's commands pass through.
/// - landing (failsafe land): the scale goes from where it was to 0 over land_s, then
///   disarmed (DisarmCause::landed). Latched: the failsafe clearing does not resume flight.
/// From ramp, armed and landing: a disarm request, a tilt beyond crash_tilt_max_rad for
/// crash_time_s (or a non-finite tilt), or FailsafeAction::disarm disarm at once.
/// FailsafeAction::hold changes nothing here (the firmware skips the step and keeps the
/// last commands).
///
/// The tilt input is cos(tilt) = R33, the vertical component of the body z axis
/// (1 level, 0 on the side, -1 inverted): R33 = 1 - 2 (x^2 + y^2) of the attitude quaternion.
///
/// Bad configuration is rejected, not replaced: validate() names the first bad field, and a
/// machine built from it stays disarmed (ArmRefusal::bad_config, Status::bad_params).
/// Eigen-free, templated on Scalar, no heap, noexcept.

#include <cmath>
#include <cstdint>

#include "quadftc/failsafe.hpp"
#include "quadftc/status.hpp"

namespace quadftc {

enum class ArmState : std::uint8_t { esc_hold, disarmed, ramp, armed, landing };

/// Why an arm request was refused (none: not refused, or no request).
enum class ArmRefusal : std::uint8_t {
  none,
  bad_config,            ///< the arming configuration was rejected (config_error())
  esc_hold,              ///< the ESC start-up hold has not finished
  request_not_released,  ///< the request was already on; release it and request again
  disarm_requested,      ///< the disarm request is on at the same time
  loop_config,           ///< the attitude loop's status() is not ok (bad configuration)
  step_status,           ///< the last step raised a bit of blocking_status
  failsafe,              ///< a failsafe action is active
  not_level,             ///< tilt above arm_tilt_max_rad, or not finite
};

/// Why the machine disarmed this update (none: it did not).
enum class DisarmCause : std::uint8_t { none, request, crash_tilt, failsafe, landed };

template <typename Scalar>
struct ArmingConfig {
  Scalar esc_hold_s = Scalar(3);             ///< zero after power-up, >= 2 s
  Scalar ramp_s = Scalar(1);                 ///< collective ramp-up, (0, 10] s
  Scalar land_s = Scalar(3);                 ///< failsafe ramp-down, (0, 30] s
  Scalar arm_tilt_max_rad = Scalar(0.1745);  ///< level enough to arm (10 deg), (0, crash limit)
  Scalar crash_tilt_max_rad = Scalar(1.0472);  ///< beyond this: crashed (60 deg), below pi
  Scalar crash_time_s = Scalar(0.1);         ///< tilt beyond the crash limit this long, [0, 1] s
  Scalar max_dt_s = Scalar(0.02);            ///< a longer update counts as this long, (0, 0.1]
  /// Step status bits that block arming: the sensor or state was bad on the last step.
  std::uint32_t blocking_status = bits(Status::gyro_rejected | Status::accel_rejected | Status::gyro_saturated |
                                       Status::bad_dt | Status::bad_state | Status::bad_params |
                                       Status::bad_command);
};

enum class ArmingConfigError : std::uint8_t {
  none,
  esc_hold_s,
  ramp_s,
  land_s,
  arm_tilt_max_rad,
  crash_tilt_max_rad,
  crash_time_s,
  max_dt_s,
};

template <typename Scalar>
[[nodiscard]] inline ArmingConfigError validate(const ArmingConfig<Scalar>& c) noexcept {
  // Each test is written so that NaN fails it.
  if (!(c.esc_hold_s >= Scalar(2) && c.esc_hold_s <= Scalar(60))) return ArmingConfigError::esc_hold_s;
  if (!(c.ramp_s > Scalar(0) && c.ramp_s <= Scalar(10))) return ArmingConfigError::ramp_s;
  if (!(c.land_s > Scalar(0) && c.land_s <= Scalar(30))) return ArmingConfigError::land_s;
  if (!(c.crash_tilt_max_rad > Scalar(0) && c.crash_tilt_max_rad < Scalar(3.14159))) {
    return ArmingConfigError::crash_tilt_max_rad;
  }
  if (!(c.arm_tilt_max_rad > Scalar(0) && c.arm_tilt_max_rad < c.crash_tilt_max_rad)) {
    return ArmingConfigError::arm_tilt_max_rad;
  }
  if (!(c.crash_time_s >= Scalar(0) && c.crash_time_s <= Scalar(1))) return ArmingConfigError::crash_time_s;
  if (!(c.max_dt_s > Scalar(0) && c.max_dt_s <= Scalar(0.1))) return ArmingConfigError::max_dt_s;
  return ArmingConfigError::none;
}

/// What the machine looks at, once per control step.
template <typename Scalar>
struct ArmingInputs {
  bool arm_request = false;     ///< level of the arm switch (acts on its rising edge)
  bool disarm_request = false;  ///< level of the disarm switch (kill)
  Status loop_config = Status::ok;  ///< AttitudeLoop::status()
  Status step_status = Status::ok;  ///< StepResult::status of the last step
  FailsafeAction failsafe = FailsafeAction::none;
  Scalar tilt_cos = Scalar(1);  ///< R33 of the attitude estimate
  Scalar dt_s = Scalar(0);      ///< time since the previous update
};

/// What the output stage does this step.
template <typename Scalar>
struct ArmingOutput {
  ArmState state = ArmState::esc_hold;
  bool motors_on = false;             ///< false: every ESC at its zero
  Scalar collective_scale = Scalar(0);  ///< in [0, 1]; 0 when the motors are off
  ArmRefusal refusal = ArmRefusal::none;
  DisarmCause disarm = DisarmCause::none;
  bool armed_now = false;  ///< entered ramp this update: reset the controller's memory
};

/// The ESC speed of one rotor for a collective scale: idle + scale (command - idle), i.e.
/// between the idle speed and the loop's command (the idle speed when scale is 0).
template <typename Scalar>
[[nodiscard]] constexpr Scalar scaled_speed(Scalar command, Scalar idle, Scalar scale) noexcept {
  return idle + scale * (command - idle);
}

template <typename Scalar>
class ArmingStateMachine {
 public:
  explicit ArmingStateMachine(const ArmingConfig<Scalar>& config = {}) noexcept
      : config_(config), error_(validate(config)) {
    if (error_ == ArmingConfigError::none) {
      arm_cos_min_ = std::cos(config_.arm_tilt_max_rad);
      crash_cos_min_ = std::cos(config_.crash_tilt_max_rad);
    }
  }

  [[nodiscard]] ArmingConfigError config_error() const noexcept { return error_; }
  [[nodiscard]] Status status() const noexcept {
    return error_ == ArmingConfigError::none ? Status::ok : Status::bad_params;
  }
  [[nodiscard]] ArmState state() const noexcept { return state_; }
  [[nodiscard]] const ArmingConfig<Scalar>& config() const noexcept { return config_; }

  /// One update per control step.
  [[nodiscard]] ArmingOutput<Scalar> update(const ArmingInputs<Scalar>& in) noexcept {
    ArmingOutput<Scalar> out;
    const bool edge = in.arm_request && !arm_was_on_;
    arm_was_on_ = in.arm_request;
    // Non-finite or non-positive dt advances no timer; a long one counts as max_dt_s.
    const Scalar dt = !(in.dt_s > Scalar(0) && in.dt_s < Scalar(1e30)) ? Scalar(0)
                      : in.dt_s > config_.max_dt_s                      ? config_.max_dt_s
                                                                        : in.dt_s;
    if (error_ != ArmingConfigError::none) {
      out.refusal = in.arm_request ? ArmRefusal::bad_config : ArmRefusal::none;
      return finish(out);
    }
    switch (state_) {
      case ArmState::esc_hold:
        timer_s_ += dt;
        if (timer_s_ >= config_.esc_hold_s) {
          enter(ArmState::disarmed);
        } else if (in.arm_request) {
          out.refusal = ArmRefusal::esc_hold;  // still on after the hold: must be released
        }
        break;
      case ArmState::disarmed:
        if (edge) {
          out.refusal = refusal(in);
          if (out.refusal == ArmRefusal::none) {
            enter(ArmState::ramp);
            out.armed_now = true;
          } else {
            last_refusal_ = out.refusal;
            refused_ = true;
          }
        } else if (in.arm_request) {
          out.refusal = refused_ ? last_refusal_ : ArmRefusal::request_not_released;
        }
        break;
      case ArmState::ramp:
      case ArmState::armed:
      case ArmState::landing:
        out.disarm = disarm_cause(in, dt);
        if (out.disarm != DisarmCause::none) {
          enter(ArmState::disarmed);
        } else if (state_ != ArmState::landing && in.failsafe == FailsafeAction::land) {
          state_ = ArmState::landing;  // keeps the current scale and ramps it down
        } else {
          advance(dt);
          if (state_ == ArmState::landing && !(scale_ > Scalar(0))) {
            out.disarm = DisarmCause::landed;
            enter(ArmState::disarmed);
          }
        }
        break;
    }
    if (!in.arm_request) {
      refused_ = false;
      last_refusal_ = ArmRefusal::none;
    }
    return finish(out);
  }

 private:
  void enter(ArmState s) noexcept {
    state_ = s;
    timer_s_ = Scalar(0);
    crash_timer_s_ = Scalar(0);
    scale_ = Scalar(0);
  }

  [[nodiscard]] ArmRefusal refusal(const ArmingInputs<Scalar>& in) const noexcept {
    if (in.disarm_request) return ArmRefusal::disarm_requested;
    if (!is_ok(in.loop_config)) return ArmRefusal::loop_config;
    if ((bits(in.step_status) & config_.blocking_status) != 0u) return ArmRefusal::step_status;
    if (in.failsafe != FailsafeAction::none) return ArmRefusal::failsafe;
    if (!(in.tilt_cos >= arm_cos_min_ && in.tilt_cos <= Scalar(1.001))) return ArmRefusal::not_level;
    return ArmRefusal::none;
  }

  [[nodiscard]] DisarmCause disarm_cause(const ArmingInputs<Scalar>& in, Scalar dt) noexcept {
    if (in.disarm_request) return DisarmCause::request;
    if (in.failsafe == FailsafeAction::disarm) return DisarmCause::failsafe;
    if (in.tilt_cos >= crash_cos_min_) {  // false for NaN: a lost estimate counts as a crash
      crash_timer_s_ = Scalar(0);
    } else {
      crash_timer_s_ += dt;
      if (crash_timer_s_ >= config_.crash_time_s) return DisarmCause::crash_tilt;
    }
    return DisarmCause::none;
  }

  void advance(Scalar dt) noexcept {
    if (state_ == ArmState::ramp) {
      timer_s_ += dt;
      scale_ = timer_s_ / config_.ramp_s;
      if (!(scale_ < Scalar(1))) {
        scale_ = Scalar(1);
        state_ = ArmState::armed;
      }
    } else if (state_ == ArmState::landing) {
      scale_ -= dt / config_.land_s;
      if (!(scale_ > Scalar(0))) scale_ = Scalar(0);
    }
  }

  [[nodiscard]] ArmingOutput<Scalar> finish(ArmingOutput<Scalar>& out) const noexcept {
    out.state = state_;
    out.motors_on = state_ == ArmState::ramp || state_ == ArmState::armed || state_ == ArmState::landing;
    out.collective_scale = out.motors_on ? scale_ : Scalar(0);
    return out;
  }

  ArmingConfig<Scalar> config_;
  ArmingConfigError error_;
  Scalar arm_cos_min_ = Scalar(2);  // unreachable: refuses until a valid config sets it
  Scalar crash_cos_min_ = Scalar(2);
  ArmState state_ = ArmState::esc_hold;
  Scalar timer_s_ = Scalar(0);
  Scalar crash_timer_s_ = Scalar(0);
  Scalar scale_ = Scalar(0);
  bool arm_was_on_ = true;  // a request on at power-up must be released first
  bool refused_ = false;
  ArmRefusal last_refusal_ = ArmRefusal::none;
};

}  // namespace quadftc
