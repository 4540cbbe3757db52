// Tests of identification.hpp: Student t against printed table values and a numerical
// integral of the density, the fits against hand computations and the matrix normal
// equations, the real RCbenchmark log against an independent closed-form fit written here,
// synthetic data from the paper's rho, kappa and eq. (35) recovered within the reported
// confidence intervals (with a coverage check over many seeds), and every error path.

#include "quadftc/tools/identification.hpp"

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "test_support.hpp"

namespace {

namespace ident = quadftc::identification;
using ident::FitStatus;
using quadftc::test::per_type;

template <typename Scalar>
class FitTest : public ::testing::Test {};
// The empty third argument keeps clang -Wgnu-zero-variadic-macro-arguments quiet.
TYPED_TEST_SUITE(FitTest, quadftc::test::Scalars, );

// Two-sided 95 % (and other) quantiles as printed in standard t tables.
TYPED_TEST(FitTest, StudentTQuantilesMatchTables) {
  using S = TypeParam;
  const S tol = per_type<S>(2e-4, 2e-6);
  struct Row {
    std::size_t dof;
    double p, t;
  };
  const Row table[] = {{1, 0.975, 12.706205}, {2, 0.975, 4.302653}, {3, 0.975, 3.182446},
                       {5, 0.975, 2.570582},  {10, 0.975, 2.228139}, {19, 0.975, 2.093024},
                       {20, 0.975, 2.085963}, {30, 0.975, 2.042272}, {100, 0.975, 1.983972},
                       {10, 0.995, 3.169273}, {20, 0.95, 1.724718},  {1, 0.75, 1.0}};
  for (const Row& r : table) {
    const S t = ident::student_t_quantile(static_cast<S>(r.p), r.dof);
    EXPECT_NEAR(t / static_cast<S>(r.t), S(1), tol) << "dof " << r.dof << " p " << r.p;
    EXPECT_NEAR(ident::student_t_quantile(static_cast<S>(1.0 - r.p), r.dof), -t, tol * t);
  }
  EXPECT_EQ(ident::student_t_quantile(S(0.5), 7), S(0));
  EXPECT_TRUE(std::isinf(ident::student_t_quantile(S(1), 7)));
  EXPECT_TRUE(std::isinf(ident::student_t_quantile(S(0.975), 0)));
}

// The CDF equals a Simpson integral of the density Gamma((v+1)/2)/(sqrt(v pi) Gamma(v/2))
// (1 + x^2/v)^(-(v+1)/2), odd and even dof.
TEST(StudentT, CdfMatchesNumericalIntegralOfTheDensity) {
  for (std::size_t dof : {1u, 2u, 3u, 4u, 7u, 12u, 25u}) {
    const double v = static_cast<double>(dof);
    const double c = std::exp(std::lgamma((v + 1.0) / 2.0) - std::lgamma(v / 2.0)) / std::sqrt(v * quadftc::Constants<double>::pi());
    const auto pdf = [&](double x) { return c * std::pow(1.0 + x * x / v, -(v + 1.0) / 2.0); };
    for (double t : {0.3, 1.0, 2.5, 6.0}) {
      const int m = 2000;
      const double h = t / m;
      double sum = pdf(0.0) + pdf(t);
      for (int i = 1; i < m; ++i) sum += (i % 2 ? 4.0 : 2.0) * pdf(i * h);
      const double integral = sum * h / 3.0;  // P(0 < T < t)
      EXPECT_NEAR(ident::student_t_cdf(t, dof), 0.5 + integral, 1e-10) << dof << " " << t;
      EXPECT_NEAR(ident::student_t_cdf(-t, dof), 0.5 - integral, 1e-10);
    }
  }
}

TYPED_TEST(FitTest, ThroughOriginMatchesHandComputation) {
  using S = TypeParam;
  const S x[] = {S(1), S(2), S(3)};
  const S y[] = {S(2), S(4.1), S(5.9)};
  const auto f = ident::fit_through_origin(x, y, 3);
  ASSERT_EQ(f.status, FitStatus::ok);
  // sum x y = 2 + 8.2 + 17.7 = 27.9, sum x^2 = 14, sum y^2 = 55.62.
  const double slope = 27.9 / 14.0;
  const double sse = 55.62 - 27.9 * 27.9 / 14.0;
  const double y_mean = 12.0 / 3.0;
  const double sst = 55.62 - 3.0 * y_mean * y_mean;
  const double se = std::sqrt(sse / 2.0 / 14.0);
  const S tol = per_type<S>(2e-5, 1e-12);
  EXPECT_NEAR(f.slope, static_cast<S>(slope), tol);
  EXPECT_EQ(f.dof, 2u);
  EXPECT_NEAR(f.slope_std_error / static_cast<S>(se), S(1), per_type<S>(1e-3, 1e-9));
  EXPECT_NEAR(f.slope_ci_half_width / static_cast<S>(4.302653 * se), S(1), per_type<S>(1e-3, 1e-6));
  EXPECT_NEAR(f.r_squared, static_cast<S>(1.0 - sse / sst), per_type<S>(1e-5, 1e-12));
  EXPECT_NEAR(f.rms_residual, static_cast<S>(std::sqrt(sse / 3.0)), per_type<S>(1e-4, 1e-12));
  // Largest residual: 4.1 - 2 * 27.9 / 14.
  EXPECT_NEAR(f.max_abs_residual, static_cast<S>(4.1 - 2.0 * slope), per_type<S>(1e-5, 1e-12));
  S r[3];
  ident::residuals(f, x, y, 3, r);
  EXPECT_NEAR(r[2], static_cast<S>(5.9 - 3.0 * slope), tol);
}

// The line fit equals the matrix least-squares solution (X^T X) beta = X^T y, with
// covariance s^2 (X^T X)^-1, and its inverse equals the algebraic inverse.
TYPED_TEST(FitTest, LineMatchesNormalEquations) {
  using S = TypeParam;
  const S x[] = {S(0), S(1), S(2), S(3), S(5)};
  const S y[] = {S(1), S(3), S(5.2), S(6.8), S(11.1)};
  const auto f = ident::fit_line(x, y, 5);
  ASSERT_EQ(f.status, FitStatus::ok);
  Eigen::Matrix<double, 5, 2> X;
  Eigen::Matrix<double, 5, 1> Y;
  for (int i = 0; i < 5; ++i) {
    X(i, 0) = 1.0;
    X(i, 1) = static_cast<double>(x[i]);
    Y(i) = static_cast<double>(y[i]);
  }
  const Eigen::Matrix2d xtx = X.transpose() * X;
  const Eigen::Vector2d beta = xtx.ldlt().solve(X.transpose() * Y);
  const double sse = (Y - X * beta).squaredNorm();
  const Eigen::Matrix2d cov = sse / 3.0 * xtx.inverse();
  const S tol = per_type<S>(1e-4, 1e-11);
  EXPECT_NEAR(f.intercept, static_cast<S>(beta(0)), tol);
  EXPECT_NEAR(f.slope, static_cast<S>(beta(1)), tol);
  EXPECT_NEAR(f.slope_std_error, static_cast<S>(std::sqrt(cov(1, 1))), tol);
  EXPECT_NEAR(f.intercept_std_error, static_cast<S>(std::sqrt(cov(0, 0))), tol);
  EXPECT_NEAR(f.covariance, static_cast<S>(cov(0, 1)), tol);
  EXPECT_NEAR(f.slope_ci_half_width, static_cast<S>(3.182446 * std::sqrt(cov(1, 1))), per_type<S>(1e-3, 1e-6));
  EXPECT_EQ(f.dof, 3u);
  // Inverse x = y / a - b / a, delta-method variance of b' = -b/a by its gradient.
  const auto g = ident::invert_line(f);
  ASSERT_EQ(g.status, FitStatus::ok);
  const double a = beta(1), b = beta(0);
  EXPECT_NEAR(g.slope, static_cast<S>(1.0 / a), tol);
  EXPECT_NEAR(g.intercept, static_cast<S>(-b / a), tol);
  Eigen::Vector2d grad_b(-1.0 / a, b / (a * a));  // d(-b/a)/d(b, a)
  EXPECT_NEAR(g.intercept_std_error, static_cast<S>(std::sqrt(grad_b.dot(cov * grad_b))), tol);
  Eigen::Vector2d grad_a(0.0, -1.0 / (a * a));  // d(1/a)/d(b, a)
  EXPECT_NEAR(g.slope_std_error, static_cast<S>(std::sqrt(grad_a.dot(cov * grad_a))), tol);
  EXPECT_NEAR(g.covariance, static_cast<S>(grad_a.dot(cov * grad_b)), tol);
}

TYPED_TEST(FitTest, DegenerateAndBadDataAreReported) {
  using S = TypeParam;
  const S zero[] = {S(0), S(0), S(0)};
  const S same[] = {S(2), S(2), S(2)};
  const S y[] = {S(1), S(2), S(3)};
  const S bad[] = {S(1), std::numeric_limits<S>::quiet_NaN(), S(3)};
  EXPECT_EQ(ident::fit_through_origin(zero, y, 3).status, FitStatus::degenerate);
  EXPECT_EQ(ident::fit_line(same, y, 3).status, FitStatus::degenerate);
  EXPECT_EQ(ident::fit_through_origin(y, y, 1).status, FitStatus::too_few_points);
  EXPECT_EQ(ident::fit_line(y, y, 2).status, FitStatus::too_few_points);
  EXPECT_EQ(ident::fit_line(y, bad, 3).status, FitStatus::non_finite);
  EXPECT_EQ(ident::fit_through_origin(bad, y, 3).status, FitStatus::non_finite);
  // An exact line: zero residual, R^2 = 1, zero-width intervals.
  const auto f = ident::fit_line(y, y, 3);
  EXPECT_EQ(f.r_squared, S(1));
  EXPECT_NEAR(f.slope_ci_half_width, S(0), per_type<S>(1e-5, 1e-12));
}

TYPED_TEST(FitTest, FitsDoNotAllocate) {
  using S = TypeParam;
  const S x[] = {S(7), S(8), S(9), S(10)};
  const S y[] = {S(2400), S(3500), S(4400), S(5500)};
  quadftc::test::NoHeap guard;
  const auto p = ident::fit_through_origin(x, y, 4);
  const auto l = ident::fit_line(x, y, 4);
  const auto i = ident::invert_line(l);
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(p.status, FitStatus::ok);
  EXPECT_EQ(i.status, FitStatus::ok);
}

// ---------------------------------------------------------------------------------------
// The real log

const std::string kLog = "data/thrust_stand/StepsTest_2020-05-22_102946.csv";

// An independent reader for this one file: exact header names, plain comma split.
struct Columns {
  std::vector<double> esc, thrust_gf, torque, elec;
};
bool read_columns_independently(const std::string& path, Columns& c) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) names.push_back(cell);
  }
  const auto find = [&names](const std::string& n) {
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i] == n) return i;
    }
    ADD_FAILURE() << "column not found: " << n;
    return std::size_t{0};
  };
  const std::size_t ie = find("ESC signal (\xC2\xB5s)"), it = find("Thrust (gf)"), iq = find("Torque (N\xC2\xB7m)"),
                    iw = find("Motor Electrical Speed (RPM)");
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    c.esc.push_back(std::stod(cells.at(ie)));
    c.thrust_gf.push_back(std::stod(cells.at(it)));
    c.torque.push_back(std::stod(cells.at(iq)));
    c.elec.push_back(std::stod(cells.at(iw)));
  }
  return true;
}

TEST(RealLog, FitEqualsIndependentClosedForm) {
  const std::string path = quadftc::test::shared_path(kLog);
  Columns c;
  if (!read_columns_independently(path, c)) GTEST_SKIP() << "shared thrust-stand log not found: " << path;
  ASSERT_EQ(c.esc.size(), 21u);  // SOURCE.md: 21 steps

  const auto read = ident::read_rcbenchmark_csv_file(path);
  ASSERT_TRUE(read.ok) << ident::describe(read.error);
  EXPECT_EQ(read.log.thrust_unit, "gf");
  for (int pole_pairs : {1, 7}) {
    ident::IdentifyOptions opt;
    opt.pole_pairs = pole_pairs;
    const auto id = ident::identify(read.log, opt);
    ASSERT_TRUE(id.ok) << ident::describe(id.error);
    EXPECT_EQ(id.source, ident::SpeedSource::electrical);  // the optical column is all zero
    EXPECT_EQ(id.points, 21u);

    // Closed forms in long double: rho = sum(W^2 T) / sum(W^4), line by centred sums.
    long double swwt = 0, swwq = 0, sw4 = 0, sp = 0, sw = 0, spp = 0, spw = 0;
    const std::size_t n = c.esc.size();
    for (std::size_t i = 0; i < n; ++i) {
      const long double w = static_cast<long double>(c.elec[i]) / pole_pairs;
      const long double t = static_cast<long double>(c.thrust_gf[i]) * 9.80665e-3L;
      const long double q = std::fabs(static_cast<long double>(c.torque[i]));
      const long double p = static_cast<long double>(c.esc[i]);
      swwt += w * w * t;
      swwq += w * w * q;
      sw4 += w * w * w * w;
      sp += p;
      sw += w;
      spp += p * p;
      spw += p * w;
    }
    const long double rho = swwt / sw4, kappa = swwq / sw4;
    const long double a = (n * spw - sp * sw) / (n * spp - sp * sp);
    const long double b = (sw - a * sp) / n;
    EXPECT_NEAR(id.thrust.slope / static_cast<double>(rho), 1.0, 1e-10);
    EXPECT_NEAR(id.torque.slope / static_cast<double>(kappa), 1.0, 1e-10);
    EXPECT_NEAR(id.speed_from_pulse.slope / static_cast<double>(a), 1.0, 1e-10);
    EXPECT_NEAR(id.speed_from_pulse.intercept / static_cast<double>(b), 1.0, 1e-10);
    EXPECT_NEAR(id.pulse_from_speed.slope * static_cast<double>(a), 1.0, 1e-10);
    EXPECT_NEAR(id.pulse_from_speed.intercept / static_cast<double>(-b / a), 1.0, 1e-10);
    // R^2 of the thrust fit, centred.
    long double sse = 0, st = 0, stt = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const long double w = static_cast<long double>(c.elec[i]) / pole_pairs;
      const long double t = static_cast<long double>(c.thrust_gf[i]) * 9.80665e-3L;
      sse += (t - rho * w * w) * (t - rho * w * w);
      st += t;
      stt += t * t;
    }
    EXPECT_NEAR(id.thrust.r_squared, static_cast<double>(1 - sse / (stt - st * st / n)), 1e-10);
    std::printf("pole pairs %d: rho = %.4e N/rpm^2, kappa = %.4e N m/rpm^2, P_w = %.4e Omega + %.4e\n", pole_pairs,
                id.thrust.slope, id.torque.slope, id.pulse_from_speed.slope, id.pulse_from_speed.intercept);
  }
  // rad/s: rho scales by (60 / 2 pi)^2, the PWM slope by 60 / 2 pi.
  ident::IdentifyOptions rpm, rad;
  rpm.pole_pairs = rad.pole_pairs = 1;
  rad.unit = ident::SpeedUnit::rad_per_s;
  const auto a = ident::identify(read.log, rpm), b = ident::identify(read.log, rad);
  const double k = 60.0 / (2.0 * quadftc::Constants<double>::pi());
  EXPECT_NEAR(b.thrust.slope / (a.thrust.slope * k * k), 1.0, 1e-12);
  EXPECT_NEAR(b.torque.slope / (a.torque.slope * k * k), 1.0, 1e-12);
  EXPECT_NEAR(b.pulse_from_speed.slope / (a.pulse_from_speed.slope * k), 1.0, 1e-12);
  EXPECT_NEAR(b.pulse_from_speed.intercept / a.pulse_from_speed.intercept, 1.0, 1e-12);
}

// ---------------------------------------------------------------------------------------
// Synthetic data from the paper's coefficients

constexpr double kRho = 5.21e-9, kKappa = 4.75e-11;  // N/rpm^2, N m/rpm^2 (Section 5.2)
constexpr double kSlope = 9.857e-4, kOffset = 4.584; // eq. (35): P_w [us] = slope Omega + offset

// A log like the paper's experiment: 7..19 us in 1 us steps, repeated; the speed scatters
// around eq. (35) and thrust/torque follow the actual speed with sensor noise.
std::string synthetic_log(unsigned seed, int repeats) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> speed_noise(0.0, 60.0), thrust_noise(0.0, 0.01), torque_noise(0.0, 1e-4);
  std::string s = "Time (s),ESC signal (\xC2\xB5s),Torque (N\xC2\xB7m),Thrust (N),Motor Optical Speed (RPM),\n";
  char buf[256];
  for (int r = 0; r < repeats; ++r) {
    for (int p = 7; p <= 19; ++p) {
      const double w = (p - kOffset) / kSlope + speed_noise(rng);
      std::snprintf(buf, sizeof buf, "%d,%d,%.10g,%.10g,%.10g,\n", p, p, -(kKappa * w * w + torque_noise(rng)),
                    kRho * w * w + thrust_noise(rng), w);
      s += buf;
    }
  }
  return s;
}

ident::Identification identify_text(const std::string& text, ident::IdentifyOptions opt = {}) {
  std::istringstream in(text);
  const auto read = ident::read_rcbenchmark_csv(in);
  EXPECT_TRUE(read.ok) << ident::describe(read.error);
  return ident::identify(read.log, opt);
}

// One seeded log, checked against 99.9 % intervals: five checks at 95 % would fail for
// about one seed in four by design (this seed's rho lies at t = 2.6, outside its 95 %
// interval); the 95 % calibration itself is what the coverage test below checks.
TEST(Synthetic, PaperCoefficientsRecoveredWithinTheIntervals) {
  ident::IdentifyOptions opt;
  opt.confidence = 0.999;
  const auto id = identify_text(synthetic_log(2026u, 1), opt);
  ASSERT_TRUE(id.ok) << ident::describe(id.error);
  EXPECT_EQ(id.source, ident::SpeedSource::optical);
  EXPECT_EQ(id.points, 13u);
  EXPECT_LE(std::abs(id.thrust.slope - kRho), id.thrust.slope_ci_half_width);
  EXPECT_LE(std::abs(id.torque.slope - kKappa), id.torque.slope_ci_half_width);
  EXPECT_LE(std::abs(id.pulse_from_speed.slope - kSlope), id.pulse_from_speed.slope_ci_half_width);
  EXPECT_LE(std::abs(id.pulse_from_speed.intercept - kOffset), id.pulse_from_speed.intercept_ci_half_width);
  EXPECT_LE(std::abs(id.speed_from_pulse.slope - 1.0 / kSlope), id.speed_from_pulse.slope_ci_half_width);
  // The intervals are informative, not huge: a few per cent of the value at this noise.
  EXPECT_LT(id.thrust.slope_ci_half_width, 0.05 * kRho);
  EXPECT_LT(id.pulse_from_speed.slope_ci_half_width, 0.05 * kSlope);
  std::printf("rho %.4e +- %.1e, kappa %.4e +- %.1e, P_w = %.4e (+- %.1e) Omega + %.4f (+- %.3f)\n", id.thrust.slope,
              id.thrust.slope_ci_half_width, id.torque.slope, id.torque.slope_ci_half_width, id.pulse_from_speed.slope,
              id.pulse_from_speed.slope_ci_half_width, id.pulse_from_speed.intercept,
              id.pulse_from_speed.intercept_ci_half_width);
}

// Over many seeds the 95 % intervals contain the true value about 95 % of the time:
// 400 trials, binomial sd 1.1 %, so the exact-model fits must land in [91.7 %, 98.3 %].
TEST(Synthetic, IntervalsHaveTheirNominalCoverage) {
  const int trials = 400;
  int rho_in = 0, kappa_in = 0, line_in = 0, slope_in = 0, offset_in = 0;
  for (int k = 0; k < trials; ++k) {
    const auto id = identify_text(synthetic_log(1000u + static_cast<unsigned>(k), 1));
    ASSERT_TRUE(id.ok);
    rho_in += std::abs(id.thrust.slope - kRho) <= id.thrust.slope_ci_half_width;
    kappa_in += std::abs(id.torque.slope - kKappa) <= id.torque.slope_ci_half_width;
    line_in += std::abs(id.speed_from_pulse.slope - 1.0 / kSlope) <= id.speed_from_pulse.slope_ci_half_width;
    slope_in += std::abs(id.pulse_from_speed.slope - kSlope) <= id.pulse_from_speed.slope_ci_half_width;
    offset_in += std::abs(id.pulse_from_speed.intercept - kOffset) <= id.pulse_from_speed.intercept_ci_half_width;
  }
  const auto frac = [](int hits) { return static_cast<double>(hits) / trials; };
  std::printf("coverage: rho %.3f, kappa %.3f, speed line %.3f, eq. 35 slope %.3f, offset %.3f\n", frac(rho_in),
              frac(kappa_in), frac(line_in), frac(slope_in), frac(offset_in));
  for (int hits : {rho_in, kappa_in, line_in}) {
    EXPECT_GE(frac(hits), 0.917);
    EXPECT_LE(frac(hits), 0.983);
  }
  // The inverse uses the first-order delta method; it must not under-cover by much.
  for (int hits : {slope_in, offset_in}) {
    EXPECT_GE(frac(hits), 0.90);
    EXPECT_LE(frac(hits), 0.99);
  }
}

// ---------------------------------------------------------------------------------------
// Reader details and every malformed-input path

const std::string kHeader =
    "Time (s),ESC signal (\xC2\xB5s),Servo 1 (\xC2\xB5s),Torque (N\xC2\xB7m),Thrust (gf),"
    "Motor Electrical Speed (RPM),Motor Optical Speed (RPM),App message,\n";

std::string row(int esc, const std::string& thrust, const std::string& elec, const std::string& torque = "-0.001",
                const std::string& optical = "0") {
  return "0.1," + std::to_string(esc) + ",," + torque + "," + thrust + "," + elec + "," + optical + ",,\n";
}
std::string good_rows() { return row(1200, "6", "9000") + row(1300, "12", "13000") + row(1400, "20", "17000"); }

ident::LogReadResult read_text(const std::string& text) {
  std::istringstream in(text);
  return ident::read_rcbenchmark_csv(in);
}

TEST(Reader, CopesWithTheRealFormatsQuirks) {
  // BOM, CRLF, Greek mu, kgf, reordered columns, a quoted cell with commas, blank lines.
  const std::string text =
      "\xEF\xBB\xBF"
      "Motor Electrical Speed (RPM),Thrust (kgf),App message,Torque (N\xC2\xB7m),ESC signal (\xCE\xBCs),\r\n"
      "9000,0.006,\"hello, world\",0.001,1200,\r\n"
      "\r\n"
      "13000,0.012,,0.002,1300,\r\n"
      "17000,0.020,\"say \"\"hi\"\"\",0.003,1400,\r\n";
  const auto r = read_text(text);
  ASSERT_TRUE(r.ok) << ident::describe(r.error);
  ASSERT_EQ(r.log.pulse_us.size(), 3u);
  EXPECT_EQ(r.log.line[2], 5u);
  EXPECT_DOUBLE_EQ(r.log.thrust_n[1], 0.012 * 9.80665);
  EXPECT_DOUBLE_EQ(r.log.pulse_us[2], 1400.0);
  EXPECT_TRUE(r.log.optical_column.empty());
  ident::IdentifyOptions opt;
  opt.pole_pairs = 1;
  EXPECT_TRUE(ident::identify(r.log, opt).ok);
}

TEST(Reader, PolePairsDivideTheElectricalSpeed) {
  const auto r = read_text(kHeader + good_rows());
  ASSERT_TRUE(r.ok);
  ident::IdentifyOptions one, seven;
  one.pole_pairs = 1;
  seven.pole_pairs = 7;
  const auto a = ident::identify(r.log, one), b = ident::identify(r.log, seven);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_NEAR(b.speed_max, 17000.0 / 7.0, 1e-9);
  EXPECT_NEAR(b.thrust.slope / a.thrust.slope, 49.0, 1e-9);  // rho scales with pole pairs^2
}

struct ErrorCase {
  const char* what;
  std::string text;
  ident::IdentifyOptions opt;
  std::size_t line;
  std::string column;
  std::string message_part;
};

ident::IdentifyOptions pole_pairs(int n, ident::SpeedSource s = ident::SpeedSource::automatic) {
  ident::IdentifyOptions o;
  o.pole_pairs = n;
  o.source = s;
  return o;
}

TEST(Reader, EveryMalformedInputNamesLineAndColumn) {
  const std::string esc = "ESC signal (\xC2\xB5s)";
  const std::string elec = "Motor Electrical Speed (RPM)";
  const std::string opt_col = "Motor Optical Speed (RPM)";
  const ErrorCase cases[] = {
      {"empty file", "", pole_pairs(1), 0, "", "empty file"},
      {"missing ESC column", "Thrust (gf),Torque (N\xC2\xB7m),Motor Electrical Speed (RPM),\n1,2,3,\n", pole_pairs(1),
       1, esc, "missing column"},
      {"missing thrust column", "ESC signal (\xC2\xB5s),Torque (N\xC2\xB7m),Motor Electrical Speed (RPM),\n",
       pole_pairs(1), 1, "Thrust (gf)", "missing column"},
      {"missing torque column", "ESC signal (\xC2\xB5s),Thrust (gf),Motor Electrical Speed (RPM),\n", pole_pairs(1), 1,
       "Torque (N\xC2\xB7m)", "missing column"},
      {"missing speed columns", "ESC signal (\xC2\xB5s),Thrust (gf),Torque (N\xC2\xB7m),\n", pole_pairs(1), 1, elec,
       "missing column"},
      {"unknown thrust unit", "ESC signal (\xC2\xB5s),Thrust (oz),Torque (N\xC2\xB7m),Motor Electrical Speed (RPM),\n",
       pole_pairs(1), 1, "Thrust (oz)", "unknown thrust unit"},
      {"unknown torque unit", "ESC signal (\xC2\xB5s),Thrust (N),Torque (lbf\xC2\xB7in),Motor Electrical Speed (RPM),\n",
       pole_pairs(1), 1, "Torque (lbf\xC2\xB7in)", "unknown torque unit"},
      {"ESC not in us", "ESC signal (ms),Thrust (N),Torque (N\xC2\xB7m),Motor Electrical Speed (RPM),\n", pole_pairs(1),
       1, "ESC signal (ms)", "microseconds"},
      {"non-numeric thrust", kHeader + row(1200, "6", "9000") + row(1300, "12.x", "13000"), pole_pairs(1), 3,
       "Thrust (gf)", "non-numeric cell '12.x'"},
      {"empty torque", kHeader + row(1200, "6", "9000", ""), pole_pairs(1), 2, "Torque (N\xC2\xB7m)", "empty cell"},
      {"non-numeric speed", kHeader + good_rows() + row(1500, "30", "fast"), pole_pairs(1), 5, elec,
       "non-numeric cell 'fast'"},
      {"empty speed", kHeader + row(1200, "6", "") + good_rows(), pole_pairs(1), 2, elec, "empty cell"},
      {"too few points", kHeader + row(1200, "6", "9000") + row(1300, "12", "13000"), pole_pairs(1), 3, elec,
       "too few points"},
      {"non-positive speed", kHeader + good_rows() + row(1000, "0", "0"), pole_pairs(1), 5, elec,
       "non-positive speed 0"},
      {"negative speed", kHeader + row(1200, "6", "-9000") + good_rows(), pole_pairs(1), 2, elec,
       "non-positive speed -9000"},
      {"all-zero optical", kHeader + good_rows(), pole_pairs(1, ident::SpeedSource::optical), 2, opt_col,
       "zero in every row"},
      {"no pole pairs", kHeader + good_rows(), ident::IdentifyOptions{}, 0, elec, "--pole-pairs"},
      {"constant ESC", kHeader + row(1200, "6", "9000") + row(1200, "7", "9100") + row(1200, "6.5", "9050"),
       pole_pairs(1), 4, esc, "same ESC signal"},
  };
  for (const ErrorCase& c : cases) {
    const auto r = read_text(c.text);
    ident::LogError e;
    if (!r.ok) {
      e = r.error;
    } else {
      const auto id = ident::identify(r.log, c.opt);
      ASSERT_FALSE(id.ok) << c.what;
      e = id.error;
    }
    EXPECT_EQ(e.line, c.line) << c.what << ": " << ident::describe(e);
    EXPECT_EQ(e.column, c.column) << c.what << ": " << ident::describe(e);
    EXPECT_NE(e.message.find(c.message_part), std::string::npos) << c.what << ": " << ident::describe(e);
  }
  const auto missing = ident::read_rcbenchmark_csv_file("/nonexistent/quadftc/log.csv");
  EXPECT_FALSE(missing.ok);
  EXPECT_NE(missing.error.message.find("cannot open"), std::string::npos);
}

TEST(Reader, DescribeNamesLineAndColumn) {
  EXPECT_EQ(ident::describe({7, "Thrust (gf)", "non-numeric cell 'abc'"}),
            "line 7, column 'Thrust (gf)': non-numeric cell 'abc'");
  EXPECT_EQ(ident::describe({0, "", "cannot open 'x'"}), "cannot open 'x'");
}

TEST(Report, ScientificNotationAndPresetSnippet) {
  const auto id = identify_text(synthetic_log(7u, 1));
  ASSERT_TRUE(id.ok);
  const std::string report = ident::format_report(id);
  EXPECT_NE(report.find("rho   = 5."), std::string::npos) << report;
  EXPECT_NE(report.find("e-09 N/rpm^2"), std::string::npos) << report;
  EXPECT_NE(report.find("e-11 N m/rpm^2"), std::string::npos) << report;
  const std::string header = ident::format_preset_header(id, "synthetic.csv", 108e6);
  EXPECT_NE(header.find("constexpr PwmParams<Scalar> identified_pwm()"), std::string::npos);
  EXPECT_NE(header.find("Scalar(1.080000e+08)"), std::string::npos);
  EXPECT_NE(header.find("// rho"), std::string::npos);
}

}  // namespace
