// The verdict on a set of gains: fit to deploy or not, and why (docs/TUNING.md,
// "Verdict"). It joins the requirements (the user's own, and the constraints
// of tuning.constraints as the search kept them), the deployment the problem
// runs with, the margins (tuner/analysis/margins.h) and the step check. `tune`
// judges its tuned gains so; `compare` its best method's, `staircase` its
// final ones. Every command ends its stderr with one "CMD: verdict: ..." line.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "core/metrics.h"
#include "experiments/config/tuning_config.h"
#include "tuner/analysis/margins.h"

namespace ddtune {

struct GainsVerdict {
  bool deploy = false;             ///< fit to deploy: all of the below, on a deployed problem
  bool requirements_pass = false;  ///< every requirement passes on the nominal problem
  bool deployed = false;           ///< the problem has a deployment (not --ideal)
  bool margins_pass = false;       ///< the default margin requirements (margins_pass)
  bool step_resolved = true;       ///< the step check: the same answer at dt / 4
  bool constraints_pass = true;    ///< the user's own tuning.constraints hold at the gains
  std::string text;                ///< the line: "fit to deploy at ...: ..." or "NOT fit to deploy: ..."
};

/// The verdict's text from its parts (tune's words).
std::string verdict_text(bool requirements_pass, const Margins& m, const Config& cfg);

/// The user's own constraints (tuning.constraints, not those the requirements
/// add) that gains `g` violate, one line each: "rms_error on line: 0.52 > 0.5".
std::vector<std::string> violated_user_constraints(const TuningSetup& setup, const Gains& g);

/// The verdict from its parts, judged already: whether the requirements pass,
/// the user's constraints they violate (violated_user_constraints), the
/// margins and the step check (null: not run, taken as resolved). `run` and
/// `advice` word an unresolved step ("the run", "set a smaller simulation.dt").
GainsVerdict verdict_from(const Config& cfg, bool requirements_pass, const std::vector<std::string>& violated,
                          const Margins& m, const StepCheck* step, const std::string& run = "the run",
                          const std::string& advice = "set a smaller simulation.dt");

/// The verdict of gains a command was interrupted before judging: every flag false.
GainsVerdict undecided_verdict(const std::string& text);

/// Requirements, margins and the step check of gains `g` on the setup's problem.
/// `margins` (if given) receives the margins computed.
GainsVerdict judge_gains(const Config& cfg, const TuningSetup& setup, const Gains& g, Margins* margins = nullptr);

/// {"deploy", "requirements_pass", "margins_pass", "step_resolved", "constraints_pass", "text"}: the verdict object of
/// tuning.json, staircase.json and comparison.json.
nlohmann::ordered_json to_json(const GainsVerdict& v);

/// simulate's verdict: one run judges no requirements; what the run did.
std::string run_verdict_text(const Metrics& m, double arrival_radius);

/// The last line of a command's stderr: "COMMAND: verdict: TEXT".
void print_verdict(const std::string& command, const std::string& text);

}  // namespace ddtune
