#pragma once
/// @file params.hpp
/// @brief Plain parameter aggregates with units, and the validation every one of them has.
///
/// Units: SI, except rotor speed, which is in the unit the coefficients use. The paper's
/// rho [N/rpm^2] and kappa [N m/rpm^2] put speeds in rpm and squared speeds in rpm^2; the
/// library is unit-agnostic as long as coefficients, limits and the PWM map agree.
/// All aggregates use std::array so presets can be constexpr; the control objects copy
/// them into Eigen types once, at construction. Named values live in presets.hpp.
///
/// Validation (docs/design.md §10): each aggregate has a constexpr
/// `validate()` that returns the set of its fields that are wrong, as a bitmask enum
/// (VehicleField, BacksteppingGainsField, ...; `none` when the aggregate is valid).
/// `has(set, Field::x)` tests one field, `is_valid(set)` the whole set, and
/// `field_name(Field::x)` gives the member's name for desktop logs. Nothing is ever
/// replaced: an object built from an aggregate with errors refuses to use it
/// (Status::bad_params, safe outputs).

#include <array>
#include <cstdint>
#include <limits>
#include <type_traits>

namespace quadftc {

// ---------------------------------------------------------------------------------------
// Field sets: one bitmask enum per aggregate, with the same small set of operations.

namespace detail {
/// Specialised to std::true_type for every field-set enum below (enables the operators).
template <typename E>
struct is_field_set : std::false_type {};
template <typename E>
using enable_field_set_t = std::enable_if_t<is_field_set<E>::value, int>;

/// Finite (not NaN, not infinite), written with comparisons so it is constexpr.
template <typename Scalar>
[[nodiscard]] constexpr bool is_finite(Scalar x) noexcept {
  return x >= std::numeric_limits<Scalar>::lowest() && x <= std::numeric_limits<Scalar>::max();
}
/// Finite and > 0.
template <typename Scalar>
[[nodiscard]] constexpr bool is_positive(Scalar x) noexcept {
  return x > Scalar(0) && x <= std::numeric_limits<Scalar>::max();
}
/// Finite and >= 0.
template <typename Scalar>
[[nodiscard]] constexpr bool is_non_negative(Scalar x) noexcept {
  return x >= Scalar(0) && x <= std::numeric_limits<Scalar>::max();
}
/// lo <= x <= hi (false for NaN).
template <typename Scalar>
[[nodiscard]] constexpr bool in_range(Scalar x, Scalar lo, Scalar hi) noexcept {
  return x >= lo && x <= hi;
}
/// pred(a[i]) for every entry.
template <typename Scalar, std::size_t N, typename Pred>
[[nodiscard]] constexpr bool all_of(const std::array<Scalar, N>& a, Pred pred) noexcept {
  for (std::size_t i = 0; i < N; ++i) {
    if (!pred(a[i])) return false;
  }
  return true;
}
/// `bit` when `ok` is false, the empty set otherwise.
template <typename E>
[[nodiscard]] constexpr E flag_unless(bool ok, E bit) noexcept {
  return ok ? E{} : bit;
}
}  // namespace detail

template <typename E, detail::enable_field_set_t<E> = 0>
[[nodiscard]] constexpr E operator|(E a, E b) noexcept {
  using U = std::underlying_type_t<E>;
  return static_cast<E>(static_cast<U>(static_cast<U>(a) | static_cast<U>(b)));
}
template <typename E, detail::enable_field_set_t<E> = 0>
[[nodiscard]] constexpr E operator&(E a, E b) noexcept {
  using U = std::underlying_type_t<E>;
  return static_cast<E>(static_cast<U>(static_cast<U>(a) & static_cast<U>(b)));
}
template <typename E, detail::enable_field_set_t<E> = 0>
constexpr E& operator|=(E& a, E b) noexcept {
  return a = a | b;
}
/// True when any field of `fields` is in `set`.
template <typename E, detail::enable_field_set_t<E> = 0>
[[nodiscard]] constexpr bool has(E set, E fields) noexcept {
  using U = std::underlying_type_t<E>;
  return (static_cast<U>(set) & static_cast<U>(fields)) != 0u;
}
/// True when the set is empty: the aggregate validate() was called on is valid.
template <typename E, detail::enable_field_set_t<E> = 0>
[[nodiscard]] constexpr bool is_valid(E set) noexcept {
  return set == E{};
}

// ---------------------------------------------------------------------------------------

/// Fields of VehicleParams, for VehicleParams::validate().
enum class VehicleField : std::uint16_t {
  none = 0,
  mass_kg = 1u << 0,
  inertia_kgm2 = 1u << 1,
  arm_length_m = 1u << 2,
  thrust_coeff = 1u << 3,
  torque_coeff = 1u << 4,
  gravity_mps2 = 1u << 5,
  rotor_speed_min = 1u << 6,
  rotor_speed_max = 1u << 7,
};
namespace detail {
template <>
struct is_field_set<VehicleField> : std::true_type {};
}  // namespace detail

/// Rigid body and rotors of the vehicle (Table 1 of the paper).
template <typename Scalar>
struct VehicleParams {
  Scalar mass_kg;                         ///< m
  std::array<Scalar, 3> inertia_kgm2;     ///< diag(J_phi, J_theta, J_psi), body principal axes
  Scalar arm_length_m;                    ///< l: centre of mass to each rotor axis
  Scalar thrust_coeff;                    ///< rho: thrust per squared speed [N/rpm^2]
  Scalar torque_coeff;                    ///< kappa: drag torque per squared speed [N m/rpm^2]
  Scalar gravity_mps2;                    ///< g
  Scalar rotor_speed_min;                 ///< lowest commanded rotor speed [rpm]
  Scalar rotor_speed_max;                 ///< highest rotor speed [rpm]

  /// The fields outside their physical range. Mass 1 g to 1 t, inertia 1e-9 to 100 kg m^2
  /// per axis, gravity 0.1 to 100 m/s^2: a gram-scale micro vehicle to a large multirotor,
  /// and every derived quantity (1/J, m g, m g / R33) far from overflow. Arm length and
  /// both coefficients finite and > 0; 0 <= rotor_speed_min < rotor_speed_max, finite.
  [[nodiscard]] constexpr VehicleField validate() const noexcept {
    using detail::flag_unless;
    VehicleField e = VehicleField::none;
    e |= flag_unless(detail::in_range(mass_kg, Scalar(1e-3), Scalar(1e3)), VehicleField::mass_kg);
    const auto physical_inertia = [](Scalar j) { return detail::in_range(j, Scalar(1e-9), Scalar(100)); };
    e |= flag_unless(detail::all_of(inertia_kgm2, physical_inertia), VehicleField::inertia_kgm2);
    e |= flag_unless(detail::is_positive(arm_length_m), VehicleField::arm_length_m);
    e |= flag_unless(detail::is_positive(thrust_coeff), VehicleField::thrust_coeff);
    e |= flag_unless(detail::is_positive(torque_coeff), VehicleField::torque_coeff);
    e |= flag_unless(detail::in_range(gravity_mps2, Scalar(0.1), Scalar(100)), VehicleField::gravity_mps2);
    e |= flag_unless(detail::is_non_negative(rotor_speed_min), VehicleField::rotor_speed_min);
    e |= flag_unless(detail::is_positive(rotor_speed_max) && !(rotor_speed_max <= rotor_speed_min),
                     VehicleField::rotor_speed_max);
    return e;
  }
};

/// Fields of BacksteppingGains, for BacksteppingGains::validate().
enum class BacksteppingGainsField : std::uint8_t { none = 0, c1 = 1u << 0, c2 = 1u << 1, d = 1u << 2, k = 1u << 3 };
namespace detail {
template <>
struct is_field_set<BacksteppingGainsField> : std::true_type {};
}  // namespace detail

/// Gains of the nominal backstepping law, eqs. (25)-(26): C = diag(c1, c2, c2, c2),
/// D = diag(d), K = diag(k), with the state in SI units (p_z [m], q [-], v_z [m/s],
/// omega [rad/s]); docs/theory.md gives the dimensional reading of each gain.
template <typename Scalar>
struct BacksteppingGains {
  Scalar c1;                  ///< altitude weight in the Lyapunov function
  Scalar c2;                  ///< attitude weight in the Lyapunov function
  std::array<Scalar, 4> d;    ///< stabilising-function gains (d1 altitude, d2..d4 attitude)
  std::array<Scalar, 4> k;    ///< error-feedback gains (k1 altitude, k2..k4 attitude)

  /// Every gain must be finite and > 0 (the Lyapunov argument of eq. (25) needs C, D, K
  /// positive definite).
  [[nodiscard]] constexpr BacksteppingGainsField validate() const noexcept {
    using detail::flag_unless;
    const auto positive = [](Scalar x) { return detail::is_positive(x); };
    BacksteppingGainsField e = BacksteppingGainsField::none;
    e |= flag_unless(detail::is_positive(c1), BacksteppingGainsField::c1);
    e |= flag_unless(detail::is_positive(c2), BacksteppingGainsField::c2);
    e |= flag_unless(detail::all_of(d, positive), BacksteppingGainsField::d);
    e |= flag_unless(detail::all_of(k, positive), BacksteppingGainsField::k);
    return e;
  }
};

/// Fields of AdaptationGains, for AdaptationGains::validate().
enum class AdaptationGainsField : std::uint8_t {
  none = 0,
  sigma_rho = 1u << 0,
  sigma_kappa = 1u << 1,
  theta_min = 1u << 2,
  theta_max = 1u << 3,
};
namespace detail {
template <>
struct is_field_set<AdaptationGainsField> : std::true_type {};
}  // namespace detail

/// Gains and parameter set of the adaptation laws, eqs. (29)-(34).
template <typename Scalar>
struct AdaptationGains {
  std::array<Scalar, 4> sigma_rho;    ///< sigma_1s: thrust-coefficient fault adaptation gains
  std::array<Scalar, 4> sigma_kappa;  ///< sigma_2s: torque-coefficient fault adaptation gains
  Scalar theta_min;                   ///< lower bound of Theta (0: healthy)
  Scalar theta_max;                   ///< upper bound of Theta, below 1 so B_hat stays invertible

  /// sigma finite and >= 0 (0 disables that estimate); 0 <= theta_min <= theta_max < 1.
  /// theta_min > theta_max names both bounds.
  [[nodiscard]] constexpr AdaptationGainsField validate() const noexcept {
    using detail::flag_unless;
    const auto non_negative = [](Scalar x) { return detail::is_non_negative(x); };
    AdaptationGainsField e = AdaptationGainsField::none;
    e |= flag_unless(detail::all_of(sigma_rho, non_negative), AdaptationGainsField::sigma_rho);
    e |= flag_unless(detail::all_of(sigma_kappa, non_negative), AdaptationGainsField::sigma_kappa);
    e |= flag_unless(theta_min >= Scalar(0) && theta_min < Scalar(1), AdaptationGainsField::theta_min);
    e |= flag_unless(theta_max >= Scalar(0) && theta_max < Scalar(1), AdaptationGainsField::theta_max);
    if (is_valid(e) && theta_min > theta_max) e |= AdaptationGainsField::theta_min | AdaptationGainsField::theta_max;
    return e;
  }
};

/// Fields of PidGains, for PidGains::validate().
enum class PidGainsField : std::uint8_t {
  none = 0,
  kp = 1u << 0,
  ki = 1u << 1,
  kd = 1u << 2,
  integral_limit = 1u << 3,
  kp_z = 1u << 4,
  kd_z = 1u << 5,
};
namespace detail {
template <>
struct is_field_set<PidGainsField> : std::true_type {};
}  // namespace detail

/// Gains of the PID attitude baseline (pid.hpp, the paper's Fig. 11 comparison), written
/// as angular accelerations so they carry across airframes: per body axis i,
/// tau_i = J_i (-kp_i e_i - ki_i integral(e_i) - kd_i omega_i), e = 2 r_e [rad].
template <typename Scalar>
struct PidGains {
  std::array<Scalar, 3> kp;                ///< [1/s^2] on the attitude error e
  std::array<Scalar, 3> ki;                ///< [1/s^3] on the integral of e
  std::array<Scalar, 3> kd;                ///< [1/s] on the body rate omega
  std::array<Scalar, 3> integral_limit;    ///< bound on |ki * integral(e)| [rad/s^2]
  Scalar kp_z;                             ///< altitude error gain [1/s^2] (altitude mode)
  Scalar kd_z;                             ///< vertical velocity gain [1/s] (altitude mode)

  /// kp, kd, kp_z, kd_z finite and > 0; ki and integral_limit finite and >= 0.
  [[nodiscard]] constexpr PidGainsField validate() const noexcept {
    using detail::flag_unless;
    const auto positive = [](Scalar x) { return detail::is_positive(x); };
    const auto non_negative = [](Scalar x) { return detail::is_non_negative(x); };
    PidGainsField e = PidGainsField::none;
    e |= flag_unless(detail::all_of(kp, positive), PidGainsField::kp);
    e |= flag_unless(detail::all_of(ki, non_negative), PidGainsField::ki);
    e |= flag_unless(detail::all_of(kd, positive), PidGainsField::kd);
    e |= flag_unless(detail::all_of(integral_limit, non_negative), PidGainsField::integral_limit);
    e |= flag_unless(detail::is_positive(kp_z), PidGainsField::kp_z);
    e |= flag_unless(detail::is_positive(kd_z), PidGainsField::kd_z);
    return e;
  }
};

/// Fields of PwmParams, for PwmParams::validate(); the last two come from the check over a
/// rotor speed range.
enum class PwmField : std::uint8_t {
  none = 0,
  slope_us_per_rpm = 1u << 0,
  offset_us = 1u << 1,
  timer_clock_hz = 1u << 2,
  speed_range = 1u << 3,  ///< speed limits: not 0 <= min < max, finite
  pulse_range = 1u << 4,  ///< the pulse at the minimum speed is negative, or the ticks at the maximum exceed 32 bits
};
namespace detail {
template <>
struct is_field_set<PwmField> : std::true_type {};
}  // namespace detail

/// Rotor speed to ESC pulse width: P_w [us] = slope * Omega [rpm] + offset, eq. (35).
template <typename Scalar>
struct PwmParams {
  Scalar slope_us_per_rpm;  ///< slope of eq. (35)
  Scalar offset_us;         ///< offset of eq. (35)
  Scalar timer_clock_hz;    ///< clock of the PWM timer counter, for compare ticks

  /// slope and clock finite and > 0, offset finite.
  [[nodiscard]] constexpr PwmField validate() const noexcept {
    using detail::flag_unless;
    PwmField e = PwmField::none;
    e |= flag_unless(detail::is_positive(slope_us_per_rpm), PwmField::slope_us_per_rpm);
    e |= flag_unless(detail::is_finite(offset_us), PwmField::offset_us);
    e |= flag_unless(detail::is_positive(timer_clock_hz), PwmField::timer_clock_hz);
    return e;
  }

  /// validate() plus the map over [speed_min, speed_max]: 0 <= speed_min < speed_max
  /// (speed_range), and pulses in [0, P_w(speed_max)] whose timer counts fit 32 bits with
  /// margin, below 4e9 (pulse_range; checked only when the rest is valid).
  [[nodiscard]] constexpr PwmField validate(Scalar speed_min, Scalar speed_max) const noexcept {
    PwmField e = validate();
    const bool speeds_ok =
        detail::is_non_negative(speed_min) && detail::is_positive(speed_max) && speed_min < speed_max;
    e |= detail::flag_unless(speeds_ok, PwmField::speed_range);
    if (is_valid(e)) {
      const bool pulse_ok = slope_us_per_rpm * speed_min + offset_us >= Scalar(0) &&
                            (slope_us_per_rpm * speed_max + offset_us) * (timer_clock_hz / Scalar(1e6)) < Scalar(4.0e9);
      e |= detail::flag_unless(pulse_ok, PwmField::pulse_range);
    }
    return e;
  }
};

// ---------------------------------------------------------------------------------------
// Names for desktop logs. Each returns the name of the lowest field in the set ("none" for
// the empty set); loop over the bits to name them all.

namespace detail {
template <typename E>
[[nodiscard]] constexpr E lowest_field(E set) noexcept {
  using U = std::underlying_type_t<E>;
  const U u = static_cast<U>(set);
  return static_cast<E>(static_cast<U>(u & static_cast<U>(~u + 1u)));
}
}  // namespace detail

[[nodiscard]] constexpr const char* field_name(VehicleField set) noexcept {
  switch (detail::lowest_field(set)) {
    case VehicleField::mass_kg: return "mass_kg";
    case VehicleField::inertia_kgm2: return "inertia_kgm2";
    case VehicleField::arm_length_m: return "arm_length_m";
    case VehicleField::thrust_coeff: return "thrust_coeff";
    case VehicleField::torque_coeff: return "torque_coeff";
    case VehicleField::gravity_mps2: return "gravity_mps2";
    case VehicleField::rotor_speed_min: return "rotor_speed_min";
    case VehicleField::rotor_speed_max: return "rotor_speed_max";
    default: return "none";
  }
}
[[nodiscard]] constexpr const char* field_name(BacksteppingGainsField set) noexcept {
  switch (detail::lowest_field(set)) {
    case BacksteppingGainsField::c1: return "c1";
    case BacksteppingGainsField::c2: return "c2";
    case BacksteppingGainsField::d: return "d";
    case BacksteppingGainsField::k: return "k";
    default: return "none";
  }
}
[[nodiscard]] constexpr const char* field_name(AdaptationGainsField set) noexcept {
  switch (detail::lowest_field(set)) {
    case AdaptationGainsField::sigma_rho: return "sigma_rho";
    case AdaptationGainsField::sigma_kappa: return "sigma_kappa";
    case AdaptationGainsField::theta_min: return "theta_min";
    case AdaptationGainsField::theta_max: return "theta_max";
    default: return "none";
  }
}
[[nodiscard]] constexpr const char* field_name(PidGainsField set) noexcept {
  switch (detail::lowest_field(set)) {
    case PidGainsField::kp: return "kp";
    case PidGainsField::ki: return "ki";
    case PidGainsField::kd: return "kd";
    case PidGainsField::integral_limit: return "integral_limit";
    case PidGainsField::kp_z: return "kp_z";
    case PidGainsField::kd_z: return "kd_z";
    default: return "none";
  }
}
[[nodiscard]] constexpr const char* field_name(PwmField set) noexcept {
  switch (detail::lowest_field(set)) {
    case PwmField::slope_us_per_rpm: return "slope_us_per_rpm";
    case PwmField::offset_us: return "offset_us";
    case PwmField::timer_clock_hz: return "timer_clock_hz";
    case PwmField::speed_range: return "speed_range";
    case PwmField::pulse_range: return "pulse_range";
    default: return "none";
  }
}

/// Gains and models of the INDI attitude controller (indi.hpp, docs/theory.md section 9).
/// Outer loop per body axis i: nu_i = -omega_n_i^2 e_i - 2 zeta_i omega_n_i omega_i,
/// e = 2 r_e [rad]; inner loop: the increment of Smeur, Chu & de Croon (JGCD 2016).
/// Fields of IndiGains, for IndiGains::validate().
enum class IndiGainsField : std::uint16_t {
  none = 0,
  bandwidth_rad_s = 1u << 0,
  damping = 1u << 1,
  filter_cutoff_hz = 1u << 2,
  filter_damping = 1u << 3,
  motor_time_constant_s = 1u << 4,
  rotor_inertia_kgm2 = 1u << 5,
  speed_unit_rad_s = 1u << 6,
  speed_deficit_time_s = 1u << 7,
  telemetry_delay_steps = 1u << 8,
};
namespace detail {
template <>
struct is_field_set<IndiGainsField> : std::true_type {};
}  // namespace detail

template <typename Scalar>
struct IndiGains {
  std::array<Scalar, 3> bandwidth_rad_s;  ///< omega_n of the attitude loop per axis [rad/s]
  std::array<Scalar, 3> damping;          ///< zeta of the attitude loop per axis [-]
  Scalar filter_cutoff_hz;                ///< natural frequency of the second-order low-pass [Hz]
  Scalar filter_damping;                  ///< its damping ratio (0.7071: Butterworth)
  Scalar motor_time_constant_s;           ///< first-order rotor-speed model of the actuators [s]
  Scalar rotor_inertia_kgm2;              ///< J_r of one rotor + propeller; 0 turns the yaw term off
  Scalar speed_unit_rad_s;                ///< one unit of rotor speed in rad/s (rpm: 2 pi / 60)
  /// With measured speeds: time constant of the blend of measured and modelled speeds [s]
  /// (docs/theory.md §11.10): the model below 1 / (2 pi T), so the increment keeps its
  /// integral action when a motor falls short of its command.
  Scalar speed_deficit_time_s;
  /// With measured speeds: control steps between a rotor's speed and the reply that carries
  /// it (bidirectional DShot: 1), 0-4 (docs/theory.md §11.10, "Telemetry as it arrives").
  int telemetry_delay_steps = 0;
  /// With measured speeds: identify the delay from the replies, starting from
  /// telemetry_delay_steps, within [0, 4] (docs/theory.md §11.23).
  bool identify_telemetry_delay = true;

  /// bandwidth, damping, speed unit finite and > 0; filter cut-off in [0.01, 1e4] Hz, its
  /// damping in [0.1, 10]; motor time constant in [1e-4, 10] s; J_r in [0, 1] kg m^2;
  /// speed_deficit_time_s in [1e-3, 100] s; telemetry_delay_steps in [0, 4].
  [[nodiscard]] constexpr IndiGainsField validate() const noexcept {
    using detail::flag_unless;
    const auto positive = [](Scalar x) { return detail::is_positive(x); };
    IndiGainsField e = IndiGainsField::none;
    e |= flag_unless(detail::all_of(bandwidth_rad_s, positive), IndiGainsField::bandwidth_rad_s);
    e |= flag_unless(detail::all_of(damping, positive), IndiGainsField::damping);
    e |= flag_unless(detail::in_range(filter_cutoff_hz, Scalar(1e-2), Scalar(1e4)), IndiGainsField::filter_cutoff_hz);
    e |= flag_unless(detail::in_range(filter_damping, Scalar(0.1), Scalar(10)), IndiGainsField::filter_damping);
    e |= flag_unless(detail::in_range(motor_time_constant_s, Scalar(1e-4), Scalar(10)),
                     IndiGainsField::motor_time_constant_s);
    e |= flag_unless(detail::in_range(rotor_inertia_kgm2, Scalar(0), Scalar(1)), IndiGainsField::rotor_inertia_kgm2);
    e |= flag_unless(detail::is_positive(speed_unit_rad_s), IndiGainsField::speed_unit_rad_s);
    e |= flag_unless(detail::in_range(speed_deficit_time_s, Scalar(1e-3), Scalar(100)),
                     IndiGainsField::speed_deficit_time_s);
    e |= flag_unless(telemetry_delay_steps >= 0 && telemetry_delay_steps <= 4, IndiGainsField::telemetry_delay_steps);
    return e;
  }
};

/// Effectiveness adaptation of adaptive INDI (indi.hpp): normalised least-mean-squares on
/// the filtered increments, theta as in AdaptiveFtc (rho_s* = (1 - theta_rho_s) rho).
/// A rate of 0 turns that estimate off.
/// Fields of IndiAdaptation, for IndiAdaptation::validate().
enum class IndiAdaptationField : std::uint8_t {
  none = 0,
  rate_rho = 1u << 0,
  rate_kappa = 1u << 1,
  min_excitation_omega_sq = 1u << 2,
  theta_max = 1u << 3,
};
namespace detail {
template <>
struct is_field_set<IndiAdaptationField> : std::true_type {};
}  // namespace detail

template <typename Scalar>
struct IndiAdaptation {
  Scalar rate_rho;             ///< NLMS step of theta_rho per sample, in [0, 1)
  Scalar rate_kappa;           ///< NLMS step of theta_kappa per sample, in [0, 1)
  Scalar min_excitation_omega_sq;  ///< squared-speed increment below which an update is scaled down
  Scalar theta_max;            ///< upper bound of theta, in [0, 1)

  /// rates in [0, 1), excitation floor finite and > 0, theta_max in [0, 1).
  [[nodiscard]] constexpr IndiAdaptationField validate() const noexcept {
    using detail::flag_unless;
    const auto unit_step = [](Scalar x) { return x >= Scalar(0) && x < Scalar(1); };  // false for NaN
    IndiAdaptationField e = IndiAdaptationField::none;
    e |= flag_unless(unit_step(rate_rho), IndiAdaptationField::rate_rho);
    e |= flag_unless(unit_step(rate_kappa), IndiAdaptationField::rate_kappa);
    e |= flag_unless(detail::is_positive(min_excitation_omega_sq), IndiAdaptationField::min_excitation_omega_sq);
    e |= flag_unless(unit_step(theta_max), IndiAdaptationField::theta_max);
    return e;
  }
};

}  // namespace quadftc
