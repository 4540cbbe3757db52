// LagError (tools/common/lag_error.hpp), campaign.json's est_lag_error (docs/reproduction.md,
// campaign section): fed synthetic series whose answer follows from the definition alone, on
// the campaign's timing (dt = 1 ms, 50 buckets of 10 steps, onset 3 s, scored from
// t >= onset + 0.5 s with t = (i + 1) dt the time at the end of step i).
//
// The window. At a scored step i ((i + 1) % 10 == 0) the 50 buckets hold exactly steps
// i - 499 .. i: 500 samples spanning 499 steps = 0.499 s, not 0.5 s. The expected values
// below follow from that.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "lag_error.hpp"
#include "test_support.hpp"

namespace {

using Lag = quadftc::cli::LagError<50>;  // the campaign's 50 buckets (of 10 steps: Lag(10))

constexpr double kDt = 1e-3;          // campaign control period [s]
constexpr long kOnsetStep = 3000;     // onset 3 s
constexpr long kSteps = 9000;         // 9 s run
constexpr long kFirstScored = kOnsetStep + 500;  // (i + 1) dt >= onset + 0.5 s

// Rotor 1 faulted with truth(i) and estimate(i); rotors 2-4 healthy at truth 0 and the
// estimate `healthy_estimate`. Every step is offered for scoring once (i + 1) >= kFirstScored.
template <class Truth, class Estimate>
Lag fly(Truth truth, Estimate estimate, double healthy_estimate = 0.0) {
  Lag lag(10);
  const std::array<bool, 4> faulted{true, false, false, false};
  quadftc::test::NoHeap guard;
  for (long i = 0; i < kSteps; ++i) {
    const std::array<double, 4> x{truth(i), 0.0, 0.0, 0.0};
    const std::array<double, 4> e{estimate(i), healthy_estimate, healthy_estimate, healthy_estimate};
    lag.add(i, x, e, faulted, i + 1 >= kFirstScored);
  }
  EXPECT_EQ(guard.allocations(), 0u);
  return lag;
}

// ===== Ramp followed late =====
// truth(i) = r dt clamp(i - kOnsetStep, 0, 1000): 0.2 of loss over 1 s from the onset (the
// campaign's ramp shape), r = 0.2 / s. The estimate is the truth D = d / dt steps late.
// The truth rises, so a scored step's range is [truth(i - 499), truth(i)]. The estimate
// truth(i - D) lies in it for D <= 499: 0 exactly for d = 0, 0.3, 0.49 s. For D > 499 it lies
// below by truth(i - 499) - truth(i - D) <= r dt (D - 499), equal while both are on the slope
// (i - D >= onset and i - 499 <= onset + 1000: scored steps exist there for every D <= 1000).
// So d = 0.7 s gives exactly r (0.7 - 0.499) s = r 0.201 s = 0.0402, which is r 0.2 s within
// one step's change r dt (less than a bucket's, r 0.01 s); d = 0.5 s gives r dt = 0.0002.
constexpr double kRampRate = 0.2;  // [1/s]
double ramp_truth(long i) {
  const long n = std::clamp(i - kOnsetStep, 0L, 1000L);
  return kRampRate * kDt * static_cast<double>(n);
}
double ramp_lag_error(double delay_s) {
  const long d = std::lround(delay_s / kDt);
  const Lag lag = fly(ramp_truth, [d](long i) { return ramp_truth(i - d); });
  EXPECT_TRUE(lag.evaluated());
  std::printf("ramp r = %.2f /s, estimate %.2f s late: est_lag_error %.6g\n", kRampRate, delay_s, lag.value());
  return lag.value();
}

TEST(LagError, RampFollowedUpToHalfASecondLateScoresZero) {
  // Catches a window shorter than 0.49 s (49 buckets: 0.0002 at d = 0.49 s; the current
  // bucket alone: 0.0962) and scoring against the instantaneous truth (r 0.49 s = 0.098).
  EXPECT_NEAR(ramp_lag_error(0.0), 0.0, 1e-12);
  EXPECT_NEAR(ramp_lag_error(0.3), 0.0, 1e-12);
  EXPECT_NEAR(ramp_lag_error(0.49), 0.0, 1e-12);
}

TEST(LagError, RampFollowedLaterScoresTheExcessLag) {
  // 0.0402: catches a longer window (60 buckets: r 0.101 s), the instantaneous truth
  // (r 0.7 s = 0.14), buckets never reset (their minimum stays at the initial 0: score 0),
  // and scoring at every step instead of a bucket's last (the window then spans 0.490 s at
  // a bucket's first step: r 0.210 s).
  const double v = ramp_lag_error(0.7);
  EXPECT_NEAR(v, kRampRate * 0.201, 1e-12);
  EXPECT_NEAR(v, kRampRate * 0.2, kRampRate * 0.01);
  // 0.0002: the window spans 0.499 s, so exactly 0.5 s late is one step's change out. A
  // window of 501 samples would score 0 here.
  EXPECT_NEAR(ramp_lag_error(0.5), kRampRate * kDt, 1e-12);
}

// ===== On/off fault followed by a first-order lag =====
// truth(i) = 0 before the switch step s, then A on [s, s + 1000), 0 on [s + 1000, s + 2000),
// ...; the estimate is a first-order lag of time constant tau, exact for the held input:
// e(i) = x(i) + (e(i - 1) - x(i)) q, q = exp(-dt / tau), e(-1) = 0. The first switch is at
// s >= onset + 1 s, after scoring has begun, so that its score is set by the window and not
// by where scoring begins (a first switch at the onset is first scored at onset + 0.5 s
// whatever the window's length).
// The estimate stays within [0, A], so a scored window holding both levels scores 0. After
// the first switch up, n steps on, the gap is A q^(n + 1). The first window holding only the
// on level is the first scored i with i - 499 >= s: n = 499 + k, k = (-(s + 500)) mod 10 in
// 0..9 (the switch's place in its bucket), so the score is A q^(500 + k) = A exp(-(0.5 + k
// dt) / tau), between A exp(-0.509 / tau) and A exp(-0.5 / tau). Later gaps shrink, and
// every later switch starts from a lag nearer its new level than 0 or A is (A (1 - q^1000)
// at the first switch down), so they score less: the run's value is that first score.
constexpr double kAmplitude = 0.2;
constexpr long kSwitchStep = kOnsetStep + 1000;  // 4 s, a bucket's first step
double on_off_lag_error(double tau_s, long switch_step) {
  const auto truth = [switch_step](long i) {
    const long n = i - switch_step;
    return n >= 0 && (n / 1000) % 2 == 0 ? kAmplitude : 0.0;
  };
  const double q = std::exp(-kDt / tau_s);
  std::array<double, kSteps> estimate{};
  double e = 0.0;
  for (long i = 0; i < kSteps; ++i) {
    e = truth(i) + (e - truth(i)) * q;
    estimate[static_cast<std::size_t>(i)] = e;
  }
  const Lag lag = fly(truth, [&estimate](long i) { return estimate[static_cast<std::size_t>(i)]; });
  EXPECT_TRUE(lag.evaluated());
  std::printf("on/off A = %.2f, tau %.3f s, first switch at step %ld: est_lag_error %.6g (A exp(-0.5 / tau) = %.6g)\n",
              kAmplitude, tau_s, switch_step, lag.value(), kAmplitude * std::exp(-0.5 / tau_s));
  return lag.value();
}

TEST(LagError, OnOffFollowedByAFirstOrderLag) {
  // Switch at a bucket's first step (k = 0): exactly A exp(-0.5 / tau).
  // tau = 0.05 s: 9.1e-6, nearly 0. Catches scoring against the instantaneous truth (A
  // exp(-10 dt / tau) = 0.164 at the first scored step after a switch).
  const double fast = on_off_lag_error(0.05, kSwitchStep);
  EXPECT_NEAR(fast, kAmplitude * std::exp(-0.5 / 0.05), 1e-12);
  EXPECT_LT(fast, 1e-4);
  // tau = 0.3 s: 0.0378. Catches a window of another length (49 buckets: A exp(-0.49 / tau)
  // = 0.0390; 51: A exp(-0.51 / tau) = 0.0365), scoring at every step (A exp(-0.491 / tau) =
  // 0.0389) and buckets never reset (0: the range would keep the 0 of before the switch).
  EXPECT_NEAR(on_off_lag_error(0.3, kSwitchStep), kAmplitude * std::exp(-0.5 / 0.3), 1e-12);
  // Switch 3 steps into a bucket: k = 7, A exp(-0.507 / tau), within the discretisation bound
  // [A exp(-0.509 / tau), A exp(-0.5 / tau)] = [0.0367, 0.0378].
  const double v = on_off_lag_error(0.3, kSwitchStep + 3);
  EXPECT_NEAR(v, kAmplitude * std::exp(-0.507 / 0.3), 1e-12);
  EXPECT_GE(v, kAmplitude * std::exp(-0.509 / 0.3));
  EXPECT_LE(v, kAmplitude * std::exp(-0.5 / 0.3));
}

// ===== Constant offset, healthy rotors, nothing scored =====
TEST(LagError, ConstantOffsetScoresTheOffsetEitherWay) {
  // Truth 0.2 throughout (every bucket holds [0.2, 0.2] long before the first scored step).
  // Catches a one-sided distance: with only e - max the estimate below would score 0, with
  // only min - e the one above.
  const auto truth = [](long) { return 0.2; };
  const Lag above = fly(truth, [](long) { return 0.24; });
  const Lag below = fly(truth, [](long) { return 0.16; });
  std::printf("constant truth 0.2, estimate 0.24 / 0.16: est_lag_error %.17g / %.17g\n", above.value(), below.value());
  EXPECT_EQ(above.value(), 0.24 - 0.2);
  EXPECT_EQ(below.value(), 0.2 - 0.16);
  EXPECT_NEAR(above.value(), 0.04, 1e-15);
  EXPECT_NEAR(below.value(), 0.04, 1e-15);
}

TEST(LagError, HealthyRotorsDoNotCount) {
  // Rotors 2-4 healthy at truth 0 with the estimate 0.9 throughout: the score stays rotor 1's
  // 0.04. Catches scoring every rotor (0.9).
  const Lag lag = fly([](long) { return 0.2; }, [](long) { return 0.24; }, 0.9);
  std::printf("healthy rotors off by 0.9, faulted rotor by 0.04: est_lag_error %.17g\n", lag.value());
  EXPECT_EQ(lag.value(), 0.24 - 0.2);
  // With no faulted rotor the run is scored, and scores 0.
  Lag none(10);
  for (long i = 0; i < kSteps; ++i) none.add(i, {0.0, 0.0, 0.0, 0.0}, {0.9, 0.9, 0.9, 0.9}, {}, true);
  EXPECT_TRUE(none.evaluated());
  EXPECT_EQ(none.value(), 0.0);
}

TEST(LagError, NothingScoredBeforeEvaluate) {
  // A 0.5 error on the faulted rotor for the whole run, never offered for scoring: not
  // evaluated, value 0 (campaign.json null). Catches scoring regardless of `evaluate`.
  Lag lag(10);
  const std::array<bool, 4> faulted{true, false, false, false};
  for (long i = 0; i < kSteps; ++i) lag.add(i, {0.2, 0.0, 0.0, 0.0}, {0.7, 0.0, 0.0, 0.0}, faulted, false);
  EXPECT_FALSE(lag.evaluated());
  EXPECT_EQ(lag.value(), 0.0);
  // Offered at a step that is not a bucket's last (i = 9000: (i + 1) % 10 = 1): still not
  // scored. Catches ignoring the bucket gate.
  lag.add(kSteps, {0.2, 0.0, 0.0, 0.0}, {0.7, 0.0, 0.0, 0.0}, faulted, true);
  EXPECT_FALSE(lag.evaluated());
  // At the bucket's last step (i = 9009) it is.
  for (long i = kSteps + 1; i < kSteps + 10; ++i) lag.add(i, {0.2, 0.0, 0.0, 0.0}, {0.7, 0.0, 0.0, 0.0}, faulted, true);
  std::printf("offered for scoring only from step %ld: evaluated %d, est_lag_error %.17g\n", kSteps, lag.evaluated(),
              lag.value());
  EXPECT_TRUE(lag.evaluated());
  EXPECT_EQ(lag.value(), 0.7 - 0.2);
}

}  // namespace
