#pragma once
/// @file sim/rigid_body.hpp
/// @brief 6-DoF rigid-body plant in NED with the unit quaternion, integrated by RK4.
///
/// Conventions (docs/design.md §2-3):
/// - Inertial frame NED (z down, gravity +z), body frame FRD; position and velocity are
///   inertial, body_rate_rad_s is omega in FRD.
/// - q = (r0, r), Hamilton, scalar first, body to inertial: v_I = R(q) v_B (quaternion.hpp).
/// - The input is the wrench w = (U [N], tau [N m]) of mixer.hpp: thrust U acts along -z_B.
/// - Equations (5)-(10) of the paper, in full 3-D: p_dot = v, m v_dot = R(q) (0, 0, -U) +
///   m g e3, q_dot = g1(q) omega (eq. 9), J omega_dot = -omega x (J omega) + tau.
///   J is diagonal (principal axes, Table 1).
/// - Rotor gyroscopic terms (not in the paper's model; off when the rotor inertia is 0):
///   with the rotors' angular momentum h_r about body z, the Euler equation of the body
///   with spinning rotors is J omega_dot = tau - omega x (J omega + h_r) - h_r_dot
///   (docs/theory.md, "Rotor gyroscopic terms"); h_r_dot is the reaction torque of the
///   rotors' acceleration. The caller (plant.hpp) computes h_r from the rotor speeds.
/// - Optional linear drag (not in the paper's model): body force -m diag(k) R(q)^T v. It
///   matters for attitude estimation: without it a tilted vehicle accelerates forever and
///   its accelerometer reads thrust along body z only, so no accelerometer-aided filter
///   can observe a steady tilt; with it the specific force tends to -g in the inertial frame.
/// The attitude derivative and R(q) come from quaternion.hpp; nothing here allocates.

#include "quadftc/quaternion.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// Mass properties of the simulated body.
template <typename Scalar>
struct RigidBodyParams {
  Scalar mass_kg;           ///< m
  Vec3<Scalar> inertia_kgm2;  ///< diag(J_phi, J_theta, J_psi) [kg m^2], all > 0
  Scalar gravity_mps2;      ///< g, along +z of NED
  Vec3<Scalar> linear_drag_per_s = Vec3<Scalar>::Zero();  ///< k: drag force / (m * body velocity) [1/s]
  Scalar rotor_inertia_kgm2 = Scalar(0);  ///< J_r of one rotor about its axis (0: no gyroscopic terms)
};

/// Full state of the body.
template <typename Scalar>
struct RigidBodyState {
  Vec3<Scalar> position_m = Vec3<Scalar>::Zero();      ///< NED [m]
  Vec3<Scalar> velocity_mps = Vec3<Scalar>::Zero();    ///< NED [m/s]
  Quat<Scalar> attitude = Quat<Scalar>::Identity();    ///< body to NED, unit
  Vec3<Scalar> body_rate_rad_s = Vec3<Scalar>::Zero();  ///< omega, FRD [rad/s]
};

/// Time derivative of RigidBodyState (the quaternion part scalar first).
template <typename Scalar>
struct RigidBodyRate {
  Vec3<Scalar> velocity_mps;
  Vec3<Scalar> acceleration_mps2;
  Vec4<Scalar> attitude_rate;  ///< (r0_dot, r_dot)
  Vec3<Scalar> angular_acceleration_rad_s2;
};

/// The rigid body: equations of motion and a fixed-step RK4 integrator.
/// Invariant: after every step the attitude is renormalised to unit length.
template <typename Scalar>
class RigidBody {
 public:
  explicit RigidBody(const RigidBodyParams<Scalar>& params) noexcept
      : params_(params), inverse_inertia_(params.inertia_kgm2.cwiseInverse()) {}

  [[nodiscard]] const RigidBodyParams<Scalar>& params() const noexcept { return params_; }

  /// Equations of motion for wrench w = (U, tau).
  /// @note Eqs. (5)-(10) of the paper, extended to the horizontal axes.
  [[nodiscard]] RigidBodyRate<Scalar> derivative(const RigidBodyState<Scalar>& x, const Vec4<Scalar>& w) const noexcept {
    return derivative(x, w, Vec3<Scalar>::Zero());
  }

  /// Equations of motion with rotor angular momentum h_r [kg m^2/s] (body frame): the
  /// torque in w must already include the reaction -h_r_dot.
  [[nodiscard]] RigidBodyRate<Scalar> derivative(const RigidBodyState<Scalar>& x, const Vec4<Scalar>& w,
                                                 const Vec3<Scalar>& rotor_momentum) const noexcept {
    RigidBodyRate<Scalar> d;
    d.velocity_mps = x.velocity_mps;
    const Mat3<Scalar> r = rotation_matrix<Scalar>(x.attitude);
    d.acceleration_mps2 = r * specific_force_body(x, r, w);
    d.acceleration_mps2.z() += params_.gravity_mps2;
    d.attitude_rate = quaternion_rate<Scalar>(x.attitude, x.body_rate_rad_s);
    const Vec3<Scalar> torque = w.template tail<3>();
    const Vec3<Scalar> momentum = params_.inertia_kgm2.cwiseProduct(x.body_rate_rad_s) + rotor_momentum;
    d.angular_acceleration_rad_s2 = inverse_inertia_.cwiseProduct(torque - x.body_rate_rad_s.cross(momentum));
    return d;
  }

  /// Specific force in FRD that an ideal accelerometer at the centre of mass reads:
  /// (total force - gravity) / m = (0, 0, -U / m) - diag(k) R^T v. In hover it is (0, 0, -g).
  [[nodiscard]] Vec3<Scalar> specific_force_body(const RigidBodyState<Scalar>& x, const Vec4<Scalar>& w) const noexcept {
    return specific_force_body(x, rotation_matrix<Scalar>(x.attitude), w);
  }

  /// One RK4 step of length dt [s]. The wrench varies linearly from w_start to w_end over
  /// the step (the motor speeds move during it); pass the same value twice for a hold.
  [[nodiscard]] RigidBodyState<Scalar> step(const RigidBodyState<Scalar>& x, const Vec4<Scalar>& w_start,
                                            const Vec4<Scalar>& w_end, Scalar dt) const noexcept {
    return step(x, w_start, w_end, dt, Vec3<Scalar>::Zero(), Vec3<Scalar>::Zero());
  }

  /// RK4 step with the rotor momentum varying linearly from h_start to h_end over the step;
  /// the reaction torque -(h_end - h_start) / dt is added to the wrench's torque.
  [[nodiscard]] RigidBodyState<Scalar> step(const RigidBodyState<Scalar>& x, const Vec4<Scalar>& w_start,
                                            const Vec4<Scalar>& w_end, Scalar dt, const Vec3<Scalar>& h_start,
                                            const Vec3<Scalar>& h_end) const noexcept {
    Vec4<Scalar> reaction = Vec4<Scalar>::Zero();
    if (dt > Scalar(0)) reaction.template tail<3>() = -(h_end - h_start) / dt;
    const Vec4<Scalar> w0 = w_start + reaction, w1 = w_end + reaction;
    const Vec4<Scalar> w_mid = Scalar(0.5) * (w0 + w1);
    const Vec3<Scalar> h_mid = Scalar(0.5) * (h_start + h_end);
    const Scalar half = Scalar(0.5) * dt;
    const RigidBodyRate<Scalar> k1 = derivative(x, w0, h_start);
    const RigidBodyRate<Scalar> k2 = derivative(advance(x, k1, half), w_mid, h_mid);
    const RigidBodyRate<Scalar> k3 = derivative(advance(x, k2, half), w_mid, h_mid);
    const RigidBodyRate<Scalar> k4 = derivative(advance(x, k3, dt), w1, h_end);
    const Scalar sixth = dt / Scalar(6);
    RigidBodyState<Scalar> out;
    out.position_m = x.position_m + sixth * (k1.velocity_mps + Scalar(2) * (k2.velocity_mps + k3.velocity_mps) +
                                             k4.velocity_mps);
    out.velocity_mps = x.velocity_mps + sixth * (k1.acceleration_mps2 +
                                                 Scalar(2) * (k2.acceleration_mps2 + k3.acceleration_mps2) +
                                                 k4.acceleration_mps2);
    const Vec4<Scalar> q = to_wxyz<Scalar>(x.attitude) +
                           sixth * (k1.attitude_rate + Scalar(2) * (k2.attitude_rate + k3.attitude_rate) + k4.attitude_rate);
    out.attitude = normalised(q);
    out.body_rate_rad_s = x.body_rate_rad_s + sixth * (k1.angular_acceleration_rad_s2 +
                                                       Scalar(2) * (k2.angular_acceleration_rad_s2 +
                                                                    k3.angular_acceleration_rad_s2) +
                                                       k4.angular_acceleration_rad_s2);
    return out;
  }

  /// Angular momentum in the inertial frame, R(q) (J omega + h_r) [kg m^2/s] (conserved
  /// when tau = 0).
  [[nodiscard]] Vec3<Scalar> angular_momentum_inertial(const RigidBodyState<Scalar>& x,
                                                       const Vec3<Scalar>& rotor_momentum = Vec3<Scalar>::Zero()) const noexcept {
    return rotation_matrix<Scalar>(x.attitude) * (params_.inertia_kgm2.cwiseProduct(x.body_rate_rad_s) + rotor_momentum);
  }

  /// Rotational kinetic energy 1/2 omega^T J omega [J] (conserved when tau = 0).
  [[nodiscard]] Scalar rotational_energy(const RigidBodyState<Scalar>& x) const noexcept {
    return Scalar(0.5) * x.body_rate_rad_s.dot(params_.inertia_kgm2.cwiseProduct(x.body_rate_rad_s));
  }

 private:
  [[nodiscard]] Vec3<Scalar> specific_force_body(const RigidBodyState<Scalar>& x, const Mat3<Scalar>& r,
                                                 const Vec4<Scalar>& w) const noexcept {
    const Vec3<Scalar> drag = params_.linear_drag_per_s.cwiseProduct(r.transpose() * x.velocity_mps);
    return Vec3<Scalar>(-drag.x(), -drag.y(), -w(0) / params_.mass_kg - drag.z());
  }

  // Euler sub-step x + h k for the RK4 stages (the stage quaternion is left unnormalised,
  // as RK4 requires; only the final state is projected back onto the unit sphere).
  static RigidBodyState<Scalar> advance(const RigidBodyState<Scalar>& x, const RigidBodyRate<Scalar>& k,
                                        Scalar h) noexcept {
    RigidBodyState<Scalar> y;
    y.position_m = x.position_m + h * k.velocity_mps;
    y.velocity_mps = x.velocity_mps + h * k.acceleration_mps2;
    y.attitude = from_wxyz<Scalar>(to_wxyz<Scalar>(x.attitude) + h * k.attitude_rate);
    y.body_rate_rad_s = x.body_rate_rad_s + h * k.angular_acceleration_rad_s2;
    return y;
  }

  // Unit quaternion from a 4-vector; identity if it is zero or non-finite.
  static Quat<Scalar> normalised(const Vec4<Scalar>& q) noexcept {
    const Scalar n = q.norm();
    if (!(n > Constants<Scalar>::epsilon()) || !std::isfinite(n)) return Quat<Scalar>::Identity();
    return from_wxyz<Scalar>(q / n);
  }

  RigidBodyParams<Scalar> params_;
  Vec3<Scalar> inverse_inertia_;
};

using RigidBodyf = RigidBody<float>;
using RigidBodyd = RigidBody<double>;

}  // namespace quadftc::sim
