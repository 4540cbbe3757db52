// quadftc-campaign: fly a grid of fault cases with every registered controller and write one
// record per run to DIR/campaign.json (docs/reproduction.md, campaign section; the grid is
// described there and built in make_grid below).
//
//   quadftc-campaign --grid smoke|quick|full --out DIR [--jobs N] [--controllers a,b,...]
//                    [--scalar float|double] [--series]
//
// Every run is one sim::ClosedLoop; the loop, the plant, the faults, the mismatch and the
// metrics are the simulator's (sim/include/quadftc/sim/); this file builds the grid, runs it
// on a thread pool and formats the records.

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "controller_registry.hpp"
#include "guarded_main.hpp"
#include "lag_error.hpp"
#include "telemetry_options.hpp"
#include "quadftc/fault_estimator.hpp"
#include "quadftc/sim/closed_loop.hpp"

namespace {

using quadftc::sim::ModelMismatch;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Timing of every grid run [s]: released in hover, fault at kOnset, rms over [onset, onset + 5].
constexpr double kOnset_s = 3.0;
constexpr double kDuration_s = 9.0;
constexpr double kRmsWindow_s = 5.0;
constexpr double kRecoveryBand_deg = 1.0;

struct Case {
  std::string scenario;     // family: healthy, single-rotor, attitude-only, mismatch, exp1, exp2
  std::string controller;
  bool altitude = true;     // altitude_attitude mode (every controller with the same altitude hold)
  int rotor = 0;            // faulted rotor 1-4 (0: none; exp2: the first)
  double alpha = 1.0;       // final factors on `rotor`
  double beta = 1.0;
  double severity = 1.0;    // the grid's severity s (alpha or beta equals s)
  std::string split = "none";  // equal (alpha = beta), thrust (alpha < beta), drag (beta < alpha)
  std::string shape = "none";  // step, ramp, intermittent
  std::string onset = "hover"; // hover, manoeuvre
  std::string mismatch = "none";
  ModelMismatch<double> mm{};
  std::uint64_t seed = 1;
  bool second_rotor = false;   // exp2: rotor 2 at 0.9 as well
  bool series = false;         // write a time-series CSV
  bool aided = false;          // the filter gets the plant's acceleration (SimConfig::aided_attitude)
  int estimator_interval = 1;  // FaultEstimatorParams::correction_interval
  quadftc::cli::TelemetryOptions telemetry{};  // SimConfig::esc_telemetry and SimConfig::telemetry
  bool motor_site = false;     // the faults act on the motors (SimConfig::fault_site)
};

// ===== Fault-report adapter: where the per-rotor estimates and detections come from =====
// Controllers with a fault estimator (quadftc::detail::has_fault_estimator: the adaptive laws)
// give the StepRecord's FaultReport (fault_estimator.hpp): theta, theta_drag as the thrust and
// drag losses (1 - alpha_hat, 1 - beta_hat) and its detected mask (threshold, hysteresis and
// persistence of the estimator). Controllers with estimates but no fault estimator
// (indi-adaptive) give StepResult's theta_rho_hat / theta_kappa_hat and a stand-in threshold
// detector on them: rotor s is flagged when max(theta_rho_hat_s, theta_kappa_hat_s) > 0.10 and
// cleared below 0.05. campaign.json "detection" (kDetectionSource) says so.
constexpr const char* kDetectionSource =
    "FaultReport (theta, theta_drag, detected) for controllers with a fault estimator; "
    "threshold on theta_hat (set > 0.10, clear < 0.05) for the others";
struct EstimateView {
  std::array<double, 4> thrust_loss{};  // 1 - alpha_hat
  std::array<double, 4> drag_loss{};    // 1 - beta_hat
  std::uint8_t detected = 0u;
  std::uint8_t low_confidence = 0u;  // FaultReport::low_confidence (estimators only)
};
class EstimateAdapter {
 public:
  template <class Law, typename S>
  EstimateView update(const quadftc::sim::StepRecord<S>& r) {
    EstimateView v;
    if constexpr (quadftc::detail::has_fault_estimator<Law>::value) {
      for (int s = 0; s < 4; ++s) {
        v.thrust_loss[static_cast<std::size_t>(s)] = static_cast<double>(r.fault.theta(s));
        v.drag_loss[static_cast<std::size_t>(s)] = static_cast<double>(r.fault.theta_drag(s));
      }
      v.detected = r.fault.detected;
      v.low_confidence = r.fault.low_confidence;
      return v;
    } else {
      for (int s = 0; s < 4; ++s) {
        v.thrust_loss[static_cast<std::size_t>(s)] = static_cast<double>(r.theta_rho_hat(s));
        v.drag_loss[static_cast<std::size_t>(s)] = static_cast<double>(r.theta_kappa_hat(s));
        const double e = std::max(v.thrust_loss[static_cast<std::size_t>(s)], v.drag_loss[static_cast<std::size_t>(s)]);
        const auto bit = static_cast<std::uint8_t>(1u << s);
        if (e > 0.10) flags_ = static_cast<std::uint8_t>(flags_ | bit);
        if (e < 0.05) flags_ = static_cast<std::uint8_t>(flags_ & ~bit);
      }
      v.detected = flags_;
      return v;
    }
  }

 private:
  std::uint8_t flags_ = 0u;
};
// ===== end of the adapter =====

struct Record {
  bool finite = false;
  bool recovered = false;
  double peak_tilt_deg = kNaN;
  double rms_tilt_deg = kNaN;
  double recovery_time_s = kNaN;
  double altitude_loss_m = kNaN;
  double est_error_faulted = kNaN;         // at the end of the run
  double est_error_faulted_0p5s = kNaN;    // 0.5 s after onset
  double est_error_thrust_0p5s = kNaN;     // the same, thrust parts alone
  double est_error_drag_0p5s = kNaN;       // the same, drag parts alone
  bool drag_low_confidence_0p5s = false;   // then, every faulted rotor's drag part reported low confidence
  double est_lag_error = kNaN;             // from onset + 0.5 s: thrust parts against the truth's last 0.5 s
  double max_est_healthy = kNaN;           // largest estimate on a never-faulted rotor, whole run
  double detect_time_s = kNaN;             // onset -> the faulted rotor flagged
  int false_detections = 0;                // rising flags on never-faulted rotors, or before onset
  double saturated_fraction = kNaN;
  double max_yaw_drift_deg = kNaN;
  std::string series_file;
};

template <typename S>
quadftc::sim::RotorFault<S> fault_of(const Case& c, double alpha, double beta) {
  const S t = static_cast<S>(kOnset_s);
  if (c.shape == "ramp") return quadftc::sim::ramp_fault<S>(t, S(1), static_cast<S>(alpha), static_cast<S>(beta));
  if (c.shape == "intermittent")
    return quadftc::sim::intermittent_fault<S>(t, S(0.5), S(0.5), static_cast<S>(alpha), static_cast<S>(beta));
  return quadftc::sim::step_fault<S>(t, static_cast<S>(alpha), static_cast<S>(beta));
}

template <typename S>
quadftc::sim::SimConfig<S> config_of(const Case& c) {
  quadftc::sim::Scenario<S> sc{};
  sc.name = c.scenario.c_str();
  sc.duration_s = static_cast<S>(kDuration_s);
  if (c.rotor >= 1) {
    sc.faults.rotor[static_cast<std::size_t>(c.rotor - 1)] = fault_of<S>(c, c.alpha, c.beta);
    if (c.second_rotor) sc.faults.rotor[1] = fault_of<S>(c, 0.9, 0.9);
    sc.fault_time_s = static_cast<S>(kOnset_s);
  }
  if (c.onset == "manoeuvre") {
    // Roll to 10 deg over [onset - 0.5, onset + 0.5], hold 1 s, back to level by onset + 2.5.
    const S d2r = quadftc::Constants<S>::deg_to_rad();
    const double t[] = {kOnset_s - 0.5, kOnset_s + 0.5, kOnset_s + 1.5, kOnset_s + 2.5};
    const double roll[] = {0.0, 10.0, 10.0, 0.0};
    for (int i = 0; i < 4; ++i) {
      auto& k = sc.setpoint.knots[static_cast<std::size_t>(i)];
      k.t_s = static_cast<S>(t[i]);
      k.roll_rad = static_cast<S>(roll[i]) * d2r;
    }
    sc.setpoint.knot_count = 4;
  }
  auto cfg = quadftc::sim::default_config<S>(sc, c.seed);
  cfg.altitude_loop = c.altitude;
  cfg.aided_attitude = c.aided;
  cfg.esc_telemetry = c.telemetry.enabled;
  cfg.telemetry = quadftc::cli::telemetry_params<S>(c.telemetry);
  cfg.fault_site = c.motor_site ? quadftc::sim::FaultSite::motor : quadftc::sim::FaultSite::rotor;
  cfg.mismatch.mass_scale = static_cast<S>(c.mm.mass_scale);
  cfg.mismatch.inertia_scale = c.mm.inertia_scale.cast<S>();
  cfg.mismatch.cg_offset_m = c.mm.cg_offset_m.cast<S>();
  cfg.mismatch.motor_time_constant_up_s = static_cast<S>(c.mm.motor_time_constant_up_s);
  cfg.mismatch.motor_time_constant_down_s = static_cast<S>(c.mm.motor_time_constant_down_s);
  cfg.mismatch.imu_noise_scale = static_cast<S>(c.mm.imu_noise_scale);
  cfg.metrics.rms_delay_s = S(0);
  cfg.metrics.rms_window_s = static_cast<S>(kRmsWindow_s);
  cfg.metrics.recovery_band_deg = static_cast<S>(kRecoveryBand_deg);
  return cfg;
}

template <typename S, class Law>
Record fly(const Case& c, const Law& law, bool estimates, const std::string& series_path) {
  const quadftc::sim::SimConfig<S> cfg = config_of<S>(c);
  quadftc::sim::ClosedLoop<S, Law> loop(cfg, law);
  const auto& sched = cfg.scenario.faults;
  const double onset = std::isfinite(static_cast<double>(cfg.scenario.fault_time_s))
                           ? static_cast<double>(cfg.scenario.fault_time_s)
                           : kNaN;
  std::array<bool, 4> faulted{};
  for (int s = 0; s < 4; ++s) faulted[static_cast<std::size_t>(s)] = std::isfinite(sched.rotor[static_cast<std::size_t>(s)].start_s);
  std::FILE* csv = series_path.empty() ? nullptr : std::fopen(series_path.c_str(), "w");
  if (csv != nullptr) {
    std::fprintf(csv, "t_s,alpha1,alpha2,alpha3,alpha4,beta1,beta2,beta3,beta4,theta_rho_hat1,theta_rho_hat2,"
                      "theta_rho_hat3,theta_rho_hat4,theta_kappa_hat1,theta_kappa_hat2,theta_kappa_hat3,"
                      "theta_kappa_hat4,detected,tilt_deg,pos_z_m\n");
  }
  Record rec;
  EstimateAdapter adapter;
  // est_lag_error: every 10 ms from onset + 0.5 s, the distance of each faulted rotor's
  // thrust-part estimate from the range its truth 1 - alpha covered over the last 0.5 s
  // (50 buckets of 10 steps; lag_error.hpp).
  quadftc::cli::LagError<50> lag(10);
  std::uint8_t prev = 0u;
  double max_healthy = 0.0;
  const long steps = loop.step_count();
  for (long i = 0; i < steps; ++i) {
    const quadftc::sim::StepRecord<S> r = loop.step();
    const double t = static_cast<double>(r.t_s);
    const EstimateView v = adapter.update<Law>(r);
    // Largest error over the faulted rotors: thrust parts (part 0), drag parts (1) or both (2).
    const auto err_faulted = [&](int part = 2) {
      double e = 0.0;
      for (int s = 0; s < 4; ++s) {
        const auto u = static_cast<std::size_t>(s);
        if (!faulted[u]) continue;
        const double thrust = std::abs(v.thrust_loss[u] - (1.0 - static_cast<double>(r.alpha(s))));
        const double drag = std::abs(v.drag_loss[u] - (1.0 - static_cast<double>(r.beta(s))));
        e = std::max(e, part == 0 ? thrust : part == 1 ? drag : std::max(thrust, drag));
      }
      return e;
    };
    for (int s = 0; s < 4; ++s) {
      const auto u = static_cast<std::size_t>(s);
      const auto bit = static_cast<std::uint8_t>(1u << s);
      const bool rising = (v.detected & bit) != 0u && (prev & bit) == 0u;
      if (!faulted[u]) {
        max_healthy = std::max({max_healthy, v.thrust_loss[u], v.drag_loss[u]});
        if (rising) ++rec.false_detections;
      } else if (rising) {
        if (!(t >= onset)) ++rec.false_detections;
        else if (std::isnan(rec.detect_time_s)) rec.detect_time_s = t - onset;
      }
    }
    prev = v.detected;
    {
      std::array<double, 4> truth{};
      for (int s = 0; s < 4; ++s) truth[static_cast<std::size_t>(s)] = 1.0 - static_cast<double>(r.alpha(s));
      lag.add(i, truth, v.thrust_loss, faulted, t >= onset + 0.5);
    }
    if (std::isnan(rec.est_error_faulted_0p5s) && t >= onset + 0.5) {
      rec.est_error_faulted_0p5s = err_faulted();
      rec.est_error_thrust_0p5s = err_faulted(0);
      rec.est_error_drag_0p5s = err_faulted(1);
      int faulted_count = 0, low_count = 0;
      for (int s = 0; s < 4; ++s) {
        if (!faulted[static_cast<std::size_t>(s)]) continue;
        ++faulted_count;
        if ((v.low_confidence & (1u << s)) != 0u) ++low_count;
      }
      rec.drag_low_confidence_0p5s = faulted_count > 0 && low_count == faulted_count;
    }
    // End of the run: the last step, or the step the run diverged at (the loop stops there).
    if (i + 1 == steps || loop.metrics().diverged()) rec.est_error_faulted = err_faulted();
    if (csv != nullptr && i % 10 == 0) {
      std::fprintf(csv, "%.4f", t);
      for (int s = 0; s < 4; ++s) std::fprintf(csv, ",%.5g", static_cast<double>(r.alpha(s)));
      for (int s = 0; s < 4; ++s) std::fprintf(csv, ",%.5g", static_cast<double>(r.beta(s)));
      for (int s = 0; s < 4; ++s) std::fprintf(csv, ",%.5g", v.thrust_loss[static_cast<std::size_t>(s)]);
      for (int s = 0; s < 4; ++s) std::fprintf(csv, ",%.5g", v.drag_loss[static_cast<std::size_t>(s)]);
      std::fprintf(csv, ",%u,%.5g,%.5g\n", static_cast<unsigned>(v.detected),
                   static_cast<double>(quadftc::tilt_angle<S>(r.attitude)) * 180.0 / 3.14159265358979323846,
                   static_cast<double>(r.position_z_m));
    }
    if (loop.metrics().diverged()) break;
  }
  if (csv != nullptr) std::fclose(csv);
  const auto& m = loop.metrics();
  rec.finite = !loop.ever_non_finite();
  rec.recovered = rec.finite && m.recovered();
  rec.peak_tilt_deg = static_cast<double>(m.peak_tilt_deg());
  rec.rms_tilt_deg = static_cast<double>(m.rms_tilt_deg());
  rec.recovery_time_s = rec.recovered ? static_cast<double>(m.recovery_time_s()) : kNaN;
  rec.altitude_loss_m = static_cast<double>(loop.altitude_loss_m());
  rec.saturated_fraction = static_cast<double>(m.saturated_fraction());
  rec.max_yaw_drift_deg = static_cast<double>(m.max_abs_yaw_drift_deg());
  if (estimates) {
    rec.max_est_healthy = max_healthy;
    rec.est_lag_error = lag.evaluated() ? lag.value() : kNaN;
    if (std::isnan(onset)) {
      rec.est_error_faulted = rec.est_error_faulted_0p5s = rec.est_error_thrust_0p5s = rec.est_error_drag_0p5s = kNaN;
      rec.est_lag_error = kNaN;
    }
  } else {
    rec.est_error_faulted = rec.est_error_faulted_0p5s = rec.detect_time_s = kNaN;
    rec.est_error_thrust_0p5s = rec.est_error_drag_0p5s = kNaN;
  }
  return rec;
}

template <typename S>
Record run_case(const Case& c, const std::string& series_path) {
  const auto* row = quadftc::cli::find_controller<S>(c.controller);
  quadftc::cli::ControllerSettings settings;
  settings.altitude = c.altitude;
  settings.computer.telemetry_delay_steps = quadftc::cli::told_delay_steps(c.telemetry);
  settings.computer.correction_interval = c.estimator_interval;
  auto law = row->make(settings);
  return std::visit([&](const auto& l) { return fly<S>(c, l, row->estimates, series_path); }, law);
}

struct MismatchCase {
  const char* name;
  ModelMismatch<double> mm;
};

std::vector<MismatchCase> mismatch_cases() {
  std::vector<MismatchCase> out;
  const auto add = [&](const char* name, auto&& set) {
    ModelMismatch<double> mm;
    set(mm);
    out.push_back({name, mm});
  };
  add("mass+30%", [](ModelMismatch<double>& m) { m.mass_scale = 1.3; });
  add("mass-30%", [](ModelMismatch<double>& m) { m.mass_scale = 0.7; });
  add("inertia+25%", [](ModelMismatch<double>& m) { m.inertia_scale = quadftc::Vec3<double>::Constant(1.25); });
  add("inertia-25%", [](ModelMismatch<double>& m) { m.inertia_scale = quadftc::Vec3<double>::Constant(0.75); });
  add("cg-x+10mm", [](ModelMismatch<double>& m) { m.cg_offset_m = quadftc::Vec3<double>(0.010, 0.0, 0.0); });
  add("cg-xy-10mm", [](ModelMismatch<double>& m) { m.cg_offset_m = quadftc::Vec3<double>(0.00707, 0.00707, 0.0); });
  add("motor-tau-12.5ms", [](ModelMismatch<double>& m) {
    m.motor_time_constant_up_s = 0.0125;
    m.motor_time_constant_down_s = 0.0125;
  });
  add("motor-tau-50ms", [](ModelMismatch<double>& m) {
    m.motor_time_constant_up_s = 0.05;
    m.motor_time_constant_down_s = 0.05;
  });
  add("imu-noise-3x", [](ModelMismatch<double>& m) { m.imu_noise_scale = 3.0; });
  return out;
}

// The grid (docs/reproduction.md, campaign section).
std::vector<Case> make_grid(const std::string& grid, const std::vector<std::string>& controllers) {
  const bool full = grid == "full";
  const bool smoke = grid == "smoke";
  std::vector<Case> out;
  const std::vector<std::uint64_t> seeds = full ? std::vector<std::uint64_t>{1, 2} : std::vector<std::uint64_t>{1};
  const std::vector<double> severities = full ? std::vector<double>{0.95, 0.9, 0.85, 0.8, 0.75, 0.7, 0.6, 0.5}
                                              : std::vector<double>{0.9, 0.8, 0.7};
  for (const std::string& ctrl : controllers) {
    Case base;
    base.controller = ctrl;
    const auto single = [&](int rotor, double s, const char* split, const char* shape, const char* onset,
                            std::uint64_t seed, bool altitude) {
      Case c = base;
      c.scenario = altitude ? "single-rotor" : "attitude-only";
      c.altitude = altitude;
      c.rotor = rotor;
      c.severity = s;
      c.split = split;
      c.alpha = c.split == "drag" ? 0.5 * (1.0 + s) : s;
      c.beta = c.split == "thrust" ? 0.5 * (1.0 + s) : s;
      c.shape = shape;
      c.onset = onset;
      c.seed = seed;
      out.push_back(c);
    };
    {
      Case c = base;
      c.scenario = "healthy";
      out.push_back(c);
    }
    if (smoke) {
      Case e = base;
      e.scenario = "exp1";
      e.rotor = 1;
      e.alpha = e.beta = e.severity = 0.8;
      e.split = "equal";
      e.shape = "step";
      out.push_back(e);
      single(2, 0.8, "equal", "ramp", "hover", 1, true);
      single(3, 0.8, "thrust", "intermittent", "manoeuvre", 1, true);
      Case m = base;
      m.scenario = "mismatch";
      m.mismatch = "mass+30%";
      m.mm.mass_scale = 1.3;
      out.push_back(m);
      continue;
    }
    for (std::uint64_t seed : seeds) {
      for (int rotor = 1; rotor <= 4; ++rotor) {
        for (double s : severities) {
          for (const char* onset : {"hover", "manoeuvre"}) {
            if (!full && std::string(onset) == "manoeuvre" && !(rotor == 1 && s == 0.8)) continue;
            for (const char* split : {"equal", "thrust", "drag"}) {
              if (!full && std::string(split) != "equal" && s != 0.8) continue;
              single(rotor, s, split, "step", onset, seed, true);
            }
            for (const char* shape : {"ramp", "intermittent"}) {
              if (!full && !(rotor == 1 && s == 0.8 && std::string(onset) == "hover")) continue;
              single(rotor, s, "equal", shape, onset, seed, true);
            }
          }
        }
      }
      // Attitude-only (the paper's mode): altitude lost is reported.
      for (int rotor = 1; rotor <= (full ? 4 : 1); ++rotor) {
        for (double s : {0.9, 0.8, 0.7}) {
          single(rotor, s, "equal", "step", "hover", seed, false);
        }
      }
      for (const MismatchCase& mc : mismatch_cases()) {
        for (bool with_fault : {false, true}) {
          if (!full && with_fault) continue;
          Case c = base;
          c.scenario = "mismatch";
          c.mismatch = mc.name;
          c.mm = mc.mm;
          c.seed = seed;
          if (with_fault) {
            c.rotor = 1;
            c.alpha = c.beta = c.severity = 0.8;
            c.split = "equal";
            c.shape = "step";
          }
          out.push_back(c);
        }
      }
      for (const char* e : {"exp1", "exp2"}) {
        Case c = base;
        c.scenario = e;
        c.rotor = 1;
        c.alpha = c.beta = c.severity = 0.8;
        c.split = "equal";
        c.shape = "step";
        c.second_rotor = std::string(e) == "exp2";
        c.seed = seed;
        out.push_back(c);
      }
    }
  }
  // Time series for the estimate-accuracy figure: rotor 1 at 0.8 in hover, each shape, seed 1.
  for (Case& c : out) {
    c.series = c.scenario == "single-rotor" && c.rotor == 1 && c.severity == 0.8 && c.split == "equal" &&
               c.onset == "hover" && c.seed == 1 && c.mismatch == "none";
  }
  return out;
}

nlohmann::ordered_json to_json(const Case& c, const Record& r, std::size_t index) {
  const auto num = [](double x) { return std::isfinite(x) ? nlohmann::ordered_json(x) : nlohmann::ordered_json(); };
  nlohmann::ordered_json j;
  j["run"] = index;
  j["scenario"] = c.scenario;
  j["controller"] = c.controller;
  j["mode"] = c.altitude ? "altitude" : "attitude";
  j["rotor"] = c.rotor;
  j["alpha"] = c.alpha;
  j["beta"] = c.beta;
  j["severity"] = c.severity;
  j["split"] = c.split;
  j["shape"] = c.shape;
  j["onset"] = c.onset;
  j["mismatch"] = c.mismatch;
  j["seed"] = c.seed;
  j["fault_time_s"] = num(c.rotor >= 1 ? kOnset_s : kNaN);
  j["duration_s"] = kDuration_s;
  j["finite"] = r.finite;
  j["recovered"] = r.recovered;
  j["peak_tilt_deg"] = num(r.peak_tilt_deg);
  j["rms_tilt_deg"] = num(r.rms_tilt_deg);
  j["recovery_time_s"] = num(r.recovery_time_s);
  j["altitude_loss_m"] = num(r.altitude_loss_m);
  j["est_error_faulted"] = num(r.est_error_faulted);
  j["est_error_faulted_0p5s"] = num(r.est_error_faulted_0p5s);
  j["est_error_thrust_0p5s"] = num(r.est_error_thrust_0p5s);
  j["est_error_drag_0p5s"] = num(r.est_error_drag_0p5s);
  j["drag_low_confidence_0p5s"] = r.drag_low_confidence_0p5s;
  j["est_lag_error"] = num(r.est_lag_error);
  j["max_est_healthy"] = num(r.max_est_healthy);
  j["detect_time_s"] = num(r.detect_time_s);
  j["false_detections"] = r.false_detections;
  j["saturated_fraction"] = num(r.saturated_fraction);
  j["max_yaw_drift_deg"] = num(r.max_yaw_drift_deg);
  if (!r.series_file.empty()) j["series_file"] = r.series_file;
  return j;
}


int run(int argc, char** argv) {
  CLI::App app{"quadftc-campaign: fly a grid of rotor-fault cases with every controller; writes DIR/campaign.json"};
  std::string grid = "quick";
  std::string out_dir;
  std::string scalar = "float";
  unsigned jobs = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::string> controllers;
  for (const auto& row : quadftc::cli::controller_table<double>()) controllers.emplace_back(row.name);
  bool series = false;
  app.add_option("--grid", grid, "grid size: smoke (a few runs), quick (~36 per controller), full")
      ->check(CLI::IsMember({"smoke", "quick", "full"}));
  app.add_option("--out", out_dir, "output directory (created)")->required();
  app.add_option("--jobs", jobs, "worker threads (default: the machine's cores)")->check(CLI::Range(1u, 256u));
  app.add_option("--controllers", controllers, "controllers to fly (default: all registered: " +
                                                   quadftc::cli::controller_names() + ")")
      ->delimiter(',')
      ->check(CLI::IsMember(controllers));
  app.add_option("--scalar", scalar, "floating-point type of the loop")->check(CLI::IsMember({"float", "double"}));
  app.add_flag("--series", series, "write DIR/series/run_N.csv for the estimate-accuracy runs");
  bool aided = false;
  app.add_flag("--aided-attitude", aided,
               "give every run's filter the plant's true acceleration (an ideal velocity-aided attitude)");
  quadftc::cli::TelemetryOptions telemetry;
  quadftc::cli::add_telemetry_options(app, telemetry,
                                      "give every run's fault estimator the plant's rotor speeds (ideal ESC telemetry) "
                                      "instead of its motor model");
  std::string fault_site = "rotor";
  app.add_option("--fault-site", fault_site,
                 "where every run's faults act: rotor (coefficients) or motor (the speed falls short of the command)")
      ->check(CLI::IsMember({"rotor", "motor"}));
  int estimator_interval = 1;
  app.add_option("--estimator-interval", estimator_interval,
                 "control steps per fault-estimator correction, every law that carries the estimator "
                 "(FaultEstimatorParams::correction_interval)")
      ->check(CLI::Range(1, quadftc::FaultEstimatorParams<double>::kMaxCorrectionInterval));
  CLI11_PARSE(app, argc, argv);

  std::error_code ec;
  std::filesystem::create_directories(out_dir + "/series", ec);
  if (ec) {
    std::fprintf(stderr, "quadftc-campaign: cannot create '%s': %s\n", out_dir.c_str(), ec.message().c_str());
    return 1;
  }
  std::vector<Case> cases = make_grid(grid, controllers);
  for (Case& c : cases) {
    c.aided = aided;
    c.telemetry = telemetry;
    c.motor_site = fault_site == "motor";
    c.estimator_interval = estimator_interval;
  }
  std::vector<Record> records(cases.size());
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  const auto t0 = std::chrono::steady_clock::now();
  const auto worker = [&]() {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= cases.size()) return;
      std::string series_path;
      std::string series_name;
      if (series && cases[i].series) {
        series_name = "series/run_" + std::to_string(i) + ".csv";
        series_path = (std::filesystem::path(out_dir) / series_name).string();
      }
      records[i] = scalar == "double" ? run_case<double>(cases[i], series_path) : run_case<float>(cases[i], series_path);
      records[i].series_file = series_name;
      done.fetch_add(1);
    }
  };
  std::vector<std::thread> pool;
  const unsigned n_threads = std::min<unsigned>(jobs, static_cast<unsigned>(std::max<std::size_t>(cases.size(), 1)));
  for (unsigned k = 0; k < n_threads; ++k) pool.emplace_back(worker);
  const bool tty = ::isatty(STDOUT_FILENO) != 0;
  while (done.load() < cases.size()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    if (!tty) continue;
    const std::size_t d = done.load();
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double left = d > 0 ? elapsed * static_cast<double>(cases.size() - d) / static_cast<double>(d) : kNaN;
    std::printf("\r%zu / %zu runs, %.0f s elapsed, ~%.0f s left   ", d, cases.size(), elapsed, left);
    std::fflush(stdout);
  }
  for (auto& t : pool) t.join();
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  nlohmann::ordered_json j;
  j["grid"] = grid;
  j["scalar"] = scalar;
  j["jobs"] = n_threads;
  j["wall_time_s"] = elapsed;
  j["onset_s"] = kOnset_s;
  j["duration_s"] = kDuration_s;
  j["rms_window_s"] = kRmsWindow_s;
  j["recovery_band_deg"] = kRecoveryBand_deg;
  j["detection"] = kDetectionSource;
  j["aided_attitude"] = aided;
  j["esc_telemetry"] = telemetry.enabled;
  j["telemetry"] = quadftc::cli::telemetry_json(quadftc::cli::telemetry_params<double>(telemetry));
  j["telemetry_delay_told_steps"] = quadftc::cli::told_delay_steps(telemetry);
  j["fault_site"] = fault_site;
  j["estimator_correction_interval"] = estimator_interval;
  j["controllers"] = controllers;
  j["runs"] = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < cases.size(); ++i) j["runs"].push_back(to_json(cases[i], records[i], i));
  const std::string path = out_dir + "/campaign.json";
  std::ofstream f(path);
  f << j.dump(1) << "\n";
  if (!f) {
    std::fprintf(stderr, "quadftc-campaign: cannot write '%s'\n", path.c_str());
    return 1;
  }
  std::printf("%s%zu runs (%s grid, %u threads) in %.1f s -> %s\n", tty ? "\n" : "", cases.size(), grid.c_str(),
              n_threads, elapsed, path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return quadftc::cli::guarded_main("quadftc-campaign", [&] { return run(argc, argv); });
}
