// Uses the umbrella header the way a downstream firmware would; exits 0 when a quarter
// turn about body z maps body x onto inertial y.
#include <quadftc/quadftc.hpp>

#include <cstdio>

// Linked against quadftc::quadftc only: the simulator and the desktop tools are separate
// parts (docs/architecture.md), so their headers must not be on this include path.
#if __has_include(<quadftc/sim/rigid_body.hpp>)
#error "a quadftc::sim header is reachable from a consumer of quadftc::quadftc alone"
#endif
#if __has_include(<quadftc/tools/identification.hpp>)
#error "a quadftc::tools header is reachable from a consumer of quadftc::quadftc alone"
#endif

int main() {
  const auto q = quadftc::from_euler_zyx(0.0, 0.0, quadftc::Constants<double>::pi() / 2.0);
  const quadftc::Vec3<double> v = quadftc::rotation_matrix(q) * quadftc::Vec3<double>::UnitX();
  const bool ok = (v - quadftc::Vec3<double>::UnitY()).norm() < 1e-12;
  std::printf("consumer: %s\n", ok ? "ok" : "wrong rotation");
  return ok ? 0 : 1;
}
