#pragma once
// Scenario files for the desktop CLIs: a JSON description of one simulated run (vehicle,
// controller and plant parameters, mismatch, fault schedule, setpoint schedule, IMU model,
// duration) read into the simulator's own structs (sim::Scenario, sim::SimConfig). The
// format is documented in docs/simulation.md; tools/sim/scenarios/ holds the named
// scenarios in it. Every field is checked; a bad file raises ScenarioFileError whose
// message names the file and the field ("exp1.json: faults[0].alpha: ...").
// Desktop code: exceptions and std::string are fine here, never in the flight headers.

#include <cmath>
#include <cstddef>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "quadftc/sim/closed_loop.hpp"

namespace quadftc::cli {

struct ScenarioFileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Controller fields a scenario file may set (the CLI's options override them).
struct ControllerFields {
  std::optional<std::string> name;
  std::optional<std::string> preset;
  std::optional<bool> altitude;
  std::optional<double> sigma_rho;
  std::optional<double> sigma_kappa;
};

/// A loaded scenario file.
template <typename S>
struct ScenarioFile {
  std::string name;
  std::string description;
  std::string vehicle = "paper-testbed";
  std::string imu = "mpu9250";
  bool use_mag = true;
  sim::Scenario<S> scenario{};  ///< name/description pointers: call named_scenario()
  sim::ModelMismatch<S> mismatch{};
  std::optional<double> drag_per_s;
  std::optional<int> substeps;
  ControllerFields controller;

  /// The scenario with name and description pointing into this object (valid while it lives).
  [[nodiscard]] sim::Scenario<S> named_scenario() const {
    sim::Scenario<S> s = scenario;
    s.name = name.c_str();
    s.description = description.c_str();
    return s;
  }
};

/// The IMU model of a name (mpu9250, uncalibrated, ideal); false when unknown.
template <typename S>
[[nodiscard]] inline bool imu_from_name(const std::string& name, sim::ImuParams<S>& out) {
  if (name == "mpu9250") out = sim::mpu9250_imu<S>();
  else if (name == "uncalibrated") out = sim::mpu9250_uncalibrated_imu<S>();
  else if (name == "ideal") out = sim::ideal_imu<S>();
  else return false;
  return true;
}

namespace detail {

using nlohmann::json;

// Reads one JSON object, checking types and ranges; every message names the field's path.
class Reader {
 public:
  Reader(const json& j, std::string path, const std::string& file) : j_(j), path_(std::move(path)), file_(file) {
    if (!j_.is_object()) fail(path_.empty() ? "the file" : path_, "expected an object");
  }

  /// Rejects any key not in `known` (a typo must not be silently ignored).
  void only(std::initializer_list<const char*> known) const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      bool ok = false;
      for (const char* k : known) ok = ok || it.key() == k;
      if (!ok) {
        std::string list;
        for (const char* k : known) list += std::string(list.empty() ? "" : ", ") + k;
        fail(field(it.key()), "unknown field (known: " + list + ")");
      }
    }
  }
  [[nodiscard]] bool has(const char* key) const { return j_.contains(key) && !j_.at(key).is_null(); }

  [[nodiscard]] double number(const char* key, double lo, double hi) const {
    const json& v = at(key);
    if (!v.is_number()) fail(field(key), "expected a number in [" + str(lo) + ", " + str(hi) + "]");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi)
      fail(field(key), "expected a number in [" + str(lo) + ", " + str(hi) + "], got " + str(x));
    return x;
  }
  [[nodiscard]] double number_or(const char* key, double fallback, double lo, double hi) const {
    return has(key) ? number(key, lo, hi) : fallback;
  }
  [[nodiscard]] int integer(const char* key, int lo, int hi) const {
    const json& v = at(key);
    if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
      fail(field(key), "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return static_cast<int>(v.get<long long>());
  }
  [[nodiscard]] bool boolean(const char* key) const {
    const json& v = at(key);
    if (!v.is_boolean()) fail(field(key), "expected true or false");
    return v.get<bool>();
  }
  [[nodiscard]] std::string text(const char* key) const {
    const json& v = at(key);
    if (!v.is_string()) fail(field(key), "expected a string");
    return v.get<std::string>();
  }
  [[nodiscard]] std::string one_of(const char* key, std::initializer_list<const char*> choices) const {
    std::string s = text(key);
    std::string list;
    for (const char* c : choices) {
      if (s == c) return s;
      list += std::string(list.empty() ? "" : ", ") + c;
    }
    fail(field(key), "expected one of " + list + ", got '" + s + "'");
  }
  [[nodiscard]] Reader object(const char* key) const { return Reader(at(key), field(key), file_); }
  [[nodiscard]] const json& array(const char* key, std::size_t max_size) const {
    const json& v = at(key);
    if (!v.is_array()) fail(field(key), "expected an array");
    if (v.size() > max_size) fail(field(key), "at most " + std::to_string(max_size) + " entries");
    return v;
  }
  /// A 3-vector [x, y, z] with every entry in [lo, hi].
  template <typename S>
  [[nodiscard]] Vec3<S> vec3(const char* key, double lo, double hi) const {
    const json& v = at(key);
    Vec3<S> out;
    if (!v.is_array() || v.size() != 3u) fail(field(key), "expected an array of 3 numbers");
    for (int i = 0; i < 3; ++i) {
      const json& e = v[static_cast<std::size_t>(i)];
      const double x = e.is_number() ? e.get<double>() : std::numeric_limits<double>::quiet_NaN();
      if (!(x >= lo && x <= hi))
        fail(field(key) + "[" + std::to_string(i) + "]", "expected a number in [" + str(lo) + ", " + str(hi) + "]");
      out(i) = static_cast<S>(x);
    }
    return out;
  }
  [[nodiscard]] std::string field(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw ScenarioFileError(file_ + ": " + where + ": " + what);
  }

 private:
  [[nodiscard]] const json& at(const char* key) const {
    if (!j_.contains(key)) fail(field(key), "missing");
    return j_.at(key);
  }
  static std::string str(double x) {
    std::ostringstream s;
    s << x;
    return s.str();
  }
  const json& j_;
  std::string path_;
  const std::string& file_;
};

template <typename S>
sim::RotorFault<S> read_fault(const Reader& r, const std::string& where) {
  const std::string shape = r.one_of("shape", {"step", "ramp", "intermittent", "piecewise"});
  const auto factors = [&](S& alpha, S& beta) {
    if (r.has("speed_factor")) {
      if (r.has("alpha") || r.has("beta")) r.fail(where, "give speed_factor or alpha/beta, not both");
      const S k = static_cast<S>(r.number("speed_factor", 0.0, 1.0));
      alpha = k * k;
      beta = k * k;
    } else {
      alpha = static_cast<S>(r.number("alpha", 0.0, 1.0));
      beta = static_cast<S>(r.number("beta", 0.0, 1.0));
    }
  };
  S alpha = S(1), beta = S(1);
  if (shape == "piecewise") {
    r.only({"rotor", "shape", "knots"});
    const auto& knots = r.array("knots", static_cast<std::size_t>(sim::kMaxFaultKnots));
    if (knots.empty()) r.fail(r.field("knots"), "needs at least one knot");
    sim::FaultKnot<S> k[sim::kMaxFaultKnots];
    for (std::size_t i = 0; i < knots.size(); ++i) {
      const std::string kw = r.field("knots") + "[" + std::to_string(i) + "]";
      if (!knots[i].is_object()) r.fail(kw, "expected an object {t_s, alpha, beta}");
      const json& kj = knots[i];
      const auto get = [&](const char* key, double lo, double hi) {
        if (!kj.contains(key) || !kj.at(key).is_number()) r.fail(kw + "." + key, "missing or not a number");
        const double x = kj.at(key).get<double>();
        if (!(x >= lo && x <= hi)) r.fail(kw + "." + key, "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
        return static_cast<S>(x);
      };
      for (auto it = kj.begin(); it != kj.end(); ++it) {
        if (it.key() != "t_s" && it.key() != "alpha" && it.key() != "beta") {
          r.fail(kw + "." + it.key(), "unknown field (known: t_s, alpha, beta)");
        }
      }
      k[i] = sim::FaultKnot<S>{get("t_s", 0.0, 3600.0), get("alpha", 0.0, 1.0), get("beta", 0.0, 1.0)};
      if (i > 0 && k[i].t_s < k[i - 1].t_s) r.fail(kw + ".t_s", "knots must be sorted by time");
    }
    return sim::piecewise_fault<S>(k, static_cast<int>(knots.size()));
  }
  const S start = static_cast<S>(r.number("start_s", 0.0, 3600.0));
  if (shape == "step") {
    r.only({"rotor", "shape", "start_s", "alpha", "beta", "speed_factor"});
    factors(alpha, beta);
    return sim::step_fault<S>(start, alpha, beta);
  }
  if (shape == "ramp") {
    r.only({"rotor", "shape", "start_s", "ramp_s", "alpha", "beta", "speed_factor"});
    factors(alpha, beta);
    return sim::ramp_fault<S>(start, static_cast<S>(r.number("ramp_s", 0.0, 3600.0)), alpha, beta);
  }
  r.only({"rotor", "shape", "start_s", "on_s", "off_s", "alpha", "beta", "speed_factor"});
  factors(alpha, beta);
  return sim::intermittent_fault<S>(start, static_cast<S>(r.number("on_s", 1e-3, 3600.0)),
                                    static_cast<S>(r.number("off_s", 1e-3, 3600.0)), alpha, beta);
}

}  // namespace detail

/// Parses a scenario from JSON text; `file` names it in error messages.
template <typename S>
[[nodiscard]] inline ScenarioFile<S> parse_scenario(const std::string& text, const std::string& file) {
  using detail::json;
  using detail::Reader;
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw ScenarioFileError(file + ": not valid JSON: " + e.what());
  }
  ScenarioFile<S> out;
  const Reader r(j, "", file);
  r.only({"name", "description", "duration_s", "fault_time_s", "vehicle", "controller", "plant", "mismatch", "imu",
          "initial", "faults", "setpoint"});
  out.name = r.text("name");
  if (out.name.empty()) r.fail("name", "must not be empty");
  out.description = r.has("description") ? r.text("description") : std::string();
  out.scenario.duration_s = static_cast<S>(r.number("duration_s", 1e-3, 3600.0));
  if (r.has("vehicle")) out.vehicle = r.one_of("vehicle", {"paper-testbed", "rflysim-x450"});
  if (r.has("controller")) {
    const Reader c = r.object("controller");
    c.only({"name", "preset", "altitude", "sigma_rho", "sigma_kappa"});
    if (c.has("name")) out.controller.name = c.text("name");
    if (c.has("preset")) out.controller.preset = c.one_of("preset", {"paper", "tuned"});
    if (c.has("altitude")) out.controller.altitude = c.boolean("altitude");
    if (c.has("sigma_rho")) out.controller.sigma_rho = c.number("sigma_rho", 0.0, 1e6);
    if (c.has("sigma_kappa")) out.controller.sigma_kappa = c.number("sigma_kappa", 0.0, 1e6);
  }
  if (r.has("plant")) {
    const Reader p = r.object("plant");
    p.only({"drag_per_s", "substeps"});
    if (p.has("drag_per_s")) out.drag_per_s = p.number("drag_per_s", 0.0, 10.0);
    if (p.has("substeps")) out.substeps = p.integer("substeps", 1, 1000);
  }
  if (r.has("mismatch")) {
    const Reader m = r.object("mismatch");
    m.only({"mass_scale", "inertia_scale", "cg_offset_m", "motor_time_constant_up_s", "motor_time_constant_down_s",
            "imu_noise_scale"});
    auto& mm = out.mismatch;
    mm.mass_scale = static_cast<S>(m.number_or("mass_scale", 1.0, 0.5, 2.0));
    if (m.has("inertia_scale")) mm.inertia_scale = m.vec3<S>("inertia_scale", 0.5, 2.0);
    if (m.has("cg_offset_m")) mm.cg_offset_m = m.vec3<S>("cg_offset_m", -0.05, 0.05);
    mm.motor_time_constant_up_s = static_cast<S>(m.number_or("motor_time_constant_up_s", 0.0, 1e-3, 0.5));
    mm.motor_time_constant_down_s = static_cast<S>(m.number_or("motor_time_constant_down_s", 0.0, 1e-3, 0.5));
    mm.imu_noise_scale = static_cast<S>(m.number_or("imu_noise_scale", 1.0, 0.0, 100.0));
  }
  if (r.has("imu")) {
    const Reader i = r.object("imu");
    i.only({"model", "magnetometer"});
    if (i.has("model")) out.imu = i.one_of("model", {"mpu9250", "uncalibrated", "ideal"});
    if (i.has("magnetometer")) out.use_mag = i.boolean("magnetometer");
  }
  if (r.has("initial")) {
    const Reader i = r.object("initial");
    i.only({"roll_deg", "pitch_deg", "yaw_deg"});
    const S d2r = Constants<S>::deg_to_rad();
    out.scenario.initial_roll_rad = static_cast<S>(i.number_or("roll_deg", 0.0, -180.0, 180.0)) * d2r;
    out.scenario.initial_pitch_rad = static_cast<S>(i.number_or("pitch_deg", 0.0, -90.0, 90.0)) * d2r;
    out.scenario.initial_yaw_rad = static_cast<S>(i.number_or("yaw_deg", 0.0, -180.0, 180.0)) * d2r;
  }
  if (r.has("faults")) {
    const json& faults = r.array("faults", 4u);
    bool seen[4] = {false, false, false, false};
    for (std::size_t k = 0; k < faults.size(); ++k) {
      const std::string where = "faults[" + std::to_string(k) + "]";
      const Reader f(faults[k], where, file);
      const int rotor = f.integer("rotor", 1, 4);
      if (seen[rotor - 1]) f.fail(f.field("rotor"), "rotor " + std::to_string(rotor) + " listed twice");
      seen[rotor - 1] = true;
      out.scenario.faults.rotor[static_cast<std::size_t>(rotor - 1)] = detail::read_fault<S>(f, where);
    }
  }
  out.scenario.fault_time_s = r.has("fault_time_s") ? static_cast<S>(r.number("fault_time_s", 0.0, 3600.0))
                                                    : out.scenario.faults.first_fault_time();
  if (r.has("setpoint")) {
    const json& sp = r.array("setpoint", static_cast<std::size_t>(sim::kMaxSetpointKnots));
    const S d2r = Constants<S>::deg_to_rad();
    for (std::size_t k = 0; k < sp.size(); ++k) {
      const Reader p(sp[k], "setpoint[" + std::to_string(k) + "]", file);
      p.only({"t_s", "roll_deg", "pitch_deg", "yaw_deg", "position_z_m"});
      sim::SetpointKnot<S> knot{};
      knot.t_s = static_cast<S>(p.number("t_s", 0.0, 3600.0));
      knot.roll_rad = static_cast<S>(p.number_or("roll_deg", 0.0, -60.0, 60.0)) * d2r;
      knot.pitch_rad = static_cast<S>(p.number_or("pitch_deg", 0.0, -60.0, 60.0)) * d2r;
      knot.yaw_rad = static_cast<S>(p.number_or("yaw_deg", 0.0, -180.0, 180.0)) * d2r;
      knot.position_z_m = static_cast<S>(p.number_or("position_z_m", 0.0, -1000.0, 1000.0));
      if (k > 0 && knot.t_s < out.scenario.setpoint.knots[k - 1].t_s) p.fail(p.field("t_s"), "knots must be sorted by time");
      out.scenario.setpoint.knots[k] = knot;
    }
    out.scenario.setpoint.knot_count = static_cast<int>(sp.size());
  }
  return out;
}

/// Reads and parses a scenario file.
template <typename S>
[[nodiscard]] inline ScenarioFile<S> load_scenario_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ScenarioFileError(path + ": cannot open");
  std::stringstream buf;
  buf << in.rdbuf();
  return parse_scenario<S>(buf.str(), path);
}

}  // namespace quadftc::cli
