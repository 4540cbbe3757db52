#pragma once
/// @file presets.hpp
/// @brief The paper's testbed (Table 1), its gains (Table 2) and its PWM map (eq. 35) as
/// named constexpr presets.
///
/// Units as in params.hpp: SI, rotor speed in rpm, squared speed in rpm^2.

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
// INDI (indi.hpp; docs/theory.md section 9)
// ---------------------------------------------------------------------------------------

/// INDI gains for the paper's testbed: the attitude bandwidth of tuned_gains (roll/pitch
/// omega_n = 16 rad/s, zeta = 0.98; yaw 3.6 rad/s, 0.83) so the comparison is like for like;
/// 20 Hz Butterworth filter; a 20 ms rotor model (between the simulated 12.5 ms spin-up and
/// 25 ms spin-down); rotor inertia off (the simulated plant has none); speeds in rpm.
template <typename Scalar>
[[nodiscard]] constexpr IndiGains<Scalar> tuned_indi() noexcept {
  return IndiGains<Scalar>{
      {Scalar(16), Scalar(16), Scalar(3.6)},      // bandwidth_rad_s
      {Scalar(0.98), Scalar(0.98), Scalar(0.83)},  // damping
      Scalar(20),                                  // filter_cutoff_hz
      Scalar(0.70710678118654752),                 // filter_damping (Butterworth)
      Scalar(0.02),                                // motor_time_constant_s
      Scalar(0),                                   // rotor_inertia_kgm2 (off)
      Scalar(0.10471975511965976),                 // speed_unit_rad_s: 1 rpm = 2 pi / 60 rad/s
  };
}

/// Adaptive INDI's effectiveness estimate for tuned_indi (docs/theory.md section 9, "Adaptive INDI"):
/// NLMS step 0.02 per sample, increments below 3e5 rpm^2 per step damped, Theta = [0, 0.9].
template <typename Scalar>
[[nodiscard]] constexpr IndiAdaptation<Scalar> tuned_indi_adaptation() noexcept {
  return IndiAdaptation<Scalar>{Scalar(0.02), Scalar(0.02), Scalar(3e5), Scalar(0.9)};
}

}  // namespace quadftc::presets
