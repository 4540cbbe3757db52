#pragma once
/// @file mixer.hpp
/// @brief Rotor geometry, the healthy mixer M, and the faulted effectiveness B(alpha, beta).
///
/// Conventions (docs/design.md §2 and §4):
/// - Body frame FRD (x forward, y right, z down). Rotor s sits at (x_s, y_s, 0) [m].
/// - Thrust T_s = rho * Omega_bar_s acts along -z_B, so its torque is r x F =
///   (-y_s T_s, x_s T_s, 0).
/// - Yaw-reaction sign sigma_s = +1 for a rotor spinning counter-clockwise seen from above
///   (its drag yaws the body clockwise seen from above, i.e. +z in FRD), -1 for clockwise.
/// - Wrench w = (U [N], tau_phi, tau_theta, tau_psi [N m]); Omega_bar_s is the squared
///   rotor speed in the unit of rho and kappa (rpm^2 for the paper's presets).
/// - Column s of M is (rho, -rho y_s, rho x_s, sigma_s kappa); w = M Omega_bar (eq. 11).

#include <array>
#include <cmath>
#include <cstddef>

#include "quadftc/params.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// Where one rotor sits and which way its drag torque acts.
template <typename Scalar>
struct RotorPlacement {
  Scalar x_m;       ///< forward position of the rotor axis [m]
  Scalar y_m;       ///< rightward position of the rotor axis [m]
  Scalar yaw_sign;  ///< sigma_s: +1 counter-clockwise seen from above, -1 clockwise
};

/// 4 x N effectiveness matrix: wrench = Effectiveness * squared speeds.
template <typename Scalar, int N>
using Effectiveness = Eigen::Matrix<Scalar, 4, N>;

/// One value per rotor (alpha, beta, squared speeds).
template <typename Scalar, int N>
using RotorVector = Eigen::Matrix<Scalar, N, 1>;

/// Healthy mixer M of an N-rotor vehicle from its geometry: column s =
/// (rho, -rho y_s, rho x_s, sigma_s kappa).
/// @param thrust_coeff rho, thrust per squared speed [N / speed^2]
/// @param torque_coeff kappa, drag torque per squared speed [N m / speed^2]
/// @note Eqs. (11) and (14) of the paper; docs/design.md §4.
template <typename Scalar, std::size_t N>
[[nodiscard]] inline Effectiveness<Scalar, static_cast<int>(N)> mixer_matrix(
    const std::array<RotorPlacement<Scalar>, N>& rotors, Scalar thrust_coeff, Scalar torque_coeff) noexcept {
  static_assert(N >= 1 && N <= 16, "mixer_matrix: 1..16 rotors");
  Effectiveness<Scalar, static_cast<int>(N)> m;
  for (std::size_t s = 0; s < N; ++s) {
    const Eigen::Index c = static_cast<Eigen::Index>(s);
    m(0, c) = thrust_coeff;
    m(1, c) = -thrust_coeff * rotors[s].y_m;
    m(2, c) = thrust_coeff * rotors[s].x_m;
    m(3, c) = rotors[s].yaw_sign * torque_coeff;
  }
  return m;
}

/// The paper's "+" frame (docs/design.md §4): rotor 1 front (+x), 2 right (+y), 3 rear, 4 left,
/// each at arm_length_m from the centre; sigma = (-1, +1, -1, +1), i.e. rotors 1 and 3 spin
/// clockwise and 2 and 4 counter-clockwise seen from above. Index s = rotor number - 1.
template <typename Scalar>
[[nodiscard]] constexpr std::array<RotorPlacement<Scalar>, 4> plus_frame(Scalar arm_length_m) noexcept {
  return {{{arm_length_m, Scalar(0), Scalar(-1)},
           {Scalar(0), arm_length_m, Scalar(1)},
           {-arm_length_m, Scalar(0), Scalar(-1)},
           {Scalar(0), -arm_length_m, Scalar(1)}}};
}

/// The "X" frame in PX4's quad_x numbering, FRD, with arm_length_m from the centre to each
/// rotor axis, so x, y = +-arm / sqrt(2):
///
///   index 0 = PX4 motor 1: front-right (+x, +y), counter-clockwise, sigma = +1
///   index 1 = PX4 motor 2: rear-left   (-x, -y), counter-clockwise, sigma = +1
///   index 2 = PX4 motor 3: front-left  (+x, -y), clockwise,         sigma = -1
///   index 3 = PX4 motor 4: rear-right  (-x, +y), clockwise,         sigma = -1
///
/// (sigma from docs/design.md §4's rule: +1 for counter-clockwise seen from above.)
template <typename Scalar>
[[nodiscard]] inline std::array<RotorPlacement<Scalar>, 4> x_frame(Scalar arm_length_m) noexcept {
  const Scalar a = arm_length_m / std::sqrt(Scalar(2));
  return {{{a, a, Scalar(1)}, {-a, -a, Scalar(1)}, {a, -a, Scalar(-1)}, {-a, a, Scalar(-1)}}};
}

/// The paper's healthy mixer M: "+" frame with the vehicle's arm length, rho and kappa.
/// @note Eq. (14) of the paper; docs/design.md §4.
template <typename Scalar>
[[nodiscard]] inline Mat4<Scalar> plus_mixer(const VehicleParams<Scalar>& vehicle) noexcept {
  return mixer_matrix<Scalar, 4>(plus_frame<Scalar>(vehicle.arm_length_m), vehicle.thrust_coeff,
                                 vehicle.torque_coeff);
}

/// Healthy mixer of the same vehicle built as an "X" frame (PX4 quad_x numbering).
template <typename Scalar>
[[nodiscard]] inline Mat4<Scalar> x_mixer(const VehicleParams<Scalar>& vehicle) noexcept {
  return mixer_matrix<Scalar, 4>(x_frame<Scalar>(vehicle.arm_length_m), vehicle.thrust_coeff,
                                 vehicle.torque_coeff);
}

/// Faulted (or estimated) effectiveness B(alpha, beta) = [M1 diag(alpha); M2 diag(beta)]:
/// the thrust and roll/pitch entries of column s scale with alpha_s (rho_s* = alpha_s rho),
/// the yaw entry with beta_s (kappa_s* = beta_s kappa). alpha = beta = 1 gives M back; a
/// speed loss Omega_s* = k_s Omega_s is alpha_s = beta_s = k_s^2 (eq. 12).
/// @note Eqs. (13) and (15) of the paper.
template <typename Scalar, int N>
[[nodiscard]] inline Effectiveness<Scalar, N> faulted_effectiveness(const Effectiveness<Scalar, N>& healthy,
                                                                    const RotorVector<Scalar, N>& alpha,
                                                                    const RotorVector<Scalar, N>& beta) noexcept {
  Effectiveness<Scalar, N> b;
  b.template topRows<3>() = healthy.template topRows<3>() * alpha.asDiagonal();
  b.template bottomRows<1>() = healthy.template bottomRows<1>() * beta.asDiagonal();
  return b;
}

/// Wrench (U, tau_phi, tau_theta, tau_psi) produced by the squared speeds: B Omega_bar.
/// @note Eq. (11) (healthy) and eq. (15) (faulted) of the paper.
template <typename Scalar, int N>
[[nodiscard]] inline Vec4<Scalar> wrench(const Effectiveness<Scalar, N>& effectiveness,
                                         const RotorVector<Scalar, N>& omega_sq) noexcept {
  return effectiveness * omega_sq;
}

}  // namespace quadftc
