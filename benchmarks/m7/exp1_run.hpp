#pragma once
// The closed-loop exp1 run (docs/reproduction.md: alpha1 = beta1 = 0.8 at t_af = 5 s, 15 s, tuned
// preset, attitude-loop mode, Madgwick in the loop, seed 1), shared by the emulated-M7
// image (exp1_main.cpp) and the host program (benchmarks/host/exp1_host.cpp), and its
// metrics as one JSON line formatted by hand, so both print exactly the same way.

#include <cstdint>

#include "quadftc/sim/closed_loop.hpp"
#include "quadftc/sim/controllers.hpp"
#include "quadftc/sim/scenario.hpp"
#include "text_line.hpp"

namespace exp1 {

constexpr std::uint64_t seed = 1u;

struct Result {
  float fault_time_s;
  float peak_tilt_deg_after_fault;
  float rms_tilt_deg;
  float max_abs_yaw_drift_deg;
  float recovery_time_s;  ///< negative when the tilt never settled
  float saturated_fraction;
  bool diverged;
  float theta_rho_hat[4];
  float theta_kappa_hat[4];
  std::uint32_t steps;
};

/// The adaptive FTC of eqs. (28)-(34) with the tuned preset, attitude-loop mode.
inline quadftc::AdaptiveFtc<float> make_controller() noexcept {
  return quadftc::sim::make_adaptive<float>(false, false);
}

inline const char* controller_name() noexcept { return "adaptive"; }

/// Runs the scenario to its end (15,000 control steps).
inline Result run() noexcept {
  using namespace quadftc::sim;
  const Scenario<float> scenario = make_scenario<float>(ScenarioId::exp1);
  const SimConfig<float> config = default_config<float>(scenario, seed);
  auto controller = make_controller();
  ClosedLoop<float, decltype(controller)> loop(config, controller);
  for (long k = 0; k < loop.step_count(); ++k) static_cast<void>(loop.step());

  const MetricsAccumulator<float>& m = loop.metrics();
  Result r{};
  r.fault_time_s = m.fault_time_s();
  r.peak_tilt_deg_after_fault = m.peak_tilt_deg();
  r.rms_tilt_deg = m.rms_tilt_deg();
  r.max_abs_yaw_drift_deg = m.max_abs_yaw_drift_deg();
  r.recovery_time_s = m.recovered() ? m.recovery_time_s() : -1.0f;
  r.saturated_fraction = m.saturated_fraction();
  r.diverged = m.diverged();
  const quadftc::Vec4<float> rho = loop.theta_rho_hat();
  const quadftc::Vec4<float> kappa = loop.theta_kappa_hat();
  for (int s = 0; s < 4; ++s) {
    r.theta_rho_hat[s] = rho(s);
    r.theta_kappa_hat[s] = kappa(s);
  }
  r.steps = m.steps();
  return r;
}

/// `"key": value` with 6 decimals, and `, ` after it unless `last`.
inline void field(TextLine& line, const char* key, float value, bool last = false) {
  line.text("\"").text(key).text("\": ").fixed(value, 6).text(last ? "" : ", ");
}

inline void array4(TextLine& line, const char* key, const float (&v)[4]) {
  line.text("\"").text(key).text("\": [");
  for (int s = 0; s < 4; ++s) line.fixed(v[s], 6).text(s < 3 ? ", " : "], ");
}

/// One JSON line; recovery_time_s is null when the tilt never settled.
inline void format(const Result& r, const char* platform, TextLine& line) {
  line.clear();
  line.text("{\"scenario\": \"exp1\", \"controller\": \"").text(controller_name());
  line.text("\", \"preset\": \"tuned\", \"platform\": \"").text(platform).text("\", ");
  field(line, "fault_time_s", r.fault_time_s);
  field(line, "peak_tilt_deg_after_fault", r.peak_tilt_deg_after_fault);
  field(line, "rms_tilt_deg", r.rms_tilt_deg);
  field(line, "max_abs_yaw_drift_deg", r.max_abs_yaw_drift_deg);
  if (r.recovery_time_s < 0.0f) {
    line.text("\"recovery_time_s\": null, ");
  } else {
    field(line, "recovery_time_s", r.recovery_time_s);
  }
  field(line, "saturated_fraction", r.saturated_fraction);
  line.text("\"diverged\": ").text(r.diverged ? "true" : "false").text(", ");
  array4(line, "theta_rho_hat", r.theta_rho_hat);
  array4(line, "theta_kappa_hat", r.theta_kappa_hat);
  line.text("\"steps\": ").u32(r.steps).text("}\n");
}

}  // namespace exp1
