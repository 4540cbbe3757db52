#pragma once
/// @file sim/controllers.hpp
/// @brief The three controllers of the comparison (adaptive FTC, nominal backstepping,
/// PID) built for the simulated testbed from the `paper` or `tuned` presets.
///
/// Conventions: the paper's "+" frame and Table 1 (presets.hpp); attitude mode of
/// Section 4 unless `altitude` is set (ControlMode::altitude_attitude).

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/controller.hpp"
#include "quadftc/indi.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

template <typename Scalar>
[[nodiscard]] inline BacksteppingOptions<Scalar> law_options(bool altitude) noexcept {
  BacksteppingOptions<Scalar> o{};
  o.mode = altitude ? ControlMode::altitude_attitude : ControlMode::attitude;
  return o;
}

/// Nominal backstepping, eqs. (25)-(26), allocated with the healthy mixer.
template <typename Scalar>
[[nodiscard]] inline NominalBackstepping<Scalar> make_nominal(bool paper, bool altitude) noexcept {
  const VehicleParams<Scalar> v = presets::paper_testbed<Scalar>();
  return NominalBackstepping<Scalar>(v, paper ? presets::paper_gains<Scalar>() : presets::tuned_gains<Scalar>(),
                                     plus_mixer<Scalar>(v), law_options<Scalar>(altitude));
}

/// What the laws are told about the flight computer they run on (the defaults: replies of
/// this instant, the estimator corrected every step).
struct FlightComputer {
  int telemetry_delay_steps = 0;  ///< FaultEstimatorParams / IndiGains::telemetry_delay_steps
  int correction_interval = 1;    ///< FaultEstimatorParams::correction_interval
};

/// Adaptive FTC, eqs. (28)-(34): Table 2 (`paper`) or the tuned gains and adaptation
/// rates, with the library's default saturation policy (estimates of saturated rotors held).
/// `method`: the paper's tracking-error gradient law (default) or the composite law that
/// adds the fault estimator's prediction error (docs/theory.md §9).
/// `computer`: the estimator's telemetry delay and correction interval.
template <typename Scalar>
[[nodiscard]] inline AdaptiveFtc<Scalar> make_adaptive(bool paper, bool altitude,
                                                       const AdaptationGains<Scalar>& adaptation,
                                                       AdaptationMethod method = AdaptationMethod::gradient,
                                                       FaultModel model = FaultModel::coupled,
                                                       const FlightComputer& computer = {}) noexcept {
  const VehicleParams<Scalar> v = presets::paper_testbed<Scalar>();
  AdaptiveOptions<Scalar> options{};
  options.method = method;
  options.estimator.model = model;
  options.estimator.telemetry_delay_steps = computer.telemetry_delay_steps;
  options.estimator.correction_interval = computer.correction_interval;
  return AdaptiveFtc<Scalar>(v, paper ? presets::paper_gains<Scalar>() : presets::tuned_gains<Scalar>(), adaptation,
                             plus_mixer<Scalar>(v), law_options<Scalar>(altitude), options);
}
template <typename Scalar>
[[nodiscard]] inline AdaptiveFtc<Scalar> make_adaptive(bool paper, bool altitude,
                                                       AdaptationMethod method = AdaptationMethod::gradient) noexcept {
  return make_adaptive<Scalar>(paper, altitude,
                               paper ? presets::paper_adaptation<Scalar>() : presets::tuned_adaptation<Scalar>(),
                               method);
}

/// Upper bound of the estimate set (0 for controllers without estimates, has_estimates_v).
template <typename Scalar, typename Controller>
[[nodiscard]] inline Scalar controller_theta_max(const Controller& c) noexcept {
  return estimates_of<Scalar>(c).theta_max;
}

/// PID baseline (the paper's Fig. 11), allocated with the healthy mixer. The paper does not
/// publish its PID gains, so both presets use presets::tuned_pid (the same linear bandwidth
/// as the tuned backstepping gains, docs/theory.md).
template <typename Scalar>
[[nodiscard]] inline PidAttitude<Scalar> make_pid(bool altitude) noexcept {
  const VehicleParams<Scalar> v = presets::paper_testbed<Scalar>();
  return PidAttitude<Scalar>(v, presets::tuned_pid<Scalar>(), plus_mixer<Scalar>(v), law_options<Scalar>(altitude));
}

/// INDI (indi.hpp) with presets::tuned_indi, G from the healthy mixer; `adaptive`: the G
/// estimate of adaptive INDI (presets::tuned_indi_adaptation). U from the tuned
/// backstepping altitude gains, as the other laws. `computer`: its telemetry delay
/// (IndiGains::telemetry_delay_steps).
template <typename Scalar>
[[nodiscard]] inline IndiAttitude<Scalar> make_indi(bool altitude, bool adaptive,
                                                    const FlightComputer& computer = {}) noexcept {
  const VehicleParams<Scalar> v = presets::paper_testbed<Scalar>();
  IndiGains<Scalar> g = presets::tuned_indi<Scalar>();
  g.telemetry_delay_steps = computer.telemetry_delay_steps;
  return IndiAttitude<Scalar>(v, g, plus_mixer<Scalar>(v), law_options<Scalar>(altitude),
                              presets::tuned_gains<Scalar>(),
                              adaptive ? presets::tuned_indi_adaptation<Scalar>() : indi_no_adaptation<Scalar>());
}

/// Adaptive INDI with the library's FaultEstimator (default FaultEstimatorParams but the
/// computer's telemetry delay and correction interval): G follows
/// the estimator's report, no NLMS.
template <typename Scalar>
[[nodiscard]] inline IndiAttitude<Scalar, Estimation::fault_estimator> make_indi_estimator(
    bool altitude, const FlightComputer& computer = {}) noexcept {
  const VehicleParams<Scalar> v = presets::paper_testbed<Scalar>();
  IndiGains<Scalar> g = presets::tuned_indi<Scalar>();
  g.telemetry_delay_steps = computer.telemetry_delay_steps;
  FaultEstimatorParams<Scalar> e{};
  e.telemetry_delay_steps = computer.telemetry_delay_steps;
  e.correction_interval = computer.correction_interval;
  return IndiAttitude<Scalar, Estimation::fault_estimator>(v, g, plus_mixer<Scalar>(v), law_options<Scalar>(altitude),
                                                           presets::tuned_gains<Scalar>(), indi_no_adaptation<Scalar>(),
                                                           e);
}

}  // namespace quadftc::sim
