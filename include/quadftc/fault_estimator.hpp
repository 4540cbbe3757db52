#pragma once
/// @file fault_estimator.hpp
/// @brief Online estimator of per-rotor effectiveness from the IMU and the applied rotor
/// commands, with nuisance parameters, and the FaultReport a flight stack acts on.
///
/// Conventions (docs/theory.md §11):
/// - Body frame FRD; gyro [rad/s]; specific force [m/s^2] (level at rest reads (0, 0, -g));
///   squared speeds Omega_bar in the unit of rho and kappa (rpm^2 for the paper's presets).
/// - Effectiveness eta_s = 1 - theta_s (rho_s* = eta_alpha_s rho, kappa_s* = eta_beta_s kappa,
///   eq. 15). theta lives in Theta = [0, theta_max].
/// - Model (rigid body, eqs. 19-22 with B of eq. 15), with W_s the squared speed the rotor
///   actually has (ESC telemetry, or a first-order motor model driven by the applied command):
///     thrust row:  -m f_z = c sum_s M_0s eta_alpha_s W_s                 (c: collective scale)
///     torque rows: J omega_dot + omega x J omega = M_tau diag(eta) W + b  (b: body-torque bias)
///   (roll/pitch entries of column s scale with eta_alpha_s, the yaw entry with eta_beta_s.)
/// - Every signal of the model (gyro, gyroscopic term, specific force, W) passes through the
///   same second-order low-pass H(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2), discretised with the
///   trapezoidal (Tustin) rule; omega_dot is the derivative state of the gyro's filter, never a
///   finite difference of the gyro. Because the model is linear in the signals for constant
///   parameters, the filtered model holds exactly (synchronised filtering, as in adaptive INDI).
/// - Estimator: extended Kalman filter on the random-walk parameters p = (theta_alpha, c, b,
///   [theta_beta]) with separate process noise for faults (fast) and nuisances (slow), a prior
///   toward healthy, sequential scalar row updates, projection into the parameter box, and
///   each variance capped at its prior (docs/theory.md §11.4); corrected every step or every
///   correction_interval-th step (§11.11).
/// - The filter's fault states live in [-theta_max, theta_max]; the report (and every user of
///   the estimate) sees their projection onto Theta.
/// - Confidence of an estimate: 1 - sqrt(P_ss / P_prior) in [0, 1].

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "quadftc/detail/compiler.hpp"
#include "quadftc/detail/speed_blend.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/params.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// How thrust and drag faults of a rotor are parametrised.
/// coupled: alpha_s = beta_s (motor or ESC speed loss): four rows, four unknowns.
/// independent: alpha_s, beta_s separately; the drag parts the yaw row cannot separate are
/// regularised toward the coupled model and reported with low confidence.
enum class FaultModel : std::uint8_t { coupled, independent };

/// Fields of FaultEstimatorParams, for FaultEstimatorParams::validate(). One bit per field,
/// except the two motor time constants (motor_time_constants) and the detection pair
/// detect_threshold / release_threshold (detection_thresholds), which are checked together.
enum class FaultEstimatorField : std::uint64_t {
  none = 0,
  model = 1u << 0,
  filter_natural_hz = 1u << 1,
  filter_damping = 1u << 2,
  motor_time_constants = 1u << 3,
  thrust_noise_std = 1u << 4,
  torque_noise_std = 1u << 5,
  fault_prior_std = 1u << 6,
  fault_initial_std = 1u << 7,
  fault_walk_std = 1u << 8,
  fault_jump_std = 1u << 9,
  jump_threshold = 1u << 10,
  startup_s = 1u << 11,
  scale_prior_std = 1u << 12,
  scale_walk_std = 1u << 13,
  bias_prior_std = 1u << 14,
  bias_walk_std = 1u << 15,
  coupling_std = 1u << 16,
  theta_max = 1u << 17,
  scale_min = 1u << 18,
  scale_max = 1u << 19,
  bias_max = 1u << 20,
  max_dt_s = 1u << 21,
  detection_thresholds = 1u << 22,
  persistence_s = 1u << 23,
  min_confidence = 1u << 24,
  loss_theta_fraction = 1u << 25,
  loss_speed_fraction = 1u << 26,
  unequal_threshold = 1u << 27,
  noise_adapt_time_s = 1u << 28,
  noise_max_scale = 1u << 29,
  speed_deficit_time_s = 1u << 30,
  telemetry_delay_steps = 1u << 31,
  correction_interval = 1ull << 32,
  common_mode_std = 1ull << 33,
  unequal_common_mode_std = 1ull << 34,
  unequal_max_noise_scale = 1ull << 35,
  jump_drift = 1ull << 36,
  jump_evidence = 1ull << 37,
};
namespace detail {
template <>
struct is_field_set<FaultEstimatorField> : std::true_type {};
}  // namespace detail

/// Settings of the estimator. Rates and standard deviations in the unit of the parameter
/// (theta and c: dimensionless; b: normalised by the row reference, see FaultEstimator).
template <typename Scalar>
struct FaultEstimatorParams {
  FaultModel model = FaultModel::coupled;
  Scalar filter_natural_hz = Scalar(15);        ///< wn / (2 pi) of the synchronised low-pass
  Scalar filter_damping = Scalar(0.7071067811865476);  ///< zeta
  Scalar motor_time_constant_up_s = Scalar(0.0125);    ///< 0: speed follows the command at once
  Scalar motor_time_constant_down_s = Scalar(0.025);
  Scalar thrust_noise_std = Scalar(0.01);       ///< normalised thrust-row measurement noise
  Scalar torque_noise_std = Scalar(0.01);       ///< normalised torque-row measurement noise
  Scalar fault_prior_std = Scalar(0.1);         ///< largest std of each theta (confidence 0)
  Scalar fault_initial_std = Scalar(0.01);      ///< std of each theta at take-off / reset
  Scalar fault_walk_std = Scalar(0.02);         ///< random walk of each theta [1/sqrt(s)]
  Scalar fault_jump_std = Scalar(0.1);          ///< std added to each theta on an innovation jump
  Scalar jump_threshold = Scalar(25);           ///< normalised innovation squared (4 rows) of a jump
  /// Sustained jumps (docs/theory.md §11.20): a jump also when the sum of NIS - jump_drift
  /// over consecutive samples (Page's CUSUM, kept >= 0) passes jump_evidence, for the smaller
  /// abrupt faults whose innovations stay high over the filter's settling without one sample
  /// above jump_threshold.
  Scalar jump_drift = Scalar(10);
  Scalar jump_evidence = Scalar(40);
  /// After take-off / reset: nuisances only. Jumps from startup_s + noise_adapt_time_s, once
  /// the rows' noise has been learnt (docs/theory.md §11.19).
  Scalar startup_s = Scalar(0.5);
  Scalar scale_prior_std = Scalar(0.3);         ///< prior std of c around 1
  Scalar scale_walk_std = Scalar(0.001);        ///< random walk of c [1/sqrt(s)]
  Scalar bias_prior_std = Scalar(0.2);          ///< prior std of each normalised bias
  Scalar bias_walk_std = Scalar(0.001);         ///< random walk of the bias [1/sqrt(s)]
  Scalar coupling_std = Scalar(0.1);            ///< independent: pseudo-measurement theta_b - theta_a = 0
  /// Pseudo-measurement "the smallest theta_alpha_s is 0" (at least one rotor healthy) with
  /// this std per sample: holds the common mode of the faults against c where the data do not
  /// see it (docs/theory.md §11.12, §11.14).
  Scalar common_mode_std = Scalar(0.1);
  /// While the report isolates an unequal loss (FaultReport::unequal_loss), the thrust-part
  /// states below zero are its evidence (§11.7); the common mode is then held by
  /// mean_s(theta_alpha_s) = 0 with this std per sample instead (docs/theory.md §11.14).
  Scalar unequal_common_mode_std = Scalar(1);
  Scalar theta_max = Scalar(0.9);               ///< upper bound of Theta, in (0, 1)
  Scalar scale_min = Scalar(0.5);               ///< box of c
  Scalar scale_max = Scalar(1.5);
  Scalar bias_max = Scalar(1);                  ///< box of each normalised bias
  Scalar max_dt_s = Scalar(0.1);                ///< longest accepted step
  // Detection (FaultReport::detected)
  Scalar detect_threshold = Scalar(0.1);        ///< theta above this ...
  Scalar release_threshold = Scalar(0.05);      ///< ... and below this to clear (hysteresis)
  Scalar persistence_s = Scalar(0.02);          ///< for this long, both ways
  Scalar min_confidence = Scalar(0.5);          ///< detection needs at least this confidence
  Scalar loss_theta_fraction = Scalar(0.98);    ///< complete loss: theta >= this * theta_max ...
  Scalar loss_speed_fraction = Scalar(0.2);     ///< ... or measured speed below this * modelled speed
  /// Unequal thrust and drag loss (docs/theory.md §11.7): a thrust-part state below
  /// -unequal_threshold means the fit needs a rotor stronger than healthy; until every
  /// thrust-part state is below release_threshold the report isolates the thrust part.
  Scalar unequal_threshold = Scalar(0.02);
  /// The isolation stands only while the roll and pitch rows' learnt measurement variance
  /// (§11.8) is at most this multiple of nominal: those rows carry it, and innovations far
  /// above their noise there mean the model is wrong, not the faults (a motor slower than
  /// modelled; docs/theory.md §11.17). Above it for longer than noise_adapt_time_s, the
  /// isolation is refused until the unequal sign clears (§11.18).
  Scalar unequal_max_noise_scale = Scalar(5);
  /// Measurement noise of each row learnt from its innovations (docs/theory.md §11.8):
  /// time constant of the average [s] (0: the noise stds above, fixed) and the largest
  /// variance it may reach, as a multiple of the nominal one (never below nominal).
  Scalar noise_adapt_time_s = Scalar(0.5);
  Scalar noise_max_scale = Scalar(100);
  /// With measured speeds: time constant [s] of the complementary split (docs/theory.md
  /// §11.10). The regressor takes the measured speeds above 1 / (2 pi T) and the motor
  /// model's below it, so a motor that no longer reaches its command (an ESC or motor speed
  /// loss) stays a loss of the command's effectiveness; the model's lag is identified from
  /// the same speeds (FaultReport::motor_lag_scale).
  Scalar speed_deficit_time_s = Scalar(0.015);
  /// With measured speeds: update steps between a rotor's speed and the reply that carries it
  /// (bidirectional DShot: the reply to one step's frame is read at the next, 1), 0-4. The
  /// model and the command are compared with the replies that many steps late (docs/theory.md
  /// §11.10, "Telemetry as it arrives").
  int telemetry_delay_steps = 0;
  /// With measured speeds: identify the delay from the replies themselves, starting from
  /// telemetry_delay_steps, within [0, 4] (docs/theory.md §11.23; FaultReport::telemetry_delay_steps).
  bool identify_telemetry_delay = true;
  /// Update steps per EKF correction, 1-16 (docs/theory.md §11.11). The filters, the speed
  /// model, the telemetry blend and the detection run every step; the correction runs every
  /// correction_interval-th step on the interval's mean filtered signals, with the random walk
  /// of the whole interval and each row's measurement variance divided by the interval (the
  /// samples it stands for carry about the same information: the signals are low-passed far
  /// below the step rate). 1: every step. Lowers the average cost, not the correcting step's.
  int correction_interval = 1;

  /// The fields outside their range (docs/design.md §10; the estimator refuses then):
  /// - model: coupled or independent.
  /// - finite and > 0: filter_natural_hz, filter_damping (the filter of docs/theory.md §11.2
  ///   needs a positive wn and zeta), thrust_noise_std, torque_noise_std, coupling_std,
  ///   common_mode_std, unequal_common_mode_std (they are the measurement variances the EKF
  ///   divides by), jump_threshold, jump_drift, jump_evidence, max_dt_s.
  /// - finite and >= 0: motor_time_constant_up_s and _down_s (0: no motor lag),
  ///   fault_prior_std, fault_walk_std, fault_jump_std, scale_prior_std, scale_walk_std,
  ///   bias_prior_std, bias_walk_std (0: that parameter known / not walking), startup_s,
  ///   persistence_s, bias_max.
  /// - fault_initial_std in [0, fault_prior_std] (a start above the prior would be capped
  ///   at once, docs/theory.md §11.4); checked against a valid fault_prior_std only.
  /// - theta_max in (0, 1): Theta of eq. (15) excludes the complete loss.
  /// - scale_min in (0, 1], scale_max finite and >= 1: the box of c contains the nominal 1.
  /// - detection_thresholds: 0 <= release_threshold <= detect_threshold, and
  ///   detect_threshold < 1 and <= theta_max (when theta_max is valid): a detectable,
  ///   releasable fault.
  /// - min_confidence in [0, 1], loss_theta_fraction in (0, 1], loss_speed_fraction in [0, 1).
  /// - unequal_threshold finite and > 0 (theta_max or more: the isolation never runs);
  ///   unequal_max_noise_scale finite and >= 1 (noise_max_scale or more: no noise gate).
  /// - speed_deficit_time_s finite and > 0; telemetry_delay_steps in [0, 4].
  /// - noise_adapt_time_s finite and >= 0; noise_max_scale finite and >= 1.
  /// - correction_interval in [1, kMaxCorrectionInterval].
  static constexpr int kMaxCorrectionInterval = 16;
  [[nodiscard]] constexpr FaultEstimatorField validate() const noexcept {
    using detail::flag_unless;
    using detail::is_non_negative;
    using detail::is_positive;
    using F = FaultEstimatorField;
    F e = F::none;
    e |= flag_unless(model == FaultModel::coupled || model == FaultModel::independent, F::model);
    e |= flag_unless(is_positive(filter_natural_hz), F::filter_natural_hz);
    e |= flag_unless(is_positive(filter_damping), F::filter_damping);
    e |= flag_unless(is_non_negative(motor_time_constant_up_s) && is_non_negative(motor_time_constant_down_s),
                     F::motor_time_constants);
    e |= flag_unless(is_positive(thrust_noise_std), F::thrust_noise_std);
    e |= flag_unless(is_positive(torque_noise_std), F::torque_noise_std);
    const bool prior_ok = is_non_negative(fault_prior_std);
    e |= flag_unless(prior_ok, F::fault_prior_std);
    e |= flag_unless(is_non_negative(fault_initial_std) && (!prior_ok || fault_initial_std <= fault_prior_std),
                     F::fault_initial_std);
    e |= flag_unless(is_non_negative(fault_walk_std), F::fault_walk_std);
    e |= flag_unless(is_non_negative(fault_jump_std), F::fault_jump_std);
    e |= flag_unless(is_positive(jump_threshold), F::jump_threshold);
    e |= flag_unless(is_positive(jump_drift), F::jump_drift);
    e |= flag_unless(is_positive(jump_evidence), F::jump_evidence);
    e |= flag_unless(is_non_negative(startup_s), F::startup_s);
    e |= flag_unless(is_non_negative(scale_prior_std), F::scale_prior_std);
    e |= flag_unless(is_non_negative(scale_walk_std), F::scale_walk_std);
    e |= flag_unless(is_non_negative(bias_prior_std), F::bias_prior_std);
    e |= flag_unless(is_non_negative(bias_walk_std), F::bias_walk_std);
    e |= flag_unless(is_positive(coupling_std), F::coupling_std);
    e |= flag_unless(is_positive(common_mode_std), F::common_mode_std);
    e |= flag_unless(is_positive(unequal_common_mode_std), F::unequal_common_mode_std);
    const bool theta_max_ok = theta_max > Scalar(0) && theta_max < Scalar(1);
    e |= flag_unless(theta_max_ok, F::theta_max);
    e |= flag_unless(scale_min > Scalar(0) && scale_min <= Scalar(1), F::scale_min);
    e |= flag_unless(is_positive(scale_max) && scale_max >= Scalar(1), F::scale_max);
    e |= flag_unless(is_non_negative(bias_max), F::bias_max);
    e |= flag_unless(is_positive(max_dt_s), F::max_dt_s);
    e |= flag_unless(release_threshold >= Scalar(0) && release_threshold <= detect_threshold &&
                         detect_threshold < Scalar(1) && (!theta_max_ok || detect_threshold <= theta_max),
                     F::detection_thresholds);
    e |= flag_unless(is_non_negative(persistence_s), F::persistence_s);
    e |= flag_unless(detail::in_range(min_confidence, Scalar(0), Scalar(1)), F::min_confidence);
    e |= flag_unless(loss_theta_fraction > Scalar(0) && loss_theta_fraction <= Scalar(1), F::loss_theta_fraction);
    e |= flag_unless(loss_speed_fraction >= Scalar(0) && loss_speed_fraction < Scalar(1), F::loss_speed_fraction);
    e |= flag_unless(is_positive(unequal_threshold), F::unequal_threshold);
    e |= flag_unless(is_positive(unequal_max_noise_scale) && unequal_max_noise_scale >= Scalar(1),
                     F::unequal_max_noise_scale);
    e |= flag_unless(is_non_negative(noise_adapt_time_s), F::noise_adapt_time_s);
    e |= flag_unless(is_positive(noise_max_scale) && noise_max_scale >= Scalar(1), F::noise_max_scale);
    e |= flag_unless(is_positive(speed_deficit_time_s), F::speed_deficit_time_s);
    e |= flag_unless(telemetry_delay_steps >= 0 && telemetry_delay_steps <= detail::SpeedBlend<Scalar>::kMaxDelaySteps,
                     F::telemetry_delay_steps);
    e |= flag_unless(correction_interval >= 1 && correction_interval <= kMaxCorrectionInterval, F::correction_interval);
    return e;
  }
};

/// Name of the lowest field in the set ("none" for the empty set), for desktop logs; the
/// two groups are named motor_time_constants and detection_thresholds.
[[nodiscard]] constexpr const char* field_name(FaultEstimatorField set) noexcept {
  using F = FaultEstimatorField;
  switch (detail::lowest_field(set)) {
    case F::model: return "model";
    case F::filter_natural_hz: return "filter_natural_hz";
    case F::filter_damping: return "filter_damping";
    case F::motor_time_constants: return "motor_time_constants";
    case F::thrust_noise_std: return "thrust_noise_std";
    case F::torque_noise_std: return "torque_noise_std";
    case F::fault_prior_std: return "fault_prior_std";
    case F::fault_initial_std: return "fault_initial_std";
    case F::fault_walk_std: return "fault_walk_std";
    case F::fault_jump_std: return "fault_jump_std";
    case F::jump_threshold: return "jump_threshold";
    case F::startup_s: return "startup_s";
    case F::scale_prior_std: return "scale_prior_std";
    case F::scale_walk_std: return "scale_walk_std";
    case F::bias_prior_std: return "bias_prior_std";
    case F::bias_walk_std: return "bias_walk_std";
    case F::coupling_std: return "coupling_std";
    case F::theta_max: return "theta_max";
    case F::scale_min: return "scale_min";
    case F::scale_max: return "scale_max";
    case F::bias_max: return "bias_max";
    case F::max_dt_s: return "max_dt_s";
    case F::detection_thresholds: return "detection_thresholds";
    case F::persistence_s: return "persistence_s";
    case F::min_confidence: return "min_confidence";
    case F::loss_theta_fraction: return "loss_theta_fraction";
    case F::loss_speed_fraction: return "loss_speed_fraction";
    case F::unequal_threshold: return "unequal_threshold";
    case F::noise_adapt_time_s: return "noise_adapt_time_s";
    case F::noise_max_scale: return "noise_max_scale";
    case F::speed_deficit_time_s: return "speed_deficit_time_s";
    case F::telemetry_delay_steps: return "telemetry_delay_steps";
    case F::correction_interval: return "correction_interval";
    case F::common_mode_std: return "common_mode_std";
    case F::unequal_common_mode_std: return "unequal_common_mode_std";
    case F::unequal_max_noise_scale: return "unequal_max_noise_scale";
    case F::jump_drift: return "jump_drift";
    case F::jump_evidence: return "jump_evidence";
    default: return "none";
  }
}

/// What the estimator concluded, every field finite. Bit s of a mask refers to rotor s.
template <typename Scalar>
struct FaultReport {
  Vec4<Scalar> theta = Vec4<Scalar>::Zero();        ///< thrust-part fault estimate, 1 - eta_alpha
  Vec4<Scalar> theta_drag = Vec4<Scalar>::Zero();   ///< drag-part fault estimate (coupled: = theta)
  Vec4<Scalar> confidence = Vec4<Scalar>::Zero();   ///< of theta, in [0, 1]
  Vec4<Scalar> confidence_drag = Vec4<Scalar>::Zero();  ///< of theta_drag, in [0, 1]
  Vec4<Scalar> detect_time_s = Vec4<Scalar>::Constant(Scalar(-1));  ///< latest detection; -1: never
  Scalar thrust_scale = Scalar(1);                  ///< c: -m f_z / (modelled thrust)
  Vec3<Scalar> torque_bias_nm = Vec3<Scalar>::Zero();  ///< b [N m], FRD
  Scalar time_s = Scalar(0);                        ///< estimator time (sum of accepted dt)
  /// With ESC telemetry: low-passed measured over modelled squared speed of each rotor
  /// (speed_deficit_time_s); below 1 the motor does not reach its command (docs/theory.md
  /// §11.10). 1 without telemetry.
  Vec4<Scalar> speed_ratio = Vec4<Scalar>::Ones();
  /// With ESC telemetry: the motors' time constants identified from it, as a factor on the
  /// model's (FaultEstimatorParams::motor_time_constant_up_s, _down_s); 1 without.
  Scalar motor_lag_scale = Scalar(1);
  /// With ESC telemetry: rotors whose reply did not arrive in the last update (a negative,
  /// non-finite or above 1e6 measured speed, detail::sampled_rotors()); the model stood in.
  std::uint8_t telemetry_missing = 0u;
  /// With ESC telemetry: the replies' delay in use [update steps], the configured one or, with
  /// FaultEstimatorParams::identify_telemetry_delay, the identified one.
  std::uint8_t telemetry_delay_steps = 0u;
  std::uint8_t detected = 0u;                       ///< threshold + hysteresis + persistence
  std::uint8_t complete_loss = 0u;                  ///< theta at the top of Theta or speed ~ 0
  std::uint8_t low_confidence = 0u;                 ///< drag part (or theta) below min_confidence
  bool unequal_loss = false;                        ///< thrust and drag lost unequally (theory.md §11.7)
  bool authority_exceeded = false;                  ///< thrust or roll/pitch demand not allocated
  bool yaw_limited = false;                         ///< yaw demand not allocated
};

namespace detail {

/// The point t = p + x0 n0 + x1 n1 nearest 0 with t >= 0 (each entry to -1e-4, the rounding
/// of an active constraint): min |t|^2, a convex QP in the two unknowns x (docs/theory.md
/// §11.7). With G = [n0 n1]^T [n0 n1] positive definite it is strictly convex, so its one KKT
/// point is the minimum: the unconstrained minimum u when it is feasible, else the first
/// feasible point with one constraint i active where u violates i (its multiplier is then
/// positive), else the feasible vertex of two active constraints of least |t|. Returns false
/// (t unchanged) when G is singular or not finite, or no candidate is feasible.
template <typename Scalar>
[[nodiscard]] inline bool nearest_non_negative(const Vec4<Scalar>& p, const Vec4<Scalar>& n0, const Vec4<Scalar>& n1,
                                               Vec4<Scalar>& t) noexcept {
  const Scalar g00 = n0.squaredNorm(), g01 = n0.dot(n1), g11 = n1.squaredNorm();
  const Scalar det = g00 * g11 - g01 * g01;
  if (!(det > Scalar(0)) || !std::isfinite(det)) return false;
  const Scalar inv_det = Scalar(1) / det;
  const Scalar b0 = -n0.dot(p), b1 = -n1.dot(p);
  Scalar best_cost = std::numeric_limits<Scalar>::infinity();
  // Candidate x: kept when feasible (a NaN fails both tests) and cheaper.
  const auto consider = [&](Scalar x0, Scalar x1) noexcept {
    Scalar cost = Scalar(0);
    Vec4<Scalar> c;
    for (int s = 0; s < 4; ++s) {
      c(s) = p(s) + x0 * n0(s) + x1 * n1(s);
      if (!(c(s) >= Scalar(-1e-4))) return false;
      cost += c(s) * c(s);
    }
    if (!(cost < best_cost)) return true;
    best_cost = cost;
    t = c;
    return true;
  };
  const Scalar u0 = (g11 * b0 - g01 * b1) * inv_det, u1 = (g00 * b1 - g01 * b0) * inv_det;
  if (consider(u0, u1)) return true;
  // One active constraint: x = u + G^-1 a_i lambda with a_i . x = -p_i, a_i = (n0_i, n1_i);
  // the multiplier is 2 lambda, positive exactly where u violates constraint i.
  for (int i = 0; i < 4; ++i) {
    const Scalar a0 = n0(i), a1 = n1(i);
    const Scalar h0 = (g11 * a0 - g01 * a1) * inv_det, h1 = (g00 * a1 - g01 * a0) * inv_det;
    const Scalar den = a0 * h0 + a1 * h1;
    const Scalar violation = -p(i) - a0 * u0 - a1 * u1;
    if (den > Scalar(0) && violation > Scalar(0)) {
      const Scalar lambda = violation / den;
      if (consider(u0 + lambda * h0, u1 + lambda * h1)) return true;
    }
  }
  // Two active constraints i, k: the vertex a_i . x = -p_i, a_k . x = -p_k.
  for (int i = 0; i < 4; ++i) {
    const Scalar a0 = n0(i), a1 = n1(i);
    for (int k = i + 1; k < 4; ++k) {
      const Scalar d = a0 * n1(k) - a1 * n0(k);
      if (std::abs(d) <= Scalar(1e-6) * (std::abs(a0 * n1(k)) + std::abs(a1 * n0(k)))) continue;
      const Scalar inv_d = Scalar(1) / d;
      (void)consider((p(k) * a1 - p(i) * n1(k)) * inv_d, (p(i) * n0(k) - p(k) * a0) * inv_d);
    }
  }
  return best_cost < std::numeric_limits<Scalar>::infinity();
}

}  // namespace detail

/// The estimator. Invariants: parameters inside their box, covariance symmetric with each
/// variance in [0, prior]; every output finite; no heap.
template <typename Scalar>
class FaultEstimator {
 public:
  static constexpr int kMaxParams = 12;
  using Vec = Vec4<Scalar>;
  using ParamVec = Eigen::Matrix<Scalar, kMaxParams, 1>;
  using ParamMat = Eigen::Matrix<Scalar, kMaxParams, kMaxParams>;
  // Parameter layout: [0, 4) theta_alpha, 4 c, [5, 8) b (normalised), [8, 12) theta_beta.
  static constexpr int kScale = 4;
  static constexpr int kBias = 5;
  static constexpr int kThetaBeta = 8;

  /// @param vehicle VehicleParams::validate() (every field, as the laws require).
  /// @param mixer healthy M (mixer.hpp), finite; its rows give the row references below.
  /// @param params FaultEstimatorParams::validate().
  /// Invalid configuration (any of the three) is refused, never replaced (docs/design.md
  /// §10): status() reports bad_params, update() and update_measured() change nothing and
  /// return bad_params, and report() stays the default FaultReport (theta 0, confidence 0,
  /// nothing detected, c = 1, zero bias, time 0); parameters(), covariance(), measured and
  /// model wrench and hover_omega_sq() are zero except c = 1 (row_reference() is ones).
  /// params() returns the settings as given, for logs.
  FaultEstimator(const VehicleParams<Scalar>& vehicle, const Mat4<Scalar>& mixer,
                 const FaultEstimatorParams<Scalar>& params = {}) noexcept
      : params_(params), mixer_(mixer) {
    const bool mixer_ok = all_finite(mixer);
    if (!mixer_ok || !is_valid(params.validate()) || !is_valid(vehicle.validate())) {
      status_ = Status::bad_params;
      if (!mixer_ok) mixer_.setZero();
      inertia_kgm2_.setZero();
      mass_kg_ = Scalar(0);
      hover_w_ = Scalar(0);
    } else {
      set_model(vehicle);
      blend_.delay_steps = params.telemetry_delay_steps;
      blend_.identify_delay = params.identify_telemetry_delay;
    }
    // Thrust and yaw columns of M^-1: the directions of theta the roll and pitch rows do not
    // see (docs/theory.md §11.7). A singular mixer leaves them zero: no isolation.
    const Mat4<Scalar> inverse = mixer_.inverse();
    if (all_finite(inverse) && !refused()) {
      null_thrust_ = inverse.col(0);
      null_yaw_ = inverse.col(3);
    }
    reset();
  }

  /// One sample. gyro and specific force of this instant, the squared speeds applied from
  /// now until the next sample (post-saturation), dt since the previous sample, and the
  /// allocation's status bits (for authority_exceeded / yaw_limited).
  /// Non-finite input or a bad dt: nothing changes (Status::estimator_held or bad_dt).
  /// Refused configuration: nothing changes, bad_params.
  Status update(const Vec3<Scalar>& gyro_rad_s, const Vec3<Scalar>& specific_force_mps2,
                const Vec& applied_omega_sq, Scalar dt_s, Status allocation_status = Status::ok) noexcept {
    return update_impl(gyro_rad_s, specific_force_mps2, applied_omega_sq, nullptr, dt_s, allocation_status);
  }

  /// Either of the two: measured_speed null is update(), else update_measured() with it (one
  /// call site for a caller whose telemetry comes and goes).
  Status update(const Vec3<Scalar>& gyro_rad_s, const Vec3<Scalar>& specific_force_mps2, const Vec& applied_omega_sq,
                const Vec* measured_speed, Scalar dt_s, Status allocation_status = Status::ok) noexcept {
    return update_impl(gyro_rad_s, specific_force_mps2, applied_omega_sq, measured_speed, dt_s, allocation_status);
  }

  /// The same with measured rotor speeds (ESC telemetry) of this instant [unit of rho].
  Status update_measured(const Vec3<Scalar>& gyro_rad_s, const Vec3<Scalar>& specific_force_mps2,
                         const Vec& applied_omega_sq, const Vec& measured_speed, Scalar dt_s,
                         Status allocation_status = Status::ok) noexcept {
    return update_impl(gyro_rad_s, specific_force_mps2, applied_omega_sq, &measured_speed, dt_s, allocation_status);
  }

  /// Healthy estimates, prior covariance, filters and detection cleared (refused
  /// configuration: the refused state of the constructor, no settings read).
  void reset() noexcept {
    p_.setZero();
    p_(kScale) = Scalar(1);
    cov_.setZero();
    if (refused()) {
      clear_state();
      return;
    }
    for (int i = 0; i < parameter_count(); ++i) cov_(i, i) = prior_var(i);
    // Prior toward healthy: at take-off the faults start with a small variance, so what the
    // model gets wrong from the start goes into the nuisances (docs/theory.md §11.4).
    for (int i = 0; i < 4; ++i) {
      cov_(i, i) = params_.fault_initial_std * params_.fault_initial_std;
      if (independent()) cov_(kThetaBeta + i, kThetaBeta + i) = cov_(i, i);
    }
    clear_state();
    fill_report();
  }

  [[nodiscard]] const FaultReport<Scalar>& report() const noexcept { return report_; }
  /// With telemetry, per rotor: the fraction of its squared speed by which its last reply fell
  /// below the lowest speed a motor of any admitted lag (motor time constants times [1/8, 8])
  /// could have; above 0, a motor that cannot follow its command. 0 without telemetry
  /// (docs/theory.md §11.24).
  [[nodiscard]] const Vec& speed_shortfall() const noexcept { return shortfall_; }
  /// Raw parameter vector (layout above) and its covariance, for analysis.
  [[nodiscard]] const ParamVec& parameters() const noexcept { return p_; }
  [[nodiscard]] const ParamMat& covariance() const noexcept { return cov_; }
  [[nodiscard]] Status status() const noexcept { return status_; }
  [[nodiscard]] const FaultEstimatorParams<Scalar>& params() const noexcept { return params_; }
  [[nodiscard]] bool independent() const noexcept { return params_.model == FaultModel::independent; }
  [[nodiscard]] int parameter_count() const noexcept { return independent() ? 12 : 8; }
  /// True once a sample has been accepted (filters initialised).
  [[nodiscard]] bool started() const noexcept { return started_; }
  /// The next sample re-initialises the filters (a gap in the data, e.g. a clipped gyro); the
  /// parameters wait until the filters have settled again. Estimates and covariance are kept.
  void interrupt() noexcept { filters_ready_ = false; }
  /// True when the filtered signals are valid (started, filters settled).
  [[nodiscard]] bool ready() const noexcept { return started_ && filters_ready_ && settle_left_s_ <= Scalar(0); }
  /// Measurement noise variance of the four normalised rows in use (docs/theory.md §11.8).
  [[nodiscard]] const Vec& noise_variance() const noexcept { return noise_var_; }
  /// Normalised innovation squared of the last accepted sample (4 rows, prior covariance).
  [[nodiscard]] Scalar innovation_squared() const noexcept { return last_nis_; }
  /// True while the filter settles after a parameter jump (docs/theory.md §11.20): the
  /// estimate is moving to the new fault, and c and b are held.
  [[nodiscard]] bool settling_after_jump() const noexcept { return report_.time_s < hold_until_s_; }

  /// Filtered measured wrench rows (-m f_z, J omega_dot + omega x J omega) [N, N m].
  [[nodiscard]] Vec measured_wrench() const noexcept {
    Vec y;
    y(0) = -mass_kg_ * filt_(kChanForce);
    for (int i = 0; i < 3; ++i) {
      y(1 + i) = inertia_kgm2_(i) * filt_rate_(kChanGyro + i) + filt_(kChanGyroscopic + i);
    }
    return y;
  }
  /// Filtered squared speeds the rotors had (same filter as measured_wrench).
  [[nodiscard]] Vec filtered_omega_sq() const noexcept { return filt_.template segment<4>(kChanSpeed); }
  /// With telemetry: the low-passed model-minus-measured squared speed d the regressor adds to
  /// the measured speeds (docs/theory.md §11.10); zero until telemetry arrives.
  [[nodiscard]] const Vec& speed_deficit_omega_sq() const noexcept { return blend_.deficit; }
  /// Modelled filtered wrench for effectiveness (eta_alpha, eta_beta) with the estimated
  /// nuisances: (c M_0 diag(eta_a) W_f, M_tau diag(eta) W_f + b) [N, N m].
  [[nodiscard]] Vec model_wrench(const Vec& eta_alpha, const Vec& eta_beta) const noexcept {
    const Vec wf = filtered_omega_sq();
    const Vec wa = eta_alpha.cwiseProduct(wf);
    Vec h;
    h(0) = p_(kScale) * mixer_.row(0).dot(wa);
    h(1) = mixer_.row(1).dot(wa) + p_(kBias) * row_ref_(1);
    h(2) = mixer_.row(2).dot(wa) + p_(kBias + 1) * row_ref_(2);
    h(3) = mixer_.row(3).dot(eta_beta.cwiseProduct(wf)) + p_(kBias + 2) * row_ref_(3);
    return h;
  }
  /// The collective thrust scale for a thrust row M_0 diag(1 - theta) (e.g. estimates clamped
  /// into Theta, as the report's and a law's are): the filter's modelled thrust
  /// c M_0 diag(1 - theta_alpha_hat) W_f over M_0 diag(1 - theta) W_f, in [scale_min, scale_max];
  /// c while that thrust is not positive (no data). docs/theory.md §11.13.
  [[nodiscard]] QUADFTC_NOINLINE Scalar thrust_scale_for(const Vec& theta) const noexcept {
    const Vec wf = filtered_omega_sq();
    const Scalar given = mixer_.row(0).dot((Vec::Ones() - theta).cwiseProduct(wf));
    if (!(given > Scalar(0))) return p_(kScale);  // false for NaN
    const Scalar fit = p_(kScale) * mixer_.row(0).dot((Vec::Ones() - p_.template head<4>()).cwiseProduct(wf));
    return detail::clamp_branchless(fit / given, params_.scale_min, params_.scale_max);
  }
  /// References the rows are normalised by: m g for thrust, max_s |M_is| W_hover for torques.
  [[nodiscard]] const Vec& row_reference() const noexcept { return row_ref_; }
  /// Squared speed of hover with healthy rotors: m g / sum_s M_0s.
  [[nodiscard]] Scalar hover_omega_sq() const noexcept { return hover_w_; }

 private:
  // Filter channels: gyro (3), gyroscopic term omega x J omega (3), W (4), f_z (1).
  static constexpr int kChanGyro = 0;
  static constexpr int kChanGyroscopic = 3;
  static constexpr int kChanSpeed = 6;
  static constexpr int kChanForce = 10;
  static constexpr int kChannels = 11;
  using ChanVec = Eigen::Matrix<Scalar, kChannels, 1>;

  [[nodiscard]] bool refused() const noexcept { return has(status_, Status::bad_params); }

  // Filters, speed model, detection and report cleared (reset(), both ways).
  void clear_state() noexcept {
    filt_.setZero();
    filt_rate_.setZero();
    input_prev_.setZero();
    speed_model_.setZero();
    command_prev_.setZero();
    slow_floor_.setZero();
    shortfall_.setZero();
    blend_.reset();
    // The configured delay again (an identified one is relearnt); in range even when refused.
    const int delay = params_.telemetry_delay_steps;
    blend_.delay_steps = delay < 0 ? 0 : (delay > detail::SpeedBlend<Scalar>::kMaxDelaySteps ? 0 : delay);
    if (lag_scale_used_ != Scalar(1)) cached_dt_ = Scalar(-1);
    lag_scale_used_ = Scalar(1);
    started_ = false;
    filters_ready_ = false;
    settle_left_s_ = Scalar(0);  // the correction interval's sums restart with the filters
    above_s_.setZero();
    below_s_.setZero();
    unequal_ = false;
    isolated_ = false;
    noisy_ = false;
    closed_since_s_ = Scalar(-1);
    report_due_ = false;
    noise_floor_(0) = params_.thrust_noise_std * params_.thrust_noise_std;
    noise_floor_.template tail<3>().setConstant(params_.torque_noise_std * params_.torque_noise_std);
    noise_var_ = noise_floor_;
    report_ = FaultReport<Scalar>{};
    report_.telemetry_delay_steps = static_cast<std::uint8_t>(blend_.delay_steps);
    time_carry_ = Scalar(0);
    anchor_count_ = 0;
    jump_sum_ = Scalar(0);
    hold_until_s_ = Scalar(-1);
  }

  // Rigid body and row references from a validated vehicle and a finite mixer.
  void set_model(const VehicleParams<Scalar>& vehicle) noexcept {
    mass_kg_ = vehicle.mass_kg;
    const Scalar g = vehicle.gravity_mps2;
    inertia_kgm2_ = Vec3<Scalar>(vehicle.inertia_kgm2[0], vehicle.inertia_kgm2[1], vehicle.inertia_kgm2[2]);
    const Scalar thrust_sum = mixer_.row(0).sum();
    hover_w_ = thrust_sum > Scalar(0) ? mass_kg_ * g / thrust_sum : Scalar(1);
    row_ref_(0) = mass_kg_ * g;
    for (int i = 1; i < 4; ++i) {
      const Scalar r = mixer_.row(i).cwiseAbs().maxCoeff() * hover_w_;
      row_ref_(i) = r > Scalar(0) ? r : Scalar(1);
    }
  }

  // Trapezoidal discretisation of x'' = wn^2 (u - x) - 2 zeta wn x' for step h:
  // s+ = Ad s + bd (u + u_prev), s = (x, x').
  void cache_filter(Scalar h) noexcept {
    if (h == cached_dt_) return;
    cached_dt_ = h;
    const Scalar wn = Scalar(2) * Constants<Scalar>::pi() * params_.filter_natural_hz;
    const Scalar a21 = -wn * wn;
    const Scalar a22 = Scalar(-2) * params_.filter_damping * wn;
    const Scalar k = h / Scalar(2);
    // L = I - k A = [1, -k; -k a21, 1 - k a22], R = I + k A.
    const Scalar l11 = Scalar(1), l12 = -k, l21 = -k * a21, l22 = Scalar(1) - k * a22;
    const Scalar det = l11 * l22 - l12 * l21;
    const Scalar i11 = l22 / det, i12 = -l12 / det, i21 = -l21 / det, i22 = l11 / det;
    const Scalar r11 = Scalar(1), r12 = k, r21 = k * a21, r22 = Scalar(1) + k * a22;
    ad11_ = i11 * r11 + i12 * r21;
    ad12_ = i11 * r12 + i12 * r22;
    ad21_ = i21 * r11 + i22 * r21;
    ad22_ = i21 * r12 + i22 * r22;
    // B = (0, wn^2): bd = L^-1 B k
    bd1_ = i12 * wn * wn * k;
    bd2_ = i22 * wn * wn * k;
    const Scalar tu = params_.motor_time_constant_up_s;
    const Scalar td = params_.motor_time_constant_down_s;
    nominal_gain_up_ = tu > Scalar(0) ? Scalar(1) - std::exp(-h / tu) : Scalar(1);
    nominal_gain_down_ = td > Scalar(0) ? Scalar(1) - std::exp(-h / td) : Scalar(1);
    gain_up_ = nominal_gain_up_;
    gain_down_ = nominal_gain_down_;
    if (lag_scale_used_ != Scalar(1)) {  // telemetry: the identified lag (docs/theory.md §11.10)
      gain_up_ = tu > Scalar(0) ? Scalar(1) - std::exp(-h / (tu * lag_scale_used_)) : Scalar(1);
      gain_down_ = td > Scalar(0) ? Scalar(1) - std::exp(-h / (td * lag_scale_used_)) : Scalar(1);
    }
    gain_deficit_ = Scalar(1) - std::exp(-h / params_.speed_deficit_time_s);
    // The slowest spin-up and the fastest spin-down the lag identification admits
    // (docs/theory.md §11.24).
    constexpr Scalar kSlowest = Scalar(detail::SpeedBlend<Scalar>::kLagScaleMax);
    constexpr Scalar kFastest = Scalar(detail::SpeedBlend<Scalar>::kLagScaleMin);
    floor_gain_up_ = tu > Scalar(0) ? Scalar(1) - std::exp(-h / (tu * kSlowest)) : Scalar(1);
    floor_gain_down_ = td > Scalar(0) ? Scalar(1) - std::exp(-h / (td * kFastest)) : Scalar(1);
  }

  Status update_impl(const Vec3<Scalar>& gyro, const Vec3<Scalar>& force, const Vec& applied, const Vec* measured,
                     Scalar dt_s, Status allocation_status) noexcept {
    if (refused()) return Status::bad_params;
    if (!(dt_s > Scalar(0) && dt_s <= params_.max_dt_s)) return Status::bad_dt;  // NaN fails too
    if (!detail::all_finite_sum(gyro) || !detail::all_finite_sum(force) || !detail::all_finite_sum(applied)) {
      return Status::estimator_held;
    }
    // Telemetry: a rotor whose reply did not arrive (negative, non-finite, above 1e6) has the
    // model's speed this step (docs/theory.md §11.10, "Missing replies").
    const std::uint8_t sampled = measured != nullptr ? detail::sampled_rotors(*measured) : std::uint8_t{0u};
    report_.telemetry_missing = measured != nullptr ? static_cast<std::uint8_t>(~sampled & 0xFu) : std::uint8_t{0u};
    cache_filter(dt_s);
    Vec command;
    QUADFTC_UNROLL4
    for (int s = 0; s < 4; ++s) command(s) = detail::sqrt_non_negative(detail::max_of(applied(s), Scalar(0)));
    // Speeds at this instant: the model driven by the command held over the last step.
    // With a zero time constant the speed jumps to the held command at the start of the
    // interval: the trapezoid then sees the held value at both ends (no half-sample delay).
    Vec interval_start = speed_model_;
    if (!started_) {
      speed_model_ = command;
    } else {
      const Scalar up = gain_up_, down = gain_down_;  // locals: not reloaded after each store
      QUADFTC_UNROLL4
      for (int s = 0; s < 4; ++s) {
        const Scalar e = command_prev_(s) - speed_model_(s);
        const Scalar gain = e > Scalar(0) ? up : down;
        if (gain >= Scalar(1)) interval_start(s) = command_prev_(s);
        speed_model_(s) += gain * e;
      }
    }
    Vec w = speed_model_.cwiseAbs2();
    if (measured != nullptr) {
      w = use_telemetry(*measured, sampled, w, dt_s);
    } else {
      shortfall_.setZero();  // no replies this step: no shortfall (§11.24)
    }
    command_prev_ = command;
    ChanVec u;
    u.template segment<3>(kChanGyro) = gyro;
    u.template segment<3>(kChanGyroscopic) = gyro.cross(inertia_kgm2_.cwiseProduct(gyro));
    u.template segment<4>(kChanSpeed) = w;
    u(kChanForce) = force.z();
    if (!started_ || !filters_ready_) {
      filt_ = u;
      filt_rate_.setZero();
      input_prev_ = u;
      started_ = true;
      filters_ready_ = true;
      // A correction interval spans no gap: its sums restart with the filters. (The same
      // four lines as in accumulate(): a shared helper changed GCC's inlining of the EKF's
      // Eigen loops and moved 696 B into the firmware's ITCM, firmware/stm32f722/README.md.)
      pending_dt_ = Scalar(0);
      pending_steps_ = 0;
      wrench_sum_.setZero();
      speed_sum_.setZero();
      // A filter started at rest needs a few time constants 1 / (zeta wn) to match the signals.
      settle_left_s_ = Scalar(4) / (params_.filter_damping * Scalar(2) * Constants<Scalar>::pi() * params_.filter_natural_hz);
    } else {
      if (measured == nullptr) input_prev_.template segment<4>(kChanSpeed) = interval_start.cwiseAbs2();
      // One loop over the channels, the coefficients in locals (the stores to the channels
      // would otherwise reload them every channel).
      const Scalar a11 = ad11_, a12 = ad12_, a21 = ad21_, a22 = ad22_, b1 = bd1_, b2 = bd2_;
      for (int c = 0; c < kChannels; ++c) {
        const Scalar sum = u(c) + input_prev_(c);
        const Scalar x = filt_(c);
        const Scalar rate = filt_rate_(c);
        filt_(c) = a11 * x + a12 * rate + b1 * sum;
        filt_rate_(c) = a21 * x + a22 * rate + b2 * sum;
        input_prev_(c) = u(c);
      }
    }
    // The correction every correction_interval-th step, with the time since the last one
    // (docs/theory.md §11.11). The report is refilled from the estimates every step at N = 1;
    // at N > 1 on the step after each correction, so that no step pays for both.
    const bool decimated = params_.correction_interval > 1;
    bool corrected = false;
    if (settle_left_s_ > Scalar(0)) {
      settle_left_s_ -= dt_s;
    } else {
      // One call site of estimate() (two would be two inlined copies of the EKF).
      Vec y = measured_wrench();
      Vec wf = filtered_omega_sq();
      Scalar interval_s = dt_s;
      Scalar per_sample = Scalar(1);  // 1 / correction_interval, from accumulate()
      corrected = !decimated || accumulate(y, wf, interval_s, per_sample);
      if (corrected) estimate(interval_s, y, wf, per_sample);
    }
    // Compensated sum (Kahan): a plain float sum of 1 ms steps is 0.31 s ahead after 180 s and
    // 0.52 s after 600 s, and detect_time_s with it.
    const Scalar step = dt_s - time_carry_;
    const Scalar now = report_.time_s + step;
    time_carry_ = (now - report_.time_s) - step;
    report_.time_s = now;
    const bool refill = !decimated || report_due_;
    report_due_ = decimated && corrected;
    detect(measured, sampled, dt_s, refill);
    report_.authority_exceeded = has(allocation_status, Status::thrust_reduced | Status::roll_pitch_reduced);
    report_.yaw_limited = has(allocation_status, Status::yaw_reduced);
    return report_.telemetry_missing != 0u ? Status::telemetry_missing : Status::ok;
  }

  // Scalar measurement y = h + H^T (p_true - p) + noise with variance r: one EKF row update
  // over the first n parameters (hold: c and b not updated, docs/theory.md §11.20).
  void row_update(const ParamVec& hrow, Scalar innovation, Scalar r, int n, bool hold) noexcept {
    ParamVec ph = ParamVec::Zero();
    for (int i = 0; i < n; ++i) {
      Scalar acc = Scalar(0);
      for (int j = 0; j < n; ++j) acc += cov_(i, j) * hrow(j);
      ph(i) = acc;
    }
    Scalar s = r;
    for (int i = 0; i < n; ++i) s += hrow(i) * ph(i);
    if (!(s > Scalar(0)) || !std::isfinite(s)) return;
    const Scalar inv_s = Scalar(1) / s;
    const auto held = [hold](int i) noexcept { return hold && i >= kScale && i < kBias + 3; };
    for (int i = 0; i < n; ++i) {
      if (!held(i)) p_(i) += ph(i) * inv_s * innovation;
      for (int j = 0; j < n; ++j) {
        if (!(held(i) && held(j))) cov_(i, j) -= ph(i) * ph(j) * inv_s;
      }
    }
  }

  // The common mode's anchor (docs/theory.md §11.12, §11.14): the pseudo-measurement
  // h^T theta_alpha = target, an EKF row update with H = (h, 0, ...) and variance
  // std^2 per_sample. h = e_k for the smallest theta_alpha_k (at least one rotor healthy,
  // std common_mode_std), or (1/4, 1/4, 1/4, 1/4) with target 0 while an unequal loss is
  // isolated (unequal_common_mode_std). hold: c and b not updated (§11.20).
  QUADFTC_NOINLINE void anchor_common_mode(Scalar per_sample, int n, bool hold) noexcept {
    Scalar h[4] = {Scalar(0.25), Scalar(0.25), Scalar(0.25), Scalar(0.25)};
    Scalar std_dev = params_.unequal_common_mode_std;
    Scalar target = Scalar(0);
    if (!unequal_) {
      int k = 0;
      for (int s = 1; s < 4; ++s) k = p_(s) < p_(k) ? s : k;
      for (int s = 0; s < 4; ++s) h[s] = s == k ? Scalar(1) : Scalar(0);
      std_dev = params_.common_mode_std;
      // The smallest of three unbiased estimates of zero lies 0.846 of their std below it
      // (docs/theory.md §11.14); the filter's own std of theta_k stands for theirs.
      target = Scalar(-0.846) * std::sqrt(cov_(k, k) > Scalar(0) ? cov_(k, k) : Scalar(0));
    }
    Scalar ph[kMaxParams];
    for (int i = 0; i < n; ++i) ph[i] = h[0] * cov_(i, 0) + h[1] * cov_(i, 1) + h[2] * cov_(i, 2) + h[3] * cov_(i, 3);
    // cppcheck-suppress uninitvar ; n = parameter_count() is 8 or 12, so the loop set ph[0..3]
    const Scalar s = std_dev * std_dev * per_sample + h[0] * ph[0] + h[1] * ph[1] + h[2] * ph[2] + h[3] * ph[3];
    if (!(s > Scalar(0) && s <= std::numeric_limits<Scalar>::max())) return;
    const Scalar inv_s = Scalar(1) / s;
    const Scalar gain = (target - (h[0] * p_(0) + h[1] * p_(1) + h[2] * p_(2) + h[3] * p_(3))) * inv_s;
    const auto held = [hold](int i) noexcept { return hold && i >= kScale && i < kBias + 3; };
    for (int i = 0; i < n; ++i) {
      if (!held(i)) p_(i) += ph[i] * gain;
    }
    for (int j = 0; j < n; ++j) {  // P -= P H H^T P / s on the upper triangle, mirrored
      const Scalar a = ph[j] * inv_s;
      const int rows = held(j) ? kScale : j + 1;  // the held block of c and b stays
      for (int i = 0; i < rows; ++i) {
        const Scalar v = cov_(i, j) - a * ph[i];
        cov_(i, j) = v;
        cov_(j, i) = v;
      }
    }
  }

  // H_row . v for a row's sparse Jacobian (see estimate()): the four fault entries at
  // theta_at, then kScale + row (row 0: c, coefficient extra0; rows 1-3: the bias, whose
  // coefficient 1 is exact and not multiplied).
  template <int Row>
  // cppcheck-suppress unusedPrivateFunction ; called as h_dot<k>(...) by estimate() (template)
  [[nodiscard]] static Scalar h_dot(const Scalar (&theta_h)[4][4], Scalar extra0, const Scalar* v,
                                    int yaw_theta) noexcept {
    const Scalar* t = Row == 3 ? v + yaw_theta : v;
    const Scalar theta = theta_h[Row][0] * t[0] + theta_h[Row][1] * t[1] + theta_h[Row][2] * t[2] +
                         theta_h[Row][3] * t[3];
    if constexpr (Row == 0) {
      return theta + extra0 * v[kScale];
    } else {
      return theta + v[kScale + Row];
    }
  }

  // One correction of the EKF (docs/theory.md §11.4) over the first n parameters (n = 8:
  // coupled, n = 12: independent), from the filtered wrench rows y and squared speeds wf (their
  // means over the correction interval, §11.11; per_sample = 1 / correction_interval, 1 when
  // they are this step's own). Row k of the normalised model has the Jacobian
  //   H_k = theta_h[k] on the four fault entries (theta_alpha; the yaw row of the independent
  //   model: theta_beta; the yaw row's with their mean removed, §11.12), extra0 (row 0, at c)
  //   or 1 (rows 1-3, at the bias b_(k-1)), zero elsewhere. The torque rows (1-3) are linear
  // in p, so their Jacobians do not depend on p, and row 0 (bilinear in c and theta) comes
  // first: the sequential scalar updates
  // k = 0..3 all use the Jacobians of the innovation check, at the p of the sample's start.
  // With g_j = P_(j-1) H_j (P_(j-1): the covariance after rows < j, P_(-1) the prior),
  // s_j = H_j . g_j + r_j, f_jk = (H_k . g_j) / s_j, the sequential updates are exactly
  //   g_k     = P_(-1) H_k - sum_(j<k) f_jk g_j
  //   e_k     = e_k(p_start) - sum_(j<k) f_jk e_j       (innovation at the updated p: linear)
  //   p      += sum_k g_k e_k / s_k
  //   P_3     = P_(-1) - sum_k g_k g_k^T / s_k          (one pass over the upper triangle)
  // so the update pass needs no product with P beyond the check pass's P H_k, and P and p are
  // written once. A row with a non-positive or non-finite s is skipped (g_k, f_k. zero), as
  // before. Same result as row-by-row updates up to float rounding.
  void estimate(Scalar dt_s, const Vec& y, const Vec& wf, Scalar per_sample) noexcept {
    const int n = parameter_count();
    const int yaw_theta = independent() ? kThetaBeta : 0;  // fault entries of the yaw row
    const bool walking = report_.time_s >= params_.startup_s;
    if (walking) {
      const Scalar fault_walk = params_.fault_walk_std * params_.fault_walk_std * dt_s;
      const Scalar bias_walk = params_.bias_walk_std * params_.bias_walk_std * dt_s;
      for (int s = 0; s < 4; ++s) cov_(s, s) += fault_walk;
      cov_(kScale, kScale) += params_.scale_walk_std * params_.scale_walk_std * dt_s;
      for (int i = kBias; i < kBias + 3; ++i) cov_(i, i) += bias_walk;
      for (int i = kThetaBeta; i < n; ++i) cov_(i, i) += fault_walk;
    } else {
      // Start-up: the nuisances (c, b) forget at once (their variance back to the prior
      // every sample), so they follow the transients of take-off and settle when it ends.
      for (int i = kScale; i < kBias + 3; ++i) {
        cov_.row(i).setZero();
        cov_.col(i).setZero();
        cov_(i, i) = prior_var(i);
      }
    }
    const Scalar r[4] = {noise_var_(0), noise_var_(1), noise_var_(2), noise_var_(3)};
    // The row variances of the update: one correction stands for correction_interval samples
    // (docs/theory.md §11.11). The innovation check and the noise learning keep r: the
    // innovation's own variance does not depend on how often it is read.
    const Scalar r_update[4] = {r[0] * per_sample, r[1] * per_sample, r[2] * per_sample, r[3] * per_sample};
    // Jacobians and innovations e = (y - h) / ref at the current p. With
    // theta_h[k][s] = -M_ks W_s / ref_k (times c for row 0) the model rows are
    // c M_0 . (eta_a W) / ref_0 = c extra0 and -theta_h[k] . eta + b_k.
    Scalar theta_h[4][4];
    Scalar e[4];
    const Vec eta_a = Vec::Ones() - p_.template head<4>();
    const Scalar inv_ref0 = Scalar(1) / row_ref_(0);
    QUADFTC_UNROLL4
    for (int s = 0; s < 4; ++s) theta_h[0][s] = -p_(kScale) * mixer_(0, s) * wf(s) * inv_ref0;
    const Scalar extra0 = mixer_.row(0).dot(eta_a.cwiseProduct(wf)) * inv_ref0;
    e[0] = y(0) * inv_ref0 - p_(kScale) * extra0;
    const Vec eta_yaw = independent() ? Vec(Vec::Ones() - p_.template segment<4>(kThetaBeta)) : eta_a;
    for (int row = 1; row < 4; ++row) {
      const Scalar inv_ref = Scalar(1) / row_ref_(row);
      QUADFTC_UNROLL4
      for (int s = 0; s < 4; ++s) theta_h[row][s] = -mixer_(row, s) * wf(s) * inv_ref;
      const Vec& eta = row == 3 ? eta_yaw : eta_a;
      e[row] = y(row) * inv_ref + theta_h[row][0] * eta(0) + theta_h[row][1] * eta(1) + theta_h[row][2] * eta(2) +
               theta_h[row][3] * eta(3) - p_(kBias + row - 1);
    }
    // The yaw row does not see the common mode of its fault entries (docs/theory.md §11.12):
    // its Jacobian along it is the rotors' net yaw torque, which in flight without a yaw
    // manoeuvre is the loops' response to the sensor noise, and a gain learnt from that is
    // biased. The innovation above keeps the full model.
    const Scalar yaw_mean = (theta_h[3][0] + theta_h[3][1] + theta_h[3][2] + theta_h[3][3]) * Scalar(0.25);
    QUADFTC_UNROLL4
    for (int s = 0; s < 4; ++s) theta_h[3][s] -= yaw_mean;
    // The innovation check and the noise learning read this step's innovations, not the
    // interval's mean: the mean's variance is not the per-sample one the rows' variances
    // stand for (it is smaller, and by a different factor for each row), and learning it
    // would reweigh the rows (docs/theory.md §11.11).
    Scalar e_check[4] = {e[0], e[1], e[2], e[3]};
    if (per_sample < Scalar(1)) {
      const Vec now = step_innovations(eta_a, eta_yaw);
      for (int k = 0; k < 4; ++k) e_check[k] = now(k);
    }
    // g[k] = P H_k, from columns theta_at(k) + s and kScale + k.
    Scalar g[4][kMaxParams];
    const bool coupled = !independent();
    for (int i = 0; i < n; ++i) {
      const Scalar q0 = cov_(i, 0), q1 = cov_(i, 1), q2 = cov_(i, 2), q3 = cov_(i, 3);
      g[0][i] = theta_h[0][0] * q0 + theta_h[0][1] * q1 + theta_h[0][2] * q2 + theta_h[0][3] * q3 +
                extra0 * cov_(i, kScale);
      g[1][i] = theta_h[1][0] * q0 + theta_h[1][1] * q1 + theta_h[1][2] * q2 + theta_h[1][3] * q3 + cov_(i, kBias);
      g[2][i] = theta_h[2][0] * q0 + theta_h[2][1] * q1 + theta_h[2][2] * q2 + theta_h[2][3] * q3 +
                cov_(i, kBias + 1);
      const Scalar y0 = coupled ? q0 : cov_(i, kThetaBeta), y1 = coupled ? q1 : cov_(i, kThetaBeta + 1);
      const Scalar y2 = coupled ? q2 : cov_(i, kThetaBeta + 2), y3 = coupled ? q3 : cov_(i, kThetaBeta + 3);
      g[3][i] = theta_h[3][0] * y0 + theta_h[3][1] * y1 + theta_h[3][2] * y2 + theta_h[3][3] * y3 +
                cov_(i, kBias + 2);
    }
    // Abrupt faults: when the innovations are far outside what the covariance explains
    // (normalised innovation squared above jump_threshold), the faults' variance is raised
    // by the jump variance, so the jump is attributed to the rotors and not to the slow
    // nuisances (docs/theory.md §11.4).
    const Scalar s0 = h_dot<0>(theta_h, extra0, g[0], yaw_theta) + r[0];
    const Scalar s1 = h_dot<1>(theta_h, extra0, g[1], yaw_theta) + r[1];
    const Scalar s2 = h_dot<2>(theta_h, extra0, g[2], yaw_theta) + r[2];
    const Scalar s3 = h_dot<3>(theta_h, extra0, g[3], yaw_theta) + r[3];
    const Scalar nis = e_check[0] * e_check[0] / s0 + e_check[1] * e_check[1] / s1 + e_check[2] * e_check[2] / s2 +
                       e_check[3] * e_check[3] / s3;
    last_nis_ = nis;
    // Measurement noise from the innovations (docs/theory.md §11.8): the average of
    // e_k^2 - H_k P H_k^T over the samples that are not jumps, kept in [nominal, max_scale nominal].
    if (nis <= params_.jump_threshold && params_.noise_adapt_time_s > Scalar(0)) {
      const Scalar a = clamp(dt_s / params_.noise_adapt_time_s, Scalar(0), Scalar(1));
      const Scalar top = params_.noise_max_scale;
      const Scalar sk[4] = {s0, s1, s2, s3};
      for (int k = 0; k < 4; ++k) {
        // e^2 - H P H^T - r = e^2 - s (r is the variance in use).
        const Scalar v = noise_var_(k) + a * (e_check[k] * e_check[k] - sk[k]);
        const Scalar floor = noise_floor_(k);
        noise_var_(k) = v > floor ? (v < top * floor ? v : top * floor) : floor;
      }
    }
    // Start-up: what the model gets wrong from take-off is the nuisances' (no jumps, no walk).
    // The jump test reads the innovations against the rows' noise, so it also waits until the
    // noise has been learnt for one averaging time after that window (docs/theory.md §11.19).
    const bool jumps_on = report_.time_s >= params_.startup_s + params_.noise_adapt_time_s;
    // Sustained jumps (§11.20): each correction adds its own sample's NIS (as the check
    // above, not weighted by the interval); a NaN NIS clears the sum.
    const Scalar evidence = jump_sum_ + (nis - params_.jump_drift);
    jump_sum_ = jumps_on && evidence > Scalar(0) ? evidence : Scalar(0);
    if (jumps_on && (nis > params_.jump_threshold || jump_sum_ > params_.jump_evidence)) {
      jump_sum_ = Scalar(0);
      // The synchronised filter's output still mixes data from before the jump until it has
      // settled; what it shows meanwhile is the fault's change, and the slow nuisances (c, b)
      // would keep what they learnt from it (their walk is slow). They are held for that
      // long (§11.20).
      hold_until_s_ = report_.time_s + filter_settling_s();
      // P + J (J: the jump on the fault variances), so g[k] += J H_k.
      const Scalar jump = params_.fault_jump_std * params_.fault_jump_std;
      for (int s = 0; s < 4; ++s) {
        cov_(s, s) += jump;
        if (!coupled) cov_(kThetaBeta + s, kThetaBeta + s) += jump;
        g[0][s] += jump * theta_h[0][s];
        g[1][s] += jump * theta_h[1][s];
        g[2][s] += jump * theta_h[2][s];
        g[3][yaw_theta + s] += jump * theta_h[3][s];
      }
    }
    // While c and b are held (§11.20) the rows update the faults alone, as a Schmidt
    // ("consider") filter: the gain on c and b is zero, their own covariance block stays, and
    // the cross-covariance and the faults' block are updated as usual (the Joseph form with
    // that gain, which keeps P positive semi-definite). Row j then moves the innovation of a
    // later row k by fh_jk e_j, fh_jk = f_jk less row k's bias entry of g_j / s_j, and the
    // nuisance entries of g_k are P_(k-1) H_k with fh in place of f. Without a hold fh = f.
    const bool hold = report_.time_s < hold_until_s_;
    // Sequential scalar updates (rows 0-3), each y = h + H (p_true - p) + noise.
    Scalar f[4][4];   // f[j][k] = (H_k . g_j) / s_j, j < k (set by row j)
    Scalar fh[4][4];  // f[j][k] without row k's nuisance entry while holding, else f[j][k]
    Scalar gain[4];   // e_j / s_j
    Scalar inv_s[4];
    const auto finish_row = [&](auto row_constant) noexcept {
      constexpr int k = decltype(row_constant)::value;
      for (int j = 0; j < k; ++j) e[k] -= fh[j][k] * e[j];
      if (k > 0) {
        // The fault entries with f, the nuisance entries (kScale..kBias+2) with fh.
        const auto reduce = [&](int lo, int hi, const Scalar(&c)[4][4]) noexcept {
          for (int i = lo; i < hi; ++i) {
            Scalar acc = g[k][i];
            for (int j = 0; j < k; ++j) acc -= c[j][k] * g[j][i];
            g[k][i] = acc;
          }
        };
        reduce(0, kScale, f);
        reduce(kScale, kBias + 3, fh);
        reduce(kBias + 3, n, f);
      }
      const Scalar s = h_dot<k>(theta_h, extra0, g[k], yaw_theta) + r_update[k];
      if (!(s > Scalar(0) && s <= std::numeric_limits<Scalar>::max())) {  // row skipped: no change from it
        inv_s[k] = Scalar(0);
        gain[k] = Scalar(0);
        for (int i = 0; i < n; ++i) g[k][i] = Scalar(0);
        for (int next = k + 1; next < 4; ++next) f[k][next] = fh[k][next] = Scalar(0);
        return;
      }
      inv_s[k] = Scalar(1) / s;
      gain[k] = e[k] * inv_s[k];
      if constexpr (k < 1) f[k][1] = h_dot<1>(theta_h, extra0, g[k], yaw_theta) * inv_s[k];
      if constexpr (k < 2) f[k][2] = h_dot<2>(theta_h, extra0, g[k], yaw_theta) * inv_s[k];
      if constexpr (k < 3) f[k][3] = h_dot<3>(theta_h, extra0, g[k], yaw_theta) * inv_s[k];
      // Rows 1-3 have their bias b_(next-1) with coefficient 1.
      const Scalar drop = hold ? inv_s[k] : Scalar(0);
      for (int next = k + 1; next < 4; ++next) fh[k][next] = f[k][next] - g[k][kBias + next - 1] * drop;
    };
    finish_row(std::integral_constant<int, 0>{});
    finish_row(std::integral_constant<int, 1>{});
    finish_row(std::integral_constant<int, 2>{});
    finish_row(std::integral_constant<int, 3>{});
    // While holding, c and b and their covariance block are left out (the g are the Schmidt
    // filter's, so the other blocks come out right).
    const auto step_p = [&](int lo, int hi) noexcept {
      for (int i = lo; i < hi; ++i) {
        p_(i) += g[0][i] * gain[0] + g[1][i] * gain[1] + g[2][i] * gain[2] + g[3][i] * gain[3];
      }
    };
    step_p(0, kScale);
    if (!hold) step_p(kScale, kBias + 3);
    step_p(kBias + 3, n);
    // P -= sum_k g_k g_k^T / s_k on the upper triangle, two columns at a time (n is even),
    // mirrored to the lower; while holding, the columns of c and b only above their block.
    for (int j = 0; j < n; j += 2) {
      const bool held_block = hold && j >= kScale && j < kBias + 3;
      const int rows = held_block ? kScale : j + 1;
      const Scalar a0 = g[0][j] * inv_s[0], a1 = g[1][j] * inv_s[1];
      const Scalar a2 = g[2][j] * inv_s[2], a3 = g[3][j] * inv_s[3];
      const Scalar b0 = g[0][j + 1] * inv_s[0], b1 = g[1][j + 1] * inv_s[1];
      const Scalar b2 = g[2][j + 1] * inv_s[2], b3 = g[3][j + 1] * inv_s[3];
      for (int i = 0; i < rows; ++i) {
        const Scalar g0 = g[0][i], g1 = g[1][i], g2 = g[2][i], g3 = g[3][i];
        const Scalar u = cov_(i, j) - a0 * g0 - a1 * g1 - a2 * g2 - a3 * g3;
        const Scalar w = cov_(i, j + 1) - b0 * g0 - b1 * g1 - b2 * g2 - b3 * g3;
        cov_(i, j) = u;
        cov_(j, i) = u;
        cov_(i, j + 1) = w;
        cov_(j + 1, i) = w;
      }
      if (held_block) continue;
      const Scalar g0 = g[0][j + 1], g1 = g[1][j + 1], g2 = g[2][j + 1], g3 = g[3][j + 1];
      cov_(j + 1, j + 1) -= b0 * g0 + b1 * g1 + b2 * g2 + b3 * g3;
    }
    if (!coupled) {
      ParamVec hrow;
      const Scalar rc = params_.coupling_std * params_.coupling_std * per_sample;
      for (int s = 0; s < 4; ++s) {
        hrow.setZero();
        hrow(kThetaBeta + s) = Scalar(1);
        hrow(s) = Scalar(-1);
        row_update(hrow, -(p_(kThetaBeta + s) - p_(s)), rc, n, hold);
      }
    }
    // The anchor is a slow prior (docs/theory.md §11.12): every kAnchorEvery-th correction,
    // with the information of the corrections since.
    if (++anchor_count_ >= kAnchorEvery) {
      anchor_count_ = 0;
      anchor_common_mode(per_sample / Scalar(kAnchorEvery), n, hold);
    }
    project(n);
  }

  // correction_interval > 1: adds this step to the interval's sums; on its last step replaces
  // (y, wf, h) by the interval's means and length, sets per_sample to 1 / correction_interval,
  // clears the sums and returns true.
  // The means, not the last sample: the torque rows' filtered omega_dot falls off only as
  // 1 / f above the filter's band, and sampling it every N-th step would alias that noise.
  QUADFTC_NOINLINE bool accumulate(Vec& y, Vec& wf, Scalar& h, Scalar& per_sample) noexcept {
    pending_dt_ += h;
    wrench_sum_ += y;
    speed_sum_ += wf;
    if (++pending_steps_ < params_.correction_interval) return false;
    const Scalar inv_steps = Scalar(1) / static_cast<Scalar>(pending_steps_);
    y = wrench_sum_ * inv_steps;
    wf = speed_sum_ * inv_steps;
    h = pending_dt_;
    per_sample = inv_steps;
    pending_dt_ = Scalar(0);
    pending_steps_ = 0;
    wrench_sum_.setZero();
    speed_sum_.setZero();
    return true;
  }

  // This step's normalised innovations (y - h) / ref at effectiveness (eta_a, eta_yaw), for a
  // decimated correction's check (estimate()). Out of line: only correction_interval > 1 needs it.
  [[nodiscard]] QUADFTC_NOINLINE Vec step_innovations(const Vec& eta_a, const Vec& eta_yaw) const noexcept {
    return (measured_wrench() - model_wrench(eta_a, eta_yaw)).cwiseQuotient(row_ref_);
  }

  // Parameters into the box (the faults into [-theta_max, theta_max]: a filter clamped at the
  // healthy bound would believe a value the data contradict and turn inconsistent; the
  // report projects onto Theta); each variance capped at its prior (row and column scaled, which
  // keeps P positive semi-definite and symmetric).
  void project(int n) noexcept {
    // Branch-free clamps (a NaN gives the lower bound, as clamp()), the bounds in locals.
    const Scalar top = params_.theta_max, bias_top = params_.bias_max;
    const bool coupled = !independent();
    for (int s = 0; s < 4; ++s) {
      p_(s) = detail::clamp_branchless(p_(s), -top, top);
      p_(kThetaBeta + s) = coupled ? p_(s) : detail::clamp_branchless(p_(kThetaBeta + s), -top, top);
    }
    p_(kScale) = detail::clamp_branchless(p_(kScale), params_.scale_min, params_.scale_max);
    for (int i = 0; i < 3; ++i) p_(kBias + i) = detail::clamp_branchless(p_(kBias + i), -bias_top, bias_top);
    // Each variance against its prior (the priors in locals: the stores to P would otherwise
    // reload the settings).
    const Scalar priors[3] = {prior_var(0), prior_var(kScale), prior_var(kBias)};
    constexpr unsigned char kPriorOf[kMaxParams] = {0, 0, 0, 0, 1, 2, 2, 2, 0, 0, 0, 0};
    for (int i = 0; i < n; ++i) {
      const Scalar v = cov_(i, i);
      const Scalar prior = priors[kPriorOf[i]];
      if (!(v >= Scalar(0))) {
        cov_.row(i).setZero();
        cov_.col(i).setZero();
      } else if (v > prior) {
        const Scalar f = std::sqrt(prior / v);
        cov_.row(i) *= f;
        cov_.col(i) *= f;
      }
    }
    // No symmetrisation needed: P enters symmetric (every update above writes both
    // triangles), and entries (i, j) and (j, i) are scaled by the same factors in the same
    // order, so they stay equal.
  }

  // Settling time of the synchronised low-pass (docs/theory.md §11.20): four times the time
  // constant of its slower pole, 1 / (zeta wn) underdamped, 1 / (wn (zeta - sqrt(zeta^2 - 1)))
  // otherwise (60 ms at the default 15 Hz, zeta = 0.707). Cold: read at a jump.
  [[nodiscard]] QUADFTC_NOINLINE Scalar filter_settling_s() const noexcept {
    const Scalar wn = Scalar(2) * Constants<Scalar>::pi() * params_.filter_natural_hz;
    const Scalar z = params_.filter_damping;
    const Scalar slow = z < Scalar(1) ? z * wn : wn * (z - std::sqrt(z * z - Scalar(1)));
    return Scalar(4) / slow;
  }

  // Prior variance of parameter i (layout above; i < parameter_count()): the largest its
  // variance may reach (docs/theory.md §11.4), read from the settings.
  [[nodiscard]] Scalar prior_var(int i) const noexcept {
    const Scalar sd = i == kScale                     ? params_.scale_prior_std
                      : (i >= kBias && i < kBias + 3) ? params_.bias_prior_std
                                                      : params_.fault_prior_std;
    return sd * sd;
  }

  // Confidence of fault entry i (theta_alpha or theta_beta): 1 - sqrt(P_ii / prior), in
  // [0, 1] (a NaN ratio counts as 0); 1 with a zero prior. prior = prior_var(0).
  [[nodiscard]] Scalar confidence_of(int i, Scalar prior) const noexcept {
    if (!(prior > Scalar(0))) return Scalar(1);
    const Scalar ratio = cov_(i, i) / prior;
    return Scalar(1) - detail::sqrt_non_negative(detail::clamp_branchless(ratio, Scalar(0), Scalar(1)));
  }

  void fill_report() noexcept {
    const Scalar top = params_.theta_max;
    const Scalar prior = prior_var(0);
    const bool coupled = !independent();
    for (int s = 0; s < 4; ++s) {
      const Scalar theta = detail::clamp_branchless(p_(s), Scalar(0), top);
      const Scalar confidence = confidence_of(s, prior);
      report_.theta(s) = theta;
      report_.confidence(s) = confidence;
      report_.theta_drag(s) = coupled ? theta : detail::clamp_branchless(p_(kThetaBeta + s), Scalar(0), top);
      report_.confidence_drag(s) = coupled ? confidence : confidence_of(kThetaBeta + s, prior);
    }
    report_.thrust_scale = thrust_scale_for(report_.theta);  // c for the clamped theta
    for (int i = 0; i < 3; ++i) report_.torque_bias_nm(i) = p_(kBias + i) * row_ref_(1 + i);
    // A thrust-part state well below zero (a rotor stronger than healthy) is what a fault
    // with unequal thrust and drag loss leaves in the fit (docs/theory.md §11.7).
    // The sign shows at the jump; later the slow nuisances can take it over, so it holds
    // until every thrust-part state is below release_threshold again.
    Scalar lowest = p_(0), highest = p_(0);
    for (int s = 1; s < 4; ++s) {
      lowest = p_(s) < lowest ? p_(s) : lowest;
      highest = p_(s) > highest ? p_(s) : highest;
    }
    if (lowest < -params_.unequal_threshold) {
      unequal_ = true;
    } else if (highest < params_.release_threshold) {
      unequal_ = false;
    }
    // With a fault in the fit the isolation is tried as well: it stands only with the unequal
    // sign, but where it disagrees with the report's drag part, that part is flagged (§11.22).
    report_.unequal_loss = (unequal_ || highest >= params_.release_threshold) && isolate();
    if (!unequal_) {
      isolated_ = false;
      noisy_ = false;
      closed_since_s_ = Scalar(-1);
    }
  }

  // Unequal loss (docs/theory.md §11.7): the thrust part is the smallest theta >= 0 that
  // differs from the fit only along the directions the roll and pitch rows do not see,
  // theta_a = p + N x with N = diag(1/W_f) [M^-1 e_0, M^-1 e_3]; the thrust row's change goes
  // to c, the yaw row's to the drag parts, rotor by rotor from the largest thrust part.
  // Returns false when the geometry gives no such point or the Occam test refuses it; the
  // report keeps the fit then, with the drag parts the isolation contradicts at confidence 0.
  QUADFTC_COLD bool isolate() noexcept {
    const bool stood = isolated_;
    isolated_ = false;
    // The roll and pitch rows, which the isolation reads, must be as quiet as their noise
    // (docs/theory.md §11.17). A gate closed for longer than the noise's own adaptation time
    // is a model error, not a fault's transient: the isolation then stays refused for the
    // rest of this unequal-sign episode, however calm the flight becomes (§11.18).
    const Scalar noise_gate = params_.unequal_max_noise_scale;
    const bool quiet = noise_var_(1) <= noise_gate * noise_floor_(1) && noise_var_(2) <= noise_gate * noise_floor_(2);
    if (quiet) {
      closed_since_s_ = Scalar(-1);
    } else if (closed_since_s_ < Scalar(0)) {
      closed_since_s_ = report_.time_s;
    }
    noisy_ = noisy_ || (!quiet && report_.time_s - closed_since_s_ > params_.noise_adapt_time_s);
    if (noisy_ || !quiet) return false;
    const Vec wf = filtered_omega_sq();
    Vec n0, n1;
    for (int s = 0; s < 4; ++s) {
      if (!(wf(s) > Scalar(0))) return false;
      const Scalar inv_w = Scalar(1) / wf(s);
      n0(s) = null_thrust_(s) * inv_w;
      n1(s) = null_yaw_(s) * inv_w;
    }
    const Vec pa = p_.template head<4>();
    // Occam: the isolation stands only when it explains the data with fewer faulted rotors
    // (>= release_threshold) than the coupled model's own nearest point with theta >= 0 (the
    // fit shifted along n0 alone, the yaw row kept), and with at least one.
    const Scalar release = params_.release_threshold;
    const auto faults_above = [](const Vec& t, Scalar threshold) noexcept {
      int count = 0;
      for (int s = 0; s < 4; ++s) count += t(s) >= threshold ? 1 : 0;
      return count;
    };
    // Hysteresis (docs/theory.md §11.16): once the isolation stands, a rotor of the coupled
    // point counts as faulted down to unequal_threshold, so noise on a small split does not
    // switch the report (and the composite law's B_hat) on and off.
    const Scalar coupled_threshold = stood ? params_.unequal_threshold : release;
    Scalar lo = -std::numeric_limits<Scalar>::infinity(), hi = std::numeric_limits<Scalar>::infinity();
    for (int s = 0; s < 4; ++s) {
      if (n0(s) == Scalar(0)) continue;
      const Scalar bound = -pa(s) / n0(s);
      if (n0(s) > Scalar(0) && bound > lo) lo = bound;
      if (n0(s) < Scalar(0) && bound < hi) hi = bound;
    }
    const Scalar g00 = n0.squaredNorm();
    if (!(g00 > Scalar(0))) return false;
    // No coupled point with theta >= 0 (lo > hi): more faults than rotors, so any isolation
    // with at least one faulted rotor needs fewer.
    const int coupled_faults =
        lo <= hi ? faults_above(pa + clamp(-n0.dot(pa) / g00, lo, hi) * n0, coupled_threshold) : 5;
    // The nearest thrust part with theta >= 0 along the two unseen directions.
    Vec best;
    if (!detail::nearest_non_negative(pa, n0, n1, best)) return false;
    const Vec theta_a = best.cwiseMax(Scalar(0)).cwiseMin(params_.theta_max);
    // A rotor shows a fault by its thrust part (>= release_threshold) or, with telemetry, by
    // a motor that falls short of every speed a motor of admitted lag could have (shortfall_
    // >= unequal_threshold): at a motor fault's onset the measured speeds explain the thrust
    // row before the speed model's deficit has followed, and the rotor shows in its speed
    // first (docs/theory.md §11.24). Without telemetry the shortfall is 0.
    std::uint8_t shows = 0u;
    int isolated_faults = 0;
    for (int s = 0; s < 4; ++s) {
      if (theta_a(s) >= release || shortfall_(s) >= params_.unequal_threshold) {
        shows = static_cast<std::uint8_t>(shows | (1u << static_cast<unsigned>(s)));
        ++isolated_faults;
      }
    }
    // Yaw row: the drag parts keep the fit's yaw torque, the difference placed on the rotors
    // that show a fault, the largest thrust part plus shortfall (>= 0) first, each within Theta; what
    // they cannot carry stays unexplained (a drag fault comes with a thrust or a speed one).
    const Vec py = independent() ? Vec(p_.template segment<4>(kThetaBeta)) : pa;
    Vec yaw_w;
    for (int s = 0; s < 4; ++s) yaw_w(s) = mixer_(3, s) * wf(s);
    Scalar rest = yaw_w.dot(py - theta_a);
    Vec theta_b = theta_a;
    Vec order_key = theta_a + shortfall_.cwiseMax(Scalar(0));  // a negative shortfall is no evidence
    std::uint8_t changed = 0u;
    for (int k = 0; k < 4; ++k) {
      int s = 0;
      order_key.maxCoeff(&s);
      order_key(s) = -std::numeric_limits<Scalar>::infinity();
      if (yaw_w(s) == Scalar(0) || ((shows >> s) & 1u) == 0u) continue;
      const Scalar delta = clamp(rest / yaw_w(s), -theta_a(s), params_.theta_max - theta_a(s));
      theta_b(s) = theta_a(s) + delta;
      rest -= yaw_w(s) * delta;
      if (delta != Scalar(0)) changed = static_cast<std::uint8_t>(changed | (1u << static_cast<unsigned>(s)));
    }
    const bool stands = unequal_ && coupled_faults >= 2 && isolated_faults >= 1 && isolated_faults < coupled_faults;
    if (stands) {
      isolated_ = true;
      report_.thrust_scale = thrust_scale_for(theta_a);  // the thrust row: c keeps the collective thrust
      report_.theta = theta_a;
      report_.theta_drag = theta_b;
    } else {
      // Refused, the report keeps the fit; but where the isolation's drag part differs from
      // the report's by more than unequal_threshold, the data does not tell the two apart:
      // that drag part is not identified either (docs/theory.md §11.22).
      changed = 0u;
      for (int s = 0; s < 4; ++s) {
        if (std::abs(theta_b(s) - report_.theta_drag(s)) > params_.unequal_threshold)
          changed = static_cast<std::uint8_t>(changed | (1u << static_cast<unsigned>(s)));
      }
    }
    // The yaw row cannot tell apart rotors that spin the same way: the drag part of every
    // rotor sharing the yaw sign of a changed one is unidentified (confidence 0).
    for (int k = 0; k < 4; ++k) {
      if ((changed & (1u << static_cast<unsigned>(k))) == 0u) continue;
      for (int s = 0; s < 4; ++s) {
        if (yaw_w(s) * yaw_w(k) > Scalar(0)) report_.confidence_drag(s) = Scalar(0);
      }
    }
    return stands;
  }

  // docs/theory.md §11.10: the squared speeds for the regressor, the measured ones above
  // 1 / (2 pi T) and the model's (w) below, and the model's lag identified from the same
  // speeds. Out of line: it runs only with telemetry (the firmware's linker script keeps it
  // out of ITCM, firmware/stm32f722/stm32f722.ld).
  QUADFTC_NOINLINE Vec use_telemetry(const Vec& measured, std::uint8_t sampled, const Vec& w, Scalar dt_s) noexcept {
    Vec blended = blend_.blend(measured.cwiseAbs2(), sampled, w, gain_deficit_);
    // The shortfall (docs/theory.md §11.24): the fraction of its squared speed by which a
    // reply falls below the lowest speed a motor of any admitted lag could have. That floor
    // is the motor model with the slowest admitted spin-up and the fastest admitted
    // spin-down; a first-order motor whose time constants are in the admitted range never
    // falls below it, so a lag error gives no shortfall. A lost reply keeps the rotor's last
    // shortfall (a lost reply is no news); an idle rotor (floor below 1 % of hover) has none.
    const Scalar idle = Scalar(0.01) * hover_w_;
    for (int s = 0; s < 4; ++s) {
      const Scalar e = command_prev_(s) - slow_floor_(s);
      const Scalar next = slow_floor_(s) + (e > Scalar(0) ? floor_gain_up_ : floor_gain_down_) * e;
      slow_floor_(s) = started_ ? next : speed_model_(s);
      if (((sampled >> s) & 1u) == 0u) continue;
      const Scalar floor_sq = slow_floor_(s) * slow_floor_(s);
      shortfall_(s) = floor_sq > idle ? (floor_sq - measured(s) * measured(s)) / floor_sq : Scalar(0);
    }
    report_.speed_ratio = blend_.ratio(idle);
    if (started_) {
      blend_.identify_lag(measured, sampled, command_prev_, report_.speed_ratio, nominal_gain_up_, nominal_gain_down_,
                          dt_s);
    }
    report_.motor_lag_scale = blend_.lag_scale;
    report_.telemetry_delay_steps = static_cast<std::uint8_t>(blend_.delay_steps);
    if (std::abs(blend_.lag_scale - lag_scale_used_) > Scalar(0.01) * lag_scale_used_) {
      lag_scale_used_ = blend_.lag_scale;
      cached_dt_ = Scalar(-1);  // the model's gains at the new time constants
    }
    return blended;
  }

  void detect(const Vec* measured, std::uint8_t sampled, Scalar dt_s, bool refill) noexcept {
    if (refill) fill_report();
    // The settings and the report's bits in locals: the stores to the timers and the report
    // would otherwise reload them for every rotor.
    const Scalar detect_at = params_.detect_threshold, release_at = params_.release_threshold;
    const Scalar persist = params_.persistence_s, min_confidence = params_.min_confidence;
    const Scalar loss_at = params_.loss_theta_fraction * params_.theta_max;
    const Scalar now = report_.time_s;
    std::uint8_t detected = report_.detected;
    std::uint8_t low = 0u;
    std::uint8_t loss = 0u;
    for (int s = 0; s < 4; ++s) {
      const auto bit = static_cast<std::uint8_t>(1u << static_cast<unsigned>(s));
      // The larger part: a drag loss is a fault too (the isolation gives drag only to rotors
      // with a thrust part, docs/theory.md §11.7, §11.20).
      const Scalar th = detail::max_of(report_.theta(s), report_.theta_drag(s));
      const bool confident = report_.confidence(s) >= min_confidence;
      if (report_.confidence_drag(s) < min_confidence || !confident) low = static_cast<std::uint8_t>(low | bit);
      const Scalar above = (th >= detect_at && confident) ? above_s_(s) + dt_s : Scalar(0);
      const Scalar below = th < release_at ? below_s_(s) + dt_s : Scalar(0);
      above_s_(s) = above;
      below_s_(s) = below;
      const bool was = (detected & bit) != 0u;
      if (!was && above >= persist) {
        detected = static_cast<std::uint8_t>(detected | bit);
        report_.detect_time_s(s) = now;
      } else if (was && below >= persist) {
        detected = static_cast<std::uint8_t>(detected & ~bit);
      }
      bool lost = report_.theta(s) >= loss_at;
      if (measured != nullptr && (sampled & bit) != 0u) {
        const Scalar modelled = speed_model_(s);
        lost = lost || (modelled > Scalar(0) && std::abs((*measured)(s)) < params_.loss_speed_fraction * modelled);
      }
      if (lost) loss = static_cast<std::uint8_t>(loss | bit);
    }
    report_.detected = detected;
    report_.low_confidence = low;
    report_.complete_loss = loss;
  }

  FaultEstimatorParams<Scalar> params_;
  Mat4<Scalar> mixer_;
  Vec3<Scalar> inertia_kgm2_ = Vec3<Scalar>::Ones();
  Scalar mass_kg_ = Scalar(1);
  Scalar hover_w_ = Scalar(1);
  Vec row_ref_ = Vec::Ones();
  ParamVec p_;
  ParamMat cov_;
  ChanVec filt_;
  ChanVec filt_rate_;
  ChanVec input_prev_;
  Vec speed_model_;
  Vec command_prev_;
  Vec slow_floor_ = Vec::Zero();  // lowest speed of a motor of admitted lag (§11.24)
  Vec shortfall_ = Vec::Zero();    // the last reply's squared-speed shortfall below it, a fraction
  Scalar floor_gain_up_ = Scalar(1);  // slow_floor_'s step gains (§11.24)
  Scalar floor_gain_down_ = Scalar(1);
  Vec above_s_;
  Vec below_s_;
  Scalar closed_since_s_ = Scalar(-1);  // report time the noise gate closed; < 0: open
  Vec noise_var_ = Vec::Ones();    // measurement noise variance of each row (§11.8)
  Vec noise_floor_ = Vec::Ones();  // the configured (nominal) variances
  Vec null_thrust_ = Vec::Zero();
  Vec null_yaw_ = Vec::Zero();
  FaultReport<Scalar> report_;
  Scalar cached_dt_ = Scalar(-1);
  Scalar last_nis_ = Scalar(0);
  Scalar jump_sum_ = Scalar(0);         // CUSUM of the NIS above jump_drift (§11.20)
  Scalar hold_until_s_ = Scalar(-1);    // report time until which c and b are held (§11.20)
  Scalar time_carry_ = Scalar(0);  // rounding the time sum owes (report_.time_s)
  static constexpr int kAnchorEvery = 8;  // corrections per common-mode anchor update
  int anchor_count_ = 0;                  // corrections since the last one
  Scalar settle_left_s_ = Scalar(0);
  Scalar pending_dt_ = Scalar(0);  // time since the last correction (correction_interval)
  int pending_steps_ = 0;          // steps since the last correction
  Vec wrench_sum_ = Vec::Zero();   // measured_wrench() and filtered_omega_sq() summed over them
  Vec speed_sum_ = Vec::Zero();
  bool filters_ready_ = false;
  bool unequal_ = false;
  bool isolated_ = false;  // the last isolate() stood (its Occam hysteresis)
  bool noisy_ = false;     // the noise gate stood closed too long in this unequal-sign episode
  bool report_due_ = false;  // correction_interval > 1: the last step corrected, the report follows
  Scalar ad11_{}, ad12_{}, ad21_{}, ad22_{}, bd1_{}, bd2_{};
  Scalar gain_up_ = Scalar(1);
  Scalar nominal_gain_up_ = Scalar(1);    // at the configured time constants
  Scalar nominal_gain_down_ = Scalar(1);
  Scalar gain_deficit_ = Scalar(1);
  detail::SpeedBlend<Scalar> blend_{};  // telemetry (docs/theory.md §11.10)
  Scalar lag_scale_used_ = Scalar(1);    // factor on the motor time constants in gain_up_, gain_down_
  Scalar gain_down_ = Scalar(1);
  Status status_ = Status::ok;
  bool started_ = false;
};

using FaultEstimatorf = FaultEstimator<float>;
using FaultEstimatord = FaultEstimator<double>;

}  // namespace quadftc
