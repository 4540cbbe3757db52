// quadftc-replay: reads a PX4 ULog, extracts sensor_combined, actuator_outputs and the
// fault-injection command (vehicle_command 183), runs the rotor-loss detector offline and
// reports when and which rotor it detects (docs/replay.md).
//
// Exit codes: 0 the log was read (whether or not a rotor was detected), 1 the log could
// not be read or lacks the topics, 2 bad command line.

#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "guarded_main.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/tools/rotor_loss_replay.hpp"
#include "quadftc/tools/ulog.hpp"

namespace {

int run(int argc, char** argv) {
  namespace replay = quadftc::tools::replay;
  CLI::App app{"quadftc-replay: offline rotor-loss detection on a PX4 ULog (.ulg)"};
  std::string path;
  std::string vehicle_name = "rflysim-x450";
  bool json = false;
  replay::DetectorConfig config;
  config.motor_time_constant_s = quadftc::presets::rflysim_x450_motor_time_constant_s<double>();
  config.pwm_stop_us = quadftc::presets::rflysim_x450_pwm_stop_us<double>();
  app.add_option("log", path, "PX4 .ulg file")->required();
  app.add_option("--vehicle", vehicle_name, "vehicle preset giving the PWM map, mixer and inertia")
      ->check(CLI::IsMember({"rflysim-x450"}));
  app.add_flag("--json", json, "print one JSON object instead of text");
  app.add_option("--loss-threshold", config.loss_threshold, "fitted loss fraction that makes a rotor a candidate")
      ->check(CLI::Range(0.05, 2.0));
  app.add_option("--hold-s", config.hold_s, "time a candidate must persist [s]")->check(CLI::Range(0.0, 1.0));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  quadftc::tools::ulog::Log log;
  if (!log.parse_file(path)) {
    std::fprintf(stderr, "quadftc-replay: %s: %s\n", path.c_str(), log.error().c_str());
    return 1;
  }
  replay::ReplayData data;
  std::string error;
  if (!replay::extract(log, data, error)) {
    std::fprintf(stderr, "quadftc-replay: %s: %s\n", path.c_str(), error.c_str());
    return 1;
  }
  const auto vehicle = quadftc::presets::rflysim_x450<double>();
  const auto pwm = quadftc::presets::rflysim_x450_pwm<double>();
  const replay::Detection d = replay::run(data, vehicle, pwm, config);
  const replay::EstimatorDetection e = replay::run_estimator(data, vehicle, pwm, config);

  if (json) {
    nlohmann::json j;
    j["log"] = path;
    j["vehicle"] = vehicle_name;
    j["imu_samples"] = data.imu.size();
    j["output_samples"] = data.outputs.size();
    j["active_samples"] = d.active_samples;
    j["detected_rotor"] = d.detected ? nlohmann::json(d.rotor + 1) : nlohmann::json(nullptr);
    j["detect_time_s"] = d.detected ? nlohmann::json(d.time_s) : nlohmann::json(nullptr);
    j["injection_time_s"] = data.has_injection ? nlohmann::json(data.injection_time_s) : nlohmann::json(nullptr);
    j["delay_s"] = d.detected && data.has_injection ? nlohmann::json(d.time_s - data.injection_time_s)
                                                    : nlohmann::json(nullptr);
    j["estimator_detected_rotor"] = e.detected ? nlohmann::json(e.rotor + 1) : nlohmann::json(nullptr);
    j["estimator_detect_time_s"] = e.detected ? nlohmann::json(e.time_s) : nlohmann::json(nullptr);
    j["estimator_delay_s"] = e.detected && data.has_injection ? nlohmann::json(e.time_s - data.injection_time_s)
                                                              : nlohmann::json(nullptr);
    nlohmann::json theta = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) theta.push_back(e.report.theta(r));
    j["estimator_theta"] = theta;
    j["estimator_complete_loss_mask"] = e.report.complete_loss;
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("log: %s (%zu IMU samples, %zu output samples)\n", path.c_str(), data.imu.size(), data.outputs.size());
  if (data.has_injection) {
    std::printf("injection command (vehicle_command 183) at %.6f s\n", data.injection_time_s);
  } else {
    std::printf("no injection command in the log\n");
  }
  if (d.detected) {
    std::printf("detected: motor %d (PX4 numbering) at %.6f s", d.rotor + 1, d.time_s);
    if (data.has_injection) std::printf(", %.1f ms after the injection", (d.time_s - data.injection_time_s) * 1e3);
    std::printf("\n");
  } else {
    std::printf("no rotor loss detected\n");
  }
  if (e.detected) {
    std::printf("FaultEstimator: motor %d at %.6f s", e.rotor + 1, e.time_s);
    if (data.has_injection) std::printf(", %.1f ms after the injection", (e.time_s - data.injection_time_s) * 1e3);
    std::printf("\n");
  } else {
    std::printf("FaultEstimator: no rotor detected\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return quadftc::cli::guarded_main("quadftc-replay", [&] { return run(argc, argv); });
}
