// The kernels measured on the emulated M7 (see kernel_registry.hpp). Inputs are drawn once
// from a fixed-seed generator; outputs go to a volatile sink so nothing is optimised away.

#include <cstdint>

#include "bench_settings.hpp"
#include "kernel_registry.hpp"
#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/fault_estimator.hpp"
#include "quadftc/indi.hpp"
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

const quadftc::VehicleParams<float> vehicle = quadftc::presets::paper_testbed<float>();

// xorshift32, fixed seed: the same samples on every run.
std::uint32_t rng_state = 0x9E3779B9u;
float uniform(float lo, float hi) noexcept {
  rng_state ^= rng_state << 13;
  rng_state ^= rng_state >> 17;
  rng_state ^= rng_state << 5;
  const float unit = static_cast<float>(rng_state >> 8) * (1.0f / 16777216.0f);
  return lo + (hi - lo) * unit;
}
Vec3<float> uniform_vec3(float lo, float hi) noexcept {
  const float x = uniform(lo, hi);
  const float y = uniform(lo, hi);
  const float z = uniform(lo, hi);
  return Vec3<float>(x, y, z);
}
Quat<float> random_attitude(float max_angle_rad) noexcept {
  return quadftc::quat_exp<float>(uniform_vec3(-max_angle_rad, max_angle_rad));
}

struct Samples {
  Quat<float> q[sample_count];
  Quat<float> q_d[sample_count];
  Vec3<float> omega[sample_count];
  Vec3<float> accel[sample_count];  // specific force at attitude q plus noise [m/s^2], FRD
  Vec3<float> mag[sample_count];    // Earth field at attitude q, arbitrary unit
  Mat4<float> effectiveness[sample_count];  // B(alpha, beta), one rotor faulted per sample
  Vec4<float> alpha[sample_count];          // its fault factors
  Vec4<float> beta[sample_count];
  Vec4<float> wrench[sample_count];         // (U [N], tau [N m]) around hover
  Vec4<float> omega_sq[sample_count];       // squared speeds [rpm^2], some out of range
  Vec3<float> hover_gyro[sample_count];   // near hover: |omega| <= 0.5 rad/s ...
  Vec3<float> hover_accel[sample_count];  // ... and attitudes within 0.1 rad of level
  Vec3<float> hover_mag[sample_count];    // Earth field at those attitudes
  quadftc::LawOutput<float> law[sample_count];           // adaptive law output for q, omega
  quadftc::Allocation<float> allocation[sample_count];   // its allocation with B_hat
};
Samples samples;
const Mat4<float> mixer = quadftc::plus_mixer<float>(vehicle);
quadftc::Madgwick<float> filter_imu;
quadftc::Madgwick<float> filter_marg;
quadftc::NominalBackstepping<float> nominal(vehicle, quadftc::presets::tuned_gains<float>(), mixer);
// The adaptation kernel is the paper's gradient update: no fault estimator in its state.
quadftc::PaperAdaptiveFtc<float> adaptive(vehicle, quadftc::presets::tuned_gains<float>(),
                                          quadftc::presets::tuned_adaptation<float>(), mixer);
const quadftc::Allocator<float> allocator(quadftc::allocator_params<float>(vehicle));
const quadftc::MixerInverse<float> mixer_inverse(mixer);

// The estimator's settings in every kernel below (bench_settings.hpp: the isolation's noise
// gate off).
quadftc::FaultEstimatorParams<float> bench_estimator_params() noexcept {
  return quadftc_bench::bench_estimator_params<float>();
}
// What one 1 kHz step of the default loop runs (composite adaptation with the fault
// estimator), and all the state it keeps between steps.
quadftc::AdaptiveOptions<float> composite_options() noexcept {
  quadftc::AdaptiveOptions<float> o{};
  o.method = quadftc::AdaptationMethod::composite;
  o.estimator = bench_estimator_params();
  return o;
}
// The same with the estimator corrected every 4th step (FaultEstimatorParams::correction_interval).
constexpr int kDecimatedInterval = 4;
quadftc::AdaptiveOptions<float> decimated_options() noexcept {
  quadftc::AdaptiveOptions<float> o = composite_options();
  o.estimator.correction_interval = kDecimatedInterval;
  return o;
}
using FullStep = quadftc::AttitudeLoop<float, quadftc::AdaptiveFtc<float>>;
FullStep make_full_step(const quadftc::AdaptiveOptions<float>& options) noexcept {
  return FullStep(quadftc::AdaptiveFtc<float>(vehicle, quadftc::presets::tuned_gains<float>(),
                                              quadftc::presets::tuned_adaptation<float>(), mixer, {}, options),
                  quadftc::allocator_params<float>(vehicle),
                  quadftc::RotorOutput<float>(quadftc::presets::paper_pwm<float>(), vehicle), {},
                  2000.0f * quadftc::Constants<float>::deg_to_rad());  // MPU-9250 FS_SEL = 3
}
FullStep full = make_full_step(composite_options());
FullStep full_decimated = make_full_step(decimated_options());

// The paper's pipeline (Sec. 4-5): 9-axis Madgwick, adaptive backstepping with the
// gradient law of eqs. (29)-(30), allocation, eq. (35) output; no gyro range (the paper has
// no clip handling) and no fault estimator.
using PaperStep = quadftc::AttitudeLoop<float, quadftc::PaperAdaptiveFtc<float>>;
PaperStep paper(quadftc::PaperAdaptiveFtc<float>(vehicle, quadftc::presets::tuned_gains<float>(),
                                                 quadftc::presets::tuned_adaptation<float>(), mixer),
                quadftc::allocator_params<float>(vehicle),
                quadftc::RotorOutput<float>(quadftc::presets::paper_pwm<float>(), vehicle));

const quadftc::RotorOutput<float> rotor_output(quadftc::presets::paper_pwm<float>(), vehicle);

volatile float sink;

void consume(const Quat<float>& q) noexcept { sink = q.w() + q.x() + q.y() + q.z(); }
void consume(const Vec4<float>& v) noexcept { sink = v(0) + v(1) + v(2) + v(3); }

}  // namespace

void prepare_samples() noexcept {
  for (std::uint32_t i = 0; i < sample_count; ++i) {
    // Angles up to 3 rad, so both hemispheres of the error quaternion occur.
    samples.q[i] = random_attitude(1.7f);
    samples.q_d[i] = random_attitude(1.7f);
    samples.omega[i] = uniform_vec3(-4.0f, 4.0f);
    const quadftc::Mat3<float> to_body = quadftc::rotation_matrix<float>(samples.q[i]).transpose();
    samples.accel[i] = to_body * Vec3<float>(0.0f, 0.0f, -vehicle.gravity_mps2) + uniform_vec3(-0.5f, 0.5f);
    samples.mag[i] = to_body * Vec3<float>(0.2f, 0.0f, 0.4f) + uniform_vec3(-0.02f, 0.02f);
    // Every 64th sample is unusable, so the rejection branches run too.
    if (i % 64u == 63u) samples.accel[i].setZero();
    if (i % 64u == 31u) samples.mag[i].setZero();

    Vec4<float> alpha = Vec4<float>::Ones();
    Vec4<float> beta = Vec4<float>::Ones();
    alpha(i % 4u) = uniform(0.1f, 1.0f);
    beta(i % 4u) = uniform(0.1f, 1.0f);
    samples.effectiveness[i] = quadftc::faulted_effectiveness<float, 4>(mixer, alpha, beta);
    samples.alpha[i] = alpha;
    samples.beta[i] = beta;
    const float hover_thrust = vehicle.mass_kg * vehicle.gravity_mps2;
    samples.wrench[i] = Vec4<float>(uniform(0.5f, 1.5f) * hover_thrust, uniform(-0.1f, 0.1f),
                                    uniform(-0.1f, 0.1f), uniform(-0.01f, 0.01f));
    const float max_sq = vehicle.rotor_speed_max * vehicle.rotor_speed_max;
    for (int s = 0; s < 4; ++s) samples.omega_sq[i](s) = uniform(-0.05f, 1.1f) * max_sq;

    samples.hover_gyro[i] = uniform_vec3(-0.5f, 0.5f);
    const quadftc::Mat3<float> hover_to_body = quadftc::rotation_matrix<float>(random_attitude(0.1f)).transpose();
    samples.hover_accel[i] = hover_to_body * Vec3<float>(0.0f, 0.0f, -vehicle.gravity_mps2) + uniform_vec3(-0.3f, 0.3f);
    samples.hover_mag[i] = hover_to_body * Vec3<float>(0.2f, 0.0f, 0.4f);

    // Small attitude errors and rates, as in flight, for the adaptation kernel.
    const quadftc::VehicleState<float> state{random_attitude(0.05f), uniform_vec3(-0.5f, 0.5f), 0.0f, 0.0f};
    samples.law[i] = adaptive.compute(state, quadftc::Setpoint<float>{Quat<float>::Identity(), 0.0f});
    samples.allocation[i] = allocator.allocate(adaptive.effectiveness(), samples.law[i].wrench);
  }
}

void empty_kernel(std::uint32_t) noexcept { __asm volatile("" ::: "memory"); }

QK_DEFINE(quat_multiply) {
  consume(samples.q_d[i] * samples.q[i]);
}

QK_DEFINE(quat_normalize) {
  consume(samples.q[i].normalized());
}

QK_DEFINE(rotation_matrix) {
  const quadftc::Mat3<float> r = quadftc::rotation_matrix<float>(samples.q[i]);
  sink = r.trace() + r(0, 1) + r(2, 0);
}

QK_DEFINE(quaternion_rate) {
  consume(quadftc::quaternion_rate<float>(samples.q[i], samples.omega[i]));
}

QK_DEFINE(error_quaternion) {
  consume(quadftc::error_quaternion<float>(samples.q_d[i], samples.q[i]));
}

QK_DEFINE(integrate_body_rate) {
  consume(quadftc::integrate_body_rate<float>(samples.q[i], samples.omega[i], 0.005f));
}

// Madgwick gradient-descent filter at 1 kHz: 6-axis, then 9-axis.
QK_DEFINE(madgwick_imu) {
  sink = static_cast<float>(quadftc::bits(filter_imu.update_imu(samples.omega[i], samples.accel[i], 0.001f)));
  consume(filter_imu.attitude());
}

QK_DEFINE(madgwick_marg) {
  sink = static_cast<float>(
      quadftc::bits(filter_marg.update_marg(samples.omega[i], samples.accel[i], samples.mag[i], 0.001f)));
  consume(filter_marg.attitude());
}

// The nominal backstepping law (eqs. 25-26) in attitude mode: state and setpoint -> wrench.
QK_DEFINE(nominal_law) {
  const quadftc::VehicleState<float> state{samples.q[i], samples.omega[i], 0.0f, 0.0f};
  const quadftc::Setpoint<float> setpoint{samples.q_d[i], 0.0f};
  consume(nominal.compute(state, setpoint).wrench);
}

// The adaptation law (eqs. 29-34) with projection, from the applied squared speeds, and the
// recomputation of B_hat when an estimate changed.
QK_DEFINE(adaptation) {
  sink = static_cast<float>(quadftc::bits(adaptive.adapt(samples.law[i], samples.allocation[i], 0.001f)));
  consume(adaptive.theta_rho_hat());
}

// The allocation solve B(alpha, beta) Omega_bar = w by the rank-one update of M^-1 (eq. 15) ...
QK_DEFINE(allocation) {
  const quadftc::SolveResult<float> r =
      quadftc::solve_rank_one<float>(samples.effectiveness[i], mixer_inverse, samples.alpha[i], samples.beta[i],
                                     samples.wrench[i]);
  consume(r.omega_sq);
}

// ... by fixed-order structured elimination of B (the LU path) ...
QK_DEFINE(allocation_lu) {
  const quadftc::SolveResult<float> r = quadftc::solve_structured<float>(samples.effectiveness[i], samples.wrench[i]);
  consume(r.omega_sq);
}

// ... and Eigen's generic 4x4 inverse (of the row-normalised B), in the same run.
QK_DEFINE(allocation_generic) {
  const quadftc::SolveResult<float> r = quadftc::solve_generic<float>(samples.effectiveness[i], samples.wrench[i]);
  consume(r.omega_sq);
}

// The whole allocation step: solve, then fit the rotor limits with the default priority.
QK_DEFINE(allocation_saturating) {
  const quadftc::Allocation<float> a = allocator.allocate(samples.effectiveness[i], samples.wrench[i]);
  consume(a.omega_sq);
}

// Four rotors: squared speed -> clamped rpm -> eq. (35) pulse width -> timer ticks.
QK_DEFINE(rotor_output) {
  const quadftc::RotorCommands<float, 4> c = rotor_output.command<4>(samples.omega_sq[i]);
  sink = c.pulse_width_us.sum() + static_cast<float>(c.compare_ticks[0] + c.compare_ticks[3]);
}

// The full step, AttitudeLoop::step: IMU filter + law + allocation + adaptation + rotor
// output, attitude-loop mode, level setpoint.
QK_DEFINE(full_step) {
  const quadftc::ImuSample<float> imu{samples.hover_gyro[i], samples.hover_accel[i], Vec3<float>::Zero(), false};
  const quadftc::StepResult<float> r = full.step(imu, quadftc::Setpoint<float>{Quat<float>::Identity(), 0.0f}, 0.001f);
  sink = static_cast<float>(quadftc::bits(r.status) + r.compare_ticks[0] + r.compare_ticks[1] + r.compare_ticks[2] +
                            r.compare_ticks[3]);
}

// ... and with the estimator's correction every kDecimatedInterval-th step (the average over
// the calls: one in four corrects).
QK_DEFINE(full_step_decimated) {
  const quadftc::ImuSample<float> imu{samples.hover_gyro[i], samples.hover_accel[i], Vec3<float>::Zero(), false};
  const quadftc::StepResult<float> r =
      full_decimated.step(imu, quadftc::Setpoint<float>{Quat<float>::Identity(), 0.0f}, 0.001f);
  sink = static_cast<float>(quadftc::bits(r.status) + r.compare_ticks[0] + r.compare_ticks[1] + r.compare_ticks[2] +
                            r.compare_ticks[3]);
}

// The paper's pipeline, AttitudeLoop::step with a 9-axis sample, level setpoint.
QK_DEFINE(full_step_paper) {
  const quadftc::ImuSample<float> imu{samples.hover_gyro[i], samples.hover_accel[i], samples.hover_mag[i], true};
  const quadftc::StepResult<float> r = paper.step(imu, quadftc::Setpoint<float>{Quat<float>::Identity(), 0.0f}, 0.001f);
  sink = static_cast<float>(quadftc::bits(r.status) + r.compare_ticks[0] + r.compare_ticks[1] + r.compare_ticks[2] +
                            r.compare_ticks[3]);
}

// INDI (indi.hpp): compute (backstepping thrust / error quaternion, both filter steps,
// outer PD, increment) + adapt (rotor model) with the tuned preset, attitude mode ...
quadftc::IndiAttitude<float> indi(vehicle, quadftc::presets::tuned_indi<float>(), mixer);
QK_DEFINE(indi_step) {
  const quadftc::VehicleState<float> state{samples.q[i], samples.hover_gyro[i], 0.0f, 0.0f};
  const quadftc::LawOutput<float> out = indi.compute(state, quadftc::Setpoint<float>{Quat<float>::Identity(), 0.0f});
  sink = static_cast<float>(quadftc::bits(indi.adapt(out, samples.allocation[i], 0.001f)));
  consume(out.wrench);
}

// ... and the two filter steps alone (3 gyro + 4 actuator channels), to subtract.
quadftc::SecondOrderLowPass<float, 3> indi_gyro_filter;
quadftc::SecondOrderLowPass<float, 4> indi_actuator_filter;
QK_DEFINE(indi_filters) {
  indi_gyro_filter.step(samples.hover_gyro[i], 125.66371f, 0.70710678f, 0.001f);
  indi_actuator_filter.step(samples.allocation[i].omega_sq, 125.66371f, 0.70710678f, 0.001f);
  sink = indi_gyro_filter.derivative.sum() + indi_actuator_filter.value.sum();
}

// The fault estimator alone (FaultEstimator::update, coupled model, bench_estimator_params):
// the near-hover IMU samples with the allocation's squared speeds, 1 kHz.
quadftc::FaultEstimator<float> fault_estimator(vehicle, mixer, bench_estimator_params());
QK_DEFINE(fault_estimator) {
  sink = static_cast<float>(quadftc::bits(
      fault_estimator.update(samples.hover_gyro[i], samples.hover_accel[i], samples.allocation[i].omega_sq, 0.001f)));
  consume(fault_estimator.report().theta);
}
// ... and corrected every kDecimatedInterval-th step.
quadftc::FaultEstimatorParams<float> decimated_estimator_params() noexcept {
  quadftc::FaultEstimatorParams<float> p = bench_estimator_params();
  p.correction_interval = kDecimatedInterval;
  return p;
}
quadftc::FaultEstimator<float> fault_estimator_decimated(vehicle, mixer, decimated_estimator_params());
QK_DEFINE(fault_estimator_decimated) {
  sink = static_cast<float>(quadftc::bits(fault_estimator_decimated.update(
      samples.hover_gyro[i], samples.hover_accel[i], samples.allocation[i].omega_sq, 0.001f)));
  consume(fault_estimator_decimated.report().theta);
}

StateSizes full_step_state_bytes() noexcept {
  return StateSizes{sizeof(FullStep), sizeof(full.filter()), sizeof(full.controller()), sizeof(full.allocator()),
                    sizeof(full.rotor_output())};
}

namespace {
const Kernel kernel_table[] = {
    QK_ENTRY_STATE(madgwick_imu, sizeof(filter_imu)),
    QK_ENTRY_STATE(madgwick_marg, sizeof(filter_marg)),
    QK_ENTRY_STATE(nominal_law, sizeof(nominal)),
    QK_ENTRY(quat_multiply),
    QK_ENTRY(quat_normalize),
    QK_ENTRY(rotation_matrix),
    QK_ENTRY(quaternion_rate),
    QK_ENTRY(error_quaternion),
    QK_ENTRY(integrate_body_rate),
    QK_ENTRY_STATE(allocation, sizeof(mixer_inverse)),
    QK_ENTRY(allocation_lu),
    QK_ENTRY(allocation_generic),
    QK_ENTRY_STATE(allocation_saturating, sizeof(allocator)),
    QK_ENTRY_STATE(adaptation, sizeof(adaptive)),
    QK_ENTRY_STATE(rotor_output, sizeof(rotor_output)),
    QK_ENTRY_STATE(full_step_paper, sizeof(paper)),
    QK_ENTRY_STATE(full_step, sizeof(full)),
    QK_ENTRY_STATE(full_step_decimated, sizeof(full_decimated)),
    QK_ENTRY_STATE(indi_step, sizeof(indi)),
    QK_ENTRY_STATE(fault_estimator, sizeof(fault_estimator)),
    QK_ENTRY_STATE(fault_estimator_decimated, sizeof(fault_estimator_decimated)),
    QK_ENTRY(indi_filters),
};
}  // namespace

const Kernel* kernels_begin() noexcept { return kernel_table; }
const Kernel* kernels_end() noexcept { return kernel_table + sizeof(kernel_table) / sizeof(kernel_table[0]); }
