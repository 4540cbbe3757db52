#pragma once
// est_lag_error of quadftc-campaign (docs/reproduction.md, campaign section; docs/theory.md
// §11.14): how far a faulted rotor's thrust-part estimate lies outside the range its truth
// 1 - alpha covered over the last Buckets x bucket_steps steps (0.5 s: 50 buckets of 10 steps
// at dt = 1 ms). Zero for an exact estimate, for one at most that long late, and for an on/off
// fault caught within that long of each switch. tests/test_lag_error.cpp checks it on series
// with known answers.
//
// Steps are the loop's step indices i = 0, 1, 2, ... (one add per step, in order). Bucket
// (i / bucket_steps) % Buckets holds the truth's [min, max] over its steps and is reset by its
// first step (i % bucket_steps == 0). At a bucket's last step ((i + 1) % bucket_steps == 0),
// if the caller says so (the campaign: t >= onset + 0.5 s), the window is the union of all
// buckets: steps i - Buckets x bucket_steps + 1 .. i once they are all written (buckets not
// yet written hold [0, 0]). The value is the largest distance seen, 0 if none was positive.
// Fixed storage, no heap.

#include <algorithm>
#include <array>
#include <cstddef>

namespace quadftc::cli {

template <std::size_t Buckets = 50>
class LagError {
  static_assert(Buckets >= 1, "LagError needs at least one bucket");

 public:
  /// `bucket_steps` >= 1: steps per bucket (10 in the campaign).
  explicit LagError(long bucket_steps = 10) noexcept : bucket_steps_(bucket_steps) {}

  /// One step: every rotor's truth 1 - alpha and thrust-part estimate 1 - alpha_hat; only the
  /// `faulted` rotors are scored. `evaluate`: the step may be scored (the campaign: t >= onset
  /// + 0.5 s); it is scored only at a bucket's last step.
  void add(long step_index, const std::array<double, 4>& truth, const std::array<double, 4>& estimate,
           const std::array<bool, 4>& faulted, bool evaluate) noexcept {
    const auto b = static_cast<std::size_t>((step_index / bucket_steps_) % static_cast<long>(Buckets));
    const bool first = step_index % bucket_steps_ == 0;
    for (std::size_t u = 0; u < 4; ++u) {
      lo_[u][b] = first ? truth[u] : std::min(lo_[u][b], truth[u]);
      hi_[u][b] = first ? truth[u] : std::max(hi_[u][b], truth[u]);
    }
    if ((step_index + 1) % bucket_steps_ == 0 && evaluate) {
      evaluated_ = true;
      for (std::size_t u = 0; u < 4; ++u) {
        if (!faulted[u]) continue;
        const double low = *std::min_element(lo_[u].begin(), lo_[u].end());
        const double high = *std::max_element(hi_[u].begin(), hi_[u].end());
        const double e = estimate[u];
        value_ = std::max({value_, low - e, e - high});
      }
    }
  }

  /// Whether any step was scored (campaign.json's est_lag_error is null otherwise).
  [[nodiscard]] bool evaluated() const noexcept { return evaluated_; }
  /// The largest distance over the scored steps (0 if none).
  [[nodiscard]] double value() const noexcept { return value_; }

 private:
  long bucket_steps_;
  std::array<std::array<double, Buckets>, 4> lo_{}, hi_{};
  double value_ = 0.0;
  bool evaluated_ = false;
};

}  // namespace quadftc::cli
