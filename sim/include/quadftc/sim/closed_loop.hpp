#pragma once
/// @file sim/closed_loop.hpp
/// @brief One scenario in closed loop at the control rate: plant -> simulated IMU ->
/// Madgwick -> controller -> allocation -> adaptation -> zero-order-held rotor commands.
///
/// Conventions: as plant.hpp and imu.hpp (NED, FRD, scalar-first quaternion, speeds in
/// rpm). The controller only sees the filter's attitude estimate and the measured gyro
/// rate, never the true attitude; in the altitude mode it also gets p_z and v_z (an ideal
/// altitude measurement: the simulation has no barometer model). The filter starts from
/// one accelerometer/magnetometer sample taken at rest in the initial attitude (the
/// vehicle is held there before release), not from the true quaternion. The same block
/// of at-rest samples calibrates the gyro: its mean is subtracted from every later sample.
/// The metrics use the true attitude (metrics.hpp); with a setpoint schedule they use the
/// true attitude error q_d^* (x) q, so the tilt is the angle between the body z axis and the
/// desired one. The plant may differ from the controller's model (mismatch.hpp); the
/// controller, the allocator and the filter keep SimConfig::vehicle, ::mixer and ::imu's
/// nominal noise.
///
/// For fault injection (the reliability tests and campaigns) step() takes two hooks: one may
/// change the IMU sample before the loop sees it (dropouts, residual bias), one the squared
/// speeds before the plant gets them (a stuck rotor); disturb_body_rate() kicks the vehicle.
/// The loop records whether any value of any stage was ever non-finite or any command left
/// the rotor limits.

#include <cmath>
#include <cstdint>

#include "quadftc/allocation.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/detail/speed_blend.hpp"
#include "quadftc/esc_telemetry.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/rotor_output.hpp"
#include "quadftc/sim/controllers.hpp"
#include "quadftc/sim/imu.hpp"
#include "quadftc/sim/metrics.hpp"
#include "quadftc/sim/mismatch.hpp"
#include "quadftc/sim/plant.hpp"
#include "quadftc/sim/rng.hpp"
#include "quadftc/sim/scenario.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// ESC telemetry as the loop receives it (docs/simulation.md, "ESC telemetry"). The default
/// is ideal: the plant's exact speeds of the sample instant.
template <typename Scalar>
struct TelemetryParams {
  /// Send each speed through the bidirectional-DShot reply (esc_telemetry.hpp): the
  /// electrical period rounded to whole microseconds, in the reply's 9-bit mantissa.
  bool dshot = false;
  int pole_pairs = 7;   ///< of the motors (the eRPM per rpm); used with dshot
  int delay_steps = 0;  ///< control periods between a speed and the loop's reading of it, 0-4
  /// Each rotor's reply lost (a checksum error) with this probability, independently: the
  /// loop gets kNoRotorSpeed for it.
  Scalar drop_probability = Scalar(0);
};

/// Longest telemetry delay the simulator keeps [control periods]: the longest the laws can be
/// told (FaultEstimatorParams / IndiGains::telemetry_delay_steps); longer ones read as this.
constexpr int kMaxTelemetryDelaySteps = detail::SpeedBlend<double>::kMaxDelaySteps;

/// Everything one run needs besides the controller.
template <typename Scalar>
struct SimConfig {
  Scenario<Scalar> scenario{};
  VehicleParams<Scalar> vehicle{};  ///< the controller's model of the vehicle (the plant: with mismatch)
  Mat4<Scalar> mixer = Mat4<Scalar>::Zero();  ///< healthy M of the model (the plant's: with the CG offset)
  ImuParams<Scalar> imu{};
  MadgwickParams<Scalar> filter{};
  AxisPriority priority = AxisPriority::roll_pitch_thrust_yaw;
  bool trade_yaw_for_thrust = true;    ///< AllocatorParams::trade_yaw_for_thrust
  bool reference_feed_forward = true;  ///< the setpoint schedule's omega_d, omega_d_dot (Setpoint)
  /// Give the filter the plant's true acceleration (ImuSample::linear_accel_ned): an ideal
  /// velocity-aided attitude, as if from a perfect GNSS or vision velocity (docs/theory.md §12).
  bool aided_attitude = false;
  /// Give the loop the plant's rotor speeds of each sample instant (AttitudeLoop::step_measured):
  /// ideal ESC telemetry, which a fault estimator then uses instead of its motor model.
  bool esc_telemetry = false;
  TelemetryParams<Scalar> telemetry{};  ///< how the telemetry reaches the loop (with esc_telemetry)
  /// Where the scenario's faults act: on the rotors (default) or on the motors, whose speeds
  /// then fall short of the command (plant.hpp); the same wrench, other telemetry.
  FaultSite fault_site = FaultSite::rotor;
  std::uint64_t seed = 1u;
  Scalar control_dt_s = Scalar(1e-3);  ///< 1 ms: the paper's control period
  int substeps = 4;                    ///< plant RK4 steps per control period
  bool use_mag = true;                 ///< 9-axis (true) or 6-axis filter
  bool altitude_loop = false;          ///< close the altitude loop (ControlMode::altitude_attitude)
  Scalar drag_per_s = Scalar(0.3);     ///< horizontal linear drag of the plant [1/s] (rigid_body.hpp)
  int alignment_samples = 500;         ///< IMU samples averaged at rest to initialise the filter
  ModelMismatch<Scalar> mismatch{};    ///< how the plant differs from the model (default: not at all)
  MetricsParams<Scalar> metrics{};     ///< thresholds and windows of the metrics
};

/// The allocator's limits and priority of a configuration.
template <typename Scalar>
[[nodiscard]] inline AllocatorParams<Scalar> sim_allocator_params(const SimConfig<Scalar>& c) noexcept {
  AllocatorParams<Scalar> p = allocator_params<Scalar>(c.vehicle, c.priority);
  p.trade_yaw_for_thrust = c.trade_yaw_for_thrust;
  return p;
}

/// The paper's testbed ("+" frame, Table 1), MPU-9250 IMU, 1 kHz, 4 RK4 substeps.
/// Filter gain by Madgwick's rule beta = sqrt(3/4) x (gyro error per axis), with the gyro
/// error the per-sample white noise of the IMU model at the control rate (0.01 deg/s/sqrt(Hz)
/// at 1 kHz: 5.5e-3 rad/s, so beta = 4.8e-3 rad/s); the constant bias is removed by the
/// start-up calibration. A larger beta makes the estimate follow the specific force, which
/// in accelerated flight is not gravity (docs/reproduction.md shows the cost).
/// Assumptions of this simulation, not values from the paper: horizontal drag 0.3 1/s (the
/// paper's model has none; see rigid_body.hpp for why the filter needs some); 500 samples
/// (0.5 s) averaged at rest to initialise the filter.
template <typename Scalar>
[[nodiscard]] inline SimConfig<Scalar> default_config(const Scenario<Scalar>& scenario, std::uint64_t seed) noexcept {
  SimConfig<Scalar> c{};
  c.scenario = scenario;
  c.vehicle = presets::paper_testbed<Scalar>();
  c.mixer = plus_mixer<Scalar>(c.vehicle);
  c.imu = mpu9250_imu<Scalar>();
  c.seed = seed;
  c.control_dt_s = Scalar(1e-3);
  c.filter.beta = beta_from_gyro_error(c.imu.gyro_noise_density / std::sqrt(c.control_dt_s));
  c.priority = AxisPriority::roll_pitch_thrust_yaw;
  c.substeps = 4;
  c.use_mag = true;
  c.altitude_loop = false;
  c.drag_per_s = Scalar(0.3);
  c.alignment_samples = 500;
  return c;
}

/// The plant of a configuration: the model's vehicle and mixer with the mismatch applied.
template <typename Scalar>
[[nodiscard]] inline PlantParams<Scalar, 4> sim_plant_params(const SimConfig<Scalar>& c) noexcept {
  PlantParams<Scalar, 4> p = plant_params<Scalar>(plant_vehicle<Scalar>(c.vehicle, c.mismatch),
                                                  cg_offset_mixer<Scalar>(c.mixer, c.mismatch.cg_offset_m), c.substeps,
                                                  c.drag_per_s);
  p.motors = plant_motors<Scalar>(p.motors, c.mismatch);
  p.fault_site = c.fault_site;
  return p;
}

/// What one control step did (what the CLI logs).
template <typename Scalar>
struct StepRecord {
  Scalar t_s = Scalar(0);           ///< time at the end of the step
  Quat<Scalar> attitude;            ///< true
  Quat<Scalar> attitude_estimate;   ///< Madgwick's, used by the controller
  Vec3<Scalar> body_rate_rad_s;     ///< true omega
  Vec4<Scalar> command_rpm;         ///< sqrt of the applied squared-speed command
  Vec4<Scalar> rotor_rpm;           ///< rotor speeds after the lag, end of step
  Vec4<Scalar> theta_rho_hat;
  Vec4<Scalar> theta_kappa_hat;
  Vec4<Scalar> alpha;               ///< true fault factors
  Vec4<Scalar> beta;
  Scalar position_z_m = Scalar(0);  ///< NED, relative to the start
  Scalar velocity_z_mps = Scalar(0);
  std::uint8_t saturated = 0u;      ///< Allocation::saturated bits
  std::uint32_t status = 0u;        ///< OR of every stage's quadftc::Status bits
  FaultReport<Scalar> fault{};      ///< StepResult::fault (healthy default without an estimator)
};

/// Hook that leaves the IMU sample alone: hook(ImuMeasurement&, t_s).
struct NoImuHook {
  template <typename Scalar>
  void operator()(ImuMeasurement<Scalar>& /*m*/, Scalar /*t_s*/) const noexcept {}
};
/// Hook that leaves the applied squared speeds alone: hook(Vec4& omega_sq, const Plant&, t_s).
struct NoCommandHook {
  template <typename Scalar, class PlantT>
  void operator()(Vec4<Scalar>& /*omega_sq*/, const PlantT& /*plant*/, Scalar /*t_s*/) const noexcept {}
};

/// The closed loop. Controller models the Controller concept of docs/architecture.md.
/// Invariant: allocation-free; step() is noexcept and deterministic for a given seed.
template <typename Scalar, class Controller>
class ClosedLoop {
 public:
  ClosedLoop(const SimConfig<Scalar>& config, const Controller& controller) noexcept
      : config_(config),
        plant_(sim_plant_params<Scalar>(config), config.scenario.faults),
        imu_(scaled_imu_noise<Scalar>(config.imu, config.mismatch.imu_noise_scale), config.seed),
        loop_(controller, sim_allocator_params<Scalar>(config),
              RotorOutput<Scalar>(presets::paper_pwm<Scalar>(), config.vehicle), config.filter,
              config.imu.gyro_range_rad_s),
        metrics_(config.scenario.fault_time_s, config.metrics),
        estimate_metrics_(config.scenario.fault_time_s, config.metrics),
        altitude_loss_(config.scenario.fault_time_s),
        telemetry_rng_(config.seed, 0x7e1e3e7fULL) {
    RigidBodyState<Scalar> x0;
    x0.attitude = from_euler_zyx<Scalar>(config.scenario.initial_roll_rad, config.scenario.initial_pitch_rad,
                                         config.scenario.initial_yaw_rad);
    const Scalar hover = std::sqrt(config.vehicle.mass_kg * config.vehicle.gravity_mps2 /
                                   (Scalar(4) * config.vehicle.thrust_coeff));
    plant_.reset(x0, RotorVector<Scalar, 4>::Constant(hover));
    // Held at rest in the initial attitude, the accelerometer feels gravity only; the
    // filter is aligned from the mean of a block of such samples (noise and bias included).
    const Vec3<Scalar> at_rest = rotation_matrix<Scalar>(x0.attitude).transpose() *
                                 Vec3<Scalar>(Scalar(0), Scalar(0), -config.vehicle.gravity_mps2);
    Vec3<Scalar> accel_sum = Vec3<Scalar>::Zero();
    Vec3<Scalar> mag_sum = Vec3<Scalar>::Zero();
    Vec3<Scalar> gyro_sum = Vec3<Scalar>::Zero();
    const int n_align = config.alignment_samples >= 1 ? config.alignment_samples : 1;
    for (int i = 0; i < n_align; ++i) {
      const ImuMeasurement<Scalar> m = imu_.sample(x0.attitude, Vec3<Scalar>::Zero(), at_rest, config.control_dt_s);
      accel_sum += m.accel_mps2;
      mag_sum += m.mag_ut;
      gyro_sum += m.gyro_rad_s;
    }
    // Start-up gyro calibration: the mean at-rest rate is the bias estimate.
    gyro_offset_ = gyro_sum / static_cast<Scalar>(n_align);
    init_status_ = config.use_mag ? loop_.filter().init_from_accel_mag(accel_sum, mag_sum)
                                  : loop_.filter().init_from_accel(accel_sum);
    setpoint_.attitude = Quat<Scalar>::Identity();
    setpoint_.position_z_m = Scalar(0);
    const Scalar n = config.scenario.duration_s / config.control_dt_s;
    steps_ = static_cast<long>(n + Scalar(0.5));
  }

  /// Number of control steps in the scenario.
  [[nodiscard]] long step_count() const noexcept { return steps_; }

  /// One control period: sample the IMU, run the library's AttitudeLoop (filter, law,
  /// allocation, adaptation, rotor output) on it, hold its command on the plant for dt.
  [[nodiscard]] StepRecord<Scalar> step() noexcept { return step(NoImuHook{}, NoCommandHook{}); }

  /// The same step with fault-injection hooks: imu_hook(ImuMeasurement& m, t) sees the raw
  /// sample before the loop, command_hook(Vec4& omega_sq, const Plant& plant, t) the squared
  /// speeds before the plant.
  template <class ImuHook, class CommandHook>
  [[nodiscard]] StepRecord<Scalar> step(const ImuHook& imu_hook, const CommandHook& command_hook) noexcept {
    const Scalar dt = config_.control_dt_s;
    const Scalar t = plant_.time_s();
    const RigidBodyState<Scalar>& x = plant_.state();
    ImuMeasurement<Scalar> m = imu_.sample(x.attitude, x.body_rate_rad_s, plant_.specific_force_body(), dt);
    imu_hook(m, t);
    ImuSample<Scalar> sample{m.gyro_rad_s - gyro_offset_, m.accel_mps2, m.mag_ut, config_.use_mag};
    if (config_.aided_attitude) {
      // a = R f + (0, 0, g): the acceleration whose specific force the IMU measured (noise-free).
      sample.linear_accel_ned = x.attitude * plant_.specific_force_body();
      sample.linear_accel_ned.z() += plant_.body().params().gravity_mps2;
      sample.has_linear_accel = true;
    }
    if (!config_.scenario.setpoint.empty()) setpoint_ = config_.scenario.setpoint.at(t, config_.reference_feed_forward);
    // Altitude mode is fed the true p_z, v_z: the library has no altitude estimator.
    const StepResult<Scalar> out =
        config_.esc_telemetry
            ? loop_.step_measured(sample, telemetry(plant_.rotors().speed()), setpoint_, dt, x.position_m.z(),
                                  x.velocity_mps.z())
            : loop_.step(sample, setpoint_, dt, x.position_m.z(), x.velocity_mps.z());
    Vec4<Scalar> applied = out.omega_sq;
    command_hook(applied, static_cast<const Plant<Scalar, 4>&>(plant_), t);
    Status status = out.status | plant_.command(applied);
    plant_.step(dt);

    const RigidBodyState<Scalar>& y = plant_.state();
    StepRecord<Scalar> r;
    r.t_s = plant_.time_s();
    r.attitude = y.attitude;
    r.attitude_estimate = loop_.filter().attitude();
    r.body_rate_rad_s = y.body_rate_rad_s;
    r.command_rpm = plant_.rotors().command();
    r.rotor_rpm = plant_.rotors().speed();
    r.theta_rho_hat = out.theta_rho_hat;
    r.theta_kappa_hat = out.theta_kappa_hat;
    r.alpha = plant_.faults().alpha(r.t_s);
    r.beta = plant_.faults().beta(r.t_s);
    r.position_z_m = y.position_m.z();
    r.velocity_z_mps = y.velocity_mps.z();
    r.saturated = out.saturated;
    r.status = bits(status);
    r.fault = out.fault;
    const bool finite = all_finite(y.position_m) && all_finite(y.velocity_mps) && all_finite(y.body_rate_rad_s);
    const bool outputs_finite = all_finite(y.attitude) && all_finite(r.attitude_estimate) && all_finite(out.omega_sq) &&
                                all_finite(out.speed) && all_finite(out.pulse_width_us) && all_finite(out.wrench) &&
                                all_finite(out.attitude) && all_finite(out.theta_rho_hat) &&
                                all_finite(out.theta_kappa_hat) && all_finite(loop_.controller().effectiveness());
    const AllocatorParams<Scalar>& limits = loop_.allocator().params();
    ever_non_finite_ = ever_non_finite_ || !finite || !outputs_finite;
    ever_out_of_limits_ = ever_out_of_limits_ || !((out.omega_sq.array() >= limits.omega_sq_min).all() &&
                                                   (out.omega_sq.array() <= limits.omega_sq_max).all());
    status_ |= status;
    if (all_finite(y.attitude)) last_tilt_deg_ = tilt_angle<Scalar>(y.attitude) * Constants<Scalar>::rad_to_deg();
    if (config_.scenario.setpoint.empty()) {
      metrics_.add(r.t_s, y.attitude, out.saturated != 0u, finite);
      estimate_metrics_.add(r.t_s, r.attitude_estimate, out.saturated != 0u, true);
    } else {
      const Quat<Scalar> q_d_conj = setpoint_.attitude.conjugate();
      metrics_.add(r.t_s, q_d_conj * y.attitude, out.saturated != 0u, finite);
      estimate_metrics_.add(r.t_s, q_d_conj * r.attitude_estimate, out.saturated != 0u, true);
    }
    altitude_loss_.add(r.t_s, y.position_m.z());
    for (int s = 0; s < 4; ++s) max_rotor_rpm_ = r.rotor_rpm(s) > max_rotor_rpm_ ? r.rotor_rpm(s) : max_rotor_rpm_;
    return r;
  }

  /// Steps (with the hooks) until time t_end_s.
  template <class ImuHook = NoImuHook, class CommandHook = NoCommandHook>
  void run_until(Scalar t_end_s, const ImuHook& imu_hook = {}, const CommandHook& command_hook = {}) noexcept {
    while (plant_.time_s() < t_end_s - config_.control_dt_s / Scalar(2)) (void)step(imu_hook, command_hook);
  }

  /// Disturbance: the true body rate jumps to omega [rad/s] (attitude, rotor speeds, time kept).
  void disturb_body_rate(const Vec3<Scalar>& omega_rad_s) noexcept {
    RigidBodyState<Scalar> x = plant_.state();
    x.body_rate_rad_s = omega_rad_s;
    plant_.reset(x, plant_.rotors().speed(), plant_.time_s());
  }

  /// Whether any plant state or loop output was non-finite at the end of any step so far.
  [[nodiscard]] bool ever_non_finite() const noexcept { return ever_non_finite_; }
  /// Whether any allocated squared speed left [omega_sq_min, omega_sq_max] in any step so far.
  [[nodiscard]] bool ever_out_of_limits() const noexcept { return ever_out_of_limits_; }
  /// OR of every step's Status bits so far.
  [[nodiscard]] Status status() const noexcept { return status_; }
  /// True tilt at the end of the last step with a finite attitude [deg].
  [[nodiscard]] Scalar last_tilt_deg() const noexcept { return last_tilt_deg_; }
  [[nodiscard]] const Madgwick<Scalar>& filter() const noexcept { return loop_.filter(); }
  [[nodiscard]] const AttitudeLoop<Scalar, Controller>& loop() const noexcept { return loop_; }
  [[nodiscard]] const MetricsAccumulator<Scalar>& metrics() const noexcept { return metrics_; }
  /// The same metrics of the filter's estimate: what the controller regulates.
  [[nodiscard]] const MetricsAccumulator<Scalar>& estimate_metrics() const noexcept { return estimate_metrics_; }
  [[nodiscard]] Scalar time_s() const noexcept { return plant_.time_s(); }
  [[nodiscard]] Vec4<Scalar> theta_rho_hat() const noexcept {
    return estimates_of<Scalar>(loop_.controller()).theta_rho_hat;
  }
  [[nodiscard]] Vec4<Scalar> theta_kappa_hat() const noexcept {
    return estimates_of<Scalar>(loop_.controller()).theta_kappa_hat;
  }
  [[nodiscard]] Scalar theta_max() const noexcept { return controller_theta_max<Scalar>(loop_.controller()); }
  [[nodiscard]] Scalar max_rotor_rpm() const noexcept { return max_rotor_rpm_; }
  [[nodiscard]] Scalar altitude_change_m() const noexcept { return plant_.state().position_m.z(); }
  /// Largest drop below the altitude at the fault time (metrics.hpp), every mode.
  [[nodiscard]] Scalar altitude_loss_m() const noexcept { return altitude_loss_.altitude_loss_m(); }
  /// The setpoint of the last step.
  [[nodiscard]] const Setpoint<Scalar>& setpoint() const noexcept { return setpoint_; }
  [[nodiscard]] Status init_status() const noexcept { return init_status_; }
  [[nodiscard]] const Plant<Scalar, 4>& plant() const noexcept { return plant_; }
  [[nodiscard]] const Controller& controller() const noexcept { return loop_.controller(); }

 private:
  // The speeds the loop reads this step: the plant's speeds delay_steps ago, each through the
  // DShot reply and its loss if so configured (TelemetryParams).
  [[nodiscard]] Vec4<Scalar> telemetry(const Vec4<Scalar>& speed_now) noexcept {
    const TelemetryParams<Scalar>& c = config_.telemetry;
    // Before the first step the rotors were at rest at their first speeds (the line's oldest).
    const Vec4<Scalar> delayed = speed_history_.push(speed_now, c.delay_steps);
    Vec4<Scalar> read = delayed;
    for (int s = 0; s < 4; ++s) {
      if (c.dshot) {
        const std::uint16_t word = dshot_telemetry_word(dshot_period_us<Scalar>(delayed(s), c.pole_pairs));
        read(s) = dshot_rotor_speed<Scalar>(decode_dshot_gcr(gcr_encode(word)), c.pole_pairs);
      }
      if (c.drop_probability > Scalar(0) && telemetry_rng_.uniform() < c.drop_probability) {
        read(s) = Scalar(kNoRotorSpeed);
      }
    }
    return read;
  }

  SimConfig<Scalar> config_;
  Plant<Scalar, 4> plant_;
  ImuModel<Scalar> imu_;
  AttitudeLoop<Scalar, Controller> loop_;
  MetricsAccumulator<Scalar> metrics_;
  MetricsAccumulator<Scalar> estimate_metrics_;
  AltitudeLossAccumulator<Scalar> altitude_loss_;
  Setpoint<Scalar> setpoint_{};
  Vec3<Scalar> gyro_offset_ = Vec3<Scalar>::Zero();
  detail::DelayLine<Scalar, kMaxTelemetryDelaySteps> speed_history_{};
  Rng<Scalar> telemetry_rng_;  ///< reply losses (its own stream of the run's seed)
  Status init_status_ = Status::ok;
  Scalar max_rotor_rpm_ = Scalar(0);
  Scalar last_tilt_deg_ = Scalar(0);
  Status status_ = Status::ok;
  long steps_ = 0;
  bool ever_non_finite_ = false;
  bool ever_out_of_limits_ = false;
};

}  // namespace quadftc::sim
