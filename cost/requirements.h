// Requirements: pass/fail limits on the metrics of tuned runs (docs/TUNING.md,
// "Requirements").
//
// A requirement says metric <= limit on one scenario of a tuning problem, or on
// every scenario. It is checked on the evaluation of the tuned gains and
// reported with its value, limit and margin; it also enters the search as a
// constraint metric <= (1 - m) limit, m the problem's requirement margin, so
// that the tuned gains pass with room to spare on cases near the tuned ones.
//
// The pseudo-metric "diverged" (value 1 for a diverged run, else 0, limit 0)
// asks for a run that completes. Every other requirement fails on a diverged
// run. A time metric that is null (never arrived or settled) fails, with a null
// value. A metric that does not apply to a scenario (overshoot on a moving
// target) is not checked there.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/limits.h"
#include "cost/problem.h"

namespace ddtune {

struct Requirement {
  std::string metric;  ///< a metric name (cost/problem.h), or "diverged"
  double limit = 0;    ///< metric <= limit
  int scenario = -1;   ///< index into the problem's scenarios, -1 for all
};

struct RequirementResult {
  std::string metric, scenario;
  double limit = 0;
  std::optional<double> value;  ///< null: a time that never came, or a diverged run
  /// (limit - value) / limit, the fraction of the limit to spare (< 0 fails);
  /// limit - value when the limit is 0; null with the value.
  std::optional<double> margin;
  bool pass = false;
};

/// True for a metric name a requirement may use.
bool is_requirement_metric(const std::string& name);

/// Every requirement on every scenario it applies to, in order (requirement
/// major, scenario minor); metrics that are null and not time metrics are skipped.
std::vector<RequirementResult> check_requirements(const TuningProblem& p, const std::vector<Requirement>& reqs,
                                                  const Evaluation<double>& e);
bool all_pass(const std::vector<RequirementResult>& results);

/// The search constraints of the requirements, limits scaled by (1 - margin)
/// (by (1 - margin / 3) for saturation_fraction, which a far target needs
/// while it travels at full speed): "diverged" needs none (every constraint of a diverged run is violated).
std::vector<Constraint> requirement_constraints(const std::vector<Requirement>& reqs, double margin);

/// The default requirements of a problem's scenarios for a robot (docs/TUNING.md):
/// on a stationary target, settling within 2 D / v_max + 2 s (D the initial
/// distance), overshoot <= 5 %, saturated at most saturation_limit; on a moving
/// target, saturated at most half of the time and an RMS error (from
/// metrics.from) of at most 0.1 s times the target's peak speed; with a
/// deployment, chatter at most kChatterLimit and, with a current limit, the
/// peak current at most kCurrentLimitSlack times it; on every scenario, no
/// divergence.
std::vector<Requirement> default_requirements(const TuningProblem& p, const RobotLimits& lim);

/// The default chatter limit: one limiter reversal per second and motor. The
/// relay-like gains of a tune without the deployment reverse tens of times a
/// second at 200 Hz with one period of latency; a bang-bang transient that
/// turns, drives and brakes reverses one to three times in a run (docs/TUNING.md).
inline constexpr double kChatterLimit = 1.0;
/// The default limit on voltage_variation: 3 % of a rail-to-rail swing per
/// controller period (6 swings a second at 200 Hz). Measured at the default
/// deployment on the 60 kg test robot: the relay-like gains of a tune without
/// the deployment give 0.057-0.29 on five of the six scenarios (0.026 on the
/// far target, where they travel saturated); gains tuned with the deployment,
/// whose voltages wander with the noise only, 0.004-0.028.
inline constexpr double kVoltageVariationLimit = 0.03;
/// The peak current's default limit over the driver's: the inductive motor's
/// current passes it by what one RK4 sub-step adds before the driver acts.
inline constexpr double kCurrentLimitSlack = 1.05;

/// The saturation limit of a stationary-target scenario, as a fraction of its
/// duration: the time to cover D from rest at full voltage (time_to_cover; a
/// robot that arrives fast travels saturated) plus half of the rest of the
/// settling limit.
double saturation_limit(const Scenario& s, const RobotLimits& lim);

/// The settling limit of a stationary-target scenario: 2 D / v + 2 s, v the
/// no-load speed of docs/MODEL.md section 5 (friction would make v smaller and the
/// limit looser).
double settle_limit(const Scenario& s, const RobotLimits& lim);
/// The largest target speed over a scenario's duration (sampled every 10 ms).
double peak_target_speed(const Scenario& s);

}  // namespace ddtune
