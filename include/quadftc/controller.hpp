#pragma once
/// @file controller.hpp
/// @brief The Controller concept AttitudeLoop runs: what a law takes (VehicleState,
/// Setpoint), what it returns (LawOutput), and compile-time traits that check a type
/// models it, member by member.
///
/// A Controller C over Scalar has (docs/design.md §12):
/// - `LawOutput<Scalar> compute(const VehicleState<Scalar>&, const Setpoint<Scalar>&)`
/// - `effectiveness() const`, convertible to `Mat4<Scalar>`: the B it allocates with
/// - `Status adapt(const LawOutput<Scalar>&, const Allocation<Scalar>&, Scalar dt_s)`
/// - `void reset()` and `Status status() const` (bad_params for invalid configuration)
///
/// Optional capabilities are detected, never required: a controller without them needs no
/// dummy members. A capability is one trait `has_<name>_v<C, Scalar>` below, written like
/// the required ones (a void_t probe of the member expression and its return type), plus,
/// where callers want a value either way, a free function that returns a neutral value for
/// controllers without it (estimates_of). Estimates: `theta_rho_hat()`,
/// `theta_kappa_hat()` (Vec4) and `theta_max()` (Scalar). Own allocation:
/// `allocate(allocator, w, yaw_trade)` (has_allocate_v). A future capability such as a
/// fault report is added the same way: a `has_fault_report_v` probe here and an
/// `if constexpr` at the one place in AttitudeLoop that uses it.

#include <cstdint>
#include <type_traits>
#include <utility>

#include "quadftc/allocation.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// State the laws feed back (Section 2.4: x1 = (p_z, q), x2 = (v_z, omega)).
template <typename Scalar>
struct VehicleState {
  Quat<Scalar> attitude;         ///< q, body to NED
  Vec3<Scalar> body_rate_rad_s;  ///< omega, FRD [rad/s]
  Scalar position_z_m = Scalar(0);    ///< p_z, NED down [m]; ignored in attitude mode
  Scalar velocity_z_mps = Scalar(0);  ///< v_z, NED down [m/s]; ignored in attitude mode
};

/// Commanded attitude q_d and altitude p_zd (NED down [m]), and the reference's own motion
/// for feed-forward: q_d_dot = 1/2 q_d (x) (0, omega_d) (docs/theory.md, "Reference
/// feed-forward"). Both rates zero (the default) is the paper's regulation to a constant q_d.
template <typename Scalar>
struct Setpoint {
  Quat<Scalar> attitude;  ///< q_d, body to NED
  Scalar position_z_m = Scalar(0);  ///< p_zd; ignored in attitude mode
  Vec3<Scalar> body_rate_rad_s = Vec3<Scalar>::Zero();     ///< omega_d, in the desired frame [rad/s]
  Vec3<Scalar> body_accel_rad_s2 = Vec3<Scalar>::Zero();   ///< d omega_d / dt, desired frame [rad/s^2]
};

/// attitude: Section 4 of the paper, p_z = p_zd and v_z = 0 (so z1 = 0 and U = m g / R33).
/// altitude_attitude: the full law, altitude fed back from the caller's p_z, v_z.
enum class ControlMode : std::uint8_t { attitude, altitude_attitude };

/// What a law computed this step. Every field is finite.
template <typename Scalar>
struct LawOutput {
  Vec4<Scalar> wrench;       ///< demand (U [N], tau [N m]) = g2^-1 v
  Vec4<Scalar> z;            ///< backstepping error, eq. (26); PidAttitude: its error signal
  Vec4<Scalar> g2;           ///< diag of g2(x1), eq. (22), with the measured (unbounded) R33
  Vec4<Scalar> stabilising;  ///< alpha = -(p_z - p_zd, r_e), eq. (26)
  Quat<Scalar> error;        ///< q_e regulated to (1, 0, 0, 0) (hemisphere per the options)
  Status status = Status::ok;  ///< bad_state, bad_setpoint, tilt_limited, bad_params
};

namespace detail {

template <typename C, typename Scalar, typename = void>
struct has_compute : std::false_type {};
template <typename C, typename Scalar>
struct has_compute<C, Scalar,
                   std::void_t<decltype(std::declval<C&>().compute(std::declval<const VehicleState<Scalar>&>(),
                                                                   std::declval<const Setpoint<Scalar>&>()))>>
    : std::is_same<decltype(std::declval<C&>().compute(std::declval<const VehicleState<Scalar>&>(),
                                                       std::declval<const Setpoint<Scalar>&>())),
                   LawOutput<Scalar>> {};

template <typename C, typename Scalar, typename = void>
struct has_effectiveness : std::false_type {};
template <typename C, typename Scalar>
struct has_effectiveness<C, Scalar, std::void_t<decltype(std::declval<const C&>().effectiveness())>>
    : std::is_convertible<decltype(std::declval<const C&>().effectiveness()), Mat4<Scalar>> {};

template <typename C, typename Scalar, typename = void>
struct has_adapt : std::false_type {};
template <typename C, typename Scalar>
struct has_adapt<C, Scalar,
                 std::void_t<decltype(std::declval<C&>().adapt(std::declval<const LawOutput<Scalar>&>(),
                                                               std::declval<const Allocation<Scalar>&>(),
                                                               std::declval<Scalar>()))>>
    : std::is_same<decltype(std::declval<C&>().adapt(std::declval<const LawOutput<Scalar>&>(),
                                                     std::declval<const Allocation<Scalar>&>(),
                                                     std::declval<Scalar>())),
                   Status> {};

template <typename C, typename = void>
struct has_reset : std::false_type {};
template <typename C>
struct has_reset<C, std::void_t<decltype(std::declval<C&>().reset())>> : std::true_type {};

template <typename C, typename = void>
struct has_status : std::false_type {};
template <typename C>
struct has_status<C, std::void_t<decltype(std::declval<const C&>().status())>>
    : std::is_same<decltype(std::declval<const C&>().status()), Status> {};

template <typename C, typename Scalar, typename = void>
struct has_estimates : std::false_type {};
template <typename C, typename Scalar>
struct has_estimates<C, Scalar,
                     std::void_t<decltype(std::declval<const C&>().theta_rho_hat()),
                                 decltype(std::declval<const C&>().theta_kappa_hat()),
                                 decltype(std::declval<const C&>().theta_max())>> {
  using rho_t = decltype(std::declval<const C&>().theta_rho_hat());
  using kappa_t = decltype(std::declval<const C&>().theta_kappa_hat());
  using max_t = decltype(std::declval<const C&>().theta_max());
  static constexpr bool value = std::is_convertible<rho_t, Vec4<Scalar>>::value &&
                                std::is_convertible<kappa_t, Vec4<Scalar>>::value &&
                                std::is_convertible<max_t, Scalar>::value;
};

template <typename C, typename Scalar, typename = void>
struct has_allocate : std::false_type {};
template <typename C, typename Scalar>
struct has_allocate<C, Scalar,
                    std::void_t<decltype(std::declval<const C&>().allocate(std::declval<const Allocator<Scalar>&>(),
                                                                           std::declval<const Vec4<Scalar>&>(),
                                                                           YawTrade::as_configured))>>
    : std::is_same<decltype(std::declval<const C&>().allocate(std::declval<const Allocator<Scalar>&>(),
                                                              std::declval<const Vec4<Scalar>&>(),
                                                              YawTrade::as_configured)),
                   Allocation<Scalar>> {};

}  // namespace detail

// Required members, one trait each (AttitudeLoop static_asserts them one by one).
template <typename C, typename Scalar>
inline constexpr bool has_compute_v = detail::has_compute<C, Scalar>::value;
template <typename C, typename Scalar>
inline constexpr bool has_effectiveness_v = detail::has_effectiveness<C, Scalar>::value;
template <typename C, typename Scalar>
inline constexpr bool has_adapt_v = detail::has_adapt<C, Scalar>::value;
template <typename C>
inline constexpr bool has_reset_v = detail::has_reset<C>::value;
/// `Status status() const`; also used for stages (allocator) that may or may not have one.
template <typename C>
inline constexpr bool has_status_v = detail::has_status<C>::value;

/// True when C models the Controller concept over Scalar (every required member).
template <typename C, typename Scalar>
inline constexpr bool is_controller_v = has_compute_v<C, Scalar> && has_effectiveness_v<C, Scalar> &&
                                        has_adapt_v<C, Scalar> && has_reset_v<C> && has_status_v<C>;

// Optional capabilities.

/// The controller estimates faults: theta_rho_hat(), theta_kappa_hat(), theta_max().
template <typename C, typename Scalar>
inline constexpr bool has_estimates_v = detail::has_estimates<C, Scalar>::value;

/// The controller allocates its own effectiveness: `Allocation<Scalar> allocate(const
/// Allocator<Scalar>&, const Vec4<Scalar>& w, YawTrade) const`, the same allocation as
/// `allocator.allocate(effectiveness(), w, yaw_trade)` up to rounding, by a solve that uses what the
/// controller knows of the structure of its B (AdaptiveFtc: the rank-one form of eq. 15 with
/// M^-1 computed once). AttitudeLoop calls it when present.
template <typename C, typename Scalar>
inline constexpr bool has_allocate_v = detail::has_allocate<C, Scalar>::value;

/// Fault estimates of a controller, zero for a controller without them.
template <typename Scalar>
struct ControllerEstimates {
  Vec4<Scalar> theta_rho_hat = Vec4<Scalar>::Zero();
  Vec4<Scalar> theta_kappa_hat = Vec4<Scalar>::Zero();
  Scalar theta_max = Scalar(0);  ///< upper bound of the estimate set (0: nothing estimated)
};

/// The estimates of c (has_estimates_v), or zeros.
template <typename Scalar, typename C>
[[nodiscard]] inline ControllerEstimates<Scalar> estimates_of(const C& c) noexcept {
  ControllerEstimates<Scalar> e;
  if constexpr (has_estimates_v<C, Scalar>) {
    e.theta_rho_hat = c.theta_rho_hat();
    e.theta_kappa_hat = c.theta_kappa_hat();
    e.theta_max = c.theta_max();
  } else {
    (void)c;
  }
  return e;
}

/// s.status() when the type has one, Status::ok otherwise.
template <typename T>
[[nodiscard]] inline Status status_of(const T& s) noexcept {
  if constexpr (has_status_v<T>) {
    return s.status();
  } else {
    (void)s;
    return Status::ok;
  }
}

/// Whether a law (AdaptiveFtc, IndiAttitude) carries the FaultEstimator (fault_estimator.hpp),
/// decided at compile time so that a build without it pays neither its state nor its code
/// (docs/design.md §6.1).
/// fault_estimator: observe(), interrupt_estimator(), fault_report() and estimator() exist;
///   AttitudeLoop feeds the estimator and copies its FaultReport into every StepResult.
/// none: those members do not exist (AttitudeLoop's has_fault_estimator trait is false).
enum class Estimation : std::uint8_t { none, fault_estimator };

namespace detail {
/// Stands in for the FaultEstimator of a law built with Estimation::none.
struct NoFaultEstimator {
  template <typename... Args>
  explicit NoFaultEstimator(const Args&... /*unused*/) noexcept {}
  static void reset() noexcept {}
};
}  // namespace detail

}  // namespace quadftc
