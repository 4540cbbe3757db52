#pragma once
/// @file adaptive_ftc.hpp
/// @brief Adaptive backstepping fault-tolerant controller of eqs. (28)-(34) with the signs
/// restored in docs/design.md §6.
///
/// Conventions (docs/design.md §2, §4, §6):
/// - Frames, quaternion and law as in backstepping.hpp. Squared speeds Omega_bar in the unit
///   of rho and kappa (rpm^2 for the paper's presets).
/// - Faults: rho_s* = (1 - theta_rho_s) rho, kappa_s* = (1 - theta_kappa_s) kappa
///   (the paper's theta_alpha, theta_beta). Estimates theta_hat live in
///   Theta = [theta_min, theta_max], theta_max < 1 so no column of B_hat vanishes (§7.1).
/// - Allocation uses B_hat = [M1 diag(1 - theta_rho_hat); M2 diag(1 - theta_kappa_hat)].
///   allocate() solves it by the rank-one form of eq. (15) with M^-1 computed once at
///   construction (allocation.hpp, solve_rank_one; docs/allocation.md "Rank-one solve").
/// - Adaptation, per rotor s, with the APPLIED squared speed Omega_bar_s (eqs. 29-30):
///     theta_rho_hat_s_dot   = Proj( -sigma_1s z_A^T g2A M1[:, s] Omega_bar_s )
///     theta_kappa_hat_s_dot = Proj( -sigma_2s z_B   g2B M2[s]    Omega_bar_s )
///   sampled as theta+ = clamp(theta + dt rate, theta_min, theta_max) (projection.hpp).
/// - V_a = V + sum_s theta_tilde_rho_s^2 / (2 sigma_1s) + theta_tilde_kappa_s^2 / (2 sigma_2s),
///   theta_tilde = theta_hat - theta. Unsaturated: V_a_dot = -alpha^T C D alpha - z^T K z.
///
/// Why the applied speeds and why freeze saturated rotors. With the applied Omega_bar the
/// plant gets g2 B(theta) Omega_bar = v - g2 u + g2 (B(theta) - B_hat) Omega_bar, where u is
/// the part of the demand allocation could not meet. The regressor above cancels the last
/// term exactly, so learning from the applied speeds is what the Lyapunov argument needs;
/// learning from the demanded speeds would cancel a term the plant never saw. The first
/// term, -z^T g2 u, is not a fault: while a rotor sits on a limit, z grows because of
/// saturation and the gradient law would blame the faults for it (parameter drift, the
/// adaptive version of integrator wind-up). The default therefore drops the tracking term of
/// each saturated rotor (SaturationPolicy::prediction_only: for the gradient method that holds
/// its theta_hat, as freeze_saturated does; the composite law keeps its prediction-error term,
/// which uses the applied speeds); keep_learning updates anyway.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "quadftc/allocation.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/controller.hpp"
#include "quadftc/detail/compiler.hpp"
#include "quadftc/detail/law_helpers.hpp"
#include "quadftc/fault_estimator.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/params.hpp"
#include "quadftc/projection.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// What adapt() does with the estimates of a rotor the allocation reports saturated.
/// prediction_only: drop the tracking term of that rotor, keep the prediction-error term
/// (which uses the applied speeds and is blind to the saturation drift); for the gradient
/// method this is freeze_saturated.
enum class SaturationPolicy : std::uint8_t { freeze_saturated, keep_learning, prediction_only };

/// gradient: the paper's tracking-error law, eqs. (29)-(30). composite: that law plus the
/// gradient of the estimator's filtered prediction error, with the faults coupled
/// (theta_kappa_hat = theta_rho_hat) when the estimator's model is coupled, and the
/// estimated torque bias fed forward (docs/theory.md §11.6). automatic (the default): the
/// composite law when the controller carries the estimator (AdaptiveFtc<Scalar>), the
/// gradient law when it does not (PaperAdaptiveFtc<Scalar>); AdaptiveFtc::method() says which.
enum class AdaptationMethod : std::uint8_t { gradient, composite, automatic };

/// Fields of AdaptiveOptions, for AdaptiveOptions::validate().
enum class AdaptiveOptionsField : std::uint8_t {
  none = 0,
  saturation = 1u << 0,
  max_dt_s = 1u << 1,
  method = 1u << 2,
  prediction_rate_per_s = 1u << 3,
  estimator = 1u << 4,  ///< FaultEstimatorParams::validate() names a field
  coupling_rate_per_s = 1u << 5,
};
namespace detail {
template <>
struct is_field_set<AdaptiveOptionsField> : std::true_type {};
}  // namespace detail

/// Options of the adaptation that are not gains.
template <typename Scalar>
struct AdaptiveOptions {
  /// automatic: composite with the estimator, gradient without (AdaptationMethod).
  AdaptationMethod method = AdaptationMethod::automatic;
  SaturationPolicy saturation = SaturationPolicy::prediction_only;
  /// Composite: rate of the slowest prediction-error mode at hover [1/s] (docs/theory.md §11.6).
  Scalar prediction_rate_per_s = Scalar(20);
  /// Composite with the independent estimator: rate of the pull of theta_kappa_hat - theta_rho_hat
  /// toward 0 (the coupled model) [1/s], for the directions the rows cannot tell apart
  /// (docs/theory.md §11.6). Unused with the coupled estimator.
  Scalar coupling_rate_per_s = Scalar(2);
  /// The estimator fed by observe() (FaultReport; composite: the prediction error). Unused by
  /// an AdaptiveFtc built with Estimation::none.
  FaultEstimatorParams<Scalar> estimator{};
  /// Longest accepted adaptation step [s]; a longer, non-positive or non-finite step: no
  /// update, bad_dt.
  Scalar max_dt_s = Scalar(0.1);

  /// saturation and method one of their enumerators, max_dt_s finite and > 0,
  /// prediction_rate_per_s and coupling_rate_per_s finite and >= 0, estimator valid
  /// (FaultEstimatorParams::validate() names which of its fields are wrong; the
  /// FaultEstimator built from them refuses too).
  /// with_estimator = false (an AdaptiveFtc built with Estimation::none): the estimator's
  /// parameters are not used and not checked, and method must not be composite.
  [[nodiscard]] constexpr AdaptiveOptionsField validate(bool with_estimator = true) const noexcept {
    AdaptiveOptionsField e = AdaptiveOptionsField::none;
    e |= detail::flag_unless(saturation == SaturationPolicy::freeze_saturated ||
                                 saturation == SaturationPolicy::keep_learning ||
                                 saturation == SaturationPolicy::prediction_only,
                             AdaptiveOptionsField::saturation);
    e |= detail::flag_unless(method == AdaptationMethod::gradient || method == AdaptationMethod::composite ||
                                 method == AdaptationMethod::automatic,
                             AdaptiveOptionsField::method);
    e |= detail::flag_unless(detail::is_positive(max_dt_s), AdaptiveOptionsField::max_dt_s);
    e |= detail::flag_unless(detail::is_non_negative(prediction_rate_per_s), AdaptiveOptionsField::prediction_rate_per_s);
    e |= detail::flag_unless(detail::is_non_negative(coupling_rate_per_s), AdaptiveOptionsField::coupling_rate_per_s);
    if (with_estimator) {
      e |= detail::flag_unless(is_valid(estimator.validate()), AdaptiveOptionsField::estimator);
    } else {
      e |= detail::flag_unless(method != AdaptationMethod::composite, AdaptiveOptionsField::method);
    }
    return e;
  }
};

[[nodiscard]] constexpr const char* field_name(AdaptiveOptionsField set) noexcept {
  switch (detail::lowest_field(set)) {
    case AdaptiveOptionsField::saturation: return "saturation";
    case AdaptiveOptionsField::max_dt_s: return "max_dt_s";
    case AdaptiveOptionsField::method: return "method";
    case AdaptiveOptionsField::prediction_rate_per_s: return "prediction_rate_per_s";
    case AdaptiveOptionsField::estimator: return "estimator";
    case AdaptiveOptionsField::coupling_rate_per_s: return "coupling_rate_per_s";
    default: return "none";
  }
}

/// Adaptive fault-tolerant controller (eqs. 28-34). Models the Controller concept
/// (controller.hpp) with estimates: compute() is the law, effectiveness() is B_hat, adapt()
/// the update, theta_rho_hat() / theta_kappa_hat() / theta_max() the estimates.
/// @tparam E whether the FaultEstimator is part of the controller (Estimation, controller.hpp);
///         with Estimation::none the composite method is refused (it needs the estimator's
///         prediction error) and the gradient law is the paper's pipeline alone.
///
/// Invariants: theta_rho_hat and theta_kappa_hat lie in [theta_min, theta_max] with
/// 0 <= theta_min <= theta_max < 1 (both 0 when the configuration was refused);
/// effectiveness() equals faulted_effectiveness(M, 1 - theta_rho_hat, 1 - theta_kappa_hat)
/// at all times (recomputed only when an estimate changes).
template <typename Scalar, Estimation E = Estimation::fault_estimator>
class AdaptiveFtc {
  static constexpr bool kEstimator = E == Estimation::fault_estimator;
  struct CompositeWeights {
    Scalar rho = Scalar(0);  ///< of the thrust, roll and pitch rows
    Scalar yaw = Scalar(0);  ///< of the yaw row
    Scalar coupling = Scalar(0);  ///< of the pull toward the coupled model (independent)
  };
  struct NoWeights {};
  using PredictionWeights = std::conditional_t<kEstimator, CompositeWeights, NoWeights>;
  using EstimatorType = std::conditional_t<kEstimator, FaultEstimator<Scalar>, detail::NoFaultEstimator>;

 public:
  using Vec = Vec4<Scalar>;

  /// @param mixer healthy effectiveness M (mixer.hpp), finite.
  /// @param adaptation AdaptationGains::validate(): sigma >= 0 (0 disables that estimate),
  ///        0 <= theta_min <= theta_max < 1.
  /// @param options AdaptiveOptions::validate(); method composite needs E = fault_estimator.
  /// Invalid configuration (any of these, or the law's) is refused: the estimates stay at
  /// 0 (B_hat = M, or zero for a non-finite M), compute() returns the refused output and
  /// status() reports bad_params (docs/design.md §10).
  AdaptiveFtc(const VehicleParams<Scalar>& vehicle, const BacksteppingGains<Scalar>& gains,
              const AdaptationGains<Scalar>& adaptation, const Mat4<Scalar>& mixer,
              const BacksteppingOptions<Scalar>& law_options = {},
              const AdaptiveOptions<Scalar>& options = {}) noexcept
      : law_(vehicle, gains, law_options),
        mixer_(mixer),
        max_dt_s_(options.max_dt_s),
        method_(resolved(options.method)),
        saturation_(options.saturation),
        estimator_(vehicle, mixer, options.estimator) {
    const bool mixer_ok = detail::mixer_valid(mixer);
    if (!mixer_ok) mixer_.setZero();
    if (mixer_ok) mixer_inverse_ = MixerInverse<Scalar>(mixer_);
    bool estimator_ok = true;
    if constexpr (kEstimator) estimator_ok = !has(estimator_.status(), Status::bad_params);
    if (!mixer_ok || !is_valid(adaptation.validate()) || !is_valid(options.validate(kEstimator)) ||
        law_.status() != Status::ok || !estimator_ok) {
      const AdaptiveOptions<Scalar> defaults{};
      max_dt_s_ = defaults.max_dt_s;
      method_ = resolved(defaults.method);
      saturation_ = defaults.saturation;
      status_ = Status::bad_params;
      reset();
      return;
    }
    for (int s = 0; s < 4; ++s) {
      const auto u = static_cast<std::size_t>(s);
      sigma_rho_(s) = adaptation.sigma_rho[u];
      sigma_kappa_(s) = adaptation.sigma_kappa[u];
    }
    theta_min_ = adaptation.theta_min;
    theta_max_ = adaptation.theta_max;
    if constexpr (kEstimator) {
      const Scalar sigma_max = sigma_rho_.maxCoeff();
      weights_.rho = sigma_max > Scalar(0) ? options.prediction_rate_per_s / (Scalar(2) * sigma_max) : Scalar(0);
      const Scalar sigma_kappa_max = sigma_kappa_.maxCoeff();
      weights_.yaw =
          sigma_kappa_max > Scalar(0) ? options.prediction_rate_per_s / (Scalar(4) * sigma_kappa_max) : Scalar(0);
      const Scalar sigma_sum = sigma_max + sigma_kappa_max;
      weights_.coupling = sigma_sum > Scalar(0) ? options.coupling_rate_per_s / sigma_sum : Scalar(0);
    }
    reset();
  }

  /// One IMU sample for the estimator: gyro, specific force, the squared speeds applied this
  /// step, dt, the allocation's status and, when not null, the rotor speeds measured at this
  /// instant (ESC telemetry: FaultEstimator::update_measured). Call before adapt() in the same
  /// step (AttitudeLoop does). Only with Estimation::fault_estimator, as the three members below.
  template <bool B = kEstimator, std::enable_if_t<B, int> = 0>
  Status observe(const Vec3<Scalar>& gyro_rad_s, const Vec3<Scalar>& specific_force_mps2, const Vec& applied_omega_sq,
                 Scalar dt_s, Status allocation_status = Status::ok, const Vec* measured_speed = nullptr) noexcept {
    return estimator_.update(gyro_rad_s, specific_force_mps2, applied_omega_sq, measured_speed, dt_s, allocation_status);
  }
  /// A gap in the estimator's data (AttitudeLoop: gyro clipped): filters restart at the next sample.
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
  /// The composite method (always false with Estimation::none).
  [[nodiscard]] bool composite() const noexcept { return kEstimator && method_ == AdaptationMethod::composite; }
  /// The method in use: gradient or composite (automatic resolved, AdaptationMethod).
  [[nodiscard]] AdaptationMethod method() const noexcept { return method_; }
  /// Composite with a coupled estimator that has data (observe() called): one fault per rotor,
  /// theta_kappa_hat = theta_rho_hat, except while the report isolates an unequal loss (adapt()
  /// then sets both from the report). Without data the composite law is the paper's.
  [[nodiscard]] bool coupled() const noexcept {
    if constexpr (kEstimator) {
      return composite() && !estimator_.independent() && estimator_.started();
    } else {
      return false;
    }
  }

  /// The wrench demand of the nominal law (eqs. 25-26); the fault enters through B_hat.
  /// @note Eq. (28): Omega_bar = (g2 B_hat)^-1 v = allocate(B_hat, g2^-1 v).
  /// Composite: the estimated torque bias is subtracted (disturbance feed-forward), and U is
  /// divided (g2(0) multiplied) by FaultEstimator::thrust_scale_for(theta_rho_hat()).
  [[nodiscard]] LawOutput<Scalar> compute(const VehicleState<Scalar>& state,
                                          const Setpoint<Scalar>& setpoint) noexcept {
    if (status_ != Status::ok) return detail::refused_output<Scalar>();
    LawOutput<Scalar> out = law_.compute(state, setpoint);
    if constexpr (kEstimator) {
      if (composite() && estimator_.started()) {
        // U / c and g2(0) c: the rotors give c times the thrust B_hat models (docs/theory.md
        // §11.13), c taken for this law's theta_rho_hat (which projection keeps >= 0).
        const Scalar c = estimator_.thrust_scale_for(theta_rho_hat_);
        out.wrench(0) /= c;
        out.g2(0) *= c;
        out.wrench.template tail<3>() -= estimator_.report().torque_bias_nm;
      }
    }
    return out;
  }

  /// B_hat = B(1 - theta_rho_hat, 1 - theta_kappa_hat), the effectiveness to allocate with.
  /// @note Eqs. (15) and (28).
  [[nodiscard]] const Mat4<Scalar>& effectiveness() const noexcept { return b_hat_; }

  /// Allocate w with B_hat by the rank-one form of eq. (15): B_hat = B(alpha, beta) with
  /// alpha = 1 - theta_rho_hat, beta = 1 - theta_kappa_hat, solved with M^-1 from the
  /// constructor (Allocator::allocate(B, MixerInverse, alpha, beta, w)). The allocator's LU
  /// path (allocate(B_hat, w)) is the fallback: M not invertible, an alpha_s or the
  /// Sherman-Morrison denominator at or below default_rank_one_threshold. Same output and
  /// status bits as allocator.allocate(effectiveness(), w, yaw_trade) up to rounding.
  /// @note Eqs. (15) and (28); docs/allocation.md "Rank-one solve".
  [[nodiscard]] Allocation<Scalar> allocate(const Allocator<Scalar>& allocator, const Vec& w,
                                            YawTrade yaw_trade = YawTrade::as_configured) const noexcept {
    const Vec ones = Vec::Ones();
    return allocator.allocate(b_hat_, mixer_inverse_, ones - theta_rho_hat_, ones - theta_kappa_hat_, w, yaw_trade);
  }

  /// M^-1 and the yaw row of the healthy mixer (not regular when the mixer was refused).
  [[nodiscard]] const MixerInverse<Scalar>& mixer_inverse() const noexcept { return mixer_inverse_; }

  /// One sampled step of the adaptation laws from this step's law output and the applied
  /// (post-saturation) squared speeds. Returns adaptation_frozen when some estimate was
  /// held (saturated rotor under freeze_saturated, non-finite regressor) or, composite, a
  /// tracking term dropped (saturated rotor, yaw given up by the allocator), estimate_on_bound
  /// when one sits on theta_max (not on the healthy lower bound, where estimates rest in
  /// normal flight), bad_dt when dt was rejected (nothing updated).
  /// In attitude mode z1 = 0, so the thrust row does not drive theta_rho_hat.
  /// Composite, while the estimator's report flags unequal_loss (docs/theory.md §11.15) or the
  /// estimator settles after a parameter jump (FaultEstimator::settling_after_jump(), §11.21):
  /// no gradient step; the estimates are the report's theta and theta_drag clamped into Theta,
  /// and the status is estimate_on_bound when one sits on theta_max, else ok.
  /// @note Eqs. (29)-(34); docs/design.md §6, §7.2.
  /// @tparam AllocationT any type with `omega_sq` (Vec4), `saturated` (bit s: rotor s) and
  ///         `status` (Status), i.e. quadftc::Allocation (allocation.hpp).
  template <typename AllocationT>
  [[nodiscard]] Status adapt(const LawOutput<Scalar>& out, const AllocationT& allocation, Scalar dt_s) noexcept {
    if (status_ != Status::ok) return Status::bad_params;  // invalid configuration: nothing adapts
    if (!(dt_s > Scalar(0) && dt_s <= max_dt_s_)) return Status::bad_dt;  // NaN fails too
    if constexpr (kEstimator) {
      if (composite() && estimator_.ready() &&
          (estimator_.report().unequal_loss || estimator_.settling_after_jump())) {
        return adopt_report();
      }
    }
    if (composite()) return adapt_general(out, allocation, dt_s);
    return adapt_gradient(out, allocation, dt_s);
  }

  /// Estimates back to the healthy value (clamped into Theta), hysteresis sign forgotten.
  void reset() noexcept {
    const Scalar healthy = clamp(Scalar(0), theta_min_, theta_max_);
    theta_rho_hat_.setConstant(healthy);
    theta_kappa_hat_.setConstant(healthy);
    update_effectiveness();
    law_.reset();
    estimator_.reset();
  }

  /// Estimates of the thrust- and torque-coefficient faults (the paper's theta_alpha_hat,
  /// theta_beta_hat).
  [[nodiscard]] const Vec& theta_rho_hat() const noexcept { return theta_rho_hat_; }
  [[nodiscard]] const Vec& theta_kappa_hat() const noexcept { return theta_kappa_hat_; }

  /// V of docs/design.md §5 for a computed output (no estimation-error terms).
  [[nodiscard]] Scalar lyapunov(const LawOutput<Scalar>& out) const noexcept { return law_.lyapunov(out); }

  /// V_a = V + sum theta_tilde^2 / (2 sigma) with the true faults supplied (analysis only);
  /// estimates with sigma = 0 do not adapt and contribute nothing.
  /// @note Section 3 of the paper; docs/design.md §6.
  [[nodiscard]] Scalar lyapunov(const LawOutput<Scalar>& out, const Vec& theta_rho, const Vec& theta_kappa) const noexcept {
    Scalar v = law_.lyapunov(out);
    for (int s = 0; s < 4; ++s) {
      const Scalar er = theta_rho_hat_(s) - theta_rho(s);
      const Scalar ek = theta_kappa_hat_(s) - theta_kappa(s);
      if (sigma_rho_(s) > Scalar(0)) v += Scalar(0.5) * er * er / sigma_rho_(s);
      if (!coupled() && sigma_kappa_(s) > Scalar(0)) v += Scalar(0.5) * ek * ek / sigma_kappa_(s);
    }
    return v;
  }

  /// bad_params when the configuration (this controller's or its law's) was refused.
  [[nodiscard]] Status status() const noexcept { return status_; }
  [[nodiscard]] const BacksteppingLaw<Scalar>& law() const noexcept { return law_; }
  [[nodiscard]] const Mat4<Scalar>& healthy_effectiveness() const noexcept { return mixer_; }
  [[nodiscard]] Scalar theta_min() const noexcept { return theta_min_; }
  [[nodiscard]] Scalar theta_max() const noexcept { return theta_max_; }

 private:
  // automatic -> composite with the estimator, gradient without (AdaptationMethod).
  static constexpr AdaptationMethod resolved(AdaptationMethod m) noexcept {
    if (m != AdaptationMethod::automatic) return m;
    return kEstimator ? AdaptationMethod::composite : AdaptationMethod::gradient;
  }
  /// The gradient law of eqs. (29)-(30) at its arithmetic: per rotor s the regressors
  /// (z_A^T g2A M1[:, s]) Omega_bar_s and z_B g2B M2[s] Omega_bar_s once, the tracking term of a
  /// held (saturated) rotor selected to 0, and the sampled projection clamp(theta + dt rate,
  /// theta_min, theta_max) as a max/min pair (projection.hpp, projected_step). The finiteness
  /// test of projected_step is done once, on the sum of the eight rates (non-finite when any
  /// rate is, or when finite rates overflow the sum): then adapt_general, which tests each
  /// component, decides. Same results and status bits as adapt_general for the gradient
  /// method (docs/design.md §6).
  template <typename AllocationT>
  [[nodiscard]] Status adapt_gradient(const LawOutput<Scalar>& out, const AllocationT& allocation,
                                      Scalar dt_s) noexcept {
    const Scalar zg0 = out.z(0) * out.g2(0);
    const Scalar zg1 = out.z(1) * out.g2(1);
    const Scalar zg2 = out.z(2) * out.g2(2);
    const Scalar zg3 = out.z(3) * out.g2(3);
    const unsigned held =
        saturation_ != SaturationPolicy::keep_learning ? static_cast<unsigned>(allocation.saturated) & 0xFu : 0u;
    const Scalar lo = theta_min_;
    const Scalar hi = theta_max_;
    Scalar rate_rho[4];
    Scalar rate_kappa[4];
    QUADFTC_UNROLL4
    for (int s = 0; s < 4; ++s) {
      const bool hold = ((held >> static_cast<unsigned>(s)) & 1u) != 0u;
      const Scalar w = allocation.omega_sq(s);
      const Scalar reg_rho = zg0 * mixer_(0, s) + zg1 * mixer_(1, s) + zg2 * mixer_(2, s);
      const Scalar reg_kappa = zg3 * mixer_(3, s);
      const Scalar track_rho = hold ? Scalar(0) : reg_rho * w;
      const Scalar track_kappa = hold ? Scalar(0) : reg_kappa * w;
      rate_rho[s] = -(sigma_rho_(s) * track_rho);
      rate_kappa[s] = -(sigma_kappa_(s) * track_kappa);
    }
    const Scalar total = ((rate_rho[0] + rate_rho[1]) + (rate_rho[2] + rate_rho[3])) +
                         ((rate_kappa[0] + rate_kappa[1]) + (rate_kappa[2] + rate_kappa[3]));
    if (!std::isfinite(total)) return adapt_general(out, allocation, dt_s);
    Vec next_rho;
    Vec next_kappa;
    QUADFTC_UNROLL4
    for (int s = 0; s < 4; ++s) {
      next_rho(s) = detail::clamp_branchless(theta_rho_hat_(s) + dt_s * rate_rho[s], lo, hi);
      next_kappa(s) = detail::clamp_branchless(theta_kappa_hat_(s) + dt_s * rate_kappa[s], lo, hi);
    }
    Status st = held != 0u ? Status::adaptation_frozen : Status::ok;
    // Flag only the upper bound (as adapt_general): next <= hi, so max >= hi means one is on it.
    const Scalar top = detail::max_of(detail::max_of(detail::max_of(next_rho(0), next_rho(1)),
                                                             detail::max_of(next_rho(2), next_rho(3))),
                                          detail::max_of(detail::max_of(next_kappa(0), next_kappa(1)),
                                                             detail::max_of(next_kappa(2), next_kappa(3))));
    if (top >= hi) st |= Status::estimate_on_bound;
    if (next_rho != theta_rho_hat_ || next_kappa != theta_kappa_hat_) {
      theta_rho_hat_ = next_rho;
      theta_kappa_hat_ = next_kappa;
      update_effectiveness();
    }
    return st;
  }

  template <typename AllocationT>
  QUADFTC_NOINLINE Status adapt_general(const LawOutput<Scalar>& out, const AllocationT& allocation,
                                        Scalar dt_s) noexcept {
    const Vec omega_sq = allocation.omega_sq;
    // z^T g2 M, column by column: thrust/roll/pitch rows for rho, yaw row for kappa.
    const Vec zg = out.z.cwiseProduct(out.g2);
    const Vec reg_rho = (zg.template head<3>().transpose() * mixer_.template topRows<3>()).transpose();
    // Composite: a yaw torque the allocator gave up (yaw_reduced: traded for thrust, or cut
    // by the priorities) is not a model error, so the yaw row's tracking term is dropped, as a
    // saturated rotor's (same policy); its prediction-error term stays (docs/theory.md §11.6).
    const bool drop_tracking = saturation_ != SaturationPolicy::keep_learning;
    const bool yaw_given_up = drop_tracking && composite() && has(allocation.status, Status::yaw_reduced);
    const Vec reg_kappa = (yaw_given_up ? Scalar(0) : zg(3)) * mixer_.row(3).transpose();
    Vec track_rho = reg_rho.cwiseProduct(omega_sq);
    Vec track_kappa = reg_kappa.cwiseProduct(omega_sq);
    if (coupled()) {
      track_rho += track_kappa;
      track_kappa = track_rho;
    }
    Status st = yaw_given_up ? Status::adaptation_frozen : Status::ok;
    if (drop_tracking && allocation.saturated != 0u) {
      for (int s = 0; s < 4; ++s) {
        if ((static_cast<unsigned>(allocation.saturated) >> static_cast<unsigned>(s)) & 1u) {
          track_rho(s) = Scalar(0);
          track_kappa(s) = Scalar(0);
          st |= Status::adaptation_frozen;
        }
      }
    }
    Vec rate_rho = -sigma_rho_.cwiseProduct(track_rho);
    Vec rate_kappa = -(coupled() ? sigma_rho_ : sigma_kappa_).cwiseProduct(track_kappa);
    if constexpr (kEstimator) {
      if (composite() && estimator_.ready()) {
        add_prediction_gradient(static_cast<unsigned>(allocation.saturated), rate_rho, rate_kappa);
      }
    }
    ProjectionReport report;
    const Vec next_rho = projected_step<Scalar, 4>(theta_rho_hat_, rate_rho, dt_s, theta_min_, theta_max_, &report);
    const Vec next_kappa =
        projected_step<Scalar, 4>(theta_kappa_hat_, rate_kappa, dt_s, theta_min_, theta_max_, &report);
    // Flag only the upper bound: theta_max is the largest fault Theta admits (B_hat's column
    // at its floor); the lower bound is the healthy value, where a vehicle sits all flight.
    st |= report.status & Status::adaptation_frozen;
    if (next_rho.maxCoeff() >= theta_max_ || next_kappa.maxCoeff() >= theta_max_) st |= Status::estimate_on_bound;
    if (next_rho != theta_rho_hat_ || next_kappa != theta_kappa_hat_) {
      theta_rho_hat_ = next_rho;
      theta_kappa_hat_ = coupled() ? next_rho : next_kappa;
      update_effectiveness();
    }
    return st;
  }


  /// Composite, while the report isolates an unequal loss (which the coupled model cannot
  /// represent, docs/theory.md §11.15) or the estimator settles after a jump (a reset of the
  /// estimates to the estimator's, §11.21): B_hat from the report's theta and theta_drag
  /// (clamped into Theta); the gradient law continues from there afterwards.
  QUADFTC_NOINLINE Status adopt_report() noexcept {
    const FaultReport<Scalar>& r = estimator_.report();
    theta_rho_hat_ = r.theta.cwiseMax(theta_min_).cwiseMin(theta_max_);
    theta_kappa_hat_ = r.theta_drag.cwiseMax(theta_min_).cwiseMin(theta_max_);
    update_effectiveness();
    const bool on_bound = theta_rho_hat_.maxCoeff() >= theta_max_ || theta_kappa_hat_.maxCoeff() >= theta_max_;
    return on_bound ? Status::estimate_on_bound : Status::ok;
  }

  /// Composite: adds the gradient of the estimator's filtered prediction error to the rates.
  void add_prediction_gradient(unsigned saturated, Vec& rate_rho, Vec& rate_kappa) const noexcept {
    // Gradient of 1/2 sum_i w_i e_i^2, e = (y_f - h(theta_hat)) / ref (docs/theory.md §11.6).
    const Vec e = (estimator_.measured_wrench() - estimator_.model_wrench(Vec::Ones() - theta_rho_hat_,
                                                                             Vec::Ones() - theta_kappa_hat_))
                      .cwiseQuotient(estimator_.row_reference());
    const Vec wf = estimator_.filtered_omega_sq();
    // The filter's own c (model_wrench uses it), not the report's (docs/theory.md §11.7).
    const Scalar c = estimator_.parameters()(FaultEstimator<Scalar>::kScale);
    Vec g_rho = Vec::Zero();
    Vec g_kappa = Vec::Zero();
    for (int s = 0; s < 4; ++s) {
      Scalar acc = c * mixer_(0, s) * wf(s) / estimator_.row_reference()(0) * e(0);
      for (int i = 1; i < 3; ++i) acc += mixer_(i, s) * wf(s) / estimator_.row_reference()(i) * e(i);
      const Scalar yaw = mixer_(3, s) * wf(s) / estimator_.row_reference()(3) * e(3);
      g_rho(s) = weights_.rho * (coupled() ? acc + yaw : acc);
      g_kappa(s) = coupled() ? g_rho(s) : weights_.yaw * yaw;
    }
    if (!coupled()) {
      // Gradient of w_c/2 |theta_kappa_hat - theta_rho_hat|^2: the estimator's coupling
      // pseudo-measurement, for the directions no row sees (docs/theory.md §11.6).
      const Vec pull = weights_.coupling * (theta_kappa_hat_ - theta_rho_hat_);
      g_rho -= pull;
      g_kappa += pull;
    }
    rate_rho -= sigma_rho_.cwiseProduct(g_rho);
    rate_kappa -= (coupled() ? sigma_rho_ : sigma_kappa_).cwiseProduct(g_kappa);
    if (saturation_ == SaturationPolicy::freeze_saturated) {
      for (int s = 0; s < 4; ++s) {
        if ((saturated >> static_cast<unsigned>(s)) & 1u) {
          rate_rho(s) = Scalar(0);
          rate_kappa(s) = Scalar(0);
        }
      }
    }
  }

  void update_effectiveness() noexcept {
    b_hat_ = faulted_effectiveness<Scalar, 4>(mixer_, Vec::Ones() - theta_rho_hat_, Vec::Ones() - theta_kappa_hat_);
  }

  BacksteppingLaw<Scalar> law_;
  Mat4<Scalar> mixer_;
  Mat4<Scalar> b_hat_;
  MixerInverse<Scalar> mixer_inverse_;  // of mixer_, for allocate() (eq. 15)
  Vec theta_rho_hat_;
  Vec theta_kappa_hat_;
  Vec sigma_rho_ = Vec::Zero();
  Vec sigma_kappa_ = Vec::Zero();
  Scalar theta_min_{};
  Scalar theta_max_{};
  Scalar max_dt_s_;
  AdaptationMethod method_;
  SaturationPolicy saturation_;
  // Composite only: the estimator and the weights of its prediction error (docs/theory.md
  // §11.6). With Estimation::none both are empty and sit in the padding of the bytes above.
  EstimatorType estimator_;
  PredictionWeights weights_{};
  Status status_ = Status::ok;
};

using AdaptiveFtcf = AdaptiveFtc<float>;
using AdaptiveFtcd = AdaptiveFtc<double>;
/// The paper's pipeline alone: no FaultEstimator, gradient law.
template <typename Scalar>
using PaperAdaptiveFtc = AdaptiveFtc<Scalar, Estimation::none>;

}  // namespace quadftc
