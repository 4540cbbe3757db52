#pragma once
/// @file pid.hpp
/// @brief PID attitude controller on the error quaternion: the baseline of the paper's
/// Fig. 11, allocated with the healthy mixer.
///
/// Conventions (docs/design.md §2):
/// - Frames and quaternion as in backstepping.hpp; q_e = q_d^* (x) q on the short
///   hemisphere (quadftc::error_quaternion), attitude error e = 2 r_e [rad] (the rotation
///   vector to first order, |e| <= 2).
/// - Per body axis i: tau_i = J_i (-kp_i e_i - ki_i I_i - kd_i omega_e_i + a_i), I_i = integral
///   of e_i [rad s], omega_e = omega - R_e^T omega_d and a = R_e^T omega_d_dot from the
///   setpoint (both zero for a constant q_d). No gyroscopic feed-forward: a plain PID with
///   rate feed-forward, as a flight controller has.
/// - U = m g / max(R33, min_r33) in attitude mode; with the altitude loop,
///   U = m (g + kp_z (p_z - p_zd) + kd_z v_z) / max(R33, min_r33) (NED: p_z down).
/// - Anti-windup: the integral is clamped so |ki_i I_i| <= integral_limit_i, and is held
///   while the allocation reports a saturated rotor (conditional integration).

#include <cmath>
#include <cstddef>

#include "quadftc/backstepping.hpp"
#include "quadftc/controller.hpp"
#include "quadftc/detail/law_helpers.hpp"
#include "quadftc/params.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// PID attitude controller. Models the Controller concept (controller.hpp): compute()
/// gives the wrench, effectiveness() the healthy mixer, adapt() integrates the error; it
/// has no estimates.
///
/// Invariants: built from valid configuration (PidGains::validate(),
/// BacksteppingOptions::validate(), VehicleParams::validate(), a finite
/// mixer) it uses exactly the given values; otherwise it holds zeros, compute() returns
/// the refused output (zero wrench, bad_params) and status() reports bad_params
/// (docs/design.md §10). |ki_i I_i| <= integral_limit_i always.
template <typename Scalar>
class PidAttitude {
 public:
  /// @param mixer healthy effectiveness M (mixer.hpp).
  /// @param options mode and min_r33 are used (the switching option is not: PID always
  ///        takes the short hemisphere).
  PidAttitude(const VehicleParams<Scalar>& vehicle, const PidGains<Scalar>& gains, const Mat4<Scalar>& mixer,
              const BacksteppingOptions<Scalar>& options = {}) noexcept
      : mixer_(mixer), options_(options) {
    bool body_valid = false;
    body_ = detail::RigidBodyModel<Scalar>::from(vehicle, body_valid);
    if (!body_valid || !is_valid(gains.validate()) || !is_valid(options.validate()) ||
        !detail::mixer_valid(mixer)) {
      body_ = detail::RigidBodyModel<Scalar>{};
      mixer_.setZero();
      options_ = BacksteppingOptions<Scalar>{};
      status_ = Status::bad_params;
      return;
    }
    for (int i = 0; i < 3; ++i) {
      const auto u = static_cast<std::size_t>(i);
      kp_(i) = gains.kp[u];
      kd_(i) = gains.kd[u];
      ki_(i) = gains.ki[u];
      limit_(i) = gains.integral_limit[u];
    }
    kp_z_ = gains.kp_z;
    kd_z_ = gains.kd_z;
  }

  /// Wrench demand of the PID law. LawOutput::z holds the PID error (p_z - p_zd, e) and
  /// stabilising holds -(p_z - p_zd, r_e), so logs line up with the backstepping laws.
  [[nodiscard]] LawOutput<Scalar> compute(const VehicleState<Scalar>& state,
                                          const Setpoint<Scalar>& setpoint) noexcept {
    LawOutput<Scalar> out;  // the one return object of every path
    if (status_ != Status::ok) {
      detail::set_refused(out);
      return out;
    }
    Status st = Status::ok;
    const bool use_altitude = options_.mode == ControlMode::altitude_attitude;
    const Setpoint<Scalar> sp = detail::sanitize_setpoint<Scalar>(setpoint, state.position_z_m, use_altitude, st);
    const VehicleState<Scalar> x = detail::sanitize_state<Scalar>(state, sp, use_altitude, st);

    const Quat<Scalar> qe = error_quaternion<Scalar>(sp.attitude, x.attitude);
    const Vec3<Scalar> e = Scalar(2) * qe.vec();
    const Scalar e_z = x.position_z_m - sp.position_z_m;  // 0 in attitude mode
    // Rate damping on omega - R_e^T omega_d, plus the reference acceleration (zero omega_d:
    // damping on omega, the PD form).
    const detail::BodyReference<Scalar> ref = detail::body_reference(qe, sp);
    const Vec3<Scalar> accel = -kp_.cwiseProduct(e) - ki_.cwiseProduct(integral_) -
                               kd_.cwiseProduct(x.body_rate_rad_s - ref.rate) + ref.accel;

    const Scalar r33_measured = quadftc::r33<Scalar>(x.attitude);
    const Scalar r33_used = detail::floor_r33(r33_measured, options_.min_r33, st);
    out.wrench(0) = body_.mass_kg * (body_.gravity_mps2 + kp_z_ * e_z + kd_z_ * x.velocity_z_mps) / r33_used;
    out.wrench.template tail<3>() = body_.inertia_kgm2.cwiseProduct(accel);
    out.z << e_z, e;
    out.stabilising << -e_z, -qe.vec();
    out.g2(0) = -r33_measured / body_.mass_kg;
    out.g2.template tail<3>() = body_.inv_inertia_kgm2;
    out.error = qe;
    detail::hover_if_non_finite(out, body_.mass_kg, body_.gravity_mps2, st);
    out.status = st;
    return out;
  }

  /// The healthy mixer M: PID knows nothing of faults.
  [[nodiscard]] const Mat4<Scalar>& effectiveness() const noexcept { return mixer_; }

  /// Integrate the attitude error of this step's output over dt, then clamp. Held (and
  /// adaptation_frozen returned) while any rotor is saturated; bad_dt for dt <= 0,
  /// non-finite, or above max_dt_s; bad_params (nothing integrated) when invalid.
  /// @tparam AllocationT any type with `saturated` (bit s: rotor s), e.g. quadftc::Allocation.
  template <typename AllocationT>
  [[nodiscard]] Status adapt(const LawOutput<Scalar>& out, const AllocationT& allocation, Scalar dt_s) noexcept {
    if (status_ != Status::ok) return Status::bad_params;
    if (!(dt_s > Scalar(0) && dt_s <= max_dt_s())) return Status::bad_dt;
    if (allocation.saturated != 0u) return Status::adaptation_frozen;
    const Vec3<Scalar> e = out.z.template tail<3>();
    if (!all_finite(e)) return Status::adaptation_frozen;
    for (int i = 0; i < 3; ++i) {
      // |ki I| <= limit; ki = 0 keeps I at 0.
      const Scalar bound = ki_(i) > Scalar(0) ? limit_(i) / ki_(i) : Scalar(0);
      integral_(i) = clamp(integral_(i) + dt_s * e(i), -bound, bound);
    }
    return Status::ok;
  }

  /// Integrator to zero.
  void reset() noexcept { integral_.setZero(); }

  /// Longest accepted integration step [s].
  [[nodiscard]] static constexpr Scalar max_dt_s() noexcept { return Scalar(0.1); }
  /// I, the integral of e [rad s].
  [[nodiscard]] const Vec3<Scalar>& integral() const noexcept { return integral_; }
  /// bad_params when the configuration was invalid (the law refuses to run), ok otherwise.
  [[nodiscard]] Status status() const noexcept { return status_; }

 private:


  detail::RigidBodyModel<Scalar> body_{};
  Vec3<Scalar> kp_ = Vec3<Scalar>::Zero();
  Vec3<Scalar> ki_ = Vec3<Scalar>::Zero();
  Vec3<Scalar> kd_ = Vec3<Scalar>::Zero();
  Vec3<Scalar> limit_ = Vec3<Scalar>::Zero();
  Vec3<Scalar> integral_ = Vec3<Scalar>::Zero();
  Scalar kp_z_{};
  Scalar kd_z_{};
  Mat4<Scalar> mixer_;
  BacksteppingOptions<Scalar> options_;
  Status status_ = Status::ok;
};

using PidAttitudef = PidAttitude<float>;
using PidAttituded = PidAttitude<double>;

}  // namespace quadftc
