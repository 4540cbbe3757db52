#pragma once
/// @file sim/imu.hpp
/// @brief IMU model: gyro, accelerometer and magnetometer with white noise and a constant
/// bias, sampled at the control rate from the true state.
///
/// Conventions:
/// - Everything in the body frame FRD. gyro [rad/s] = omega + bias + noise, each axis
///   clipped to +-gyro_range_rad_s (the sensor's full scale) when that is > 0.
/// - accel [m/s^2] = specific force (total non-gravitational force / m) + bias + noise, so
///   a level vehicle at rest (or in hover) reads (0, 0, -g).
/// - mag [uT] = R(q)^T m_NED + bias + noise, with a fixed field m_NED.
/// - White noise of density n [unit/sqrt(Hz)] sampled every dt has per-sample standard
///   deviation n / sqrt(dt) (the discrete equivalent of continuous white noise).
/// Noise densities default to the MPU-9250 product specification (InvenSense
/// PS-MPU-9250A-01 rev 1.0, Tables 1-2): gyro rate noise spectral density 0.01 deg/s/sqrt(Hz),
/// accelerometer noise power spectral density 300 ug/sqrt(Hz). That data sheet gives no
/// magnetometer noise density; the default per-sample noise is one LSB of its 14-bit mode
/// (0.6 uT). Biases: the gyro default is the data sheet's initial ZRO tolerance, 5 deg/s
/// per axis (signs mixed), which the closed loop removes with a start-up calibration at
/// rest (closed_loop.hpp). An accelerometer offset cannot be calibrated at rest in one
/// attitude; mpu9250_imu() assumes a multi-position calibration left (2, -1.5, 3) mg (an
/// assumption, not a data-sheet value); mpu9250_uncalibrated_imu() has the data sheet's
/// zero-g tolerances instead (60, 60, 80 mg).

#include <cstdint>

#include "quadftc/quaternion.hpp"
#include "quadftc/sim/rng.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// Sensor errors and the local magnetic field.
template <typename Scalar>
struct ImuParams {
  Scalar gyro_noise_density{};   ///< [rad/s/sqrt(Hz)]
  Scalar accel_noise_density{};  ///< [m/s^2/sqrt(Hz)]
  Scalar mag_noise_std{};        ///< per sample [uT]
  Vec3<Scalar> gyro_bias = Vec3<Scalar>::Zero();      ///< [rad/s]
  Vec3<Scalar> accel_bias = Vec3<Scalar>::Zero();     ///< [m/s^2]
  Vec3<Scalar> mag_bias = Vec3<Scalar>::Zero();       ///< [uT]
  Vec3<Scalar> mag_field_ned = Vec3<Scalar>::Zero();  ///< earth field in NED [uT]
  Scalar gyro_range_rad_s{};     ///< full scale: readings clip at +-this [rad/s]; 0: no clipping
};

/// A sample of the three sensors.
template <typename Scalar>
struct ImuMeasurement {
  Vec3<Scalar> gyro_rad_s;
  Vec3<Scalar> accel_mps2;
  Vec3<Scalar> mag_ut;
};

/// An example mid-latitude earth field, NED [uT] (about 49 deg inclination, no
/// declination, so magnetic and true north agree); chosen for the simulation, not measured.
template <typename Scalar>
[[nodiscard]] inline Vec3<Scalar> example_mag_field_ned() noexcept {
  return Vec3<Scalar>(Scalar(30), Scalar(0), Scalar(35));
}

/// MPU-9250 noise densities and gyro ZRO tolerance (data sheet), accel residual
/// (2, -1.5, 3) mg after calibration (assumed).
template <typename Scalar>
[[nodiscard]] inline ImuParams<Scalar> mpu9250_imu() noexcept {
  const Scalar d2r = Constants<Scalar>::deg_to_rad();
  const Scalar g = Constants<Scalar>::standard_gravity();
  ImuParams<Scalar> p{};
  p.gyro_noise_density = Scalar(0.01) * d2r;
  p.accel_noise_density = Scalar(300e-6) * g;
  p.mag_noise_std = Scalar(0.6);
  p.gyro_bias = Vec3<Scalar>(Scalar(5), Scalar(-5), Scalar(5)) * d2r;
  p.accel_bias = Vec3<Scalar>(Scalar(2e-3), Scalar(-1.5e-3), Scalar(3e-3)) * g;
  p.mag_bias = Vec3<Scalar>::Zero();
  p.mag_field_ned = example_mag_field_ned<Scalar>();
  p.gyro_range_rad_s = Scalar(2000) * d2r;  // FS_SEL = 3, the widest range
  return p;
}

/// As mpu9250_imu() but with the data sheet's zero-g tolerances on the accelerometer
/// (60, -60, 80 mg): a stress case (a steady tilt error of a few degrees), not a
/// calibrated vehicle.
template <typename Scalar>
[[nodiscard]] inline ImuParams<Scalar> mpu9250_uncalibrated_imu() noexcept {
  ImuParams<Scalar> p = mpu9250_imu<Scalar>();
  const Scalar g = Constants<Scalar>::standard_gravity();
  p.accel_bias = Vec3<Scalar>(Scalar(60e-3), Scalar(-60e-3), Scalar(80e-3)) * g;
  return p;
}

/// Noise-free, bias-free sensors (for tests and ideal-sensor runs).
template <typename Scalar>
[[nodiscard]] inline ImuParams<Scalar> ideal_imu() noexcept {
  ImuParams<Scalar> p{};
  p.gyro_noise_density = Scalar(0);
  p.accel_noise_density = Scalar(0);
  p.mag_noise_std = Scalar(0);
  p.gyro_bias = Vec3<Scalar>::Zero();
  p.accel_bias = Vec3<Scalar>::Zero();
  p.mag_bias = Vec3<Scalar>::Zero();
  p.mag_field_ned = example_mag_field_ned<Scalar>();
  p.gyro_range_rad_s = Scalar(0);  // no clipping
  return p;
}

/// Seeded IMU. Invariant: the same seed and the same inputs give the same samples.
template <typename Scalar>
class ImuModel {
 public:
  ImuModel(const ImuParams<Scalar>& params, std::uint64_t seed) noexcept
      : params_(params), gyro_rng_(seed, 1u), accel_rng_(seed, 2u), mag_rng_(seed, 3u) {}

  /// Sample the sensors.
  /// @param attitude     true attitude (body to NED)
  /// @param body_rate    true omega [rad/s], FRD
  /// @param specific_force_body true specific force [m/s^2], FRD
  /// @param dt_s         sample interval, sets the per-sample noise n / sqrt(dt)
  [[nodiscard]] ImuMeasurement<Scalar> sample(const Quat<Scalar>& attitude, const Vec3<Scalar>& body_rate,
                                              const Vec3<Scalar>& specific_force_body, Scalar dt_s) noexcept {
    const Scalar root_rate = dt_s > Scalar(0) ? Scalar(1) / std::sqrt(dt_s) : Scalar(0);
    ImuMeasurement<Scalar> m;
    m.gyro_rad_s = body_rate + params_.gyro_bias + (params_.gyro_noise_density * root_rate) * gyro_rng_.gaussian3();
    if (params_.gyro_range_rad_s > Scalar(0)) {
      const Scalar r = params_.gyro_range_rad_s;
      for (int i = 0; i < 3; ++i) m.gyro_rad_s(i) = clamp(m.gyro_rad_s(i), -r, r);
    }
    m.accel_mps2 = specific_force_body + params_.accel_bias +
                   (params_.accel_noise_density * root_rate) * accel_rng_.gaussian3();
    m.mag_ut = rotation_matrix<Scalar>(attitude).transpose() * params_.mag_field_ned + params_.mag_bias +
               params_.mag_noise_std * mag_rng_.gaussian3();
    return m;
  }

  [[nodiscard]] const ImuParams<Scalar>& params() const noexcept { return params_; }

 private:
  ImuParams<Scalar> params_;
  Rng<Scalar> gyro_rng_;
  Rng<Scalar> accel_rng_;
  Rng<Scalar> mag_rng_;
};

using ImuModelf = ImuModel<float>;
using ImuModeld = ImuModel<double>;

}  // namespace quadftc::sim
