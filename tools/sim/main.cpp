// quadftc-sim: run one closed-loop scenario and write its time series and metrics.
//
//   quadftc-sim (--scenario NAME | --scenario-file FILE.json) --controller NAME --preset paper|tuned
//               --out DIR [--seed N] [--duration S] [--fault-time S] [--altitude]
//               [--no-mag] [--imu mpu9250|uncalibrated|ideal] [--scalar float|double]
//               [--log-every N] [--substeps N] [--drag K]
//               [--sigma-rho S] [--sigma-kappa S]   (adaptation gains, all rotors)
//               [--fault-rotor N --fault-factor A]  (replace the faults: rotor N at alpha = beta = A)
//               [--motor-tau S] [--gyro-noise-scale X]  (plant rotor lag, gyro noise density factor)
//   quadftc-sim --vehicle paper|rflysim-x450 --controller switching (--scenario NAME | --scenario-file FILE)
//               --out DIR [...]                   (the rotor-loss loop, sim/spinning_flight.hpp)
//   quadftc-sim --list
//   quadftc-sim --help                                (generated from the options below)
//
// Writes DIR/timeseries.csv and DIR/metrics.json. The controllers of the registry fly the
// paper's testbed in sim::ClosedLoop; `switching` (backstepping, and the reduced-attitude law
// once a rotor is reported lost, reduced_attitude.hpp) flies either vehicle in
// sim::SpinningFlight, which has a ground, rotor gyroscopic terms and the ESC dead zone
// (docs/simulation.md, "Vehicles and the rotor-loss loop"). Everything that simulates lives in
// sim/include/quadftc/sim/; scenario files are read by tools/common/scenario_file.hpp
// (format: docs/simulation.md; the named scenarios as files: tools/sim/scenarios/); the
// controllers come from the table in tools/common/controller_registry.hpp. This file
// parses arguments and formats output.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <variant>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "controller_registry.hpp"
#include "guarded_main.hpp"
#include "quadftc/fault_estimator.hpp"
#include "quadftc/sim/closed_loop.hpp"
#include "quadftc/sim/spinning_flight.hpp"
#include "scenario_file.hpp"
#include "telemetry_options.hpp"

namespace {

using quadftc::sim::ScenarioId;

// The rotor-loss loop's controller: not in the registry, because it flies sim::SpinningFlight
// (its own plant, ground and detection), not sim::ClosedLoop.
constexpr const char* kSwitching = "switching";
constexpr const char* kSwitchingDescription =
    "backstepping, then the reduced-attitude law once a rotor is lost (reduced_attitude.hpp; "
    "the rotor-loss loop, --vehicle paper|rflysim-x450)";

struct Options {
  std::string scenario;
  std::string scenario_file;
  std::string controller;
  std::string preset;
  std::string out;
  std::string vehicle;  // empty: the scenario file's, else paper
  std::string imu = "mpu9250";
  std::string scalar = "float";
  std::uint64_t seed = 1;
  double duration_s = -1.0;
  double fault_time_s = -1.0;
  double drag_per_s = -1.0;
  double sigma_rho = -1.0;    // < 0: the preset's adaptation gains
  double sigma_kappa = -1.0;
  long fault_rotor = 0;          // 1..4: replace the scenario's faults by one step fault
  double fault_factor = -1.0;    // its alpha = beta
  double motor_tau_s = -1.0;     // > 0: both rotor lags of the plant (spin-up and spin-down)
  double gyro_noise_scale = 1.0; // factor on the gyro noise density of the IMU model
  bool altitude = false;
  bool no_mag = false;
  bool no_yaw_trade = false;     // AllocatorParams::trade_yaw_for_thrust = false
  bool no_feed_forward = false;  // SimConfig::reference_feed_forward = false
  bool aided_attitude = false;   // SimConfig::aided_attitude = true
  quadftc::cli::TelemetryOptions telemetry;  // SimConfig::esc_telemetry, SimConfig::telemetry
  std::string fault_site = "rotor";  // SimConfig::fault_site
  int estimator_interval = 1;        // FaultEstimatorParams::correction_interval
  bool imu_given = false;
  bool preset_given = false;
  long log_every = 5;
  long substeps = 4;
  bool substeps_given = false;
};

void list_scenarios() {
  for (int i = 0; i < quadftc::sim::kScenarioCount; ++i) {
    const auto s = quadftc::sim::make_scenario<double>(static_cast<ScenarioId>(i));
    std::printf("%-16s %s\n", s.name, s.description);
  }
}

std::string scenario_names() {
  std::string out;
  for (int i = 0; i < quadftc::sim::kScenarioCount; ++i) {
    if (!out.empty()) out += ", ";
    out += quadftc::sim::scenario_name(static_cast<ScenarioId>(i));
  }
  return out;
}

// A check that the value is a finite number in (0, 3600] seconds.
const CLI::Validator kSeconds = CLI::Validator(
    [](std::string& v) -> std::string {
      double x = 0.0;
      if (!CLI::detail::lexical_cast(v, x) || !std::isfinite(x) || !(x > 0.0) || x > 3600.0)
        return "needs a number of seconds in (0, 3600], got '" + v + "'";
      return {};
    },
    "SECONDS in (0, 3600]");

// 0: run, 1: error (message printed), 2: --list / --help done.
int parse(int argc, char** argv, Options& o) {
  CLI::App app{"quadftc-sim: run one closed-loop scenario; writes DIR/timeseries.csv and DIR/metrics.json"};
  app.set_help_flag("-h,--help", "print this help and exit");
  bool list = false;
  app.add_flag("--list", list, "list the named scenarios and exit");
  bool list_controllers = false;
  app.add_flag("--list-controllers", list_controllers, "list the controllers (name, description) and exit");
  auto* named = app.add_option("--scenario", o.scenario, "named scenario: " + scenario_names());
  auto* file = app.add_option("--scenario-file", o.scenario_file, "scenario file (JSON, docs/simulation.md)")
                   ->check(CLI::ExistingFile);
  named->excludes(file);
  app.add_option("--controller", o.controller,
                 "controller: " + quadftc::cli::controller_names() + ", " + kSwitching +
                     " (default with --vehicle rflysim-x450)");
  app.add_option("--vehicle", o.vehicle, "vehicle preset (rflysim-x450: the switching loop only)")
      ->check(CLI::IsMember({"paper", "rflysim-x450"}));
  app.add_option("--preset", o.preset, "gain preset")->check(CLI::IsMember({"paper", "tuned"}));
  app.add_option("--out", o.out, "output directory (created)");
  app.add_option("--seed", o.seed, "IMU noise seed (non-negative integer)");
  app.add_option("--duration", o.duration_s, "run length [s] (default: the scenario's)")->check(kSeconds);
  app.add_option("--fault-time", o.fault_time_s, "fault time t_af [s] of a named scenario (default 5)")
      ->check(kSeconds)
      ->excludes(file);
  app.add_flag("--altitude", o.altitude, "close the altitude loop (ControlMode::altitude_attitude)");
  app.add_flag("--no-mag", o.no_mag, "6-axis filter (no magnetometer)");
  app.add_flag("--no-yaw-trade", o.no_yaw_trade,
               "allocator keeps zero yaw torque when the collective does not fit (docs/allocation.md)");
  app.add_flag("--no-feed-forward", o.no_feed_forward,
               "setpoint schedule without its body rate and acceleration (docs/theory.md)");
  app.add_flag("--aided-attitude", o.aided_attitude,
               "give the filter the plant's true acceleration: an ideal velocity-aided attitude (docs/theory.md)");
  quadftc::cli::add_telemetry_options(app, o.telemetry,
                                      "give the fault estimator the plant's rotor speeds (ideal ESC telemetry) instead "
                                      "of its motor model (docs/theory.md)");
  app.add_option("--fault-site", o.fault_site,
                 "where the faults act: rotor (coefficients) or motor (the speed falls short of the command; "
                 "docs/simulation.md)")
      ->check(CLI::IsMember({"rotor", "motor"}));
  app.add_option("--estimator-interval", o.estimator_interval,
                 "control steps per fault-estimator correction (FaultEstimatorParams::correction_interval; "
                 "docs/theory.md)")
      ->check(CLI::Range(1, quadftc::FaultEstimatorParams<double>::kMaxCorrectionInterval));
  auto* preset = app.get_option("--preset");
  auto* imu = app.add_option("--imu", o.imu, "IMU model")->check(CLI::IsMember({"mpu9250", "uncalibrated", "ideal"}));
  app.add_option("--scalar", o.scalar, "floating-point type of the loop")->check(CLI::IsMember({"float", "double"}));
  app.add_option("--log-every", o.log_every, "write every N-th control step to the CSV")->check(CLI::Range(1L, 1000L));
  auto* sub = app.add_option("--substeps", o.substeps, "plant RK4 steps per control period")->check(CLI::Range(1L, 1000L));
  app.add_option("--drag", o.drag_per_s, "horizontal linear drag of the plant [1/s]")->check(CLI::Range(0.0, 10.0));
  app.add_option("--sigma-rho", o.sigma_rho, "thrust adaptation gain, all rotors (adaptive laws)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--sigma-kappa", o.sigma_kappa, "drag adaptation gain, all rotors (adaptive laws)")
      ->check(CLI::NonNegativeNumber);
  auto* fault_rotor = app.add_option("--fault-rotor", o.fault_rotor,
                                     "replace the faults by one step fault on this rotor (1..4) at the fault time")
                          ->check(CLI::Range(1L, 4L));
  auto* fault_factor = app.add_option("--fault-factor", o.fault_factor, "alpha = beta of --fault-rotor's fault")
                           ->check(CLI::Range(0.0, 1.0));
  fault_rotor->needs(fault_factor);
  fault_factor->needs(fault_rotor);
  app.add_option("--motor-tau", o.motor_tau_s, "plant rotor lag, spin-up and spin-down [s]")
      ->check(CLI::Range(1e-4, 1.0));
  app.add_option("--gyro-noise-scale", o.gyro_noise_scale, "factor on the gyro noise density")
      ->check(CLI::Range(0.0, 100.0));
  if (argc <= 1) {
    std::fprintf(stderr, "%s", app.help().c_str());
    return 1;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    (void)app.exit(e);
    return 2;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "quadftc-sim: %s\n", e.what());
    return 1;
  }
  if (list) {
    list_scenarios();
    return 2;
  }
  if (list_controllers) {
    for (const auto& row : quadftc::cli::controller_table<double>()) std::printf("%s  %s\n", row.name, row.description);
    std::printf("%s  %s\n", kSwitching, kSwitchingDescription);
    return 2;
  }
  o.imu_given = imu->count() > 0;
  o.preset_given = preset->count() > 0;
  o.substeps_given = sub->count() > 0;
  if (o.scenario_file.empty()) {
    ScenarioId id{};
    if (o.scenario.empty() || !quadftc::sim::scenario_from_name(o.scenario.c_str(), id)) {
      std::fprintf(stderr, "quadftc-sim: --scenario must be one of: %s (got '%s'), or give --scenario-file\n",
                   scenario_names().c_str(), o.scenario.c_str());
      return 1;
    }
  }
  if (o.out.empty()) {
    std::fprintf(stderr, "quadftc-sim: --out DIR is required\n");
    return 1;
  }
  return 0;
}

bool make_dirs(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  return std::filesystem::is_directory(path, ec);
}

void csv_header(std::FILE* f) {
  std::fprintf(f,
               "t_s,qw,qx,qy,qz,qw_est,qx_est,qy_est,qz_est,roll_deg,pitch_deg,yaw_deg,roll_est_deg,pitch_est_deg,"
               "yaw_est_deg,tilt_deg,p_rad_s,q_rad_s,r_rad_s,cmd_rpm1,cmd_rpm2,cmd_rpm3,cmd_rpm4,rpm1,rpm2,rpm3,rpm4,"
               "theta_rho_hat1,theta_rho_hat2,theta_rho_hat3,theta_rho_hat4,theta_kappa_hat1,theta_kappa_hat2,"
               "theta_kappa_hat3,theta_kappa_hat4,alpha1,alpha2,alpha3,alpha4,beta1,beta2,beta3,beta4,pos_z_m,"
               "vel_z_mps,saturated,status\n");
}

template <typename S>
void csv_row(std::FILE* f, const quadftc::sim::StepRecord<S>& r) {
  const auto d = [](S x) { return static_cast<double>(x); };
  const double r2d = 180.0 / 3.14159265358979323846;
  const quadftc::Vec3<S> e = quadftc::to_euler_zyx<S>(r.attitude);
  const quadftc::Vec3<S> ee = quadftc::to_euler_zyx<S>(r.attitude_estimate);
  std::fprintf(f, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,", d(r.t_s), d(r.attitude.w()), d(r.attitude.x()),
               d(r.attitude.y()), d(r.attitude.z()), d(r.attitude_estimate.w()), d(r.attitude_estimate.x()),
               d(r.attitude_estimate.y()), d(r.attitude_estimate.z()));
  std::fprintf(f, "%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.9g,", d(e(0)) * r2d, d(e(1)) * r2d, d(e(2)) * r2d, d(ee(0)) * r2d,
               d(ee(1)) * r2d, d(ee(2)) * r2d, d(quadftc::tilt_angle<S>(r.attitude)) * r2d);
  std::fprintf(f, "%.6g,%.6g,%.6g,", d(r.body_rate_rad_s(0)), d(r.body_rate_rad_s(1)), d(r.body_rate_rad_s(2)));
  for (int i = 0; i < 4; ++i) std::fprintf(f, "%.2f,", d(r.command_rpm(i)));
  for (int i = 0; i < 4; ++i) std::fprintf(f, "%.2f,", d(r.rotor_rpm(i)));
  for (int i = 0; i < 4; ++i) std::fprintf(f, "%.7g,", d(r.theta_rho_hat(i)));
  for (int i = 0; i < 4; ++i) std::fprintf(f, "%.7g,", d(r.theta_kappa_hat(i)));
  for (int i = 0; i < 4; ++i) std::fprintf(f, "%.6g,", d(r.alpha(i)));
  for (int i = 0; i < 4; ++i) std::fprintf(f, "%.6g,", d(r.beta(i)));
  std::fprintf(f, "%.6g,%.6g,%u,%u\n", d(r.position_z_m), d(r.velocity_z_mps), static_cast<unsigned>(r.saturated),
               static_cast<unsigned>(r.status));
}

// What a run resolved to: the CLI's options over the scenario file's fields over the defaults.
template <typename S>
struct Resolved {
  std::string scenario;
  std::string controller;
  std::string preset;
  std::string imu;
  bool altitude = false;
  bool use_mag = true;
  quadftc::cli::ControllerSettings settings;
  quadftc::sim::SimConfig<S> cfg;
};

template <typename S, class Controller>
int run(const Options& o, const Resolved<S>& rv, Controller controller) {
  using namespace quadftc;
  const sim::SimConfig<S>& cfg = rv.cfg;
  if (!make_dirs(o.out)) {
    std::fprintf(stderr, "quadftc-sim: cannot create output directory '%s'\n", o.out.c_str());
    return 1;
  }
  const std::string csv_path = o.out + "/timeseries.csv";
  const std::string json_path = o.out + "/metrics.json";
  std::FILE* csv = std::fopen(csv_path.c_str(), "w");
  if (csv == nullptr) {
    std::fprintf(stderr, "quadftc-sim: cannot write '%s'\n", csv_path.c_str());
    return 1;
  }
  csv_header(csv);

  sim::ClosedLoop<S, Controller> loop(cfg, controller);
  double busy_s = 0.0;
  long step = 0;
  const long steps = loop.step_count();
  S max_theta_hat = S(0);  // largest estimate at any step: "the estimates must not drift"
  constexpr bool has_estimator = detail::has_fault_estimator<Controller>::value;
  // Simulated time of the first step whose FaultReport flags each rotor; -1: never.
  Vec4<S> first_detect_time_s = Vec4<S>::Constant(S(-1));
  for (; step < steps; ++step) {
    const auto t0 = std::chrono::steady_clock::now();
    const sim::StepRecord<S> rec = loop.step();
    busy_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    max_theta_hat = std::max({max_theta_hat, rec.theta_rho_hat.maxCoeff(), rec.theta_kappa_hat.maxCoeff()});
    if constexpr (has_estimator) {
      for (int r = 0; r < 4; ++r)
        if (first_detect_time_s(r) < S(0) && ((rec.fault.detected >> r) & 1u) != 0u) first_detect_time_s(r) = rec.t_s;
    }
    if (step % o.log_every == 0 || step + 1 == steps || loop.metrics().diverged()) csv_row(csv, rec);
    if (loop.metrics().diverged()) break;  // the state is no longer meaningful
  }
  std::fclose(csv);

  const auto& m = loop.metrics();
  const double simulated_s = static_cast<double>(loop.time_s());
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(); };
  const auto vec4 = [&](const quadftc::Vec4<S>& v) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (int i = 0; i < 4; ++i) a.push_back(num(static_cast<double>(v(i))));
    return a;
  };
  nlohmann::ordered_json js;
  js["scenario"] = rv.scenario;
  js["controller"] = rv.controller;
  js["vehicle"] = "paper";
  js["preset"] = rv.preset;
  if (!o.scenario_file.empty()) js["scenario_file"] = o.scenario_file;
  js["mode"] = rv.altitude ? "altitude" : "attitude";
  js["scalar"] = o.scalar;
  js["imu"] = rv.imu;
  js["magnetometer"] = rv.use_mag;
  js["drag_per_s"] = num(static_cast<double>(cfg.drag_per_s));
  js["yaw_trade"] = cfg.trade_yaw_for_thrust;
  js["reference_feed_forward"] = cfg.reference_feed_forward;
  js["aided_attitude"] = cfg.aided_attitude;
  js["esc_telemetry"] = cfg.esc_telemetry;
  js["telemetry"] = quadftc::cli::telemetry_json(cfg.telemetry);
  js["telemetry_delay_told_steps"] = rv.settings.computer.telemetry_delay_steps;
  js["fault_site"] = cfg.fault_site == sim::FaultSite::motor ? "motor" : "rotor";
  js["estimator_correction_interval"] = rv.settings.computer.correction_interval;
  js["fault_rotor"] = o.fault_rotor;
  js["fault_factor"] = o.fault_rotor > 0 ? num(o.fault_factor) : nlohmann::ordered_json();
  js["motor_time_constant_s"] = o.motor_tau_s > 0.0 ? num(o.motor_tau_s) : nlohmann::ordered_json();
  js["gyro_noise_scale"] = num(o.gyro_noise_scale);
  js["seed"] = o.seed;
  js["duration_s"] = num(simulated_s);
  js["fault_time_s"] = num(static_cast<double>(m.fault_time_s()));
  js["peak_tilt_deg_after_fault"] = num(static_cast<double>(m.peak_tilt_deg()));
  js["rms_tilt_deg"] = num(static_cast<double>(m.rms_tilt_deg()));
  js["max_abs_yaw_drift_deg"] = num(static_cast<double>(m.max_abs_yaw_drift_deg()));
  js["recovery_time_s"] = m.recovered() ? num(static_cast<double>(m.recovery_time_s())) : nlohmann::ordered_json();
  js["saturated_fraction"] = num(static_cast<double>(m.saturated_fraction()));
  js["diverged"] = m.diverged();
  // sim::ClosedLoop has no ground: a crash is the loss of attitude (the divergence limit),
  // and there is no touchdown (the switching loop reports both, run_switching).
  js["crashed"] = m.diverged();
  js["touchdown_speed_mps"] = nlohmann::ordered_json();
  js["theta_rho_hat"] = vec4(loop.theta_rho_hat());
  js["theta_kappa_hat"] = vec4(loop.theta_kappa_hat());
  js["theta_max"] = num(static_cast<double>(loop.theta_max()));
  js["max_theta_hat"] = num(static_cast<double>(max_theta_hat));
  js["max_rotor_rpm"] = num(static_cast<double>(loop.max_rotor_rpm()));
  js["altitude_change_m"] = num(static_cast<double>(loop.altitude_change_m()));
  js["altitude_loss_m"] = num(static_cast<double>(loop.altitude_loss_m()));
  js["rms_tilt_estimate_deg"] = num(static_cast<double>(loop.estimate_metrics().rms_tilt_deg()));
  if constexpr (has_estimator) {
    // The controller's FaultEstimator at the end of the run (fault_estimator.hpp), plus the
    // first detection per rotor over the run on the simulation clock (null: never detected).
    const FaultReport<S>& fr = loop.controller().fault_report();
    const auto bits4 = [](std::uint8_t b) {
      nlohmann::ordered_json a = nlohmann::ordered_json::array();
      for (int i = 0; i < 4; ++i) a.push_back(((b >> i) & 1u) != 0u);
      return a;
    };
    const auto times4 = [&](const Vec4<S>& t) {
      nlohmann::ordered_json a = nlohmann::ordered_json::array();
      for (int i = 0; i < 4; ++i) a.push_back(t(i) >= S(0) ? num(static_cast<double>(t(i))) : nlohmann::ordered_json());
      return a;
    };
    nlohmann::ordered_json f;
    f["theta"] = vec4(fr.theta);
    f["theta_drag"] = vec4(fr.theta_drag);
    f["confidence"] = vec4(fr.confidence);
    f["confidence_drag"] = vec4(fr.confidence_drag);
    f["speed_ratio"] = vec4(fr.speed_ratio);
    f["motor_lag_scale"] = num(static_cast<double>(fr.motor_lag_scale));
    f["telemetry_delay_steps"] = static_cast<int>(fr.telemetry_delay_steps);
    f["detected"] = bits4(fr.detected);
    f["detect_time_s"] = times4(fr.detect_time_s);
    f["complete_loss"] = bits4(fr.complete_loss);
    f["low_confidence"] = bits4(fr.low_confidence);
    f["authority_exceeded"] = fr.authority_exceeded;
    f["yaw_limited"] = fr.yaw_limited;
    f["unequal_loss"] = fr.unequal_loss;
    f["thrust_scale"] = num(static_cast<double>(fr.thrust_scale));
    f["estimator_time_s"] = num(static_cast<double>(fr.time_s));
    f["first_detect_time_s"] = times4(first_detect_time_s);
    js["fault_report"] = f;
  }
  js["control_steps"] = step < steps ? step + 1 : steps;
  js["sim_speed_x_realtime"] = num(busy_s > 0.0 ? simulated_s / busy_s : std::numeric_limits<double>::quiet_NaN());
  std::ofstream jf(json_path);
  jf << js.dump(2) << "\n";
  if (!jf) {
    std::fprintf(stderr, "quadftc-sim: cannot write '%s'\n", json_path.c_str());
    return 1;
  }
  std::printf("%s %s %s %s: peak tilt %.2f deg, rms %.3f deg, %s, %.0fx real time -> %s\n", rv.scenario.c_str(),
              rv.controller.c_str(), rv.preset.c_str(), rv.altitude ? "altitude" : "attitude",
              static_cast<double>(m.peak_tilt_deg()), static_cast<double>(m.rms_tilt_deg()),
              m.diverged() ? "DIVERGED" : "stable", busy_s > 0.0 ? simulated_s / busy_s : 0.0, o.out.c_str());
  return 0;
}

// The rotor-loss loop (sim/spinning_flight.hpp) on the chosen vehicle: the scenario's faults
// at its fault time, 10 m above the ground, position held. What that loop cannot fly (a
// setpoint schedule, an initial attitude, model mismatch, another controller or gain preset,
// the attitude-only mode or the 6-axis filter) is refused, not ignored.
template <typename S>
int run_switching(const Options& o, const std::string& vehicle, const quadftc::sim::Scenario<S>& sc,
                  const std::string& scenario_name, const std::optional<quadftc::cli::ScenarioFile<S>>& file) {
  using namespace quadftc;
  const auto refuse = [](const char* what) {
    std::fprintf(stderr, "quadftc-sim: the switching loop (sim/spinning_flight.hpp) does not fly %s\n", what);
    return 1;
  };
  if (!sc.setpoint.empty()) return refuse("a setpoint schedule");
  if (sc.initial_roll_rad != S(0) || sc.initial_pitch_rad != S(0) || sc.initial_yaw_rad != S(0))
    return refuse("an initial attitude");
  if (file && !file->mismatch.none()) return refuse("model mismatch");
  if (o.preset_given && o.preset != "tuned") return refuse("the paper's gain preset (tuned gains only)");
  if (o.no_mag || (file && !file->use_mag)) return refuse("the 6-axis filter");
  if (o.no_yaw_trade) return refuse("--no-yaw-trade");
  if (o.aided_attitude) return refuse("--aided-attitude");
  if (o.telemetry.enabled) return refuse("--esc-telemetry");
  if (o.fault_site != "rotor") return refuse("--fault-site motor");
  if (o.estimator_interval != 1) return refuse("--estimator-interval (it carries no fault estimator)");
  if (o.sigma_rho >= 0.0 || o.sigma_kappa >= 0.0) return refuse("adaptation gains (its laws do not adapt)");
  const S t_af = std::isfinite(sc.fault_time_s) ? sc.fault_time_s : sc.duration_s;
  const bool x450 = vehicle == "rflysim-x450";
  sim::SpinningFlightConfig<S> c = x450 ? sim::x450_rotor_loss_config<S>(-1, t_af, sc.duration_s, o.seed)
                                        : sim::paper_rotor_loss_config<S>(-1, t_af, sc.duration_s, o.seed);
  c.faults = sc.faults;
  if (o.fault_rotor > 0) {
    c.faults = sim::FaultSchedule<S, 4>{};
    c.faults.rotor[static_cast<std::size_t>(o.fault_rotor - 1)] =
        sim::step_fault<S>(t_af, static_cast<S>(o.fault_factor), static_cast<S>(o.fault_factor));
  }
  (void)cli::imu_from_name<S>(o.imu_given || !file ? o.imu : file->imu, c.imu);
  c.imu.gyro_noise_density *= static_cast<S>(o.gyro_noise_scale);
  if (o.motor_tau_s > 0.0) c.motor_time_constant_s = static_cast<S>(o.motor_tau_s);
  if (o.drag_per_s >= 0.0) c.drag_per_s = static_cast<S>(o.drag_per_s);
  else if (file && file->drag_per_s) c.drag_per_s = static_cast<S>(*file->drag_per_s);
  c.substeps = o.substeps_given || !file || !file->substeps ? static_cast<int>(o.substeps) : *file->substeps;
  if (!make_dirs(o.out)) {
    std::fprintf(stderr, "quadftc-sim: cannot create output directory '%s'\n", o.out.c_str());
    return 1;
  }
  const std::string csv_path = o.out + "/timeseries.csv";
  std::FILE* csv = std::fopen(csv_path.c_str(), "w");
  if (csv == nullptr) {
    std::fprintf(stderr, "quadftc-sim: cannot write '%s'\n", csv_path.c_str());
    return 1;
  }
  // Speeds in the vehicle preset's unit (rad/s for the X450, rpm for the paper's testbed).
  std::fprintf(csv, "t_s,north_m,east_m,down_m,height_m,vn_mps,ve_mps,vd_mps,p_rad_s,q_rad_s,r_rad_s,axis_n,axis_e,"
                    "axis_d,des_n,des_e,des_d,axis_error_deg,speed1,speed2,speed3,speed4,reduced\n");
  sim::SpinningFlight<S> flight(c);
  const auto d = [](S x) { return static_cast<double>(x); };
  const double r2d = 180.0 / 3.14159265358979323846;
  long step = 0;
  for (; step < flight.step_count(); ++step) {
    const sim::SpinningRecord<S> r = flight.step();
    const bool last = flight.metrics().touched_ground || !flight.metrics().finite || step + 1 == flight.step_count();
    if (step % o.log_every == 0 || last) {
      std::fprintf(csv, "%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,",
                   d(r.t_s), d(r.position_m.x()), d(r.position_m.y()), d(r.position_m.z()), -d(r.position_m.z()),
                   d(r.velocity_mps.x()), d(r.velocity_mps.y()), d(r.velocity_mps.z()), d(r.body_rate_rad_s.x()),
                   d(r.body_rate_rad_s.y()), d(r.body_rate_rad_s.z()), d(r.thrust_axis_world.x()),
                   d(r.thrust_axis_world.y()), d(r.thrust_axis_world.z()), d(r.desired_axis_world.x()),
                   d(r.desired_axis_world.y()), d(r.desired_axis_world.z()), d(r.axis_error_rad) * r2d);
      std::fprintf(csv, "%.2f,%.2f,%.2f,%.2f,%d\n", d(r.rotor_speed(0)), d(r.rotor_speed(1)), d(r.rotor_speed(2)),
                   d(r.rotor_speed(3)), r.reduced_active ? 1 : 0);
    }
    if (last) break;
  }
  flight.finish();
  std::fclose(csv);
  const sim::SpinningMetrics<S>& m = flight.metrics();
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(); };
  const bool faulted = std::isfinite(sc.fault_time_s) || o.fault_rotor > 0;
  nlohmann::ordered_json js;
  js["scenario"] = scenario_name;
  js["controller"] = kSwitching;
  js["vehicle"] = vehicle;
  js["preset"] = "tuned";
  if (!o.scenario_file.empty()) js["scenario_file"] = o.scenario_file;
  js["mode"] = "altitude";
  js["scalar"] = o.scalar;
  js["imu"] = o.imu_given || !file ? o.imu : file->imu;
  js["seed"] = o.seed;
  js["height_m"] = num(d(c.altitude_m));
  js["duration_s"] = num(d(flight.plant().time_s()));
  js["fault_time_s"] = faulted ? num(d(t_af)) : nlohmann::ordered_json();
  js["crashed"] = m.crashed;
  js["touched_ground"] = m.touched_ground;
  js["touchdown_speed_mps"] = m.touched_ground ? num(d(m.touchdown_speed_mps)) : nlohmann::ordered_json();
  js["altitude_loss_m"] = num(d(m.altitude_loss_m));
  js["altitude_recovery_time_s"] = m.recovery_time_s >= S(0) ? num(d(m.recovery_time_s)) : nlohmann::ordered_json();
  // The thrust-axis window opens settle_s after the fault with the reduced law active; a run
  // that ended before it has no value (null), not 0.
  const bool window = m.detected_rotor >= 0 && flight.plant().time_s() > t_af + c.settle_s;
  js["thrust_axis_rms_deg"] = window ? num(d(m.axis_error_rms_rad) * r2d) : nlohmann::ordered_json();
  js["yaw_rate_mean_rad_s"] = window ? num(d(m.yaw_rate_mean_rad_s)) : nlohmann::ordered_json();
  js["horizontal_drift_max_m"] = num(d(m.horizontal_drift_max_m));
  js["detected_rotor"] = m.detected_rotor >= 0 ? nlohmann::ordered_json(m.detected_rotor + 1) : nlohmann::ordered_json();
  js["detect_time_s"] = m.detected_rotor >= 0 ? num(d(m.detect_time_s)) : nlohmann::ordered_json();
  js["diverged"] = !m.finite;
  js["control_steps"] = step < flight.step_count() ? step + 1 : flight.step_count();
  std::ofstream jf(o.out + "/metrics.json");
  jf << js.dump(2) << "\n";
  if (!jf) {
    std::fprintf(stderr, "quadftc-sim: cannot write '%s/metrics.json'\n", o.out.c_str());
    return 1;
  }
  std::printf("%s %s %s: %s, altitude loss %.2f m", scenario_name.c_str(), kSwitching, vehicle.c_str(),
              m.crashed ? "CRASHED" : (m.touched_ground ? "landed" : "airborne"), d(m.altitude_loss_m));
  if (m.touched_ground) std::printf(", touchdown %.2f m/s", d(m.touchdown_speed_mps));
  std::printf(" -> %s\n", o.out.c_str());
  return 0;
}

template <typename S>
int dispatch(const Options& o) {
  namespace sim = quadftc::sim;
  Resolved<S> rv;
  std::optional<quadftc::cli::ScenarioFile<S>> file;
  if (!o.scenario_file.empty()) {
    try {
      file = quadftc::cli::load_scenario_file<S>(o.scenario_file);
    } catch (const quadftc::cli::ScenarioFileError& e) {
      std::fprintf(stderr, "quadftc-sim: %s\n", e.what());
      return 1;
    }
  }
  rv.controller = !o.controller.empty() ? o.controller : (file && file->controller.name ? *file->controller.name : "");
  rv.preset = !o.preset.empty() ? o.preset : (file && file->controller.preset ? *file->controller.preset : "");
  const std::string vehicle = !o.vehicle.empty() ? o.vehicle
                              : (file && file->vehicle == "rflysim-x450") ? "rflysim-x450"
                                                                         : "paper";
  if (rv.controller == kSwitching || (vehicle == "rflysim-x450" && rv.controller.empty())) {
    if (file) {
      sim::Scenario<S> sc = file->named_scenario();
      if (o.duration_s > 0.0) sc.duration_s = static_cast<S>(o.duration_s);
      return run_switching<S>(o, vehicle, sc, file->name, file);
    }
    sim::ScenarioId id{};
    (void)sim::scenario_from_name(o.scenario.c_str(), id);  // parse() checked the name
    const S t_af = o.fault_time_s > 0.0 ? static_cast<S>(o.fault_time_s) : sim::default_fault_time_s<S>();
    const S duration = o.duration_s > 0.0 ? static_cast<S>(o.duration_s) : sim::default_duration_s<S>();
    return run_switching<S>(o, vehicle, sim::make_scenario<S>(id, t_af, duration), o.scenario, file);
  }
  if (vehicle != "paper") {
    std::fprintf(stderr,
                 "quadftc-sim: --vehicle %s flies --controller %s only (the other controllers' presets are the "
                 "paper testbed's, in rpm)\n",
                 vehicle.c_str(), kSwitching);
    return 1;
  }
  const auto* row = quadftc::cli::find_controller<S>(rv.controller);
  if (row == nullptr) {
    std::fprintf(stderr, "quadftc-sim: --controller must be one of %s (got '%s')\n",
                 quadftc::cli::controller_names().c_str(), rv.controller.c_str());
    return 1;
  }
  if (rv.preset != "paper" && rv.preset != "tuned") {
    std::fprintf(stderr, "quadftc-sim: --preset must be paper or tuned (got '%s')\n", rv.preset.c_str());
    return 1;
  }
  rv.altitude = o.altitude || (file && file->controller.altitude.value_or(false));
  rv.imu = o.imu_given || !file ? o.imu : file->imu;
  rv.use_mag = !o.no_mag && (!file || file->use_mag);
  if (file) {
    rv.scenario = file->name;
    sim::Scenario<S> sc = file->named_scenario();
    if (o.duration_s > 0.0) sc.duration_s = static_cast<S>(o.duration_s);
    rv.cfg = sim::default_config<S>(sc, o.seed);
    rv.cfg.mismatch = file->mismatch;
    if (file->drag_per_s) rv.cfg.drag_per_s = static_cast<S>(*file->drag_per_s);
    rv.cfg.substeps = o.substeps_given || !file->substeps ? static_cast<int>(o.substeps) : *file->substeps;
    rv.settings.sigma_rho = file->controller.sigma_rho.value_or(-1.0);
    rv.settings.sigma_kappa = file->controller.sigma_kappa.value_or(-1.0);
  } else {
    sim::ScenarioId id{};
    (void)sim::scenario_from_name(o.scenario.c_str(), id);  // parse() checked the name
    rv.scenario = o.scenario;
    const S t_af = o.fault_time_s > 0.0 ? static_cast<S>(o.fault_time_s) : sim::default_fault_time_s<S>();
    const S duration = o.duration_s > 0.0 ? static_cast<S>(o.duration_s) : sim::default_duration_s<S>();
    rv.cfg = sim::default_config<S>(sim::make_scenario<S>(id, t_af, duration), o.seed);
    rv.cfg.substeps = static_cast<int>(o.substeps);
  }
  (void)quadftc::cli::imu_from_name<S>(rv.imu, rv.cfg.imu);  // names checked by CLI11 / the reader
  rv.cfg.use_mag = rv.use_mag;
  rv.cfg.altitude_loop = rv.altitude;
  if (o.fault_rotor > 0) {
    const S t_af = std::isfinite(rv.cfg.scenario.fault_time_s) ? rv.cfg.scenario.fault_time_s
                                                                : sim::default_fault_time_s<S>();
    rv.cfg.scenario.faults = sim::FaultSchedule<S, 4>{};
    rv.cfg.scenario.faults.rotor[static_cast<std::size_t>(o.fault_rotor - 1)] =
        sim::step_fault<S>(t_af, static_cast<S>(o.fault_factor), static_cast<S>(o.fault_factor));
    rv.cfg.scenario.fault_time_s = t_af;
  }
  if (o.motor_tau_s > 0.0) {
    rv.cfg.mismatch.motor_time_constant_up_s = static_cast<S>(o.motor_tau_s);
    rv.cfg.mismatch.motor_time_constant_down_s = static_cast<S>(o.motor_tau_s);
  }
  rv.cfg.imu.gyro_noise_density *= static_cast<S>(o.gyro_noise_scale);
  if (o.drag_per_s >= 0.0) rv.cfg.drag_per_s = static_cast<S>(o.drag_per_s);
  if (o.no_yaw_trade) rv.cfg.trade_yaw_for_thrust = false;
  if (o.no_feed_forward) rv.cfg.reference_feed_forward = false;
  if (o.aided_attitude) rv.cfg.aided_attitude = true;
  if (o.telemetry.enabled) rv.cfg.esc_telemetry = true;
  rv.cfg.telemetry = quadftc::cli::telemetry_params<S>(o.telemetry);
  if (o.fault_site == "motor") rv.cfg.fault_site = sim::FaultSite::motor;
  rv.settings.paper_preset = rv.preset == "paper";
  rv.settings.altitude = rv.altitude;
  rv.settings.computer.telemetry_delay_steps = rv.cfg.esc_telemetry ? quadftc::cli::told_delay_steps(o.telemetry) : 0;
  rv.settings.computer.correction_interval = o.estimator_interval;
  if (o.sigma_rho >= 0.0) rv.settings.sigma_rho = o.sigma_rho;
  if (o.sigma_kappa >= 0.0) rv.settings.sigma_kappa = o.sigma_kappa;
  const auto law = row->make(rv.settings);
  return std::visit([&](const auto& l) { return run<S>(o, rv, l); }, law);
}

}  // namespace

int main(int argc, char** argv) {
  return quadftc::cli::guarded_main("quadftc-sim", [&] {
    Options o;
    const int parsed = parse(argc, argv, o);
    if (parsed == 2) return 0;
    if (parsed != 0) return 2;
    return o.scalar == "double" ? dispatch<double>(o) : dispatch<float>(o);
  });
}
