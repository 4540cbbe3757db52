#pragma once
/// @file presets.hpp
/// @brief The paper's testbed (Table 1), its gains (Table 2) and its PWM map (eq. 35) as
/// named constexpr presets, and a tuned preset for the same vehicle.
///
/// Units as in params.hpp: SI, rotor speed in rpm, squared speed in rpm^2 for the paper's
/// presets; the RflySim X450 section at the end uses rad/s (stated there). Every preset
/// passes its aggregate's validate() (checked by static_assert in the tests).

#include "quadftc/params.hpp"

namespace quadftc::presets {

/// Table 1 of the paper, with the 0..14,000 rpm rotor range of Section 6.
template <typename Scalar>
[[nodiscard]] constexpr VehicleParams<Scalar> paper_testbed() noexcept {
  VehicleParams<Scalar> v{};
  v.mass_kg = Scalar(0.308);
  v.inertia_kgm2 = {Scalar(1.04e-3), Scalar(9.75e-4), Scalar(1.60e-3)};
  v.arm_length_m = Scalar(0.115);
  v.thrust_coeff = Scalar(5.21e-9);   // [N/rpm^2]
  v.torque_coeff = Scalar(4.75e-11);  // [N m/rpm^2]
  v.gravity_mps2 = Scalar(9.80665);
  v.rotor_speed_min = Scalar(0);      // [rpm]
  v.rotor_speed_max = Scalar(14000);  // [rpm]
  return v;
}

/// Table 2 of the paper, as published (docs/design.md §7.2-7.3: with SI units and rpm these
/// gains saturate the rotors almost always).
template <typename Scalar>
[[nodiscard]] constexpr BacksteppingGains<Scalar> paper_gains() noexcept {
  BacksteppingGains<Scalar> g{};
  g.c1 = Scalar(1.0);
  g.c2 = Scalar(790000.0);
  g.d = {Scalar(1.0), Scalar(1.0), Scalar(1.0), Scalar(1.0)};
  g.k = {Scalar(1.0), Scalar(4200.0), Scalar(4200.0), Scalar(4200.0)};
  return g;
}

/// Table 2's adaptation gains, with Theta = [0, 0.9] (docs/design.md §7.1: the paper's
/// [0, 1] lets a column of B_hat vanish).
template <typename Scalar>
[[nodiscard]] constexpr AdaptationGains<Scalar> paper_adaptation() noexcept {
  AdaptationGains<Scalar> a{};
  a.sigma_rho = {Scalar(1e-6), Scalar(1e-6), Scalar(1e-6), Scalar(1e-6)};
  a.sigma_kappa = {Scalar(1e-6), Scalar(1e-6), Scalar(1e-6), Scalar(1e-6)};
  a.theta_min = Scalar(0);
  a.theta_max = Scalar(0.9);
  return a;
}

/// Eq. (35): P_w [us] = 9.857e-4 Omega [rpm] + 4.584, fitted to 7-19 us pulses. The timer
/// clock is an STM32F722 APB timer at 108 MHz (TIMxCLK = 2 x PCLK1 at 216 MHz SYSCLK).
template <typename Scalar>
[[nodiscard]] constexpr PwmParams<Scalar> paper_pwm() noexcept {
  PwmParams<Scalar> p{};
  p.slope_us_per_rpm = Scalar(9.857e-4);
  p.offset_us = Scalar(4.584);
  p.timer_clock_hz = Scalar(108e6);
  return p;
}

/// Backstepping gains for the paper's testbed within its rotor authority (docs/theory.md
/// §7). Linearised per axis (r ~ phi / 2): phi_ddot + (k + d/2) phi_dot +
/// (c2 + k d)/2 phi = 0, independent of J. Roll/pitch: omega_n = 16 rad/s, zeta = 0.98;
/// yaw: omega_n = 3.6 rad/s, zeta = 0.83; altitude: omega_n = 1.7 rad/s, zeta = 0.87.
template <typename Scalar>
[[nodiscard]] constexpr BacksteppingGains<Scalar> tuned_gains() noexcept {
  BacksteppingGains<Scalar> g{};
  g.c1 = Scalar(1);
  g.c2 = Scalar(16);
  g.d = {Scalar(1), Scalar(31), Scalar(31), Scalar(2)};
  g.k = {Scalar(2), Scalar(16), Scalar(16), Scalar(5)};
  return g;
}

/// Adaptation gains for tuned_gains, Theta = [0, 0.9]; docs/theory.md §7 gives how fast
/// they learn a fault and how little a healthy manoeuvre moves them.
template <typename Scalar>
[[nodiscard]] constexpr AdaptationGains<Scalar> tuned_adaptation() noexcept {
  AdaptationGains<Scalar> a{};
  a.sigma_rho = {Scalar(1.5e-3), Scalar(1.5e-3), Scalar(1.5e-3), Scalar(1.5e-3)};
  a.sigma_kappa = {Scalar(0.2), Scalar(0.2), Scalar(0.2), Scalar(0.2)};
  a.theta_min = Scalar(0);
  a.theta_max = Scalar(0.9);
  return a;
}

/// PID baseline with the same linear roll/pitch/yaw/altitude bandwidth as tuned_gains,
/// plus a bounded integrator (docs/theory.md).
template <typename Scalar>
[[nodiscard]] constexpr PidGains<Scalar> tuned_pid() noexcept {
  PidGains<Scalar> g{};
  g.kp = {Scalar(256), Scalar(256), Scalar(13)};     // [1/s^2]
  g.ki = {Scalar(512), Scalar(512), Scalar(6.5)};    // [1/s^3]
  g.kd = {Scalar(31.5), Scalar(31.5), Scalar(6)};    // [1/s]
  g.integral_limit = {Scalar(30), Scalar(30), Scalar(3)};  // [rad/s^2]
  g.kp_z = Scalar(3);                                // [1/s^2]
  g.kd_z = Scalar(3);                                // [1/s]
  return g;
}

// ---------------------------------------------------------------------------------------
// INDI (indi.hpp; docs/theory.md section 9)
// ---------------------------------------------------------------------------------------

/// INDI gains for the paper's testbed: the attitude bandwidth of tuned_gains (roll/pitch
/// omega_n = 16 rad/s, zeta = 0.98; yaw 3.6 rad/s, 0.83) so the comparison is like for like;
/// 20 Hz Butterworth filter; a 20 ms rotor model (between the simulated 12.5 ms spin-up and
/// 25 ms spin-down); rotor inertia off (the simulated plant has none); speeds in rpm.
template <typename Scalar>
[[nodiscard]] constexpr IndiGains<Scalar> tuned_indi() noexcept {
  IndiGains<Scalar> g{};
  g.bandwidth_rad_s = {Scalar(16), Scalar(16), Scalar(3.6)};
  g.damping = {Scalar(0.98), Scalar(0.98), Scalar(0.83)};
  g.filter_cutoff_hz = Scalar(20);
  g.filter_damping = Scalar(0.70710678118654752);  // Butterworth
  g.motor_time_constant_s = Scalar(0.02);
  g.rotor_inertia_kgm2 = Scalar(0);                // yaw term off
  g.speed_unit_rad_s = Scalar(0.10471975511965976);  // 1 rpm = 2 pi / 60 rad/s
  g.speed_deficit_time_s = Scalar(0.015);             // docs/theory.md §11.10
  return g;
}

/// Adaptive INDI's effectiveness estimate for tuned_indi (docs/theory.md section 9, "Adaptive INDI"):
/// NLMS step 0.02 per sample, increments below 3e5 rpm^2 per step damped, Theta = [0, 0.9].
template <typename Scalar>
[[nodiscard]] constexpr IndiAdaptation<Scalar> tuned_indi_adaptation() noexcept {
  IndiAdaptation<Scalar> a{};
  a.rate_rho = Scalar(0.02);
  a.rate_kappa = Scalar(0.02);
  a.min_excitation_omega_sq = Scalar(3e5);
  a.theta_max = Scalar(0.9);
  return a;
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
  VehicleParams<Scalar> v{};
  v.mass_kg = Scalar(2.0843);
  v.inertia_kgm2 = {Scalar(0.01731), Scalar(0.01977), Scalar(0.03026)};
  v.arm_length_m = Scalar(0.225);
  v.thrust_coeff = Scalar(1.6575e-5);  // [N/(rad/s)^2]
  v.torque_coeff = Scalar(1.4232e-7);  // [N m/(rad/s)^2]
  v.gravity_mps2 = Scalar(9.8);        // RflySim's value
  v.rotor_speed_min = Scalar(1197.53) * Scalar(0.05) + Scalar(238.2);  // [rad/s]
  v.rotor_speed_max = Scalar(1197.53) + Scalar(238.2);                 // [rad/s]
  return v;
}

/// The inverse of omega = 1197.53 (PWM - 1000) / 1000 + 238.2 in rotor_output.hpp's form
/// P_w = slope * omega + offset: slope = 1000 / 1197.53 us per rad/s, offset = 1000 -
/// 238.2 * 1000 / 1197.53 us. Valid above rflysim_x450_pwm_stop_us(). Timer clock: an
/// STM32F722 APB timer at 108 MHz, as paper_pwm().
template <typename Scalar>
[[nodiscard]] constexpr PwmParams<Scalar> rflysim_x450_pwm() noexcept {
  PwmParams<Scalar> p{};
  p.slope_us_per_rpm = Scalar(1000) / Scalar(1197.53);  // [us per rad/s] for this preset
  p.offset_us = Scalar(1000) - Scalar(238.2) * Scalar(1000) / Scalar(1197.53);
  p.timer_clock_hz = Scalar(108e6);
  return p;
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
