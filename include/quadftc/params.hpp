#pragma once
/// @file params.hpp
/// @brief Plain parameter aggregates with units; named values live in presets.hpp.
///
/// Units: SI, except rotor speed, which is in the unit the coefficients use. The paper's
/// rho [N/rpm^2] and kappa [N m/rpm^2] put speeds in rpm and squared speeds in rpm^2; the
/// library is unit-agnostic as long as coefficients, limits and the PWM map agree.
/// All aggregates use std::array so presets can be constexpr; the control objects copy
/// them into Eigen types once, at construction.

#include <array>

namespace quadftc {

/// Rigid body and rotors of the vehicle (Table 1 of the paper).
template <typename Scalar>
struct VehicleParams {
  Scalar mass_kg;                         ///< m
  std::array<Scalar, 3> inertia_kgm2;     ///< diag(J_phi, J_theta, J_psi), body principal axes
  Scalar arm_length_m;                    ///< l: centre of mass to each rotor axis
  Scalar thrust_coeff;                    ///< rho: thrust per squared speed [N/rpm^2]
  Scalar torque_coeff;                    ///< kappa: drag torque per squared speed [N m/rpm^2]
  Scalar gravity_mps2;                    ///< g
  Scalar rotor_speed_min;                 ///< lowest commanded rotor speed [rpm]
  Scalar rotor_speed_max;                 ///< highest rotor speed [rpm]
};

/// Gains of the nominal backstepping law, eqs. (25)-(26): C = diag(c1, c2, c2, c2),
/// D = diag(d), K = diag(k), with the state in SI units (p_z [m], q [-], v_z [m/s],
/// omega [rad/s]); docs/theory.md gives the dimensional reading of each gain.
template <typename Scalar>
struct BacksteppingGains {
  Scalar c1;                  ///< altitude weight in the Lyapunov function
  Scalar c2;                  ///< attitude weight in the Lyapunov function
  std::array<Scalar, 4> d;    ///< stabilising-function gains (d1 altitude, d2..d4 attitude)
  std::array<Scalar, 4> k;    ///< error-feedback gains (k1 altitude, k2..k4 attitude)
};

/// Gains and parameter set of the adaptation laws, eqs. (29)-(34).
template <typename Scalar>
struct AdaptationGains {
  std::array<Scalar, 4> sigma_rho;    ///< sigma_1s: thrust-coefficient fault adaptation gains
  std::array<Scalar, 4> sigma_kappa;  ///< sigma_2s: torque-coefficient fault adaptation gains
  Scalar theta_min;                   ///< lower bound of Theta (0: healthy)
  Scalar theta_max;                   ///< upper bound of Theta, below 1 so B_hat stays invertible
};

/// Gains of the PID attitude baseline (pid.hpp, the paper's Fig. 11 comparison), written
/// as angular accelerations so they carry across airframes: per body axis i,
/// tau_i = J_i (-kp_i e_i - ki_i integral(e_i) - kd_i omega_i), e = 2 r_e [rad].
template <typename Scalar>
struct PidGains {
  std::array<Scalar, 3> kp;                ///< [1/s^2] on the attitude error e
  std::array<Scalar, 3> ki;                ///< [1/s^3] on the integral of e
  std::array<Scalar, 3> kd;                ///< [1/s] on the body rate omega
  std::array<Scalar, 3> integral_limit;    ///< bound on |ki * integral(e)| [rad/s^2]
  Scalar kp_z;                             ///< altitude error gain [1/s^2] (altitude mode)
  Scalar kd_z;                             ///< vertical velocity gain [1/s] (altitude mode)
};

/// Rotor speed to ESC pulse width: P_w [us] = slope * Omega [rpm] + offset, eq. (35).
template <typename Scalar>
struct PwmParams {
  Scalar slope_us_per_rpm;  ///< 9.857e-4 on the paper's testbed
  Scalar offset_us;         ///< 4.584 on the paper's testbed
  Scalar timer_clock_hz;    ///< clock of the PWM timer counter, for compare ticks
};

/// Gains and models of the INDI attitude controller (indi.hpp, docs/theory.md section 9).
/// Outer loop per body axis i: nu_i = -omega_n_i^2 e_i - 2 zeta_i omega_n_i omega_i,
/// e = 2 r_e [rad]; inner loop: the increment of Smeur, Chu & de Croon (JGCD 2016).
template <typename Scalar>
struct IndiGains {
  std::array<Scalar, 3> bandwidth_rad_s;  ///< omega_n of the attitude loop per axis [rad/s]
  std::array<Scalar, 3> damping;          ///< zeta of the attitude loop per axis [-]
  Scalar filter_cutoff_hz;                ///< natural frequency of the second-order low-pass [Hz]
  Scalar filter_damping;                  ///< its damping ratio (0.7071: Butterworth)
  Scalar motor_time_constant_s;           ///< first-order rotor-speed model of the actuators [s]
  Scalar rotor_inertia_kgm2;              ///< J_r of one rotor + propeller; 0 turns the yaw term off
  Scalar speed_unit_rad_s;                ///< one unit of rotor speed in rad/s (rpm: 2 pi / 60)
};

/// Effectiveness adaptation of adaptive INDI (indi.hpp): normalised least-mean-squares on
/// the filtered increments, theta as in AdaptiveFtc (rho_s* = (1 - theta_rho_s) rho).
/// A rate of 0 turns that estimate off.
template <typename Scalar>
struct IndiAdaptation {
  Scalar rate_rho;             ///< NLMS step of theta_rho per sample, in [0, 1)
  Scalar rate_kappa;           ///< NLMS step of theta_kappa per sample, in [0, 1)
  Scalar min_excitation_omega_sq;  ///< squared-speed increment below which an update is scaled down
  Scalar theta_max;            ///< upper bound of theta, in [0, 1)
};

}  // namespace quadftc
