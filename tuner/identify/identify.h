// System identification (`ddtune identify`, docs/IDENTIFY.md): the robot's
// and motors' parameters from a logged run.
//
// The log's voltages are replayed open loop through the plant of
// core/model.h (no controller): each logged V_r, V_l is held until the next
// row, as a sampled controller applies it, and the plant is integrated by
// classical RK4 at a step of at most 1 ms between the rows; the inductive
// motor's fast states (v, omega and the currents) take exponential RK4 steps
// (ETDRK4, core/exponential.h, as the rollout's sampled controller does) of
// at most L_a / (2 R_a), the other states classical RK4 at the same stages. Multiple shooting: the fitted rows are
// cut into segments of about IdentifyOptions::segment_s, each replayed from a
// state fitted beside the parameters, so that an error does not grow along
// the whole log. The free parameters minimise the squared simulation error
// of every logged signal, each divided by its noise level, by Ceres'
// Levenberg-Marquardt with bounds (DENSE_SCHUR eliminates the segments'
// states); the Jacobian is exact (ceres::Jet through the replay). Round 1:
// plain least squares from several starts, in parallel; round 2 from the best,
// with the noise levels of round 1's errors and a Huber loss. The standard
// errors come from an SVD of the Jacobian with the segments' states profiled
// out; directions the log does not excite get none, and are named.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/params.h"

namespace ddtune {

/// The measured signals a log may hold besides t, V_r and V_l (names as in
/// trajectory.csv; w_r, w_l the wheel speeds [rad/s]).
enum LogSignal { kLogX = 0, kLogY, kLogPhi, kLogV, kLogOmega, kLogIr, kLogIl, kLogWr, kLogWl, kLogSignals };
const char* log_signal_name(int s);
const char* log_signal_unit(int s);

/// A logged run: times (strictly increasing), the applied voltages and the
/// measured signals (an empty vector: not logged).
struct RobotLog {
  std::vector<double> t, V_r, V_l;
  std::array<std::vector<double>, kLogSignals> signal;
  bool has(int s) const { return !signal[static_cast<std::size_t>(s)].empty(); }
  std::size_t rows() const { return t.size(); }
};

/// The parameters a fit can free, by their names in the robot file. "K_t"
/// scales K_t and K_b together (one motor constant).
enum FreeParameter {
  kFreeMBody = 0,
  kFreeMWheel,
  kFreeIBody,
  kFreeIWheel,
  kFreeIWheelDiam,
  kFreeCgOffset,
  kFreeViscous,
  kFreeWheelRadius,
  kFreeHalfTrack,
  kFreeKt,
  kFreeRa,
  kFreeLa,
  kFreeParameters
};
const char* free_parameter_name(int p);
const char* free_parameter_unit(int p);
/// The parameter of that name, or -1.
int free_parameter_of(const std::string& name);
/// What a datasheet does not give: I_body, I_wheel, viscous_friction,
/// cg_offset, and the motor's K_t (= K_b) and R_a. Not I_wheel_diam: the
/// model has only I_body + 2 I_wheel_diam (docs/MODEL.md section 4), so
/// freeing both leaves a direction no log can see; I_body is fitted with
/// I_wheel_diam at the guess (and absorbs twice its error).
std::vector<int> default_free_parameters();

/// The most parameters one fit can free (the Jet's size).
inline constexpr int kMaxFree = 12;

/// Parameter p's value in (robot, motor).
double parameter_value(const RobotParams& r, const MotorParams& m, int p);
/// (robot, motor) with parameter p set to v (K_t: K_t = v, K_b scaled by v / K_t).
void set_parameter(RobotParams& r, MotorParams& m, int p, double v);

struct IdentifyOptions {
  std::vector<int> free = default_free_parameters();
  /// The last fraction of the log is held out of the fit and predicted.
  double holdout = 0.2;
  int starts = 4;  ///< the guess, then starts with the free parameters moved by factors up to 2
  /// Multiple shooting: the log is cut into segments of about this many
  /// seconds, each replayed from a state fitted with the parameters; 0: one
  /// replay of the whole log (single shooting).
  double segment_s = 2.0;
  std::uint64_t seed = 1;
  int max_iterations = 60;
  double huber = 3.0;  ///< the Huber loss's knee, in noise levels
};

/// One free parameter's estimate.
struct Estimate {
  int parameter = 0;
  double guess = 0, value = 0;
  double standard_error = 0;  ///< NaN: not available (a direction the log does not excite)
  double lower = 0, upper = 0;  ///< the bounds of the fit
  bool at_bound = false;
};

/// Parameters the log cannot pin down, and what to drive instead.
struct Unidentifiable {
  std::vector<int> parameters;
  std::string why;
};

struct StartResult {
  double cost = 0;
  int iterations = 0;
  bool converged = false;
  std::string termination;
};

struct IdentifyResult {
  bool converged = false;  ///< the best start converged to a usable point
  std::string message;     ///< why not, when not
  std::vector<Estimate> estimates;
  std::vector<std::vector<double>> correlation;  ///< of the estimates (NaN where not available)
  std::vector<Unidentifiable> unidentifiable;
  std::array<double, kLogSignals> noise{};        ///< the noise level used per logged signal
  std::array<double, kLogSignals> rms_fit{};      ///< RMS error on the fitted rows, per logged signal
  std::array<double, kLogSignals> rms_holdout{};  ///< ... on the held-out rows (NaN without)
  std::array<double, kLogSignals> rms_guess{};    ///< the guess's RMS error on the fitted rows
  std::size_t fit_rows = 0, holdout_rows = 0;
  double holdout_from = 0;  ///< the first held-out time [s]
  double cost_guess = 0, cost = 0;
  std::vector<StartResult> starts;  ///< round 1, every start
  int best_start = 0;
  StartResult refit;                ///< round 2, from the best start with the noise levels of round 1's errors
  std::size_t segments = 0;         ///< shooting segments of the fitted rows
  /// What makes the numbers doubtful: rows far from evenly spaced (voltage
  /// changes in a gap are lost), or errors well above the noise the signal's
  /// own roughness allows (the model does not fit the log: the standard
  /// errors are then too small).
  std::vector<std::string> warnings;
  double residual_scale = 1;  ///< sqrt(RSS / (m - n)) of the normalised residuals
  RobotParams robot;          ///< the guess with the estimates
  MotorParams motor;
  /// The replay with the estimates at every row (signal order of LogSignal).
  std::vector<std::array<double, kLogSignals>> simulated;
};

/// The replay of `log` through (robot, motor): the signals at every row.
/// `step` > 0 bounds the integration step instead of the fit's own
/// (replay_step): the check of an answer at a finer step.
std::vector<std::array<double, kLogSignals>> replay_log(const RobotParams& robot, const MotorParams& motor,
                                                        const RobotLog& log, double step = 0);

/// The fit's integration step bound for `motor`: 1 ms, and L_a / (2 R_a) for
/// the inductive motor (whose fast states take ETDRK4 steps).
double replay_step(const MotorParams& motor);

/// The fit (see the file comment). `log` must be valid (parse_log checks it).
IdentifyResult identify(const RobotParams& guess_robot, const MotorParams& guess_motor, const RobotLog& log,
                        const IdentifyOptions& o);

/// The normalised residuals of the fit at the free parameters' values `theta`
/// (physical units, in o.free's order) and, when `jacobian` is not null,
/// their Jacobian (row-major, residuals x free) by the Jets; for tests.
std::vector<double> identify_residuals(const RobotParams& guess_robot, const MotorParams& guess_motor,
                                       const RobotLog& log, const IdentifyOptions& o, const std::vector<double>& theta,
                                       std::vector<double>* jacobian);

/// An excitation to record (`identify --design`, docs/IDENTIFY.md): seeded
/// candidate voltage sequences, each judged by the standard errors the fit
/// of its log would have (the Fisher information of the free parameters
/// along it, the segments' states profiled out, at the robot's own values and
/// the given noise levels); the one whose largest relative standard error is
/// smallest wins.
struct DesignOptions {
  std::vector<int> free = default_free_parameters();
  std::vector<int> signals = {kLogX, kLogY, kLogPhi, kLogV, kLogOmega, kLogIr, kLogIl};
  /// Noise levels per signal (the default deployment's odometry noise; 0.05 A, 0.05 rad/s).
  std::array<double, kLogSignals> noise = {0.002, 0.002, 0.005, 0.01, 0.02, 0.05, 0.05, 0.05, 0.05};
  double seconds = 30, rate_hz = 100;
  double speed_fraction = 0.5;  ///< |V_r + V_l| / 2 at most this fraction of V_max
  double turn_fraction = 0.3;   ///< |V_r - V_l| / 2 at most this fraction of V_max
  int candidates = 16;
  std::uint64_t seed = 1;
  double segment_s = 2.0;  ///< as the fit will cut the log (IdentifyOptions::segment_s)
};

struct DesignResult {
  RobotLog log;                     ///< the chosen excitation (t, V_r, V_l) and its noise-free signals
  std::vector<Estimate> predicted;  ///< value: the robot's; standard_error: predicted (NaN: the log cannot see it)
  std::vector<std::vector<double>> correlation;
  std::vector<Unidentifiable> unidentifiable;
  int chosen = 0;
  std::vector<double> criterion;  ///< per candidate: its largest relative standard error
  double peak_speed = 0, peak_yaw_rate = 0;
};

DesignResult design_excitation(const RobotParams& robot, const MotorParams& motor, const DesignOptions& o);

}  // namespace ddtune
