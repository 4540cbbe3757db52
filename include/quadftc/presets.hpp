#pragma once
/// @file presets.hpp
/// @brief The paper's testbed (Table 1), its gains (Table 2) and its PWM map (eq. 35) as
/// named constexpr presets.
///
/// Units as in params.hpp: SI, rotor speed in rpm, squared speed in rpm^2 for the paper's
/// presets; the RflySim X450 section at the end uses rad/s (stated there).

#include "quadftc/params.hpp"

namespace quadftc::presets {

/// Table 1 of the paper, with the 0..14,000 rpm rotor range of Section 6.
template <typename Scalar>
[[nodiscard]] constexpr VehicleParams<Scalar> paper_testbed() noexcept {
  return VehicleParams<Scalar>{
      Scalar(0.308),                                        // mass_kg
      {Scalar(1.04e-3), Scalar(9.75e-4), Scalar(1.60e-3)},  // inertia_kgm2
      Scalar(0.115),                                        // arm_length_m
      Scalar(5.21e-9),                                      // thrust_coeff [N/rpm^2]
      Scalar(4.75e-11),                                     // torque_coeff [N m/rpm^2]
      Scalar(9.80665),                                      // gravity_mps2
      Scalar(0),                                            // rotor_speed_min [rpm]
      Scalar(14000),                                        // rotor_speed_max [rpm]
  };
}

/// Table 2 of the paper, as published (DESIGN.md §7.2-7.3: with SI units and rpm these
/// gains saturate the rotors almost always).
template <typename Scalar>
[[nodiscard]] constexpr BacksteppingGains<Scalar> paper_gains() noexcept {
  return BacksteppingGains<Scalar>{
      Scalar(1.0),                                              // c1
      Scalar(790000.0),                                         // c2
      {Scalar(1.0), Scalar(1.0), Scalar(1.0), Scalar(1.0)},     // d
      {Scalar(1.0), Scalar(4200.0), Scalar(4200.0), Scalar(4200.0)},  // k
  };
}

/// Table 2's adaptation gains, with Theta = [0, 0.9] (DESIGN.md §7.1: the paper's [0, 1]
/// lets a column of B_hat vanish).
template <typename Scalar>
[[nodiscard]] constexpr AdaptationGains<Scalar> paper_adaptation() noexcept {
  return AdaptationGains<Scalar>{
      {Scalar(1e-6), Scalar(1e-6), Scalar(1e-6), Scalar(1e-6)},
      {Scalar(1e-6), Scalar(1e-6), Scalar(1e-6), Scalar(1e-6)},
      Scalar(0),
      Scalar(0.9),
  };
}

/// Eq. (35): P_w [us] = 9.857e-4 Omega [rpm] + 4.584, fitted to 7-19 us pulses. The timer
/// clock is an STM32F722 APB timer at 108 MHz (TIMxCLK = 2 x PCLK1 at 216 MHz SYSCLK).
template <typename Scalar>
[[nodiscard]] constexpr PwmParams<Scalar> paper_pwm() noexcept {
  return PwmParams<Scalar>{Scalar(9.857e-4), Scalar(4.584), Scalar(108e6)};
}

/// Backstepping gains for the paper's testbed within its rotor authority (docs/theory.md,
/// "Tuned preset"). Linearised per axis (r ~ phi / 2): phi_ddot + (k + d/2) phi_dot +
/// (c2 + k d)/2 phi = 0, independent of J. Roll/pitch: omega_n = 16 rad/s, zeta = 0.98;
/// yaw: omega_n = 3.6 rad/s, zeta = 0.83; altitude: omega_n = 1.7 rad/s, zeta = 0.87.
template <typename Scalar>
[[nodiscard]] constexpr BacksteppingGains<Scalar> tuned_gains() noexcept {
  return BacksteppingGains<Scalar>{
      Scalar(1),                                            // c1
      Scalar(16),                                           // c2
      {Scalar(1), Scalar(31), Scalar(31), Scalar(2)},       // d
      {Scalar(2), Scalar(16), Scalar(16), Scalar(5)},       // k
  };
}

/// Adaptation gains for tuned_gains (docs/theory.md): after a 20 % roll/pitch-rotor fault at
/// hover theta_rho_hat covers about 60 % of the way in 1 s; a healthy 20 deg tilt recovery
/// moves it by less than 0.05. Theta = [0, 0.9].
template <typename Scalar>
[[nodiscard]] constexpr AdaptationGains<Scalar> tuned_adaptation() noexcept {
  return AdaptationGains<Scalar>{
      {Scalar(1.5e-3), Scalar(1.5e-3), Scalar(1.5e-3), Scalar(1.5e-3)},
      {Scalar(0.2), Scalar(0.2), Scalar(0.2), Scalar(0.2)},
      Scalar(0),
      Scalar(0.9),
  };
}

/// PID baseline with the same linear roll/pitch/yaw/altitude bandwidth as tuned_gains,
/// plus a bounded integrator (docs/theory.md).
template <typename Scalar>
[[nodiscard]] constexpr PidGains<Scalar> tuned_pid() noexcept {
  return PidGains<Scalar>{
      {Scalar(256), Scalar(256), Scalar(13)},   // kp [1/s^2]
      {Scalar(512), Scalar(512), Scalar(6.5)},  // ki [1/s^3]
      {Scalar(31.5), Scalar(31.5), Scalar(6)},  // kd [1/s]
      {Scalar(30), Scalar(30), Scalar(3)},      // integral_limit [rad/s^2]
      Scalar(3),                                // kp_z [1/s^2]
      Scalar(3),                                // kd_z [1/s]
  };
}

// ---------------------------------------------------------------------------------------
// RflySim X450 (the vehicle of the RflyMAD fault logs), docs/rotor_loss.md "Vehicle".
//
// Source: the RflySim multicopter model parameters (RflySim `Init.m` of the Droneyee X450
// model) used for the RflyMAD dataset simulations (Le et al., "RflyMAD: A Dataset for
// Multicopter Fault Detection and Health Assessment", arXiv 2311.11340).
// Units: SI, and ROTOR SPEED IN rad/s (not rpm as the paper presets): rho in N/(rad/s)^2,
// kappa in N m/(rad/s)^2, squared speeds in (rad/s)^2, the PWM slope in us per rad/s.
// Frame: quad X in PX4's motor order, mixer.hpp x_frame() / x_mixer() (index s = PX4 motor
// s + 1: 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW).

/// Throttle at and below which the RflySim ESC model stops the rotor: sigma = 0.05, i.e.
/// 1050 us; above it omega = 1197.53 sigma + 238.2 rad/s with sigma = (PWM - 1000 us) / 1000 us.
template <typename Scalar>
[[nodiscard]] constexpr Scalar rflysim_x450_pwm_stop_us() noexcept {
  return Scalar(1050);
}

/// g = 9.8 m/s^2 as the RflySim model (it reproduces the source's hover PWM of 1264.6 us).
/// Mass 2.0843 kg, J = diag(0.01731, 0.01977, 0.03026) kg m^2, 0.225 m centre to rotor
/// axis, T = 1.6575e-5 omega^2 N, Q = 1.4232e-7 omega^2 N m. Speed range: the lowest
/// running speed (omega at sigma = 0.05, 298.0765 rad/s; below it the rotor stops) to the
/// speed at sigma = 1 (1435.73 rad/s).
template <typename Scalar>
[[nodiscard]] constexpr VehicleParams<Scalar> rflysim_x450() noexcept {
  return VehicleParams<Scalar>{
      Scalar(2.0843),                                        // mass_kg
      {Scalar(0.01731), Scalar(0.01977), Scalar(0.03026)},   // inertia_kgm2
      Scalar(0.225),                                         // arm_length_m
      Scalar(1.6575e-5),                                     // thrust_coeff [N/(rad/s)^2]
      Scalar(1.4232e-7),                                     // torque_coeff [N m/(rad/s)^2]
      Scalar(9.8),                                           // gravity_mps2 (RflySim's value)
      Scalar(1197.53) * Scalar(0.05) + Scalar(238.2),        // rotor_speed_min [rad/s]
      Scalar(1197.53) + Scalar(238.2),                       // rotor_speed_max [rad/s]
  };
}

/// The inverse of omega = 1197.53 (PWM - 1000) / 1000 + 238.2 in rotor_output.hpp's form
/// P_w = slope * omega + offset: slope = 1000 / 1197.53 us per rad/s, offset = 1000 -
/// 238.2 * 1000 / 1197.53 us. Valid above rflysim_x450_pwm_stop_us(). Timer clock: an
/// STM32F722 APB timer at 108 MHz, as paper_pwm().
template <typename Scalar>
[[nodiscard]] constexpr PwmParams<Scalar> rflysim_x450_pwm() noexcept {
  return PwmParams<Scalar>{Scalar(1000) / Scalar(1197.53), Scalar(1000) - Scalar(238.2) * Scalar(1000) / Scalar(1197.53),
                           Scalar(108e6)};
}

/// First-order motor time constant [s] (same up and down).
template <typename Scalar>
[[nodiscard]] constexpr Scalar rflysim_x450_motor_time_constant_s() noexcept {
  return Scalar(0.02);
}

/// Moment of inertia of one rotor (motor bell and propeller) about its axis [kg m^2].
template <typename Scalar>
[[nodiscard]] constexpr Scalar rflysim_x450_rotor_inertia_kgm2() noexcept {
  return Scalar(1.287e-4);
}

}  // namespace quadftc::presets
