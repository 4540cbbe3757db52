#pragma once
/// @file detail/law_helpers.hpp
/// @brief What every control law (backstepping.hpp, adaptive_ftc.hpp, pid.hpp) shares:
/// input sanitising, the R33 floor, the hover and safe outputs, the mixer check and the
/// rigid-body model built from validated parameters.

#include <cmath>
#include <cstddef>

#include "quadftc/controller.hpp"
#include "quadftc/detail/compiler.hpp"
#include "quadftc/params.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc::detail {

/// Unit-norm check: beyond rounding, so a filter output never trips it.
template <typename Scalar>
[[nodiscard]] constexpr Scalar unit_norm_tolerance() noexcept {
  return Scalar(1e-3);
}

/// q normalised; a non-finite or near-zero q is replaced by `fallback`. Raises `flag` when
/// q was replaced or its norm was off by more than the tolerance.
template <typename Scalar>
[[nodiscard]] inline Quat<Scalar> sanitize_attitude(const Quat<Scalar>& q, const Quat<Scalar>& fallback, Status flag,
                                                    Status& status) noexcept {
  const Scalar n2 = q.squaredNorm();
  if (n2 == Scalar(1)) return q;  // exactly unit (the identity setpoint): q / 1 is q
  if (!std::isfinite(n2) || n2 < Scalar(1e-6)) {
    status |= flag;
    return fallback;
  }
  const Scalar n = sqrt_non_negative(n2);  // n2 finite and >= 1e-6 here
  if (std::abs(n - Scalar(1)) > unit_norm_tolerance<Scalar>()) status |= flag;
  return Quat<Scalar>(q.coeffs() / n);
}

/// The setpoint checked: q_d normalised (identity when unusable); with `use_altitude`,
/// p_zd finite (the current altitude when not, i.e. hold); the reference rate and
/// acceleration finite (both zero, i.e. regulation, when either is not). Raises bad_setpoint.
template <typename Scalar>
[[nodiscard]] inline Setpoint<Scalar> sanitize_setpoint(const Setpoint<Scalar>& sp, Scalar position_z_m,
                                                        bool use_altitude, Status& status) noexcept {
  Setpoint<Scalar> out;
  out.attitude = sanitize_attitude<Scalar>(sp.attitude, Quat<Scalar>::Identity(), Status::bad_setpoint, status);
  out.position_z_m = Scalar(0);
  if (use_altitude) {
    out.position_z_m = sp.position_z_m;
    if (!std::isfinite(out.position_z_m)) {
      status |= Status::bad_setpoint;
      out.position_z_m = std::isfinite(position_z_m) ? position_z_m : Scalar(0);
    }
  }
  if (all_finite(sp.body_rate_rad_s) && all_finite(sp.body_accel_rad_s2)) {
    out.body_rate_rad_s = sp.body_rate_rad_s;
    out.body_accel_rad_s2 = sp.body_accel_rad_s2;
  } else {
    status |= Status::bad_setpoint;
  }
  return out;
}

/// The reference rate and acceleration of a checked setpoint in the body frame:
/// R_e^T omega_d and R_e^T omega_d_dot with R_e = R(q_e), q_e = q_d^* (x) q (either sign).
/// Then the error obeys eq. (9) with omega_e = omega - R_e^T omega_d, and
/// d/dt (R_e^T omega_d) = R_e^T omega_d_dot - omega_e x R_e^T omega_d (docs/theory.md,
/// "Reference feed-forward").
template <typename Scalar>
struct BodyReference {
  Vec3<Scalar> rate;   ///< R_e^T omega_d
  Vec3<Scalar> accel;  ///< R_e^T omega_d_dot
};
template <typename Scalar>
[[nodiscard]] inline BodyReference<Scalar> body_reference(const Quat<Scalar>& qe, const Setpoint<Scalar>& sp) noexcept {
  const Quat<Scalar> conj = qe.conjugate();  // R(q^*) = R(q)^T
  return BodyReference<Scalar>{conj * sp.body_rate_rad_s, conj * sp.body_accel_rad_s2};
}

/// The state checked against the (already checked) setpoint: an unusable q is replaced by
/// q_d (zero attitude error), a non-finite omega by 0; with `use_altitude`, a non-finite
/// p_z or v_z by p_zd and 0 (zero altitude error), otherwise both are set to p_zd, 0.
/// Raises bad_state.
template <typename Scalar>
[[nodiscard]] inline VehicleState<Scalar> sanitize_state(const VehicleState<Scalar>& x, const Setpoint<Scalar>& sp,
                                                         bool use_altitude, Status& status) noexcept {
  VehicleState<Scalar> out;
  out.attitude = sanitize_attitude<Scalar>(x.attitude, sp.attitude, Status::bad_state, status);
  out.body_rate_rad_s = x.body_rate_rad_s;
  if (!all_finite(out.body_rate_rad_s)) {
    status |= Status::bad_state;
    out.body_rate_rad_s.setZero();
  }
  out.position_z_m = sp.position_z_m;
  out.velocity_z_mps = Scalar(0);
  if (use_altitude) {
    if (std::isfinite(x.position_z_m) && std::isfinite(x.velocity_z_mps)) {
      out.position_z_m = x.position_z_m;
      out.velocity_z_mps = x.velocity_z_mps;
    } else {
      status |= Status::bad_state;
    }
  }
  return out;
}

/// R33 bounded below by min_r33 for U = m g / R33 (docs/design.md §7.4); raises
/// tilt_limited when the floor acts (also for a NaN R33).
template <typename Scalar>
[[nodiscard]] inline Scalar floor_r33(Scalar r33_measured, Scalar min_r33, Status& status) noexcept {
  if (r33_measured >= min_r33) return r33_measured;
  status |= Status::tilt_limited;
  return min_r33;
}

/// Replaces a non-finite wrench or error by hover thrust m g and zero torque, with zero
/// errors, and raises bad_state. Only reachable with finite but absurd states (|omega| near
/// the scalar's range). Checks wrench and z: every law's stabilising function is a part of
/// its z (alpha = -(e_z, r_e), z = (.. d1 e_z, .. d r_e) or (e_z, 2 r_e)), so it is finite
/// when z is.
template <typename Scalar>
inline void hover_if_non_finite(LawOutput<Scalar>& out, Scalar mass_kg, Scalar gravity_mps2, Status& status) noexcept {
  if (all_finite_sum(out.wrench) && all_finite_sum(out.z)) return;
  status |= Status::bad_state;
  out.wrench << mass_kg * gravity_mps2, Scalar(0), Scalar(0), Scalar(0);
  out.z.setZero();
  out.stabilising.setZero();
}

/// The output of a law built from invalid configuration: zero wrench (no thrust, no
/// torque: allocated, every rotor at its minimum), zero errors and g2 (nothing to adapt
/// on), identity error quaternion, bad_params.
/// Out of line: a law calls it on its own output object, so the valid path keeps one named
/// return value (no copy of the output).
template <typename Scalar>
QUADFTC_COLD void set_refused(LawOutput<Scalar>& out) noexcept {
  out.wrench.setZero();
  out.z.setZero();
  out.g2.setZero();
  out.stabilising.setZero();
  out.error = Quat<Scalar>::Identity();
  out.status = Status::bad_params;
}
template <typename Scalar>
[[nodiscard]] inline LawOutput<Scalar> refused_output() noexcept {
  LawOutput<Scalar> out;
  set_refused(out);
  return out;
}

/// A healthy effectiveness matrix is usable when every entry is finite.
template <typename Scalar>
[[nodiscard]] inline bool mixer_valid(const Mat4<Scalar>& mixer) noexcept {
  return all_finite(mixer);
}

/// Mass, gravity and inertia as the laws use them. from() copies a VehicleParams that
/// validates (every field: a vehicle with a wrong arm length or rotor range is a wrong
/// vehicle, even where a law does not read that field); otherwise the model is left zero
/// (never read: the law refuses to run).
template <typename Scalar>
struct RigidBodyModel {
  Scalar mass_kg = Scalar(0);
  Scalar gravity_mps2 = Scalar(0);
  Vec3<Scalar> inertia_kgm2 = Vec3<Scalar>::Zero();      ///< diag J
  Vec3<Scalar> inv_inertia_kgm2 = Vec3<Scalar>::Zero();  ///< diag J^-1

  /// The model, and whether the vehicle's rigid-body fields were valid.
  [[nodiscard]] static RigidBodyModel from(const VehicleParams<Scalar>& v, bool& valid) noexcept {
    RigidBodyModel m;
    valid = is_valid(v.validate());
    if (!valid) return m;
    m.mass_kg = v.mass_kg;
    m.gravity_mps2 = v.gravity_mps2;
    for (int i = 0; i < 3; ++i) {
      m.inertia_kgm2(i) = v.inertia_kgm2[static_cast<std::size_t>(i)];
      m.inv_inertia_kgm2(i) = Scalar(1) / m.inertia_kgm2(i);
    }
    return m;
  }
};

}  // namespace quadftc::detail
