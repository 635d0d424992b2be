// The discrete-time (rate) check (`ddtune rate-check`, and the report of
// `ddtune export`; docs/DEPLOY.md): the tuning problem's scenarios and
// requirements with the controller in `sampled` mode at a list of controller
// rates, against the configured (usually continuous) controller.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "cost/requirements.h"
#include "experiments/config/tuning_config.h"

namespace ddtune {

/// One evaluation of the problem: at a rate, or as configured.
struct RatePoint {
  std::optional<double> rate_hz;  ///< null: the configured controller
  Evaluation<double> eval;
  std::vector<RequirementResult> requirements;
  std::vector<double> peak_command;  ///< per scenario: largest |V_cmd| before the limiter [V]
  bool pass = false;                 ///< every requirement passes
};

struct RateCheck {
  RatePoint configured;
  std::vector<RatePoint> rates;  ///< in the order given
  /// The lowest rate r such that every checked rate >= r passes; null if the highest fails.
  std::optional<double> lowest_passing_rate_hz;
};

/// Parses a comma-separated list of rates in Hz (each finite, > 0, at most 1e6,
/// no repeats). Throws ConfigError at `option`.
std::vector<double> parse_rates(const std::string& text, const std::string& option);
/// `p` with every scenario's controller sampled at `rate_hz`. Throws
/// ConfigError at `option` unless the period 1 / rate is a whole multiple of
/// each scenario's dt and at most its duration.
TuningProblem sampled_problem(const TuningProblem& p, double rate_hz, const std::string& option);
/// Evaluates the problem with gains `g` as configured and at each rate.
RateCheck rate_check(const TuningSetup& setup, const Gains& g, const std::vector<double>& rates,
                     const std::string& option);
/// The point's JSON: rate_hz, period_s, cost, requirements_pass, requirements, scenarios.
nlohmann::ordered_json rate_point_to_json(const RatePoint& r, const TuningProblem& p);
/// rate_check.json (docs/DEPLOY.md).
nlohmann::ordered_json rate_check_to_json(const RateCheck& r, const TuningProblem& p, const Gains& g);
/// Writes rate_check.json (with the provenance of `cfg`, the configuration
/// checked), rate_check.csv and (unless no_plots, and when gnuplot runs)
/// rate_check.png / .gp into `dir`.
/// `verdict` (if not null) goes into rate_check.json as its "verdict" (experiments/studies/verdict.h).
void write_rate_check(const std::filesystem::path& dir, const RateCheck& r, const TuningProblem& p, const Gains& g,
                      const Config& cfg, bool no_plots, const nlohmann::ordered_json& verdict = nullptr);
/// The largest saturation fraction over the point's scenarios.
double worst_saturation(const RatePoint& r);

}  // namespace ddtune
