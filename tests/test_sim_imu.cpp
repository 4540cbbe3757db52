// Tests of sim/imu.hpp: readings at rest against the physics (level hover reads
// (0, 0, -g); the magnetometer reads the NED field rotated into the body), and the noise
// statistics against the configured densities (per-sample sigma = n / sqrt(dt), zero mean
// after the bias, white: block means shrink as 1/sqrt(block length)).

#include "quadftc/sim/imu.hpp"

#include <cmath>
#include <vector>

#include "test_support.hpp"

namespace {

using quadftc::Constants;
using quadftc::Quat;
using quadftc::Vec3;
using quadftc::test::per_type;
using quadftc::sim::ImuMeasurement;
using quadftc::sim::ImuModel;
using quadftc::sim::ImuParams;

template <typename Scalar>
class SimImuTest : public ::testing::Test {};
TYPED_TEST_SUITE(SimImuTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(SimImuTest, IdealSensorsAtRest) {
  using S = TypeParam;
  ImuModel<S> imu(quadftc::sim::ideal_imu<S>(), 7u);
  const S g = S(9.80665);
  // Hover, level: the accelerometer feels the thrust only, (0, 0, -g) in FRD.
  const ImuMeasurement<S> m = imu.sample(Quat<S>::Identity(), Vec3<S>::Zero(), Vec3<S>(S(0), S(0), -g), S(1e-3));
  EXPECT_LE((m.accel_mps2 - Vec3<S>(S(0), S(0), -g)).norm(), S(0));
  EXPECT_LE(m.gyro_rad_s.norm(), S(0));
  EXPECT_LE((m.mag_ut - quadftc::sim::example_mag_field_ned<S>()).norm(), S(0));
  // Yawed 90 deg right (nose east): north lies to the body's left (-y), east ahead (+x).
  const Quat<S> east = quadftc::from_euler_zyx<S>(S(0), S(0), Constants<S>::pi() / S(2));
  const Vec3<S> f = quadftc::sim::example_mag_field_ned<S>();
  const ImuMeasurement<S> m2 = imu.sample(east, Vec3<S>::Zero(), Vec3<S>(S(0), S(0), -g), S(1e-3));
  EXPECT_LE((m2.mag_ut - Vec3<S>(f.y(), -f.x(), f.z())).norm(), per_type<S>(1e-4, 1e-12));
}

TYPED_TEST(SimImuTest, DatasheetDefaults) {
  using S = TypeParam;
  const ImuParams<S> p = quadftc::sim::mpu9250_imu<S>();
  // MPU-9250 data sheet: 0.01 deg/s/sqrt(Hz) and 300 ug/sqrt(Hz).
  EXPECT_NEAR(p.gyro_noise_density, S(0.01 * 3.14159265358979 / 180.0), per_type<S>(1e-9, 1e-15));
  EXPECT_NEAR(p.accel_noise_density, S(300e-6 * 9.80665), per_type<S>(1e-9, 1e-15));
}

TYPED_TEST(SimImuTest, GyroClipsAtItsFullScale) {
  using S = TypeParam;
  ImuParams<S> p = quadftc::sim::ideal_imu<S>();
  EXPECT_EQ(p.gyro_range_rad_s, S(0));  // ideal: no clipping
  const Vec3<S> fast(S(50), S(-60), S(10));
  const Vec3<S> f(S(0), S(0), S(-9.80665));
  ImuModel<S> unclipped(p, 1u);
  EXPECT_EQ(unclipped.sample(Quat<S>::Identity(), fast, f, S(1e-3)).gyro_rad_s, fast);
  // MPU-9250 at FS_SEL = 3: +-2000 deg/s.
  const S range = S(2000) * Constants<S>::pi() / S(180);
  EXPECT_NEAR(quadftc::sim::mpu9250_imu<S>().gyro_range_rad_s, range, per_type<S>(1e-5, 1e-12));
  p.gyro_range_rad_s = range;
  ImuModel<S> clipped(p, 1u);
  const Vec3<S> g = clipped.sample(Quat<S>::Identity(), fast, f, S(1e-3)).gyro_rad_s;
  EXPECT_EQ(g.x(), range);
  EXPECT_EQ(g.y(), -range);
  EXPECT_EQ(g.z(), S(10));  // in range: untouched
}

TYPED_TEST(SimImuTest, NoiseMatchesDensityAndIsWhite) {
  using S = TypeParam;
  ImuParams<S> p = quadftc::sim::mpu9250_imu<S>();
  const S dt = S(1e-3);
  ImuModel<S> imu(p, 2024u);
  const int n = 40000;
  const S g = S(9.80665);
  std::vector<double> gyro_x, accel_z;
  gyro_x.reserve(n);
  accel_z.reserve(n);
  for (int i = 0; i < n; ++i) {
    const ImuMeasurement<S> m = imu.sample(Quat<S>::Identity(), Vec3<S>::Zero(), Vec3<S>(S(0), S(0), -g), dt);
    gyro_x.push_back(static_cast<double>(m.gyro_rad_s.x() - p.gyro_bias.x()));
    accel_z.push_back(static_cast<double>(m.accel_mps2.z() + g - p.accel_bias.z()));
  }
  const auto check = [&](const std::vector<double>& x, double density) {
    const double sigma = density / std::sqrt(1e-3);
    double mean = 0.0, var = 0.0, lag1 = 0.0;
    for (double v : x) mean += v;
    mean /= n;
    for (int i = 0; i < n; ++i) {
      var += (x[static_cast<std::size_t>(i)] - mean) * (x[static_cast<std::size_t>(i)] - mean);
      if (i > 0) lag1 += (x[static_cast<std::size_t>(i)] - mean) * (x[static_cast<std::size_t>(i - 1)] - mean);
    }
    var /= n;
    lag1 /= n * var;
    // Standard error of the sample std is sigma / sqrt(2 n) = 0.35 % here: allow 2 %.
    EXPECT_NEAR(std::sqrt(var), sigma, 0.02 * sigma);
    EXPECT_NEAR(mean, 0.0, 4.0 * sigma / std::sqrt(double(n)));
    EXPECT_LT(std::abs(lag1), 4.0 / std::sqrt(double(n)));
    // Means of 100-sample blocks: std sigma / 10 for white noise (400 blocks: +-15 %).
    double bvar = 0.0;
    const int blocks = n / 100;
    for (int b = 0; b < blocks; ++b) {
      double m = 0.0;
      for (int i = 0; i < 100; ++i) m += x[static_cast<std::size_t>(b) * 100u + static_cast<std::size_t>(i)];
      m /= 100.0;
      bvar += (m - mean) * (m - mean);
    }
    EXPECT_NEAR(std::sqrt(bvar / blocks), sigma / 10.0, 0.15 * sigma / 10.0);
  };
  check(gyro_x, static_cast<double>(p.gyro_noise_density));
  check(accel_z, static_cast<double>(p.accel_noise_density));
}

TYPED_TEST(SimImuTest, SeededAndDeterministic) {
  using S = TypeParam;
  ImuModel<S> a(quadftc::sim::mpu9250_imu<S>(), 42u), b(quadftc::sim::mpu9250_imu<S>(), 42u),
      c(quadftc::sim::mpu9250_imu<S>(), 43u);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const Vec3<S> f(S(0), S(0), S(-9.8));
    const auto ma = a.sample(Quat<S>::Identity(), Vec3<S>::Zero(), f, S(1e-3));
    const auto mb = b.sample(Quat<S>::Identity(), Vec3<S>::Zero(), f, S(1e-3));
    const auto mc = c.sample(Quat<S>::Identity(), Vec3<S>::Zero(), f, S(1e-3));
    ASSERT_EQ(ma.gyro_rad_s, mb.gyro_rad_s);
    ASSERT_EQ(ma.accel_mps2, mb.accel_mps2);
    ASSERT_EQ(ma.mag_ut, mb.mag_ut);
    differs = differs || (ma.gyro_rad_s != mc.gyro_rad_s);
  }
  EXPECT_TRUE(differs);
}

TYPED_TEST(SimImuTest, NoHeapUse) {
  using S = TypeParam;
  ImuModel<S> imu(quadftc::sim::mpu9250_imu<S>(), 1u);
  quadftc::test::NoHeap guard;
  const auto m = imu.sample(Quat<S>::Identity(), Vec3<S>::Zero(), Vec3<S>(S(0), S(0), S(-9.8)), S(1e-3));
  EXPECT_TRUE(quadftc::all_finite(m.gyro_rad_s) && quadftc::all_finite(m.mag_ut));
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
