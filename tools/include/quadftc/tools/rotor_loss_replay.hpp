#pragma once
/// @file rotor_loss_replay.hpp
/// @brief Offline rotor-loss detection on a PX4 log: extraction of the IMU and the motor
/// outputs from a parsed ULog, and a torque-residual detector (docs/replay.md).
///
/// DESKTOP ONLY (std::vector, std::string). The detector compares the angular acceleration
/// measured by the gyro (slope of a least-squares line through the last samples) with the
/// one the motor outputs predict: rotor speeds from the PWM through the vehicle's PWM map
/// (rotor_output.hpp, zero below the stop pulse) and a first-order motor lag, torques from
/// the X mixer (mixer.hpp, eq. 11) and the rigid-body equation J omega_dot = tau -
/// omega x J omega. A lost rotor s leaves the residual -lambda_s J^-1 b_s, b_s the torque
/// column of rotor s times its squared speed; lambda_s (0 healthy, 1 complete loss) is its
/// least-squares fit. Rotor s is reported when lambda_s is the largest, above a threshold,
/// explains most of the residual, and stays so for a hold time, while the vehicle is
/// airborne (predicted thrust above a fraction of the weight) for a settling time.
///
/// Drop-in point: RotorLossDetector::update() is the one function that maps a sample to
/// a detected rotor; a model-based estimator (e.g. a FaultReport source) replaces it.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "quadftc/fault_estimator.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/params.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/rotor_output.hpp"
#include "quadftc/tools/ulog.hpp"
#include "quadftc/types.hpp"

namespace quadftc::tools::replay {

/// One IMU sample of sensor_combined (log clock).
struct ImuSample {
  double time_s = 0.0;
  Vec3<double> gyro_rad_s = Vec3<double>::Zero();
  Vec3<double> accel_mps2 = Vec3<double>::Zero();
};

/// One actuator_outputs sample: the first four outputs [us] (PX4 motor order).
struct OutputSample {
  double time_s = 0.0;
  Vec4<double> pwm_us = Vec4<double>::Zero();
};

/// What the detector reads from a log.
struct ReplayData {
  std::vector<ImuSample> imu;
  std::vector<OutputSample> outputs;
  bool has_injection = false;
  double injection_time_s = 0.0;  ///< first vehicle_command 183 (log clock)
};

/// sensor_combined, actuator_outputs (instance 0) and vehicle_command 183 from a parsed
/// log. False with `error` when a topic or field is missing or no sample is readable.
inline bool extract(const ulog::Log& log, ReplayData& out, std::string& error) {
  out = ReplayData{};
  const ulog::Subscription* imu = log.find("sensor_combined");
  const ulog::Subscription* act = log.find("actuator_outputs");
  if (imu == nullptr) {
    error = "log has no sensor_combined";
    return false;
  }
  if (act == nullptr) {
    error = "log has no actuator_outputs";
    return false;
  }
  const long gyro = ulog::Log::field_index(*imu, "gyro_rad");
  const long accel = ulog::Log::field_index(*imu, "accelerometer_m_s2");
  const long output = ulog::Log::field_index(*act, "output");
  if (gyro < 0 || accel < 0 || imu->layout[static_cast<std::size_t>(gyro)].count < 3 ||
      imu->layout[static_cast<std::size_t>(accel)].count < 3) {
    error = "sensor_combined lacks gyro_rad[3] or accelerometer_m_s2[3]";
    return false;
  }
  if (output < 0 || act->layout[static_cast<std::size_t>(output)].count < 4) {
    error = "actuator_outputs lacks output[4]";
    return false;
  }
  for (std::size_t r = 0; r < imu->records.size(); ++r) {
    ImuSample s;
    std::uint64_t t = 0;
    bool ok = log.timestamp_us(*imu, r, t);
    for (std::size_t i = 0; i < 3 && ok; ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      ok = log.value(*imu, r, static_cast<std::size_t>(gyro), i, s.gyro_rad_s(ii)) &&
           log.value(*imu, r, static_cast<std::size_t>(accel), i, s.accel_mps2(ii));
    }
    if (!ok || !all_finite(s.gyro_rad_s)) continue;
    s.time_s = static_cast<double>(t) * 1e-6;
    if (!out.imu.empty() && !(s.time_s > out.imu.back().time_s)) continue;  // keep time increasing
    out.imu.push_back(s);
  }
  for (std::size_t r = 0; r < act->records.size(); ++r) {
    OutputSample s;
    std::uint64_t t = 0;
    bool ok = log.timestamp_us(*act, r, t);
    for (std::size_t i = 0; i < 4 && ok; ++i) {
      ok = log.value(*act, r, static_cast<std::size_t>(output), i, s.pwm_us(static_cast<Eigen::Index>(i)));
    }
    if (!ok || !all_finite(s.pwm_us)) continue;
    s.time_s = static_cast<double>(t) * 1e-6;
    if (!out.outputs.empty() && s.time_s < out.outputs.back().time_s) continue;
    out.outputs.push_back(s);
  }
  if (out.imu.empty() || out.outputs.empty()) {
    error = "no readable sensor_combined or actuator_outputs sample";
    return false;
  }
  if (const ulog::Subscription* cmd = log.find("vehicle_command")) {
    const long c = ulog::Log::field_index(*cmd, "command");
    for (std::size_t r = 0; c >= 0 && r < cmd->records.size(); ++r) {
      double v = 0.0;
      std::uint64_t t = 0;
      if (log.value(*cmd, r, static_cast<std::size_t>(c), 0, v) && v == 183.0 && log.timestamp_us(*cmd, r, t)) {
        out.has_injection = true;
        out.injection_time_s = static_cast<double>(t) * 1e-6;
        break;
      }
    }
  }
  return true;
}

/// Detector tuning (docs/replay.md gives the reasoning for each value).
struct DetectorConfig {
  int slope_window = 5;               ///< gyro samples in the angular-acceleration fit
  double loss_threshold = 0.5;        ///< lambda_s above which rotor s is a candidate
  double max_unexplained = 0.5;       ///< |r + lambda_s b_s| / |r| below this
  double hold_s = 0.010;              ///< candidate held this long before it is reported
  double airborne_thrust_fraction = 0.6;  ///< predicted thrust / weight to run at all
  double settle_s = 0.5;              ///< airborne this long before anything is reported (lift-off)
  double motor_time_constant_s = 0.02;    ///< lag from PWM to rotor speed
  double pwm_stop_us = 1050.0;            ///< below it the rotor stands still
};

/// One detector step's output.
struct DetectorOutput {
  int rotor = -1;                       ///< 0-based rotor reported this step, -1 none
  Vec4<double> loss = Vec4<double>::Zero();  ///< lambda_s
  Vec3<double> residual_rad_s2 = Vec3<double>::Zero();
  bool active = false;                  ///< airborne and the fit window full
};

/// The torque-residual detector (see the file comment).
class RotorLossDetector {
 public:
  RotorLossDetector(const VehicleParams<double>& vehicle, const PwmParams<double>& pwm, const DetectorConfig& config)
      : vehicle_(vehicle),
        config_(config),
        output_(pwm, vehicle),
        mixer_(x_mixer(vehicle)),
        inertia_(vehicle.inertia_kgm2[0], vehicle.inertia_kgm2[1], vehicle.inertia_kgm2[2]) {
    if (config_.slope_window < 3) config_.slope_window = 3;
    if (config_.slope_window > kMaxWindow) config_.slope_window = kMaxWindow;
  }

  /// Rotor speed [rad/s] a pulse width commands (zero below the stop pulse).
  [[nodiscard]] double speed_from_pwm(double pwm_us) const noexcept {
    if (!(pwm_us >= config_.pwm_stop_us)) return 0.0;
    return clamp(output_.speed_from_pulse_width(pwm_us), 0.0, vehicle_.rotor_speed_max);
  }

  /// Feed the motor outputs in effect from time t_s on.
  void set_outputs(const Vec4<double>& pwm_us) noexcept {
    for (Eigen::Index s = 0; s < 4; ++s) command_(s) = speed_from_pwm(pwm_us(s));
    if (!speed_started_) {
      speed_ = command_;
      speed_started_ = true;
    }
  }

  /// Rotor speeds after the motor lag at the last update() [unit of rho].
  [[nodiscard]] const Vec4<double>& speed() const noexcept { return speed_; }

  /// THE drop-in function: one gyro sample in, the rotor reported (if any) out.
  DetectorOutput update(double t_s, const Vec3<double>& gyro_rad_s) noexcept {
    DetectorOutput out;
    if (have_time_) {
      const double dt = t_s - last_t_;
      if (dt > 0.0) speed_ += (command_ - speed_) * (1.0 - std::exp(-dt / config_.motor_time_constant_s));
    }
    last_t_ = t_s;
    have_time_ = true;
    // Ring buffer of (t, gyro).
    times_[static_cast<std::size_t>(head_)] = t_s;
    gyros_[static_cast<std::size_t>(head_)] = gyro_rad_s;
    head_ = (head_ + 1) % config_.slope_window;
    if (filled_ < config_.slope_window) ++filled_;
    if (filled_ < config_.slope_window || !speed_started_) return out;
    // Least-squares slope of gyro against time over the window.
    double t_mean = 0.0;
    Vec3<double> g_mean = Vec3<double>::Zero();
    for (int i = 0; i < filled_; ++i) {
      t_mean += times_[static_cast<std::size_t>(i)];
      g_mean += gyros_[static_cast<std::size_t>(i)];
    }
    t_mean /= filled_;
    g_mean /= filled_;
    double stt = 0.0;
    Vec3<double> stg = Vec3<double>::Zero();
    for (int i = 0; i < filled_; ++i) {
      const double dt = times_[static_cast<std::size_t>(i)] - t_mean;
      stt += dt * dt;
      stg += dt * (gyros_[static_cast<std::size_t>(i)] - g_mean);
    }
    if (!(stt > 0.0)) return out;
    const Vec3<double> alpha = stg / stt;
    const Vec4<double> speed_sq = speed_.cwiseAbs2();
    const Vec4<double> w = mixer_ * speed_sq;
    if (!(w(0) >= config_.airborne_thrust_fraction * vehicle_.mass_kg * vehicle_.gravity_mps2)) {
      candidate_ = -1;
      airborne_ = false;
      return out;
    }
    if (!airborne_) {
      airborne_ = true;
      airborne_since_ = t_s;
    }
    out.active = true;
    const Vec3<double> omega = g_mean;
    const Vec3<double> predicted =
        (w.tail<3>() - omega.cross(inertia_.cwiseProduct(omega))).cwiseQuotient(inertia_);
    const Vec3<double> r = alpha - predicted;
    out.residual_rad_s2 = r;
    int best = -1;
    double best_loss = -1e300;
    for (Eigen::Index s = 0; s < 4; ++s) {
      const Vec3<double> b = (mixer_.col(s).tail<3>() * speed_sq(s)).cwiseQuotient(inertia_);
      const double bb = b.squaredNorm();
      if (!(bb > 0.0)) continue;
      out.loss(s) = -r.dot(b) / bb;
      if (out.loss(s) > best_loss) {
        best_loss = out.loss(s);
        best = static_cast<int>(s);
      }
    }
    bool candidate = false;
    if (best >= 0 && best_loss > config_.loss_threshold) {
      const Eigen::Index s = best;
      const Vec3<double> b = (mixer_.col(s).tail<3>() * speed_sq(s)).cwiseQuotient(inertia_);
      candidate = (r + best_loss * b).norm() < config_.max_unexplained * r.norm();
    }
    if (!candidate) {
      candidate_ = -1;
      return out;
    }
    if (best != candidate_) {
      candidate_ = best;
      candidate_since_ = t_s;
    }
    if (t_s - candidate_since_ >= config_.hold_s && t_s - airborne_since_ >= config_.settle_s) out.rotor = best;
    return out;
  }

 private:
  static constexpr int kMaxWindow = 32;
  VehicleParams<double> vehicle_;
  DetectorConfig config_;
  RotorOutput<double> output_;
  Mat4<double> mixer_;
  Vec3<double> inertia_;
  Vec4<double> command_ = Vec4<double>::Zero();
  Vec4<double> speed_ = Vec4<double>::Zero();
  bool speed_started_ = false;
  bool have_time_ = false;
  double last_t_ = 0.0;
  std::array<double, kMaxWindow> times_{};
  std::array<Vec3<double>, kMaxWindow> gyros_{};
  int head_ = 0;
  int filled_ = 0;
  int candidate_ = -1;
  double candidate_since_ = 0.0;
  bool airborne_ = false;
  double airborne_since_ = 0.0;
};

/// Result of a replay.
struct Detection {
  bool detected = false;
  int rotor = -1;        ///< 0-based (PX4 motor rotor + 1)
  double time_s = 0.0;   ///< log clock
  std::size_t active_samples = 0;  ///< samples on which the detector ran (airborne)
};

/// Run the detector over the log's samples in time order; the first report wins.
/// Each IMU sample sees the last actuator_outputs sample at or before its time.
inline Detection run(const ReplayData& data, const VehicleParams<double>& vehicle, const PwmParams<double>& pwm,
                     const DetectorConfig& config) {
  RotorLossDetector detector(vehicle, pwm, config);
  Detection d;
  std::size_t next_output = 0;
  for (const ImuSample& s : data.imu) {
    while (next_output < data.outputs.size() && data.outputs[next_output].time_s <= s.time_s) {
      detector.set_outputs(data.outputs[next_output].pwm_us);
      ++next_output;
    }
    const DetectorOutput o = detector.update(s.time_s, s.gyro_rad_s);
    if (o.active) ++d.active_samples;
    if (o.rotor >= 0) {
      d.detected = true;
      d.rotor = o.rotor;
      d.time_s = s.time_s;
      return d;
    }
  }
  return d;
}

/// Result of the FaultEstimator run over a log (first detection).
struct EstimatorDetection {
  bool detected = false;
  int rotor = -1;        ///< 0-based, the lowest rotor of the first non-empty detected mask
  double time_s = 0.0;   ///< log clock
  FaultReport<double> report{};  ///< at the first detection (or the end of the log without one)
};

/// The library's FaultEstimator (fault_estimator.hpp) offline on the same samples: gyro and
/// specific force of each IMU sample, the squared rotor speeds of RotorLossDetector::speed()
/// (PWM map and motor lag), the X mixer. It runs only while the detector is active
/// (airborne and settled); the estimator is interrupted whenever it is not (no ground contact
/// in its model). The first sample with a non-empty detected mask wins.
inline EstimatorDetection run_estimator(const ReplayData& data, const VehicleParams<double>& vehicle,
                                        const PwmParams<double>& pwm, const DetectorConfig& config,
                                        const FaultEstimatorParams<double>& params = {}) {
  RotorLossDetector detector(vehicle, pwm, config);
  FaultEstimator<double> estimator(vehicle, x_mixer(vehicle), params);
  EstimatorDetection d;
  std::size_t next_output = 0;
  bool was_active = false;
  double last_t = 0.0;
  for (const ImuSample& s : data.imu) {
    while (next_output < data.outputs.size() && data.outputs[next_output].time_s <= s.time_s) {
      detector.set_outputs(data.outputs[next_output].pwm_us);
      ++next_output;
    }
    const DetectorOutput o = detector.update(s.time_s, s.gyro_rad_s);
    if (!o.active) {
      if (was_active) estimator.interrupt();
      was_active = false;
      last_t = s.time_s;
      continue;
    }
    const double dt = s.time_s - last_t;
    last_t = s.time_s;
    if (!was_active) estimator.interrupt();
    was_active = true;
    (void)estimator.update(s.gyro_rad_s, s.accel_mps2, detector.speed().cwiseAbs2(), dt);
    const std::uint8_t mask = estimator.report().detected;
    if (mask != 0u) {
      d.detected = true;
      for (int r = 0; r < 4; ++r) {
        if (((mask >> r) & 1u) != 0u) {
          d.rotor = r;
          break;
        }
      }
      d.time_s = s.time_s;
      d.report = estimator.report();
      return d;
    }
  }
  d.report = estimator.report();
  return d;
}

}  // namespace quadftc::tools::replay
