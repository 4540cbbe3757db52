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

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "quadftc/types.hpp"

namespace quadftc::detail {

/// Largest measured speed taken as a sample (its square, 1e12, is INDI's range too).
constexpr double kMaxMeasuredSpeed = 1e6;

/// Bit s set when rotor s of a telemetry vector carries a sample: in [0, kMaxMeasuredSpeed].
/// A negative value (kNoRotorSpeed, esc_telemetry.hpp) or NaN marks a reply that did not
/// arrive; a larger value is no rotor's speed and is treated the same way.
template <typename Scalar>
[[nodiscard]] inline std::uint8_t sampled_rotors(const Vec4<Scalar>& speed) noexcept {
  std::uint8_t mask = 0u;
  for (int s = 0; s < 4; ++s) {
    if (speed(s) >= Scalar(0) && speed(s) <= Scalar(kMaxMeasuredSpeed)) {
      mask = static_cast<std::uint8_t>(mask | (1u << static_cast<unsigned>(s)));
    }
  }
  return mask;
}

/// The last N values of a Vec4 signal: push(x, d) stores x and returns the value pushed d
/// calls before it (x itself for d = 0; the first value while there are fewer than d).
template <typename Scalar, int N>
struct DelayLine {
  std::array<Vec4<Scalar>, static_cast<std::size_t>(N)> value;
  int head = 0;    ///< where the next value goes
  int filled = 0;  ///< values held, at most N

  // Zeroed: `value{}` runs Eigen's default constructor, which leaves the entries
  // uninitialised (and g++ 12 -O3 then rejects copying them under -Werror=uninitialized).
  DelayLine() noexcept {
    for (auto& v : value) v.setZero();
  }

  void clear() noexcept { head = filled = 0; }

  [[nodiscard]] Vec4<Scalar> push(const Vec4<Scalar>& x, int d) noexcept {
    Vec4<Scalar> out = x;
    if (d > 0 && filled > 0) {
      const int back = d < filled ? d : filled;  // the oldest while fewer than d are held
      out = value[static_cast<std::size_t>((head - back + N) % N)];
    }
    value[static_cast<std::size_t>(head)] = x;
    head = (head + 1) % N;
    filled = filled < N ? filled + 1 : N;
    return out;
  }
};

template <typename Scalar>
struct SpeedBlend {
  /// Longest telemetry delay the blend aligns [steps].
  static constexpr int kMaxDelaySteps = 4;
  /// Averaging time of the lag identification [s] and the range of its factor.
  static constexpr double kLagAverage_s = 1.0;
  static constexpr double kLagScaleMin = 0.125;
  static constexpr double kLagScaleMax = 8.0;
  /// Window of the lag identification's sums [s]; the variance of a window's q at which it
  /// gets its full weight; the averaging time of the residuals' variance [s].
  static constexpr double kLagWindow_s = 0.02;
  static constexpr double kLagWindowVar = 0.04;
  static constexpr double kLagNoise_s = 1.0;
  /// Largest change of a rotor's speed ratio over a window that still counts.
  static constexpr double kLagRatioChange = 0.002;
  /// A sample counts when its speed is this many of the telemetry's resolution steps (the
  /// smallest relative change seen) away from its target.
  static constexpr double kLagResolutionSteps = 4.0;
  /// Delay identification (identify_delay_step()): the candidates 0..kMaxDelaySteps, the
  /// averaging time of their correlations [s], and how many times the best onset must exceed
  /// every other candidate's before it is taken.
  static constexpr int kDelayCandidates = kMaxDelaySteps + 1;
  static constexpr double kDelayAverage_s = 1.0;
  static constexpr double kDelayMargin = 3.0;

  Vec4<Scalar> deficit = Vec4<Scalar>::Zero();        ///< d: low-passed W_model - W_meas
  Vec4<Scalar> model_lowpass = Vec4<Scalar>::Zero();  ///< low-passed W_model (for ratio())
  Vec4<Scalar> previous_speed = Vec4<Scalar>::Zero();  ///< measured speeds of the last identify_lag()
  std::uint8_t previous_sampled = 0u;  ///< rotors previous_speed holds a sample of
  std::uint8_t blended = 0u;           ///< rotors blend() has had a sample of since reset()
  /// Steps between a speed and its reply (set by the owner, 0 to kMaxDelaySteps): the model
  /// and the command are compared with the replies that many steps late.
  int delay_steps = 0;
  DelayLine<Scalar, kMaxDelaySteps> model_history;  ///< W_model of the last steps
  DelayLine<Scalar, kMaxDelaySteps> held_history;   ///< held commands of the last steps
  Scalar lag_q = Scalar(1);    ///< average of the windows' y / x (identify_lag())
  Scalar window_y = Scalar(0);   ///< this window's sum of y sgn(x)
  Scalar window_x = Scalar(0);   ///< ... of |x|
  Scalar window_rr = Scalar(0);  ///< ... of the residuals' squares
  Scalar window_n = Scalar(0);   ///< its samples
  Scalar window_s = Scalar(0);   ///< its length so far
  Scalar residual_var = Scalar(-1);  ///< variance of one sample's residual; < 0: not measured yet
  Vec4<Scalar> window_ratio = Vec4<Scalar>::Ones();  ///< the speed ratios at the window's start
  Scalar resolution = Scalar(1);  ///< smallest non-zero relative change of a measured speed seen
  Scalar lag_scale = Scalar(1);  ///< identified / modelled motor time constants
  /// Identify delay_steps from the replies (set by the owner; identify_delay_step()).
  bool identify_delay = false;
  /// The held command's change at each of the last kDelayCandidates steps ([0]: this one).
  std::array<Vec4<Scalar>, static_cast<std::size_t>(kDelayCandidates)> command_change{};
  /// Averaged sum over the rotors of (measured speed's change) x command_change[k].
  std::array<Scalar, static_cast<std::size_t>(kDelayCandidates)> delay_correlation{};
  Vec4<Scalar> previous_held = Vec4<Scalar>::Zero();  ///< held_now of the last identify_lag()
  Scalar delay_time_s = Scalar(0);  ///< time the correlations have averaged
  bool started = false;
  bool lag_started = false;

  void reset() noexcept {
    deficit.setZero();
    model_lowpass.setZero();
    previous_speed.setZero();
    previous_sampled = 0u;
    blended = 0u;
    model_history.clear();
    held_history.clear();
    lag_q = Scalar(1);
    window_y = window_x = window_rr = window_n = window_s = Scalar(0);
    residual_var = Scalar(-1);
    window_ratio.setOnes();
    resolution = Scalar(1);
    lag_scale = Scalar(1);
    for (auto& c : command_change) c.setZero();
    delay_correlation.fill(Scalar(0));
    previous_held.setZero();
    delay_time_s = Scalar(0);
    started = false;
    lag_started = false;
  }

  /// One sample of the delay identification (docs/theory.md §11.23), before identify_lag()
  /// uses previous_speed. A reply k steps late carries the speed that the command held k
  /// steps ago moved first, so a measured speed's change correlates with that command's
  /// change and, the loop's commands changing mostly with the sensor noise, little with the
  /// later ones: over the candidates k the correlation r_k rises at k = delay and decays
  /// slowly (the motor's lag) after it. The onset j_k = r_k - r_(k-1) (r_(-1) = 0) is largest
  /// at the delay; once the correlations have averaged kDelayAverage_s and the largest onset
  /// is positive and kDelayMargin times every other one, delay_steps is set to it, and the
  /// lag identification restarts.
  void identify_delay_step(const Vec4<Scalar>& measured, std::uint8_t sampled, const Vec4<Scalar>& held_now,
                           Scalar h) noexcept {
    for (int k = kDelayCandidates - 1; k > 0; --k) {
      command_change[static_cast<std::size_t>(k)] = command_change[static_cast<std::size_t>(k - 1)];
    }
    command_change[0] = lag_started ? Vec4<Scalar>(held_now - previous_held) : Vec4<Scalar>::Zero();
    previous_held = held_now;
    if (!lag_started || !(h > Scalar(0))) return;
    const std::uint8_t both = static_cast<std::uint8_t>(sampled & previous_sampled);
    delay_time_s += h;
    const Scalar a = delay_time_s < Scalar(kDelayAverage_s) ? h / delay_time_s : h / Scalar(kDelayAverage_s);
    Scalar best_onset = Scalar(0), other = Scalar(0), below = Scalar(0);
    int best = -1;
    for (int k = 0; k < kDelayCandidates; ++k) {
      Scalar r = Scalar(0);
      for (int s = 0; s < 4; ++s) {
        if (((both >> s) & 1u) != 0u) r += (measured(s) - previous_speed(s)) * command_change[static_cast<std::size_t>(k)](s);
      }
      Scalar& c = delay_correlation[static_cast<std::size_t>(k)];
      if (std::abs(r) < Scalar(1e30)) c += a * (r - c);  // a non-finite sample does not count
      const Scalar onset = c - below;
      below = c;
      if (best < 0 || onset > best_onset) {
        other = best < 0 ? other : (best_onset > other ? best_onset : other);
        best_onset = onset;
        best = k;
      } else if (onset > other) {
        other = onset;
      }
    }
    if (delay_time_s >= Scalar(kDelayAverage_s) && best_onset > Scalar(0) &&
        best_onset > Scalar(kDelayMargin) * (other > Scalar(0) ? other : Scalar(0)) && best != delay_steps) {
      delay_steps = best;
      // What the lag identification learnt against the other delay is dropped.
      lag_q = Scalar(1);
      lag_scale = Scalar(1);
      window_y = window_x = window_rr = window_n = window_s = Scalar(0);
      residual_var = Scalar(-1);
    }
  }

  /// One sample of the lag identification (docs/theory.md §11.10). measured: the speeds now;
  /// held_now: the speeds commanded over the interval that just ended (the one delay_steps
  /// earlier is used: the replies' interval); gain_up / gain_down: the model's step gains
  /// 1 - exp(-h / tau) for this interval at its configured time constants; h: its length.
  /// Each rotor gives y = measured - previous and x = gain (sqrt(r) held - previous), r its
  /// speed ratio (the speed it can reach). A first-order motor has y / x = tau_model / tau to
  /// first order in h / tau. Over windows of kLagWindow_s the samples' y sgn(x) and |x| are
  /// summed (a sum of measured steps telescopes, so the telemetry's quantisation stays about
  /// one step per window, where a per-sample ratio would be mostly 0 or a whole step), and a
  /// window gives q = sum y sgn(x) / sum |x|, clipped to [1 / kLagScaleMax, 1 / kLagScaleMin].
  /// The windows' q are averaged over kLagAverage_s, each weighted by how well it is known:
  /// full weight when n var(r) / (sum |x|)^2, the variance of q from the samples' residuals
  /// r = y sgn(x) - q |x| (averaged over kLagNoise_s), is at most kLagWindowVar, in proportion
  /// less above it. A fault's onset (before r has followed) gives one wild window whose weight
  /// stays one window's. lag_scale = 1 / average. Two gates: a window in which a rotor's r
  /// moved by more than kLagRatioChange (a motor losing or regaining speed) does not count,
  /// and a sample counts only when its speed is at least 0.1 % and kLagResolutionSteps of the
  /// telemetry's resolution away from its target (e comes from a measured speed: errors in
  /// variables). A model without lag (a gain of 1), or before its gains are known (0),
  /// identifies nothing. sampled: the rotors measured carries a sample of (sampled_rotors());
  /// a rotor counts when it has one now and had one the step before.
  void identify_lag(const Vec4<Scalar>& measured, std::uint8_t sampled, const Vec4<Scalar>& held_now,
                    const Vec4<Scalar>& speed_ratio, Scalar gain_up, Scalar gain_down, Scalar h) noexcept {
    if (identify_delay) identify_delay_step(measured, sampled, held_now, h);
    const Vec4<Scalar> held = held_history.push(held_now, delay_steps);  // the command of the replies' interval
    if (lag_started && gain_up > Scalar(0) && gain_up < Scalar(1) && gain_down > Scalar(0) && gain_down < Scalar(1)) {
      for (int s = 0; s < 4; ++s) {
        if ((((sampled & previous_sampled) >> s) & 1u) == 0u) continue;
        const Scalar step = std::abs(measured(s) - previous_speed(s));
        if (step > Scalar(0) && previous_speed(s) > Scalar(0) && step < resolution * previous_speed(s)) {
          resolution = step / previous_speed(s);
        }
        // e is taken from a measured speed, so its error is the telemetry's resolution; only
        // errors of many resolution steps leave |x| unbiased (errors in variables).
        const Scalar e = std::sqrt(speed_ratio(s)) * held(s) - previous_speed(s);
        const Scalar floor = Scalar(kLagResolutionSteps) * resolution;
        if (!(std::abs(e) > (floor > Scalar(1e-3) ? floor : Scalar(1e-3)) * previous_speed(s))) continue;
        const Scalar y = e > Scalar(0) ? measured(s) - previous_speed(s) : previous_speed(s) - measured(s);
        const Scalar x = (e > Scalar(0) ? gain_up : gain_down) * std::abs(e);
        const Scalar r = y - lag_q * x;  // what one factor does not explain: noise, quantisation
        window_y += y;
        window_x += x;
        window_rr += r * r;
        window_n += Scalar(1);
      }
      if (window_s == Scalar(0)) window_ratio = speed_ratio;
      window_s += h;
      if (window_s >= Scalar(kLagWindow_s)) {
        // A speed ratio on the move (a motor losing or regaining speed) is no lag to learn.
        const bool steady = ((speed_ratio - window_ratio).cwiseAbs().array() <= Scalar(kLagRatioChange)).all();
        // Sums of finite speeds and commands; a command out of any range (the fuzzers') must
        // not reach the factor.
        const bool finite = window_x < Scalar(1e30) && window_y < Scalar(1e30) && window_y > -Scalar(1e30) &&
                            window_rr < Scalar(1e30);
        if (window_n > Scalar(0) && steady && finite) {
          const Scalar noise = window_rr / window_n;
          if (residual_var < Scalar(0)) {
            residual_var = noise;  // the first window only measures the residual
          } else if (window_x > Scalar(0)) {
            // Weight: 1 when the window's q has a variance n var(r) / (sum x)^2 of at most
            // kLagWindowVar, less in proportion above it.
            const Scalar var_q = window_n * residual_var;
            const Scalar full = Scalar(kLagWindowVar) * window_x * window_x;
            const Scalar weight = var_q > full ? full / var_q : Scalar(1);
            const Scalar q = window_y / window_x;
            const Scalar lo = Scalar(1 / kLagScaleMax);
            const Scalar hi = Scalar(1 / kLagScaleMin);
            const Scalar c = (window_s < Scalar(kLagAverage_s) ? window_s / Scalar(kLagAverage_s) : Scalar(1)) * weight;
            lag_q += c * ((q < lo ? lo : (q > hi ? hi : q)) - lag_q);
            lag_scale = Scalar(1) / lag_q;
            const Scalar cv = window_s < Scalar(kLagNoise_s) ? window_s / Scalar(kLagNoise_s) : Scalar(1);
            residual_var += cv * (noise - residual_var);
          }
        }
        window_y = window_x = window_rr = window_n = window_s = Scalar(0);
      }
    }
    for (int s = 0; s < 4; ++s) {
      if (((sampled >> s) & 1u) != 0u) previous_speed(s) = measured(s);
    }
    previous_sampled = sampled;
    lag_started = true;
  }

  /// One sample; gain = 1 - exp(-dt / T). Returns W_meas + d (+ the model's change over the
  /// delay), at least 0. A rotor's first sample after reset() starts its deficit at 0
  /// (returns W_meas). A rotor without a sample (not in sampled) gets W_model, which is the
  /// measurement the deficit predicts (W_model - d) plus d; its deficit is held.
  [[nodiscard]] Vec4<Scalar> blend(const Vec4<Scalar>& measured_w, std::uint8_t sampled, const Vec4<Scalar>& model_w,
                                   Scalar gain) noexcept {
    // With replies delay_steps late: d compares them with the model of their instant, and the
    // model's change since then carries them to now (W = W_meas + d + W_model - W_model_then).
    const Vec4<Scalar> model_then = model_history.push(model_w, delay_steps);
    if (!started) {
      deficit.setZero();
      model_lowpass = model_then;
      started = true;
    } else {
      model_lowpass += gain * (model_then - model_lowpass);
    }
    Vec4<Scalar> w = model_w;
    for (int s = 0; s < 4; ++s) {
      if (((sampled >> s) & 1u) == 0u) continue;
      if (((blended >> s) & 1u) != 0u) deficit(s) += gain * (model_then(s) - measured_w(s) - deficit(s));
      blended = static_cast<std::uint8_t>(blended | (1u << s));
      w(s) = measured_w(s) + deficit(s) + (model_w(s) - model_then(s));
    }
    return w.cwiseMax(Scalar(0));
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
