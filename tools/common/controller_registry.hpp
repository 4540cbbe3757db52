#pragma once
// The controllers the desktop CLIs (quadftc-sim, quadftc-campaign) can fly, as one table.
//
// Each row names a controller and builds it from the common settings; the result is a
// std::variant of the library's law types, and the caller std::visit()s it once per run to
// instantiate sim::ClosedLoop<Scalar, Law> (the loop itself stays statically typed and
// allocation-free). To add a controller: add its type to AnyController and one row to
// controller_table(); both CLIs, their --help and the campaign's default list pick it up.
//
// "adaptive" is quadftc::AdaptiveFtc with the composite law (AdaptationMethod::composite: the
// gradient of eqs. (28)-(34) plus the fault estimator's prediction error, docs/theory.md §9);
// "adaptive-gradient" is the paper's tracking-error gradient law alone (PaperAdaptiveFtc's method).
// Both carry the fault estimator, so both report a FaultReport. "adaptive-independent" is the
// composite law with the estimator's independent model (alpha and beta separately, docs/theory.md §11.4).

#include <array>
#include <cstddef>
#include <string>
#include <variant>

#include "quadftc/sim/controllers.hpp"

namespace quadftc::cli {

/// What every controller is built from.
struct ControllerSettings {
  bool paper_preset = false;  ///< Table 2 gains (true) or the tuned ones
  bool altitude = false;      ///< ControlMode::altitude_attitude
  double sigma_rho = -1.0;    ///< < 0: the preset's adaptation gain (all rotors)
  double sigma_kappa = -1.0;
  sim::FlightComputer computer{};  ///< ESC replies' delay the laws compensate, the estimator's correction interval
};

template <typename S>
using AnyController = std::variant<AdaptiveFtc<S>, NominalBackstepping<S>, PidAttitude<S>, IndiAttitude<S>,
                                   IndiAttitude<S, Estimation::fault_estimator>>;

template <typename S>
struct ControllerRow {
  const char* name;
  const char* description;
  bool estimates;  ///< reports per-rotor fault estimates
  AnyController<S> (*make)(const ControllerSettings&);
};

namespace detail {
template <typename S>
AnyController<S> make_adaptive_with(const ControllerSettings& s, AdaptationMethod method,
                                    FaultModel model = FaultModel::coupled) {
  AdaptationGains<S> a = s.paper_preset ? presets::paper_adaptation<S>() : presets::tuned_adaptation<S>();
  for (std::size_t r = 0; r < 4; ++r) {
    if (s.sigma_rho >= 0.0) a.sigma_rho[r] = static_cast<S>(s.sigma_rho);
    if (s.sigma_kappa >= 0.0) a.sigma_kappa[r] = static_cast<S>(s.sigma_kappa);
  }
  return sim::make_adaptive<S>(s.paper_preset, s.altitude, a, method, model, s.computer);
}
template <typename S>
AnyController<S> make_composite_adaptive(const ControllerSettings& s) {
  return make_adaptive_with<S>(s, AdaptationMethod::composite);
}
template <typename S>
AnyController<S> make_independent_adaptive(const ControllerSettings& s) {
  return make_adaptive_with<S>(s, AdaptationMethod::composite, FaultModel::independent);
}
template <typename S>
AnyController<S> make_gradient_adaptive(const ControllerSettings& s) {
  return make_adaptive_with<S>(s, AdaptationMethod::gradient);
}
template <typename S>
AnyController<S> make_nominal(const ControllerSettings& s) {
  return sim::make_nominal<S>(s.paper_preset, s.altitude);
}
template <typename S>
AnyController<S> make_pid(const ControllerSettings& s) {
  return sim::make_pid<S>(s.altitude);
}
template <typename S>
AnyController<S> make_indi(const ControllerSettings& s) {
  return sim::make_indi<S>(s.altitude, false, s.computer);
}
template <typename S>
AnyController<S> make_indi_adaptive(const ControllerSettings& s) {
  return sim::make_indi<S>(s.altitude, true, s.computer);
}
template <typename S>
AnyController<S> make_indi_estimator(const ControllerSettings& s) {
  return sim::make_indi_estimator<S>(s.altitude, s.computer);
}
}  // namespace detail

/// The table (order: the campaign's default order).
template <typename S>
[[nodiscard]] inline const std::array<ControllerRow<S>, 8>& controller_table() {
  static const std::array<ControllerRow<S>, 8> table{{
      {"adaptive", "adaptive FTC, composite law (eqs. 28-34 plus the fault estimator's prediction error)", true,
       &detail::make_composite_adaptive<S>},
      {"adaptive-gradient", "adaptive FTC, the paper's tracking-error gradient law (eqs. 28-34)", true,
       &detail::make_gradient_adaptive<S>},
      {"nominal", "nominal backstepping (eqs. 25-26)", false, &detail::make_nominal<S>},
      {"pid", "PID baseline (presets::tuned_pid)", false, &detail::make_pid<S>},
      {"indi", "INDI, G from the healthy mixer (indi.hpp, presets::tuned_indi)", false, &detail::make_indi<S>},
      {"indi-adaptive", "adaptive INDI, NLMS effectiveness estimate (presets::tuned_indi_adaptation)", true,
       &detail::make_indi_adaptive<S>},
      {"indi-estimator", "adaptive INDI, G from the fault estimator's report (fault_estimator.hpp)", true,
       &detail::make_indi_estimator<S>},
      {"adaptive-independent",
       "adaptive FTC, composite law, estimator with thrust and drag separately (FaultModel::independent)", true,
       &detail::make_independent_adaptive<S>},
  }};
  return table;
}

/// Row of a controller name, or nullptr.
template <typename S>
[[nodiscard]] inline const ControllerRow<S>* find_controller(const std::string& name) {
  for (const auto& row : controller_table<S>())
    if (name == row.name) return &row;
  return nullptr;
}

/// "adaptive, adaptive-gradient, nominal, pid" (for messages).
[[nodiscard]] inline std::string controller_names() {
  std::string out;
  for (const auto& row : controller_table<double>()) {
    if (!out.empty()) out += ", ";
    out += row.name;
  }
  return out;
}

}  // namespace quadftc::cli
