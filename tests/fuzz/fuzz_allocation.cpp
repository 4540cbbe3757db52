// libFuzzer target: Allocator::allocate and the plain solves on arbitrary effectiveness
// matrices (faulted + and X mixers, or raw entries) and wrench demands, with valid and
// invalid rotor limits and priorities. Properties: every output finite; applied squared
// speeds within the limits the allocator reports using; unallocated = w - B omega_sq when
// B and w are finite.

#include <cstddef>
#include <cstdint>

#include "fuzz_input.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"

namespace {

template <typename Scalar>
quadftc::Mat4<Scalar> effectiveness(quadftc::fuzz::Input& in, const quadftc::VehicleParams<Scalar>& v) {
  const std::uint8_t kind = in.byte() % 4U;
  const quadftc::Mat4<Scalar> healthy = (kind % 2U == 0U) ? quadftc::plus_mixer(v) : quadftc::x_mixer(v);
  if (kind < 2U) {
    const quadftc::Vec4<Scalar> alpha = in.vec4<Scalar>(Scalar(0.05), Scalar(1));
    const quadftc::Vec4<Scalar> beta = in.vec4<Scalar>(Scalar(0.05), Scalar(1));
    return quadftc::faulted_effectiveness<Scalar, 4>(healthy, alpha, beta);
  }
  // Raw entries around the scale of each row of the healthy mixer (rho ~ 5e-9 N/rpm^2).
  quadftc::Mat4<Scalar> b;
  for (int i = 0; i < 4; ++i) {
    const Scalar scale = healthy.row(i).cwiseAbs().maxCoeff();
    for (int j = 0; j < 4; ++j) b(i, j) = scale * in.scalar<Scalar>(Scalar(-1.5), Scalar(1.5));
  }
  return b;
}

template <typename Scalar>
void run(quadftc::fuzz::Input& in) {
  using quadftc::AxisPriority;
  const quadftc::VehicleParams<Scalar> v = quadftc::presets::paper_testbed<Scalar>();
  quadftc::AllocatorParams<Scalar> p = quadftc::allocator_params(v);
  if (in.byte() % 8U == 0U) {  // hostile limits now and then
    p.omega_sq_min = in.scalar<Scalar>(Scalar(0), Scalar(1e8));
    p.omega_sq_max = in.scalar<Scalar>(Scalar(0), Scalar(4e8));
  }
  p.priority = static_cast<AxisPriority>(in.byte() % 4U);  // 3 is out of range on purpose
  const quadftc::Allocator<Scalar> alloc(p);
  const bool refused = quadftc::validate(p) != 0U;
  QUADFTC_FUZZ_CHECK(refused == quadftc::has(alloc.status(), quadftc::Status::bad_params));
  // Refused parameters: no thrust at all (zero squared speeds) on every allocation.
  const Scalar lo = refused ? Scalar(0) : p.omega_sq_min;
  const Scalar hi = refused ? Scalar(0) : p.omega_sq_max;

  for (int step = 0; step < 16 && !in.empty(); ++step) {
    const quadftc::Mat4<Scalar> b = effectiveness(in, v);
    quadftc::Vec4<Scalar> w;
    w(0) = in.scalar<Scalar>(Scalar(-2), Scalar(6));
    for (int i = 1; i < 4; ++i) w(i) = in.scalar<Scalar>(Scalar(-0.3), Scalar(0.3));

    const quadftc::Allocation<Scalar> a = alloc.allocate(b, w);
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(a.omega_sq));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(a.unallocated));
    QUADFTC_FUZZ_CHECK((a.omega_sq.array() >= lo).all() && (a.omega_sq.array() <= hi).all());
    if (quadftc::all_finite(b) && quadftc::all_finite(w)) {
      const quadftc::Vec4<Scalar> expect = w - b * a.omega_sq;
      for (int i = 0; i < 4; ++i) {
        const Scalar scale = std::abs(w(i)) + (b.row(i).cwiseAbs() * a.omega_sq.cwiseAbs()).sum();
        if (std::isfinite(scale)) {
          QUADFTC_FUZZ_CHECK(std::abs(a.unallocated(i) - expect(i)) <=
                             Scalar(64) * quadftc::Constants<Scalar>::epsilon() * scale + Scalar(1e-30));
        }
      }
    } else if (!refused) {
      QUADFTC_FUZZ_CHECK(quadftc::has(a.status, quadftc::Status::bad_demand | quadftc::Status::allocation_singular));
    }

    const quadftc::SolveResult<Scalar> s1 = quadftc::solve_structured(b, w);
    const quadftc::SolveResult<Scalar> s2 = quadftc::solve_generic(b, w);
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(s1.omega_sq));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(s2.omega_sq));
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
