// libFuzzer target: the three control laws (nominal backstepping, adaptive FTC, PID) over
// sequences of arbitrary states, setpoints and dt, each allocated and, for the adaptive
// law, adapted from the applied squared speeds; gains and options sometimes hostile at
// construction. Properties: every LawOutput field finite and the error quaternion unit to
// 1e-5; B_hat finite; theta_rho_hat, theta_kappa_hat in [theta_min, theta_max] with
// theta_max < 1; the allocated squared speeds within the rotor limits.

#include <cstddef>
#include <cstdint>

#include "fuzz_input.hpp"
#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"

namespace {

using quadftc::fuzz::Input;

template <typename Scalar>
quadftc::VehicleState<Scalar> state(Input& in) {
  quadftc::VehicleState<Scalar> x;
  x.attitude = in.quat<Scalar>();
  x.body_rate_rad_s = in.vec3<Scalar>(Scalar(-35), Scalar(35));  // MPU-9250 range
  x.position_z_m = in.scalar<Scalar>(Scalar(-50), Scalar(50));
  x.velocity_z_mps = in.scalar<Scalar>(Scalar(-20), Scalar(20));
  return x;
}

template <typename Scalar>
quadftc::Setpoint<Scalar> setpoint(Input& in) {
  quadftc::Setpoint<Scalar> s;
  s.attitude = in.quat<Scalar>();
  s.position_z_m = in.scalar<Scalar>(Scalar(-50), Scalar(50));
  if (in.flag()) {  // a moving reference (feed-forward)
    s.body_rate_rad_s = in.vec3<Scalar>(Scalar(-35), Scalar(35));
    s.body_accel_rad_s2 = in.vec3<Scalar>(Scalar(-1000), Scalar(1000));
  }
  return s;
}

template <typename Scalar>
quadftc::BacksteppingGains<Scalar> gains(Input& in) {
  quadftc::BacksteppingGains<Scalar> g =
      in.flag() ? quadftc::presets::paper_gains<Scalar>() : quadftc::presets::tuned_gains<Scalar>();
  if (in.byte() % 8U == 0U) {
    g.c1 = in.scalar<Scalar>(Scalar(0), Scalar(10));
    g.c2 = in.scalar<Scalar>(Scalar(0), Scalar(1e6));
    for (auto& d : g.d) d = in.scalar<Scalar>(Scalar(0), Scalar(50));
    for (auto& k : g.k) k = in.scalar<Scalar>(Scalar(0), Scalar(5000));
  }
  return g;
}

template <typename Scalar>
quadftc::BacksteppingOptions<Scalar> options(Input& in) {
  quadftc::BacksteppingOptions<Scalar> o;
  o.mode = in.flag() ? quadftc::ControlMode::attitude : quadftc::ControlMode::altitude_attitude;
  o.switching = static_cast<quadftc::HemisphereSwitching>(in.byte() % 3U);
  if (in.byte() % 8U == 0U) {
    o.hysteresis_margin = in.scalar<Scalar>(Scalar(0), Scalar(1));
    o.min_r33 = in.scalar<Scalar>(Scalar(0), Scalar(1));
  }
  return o;
}

template <typename Scalar>
quadftc::VehicleParams<Scalar> vehicle(Input& in) {
  quadftc::VehicleParams<Scalar> v = quadftc::presets::paper_testbed<Scalar>();
  if (in.byte() % 16U == 0U) {
    v.mass_kg = in.scalar<Scalar>(Scalar(0.05), Scalar(5));
    for (auto& j : v.inertia_kgm2) j = in.scalar<Scalar>(Scalar(1e-5), Scalar(1e-1));
    v.gravity_mps2 = in.scalar<Scalar>(Scalar(9), Scalar(10));
  }
  return v;
}

template <typename Scalar>
void check_output(const quadftc::LawOutput<Scalar>& out) {
  QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.wrench));
  QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.z));
  QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.g2));
  QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.stabilising));
  QUADFTC_FUZZ_CHECK(quadftc::fuzz::unit(out.error));
}

template <typename Scalar, class Controller>
void drive(Input& in, Controller& c, const quadftc::Allocator<Scalar>& alloc, bool adaptive) {
  const Scalar lo = alloc.params().omega_sq_min, hi = alloc.params().omega_sq_max;
  for (int step = 0; step < 64 && !in.empty(); ++step) {
    const quadftc::VehicleState<Scalar> x = state<Scalar>(in);
    const quadftc::Setpoint<Scalar> sp = setpoint<Scalar>(in);
    const Scalar dt = in.scalar<Scalar>(Scalar(1e-4), Scalar(0.02));
    const quadftc::LawOutput<Scalar> out = c.compute(x, sp);
#ifdef QUADFTC_FUZZ_TRACE  // reproduce a crash: build with -DQUADFTC_FUZZ_TRACE, run on the input
    std::fprintf(stderr, "q=(%g %g %g %g) w=(%g %g %g) pz=%g vz=%g qd=(%g %g %g %g) pzd=%g -> U=%g tau=(%g %g %g) g2=(%g %g %g %g) st=%x\n",
                 double(x.attitude.w()), double(x.attitude.x()), double(x.attitude.y()), double(x.attitude.z()),
                 double(x.body_rate_rad_s.x()), double(x.body_rate_rad_s.y()), double(x.body_rate_rad_s.z()),
                 double(x.position_z_m), double(x.velocity_z_mps), double(sp.attitude.w()), double(sp.attitude.x()),
                 double(sp.attitude.y()), double(sp.attitude.z()), double(sp.position_z_m), double(out.wrench(0)),
                 double(out.wrench(1)), double(out.wrench(2)), double(out.wrench(3)), double(out.g2(0)),
                 double(out.g2(1)), double(out.g2(2)), double(out.g2(3)), unsigned(quadftc::bits(out.status)));
#endif
    check_output(out);
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(c.effectiveness()));
    const quadftc::Allocation<Scalar> a = alloc.allocate(c.effectiveness(), out.wrench);
    QUADFTC_FUZZ_CHECK((a.omega_sq.array() >= lo).all() && (a.omega_sq.array() <= hi).all());
    if (in.byte() % 16U == 0U) {  // adapt() from a hostile law output and allocation
      quadftc::LawOutput<Scalar> bad = out;
      bad.z = in.vec4<Scalar>(Scalar(-10), Scalar(10));
      bad.g2 = in.vec4<Scalar>(Scalar(-1e3), Scalar(1e3));
      quadftc::Allocation<Scalar> bad_a = a;
      bad_a.omega_sq = in.vec4<Scalar>(Scalar(0), Scalar(4e8));
      bad_a.saturated = in.byte();
      (void)c.adapt(bad, bad_a, dt);
    } else {
      (void)c.adapt(out, a, dt);
    }
    if (adaptive) {
      const quadftc::ControllerEstimates<Scalar> e = quadftc::estimates_of<Scalar>(c);
      const auto& tr = e.theta_rho_hat;
      const auto& tk = e.theta_kappa_hat;
      QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(tr) && quadftc::fuzz::finite(tk));
      QUADFTC_FUZZ_CHECK((tr.array() >= Scalar(0)).all() && (tk.array() >= Scalar(0)).all());
      QUADFTC_FUZZ_CHECK((tr.array() < Scalar(1)).all() && (tk.array() < Scalar(1)).all());
    }
  }
}

template <typename Scalar>
void run(Input& in) {
  const quadftc::VehicleParams<Scalar> v = vehicle<Scalar>(in);
  const quadftc::Mat4<Scalar> mixer = in.flag() ? quadftc::plus_mixer(v) : quadftc::x_mixer(v);
  const quadftc::Allocator<Scalar> alloc(quadftc::allocator_params(v));
  switch (in.byte() % 3U) {
    case 0: {
      quadftc::NominalBackstepping<Scalar> c(v, gains<Scalar>(in), mixer, options<Scalar>(in));
      drive<Scalar>(in, c, alloc, false);
      break;
    }
    case 1: {
      quadftc::AdaptationGains<Scalar> ag =
          in.flag() ? quadftc::presets::paper_adaptation<Scalar>() : quadftc::presets::tuned_adaptation<Scalar>();
      if (in.byte() % 8U == 0U) {
        for (auto& s : ag.sigma_rho) s = in.scalar<Scalar>(Scalar(0), Scalar(1));
        for (auto& s : ag.sigma_kappa) s = in.scalar<Scalar>(Scalar(0), Scalar(10));
        ag.theta_min = in.scalar<Scalar>(Scalar(0), Scalar(0.5));
        ag.theta_max = in.scalar<Scalar>(Scalar(0), Scalar(1));
      }
      quadftc::AdaptiveOptions<Scalar> ao;
      ao.saturation = in.flag() ? quadftc::SaturationPolicy::freeze_saturated : quadftc::SaturationPolicy::keep_learning;
      quadftc::AdaptiveFtc<Scalar> c(v, gains<Scalar>(in), ag, mixer, options<Scalar>(in), ao);
      QUADFTC_FUZZ_CHECK(c.theta_min() >= Scalar(0) && c.theta_min() <= c.theta_max() && c.theta_max() < Scalar(1));
      drive<Scalar>(in, c, alloc, true);
      const auto& tr = c.theta_rho_hat();
      const auto& tk = c.theta_kappa_hat();
      QUADFTC_FUZZ_CHECK((tr.array() >= c.theta_min()).all() && (tr.array() <= c.theta_max()).all());
      QUADFTC_FUZZ_CHECK((tk.array() >= c.theta_min()).all() && (tk.array() <= c.theta_max()).all());
      break;
    }
    default: {
      quadftc::PidGains<Scalar> g = quadftc::presets::tuned_pid<Scalar>();
      if (in.byte() % 8U == 0U) {
        for (auto& k : g.kp) k = in.scalar<Scalar>(Scalar(0), Scalar(1000));
        for (auto& k : g.ki) k = in.scalar<Scalar>(Scalar(0), Scalar(1000));
        for (auto& k : g.kd) k = in.scalar<Scalar>(Scalar(0), Scalar(100));
        for (auto& k : g.integral_limit) k = in.scalar<Scalar>(Scalar(0), Scalar(100));
      }
      quadftc::PidAttitude<Scalar> c(v, g, mixer, options<Scalar>(in));
      drive<Scalar>(in, c, alloc, false);
      break;
    }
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
