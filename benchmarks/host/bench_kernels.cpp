// Host cost of the quadftc kernels and the full 1 kHz step, float and double, in ns per
// call (Google Benchmark). The inputs cycle through 256 varied samples, as on the M7.
//   quadftc_bench_host --benchmark_filter=full_step
// BM_allocation_ratio times the structured solve and the generic inverse in one run and
// reports structured_over_generic (time ratio, < 1 when the structured solve is faster).

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdint>

#include "bench_settings.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/rotor_output.hpp"

namespace {

using quadftc::Mat4;
using quadftc::Quat;
using quadftc::Vec3;
using quadftc::Vec4;

constexpr std::uint32_t sample_count = 256u;
constexpr std::uint32_t sample_mask = sample_count - 1u;

template <typename S>
class Samples {
 public:
  Samples() {
    const quadftc::VehicleParams<S> vehicle = quadftc::presets::paper_testbed<S>();
    const Mat4<S> mixer = quadftc::plus_mixer<S>(vehicle);
    const S g = vehicle.gravity_mps2;
    for (std::uint32_t i = 0; i < sample_count; ++i) {
      q[i] = quadftc::quat_exp<S>(uniform_vec3(S(-1.7), S(1.7)));
      q_d[i] = quadftc::quat_exp<S>(uniform_vec3(S(-1.7), S(1.7)));
      omega[i] = uniform_vec3(S(-4), S(4));
      // Specific force of a vehicle near hover (NED: (0, 0, -g) level) plus noise.
      accel[i] = quadftc::rotation_matrix<S>(q[i]).transpose() * Vec3<S>(S(0), S(0), -g) +
                 uniform_vec3(S(-0.5), S(0.5));
      mag[i] = quadftc::rotation_matrix<S>(q[i]).transpose() * Vec3<S>(S(0.2), S(0), S(0.4)) +
               uniform_vec3(S(-0.02), S(0.02));
      Vec4<S> alpha = Vec4<S>::Ones();
      Vec4<S> beta = Vec4<S>::Ones();
      alpha(i % 4u) = uniform(S(0.1), S(1));
      beta(i % 4u) = uniform(S(0.1), S(1));
      effectiveness[i] = quadftc::faulted_effectiveness<S, 4>(mixer, alpha, beta);
      const S hover = vehicle.mass_kg * g;
      wrench[i] = Vec4<S>(uniform(S(0.5), S(1.5)) * hover, uniform(S(-0.1), S(0.1)), uniform(S(-0.1), S(0.1)),
                          uniform(S(-0.01), S(0.01)));
      hover_gyro[i] = uniform_vec3(S(-0.5), S(0.5));
      hover_accel[i] = quadftc::rotation_matrix<S>(quadftc::quat_exp<S>(uniform_vec3(S(-0.1), S(0.1)))).transpose() *
                           Vec3<S>(S(0), S(0), -g) +
                       uniform_vec3(S(-0.3), S(0.3));
      const S max_sq = vehicle.rotor_speed_max * vehicle.rotor_speed_max;
      for (int s = 0; s < 4; ++s) omega_sq[i](s) = uniform(S(-0.05), S(1.1)) * max_sq;
    }
  }

  Quat<S> q[sample_count];
  Quat<S> q_d[sample_count];
  Vec3<S> omega[sample_count];
  Vec3<S> accel[sample_count];
  Vec3<S> mag[sample_count];
  Mat4<S> effectiveness[sample_count];
  Vec4<S> wrench[sample_count];
  Vec4<S> omega_sq[sample_count];
  Vec3<S> hover_gyro[sample_count];   // near hover, for the full step
  Vec3<S> hover_accel[sample_count];

 private:
  S uniform(S lo, S hi) {
    state_ ^= state_ << 13;
    state_ ^= state_ >> 17;
    state_ ^= state_ << 5;
    return lo + (hi - lo) * static_cast<S>(state_ >> 8) / S(16777216);
  }
  Vec3<S> uniform_vec3(S lo, S hi) {
    const S x = uniform(lo, hi);
    const S y = uniform(lo, hi);
    const S z = uniform(lo, hi);
    return Vec3<S>(x, y, z);
  }
  std::uint32_t state_ = 0x9E3779B9u;
};

template <typename S>
const Samples<S>& samples() {
  static const Samples<S> s;
  return s;
}

template <typename S>
void BM_quat_multiply(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  std::uint32_t i = 0;
  for (auto _ : state) {
    Quat<S> r = in.q_d[i] * in.q[i];
    benchmark::DoNotOptimize(r);
    i = (i + 1u) & sample_mask;
  }
}

template <typename S>
void BM_error_quaternion(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  std::uint32_t i = 0;
  for (auto _ : state) {
    Quat<S> r = quadftc::error_quaternion<S>(in.q_d[i], in.q[i]);
    benchmark::DoNotOptimize(r);
    i = (i + 1u) & sample_mask;
  }
}

template <typename S>
void BM_integrate_body_rate(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  std::uint32_t i = 0;
  for (auto _ : state) {
    Quat<S> r = quadftc::integrate_body_rate<S>(in.q[i], in.omega[i], S(0.005));
    benchmark::DoNotOptimize(r);
    i = (i + 1u) & sample_mask;
  }
}

template <typename S>
void BM_madgwick_imu(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  quadftc::Madgwick<S> filter;
  std::uint32_t i = 0;
  for (auto _ : state) {
    quadftc::Status st = filter.update_imu(in.omega[i], in.accel[i], S(0.001));
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(filter.attitude());
    i = (i + 1u) & sample_mask;
  }
}

template <typename S>
void BM_madgwick_marg(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  quadftc::Madgwick<S> filter;
  std::uint32_t i = 0;
  for (auto _ : state) {
    quadftc::Status st = filter.update_marg(in.omega[i], in.accel[i], in.mag[i], S(0.001));
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(filter.attitude());
    i = (i + 1u) & sample_mask;
  }
}

template <typename S>
void BM_allocation(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  std::uint32_t i = 0;
  for (auto _ : state) {
    quadftc::SolveResult<S> r = quadftc::solve_structured<S>(in.effectiveness[i], in.wrench[i]);
    benchmark::DoNotOptimize(r);
    i = (i + 1u) & sample_mask;
  }
}

template <typename S>
void BM_allocation_generic(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  std::uint32_t i = 0;
  for (auto _ : state) {
    quadftc::SolveResult<S> r = quadftc::solve_generic<S>(in.effectiveness[i], in.wrench[i]);
    benchmark::DoNotOptimize(r);
    i = (i + 1u) & sample_mask;
  }
}

// Both solves over the same samples in one run; counters in ns per solve.
template <typename S>
void BM_allocation_ratio(benchmark::State& state) {
  using Clock = std::chrono::steady_clock;
  const Samples<S>& in = samples<S>();
  constexpr std::uint32_t batch = 4096u;
  double structured_ns = 0.0;
  double generic_ns = 0.0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    for (std::uint32_t k = 0; k < batch; ++k) {
      quadftc::SolveResult<S> r = quadftc::solve_structured<S>(in.effectiveness[k & sample_mask], in.wrench[k & sample_mask]);
      benchmark::DoNotOptimize(r);
    }
    const auto t1 = Clock::now();
    for (std::uint32_t k = 0; k < batch; ++k) {
      quadftc::SolveResult<S> r = quadftc::solve_generic<S>(in.effectiveness[k & sample_mask], in.wrench[k & sample_mask]);
      benchmark::DoNotOptimize(r);
    }
    const auto t2 = Clock::now();
    structured_ns += std::chrono::duration<double, std::nano>(t1 - t0).count();
    generic_ns += std::chrono::duration<double, std::nano>(t2 - t1).count();
  }
  const double solves = static_cast<double>(state.iterations()) * batch;
  state.counters["structured_ns"] = structured_ns / solves;
  state.counters["generic_ns"] = generic_ns / solves;
  state.counters["structured_over_generic"] = structured_ns / generic_ns;
}

template <typename S>
void BM_allocation_saturating(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  const quadftc::Allocator<S> allocator(quadftc::allocator_params<S>(quadftc::presets::paper_testbed<S>()));
  std::uint32_t i = 0;
  for (auto _ : state) {
    quadftc::Allocation<S> a = allocator.allocate(in.effectiveness[i], in.wrench[i]);
    benchmark::DoNotOptimize(a);
    i = (i + 1u) & sample_mask;
  }
}

template <typename S>
void BM_rotor_output(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  const quadftc::RotorOutput<S> out(quadftc::presets::paper_pwm<S>(), quadftc::presets::paper_testbed<S>());
  std::uint32_t i = 0;
  for (auto _ : state) {
    quadftc::RotorCommands<S, 4> c = out.template command<4>(in.omega_sq[i]);
    benchmark::DoNotOptimize(c);
    i = (i + 1u) & sample_mask;
  }
}

template <typename S>
void BM_adaptation(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  const quadftc::VehicleParams<S> v = quadftc::presets::paper_testbed<S>();
  quadftc::AdaptiveFtc<S> ftc(v, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(),
                              quadftc::plus_mixer<S>(v));
  const quadftc::Allocator<S> allocator(quadftc::allocator_params<S>(v));
  quadftc::LawOutput<S> law[sample_count];
  quadftc::Allocation<S> alloc[sample_count];
  for (std::uint32_t k = 0; k < sample_count; ++k) {
    const quadftc::VehicleState<S> x{quadftc::quat_exp<S>(in.omega[k] * S(0.0125)), in.hover_gyro[k], S(0), S(0)};
    law[k] = ftc.compute(x, quadftc::Setpoint<S>{Quat<S>::Identity(), S(0)});
    alloc[k] = allocator.allocate(ftc.effectiveness(), law[k].wrench);
  }
  std::uint32_t i = 0;
  for (auto _ : state) {
    quadftc::Status st = ftc.adapt(law[i], alloc[i], S(0.001));
    benchmark::DoNotOptimize(st);
    i = (i + 1u) & sample_mask;
  }
}

// The full 1 kHz step, AttitudeLoop::step: gyro-clip check -> Madgwick IMU -> adaptive law
// (composite, with the fault estimator) -> saturating allocation -> adaptation -> rotor
// output; the estimator's settings of the M7 kernel full_step (bench_settings.hpp).
template <typename S>
void BM_full_step(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  const quadftc::VehicleParams<S> v = quadftc::presets::paper_testbed<S>();
  quadftc::AdaptiveOptions<S> options{};
  options.method = quadftc::AdaptationMethod::composite;
  options.estimator = quadftc_bench::bench_estimator_params<S>();
  quadftc::AttitudeLoop<S, quadftc::AdaptiveFtc<S>> loop(
      quadftc::AdaptiveFtc<S>(v, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(),
                              quadftc::plus_mixer<S>(v), {}, options),
      quadftc::allocator_params<S>(v), quadftc::RotorOutput<S>(quadftc::presets::paper_pwm<S>(), v), {},
      S(2000) * quadftc::Constants<S>::deg_to_rad());  // MPU-9250 FS_SEL = 3, as the firmware
  const quadftc::Setpoint<S> level{Quat<S>::Identity(), S(0)};
  std::uint32_t i = 0;
  for (auto _ : state) {
    const quadftc::ImuSample<S> imu{in.hover_gyro[i], in.hover_accel[i], Vec3<S>::Zero(), false};
    quadftc::StepResult<S> r = loop.step(imu, level, S(0.001));
    benchmark::DoNotOptimize(r);
    i = (i + 1u) & sample_mask;
  }
}

// The paper's pipeline (Sec. 4-5), AttitudeLoop::step with PaperAdaptiveFtc: 9-axis
// Madgwick -> adaptive backstepping -> allocation -> gradient adaptation (eqs. 29-30) ->
// eq. (35) output; no gyro range, no fault estimator (the M7 kernel full_step_paper).
template <typename S>
void BM_full_step_paper(benchmark::State& state) {
  const Samples<S>& in = samples<S>();
  const quadftc::VehicleParams<S> v = quadftc::presets::paper_testbed<S>();
  quadftc::AttitudeLoop<S, quadftc::PaperAdaptiveFtc<S>> loop(
      quadftc::PaperAdaptiveFtc<S>(v, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(),
                                   quadftc::plus_mixer<S>(v)),
      quadftc::allocator_params<S>(v), quadftc::RotorOutput<S>(quadftc::presets::paper_pwm<S>(), v));
  // Earth field seen at small attitudes near level (no generator draw: the other
  // benchmarks keep their samples).
  Vec3<S> mag[sample_count];
  for (std::uint32_t k = 0; k < sample_count; ++k) {
    mag[k] = quadftc::rotation_matrix<S>(quadftc::quat_exp<S>(in.hover_gyro[k] * S(0.2))).transpose() *
             Vec3<S>(S(0.2), S(0), S(0.4));
  }
  const quadftc::Setpoint<S> level{Quat<S>::Identity(), S(0)};
  std::uint32_t i = 0;
  for (auto _ : state) {
    const quadftc::ImuSample<S> imu{in.hover_gyro[i], in.hover_accel[i], mag[i], true};
    quadftc::StepResult<S> r = loop.step(imu, level, S(0.001));
    benchmark::DoNotOptimize(r);
    i = (i + 1u) & sample_mask;
  }
}

}  // namespace

BENCHMARK_TEMPLATE(BM_full_step, float);
BENCHMARK_TEMPLATE(BM_full_step, double);
BENCHMARK_TEMPLATE(BM_full_step_paper, float);
BENCHMARK_TEMPLATE(BM_full_step_paper, double);
BENCHMARK_TEMPLATE(BM_adaptation, float);
BENCHMARK_TEMPLATE(BM_adaptation, double);
BENCHMARK_TEMPLATE(BM_quat_multiply, float);
BENCHMARK_TEMPLATE(BM_quat_multiply, double);
BENCHMARK_TEMPLATE(BM_error_quaternion, float);
BENCHMARK_TEMPLATE(BM_error_quaternion, double);
BENCHMARK_TEMPLATE(BM_integrate_body_rate, float);
BENCHMARK_TEMPLATE(BM_integrate_body_rate, double);
BENCHMARK_TEMPLATE(BM_madgwick_imu, float);
BENCHMARK_TEMPLATE(BM_madgwick_imu, double);
BENCHMARK_TEMPLATE(BM_madgwick_marg, float);
BENCHMARK_TEMPLATE(BM_madgwick_marg, double);
BENCHMARK_TEMPLATE(BM_allocation, float);
BENCHMARK_TEMPLATE(BM_allocation, double);
BENCHMARK_TEMPLATE(BM_allocation_generic, float);
BENCHMARK_TEMPLATE(BM_allocation_generic, double);
BENCHMARK_TEMPLATE(BM_allocation_ratio, float);
BENCHMARK_TEMPLATE(BM_allocation_ratio, double);
BENCHMARK_TEMPLATE(BM_allocation_saturating, float);
BENCHMARK_TEMPLATE(BM_allocation_saturating, double);
BENCHMARK_TEMPLATE(BM_rotor_output, float);
BENCHMARK_TEMPLATE(BM_rotor_output, double);

BENCHMARK_MAIN();
