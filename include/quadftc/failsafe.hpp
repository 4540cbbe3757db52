#pragma once
/// @file failsafe.hpp
/// @brief IMU sanity checks and the hold / land / disarm policy that acts on them.
///
/// The attitude loop trusts its IMU sample. This monitor looks at what the bus delivered
/// before the loop sees it and decides what the output stage does (docs/integration.md,
/// "Failsafe"):
/// - a failed transfer (SPI timeout), a dead bus (every word 0xFFFF: MISO floating high,
///   or every word 0x0000: MISO held low or the chip unpowered), a stuck sensor (identical
///   raw words for stuck_samples consecutive samples; sensor noise makes that impossible
///   for a live MEMS part), an out-of-range or non-finite temperature, a missed data-ready
///   deadline: each is a bad sample;
/// - a failed periodic identity check (WHO_AM_I) escalates at once;
/// - consecutive bad samples: up to hold_max_samples -> FailsafeAction::hold (skip the
///   step, keep the last good output), more -> the configured escalation (land or disarm),
///   more than disarm_after_samples -> disarm. Escalation latches until recover_samples
///   consecutive good samples; the arming state machine (arming.hpp) latches its own
///   landing and disarm, so recovery never restarts motors by itself.
///
/// Bad configuration is rejected, not replaced: validate() names the first bad field, and a
/// monitor built from a bad configuration answers FailsafeAction::disarm to everything and
/// reports Status::bad_params. Eigen-free, no heap, noexcept.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "quadftc/status.hpp"

namespace quadftc {

/// What the output stage must do, in increasing severity.
enum class FailsafeAction : std::uint8_t {
  none,    ///< fly normally
  hold,    ///< skip this step: keep the last good ESC commands
  land,    ///< ramp the collective down from the last good commands, then disarm
  disarm,  ///< every ESC to its zero now
};

/// Fault bits of one IMU sample (or deadline), OR-ed.
enum class ImuFault : std::uint16_t {
  none = 0,
  transfer = 1u << 0,           ///< the bus transfer did not complete in time
  dead_bus = 1u << 1,           ///< every word 0xFFFF or every word 0x0000
  stuck = 1u << 2,              ///< identical words for stuck_samples samples
  out_of_range = 1u << 3,       ///< temperature outside [temperature_min_c, temperature_max_c]
  non_finite = 1u << 4,         ///< a converted value (temperature) is NaN or infinite
  data_ready_timeout = 1u << 5, ///< no data-ready within the deadline
  identity = 1u << 6,           ///< the periodic WHO_AM_I check read the wrong value
};

constexpr ImuFault operator|(ImuFault a, ImuFault b) noexcept {
  return static_cast<ImuFault>(static_cast<std::uint16_t>(static_cast<unsigned>(a) | static_cast<unsigned>(b)));
}
constexpr ImuFault& operator|=(ImuFault& a, ImuFault b) noexcept { return a = a | b; }
[[nodiscard]] constexpr bool has(ImuFault f, ImuFault bits) noexcept {
  return (static_cast<unsigned>(f) & static_cast<unsigned>(bits)) != 0u;
}

/// The failsafe policy. Sample counts are in IMU samples (1 ms each at the 1 kHz loop).
template <typename Scalar>
struct FailsafeConfig {
  std::uint16_t hold_max_samples = 3u;        ///< bad samples in a row answered with hold
  FailsafeAction escalation = FailsafeAction::land;  ///< after the hold: land or disarm
  /// Bad samples in a row after which: disarm. Longer than the arming machine's land_s
  /// (3 s at 1 kHz by default), so that a landing the escalation started can finish.
  std::uint16_t disarm_after_samples = 4000u;
  std::uint16_t stuck_samples = 50u;          ///< identical samples in a row that count as stuck (>= 2)
  std::uint16_t recover_samples = 1000u;      ///< good samples in a row that clear a latched escalation
  Scalar temperature_min_c = Scalar(-40);     ///< plausible die temperature range
  Scalar temperature_max_c = Scalar(105);
};

/// First bad field of a FailsafeConfig, or none.
enum class FailsafeConfigError : std::uint8_t {
  none,
  escalation,            ///< escalation is neither land nor disarm
  disarm_after_samples,  ///< not above hold_max_samples
  stuck_samples,         ///< below 2
  recover_samples,       ///< zero
  temperature_range,     ///< non-finite or min >= max
};

template <typename Scalar>
[[nodiscard]] constexpr FailsafeConfigError validate(const FailsafeConfig<Scalar>& c) noexcept {
  if (c.escalation != FailsafeAction::land && c.escalation != FailsafeAction::disarm) {
    return FailsafeConfigError::escalation;
  }
  if (!(c.disarm_after_samples > c.hold_max_samples)) return FailsafeConfigError::disarm_after_samples;
  if (c.stuck_samples < 2u) return FailsafeConfigError::stuck_samples;
  if (c.recover_samples == 0u) return FailsafeConfigError::recover_samples;
  // Written so that NaN fails the comparison.
  if (!(c.temperature_min_c < c.temperature_max_c) || !(c.temperature_min_c > -Scalar(1e6)) ||
      !(c.temperature_max_c < Scalar(1e6))) {
    return FailsafeConfigError::temperature_range;
  }
  return FailsafeConfigError::none;
}

/// The verdict on one sample or deadline.
struct FailsafeVerdict {
  FailsafeAction action = FailsafeAction::none;
  ImuFault faults = ImuFault::none;  ///< of this sample (or deadline) only
  std::uint16_t bad_in_row = 0u;     ///< consecutive bad samples, this one included
};

/// The monitor of one IMU delivering `Words` raw 16-bit words per sample (MPU-9250: 7 =
/// accel x y z, temperature, gyro x y z).
template <typename Scalar, std::size_t Words = 7>
class ImuFailsafe {
 public:
  using RawWords = std::array<std::uint16_t, Words>;

  explicit ImuFailsafe(const FailsafeConfig<Scalar>& config = {}) noexcept
      : config_(config), error_(validate(config)) {}

  [[nodiscard]] FailsafeConfigError config_error() const noexcept { return error_; }
  /// Status::bad_params when the configuration was rejected.
  [[nodiscard]] Status status() const noexcept {
    return error_ == FailsafeConfigError::none ? Status::ok : Status::bad_params;
  }
  [[nodiscard]] const FailsafeConfig<Scalar>& config() const noexcept { return config_; }

  /// One delivered sample: its raw words, its temperature converted by the driver, and
  /// whether the transfer completed.
  [[nodiscard]] FailsafeVerdict sample(const RawWords& words, Scalar temperature_c, bool transfer_ok) noexcept {
    ImuFault f = ImuFault::none;
    if (!transfer_ok) f |= ImuFault::transfer;
    bool all_ones = true, all_zeros = true, same = have_previous_;
    for (std::size_t i = 0; i < Words; ++i) {
      all_ones = all_ones && words[i] == 0xFFFFu;
      all_zeros = all_zeros && words[i] == 0x0000u;
      same = same && words[i] == previous_[i];
    }
    if (all_ones || all_zeros) f |= ImuFault::dead_bus;
    identical_in_row_ = same ? saturating_increment(identical_in_row_) : std::uint16_t{1};
    if (identical_in_row_ >= config_.stuck_samples) f |= ImuFault::stuck;
    previous_ = words;
    have_previous_ = true;
    if (!std::isfinite(temperature_c)) {
      f |= ImuFault::non_finite;
    } else if (!(temperature_c >= config_.temperature_min_c && temperature_c <= config_.temperature_max_c)) {
      f |= ImuFault::out_of_range;
    }
    return account(f);
  }

  /// The data-ready deadline passed without a sample (call once per missed deadline).
  [[nodiscard]] FailsafeVerdict missed_deadline() noexcept { return account(ImuFault::data_ready_timeout); }

  /// Result of the periodic identity check; a wrong answer escalates without a hold.
  [[nodiscard]] FailsafeVerdict identity_check(bool ok) noexcept {
    if (ok) return FailsafeVerdict{current(), ImuFault::none, bad_in_row_};
    bad_in_row_ = saturating_increment(bad_in_row_);
    good_in_row_ = 0u;
    latch(config_.escalation);
    return FailsafeVerdict{current(), ImuFault::identity, bad_in_row_};
  }

  /// The action now, without a new sample.
  [[nodiscard]] FailsafeAction current() const noexcept {
    if (error_ != FailsafeConfigError::none) return FailsafeAction::disarm;
    if (latched_ != FailsafeAction::none) return latched_;
    return bad_in_row_ > 0u ? FailsafeAction::hold : FailsafeAction::none;
  }

 private:
  static std::uint16_t saturating_increment(std::uint16_t n) noexcept {
    return n == 0xFFFFu ? n : static_cast<std::uint16_t>(n + 1u);
  }

  void latch(FailsafeAction a) noexcept {
    if (static_cast<unsigned>(a) > static_cast<unsigned>(latched_)) latched_ = a;
  }

  FailsafeVerdict account(ImuFault f) noexcept {
    if (f == ImuFault::none) {
      bad_in_row_ = 0u;
      good_in_row_ = saturating_increment(good_in_row_);
      if (good_in_row_ >= config_.recover_samples) latched_ = FailsafeAction::none;
    } else {
      bad_in_row_ = saturating_increment(bad_in_row_);
      good_in_row_ = 0u;
      if (bad_in_row_ > config_.disarm_after_samples) {
        latch(FailsafeAction::disarm);
      } else if (bad_in_row_ > config_.hold_max_samples) {
        latch(config_.escalation);
      }
    }
    return FailsafeVerdict{current(), f, bad_in_row_};
  }

  FailsafeConfig<Scalar> config_;
  FailsafeConfigError error_;
  RawWords previous_{};
  bool have_previous_ = false;
  std::uint16_t identical_in_row_ = 0u;
  std::uint16_t bad_in_row_ = 0u;
  std::uint16_t good_in_row_ = 0u;
  FailsafeAction latched_ = FailsafeAction::none;
};

}  // namespace quadftc
