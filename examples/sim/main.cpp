// quadftc-sim: run one closed-loop scenario and write its time series and metrics.
//
//   quadftc-sim --scenario NAME --controller adaptive|nominal|pid|indi|indi-adaptive --preset paper|tuned
//               --out DIR [--seed N] [--duration S] [--fault-time S] [--altitude]
//               [--no-mag] [--imu mpu9250|uncalibrated|ideal] [--scalar float|double]
//               [--log-every N] [--substeps N] [--drag K]
//               [--sigma-rho S] [--sigma-kappa S]   (adaptation gains, all rotors)
//               [--fault-rotor N --fault-factor A]  (replace the faults: rotor N at alpha = beta = A)
//               [--motor-tau S] [--gyro-noise-scale X]  (plant rotor lag, gyro noise density factor)
//   quadftc-sim --list
//
// Writes DIR/timeseries.csv and DIR/metrics.json. Everything that simulates lives in
// include/quadftc/sim/; this file parses arguments and formats output.

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include "quadftc/sim/closed_loop.hpp"

namespace {

using quadftc::sim::ScenarioId;

struct Options {
  std::string scenario;
  std::string controller;
  std::string preset;
  std::string out;
  std::string imu = "mpu9250";
  std::string scalar = "float";
  std::uint64_t seed = 1;
  double duration_s = -1.0;
  double fault_time_s = -1.0;
  double drag_per_s = -1.0;
  double sigma_rho = -1.0;    // < 0: the preset's adaptation gains
  double sigma_kappa = -1.0;
  long fault_rotor = 0;        // 1..4: replace the scenario's faults by one step fault
  double fault_factor = -1.0;  // its alpha = beta
  double motor_tau_s = -1.0;   // > 0: both rotor lags of the plant
  double gyro_noise_scale = 1.0;
  bool altitude = false;
  bool use_mag = true;
  long log_every = 5;
  long substeps = 4;
};

void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: quadftc-sim --scenario NAME --controller adaptive|nominal|pid|indi|indi-adaptive\n"
               "                   --preset paper|tuned\n"
               "                   --out DIR [--seed N] [--duration S] [--fault-time S] [--altitude]\n"
               "                   [--no-mag] [--imu mpu9250|uncalibrated|ideal] [--scalar float|double]\n"
               "                   [--log-every N] [--substeps N] [--drag K_PER_S]\n"
               "                   [--sigma-rho S] [--sigma-kappa S]\n"
               "                   [--fault-rotor N --fault-factor A] [--motor-tau S] [--gyro-noise-scale X]\n"
               "       quadftc-sim --list\n");
}

void list_scenarios() {
  for (int i = 0; i < quadftc::sim::kScenarioCount; ++i) {
    const auto s = quadftc::sim::make_scenario<double>(static_cast<ScenarioId>(i));
    std::printf("%-16s %s\n", s.name, s.description);
  }
}

bool parse_double(const char* text, double& out) {
  if (text == nullptr || *text == '\0') return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (errno != 0 || end == text || *end != '\0' || !std::isfinite(v)) return false;
  out = v;
  return true;
}

bool parse_long(const char* text, long& out) {
  if (text == nullptr || *text == '\0') return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0') return false;
  out = v;
  return true;
}

bool parse_u64(const char* text, std::uint64_t& out) {
  if (text == nullptr || *text == '\0' || *text == '-') return false;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0') return false;
  out = static_cast<std::uint64_t>(v);
  return true;
}

// 0: run, 1: error (message printed), 2: --list / --help done.
int parse(int argc, char** argv, Options& o) {
  if (argc <= 1) {
    usage(stderr);
    return 1;
  }
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "quadftc-sim: %s needs a value\n", name);
        return nullptr;
      }
      return argv[++i];
    };
    if (a == "--list") {
      list_scenarios();
      return 2;
    }
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 2;
    }
    if (a == "--altitude") {
      o.altitude = true;
    } else if (a == "--no-mag") {
      o.use_mag = false;
    } else if (a == "--scenario" || a == "--controller" || a == "--preset" || a == "--out" || a == "--imu" ||
               a == "--scalar") {
      const char* v = value(a.c_str());
      if (v == nullptr) return 1;
      (a == "--scenario"     ? o.scenario
       : a == "--controller" ? o.controller
       : a == "--preset"     ? o.preset
       : a == "--out"        ? o.out
       : a == "--imu"        ? o.imu
                             : o.scalar) = v;
    } else if (a == "--seed") {
      if (!parse_u64(value("--seed"), o.seed)) {
        std::fprintf(stderr, "quadftc-sim: --seed needs a non-negative integer\n");
        return 1;
      }
    } else if (a == "--duration" || a == "--fault-time") {
      double v = 0.0;
      if (!parse_double(value(a.c_str()), v) || v <= 0.0 || v > 3600.0) {
        std::fprintf(stderr, "quadftc-sim: %s needs a number of seconds in (0, 3600]\n", a.c_str());
        return 1;
      }
      (a == "--duration" ? o.duration_s : o.fault_time_s) = v;
    } else if (a == "--sigma-rho" || a == "--sigma-kappa") {
      double& v = a == "--sigma-rho" ? o.sigma_rho : o.sigma_kappa;
      if (!parse_double(value(a.c_str()), v) || v < 0.0) {
        std::fprintf(stderr, "quadftc-sim: %s needs a non-negative number\n", a.c_str());
        return 1;
      }
    } else if (a == "--fault-rotor") {
      if (!parse_long(value("--fault-rotor"), o.fault_rotor) || o.fault_rotor < 1 || o.fault_rotor > 4) {
        std::fprintf(stderr, "quadftc-sim: --fault-rotor needs a rotor number 1..4\n");
        return 1;
      }
    } else if (a == "--fault-factor" || a == "--motor-tau" || a == "--gyro-noise-scale") {
      double v = 0.0;
      const double hi = a == "--fault-factor" ? 1.0 : a == "--motor-tau" ? 1.0 : 100.0;
      if (!parse_double(value(a.c_str()), v) || v < 0.0 || v > hi || (a != "--fault-factor" && v <= 0.0)) {
        std::fprintf(stderr, "quadftc-sim: %s needs a number in %s\n", a.c_str(),
                     a == "--fault-factor" ? "[0, 1]" : a == "--motor-tau" ? "(0, 1] s" : "(0, 100]");
        return 1;
      }
      (a == "--fault-factor" ? o.fault_factor : a == "--motor-tau" ? o.motor_tau_s : o.gyro_noise_scale) = v;
    } else if (a == "--drag") {
      if (!parse_double(value("--drag"), o.drag_per_s) || o.drag_per_s < 0.0 || o.drag_per_s > 10.0) {
        std::fprintf(stderr, "quadftc-sim: --drag needs a number in [0, 10] (1/s)\n");
        return 1;
      }
    } else if (a == "--log-every" || a == "--substeps") {
      long v = 0;
      if (!parse_long(value(a.c_str()), v) || v < 1 || v > 1000) {
        std::fprintf(stderr, "quadftc-sim: %s needs an integer in [1, 1000]\n", a.c_str());
        return 1;
      }
      (a == "--log-every" ? o.log_every : o.substeps) = v;
    } else {
      std::fprintf(stderr, "quadftc-sim: unknown argument '%s'\n", a.c_str());
      usage(stderr);
      return 1;
    }
  }
  ScenarioId id{};
  if (o.scenario.empty() || !quadftc::sim::scenario_from_name(o.scenario.c_str(), id)) {
    std::fprintf(stderr, "quadftc-sim: --scenario must be one of:");
    for (int i = 0; i < quadftc::sim::kScenarioCount; ++i)
      std::fprintf(stderr, " %s", quadftc::sim::scenario_name(static_cast<ScenarioId>(i)));
    std::fprintf(stderr, " (got '%s')\n", o.scenario.c_str());
    return 1;
  }
  if (o.controller != "adaptive" && o.controller != "nominal" && o.controller != "pid" && o.controller != "indi" &&
      o.controller != "indi-adaptive") {
    std::fprintf(stderr, "quadftc-sim: --controller must be adaptive, nominal, pid, indi or indi-adaptive (got '%s')\n",
                 o.controller.c_str());
    return 1;
  }
  if ((o.fault_rotor > 0) != (o.fault_factor >= 0.0)) {
    std::fprintf(stderr, "quadftc-sim: --fault-rotor and --fault-factor go together\n");
    return 1;
  }
  if (o.preset != "paper" && o.preset != "tuned") {
    std::fprintf(stderr, "quadftc-sim: --preset must be paper or tuned (got '%s')\n", o.preset.c_str());
    return 1;
  }
  if (o.imu != "mpu9250" && o.imu != "uncalibrated" && o.imu != "ideal") {
    std::fprintf(stderr, "quadftc-sim: --imu must be mpu9250, uncalibrated or ideal (got '%s')\n", o.imu.c_str());
    return 1;
  }
  if (o.scalar != "float" && o.scalar != "double") {
    std::fprintf(stderr, "quadftc-sim: --scalar must be float or double (got '%s')\n", o.scalar.c_str());
    return 1;
  }
  if (o.out.empty()) {
    std::fprintf(stderr, "quadftc-sim: --out DIR is required\n");
    return 1;
  }
  return 0;
}

bool make_dirs(const std::string& path) {
  std::string partial;
  for (std::size_t i = 0; i <= path.size(); ++i) {
    if (i == path.size() || path[i] == '/') {
      if (!partial.empty() && ::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) return false;
    }
    if (i < path.size()) partial += path[i];
  }
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// JSON number, or null when not finite.
void json_number(std::FILE* f, double v) {
  if (std::isfinite(v)) {
    std::fprintf(f, "%.9g", v);
  } else {
    std::fprintf(f, "null");
  }
}

template <typename S>
void json_vec4(std::FILE* f, const quadftc::Vec4<S>& v) {
  std::fprintf(f, "[");
  for (int i = 0; i < 4; ++i) {
    if (i) std::fprintf(f, ", ");
    json_number(f, static_cast<double>(v(i)));
  }
  std::fprintf(f, "]");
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

template <typename S, class Controller>
int run(const Options& o, Controller controller) {
  using namespace quadftc;
  sim::ScenarioId id{};
  (void)sim::scenario_from_name(o.scenario.c_str(), id);
  const S t_af = o.fault_time_s > 0.0 ? static_cast<S>(o.fault_time_s) : sim::default_fault_time_s<S>();
  const S duration = o.duration_s > 0.0 ? static_cast<S>(o.duration_s) : sim::default_duration_s<S>();
  sim::SimConfig<S> cfg = sim::default_config<S>(sim::make_scenario<S>(id, t_af, duration), o.seed);
  cfg.imu = o.imu == "ideal"          ? sim::ideal_imu<S>()
            : o.imu == "uncalibrated" ? sim::mpu9250_uncalibrated_imu<S>()
                                      : sim::mpu9250_imu<S>();
  cfg.use_mag = o.use_mag;
  cfg.altitude_loop = o.altitude;
  cfg.substeps = static_cast<int>(o.substeps);
  if (o.drag_per_s >= 0.0) cfg.drag_per_s = static_cast<S>(o.drag_per_s);
  if (o.fault_rotor > 0) {
    cfg.scenario.faults = sim::FaultSchedule<S, 4>{};
    cfg.scenario.faults.rotor[static_cast<std::size_t>(o.fault_rotor - 1)] =
        sim::step_fault<S>(t_af, static_cast<S>(o.fault_factor), static_cast<S>(o.fault_factor));
    cfg.scenario.fault_time_s = t_af;
  }
  if (o.motor_tau_s > 0.0) cfg.motor_time_constant_s = static_cast<S>(o.motor_tau_s);
  cfg.imu.gyro_noise_density *= static_cast<S>(o.gyro_noise_scale);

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
  for (; step < steps; ++step) {
    const auto t0 = std::chrono::steady_clock::now();
    const sim::StepRecord<S> rec = loop.step();
    busy_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    max_theta_hat = std::max({max_theta_hat, rec.theta_rho_hat.maxCoeff(), rec.theta_kappa_hat.maxCoeff()});
    if (step % o.log_every == 0 || step + 1 == steps || loop.metrics().diverged()) csv_row(csv, rec);
    if (loop.metrics().diverged()) break;  // the state is no longer meaningful
  }
  std::fclose(csv);

  const auto& m = loop.metrics();
  const double simulated_s = static_cast<double>(loop.time_s());
  std::FILE* js = std::fopen(json_path.c_str(), "w");
  if (js == nullptr) {
    std::fprintf(stderr, "quadftc-sim: cannot write '%s'\n", json_path.c_str());
    return 1;
  }
  std::fprintf(js, "{\n  \"scenario\": \"%s\",\n  \"controller\": \"%s\",\n  \"preset\": \"%s\",\n", o.scenario.c_str(),
               o.controller.c_str(), o.preset.c_str());
  std::fprintf(js, "  \"mode\": \"%s\",\n  \"scalar\": \"%s\",\n  \"imu\": \"%s\",\n  \"magnetometer\": %s,\n",
               o.altitude ? "altitude" : "attitude", o.scalar.c_str(), o.imu.c_str(), o.use_mag ? "true" : "false");
  std::fprintf(js, "  \"drag_per_s\": ");
  json_number(js, static_cast<double>(cfg.drag_per_s));
  std::fprintf(js, ",\n  \"fault_rotor\": %ld,\n  \"fault_factor\": ", o.fault_rotor);
  json_number(js, o.fault_rotor > 0 ? o.fault_factor : std::numeric_limits<double>::quiet_NaN());
  std::fprintf(js, ",\n  \"motor_time_constant_s\": ");
  json_number(js, static_cast<double>(cfg.motor_time_constant_s));
  std::fprintf(js, ",\n  \"gyro_noise_scale\": ");
  json_number(js, o.gyro_noise_scale);
  std::fprintf(js, ",\n  \"seed\": %llu,\n  \"duration_s\": ", static_cast<unsigned long long>(o.seed));
  json_number(js, simulated_s);
  std::fprintf(js, ",\n  \"fault_time_s\": ");
  json_number(js, static_cast<double>(m.fault_time_s()));
  std::fprintf(js, ",\n  \"peak_tilt_deg_after_fault\": ");
  json_number(js, static_cast<double>(m.peak_tilt_deg()));
  std::fprintf(js, ",\n  \"rms_tilt_deg\": ");
  json_number(js, static_cast<double>(m.rms_tilt_deg()));
  std::fprintf(js, ",\n  \"max_abs_yaw_drift_deg\": ");
  json_number(js, static_cast<double>(m.max_abs_yaw_drift_deg()));
  std::fprintf(js, ",\n  \"recovery_time_s\": ");
  json_number(js, m.recovered() ? static_cast<double>(m.recovery_time_s()) : std::numeric_limits<double>::quiet_NaN());
  std::fprintf(js, ",\n  \"saturated_fraction\": ");
  json_number(js, static_cast<double>(m.saturated_fraction()));
  std::fprintf(js, ",\n  \"diverged\": %s,\n  \"theta_rho_hat\": ", m.diverged() ? "true" : "false");
  json_vec4<S>(js, loop.theta_rho_hat());
  std::fprintf(js, ",\n  \"theta_kappa_hat\": ");
  json_vec4<S>(js, loop.theta_kappa_hat());
  std::fprintf(js, ",\n  \"theta_max\": ");
  json_number(js, static_cast<double>(loop.theta_max()));
  std::fprintf(js, ",\n  \"max_theta_hat\": ");
  json_number(js, static_cast<double>(max_theta_hat));
  std::fprintf(js, ",\n  \"max_rotor_rpm\": ");
  json_number(js, static_cast<double>(loop.max_rotor_rpm()));
  std::fprintf(js, ",\n  \"altitude_change_m\": ");
  json_number(js, static_cast<double>(loop.altitude_change_m()));
  std::fprintf(js, ",\n  \"rms_tilt_estimate_deg\": ");
  json_number(js, static_cast<double>(loop.estimate_metrics().rms_tilt_deg()));
  std::fprintf(js, ",\n  \"control_steps\": %ld", step < steps ? step + 1 : steps);
  std::fprintf(js, ",\n  \"sim_speed_x_realtime\": ");
  json_number(js, busy_s > 0.0 ? simulated_s / busy_s : std::numeric_limits<double>::quiet_NaN());
  std::fprintf(js, "\n}\n");
  std::fclose(js);
  std::printf("%s %s %s %s: peak tilt %.2f deg, rms %.3f deg, %s, %.0fx real time -> %s\n", o.scenario.c_str(),
              o.controller.c_str(), o.preset.c_str(), o.altitude ? "altitude" : "attitude",
              static_cast<double>(m.peak_tilt_deg()), static_cast<double>(m.rms_tilt_deg()),
              m.diverged() ? "DIVERGED" : "stable", busy_s > 0.0 ? simulated_s / busy_s : 0.0, o.out.c_str());
  return 0;
}

template <typename S>
int dispatch(const Options& o) {
  const bool paper = o.preset == "paper";
  const bool altitude = o.altitude;
  if (o.controller == "adaptive") {
    auto adaptation = paper ? quadftc::presets::paper_adaptation<S>() : quadftc::presets::tuned_adaptation<S>();
    for (std::size_t s = 0; s < 4; ++s) {
      if (o.sigma_rho >= 0.0) adaptation.sigma_rho[s] = static_cast<S>(o.sigma_rho);
      if (o.sigma_kappa >= 0.0) adaptation.sigma_kappa[s] = static_cast<S>(o.sigma_kappa);
    }
    return run<S>(o, quadftc::sim::make_adaptive<S>(paper, altitude, adaptation));
  }
  if (o.controller == "nominal") return run<S>(o, quadftc::sim::make_nominal<S>(paper, altitude));
  if (o.controller == "indi" || o.controller == "indi-adaptive") {
    return run<S>(o, quadftc::sim::make_indi<S>(altitude, o.controller == "indi-adaptive"));
  }
  return run<S>(o, quadftc::sim::make_pid<S>(altitude));  // parse() admits only the five names
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  const int parsed = parse(argc, argv, o);
  if (parsed == 2) return 0;
  if (parsed != 0) return 2;
  return o.scalar == "double" ? dispatch<double>(o) : dispatch<float>(o);
}
