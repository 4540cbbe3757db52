#pragma once
/// @file detail/speed_blend.hpp
/// @brief Complementary blend of measured and modelled squared rotor speeds (docs/theory.md
/// §11.10), shared by FaultEstimator and IndiAttitude.
///
/// W = W_meas + d with d the first-order low-pass (gain 1 - exp(-dt / T)) of
/// W_model - W_meas: above 1 / (2 pi T) the measured speeds (no lag model), below it the
/// model driven by the command. A motor that falls short of its command (ESC or motor speed
/// loss) then stays visible as a loss of the command's effectiveness, which is what the
/// allocation divides by. The model's own lag errors below 1 / (2 pi T) would pass too, so
/// the same telemetry also identifies the motors' lag (identify_lag()): one factor on the
/// model's time constants, from how fast the measured speeds move toward the command.

#include <cmath>

#include "quadftc/types.hpp"

namespace quadftc::detail {

template <typename Scalar>
struct SpeedBlend {
  /// Averaging time of the lag identification [s] and the range of its factor.
  static constexpr double kLagAverage_s = 2.0;
  static constexpr double kLagScaleMin = 0.125;
  static constexpr double kLagScaleMax = 8.0;

  Vec4<Scalar> deficit = Vec4<Scalar>::Zero();        ///< d: low-passed W_model - W_meas
  Vec4<Scalar> model_lowpass = Vec4<Scalar>::Zero();  ///< low-passed W_model (for ratio())
  Vec4<Scalar> previous_speed = Vec4<Scalar>::Zero();  ///< measured speeds of the last identify_lag()
  Scalar lag_q = Scalar(1);    ///< average of the samples' y / x (identify_lag())
  Scalar lag_scale = Scalar(1);  ///< identified / modelled motor time constants
  bool started = false;
  bool lag_started = false;

  void reset() noexcept {
    deficit.setZero();
    model_lowpass.setZero();
    previous_speed.setZero();
    lag_q = Scalar(1);
    lag_scale = Scalar(1);
    started = false;
    lag_started = false;
  }

  /// One sample of the lag identification (docs/theory.md §11.10). measured: the speeds now;
  /// held: the speeds commanded over the interval that just ended; gain_up / gain_down: the
  /// model's step gains 1 - exp(-h / tau) for this interval at its configured time constants;
  /// h: its length. Each rotor gives y = measured - previous and x = gain (sqrt(r) held -
  /// previous), r its speed ratio (the speed it can reach). A first-order motor has
  /// y / x = tau_model / tau to first order in h / tau. The samples' y / x, each inside
  /// [1 / kLagScaleMax, 1 / kLagScaleMin], are averaged with equal weight (a fault's onset,
  /// before r has followed, gives a few wild ones; an average of x y would let them rule),
  /// and lag_scale = 1 / average. A sample counts when the speed is at least 0.2 % away
  /// from its target; a model without lag (a gain of 1), or before its gains are known (0),
  /// identifies nothing.
  void identify_lag(const Vec4<Scalar>& measured, const Vec4<Scalar>& held, const Vec4<Scalar>& speed_ratio,
                    Scalar gain_up, Scalar gain_down, Scalar h) noexcept {
    if (lag_started && gain_up > Scalar(0) && gain_up < Scalar(1) && gain_down > Scalar(0) && gain_down < Scalar(1)) {
      const Scalar c = h < Scalar(kLagAverage_s) ? h / Scalar(kLagAverage_s) : Scalar(1);
      for (int s = 0; s < 4; ++s) {
        const Scalar e = std::sqrt(speed_ratio(s)) * held(s) - previous_speed(s);
        if (!(std::abs(e) > Scalar(1e-3) * previous_speed(s))) continue;
        const Scalar x = (e > Scalar(0) ? gain_up : gain_down) * e;
        const Scalar q = (measured(s) - previous_speed(s)) / x;
        const Scalar lo = Scalar(1 / kLagScaleMax);
        const Scalar hi = Scalar(1 / kLagScaleMin);
        lag_q += c * ((q < lo ? lo : (q > hi ? hi : q)) - lag_q);
      }
      lag_scale = Scalar(1) / lag_q;
    }
    previous_speed = measured;
    lag_started = true;
  }

  /// One sample; gain = 1 - exp(-dt / T). Returns W_meas + d, at least 0. The first sample
  /// after reset() starts the low-passes there with no deficit (returns W_meas).
  [[nodiscard]] Vec4<Scalar> blend(const Vec4<Scalar>& measured_w, const Vec4<Scalar>& model_w,
                                   Scalar gain) noexcept {
    if (!started) {
      deficit.setZero();
      model_lowpass = model_w;
      started = true;
      return measured_w.cwiseMax(Scalar(0));
    }
    deficit += gain * (model_w - measured_w - deficit);
    model_lowpass += gain * (model_w - model_lowpass);
    return (measured_w + deficit).cwiseMax(Scalar(0));
  }

  /// Low-passed measured over modelled squared speed, in [0, 2]; 1 where the modelled one is
  /// at or below floor_w (an idle rotor tells nothing).
  [[nodiscard]] Vec4<Scalar> ratio(Scalar floor_w) const noexcept {
    Vec4<Scalar> r = Vec4<Scalar>::Ones();
    for (int s = 0; s < 4; ++s) {
      const Scalar m = model_lowpass(s);
      if (m > floor_w) {
        const Scalar q = (m - deficit(s)) / m;
        r(s) = q < Scalar(0) ? Scalar(0) : (q > Scalar(2) ? Scalar(2) : q);
      }
    }
    return r;
  }
};

}  // namespace quadftc::detail
