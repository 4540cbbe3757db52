// quadftc-identify: rho, kappa and the eq. (35) PWM map from an RCbenchmark / Tyto
// thrust-stand log (Section 5.2 of Satoh & Tabata 2026). See docs/identification.md.
//
// Exit codes: 0 success, 1 the log could not be used (message names line and column),
// 2 bad command line.

#include <cstdio>
#include <cstdlib>
#include <string>

#include "quadftc/tools/identification.hpp"

namespace {

namespace id = quadftc::identification;

void usage(std::FILE* out) {
  std::fputs(
      "usage: quadftc-identify LOG.csv [--pole-pairs N] [--speed-column electrical|optical]\n"
      "                        [--units rpm|rad/s] [--confidence C] [--emit-header]\n"
      "                        [--timer-clock-hz HZ]\n"
      "  --pole-pairs N      motor pole pairs; electrical rpm / N = shaft rpm (required for\n"
      "                      electrical speed: the log does not record it)\n"
      "  --speed-column      default: optical if every row has a positive optical speed,\n"
      "                      else electrical\n"
      "  --units             unit of Omega in rho, kappa and the PWM line (default rpm)\n"
      "  --confidence C      level of the reported intervals (default 0.95)\n"
      "  --emit-header       print a constexpr preset header (report as comments) instead\n"
      "  --timer-clock-hz HZ PWM timer clock written into the preset (default 108e6)\n",
      out);
}

bool parse_positive_double(const char* text, double& value) {
  char* end = nullptr;
  value = std::strtod(text, &end);
  return end != text && *end == '\0' && value > 0.0 && value < 1e300;
}

}  // namespace

int main(int argc, char** argv) {
  std::string log_path;
  id::IdentifyOptions opt;
  bool emit_header = false;
  double timer_clock_hz = 108e6;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "-h" || arg == "--help") {
      usage(stdout);
      return 0;
    }
    if (arg == "--emit-header") {
      emit_header = true;
    } else if (arg == "--pole-pairs" && has_value) {
      char* end = nullptr;
      const long v = std::strtol(argv[++i], &end, 10);
      if (*end != '\0' || v < 1 || v > 1000) {
        std::fprintf(stderr, "quadftc-identify: --pole-pairs needs a whole number >= 1, got '%s'\n", argv[i]);
        return 2;
      }
      opt.pole_pairs = static_cast<int>(v);
    } else if (arg == "--speed-column" && has_value) {
      const std::string v = argv[++i];
      if (v == "electrical") {
        opt.source = id::SpeedSource::electrical;
      } else if (v == "optical") {
        opt.source = id::SpeedSource::optical;
      } else {
        std::fprintf(stderr, "quadftc-identify: --speed-column is electrical or optical, got '%s'\n", v.c_str());
        return 2;
      }
    } else if (arg == "--units" && has_value) {
      const std::string v = argv[++i];
      if (v == "rpm") {
        opt.unit = id::SpeedUnit::rpm;
      } else if (v == "rad/s") {
        opt.unit = id::SpeedUnit::rad_per_s;
      } else {
        std::fprintf(stderr, "quadftc-identify: --units is rpm or rad/s, got '%s'\n", v.c_str());
        return 2;
      }
    } else if (arg == "--confidence" && has_value) {
      if (!parse_positive_double(argv[++i], opt.confidence) || opt.confidence >= 1.0) {
        std::fprintf(stderr, "quadftc-identify: --confidence lies in (0, 1), got '%s'\n", argv[i]);
        return 2;
      }
    } else if (arg == "--timer-clock-hz" && has_value) {
      if (!parse_positive_double(argv[++i], timer_clock_hz)) {
        std::fprintf(stderr, "quadftc-identify: --timer-clock-hz needs a positive number, got '%s'\n", argv[i]);
        return 2;
      }
    } else if (!arg.empty() && arg[0] != '-' && log_path.empty()) {
      log_path = arg;
    } else {
      std::fprintf(stderr, "quadftc-identify: unexpected argument '%s'\n", arg.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (log_path.empty()) {
    usage(stderr);
    return 2;
  }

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
  if (emit_header) {
    std::fputs(id::format_preset_header(result, log_path, timer_clock_hz).c_str(), stdout);
  } else {
    std::fputs(id::format_report(result).c_str(), stdout);
  }
  return 0;
}
