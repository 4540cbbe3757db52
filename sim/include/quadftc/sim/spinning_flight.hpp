#pragma once
/// @file sim/spinning_flight.hpp
/// @brief Closed loop for the rotor-loss studies (docs/rotor_loss.md): plant with rotor
/// gyroscopic terms and motor lag -> IMU model -> AttitudeLoop running the switching law
/// (NominalBackstepping <-> ReducedAttitude, reduced_attitude.hpp) -> rotors, with a
/// horizontal position loop and a rotor-speed loss check.
///
/// Conventions: NED / FRD as plant.hpp; speeds in the vehicle preset's unit. As in
/// closed_loop.hpp the controller gets the filter's attitude and the measured gyro, and an
/// ideal position/velocity measurement (no position estimator in the library). The
/// horizontal loop turns position error into a desired thrust direction d_W (the setpoint
/// attitude's thrust axis): a* = -kp (p - p_d) - kd v, |a*| <= a_max, d_W = (a*_x, a*_y, -g)
/// normalised. The loss check reads the measured rotor speed (ESC telemetry: the plant's
/// speed, 0 for a rotor whose fault factor is 0, i.e. a stopped motor) against the command.
/// Metrics: crashed when the vehicle reaches the ground (p_z >= ground) faster than the
/// touchdown threshold or tilted beyond 90 deg there; altitude loss = largest p_z - p_zd
/// after the fault; thrust-axis error = angle between R n_bar and d_W while the reduced law
/// is active, after a settling time.

#include <cmath>
#include <cstdint>

#include "quadftc/allocation.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/reduced_attitude.hpp"
#include "quadftc/rotor_output.hpp"
#include "quadftc/sim/faults.hpp"
#include "quadftc/sim/imu.hpp"
#include "quadftc/sim/plant.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// Everything one spinning-flight run needs.
template <typename Scalar>
struct SpinningFlightConfig {
  VehicleParams<Scalar> vehicle{};
  PwmParams<Scalar> pwm{};
  Mat4<Scalar> mixer = Mat4<Scalar>::Zero();
  Scalar rotor_inertia_kgm2{};
  Scalar motor_time_constant_s{};
  ImuParams<Scalar> imu{};
  Scalar imu_noise_scale = Scalar(1);     ///< multiplies the IMU noise densities
  FaultSchedule<Scalar, 4> faults{};
  Scalar fault_time_s{};                     ///< for the metrics
  Scalar duration_s{};
  Scalar altitude_m{};                       ///< initial and commanded height above ground
  Scalar control_dt_s = Scalar(1e-3);
  int substeps = 4;
  std::uint64_t seed = 1;
  ReducedAttitudeGains<Scalar> reduced{};
  BacksteppingGains<Scalar> normal{};
  Scalar kp_xy = Scalar(0.8);              ///< horizontal position gain [1/s^2]
  Scalar kd_xy = Scalar(1.2);              ///< horizontal velocity gain [1/s]
  Scalar a_xy_max = Scalar(2);             ///< horizontal acceleration bound [m/s^2]
  Scalar drag_per_s = Scalar(0.3);         ///< horizontal linear drag (rigid_body.hpp)
  Scalar touchdown_crash_mps = Scalar(2);  ///< touchdown speed above it is a crash
  Scalar settle_s = Scalar(3);             ///< thrust-axis rms from fault + settle_s on
  Scalar loss_ratio = Scalar(0.3);         ///< measured < ratio x command = stopped
  Scalar loss_hold_s = Scalar(0.01);
  /// Optional manoeuvre: roll setpoint of this size [rad] from t0 to t1 (normal law).
  Scalar manoeuvre_rad = Scalar(0);
  Scalar manoeuvre_t0_s = Scalar(0);
  Scalar manoeuvre_t1_s = Scalar(0);
  /// Horizontal target (NED north, east) [m] reached by a ramp of speed target_speed from t.
  Scalar target_north_m = Scalar(0);
  Scalar target_east_m = Scalar(0);
  Scalar target_start_s = Scalar(0);
  Scalar target_speed_mps = Scalar(0.5);
};

/// Reduced-attitude gains of the X450 rotor-loss study with the capture from hover on
/// (docs/capture.md): 16 deg tilt (relaxed hover at 32.2 rad/s body z rate, inside the
/// MPU-9250 range, neighbours at 370 rad/s, above the lowest running speed), capture phase
/// until |omega_z| = 30 rad/s, back to it below 15 rad/s.
template <typename Scalar>
[[nodiscard]] inline ReducedAttitudeGains<Scalar> x450_capture_gains(Scalar motor_time_constant_s) noexcept {
  ReducedAttitudeGains<Scalar> g = default_reduced_attitude_gains<Scalar>();
  g.tilt_rad = Scalar(16) * Constants<Scalar>::deg_to_rad();
  g.capture_exit_rate_rad_s = Scalar(30);
  g.capture_enter_rate_rad_s = Scalar(15);
  g.motor_time_constant_s = motor_time_constant_s;
  return g;
}

/// X450 preset with 20 ms motor lag, MPU-9250 IMU, rotor loss of `rotor` at t_fault.
template <typename Scalar>
[[nodiscard]] inline SpinningFlightConfig<Scalar> x450_rotor_loss_config(int rotor, Scalar t_fault, Scalar duration_s,
                                                                         std::uint64_t seed) noexcept {
  SpinningFlightConfig<Scalar> c;
  c.vehicle = presets::rflysim_x450<Scalar>();
  c.pwm = presets::rflysim_x450_pwm<Scalar>();
  c.mixer = x_mixer<Scalar>(c.vehicle);
  c.rotor_inertia_kgm2 = presets::rflysim_x450_rotor_inertia_kgm2<Scalar>();
  c.motor_time_constant_s = presets::rflysim_x450_motor_time_constant_s<Scalar>();
  c.imu = mpu9250_imu<Scalar>();
  if (rotor >= 0 && rotor < 4) c.faults.rotor[static_cast<std::size_t>(rotor)] = complete_loss<Scalar>(t_fault);
  c.fault_time_s = t_fault;
  c.duration_s = duration_s;
  c.altitude_m = Scalar(10);
  c.seed = seed;
  c.reduced = x450_capture_gains<Scalar>(c.motor_time_constant_s);
  c.normal = presets::tuned_gains<Scalar>();
  return c;
}

/// The paper's testbed (Table 1, "+" frame, rpm) in the same loop: what its thrust-to-weight
/// of 1.35 allows after a rotor loss (docs/rotor_loss.md). The paper gives neither a rotor
/// inertia nor a motor lag: no gyroscopic rotor terms (J_r = 0, as its model) and the
/// X450's 20 ms lag, stated as assumptions of this run.
template <typename Scalar>
[[nodiscard]] inline SpinningFlightConfig<Scalar> paper_rotor_loss_config(int rotor, Scalar t_fault, Scalar duration_s,
                                                                          std::uint64_t seed) noexcept {
  SpinningFlightConfig<Scalar> c = x450_rotor_loss_config<Scalar>(rotor, t_fault, duration_s, seed);
  c.vehicle = presets::paper_testbed<Scalar>();
  c.pwm = presets::paper_pwm<Scalar>();
  c.mixer = plus_mixer<Scalar>(c.vehicle);
  c.rotor_inertia_kgm2 = Scalar(0);
  c.motor_time_constant_s = Scalar(0.02);
  // No capture phase: its equilibrium does not exist here (three rotors cannot carry the
  // weight), so the reduced law steers the thrust axis only (default gains, 20 deg).
  c.reduced = default_reduced_attitude_gains<Scalar>();
  return c;
}

/// Per-step record (what the plots show).
template <typename Scalar>
struct SpinningRecord {
  Scalar t_s{};
  Vec3<Scalar> position_m;
  Vec3<Scalar> velocity_mps;
  Vec3<Scalar> body_rate_rad_s;
  Vec3<Scalar> thrust_axis_world;  ///< R n_bar (reduced) or R (0, 0, -1) (normal), true attitude
  Vec3<Scalar> desired_axis_world;  ///< d_W
  Vec4<Scalar> rotor_speed;
  Scalar axis_error_rad{};
  bool reduced_active{};
};

/// Summary of a run.
template <typename Scalar>
struct SpinningMetrics {
  bool crashed = false;
  bool touched_ground = false;
  Scalar touchdown_speed_mps = Scalar(0);
  Scalar altitude_loss_m = Scalar(0);
  Scalar recovery_time_s = Scalar(-1);   ///< from the fault to back within 0.5 m for good; -1 never
  Scalar axis_error_rms_rad = Scalar(0);
  Scalar yaw_rate_mean_rad_s = Scalar(0);  ///< mean body z rate over the rms window
  Scalar horizontal_drift_max_m = Scalar(0);  ///< largest distance from the (moving) target after the fault
  Scalar detect_time_s = Scalar(-1);
  int detected_rotor = -1;
  Scalar final_position_error_m = Scalar(0);
  bool finite = true;
};

/// The closed loop (allocation-free, deterministic for a seed).
template <typename Scalar>
class SpinningFlight {
 public:
  using Switch = RotorLossSwitch<Scalar, NominalBackstepping<Scalar>>;

  explicit SpinningFlight(const SpinningFlightConfig<Scalar>& c) noexcept
      : c_(c),
        plant_(make_plant_params(c), c.faults),
        imu_(scaled_imu(c), c.seed),
        loop_(Switch(NominalBackstepping<Scalar>(c.vehicle, c.normal, c.mixer, altitude_options()),
                     ReducedAttitude<Scalar>(c.vehicle, c.reduced, c.mixer, c.rotor_inertia_kgm2)),
              stop_capable_allocator(c.vehicle), RotorOutput<Scalar>(c.pwm, Scalar(0), c.vehicle.rotor_speed_max),
              filter_params(c),
              c.imu.gyro_range_rad_s),
        check_(c.loss_ratio, c.loss_hold_s, c.vehicle.rotor_speed_min) {
    RigidBodyState<Scalar> x0;
    x0.position_m = Vec3<Scalar>(Scalar(0), Scalar(0), -c.altitude_m);
    const Scalar hover = std::sqrt(c.vehicle.mass_kg * c.vehicle.gravity_mps2 / (Scalar(4) * c.vehicle.thrust_coeff));
    plant_.reset(x0, Vec4<Scalar>::Constant(hover));
    const Vec3<Scalar> at_rest(Scalar(0), Scalar(0), -c.vehicle.gravity_mps2);
    Vec3<Scalar> accel = Vec3<Scalar>::Zero(), gyro = Vec3<Scalar>::Zero();
    const int n = 500;
    for (int i = 0; i < n; ++i) {
      const ImuMeasurement<Scalar> m = imu_.sample(x0.attitude, Vec3<Scalar>::Zero(), at_rest, c.control_dt_s);
      accel += m.accel_mps2;
      gyro += m.gyro_rad_s;
    }
    gyro_offset_ = gyro / static_cast<Scalar>(n);
    (void)loop_.filter().init_from_accel(accel);
    steps_ = static_cast<long>(c.duration_s / c.control_dt_s + Scalar(0.5));
  }

  [[nodiscard]] long step_count() const noexcept { return steps_; }
  [[nodiscard]] const SpinningMetrics<Scalar>& metrics() const noexcept { return m_; }
  [[nodiscard]] const Plant<Scalar, 4>& plant() const noexcept { return plant_; }

  /// One control period.
  SpinningRecord<Scalar> step() noexcept {
    const Scalar dt = c_.control_dt_s;
    const Scalar t = plant_.time_s();
    const RigidBodyState<Scalar>& x = plant_.state();
    // Detection from measured rotor speed (a stopped rotor reads 0).
    Vec4<Scalar> measured = plant_.rotors().speed();
    const Vec4<Scalar> alpha = plant_.faults().alpha(t);
    for (int s = 0; s < 4; ++s) {
      if (!(alpha(s) > Scalar(0))) measured(s) = Scalar(0);
    }
    const int lost = check_.update(plant_.rotors().command(), measured, dt);
    loop_.controller().set_complete_loss(lost);
    if (lost >= 0 && m_.detected_rotor < 0) {
      m_.detected_rotor = lost;
      m_.detect_time_s = t;
    }
    // Setpoint: altitude, thrust direction from the horizontal loop, optional manoeuvre.
    const Vec3<Scalar> target = target_at(t);
    Vec3<Scalar> a = -c_.kp_xy * (x.position_m - target) - c_.kd_xy * x.velocity_mps;
    a.z() = Scalar(0);
    const Scalar an = a.norm();
    if (an > c_.a_xy_max) a *= c_.a_xy_max / an;
    Vec3<Scalar> d_w(a.x(), a.y(), -c_.vehicle.gravity_mps2);
    d_w.normalize();
    Setpoint<Scalar> sp;
    sp.attitude = Quat<Scalar>::FromTwoVectors(Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(-1)), d_w);
    if (t >= c_.manoeuvre_t0_s && t < c_.manoeuvre_t1_s) {
      sp.attitude = sp.attitude * Quat<Scalar>(Eigen::AngleAxis<Scalar>(c_.manoeuvre_rad, Vec3<Scalar>::UnitX()));
    }
    sp.position_z_m = -c_.altitude_m;
    ImuMeasurement<Scalar> meas = imu_.sample(x.attitude, x.body_rate_rad_s, plant_.specific_force_body(), dt);
    const ImuSample<Scalar> sample{meas.gyro_rad_s - gyro_offset_, meas.accel_mps2, meas.mag_ut, false};
    const StepResult<Scalar> out = loop_.step(sample, sp, dt, x.position_m.z(), x.velocity_mps.z());
    // ESC dead zone: below the lowest running speed the rotor stops.
    Vec4<Scalar> applied = out.omega_sq;
    const Scalar stop_sq = c_.vehicle.rotor_speed_min * c_.vehicle.rotor_speed_min;
    for (int s = 0; s < 4; ++s) {
      if (applied(s) < stop_sq) applied(s) = Scalar(0);
    }
    (void)plant_.command(applied);
    plant_.step(dt);

    const RigidBodyState<Scalar>& y = plant_.state();
    SpinningRecord<Scalar> r;
    r.t_s = plant_.time_s();
    r.position_m = y.position_m;
    r.velocity_mps = y.velocity_mps;
    r.body_rate_rad_s = y.body_rate_rad_s;
    r.rotor_speed = plant_.rotors().speed();
    r.reduced_active = loop_.controller().reduced_active();
    const Mat3<Scalar> rot = rotation_matrix<Scalar>(y.attitude);
    const Vec3<Scalar> axis_body =
        r.reduced_active ? loop_.controller().reduced().primary_axis() : Vec3<Scalar>(Scalar(0), Scalar(0), Scalar(-1));
    r.thrust_axis_world = rot * axis_body;
    r.desired_axis_world = d_w;
    r.axis_error_rad = std::acos(clamp(r.thrust_axis_world.dot(d_w), Scalar(-1), Scalar(1)));
    update_metrics(r, target_at(r.t_s));
    return r;
  }

  /// Run to the end (or the crash); returns the metrics.
  const SpinningMetrics<Scalar>& run() noexcept {
    for (long k = 0; k < steps_ && !m_.touched_ground && m_.finite; ++k) (void)step();
    finish();
    return m_;
  }

  /// Close the rms window (run() calls it).
  void finish() noexcept {
    if (rms_n_ > 0) {
      m_.axis_error_rms_rad = std::sqrt(rms_sum_ / static_cast<Scalar>(rms_n_));
      m_.yaw_rate_mean_rad_s = yaw_sum_ / static_cast<Scalar>(rms_n_);
    }
  }

 private:
  static BacksteppingOptions<Scalar> altitude_options() noexcept {
    BacksteppingOptions<Scalar> o;
    o.mode = ControlMode::altitude_attitude;
    return o;
  }
  // Squared-speed limits from 0 (a stopped rotor) to the maximum.
  static AllocatorParams<Scalar> stop_capable_allocator(const VehicleParams<Scalar>& v) noexcept {
    AllocatorParams<Scalar> a = allocator_params<Scalar>(v);
    a.omega_sq_min = Scalar(0);
    return a;
  }
  static PlantParams<Scalar, 4> make_plant_params(const SpinningFlightConfig<Scalar>& c) noexcept {
    PlantParams<Scalar, 4> p = plant_params<Scalar>(c.vehicle, c.mixer, c.substeps, c.drag_per_s);
    p.body.rotor_inertia_kgm2 = c.rotor_inertia_kgm2;
    p.motors.time_constant_up_s = c.motor_time_constant_s;
    p.motors.time_constant_down_s = c.motor_time_constant_s;
    // A stopped rotor is modelled by its fault factor; the lag's lower limit is 0.
    p.motors.speed_min = Scalar(0);
    return p;
  }
  static ImuParams<Scalar> scaled_imu(const SpinningFlightConfig<Scalar>& c) noexcept {
    ImuParams<Scalar> p = c.imu;
    p.gyro_noise_density *= c.imu_noise_scale;
    p.accel_noise_density *= c.imu_noise_scale;
    return p;
  }
  static MadgwickParams<Scalar> filter_params(const SpinningFlightConfig<Scalar>& c) noexcept {
    MadgwickParams<Scalar> f{};
    f.beta = beta_from_gyro_error(c.imu.gyro_noise_density * c.imu_noise_scale / std::sqrt(c.control_dt_s));
    return f;
  }
  [[nodiscard]] Vec3<Scalar> target_at(Scalar t) const noexcept {
    const Vec3<Scalar> goal(c_.target_north_m, c_.target_east_m, Scalar(0));
    const Scalar dist = goal.norm();
    Vec3<Scalar> p(Scalar(0), Scalar(0), -c_.altitude_m);
    if (dist > Scalar(0) && t > c_.target_start_s) {
      const Scalar s = clamp(c_.target_speed_mps * (t - c_.target_start_s), Scalar(0), dist);
      p += goal * (s / dist);
    }
    return p;
  }
  void update_metrics(const SpinningRecord<Scalar>& r, const Vec3<Scalar>& target) noexcept {
    if (!all_finite(r.position_m) || !all_finite(r.body_rate_rad_s)) {
      m_.finite = false;
      m_.crashed = true;
      return;
    }
    const Scalar height = -r.position_m.z();
    if (height <= Scalar(0)) {
      m_.touched_ground = true;
      m_.touchdown_speed_mps = r.velocity_mps.z();
      const bool inverted = r.thrust_axis_world.z() > Scalar(0);
      m_.crashed = m_.touchdown_speed_mps > c_.touchdown_crash_mps || inverted;
    }
    if (r.t_s < c_.fault_time_s) return;
    const Scalar dz = r.position_m.z() + c_.altitude_m;  // > 0: below the setpoint
    if (dz > m_.altitude_loss_m) m_.altitude_loss_m = dz;
    if (std::abs(dz) > Scalar(0.5)) {
      m_.recovery_time_s = Scalar(-1);
      within_since_ = Scalar(-1);
    } else if (within_since_ < Scalar(0)) {
      within_since_ = r.t_s;
      m_.recovery_time_s = r.t_s - c_.fault_time_s;
    }
    const Vec3<Scalar> e(r.position_m.x() - target.x(), r.position_m.y() - target.y(), Scalar(0));
    if (e.norm() > m_.horizontal_drift_max_m) m_.horizontal_drift_max_m = e.norm();
    m_.final_position_error_m = e.norm();
    if (r.reduced_active && r.t_s >= c_.fault_time_s + c_.settle_s) {
      rms_sum_ += r.axis_error_rad * r.axis_error_rad;
      yaw_sum_ += r.body_rate_rad_s.z();
      ++rms_n_;
    }
  }

  SpinningFlightConfig<Scalar> c_;
  Plant<Scalar, 4> plant_;
  ImuModel<Scalar> imu_;
  AttitudeLoop<Scalar, Switch> loop_;
  RotorSpeedLossCheck<Scalar> check_;
  Vec3<Scalar> gyro_offset_ = Vec3<Scalar>::Zero();
  long steps_ = 0;
  SpinningMetrics<Scalar> m_{};
  Scalar within_since_ = Scalar(-1);
  Scalar rms_sum_ = Scalar(0);
  Scalar yaw_sum_ = Scalar(0);
  long rms_n_ = 0;
};

}  // namespace quadftc::sim
