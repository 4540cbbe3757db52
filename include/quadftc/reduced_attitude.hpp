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
/// - Capture from hover (docs/capture.md), on when capture_exit_rate_rad_s > 0: below that
///   body spin |omega_z| a capture phase (opposite rotor stopped, the neighbours' torque
///   about v from an LQR on the transverse model scheduled on the spin and the rotor
///   momentum, thrust along -z_B); above it an LQR about the relaxed-hover equilibrium
///   (solved at construction, neighbours at equal speed) with the motor lag as state,
///   n_bar that equilibrium's axis. Off (the default): the law above, unchanged.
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
/// 3-rotor matrix, lost rotor out of range; with the capture on: non-positive or non-finite
/// capture weights, enter rate above the exit rate, no equilibrium with every remaining
/// rotor in its running range) are reported with bad_params, never replaced
/// silently: status() carries it and compute() then commands hover thrust with zero torque.

#include <cmath>
#include <cstdint>

#include "quadftc/allocation.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/controller.hpp"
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
  // Capture from the non-spinning hover (docs/capture.md). capture_exit_rate_rad_s = 0
  // turns the capture phase off (the spinning law from the start).
  Scalar capture_exit_rate_rad_s = Scalar(0);   ///< |omega_z| at which the spinning law takes over
  Scalar capture_enter_rate_rad_s = Scalar(0);  ///< |omega_z| below which the capture phase is (re)entered
  Scalar capture_axis_weight = Scalar(1);       ///< LQR state weight on the thrust-axis error [1/rad^2]
  Scalar capture_rate_weight = Scalar(0.01);    ///< LQR state weight on the transverse rates [s^2/rad^2]
  Scalar capture_torque_weight = Scalar(1);     ///< LQR input weight on tau_v [1/(N m)^2]
  Scalar capture_design_dt_s = Scalar(0.002);   ///< sample time of the discrete LQR design
  /// Spinning phase with the capture on (docs/capture.md): LQR about the relaxed-hover
  /// equilibrium at tilt_rad (azimuth chosen to equalise the two neighbours), with the
  /// motor lag as state. Weights: axis [1/rad^2], rates [s^2/rad^2], rotor forces [1/N^2].
  Scalar spin_axis_weight = Scalar(3);
  Scalar spin_rate_weight = Scalar(0.01);
  Scalar spin_force_weight = Scalar(0.003);
  Scalar motor_time_constant_s = Scalar(0.02);  ///< first-order rotor lag of the model [s]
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
    const auto positive = [](Scalar x) { return std::isfinite(x) && x > Scalar(0); };
    const bool capture_off = gains.capture_exit_rate_rad_s == Scalar(0);
    const bool capture_ok =
        capture_off ||
        (positive(gains.capture_exit_rate_rad_s) && std::isfinite(gains.capture_enter_rate_rad_s) &&
         gains.capture_enter_rate_rad_s >= Scalar(0) && gains.capture_enter_rate_rad_s <= gains.capture_exit_rate_rad_s &&
         positive(gains.capture_axis_weight) && positive(gains.capture_rate_weight) &&
         positive(gains.capture_torque_weight) && positive(gains.capture_design_dt_s) &&
         positive(gains.spin_axis_weight) && positive(gains.spin_rate_weight) && positive(gains.spin_force_weight) &&
         positive(gains.motor_time_constant_s));
    if (!body_ok || !gains_ok || !capture_ok || !all_finite(mixer_) || !(rotor_inertia_ >= Scalar(0)) || !std::isfinite(rotor_inertia_)) {
      config_status_ |= Status::bad_params;
    }
    if (!(rotor_inertia_ >= Scalar(0)) || !std::isfinite(rotor_inertia_)) rotor_inertia_ = Scalar(0);
    if (!all_finite(inertia_) || !(inertia_.minCoeff() > Scalar(0))) inertia_ = Vec3<Scalar>::Ones();
    set_lost_rotor(lost_rotor);
    reset();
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
    away_ = away;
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
    // With the capture on, the spinning phase needs the relaxed-hover equilibrium at
    // tilt_rad with every remaining rotor in its running range; none: bad_params.
    if (capture_on() && !has(lost_status_ | config_status_, Status::bad_params)) {
      solve_spin_equilibrium();
      if (!spin_ok_) lost_status_ |= Status::bad_params;
    }
  }

  [[nodiscard]] int lost_rotor() const noexcept { return lost_; }
  /// n_bar in the body frame.
  [[nodiscard]] const Vec3<Scalar>& primary_axis() const noexcept { return n_bar_; }

  /// Wrench demand for the state and setpoint (see the file comment). The setpoint's
  /// reference rates are not used: the spinning vehicle regulates its primary axis only.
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
    update_phase(omega);
    if (capturing_) {
      n_bar_ = -Vec3<Scalar>::UnitZ();
      return capture(out, d_b, omega, p_z - p_zd, v_z, m, g);
    }
    if (capture_on()) return spin(out, d_b, omega, p_z - p_zd, v_z, m, g);
    const Vec3<Scalar> axis_error = n_bar_.cross(d_b);
    const Vec3<Scalar> omega_perp = omega - omega.dot(d_b) * d_b;
    const Vec3<Scalar> alpha = gains_.k_rate_per_s * (gains_.k_axis_per_s * axis_error - omega_perp);
    const Vec3<Scalar> h_r(Scalar(0), Scalar(0), rotor_momentum_z());
    const Vec3<Scalar> torque = inertia_.cwiseProduct(alpha) + omega.cross(inertia_.cwiseProduct(omega) + h_r);
    const Scalar u = collective(d_b, p_z - p_zd, v_z, m, g, out.status);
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
  [[nodiscard]] Status adapt(const LawOutput<Scalar>& /*out*/, const AllocationT& allocation, Scalar dt_s) noexcept {
    if (all_finite(allocation.omega_sq)) applied_sq_ = allocation.omega_sq.cwiseMax(Scalar(0));
    // Rotor forces through the first-order motor lag (the capture's spinning phase feeds
    // them back); the ESC stops a rotor commanded below its lowest running speed.
    const Scalar tm = gains_.motor_time_constant_s;
    if (std::isfinite(dt_s) && dt_s > Scalar(0) && tm > Scalar(0)) {
      const Scalar lo = vehicle_.rotor_speed_min * vehicle_.rotor_speed_min;
      const Scalar k = clamp(dt_s / tm, Scalar(0), Scalar(1));
      for (int i = 0; i < 3; ++i) {
        const Eigen::Index c = remaining_[i];
        const Scalar sq = applied_sq_(c) < lo ? Scalar(0) : applied_sq_(c);
        f_lag_(i) += k * (mixer_(0, c) * sq - f_lag_(i));
      }
    }
    return Status::ok;
  }

  void reset() noexcept {
    applied_sq_.setZero();
    f_lag_.setZero();
    capturing_ = capture_on();
    first_ = true;
    gain_valid_ = false;
  }
  /// True while the capture phase (docs/capture.md) is active.
  [[nodiscard]] bool capturing() const noexcept { return capturing_; }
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

  using Vec7 = Eigen::Matrix<Scalar, 7, 1>;
  using Mat7 = Eigen::Matrix<Scalar, 7, 7>;
  using Mat72 = Eigen::Matrix<Scalar, 7, 2>;
  using Vec5 = Eigen::Matrix<Scalar, 5, 1>;

  // Relaxed-hover equilibrium for tilt_rad (docs/theory.md section 10, docs/capture.md):
  // unknowns the three squared speeds, the spin r about n_bar and the azimuth a of n_bar
  // about -z_B (n_bar = sin(tilt) (cos a away + sin a (z_B x away)) - cos(tilt) z_B);
  // equations: thrust balance, omega x (J omega + h_r) = tau with omega = r n_bar, and the
  // two neighbours at the same speed (the largest margin to the lowest running speed).
  // Newton's method with a finite-difference Jacobian, a few spin guesses.
  [[nodiscard]] Vec5 equilibrium_residual(const Vec5& x, Scalar sq_ref, Scalar tau_ref) const noexcept {
    const Scalar tilt = gains_.tilt_rad;
    const Vec3<Scalar> perp(-away_.y(), away_.x(), Scalar(0));
    const Vec3<Scalar> n = std::sin(tilt) * (std::cos(x(4)) * away_ + std::sin(x(4)) * perp) -
                           std::cos(tilt) * Vec3<Scalar>::UnitZ();
    Scalar thrust = Scalar(0), h_z = Scalar(0);
    Vec3<Scalar> tau = Vec3<Scalar>::Zero();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Index c = remaining_[k];
      const Scalar sq = x(k) * sq_ref;
      thrust += mixer_(0, c) * sq;
      tau += mixer_.col(c).template tail<3>() * sq;
      const Scalar spin = mixer_(3, c) > Scalar(0) ? Scalar(1) : Scalar(-1);
      h_z -= rotor_inertia_ * spin * std::sqrt(std::max(sq, Scalar(0)));
    }
    const Vec3<Scalar> w = x(3) * n;
    const Vec3<Scalar> gyro = w.cross(inertia_.cwiseProduct(w) + Vec3<Scalar>(Scalar(0), Scalar(0), h_z));
    const Scalar weight = vehicle_.mass_kg * vehicle_.gravity_mps2;
    Vec5 res;
    res(0) = (thrust * (-n.z()) - weight) / weight;
    res.template segment<3>(1) = (gyro - tau) / tau_ref;
    const int k_opp = opposite_index();
    res(4) = x((k_opp + 1) % 3) - x((k_opp + 2) % 3);
    return res;
  }

  [[nodiscard]] bool capture_on() const noexcept { return gains_.capture_exit_rate_rad_s > Scalar(0); }

  void solve_spin_equilibrium() noexcept {
    spin_ok_ = false;
    const Scalar weight = vehicle_.mass_kg * vehicle_.gravity_mps2;
    const Eigen::Index c0 = remaining_[0];
    if (!(mixer_(0, c0) > Scalar(0))) return;
    const Scalar sq_ref = weight / (Scalar(3) * mixer_(0, c0));
    const Scalar tau_ref = mixer_.col(c0).template segment<2>(1).norm() * sq_ref;
    if (!(tau_ref > Scalar(0))) return;
    // Spin guess from the torque balance (J_z r^2 sin(2 tilt) / 2 ~ weight x arm / 3), the
    // sign from the lost rotor's spin: a counter-clockwise one lost spins the body about +n_bar.
    const Scalar sign = mixer_(3, lost_) > Scalar(0) ? Scalar(1) : Scalar(-1);
    const Scalar s2t = std::max(std::sin(Scalar(2) * gains_.tilt_rad), Scalar(0.05));
    const Scalar r0 = std::sqrt(Scalar(2) * tau_ref / (inertia_.z() * s2t));
    const Scalar eps = std::sqrt(Eigen::NumTraits<Scalar>::epsilon());
    const Scalar tol = Scalar(100) * Eigen::NumTraits<Scalar>::epsilon();
    for (int guess = 1; guess <= 4 && !spin_ok_; ++guess) {
      Vec5 x(Scalar(1), Scalar(1), Scalar(1), sign * r0 * static_cast<Scalar>(guess), Scalar(0));
      for (int it = 0; it < 60; ++it) {
        const Vec5 f0 = equilibrium_residual(x, sq_ref, tau_ref);
        Eigen::Matrix<Scalar, 5, 5> jac;
        for (int j = 0; j < 5; ++j) {
          Vec5 dx = x;
          const Scalar h = eps * std::max(Scalar(1), std::abs(x(j)));
          dx(j) += h;
          jac.col(j) = (equilibrium_residual(dx, sq_ref, tau_ref) - f0) / h;
        }
        const Vec5 step = jac.partialPivLu().solve(f0);
        if (!all_finite(step)) break;
        x -= step;
      }
      const Scalar lo = vehicle_.rotor_speed_min * vehicle_.rotor_speed_min / sq_ref;
      const Scalar hi = vehicle_.rotor_speed_max * vehicle_.rotor_speed_max / sq_ref;
      const Vec5 res = equilibrium_residual(x, sq_ref, tau_ref);
      if (all_finite(x) && res.norm() < Scalar(1e3) * tol + eps * eps && x.template head<3>().minCoeff() >= lo &&
          x.template head<3>().maxCoeff() <= hi && x(3) * sign > Scalar(0)) {
        spin_ok_ = true;
        const Vec3<Scalar> perp(-away_.y(), away_.x(), Scalar(0));
        n_eq_ = std::sin(gains_.tilt_rad) * (std::cos(x(4)) * away_ + std::sin(x(4)) * perp) -
                std::cos(gains_.tilt_rad) * Vec3<Scalar>::UnitZ();
        r_bar_ = x(3);
        for (int k = 0; k < 3; ++k) f_bar_(k) = mixer_(0, remaining_[k]) * x(k) * sq_ref;
      }
    }
    if (spin_ok_) spin_ok_ = design_spin_gain();
  }

  // Linearised model about the equilibrium (docs/capture.md): state (alpha (2): d_B in a
  // basis e1, e2 of the plane normal to n_bar; delta omega (3); v (2): the lagged
  // sum-free rotor-force deviation f - f_bar = P v), input v_c (commanded v):
  //   alpha' = E^T (n_bar x delta omega) - r E^T (n_bar x E alpha),
  //   J delta omega' = B_f P v + (L_bar x - omega_bar x J) delta omega
  //                    - omega_bar x e_z c^T P v - e_z c^T P (v_c - v) / T,
  //   v' = (v_c - v) / T,
  // B_f torque per rotor force, c_s = d h_r,z / d f_s, L_bar = J omega_bar + h_r.
  [[nodiscard]] bool design_spin_gain() noexcept {
    const Scalar tm = gains_.motor_time_constant_s;
    e1_ = n_eq_.cross(Vec3<Scalar>::UnitX());
    if (e1_.norm() < Scalar(0.1)) e1_ = n_eq_.cross(Vec3<Scalar>::UnitY());
    e1_.normalize();
    e2_ = n_eq_.cross(e1_);
    const int k_opp = opposite_index();
    p_.setZero();
    p_(k_opp, 0) = Scalar(2) / std::sqrt(Scalar(6));
    p_((k_opp + 1) % 3, 0) = -Scalar(1) / std::sqrt(Scalar(6));
    p_((k_opp + 2) % 3, 0) = -Scalar(1) / std::sqrt(Scalar(6));
    p_((k_opp + 1) % 3, 1) = Scalar(1) / std::sqrt(Scalar(2));
    p_((k_opp + 2) % 3, 1) = -Scalar(1) / std::sqrt(Scalar(2));
    Mat3<Scalar> bf, af;
    Vec3<Scalar> c;
    Scalar h_z = Scalar(0);
    for (int k = 0; k < 3; ++k) {
      const Eigen::Index col = remaining_[k];
      const Scalar rho = mixer_(0, col);
      bf.col(k) = mixer_.col(col).template tail<3>() / rho;
      af.col(k) = mixer_.col(col).template head<3>() / rho;
      const Scalar spin = mixer_(3, col) > Scalar(0) ? Scalar(1) : Scalar(-1);
      const Scalar speed = std::sqrt(f_bar_(k) / rho);
      h_z -= rotor_inertia_ * spin * speed;
      c(k) = -rotor_inertia_ * spin / (Scalar(2) * rho * speed);
    }
    // Collective direction: unit total force, no roll/pitch torque.
    t_dir_ = af.inverse() * Vec3<Scalar>::UnitX();
    Mat3<Scalar> pt;
    pt.template leftCols<2>() = p_;
    pt.col(2) = t_dir_;
    decomp_ = pt.inverse();
    t_bar_ = f_bar_.sum();
    w_bar_ = r_bar_ * n_eq_;
    const Vec3<Scalar> l_bar = inertia_.cwiseProduct(w_bar_) + Vec3<Scalar>(Scalar(0), Scalar(0), h_z);
    const auto skew = [](const Vec3<Scalar>& a) {
      Mat3<Scalar> m;
      m << Scalar(0), -a.z(), a.y(), a.z(), Scalar(0), -a.x(), -a.y(), a.x(), Scalar(0);
      return m;
    };
    const Vec3<Scalar> j_inv = inertia_.cwiseInverse();
    Mat7 a = Mat7::Zero();
    Mat72 b = Mat72::Zero();
    Eigen::Matrix<Scalar, 2, 3> et;
    et.row(0) = e1_.transpose();
    et.row(1) = e2_.transpose();
    Eigen::Matrix<Scalar, 3, 2> e;
    e.col(0) = e1_;
    e.col(1) = e2_;
    a.template block<2, 2>(0, 0) = -r_bar_ * et * skew(n_eq_) * e;
    a.template block<2, 3>(0, 2) = et * skew(n_eq_);
    a.template block<3, 3>(2, 2) = j_inv.asDiagonal() * (skew(l_bar) - skew(w_bar_) * inertia_.asDiagonal());
    const Vec3<Scalar> ez = Vec3<Scalar>::UnitZ();
    const Eigen::Matrix<Scalar, 1, 2> cp = c.transpose() * p_;
    a.template block<3, 2>(2, 5) =
        j_inv.asDiagonal() * (bf * p_ - skew(w_bar_) * ez * cp + ez * cp / tm);
    b.template block<3, 2>(2, 0) = -(j_inv.asDiagonal() * ez * cp) / tm;
    a.template block<2, 2>(5, 5) = -Eigen::Matrix<Scalar, 2, 2>::Identity() / tm;
    b.template block<2, 2>(5, 0) = Eigen::Matrix<Scalar, 2, 2>::Identity() / tm;
    // Zero-order hold (third-order series) and the discrete Riccati equation (doubling).
    const Scalar dt = gains_.capture_design_dt_s;
    const Mat7 ad = a * dt;
    const Mat7 ad2 = ad * ad;
    const Mat7 phi = Mat7::Identity() + ad + ad2 / Scalar(2) + ad2 * ad / Scalar(6);
    const Mat72 gam = (Mat7::Identity() * dt + ad * (dt / Scalar(2)) + ad2 * (dt / Scalar(6))) * b;
    Mat7 qm = Mat7::Zero();
    qm(0, 0) = qm(1, 1) = gains_.spin_axis_weight * dt;
    qm(2, 2) = qm(3, 3) = qm(4, 4) = gains_.spin_rate_weight * dt;
    const Scalar rw = gains_.spin_force_weight * dt;
    Mat7 ak = phi, gk = gam * gam.transpose() / rw, hk = qm;
    for (int it = 0; it < 40; ++it) {
      const Mat7 w = (Mat7::Identity() + gk * hk).inverse();
      const Mat7 a_next = ak * w * ak;
      const Mat7 g_next = gk + ak * w * gk * ak.transpose();
      const Mat7 h_next = hk + ak.transpose() * hk * w * ak;
      ak = a_next;
      gk = (g_next + g_next.transpose()) / Scalar(2);
      hk = (h_next + h_next.transpose()) / Scalar(2);
    }
    const Eigen::Matrix<Scalar, 2, 2> den = Eigen::Matrix<Scalar, 2, 2>::Identity() * rw + gam.transpose() * hk * gam;
    k_spin_ = den.inverse() * (gam.transpose() * hk * phi);
    return all_finite(k_spin_) && all_finite(decomp_) && all_finite(t_dir_);
  }

  // Collective along -z_B whose vertical part holds the altitude (docs/theory.md section 10):
  // U = m (g - a_z*) / (-d_B,z), a_z* = -kp_z z_err - kd_z v_z, the up-component bounded below
  // by min_up_component (tilt_limited), U in [0, 4 m g].
  [[nodiscard]] Scalar collective(const Vec3<Scalar>& d_b, Scalar z_err, Scalar v_z, Scalar m, Scalar g,
                                  Status& status) const noexcept {
    Scalar up = -d_b.z();
    if (up < gains_.min_up_component) {
      up = gains_.min_up_component;
      status |= Status::tilt_limited;
    }
    const Scalar a_z = -gains_.kp_z * z_err - gains_.kd_z * v_z;
    return clamp(m * (g - a_z) / up, Scalar(0), Scalar(4) * m * g);
  }

  // Spinning phase with the capture on: v_c = -K x about the equilibrium, the collective
  // along t_dir (no roll/pitch torque) for the altitude.
  LawOutput<Scalar> spin(LawOutput<Scalar>& out, const Vec3<Scalar>& d_b, const Vec3<Scalar>& omega, Scalar z_err,
                         Scalar v_z, Scalar m, Scalar g) noexcept {
    n_bar_ = n_eq_;
    const Vec3<Scalar> lag = decomp_ * (f_lag_ - f_bar_);
    Vec7 x;
    x << e1_.dot(d_b), e2_.dot(d_b), omega - w_bar_, lag.x(), lag.y();
    const Eigen::Matrix<Scalar, 2, 1> v_c = -k_spin_ * x;
    const Scalar u = collective(d_b, z_err, v_z, m, g, out.status);
    const Vec3<Scalar> f = f_bar_ + p_ * v_c + t_dir_ * (u - t_bar_);
    const Scalar lo = vehicle_.rotor_speed_min * vehicle_.rotor_speed_min;
    const Scalar hi = vehicle_.rotor_speed_max * vehicle_.rotor_speed_max;
    Vec4<Scalar> speeds_sq = Vec4<Scalar>::Zero();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Index c = remaining_[k];
      const Scalar sq = f(k) / mixer_(0, c);
      if (!(sq >= lo && sq <= hi)) out.status |= Status::roll_pitch_reduced;
      speeds_sq(c) = clamp(sq, lo, hi);
    }
    out.wrench = mixer_ * speeds_sq;
    const Vec3<Scalar> axis_error = n_eq_.cross(d_b);
    out.z = Vec4<Scalar>(z_err, axis_error.x(), axis_error.y(), axis_error.z());
    out.stabilising = Vec4<Scalar>(-z_err, v_c.x(), v_c.y(), Scalar(0));
    out.error = Quat<Scalar>::FromTwoVectors(d_b, n_eq_);
    return finish(out);
  }

  // Phase: capture while the body spin |omega_z| is below the exit rate; the spinning law
  // above it; back to capture below the enter rate (hysteresis). The first call after a
  // reset decides from the enter rate (a start in the spinning state keeps the spinning law).
  void update_phase(const Vec3<Scalar>& omega) noexcept {
    if (!capture_on()) {
      capturing_ = false;
      return;
    }
    const Scalar spin = std::abs(omega.z());
    if (first_) {
      capturing_ = spin < gains_.capture_enter_rate_rad_s;
      first_ = false;
    } else if (capturing_ && spin >= gains_.capture_exit_rate_rad_s) {
      capturing_ = false;
    } else if (!capturing_ && spin < gains_.capture_enter_rate_rad_s) {
      capturing_ = true;
    }
  }

  // Capture phase (docs/capture.md): the opposite rotor stopped, the two neighbours hold the
  // collective and give the torque tau_v along v (their only torque direction). Transverse
  // model about -z_B with the body spin r = omega_z and the rotor momentum h_z as parameters
  // (d = d_B, J omega_dot = tau - omega x (J omega + h_r)):
  //   d_x' = q + r d_y,  d_y' = -p - r d_x,
  //   J_x p' = tau_x - ((J_z - J_y) r + h_z) q,  J_y q' = tau_y + ((J_z - J_x) r + h_z) p,
  // with (tau_x, tau_y) = tau_v v. The LQR gain for (r, h_z) is recomputed when they moved.
  LawOutput<Scalar> capture(LawOutput<Scalar>& out, const Vec3<Scalar>& d_b, const Vec3<Scalar>& omega,
                            Scalar z_err, Scalar v_z, Scalar m, Scalar g) noexcept {
    out.status |= Status::roll_pitch_reduced;
    const Eigen::Index c = remaining_[opposite_index()];
    Vec3<Scalar> u_dir(mixer_(1, c), mixer_(2, c), Scalar(0));
    u_dir.normalize();
    const Vec3<Scalar> v_dir(-u_dir.y(), u_dir.x(), Scalar(0));
    const Scalar h_z = rotor_momentum_z();
    update_gain(omega.z(), h_z, v_dir);
    const Vec4<Scalar> x(d_b.x(), d_b.y(), omega.x(), omega.y());
    Scalar tau_v = -gain_.dot(x);
    const Scalar u = collective(d_b, z_err, v_z, m, g, out.status);
    // Neighbours i, j: thrust row and v-torque row, the opposite rotor at 0.
    const int k_opp = opposite_index();
    const int i = (k_opp + 1) % 3, j = (k_opp + 2) % 3;
    const Eigen::Index ci = remaining_[i], cj = remaining_[j];
    Eigen::Matrix<Scalar, 2, 2> a2;
    a2 << mixer_(0, ci), mixer_(0, cj), v_dir.x() * mixer_(1, ci) + v_dir.y() * mixer_(2, ci),
        v_dir.x() * mixer_(1, cj) + v_dir.y() * mixer_(2, cj);
    const Scalar lo = vehicle_.rotor_speed_min * vehicle_.rotor_speed_min;
    const Scalar hi = vehicle_.rotor_speed_max * vehicle_.rotor_speed_max;
    // tau_v bounded so that both neighbours stay in [min^2, max^2] at this collective.
    const Scalar f_sum = u / mixer_(0, ci);
    const Scalar arm_v = std::abs(a2(1, 0));
    const Scalar dmax = std::max(Scalar(0), std::min(f_sum - Scalar(2) * lo, Scalar(2) * hi - f_sum));
    tau_v = clamp(tau_v, -arm_v * dmax, arm_v * dmax);
    const Eigen::Matrix<Scalar, 2, 1> fij = a2.inverse() * Eigen::Matrix<Scalar, 2, 1>(u, tau_v);
    Vec4<Scalar> speeds_sq = Vec4<Scalar>::Zero();
    speeds_sq(ci) = clamp(fij(0), lo, hi);
    speeds_sq(cj) = clamp(fij(1), lo, hi);
    out.wrench = mixer_ * speeds_sq;
    const Vec3<Scalar> axis_error = (-Vec3<Scalar>::UnitZ()).cross(d_b);
    out.z = Vec4<Scalar>(z_err, axis_error.x(), axis_error.y(), axis_error.z());
    out.stabilising = Vec4<Scalar>(-z_err, tau_v * v_dir.x() / inertia_.x(), tau_v * v_dir.y() / inertia_.y(), Scalar(0));
    out.error = Quat<Scalar>::FromTwoVectors(d_b, -Vec3<Scalar>::UnitZ());
    return finish(out);
  }

  // Index (0..2 into remaining_) of the rotor opposite the lost one: the remaining rotor
  // whose roll/pitch column is the most anti-parallel to the lost one's.
  [[nodiscard]] int opposite_index() const noexcept {
    const Eigen::Index l = lost_;
    int best = 0;
    Scalar best_dot = Scalar(0);
    for (int k = 0; k < 3; ++k) {
      const Eigen::Index c = remaining_[k];
      const Scalar d = mixer_(1, c) * mixer_(1, l) + mixer_(2, c) * mixer_(2, l);
      if (d < best_dot) {
        best_dot = d;
        best = k;
      }
    }
    return best;
  }

  // LQR gain of the capture model for (r, h_z): zero-order-hold discretisation at
  // capture_design_dt_s (third-order series) and the discrete Riccati equation solved by
  // the structure-preserving doubling algorithm (fixed 30 doublings).
  void update_gain(Scalar r, Scalar h_z, const Vec3<Scalar>& v_dir) noexcept {
    if (gain_valid_ && std::abs(r - gain_r_) < Scalar(0.25) && std::abs(h_z - gain_h_) < Scalar(0.005)) return;
    const Scalar jx = inertia_.x(), jy = inertia_.y(), jz = inertia_.z();
    Mat4<Scalar> a = Mat4<Scalar>::Zero();
    a(0, 1) = r;
    a(0, 3) = Scalar(1);
    a(1, 0) = -r;
    a(1, 2) = -Scalar(1);
    a(2, 3) = -((jz - jy) * r + h_z) / jx;
    a(3, 2) = ((jz - jx) * r + h_z) / jy;
    const Vec4<Scalar> b(Scalar(0), Scalar(0), v_dir.x() / jx, v_dir.y() / jy);
    const Scalar dt = gains_.capture_design_dt_s;
    const Mat4<Scalar> ad = a * dt;
    const Mat4<Scalar> ad2 = ad * ad;
    const Mat4<Scalar> phi = Mat4<Scalar>::Identity() + ad + ad2 / Scalar(2) + ad2 * ad / Scalar(6);
    const Vec4<Scalar> gam = (Mat4<Scalar>::Identity() * dt + ad * (dt / Scalar(2)) + ad2 * (dt / Scalar(6))) * b;
    Mat4<Scalar> qm = Mat4<Scalar>::Zero();
    qm(0, 0) = qm(1, 1) = gains_.capture_axis_weight * dt;
    qm(2, 2) = qm(3, 3) = gains_.capture_rate_weight * dt;
    const Scalar rw = gains_.capture_torque_weight * dt;
    Mat4<Scalar> ak = phi, gk = gam * gam.transpose() / rw, hk = qm;
    for (int it = 0; it < 30; ++it) {
      const Mat4<Scalar> w = (Mat4<Scalar>::Identity() + gk * hk).inverse();
      const Mat4<Scalar> a_next = ak * w * ak;
      const Mat4<Scalar> g_next = gk + ak * w * gk * ak.transpose();
      const Mat4<Scalar> h_next = hk + ak.transpose() * hk * w * ak;
      ak = a_next;
      gk = (g_next + g_next.transpose()) / Scalar(2);
      hk = (h_next + h_next.transpose()) / Scalar(2);
    }
    const Scalar den = rw + gam.dot(hk * gam);
    const Vec4<Scalar> k = (phi.transpose() * hk * gam) / den;
    if (all_finite(k)) {
      gain_ = k;
      gain_valid_ = true;
      gain_r_ = r;
      gain_h_ = h_z;
    }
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
  Vec3<Scalar> away_ = Vec3<Scalar>::UnitX();
  Mat3<Scalar> b3_inverse_ = Mat3<Scalar>::Zero();
  Vec4<Scalar> applied_sq_ = Vec4<Scalar>::Zero();
  int remaining_[3] = {1, 2, 3};
  int lost_ = 0;
  bool capturing_ = false;
  bool first_ = true;
  bool gain_valid_ = false;
  Scalar gain_r_ = Scalar(0);
  Scalar gain_h_ = Scalar(0);
  Vec4<Scalar> gain_ = Vec4<Scalar>::Zero();
  bool spin_ok_ = false;
  Scalar r_bar_ = Scalar(0);
  Scalar t_bar_ = Scalar(0);
  Vec3<Scalar> n_eq_ = -Vec3<Scalar>::UnitZ();
  Vec3<Scalar> w_bar_ = Vec3<Scalar>::Zero();
  Vec3<Scalar> f_bar_ = Vec3<Scalar>::Zero();
  Vec3<Scalar> e1_ = Vec3<Scalar>::UnitX();
  Vec3<Scalar> e2_ = Vec3<Scalar>::UnitY();
  Vec3<Scalar> t_dir_ = Vec3<Scalar>::Zero();
  Vec3<Scalar> f_lag_ = Vec3<Scalar>::Zero();
  Eigen::Matrix<Scalar, 3, 2> p_ = Eigen::Matrix<Scalar, 3, 2>::Zero();
  Mat3<Scalar> decomp_ = Mat3<Scalar>::Zero();
  Eigen::Matrix<Scalar, 2, 7> k_spin_ = Eigen::Matrix<Scalar, 2, 7>::Zero();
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
  /// The active law's allocation: the normal law's own allocate() when it has one
  /// (has_allocate_v: AdaptiveFtc's rank-one form of eq. 15), else allocator.allocate on
  /// effectiveness() (the reduced law's healthy M). AttitudeLoop calls this.
  [[nodiscard]] Allocation<Scalar> allocate(const Allocator<Scalar>& allocator, const Vec4<Scalar>& w,
                                            YawTrade yaw_trade = YawTrade::as_configured) const noexcept {
    if constexpr (has_allocate_v<Normal, Scalar>) {
      if (!reduced_active()) return normal_.allocate(allocator, w, yaw_trade);
    }
    return allocator.allocate(effectiveness(), w, yaw_trade);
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
