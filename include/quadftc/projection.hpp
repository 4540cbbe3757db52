#pragma once
/// @file projection.hpp
/// @brief Projection of parameter estimates onto a box [lo, hi], per component.
///
/// Conventions:
/// - A box is given per component (vector bounds) or shared by every component (scalar
///   bounds); lo <= hi is a contract (QUADFTC_ASSERT). Units are those of the estimate.
/// - "Outward" at hi means rate > 0, at lo means rate < 0.
///
/// Two forms of the same operator (eqs. (31)-(34) of the paper, docs/design.md §6):
/// - projected_rate: the continuous operator. The rate is set to zero only in components
///   that sit on (or beyond) a bound while the rate points outward; it is unchanged
///   everywhere else. NaN/inf rates give 0 (no update).
/// - projected_step: the sampled update theta+ = clamp(theta + dt * rate, lo, hi) that a
///   controller running at a fixed rate uses. A non-finite rate or a non-finite or
///   negative dt leaves the estimate where it is (clamped into the box) and is flagged.
///
/// Why projection is safe in the Lyapunov argument. With theta_tilde = theta - theta*
/// for any theta* in the box, the adaptation law is built so that theta_tilde * rate / sigma
/// cancels the parameter-mismatch term of V_dot. Projection then adds
/// theta_tilde * (Proj(rate) - rate) / sigma, which is never positive:
///   theta_tilde * Proj(rate) <= theta_tilde * rate   (component-wise).       (P1)
/// Proof: Proj(rate) != rate only when theta >= hi and rate > 0 (then theta_tilde >= 0
/// and Proj(rate) - rate = -rate < 0), or theta <= lo and rate < 0 (then theta_tilde <= 0
/// and Proj(rate) - rate = -rate > 0). The sampled form keeps the matching property of a
/// projection onto a convex set: it is non-expansive towards every point of the box,
///   |theta+ - theta*| <= |theta + dt rate - theta*|   (component-wise).      (P2)
/// so the estimation-error part of V never grows because of the clamp.

#include <cstdint>

#include "quadftc/detail/assert.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// What a projection did. Bit i of a mask refers to component i (vectors of up to 32).
struct ProjectionReport {
  std::uint32_t on_bound = 0;  ///< component sits on a bound after the update
  std::uint32_t stopped = 0;   ///< continuous form: rate zeroed; sampled form: not updated
  Status status = Status::ok;  ///< estimate_on_bound, adaptation_frozen, bad_dt
};

namespace detail {

template <typename Scalar>
struct ProjectedComponent {
  Scalar value;
  bool on_bound;
  bool stopped;
};

template <typename Scalar>
[[nodiscard]] inline ProjectedComponent<Scalar> project_rate_component(Scalar theta, Scalar rate, Scalar lo,
                                                                       Scalar hi) noexcept {
  if (!std::isfinite(rate)) return {Scalar(0), theta <= lo || theta >= hi, true};
  const bool at_hi = theta >= hi;
  const bool at_lo = theta <= lo;
  // Eqs. (33)-(34): zeta = rate on a bound with an outward rate, 0 otherwise.
  const bool outward = (at_hi && rate > Scalar(0)) || (at_lo && rate < Scalar(0));
  return {outward ? Scalar(0) : rate, at_hi || at_lo, outward};
}

template <typename Scalar>
[[nodiscard]] inline ProjectedComponent<Scalar> project_step_component(Scalar theta, Scalar rate, Scalar dt,
                                                                       Scalar lo, Scalar hi) noexcept {
  const bool usable = std::isfinite(rate) && std::isfinite(dt) && dt >= Scalar(0) && std::isfinite(theta);
  // A NaN theta clamps to lo (types.hpp clamp), +inf to hi: always finite for finite bounds.
  const Scalar next = clamp(usable ? theta + dt * rate : theta, lo, hi);
  return {next, next <= lo || next >= hi, !usable};
}

inline void add_to_report(ProjectionReport* report, int index, bool on_bound, bool stopped) noexcept {
  if (report == nullptr) return;
  const std::uint32_t bit = std::uint32_t{1} << static_cast<unsigned>(index);
  if (on_bound) {
    report->on_bound |= bit;
    report->status |= Status::estimate_on_bound;
  }
  if (stopped) {
    report->stopped |= bit;
    report->status |= Status::adaptation_frozen;
  }
}

}  // namespace detail

/// Continuous projection of one rate onto the box [lo, hi].
/// @return 0 when theta is on or beyond a bound and rate points outward (or rate is not
///         finite), rate otherwise.
/// @note Eqs. (31)-(34) of the paper; satisfies (P1) of the file comment.
template <typename Scalar>
[[nodiscard]] inline Scalar projected_rate(Scalar theta, Scalar rate, Scalar lo, Scalar hi,
                                           ProjectionReport* report = nullptr) noexcept {
  QUADFTC_ASSERT(lo <= hi);
  const auto c = detail::project_rate_component(theta, rate, lo, hi);
  detail::add_to_report(report, 0, c.on_bound, c.stopped);
  return c.value;
}

/// Sampled projection: clamp(theta + dt * rate, lo, hi). A non-finite rate or theta, or a
/// non-finite or negative dt, gives clamp(theta, lo, hi) and flags adaptation_frozen
/// (bad dt also flags bad_dt).
/// @note Discrete form of eqs. (29)-(34) (docs/design.md §6); satisfies (P2) of the file comment.
template <typename Scalar>
[[nodiscard]] inline Scalar projected_step(Scalar theta, Scalar rate, Scalar dt, Scalar lo, Scalar hi,
                                           ProjectionReport* report = nullptr) noexcept {
  QUADFTC_ASSERT(lo <= hi);
  const auto c = detail::project_step_component(theta, rate, dt, lo, hi);
  detail::add_to_report(report, 0, c.on_bound, c.stopped);
  if (report != nullptr && !(std::isfinite(dt) && dt >= Scalar(0))) report->status |= Status::bad_dt;
  return c.value;
}

/// Component-wise continuous projection onto the box [lo_i, hi_i].
/// @note Eqs. (31)-(34) of the paper.
template <typename Scalar, int N>
[[nodiscard]] inline Eigen::Matrix<Scalar, N, 1> projected_rate(const Eigen::Matrix<Scalar, N, 1>& theta,
                                                                const Eigen::Matrix<Scalar, N, 1>& rate,
                                                                const Eigen::Matrix<Scalar, N, 1>& lo,
                                                                const Eigen::Matrix<Scalar, N, 1>& hi,
                                                                ProjectionReport* report = nullptr) noexcept {
  static_assert(N > 0 && N <= 32, "projection: fixed size between 1 and 32 components");
  Eigen::Matrix<Scalar, N, 1> out;
  for (int i = 0; i < N; ++i) {
    QUADFTC_ASSERT(lo(i) <= hi(i));
    const auto c = detail::project_rate_component(theta(i), rate(i), lo(i), hi(i));
    detail::add_to_report(report, i, c.on_bound, c.stopped);
    out(i) = c.value;
  }
  return out;
}

/// Component-wise continuous projection onto the box [lo, hi]^N.
template <typename Scalar, int N>
[[nodiscard]] inline Eigen::Matrix<Scalar, N, 1> projected_rate(const Eigen::Matrix<Scalar, N, 1>& theta,
                                                                const Eigen::Matrix<Scalar, N, 1>& rate, Scalar lo,
                                                                Scalar hi,
                                                                ProjectionReport* report = nullptr) noexcept {
  using Vec = Eigen::Matrix<Scalar, N, 1>;
  return projected_rate<Scalar, N>(theta, rate, Vec::Constant(lo), Vec::Constant(hi), report);
}

/// Component-wise sampled projection clamp(theta + dt * rate, lo_i, hi_i).
/// @note Discrete form of eqs. (29)-(34) (docs/design.md §6).
template <typename Scalar, int N>
[[nodiscard]] inline Eigen::Matrix<Scalar, N, 1> projected_step(const Eigen::Matrix<Scalar, N, 1>& theta,
                                                                const Eigen::Matrix<Scalar, N, 1>& rate, Scalar dt,
                                                                const Eigen::Matrix<Scalar, N, 1>& lo,
                                                                const Eigen::Matrix<Scalar, N, 1>& hi,
                                                                ProjectionReport* report = nullptr) noexcept {
  static_assert(N > 0 && N <= 32, "projection: fixed size between 1 and 32 components");
  Eigen::Matrix<Scalar, N, 1> out;
  for (int i = 0; i < N; ++i) {
    QUADFTC_ASSERT(lo(i) <= hi(i));
    const auto c = detail::project_step_component(theta(i), rate(i), dt, lo(i), hi(i));
    detail::add_to_report(report, i, c.on_bound, c.stopped);
    out(i) = c.value;
  }
  if (report != nullptr && !(std::isfinite(dt) && dt >= Scalar(0))) report->status |= Status::bad_dt;
  return out;
}

/// Component-wise sampled projection onto the box [lo, hi]^N.
template <typename Scalar, int N>
[[nodiscard]] inline Eigen::Matrix<Scalar, N, 1> projected_step(const Eigen::Matrix<Scalar, N, 1>& theta,
                                                                const Eigen::Matrix<Scalar, N, 1>& rate, Scalar dt,
                                                                Scalar lo, Scalar hi,
                                                                ProjectionReport* report = nullptr) noexcept {
  using Vec = Eigen::Matrix<Scalar, N, 1>;
  return projected_step<Scalar, N>(theta, rate, dt, Vec::Constant(lo), Vec::Constant(hi), report);
}

}  // namespace quadftc
