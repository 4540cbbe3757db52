// libFuzzer target: Madgwick IMU/MARG updates over a sequence of arbitrary samples, dt,
// resets, body rotations and parameter changes, with a GyroClipCompensator fed the same
// samples. Properties: attitude() finite and unit to 1e-5 after every call; every missed
// rotation the compensator returns finite and within its cap; for float and double,
// whatever the input.

#include <cstddef>
#include <cstdint>

#include "fuzz_input.hpp"
#include "quadftc/gyro_clip.hpp"
#include "quadftc/madgwick.hpp"

namespace {

template <typename Scalar>
void run(quadftc::fuzz::Input& in) {
  using quadftc::EarthFrame;
  quadftc::MadgwickParams<Scalar> p;
  p.frame = in.flag() ? EarthFrame::ned : EarthFrame::z_up;
  quadftc::Madgwick<Scalar> filter(p);
  quadftc::GyroClipCompensator<Scalar> clip(in.scalar<Scalar>(Scalar(5), Scalar(40)));
  for (int step = 0; step < 256 && !in.empty(); ++step) {
    const std::uint8_t op = in.byte() % 9U;
    const quadftc::Vec3<Scalar> gyro = in.vec3<Scalar>(Scalar(-40), Scalar(40));
    const quadftc::Vec3<Scalar> accel = in.vec3<Scalar>(Scalar(-40), Scalar(40));
    const Scalar dt = in.scalar<Scalar>(Scalar(0), Scalar(0.02));
    const quadftc::Vec3<Scalar> missed = clip.take_missed_rotation(gyro);
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(missed));
    QUADFTC_FUZZ_CHECK(missed.cwiseAbs().maxCoeff() <= quadftc::GyroClipCompensator<Scalar>::kMaxMissedRad);
    quadftc::Status s = filter.rotate_body(missed);
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::unit(filter.attitude()));
    clip.accumulate(gyro, in.vec3<Scalar>(Scalar(-500), Scalar(500)), dt);
    if (op == 8) {
      s = filter.rotate_body(in.vec3<Scalar>(Scalar(-10), Scalar(10)));
    } else if (op < 4) {
      s = filter.update_imu(gyro, accel, dt);
    } else if (op < 6) {
      s = filter.update_marg(gyro, accel, in.vec3<Scalar>(Scalar(-2), Scalar(2)), dt);
    } else if (op == 6) {
      s = filter.reset(in.quat<Scalar>());
    } else {
      quadftc::MadgwickParams<Scalar> np;
      np.beta = in.scalar<Scalar>(Scalar(0), Scalar(5));
      np.max_dt_s = in.scalar<Scalar>(Scalar(1e-4), Scalar(1));
      np.frame = in.flag() ? EarthFrame::ned : EarthFrame::z_up;
      s = filter.set_params(np);
      QUADFTC_FUZZ_CHECK(quadftc::params_valid(filter.params()));
    }
    (void)s;
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::unit(filter.attitude()));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  quadftc::fuzz::Input a(data, size);
  run<float>(a);
  quadftc::fuzz::Input b(data, size);
  run<double>(b);
  return 0;
}
