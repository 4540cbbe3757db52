#pragma once
/// @file sim/metrics.hpp
/// @brief Run metrics of a closed-loop simulation, accumulated online (no stored series).
///
/// Conventions: tilt = angle between body z and the vertical (quadftc::tilt_angle), apart
/// from yaw; yaw drift = true ZYX yaw minus the initial true yaw, wrapped to (-180, 180]
/// deg. The reference time t_ref is the fault time t_af, or 0 when the run has no fault.
/// - peak tilt: max over samples with t >= t_ref;
/// - rms tilt: over samples with t_ref + rms_delay_s <= t <= t_ref + rms_delay_s + rms_window_s
///   (delay 2 s and an unbounded window by default);
/// - recovery time: from t_ref until the tilt stays within recovery_band_deg (2 deg):
///   t(first sample after the last one outside the band) - t_ref; 0 when the tilt never
///   left the band after t_ref; "never" (recovered() false) when the last sample is
///   outside the band;
/// - saturated fraction: share of all control steps with at least one rotor at a limit;
/// - diverged: tilt > divergence_tilt_deg (60 deg) or a non-finite state at any sample.
/// Sums use compensated (Kahan) summation so float runs keep their accuracy.

#include <cmath>
#include <cstdint>
#include <limits>

#include "quadftc/quaternion.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// Thresholds of the metrics (docs/reproduction.md, Metrics, by default).
template <typename Scalar>
struct MetricsParams {
  Scalar rms_delay_s = Scalar(2);
  Scalar rms_window_s = std::numeric_limits<Scalar>::infinity();
  Scalar recovery_band_deg = Scalar(2);
  Scalar divergence_tilt_deg = Scalar(60);
};

/// Compensated running sum.
template <typename Scalar>
struct KahanSum {
  Scalar sum = Scalar(0);
  Scalar carry = Scalar(0);
  void add(Scalar x) noexcept {
    const Scalar y = x - carry;
    const Scalar t = sum + y;
    carry = (t - sum) - y;
    sum = t;
  }
};

/// Accumulates the metrics one control step at a time.
template <typename Scalar>
class MetricsAccumulator {
 public:
  /// @param fault_time_s t_af; infinity (or NaN) for a run without fault (t_ref = 0).
  explicit MetricsAccumulator(Scalar fault_time_s, const MetricsParams<Scalar>& params = {}) noexcept
      : params_(params), fault_time_s_(fault_time_s) {
    reference_s_ = std::isfinite(fault_time_s) ? fault_time_s : Scalar(0);
  }

  /// Record the true attitude at time t_s, whether any rotor was saturated this step, and
  /// whether the whole plant state was finite.
  void add(Scalar t_s, const Quat<Scalar>& attitude, bool saturated, bool state_finite) noexcept {
    ++steps_;
    if (saturated) ++saturated_steps_;
    const bool finite = state_finite && all_finite(attitude);
    if (!finite) {
      diverged_ = true;
      outside_at_end_ = true;
      return;
    }
    const Scalar r2d = Constants<Scalar>::rad_to_deg();
    const Scalar tilt_deg = tilt_angle<Scalar>(attitude) * r2d;
    const Scalar yaw_deg = to_euler_zyx<Scalar>(attitude)(2) * r2d;
    if (!has_initial_yaw_) {
      initial_yaw_deg_ = yaw_deg;
      has_initial_yaw_ = true;
    }
    const Scalar drift = std::abs(wrap_pi<Scalar>((yaw_deg - initial_yaw_deg_) / r2d) * r2d);
    if (drift > max_yaw_drift_deg_) max_yaw_drift_deg_ = drift;
    if (tilt_deg > params_.divergence_tilt_deg) diverged_ = true;
    if (t_s >= reference_s_) {
      if (tilt_deg > peak_tilt_deg_) peak_tilt_deg_ = tilt_deg;
      if (pending_recovery_) {
        recovered_at_s_ = t_s;
        pending_recovery_ = false;
      }
      if (tilt_deg > params_.recovery_band_deg) {
        ever_outside_ = true;
        pending_recovery_ = true;
        outside_at_end_ = true;
      } else {
        outside_at_end_ = false;
      }
    }
    if (t_s >= reference_s_ + params_.rms_delay_s && t_s <= reference_s_ + params_.rms_delay_s + params_.rms_window_s) {
      sum_sq_tilt_.add(tilt_deg * tilt_deg);
      ++rms_samples_;
    }
  }

  [[nodiscard]] Scalar fault_time_s() const noexcept { return fault_time_s_; }
  [[nodiscard]] bool has_fault() const noexcept { return std::isfinite(fault_time_s_); }
  [[nodiscard]] Scalar peak_tilt_deg() const noexcept { return peak_tilt_deg_; }
  /// NaN when no sample fell in the rms window.
  [[nodiscard]] Scalar rms_tilt_deg() const noexcept {
    if (rms_samples_ == 0u) return std::numeric_limits<Scalar>::quiet_NaN();
    return std::sqrt(sum_sq_tilt_.sum / static_cast<Scalar>(rms_samples_));
  }
  [[nodiscard]] Scalar max_abs_yaw_drift_deg() const noexcept { return max_yaw_drift_deg_; }
  [[nodiscard]] bool recovered() const noexcept { return !outside_at_end_ && !diverged_; }
  /// Valid when recovered().
  [[nodiscard]] Scalar recovery_time_s() const noexcept {
    return ever_outside_ ? recovered_at_s_ - reference_s_ : Scalar(0);
  }
  [[nodiscard]] Scalar saturated_fraction() const noexcept {
    return steps_ == 0u ? Scalar(0) : static_cast<Scalar>(saturated_steps_) / static_cast<Scalar>(steps_);
  }
  [[nodiscard]] bool diverged() const noexcept { return diverged_; }
  [[nodiscard]] std::uint32_t steps() const noexcept { return steps_; }

 private:
  MetricsParams<Scalar> params_;
  Scalar fault_time_s_;
  Scalar reference_s_ = Scalar(0);
  Scalar peak_tilt_deg_ = Scalar(0);
  Scalar max_yaw_drift_deg_ = Scalar(0);
  Scalar initial_yaw_deg_ = Scalar(0);
  Scalar recovered_at_s_ = Scalar(0);
  KahanSum<Scalar> sum_sq_tilt_{};
  std::uint32_t rms_samples_ = 0u;
  std::uint32_t steps_ = 0u;
  std::uint32_t saturated_steps_ = 0u;
  bool has_initial_yaw_ = false;
  bool ever_outside_ = false;
  bool pending_recovery_ = false;
  bool outside_at_end_ = false;
  bool diverged_ = false;
};

/// Altitude lost after the reference time t_ref (the fault time, or 0 without a fault):
/// max(0, max over t >= t_ref of p_z(t) - p_z(t_ref)) with p_z NED (down positive), p_z(t_ref)
/// the first sample at or after t_ref. Recorded in every mode: in the attitude mode the laws
/// hold attitude with the model's hover thrust, and a lost rotor shows up only here.
template <typename Scalar>
class AltitudeLossAccumulator {
 public:
  explicit AltitudeLossAccumulator(Scalar fault_time_s) noexcept
      : reference_s_(std::isfinite(fault_time_s) ? fault_time_s : Scalar(0)) {}

  void add(Scalar t_s, Scalar position_z_m) noexcept {
    if (!(t_s >= reference_s_) || !std::isfinite(position_z_m)) return;
    if (!has_reference_) {
      reference_z_m_ = position_z_m;
      has_reference_ = true;
    }
    const Scalar drop = position_z_m - reference_z_m_;
    if (drop > loss_m_) loss_m_ = drop;
  }
  [[nodiscard]] Scalar altitude_loss_m() const noexcept { return loss_m_; }

 private:
  Scalar reference_s_;
  Scalar reference_z_m_ = Scalar(0);
  Scalar loss_m_ = Scalar(0);
  bool has_reference_ = false;
};

}  // namespace quadftc::sim
