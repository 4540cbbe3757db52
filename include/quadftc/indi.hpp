#pragma once
/// @file indi.hpp
/// @brief Incremental nonlinear dynamic inversion (INDI) attitude controller of Smeur, Chu &
/// de Croon (JGCD 2016), with synchronised second-order filtering of the gyro and of the
/// actuator state, the rotor-inertia yaw term as an option, and an optional effectiveness
/// adaptation (adaptive INDI). Derivation and assumptions: docs/theory.md section 9.
///
/// Conventions (docs/conventions.md):
/// - Frames, quaternion, setpoints, hemisphere handling and thrust exactly as the
///   backstepping law (backstepping.hpp): the law is run for U, q_e, g2 and the error
///   signals, and its torque is replaced by the INDI torque.
/// - Outer loop, per body axis i: nu_i = -omega_n_i^2 e_i - 2 zeta_i omega_n_i omega_e_i + a_i
///   with e = 2 r_e [rad] (the rotation vector to first order), omega_e = omega - R_e^T omega_d
///   and a = R_e^T omega_d_dot, the setpoint's feed-forward (zero for a constant q_d).
/// - Inner loop (the increment): tau = G_tau Omega_bar_f + J (nu - omega_dot_f), where
///   omega_dot_f is the derivative state of a second-order low-pass of the gyro and
///   Omega_bar_f is the SAME low-pass applied to the actuator state (squared speeds, from a
///   first-order rotor-speed model driven by the applied squared speeds, or, with telemetry,
///   the blend of measured and modelled speeds of docs/theory.md §11.10). G_tau = rows 1..3
///   of the effectiveness G used to allocate.
/// - Rotor inertia (J_r > 0): the yaw increment also balances the rotor reaction torque
///   J_r sum_s sigma_s Omega_dot_s (docs/theory.md section 9, "Rotor inertia").
/// - Low-pass: y'' = w_f^2 (u - y) - 2 zeta_f w_f y', discretised with backward Euler
///   (unconditionally stable for any dt).
/// - Timing: compute() advances both filters by the dt of the last adapt() (the first call
///   after construction or reset() initialises them from the sample); adapt() advances the
///   rotor model with this step's applied squared speeds.
/// - Squared speeds in the unit of rho and kappa (rpm^2 for the paper's presets).

#include <cmath>
#include <cstddef>

#include "quadftc/backstepping.hpp"
#include "quadftc/controller.hpp"
#include "quadftc/detail/compiler.hpp"
#include "quadftc/detail/law_helpers.hpp"
#include "quadftc/detail/speed_blend.hpp"
#include "quadftc/fault_estimator.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/params.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// Adaptation off: both rates 0 (plain INDI).
template <typename Scalar>
[[nodiscard]] constexpr IndiAdaptation<Scalar> indi_no_adaptation() noexcept {
  return IndiAdaptation<Scalar>{Scalar(0), Scalar(0), Scalar(3e5), Scalar(0.9)};
}

/// Second-order low-pass with its derivative state, N channels, backward Euler.
/// y'' = w^2 (u - y) - 2 zeta w y'. The derivative is the filter's own state y', not a
/// difference of samples.
template <typename Scalar, int N>
struct SecondOrderLowPass {
  using Vector = Eigen::Matrix<Scalar, N, 1>;
  Vector value = Vector::Zero();       ///< y
  Vector derivative = Vector::Zero();  ///< y'

  /// y = u, y' = 0 (steady state at u).
  void initialise(const Vector& u) noexcept {
    value = u;
    derivative.setZero();
  }
  /// One backward-Euler step of length dt with natural frequency w [rad/s], damping zeta:
  /// y'+ = (y' + dt w^2 (u - y)) / (1 + 2 zeta w dt + w^2 dt^2), y+ = y + dt y'+.
  void step(const Vector& u, Scalar w_rad_s, Scalar zeta, Scalar dt_s) noexcept {
    const Scalar w2dt = w_rad_s * w_rad_s * dt_s;
    const Scalar inv = Scalar(1) / (Scalar(1) + Scalar(2) * zeta * w_rad_s * dt_s + w2dt * dt_s);
    derivative = (derivative + w2dt * (u - value)) * inv;
    value += dt_s * derivative;
  }
};

/// INDI attitude controller. Models the Controller concept of AttitudeLoop: compute() is the
/// law, effectiveness() the G it allocates with, adapt() advances the actuator model (and the
/// effectiveness estimate when adaptation is on).
///
/// Invariants: built from valid configuration (IndiGains::validate(),
/// IndiAdaptation::validate(), the law's VehicleParams / BacksteppingGains / options, a
/// finite mixer) or refused: then every compute() returns the refused output (zero wrench,
/// bad_params), adapt() does nothing and status() reports bad_params (docs/design.md);
/// theta estimates in [0, theta_max]; filter and actuator states finite; every output
/// finite.
/// @tparam E Estimation::fault_estimator: the law carries a FaultEstimator (fed by observe(),
///         as AdaptiveFtc's) and allocates with G = faulted_effectiveness(M, 1 - theta,
///         1 - theta_drag) from its report once the estimator is ready (adaptive INDI with the
///         library's estimator, docs/theory.md section 9); the NLMS adaptation must then be off.
template <typename Scalar, Estimation E = Estimation::none>
class IndiAttitude {
  static constexpr bool kEstimator = E == Estimation::fault_estimator;
  using EstimatorType = std::conditional_t<kEstimator, FaultEstimator<Scalar>, detail::NoFaultEstimator>;

 public:
  using Vec4S = Vec4<Scalar>;

  /// @param mixer healthy effectiveness M (mixer.hpp): G at start, and the base of the
  ///        adaptive G = faulted_effectiveness(M, 1 - theta_rho, 1 - theta_kappa).
  /// @param options mode, switching and min_r33 of the thrust / error-quaternion part.
  /// @param thrust_gains the backstepping gains whose altitude entries (c1, d1, k1) set U in
  ///        altitude mode; the attitude entries are not used for the torque.
  /// @param adaptation NLMS rates (0: off, plain INDI), excitation floor, theta_max; with
  ///        E = fault_estimator both rates must be 0 (one estimate of G, not two).
  /// @param estimator FaultEstimatorParams::validate() (used with E = fault_estimator only).
  IndiAttitude(const VehicleParams<Scalar>& vehicle, const IndiGains<Scalar>& gains, const Mat4<Scalar>& mixer,
               const BacksteppingOptions<Scalar>& options = {},
               const BacksteppingGains<Scalar>& thrust_gains = presets::tuned_gains<Scalar>(),
               const IndiAdaptation<Scalar>& adaptation = indi_no_adaptation<Scalar>(),
               const FaultEstimatorParams<Scalar>& estimator = {}) noexcept
      : law_(vehicle, thrust_gains, options), mixer_(mixer), estimator_(vehicle, mixer, estimator) {
    status_ |= law_.status();
    bool estimator_ok = true;
    if constexpr (kEstimator) {
      estimator_ok = !has(estimator_.status(), Status::bad_params) && adaptation.rate_rho == Scalar(0) &&
                     adaptation.rate_kappa == Scalar(0);
    }
    refused_ = has(status_, Status::bad_params) || !is_valid(gains.validate()) || !is_valid(adaptation.validate()) ||
               !all_finite(mixer_) || !estimator_ok;
    if (refused_) {
      // Configuration refused, never replaced: zero gains and G, refused output every step.
      status_ |= Status::bad_params;
      mixer_.setZero();
      base_ = mixer_;
      theta_rho_set_.setZero();
      theta_kappa_set_.setZero();
      reset();
      return;
    }
    for (int i = 0; i < 3; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const Scalar wn = gains.bandwidth_rad_s[u];
      const Scalar zeta = gains.damping[u];
      kp_(i) = wn * wn;
      kd_(i) = Scalar(2) * zeta * wn;
    }
    filter_w_rad_s_ = Scalar(2) * Constants<Scalar>::pi() * gains.filter_cutoff_hz;
    filter_zeta_ = gains.filter_damping;
    motor_tau_s_ = gains.motor_time_constant_s;
    speed_deficit_time_s_ = gains.speed_deficit_time_s;
    blend_.delay_steps = gains.telemetry_delay_steps;
    blend_.identify_delay = gains.identify_telemetry_delay;
    configured_delay_steps_ = gains.telemetry_delay_steps;
    rotor_inertia_kgm2_ = gains.rotor_inertia_kgm2;
    speed_unit_rad_s_ = gains.speed_unit_rad_s;
    rate_rho_ = adaptation.rate_rho;
    rate_kappa_ = adaptation.rate_kappa;
    min_excitation_omega_sq_ = adaptation.min_excitation_omega_sq;
    theta_max_ = adaptation.theta_max;
    for (int s = 0; s < 4; ++s) yaw_sign_(s) = mixer_(3, s) < Scalar(0) ? Scalar(-1) : Scalar(1);
    base_ = mixer_;
    theta_rho_set_.setZero();
    theta_kappa_set_.setZero();
    reset();
  }

  /// Wrench demand: U, q_e, g2 and the altitude error from the backstepping law
  /// (backstepping.hpp), torque tau = G_tau Omega_bar_f + J (nu - omega_dot_f) (Smeur 2016),
  /// the yaw row with the rotor-inertia term when J_r > 0. LawOutput::z = (z1 of the law,
  /// e = 2 r_e), stabilising = -(p_z - p_zd, r_e). With the estimator ready, U is divided
  /// (g2(0) multiplied) by FaultEstimator::thrust_scale_for(theta_rho_hat()).
  [[nodiscard]] LawOutput<Scalar> compute(const VehicleState<Scalar>& state,
                                          const Setpoint<Scalar>& setpoint) noexcept {
    LawOutput<Scalar> out = law_.compute(state, setpoint);
    if (refused_) {
      detail::set_refused(out);
      return out;
    }
    Status st = out.status;
    if constexpr (kEstimator) {
      // U / c: the rotors give c times the thrust G models (docs/theory.md §11.13), c taken
      // for G's theta (the report's, clamped into Theta).
      if (estimator_.ready()) {
        const Scalar c = estimator_.thrust_scale_for(theta_rho_);
        out.wrench(0) /= c;
        out.g2(0) *= c;
      }
    }
    // The law raised bad_state for a non-finite rate; a huge finite one is bounded here.
    Vec3<Scalar> w = state.body_rate_rad_s;
    if (!all_finite(w)) w.setZero();
    w = w.cwiseMax(-max_rate_rad_s()).cwiseMin(max_rate_rad_s());
    update_filters(w);

    const Vec3<Scalar> e = Scalar(2) * out.error.vec();
    // Reference feed-forward as in pid.hpp: damping on omega - R_e^T omega_d, plus R_e^T omega_d_dot.
    Setpoint<Scalar> moving{};  // the reference's rates; a non-finite one was flagged by the law, used as 0
    if (all_finite(setpoint.body_rate_rad_s) && all_finite(setpoint.body_accel_rad_s2)) {
      moving.body_rate_rad_s = setpoint.body_rate_rad_s;
      moving.body_accel_rad_s2 = setpoint.body_accel_rad_s2;
    }
    const detail::BodyReference<Scalar> ref = detail::body_reference(out.error, moving);
    nu_ = -kp_.cwiseProduct(e) - kd_.cwiseProduct(w - ref.rate) + ref.accel;
    const Vec3<Scalar>& inertia = law_.inertia_kgm2();
    const Vec3<Scalar> increment = inertia.cwiseProduct(nu_ - gyro_.derivative);
    Vec3<Scalar> tau = G_.template bottomRows<3>() * actuator_.value + increment;
    if (rotor_inertia_kgm2_ > Scalar(0)) tau(2) = yaw_with_rotor_inertia(increment(2));

    out.wrench.template tail<3>() = tau;
    out.z.template tail<3>() = e;
    if (!all_finite(out.wrench) || !all_finite(out.z)) {
      // Only reachable with finite but absurd effectiveness or inertia: hover, filters restarted.
      st |= Status::bad_state;
      out.wrench << law_.mass_kg() * law_.gravity_mps2(), Scalar(0), Scalar(0), Scalar(0);
      out.z.setZero();
      out.stabilising.setZero();
      initialised_ = false;
    }
    out.status = st;
    return out;
  }

  /// G used to allocate (and in G_tau Omega_bar_f).
  [[nodiscard]] const Mat4<Scalar>& effectiveness() const noexcept { return G_; }

  /// Advance the rotor-speed model by dt with this step's applied squared speeds
  /// (allocation.omega_sq, after saturation), remember dt for the next filter step, and
  /// with adaptation on update theta from the filtered increments. bad_dt (nothing
  /// advanced) for dt <= 0, non-finite or above max_dt_s(); bad_command when an applied
  /// squared speed was non-finite or negative (that rotor's model held).
  /// @tparam AllocationT any type with `omega_sq` (Vec4), e.g. quadftc::Allocation.
  template <typename AllocationT>
  [[nodiscard]] Status adapt(const LawOutput<Scalar>& /*out*/, const AllocationT& allocation, Scalar dt_s) noexcept {
    if (refused_) return Status::bad_params;
    if (!(dt_s > Scalar(0) && dt_s <= max_dt_s())) return Status::bad_dt;
    Status st = Status::ok;
    const bool new_lag = std::abs(blend_.lag_scale - lag_scale_used_) > Scalar(0.01) * lag_scale_used_;
    if (dt_s != gain_dt_s_ || new_lag) {
      gain_dt_s_ = dt_s;
      lag_scale_used_ = blend_.lag_scale;  // 1 until telemetry identifies the lag (§11.10)
      nominal_motor_gain_ = Scalar(1) - std::exp(-dt_s / motor_tau_s_);
      motor_gain_ = Scalar(1) - std::exp(-dt_s / (motor_tau_s_ * lag_scale_used_));
      blend_gain_ = Scalar(1) - std::exp(-dt_s / speed_deficit_time_s_);
    }
    for (int s = 0; s < 4; ++s) {
      const Scalar v = allocation.omega_sq(s);
      if (!(v >= Scalar(0) && v <= max_omega_sq())) {  // false for NaN
        st |= Status::bad_command;
        continue;
      }
      held_command_(s) = std::sqrt(v);
      speed_(s) += motor_gain_ * (held_command_(s) - speed_(s));
    }
    dt_s_ = dt_s;
    if (rate_rho_ > Scalar(0) || rate_kappa_ > Scalar(0)) st |= update_estimates();
    return st;
  }

  /// Measured squared rotor speeds (ESC telemetry) for the next compute(). Its filter then
  /// sees the blend of docs/theory.md §11.10: these speeds above 1 / (2 pi T), the rotor
  /// model below (T = speed_deficit_time_s). A motor that falls short of its command thus
  /// stays in the actuator state as a loss of the command's effectiveness, and the increment
  /// keeps its integral action. The rotor model itself follows the command only.
  /// A negative or non-finite entry (kNoRotorSpeed squared by the caller as -1, NaN) says
  /// that rotor's reply did not arrive: its rotor model stands in this step (docs/theory.md
  /// §11.10, "Missing replies"), telemetry_missing. An entry above the model's range is treated
  /// the same way and also raises bad_command.
  [[nodiscard]] Status set_measured_omega_sq(const Vec4S& omega_sq) noexcept {
    Status st = Status::ok;
    measured_sampled_ = 0u;
    for (int s = 0; s < 4; ++s) {
      const Scalar v = omega_sq(s);
      const bool in_range = v >= Scalar(0) && v <= max_omega_sq();  // false for NaN
      if (v > max_omega_sq()) st |= Status::bad_command;
      if (in_range) measured_sampled_ = static_cast<std::uint8_t>(measured_sampled_ | (1u << static_cast<unsigned>(s)));
      measured_w_(s) = in_range ? v : Scalar(0);
    }
    if (measured_sampled_ != 0xFu) st |= Status::telemetry_missing;
    has_measured_ = true;
    return st;
  }

  /// Replace G (e.g. an estimator's B_hat). Non-finite: kept, bad_params returned.
  /// With adaptation on, the next adapt() rebuilds G from theta.
  [[nodiscard]] Status set_effectiveness(const Mat4<Scalar>& effectiveness) noexcept {
    if (!all_finite(effectiveness)) return Status::bad_params;
    G_ = effectiveness;
    base_ = effectiveness;
    return Status::ok;
  }

  /// G = faulted_effectiveness(M, 1 - theta_rho, 1 - theta_kappa) (mixer.hpp, eq. 15) from
  /// fault estimates (AdaptiveFtc's convention). Values outside [0, theta_max] or non-finite:
  /// kept, bad_params returned.
  [[nodiscard]] Status set_fault_estimate(const Vec4S& theta_rho, const Vec4S& theta_kappa) noexcept {
    if (!(in_theta_set(theta_rho) && in_theta_set(theta_kappa))) return Status::bad_params;
    theta_rho_ = theta_rho;
    theta_kappa_ = theta_kappa;
    theta_rho_set_ = theta_rho;
    theta_kappa_set_ = theta_kappa;
    rebuild_effectiveness();
    base_ = G_;
    return Status::ok;
  }

  /// One IMU sample for the estimator (as AdaptiveFtc::observe; AttitudeLoop calls it after
  /// the allocation, before adapt()); once the estimator is ready, G is rebuilt from its
  /// report's theta and theta_drag (clamped into [0, theta_max]). Only with E = fault_estimator,
  /// as the three members below.
  template <bool B = kEstimator, std::enable_if_t<B, int> = 0>
  Status observe(const Vec3<Scalar>& gyro_rad_s, const Vec3<Scalar>& specific_force_mps2, const Vec4S& applied_omega_sq,
                 Scalar dt_s, Status allocation_status = Status::ok, const Vec4S* measured_speed = nullptr) noexcept {
    if (refused_) return Status::bad_params;
    const Status st =
        estimator_.update(gyro_rad_s, specific_force_mps2, applied_omega_sq, measured_speed, dt_s, allocation_status);
    if (estimator_.ready()) {
      const FaultReport<Scalar>& r = estimator_.report();
      theta_rho_ = r.theta.cwiseMax(Scalar(0)).cwiseMin(theta_max_);
      theta_kappa_ = r.theta_drag.cwiseMax(Scalar(0)).cwiseMin(theta_max_);
      rebuild_effectiveness();
    }
    return st;
  }
  /// A gap in the estimator's data (AttitudeLoop: gyro clipped).
  template <bool B = kEstimator, std::enable_if_t<B, int> = 0>
  void interrupt_estimator() noexcept {
    estimator_.interrupt();
  }
  template <bool B = kEstimator, std::enable_if_t<B, int> = 0>
  [[nodiscard]] const FaultReport<Scalar>& fault_report() const noexcept {
    return estimator_.report();
  }
  template <bool B = kEstimator, std::enable_if_t<B, int> = 0>
  [[nodiscard]] const FaultEstimator<Scalar>& estimator() const noexcept {
    return estimator_;
  }

  /// Filters restarted at the next sample, rotor model at hover, hysteresis sign forgotten,
  /// G and theta back to the last externally set values (the mixer at construction), the
  /// estimator (E = fault_estimator) restarted.
  void reset() noexcept {
    law_.reset();
    estimator_.reset();
    blend_.reset();
    blend_.delay_steps = configured_delay_steps_;  // an identified delay is relearnt
    if (lag_scale_used_ != Scalar(1)) gain_dt_s_ = Scalar(-1);  // gains back at the configured lag
    lag_scale_used_ = Scalar(1);
    has_measured_ = false;
    initialised_ = false;
    G_ = base_;
    theta_rho_ = theta_rho_set_;
    theta_kappa_ = theta_kappa_set_;
    const Scalar lift = G_.row(0).sum();
    const Scalar hover_sq = lift > Scalar(0) ? law_.mass_kg() * law_.gravity_mps2() / lift : Scalar(0);
    hover_w_ = clamp(hover_sq, Scalar(0), max_omega_sq());
    speed_ = Vec4S::Constant(std::sqrt(hover_w_));
    held_command_ = speed_;
    nu_.setZero();
    gyro_.initialise(Vec3<Scalar>::Zero());
    actuator_.initialise(speed_.cwiseAbs2());
    gyro_derivative_prev_.setZero();
    actuator_prev_ = actuator_.value;
  }

  [[nodiscard]] Status status() const noexcept { return status_; }
  [[nodiscard]] const Vec4S& theta_rho_hat() const noexcept { return theta_rho_; }
  [[nodiscard]] const Vec4S& theta_kappa_hat() const noexcept { return theta_kappa_; }
  /// Upper bound of the theta estimates.
  [[nodiscard]] Scalar theta_max() const noexcept { return theta_max_; }
  /// nu of the last compute() [rad/s^2].
  [[nodiscard]] const Vec3<Scalar>& angular_accel_command() const noexcept { return nu_; }
  /// Filtered gyro and its derivative, omega_dot_f [rad/s, rad/s^2].
  [[nodiscard]] const SecondOrderLowPass<Scalar, 3>& gyro_filter() const noexcept { return gyro_; }
  /// Filtered actuator state Omega_bar_f and its derivative.
  [[nodiscard]] const SecondOrderLowPass<Scalar, 4>& actuator_filter() const noexcept { return actuator_; }
  /// Squared rotor speeds of the actuator model (driven by the applied command).
  [[nodiscard]] Vec4S actuator_omega_sq() const noexcept { return speed_.cwiseAbs2(); }
  [[nodiscard]] const BacksteppingLaw<Scalar>& law() const noexcept { return law_; }
  /// Steps between a rotor's speed and its reply that the speed model uses:
  /// IndiGains::telemetry_delay_steps until the replies show another (docs/theory.md §11.23).
  [[nodiscard]] int telemetry_delay_steps() const noexcept { return blend_.delay_steps; }
  /// Factor on IndiGains::motor_time_constant_s the motor model uses: 1 until the replies
  /// identify the motors' lag (docs/theory.md §11.10).
  [[nodiscard]] Scalar motor_lag_scale() const noexcept { return lag_scale_used_; }
  /// Longest accepted step [s].
  [[nodiscard]] static constexpr Scalar max_dt_s() noexcept { return Scalar(0.1); }
  /// Bound on |omega| per axis fed to the filter and the outer loop [rad/s].
  [[nodiscard]] static constexpr Scalar max_rate_rad_s() noexcept { return Scalar(1000); }
  /// Largest squared speed accepted as an actuator state (keeps every product finite).
  [[nodiscard]] static constexpr Scalar max_omega_sq() noexcept { return Scalar(1e12); }

 private:
  [[nodiscard]] bool in_theta_set(const Vec4S& theta) const noexcept {
    return (theta.array() >= Scalar(0)).all() && (theta.array() <= theta_max_).all();
  }

  void rebuild_effectiveness() noexcept {
    const Vec4S ones = Vec4S::Ones();
    G_ = faulted_effectiveness<Scalar, 4>(mixer_, ones - theta_rho_, ones - theta_kappa_);
  }

  // docs/theory.md §11.10: the measured squared speeds above 1 / (2 pi T), the rotor model's
  // (u) below; the model's lag identified from the same speeds (used from the next adapt()).
  // Out of line: it runs only with telemetry.
  QUADFTC_NOINLINE Vec4S use_telemetry(const Vec4S& u) noexcept {
    Vec4S blended = blend_.blend(measured_w_, measured_sampled_, u, blend_gain_);
    if (initialised_) {
      blend_.identify_lag(measured_w_.cwiseSqrt(), measured_sampled_, held_command_,
                          blend_.ratio(Scalar(0.01) * hover_w_), nominal_motor_gain_, nominal_motor_gain_, dt_s_);
    }
    return blended;
  }

  // Gyro and actuator state through the same filter (synchronised, Smeur 2016).
  void update_filters(const Vec3<Scalar>& w) noexcept {
    Vec4S u = speed_.cwiseAbs2();
    if (has_measured_) {
      u = use_telemetry(u);
      has_measured_ = false;
    }
    gyro_derivative_prev_ = gyro_.derivative;
    actuator_prev_ = actuator_.value;
    if (!initialised_) {
      gyro_.initialise(w);
      actuator_.initialise(u);
      gyro_derivative_prev_.setZero();
      actuator_prev_ = u;
      initialised_ = true;
      return;
    }
    gyro_.step(w, filter_w_rad_s_, filter_zeta_, dt_s_);
    actuator_.step(u, filter_w_rad_s_, filter_zeta_, dt_s_);
  }

  // Yaw torque with the rotor reaction torque J_r sum sigma_s Omega_dot_s (docs/theory.md section 9,
  // "Rotor inertia (yaw)"): (1 + gamma) G_yaw dOmega_bar = J_z (nu_z - omega_dot_f,z) + tau_r,f with
  // gamma = J_r c / (2 Omega tau_m kappa), Omega and kappa the rotor means.
  [[nodiscard]] Scalar yaw_with_rotor_inertia(Scalar increment_z) const noexcept {
    Scalar rate_sum = Scalar(0);
    Scalar speed_sum = Scalar(0);
    Scalar kappa_sum = Scalar(0);
    for (int s = 0; s < 4; ++s) {
      const Scalar speed = std::sqrt(actuator_.value(s) > Scalar(1) ? actuator_.value(s) : Scalar(1));
      rate_sum += yaw_sign_(s) * actuator_.derivative(s) / (Scalar(2) * speed);
      speed_sum += speed;
      kappa_sum += std::abs(G_(3, s));
    }
    const Scalar jc = rotor_inertia_kgm2_ * speed_unit_rad_s_;
    const Scalar denom =
        Scalar(2) * (speed_sum / Scalar(4)) * motor_tau_s_ * lag_scale_used_ * (kappa_sum / Scalar(4));
    const Scalar gamma = denom > Scalar(0) ? jc / denom : Scalar(0);
    const Scalar reaction_nm = jc * rate_sum;
    return G_.row(3).dot(actuator_.value) + (increment_z + reaction_nm) / (Scalar(1) + gamma);
  }

  // Normalised LMS on the one-step increments of the synchronised filter outputs:
  // J d(omega_dot_f) ~ G_tau(theta) d(Omega_bar_f) (docs/theory.md section 9, "Adaptive INDI").
  [[nodiscard]] Status update_estimates() noexcept {
    const Vec4S du = actuator_.value - actuator_prev_;
    const Vec3<Scalar> dtau = law_.inertia_kgm2().cwiseProduct(gyro_.derivative - gyro_derivative_prev_);
    if (!all_finite(du) || !all_finite(dtau)) return Status::adaptation_frozen;
    // Floor of the normalisation per axis: the torque of a min_excitation increment.
    const Scalar floor_rp =
        square(min_excitation_omega_sq_ * mixer_.template middleRows<2>(1).cwiseAbs().maxCoeff());
    const Scalar floor_yaw = square(min_excitation_omega_sq_ * mixer_.row(3).cwiseAbs().maxCoeff());
    const Vec4S ones = Vec4S::Ones();
    Status st = Status::ok;
    if (rate_rho_ > Scalar(0)) {
      const Eigen::Matrix<Scalar, 2, 4> phi = mixer_.template middleRows<2>(1) * du.asDiagonal();
      const Eigen::Matrix<Scalar, 2, 1> r = phi * (ones - theta_rho_) - dtau.template head<2>();
      const Vec4S step = (rate_rho_ / (floor_rp + phi.squaredNorm())) * (phi.transpose() * r);
      st |= project(theta_rho_, step);
    }
    if (rate_kappa_ > Scalar(0)) {
      const Vec4S phi = mixer_.row(3).transpose().cwiseProduct(du);
      const Scalar r = phi.dot(ones - theta_kappa_) - dtau(2);
      const Vec4S step = (rate_kappa_ * r / (floor_yaw + phi.squaredNorm())) * phi;
      st |= project(theta_kappa_, step);
    }
    rebuild_effectiveness();
    return st;
  }

  [[nodiscard]] static Scalar square(Scalar x) noexcept { return x * x; }

  // cppcheck-suppress constParameter ; Eigen is not on cppcheck's path: theta(s) = ... writes
  [[nodiscard]] Status project(Vec4S& theta, const Vec4S& step) const noexcept {
    Status st = Status::ok;
    for (int s = 0; s < 4; ++s) {
      const Scalar next = theta(s) + step(s);
      if (!std::isfinite(next)) {
        st |= Status::adaptation_frozen;
        continue;
      }
      theta(s) = clamp(next, Scalar(0), theta_max_);
      if (theta(s) >= theta_max_) st |= Status::estimate_on_bound;
    }
    return st;
  }

  BacksteppingLaw<Scalar> law_;
  Mat4<Scalar> mixer_;
  EstimatorType estimator_;
  Mat4<Scalar> base_;
  Mat4<Scalar> G_;
  Vec3<Scalar> kp_;
  Vec3<Scalar> kd_;
  Vec3<Scalar> nu_ = Vec3<Scalar>::Zero();
  Vec4S yaw_sign_;
  Vec4S speed_;
  Vec4S measured_w_ = Vec4S::Zero();  // telemetry for the next filter step
  Vec4S held_command_ = Vec4S::Zero();  // speeds commanded by the last adapt()
  detail::SpeedBlend<Scalar> blend_{};  // docs/theory.md §11.10
  int configured_delay_steps_ = 0;       // IndiGains::telemetry_delay_steps
  Vec4S theta_rho_ = Vec4S::Zero();
  Vec4S theta_kappa_ = Vec4S::Zero();
  Vec4S theta_rho_set_;
  Vec4S theta_kappa_set_;
  SecondOrderLowPass<Scalar, 3> gyro_;
  SecondOrderLowPass<Scalar, 4> actuator_;
  Vec3<Scalar> gyro_derivative_prev_ = Vec3<Scalar>::Zero();
  Vec4S actuator_prev_ = Vec4S::Zero();
  Scalar filter_w_rad_s_{};
  Scalar filter_zeta_{};
  Scalar motor_tau_s_{};
  Scalar speed_deficit_time_s_{};
  Scalar rotor_inertia_kgm2_{};
  Scalar speed_unit_rad_s_{};
  Scalar rate_rho_{};
  Scalar rate_kappa_{};
  Scalar min_excitation_omega_sq_{};
  Scalar theta_max_{};
  Scalar dt_s_ = Scalar(1e-3);
  Scalar gain_dt_s_ = Scalar(-1);
  Scalar motor_gain_ = Scalar(0);
  Scalar blend_gain_ = Scalar(0);
  Scalar nominal_motor_gain_ = Scalar(0);  // at motor_time_constant_s
  Scalar lag_scale_used_ = Scalar(1);      // factor on motor_time_constant_s in motor_gain_
  Scalar hover_w_ = Scalar(0);             // healthy hover squared speed of G at reset()
  bool has_measured_ = false;
  std::uint8_t measured_sampled_ = 0u;  // rotors measured_w_ holds a sample of
  bool initialised_ = false;
  bool refused_ = false;
  Status status_ = Status::ok;
};

using IndiAttitudef = IndiAttitude<float>;
using IndiAttituded = IndiAttitude<double>;

}  // namespace quadftc
