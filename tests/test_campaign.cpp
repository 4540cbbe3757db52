// Fault campaign (docs/reliability.md): adaptive FTC, nominal backstepping and PID, tuned
// presets, float, on the simulated paper testbed in attitude mode. Cases: alpha = beta in
// {1.0, 0.9, ..., 0.5} on each rotor; every rotor pair at 0.8; alpha != beta; IMU noise x1
// and x3; a residual (uncalibrated) gyro bias; released at up to 60 deg tilt. Hover
// feasibility is decided analytically, independently of the controllers: the exact solve
// B(alpha, beta) Omega_bar = (m g, 0, 0, 0) (FullPivLU in double) must lie within the
// rotor limits. Properties: no value of any stage is ever non-finite and no command leaves
// the rotor limits, in every run (feasible or not); the recovery fractions are printed as
// the table of docs/reliability.md and checked against the claims made there.

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <array>
#include <cstdio>
#include <string>
#include <vector>

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/sim/closed_loop.hpp"
#include "quadftc/sim/controllers.hpp"
#include "test_support.hpp"

namespace {

using S = float;  // the firmware scalar
using quadftc::Vec3;
using quadftc::Vec4;

// Under AddressSanitizer the closed loop runs about 100 times slower (278 s for the whole
// campaign, measured), so sanitizer builds fly every 6th case: the memory checks need the
// code paths, not every fault level. Release and Debug builds fly all 82.
#if defined(__SANITIZE_ADDRESS__)
constexpr std::size_t kCaseStride = 6;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr std::size_t kCaseStride = 6;
#else
constexpr std::size_t kCaseStride = 1;
#endif
#else
constexpr std::size_t kCaseStride = 1;
#endif

constexpr S kFaultTime = S(2);
constexpr S kDuration = S(10);

struct Case {
  std::string name;
  std::string group;
  std::array<S, 4> alpha{S(1), S(1), S(1), S(1)};
  std::array<S, 4> beta{S(1), S(1), S(1), S(1)};
  S noise_scale = S(1);
  Vec3<S> residual_gyro_bias = Vec3<S>::Zero();  // [rad/s], after the start-up calibration
  S roll_deg = S(0);
  S pitch_deg = S(0);
};

struct Outcome {
  bool recovered = false;
  bool diverged = false;
  bool non_finite = false;
  bool out_of_limits = false;
  S peak_tilt_deg = S(0);
  S rms_tilt_deg = S(0);
  S recovery_s = S(0);
};

enum class Hover { full, yaw_free, impossible };

/// Analytical hover feasibility within the rotor limits [0, 14,000 rpm], in double and
/// independent of allocation.hpp:
/// - full: the exact solve of B(alpha, beta) Omega_bar = (m g, 0, 0, 0) (yaw torque held at
///   zero; Eigen's full-pivot LU) lies within the limits;
/// - yaw_free: only thrust, roll and pitch can be balanced: the line of solutions of the
///   top three rows, Omega_bar = x_p + t n, meets the box for some t (the vehicle can hold
///   its tilt while it yaws);
/// - impossible: not even that.
Hover hover_class(const Case& c, double* full_rpm) {
  const auto v = quadftc::presets::paper_testbed<double>();
  const quadftc::Mat4<double> m = quadftc::plus_mixer<double>(v);
  Vec4<double> a, b;
  for (int s = 0; s < 4; ++s) {
    a(s) = static_cast<double>(c.alpha[static_cast<std::size_t>(s)]);
    b(s) = static_cast<double>(c.beta[static_cast<std::size_t>(s)]);
  }
  const quadftc::Mat4<double> bm = quadftc::faulted_effectiveness<double, 4>(m, a, b);
  const double lo = v.rotor_speed_min * v.rotor_speed_min, hi = v.rotor_speed_max * v.rotor_speed_max;
  const double weight = v.mass_kg * v.gravity_mps2;
  const Eigen::FullPivLU<quadftc::Mat4<double>> lu(bm);
  *full_rpm = -1.0;
  if (lu.isInvertible()) {
    const Vec4<double> x = lu.solve(Vec4<double>(weight, 0.0, 0.0, 0.0));
    *full_rpm = std::sqrt(std::max(0.0, x.maxCoeff()));
    if ((x.array() >= lo).all() && (x.array() <= hi).all()) return Hover::full;
  }
  const Eigen::Matrix<double, 3, 4> top = bm.topRows<3>();
  const Eigen::FullPivLU<Eigen::Matrix<double, 3, 4>> lu3(top);
  const Vec4<double> xp = lu3.solve(Eigen::Vector3d(weight, 0.0, 0.0));
  const Eigen::MatrixXd kernel = lu3.kernel();
  if (kernel.cols() != 1) return Hover::impossible;
  const Vec4<double> n = kernel.col(0);
  double t_lo = -1e300, t_hi = 1e300;
  for (int s = 0; s < 4; ++s) {
    if (std::abs(n(s)) < 1e-300) {
      if (xp(s) < lo || xp(s) > hi) return Hover::impossible;
      continue;
    }
    const double t1 = (lo - xp(s)) / n(s), t2 = (hi - xp(s)) / n(s);
    t_lo = std::max(t_lo, std::min(t1, t2));
    t_hi = std::min(t_hi, std::max(t1, t2));
  }
  return t_lo <= t_hi ? Hover::yaw_free : Hover::impossible;
}

std::vector<Case> campaign() {
  std::vector<Case> cases;
  const std::array<S, 6> levels{S(1.0), S(0.9), S(0.8), S(0.7), S(0.6), S(0.5)};
  for (const S noise : {S(1), S(3)}) {
    const std::string tag = noise > S(1) ? " noise x3" : "";
    for (int s = 0; s < 4; ++s) {
      for (const S a : levels) {
        if (a == S(1) && s > 0) continue;  // the healthy case once
        Case c;
        char buf[64];
        std::snprintf(buf, sizeof buf, "rotor %d alpha=beta=%.1f", s + 1, static_cast<double>(a));
        c.name = std::string(a == S(1) ? "no fault" : buf) + tag;
        c.group = "single rotor" + tag;
        c.alpha[static_cast<std::size_t>(s)] = a;
        c.beta[static_cast<std::size_t>(s)] = a;
        c.noise_scale = noise;
        cases.push_back(c);
      }
    }
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) {
        Case c;
        c.name = "rotors " + std::to_string(i + 1) + "+" + std::to_string(j + 1) + " at 0.8" + tag;
        c.group = "rotor pair" + tag;
        c.alpha[static_cast<std::size_t>(i)] = c.beta[static_cast<std::size_t>(i)] = S(0.8);
        c.alpha[static_cast<std::size_t>(j)] = c.beta[static_cast<std::size_t>(j)] = S(0.8);
        c.noise_scale = noise;
        cases.push_back(c);
      }
    }
    const std::array<std::array<S, 2>, 4> ab{{{S(0.7), S(1.0)}, {S(1.0), S(0.7)}, {S(0.8), S(0.6)}, {S(0.6), S(0.9)}}};
    for (int s = 0; s < 2; ++s) {
      for (const auto& p : ab) {
        Case c;
        char buf[64];
        std::snprintf(buf, sizeof buf, "rotor %d alpha=%.1f beta=%.1f", s + 1, static_cast<double>(p[0]),
                      static_cast<double>(p[1]));
        c.name = buf + tag;
        c.group = "alpha != beta" + tag;
        c.alpha[static_cast<std::size_t>(s)] = p[0];
        c.beta[static_cast<std::size_t>(s)] = p[1];
        c.noise_scale = noise;
        cases.push_back(c);
      }
    }
  }
  // Residual gyro bias after calibration: 0.2 and 1 deg/s per axis, mixed signs.
  const S d2r = quadftc::Constants<S>::deg_to_rad();
  for (const S bias : {S(0.2), S(1)}) {
    for (const S a : {S(1), S(0.8)}) {
      Case c;
      char buf[64];
      std::snprintf(buf, sizeof buf, "gyro bias %g deg/s, %s", static_cast<double>(bias),
                    a == S(1) ? "no fault" : "rotor 1 at 0.8");
      c.name = buf;
      c.group = "gyro bias";
      c.alpha[0] = c.beta[0] = a;
      c.residual_gyro_bias = Vec3<S>(bias * d2r, -bias * d2r, bias * d2r);
      cases.push_back(c);
    }
  }
  // Released at a tilt (roll, or roll and pitch: 42.9 deg each gives 60 deg of tilt).
  const std::array<std::array<S, 2>, 4> tilts{{{S(20), S(0)}, {S(40), S(0)}, {S(60), S(0)}, {S(42.9), S(42.9)}}};
  for (const S a : {S(1), S(0.8)}) {
    for (const auto& t : tilts) {
      Case c;
      char buf[80];
      std::snprintf(buf, sizeof buf, "released at roll %.0f pitch %.0f%s", static_cast<double>(t[0]),
                    static_cast<double>(t[1]), a < S(1) ? ", rotor 1 at 0.8" : "");
      c.name = buf;
      c.group = "initial tilt";
      c.alpha[0] = c.beta[0] = a;
      c.roll_deg = t[0];
      c.pitch_deg = t[1];
      cases.push_back(c);
    }
  }
  return cases;
}

quadftc::sim::SimConfig<S> config_for(const Case& c) {
  auto sc = quadftc::sim::make_scenario<S>(quadftc::sim::ScenarioId::exp1, kFaultTime, kDuration);
  for (int s = 0; s < 4; ++s) {
    const auto u = static_cast<std::size_t>(s);
    sc.faults.rotor[u] = quadftc::sim::step_fault<S>(kFaultTime, c.alpha[u], c.beta[u]);
  }
  const S d2r = quadftc::Constants<S>::deg_to_rad();
  sc.initial_roll_rad = c.roll_deg * d2r;
  sc.initial_pitch_rad = c.pitch_deg * d2r;
  auto cfg = quadftc::sim::default_config<S>(sc, 1u);
  cfg.imu.gyro_noise_density *= c.noise_scale;
  cfg.imu.accel_noise_density *= c.noise_scale;
  cfg.imu.mag_noise_std *= c.noise_scale;
  return cfg;
}

struct AddBias {
  Vec3<S> bias;
  void operator()(quadftc::sim::ImuMeasurement<S>& m, S /*t*/) const noexcept { m.gyro_rad_s += bias; }
};

template <class Controller>
Outcome fly(const Case& c, const Controller& controller) {
  quadftc::sim::ClosedLoop<S, Controller> loop(config_for(c), controller);
  loop.run_until(kDuration, AddBias{c.residual_gyro_bias});
  Outcome o;
  o.recovered = loop.metrics().recovered();
  o.diverged = loop.metrics().diverged();
  o.non_finite = loop.ever_non_finite();
  o.out_of_limits = loop.ever_out_of_limits();
  o.peak_tilt_deg = loop.metrics().peak_tilt_deg();
  o.rms_tilt_deg = loop.metrics().rms_tilt_deg();
  o.recovery_s = loop.metrics().recovery_time_s();
  return o;
}

struct Tally {
  std::array<int, 3> cases{};      // per Hover class
  std::array<int, 3> recovered{};  // per Hover class
  S worst_peak = S(0), worst_rms = S(0), worst_recovery = S(0);
  std::string worst_case;
};

const char* class_name(Hover h) {
  return h == Hover::full ? "full" : (h == Hover::yaw_free ? "yaw given up" : "impossible");
}

std::string cell(const Outcome& o) {
  char buf[64];
  if (o.diverged) return "diverged";
  std::snprintf(buf, sizeof buf, "%s %.1f/%.2f", o.recovered ? "ok" : "NO", static_cast<double>(o.peak_tilt_deg),
                static_cast<double>(o.rms_tilt_deg));
  return buf;
}

TEST(FaultCampaign, AllControllersStayFiniteAndReportRecovery) {
  const std::vector<Case> cases = campaign();
  const auto v = quadftc::presets::paper_testbed<S>();
  const auto mixer = quadftc::plus_mixer<S>(v);
  const auto opts = quadftc::sim::law_options<S>(false);
  const auto adaptive = quadftc::sim::make_adaptive<S>(false, false);
  const auto nominal = quadftc::sim::make_nominal<S>(false, false);
  const quadftc::PidAttitude<S> pid(v, quadftc::presets::tuned_pid<S>(), mixer, opts);
  const char* names[3] = {"adaptive", "nominal", "PID"};
  std::array<Tally, 3> tally{};
  std::vector<std::string> adaptive_misses;

  std::printf("| case | hover (rotor 1-4 limit) | adaptive | nominal | PID |\n|---|---|---|---|---|\n");
  for (std::size_t ci = 0; ci < cases.size(); ci += kCaseStride) {
    const Case& c = cases[ci];
    double full_rpm = 0.0;
    const Hover h = hover_class(c, &full_rpm);
    const auto hi = static_cast<std::size_t>(h);
    const std::array<Outcome, 3> out{fly(c, adaptive), fly(c, nominal), fly(c, pid)};
    for (int k = 0; k < 3; ++k) {
      const Outcome& o = out[static_cast<std::size_t>(k)];
      SCOPED_TRACE(std::string(names[k]) + ": " + c.name);
      // In every run, feasible or not: nothing non-finite, no command outside the limits.
      EXPECT_FALSE(o.non_finite);
      EXPECT_FALSE(o.out_of_limits);
      Tally& t = tally[static_cast<std::size_t>(k)];
      ++t.cases[hi];
      if (o.recovered) ++t.recovered[hi];
      if (h == Hover::full && o.recovered) {
        if (o.peak_tilt_deg > t.worst_peak) {
          t.worst_peak = o.peak_tilt_deg;
          t.worst_case = c.name;
        }
        t.worst_rms = std::max(t.worst_rms, o.rms_tilt_deg);
        if (std::isfinite(o.recovery_s)) t.worst_recovery = std::max(t.worst_recovery, o.recovery_s);
      }
      if (k == 0 && h == Hover::full && !o.recovered) adaptive_misses.push_back(c.name);
    }
    char hover[48];
    std::snprintf(hover, sizeof hover, "%s (%.0f rpm)", class_name(h), full_rpm);
    std::printf("| %s | %s | %s | %s | %s |\n", c.name.c_str(), hover, cell(out[0]).c_str(), cell(out[1]).c_str(),
                cell(out[2]).c_str());
  }

  std::printf("\n%zu cases (every %zu-th flown): %d hover-feasible, %d only with yaw given up, %d impossible\n", cases.size(), kCaseStride,
              tally[0].cases[0], tally[0].cases[1], tally[0].cases[2]);
  for (int k = 0; k < 3; ++k) {
    const Tally& t = tally[static_cast<std::size_t>(k)];
    std::printf("%-8s feasible recovered %d/%d (%.1f %%); worst recovered: peak %.2f deg (%s), rms %.3f deg, "
                "recovery %.2f s; yaw-given-up recovered %d/%d; impossible recovered %d/%d\n",
                names[k], t.recovered[0], t.cases[0], 100.0 * t.recovered[0] / std::max(1, t.cases[0]),
                static_cast<double>(t.worst_peak), t.worst_case.c_str(), static_cast<double>(t.worst_rms),
                static_cast<double>(t.worst_recovery), t.recovered[1], t.cases[1], t.recovered[2], t.cases[2]);
  }
  std::printf("hover-feasible cases the adaptive law did not recover:\n");
  for (const auto& n : adaptive_misses) std::printf("  %s\n", n.c_str());

  // The claims of docs/reliability.md (measured, seed 1): the adaptive law recovers every
  // hover-feasible case except those with a residual gyro bias above the filter gain
  // (Madgwick cannot reject a bias larger than beta; see the document).
  for (const auto& n : adaptive_misses) EXPECT_NE(n.find("gyro bias 1 deg/s"), std::string::npos) << n;
  // The analysis agrees with docs/design.md §7.2: alpha_1 = 0.8 needs 13,460 rpm (feasible),
  // alpha = 0.7 on one rotor needs more than 14,000 rpm with yaw held.
  Case c08;
  c08.alpha[0] = c08.beta[0] = S(0.8);
  double rpm = 0.0;
  EXPECT_EQ(hover_class(c08, &rpm), Hover::full);
  EXPECT_NEAR(rpm, 13460.0, 5.0);
  Case c07;
  c07.alpha[0] = c07.beta[0] = S(0.7);
  EXPECT_NE(hover_class(c07, &rpm), Hover::full);
}

}  // namespace
