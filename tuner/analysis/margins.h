// How far tuned gains are from failing on the robot (docs/TUNING.md, "Margins"):
// the requirements checked again with the deployment made worse in one way at
// a time.
//
//  - delay margin: the largest latency L such that the requirements pass at
//    every whole number of steps from the deployment's latency up to L (checked
//    step by step to the first failure, up to 8 times the latency or one
//    period). So no latency below the margin fails. Under noise, pass and fail
//    need not be monotone beyond it: a larger latency may pass again.
//  - twice the latency: the requirements at 2 x the latency (one period if it
//    is 0), the default margin requirement.
//  - lowest passing rate: the lowest of the deployment's rate and 500, 200,
//    100, 50, 20 and 10 Hz below it (those whose period is a whole number of
//    steps) such that every checked rate from the deployment's down to it
//    passes, the latency kept in controller periods (one period late stays one
//    period late). A faster loop reads the noise more often: not a margin.
//  - gain margin: the largest common factor of all six gains (checked at 1.25,
//    1.5, 2, 3 and 4, then bisected to 1 %) up to which every checked factor
//    passes, and the smallest factor down to which they pass (0.8 ... 0.25).
//  - noise seeds: the fraction of fresh measurement-noise streams (each
//    scenario its own) on which every requirement passes.
//
// Every check is an evaluation of a variant of the problem: deterministic, the
// same bits for any thread count. A problem without a deployment (the
// idealised controller) has no latency, rate or noise margin; its gain margin
// is still computed.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "cost/requirements.h"

namespace ddtune {

struct MarginOptions {
  int noise_seeds = 8;         ///< fresh noise streams checked
  std::uint64_t seed = 1;      ///< their base (tuning.seed)
  bool latency = true, rate = true, gain = true;
};

struct Margins {
  bool deployed = false;                    ///< the problem has a deployment
  double latency_s = 0;                     ///< the deployment's latency
  std::optional<double> delay_margin_s;     ///< null: the deployment's own latency fails
  std::vector<std::pair<double, bool>> latencies;  ///< (latency, pass) as checked, ascending
  double twice_latency_s = 0;               ///< 2 x the latency, in whole steps
  bool passes_at_twice_latency = false;
  std::optional<double> lowest_passing_rate_hz;    ///< null: the highest checked rate fails
  std::vector<std::pair<double, bool>> rates;      ///< (rate, pass) as checked
  std::optional<double> gain_margin_up, gain_margin_down;  ///< null: the gains themselves fail
  std::vector<std::pair<double, bool>> scales;     ///< (factor, pass) as checked
  int noise_seeds = 0, noise_seeds_passing = 0;
};

/// Whether the answer is a property of the model or of the integration step
/// (issue 25): the same gains on the problem with every scenario's dt divided
/// by `factor` (latencies and controller periods kept in seconds, so a sampled
/// controller sees the same samples and the same noise draws). Resolved when
/// the cost moves by at most kStepCostTolerance (relative), every
/// requirement passes or fails alike, and no scenario's control effort moves
/// by more than kStepMetricTolerance: a run whose motors fight at the step's
/// own frequency (an unstable stage of RK4 at that step) costs far more effort
/// at dt than at dt / 4. The energy is not compared: net electrical energy,
/// with regeneration, is a difference of large terms that the metric's
/// first-order quadrature moves by several per cent on runs that are converged
/// (7 % on the tests' smooth circle at 2 ms against 0.5 ms).
inline constexpr double kStepCostTolerance = 0.02;
inline constexpr double kStepMetricTolerance = 0.05;
struct StepCheck {
  int factor = 4;
  double dt = 0, fine_dt = 0;  ///< the smallest scenario dt, and it divided by factor
  double cost = 0, fine_cost = 0, relative_change = 0;
  bool requirements_pass = false, fine_requirements_pass = false;
  std::vector<std::string> moved;  ///< what moved beyond its tolerance, one line each
  bool resolved = true;
};
/// The problem with every scenario's dt divided by factor (nullopt if a
/// deployment cannot take it).
std::optional<TuningProblem> with_step(const TuningProblem& p, int factor);
StepCheck step_check(const TuningProblem& p, const std::vector<Requirement>& reqs, const Gains& g, int factor = 4);
nlohmann::ordered_json to_json(const StepCheck& s);
/// One line: "dt 1 ms against 0.25 ms: cost a against b (+x %), ...; resolved".
std::string describe_step_check(const StepCheck& s);

/// The problem with every deployment's latency set to `latency_s` (a whole
/// number of steps, at most kMaxLatencyPeriods periods); nullopt if some
/// scenario cannot take it.
std::optional<TuningProblem> with_latency(const TuningProblem& p, double latency_s);
/// The problem with every deployment at `rate_hz`, its latency kept in periods;
/// nullopt if some scenario's dt does not divide the period or the latency.
std::optional<TuningProblem> with_rate(const TuningProblem& p, double rate_hz);
/// The problem with scenario s's noise stream noise_seed(base, s).
TuningProblem with_noise_seeds(const TuningProblem& p, std::uint64_t base);
/// The noise stream of scenario `index` for a base seed (SplitMix64 of both):
/// each scenario of a problem reads its own noise.
std::uint64_t noise_seed(std::uint64_t base, std::size_t index);

/// The margins of gains `g` on problem `p` with requirements `reqs`.
Margins deployment_margins(const TuningProblem& p, const std::vector<Requirement>& reqs, const Gains& g,
                           const MarginOptions& o = {});

/// tuning.json's "margins" object (docs/TUNING.md).
nlohmann::ordered_json to_json(const Margins& m);
/// One line for stderr: "delay margin 12 ms (2.4x the 5 ms latency), passes down to 100 Hz, gains x0.5-1.8, 8 of 8 noise seeds".
std::string describe_margins(const Margins& m);

/// The default margin requirement: the requirements still pass at twice the
/// deployment's latency (docs/TUNING.md says why).
inline constexpr double kDelayMarginFactor = 2.0;
/// Whether the margins meet the default margin requirements: every fresh noise
/// stream passes, and the requirements pass at kDelayMarginFactor times the
/// latency. Without a deployment, true.
bool margins_pass(const Margins& m);

}  // namespace ddtune
