#pragma once
/// @file identification.hpp
/// @brief Thrust-stand identification of rho, kappa and the PWM map (Section 5.2 of the paper).
///
/// DESKTOP ONLY. The log reader and the report use std::string, std::vector and iostreams,
/// so this header is deliberately not part of the umbrella quadftc.hpp (which the
/// Cortex-M7 firmware compiles). The fits themselves (fit_through_origin, fit_line,
/// invert_line, student_t_*) take pointer + count, never allocate and are templated on
/// the scalar.
///
/// Conventions:
/// - thrust = rho * Omega^2 [N], torque = kappa * Omega^2 [N m] (eq. (11)), fitted by least
///   squares through the origin; Omega in rpm or rad/s as chosen, so rho is in N/rpm^2 or
///   N/(rad/s)^2 and kappa in N m/rpm^2 or N m/(rad/s)^2.
/// - The speed line Omega = a * P_w + b is fitted with the pulse width P_w [us] (the set
///   variable) as regressor; its inverse P_w = a' * Omega + b' (eq. (35)) is the algebraic
///   inverse a' = 1/a, b' = -b/a, with first-order (delta-method) standard errors.
/// - Confidence intervals: half width = t_{(1+c)/2}(dof) * standard error, Student t from
///   the exact finite series for integer dof (Abramowitz & Stegun 26.7.3, 26.7.4), inverted
///   by bisection. dof = n - 1 through the origin, n - 2 for the line.
/// - R^2 = 1 - SSE / SST with SST about the mean of y, also through the origin (stricter
///   than the uncentred 1 - SSE / sum y^2 that spreadsheets report for a zero intercept).
/// - RCbenchmark / Tyto logs: thrust and torque signs follow the stand's mounting, so
///   their magnitudes are used; electrical rpm is divided by the motor's pole-pair count.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "quadftc/types.hpp"

namespace quadftc::identification {

// ---------------------------------------------------------------------------------------
// Student t distribution

/// P(|T| < t) for Student's t with dof degrees of freedom (t >= 0), exact for integer dof.
/// @note Abramowitz & Stegun, Handbook of Mathematical Functions, 26.7.3 (odd) and 26.7.4 (even).
template <typename Scalar>
[[nodiscard]] inline Scalar student_t_central_probability(Scalar t, std::size_t dof) noexcept {
  if (dof == 0 || !(t > Scalar(0))) return Scalar(0);
  if (std::isinf(t)) return Scalar(1);
  const Scalar theta = std::atan(t / std::sqrt(static_cast<Scalar>(dof)));
  const Scalar c = std::cos(theta);
  const Scalar s = std::sin(theta);
  const Scalar c2 = c * c;
  if (dof % 2u == 1u) {
    // A = 2/pi (theta + sin(theta) (cos + 2/3 cos^3 + ... + (2.4...(dof-3))/(1.3...(dof-2)) cos^(dof-2)))
    Scalar sum = Scalar(0);
    if (dof > 1u) {
      Scalar term = c;
      sum = c;
      for (std::size_t k = 1; 2u * k + 1u <= dof - 2u; ++k) {
        term *= c2 * static_cast<Scalar>(2u * k) / static_cast<Scalar>(2u * k + 1u);
        sum += term;
      }
    }
    return Scalar(2) / Constants<Scalar>::pi() * (theta + s * sum);
  }
  // A = sin(theta) (1 + 1/2 cos^2 + (1.3)/(2.4) cos^4 + ... + (1.3...(dof-3))/(2.4...(dof-2)) cos^(dof-2))
  Scalar term = Scalar(1);
  Scalar sum = Scalar(1);
  for (std::size_t k = 1; 2u * k <= dof - 2u; ++k) {
    term *= c2 * static_cast<Scalar>(2u * k - 1u) / static_cast<Scalar>(2u * k);
    sum += term;
  }
  return s * sum;
}

/// Cumulative distribution P(T <= t).
template <typename Scalar>
[[nodiscard]] inline Scalar student_t_cdf(Scalar t, std::size_t dof) noexcept {
  const Scalar a = student_t_central_probability(std::abs(t), dof);
  return t >= Scalar(0) ? Scalar(0.5) + Scalar(0.5) * a : Scalar(0.5) - Scalar(0.5) * a;
}

/// Quantile t_p(dof): P(T <= t_p) = p. p <= 0 or p >= 1 gives -inf or +inf; dof = 0 gives
/// +inf for p > 0.5 (an unbounded interval), NaN p gives 0.
template <typename Scalar>
[[nodiscard]] inline Scalar student_t_quantile(Scalar p, std::size_t dof) noexcept {
  const Scalar inf = std::numeric_limits<Scalar>::infinity();
  if (std::isnan(p)) return Scalar(0);
  if (p <= Scalar(0)) return -inf;
  if (p >= Scalar(1)) return inf;
  if (p < Scalar(0.5)) return -student_t_quantile(Scalar(1) - p, dof);
  if (p == Scalar(0.5)) return Scalar(0);
  if (dof == 0) return inf;
  const Scalar target = Scalar(2) * p - Scalar(1);  // central probability
  Scalar lo = Scalar(0);
  Scalar hi = Scalar(1);
  while (student_t_central_probability(hi, dof) < target) {
    lo = hi;
    hi *= Scalar(2);
    if (hi > Scalar(1e15)) return inf;  // p rounds to 1 in this precision
  }
  for (int i = 0; i < 200 && hi - lo > Constants<Scalar>::epsilon() * hi; ++i) {
    const Scalar mid = Scalar(0.5) * (lo + hi);
    if (student_t_central_probability(mid, dof) < target) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return Scalar(0.5) * (lo + hi);
}

// ---------------------------------------------------------------------------------------
// Least-squares fits (allocation-free)

enum class FitStatus : std::uint8_t {
  ok,
  too_few_points,  ///< fewer than 2 (through the origin) or 3 (line) points
  degenerate,      ///< all x zero (through the origin) or all x equal (line)
  non_finite,      ///< a NaN or infinity in the data
};

/// y = slope * x, fitted through the origin.
template <typename Scalar>
struct ProportionalFit {
  Scalar slope = Scalar(0);
  Scalar slope_std_error = Scalar(0);
  Scalar slope_ci_half_width = Scalar(0);  ///< at `confidence`
  Scalar confidence = Scalar(0);
  Scalar r_squared = Scalar(0);  ///< centred: 1 - SSE / sum (y - mean y)^2
  Scalar rms_residual = Scalar(0);
  Scalar max_abs_residual = Scalar(0);
  std::size_t points = 0;
  std::size_t dof = 0;
  FitStatus status = FitStatus::too_few_points;
};

/// y = slope * x + intercept.
template <typename Scalar>
struct LineFit {
  Scalar slope = Scalar(0);
  Scalar intercept = Scalar(0);
  Scalar slope_std_error = Scalar(0);
  Scalar intercept_std_error = Scalar(0);
  Scalar covariance = Scalar(0);  ///< cov(slope, intercept)
  Scalar slope_ci_half_width = Scalar(0);
  Scalar intercept_ci_half_width = Scalar(0);
  Scalar confidence = Scalar(0);
  Scalar r_squared = Scalar(0);
  Scalar rms_residual = Scalar(0);  ///< in units of y
  Scalar max_abs_residual = Scalar(0);
  std::size_t points = 0;
  std::size_t dof = 0;
  FitStatus status = FitStatus::too_few_points;
};

namespace detail {
template <typename Scalar>
[[nodiscard]] inline bool all_finite_data(const Scalar* x, const Scalar* y, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) return false;
  }
  return true;
}
template <typename Scalar>
[[nodiscard]] inline Scalar mean(const Scalar* v, std::size_t n) noexcept {
  Scalar s = Scalar(0);
  for (std::size_t i = 0; i < n; ++i) s += v[i];
  return s / static_cast<Scalar>(n);
}
}  // namespace detail

/// Least squares through the origin: slope = sum(x y) / sum(x^2),
/// se^2 = SSE / (n - 1) / sum(x^2).
/// @note Section 5.2 of the paper: rho and kappa are the slopes of thrust and torque
///       against Omega^2 (Figures 8 and 9).
template <typename Scalar>
[[nodiscard]] inline ProportionalFit<Scalar> fit_through_origin(const Scalar* x, const Scalar* y, std::size_t n,
                                                                Scalar confidence = Scalar(0.95)) noexcept {
  ProportionalFit<Scalar> f;
  f.points = n;
  f.confidence = confidence;
  if (n < 2) return f;
  if (!detail::all_finite_data(x, y, n)) {
    f.status = FitStatus::non_finite;
    return f;
  }
  Scalar sxx = Scalar(0), sxy = Scalar(0);
  for (std::size_t i = 0; i < n; ++i) {
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  if (!(sxx > Scalar(0))) {
    f.status = FitStatus::degenerate;
    return f;
  }
  f.slope = sxy / sxx;
  const Scalar y_mean = detail::mean(y, n);
  Scalar sse = Scalar(0), sst = Scalar(0);
  for (std::size_t i = 0; i < n; ++i) {
    const Scalar e = y[i] - f.slope * x[i];
    sse += e * e;
    sst += (y[i] - y_mean) * (y[i] - y_mean);
    f.max_abs_residual = std::max(f.max_abs_residual, std::abs(e));
  }
  f.dof = n - 1;
  f.rms_residual = std::sqrt(sse / static_cast<Scalar>(n));
  f.r_squared = sst > Scalar(0) ? Scalar(1) - sse / sst : (sse > Scalar(0) ? Scalar(0) : Scalar(1));
  f.slope_std_error = std::sqrt(sse / static_cast<Scalar>(f.dof) / sxx);
  f.slope_ci_half_width =
      student_t_quantile(Scalar(0.5) + Scalar(0.5) * confidence, f.dof) * f.slope_std_error;
  f.status = FitStatus::ok;
  return f;
}

/// Ordinary least squares line: slope = Sxy / Sxx, intercept = mean y - slope mean x,
/// var(slope) = s^2 / Sxx, var(intercept) = s^2 (1/n + mean x^2 / Sxx),
/// cov = -mean x s^2 / Sxx, s^2 = SSE / (n - 2).
/// @note Section 5.2 of the paper, Figure 7 (rotor speed against pulse width).
template <typename Scalar>
[[nodiscard]] inline LineFit<Scalar> fit_line(const Scalar* x, const Scalar* y, std::size_t n,
                                              Scalar confidence = Scalar(0.95)) noexcept {
  LineFit<Scalar> f;
  f.points = n;
  f.confidence = confidence;
  if (n < 3) return f;
  if (!detail::all_finite_data(x, y, n)) {
    f.status = FitStatus::non_finite;
    return f;
  }
  const Scalar x_mean = detail::mean(x, n), y_mean = detail::mean(y, n);
  Scalar sxx = Scalar(0), sxy = Scalar(0), syy = Scalar(0);
  for (std::size_t i = 0; i < n; ++i) {
    const Scalar dx = x[i] - x_mean, dy = y[i] - y_mean;
    sxx += dx * dx;
    sxy += dx * dy;
    syy += dy * dy;
  }
  if (!(sxx > Scalar(0))) {
    f.status = FitStatus::degenerate;
    return f;
  }
  f.slope = sxy / sxx;
  f.intercept = y_mean - f.slope * x_mean;
  Scalar sse = Scalar(0);
  for (std::size_t i = 0; i < n; ++i) {
    const Scalar e = y[i] - (f.slope * x[i] + f.intercept);
    sse += e * e;
    f.max_abs_residual = std::max(f.max_abs_residual, std::abs(e));
  }
  f.dof = n - 2;
  const Scalar s2 = sse / static_cast<Scalar>(f.dof);
  f.rms_residual = std::sqrt(sse / static_cast<Scalar>(n));
  f.r_squared = syy > Scalar(0) ? Scalar(1) - sse / syy : (sse > Scalar(0) ? Scalar(0) : Scalar(1));
  f.slope_std_error = std::sqrt(s2 / sxx);
  f.intercept_std_error = std::sqrt(s2 * (Scalar(1) / static_cast<Scalar>(n) + x_mean * x_mean / sxx));
  f.covariance = -x_mean * s2 / sxx;
  const Scalar t = student_t_quantile(Scalar(0.5) + Scalar(0.5) * confidence, f.dof);
  f.slope_ci_half_width = t * f.slope_std_error;
  f.intercept_ci_half_width = t * f.intercept_std_error;
  f.status = FitStatus::ok;
  return f;
}

/// The inverse line x = (1/a) y - b/a of y = a x + b, with first-order (delta-method)
/// standard errors: var(a') = var(a)/a^4, var(b') = (b/a^2)^2 var(a) + var(b)/a^2
/// - 2 b/a^3 cov(a, b). Residuals and rms are in units of x (y residual / |a|).
/// @note Eq. (35) of the paper is this inverse: P_w = a' Omega + b'.
template <typename Scalar>
[[nodiscard]] inline LineFit<Scalar> invert_line(const LineFit<Scalar>& f) noexcept {
  LineFit<Scalar> g;
  g.points = f.points;
  g.dof = f.dof;
  g.confidence = f.confidence;
  g.status = f.status;
  if (f.status != FitStatus::ok) return g;
  if (!(f.slope != Scalar(0))) {
    g.status = FitStatus::degenerate;
    return g;
  }
  const Scalar a = f.slope, b = f.intercept;
  const Scalar va = f.slope_std_error * f.slope_std_error;
  const Scalar vb = f.intercept_std_error * f.intercept_std_error;
  const Scalar a2 = a * a;
  g.slope = Scalar(1) / a;
  g.intercept = -b / a;
  g.slope_std_error = f.slope_std_error / a2;
  g.intercept_std_error =
      std::sqrt(std::max(Scalar(0), b * b / (a2 * a2) * va + vb / a2 - Scalar(2) * b / (a2 * a) * f.covariance));
  g.covariance = -b * va / (a2 * a2) + f.covariance / (a2 * a);
  const Scalar t = student_t_quantile(Scalar(0.5) + Scalar(0.5) * f.confidence, f.dof);
  g.slope_ci_half_width = t * g.slope_std_error;
  g.intercept_ci_half_width = t * g.intercept_std_error;
  g.r_squared = f.r_squared;
  g.rms_residual = f.rms_residual / std::abs(a);
  g.max_abs_residual = f.max_abs_residual / std::abs(a);
  return g;
}

/// Residuals y_i - slope x_i into out[0..n).
template <typename Scalar>
inline void residuals(const ProportionalFit<Scalar>& f, const Scalar* x, const Scalar* y, std::size_t n,
                      Scalar* out) noexcept {
  for (std::size_t i = 0; i < n; ++i) out[i] = y[i] - f.slope * x[i];
}
/// Residuals y_i - (slope x_i + intercept) into out[0..n).
template <typename Scalar>
inline void residuals(const LineFit<Scalar>& f, const Scalar* x, const Scalar* y, std::size_t n,
                      Scalar* out) noexcept {
  for (std::size_t i = 0; i < n; ++i) out[i] = y[i] - (f.slope * x[i] + f.intercept);
}

// ---------------------------------------------------------------------------------------
// RCbenchmark / Tyto Robotics thrust-stand logs (desktop: std::string, std::vector)

/// Where and why a log could not be used. line is 1-based (1 = header), 0 when the problem
/// is not tied to one line (e.g. a missing option); column is the header name or "".
struct LogError {
  std::size_t line = 0;
  std::string column;
  std::string message;
};

/// "line 7, column 'Thrust (gf)': non-numeric cell 'abc'".
[[nodiscard]] inline std::string describe(const LogError& e) {
  std::string s;
  if (e.line > 0) s += "line " + std::to_string(e.line);
  if (!e.column.empty()) s += (s.empty() ? "column '" : ", column '") + e.column + "'";
  if (!s.empty()) s += ": ";
  return s + e.message;
}

/// The columns of a log the identification needs, in SI units (thrust [N], torque [N m]),
/// pulse width [us] and speed [rpm] as logged. Speeds are NaN where a cell was unusable.
struct ThrustStandLog {
  std::string esc_column, thrust_column, torque_column, electrical_column, optical_column;  // "" if absent
  std::string thrust_unit;         ///< as in the header: gf, kgf, N or lbf
  std::vector<std::size_t> line;   ///< file line of each data row
  std::vector<double> pulse_us;
  std::vector<double> thrust_n;
  std::vector<double> torque_nm;
  std::vector<double> electrical_rpm;
  std::vector<double> optical_rpm;
  LogError electrical_bad, optical_bad;  ///< first unusable speed cell (line 0: none)
};

struct LogReadResult {
  bool ok = false;
  ThrustStandLog log;
  LogError error;
};

namespace detail {

/// Split one CSV line; double quotes group commas and "" is a literal quote.
inline std::vector<std::string> split_csv_line(const std::string& text) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char ch = text[i];
    if (quoted) {
      if (ch == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        cells.back() += '"';
        ++i;
      } else if (ch == '"') {
        quoted = false;
      } else {
        cells.back() += ch;
      }
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      cells.emplace_back();
    } else {
      cells.back() += ch;
    }
  }
  return cells;
}

inline std::string trim(const std::string& s) {
  const char* ws = " \t\r\n";
  const std::size_t a = s.find_first_not_of(ws);
  if (a == std::string::npos) return "";
  const std::size_t b = s.find_last_not_of(ws);
  return s.substr(a, b - a + 1);
}

inline std::string lower_ascii(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

/// "Thrust (gf)" -> base "thrust", unit "gf". Internal whitespace is collapsed.
inline void split_header(const std::string& header, std::string& base, std::string& unit) {
  const std::string h = trim(header);
  const std::size_t open = h.rfind('(');
  const std::size_t close = h.rfind(')');
  std::string b = h;
  unit.clear();
  if (open != std::string::npos && close != std::string::npos && close > open) {
    unit = trim(h.substr(open + 1, close - open - 1));
    b = h.substr(0, open);
  }
  base.clear();
  bool space = false;
  for (char c : lower_ascii(trim(b))) {
    if (c == ' ' || c == '\t') {
      space = true;
      continue;
    }
    if (space && !base.empty()) base += ' ';
    space = false;
    base += c;
  }
}

/// Whole-cell decimal number (surrounding blanks allowed). Empty -> false.
inline bool parse_number(const std::string& cell, double& value) {
  const std::string t = trim(cell);
  if (t.empty()) return false;
  char* end = nullptr;
  value = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size() && std::isfinite(value);
}

// UTF-8 spellings of the micro sign (U+00B5, U+03BC) and the middle dot (U+00B7).
inline bool is_microseconds(const std::string& unit) {
  return unit == "\xC2\xB5s" || unit == "\xCE\xBCs" || unit == "us";
}
inline bool is_newton_metre(const std::string& unit) {
  return unit == "N\xC2\xB7m" || unit == "N.m" || unit == "Nm" || unit == "N m" || unit == "N*m";
}
/// Newtons per unit of the thrust column, 0 when the unit is unknown.
inline double thrust_unit_to_newton(const std::string& unit) {
  const double g0 = 9.80665;  // standard gravity [m/s^2], the definition of gram- and kilogram-force
  if (unit == "gf" || unit == "g") return g0 * 1e-3;
  if (unit == "kgf" || unit == "kg") return g0;
  if (unit == "N") return 1.0;
  if (unit == "lbf") return 4.4482216152605;  // 1 lbf = 0.45359237 kg * g0
  return 0.0;
}
inline bool is_rpm(const std::string& unit) { return lower_ascii(unit) == "rpm"; }

}  // namespace detail

/// Read an RCbenchmark / Tyto step-test CSV. Columns are matched by name (case-insensitive,
/// units in parentheses): "ESC signal (µs)", "Thrust (gf|kgf|N|lbf)", "Torque (N·m)",
/// "Motor Electrical Speed (RPM)" and/or "Motor Optical Speed (RPM)". Copes with a UTF-8
/// byte-order mark, CRLF, the trailing comma, empty and extra columns, quoted cells and
/// blank lines. Errors name the line and column.
[[nodiscard]] inline LogReadResult read_rcbenchmark_csv(std::istream& in) {
  LogReadResult r;
  std::string text;
  std::size_t line_no = 0;
  // Header: first non-blank line.
  std::vector<std::string> header;
  while (std::getline(in, text)) {
    ++line_no;
    if (line_no == 1 && text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
    if (!detail::trim(text).empty()) {
      header = detail::split_csv_line(text);
      break;
    }
  }
  if (header.empty()) {
    r.error = {line_no, "", "empty file: no header line"};
    return r;
  }
  const std::size_t header_line = line_no;
  constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
  std::size_t i_esc = none, i_thrust = none, i_torque = none, i_elec = none, i_opt = none;
  double thrust_scale = 0.0;
  for (std::size_t i = 0; i < header.size(); ++i) {
    const std::string name = detail::trim(header[i]);
    if (name.empty()) continue;  // trailing comma, unnamed column
    std::string base, unit;
    detail::split_header(name, base, unit);
    if (base == "esc signal" && i_esc == none) {
      if (!detail::is_microseconds(unit)) {
        r.error = {header_line, name, "ESC signal must be in microseconds (us)"};
        return r;
      }
      i_esc = i;
      r.log.esc_column = name;
    } else if (base == "thrust" && i_thrust == none) {
      thrust_scale = detail::thrust_unit_to_newton(unit);
      if (thrust_scale == 0.0) {
        r.error = {header_line, name, "unknown thrust unit '" + unit + "' (expected gf, kgf, N or lbf)"};
        return r;
      }
      i_thrust = i;
      r.log.thrust_column = name;
      r.log.thrust_unit = unit;
    } else if (base == "torque" && i_torque == none) {
      if (!detail::is_newton_metre(unit)) {
        r.error = {header_line, name, "unknown torque unit '" + unit + "' (expected N\xC2\xB7m)"};
        return r;
      }
      i_torque = i;
      r.log.torque_column = name;
    } else if ((base == "motor electrical speed" && i_elec == none) ||
               (base == "motor optical speed" && i_opt == none)) {
      if (!detail::is_rpm(unit)) {
        r.error = {header_line, name, "speed must be in RPM"};
        return r;
      }
      if (base == "motor electrical speed") {
        i_elec = i;
        r.log.electrical_column = name;
      } else {
        i_opt = i;
        r.log.optical_column = name;
      }
    }
  }
  if (i_esc == none) r.error = {header_line, "ESC signal (\xC2\xB5s)", "missing column"};
  else if (i_thrust == none) r.error = {header_line, "Thrust (gf)", "missing column (any of gf, kgf, N, lbf)"};
  else if (i_torque == none) r.error = {header_line, "Torque (N\xC2\xB7m)", "missing column"};
  else if (i_elec == none && i_opt == none)
    r.error = {header_line, "Motor Electrical Speed (RPM)", "missing column (or Motor Optical Speed (RPM))"};
  if (i_esc == none || i_thrust == none || i_torque == none || (i_elec == none && i_opt == none)) return r;

  const double nan = std::numeric_limits<double>::quiet_NaN();
  while (std::getline(in, text)) {
    ++line_no;
    if (detail::trim(text).empty()) continue;
    const std::vector<std::string> cells = detail::split_csv_line(text);
    const auto cell = [&cells](std::size_t i) -> std::string { return i < cells.size() ? cells[i] : std::string(); };
    double esc = 0.0, thrust = 0.0, torque = 0.0;
    const std::pair<std::size_t, double*> required[] = {{i_esc, &esc}, {i_thrust, &thrust}, {i_torque, &torque}};
    for (const auto& [index, value] : required) {
      const std::string c = detail::trim(cell(index));
      if (!detail::parse_number(c, *value)) {
        r.error = {line_no, detail::trim(header[index]),
                   c.empty() ? std::string("empty cell") : "non-numeric cell '" + c + "'"};
        return r;
      }
    }
    r.log.line.push_back(line_no);
    r.log.pulse_us.push_back(esc);
    r.log.thrust_n.push_back(thrust * thrust_scale);
    r.log.torque_nm.push_back(torque);
    const std::pair<std::size_t, std::pair<std::vector<double>*, LogError*>> speeds[] = {
        {i_elec, {&r.log.electrical_rpm, &r.log.electrical_bad}}, {i_opt, {&r.log.optical_rpm, &r.log.optical_bad}}};
    for (const auto& [index, dest] : speeds) {
      if (index == none) continue;
      double v = 0.0;
      const std::string c = detail::trim(cell(index));
      if (!detail::parse_number(c, v)) {
        v = nan;
        if (dest.second->line == 0) {
          *dest.second = {line_no, detail::trim(header[index]),
                          c.empty() ? std::string("empty cell") : "non-numeric cell '" + c + "'"};
        }
      }
      dest.first->push_back(v);
    }
  }
  r.ok = true;
  return r;
}

/// read_rcbenchmark_csv on a file; an unreadable file is an error at line 0.
[[nodiscard]] inline LogReadResult read_rcbenchmark_csv_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    LogReadResult r;
    r.error = {0, "", "cannot open '" + path + "'"};
    return r;
  }
  return read_rcbenchmark_csv(in);
}

enum class SpeedSource : std::uint8_t {
  automatic,   ///< optical when every row has a positive optical speed, else electrical
  electrical,  ///< Motor Electrical Speed / pole pairs
  optical,     ///< Motor Optical Speed (already mechanical)
};
enum class SpeedUnit : std::uint8_t { rpm, rad_per_s };

struct IdentifyOptions {
  SpeedSource source = SpeedSource::automatic;
  int pole_pairs = 0;          ///< required for electrical speed (the log does not record it)
  SpeedUnit unit = SpeedUnit::rpm;
  double confidence = 0.95;    ///< of the reported intervals
};

/// The result of Section 5.2's identification on one log.
struct Identification {
  bool ok = false;
  LogError error;
  SpeedSource source = SpeedSource::automatic;  ///< the source actually used
  std::string speed_column;
  int pole_pairs = 1;
  SpeedUnit unit = SpeedUnit::rpm;
  std::size_t points = 0;
  double speed_min = 0.0, speed_max = 0.0;  ///< observed range, in `unit`
  double pulse_min_us = 0.0, pulse_max_us = 0.0;
  ProportionalFit<double> thrust;      ///< rho [N/unit^2]
  ProportionalFit<double> torque;      ///< kappa [N m/unit^2], fitted to |torque|
  LineFit<double> speed_from_pulse;    ///< Omega = a P_w + b
  LineFit<double> pulse_from_speed;    ///< P_w = a' Omega + b', eq. (35)
};

[[nodiscard]] inline const char* unit_name(SpeedUnit u) { return u == SpeedUnit::rpm ? "rpm" : "rad/s"; }
/// "rpm^2" or "(rad/s)^2".
[[nodiscard]] inline std::string squared_unit_name(SpeedUnit u) { return u == SpeedUnit::rpm ? "rpm^2" : "(rad/s)^2"; }

/// Fit rho, kappa and the PWM line (Section 5.2). Every row of the log is used; a row
/// whose speed is not positive is an error (it would pull the fits through a stopped rotor).
[[nodiscard]] inline Identification identify(const ThrustStandLog& log, const IdentifyOptions& opt) {
  Identification id;
  id.unit = opt.unit;
  const std::size_t n = log.pulse_us.size();
  const std::size_t last_line = n > 0 ? log.line.back() : 1;
  // Choose the speed column.
  bool optical_usable = !log.optical_column.empty() && log.optical_bad.line == 0 && n > 0;
  for (std::size_t i = 0; optical_usable && i < n; ++i) optical_usable = log.optical_rpm[i] > 0.0;
  SpeedSource source = opt.source;
  if (source == SpeedSource::automatic) {
    source = optical_usable || log.electrical_column.empty() ? SpeedSource::optical : SpeedSource::electrical;
  }
  id.source = source;
  const bool electrical = source == SpeedSource::electrical;
  id.speed_column = electrical ? log.electrical_column : log.optical_column;
  if (id.speed_column.empty()) {
    id.error = {1, electrical ? "Motor Electrical Speed (RPM)" : "Motor Optical Speed (RPM)", "missing column"};
    return id;
  }
  if (!(opt.confidence > 0.0 && opt.confidence < 1.0)) {
    id.error = {0, "", "confidence must lie in (0, 1)"};
    return id;
  }
  if (electrical && opt.pole_pairs < 1) {
    id.error = {0, id.speed_column,
                "electrical speed needs the motor's pole-pair count (--pole-pairs N): the log does not record it"};
    return id;
  }
  id.pole_pairs = electrical ? opt.pole_pairs : 1;
  const std::vector<double>& raw = electrical ? log.electrical_rpm : log.optical_rpm;
  const LogError& bad = electrical ? log.electrical_bad : log.optical_bad;
  if (!electrical && !log.optical_column.empty()) {
    bool all_zero = n > 0;
    for (std::size_t i = 0; all_zero && i < n; ++i) all_zero = raw[i] == 0.0;
    if (all_zero) {
      id.error = {log.line.front(), id.speed_column,
                  "optical speed is zero in every row (no optical sensor fitted?); use --speed-column electrical"};
      return id;
    }
  }
  if (n < 3) {
    id.error = {last_line, id.speed_column,
                "too few points: " + std::to_string(n) + " data rows, at least 3 needed for the fits"};
    return id;
  }
  const double to_unit = (opt.unit == SpeedUnit::rpm ? 1.0 : 2.0 * Constants<double>::pi() / 60.0) /
                         static_cast<double>(id.pole_pairs);
  std::vector<double> speed(n), speed_sq(n), thrust(n), torque(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(raw[i])) {
      id.error = bad;
      return id;
    }
    if (!(raw[i] > 0.0)) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%g", raw[i]);
      id.error = {log.line[i], id.speed_column,
                  std::string("non-positive speed ") + buf + ": every row must have the rotor spinning"};
      return id;
    }
    speed[i] = raw[i] * to_unit;
    speed_sq[i] = speed[i] * speed[i];
    thrust[i] = std::abs(log.thrust_n[i]);
    torque[i] = std::abs(log.torque_nm[i]);
  }
  id.points = n;
  id.speed_min = id.speed_max = speed[0];
  id.pulse_min_us = id.pulse_max_us = log.pulse_us[0];
  for (std::size_t i = 1; i < n; ++i) {
    id.speed_min = std::min(id.speed_min, speed[i]);
    id.speed_max = std::max(id.speed_max, speed[i]);
    id.pulse_min_us = std::min(id.pulse_min_us, log.pulse_us[i]);
    id.pulse_max_us = std::max(id.pulse_max_us, log.pulse_us[i]);
  }
  id.thrust = fit_through_origin(speed_sq.data(), thrust.data(), n, opt.confidence);
  id.torque = fit_through_origin(speed_sq.data(), torque.data(), n, opt.confidence);
  id.speed_from_pulse = fit_line(log.pulse_us.data(), speed.data(), n, opt.confidence);
  id.pulse_from_speed = invert_line(id.speed_from_pulse);
  if (id.speed_from_pulse.status == FitStatus::degenerate) {
    id.error = {last_line, log.esc_column, "every row has the same ESC signal: the PWM line is undefined"};
    return id;
  }
  if (id.thrust.status != FitStatus::ok || id.torque.status != FitStatus::ok ||
      id.pulse_from_speed.status != FitStatus::ok) {
    id.error = {last_line, "", "the fits failed (degenerate data)"};
    return id;
  }
  id.ok = true;
  return id;
}

namespace detail {
inline std::string sci(double v, int digits = 4) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*e", digits, v);
  return buf;
}
/// "+ 1.2e+00" or "- 1.2e+00", for the second term of a line.
inline std::string plus_term(double v, int digits = 4) { return (v < 0.0 ? "- " : "+ ") + sci(std::abs(v), digits); }
inline std::string fixed(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
}  // namespace detail

/// Human-readable report: rho, kappa in scientific notation in the chosen unit, the PWM
/// line, intervals and fit quality. Each line starts with `prefix` (e.g. "// ").
[[nodiscard]] inline std::string format_report(const Identification& id, const std::string& prefix = "") {
  using detail::fixed;
  using detail::sci;
  const std::string u = unit_name(id.unit);
  const std::string u2 = squared_unit_name(id.unit);
  const int pct = static_cast<int>(std::lround(id.thrust.confidence * 100.0));
  std::string s;
  const auto line = [&s, &prefix](const std::string& t) { s += prefix + t + "\n"; };
  line("speed: '" + id.speed_column + "'" +
       (id.source == SpeedSource::electrical ? " / " + std::to_string(id.pole_pairs) + " pole pairs" : "") + ", " +
       std::to_string(id.points) + " points, " + fixed(id.speed_min, 1) + " .. " + fixed(id.speed_max, 1) + " " + u +
       ", pulse " + fixed(id.pulse_min_us, 1) + " .. " + fixed(id.pulse_max_us, 1) + " us");
  line("rho   = " + sci(id.thrust.slope) + " N/" + u2 + "   +- " + sci(id.thrust.slope_ci_half_width, 2) + " (" +
       std::to_string(pct) + "% CI, dof " + std::to_string(id.thrust.dof) + ")   R^2 " +
       fixed(id.thrust.r_squared, 5) + "   rms " + sci(id.thrust.rms_residual, 2) + " N");
  line("kappa = " + sci(id.torque.slope) + " N m/" + u2 + " +- " + sci(id.torque.slope_ci_half_width, 2) + " (" +
       std::to_string(pct) + "% CI, dof " + std::to_string(id.torque.dof) + ")   R^2 " +
       fixed(id.torque.r_squared, 5) + "   rms " + sci(id.torque.rms_residual, 2) + " N m");
  const LineFit<double>& f = id.speed_from_pulse;
  const LineFit<double>& g = id.pulse_from_speed;
  line("speed = " + sci(f.slope) + " * P_w[us] " + detail::plus_term(f.intercept) + " " + u + "   (slope +- " +
       sci(f.slope_ci_half_width, 2) + ", intercept +- " + sci(f.intercept_ci_half_width, 2) + ")   R^2 " +
       fixed(f.r_squared, 5) + "   rms " + sci(f.rms_residual, 2) + " " + u);
  line("P_w[us] = " + sci(g.slope) + " * speed[" + u + "] " + detail::plus_term(g.intercept) + "   (eq. 35; slope +- " +
       sci(g.slope_ci_half_width, 2) + ", offset +- " + sci(g.intercept_ci_half_width, 2) + ", delta method)");
  return s;
}

/// A constexpr preset snippet for presets.hpp style use, with the report as a comment.
[[nodiscard]] inline std::string format_preset_header(const Identification& id, const std::string& source,
                                                      double timer_clock_hz) {
  using detail::sci;
  const std::string u = unit_name(id.unit);
  const std::string u2 = squared_unit_name(id.unit);
  std::string s;
  s += "#pragma once\n";
  s += "// Generated by quadftc-identify from " + source + " (Section 5.2 of Satoh & Tabata 2026).\n";
  s += format_report(id, "// ");
  s += "// Speed unit: " + u + ". Timer clock: an input (--timer-clock-hz), not identified.\n\n";
  s += "#include \"quadftc/params.hpp\"\n\nnamespace quadftc::presets {\n\n";
  s += "/// rho [N/" + u2 + "] from the thrust-stand log.\n";
  s += "template <typename Scalar>\n[[nodiscard]] constexpr Scalar identified_thrust_coeff() noexcept { return Scalar(" +
       sci(id.thrust.slope, 6) + "); }\n\n";
  s += "/// kappa [N m/" + u2 + "] from the thrust-stand log.\n";
  s += "template <typename Scalar>\n[[nodiscard]] constexpr Scalar identified_torque_coeff() noexcept { return Scalar(" +
       sci(id.torque.slope, 6) + "); }\n\n";
  s += "/// Eq. (35) map P_w [us] = slope * Omega [" + u + "] + offset from the thrust-stand log.\n";
  s += "template <typename Scalar>\n[[nodiscard]] constexpr PwmParams<Scalar> identified_pwm() noexcept {\n";
  s += "  return PwmParams<Scalar>{Scalar(" + sci(id.pulse_from_speed.slope, 6) + "), Scalar(" +
       sci(id.pulse_from_speed.intercept, 6) + "), Scalar(" + sci(timer_clock_hz, 6) + ")};\n}\n\n";
  s += "/// `vehicle` with rho and kappa replaced by the identified values.\n";
  s += "template <typename Scalar>\n[[nodiscard]] constexpr VehicleParams<Scalar> with_identified_rotor("
       "VehicleParams<Scalar> vehicle) noexcept {\n";
  s += "  vehicle.thrust_coeff = identified_thrust_coeff<Scalar>();\n";
  s += "  vehicle.torque_coeff = identified_torque_coeff<Scalar>();\n  return vehicle;\n}\n\n";
  s += "}  // namespace quadftc::presets\n";
  return s;
}

}  // namespace quadftc::identification
