#pragma once
/// @file backstepping.hpp
/// @brief Nominal backstepping law of eqs. (25)-(26), split into a wrench demand and an
/// allocation (docs/design.md §5), and the NominalBackstepping controller built on it.
///
/// Conventions (docs/design.md §2):
/// - Inertial frame NED (z down, so p_z grows downwards), body frame FRD.
/// - q = (r0, r), scalar first, Hamilton product, body to inertial. Eigen: r0 = w(), r = vec().
/// - omega: body rate [rad/s] in FRD. U: total thrust [N] along -z_B. tau [N m] in FRD.
/// - Setpoints enter through the error quaternion q_e = q_d^* (x) q (docs/design.md §7.5); the
///   paper's law is the case q_d = (1, 0, 0, 0). q_e obeys eq. (9) for constant q_d, and
///   with omega replaced by omega_e (below) for a moving one.
/// - Wrench w = (U, tau_phi, tau_theta, tau_psi) = g2^-1 v with
///   v = -f2 + D alpha_dot + C alpha - K z, alpha = -(p_z - p_zd, r_e),
///   z = (v_z + d1 (p_z - p_zd), omega_e + diag(d2..d4) r_e),
///   alpha_dot = -(v_z, 1/2 (r0 I + S(r)) omega_e), f2 = (g, -J^-1 (omega x J omega)),
///   omega_e = omega - R_e^T omega_d, and the attitude rows of v gain the reference's
///   R_e^T omega_d_dot - omega_e x R_e^T omega_d (zero for the paper's constant q_d;
///   docs/theory.md, "Reference feed-forward"),
///   g2 = diag(-R33/m, 1/J1, 1/J2, 1/J3)   (signs restored in docs/design.md §5).
/// - Lyapunov function V = c1/2 (p_z - p_zd)^2 + c2 ((1 - r0)^2 + r^T r) + 1/2 z^T z, with
///   V_dot = -alpha^T C D alpha - z^T K z on the unsaturated, fault-free closed loop.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "quadftc/controller.hpp"
#include "quadftc/detail/law_helpers.hpp"
#include "quadftc/params.hpp"
#include "quadftc/presets.hpp"  // kept for callers that reach the presets through this header
#include "quadftc/quaternion.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// Which of the two quaternions q_e and -q_e (the same attitude) the law regulates to
/// (1, 0, 0, 0).
/// - shortest: r0 >= 0 every step (quadftc::error_quaternion). Never travels more than
///   180 deg, but the command flips sign when noise moves r0 across 0.
/// - hysteresis: Remark 6. Keep h in {-1, +1}, use h q_e, and flip h only when
///   h r0 < -delta. h starts from the sign of the first sample after construction or
///   reset(), so a start near 180 deg goes the short way and noise cannot make it chatter.
/// - none: the paper's semi-global law on q_d^* (x) q as given (Remark 3): a start on the
///   r0 < 0 hemisphere unwinds through up to 360 deg. For analysis only.
enum class HemisphereSwitching : std::uint8_t { shortest, hysteresis, none };

/// Fields of BacksteppingOptions, for BacksteppingOptions::validate().
enum class BacksteppingOptionsField : std::uint8_t {
  none = 0,
  mode = 1u << 0,
  switching = 1u << 1,
  hysteresis_margin = 1u << 2,
  min_r33 = 1u << 3,
};
namespace detail {
template <>
struct is_field_set<BacksteppingOptionsField> : std::true_type {};
}  // namespace detail

/// Options of the law that are not gains.
template <typename Scalar>
struct BacksteppingOptions {
  ControlMode mode = ControlMode::attitude;
  HemisphereSwitching switching = HemisphereSwitching::shortest;
  /// delta of the hysteresis, in (0, 1): flip h when h r0 < -delta.
  Scalar hysteresis_margin = Scalar(0.1);
  /// Floor of R33 in U = -m v1 / R33, in (0, 1]; cos(75 deg) by default (docs/design.md §7.4).
  Scalar min_r33 = Scalar(0.25881904510252074);

  /// Enumerators in range, 0 < hysteresis_margin < 1, 0 < min_r33 <= 1.
  [[nodiscard]] constexpr BacksteppingOptionsField validate() const noexcept {
    using detail::flag_unless;
    BacksteppingOptionsField e = BacksteppingOptionsField::none;
    e |= flag_unless(mode == ControlMode::attitude || mode == ControlMode::altitude_attitude,
                     BacksteppingOptionsField::mode);
    e |= flag_unless(switching == HemisphereSwitching::shortest || switching == HemisphereSwitching::hysteresis ||
                         switching == HemisphereSwitching::none,
                     BacksteppingOptionsField::switching);
    e |= flag_unless(hysteresis_margin > Scalar(0) && hysteresis_margin < Scalar(1),
                     BacksteppingOptionsField::hysteresis_margin);
    e |= flag_unless(min_r33 > Scalar(0) && min_r33 <= Scalar(1), BacksteppingOptionsField::min_r33);
    return e;
  }
};

[[nodiscard]] constexpr const char* field_name(BacksteppingOptionsField set) noexcept {
  switch (detail::lowest_field(set)) {
    case BacksteppingOptionsField::mode: return "mode";
    case BacksteppingOptionsField::switching: return "switching";
    case BacksteppingOptionsField::hysteresis_margin: return "hysteresis_margin";
    case BacksteppingOptionsField::min_r33: return "min_r33";
    default: return "none";
  }
}

/// The nominal backstepping law (no allocation): state and setpoint to wrench demand.
///
/// Invariants: a law built from valid configuration (VehicleParams::validate(),
/// BacksteppingGains::validate() and
/// BacksteppingOptions::validate() clean) uses exactly the given values; one built from
/// invalid configuration holds zeros instead, compute() returns the refused output (zero
/// wrench, bad_params) and status() reports bad_params (docs/design.md §10). compute()
/// never returns a non-finite field.
template <typename Scalar>
class BacksteppingLaw {
 public:
  /// @param vehicle mass, inertia and gravity are used (rotor data belongs to the mixer);
  ///        the whole aggregate must pass VehicleParams::validate().
  /// @param gains c1, c2, d, k (BacksteppingGains::validate()).
  /// @param options mode, hemisphere switching, hysteresis margin, R33 floor
  ///        (BacksteppingOptions::validate()).
  BacksteppingLaw(const VehicleParams<Scalar>& vehicle, const BacksteppingGains<Scalar>& gains,
                  const BacksteppingOptions<Scalar>& options = {}) noexcept
      : options_(options) {
    bool body_valid = false;
    body_ = detail::RigidBodyModel<Scalar>::from(vehicle, body_valid);
    if (!body_valid || !is_valid(gains.validate()) || !is_valid(options.validate())) {
      body_ = detail::RigidBodyModel<Scalar>{};
      options_ = BacksteppingOptions<Scalar>{};
      status_ = Status::bad_params;
      return;
    }
    c1_ = gains.c1;
    c2_ = gains.c2;
    for (int i = 0; i < 4; ++i) {
      const auto u = static_cast<std::size_t>(i);
      d_(i) = gains.d[u];
      k_(i) = gains.k[u];
    }
  }

  /// Wrench demand w = g2^-1 v for the state and setpoint.
  /// U = -m v1 / max(R33, min_r33) (tilt_limited when the floor acts) and
  /// tau = omega x J omega + J (D' alpha_dot' + c2 alpha' - K' z' + R_e^T omega_d_dot -
  /// omega_e x R_e^T omega_d), primes = attitude rows.
  /// In attitude mode p_z, v_z are ignored: z1 = 0 and U = m g / R33.
  /// @note Eqs. (25)-(26) of the paper with the signs of docs/design.md §5.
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

    const Quat<Scalar> qe = select_hemisphere(sp.attitude.conjugate() * x.attitude);
    const Scalar r0 = qe.w();
    const Vec3<Scalar> r = qe.vec();
    const Vec3<Scalar>& body_rate_rad_s = x.body_rate_rad_s;  // omega
    // Reference feed-forward: the error kinematics run on omega_e = omega - R_e^T omega_d
    // (zero omega_d: omega_e = omega, the paper's law).
    const detail::BodyReference<Scalar> ref = detail::body_reference(qe, sp);
    const Vec3<Scalar> rate_error = body_rate_rad_s - ref.rate;  // omega_e

    // Attitude mode: sanitize_state set p_z = p_zd and v_z = 0 (Section 4).
    const Scalar e_z = x.position_z_m - sp.position_z_m;
    const Scalar v_z = x.velocity_z_mps;

    // Eq. (26): alpha, z; alpha_dot from eq. (9) applied to q_e.
    out.stabilising << -e_z, -r;
    const Vec3<Scalar> d_att = d_.template tail<3>();
    const Vec3<Scalar> k_att = k_.template tail<3>();
    out.z(0) = v_z + d_(0) * e_z;
    out.z.template tail<3>() = rate_error + d_att.cwiseProduct(r);
    const Scalar alpha_dot_z = -v_z;
    const Vec3<Scalar> alpha_dot_att = Scalar(-0.5) * (r0 * rate_error + r.cross(rate_error));

    // Eq. (25): v = -f2 + D alpha_dot + C alpha - K z.
    const Scalar v1 = -body_.gravity_mps2 + d_(0) * alpha_dot_z + c1_ * out.stabilising(0) - k_(0) * out.z(0);
    const Vec3<Scalar> jw = body_.inertia_kgm2.cwiseProduct(body_rate_rad_s);
    // The attitude rows of v, plus d/dt (R_e^T omega_d) so that z_dot keeps its fault-free form.
    const Vec3<Scalar> v_att_ff = d_att.cwiseProduct(alpha_dot_att) + c2_ * out.stabilising.template tail<3>() -
                                  k_att.cwiseProduct(out.z.template tail<3>()) + ref.accel -
                                  rate_error.cross(ref.rate);

    const Scalar r33_measured = quadftc::r33<Scalar>(x.attitude);
    const Scalar r33_used = detail::floor_r33(r33_measured, options_.min_r33, st);
    // wrench = g2^-1 v; -f2's J^-1 (omega x J omega), scaled by J, cancels the gyroscopic term.
    out.wrench(0) = -body_.mass_kg * v1 / r33_used;
    out.wrench.template tail<3>() = body_rate_rad_s.cross(jw) + body_.inertia_kgm2.cwiseProduct(v_att_ff);

    out.g2(0) = -r33_measured / body_.mass_kg;
    out.g2.template tail<3>() = body_.inv_inertia_kgm2;
    out.error = qe;

    detail::hover_if_non_finite(out, body_.mass_kg, body_.gravity_mps2, st);
    out.status = st;
    return out;
  }

  /// V = c1/2 alpha1^2 + c2 ((1 - r0)^2 + r^T r) + 1/2 z^T z for a computed output (q_e,
  /// alpha and z of that step), the Lyapunov function of docs/design.md §5.
  [[nodiscard]] Scalar lyapunov(const LawOutput<Scalar>& out) const noexcept {
    const Scalar a1 = out.stabilising(0);
    const Scalar one_minus_r0 = Scalar(1) - out.error.w();
    return Scalar(0.5) * c1_ * a1 * a1 + c2_ * (one_minus_r0 * one_minus_r0 + out.error.vec().squaredNorm()) +
           Scalar(0.5) * out.z.squaredNorm();
  }

  /// Forget the hysteresis sign (the next sample sets it again).
  void reset() noexcept { hemisphere_ = Scalar(0); }

  /// h of Remark 6: +1 or -1 once a sample has been seen in hysteresis mode, 0 before.
  [[nodiscard]] Scalar hemisphere() const noexcept { return hemisphere_; }
  /// bad_params when the configuration was invalid (the law refuses to run), ok otherwise.
  [[nodiscard]] Status status() const noexcept { return status_; }
  [[nodiscard]] const BacksteppingOptions<Scalar>& options() const noexcept { return options_; }
  [[nodiscard]] Scalar mass_kg() const noexcept { return body_.mass_kg; }
  [[nodiscard]] Scalar gravity_mps2() const noexcept { return body_.gravity_mps2; }
  [[nodiscard]] const Vec3<Scalar>& inertia_kgm2() const noexcept { return body_.inertia_kgm2; }
  [[nodiscard]] Scalar c1() const noexcept { return c1_; }
  [[nodiscard]] Scalar c2() const noexcept { return c2_; }
  [[nodiscard]] const Vec4<Scalar>& d() const noexcept { return d_; }
  [[nodiscard]] const Vec4<Scalar>& k() const noexcept { return k_; }

 private:

  [[nodiscard]] Quat<Scalar> select_hemisphere(const Quat<Scalar>& raw) noexcept {
    switch (options_.switching) {
      case HemisphereSwitching::none:
        return raw;
      case HemisphereSwitching::hysteresis: {
        if (hemisphere_ == Scalar(0)) {
          hemisphere_ = raw.w() < Scalar(0) ? Scalar(-1) : Scalar(1);
        } else if (hemisphere_ * raw.w() < -options_.hysteresis_margin) {
          hemisphere_ = -hemisphere_;
        }
        return Quat<Scalar>(hemisphere_ * raw.coeffs());
      }
      case HemisphereSwitching::shortest:
      default:
        return positive_hemisphere<Scalar>(raw);
    }
  }

  detail::RigidBodyModel<Scalar> body_{};
  Vec4<Scalar> d_ = Vec4<Scalar>::Zero();
  Vec4<Scalar> k_ = Vec4<Scalar>::Zero();
  Scalar c1_{};
  Scalar c2_{};
  Scalar hemisphere_ = Scalar(0);
  BacksteppingOptions<Scalar> options_;
  Status status_ = Status::ok;
};

/// Nominal backstepping controller: BacksteppingLaw allocated with the healthy mixer M.
/// Models the Controller concept (controller.hpp); adapt() does nothing and it has no
/// estimates.
template <typename Scalar>
class NominalBackstepping {
 public:
  /// @param mixer healthy effectiveness M (mixer.hpp), used as B for allocation.
  NominalBackstepping(const VehicleParams<Scalar>& vehicle, const BacksteppingGains<Scalar>& gains,
                      const Mat4<Scalar>& mixer, const BacksteppingOptions<Scalar>& options = {}) noexcept
      : law_(vehicle, gains, options), mixer_(mixer) {
    if (!detail::mixer_valid(mixer_)) mixer_.setZero();
    if (!detail::mixer_valid(mixer) || law_.status() != Status::ok) status_ = Status::bad_params;
  }

  /// @note Eqs. (25)-(26); see BacksteppingLaw::compute. The refused output (zero wrench,
  /// bad_params) when any configuration was invalid.
  [[nodiscard]] LawOutput<Scalar> compute(const VehicleState<Scalar>& state,
                                          const Setpoint<Scalar>& setpoint) noexcept {
    if (status_ != Status::ok) return detail::refused_output<Scalar>();
    return law_.compute(state, setpoint);
  }
  /// B used to allocate: the healthy mixer M (zero when the given one was not finite).
  [[nodiscard]] const Mat4<Scalar>& effectiveness() const noexcept { return mixer_; }
  /// Nothing to adapt (any allocation type is accepted).
  template <typename AllocationT>
  [[nodiscard]] Status adapt(const LawOutput<Scalar>& /*out*/, const AllocationT& /*allocation*/,
                             Scalar /*dt_s*/) noexcept {
    return Status::ok;
  }
  void reset() noexcept { law_.reset(); }
  [[nodiscard]] Scalar lyapunov(const LawOutput<Scalar>& out) const noexcept { return law_.lyapunov(out); }
  /// bad_params when the configuration (the mixer or the law's) was refused.
  [[nodiscard]] Status status() const noexcept { return status_; }
  [[nodiscard]] const BacksteppingLaw<Scalar>& law() const noexcept { return law_; }

 private:
  BacksteppingLaw<Scalar> law_;
  Mat4<Scalar> mixer_;
  Status status_ = Status::ok;
};

using BacksteppingLawf = BacksteppingLaw<float>;
using BacksteppingLawd = BacksteppingLaw<double>;
using NominalBacksteppingf = NominalBackstepping<float>;
using NominalBacksteppingd = NominalBackstepping<double>;

}  // namespace quadftc
