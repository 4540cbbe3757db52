#pragma once
/// @file detail/speed_blend.hpp
/// @brief Complementary blend of measured and modelled squared rotor speeds (docs/theory.md
/// §11.10), shared by FaultEstimator and IndiAttitude.
///
/// W = W_meas + d with d the first-order low-pass (gain 1 - exp(-dt / T)) of
/// W_model - W_meas: above 1 / (2 pi T) the measured speeds (no lag model), below it the
/// model driven by the command. A motor that falls short of its command (ESC or motor speed
/// loss) then stays visible as a loss of the command's effectiveness, which is what the
/// allocation divides by. The model's own lag errors below 1 / (2 pi T) pass too: the
/// trade-off of T (docs/theory.md §11.10).

#include "quadftc/types.hpp"

namespace quadftc::detail {

template <typename Scalar>
struct SpeedBlend {
  Vec4<Scalar> deficit = Vec4<Scalar>::Zero();        ///< d: low-passed W_model - W_meas
  Vec4<Scalar> model_lowpass = Vec4<Scalar>::Zero();  ///< low-passed W_model (for ratio())
  bool started = false;

  void reset() noexcept {
    deficit.setZero();
    model_lowpass.setZero();
    started = false;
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
