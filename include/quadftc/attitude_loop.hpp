#pragma once
/// @file attitude_loop.hpp
/// @brief The 1 kHz step firmware calls: IMU sample -> Madgwick -> control law ->
/// allocation -> adaptation -> rotor speeds, pulse widths and timer ticks.
///
/// Conventions (docs/design.md §1-2):
/// - NED / FRD, q scalar first, body to NED. Gyro [rad/s] and accelerometer specific force
///   [m/s^2] in FRD (level at rest reads (0, 0, -g)); magnetometer in any consistent unit.
/// - The law's body rate is the gyro sample itself (a bias-free gyro model; bias is the
///   filter's or the caller's business). Altitude mode takes p_z, v_z (NED, down) from the
///   caller: the library has no altitude estimator.
/// - Squared speeds, speeds and pulses in the units of the presets (rpm^2, rpm, us).
/// - The controller is a template parameter (NominalBackstepping, AdaptiveFtc, PidAttitude,
///   or any type that models the Controller concept of controller.hpp, checked member by
///   member with static_assert): no virtual dispatch. Estimates are filled in when the
///   controller has them (has_estimates_v), zero otherwise.
/// - Configuration: when any stage was built from invalid configuration (status() has
///   bad_params), every step commands every rotor to its minimum speed
///   (RotorOutput::minimum_command) and raises bad_params; nothing else runs
///   (docs/design.md §10).
/// - A gyro clipped at its range (constructor argument gyro_range_rad_s) is flagged
///   Status::gyro_saturated, and once the axis reads in range again the rotation the clip
///   hid is rebuilt from the applied torque and added to the filter's estimate
///   (gyro_clip.hpp; the torque is effectiveness() * Omega_bar, J^-1 comes from the law's g2).
/// - Order inside a step (eqs. 28-30): the law uses B_hat(k) to allocate; adapt() then uses
///   z(k) and the applied Omega_bar(k) to produce theta_hat(k+1), i.e. B_hat for the next step.

#include <array>
#include <cstdint>
#include <type_traits>
#include <utility>

#include "quadftc/allocation.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/controller.hpp"
#include "quadftc/detail/compiler.hpp"
#include "quadftc/fault_estimator.hpp"
#include "quadftc/gyro_clip.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/rotor_output.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// One IMU sample.
template <typename Scalar>
struct ImuSample {
  Vec3<Scalar> gyro_rad_s;  ///< body rate, FRD [rad/s]
  Vec3<Scalar> accel_mps2;  ///< specific force, FRD [m/s^2]
  Vec3<Scalar> mag;         ///< magnetic field, FRD; used only when has_mag
  bool has_mag = false;     ///< 9-axis (MARG) update when true, 6-axis otherwise
  /// The vehicle's own acceleration, NED [m/s^2], from an outside source (e.g. the derivative
  /// of a GNSS or vision velocity); used only when has_linear_accel. The filter then takes
  /// accel_mps2 - R_hat^T a as the gravity direction, so accelerated flight is not read as
  /// tilt (docs/theory.md §12). The fault estimator always gets accel_mps2 itself.
  Vec3<Scalar> linear_accel_ned = Vec3<Scalar>::Zero();
  bool has_linear_accel = false;
};

namespace detail {
/// True when the controller carries a fault estimator: it has fault_report() and
/// observe(gyro, specific force, applied omega_sq, dt, allocation status) (AdaptiveFtc).
template <class C, class = void>
struct has_fault_estimator : std::false_type {};
template <class C>
struct has_fault_estimator<C, std::void_t<decltype(std::declval<const C&>().fault_report())>> : std::true_type {};
/// True when the controller takes a measured actuator state: set_measured_omega_sq(omega_sq)
/// (IndiAttitude, whose increment is relative to the rotors' present speeds).
template <class C, typename S, class = void>
struct has_measured_actuator : std::false_type {};
template <class C, typename S>
struct has_measured_actuator<
    C, S, std::void_t<decltype(std::declval<C&>().set_measured_omega_sq(std::declval<const Vec4<S>&>()))>>
    : std::true_type {};
template <class C, typename S>
inline constexpr bool reads_rotor_speed_v = has_fault_estimator<C>::value || has_measured_actuator<C, S>::value;
}  // namespace detail

/// What one step produced. Every field is finite.
template <typename Scalar>
struct StepResult {
  Vec4<Scalar> omega_sq;                     ///< applied squared speeds (allocation output)
  Vec4<Scalar> speed;                        ///< rotor speeds, clamped to the limits [rpm]
  Vec4<Scalar> pulse_width_us;               ///< eq. (35)
  std::array<std::uint32_t, 4> compare_ticks{};  ///< pulse widths in timer counts
  Vec4<Scalar> wrench;                       ///< demand (U, tau) of the law
  Quat<Scalar> attitude;                     ///< attitude the law used (filter estimate or given)
  Vec4<Scalar> theta_rho_hat;                ///< after this step's adaptation; 0 without estimates
  Vec4<Scalar> theta_kappa_hat;              ///< after this step's adaptation; 0 without estimates
  std::uint8_t saturated = 0u;               ///< bit s: rotor s at a limit (allocation)
  Status status = Status::ok;                ///< OR of every stage's bits
  FaultReport<Scalar> fault{};               ///< controller's fault estimator (healthy default if none)
};

/// The stages of AttitudeLoop::step, in order, as passed to a stage hook.
enum class Stage : std::uint8_t {
  filter,      ///< gyro-clip check and Madgwick update
  law,         ///< control law -> wrench demand
  allocation,  ///< wrench -> squared speeds within the rotor limits
  adaptation,  ///< theta_hat update with projection (B_hat for the next step)
  output,      ///< squared speeds -> rpm -> eq. (35) pulse -> timer ticks
};

/// Stage hook that does nothing (the default of AttitudeLoop::step).
struct NoStageHook {
  void operator()(Stage /*finished*/) const noexcept {}
};

/// Filter + controller + allocator + rotor output for one vehicle.
/// Invariants: every output of step() and step_state() is finite; the controller sees the
/// same effectiveness it is asked to adapt.
template <typename Scalar, typename Controller>
class AttitudeLoop {
  static_assert(has_compute_v<Controller, Scalar>,
                "Controller needs LawOutput<Scalar> compute(const VehicleState<Scalar>&, const Setpoint<Scalar>&)");
  static_assert(has_effectiveness_v<Controller, Scalar>,
                "Controller needs effectiveness() const, convertible to Mat4<Scalar>");
  static_assert(has_adapt_v<Controller, Scalar>,
                "Controller needs Status adapt(const LawOutput<Scalar>&, const Allocation<Scalar>&, Scalar dt_s)");
  static_assert(has_reset_v<Controller>, "Controller needs void reset()");
  static_assert(has_status_v<Controller>, "Controller needs Status status() const");

 public:
  /// @param controller a constructed NominalBackstepping / AdaptiveFtc / PidAttitude (copied)
  /// @param allocator rotor squared-speed limits and axis priority (allocation.hpp)
  /// @param output eq. (35) map and rotor speed limits (rotor_output.hpp)
  /// @param filter Madgwick settings; the filter starts at the identity (see filter())
  /// @param gyro_range_rad_s full-scale range of the gyro (MPU-9250 at FS_SEL = 3: 2000 deg/s
  ///        = 34.9 rad/s); 0 (default), negative or non-finite: unknown, clipping not handled
  AttitudeLoop(const Controller& controller, const AllocatorParams<Scalar>& allocator,
               const RotorOutput<Scalar>& output, const MadgwickParams<Scalar>& filter = {},
               Scalar gyro_range_rad_s = Scalar(0)) noexcept
      : filter_(filter), controller_(controller), allocator_(allocator), output_(output), clip_(gyro_range_rad_s) {}

  /// The full step: filter update, then law, allocation, adaptation and rotor output with
  /// the filter's attitude (always unit) and the gyro sample as body rate. p_z, v_z are used
  /// in altitude mode only. With a gyro range set, a clipped sample raises gyro_saturated and
  /// the first in-range sample after it first turns the estimate by the missed rotation.
  /// hook(Stage) is called after each stage, in order (e.g. to read a cycle counter: the
  /// example firmware times every stage this way); the default does nothing and costs
  /// nothing.
  template <class StageHook = NoStageHook>
  [[nodiscard]] StepResult<Scalar> step(const ImuSample<Scalar>& imu, const Setpoint<Scalar>& setpoint, Scalar dt_s,
                                        Scalar position_z_m = Scalar(0), Scalar velocity_z_mps = Scalar(0),
                                        const StageHook& hook = {}) noexcept {
    const Status config = status();
    if (has(config, Status::bad_params)) return refused(filter_.attitude(), config);
    return filter_and_run(imu, setpoint, dt_s, position_z_m, velocity_z_mps, hook, nullptr);
  }

  /// step() with the rotor speeds measured at this sample [unit of rho] (ESC telemetry, e.g.
  /// bidirectional DShot eRPM). A controller's fault estimator then takes them instead of its
  /// motor model (FaultEstimator::update_measured; docs/theory.md §11.9), and an INDI law
  /// takes them as its actuator state (IndiAttitude::set_measured_omega_sq; docs/theory.md §9);
  /// a controller with neither ignores them. A rotor whose reply did not arrive is given as a
  /// negative speed (kNoRotorSpeed, esc_telemetry.hpp) or NaN: for that rotor this sample uses
  /// the model, and Status::telemetry_missing is raised (docs/theory.md §11.10).
  template <class StageHook = NoStageHook>
  [[nodiscard]] StepResult<Scalar> step_measured(const ImuSample<Scalar>& imu, const Vec4<Scalar>& rotor_speed,
                                                 const Setpoint<Scalar>& setpoint, Scalar dt_s,
                                                 Scalar position_z_m = Scalar(0), Scalar velocity_z_mps = Scalar(0),
                                                 const StageHook& hook = {}) noexcept {
    const Status config = status();
    if (has(config, Status::bad_params)) return refused(filter_.attitude(), config);
    return filter_and_run(imu, setpoint, dt_s, position_z_m, velocity_z_mps, hook, &rotor_speed);
  }

  /// The step without the filter, for simulations and tests that feed the state directly:
  /// law -> allocation with controller.effectiveness() -> adaptation -> rotor output.
  /// Without a specific force the controller's fault estimator is not fed.
  [[nodiscard]] StepResult<Scalar> step_state(const VehicleState<Scalar>& state, const Setpoint<Scalar>& setpoint,
                                              Scalar dt_s) noexcept {
    const Status config = status();
    if (has(config, Status::bad_params)) return refused(state.attitude, config);
    // Report the attitude the law uses: the caller's, normalised, or q_d when unusable
    // (the law raises bad_state / bad_setpoint itself).
    Status ignored = Status::ok;
    const Quat<Scalar> q_d =
        detail::sanitize_attitude<Scalar>(setpoint.attitude, Quat<Scalar>::Identity(), Status::bad_setpoint, ignored);
    VehicleState<Scalar> checked = state;
    checked.attitude = detail::sanitize_attitude<Scalar>(state.attitude, q_d, Status::bad_state, ignored);
    return run(checked, setpoint, dt_s, false, NoStageHook{}, nullptr);
  }

  /// Filter back to q (identity by default) and the controller's memory (estimates,
  /// integrator, hysteresis sign) cleared. bad_state when q was unusable (identity used).
  [[nodiscard]] Status reset(const Quat<Scalar>& q = Quat<Scalar>::Identity()) noexcept {
    controller_.reset();
    clip_.reset();
    return filter_.reset(q);
  }

  /// bad_params when any stage (filter, controller, allocator if it reports a status, rotor
  /// output) was built from invalid configuration; the loop then refuses to fly.
  [[nodiscard]] Status status() const noexcept {
    return filter_.status() | controller_.status() | status_of(allocator_) | output_.status();
  }

  [[nodiscard]] Controller& controller() noexcept { return controller_; }
  [[nodiscard]] const Controller& controller() const noexcept { return controller_; }
  [[nodiscard]] Madgwick<Scalar>& filter() noexcept { return filter_; }
  [[nodiscard]] const Madgwick<Scalar>& filter() const noexcept { return filter_; }
  [[nodiscard]] const Allocator<Scalar>& allocator() const noexcept { return allocator_; }
  [[nodiscard]] const RotorOutput<Scalar>& rotor_output() const noexcept { return output_; }
  [[nodiscard]] const GyroClipCompensator<Scalar>& gyro_clip() const noexcept { return clip_; }

 private:
  // Gyro clipped now or an interval in progress: add back a finished interval's missed
  // rotation, flag the sample. Out of line: the hot path only pays the engaged() test.
  QUADFTC_COLD Status begin_clipped(const Vec3<Scalar>& gyro) noexcept {
    Status s = filter_.rotate_body(clip_.take_missed_rotation(gyro));
    if (clip_.clipped() != 0u) s |= Status::gyro_saturated;
    return s;
  }

  // The torque this step applies, B_hat(k) Omega_bar(k), into the missed-rotation sum.
  QUADFTC_COLD void accumulate_clipped(const Vec3<Scalar>& gyro, const LawOutput<Scalar>& law,
                                       const Allocation<Scalar>& a, Scalar dt_s) noexcept {
    const Vec3<Scalar> torque = (controller_.effectiveness() * a.omega_sq).template tail<3>();
    const Scalar range = clip_.range_rad_s();
    const Vec3<Scalar> rate = gyro.cwiseMax(-range).cwiseMin(range);
    clip_.accumulate(gyro, angular_acceleration<Scalar>(law.g2.template tail<3>(), torque, rate), dt_s);
  }

  // w with controller.effectiveness(): by the controller's own solve when it has one
  // (has_allocate_v: AdaptiveFtc's rank-one form of eq. 15), else by the allocator's LU path.
  [[nodiscard]] Allocation<Scalar> allocate(const Vec4<Scalar>& w, YawTrade yaw_trade) const noexcept {
    if constexpr (has_allocate_v<Controller, Scalar>) {
      return controller_.allocate(allocator_, w, yaw_trade);
    } else {
      return allocator_.allocate(controller_.effectiveness(), w, yaw_trade);
    }
  }

  // The full step with a valid configuration: filter, then run().
  template <class StageHook>
  [[nodiscard]] StepResult<Scalar> filter_and_run(const ImuSample<Scalar>& imu, const Setpoint<Scalar>& setpoint,
                                                  Scalar dt_s, Scalar position_z_m, Scalar velocity_z_mps,
                                                  const StageHook& hook, const Vec4<Scalar>* telemetry) noexcept {
    Status filter_status = clip_.engaged(imu.gyro_rad_s) ? begin_clipped(imu.gyro_rad_s) : Status::ok;
    const Vec3<Scalar> gravity_accel = imu.has_linear_accel ? aided_accel(imu) : imu.accel_mps2;
    filter_status |= imu.has_mag ? filter_.update_marg(imu.gyro_rad_s, gravity_accel, imu.mag, dt_s)
                                 : filter_.update_imu(imu.gyro_rad_s, gravity_accel, dt_s);
    hook(Stage::filter);
    const VehicleState<Scalar> state{filter_.attitude(), imu.gyro_rad_s, position_z_m, velocity_z_mps};
    // Telemetry for a fault estimator or INDI's actuator state. A rotor whose reply did not
    // arrive (negative or non-finite) has its model stand in (docs/theory.md §11.10).
    const Vec4<Scalar>* rotor_speed = nullptr;
    if constexpr (detail::reads_rotor_speed_v<Controller, Scalar>) rotor_speed = telemetry;
    if constexpr (detail::has_measured_actuator<Controller, Scalar>::value) {
      // The speeds the rotors have now, blended with the law's rotor model, before its
      // increment (docs/theory.md §9 assumption 2, §11.10).
      if (rotor_speed != nullptr) {
        Vec4<Scalar> w;
        for (int s = 0; s < 4; ++s) {
          const Scalar v = (*rotor_speed)(s);
          w(s) = v >= Scalar(0) ? v * v : Scalar(-1);  // NaN: not >= 0
        }
        filter_status |= controller_.set_measured_omega_sq(w);
      }
    }
    StepResult<Scalar> r = run(state, setpoint, dt_s, true, hook, &imu.accel_mps2, rotor_speed);
    r.status |= filter_status;
    return r;
  }

  // The specific force less the outside acceleration in the body frame of the current
  // estimate, f - R_hat^T a: gravity alone, -R^T (0, 0, g), when a is the true acceleration.
  // A non-finite a gives zero, which the filter rejects (accel_rejected: gyro-only step).
  [[nodiscard]] Vec3<Scalar> aided_accel(const ImuSample<Scalar>& imu) const noexcept {
    if (!all_finite(imu.linear_accel_ned)) return Vec3<Scalar>::Zero();
    return imu.accel_mps2 - filter_.attitude().conjugate() * imu.linear_accel_ned;
  }

  // Invalid configuration: every rotor at its minimum, nothing else computed.
  [[nodiscard]] QUADFTC_COLD StepResult<Scalar> refused(const Quat<Scalar>& attitude, Status config) const noexcept {
    StepResult<Scalar> r;
    const RotorCommands<Scalar, 4> cmd = output_.template minimum_command<4>();
    r.omega_sq = cmd.speed.cwiseProduct(cmd.speed);
    r.speed = cmd.speed;
    r.pulse_width_us = cmd.pulse_width_us;
    r.compare_ticks = cmd.compare_ticks;
    r.wrench.setZero();
    Status ignored = Status::ok;
    r.attitude = detail::sanitize_attitude<Scalar>(attitude, Quat<Scalar>::Identity(), Status::bad_state, ignored);
    r.theta_rho_hat.setZero();
    r.theta_kappa_hat.setZero();
    r.saturated = 0u;
    r.status = config | cmd.status;
    return r;
  }

  // law -> allocation with controller.effectiveness() -> adaptation -> rotor output. With
  // track_clip and a clipped gyro axis, the torque this step applies, B_hat(k) Omega_bar(k),
  // feeds the missed-rotation sum (gyro_clip.hpp).
  template <class StageHook>
  [[nodiscard]] StepResult<Scalar> run(const VehicleState<Scalar>& state, const Setpoint<Scalar>& setpoint,
                                       Scalar dt_s, bool track_clip, const StageHook& hook,
                                       const Vec3<Scalar>* specific_force,
                                       const Vec4<Scalar>* rotor_speed = nullptr) noexcept {
    StepResult<Scalar> r;
    const LawOutput<Scalar> law = controller_.compute(state, setpoint);
    hook(Stage::law);
    // No yaw-for-thrust trade while a gyro axis is clipped: the missed rotation is rebuilt
    // about the clipped axis alone, the trade's rotors at their limits drive pitch and yaw
    // rates beside it, and a tumbling vehicle's thrust does not hold altitude
    // (docs/allocation.md "Yaw traded for thrust").
    const bool clipped = track_clip && clip_.clipped() != 0u;
    const Allocation<Scalar> a = allocate(law.wrench, clipped ? YawTrade::suspended : YawTrade::as_configured);
    if (clipped) accumulate_clipped(state.body_rate_rad_s, law, a, dt_s);
    hook(Stage::allocation);
    Status estimator_status = Status::ok;
    if constexpr (detail::has_fault_estimator<Controller>::value) {
      // The estimator sees this step's gyro and specific force and the applied speeds, then
      // adapt() uses its filtered prediction error (fault_estimator.hpp).
      if (clipped) {
        controller_.interrupt_estimator();  // a clipped gyro is no angular-rate measurement
      } else if (specific_force != nullptr) {
        estimator_status =
            controller_.observe(state.body_rate_rad_s, *specific_force, a.omega_sq, dt_s, a.status, rotor_speed);
      }
    }
    const Status adapt_status = controller_.adapt(law, a, dt_s) | estimator_status;
    hook(Stage::adaptation);
    const RotorCommands<Scalar, 4> cmd = output_.template command<4>(a.omega_sq);
    hook(Stage::output);
    r.omega_sq = a.omega_sq;
    r.speed = cmd.speed;
    r.pulse_width_us = cmd.pulse_width_us;
    r.compare_ticks = cmd.compare_ticks;
    r.wrench = law.wrench;
    r.attitude = state.attitude;
    if constexpr (has_estimates_v<Controller, Scalar>) {
      r.theta_rho_hat = controller_.theta_rho_hat();
      r.theta_kappa_hat = controller_.theta_kappa_hat();
    } else {
      r.theta_rho_hat.setZero();
      r.theta_kappa_hat.setZero();
    }
    r.saturated = a.saturated;
    r.status = law.status | a.status | adapt_status | cmd.status;
    if constexpr (detail::has_fault_estimator<Controller>::value) r.fault = controller_.fault_report();
    return r;
  }

  Madgwick<Scalar> filter_;
  Controller controller_;
  Allocator<Scalar> allocator_;
  RotorOutput<Scalar> output_;
  GyroClipCompensator<Scalar> clip_;
};

}  // namespace quadftc
