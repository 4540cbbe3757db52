#pragma once
/// @file status.hpp
/// @brief The one status word every quadftc step reports bad data and degraded modes with.
///
/// Error tiers (docs/design.md §11): shapes and the Controller concept are checked with
/// static_assert, programming errors with QUADFTC_ASSERT (detail/assert.hpp), bad
/// configuration by each parameter aggregate's validate() (which names the fields), and
/// bad data in flight in-band: the step degrades safely, keeps a defined and finite
/// output, and raises one or more of these bits. A step returns the OR of the bits it
/// raised; Status::ok (0) means nothing unusual happened. The bits are disjoint across
/// modules, so AttitudeLoop can OR every stage into one word.
///
/// The word holds only in-flight degradation bits, plus one configuration bit,
/// bad_params: an object built from configuration its validate() rejects refuses to run
/// (safe outputs: zero wrench, rotors at their minimum) and raises bad_params from
/// status() and on every step. Which field was wrong is validate()'s answer, not the
/// status word's.

#include <cstdint>

namespace quadftc {

enum class Status : std::uint32_t {
  ok = 0,
  // Attitude filter (madgwick.hpp)
  accel_rejected = 1u << 0,  ///< accelerometer zero, tiny or non-finite: its correction skipped
  mag_rejected = 1u << 1,    ///< magnetometer zero, tiny, non-finite or parallel to gravity
  gyro_rejected = 1u << 2,   ///< non-finite gyro sample: the filter state was held
  gyro_saturated = 1u << 18,  ///< a gyro axis at (>= 98 % of) its range: reading clipped (gyro_clip.hpp, AttitudeLoop)
  bad_dt = 1u << 3,          ///< dt <= 0, non-finite, or above the step's stated maximum
  // Control laws (backstepping.hpp, adaptive_ftc.hpp, pid.hpp)
  bad_state = 1u << 4,     ///< non-finite or non-unit state: normalised or replaced by a safe value
  bad_setpoint = 1u << 5,  ///< non-finite or non-unit setpoint: normalised or replaced
  tilt_limited = 1u << 6,  ///< R33 bounded away from 0 in U = m g / R33 (docs/design.md §7.4)
  // Configuration (every stage)
  bad_params = 1u << 7,  ///< configuration rejected by validate(): the object refuses to run
  // Allocation (allocation.hpp)
  allocation_singular = 1u << 8,  ///< effectiveness singular or ill-conditioned: guarded solve
  rotor_saturated = 1u << 9,      ///< at least one rotor clipped to its speed limits
  yaw_reduced = 1u << 10,         ///< yaw torque demand not fully allocated
  thrust_reduced = 1u << 11,      ///< collective thrust demand not fully allocated
  roll_pitch_reduced = 1u << 12,  ///< roll/pitch torque demand not fully allocated
  bad_demand = 1u << 13,          ///< non-finite wrench demand: replaced by hover/zero torque
  // Adaptation (adaptive_ftc.hpp, projection.hpp)
  adaptation_frozen = 1u << 14,  ///< at least one estimate was not updated this step
  estimate_on_bound = 1u << 15,  ///< an estimate sits on a bound of its set (AdaptiveFtc: on theta_max)
  // Rotor output (rotor_output.hpp)
  output_clamped = 1u << 16,  ///< a speed or pulse width was clamped to its configured range
  bad_command = 1u << 17,     ///< a non-finite or negative squared speed was replaced by the minimum
  // Fault estimator (fault_estimator.hpp)
  estimator_held = 1u << 24,  ///< non-finite gyro, specific force or command: estimator state held
  /// ESC telemetry: a rotor's reply missing (negative or non-finite speed): the rotor model stood in
  telemetry_missing = 1u << 25,
};

constexpr Status operator|(Status a, Status b) noexcept {
  return static_cast<Status>(static_cast<std::uint32_t>(a) | static_cast<std::uint32_t>(b));
}
constexpr Status operator&(Status a, Status b) noexcept {
  return static_cast<Status>(static_cast<std::uint32_t>(a) & static_cast<std::uint32_t>(b));
}
constexpr Status& operator|=(Status& a, Status b) noexcept { return a = a | b; }

/// True when any bit of `bits` is set in `s`.
[[nodiscard]] constexpr bool has(Status s, Status bits) noexcept {
  return (static_cast<std::uint32_t>(s) & static_cast<std::uint32_t>(bits)) != 0u;
}
/// True when no bit is set.
[[nodiscard]] constexpr bool is_ok(Status s) noexcept { return s == Status::ok; }
/// The raw bits, for logging.
[[nodiscard]] constexpr std::uint32_t bits(Status s) noexcept { return static_cast<std::uint32_t>(s); }

}  // namespace quadftc
