// Closed-loop evidence for the fault estimator and the composite law (docs/reproduction.md,
// "Fault estimation in closed loop"): the paper testbed with the tuned gains in sim::ClosedLoop
// (IMU noise, motor lag, Madgwick), a step fault alpha = beta = 0.8 on each rotor in turn at 5 s,
// and a no-fault run with a 30 % heavier plant. Measured per run: when the faulted rotor's
// estimate comes within 0.03 of the truth (and stays), the largest healthy-rotor estimate,
// detection time and false detections.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/indi.hpp"
#include "quadftc/sim/rigid_body.hpp"
#include "quadftc/sim/closed_loop.hpp"
#include "quadftc/sim/controllers.hpp"
#include "quadftc/sim/scenario.hpp"
#include "test_support.hpp"

namespace {

using S = double;
using quadftc::Vec4;
namespace sim = quadftc::sim;

struct Outcome {
  S within_s = std::numeric_limits<S>::infinity();  // report theta within 0.03 of truth, staying
  S law_within_s = std::numeric_limits<S>::infinity();  // AdaptiveFtc's theta_rho_hat likewise
  S max_healthy = 0;
  S detect_s = std::numeric_limits<S>::infinity();
  int false_detections = 0;  // rising edges on a healthy rotor or before onset
  S final_theta = 0;
  S thrust_scale = 1;
  Vec4<S> speed_ratio = Vec4<S>::Ones();  // FaultReport::speed_ratio at the end
  S lag_scale = 1;                        // FaultReport::motor_lag_scale at the end
  int delay_steps = -1;                   // FaultReport::telemetry_delay_steps at the end
  S delay_since_s = std::numeric_limits<S>::infinity();  // from when it held that value
  bool finite = true;
};

// Plant motors other than the estimator's model, and what the loop is given.
struct Extras {
  S motor_tau_s = S(0);    // > 0: the plant's rotor lag, spin-up and spin-down [s]
  bool telemetry = false;  // SimConfig::esc_telemetry: the plant's rotor speeds every sample
  bool altitude = false;   // the campaign's altitude hold
  sim::FaultSite site = sim::FaultSite::rotor;
  S blend_time_s = S(0);  // > 0: FaultEstimatorParams::speed_deficit_time_s (docs/theory.md §11.10)
  sim::TelemetryParams<S> telemetry_model{};  // SimConfig::telemetry (ideal by default)
  int correction_interval = 1;  // FaultEstimatorParams::correction_interval (docs/theory.md §11.11)
  int told_delay = -1;          // >= 0: the telemetry delay the estimator is told (-1: the plant's)
  bool identify_delay = true;   // FaultEstimatorParams::identify_telemetry_delay (docs/theory.md §11.23)
};

Outcome fly(int rotor, S alpha, S mass_factor, quadftc::AdaptationMethod method, S duration_s = S(7),
            const Extras& extras = {}) {
  sim::Scenario<S> sc = sim::make_scenario<S>(sim::ScenarioId::exp1, S(5), duration_s);
  sc.faults.rotor[0] = sim::RotorFault<S>{};
  const bool faulted = rotor >= 0;
  if (faulted) sc.faults.rotor[static_cast<std::size_t>(rotor)] = sim::step_fault<S>(S(5), alpha, alpha);
  sim::SimConfig<S> cfg = sim::default_config<S>(sc, 1u);
  cfg.vehicle.mass_kg *= mass_factor;  // the plant only; the controller keeps the nominal mass
  if (extras.motor_tau_s > S(0)) {
    cfg.mismatch.motor_time_constant_up_s = extras.motor_tau_s;
    cfg.mismatch.motor_time_constant_down_s = extras.motor_tau_s;
  }
  cfg.esc_telemetry = extras.telemetry;
  cfg.telemetry = extras.telemetry_model;
  cfg.altitude_loop = extras.altitude;
  cfg.fault_site = extras.site;
  const quadftc::VehicleParams<S> v = quadftc::presets::paper_testbed<S>();
  quadftc::AdaptiveOptions<S> ao;
  ao.method = method;
  if (extras.blend_time_s > S(0)) ao.estimator.speed_deficit_time_s = extras.blend_time_s;
  ao.estimator.telemetry_delay_steps =
      extras.told_delay >= 0 ? extras.told_delay : extras.telemetry_model.delay_steps;  // the delay the firmware knows
  ao.estimator.identify_telemetry_delay = extras.identify_delay;
  ao.estimator.correction_interval = extras.correction_interval;
  ao.saturation = method == quadftc::AdaptationMethod::gradient ? quadftc::SaturationPolicy::freeze_saturated
                                                                 : quadftc::SaturationPolicy::prediction_only;
  const quadftc::AdaptiveFtc<S> ftc(v, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(),
                                    quadftc::plus_mixer<S>(v), sim::law_options<S>(extras.altitude), ao);
  sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>> loop(cfg, ftc);
  Outcome o;
  const S truth = S(1) - alpha;
  std::uint8_t prev = 0u;
  const long n = loop.step_count();
  for (long k = 0; k < n; ++k) {
    const sim::StepRecord<S> r = loop.step();
    const auto& f = loop.controller().fault_report();
    const S t = r.t_s;
    for (int s = 0; s < 4; ++s) {
      if (s != rotor) o.max_healthy = std::max(o.max_healthy, f.theta(s));
      const auto bit = static_cast<std::uint8_t>(1u << s);
      if ((f.detected & bit) && !(prev & bit)) {
        if (s == rotor && t >= S(5)) {
          o.detect_s = std::min(o.detect_s, t - S(5));
        } else {
          ++o.false_detections;
        }
      }
    }
    prev = f.detected;
    if (static_cast<int>(f.telemetry_delay_steps) != o.delay_steps) {
      o.delay_steps = static_cast<int>(f.telemetry_delay_steps);
      o.delay_since_s = t;
    }
    if (faulted && t >= S(5)) {
      const bool in = std::abs(f.theta(rotor) - truth) <= S(0.03);
      if (in && !(o.within_s < S(1e9))) o.within_s = t - S(5);
      if (!in) o.within_s = std::numeric_limits<S>::infinity();
      const bool law_in = std::abs(loop.controller().theta_rho_hat()(rotor) - truth) <= S(0.03);
      if (law_in && !(o.law_within_s < S(1e9))) o.law_within_s = t - S(5);
      if (!law_in) o.law_within_s = std::numeric_limits<S>::infinity();
    }
  }
  o.final_theta = faulted ? loop.controller().fault_report().theta(rotor) : S(0);
  o.thrust_scale = loop.controller().fault_report().thrust_scale;
  o.speed_ratio = loop.controller().fault_report().speed_ratio;
  o.lag_scale = loop.controller().fault_report().motor_lag_scale;
  o.finite = !loop.ever_non_finite();
  return o;
}

TEST(FaultClosedLoop, StepFaultOnEachRotor) {
  for (int rotor = 0; rotor < 4; ++rotor) {
    const Outcome c = fly(rotor, S(0.8), S(1), quadftc::AdaptationMethod::composite);
    const Outcome g = fly(rotor, S(0.8), S(1), quadftc::AdaptationMethod::gradient);
    std::printf("rotor %d: report within 0.03 after %.3f s, detect %.3f s, max healthy %.4f, false %d, final %.4f;"
                " law theta_rho_hat within 0.03: composite %.3f s, gradient %.3f s\n",
                rotor + 1, c.within_s, c.detect_s, c.max_healthy, c.false_detections, c.final_theta, c.law_within_s,
                g.law_within_s);
    EXPECT_TRUE(c.finite && g.finite);
    EXPECT_LE(c.within_s, S(0.5));
    EXPECT_LE(c.detect_s, S(0.1));
    EXPECT_EQ(c.false_detections, 0);
    EXPECT_LE(c.max_healthy, S(0.03));
    EXPECT_LT(c.law_within_s, g.law_within_s);
    // The jump opens the estimator's settling window, in which the composite law takes the
    // report's estimate (docs/theory.md §11.21): within 0.03 one sample after the report at
    // most (without the window: 0.08 s after onset, about 0.05 s after the report).
    EXPECT_LE(c.law_within_s, c.within_s + S(0.0011));
  }
}

TEST(FaultClosedLoop, HeavierVehicleIsNotAFault) {
  const Outcome c = fly(-1, S(1), S(1.3), quadftc::AdaptationMethod::composite, S(4));
  std::printf("mass +30 %%: max rotor estimate %.4f, detections %d, thrust scale %.4f (1/1.3 = %.4f)\n", c.max_healthy,
              c.false_detections, c.thrust_scale, 1.0 / 1.3);
  EXPECT_TRUE(c.finite);
  EXPECT_LE(c.max_healthy, S(0.03));
  EXPECT_EQ(c.false_detections, 0);
  EXPECT_NEAR(c.thrust_scale, S(1) / S(1.3), S(0.05) / S(1.3));
}

// docs/theory.md §11.13: in attitude mode the law commands U = m g / R33 with the model's mass,
// so a 30 % heavier plant accelerates down at a = g (1 - 1/1.3) = 2.263 m/s^2 unless the law
// divides U by the estimated thrust scale c. Ideal IMU (no accelerometer bias), so c is the
// mass ratio alone. Returns the sink speed at half time and at the end [m/s, down].
struct SinkSpeed {
  S half = 0, end = 0;
};
template <typename Controller>
SinkSpeed heavy_attitude_mode_sink(const Controller& controller, S duration_s) {
  sim::Scenario<S> sc{};  // level hover, no fault
  sc.name = "heavy";
  sc.duration_s = duration_s;
  sim::SimConfig<S> cfg = sim::default_config<S>(sc, 1u);
  cfg.mismatch.mass_scale = S(1.3);
  cfg.imu = sim::ideal_imu<S>();
  sim::ClosedLoop<S, Controller> loop(cfg, controller);
  SinkSpeed v;
  loop.run_until(duration_s / S(2));
  v.half = loop.plant().state().velocity_mps.z();
  loop.run_until(duration_s);
  v.end = loop.plant().state().velocity_mps.z();
  EXPECT_FALSE(loop.ever_non_finite());
  return v;
}

TEST(FaultClosedLoop, HeavierVehicleStopsSinkingInAttitudeModeWithTheThrustScale) {
  const S duration_s = S(4);
  const S a = quadftc::presets::paper_testbed<S>().gravity_mps2 * (S(1) - S(1) / S(1.3));
  const SinkSpeed nominal = heavy_attitude_mode_sink(sim::make_nominal<S>(false, false), duration_s);
  const SinkSpeed composite =
      heavy_attitude_mode_sink(sim::make_adaptive<S>(false, false, quadftc::AdaptationMethod::composite), duration_s);
  const SinkSpeed indi = heavy_attitude_mode_sink(sim::make_indi_estimator<S>(false), duration_s);
  std::printf("mass +30 %%, attitude mode: sink speed at %.0f / %.0f s, nominal %.4f / %.4f m/s (a t: %.4f / %.4f);"
              " U / c: composite %.4f / %.4f, INDI with the estimator %.4f / %.4f m/s\n",
              duration_s / 2, duration_s, nominal.half, nominal.end, a * duration_s / 2, a * duration_s, composite.half,
              composite.end, indi.half, indi.end);
  EXPECT_NEAR(nominal.end, a * duration_s, S(0.01) * a * duration_s);
  for (const SinkSpeed& v : {composite, indi}) {
    // c learnt within 0.1 s: at most a x 0.1 s of sink speed, and none gained afterwards.
    EXPECT_GT(v.end, S(0));
    EXPECT_LT(v.end, a * S(0.1));
    EXPECT_NEAR(v.end, v.half, S(0.01) * a * duration_s / S(2));
  }
}

// docs/theory.md §11.6: on the unsaturated loop with an exact plant (sim::RigidBody, no motor
// lag, known c = 1 and b = 0) and a coupled fault theta = (0.2, 0.1, 0, 0) from t = 0, the
// composite law's V_a = V + sum theta_tilde^2 / (2 sigma_rho) is non-increasing up to the
// sampling error (which shrinks with dt), and it falls faster than the gradient law's.
struct LyapunovRun {
  S v0 = 0, v_end = 0, worst_increase = 0;
};
LyapunovRun lyapunov_run(quadftc::AdaptationMethod method, S dt,
                         quadftc::FaultModel model = quadftc::FaultModel::coupled, S coupling_rate_per_s = S(2)) {
  const quadftc::VehicleParams<S> v = quadftc::presets::paper_testbed<S>();
  const quadftc::Mat4<S> m = quadftc::plus_mixer<S>(v);
  quadftc::AdaptiveOptions<S> ao;
  ao.method = method;
  ao.estimator.model = model;
  ao.coupling_rate_per_s = coupling_rate_per_s;
  ao.estimator.motor_time_constant_up_s = S(0);
  ao.estimator.motor_time_constant_down_s = S(0);
  ao.estimator.scale_prior_std = S(0);
  ao.estimator.bias_prior_std = S(0);
  ao.estimator.scale_walk_std = S(0);
  ao.estimator.bias_walk_std = S(0);
  quadftc::AdaptiveFtc<S> ftc(v, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(), m,
                              sim::law_options<S>(false), ao);
  const quadftc::Allocator<S> alloc(
      quadftc::AllocatorParams<S>{S(0), S(1e12), quadftc::AxisPriority::roll_pitch_thrust_yaw});
  const Vec4<S> theta(S(0.2), S(0.1), S(0), S(0));
  const quadftc::Mat4<S> b_true = quadftc::faulted_effectiveness<S, 4>(m, Vec4<S>::Ones() - theta, Vec4<S>::Ones() - theta);
  const sim::RigidBody<S> body(sim::RigidBodyParams<S>{
      v.mass_kg, quadftc::Vec3<S>(v.inertia_kgm2[0], v.inertia_kgm2[1], v.inertia_kgm2[2]), v.gravity_mps2});
  sim::RigidBodyState<S> x;
  x.attitude = quadftc::Quat<S>::Identity();
  const quadftc::Setpoint<S> sp{quadftc::Quat<S>::Identity(), S(0)};
  Vec4<S> held = Vec4<S>::Constant(v.mass_kg * v.gravity_mps2 / (S(4) * v.thrust_coeff));
  LyapunovRun r;
  S prev = 0;
  const int steps = static_cast<int>(S(4) / dt + S(0.5));
  for (int n = 0; n < steps; ++n) {
    const quadftc::VehicleState<S> vs{x.attitude, x.body_rate_rad_s, S(0), S(0)};
    const quadftc::LawOutput<S> out = ftc.compute(vs, sp);
    // V_a with the law's parametrisation (AdaptiveFtc::lyapunov counts rho only once coupled;
    // independent: rho and kappa, theta_kappa = theta_rho).
    const S va = ftc.lyapunov(out, theta, theta);
    if (n == 1) r.v0 = va;  // from the first step on, the law is the composite one
    if (n > 1) r.worst_increase = std::max(r.worst_increase, va - prev);
    prev = va;
    const quadftc::Allocation<S> a = alloc.allocate(ftc.effectiveness(), out.wrench);
    const Vec4<S> w_before = b_true * held;
    (void)ftc.observe(x.body_rate_rad_s, body.specific_force_body(x, w_before), a.omega_sq, dt);
    held = a.omega_sq;
    const Vec4<S> w = b_true * held;
    x = body.step(x, w, w, dt);
    (void)ftc.adapt(out, a, dt);
  }
  r.v_end = prev;
  return r;
}

TEST(FaultClosedLoop, CompositeLyapunovNonIncreasing) {
  const LyapunovRun c1 = lyapunov_run(quadftc::AdaptationMethod::composite, S(1e-3));
  const LyapunovRun c2 = lyapunov_run(quadftc::AdaptationMethod::composite, S(5e-4));
  const LyapunovRun g1 = lyapunov_run(quadftc::AdaptationMethod::gradient, S(1e-3));
  std::printf("composite: V_a(0) %.6g, V_a(4 s) %.6g, worst increase %.3g (dt 1 ms) %.3g (dt 0.5 ms); "
              "gradient: V_a(4 s) %.6g\n",
              c1.v0, c1.v_end, c1.worst_increase, c2.worst_increase, g1.v_end);
  EXPECT_LE(c1.worst_increase, S(1e-4) * c1.v0);
  EXPECT_LE(c2.worst_increase, S(0.6) * c1.worst_increase + S(1e-7) * c1.v0);
  EXPECT_LT(c1.v_end, S(0.1) * g1.v_end);
}

// docs/theory.md §11.6: with the independent estimator the law's pull of theta_kappa_hat -
// theta_rho_hat toward 0 adds -w_c |theta_tilde_kappa - theta_tilde_rho|^2 to V_a_dot for a
// coupled truth, so V_a stays non-increasing; without it the directions no row sees (rho along
// the yaw pattern, kappa across the rotors that spin alike) are left to the tracking term.
TEST(FaultClosedLoop, IndependentCompositeLyapunovNonIncreasingWithTheCouplingPull) {
  const auto independent = quadftc::FaultModel::independent;
  const LyapunovRun with = lyapunov_run(quadftc::AdaptationMethod::composite, S(1e-3), independent);
  const LyapunovRun fine = lyapunov_run(quadftc::AdaptationMethod::composite, S(5e-4), independent);
  const LyapunovRun without = lyapunov_run(quadftc::AdaptationMethod::composite, S(1e-3), independent, S(0));
  std::printf("independent composite: V_a(0) %.6g, V_a(4 s) %.6g, worst increase %.3g (dt 1 ms) %.3g (dt 0.5 ms); "
              "without the pull: V_a(4 s) %.6g, worst increase %.3g\n",
              with.v0, with.v_end, with.worst_increase, fine.worst_increase, without.v_end, without.worst_increase);
  EXPECT_LE(with.worst_increase, S(1e-4) * with.v0);
  EXPECT_LE(fine.worst_increase, S(0.6) * with.worst_increase + S(1e-7) * with.v0);
  EXPECT_LT(with.v_end, S(0.1) * without.v_end);
}

// docs/theory.md §11.7: thrust and drag lost unequally. The campaign's composite law with the
// altitude hold (sim::make_adaptive), a step fault at 3 s, 6 s of flight. Measured from
// onset + 0.5 s to the end against the plant's truth: the faulted rotor's thrust and drag
// parts, the largest part on a healthy rotor; over the whole run, false detections.
struct SplitOutcome {
  S worst_thrust_error = 0, worst_drag_error = 0, max_healthy = 0;  // from onset + 0.5 s
  int false_detections = 0;
  bool detected = false, unequal = false, drag_low_confidence = false;
  S detect_s = std::numeric_limits<S>::infinity();  // first detection of a faulted rotor after onset
  S mean_before = 0, scale_before = 1;  // the filter's mean thrust part and c the step before onset
  // AdaptiveFtc's own estimates (its B_hat), from onset + 0.5 s: the faulted rotors' thrust-part
  // error and the largest thrust part on a healthy rotor; rms true tilt over [onset, end] [deg].
  S law_thrust_error = 0, law_max_healthy = 0, rms_tilt_deg = 0;
  int unequal_drops = 0;  // falling edges of FaultReport::unequal_loss from onset + 0.5 s
  // Steps from onset + 0.5 s with a faulted rotor's drag part more than 0.05 off and its
  // FaultReport::low_confidence bit clear, and steps with that bit set.
  int drag_misses = 0, drag_low_steps = 0;
  S max_healthy_all = 0;  // max_healthy over the whole run, the onset's transient included
};

// Step fault (alpha, beta) at onset_s, 3 s more of flight, altitude hold, composite law;
// `site` and `telemetry` as SimConfig::fault_site and ::esc_telemetry (ideal replies).
SplitOutcome fly_split(const std::array<Vec4<S>, 2>& alpha_beta, S onset_s = S(3), unsigned seed = 1u,
                       sim::FaultSite site = sim::FaultSite::rotor, bool telemetry = false) {
  sim::Scenario<S> sc = sim::make_scenario<S>(sim::ScenarioId::exp1, onset_s, onset_s + S(3));
  sc.faults.rotor[0] = sim::RotorFault<S>{};
  for (int s = 0; s < 4; ++s) {
    if (alpha_beta[0](s) < S(1) || alpha_beta[1](s) < S(1)) {
      sc.faults.rotor[static_cast<std::size_t>(s)] = sim::step_fault<S>(onset_s, alpha_beta[0](s), alpha_beta[1](s));
    }
  }
  sim::SimConfig<S> cfg = sim::default_config<S>(sc, seed);
  cfg.altitude_loop = true;
  cfg.fault_site = site;
  cfg.esc_telemetry = telemetry;
  sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>> loop(cfg,
                                                   sim::make_adaptive<S>(false, true, quadftc::AdaptationMethod::composite));
  SplitOutcome o;
  std::uint8_t prev = 0u;
  S tilt_sq = 0;
  long tilt_n = 0;
  bool unequal_before = false;
  const long n = loop.step_count();
  for (long k = 0; k < n; ++k) {
    const sim::StepRecord<S> r = loop.step();
    const S t = r.t_s;
    const auto& f = loop.controller().fault_report();
    if (t >= onset_s) {
      const S tilt = quadftc::tilt_angle<S>(r.attitude) * S(180) / quadftc::Constants<S>::pi();
      tilt_sq += tilt * tilt;
      ++tilt_n;
    }
    if (t < onset_s) {  // kept from the last step before the onset
      const auto& p = loop.controller().estimator().parameters();
      o.mean_before = p.head<4>().mean();
      o.scale_before = p(quadftc::FaultEstimator<S>::kScale);
    }
    if (t >= onset_s + S(0.5) && !f.unequal_loss && unequal_before) ++o.unequal_drops;
    unequal_before = f.unequal_loss;
    for (int s = 0; s < 4; ++s) {
      const auto bit = static_cast<std::uint8_t>(1u << s);
      const bool faulted = alpha_beta[0](s) < S(1) || alpha_beta[1](s) < S(1);
      const bool rising = (f.detected & bit) && !(prev & bit);
      if (rising && (!faulted || t < onset_s)) ++o.false_detections;
      if (rising && faulted && t >= onset_s) o.detect_s = std::min(o.detect_s, t - onset_s);
      if (!faulted) o.max_healthy_all = std::max({o.max_healthy_all, f.theta(s), f.theta_drag(s)});
      if (t < onset_s + S(0.5)) continue;
      const S law = loop.controller().theta_rho_hat()(s);
      if (faulted) {
        o.law_thrust_error = std::max(o.law_thrust_error, std::abs(law - (S(1) - alpha_beta[0](s))));
      } else {
        o.law_max_healthy = std::max(o.law_max_healthy, law);
      }
      if (faulted) {
        o.worst_thrust_error = std::max(o.worst_thrust_error, std::abs(f.theta(s) - (S(1) - alpha_beta[0](s))));
        const S drag_error = std::abs(f.theta_drag(s) - (S(1) - alpha_beta[1](s)));
        o.worst_drag_error = std::max(o.worst_drag_error, drag_error);
        const bool low = (f.low_confidence & bit) != 0u;
        o.drag_low_steps += low ? 1 : 0;
        o.drag_misses += drag_error > S(0.05) && !low ? 1 : 0;
      } else {
        o.max_healthy = std::max({o.max_healthy, f.theta(s), f.theta_drag(s)});
      }
    }
    prev = f.detected;
  }
  o.rms_tilt_deg = tilt_n > 0 ? std::sqrt(tilt_sq / static_cast<S>(tilt_n)) : S(0);
  const auto& f = loop.controller().fault_report();
  o.unequal = f.unequal_loss;
  o.detected = f.detected != 0u;
  o.drag_low_confidence = f.low_confidence != 0u;
  return o;
}

// fly_split with one rotor at (alpha, beta), the others healthy.
SplitOutcome fly_split_on(int rotor, S alpha, S beta, unsigned seed = 1u, sim::FaultSite site = sim::FaultSite::rotor,
                          bool telemetry = false) {
  std::array<Vec4<S>, 2> fault{Vec4<S>::Ones(), Vec4<S>::Ones()};
  fault[0](rotor) = alpha;
  fault[1](rotor) = beta;
  return fly_split(fault, S(3), seed, site, telemetry);
}

// docs/theory.md §11.20: a loss mostly of drag (alpha = 0.92, beta = 0.8: thrust part 0.08,
// below detect_threshold, drag part 0.2) is a fault the report must flag. Detection reads the
// larger of the two parts; on the thrust part alone this rotor was never detected.
TEST(FaultClosedLoop, DragLossIsDetected) {
  for (int rotor = 0; rotor < 4; ++rotor) {
    const SplitOutcome o = fly_split_on(rotor, S(0.92), S(0.8));
    std::printf("rotor %d alpha 0.92 beta 0.80: detected %.3f s after onset, thrust error %.4f, drag error %.4f (low "
                "confidence %d), max healthy %.4f, false detections %d\n",
                rotor + 1, o.detect_s, o.worst_thrust_error, o.worst_drag_error, o.drag_low_confidence, o.max_healthy,
                o.false_detections);
    EXPECT_LE(o.detect_s, S(0.1));
    EXPECT_EQ(o.false_detections, 0);
    EXPECT_LE(o.worst_thrust_error, S(0.03));
    EXPECT_TRUE(o.worst_drag_error <= S(0.05) || o.drag_low_confidence);
    EXPECT_LE(o.max_healthy, S(0.03));
  }
}

TEST(FaultClosedLoop, UnequalLossIsIsolatedToTheFaultedRotor) {
  // Drag lost more than thrust, and the other way round, on each rotor: without the isolation
  // the coupled fit blames the rotor that spins the same way (0.1 and more on rotor 3 for
  // rotor 1 at 0.75 / 0.5) and detects it.
  for (int rotor = 0; rotor < 4; ++rotor) {
    for (const auto& ab : {std::pair<S, S>{S(0.75), S(0.5)}, std::pair<S, S>{S(0.6), S(0.8)}}) {
      const SplitOutcome o = fly_split_on(rotor, ab.first, ab.second);
      std::printf("rotor %d alpha %.2f beta %.2f: thrust error %.4f, drag error %.4f (low confidence %d), max healthy "
                  "%.4f, false detections %d, unequal %d\n",
                  rotor + 1, ab.first, ab.second, o.worst_thrust_error, o.worst_drag_error, o.drag_low_confidence,
                  o.max_healthy, o.false_detections, o.unequal);
      EXPECT_TRUE(o.unequal);
      EXPECT_LE(o.worst_thrust_error, S(0.03));
      EXPECT_TRUE(o.worst_drag_error <= S(0.05) || o.drag_low_confidence);
      EXPECT_LE(o.max_healthy, S(0.03));
      EXPECT_EQ(o.false_detections, 0);
    }
  }
}

// docs/theory.md §11.24: a motor fault with the drag lost unequally (the motor at alpha, the
// rotor's drag per squared command at beta), flown with ideal telemetry. At the onset the
// measured speeds explain the thrust row before the speed model's deficit follows, so the fit
// sees mostly the yaw row's loss, which the yaw row alone cannot place: the coupled fit put
// it on the rotor spinning the same way until the thrust part grew (0.036-0.075 in these 16
// runs). The motor's shortfall below the speed floor shows it first and places it
// (0.006-0.025). Over the whole run, the onset included: every healthy rotor's thrust and drag
// parts <= 0.03; from onset + 0.5 s the faulted rotor's thrust part within 0.03 and its drag
// part within 0.05 or flagged.
TEST(FaultClosedLoop, MotorFaultWithUnequalDragIsPlacedByTheSpeeds) {
  for (int rotor = 0; rotor < 4; ++rotor) {
    for (const auto& ab : {std::pair<S, S>{S(0.75), S(0.5)}, std::pair<S, S>{S(0.5), S(0.75)},
                           std::pair<S, S>{S(0.85), S(0.7)}, std::pair<S, S>{S(0.6), S(0.8)}}) {
      const SplitOutcome o = fly_split_on(rotor, ab.first, ab.second, 1u, sim::FaultSite::motor, true);
      std::printf("motor %d alpha %.2f beta %.2f, telemetry: max healthy %.4f (from onset + 0.5 s %.4f), thrust error "
                  "%.4f, drag error %.4f (low confidence %d), detected %.3f s, false %d\n",
                  rotor + 1, ab.first, ab.second, o.max_healthy_all, o.max_healthy, o.worst_thrust_error,
                  o.worst_drag_error, o.drag_low_confidence, o.detect_s, o.false_detections);
      EXPECT_LE(o.max_healthy_all, S(0.03));
      EXPECT_LE(o.worst_thrust_error, S(0.03));
      EXPECT_TRUE(o.worst_drag_error <= S(0.05) || o.drag_low_confidence);
      EXPECT_LE(o.detect_s, S(0.1));
      EXPECT_EQ(o.false_detections, 0);
    }
  }
}

// docs/theory.md §11.15: while the report isolates an unequal loss, the composite law
// allocates with the report's theta and theta_drag. The coupled law's own fit cannot hold
// alpha != beta: projection keeps every theta >= 0, and the yaw row's mismatch then lands on
// the healthy rotors that spin the other way (0.07 on rotors 2 and 4 for prop damage on rotor
// 1). Checked against the plant's truth: the law's thrust part on the faulted rotor and on
// the healthy ones, from onset + 0.5 s.
TEST(FaultClosedLoop, UnequalLossIsFlownWithTheIsolatedEffectiveness) {
  for (int rotor = 0; rotor < 4; ++rotor) {
    for (const auto& ab : {std::pair<S, S>{S(0.7), S(0.85)}, std::pair<S, S>{S(0.75), S(0.5)}}) {
      const SplitOutcome o = fly_split_on(rotor, ab.first, ab.second);
      std::printf("rotor %d alpha %.2f beta %.2f: law thrust error %.4f, law max healthy %.4f, rms tilt %.3f deg\n",
                  rotor + 1, ab.first, ab.second, o.law_thrust_error, o.law_max_healthy, o.rms_tilt_deg);
      EXPECT_LE(o.law_thrust_error, S(0.03));
      EXPECT_LE(o.law_max_healthy, S(0.03));
    }
  }
}

// docs/theory.md §11.16: a small split leaves the coupled point's second fault near
// release_threshold, where noise switched the Occam test and with it the report (and the
// composite law's B_hat) on and off, about 140 times in 2.5 s for rotor 1 at (0.8, 0.9).
// Once the isolation stands, the coupled point's rotors count as faulted down to
// unequal_threshold. Checked from onset + 0.5 s: the isolation never drops, stands at the
// end, and the report is right about the faulted rotor and the healthy ones.
TEST(FaultClosedLoop, SmallSplitIsolationDoesNotChatter) {
  for (int rotor = 0; rotor < 4; ++rotor) {
    for (const auto& ab : {std::pair<S, S>{S(0.8), S(0.9)}, std::pair<S, S>{S(0.85), S(0.925)}}) {
      const SplitOutcome o = fly_split_on(rotor, ab.first, ab.second);
      std::printf("rotor %d alpha %.3f beta %.3f: unequal drops %d, unequal at the end %d, thrust error %.4f, drag "
                  "error %.4f (low confidence %d), max healthy %.4f\n",
                  rotor + 1, ab.first, ab.second, o.unequal_drops, o.unequal, o.worst_thrust_error, o.worst_drag_error,
                  o.drag_low_confidence, o.max_healthy);
      EXPECT_EQ(o.unequal_drops, 0);
      EXPECT_TRUE(o.unequal);
      EXPECT_TRUE(o.worst_drag_error <= S(0.05) || o.drag_low_confidence);
      EXPECT_LE(o.worst_thrust_error, S(0.03));
      EXPECT_LE(o.max_healthy, S(0.03));
    }
  }
}

// docs/theory.md §11.22: a split of 0.075 (the grid's smallest) moves the coupled fit's
// healthy entries by about 0.019, at the unequal sign's threshold, so the Occam test often
// keeps the coupled report, whose drag part is the thrust part: 0.06-0.08 off. Where the
// isolation's drag part differs from the report's by more than unequal_threshold, the report
// flags it low confidence. Over 4 rotors x 6 seeds, each step from onset + 0.5 s, against the
// plant's truth: the share of steps with a faulted rotor's drag part more than 0.05 off and
// not flagged (0.18 for both splits without the flag, 0.027 and 0.004 with it), and the share
// of steps an equal loss of the same size is flagged (0.12: the price, docs/theory.md §11.22).
TEST(FaultClosedLoop, DragPartTheDataCannotPlaceIsLowConfidence) {
  const auto share = [](int count, int runs) { return static_cast<S>(count) / static_cast<S>(runs * 2501); };
  for (const auto& ab : {std::pair<S, S>{S(0.925), S(0.85)}, std::pair<S, S>{S(0.85), S(0.925)},
                         std::pair<S, S>{S(0.85), S(0.85)}}) {
    int misses = 0, flagged = 0, runs = 0;
    S worst_thrust = 0, max_healthy = 0;
    for (int rotor = 0; rotor < 4; ++rotor) {
      for (unsigned seed = 1u; seed <= 6u; ++seed) {
        const SplitOutcome o = fly_split_on(rotor, ab.first, ab.second, seed);
        misses += o.drag_misses;
        flagged += o.drag_low_steps;
        ++runs;
        worst_thrust = std::max(worst_thrust, o.worst_thrust_error);
        max_healthy = std::max(max_healthy, o.max_healthy);
      }
    }
    std::printf("alpha %.3f beta %.3f: drag part off and not flagged on %.4f of the steps, flagged on %.4f; thrust "
                "error %.4f, max healthy %.4f\n",
                ab.first, ab.second, share(misses, runs), share(flagged, runs), worst_thrust, max_healthy);
    EXPECT_LE(worst_thrust, S(0.03));
    EXPECT_LE(max_healthy, S(0.03));
    if (ab.first != ab.second) {
      EXPECT_LE(share(misses, runs), S(0.05));
    } else {
      EXPECT_EQ(misses, 0);
      EXPECT_LE(share(flagged, runs), S(0.25));
    }
  }
}

// docs/theory.md §11.17: a plant motor twice as slow as the estimator's model (50 ms against
// its 12.5 / 25 ms) with rotor 1 at alpha = beta = 0.8. The fit's thrust parts dip below
// -unequal_threshold after command changes, so the gate opens although the loss is equal.
// The roll and pitch rows' innovations are then far above their noise, and the isolation is
// refused. It stays refused when the flight calms and the learnt noise decays below the gate
// (§11.18): without that, the isolation stood on 44 % / 24 % of these steps. Flown for the
// campaign's 10 s and measured from onset + 0.5 s: the share of steps the report isolates an
// unequal loss, with the noise gate and without it (unequal_max_noise_scale = noise_max_scale).
struct LagOutcome {
  S unequal_share = 0, rms_tilt_deg = 0;
};

// The composite law of the tuned preset with the altitude hold and these estimator settings.
sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>> composite_altitude_loop(const sim::SimConfig<S>& cfg,
                                                                    const quadftc::FaultEstimatorParams<S>& est) {
  const quadftc::VehicleParams<S> v = quadftc::presets::paper_testbed<S>();
  quadftc::AdaptiveOptions<S> ao;
  ao.method = quadftc::AdaptationMethod::composite;
  ao.estimator = est;
  return sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>>(
      cfg, quadftc::AdaptiveFtc<S>(v, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(),
                                   quadftc::plus_mixer<S>(v), sim::law_options<S>(true), ao));
}

LagOutcome fly_slow_motor(S noise_gate, unsigned seed) {
  sim::Scenario<S> sc = sim::make_scenario<S>(sim::ScenarioId::exp1, S(3), S(10));
  sim::SimConfig<S> cfg = sim::default_config<S>(sc, seed);
  cfg.altitude_loop = true;
  cfg.mismatch.motor_time_constant_up_s = S(0.05);
  cfg.mismatch.motor_time_constant_down_s = S(0.05);
  quadftc::FaultEstimatorParams<S> est;
  est.unequal_max_noise_scale = noise_gate;
  sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>> loop = composite_altitude_loop(cfg, est);
  LagOutcome o;
  long flagged = 0, after = 0, tilt_n = 0;
  S tilt_sq = 0;
  const long n = loop.step_count();
  for (long k = 0; k < n; ++k) {
    const sim::StepRecord<S> r = loop.step();
    if (r.t_s >= S(3)) {
      const S tilt = quadftc::tilt_angle<S>(r.attitude) * S(180) / quadftc::Constants<S>::pi();
      tilt_sq += tilt * tilt;
      ++tilt_n;
    }
    if (r.t_s < S(3.5)) continue;
    ++after;
    if (loop.controller().fault_report().unequal_loss) ++flagged;
  }
  o.unequal_share = static_cast<S>(flagged) / static_cast<S>(after);
  o.rms_tilt_deg = std::sqrt(tilt_sq / static_cast<S>(tilt_n));
  return o;
}

TEST(FaultClosedLoop, SlowMotorIsNotReadAsUnequalLoss) {
  const S off = quadftc::FaultEstimatorParams<S>{}.noise_max_scale;  // the gate never closes
  for (unsigned seed : {1u, 2u}) {
    const LagOutcome with = fly_slow_motor(quadftc::FaultEstimatorParams<S>{}.unequal_max_noise_scale, seed);
    const LagOutcome without = fly_slow_motor(off, seed);
    std::printf("seed %u: unequal share %.3f (without the noise gate %.3f), rms tilt %.3f deg (%.3f)\n", seed,
                with.unequal_share, without.unequal_share, with.rms_tilt_deg, without.rms_tilt_deg);
    EXPECT_LE(with.unequal_share, S(0.02));
    EXPECT_LT(with.rms_tilt_deg, without.rms_tilt_deg);
  }
}

// docs/theory.md §11.18: a transient closes the noise gate too (before §11.20 the fault's own:
// for about a tenth of a second after the jump, while the fit converged). A closure shorter
// than noise_adapt_time_s must not refuse the isolation for the rest of the fault. Motor
// fault with ESC telemetry on rotor 2, alpha = 0.5, beta = 0.75 (a campaign run). The fault's
// transient no longer closes the gate (§11.20: the fit converges within the filter's
// settling), so a 0.2 s burst of roll-rate vibration (0.1 rad/s at 10 Hz, from onset + 0.2 s)
// closes it here (for 0.12 s). The closure is shorter than noise_adapt_time_s, and from onset + 1 s the
// report isolates on every step and the law's healthy rotors stay within 0.03. With the first
// closure latched the isolation never stood again (the law's largest healthy estimate was
// 0.11 with the fault's own closure).
TEST(FaultClosedLoop, FaultTransientDoesNotKeepTheNoiseGateClosed) {
  sim::Scenario<S> sc{};
  sc.name = "motor-split";
  sc.duration_s = S(10);
  sc.fault_time_s = S(3);
  sc.faults.rotor[1] = sim::step_fault<S>(S(3), S(0.5), S(0.75));
  sim::SimConfig<S> cfg = sim::default_config<S>(sc, 1u);
  cfg.altitude_loop = true;
  cfg.fault_site = sim::FaultSite::motor;
  cfg.esc_telemetry = true;
  sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>> loop = composite_altitude_loop(cfg, {});
  const quadftc::FaultEstimator<S>& est = loop.controller().estimator();
  const S gate = est.params().unequal_max_noise_scale * est.params().torque_noise_std * est.params().torque_noise_std;
  const auto burst = [](quadftc::sim::ImuMeasurement<S>& m, S t) noexcept {
    if (t >= S(3.2) && t < S(3.4)) m.gyro_rad_s.x() += S(0.1) * std::sin(S(2) * S(3.141592653589793) * S(10) * t);
  };
  S closed_from = S(-1), closed_until = S(-1);
  long isolated = 0, after = 0;
  S law_max_healthy = 0;
  const long n = loop.step_count();
  for (long k = 0; k < n; ++k) {
    const sim::StepRecord<S> r = loop.step(burst, sim::NoCommandHook{});
    if (r.t_s < S(3)) continue;
    if (est.noise_variance()(1) > gate || est.noise_variance()(2) > gate) {
      if (closed_from < S(0)) closed_from = r.t_s;
      closed_until = r.t_s;
    }
    if (r.t_s < S(4)) continue;
    ++after;
    if (loop.controller().fault_report().unequal_loss) ++isolated;
    for (int s : {0, 2, 3}) {
      law_max_healthy =
          std::max({law_max_healthy, loop.controller().theta_rho_hat()(s), loop.controller().theta_kappa_hat()(s)});
    }
  }
  std::printf("gate closed %.3f-%.3f s, isolated on %ld of %ld steps from onset + 1 s, law's largest healthy "
              "estimate %.4f\n",
              static_cast<double>(closed_from), static_cast<double>(closed_until), isolated, after,
              static_cast<double>(law_max_healthy));
  ASSERT_GE(closed_from, S(3));
  EXPECT_LT(closed_until - closed_from, est.params().noise_adapt_time_s);
  EXPECT_LT(closed_until, S(4));
  EXPECT_EQ(isolated, after);
  EXPECT_LE(law_max_healthy, S(0.03));
}

// docs/theory.md §11.6: rotor 1 at 80 % speed (alpha = beta = 0.64, the speed-loss scenario)
// is beyond the rotors' limit with yaw, so the allocator gives up yaw (yaw_reduced) and the
// vehicle spins. The growing yaw error is the allocator's choice, not a model error: the
// composite law drops the yaw row's tracking term, and with the independent estimator it
// pulls theta_kappa_hat toward theta_rho_hat where the yaw row cannot tell rotor 1 from
// rotor 3 (same spin). Measured over [onset + 2 s, end] against the truth (0.36 on rotor 1):
// the pull's mode (coupling_rate_per_s = 2 1/s) settles in about 1.5 s.
struct LawEstimates {
  S faulted_rho_error = 0, faulted_kappa_error = 0, max_healthy = 0;
  bool yaw_given_up = false;
};

LawEstimates fly_speed_loss(quadftc::FaultModel model) {
  const sim::Scenario<S> sc = sim::make_scenario<S>(sim::ScenarioId::speed_loss, S(3), S(10));
  const sim::SimConfig<S> cfg = sim::default_config<S>(sc, 1u);
  sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>> loop(
      cfg, sim::make_adaptive<S>(false, false, quadftc::presets::tuned_adaptation<S>(),
                                 quadftc::AdaptationMethod::composite, model));
  const S truth = S(1) - S(0.64);
  LawEstimates e;
  const long n = loop.step_count();
  for (long k = 0; k < n; ++k) {
    const sim::StepRecord<S> r = loop.step();
    if (r.t_s < S(3)) continue;
    if ((r.status & static_cast<std::uint32_t>(quadftc::Status::yaw_reduced)) != 0u) e.yaw_given_up = true;
    if (r.t_s < S(5)) continue;
    const auto& c = loop.controller();
    e.faulted_rho_error = std::max(e.faulted_rho_error, std::abs(c.theta_rho_hat()(0) - truth));
    e.faulted_kappa_error = std::max(e.faulted_kappa_error, std::abs(c.theta_kappa_hat()(0) - truth));
    for (int s = 1; s < 4; ++s) {
      e.max_healthy = std::max({e.max_healthy, c.theta_rho_hat()(s), c.theta_kappa_hat()(s)});
    }
  }
  return e;
}

TEST(FaultClosedLoop, YawGivenUpDoesNotBlameTheRotorThatSpinsAlike) {
  // Before (same run): the independent law's theta_kappa_hat at 0.9 (the cap) on rotor 3 and
  // at 0 on rotor 1; the coupled law's largest healthy estimate 0.013.
  for (const auto model : {quadftc::FaultModel::coupled, quadftc::FaultModel::independent}) {
    const LawEstimates e = fly_speed_loss(model);
    std::printf("%s: yaw given up %d, faulted rotor error rho %.4f kappa %.4f, largest healthy %.4f\n",
                model == quadftc::FaultModel::coupled ? "coupled" : "independent", e.yaw_given_up,
                e.faulted_rho_error, e.faulted_kappa_error, e.max_healthy);
    EXPECT_TRUE(e.yaw_given_up);
    EXPECT_LE(e.faulted_rho_error, S(0.03));
    // The drag part of the independent model: within 0.05, as the campaign's target for it.
    EXPECT_LE(e.faulted_kappa_error, model == quadftc::FaultModel::coupled ? S(0.03) : S(0.05));
    EXPECT_LE(e.max_healthy, S(0.03));
  }
}

TEST(FaultClosedLoop, EqualLossOfTwoRotorsThatSpinTheSameWayStaysCoupled) {
  // Rotors 1 and 3 ("+" frame, same spin) both at 0.85: the coupled fit has no rotor stronger
  // than healthy, so no isolation (which would explain the pair by c and drag instead).
  std::array<Vec4<S>, 2> fault{Vec4<S>(S(0.85), S(1), S(0.85), S(1)), Vec4<S>(S(0.85), S(1), S(0.85), S(1))};
  const SplitOutcome o = fly_split(fault);
  std::printf("rotors 1 and 3 at 0.85: worst error %.4f / %.4f, max healthy %.4f, unequal %d\n", o.worst_thrust_error,
              o.worst_drag_error, o.max_healthy, o.unequal);
  EXPECT_FALSE(o.unequal);
  EXPECT_LE(o.worst_thrust_error, S(0.03));
  EXPECT_LE(o.max_healthy, S(0.03));
  EXPECT_EQ(o.false_detections, 0);
}

// docs/theory.md §11.9-11.10: plant motors four times slower to spin up (50 ms) than the
// estimator's model (12.5 ms up, 25 ms down), rotor 1 at 0.8 in the campaign's altitude hold.
// The model's speeds run ahead of the rotors' whenever the command moves; with the composite
// law the error feeds a limit cycle and healthy rotors are blamed. With ESC telemetry the
// regressor takes the measured speeds (alone: a blend time of 100 s; or blended with the
// model below 1 / (2 pi T) at the default T, with the model's lag identified from the same
// telemetry). Telemetry alone meets the targets of matched motors. The blend does too except
// the healthy rotors' 0.03: the lag is identified over seconds (factor 1 -> 2.7), and until then
// part of its error passes below 1 / (2 pi T) (measured 0.047; no detection). The identified
// factor on the model's time constants lies between the truth's 2 (down) and 4 (up).
TEST(FaultClosedLoop, RotorSpeedTelemetryRemovesTheMotorLagError) {
  const auto composite = quadftc::AdaptationMethod::composite;
  const Outcome model = fly(0, S(0.8), S(1), composite, S(9), Extras{S(0.05), false, true});
  Extras measured_only{S(0.05), true, true};
  measured_only.blend_time_s = S(100);
  const Outcome measured = fly(0, S(0.8), S(1), composite, S(9), measured_only);
  const Outcome blended = fly(0, S(0.8), S(1), composite, S(9), Extras{S(0.05), true, true});
  std::printf("plant motor lag 50 ms: max healthy %.4f / %.4f / %.4f, false detections %d / %d / %d, within 0.03 after"
              " %.3f / %.3f / %.3f s, detect %.3f / %.3f / %.3f s, lag factor %.2f (motor model / telemetry alone /"
              " default blend)\n",
              model.max_healthy, measured.max_healthy, blended.max_healthy, model.false_detections,
              measured.false_detections, blended.false_detections, model.within_s, measured.within_s, blended.within_s,
              model.detect_s, measured.detect_s, blended.detect_s, blended.lag_scale);
  EXPECT_TRUE(model.finite && measured.finite && blended.finite);
  EXPECT_GT(model.max_healthy, S(0.05));  // the mismatch this test is about is there
  EXPECT_DOUBLE_EQ(model.lag_scale, S(1));  // nothing identified without telemetry
  EXPECT_LE(measured.max_healthy, S(0.03));
  EXPECT_LE(blended.max_healthy, S(0.05));
  for (const Outcome* o : {&measured, &blended}) {
    EXPECT_EQ(o->false_detections, 0);
    EXPECT_LE(o->within_s, S(0.5));
    EXPECT_LE(o->detect_s, S(0.1));
  }
  EXPECT_GT(blended.lag_scale, S(2));
  EXPECT_LT(blended.lag_scale, S(4));
}

// docs/theory.md §11.10: the fault in the motor (rotor 1 reaches sqrt(0.8) of its commanded
// speed; the same wrench per squared command as a rotor fault of 0.8). The telemetry shows
// the speed loss, so measured speeds used alone explain the thrust and see no fault, and the
// law would allocate to a rotor that cannot follow. The blend keeps the command's
// effectiveness: the fault is estimated and detected, the report's speed ratio says where it
// is (0.8 on rotor 1, 1 elsewhere), and the matched motors' lag is identified as such.
// Rotor 1's motor at sqrt(0.8) of its command, with telemetry: estimated within 0.03 in
// 0.5 s, detected within 0.1 s, no healthy rotor above 0.03 or detected, the speed ratio 0.8
// on rotor 1 alone, and the matched motors' lag left at 1.
void expect_motor_fault_named(const Outcome& o) {
  EXPECT_LE(o.within_s, S(0.5));
  EXPECT_LE(o.detect_s, S(0.1));
  EXPECT_LE(o.max_healthy, S(0.03));
  EXPECT_EQ(o.false_detections, 0);
  EXPECT_NEAR(o.speed_ratio(0), S(0.8), S(0.02));
  for (int s = 1; s < 4; ++s) EXPECT_NEAR(o.speed_ratio(s), S(1), S(0.02)) << s;
  EXPECT_NEAR(o.lag_scale, S(1), S(0.1));
}

TEST(FaultClosedLoop, MotorSpeedLossWithTelemetryIsStillAFault) {
  const auto composite = quadftc::AdaptationMethod::composite;
  Extras blended{S(0), true, true};
  blended.site = sim::FaultSite::motor;
  Extras measured_only = blended;
  measured_only.blend_time_s = S(100);
  const Outcome b = fly(0, S(0.8), S(1), composite, S(8), blended);
  const Outcome m = fly(0, S(0.8), S(1), composite, S(8), measured_only);
  std::printf("motor at 0.8 with telemetry: within 0.03 after %.3f / %.3f s, detect %.3f / %.3f s, final %.4f / %.4f,"
              " speed ratio (%.3f, %.3f, %.3f, %.3f), lag factor %.3f (default blend / telemetry alone)\n",
              b.within_s, m.within_s, b.detect_s, m.detect_s, b.final_theta, m.final_theta, b.speed_ratio(0),
              b.speed_ratio(1), b.speed_ratio(2), b.speed_ratio(3), b.lag_scale);
  EXPECT_TRUE(b.finite && m.finite);
  expect_motor_fault_named(b);
  EXPECT_LT(m.final_theta, S(0.1));  // telemetry alone: the speed loss is not seen as a fault
}

// docs/theory.md §11.11: the estimator corrected every 4th step (a quarter of the EKF work
// per step on average) still meets the step-fault targets in closed loop on every
// rotor, and with a motor fault read through ESC telemetry.
TEST(FaultClosedLoop, DecimatedCorrectionKeepsTheStepFaultTargets) {
  Extras every4{};
  every4.correction_interval = 4;
  for (int rotor = 0; rotor < 4; ++rotor) {
    const Outcome c = fly(rotor, S(0.8), S(1), quadftc::AdaptationMethod::composite, S(7), every4);
    std::printf("every 4th step, rotor %d: within 0.03 after %.3f s, detect %.3f s, max healthy %.4f, false %d\n",
                rotor + 1, c.within_s, c.detect_s, c.max_healthy, c.false_detections);
    EXPECT_TRUE(c.finite);
    EXPECT_LE(c.within_s, S(0.5));
    EXPECT_LE(c.detect_s, S(0.1));
    EXPECT_EQ(c.false_detections, 0);
    EXPECT_LE(c.max_healthy, S(0.03));
  }
  Extras motor{S(0), true, true};
  motor.site = sim::FaultSite::motor;
  motor.correction_interval = 4;
  const Outcome m = fly(0, S(0.8), S(1), quadftc::AdaptationMethod::composite, S(8), motor);
  std::printf("every 4th step, motor at 0.8 with telemetry: within 0.03 after %.3f s, detect %.3f s, max healthy %.4f\n",
              m.within_s, m.detect_s, m.max_healthy);
  EXPECT_TRUE(m.finite);
  expect_motor_fault_named(m);
}

// docs/theory.md §11.10, "Telemetry as it arrives": the two telemetry cases above with the
// speeds as bidirectional DShot delivers them (the period in whole microseconds in a 9-bit
// mantissa, 7 pole pairs), read one control period late (the estimator told so), and 5 % of
// the replies lost.
TEST(FaultClosedLoop, DshotTelemetryWithDelayAndLossesKeepsTheFaultAndTheLag) {
  const auto composite = quadftc::AdaptationMethod::composite;
  sim::TelemetryParams<S> real;
  real.dshot = true;
  real.pole_pairs = 7;
  real.delay_steps = 1;
  real.drop_probability = S(0.05);
  Extras motor{S(0), true, true};
  motor.site = sim::FaultSite::motor;
  motor.telemetry_model = real;
  sim::TelemetryParams<S> late = real;  // delay and losses at the ideal resolution
  late.dshot = false;
  Extras lag{S(0.05), true, true};
  lag.telemetry_model = late;
  Extras lag_quantised = lag;
  lag_quantised.telemetry_model = real;
  const Outcome m = fly(0, S(0.8), S(1), composite, S(8), motor);
  const Outcome l = fly(0, S(0.8), S(1), composite, S(9), lag);
  const Outcome q = fly(0, S(0.8), S(1), composite, S(9), lag_quantised);
  std::printf("DShot telemetry, 1 step late, 5 %% lost: motor at 0.8: within 0.03 after %.3f s, detect %.3f s, max"
              " healthy %.4f, false %d, speed ratio (%.3f, %.3f, %.3f, %.3f), lag factor %.3f\n",
              m.within_s, m.detect_s, m.max_healthy, m.false_detections, m.speed_ratio(0), m.speed_ratio(1),
              m.speed_ratio(2), m.speed_ratio(3), m.lag_scale);
  std::printf("plant motor lag 50 ms, 1 step late, 5 %% lost: max healthy %.4f / %.4f, false %d / %d, within 0.03"
              " after %.3f / %.3f s, detect %.3f / %.3f s, lag factor %.2f / %.2f (exact speeds / DShot)\n",
              l.max_healthy, q.max_healthy, l.false_detections, q.false_detections, l.within_s, q.within_s,
              l.detect_s, q.detect_s, l.lag_scale, q.lag_scale);
  EXPECT_TRUE(m.finite && l.finite && q.finite);
  // The motor fault as with ideal telemetry (MotorSpeedLossWithTelemetryIsStillAFault), and
  // matched motors not taken for slow ones: neither the quantisation nor the delay is lag.
  expect_motor_fault_named(m);
  // The slow motors with late and lost replies: as RotorSpeedTelemetryRemovesTheMotorLagError,
  // the lag found between the truth's 2 (down) and 4 (up). With the DShot resolution it is not
  // found in this hover flight (printed, docs/theory.md §11.10).
  EXPECT_EQ(l.false_detections, 0);
  EXPECT_LE(l.within_s, S(0.5));
  EXPECT_LE(l.detect_s, S(0.1));
  EXPECT_LE(l.max_healthy, S(0.05));
  EXPECT_GT(l.lag_scale, S(2));
  EXPECT_LT(l.lag_scale, S(4));
}

// docs/theory.md §11.23: the estimator told a wrong delay (the plant's + 2, modulo 5) finds
// the plant's from the replies within two averaging times (2 s) of the start and keeps it:
// with DShot replies, 5 % of them lost, and a motor fault at 0.8 (the motor fault named as
// with the delay told), and with exact replies and plant motors slower than the model (50 ms
// against 12.5 / 25 ms), where the lag is found as with the delay told (2-4). Without the
// identification the wrong delay stays, and the lag factor is wrong (measured 5.7-5.9).
TEST(FaultClosedLoop, TelemetryDelayIsIdentifiedFromTheReplies) {
  const auto composite = quadftc::AdaptationMethod::composite;
  for (int delay = 0; delay <= 4; ++delay) {
    sim::TelemetryParams<S> real;
    real.dshot = true;
    real.delay_steps = delay;
    real.drop_probability = S(0.05);
    Extras motor{S(0), true, true};
    motor.site = sim::FaultSite::motor;
    motor.telemetry_model = real;
    motor.told_delay = (delay + 2) % 5;
    Extras lag{S(0.05), true, true};
    lag.telemetry_model = real;
    lag.telemetry_model.dshot = false;
    lag.told_delay = motor.told_delay;
    Extras lag_untold = lag;
    lag_untold.identify_delay = false;
    const Outcome m = fly(0, S(0.8), S(1), composite, S(8), motor);
    const Outcome l = fly(0, S(0.8), S(1), composite, S(9), lag);
    const Outcome u = fly(0, S(0.8), S(1), composite, S(9), lag_untold);
    std::printf("delay %d, told %d: DShot motor fault: delay %d from %.3f s, within 0.03 after %.3f s, detect %.3f s, "
                "max healthy %.4f, lag factor %.3f; exact replies, 50 ms motors: delay %d from %.3f s, lag factor "
                "%.2f (%.2f without the identification)\n",
                delay, motor.told_delay, m.delay_steps, m.delay_since_s, m.within_s, m.detect_s, m.max_healthy,
                m.lag_scale, l.delay_steps, l.delay_since_s, l.lag_scale, u.lag_scale);
    EXPECT_EQ(m.delay_steps, delay);
    EXPECT_LE(m.delay_since_s, S(2));
    expect_motor_fault_named(m);
    EXPECT_EQ(l.delay_steps, delay);
    EXPECT_LE(l.delay_since_s, S(2));
    EXPECT_GT(l.lag_scale, S(2));
    EXPECT_LT(l.lag_scale, S(4));
    EXPECT_EQ(u.delay_steps, motor.told_delay);
  }
}

// docs/theory.md §11.23 for INDI, which keeps its own speed model (IndiAttitude's SpeedBlend):
// told a wrong delay (the plant's + 2, modulo 5), it finds the plant's from the replies within
// two averaging times (2 s) of the start and keeps it, and then identifies the lag of plant
// motors slower than its model (50 ms against 20 ms: a factor of 2.5). Exact replies, 5 % lost,
// hover with the altitude hold, 8 s. Without the identification the told delay stays and the
// lag comes out wrong (measured 4.4-5.3).
struct IndiDelayOutcome {
  int delay_steps = -1;
  S delay_since_s = std::numeric_limits<S>::infinity();
  S lag_scale = 0;
  bool finite = false;
};

IndiDelayOutcome fly_indi_delay(int plant_delay, int told_delay, bool identify) {
  sim::Scenario<S> sc = sim::make_scenario<S>(sim::ScenarioId::exp1, S(5), S(8));
  sc.faults.rotor[0] = sim::RotorFault<S>{};
  sim::SimConfig<S> cfg = sim::default_config<S>(sc, 3u);
  cfg.altitude_loop = true;
  cfg.mismatch.motor_time_constant_up_s = S(0.05);
  cfg.mismatch.motor_time_constant_down_s = S(0.05);
  cfg.esc_telemetry = true;
  cfg.telemetry.delay_steps = plant_delay;
  cfg.telemetry.drop_probability = S(0.05);
  const quadftc::VehicleParams<S> v = quadftc::presets::paper_testbed<S>();
  quadftc::IndiGains<S> g = quadftc::presets::tuned_indi<S>();
  g.telemetry_delay_steps = told_delay;
  g.identify_telemetry_delay = identify;
  const quadftc::IndiAttitude<S> indi(v, g, quadftc::plus_mixer<S>(v), sim::law_options<S>(true),
                                      quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_indi_adaptation<S>());
  sim::ClosedLoop<S, quadftc::IndiAttitude<S>> loop(cfg, indi);
  IndiDelayOutcome o;
  const long n = loop.step_count();
  for (long k = 0; k < n; ++k) {
    const sim::StepRecord<S> r = loop.step();
    if (loop.controller().telemetry_delay_steps() != o.delay_steps) {
      o.delay_steps = loop.controller().telemetry_delay_steps();
      o.delay_since_s = r.t_s;
    }
  }
  o.lag_scale = loop.controller().motor_lag_scale();
  o.finite = !loop.ever_non_finite();
  return o;
}

TEST(FaultClosedLoop, IndiIdentifiesTheTelemetryDelayFromTheReplies) {
  for (int delay = 0; delay <= 4; ++delay) {
    const int told = (delay + 2) % 5;
    const IndiDelayOutcome i = fly_indi_delay(delay, told, true);
    const IndiDelayOutcome u = fly_indi_delay(delay, told, false);
    const IndiDelayOutcome t = fly_indi_delay(delay, delay, true);
    std::printf("INDI, delay %d, told %d: delay %d from %.3f s, lag factor %.2f; not identified: delay %d, lag factor "
                "%.2f; told the plant's: delay %d, lag factor %.2f\n",
                delay, told, i.delay_steps, i.delay_since_s, i.lag_scale, u.delay_steps, u.lag_scale, t.delay_steps,
                t.lag_scale);
    EXPECT_TRUE(i.finite && u.finite && t.finite);
    EXPECT_EQ(i.delay_steps, delay);
    EXPECT_LE(i.delay_since_s, S(2));
    EXPECT_EQ(t.delay_steps, delay);
    EXPECT_EQ(u.delay_steps, told);
    // The plant's lag is 2.5 times the model's: found within 10 % with the delay told and
    // with the delay identified (measured 2.44-2.46); against the wrong delay it is not.
    EXPECT_NEAR(t.lag_scale, S(2.5), S(0.25));
    EXPECT_NEAR(i.lag_scale, S(2.5), S(0.25));
    EXPECT_GT(std::abs(u.lag_scale - S(2.5)), S(0.5));
  }
}

// docs/theory.md §11.8: no fault, the campaign's altitude hold, 6 s, with the IMU noise of the
// sensor model (scale 1) and three times it. Measured: the largest rotor estimate of the run
// and the yaw row's learnt measurement variance at the end, with the noise learnt (default)
// and with it fixed at the nominal stds (noise_adapt_time_s = 0).
struct NoiseOutcome {
  S max_estimate = 0;
  S yaw_variance = 0;
  int detections = 0;
};

NoiseOutcome fly_noise(S noise_scale, S adapt_time_s, unsigned seed) {
  sim::Scenario<S> sc = sim::make_scenario<S>(sim::ScenarioId::exp1, S(3), S(6));
  sc.faults.rotor[0] = sim::RotorFault<S>{};
  sim::SimConfig<S> cfg = sim::default_config<S>(sc, seed);
  cfg.altitude_loop = true;
  cfg.mismatch.imu_noise_scale = noise_scale;
  quadftc::FaultEstimatorParams<S> est;
  est.noise_adapt_time_s = adapt_time_s;
  sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>> loop = composite_altitude_loop(cfg, est);
  NoiseOutcome o;
  const long n = loop.step_count();
  for (long k = 0; k < n; ++k) {
    (void)loop.step();
    const auto& f = loop.controller().fault_report();
    o.max_estimate = std::max({o.max_estimate, f.theta.maxCoeff(), f.theta_drag.maxCoeff()});
    if (f.detected != 0u) ++o.detections;
  }
  o.yaw_variance = loop.controller().estimator().noise_variance()(3);
  return o;
}

TEST(FaultClosedLoop, LearntMeasurementNoiseKeepsHealthyEstimatesSmall) {
  const S nominal = quadftc::FaultEstimatorParams<S>{}.torque_noise_std * quadftc::FaultEstimatorParams<S>{}.torque_noise_std;
  for (const unsigned seed : {1u, 2u}) {
    const NoiseOutcome learnt = fly_noise(S(3), S(0.5), seed);
    const NoiseOutcome fixed = fly_noise(S(3), S(0), seed);
    const NoiseOutcome quiet = fly_noise(S(1), S(0.5), seed);
    std::printf("seed %u, 3x IMU noise: largest estimate %.4f learnt, %.4f fixed; yaw-row variance %.3g (3x) %.3g (1x),"
                " nominal %.3g; detections %d / %d\n",
                seed, learnt.max_estimate, fixed.max_estimate, learnt.yaw_variance, quiet.yaw_variance, nominal,
                learnt.detections, fixed.detections);
    // Fixed noise stds are the reference: the learnt ones must do clearly better. The campaign's
    // limit for a healthy rotor is 0.03; before the jump test waited for the learnt noise
    // (docs/theory.md §11.19), seed 2 reached 0.049 in the 0.3 s after the start-up window.
    EXPECT_LT(learnt.max_estimate, S(0.75) * fixed.max_estimate);
    EXPECT_LE(learnt.max_estimate, S(0.03));
    EXPECT_EQ(learnt.detections, 0);
    // 9x the sensor noise variance must show in the learnt variance (well above the 1x run's),
    // which never goes below nominal. No upper bound: in closed loop the noise also moves the
    // vehicle, and the model errors grow with that motion (measured: 10.6x for seed 1).
    EXPECT_GT(learnt.yaw_variance, S(3) * quiet.yaw_variance);
    EXPECT_GE(quiet.yaw_variance, nominal);
  }
}

// A minute of quiet hover before the fault (docs/theory.md §11.12). The campaign's runs put
// the fault at 3 s; a flight hovers for minutes first. Before the yaw row's common mode and its
// anchor, the filter's thrust parts drifted together against c under the gyro noise (mean -0.10
// and c 0.904 at 60 s in this run, the -0.9 bound and no detection at 180 s).
TEST(FaultClosedLoop, AMinuteOfHoverLeavesTheCommonModeAndAFaultAfterItIsFound) {
  std::array<Vec4<S>, 2> fault{Vec4<S>::Ones(), Vec4<S>::Ones()};
  fault[0](0) = fault[1](0) = S(0.8);  // rotor 1, the paper's Exp. 1
  const SplitOutcome o = fly_split(fault, S(60));
  std::printf("at 60 s: filter thrust parts' mean %.4f, c %.4f; detection %.3f s after; from onset + 0.5 s: "
              "rotor 1 within %.4f, healthy <= %.4f, false detections %d\n",
              o.mean_before, o.scale_before, o.detect_s, o.worst_thrust_error, o.max_healthy, o.false_detections);
  EXPECT_LE(std::abs(o.mean_before), S(0.02));
  EXPECT_LE(std::abs(o.scale_before - S(1)), S(0.02));
  EXPECT_LE(o.detect_s, S(0.1));  // the campaign's detection target
  EXPECT_EQ(o.false_detections, 0);
  EXPECT_LE(o.worst_thrust_error, S(0.03));
  EXPECT_LE(o.max_healthy, S(0.03));
}

}  // namespace

namespace {
struct IntermittentOutcome {
  int switches = 0;
  S worst_on = 0, worst_off = 0, healthy = 0;
  bool finite = false;
};
// Rotor `rotor` (0-3) at alpha = beta = a, 0.5 s on / 0.5 s off from 3 s, altitude hold, the
// composite law: the report's error on that rotor 0.5 s after every switch (the last step of
// each phase), split by phase, and the largest estimate on a healthy rotor.
IntermittentOutcome fly_intermittent(int rotor, S a, unsigned seed, S duration_s) {
  sim::Scenario<S> sc{};
  sc.name = "intermittent";
  sc.duration_s = duration_s;
  const auto u = static_cast<std::size_t>(rotor);
  sc.faults.rotor[u] = sim::intermittent_fault<S>(S(3), S(0.5), S(0.5), a, a);
  sc.fault_time_s = S(3);
  sim::SimConfig<S> cfg = sim::default_config<S>(sc, seed);
  cfg.altitude_loop = true;
  sim::ClosedLoop<S, quadftc::AdaptiveFtc<S>> loop(
      cfg, sim::make_adaptive<S>(false, true, quadftc::AdaptationMethod::composite));
  IntermittentOutcome o;
  const long n = loop.step_count();
  for (long k = 0; k < n; ++k) {
    const sim::StepRecord<S> r = loop.step();
    const auto& f = loop.controller().fault_report();
    for (int s = 0; s < 4; ++s) {
      if (s != rotor) o.healthy = std::max(o.healthy, f.theta(s));
    }
    const long ms = k + 1;
    if (ms > 3000 && ms % 500 == 499) {
      ++o.switches;
      const S e = std::abs(f.theta(rotor) - (S(1) - r.alpha(rotor)));
      S& worst = r.alpha(rotor) < S(1) ? o.worst_on : o.worst_off;
      worst = std::max(worst, e);
    }
  }
  o.finite = !loop.ever_non_finite();
  std::printf("intermittent rotor %d at %.2f, seed %u: %d switches; 0.5 s after each, error %.4f (faulted) / %.4f "
              "(healed); healthy <= %.4f\n",
              rotor + 1, static_cast<double>(a), seed, o.switches, static_cast<double>(o.worst_on),
              static_cast<double>(o.worst_off), static_cast<double>(o.healthy));
  return o;
}
// Finite, every switch seen, both phases within 0.03 of the truth 0.5 s after each switch,
// the healthy rotors within 0.03 throughout.
void expect_followed(const IntermittentOutcome& o, int switches) {
  EXPECT_TRUE(o.finite);
  EXPECT_EQ(o.switches, switches);
  EXPECT_LE(o.worst_on, S(0.03));
  EXPECT_LE(o.worst_off, S(0.03));
  EXPECT_LE(o.healthy, S(0.03));
}
}  // namespace

// docs/theory.md §11.14: an intermittent fault (rotor 1 at alpha = beta = 0.8, 0.5 s on /
// 0.5 s off from 3 s, altitude hold) is followed both ways: 0.5 s after every switch the
// report's estimate of rotor 1 is within 0.03 of the truth, and the healthy rotors stay
// <= 0.03. With the mean-zero anchor of §11.12 each switch pushed every estimate up along the
// c-theta ridge: 0.5 s after a heal the estimate was up to 0.053.
TEST(FaultClosedLoop, IntermittentFaultIsFollowedBothWays) {
  expect_followed(fly_intermittent(0, S(0.8), 1u, S(9)), 12);
}

// docs/theory.md §11.20: a 10 % intermittent loss of rotor 3 (seed 1, 10 s). No single
// sample's innovation reaches jump_threshold at these switches, and each switch used to move
// c and the torque bias a little further along the direction a steady hover cannot tell from
// rotor 3's fault: the estimate at the end of each healthy phase rose by about 0.011 a cycle,
// and 0.5 s after a switch the error reached 0.050 in both phases. The sustained-jump test
// and the nuisance hold keep both phases within 0.03 at every switch (0.005 measured).
TEST(FaultClosedLoop, SmallIntermittentFaultDoesNotRatchetTheNuisances) {
  expect_followed(fly_intermittent(2, S(0.9), 1u, S(10)), 14);
}
