#pragma once
/// @file sim/faults.hpp
/// @brief Per-rotor actuator fault schedules alpha_s(t), beta_s(t).
///
/// Conventions (eq. 13 of the paper, docs/theory.md): the faulted thrust coefficient of rotor
/// s is alpha_s rho and its torque coefficient beta_s kappa; alpha = beta = 1 is healthy.
/// A loss of rotor speed Omega* = k Omega (eq. 12) is alpha = beta = k^2; a complete loss is
/// alpha = beta = 0. Each rotor's schedule has one of four shapes (docs/simulation.md):
/// - step:  1 before start_s, (alpha, beta) from start_s on;
/// - ramp:  1 before start_s, then linear over ramp_s seconds to (alpha, beta), then held;
/// - intermittent: from start_s on, (alpha, beta) for on_s seconds, healthy for off_s seconds,
///   repeated (start_s + k (on_s + off_s) starts period k);
/// - piecewise_linear: linear between knots (t, alpha, beta) sorted by time; healthy before
///   the first knot, the last knot's value after the last.
/// Every shape is healthy for t < start_s; first_fault_time() is the earliest start_s.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "quadftc/mixer.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// How a rotor's fault develops in time.
enum class FaultShape : std::uint8_t { step, ramp, intermittent, piecewise_linear };

/// One knot of a piecewise-linear fault profile.
template <typename Scalar>
struct FaultKnot {
  Scalar t_s = Scalar(0);
  Scalar alpha = Scalar(1);
  Scalar beta = Scalar(1);
};

/// Largest number of knots of a piecewise-linear profile (fixed: the schedule is plain data).
inline constexpr int kMaxFaultKnots = 12;

/// One rotor's fault schedule (shapes above).
template <typename Scalar>
struct RotorFault {
  Scalar start_s = std::numeric_limits<Scalar>::infinity();  ///< onset; infinity: never
  Scalar ramp_s = Scalar(0);                                  ///< ramp duration (ramp shape)
  Scalar alpha = Scalar(1);                                   ///< faulted thrust factor
  Scalar beta = Scalar(1);                                    ///< faulted torque factor
  FaultShape shape = FaultShape::step;
  Scalar on_s = Scalar(0);                                    ///< intermittent: faulted part of a period
  Scalar off_s = Scalar(0);                                   ///< intermittent: healthy part of a period
  std::array<FaultKnot<Scalar>, static_cast<std::size_t>(kMaxFaultKnots)> knots{};  ///< piecewise_linear
  int knot_count = 0;                                         ///< knots used, <= kMaxFaultKnots

  /// Fraction of the way from healthy to (alpha, beta) at time t, in [0, 1] (step, ramp,
  /// intermittent).
  [[nodiscard]] Scalar progress(Scalar t) const noexcept {
    if (!(t >= start_s)) return Scalar(0);
    switch (shape) {
      case FaultShape::step: return Scalar(1);
      case FaultShape::ramp:
        if (!(ramp_s > Scalar(0))) return Scalar(1);
        return clamp((t - start_s) / ramp_s, Scalar(0), Scalar(1));
      case FaultShape::intermittent: {
        const Scalar period = on_s + off_s;
        if (!(period > Scalar(0))) return Scalar(1);
        const Scalar phase = std::fmod(t - start_s, period);
        return phase < on_s ? Scalar(1) : Scalar(0);
      }
      case FaultShape::piecewise_linear: break;
    }
    return Scalar(0);
  }
  [[nodiscard]] Scalar alpha_at(Scalar t) const noexcept {
    if (shape == FaultShape::piecewise_linear) return knot_value(t, true);
    return Scalar(1) + progress(t) * (alpha - Scalar(1));
  }
  [[nodiscard]] Scalar beta_at(Scalar t) const noexcept {
    if (shape == FaultShape::piecewise_linear) return knot_value(t, false);
    return Scalar(1) + progress(t) * (beta - Scalar(1));
  }

 private:
  [[nodiscard]] Scalar knot_value(Scalar t, bool thrust) const noexcept {
    const int n = knot_count < kMaxFaultKnots ? knot_count : kMaxFaultKnots;
    // cppcheck-suppress knownConditionTrueFalse ; knot_count is set by the caller, not always 0
    if (n <= 0 || !(t >= start_s) || !(t >= knots[0].t_s)) return Scalar(1);
    const auto value = [thrust](const FaultKnot<Scalar>& k) { return thrust ? k.alpha : k.beta; };
    for (int i = 1; i < n; ++i) {
      const FaultKnot<Scalar>& b = knots[static_cast<std::size_t>(i)];
      if (t < b.t_s) {
        const FaultKnot<Scalar>& a = knots[static_cast<std::size_t>(i - 1)];
        const Scalar span = b.t_s - a.t_s;
        const Scalar f = span > Scalar(0) ? (t - a.t_s) / span : Scalar(1);
        return value(a) + f * (value(b) - value(a));
      }
    }
    return value(knots[static_cast<std::size_t>(n - 1)]);
  }
};

/// Effectiveness loss (alpha, beta) stepping in at t_af.
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> step_fault(Scalar t_af, Scalar alpha, Scalar beta) noexcept {
  RotorFault<Scalar> f{};
  f.start_s = t_af;
  f.alpha = alpha;
  f.beta = beta;
  return f;
}
/// Effectiveness loss reached by a linear ramp from t_af over ramp_s (ramp_s = 0: a step).
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> ramp_fault(Scalar t_af, Scalar ramp_s, Scalar alpha, Scalar beta) noexcept {
  RotorFault<Scalar> f = step_fault<Scalar>(t_af, alpha, beta);
  f.shape = FaultShape::ramp;
  f.ramp_s = ramp_s;
  return f;
}
/// (alpha, beta) for on_s, healthy for off_s, repeated from t_af on.
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> intermittent_fault(Scalar t_af, Scalar on_s, Scalar off_s, Scalar alpha,
                                                              Scalar beta) noexcept {
  RotorFault<Scalar> f = step_fault<Scalar>(t_af, alpha, beta);
  f.shape = FaultShape::intermittent;
  f.on_s = on_s;
  f.off_s = off_s;
  return f;
}
/// Piecewise-linear profile through knots[0..count) (sorted by time; at most kMaxFaultKnots
/// are used). Onset is the first knot's time.
template <typename Scalar>
[[nodiscard]] inline RotorFault<Scalar> piecewise_fault(const FaultKnot<Scalar>* knots, int count) noexcept {
  RotorFault<Scalar> f{};
  f.shape = FaultShape::piecewise_linear;
  const int n = count < 0 ? 0 : (count > kMaxFaultKnots ? kMaxFaultKnots : count);
  for (int i = 0; i < n; ++i) f.knots[static_cast<std::size_t>(i)] = knots[i];
  f.knot_count = n;
  if (n > 0) f.start_s = knots[0].t_s;
  return f;
}
/// Rotor speed falls to k times the commanded speed: alpha = beta = k^2 (eq. 12).
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> speed_loss(Scalar t_af, Scalar k) noexcept {
  return step_fault<Scalar>(t_af, k * k, k * k);
}
/// The rotor stops producing thrust and torque.
template <typename Scalar>
[[nodiscard]] constexpr RotorFault<Scalar> complete_loss(Scalar t_af) noexcept {
  return step_fault<Scalar>(t_af, Scalar(0), Scalar(0));
}

/// Name of a shape (the scenario files' "shape" field).
[[nodiscard]] constexpr const char* fault_shape_name(FaultShape s) noexcept {
  switch (s) {
    case FaultShape::step: return "step";
    case FaultShape::ramp: return "ramp";
    case FaultShape::intermittent: return "intermittent";
    case FaultShape::piecewise_linear: return "piecewise";
  }
  return "?";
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
