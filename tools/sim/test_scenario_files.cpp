// The shipped scenario files (tools/sim/scenarios/) equal the built-in named scenarios of
// sim/scenario.hpp field by field, the example file reads as written, and every bad file
// is rejected with a ScenarioFileError.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "quadftc/sim/scenario.hpp"
#include "scenario_file.hpp"

namespace {

using quadftc::cli::load_scenario_file;
using quadftc::cli::ScenarioFileError;
namespace sim = quadftc::sim;

TEST(ScenarioFiles, ShippedFilesEqualTheBuiltIns) {
  for (int i = 0; i < sim::kScenarioCount; ++i) {
    const auto id = static_cast<sim::ScenarioId>(i);
    const sim::Scenario<double> want = sim::make_scenario<double>(id);
    const std::string path = std::string(QUADFTC_SCENARIO_DIR) + "/" + sim::scenario_name(id) + ".json";
    SCOPED_TRACE(path);
    const auto file = load_scenario_file<double>(path);
    const sim::Scenario<double> got = file.named_scenario();
    EXPECT_STREQ(got.name, want.name);
    EXPECT_STREQ(got.description, want.description);
    EXPECT_EQ(got.duration_s, want.duration_s);
    if (std::isfinite(want.fault_time_s)) {
      EXPECT_EQ(got.fault_time_s, want.fault_time_s);
    } else {
      EXPECT_FALSE(std::isfinite(got.fault_time_s));
    }
    EXPECT_NEAR(got.initial_roll_rad, want.initial_roll_rad, 1e-15);
    EXPECT_NEAR(got.initial_pitch_rad, want.initial_pitch_rad, 1e-15);
    EXPECT_NEAR(got.initial_yaw_rad, want.initial_yaw_rad, 1e-15);
    EXPECT_EQ(got.setpoint.knot_count, want.setpoint.knot_count);
    for (std::size_t s = 0; s < 4; ++s) {
      const auto& g = got.faults.rotor[s];
      const auto& w = want.faults.rotor[s];
      EXPECT_EQ(g.shape, w.shape) << "rotor " << s + 1;
      EXPECT_EQ(std::isfinite(g.start_s), std::isfinite(w.start_s)) << "rotor " << s + 1;
      if (std::isfinite(w.start_s)) {
        EXPECT_EQ(g.start_s, w.start_s);
      }
      EXPECT_NEAR(g.alpha, w.alpha, 1e-15) << "rotor " << s + 1;
      EXPECT_NEAR(g.beta, w.beta, 1e-15) << "rotor " << s + 1;
      EXPECT_EQ(g.ramp_s, w.ramp_s);
    }
    EXPECT_TRUE(file.mismatch.none());
  }
}

TEST(ScenarioFiles, ExampleReadsAsWritten) {
  const auto f = load_scenario_file<double>(std::string(QUADFTC_SCENARIO_DIR) + "/example-all-features.json");
  const auto& r = f.scenario.faults.rotor;
  // Rotor 1: ramp from 4 s over 1 s to 0.8: 0.9 at 4.5 s.
  EXPECT_NEAR(r[0].alpha_at(4.5), 0.9, 1e-12);
  // Rotor 2: intermittent from 6 s, 0.5 s on, 1 s off: faulted at 6.2, healthy at 6.8, faulted at 7.6.
  EXPECT_EQ(r[1].alpha_at(6.2), 0.9);
  EXPECT_EQ(r[1].alpha_at(6.8), 1.0);
  EXPECT_EQ(r[1].beta_at(7.6), 0.95);
  // Rotor 3: piecewise 1 -> 0.85 over [8, 9] s: 0.925 at 8.5 s.
  EXPECT_NEAR(r[2].alpha_at(8.5), 0.925, 1e-12);
  EXPECT_EQ(f.scenario.fault_time_s, 4.0);
  EXPECT_EQ(f.mismatch.mass_scale, 0.9);
  EXPECT_EQ(f.mismatch.inertia_scale.x(), 1.25);
  EXPECT_EQ(f.mismatch.cg_offset_m.x(), 0.005);
  EXPECT_EQ(f.mismatch.imu_noise_scale, 3.0);
  EXPECT_EQ(f.scenario.setpoint.knot_count, 4);
  EXPECT_NEAR(f.scenario.setpoint.knot_at(5.0).roll_rad, 10.0 * 3.14159265358979323846 / 180.0, 1e-12);
  EXPECT_EQ(*f.controller.name, "adaptive");
  EXPECT_TRUE(*f.controller.altitude);
}

TEST(ScenarioFiles, BadFilesAreRejected) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(QUADFTC_BAD_SCENARIO_DIR)) {
    if (e.path().extension() != ".json") continue;
    ++n;
    EXPECT_THROW((void)load_scenario_file<float>(e.path().string()), ScenarioFileError) << e.path();
  }
  EXPECT_GE(n, 8);
}

}  // namespace
