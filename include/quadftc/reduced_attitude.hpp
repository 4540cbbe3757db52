#pragma once
/// @file reduced_attitude.hpp
/// @brief Relaxed-hover control after the complete loss of one rotor: the direction of the
/// thrust axis and the collective are controlled with the three remaining rotors, yaw is
/// left to spin (Mueller & D'Andrea, ICRA 2014; Sun et al., IEEE T-RO 2021). Also the
/// switching wrapper (normal law <-> reduced attitude) and a rotor-speed loss check.
///
/// Conventions (docs/theory.md, "Reduced-attitude control after a rotor loss"):
/// - NED / FRD, q body to NED; thrust along -z_B. d_B = R(q)^T d_W is the desired thrust
///   direction d_W (world, unit, pointing up; the thrust axis of the setpoint attitude,
///   R(q_d) (0, 0, -1)) seen in the body.
/// - The primary axis n_bar (body, unit) is -z_B tilted by `tilt_rad` toward the rotor
///   opposite the lost one. In the relaxed hover the body spins about n_bar, which points
///   along d_W: the law drives d_B to n_bar and leaves the spin rate omega . d_B free.
/// - Law: omega_perp* = k_n (n_bar x d_B) (moves d_B toward n_bar, since d_B_dot =
///   -omega x d_B), alpha* = k_w (omega_perp* - omega_perp), tau* = J alpha* + omega x
///   (J omega + h_r) (dynamic inversion, h_r the rotors' momentum about z_B from the applied
///   speeds), of which the body x and y components are commanded; the collective
///   U = m (g - a_z*) / (-d_B,z) with a_z* = -kp_z (p_z - p_zd) - kd_z v_z. The three
///   remaining rotors solve (U, tau_x, tau_y) exactly (3 x 3 inverse of M's rows 0-2 on
///   their columns); the yaw torque is what that solution gives. A rotor may also stop
///   (the ESC stops it below its lowest running speed): when the exact solution is not
///   realisable, one rotor is fixed at its nearest realisable value (often the opposite
///   rotor at 0 while the spin builds up) and the other two fit the demand by least
///   squares; the wrench reported is the one the chosen speeds give (roll_pitch_reduced).
/// - Allocation through AttitudeLoop: the law chooses the four squared speeds itself (the
///   lost rotor's 0) and reports the wrench M x of that choice; effectiveness() is the
///   healthy M, regular and well conditioned, so the allocator's exact solution (limits
///   from 0) returns x, and the torque the gyro-clip stage computes, M x, is the torque of
///   the three running rotors.
/// - Units: as the vehicle preset (rad/s for rflysim_x450).
///
/// Bad input: non-finite state or setpoint -> hold (level target, hover thrust) with
/// bad_state / bad_setpoint; the collective's up-component is bounded below
/// (tilt_limited). Bad parameters (non-positive gains, tilt outside [0, 60 deg], singular
/// 3-rotor matrix, lost rotor out of range) are reported with bad_params, never replaced
/// silently: status() carries it and compute() then commands hover thrust with zero torque.

#include <cmath>
#include <cstdint>

#include "quadftc/backstepping.hpp"
#include "quadftc/params.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// Gains of the reduced-attitude law (docs/theory.md gives the tuning).
template <typename Scalar>
struct ReducedAttitudeGains {
  Scalar tilt_rad;           ///< angle of n_bar from -z_B toward the opposite rotor
  Scalar k_axis_per_s;       ///< k_n: thrust-axis error -> perpendicular rate [1/s]
  Scalar k_rate_per_s;       ///< k_w: perpendicular rate error -> angular acceleration [1/s]
  Scalar kp_z;               ///< altitude error gain [1/s^2]
  Scalar kd_z;               ///< vertical velocity gain [1/s]
  Scalar min_up_component;   ///< lower bound of -d_B,z in the collective (tilt limit)
};

/// Default gains for a 450-class quad: 20 deg tilt, axis 6 1/s, rate 30 1/s, altitude
/// omega_n = 2 rad/s, zeta = 1.
template <typename Scalar>
[[nodiscard]] constexpr ReducedAttitudeGains<Scalar> default_reduced_attitude_gains() noexcept {
  return ReducedAttitudeGains<Scalar>{Scalar(20) * Constants<Scalar>::deg_to_rad(), Scalar(6), Scalar(30),
                                      Scalar(4), Scalar(4), Scalar(0.5)};
}

/// The reduced-attitude law; models the Controller concept of AttitudeLoop.
template <typename Scalar>
class ReducedAttitude {
 public:
  /// @param mixer healthy effectiveness M (x_mixer for the X450)
  /// @param rotor_inertia_kgm2 J_r of one rotor (0: no gyroscopic feed-forward)
  /// @param lost_rotor index 0..3 of the lost rotor
  ReducedAttitude(const VehicleParams<Scalar>& vehicle, const ReducedAttitudeGains<Scalar>& gains,
                  const Mat4<Scalar>& mixer, Scalar rotor_inertia_kgm2, int lost_rotor = 0) noexcept
      : vehicle_(vehicle), gains_(gains), mixer_(mixer), rotor_inertia_(rotor_inertia_kgm2) {
    inertia_ = Vec3<Scalar>(vehicle.inertia_kgm2[0], vehicle.inertia_kgm2[1], vehicle.inertia_kgm2[2]);
    const bool body_ok = std::isfinite(vehicle.mass_kg) && vehicle.mass_kg > Scalar(0) &&
                         all_finite(inertia_) && inertia_.minCoeff() > Scalar(0) &&
                         std::isfinite(vehicle.gravity_mps2) && vehicle.gravity_mps2 > Scalar(0) &&
                         std::isfinite(vehicle.rotor_speed_min) && vehicle.rotor_speed_min >= Scalar(0);
    const Scalar max_tilt = Scalar(60) * Constants<Scalar>::deg_to_rad();
    const bool gains_ok = gains.tilt_rad >= Scalar(0) && gains.tilt_rad <= max_tilt && gains.k_axis_per_s > Scalar(0) &&
                          gains.k_rate_per_s > Scalar(0) && gains.kp_z > Scalar(0) && gains.kd_z > Scalar(0) &&
                          gains.min_up_component > Scalar(0) && gains.min_up_component <= Scalar(1) &&
                          std::isfinite(gains.k_axis_per_s) && std::isfinite(gains.k_rate_per_s) &&
                          std::isfinite(gains.kp_z) && std::isfinite(gains.kd_z);
    if (!body_ok || !gains_ok || !all_finite(mixer_) || !(rotor_inertia_ >= Scalar(0)) || !std::isfinite(rotor_inertia_)) {
      config_status_ |= Status::bad_params;
    }
    if (!(rotor_inertia_ >= Scalar(0)) || !std::isfinite(rotor_inertia_)) rotor_inertia_ = Scalar(0);
    if (!all_finite(inertia_) || !(inertia_.minCoeff() > Scalar(0))) inertia_ = Vec3<Scalar>::Ones();
    set_lost_rotor(lost_rotor);
  }

  /// Select the lost rotor (0..3): rebuilds n_bar, the 3-rotor inverse and effectiveness().
  /// Out of range: bad_params, and the law commands hover thrust with zero torque.
  void set_lost_rotor(int s) noexcept {
    lost_status_ = Status::ok;
    if (s < 0 || s > 3) {
      lost_status_ |= Status::bad_params;
      s = 0;
    }
    lost_ = s;
    const Eigen::Index l = s;
    // Rotor position from M's roll/pitch rows: M(1, s) = -rho y_s, M(2, s) = rho x_s.
    const Scalar rho = mixer_(0, l);
    Vec3<Scalar> away(Scalar(0), Scalar(0), Scalar(0));
    if (rho > Scalar(0)) away = Vec3<Scalar>(-mixer_(2, l) / rho, mixer_(1, l) / rho, Scalar(0));  // -(x_s, y_s)
    const Scalar norm = away.norm();
    if (!(norm > Scalar(0))) {
      lost_status_ |= Status::bad_params;
      away = Vec3<Scalar>::UnitX();
    } else {
      away /= norm;
    }
    const Scalar tilt = clamp(gains_.tilt_rad, Scalar(0), Scalar(60) * Constants<Scalar>::deg_to_rad());
    n_bar_ = std::sin(tilt) * away - std::cos(tilt) * Vec3<Scalar>::UnitZ();
    // The three remaining columns of rows 0..2.
    Mat3<Scalar> b3;
    int k = 0;
    for (int r = 0; r < 4; ++r) {
      if (r == s) continue;
      remaining_[k] = r;
      b3.col(k) = mixer_.col(r).template head<3>();
      ++k;
    }
    const Scalar det = b3.determinant();
    const Scalar scale = b3.cwiseAbs().maxCoeff();
    if (!std::isfinite(det) || !(std::abs(det) > Scalar(1e-6) * scale * scale * scale)) {
      lost_status_ |= Status::bad_params;
      b3_inverse_.setZero();
    } else {
      b3_inverse_ = b3.inverse();
    }
    applied_sq_.setZero();
  }

  [[nodiscard]] int lost_rotor() const noexcept { return lost_; }
  /// n_bar in the body frame.
  [[nodiscard]] const Vec3<Scalar>& primary_axis() const noexcept { return n_bar_; }

  /// Wrench demand for the state and setpoint (see the file comment).
  [[nodiscard]] LawOutput<Scalar> compute(const VehicleState<Scalar>& state, const Setpoint<Scalar>& setpoint) noexcept {
    LawOutput<Scalar> out;
    out.status = Status::ok;
    out.stabilising.setZero();
    out.z.setZero();
    out.error = Quat<Scalar>::Identity();
    const Scalar m = vehicle_.mass_kg > Scalar(0) ? vehicle_.mass_kg : Scalar(1);
    const Scalar g = vehicle_.gravity_mps2 > Scalar(0) ? vehicle_.gravity_mps2 : Constants<Scalar>::standard_gravity();
    out.g2 = Vec4<Scalar>(-Scalar(1) / m, Scalar(1) / inertia_.x(), Scalar(1) / inertia_.y(), Scalar(1) / inertia_.z());
    const Scalar hover_u = m * g;
    Quat<Scalar> q_d = detail::sanitize_attitude<Scalar>(setpoint.attitude, Quat<Scalar>::Identity(),
                                                         Status::bad_setpoint, out.status);
    Quat<Scalar> q = detail::sanitize_attitude<Scalar>(state.attitude, q_d, Status::bad_state, out.status);
    Vec3<Scalar> omega = state.body_rate_rad_s;
    if (!all_finite(omega)) {
      omega.setZero();
      out.status |= Status::bad_state;
    }
    Scalar p_z = state.position_z_m, v_z = state.velocity_z_mps, p_zd = setpoint.position_z_m;
    if (!std::isfinite(p_z) || !std::isfinite(v_z)) {
      p_z = Scalar(0);
      v_z = Scalar(0);
      p_zd = Scalar(0);
      out.status |= Status::bad_state;
    }
    if (!std::isfinite(p_zd)) {
      p_zd = p_z;
      out.status |= Status::bad_setpoint;
    }
    if (has(config_status_ | lost_status_, Status::bad_params)) {
      out.status |= Status::bad_params;
      out.wrench = Vec4<Scalar>(hover_u, Scalar(0), Scalar(0), Scalar(0));
      return finish(out);
    }
    const Mat3<Scalar> r = rotation_matrix<Scalar>(q);
    const Vec3<Scalar> d_w = rotation_matrix<Scalar>(q_d) * Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(-1));
    const Vec3<Scalar> d_b = r.transpose() * d_w;
    const Vec3<Scalar> axis_error = n_bar_.cross(d_b);
    const Vec3<Scalar> omega_perp = omega - omega.dot(d_b) * d_b;
    const Vec3<Scalar> alpha = gains_.k_rate_per_s * (gains_.k_axis_per_s * axis_error - omega_perp);
    const Vec3<Scalar> h_r(Scalar(0), Scalar(0), rotor_momentum_z());
    const Vec3<Scalar> torque = inertia_.cwiseProduct(alpha) + omega.cross(inertia_.cwiseProduct(omega) + h_r);
    // Collective along -z_B whose vertical part holds the altitude.
    Scalar up = -d_b.z();
    if (up < gains_.min_up_component) {
      up = gains_.min_up_component;
      out.status |= Status::tilt_limited;
    }
    const Scalar a_z = -gains_.kp_z * (p_z - p_zd) - gains_.kd_z * v_z;
    Scalar u = m * (g - a_z) / up;
    u = clamp(u, Scalar(0), Scalar(4) * hover_u);
    Vec3<Scalar> demand3(u, torque.x(), torque.y());
    Vec3<Scalar> f = b3_inverse_ * demand3;  // squared speeds of the remaining rotors
    if (!fits(f)) {
      out.status |= Status::roll_pitch_reduced;
      // A rotor that must stop cannot give the torque along its own direction u; the rate
      // along v = z_B x u steers that axis instead through the gyroscopic coupling:
      // J_u alpha_u = -((omega x H) . u) ~ -H_z (omega . v), H_z = J_z omega_z + h_r,z.
      int stopped = -1;
      const Scalar lo = vehicle_.rotor_speed_min * vehicle_.rotor_speed_min;
      for (int k = 0; k < 3; ++k) {
        if (f(k) < Scalar(0.5) * lo) stopped = k;
      }
      const Scalar h_z = inertia_.z() * omega.z() + h_r.z();
      if (stopped >= 0) {
        const Eigen::Index c = remaining_[stopped];
        Vec3<Scalar> u_dir(mixer_(1, c), mixer_(2, c), Scalar(0));
        const Scalar un = u_dir.norm();
        const Scalar j_min = inertia_.minCoeff();
        if (un > Scalar(0) && std::abs(h_z) > Scalar(0.05) * j_min * gains_.k_rate_per_s) {
          u_dir /= un;
          const Vec3<Scalar> v_dir(-u_dir.y(), u_dir.x(), Scalar(0));
          const Scalar j_u = u_dir.x() * u_dir.x() * inertia_.x() + u_dir.y() * u_dir.y() * inertia_.y();
          const Scalar rate_v = clamp(-j_u * alpha.dot(u_dir) / h_z, -gains_.k_axis_per_s, gains_.k_axis_per_s);
          const Scalar alpha_v = gains_.k_rate_per_s * (rate_v - omega.dot(v_dir));
          const Vec3<Scalar> alpha2 = alpha - alpha.dot(v_dir) * v_dir + alpha_v * v_dir;
          const Vec3<Scalar> torque2 =
              inertia_.cwiseProduct(alpha2) + omega.cross(inertia_.cwiseProduct(omega) + h_r);
          demand3 = Vec3<Scalar>(u, torque2.x(), torque2.y());
        }
      }
      f = fit_with_one_stopped(demand3, f);
    }
    Vec4<Scalar> speeds_sq = Vec4<Scalar>::Zero();
    for (int k = 0; k < 3; ++k) speeds_sq(remaining_[k]) = f(k);
    out.wrench = mixer_ * speeds_sq;
    out.z = Vec4<Scalar>(p_z - p_zd, axis_error.x(), axis_error.y(), axis_error.z());
    out.stabilising = Vec4<Scalar>(-(p_z - p_zd), alpha.x(), alpha.y(), alpha.z());
    out.error = Quat<Scalar>::FromTwoVectors(d_b, n_bar_);
    return finish(out);
  }

  /// Allocation effectiveness: the healthy M (see the file comment).
  [[nodiscard]] const Mat4<Scalar>& effectiveness() const noexcept { return mixer_; }

  /// Records the applied squared speeds (for the rotor momentum of the next step).
  template <typename AllocationT>
  [[nodiscard]] Status adapt(const LawOutput<Scalar>& /*out*/, const AllocationT& allocation, Scalar /*dt_s*/) noexcept {
    if (all_finite(allocation.omega_sq)) applied_sq_ = allocation.omega_sq.cwiseMax(Scalar(0));
    return Status::ok;
  }

  void reset() noexcept { applied_sq_.setZero(); }
  [[nodiscard]] Status status() const noexcept { return config_status_ | lost_status_; }
  [[nodiscard]] Vec4<Scalar> theta_rho_hat() const noexcept { return Vec4<Scalar>::Zero(); }
  [[nodiscard]] Vec4<Scalar> theta_kappa_hat() const noexcept { return Vec4<Scalar>::Zero(); }

 private:
  // h_r,z = -J_r sum sign(M(3, s)) Omega_s over the running rotors (mixer.hpp: M(3, s) > 0
  // for a counter-clockwise rotor, whose spin vector points along -z_B).
  [[nodiscard]] Scalar rotor_momentum_z() const noexcept {
    Scalar h = Scalar(0);
    for (const int s : remaining_) {
      const Scalar spin = mixer_(3, s) > Scalar(0) ? Scalar(1) : Scalar(-1);
      h -= rotor_inertia_ * spin * std::sqrt(applied_sq_(s));
    }
    return h;
  }

  // A squared speed is realisable when it is 0 (rotor stopped) or in [min^2, max^2]
  // (the ESC stops the rotor below its lowest running speed).
  [[nodiscard]] bool realisable(Scalar f) const noexcept {
    const Scalar lo = vehicle_.rotor_speed_min * vehicle_.rotor_speed_min;
    const Scalar hi = vehicle_.rotor_speed_max * vehicle_.rotor_speed_max;
    return f == Scalar(0) || (f >= lo && f <= hi);
  }
  [[nodiscard]] bool fits(const Vec3<Scalar>& f) const noexcept {
    return realisable(f(0)) && realisable(f(1)) && realisable(f(2));
  }

  // The demand does not fit: for each remaining rotor k in turn, fix it at the realisable
  // value nearest its exact solution (0 below half the lowest running speed squared,
  // else clamped into [min^2, max^2]) and fit the other two by least squares in
  // acceleration units (rows scaled by 1/m, 1/J_x, 1/J_y); keep the best fitting
  // realisable candidate. Fallback: every rotor clamped.
  [[nodiscard]] Vec3<Scalar> fit_with_one_stopped(const Vec3<Scalar>& demand, const Vec3<Scalar>& exact) const noexcept {
    const Scalar lo = vehicle_.rotor_speed_min * vehicle_.rotor_speed_min;
    const Scalar hi = vehicle_.rotor_speed_max * vehicle_.rotor_speed_max;
    const auto nearest = [lo, hi](Scalar f) {
      if (!(f >= Scalar(0.5) * lo)) return Scalar(0);
      return clamp(f, lo, hi);
    };
    const Vec3<Scalar> w(Scalar(1) / vehicle_.mass_kg, Scalar(1) / inertia_.x(), Scalar(1) / inertia_.y());
    Mat3<Scalar> a;
    for (int k = 0; k < 3; ++k) a.col(k) = w.cwiseProduct(mixer_.col(remaining_[k]).template head<3>());
    const Vec3<Scalar> d = w.cwiseProduct(demand);
    Vec3<Scalar> best;
    for (int k = 0; k < 3; ++k) best(k) = nearest(exact(k));
    Scalar best_cost = (a * best - d).squaredNorm();
    for (int fixed = 0; fixed < 3; ++fixed) {
      const int i = (fixed + 1) % 3, j = (fixed + 2) % 3;
      Vec3<Scalar> f;
      f(fixed) = nearest(exact(fixed));
      const Vec3<Scalar> rhs = d - a.col(fixed) * f(fixed);
      Eigen::Matrix<Scalar, 3, 2> a2;
      a2.col(0) = a.col(i);
      a2.col(1) = a.col(j);
      const Eigen::Matrix<Scalar, 2, 2> n = a2.transpose() * a2;
      const Scalar det = n.determinant();
      if (!(std::abs(det) > Scalar(0)) || !std::isfinite(det)) continue;
      const Eigen::Matrix<Scalar, 2, 1> g = n.inverse() * (a2.transpose() * rhs);
      f(i) = nearest(g(0));
      f(j) = nearest(g(1));
      const Scalar cost = (a * f - d).squaredNorm();
      if (cost < best_cost && std::isfinite(cost)) {
        best_cost = cost;
        best = f;
      }
    }
    return best;
  }

  static LawOutput<Scalar> finish(LawOutput<Scalar>& out) noexcept {
    if (!all_finite(out.wrench)) {
      out.wrench.setZero();
      out.status |= Status::bad_state;
    }
    return out;
  }

  VehicleParams<Scalar> vehicle_;
  ReducedAttitudeGains<Scalar> gains_;
  Mat4<Scalar> mixer_;
  Scalar rotor_inertia_;
  Vec3<Scalar> inertia_;
  Vec3<Scalar> n_bar_ = -Vec3<Scalar>::UnitZ();
  Mat3<Scalar> b3_inverse_ = Mat3<Scalar>::Zero();
  Vec4<Scalar> applied_sq_ = Vec4<Scalar>::Zero();
  int remaining_[3] = {1, 2, 3};
  int lost_ = 0;
  Status config_status_ = Status::ok;
  Status lost_status_ = Status::ok;
};

/// Complete loss from measured rotor speed (e.g. ESC telemetry): rotor s is lost when its
/// measured speed stays below `ratio` x its command for `hold_s`, and recovered when it
/// stays above for `hold_s`. Commands below `min_command` say nothing (idle).
template <typename Scalar>
class RotorSpeedLossCheck {
 public:
  RotorSpeedLossCheck(Scalar ratio, Scalar hold_s, Scalar min_command) noexcept
      : ratio_(ratio), hold_s_(hold_s), min_command_(min_command) {}

  /// One sample; returns the lost rotor (0..3) or -1. Non-finite input: the state is held.
  int update(const Vec4<Scalar>& commanded, const Vec4<Scalar>& measured, Scalar dt_s) noexcept {
    if (!all_finite(commanded) || !all_finite(measured) || !(dt_s > Scalar(0)) || !std::isfinite(dt_s)) return lost_;
    for (int s = 0; s < 4; ++s) {
      if (!(commanded(s) >= min_command_)) {
        below_[s] = Scalar(0);
        continue;
      }
      const bool low = measured(s) < ratio_ * commanded(s);
      if (low) {
        below_[s] += dt_s;
        above_[s] = Scalar(0);
      } else {
        above_[s] += dt_s;
        below_[s] = Scalar(0);
      }
    }
    if (lost_ >= 0) {
      if (above_[lost_] >= hold_s_) lost_ = -1;
    }
    if (lost_ < 0) {
      for (int s = 0; s < 4; ++s) {
        if (below_[s] >= hold_s_) {
          lost_ = s;
          above_[s] = Scalar(0);
          break;
        }
      }
    }
    return lost_;
  }
  [[nodiscard]] int lost() const noexcept { return lost_; }
  void reset() noexcept {
    lost_ = -1;
    for (int s = 0; s < 4; ++s) below_[s] = above_[s] = Scalar(0);
  }

 private:
  Scalar ratio_, hold_s_, min_command_;
  Scalar below_[4] = {Scalar(0), Scalar(0), Scalar(0), Scalar(0)};
  Scalar above_[4] = {Scalar(0), Scalar(0), Scalar(0), Scalar(0)};
  int lost_ = -1;
};

/// Normal law <-> reduced attitude. The detection input is the one call
/// set_complete_loss(rotor) (-1: none); a FaultReport's complete-loss flag feeds it.
/// Switching to the reduced law selects the lost rotor; switching back resets the normal
/// law (its memory describes the faulted vehicle).
template <typename Scalar, typename Normal>
class RotorLossSwitch {
 public:
  RotorLossSwitch(const Normal& normal, const ReducedAttitude<Scalar>& reduced) noexcept
      : normal_(normal), reduced_(reduced) {}

  /// THE detection input: rotor index 0..3 completely lost, or -1 (none / recovered).
  void set_complete_loss(int rotor) noexcept {
    if (rotor < -1 || rotor > 3) {
      bad_input_ = true;
      return;
    }
    if (rotor == lost_) return;
    if (rotor >= 0) {
      reduced_.set_lost_rotor(rotor);
      reduced_.reset();
    } else {
      normal_.reset();
    }
    lost_ = rotor;
  }
  [[nodiscard]] bool reduced_active() const noexcept { return lost_ >= 0; }
  [[nodiscard]] int lost_rotor() const noexcept { return lost_; }

  [[nodiscard]] LawOutput<Scalar> compute(const VehicleState<Scalar>& state, const Setpoint<Scalar>& setpoint) noexcept {
    return reduced_active() ? reduced_.compute(state, setpoint) : normal_.compute(state, setpoint);
  }
  [[nodiscard]] const Mat4<Scalar>& effectiveness() const noexcept {
    return reduced_active() ? reduced_.effectiveness() : normal_.effectiveness();
  }
  template <typename AllocationT>
  [[nodiscard]] Status adapt(const LawOutput<Scalar>& out, const AllocationT& allocation, Scalar dt_s) noexcept {
    return reduced_active() ? reduced_.adapt(out, allocation, dt_s) : normal_.adapt(out, allocation, dt_s);
  }
  void reset() noexcept {
    normal_.reset();
    reduced_.reset();
  }
  /// bad_params when either law's configuration is bad or set_complete_loss got an index
  /// outside -1..3.
  [[nodiscard]] Status status() const noexcept {
    return normal_.status() | reduced_.status() | (bad_input_ ? Status::bad_params : Status::ok);
  }
  [[nodiscard]] Vec4<Scalar> theta_rho_hat() const noexcept { return normal_.theta_rho_hat(); }
  [[nodiscard]] Vec4<Scalar> theta_kappa_hat() const noexcept { return normal_.theta_kappa_hat(); }
  [[nodiscard]] Normal& normal() noexcept { return normal_; }
  [[nodiscard]] ReducedAttitude<Scalar>& reduced() noexcept { return reduced_; }

 private:
  Normal normal_;
  ReducedAttitude<Scalar> reduced_;
  int lost_ = -1;
  bool bad_input_ = false;
};

}  // namespace quadftc
