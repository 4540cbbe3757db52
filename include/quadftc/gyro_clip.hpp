#pragma once
/// @file gyro_clip.hpp
/// @brief A clipped gyro: which axes read at their range, and the rotation the clipped
/// reading missed, rebuilt from the modelled angular acceleration once the axis reads in
/// range again.
///
/// A MEMS gyro saturates at its full-scale range (MPU-9250: +-250 to +-2000 deg/s). While an
/// axis is clipped the true rate is larger than the reading, and a filter integrating the
/// reading falls behind by Delta = int (omega - omega_read) dt. After a tumble this is any
/// angle (docs/reliability.md: a 60 rad/s roll kick on the paper's testbed loses 3.1 rad in
/// 0.24 s), and the accelerometer cannot give it back while the rotors thrust: at the centre
/// of mass it measures thrust and drag, not gravity.
///
/// The missed rate is rebuilt backwards from the step at which the axis reads in range
/// again. There the true rate equals the reading g1, which has just crossed the range, so
/// over the clipped interval [t0, t1] omega(t) = g1 - int_t^t1 alpha ds, where
/// alpha = J^-1 (tau - omega x J omega) is the angular acceleration of the applied torque,
/// and the rotation the filter missed is
///
///     Delta = int_t0^t1 (omega - omega_read) dt
///           = g1 (t1 - t0) - int_t0^t1 omega_read dt - int_t0^t1 alpha(s) (s - t0) ds,
///
/// one running sum per axis (the reading, clipped near the range, enters because it is not
/// exactly g1: the offset calibration and the 98 % threshold below put them apart). For a
/// rotation about one body axis under a known torque held over each sample period, the sum
/// is the exact integral (accumulate()). With several axes clipped at once (the rotation is applied axis by axis), with the
/// gyroscopic term evaluated at the clipped rate, or with an error in the torque model
/// (rotor lag, an unknown fault), it is an approximation.
///
/// An axis counts as clipped at or beyond clip_fraction() (98 %) of the range, so a reading
/// a few counts below full scale, or one with the offset calibration subtracted, is caught.

#include <cmath>
#include <cstdint>
#include <limits>

#include "quadftc/types.hpp"

namespace quadftc {

/// Fraction of the range at which an axis counts as clipped.
template <typename Scalar>
[[nodiscard]] constexpr Scalar clip_fraction() noexcept {
  return Scalar(0.98);
}

/// True when range_rad_s names a usable range: finite and > 0. Anything else means
/// "range unknown": nothing is ever reported clipped.
template <typename Scalar>
[[nodiscard]] inline bool gyro_range_valid(Scalar range_rad_s) noexcept {
  return range_rad_s > Scalar(0) && range_rad_s <= std::numeric_limits<Scalar>::max();
}

/// Axes of `gyro` at or beyond 98 % of the range (bit i: axis i). An unusable range gives 0;
/// a non-finite component counts as not clipped (the filter rejects it as gyro_rejected).
template <typename Scalar>
[[nodiscard]] inline std::uint8_t clipped_axes(const Vec3<Scalar>& gyro, Scalar range_rad_s) noexcept {
  if (!gyro_range_valid(range_rad_s)) return 0u;
  const Scalar limit = clip_fraction<Scalar>() * range_rad_s;
  std::uint8_t mask = 0u;
  for (int i = 0; i < 3; ++i) {
    const Scalar a = std::abs(gyro(i));
    if (a >= limit && a <= std::numeric_limits<Scalar>::max()) mask = static_cast<std::uint8_t>(mask | (1u << i));
  }
  return mask;
}

/// alpha = J^-1 (tau - omega x J omega) for a diagonal J given by its inverse [1/(kg m^2)],
/// torque [N m] and rate [rad/s] in the body frame. A zero entry of inv_inertia gives 0
/// on that axis.
template <typename Scalar>
[[nodiscard]] inline Vec3<Scalar> angular_acceleration(const Vec3<Scalar>& inv_inertia, const Vec3<Scalar>& torque,
                                                       const Vec3<Scalar>& omega) noexcept {
  Vec3<Scalar> j_omega;
  for (int i = 0; i < 3; ++i) {
    j_omega(i) = inv_inertia(i) > Scalar(0) ? omega(i) / inv_inertia(i) : Scalar(0);
  }
  return inv_inertia.cwiseProduct(torque - omega.cross(j_omega));
}

/// Per-axis record of the rotation a clipped gyro missed. Fixed-size (two vectors, the
/// range, its 98 % limit and a mask), no heap. Use, once per sample of period dt:
///
///     const Vec3 missed = clip.take_missed_rotation(gyro);   // before the filter step
///     (void)filter.rotate_body(missed);                       // zero unless an axis came back
///     ... filter update, law, allocation ...
///     clip.accumulate(gyro, angular_acceleration(...), dt);   // torque applied this step
///
/// Invariant: every returned rotation is finite and at most kMaxMissedRad per axis.
template <typename Scalar>
class GyroClipCompensator {
 public:
  /// Largest rotation returned per axis [rad] (about 16 turns; beyond a turn or two the
  /// estimate is a guess anyway).
  static constexpr Scalar kMaxMissedRad = Scalar(100);
  /// Longest clipped interval accounted [s]; after it the sums stop (a gyro stuck at full
  /// scale, or a spin the rotors cannot stop), which keeps them finite and their float
  /// rounding below 0.01 rad.
  static constexpr Scalar kMaxClippedS = Scalar(10);

  /// @param range_rad_s full-scale range of the gyro. 0 (default), negative or non-finite:
  /// range unknown, the compensator never reports a clipped axis and returns zero.
  explicit GyroClipCompensator(Scalar range_rad_s = Scalar(0)) noexcept
      : range_(gyro_range_valid(range_rad_s) ? range_rad_s : Scalar(0)), limit_(clip_fraction<Scalar>() * range_) {}

  /// True when take_missed_rotation() has work for this sample: an axis reads clipped, or a
  /// clipped interval is in progress. False when the range is unknown. The cheap test a
  /// 1 kHz loop makes before the rest (three comparisons in the common case).
  [[nodiscard]] bool engaged(const Vec3<Scalar>& gyro) const noexcept {
    return clipped_ != 0u || (limit_ > Scalar(0) && (std::abs(gyro.x()) >= limit_ || std::abs(gyro.y()) >= limit_ ||
                                                     std::abs(gyro.z()) >= limit_));
  }

  /// Call at the start of a step with the sample about to be integrated. Axes that were
  /// clipped and now read in range return the rotation the filter missed on them (body
  /// frame, rad; rotate the estimate by it before integrating this sample) and are re-armed;
  /// the other components are 0. Axes reading clipped enter (or stay in) the clipped state.
  /// A non-finite component leaves its axis' state as it was.
  [[nodiscard]] Vec3<Scalar> take_missed_rotation(const Vec3<Scalar>& gyro) noexcept {
    Vec3<Scalar> out = Vec3<Scalar>::Zero();
    if (range_ <= Scalar(0)) return out;
    const std::uint8_t now = clipped_axes(gyro, range_);
    for (int i = 0; i < 3; ++i) {
      const std::uint8_t bit = static_cast<std::uint8_t>(1u << i);
      if ((now & bit) != 0u) {
        clipped_ = static_cast<std::uint8_t>(clipped_ | bit);
      } else if ((clipped_ & bit) != 0u && std::isfinite(gyro(i))) {
        out(i) = clamp(missed_(i) + gyro(i) * elapsed_(i), -kMaxMissedRad, kMaxMissedRad);
        missed_(i) = Scalar(0);
        elapsed_(i) = Scalar(0);
        clipped_ = static_cast<std::uint8_t>(clipped_ & ~bit);
      }
    }
    return out;
  }

  /// Call after the step's torque is known, with the same gyro sample: on the clipped axes,
  /// add this step's share -(omega_read + alpha (t_mid - t0)) dt of the missed rotation,
  /// t_mid the middle of the step (the torque is held over it, so omega is linear in time
  /// within the step and the midpoint weight makes the sum the exact integral).
  /// angular_accel is J^-1 (tau - omega x J omega) of the torque applied over this step
  /// (angular_acceleration()). A step whose share is not finite (NaN sample, non-finite
  /// alpha) is skipped, as is a bad dt (<= 0, non-finite) and anything after kMaxClippedS.
  void accumulate(const Vec3<Scalar>& gyro, const Vec3<Scalar>& angular_accel, Scalar dt_s) noexcept {
    if (clipped_ == 0u || !(dt_s > Scalar(0) && dt_s <= std::numeric_limits<Scalar>::max())) return;
    for (int i = 0; i < 3; ++i) {
      if ((clipped_ & (1u << i)) == 0u || !(elapsed_(i) < kMaxClippedS)) continue;
      const Scalar read = clamp(gyro(i), -range_, range_);
      const Scalar share = -(read + angular_accel(i) * (elapsed_(i) + Scalar(0.5) * dt_s)) * dt_s;
      if (!std::isfinite(share) || !std::isfinite(gyro(i))) continue;
      missed_(i) = missed_(i) + share;
      elapsed_(i) = elapsed_(i) + dt_s;
    }
  }

  /// Forget any clipped interval in progress.
  void reset() noexcept {
    missed_.setZero();
    elapsed_.setZero();
    clipped_ = 0u;
  }

  /// Axes currently in the clipped state (bit i: axis i).
  [[nodiscard]] std::uint8_t clipped() const noexcept { return clipped_; }
  /// The range in use; 0 when unknown (disabled).
  [[nodiscard]] Scalar range_rad_s() const noexcept { return range_; }

 private:
  Vec3<Scalar> missed_ = Vec3<Scalar>::Zero();
  Vec3<Scalar> elapsed_ = Vec3<Scalar>::Zero();
  Scalar range_;
  Scalar limit_;  // 98 % of the range; 0 when disabled
  std::uint8_t clipped_ = 0u;
};

}  // namespace quadftc
