// Settings the M7 kernels and the host benchmarks share, so the two measure the same work.
#pragma once

#include <quadftc/fault_estimator.hpp>

namespace quadftc_bench {

// The estimator's settings in every benchmark: the defaults with the isolation's noise gate
// off (docs/theory.md §11.17). The samples are random readings with no dynamics behind them,
// so their roll and pitch innovations are far above the rows' noise, and with the gate on the
// unequal-loss isolation would never run on them. Off, it runs where the fit's states say so,
// and the worst call keeps the path a real unequal loss takes.
template <typename Scalar>
quadftc::FaultEstimatorParams<Scalar> bench_estimator_params() noexcept {
  quadftc::FaultEstimatorParams<Scalar> p{};
  p.unequal_max_noise_scale = p.noise_max_scale;
  return p;
}

}  // namespace quadftc_bench
