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
/// adaptive version of integrator wind-up). The default therefore holds theta_hat of each
/// saturated rotor (SaturationPolicy::freeze_saturated); keep_learning updates anyway.

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "quadftc/backstepping.hpp"
#include "quadftc/controller.hpp"
#include "quadftc/detail/law_helpers.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/params.hpp"
#include "quadftc/projection.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// What adapt() does with the estimates of a rotor the allocation reports saturated.
enum class SaturationPolicy : std::uint8_t { freeze_saturated, keep_learning };

/// Fields of AdaptiveOptions, for AdaptiveOptions::validate().
enum class AdaptiveOptionsField : std::uint8_t { none = 0, saturation = 1u << 0, max_dt_s = 1u << 1 };
namespace detail {
template <>
struct is_field_set<AdaptiveOptionsField> : std::true_type {};
}  // namespace detail

/// Options of the adaptation that are not gains.
template <typename Scalar>
struct AdaptiveOptions {
  SaturationPolicy saturation = SaturationPolicy::freeze_saturated;
  /// Longest accepted adaptation step [s]; a longer, non-positive or non-finite step: no
  /// update, bad_dt.
  Scalar max_dt_s = Scalar(0.1);

  /// saturation one of the enumerators, max_dt_s finite and > 0.
  [[nodiscard]] constexpr AdaptiveOptionsField validate() const noexcept {
    AdaptiveOptionsField e = AdaptiveOptionsField::none;
    e |= detail::flag_unless(
        saturation == SaturationPolicy::freeze_saturated || saturation == SaturationPolicy::keep_learning,
        AdaptiveOptionsField::saturation);
    e |= detail::flag_unless(detail::is_positive(max_dt_s), AdaptiveOptionsField::max_dt_s);
    return e;
  }
};

[[nodiscard]] constexpr const char* field_name(AdaptiveOptionsField set) noexcept {
  switch (detail::lowest_field(set)) {
    case AdaptiveOptionsField::saturation: return "saturation";
    case AdaptiveOptionsField::max_dt_s: return "max_dt_s";
    default: return "none";
  }
}

/// Adaptive fault-tolerant controller (eqs. 28-34). Models the Controller concept
/// (controller.hpp) with estimates: compute() is the law, effectiveness() is B_hat, adapt()
/// the update, theta_rho_hat() / theta_kappa_hat() / theta_max() the estimates.
///
/// Invariants: theta_rho_hat and theta_kappa_hat lie in [theta_min, theta_max] with
/// 0 <= theta_min <= theta_max < 1 (both 0 when the configuration was refused);
/// effectiveness() equals faulted_effectiveness(M, 1 - theta_rho_hat, 1 - theta_kappa_hat)
/// at all times (recomputed only when an estimate changes).
template <typename Scalar>
class AdaptiveFtc {
 public:
  using Vec = Vec4<Scalar>;

  /// @param mixer healthy effectiveness M (mixer.hpp), finite.
  /// @param adaptation AdaptationGains::validate(): sigma >= 0 (0 disables that estimate),
  ///        0 <= theta_min <= theta_max < 1.
  /// @param options AdaptiveOptions::validate().
  /// Invalid configuration (any of these, or the law's) is refused: the estimates stay at
  /// 0 (B_hat = M, or zero for a non-finite M), compute() returns the refused output and
  /// status() reports bad_params (docs/design.md §10).
  AdaptiveFtc(const VehicleParams<Scalar>& vehicle, const BacksteppingGains<Scalar>& gains,
              const AdaptationGains<Scalar>& adaptation, const Mat4<Scalar>& mixer,
              const BacksteppingOptions<Scalar>& law_options = {},
              const AdaptiveOptions<Scalar>& options = {}) noexcept
      : law_(vehicle, gains, law_options), mixer_(mixer), options_(options) {
    const bool mixer_ok = detail::mixer_valid(mixer);
    if (!mixer_ok) mixer_.setZero();
    if (!mixer_ok || !is_valid(adaptation.validate()) || !is_valid(options.validate()) ||
        law_.status() != Status::ok) {
      options_ = AdaptiveOptions<Scalar>{};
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
    reset();
  }

  /// The wrench demand of the nominal law (eqs. 25-26); the fault enters through B_hat.
  /// @note Eq. (28): Omega_bar = (g2 B_hat)^-1 v = allocate(B_hat, g2^-1 v).
  [[nodiscard]] LawOutput<Scalar> compute(const VehicleState<Scalar>& state,
                                          const Setpoint<Scalar>& setpoint) noexcept {
    if (status_ != Status::ok) return detail::refused_output<Scalar>();
    return law_.compute(state, setpoint);
  }

  /// B_hat = B(1 - theta_rho_hat, 1 - theta_kappa_hat), the effectiveness to allocate with.
  /// @note Eqs. (15) and (28).
  [[nodiscard]] const Mat4<Scalar>& effectiveness() const noexcept { return b_hat_; }

  /// One sampled step of the adaptation laws from this step's law output and the applied
  /// (post-saturation) squared speeds. Returns adaptation_frozen when some estimate was
  /// held (saturated rotor under freeze_saturated, non-finite regressor), estimate_on_bound
  /// when one sits on theta_max (not on the healthy lower bound, where estimates rest in
  /// normal flight), bad_dt when dt was rejected (nothing updated).
  /// In attitude mode z1 = 0, so the thrust row does not drive theta_rho_hat.
  /// @note Eqs. (29)-(34); docs/design.md §6, §7.2.
  /// @tparam AllocationT any type with `omega_sq` (Vec4) and `saturated` (bit s: rotor s),
  ///         i.e. quadftc::Allocation (allocation.hpp).
  template <typename AllocationT>
  [[nodiscard]] Status adapt(const LawOutput<Scalar>& out, const AllocationT& allocation, Scalar dt_s) noexcept {
    if (status_ != Status::ok) return Status::bad_params;  // invalid configuration: nothing adapts
    if (!(dt_s > Scalar(0) && dt_s <= options_.max_dt_s)) return Status::bad_dt;  // NaN fails too
    const Vec omega_sq = allocation.omega_sq;
    // z^T g2 M, column by column: thrust/roll/pitch rows for rho, yaw row for kappa.
    const Vec zg = out.z.cwiseProduct(out.g2);
    const Vec reg_rho = (zg.template head<3>().transpose() * mixer_.template topRows<3>()).transpose();
    const Vec reg_kappa = zg(3) * mixer_.row(3).transpose();
    Vec rate_rho = -sigma_rho_.cwiseProduct(reg_rho).cwiseProduct(omega_sq);
    Vec rate_kappa = -sigma_kappa_.cwiseProduct(reg_kappa).cwiseProduct(omega_sq);

    Status st = Status::ok;
    if (options_.saturation == SaturationPolicy::freeze_saturated && allocation.saturated != 0u) {
      for (int s = 0; s < 4; ++s) {
        if ((static_cast<unsigned>(allocation.saturated) >> static_cast<unsigned>(s)) & 1u) {
          rate_rho(s) = Scalar(0);
          rate_kappa(s) = Scalar(0);
          st |= Status::adaptation_frozen;
        }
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
      theta_kappa_hat_ = next_kappa;
      update_effectiveness();
    }
    return st;
  }

  /// Estimates back to the healthy value (clamped into Theta), hysteresis sign forgotten.
  void reset() noexcept {
    const Scalar healthy = clamp(Scalar(0), theta_min_, theta_max_);
    theta_rho_hat_.setConstant(healthy);
    theta_kappa_hat_.setConstant(healthy);
    update_effectiveness();
    law_.reset();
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
      if (sigma_kappa_(s) > Scalar(0)) v += Scalar(0.5) * ek * ek / sigma_kappa_(s);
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
  void update_effectiveness() noexcept {
    b_hat_ = faulted_effectiveness<Scalar, 4>(mixer_, Vec::Ones() - theta_rho_hat_, Vec::Ones() - theta_kappa_hat_);
  }

  BacksteppingLaw<Scalar> law_;
  Mat4<Scalar> mixer_;
  Mat4<Scalar> b_hat_;
  Vec theta_rho_hat_;
  Vec theta_kappa_hat_;
  Vec sigma_rho_ = Vec::Zero();
  Vec sigma_kappa_ = Vec::Zero();
  Scalar theta_min_{};
  Scalar theta_max_{};
  AdaptiveOptions<Scalar> options_;
  Status status_ = Status::ok;
};

using AdaptiveFtcf = AdaptiveFtc<float>;
using AdaptiveFtcd = AdaptiveFtc<double>;

}  // namespace quadftc
