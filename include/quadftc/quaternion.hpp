#pragma once
/// @file quaternion.hpp
/// @brief Unit-quaternion attitude: S(r), R(q), kinematics, exact integration, Euler angles.
///
/// Conventions (docs/design.md §2):
/// - Inertial frame NED (z down), body frame FRD (x forward, y right, z down).
/// - q = (r0, r), scalar first, Hamilton product, rotating body vectors into the inertial
///   frame: v_I = R(q) v_B. In Eigen terms r0 = q.w(), r = q.vec().
/// - omega is the body angular velocity [rad/s] in FRD.
/// - Roll-pitch-yaw are ZYX Euler angles (phi, theta, psi) [rad]: q = qz(psi) qy(theta) qx(phi).
/// q and -q are the same attitude; functions that must pick one say which.

#include <cmath>

#include "quadftc/types.hpp"

namespace quadftc {

/// Skew-symmetric matrix S(r) with S(r) b = r x b.
/// @note Eq. (4) of the paper.
template <typename Scalar>
[[nodiscard]] inline Mat3<Scalar> skew(const Vec3<Scalar>& r) noexcept {
  Mat3<Scalar> s;
  s << Scalar(0), -r.z(), r.y(),  //
      r.z(), Scalar(0), -r.x(),   //
      -r.y(), r.x(), Scalar(0);
  return s;
}

/// Rotation matrix R(q) = I + 2 r0 S(r) + 2 S(r)^2 (body to inertial). Exact for unit q;
/// R(q) = R(-q).
/// @note Eq. (3) of the paper.
template <typename Scalar>
[[nodiscard]] inline Mat3<Scalar> rotation_matrix(const Quat<Scalar>& q) noexcept {
  const Mat3<Scalar> s = skew<Scalar>(q.vec());
  return Mat3<Scalar>::Identity() + Scalar(2) * q.w() * s + Scalar(2) * s * s;
}

/// The 4x3 kinematics matrix g1 of eq. (9): q_dot = kinematics_matrix(q) * omega, with
/// rows (r0_dot, r_dot) = 1/2 (-r^T; r0 I + S(r)).
/// @note Eqs. (9) and (21) of the paper.
template <typename Scalar>
[[nodiscard]] inline Eigen::Matrix<Scalar, 4, 3> kinematics_matrix(const Quat<Scalar>& q) noexcept {
  Eigen::Matrix<Scalar, 4, 3> g;
  g.template topRows<1>() = Scalar(-0.5) * q.vec().transpose();
  g.template bottomRows<3>() = Scalar(0.5) * (q.w() * Mat3<Scalar>::Identity() + skew<Scalar>(q.vec()));
  return g;
}

/// Quaternion rate (r0_dot, r1_dot, r2_dot, r3_dot), scalar first.
/// @note Eq. (9) of the paper.
template <typename Scalar>
[[nodiscard]] inline Vec4<Scalar> quaternion_rate(const Quat<Scalar>& q, const Vec3<Scalar>& omega) noexcept {
  Vec4<Scalar> d;
  d(0) = Scalar(-0.5) * q.vec().dot(omega);
  d.template tail<3>() = Scalar(0.5) * (q.w() * omega + q.vec().cross(omega));
  return d;
}

/// The quaternion (r0, r1, r2, r3) as a scalar-first 4-vector, and back.
template <typename Scalar>
[[nodiscard]] inline Vec4<Scalar> to_wxyz(const Quat<Scalar>& q) noexcept {
  return Vec4<Scalar>(q.w(), q.x(), q.y(), q.z());
}
template <typename Scalar>
[[nodiscard]] inline Quat<Scalar> from_wxyz(const Vec4<Scalar>& v) noexcept {
  return Quat<Scalar>(v(0), v(1), v(2), v(3));
}

/// Unit quaternion of a rotation vector phi [rad] (axis times angle): exp(phi / 2).
/// Uses a series below a small angle, so phi = 0 is exact and there is no division by 0.
template <typename Scalar>
[[nodiscard]] inline Quat<Scalar> quat_exp(const Vec3<Scalar>& phi) noexcept {
  const Scalar angle = phi.norm();
  const Scalar half = Scalar(0.5) * angle;
  // sin(half) / angle, and cos(half); series to the fourth order below the threshold.
  Scalar k;
  Scalar c;
  if (half < Scalar(1e-2)) {
    const Scalar h2 = half * half;
    k = Scalar(0.5) * (Scalar(1) - h2 / Scalar(6) + h2 * h2 / Scalar(120));
    c = Scalar(1) - h2 / Scalar(2) + h2 * h2 / Scalar(24);
  } else {
    k = std::sin(half) / angle;
    c = std::cos(half);
  }
  return Quat<Scalar>(c, k * phi.x(), k * phi.y(), k * phi.z());
}

/// Attitude after turning at constant body rate omega [rad/s] for dt [s]:
/// q (x) exp(omega dt / 2), renormalised. Exact for constant omega (the closed form of
/// eq. (9)); preserves the norm to rounding.
template <typename Scalar>
[[nodiscard]] inline Quat<Scalar> integrate_body_rate(const Quat<Scalar>& q, const Vec3<Scalar>& omega,
                                                      Scalar dt) noexcept {
  Quat<Scalar> out = q * quat_exp<Scalar>(omega * dt);
  out.normalize();
  return out;
}

/// Angle wrapped to (-pi, pi].
template <typename Scalar>
[[nodiscard]] inline Scalar wrap_pi(Scalar angle) noexcept {
  const Scalar two_pi = Scalar(2) * Constants<Scalar>::pi();
  Scalar a = std::fmod(angle, two_pi);
  if (a <= -Constants<Scalar>::pi()) a += two_pi;
  if (a > Constants<Scalar>::pi()) a -= two_pi;
  return a;
}

/// Quaternion from ZYX Euler angles roll phi, pitch theta, yaw psi [rad].
template <typename Scalar>
[[nodiscard]] inline Quat<Scalar> from_euler_zyx(Scalar roll, Scalar pitch, Scalar yaw) noexcept {
  const Scalar cr = std::cos(Scalar(0.5) * roll), sr = std::sin(Scalar(0.5) * roll);
  const Scalar cp = std::cos(Scalar(0.5) * pitch), sp = std::sin(Scalar(0.5) * pitch);
  const Scalar cy = std::cos(Scalar(0.5) * yaw), sy = std::sin(Scalar(0.5) * yaw);
  return Quat<Scalar>(cr * cp * cy + sr * sp * sy,  //
                      sr * cp * cy - cr * sp * sy,  //
                      cr * sp * cy + sr * cp * sy,  //
                      cr * cp * sy - sr * sp * cy);
}

/// ZYX Euler angles (roll, pitch, yaw) [rad] of a unit quaternion; roll, yaw in (-pi, pi],
/// pitch in [-pi/2, pi/2]. Pitch comes from atan2(-R31, sqrt(R32^2 + R33^2)), which stays
/// accurate near +-90 deg. At gimbal lock (cos(pitch) at rounding level) roll is set to 0
/// and yaw carries the whole rotation about the vertical.
template <typename Scalar>
[[nodiscard]] inline Vec3<Scalar> to_euler_zyx(const Quat<Scalar>& q) noexcept {
  const Scalar w = q.w(), x = q.x(), y = q.y(), z = q.z();
  const Scalar r31 = Scalar(2) * (x * z - w * y);
  const Scalar r32 = Scalar(2) * (y * z + w * x);
  const Scalar r33 = Scalar(1) - Scalar(2) * (x * x + y * y);
  const Scalar r21 = Scalar(2) * (x * y + w * z);
  const Scalar r11 = Scalar(1) - Scalar(2) * (y * y + z * z);
  const Scalar cos_pitch = std::sqrt(r32 * r32 + r33 * r33);
  const Scalar pitch = std::atan2(-r31, cos_pitch);
  if (cos_pitch < Scalar(16) * Constants<Scalar>::epsilon()) {
    // R depends only on yaw - roll (pitch +90) or yaw + roll (pitch -90): put it in yaw.
    return Vec3<Scalar>(Scalar(0), pitch, wrap_pi<Scalar>(Scalar(2) * std::atan2(z, w)));
  }
  return Vec3<Scalar>(std::atan2(r32, r33), pitch, std::atan2(r21, r11));
}

/// R33 = 2 r0^2 + 2 r3^2 - 1 = cos(phi) cos(theta), the vertical component of body z.
/// @note Eq. (10) of the paper.
template <typename Scalar>
[[nodiscard]] inline Scalar r33(const Quat<Scalar>& q) noexcept {
  return Scalar(2) * q.w() * q.w() + Scalar(2) * q.z() * q.z() - Scalar(1);
}

/// Tilt [rad]: the angle between body z and the inertial vertical, independent of yaw,
/// in [0, pi]. Computed as 2 atan2(|(r1, r2)|, |(r0, r3)|), accurate near 0.
template <typename Scalar>
[[nodiscard]] inline Scalar tilt_angle(const Quat<Scalar>& q) noexcept {
  const Scalar b = std::sqrt(q.x() * q.x() + q.y() * q.y());
  const Scalar a = std::sqrt(q.w() * q.w() + q.z() * q.z());
  return Scalar(2) * std::atan2(b, a);
}

/// Flip q to the hemisphere r0 >= 0 (the same attitude).
template <typename Scalar>
[[nodiscard]] inline Quat<Scalar> positive_hemisphere(const Quat<Scalar>& q) noexcept {
  return q.w() < Scalar(0) ? Quat<Scalar>(-q.w(), -q.x(), -q.y(), -q.z()) : q;
}

/// Error quaternion q_e = q_d^* (x) q on the short hemisphere (r0 >= 0): the attitude of
/// the body relative to the setpoint. q_e = (1, 0, 0, 0) exactly when q = +-q_d.
/// @note docs/design.md §7.5; with q_d = (1, 0, 0, 0) this is the paper's q.
template <typename Scalar>
[[nodiscard]] inline Quat<Scalar> error_quaternion(const Quat<Scalar>& q_d, const Quat<Scalar>& q) noexcept {
  return positive_hemisphere<Scalar>(q_d.conjugate() * q);
}

}  // namespace quadftc
