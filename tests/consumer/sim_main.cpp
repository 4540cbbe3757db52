// Uses quadftc::sim the way a research project would; exits 0 when a level body holding
// half its weight in thrust sinks with a = g / 2, i.e. z(t) = g t^2 / 4 in NED (eq. (5)
// with R = I: m a = m g - U). RK4 integrates this constant acceleration exactly.
#include <quadftc/sim/rigid_body.hpp>

#include <cmath>
#include <cstdio>

int main() {
  quadftc::sim::RigidBodyParams<double> params{};
  params.mass_kg = 0.5;
  params.inertia_kgm2 = quadftc::Vec3<double>(1e-3, 1e-3, 2e-3);
  params.gravity_mps2 = 9.81;
  const quadftc::sim::RigidBody<double> body(params);
  const quadftc::Vec4<double> wrench(0.5 * params.mass_kg * params.gravity_mps2, 0.0, 0.0, 0.0);
  quadftc::sim::RigidBodyState<double> x;
  const double dt_s = 0.01;
  for (int k = 0; k < 100; ++k) x = body.step(x, wrench, wrench, dt_s);
  const double expected_z_m = params.gravity_mps2 / 4.0;  // t = 1 s
  const bool ok = std::abs(x.position_m.z() - expected_z_m) < 1e-9 &&
                  std::abs(x.velocity_mps.z() - params.gravity_mps2 / 2.0) < 1e-9;
  std::printf("consumer_sim: %s (z = %.12f m, expected %.12f m)\n", ok ? "ok" : "wrong",
              x.position_m.z(), expected_z_m);
  return ok ? 0 : 1;
}
