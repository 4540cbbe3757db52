#pragma once
// The ESC-telemetry options quadftc-sim and quadftc-campaign share (docs/simulation.md, "ESC
// telemetry as it arrives"): --esc-telemetry and, only with it, how the replies arrive.

#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "quadftc/sim/closed_loop.hpp"

namespace quadftc::cli {

struct TelemetryOptions {
  bool enabled = false;          ///< SimConfig::esc_telemetry
  std::string model = "ideal";   ///< ideal or dshot (TelemetryParams::dshot)
  quadftc::sim::TelemetryParams<double> params{};
  bool delay_untold = false;     ///< the laws are told no delay (they identify it)
};

/// Adds --esc-telemetry (help text `what`) and the options that need it.
inline void add_telemetry_options(CLI::App& app, TelemetryOptions& t, const std::string& what) {
  CLI::Option* esc = app.add_flag("--esc-telemetry", t.enabled, what);
  app.add_option("--telemetry-model", t.model,
                 "ideal (exact speeds) or dshot (the bidirectional-DShot reply's resolution; docs/simulation.md)")
      ->check(CLI::IsMember({"ideal", "dshot"}))
      ->needs(esc);
  app.add_option("--motor-pole-pairs", t.params.pole_pairs, "pole pairs of the motors (eRPM per rpm) for dshot")
      ->check(CLI::Range(1, 32))
      ->needs(esc);
  app.add_option("--telemetry-delay", t.params.delay_steps,
                 "control periods between a speed and its reading (0-4); the laws are told it")
      ->check(CLI::Range(0, quadftc::sim::kMaxTelemetryDelaySteps))
      ->needs(esc);
  app.add_flag("--telemetry-delay-untold", t.delay_untold,
               "tell the laws no delay: they identify it from the replies (docs/theory.md §11.23)")
      ->needs(esc);
  app.add_option("--telemetry-drop", t.params.drop_probability, "probability that a rotor's reply is lost, per step")
      ->check(CLI::Range(0.0, 1.0))
      ->needs(esc);
}

/// The parameters for SimConfig::telemetry, in the loop's scalar.
template <typename S>
[[nodiscard]] inline quadftc::sim::TelemetryParams<S> telemetry_params(const TelemetryOptions& t) {
  quadftc::sim::TelemetryParams<S> p;
  p.dshot = t.model == "dshot";
  p.pole_pairs = t.params.pole_pairs;
  p.delay_steps = t.params.delay_steps;
  p.drop_probability = static_cast<S>(t.params.drop_probability);
  return p;
}

/// The delay the laws are told (FlightComputer::telemetry_delay_steps): 0 without telemetry
/// or with --telemetry-delay-untold.
[[nodiscard]] inline int told_delay_steps(const TelemetryOptions& t) {
  return t.enabled && !t.delay_untold ? t.params.delay_steps : 0;
}

/// metrics.json / campaign.json "telemetry".
template <typename S>
[[nodiscard]] inline nlohmann::ordered_json telemetry_json(const quadftc::sim::TelemetryParams<S>& p) {
  return {{"model", p.dshot ? "dshot" : "ideal"},
          {"pole_pairs", p.pole_pairs},
          {"delay_steps", p.delay_steps},
          {"drop_probability", static_cast<double>(p.drop_probability)}};
}

}  // namespace quadftc::cli
