#pragma once
/// @file sim/faults.hpp
/// @brief Per-rotor actuator fault schedules alpha_s(t), beta_s(t).
///
/// Conventions (docs/design.md §4, eq. 13 of the paper): the faulted thrust coefficient of rotor
/// s is alpha_s rho and its torque coefficient beta_s kappa; alpha = beta = 1 is healthy.
/// Each rotor's schedule is 1 before start_s, then a linear ramp over ramp_s seconds to
/// its final (alpha, beta) (ramp_s = 0: a step). A loss of rotor speed Omega* = k Omega
/// (eq. 12) is alpha = beta = k^2; a complete loss is alpha = beta = 0.

#include <array>
#include <cstddef>
#include <limits>

#include "quadftc/mixer.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// One rotor's fault: healthy until start_s, then a ramp to (alpha, beta).
template <typename Scalar>
struct RotorFault {
  Scalar start_s = std::numeric_limits<Scalar>::infinity();  ///< t_af; infinity: never
  Scalar ramp_s = Scalar(0);                                  ///< 0: step
  Scalar alpha = Scalar(1);                                   ///< final thrust factor
  Scalar beta = Scalar(1);                                    ///< final torque factor

  /// Fraction of the way from healthy to the final value at time t, in [0, 1].
  [[nodiscard]] Scalar progress(Scalar t) const noexcept {
    if (!(t >= start_s)) return Scalar(0);
    if (!(ramp_s > Scalar(0))) return Scalar(1);
    return clamp((t - start_s) / ramp_s, Scalar(0), Scalar(1));
  }
  [[nodiscard]] Scalar alpha_at(Scalar t) const noexcept { return Scalar(1) + progress(t) * (alpha - Scalar(1)); }
  [[nodiscard]] Scalar beta_at(Scalar t) const noexcept { return Scalar(1) + progress(t) * (beta - Scalar(1)); }
};

/// Effectiveness loss (alpha, beta) stepping in at t_af.
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> step_fault(Scalar t_af, Scalar alpha, Scalar beta) noexcept {
  return RotorFault<Scalar>{t_af, Scalar(0), alpha, beta};
}
/// Effectiveness loss reached by a linear ramp from t_af over ramp_s.
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> ramp_fault(Scalar t_af, Scalar ramp_s, Scalar alpha, Scalar beta) noexcept {
  return RotorFault<Scalar>{t_af, ramp_s, alpha, beta};
}
/// Rotor speed falls to k times the commanded speed: alpha = beta = k^2 (eq. 12).
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> speed_loss(Scalar t_af, Scalar k) noexcept {
  return RotorFault<Scalar>{t_af, Scalar(0), k * k, k * k};
}
/// The rotor stops producing thrust and torque.
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> complete_loss(Scalar t_af) noexcept {
  return RotorFault<Scalar>{t_af, Scalar(0), Scalar(0), Scalar(0)};
}

/// Schedules of all N rotors.
template <typename Scalar, int N>
struct FaultSchedule {
  std::array<RotorFault<Scalar>, static_cast<std::size_t>(N)> rotor{};

  [[nodiscard]] RotorVector<Scalar, N> alpha(Scalar t) const noexcept {
    RotorVector<Scalar, N> a;
    for (int s = 0; s < N; ++s) a(s) = rotor[static_cast<std::size_t>(s)].alpha_at(t);
    return a;
  }
  [[nodiscard]] RotorVector<Scalar, N> beta(Scalar t) const noexcept {
    RotorVector<Scalar, N> b;
    for (int s = 0; s < N; ++s) b(s) = rotor[static_cast<std::size_t>(s)].beta_at(t);
    return b;
  }
  /// Earliest fault onset (infinity when every rotor stays healthy).
  [[nodiscard]] Scalar first_fault_time() const noexcept {
    Scalar t = std::numeric_limits<Scalar>::infinity();
    for (const auto& r : rotor) t = r.start_s < t ? r.start_s : t;
    return t;
  }
};

}  // namespace quadftc::sim
