// libFuzzer target: the INDI controller (indi.hpp), plain and adaptive, over sequences of
// arbitrary states, setpoints and dt, allocated with the library's Allocator and advanced
// from the applied (sometimes hostile) squared speeds; gains, adaptation, effectiveness,
// fault estimates and measured rotor speeds sometimes hostile. Properties: every LawOutput
// field finite and the error quaternion unit to 1e-5; G finite; the filter and actuator
// states finite; theta estimates in [0, theta_max], theta_max < 1; the allocated squared
// speeds within the rotor limits.

#include <cstddef>
#include <cstdint>

#include "fuzz_input.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/indi.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"

namespace {

using quadftc::fuzz::Input;

template <typename Scalar>
quadftc::IndiGains<Scalar> gains(Input& in) {
  quadftc::IndiGains<Scalar> g = quadftc::presets::tuned_indi<Scalar>();
  if (in.byte() % 4U == 0U) {
    for (auto& w : g.bandwidth_rad_s) w = in.scalar<Scalar>(Scalar(0), Scalar(100));
    for (auto& z : g.damping) z = in.scalar<Scalar>(Scalar(0), Scalar(3));
    g.filter_cutoff_hz = in.scalar<Scalar>(Scalar(0), Scalar(500));
    g.filter_damping = in.scalar<Scalar>(Scalar(0), Scalar(3));
    g.motor_time_constant_s = in.scalar<Scalar>(Scalar(0), Scalar(0.2));
    g.rotor_inertia_kgm2 = in.scalar<Scalar>(Scalar(0), Scalar(1e-4));
    g.speed_unit_rad_s = in.scalar<Scalar>(Scalar(0), Scalar(1));
  }
  return g;
}

template <typename Scalar>
quadftc::IndiAdaptation<Scalar> adaptation(Input& in) {
  quadftc::IndiAdaptation<Scalar> a =
      in.flag() ? quadftc::presets::tuned_indi_adaptation<Scalar>() : quadftc::indi_no_adaptation<Scalar>();
  if (in.byte() % 4U == 0U) {
    a.rate_rho = in.scalar<Scalar>(Scalar(0), Scalar(1));
    a.rate_kappa = in.scalar<Scalar>(Scalar(0), Scalar(1));
    a.min_excitation_omega_sq = in.scalar<Scalar>(Scalar(0), Scalar(1e7));
    a.theta_max = in.scalar<Scalar>(Scalar(0), Scalar(1));
  }
  return a;
}

template <typename Scalar>
void run(Input& in) {
  quadftc::VehicleParams<Scalar> v = quadftc::presets::paper_testbed<Scalar>();
  if (in.byte() % 16U == 0U) {
    v.mass_kg = in.scalar<Scalar>(Scalar(0.05), Scalar(5));
    for (auto& j : v.inertia_kgm2) j = in.scalar<Scalar>(Scalar(1e-5), Scalar(1e-1));
  }
  const quadftc::Mat4<Scalar> mixer = in.flag() ? quadftc::plus_mixer(v) : quadftc::x_mixer(v);
  const quadftc::Allocator<Scalar> alloc(quadftc::allocator_params(v));
  quadftc::BacksteppingOptions<Scalar> o;
  o.mode = in.flag() ? quadftc::ControlMode::attitude : quadftc::ControlMode::altitude_attitude;
  o.switching = static_cast<quadftc::HemisphereSwitching>(in.byte() % 3U);
  quadftc::IndiAttitude<Scalar> c(v, gains<Scalar>(in), mixer, o, quadftc::presets::tuned_gains<Scalar>(),
                                  adaptation<Scalar>(in));
  QUADFTC_FUZZ_CHECK(c.theta_max() >= Scalar(0) && c.theta_max() < Scalar(1));
  const Scalar lo = alloc.params().omega_sq_min, hi = alloc.params().omega_sq_max;
  for (int step = 0; step < 64 && !in.empty(); ++step) {
    const std::uint8_t what = in.byte();
    if (what % 16U == 1U) {
      quadftc::Mat4<Scalar> g = mixer;
      for (int i = 0; i < 4; ++i) g.col(i) *= in.scalar<Scalar>(Scalar(0), Scalar(2));
      (void)c.set_effectiveness(g);
    } else if (what % 16U == 2U) {
      (void)c.set_fault_estimate(in.vec4<Scalar>(Scalar(0), Scalar(0.9)), in.vec4<Scalar>(Scalar(0), Scalar(0.9)));
    } else if (what % 16U == 3U) {
      (void)c.set_measured_omega_sq(in.vec4<Scalar>(Scalar(0), Scalar(2e8)));
    } else if (what % 16U == 4U) {
      c.reset();
    }
    quadftc::VehicleState<Scalar> x;
    x.attitude = in.quat<Scalar>();
    x.body_rate_rad_s = in.vec3<Scalar>(Scalar(-35), Scalar(35));
    x.position_z_m = in.scalar<Scalar>(Scalar(-50), Scalar(50));
    x.velocity_z_mps = in.scalar<Scalar>(Scalar(-20), Scalar(20));
    quadftc::Setpoint<Scalar> sp;
    sp.attitude = in.quat<Scalar>();
    sp.position_z_m = in.scalar<Scalar>(Scalar(-50), Scalar(50));
    const Scalar dt = in.scalar<Scalar>(Scalar(1e-4), Scalar(0.02));

    const quadftc::LawOutput<Scalar> out = c.compute(x, sp);
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.wrench));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.z));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.g2));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.stabilising));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::unit(out.error));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(c.effectiveness()));
    const quadftc::Allocation<Scalar> a = alloc.allocate(c.effectiveness(), out.wrench);
    QUADFTC_FUZZ_CHECK((a.omega_sq.array() >= lo).all() && (a.omega_sq.array() <= hi).all());
    if (in.byte() % 8U == 0U) {
      quadftc::Allocation<Scalar> bad = a;
      bad.omega_sq = in.vec4<Scalar>(Scalar(0), Scalar(4e8));
      (void)c.adapt(out, bad, dt);
    } else {
      (void)c.adapt(out, a, dt);
    }
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(c.gyro_filter().value) &&
                       quadftc::fuzz::finite(c.gyro_filter().derivative));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(c.actuator_filter().value) &&
                       quadftc::fuzz::finite(c.actuator_filter().derivative));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(c.actuator_omega_sq()));
    const auto& tr = c.theta_rho_hat();
    const auto& tk = c.theta_kappa_hat();
    QUADFTC_FUZZ_CHECK((tr.array() >= Scalar(0)).all() && (tr.array() <= c.theta_max()).all());
    QUADFTC_FUZZ_CHECK((tk.array() >= Scalar(0)).all() && (tk.array() <= c.theta_max()).all());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input a(data, size);
  run<float>(a);
  Input b(data, size);
  run<double>(b);
  return 0;
}
