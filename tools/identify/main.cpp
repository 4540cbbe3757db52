// quadftc-identify: rho, kappa and the eq. (35) PWM map from an RCbenchmark / Tyto
// thrust-stand log (Section 5.2 of Satoh & Tabata 2026). See docs/identification.md.
//
// Arguments are parsed by CLI11 (typed options, ranges, generated --help); --json writes the
// fit results with nlohmann-json. The fits themselves are quadftc::identification's.
//
// Exit codes: 0 success, 1 the log could not be used (message names line and column) or the
// JSON file could not be written, 2 bad command line.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <limits>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "guarded_main.hpp"
#include "quadftc/tools/identification.hpp"

namespace {

namespace id = quadftc::identification;
using json = nlohmann::ordered_json;  // keys in the order written

/// A CLI11 check: the value parses as a finite double strictly between lo and hi.
CLI::Validator open_interval(double lo, double hi, const std::string& description) {
  return CLI::Validator(
      [lo, hi, description](const std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0' || !std::isfinite(v) || !(v > lo && v < hi)) {
          return "needs " + description + ", got '" + text + "'";
        }
        return std::string();
      },
      description);
}

/// A fit through the origin (rho or kappa) with the unit of its slope.
json proportional_json(const id::ProportionalFit<double>& f, const std::string& unit) {
  return json{{"value", f.slope},
              {"unit", unit},
              {"std_error", f.slope_std_error},
              {"ci_half_width", f.slope_ci_half_width},
              {"r_squared", f.r_squared},
              {"rms_residual", f.rms_residual},
              {"max_abs_residual", f.max_abs_residual},
              {"points", f.points},
              {"dof", f.dof}};
}

/// A straight line y = slope x + intercept with the units of both coefficients.
json line_json(const id::LineFit<double>& f, const std::string& slope_unit, const std::string& intercept_unit) {
  return json{{"slope", f.slope},
              {"slope_unit", slope_unit},
              {"intercept", f.intercept},
              {"intercept_unit", intercept_unit},
              {"slope_std_error", f.slope_std_error},
              {"intercept_std_error", f.intercept_std_error},
              {"covariance", f.covariance},
              {"slope_ci_half_width", f.slope_ci_half_width},
              {"intercept_ci_half_width", f.intercept_ci_half_width},
              {"r_squared", f.r_squared},
              {"rms_residual", f.rms_residual},
              {"max_abs_residual", f.max_abs_residual},
              {"points", f.points},
              {"dof", f.dof}};
}

/// Every number the text report prints, with units, as one JSON document.
json identification_json(const id::Identification& r, const std::string& log_path) {
  const std::string u = id::unit_name(r.unit);
  const std::string u2 = id::squared_unit_name(r.unit);
  return json{
      {"log", log_path},
      {"speed",
       {{"column", r.speed_column},
        {"source", r.source == id::SpeedSource::electrical ? "electrical" : "optical"},
        {"pole_pairs", r.pole_pairs},
        {"unit", u},
        {"min", r.speed_min},
        {"max", r.speed_max}}},
      {"pulse_us", {{"min", r.pulse_min_us}, {"max", r.pulse_max_us}}},
      {"points", r.points},
      {"confidence", r.thrust.confidence},
      {"thrust_coeff", proportional_json(r.thrust, "N/" + u2)},
      {"torque_coeff", proportional_json(r.torque, "N m/" + u2)},
      {"speed_from_pulse", line_json(r.speed_from_pulse, u + "/us", u)},
      {"pulse_from_speed", line_json(r.pulse_from_speed, "us/" + u, "us")},
  };
}

/// The tool; main() only adds the last-resort handler (out of memory, a failing stream).
int run(int argc, char** argv) {
  CLI::App app{
      "quadftc-identify: rho, kappa and the eq. (35) PWM map from an RCbenchmark / Tyto\n"
      "thrust-stand log (Section 5.2 of Satoh & Tabata 2026; docs/identification.md).",
      "quadftc-identify"};
  std::string log_path;
  id::IdentifyOptions opt;
  std::string speed_column;
  std::string units = "rpm";
  bool emit_header = false;
  double timer_clock_hz = 108e6;
  std::string json_path;

  app.add_option("LOG", log_path, "RCbenchmark / Tyto step-test CSV")->required();
  app.add_option("--pole-pairs", opt.pole_pairs,
                 "motor pole pairs; electrical rpm / N = shaft rpm (required for electrical speed:\n"
                 "the log does not record it)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--speed-column", speed_column,
                 "default: optical if every row has a positive optical speed, else electrical")
      ->check(CLI::IsMember({"electrical", "optical"}));
  app.add_option("--units", units, "unit of Omega in rho, kappa and the PWM line")
      ->check(CLI::IsMember({"rpm", "rad/s"}))
      ->capture_default_str();
  app.add_option("--confidence", opt.confidence, "level of the reported intervals")
      ->check(open_interval(0.0, 1.0, "a number in (0, 1)"))
      ->capture_default_str();
  auto* header_flag =
      app.add_flag("--emit-header", emit_header, "print a constexpr preset header (report as comments) instead");
  app.add_option("--timer-clock-hz", timer_clock_hz, "PWM timer clock written into the preset")
      ->check(open_interval(0.0, std::numeric_limits<double>::max(), "a positive finite number"))
      ->capture_default_str();
  app.add_option("--json", json_path, "also write the fit results as JSON to FILE ('-': stdout, instead of the report)")
      ->type_name("FILE");

  try {
    app.parse(argc, argv);
    if (json_path == "-" && header_flag->count() > 0) {
      throw CLI::ValidationError("--json -", "cannot share stdout with --emit-header; give --json a file");
    }
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (speed_column == "electrical") opt.source = id::SpeedSource::electrical;
  if (speed_column == "optical") opt.source = id::SpeedSource::optical;
  opt.unit = units == "rad/s" ? id::SpeedUnit::rad_per_s : id::SpeedUnit::rpm;

  const id::LogReadResult read = id::read_rcbenchmark_csv_file(log_path);
  if (!read.ok) {
    std::fprintf(stderr, "quadftc-identify: %s: %s\n", log_path.c_str(), id::describe(read.error).c_str());
    return 1;
  }
  const id::Identification result = id::identify(read.log, opt);
  if (!result.ok) {
    std::fprintf(stderr, "quadftc-identify: %s: %s\n", log_path.c_str(), id::describe(result.error).c_str());
    return 1;
  }
  if (!json_path.empty()) {
    const std::string text = identification_json(result, log_path).dump(2) + "\n";
    if (json_path == "-") {
      std::fputs(text.c_str(), stdout);
      return 0;
    }
    std::ofstream out(json_path, std::ios::binary);
    out << text;
    if (!out.flush()) {
      std::fprintf(stderr, "quadftc-identify: cannot write '%s'\n", json_path.c_str());
      return 1;
    }
  }
  if (emit_header) {
    std::fputs(id::format_preset_header(result, log_path, timer_clock_hz).c_str(), stdout);
  } else {
    std::fputs(id::format_report(result).c_str(), stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return quadftc::cli::guarded_main("quadftc-identify", [&] { return run(argc, argv); });
}
