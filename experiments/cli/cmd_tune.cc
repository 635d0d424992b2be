// `ddtune tune CONFIG.json --method M`: tune the gains for the configured robot.
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "experiments/cli/commands.h"
#include "experiments/config/config_error.h"
#include "experiments/config/run_limits.h"
#include "experiments/config/tuning_config.h"
#include "experiments/studies/identification.h"
#include "experiments/deploy/rate_check.h"
#include "experiments/io/interrupt.h"
#include "experiments/io/journal_run.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "experiments/io/provenance.h"
#include "experiments/report/reports.h"
#include "experiments/studies/comparison.h"
#include "experiments/studies/sensitivity_report.h"
#include "experiments/studies/simulate.h"
#include "experiments/studies/verdict.h"
#include "tuner/analysis/margins.h"

namespace ddtune {

namespace {

struct TuneOpts : CommonOptions {
  TuneOverrides overrides;
  bool robust = false;
  long robust_samples = 8;
  std::string robust_objective = "mean";
  bool fixed_step = false;  ///< --fixed-step: report an unresolved run, do not tune it again at a finer step
  std::string uncertainty_from;  ///< --uncertainty-from: identification.json of `ddtune identify`
};

/// How many times `tune` divides dt by kStepRefinement when the tuned run is not
/// resolved (docs/TUNING.md, "The step check"): 1 ms becomes at most 62.5 us.
inline constexpr int kMaxStepRefinements = 2;
inline constexpr int kStepRefinement = 4;

/// The controller rates `tune` checks its gains at after tuning (as `ddtune
/// rate-check` does); rates whose period does not fit a scenario's dt are skipped.
const std::vector<double> kCheckRates = {1000, 500, 200, 100, 50};

void print_gains(const char* label, const Gains& g) {
  std::fprintf(stderr, "tune: %s K1 %.4g K2 %.4g K3 %.4g K4 %.4g KP_tau %.4g KI_tau %.4g\n", label, g.K1, g.K2, g.K3,
               g.K4, g.KP_tau, g.KI_tau);
}

nlohmann::ordered_json robust_stats(const Robustness& r) {
  return {{"nominal_cost", r.nominal}, {"mean", r.mean},   {"stddev", r.stddev},
          {"worst", r.worst},          {"cvar", r.cvar},   {"diverged_fraction", r.diverged_fraction},
          {"median", r.quantiles[2].second}};
}

// The search: the nominal problem, or with --robust both the nominal and the
// robust one, compared on fresh samples.
struct Searched {
  TuneSummary summary;
  TuningProblem robust_problem;          ///< with --robust: the problem searched
  nlohmann::ordered_json robust_report;  ///< with --robust
};

Searched search(const TuneOpts& o, const Config& cfg, const TuningSetup& setup) {
  Searched r;
  SensitivityOptions so = parse_sensitivity(cfg, setup.problem);
  so.context = setup.options.context;
  nlohmann::ordered_json uncertainty_source;
  if (!o.uncertainty_from.empty()) {
    std::vector<std::string> notes;
    so.uncertain = uncertainty_from_identification(o.uncertainty_from, so.uncertain, notes);
    std::string line;
    for (const std::string& n : notes) line += (line.empty() ? "" : ", ") + n;
    std::fprintf(stderr, "tune: robot uncertainty from %s: %s; the others as the config's sensitivity.uncertain\n",
                 o.uncertainty_from.c_str(), line.c_str());
    uncertainty_source = o.uncertainty_from;
  }
  RobustObjective objective;
  objective.kind = o.robust_objective == "cvar" ? RobustObjective::kCvar
                   : o.robust_objective == "worst" ? RobustObjective::kWorst
                                                   : RobustObjective::kMean;
  objective.alpha = so.cvar_alpha;
  if (!o.robust) {
    r.summary = tune(setup.problem, setup.space, setup.options);
    return r;
  }
  // The robust cost's samples use seed + 1, so the comparison below runs on fresh ones.
  r.robust_problem = robust_problem(setup.problem, so.uncertain, o.robust_samples, so.seed + 1, objective);
  std::fprintf(stderr, "tune: robust cost = %s over %ld robot samples (%zu scenario runs per evaluation)\n",
               describe(objective).c_str(), o.robust_samples, r.robust_problem.scenarios.size());
  const TuneSummary nominal = tune(setup.problem, setup.space, setup.options);
  r.summary = tune(r.robust_problem, setup.space, setup.options);
  // Both on the same fresh samples (the sensitivity seed, not the ones tuned on).
  const Robustness rn = robustness(setup.problem, nominal.gains, so);
  const Robustness rr = robustness(setup.problem, r.summary.gains, so);
  nlohmann::ordered_json uncertain = nlohmann::ordered_json::array();
  for (const UncertainParameter& u : so.uncertain)
    uncertain.push_back({{"name", u.name},
                         {"spread", u.spread},
                         {"distribution", u.distribution == Distribution::kUniform ? "uniform" : "normal"}});
  r.robust_report = {{"uncertain", uncertain},
                     {"uncertainty_from", uncertainty_source.is_null() ? nlohmann::ordered_json("config")
                                                                       : uncertainty_source},
                     {"robust_samples", o.robust_samples},
                     {"evaluation_samples", so.samples},
                     {"objective", describe(objective) + " over the robust samples"},
                     {"nominal_gains", to_json(nominal.gains)},
                     {"robust_gains", to_json(r.summary.gains)},
                     {"nominal_gains_on_samples", robust_stats(rn)},
                     {"robust_gains_on_samples", robust_stats(rr)}};
  std::fprintf(stderr, "tune: on %ld fresh samples: nominal gains mean %.4g cvar %.4g worst %.4g; robust gains mean %.4g cvar %.4g worst %.4g\n",
               so.samples, rn.mean, rn.cvar, rn.worst, rr.mean, rr.cvar, rr.worst);
  return r;
}

// The tuned gains judged on the nominal robot: start against tuned, the
// requirements, the margins, the rates and the verdict.
struct Judged {
  Evaluation<double> start, tuned;
  std::vector<RequirementResult> requirements;
  std::vector<std::string> warnings;
  Margins margins;
  std::vector<double> rates;  ///< the rates checked
  RateCheck rate_check;
  nlohmann::ordered_json rate_json, verdict_json, step_json;
  std::optional<StepCheck> step;  ///< not after a SIGINT
  std::string verdict;
};

// The rates of kCheckRates whose period fits every scenario's dt.
std::vector<double> checkable_rates(const TuningSetup& setup) {
  std::vector<double> rates;
  for (double r : kCheckRates) {
    try {
      (void)sampled_problem(setup.problem, r, "--rate");
      rates.push_back(r);
    } catch (const ConfigError&) {
      // the period is not a whole multiple of some scenario's dt: not checked
    }
  }
  return rates;
}

nlohmann::ordered_json rate_check_json(const TuningSetup& setup, const RateCheck& rc) {
  nlohmann::ordered_json rate_json;
  const Scenario& first = setup.problem.scenarios.front().scenario;
  rate_json["tuned_for"] = first.deployment ? nlohmann::ordered_json(first.deployment->rate_hz)
                           : first.controller.mode == ControllerMode::kSampled
                               ? nlohmann::ordered_json(1.0 / (first.controller.period > 0 ? first.controller.period : first.sim.dt))
                               : nlohmann::ordered_json("continuous");
  nlohmann::ordered_json per = nlohmann::ordered_json::array();
  for (const RatePoint& p : rc.rates)
    per.push_back({{"rate_hz", *p.rate_hz}, {"cost", p.eval.cost}, {"requirements_pass", p.pass},
                   {"worst_saturation_fraction", worst_saturation(p)}});
  rate_json["rates"] = per;
  rate_json["lowest_passing_rate_hz"] =
      rc.lowest_passing_rate_hz ? nlohmann::ordered_json(*rc.lowest_passing_rate_hz) : nlohmann::ordered_json(nullptr);
  return rate_json;
}

Judged judge(const Config& cfg, const TuningSetup& setup, const TuneSummary& s) {
  Judged r;
  r.start = evaluate(setup.problem, setup.space.start);
  r.tuned = evaluate(setup.problem, s.gains);
  r.requirements = check_requirements(setup.problem, setup.requirements, r.tuned);
  const bool pass = all_pass(r.requirements);
  r.warnings = setup.warnings;
  for (const std::string& w : s.warnings) r.warnings.push_back(w);
  if (!pass) r.warnings.push_back("the tuned gains fail some requirements (table above); try a larger --budget, "
                                  "wider tuning.bounds or looser requirements");

  // Margins: how far the gains are from failing on the robot (tuner/analysis/margins.h).
  // After a SIGINT the outputs are written at once: margins and rates are not checked.
  MarginOptions mo;
  mo.seed = setup.options.seed;
  if (!s.interrupted) r.margins = deployment_margins(setup.problem, setup.requirements, s.gains, mo);
  // The step check: the answer at dt / 4 must be the answer at dt.
  if (!s.interrupted) {
    r.step = step_check(setup.problem, setup.requirements, s.gains);
    r.step_json = to_json(*r.step);
  }
  GainsVerdict v = verdict_from(cfg, pass, violated_user_constraints(setup, s.gains), r.margins,
                                r.step ? &*r.step : nullptr, "the tuned run", "set a smaller simulation.dt and tune again");
  if (s.interrupted) {
    v.deploy = v.margins_pass = false;
    v.text = "NOT decided: the search was interrupted, so the margins and rates were not checked (--resume continues it)";
  }
  const bool resolved = v.step_resolved;
  r.verdict = v.text;
  if (!resolved)
    r.warnings.push_back("the tuned gains give other numbers at dt / 4 (" + describe_step_check(*r.step) +
                         "): the search used a step too coarse for them; set a smaller simulation.dt");
  if (r.margins.deployed && !margins_pass(r.margins))
    r.warnings.push_back("the tuned gains have too little margin for the robot (" + describe_margins(r.margins) +
                         "): a larger --budget, or a deployment closer to the robot's");

  // Rates: the same requirements at common firmware rates (for a deployed
  // problem, the latency in controller periods), as `ddtune rate-check` does.
  if (!s.interrupted) r.rates = checkable_rates(setup);
  r.rate_check = rate_check(setup, s.gains, r.rates, "--rate");
  r.rate_json = rate_check_json(setup, r.rate_check);
  if (pass && !r.rates.empty() && !r.rate_check.lowest_passing_rate_hz && !r.margins.deployed)
    r.warnings.push_back("the tuned gains fail the requirements with the controller sampled at " +
                         format_double(r.rates.front()) + " Hz and every lower rate checked: tune for your robot's "
                         "deployment (leave out --ideal, or give deployment.rate_hz; docs/DEPLOY.md)");
  r.verdict_json = to_json(v);
  return r;
}

void print_outcome(const TuningSetup& setup, const TuneSummary& s, const Judged& r) {
  std::fprintf(stderr, "tune: %ld evaluations in %.1f s\n", s.evaluations, s.wall_time_s);
  print_gains("start", setup.space.start);
  print_gains("tuned", s.gains);
  const auto passed = [&](const Evaluation<double>& e) {
    long n = 0;
    for (const RequirementResult& q : check_requirements(setup.problem, setup.requirements, e)) n += q.pass;
    return n;
  };
  std::fprintf(stderr, "tune: start gains: cost %.6g, %ld of %zu requirements pass; tuned: cost %.6g, %ld pass\n",
               r.start.cost, passed(r.start), r.requirements.size(), r.tuned.cost, passed(r.tuned));
  std::fprintf(stderr, "tune: requirements (%s):\n%s", all_pass(r.requirements) ? "all pass" : "SOME FAIL",
               requirements_table(r.requirements).c_str());
  if (!r.rates.empty()) {
    std::string checked;
    for (double rate : r.rates) checked += (checked.empty() ? "" : ", ") + format_double(rate);
    const std::string result = r.rate_check.lowest_passing_rate_hz
                                   ? "requirements pass down to " + format_double(*r.rate_check.lowest_passing_rate_hz) + " Hz"
                                   : std::string("requirements fail at every rate checked");
    std::fprintf(stderr, "tune: with the controller sampled (%s Hz checked): %s\n", checked.c_str(), result.c_str());
  }
  if (r.margins.deployed || r.margins.gain_margin_up)
    std::fprintf(stderr, "tune: margins: %s\n", describe_margins(r.margins).c_str());
  if (r.step) std::fprintf(stderr, "tune: step check: %s\n", describe_step_check(*r.step).c_str());
  for (const std::string& w : r.warnings) std::fprintf(stderr, "tune: warning: %s\n", w.c_str());
  print_verdict("tune", r.verdict);
}

// The tuned config of a problem whose steps were refined: every scenario's dt
// is the refined problem's (the default problem's scenarios take the config's
// simulation.dt; a tuning scenario its own simulation.dt).
// (output_every follows dt, as in with_step, so a trajectory keeps its rows.)
void write_refined_steps(nlohmann::ordered_json& tuned, const TuningSetup& setup) {
  if (setup.problem.scenarios.empty()) return;
  auto put = [](nlohmann::ordered_json& sim, const SimOptions& o) {
    sim["dt"] = o.dt;
    sim["output_every"] = o.output_every;
  };
  if (setup.from_default) {
    put(tuned["simulation"], setup.problem.scenarios.front().scenario.sim);
    return;
  }
  nlohmann::ordered_json& list = tuned["tuning"]["scenarios"];
  for (std::size_t i = 0; i < list.size() && i < setup.problem.scenarios.size(); ++i)
    put(list[i]["simulation"], setup.problem.scenarios[i].scenario.sim);
}

// `g` on setup's problem as a one-evaluation summary.
TuneSummary evaluated_at(const TuningSetup& setup, const Gains& g) {
  Objective obj(setup.problem, setup.space, setup.options.context);
  const std::vector<double> x = setup.space.coordinates(g);
  obj.merit(x.data());
  return obj.summary("");
}

// The previous step's answer, evaluated at the finer step, replaces the new
// search's when it is better there (feasible first, then merit): auto seeds its
// own start, so the gains a refinement starts from need not be among the points
// it evaluates, and the answer must not get worse by being refined.
void keep_better(const TuningSetup& setup, const Gains& previous, TuneSummary& found) {
  const TuneSummary p = evaluated_at(setup, previous);
  found.evaluations += 1;
  if (!better_point(p.merit, p.max_violation, found.merit, found.max_violation)) return;
  found.gains = p.gains;
  found.cost = p.cost;
  found.merit = p.merit;
  found.max_violation = p.max_violation;
  found.evaluation = p.evaluation;
  found.evaluations_to_best = found.evaluations;
  found.warnings.push_back("at the finer step the gains it started from beat the new search's; they are kept");
}

// Whether every scenario of `p` refined by kStepRefinement stays within the
// steps a tuning run may take (experiments/config/run_limits.h).
bool refinable(const TuningProblem& p) {
  for (const CostScenario& cs : p.scenarios)
    if (cs.scenario.sim.steps() > kMaxTuningSteps / kStepRefinement) return false;
  return true;
}

// While the tuned run is not resolved by its step (and the search was not
// interrupted), the problem's dt is divided by kStepRefinement and the search
// runs again from the tuned gains, with the same budget: the answer is tuned at
// a step that resolves it, not only judged there (issue 25, item 1). Returns
// one record per refinement.
nlohmann::ordered_json refine_step(const TuneOpts& o, const Config& cfg, TuningSetup& setup, Searched& found,
                                   Judged& r) {
  nlohmann::ordered_json done = nlohmann::ordered_json::array();
  if (o.fixed_step || o.robust) return done;
  const Gains start = setup.space.start;
  long used = 0;
  for (int k = 0; k < kMaxStepRefinements && r.step && !r.step->resolved && !found.summary.interrupted &&
                  !interrupt_requested();
       ++k) {
    if (!refinable(setup.problem)) {
      r.warnings.push_back("not refined: a scenario at dt / " + std::to_string(kStepRefinement) + " would take more than " +
                           std::to_string(kMaxTuningSteps) + " steps");
      break;
    }
    std::optional<TuningProblem> fine = with_step(setup.problem, kStepRefinement);
    if (!fine) break;
    std::fprintf(stderr, "tune: the tuned run is not resolved at dt %g ms (%s); tuning again at dt %g ms from these gains\n",
                 1e3 * r.step->dt, r.step->moved.front().c_str(), 1e3 * r.step->dt / kStepRefinement);
    done.push_back({{"dt", r.step->dt},
                    {"cost", found.summary.cost},
                    {"evaluations", found.summary.evaluations},
                    {"gains", to_json(found.summary.gains)},
                    {"moved", r.step->moved}});
    used += found.summary.evaluations;
    setup.problem = std::move(*fine);
    setup.space.start = found.summary.gains;
    found = search(o, cfg, setup);
    found.summary.interrupted = found.summary.interrupted || interrupt_requested();
    if (!found.summary.interrupted) keep_better(setup, setup.space.start, found.summary);
    setup.space.start = start;  // reported as the configured start
    r = judge(cfg, setup, found.summary);
  }
  if (!done.empty()) {
    found.summary.evaluations += used;  // all the searches'
    std::fprintf(stderr, "tune: step used: dt %g ms (%zu refinement%s)\n",
                 1e3 * setup.problem.scenarios.front().scenario.sim.dt,
                 done.size(), done.size() == 1 ? "" : "s");
  }
  return done;
}

int run_tune(const TuneOpts& o, const EvalContext& ctx) {
  const Config cfg = with_deployment(load_tuning_config(o.config), o.overrides.deployment);
  TuningSetup setup = parse_tuning(cfg);
  apply_overrides(setup, o.overrides);
  if (!o.uncertainty_from.empty()) {  // checked before anything is written
    if (!o.robust) throw ConfigError("--uncertainty-from", "needs --robust (it sets the robust cost's robot samples)");
    std::vector<std::string> notes;
    (void)uncertainty_from_identification(o.uncertainty_from, {}, notes);
  }
  OutputSet out(o.out, "--out", {"tuning.json", "tuned_config.json"});
  CommandJournal journal(out, "tune", cfg, setup, o.overrides.resume,
                         "robust " + std::to_string(o.robust) + " " + std::to_string(o.robust_samples) + " " +
                             o.uncertainty_from + " " +
                             o.robust_objective);
  setup.options.context = journal.context(ctx);
  std::fprintf(stderr, "tune: controller %s\n", describe_deployment(cfg).c_str());
  for (const std::string& w : setup.warnings) std::fprintf(stderr, "tune: warning: %s\n", w.c_str());
  std::fprintf(stderr, "tune: %s, budget %ld evaluations, %zu scenarios%s, %d free gains, %zu requirements\n",
               setup.options.method.c_str(), setup.options.budget, setup.problem.scenarios.size(),
               setup.from_default ? " (robot-relative defaults)" : "", setup.space.dim(), setup.requirements.size());
  CommandMonitor monitor("tune", setup.options.budget * (o.robust ? 2 : 1), o.quiet);
  setup.options.monitor = monitor.monitor();

  Searched found = search(o, cfg, setup);
  TuneSummary& s = found.summary;
  s.interrupted = s.interrupted || monitor.interrupted();
  Judged r = judge(cfg, setup, s);
  const nlohmann::ordered_json refinements = refine_step(o, cfg, setup, found, r);
  monitor.end_search();

  TuningJsonParts parts;
  parts.cfg = &cfg;
  parts.setup = &setup;
  parts.summary = &s;
  parts.tuned_on = o.robust ? &found.robust_problem : &setup.problem;
  parts.start_cost = r.start.cost;
  parts.requirements = &r.requirements;
  parts.warnings = &r.warnings;
  parts.margins = &r.margins;
  parts.robust = o.robust ? &found.robust_report : nullptr;
  parts.nominal_cost = r.tuned.cost;
  parts.rate_check = &r.rate_json;
  parts.verdict = &r.verdict_json;
  parts.step_check = r.step ? &r.step_json : nullptr;
  parts.step_refinements = &refinements;
  out.write("tuning.json", tuning_json(parts).dump(2) + "\n");
  nlohmann::ordered_json tuned = tuned_config_json(cfg, setup.problem, s.gains);
  if (!refinements.empty()) write_refined_steps(tuned, setup);
  out.write("tuned_config.json", tuned.dump(2) + "\n");
  write_tune_figure(cfg, setup.problem, setup.space.start, s.gains, out.staging(), !o.no_plots);
  if (o.report) write_run_report(out, "tune", true);
  out.commit();
  print_outcome(setup, s, r);
  return monitor.finish(s.interrupted, s.evaluations);
}

}  // namespace

void register_tune(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<TuneOpts>();
  auto* sub = register_tuning_command(
      app, cmds, "tune",
      "Tune the gains for the configured robot on the tuning problem (the config's `tuning` section, or scenarios "
      "derived from the robot's own limits), check the requirements; write tuning.json and tuned_config.json (ready "
      "for `simulate`)",
      {.no_plots = "skip the figure tuning_responses.png (start against tuned gains; responses/*.csv are written)"}, o, run_tune, true);
  sub->add_flag("--robust", o->robust,
                "minimise a robust cost over seeded samples of the uncertain robot parameters (the config's "
                "sensitivity.uncertain, else 10 % on masses, inertias, geometry and motor constants); also tunes the "
                "nominal robot and compares both on sensitivity.samples fresh samples");
  sub->add_option("--robust-samples", o->robust_samples, "robot-parameter samples in the robust cost")
      ->capture_default_str()
      ->check(CLI::Range(1L, 1000L));
  sub->add_option("--robust-objective", o->robust_objective,
                  "mean, cvar (the mean of the worst (1 - sensitivity.cvar_alpha) fraction of samples) or worst")
      ->capture_default_str()
      ->check(CLI::IsMember({"mean", "cvar", "worst"}));
  sub->add_option("--uncertainty-from", o->uncertainty_from,
                  "with --robust: the robot uncertainty from `ddtune identify`'s identification.json: each estimated "
                  "parameter varies by its relative standard error (30 % where the log could not pin it down); the "
                  "others as the config's sensitivity.uncertain (docs/IDENTIFY.md, \"Into tuning\")");
  sub->add_flag("--fixed-step", o->fixed_step,
                "keep every scenario's dt: when the tuned run is not resolved at dt / 4 (the step check), only say so; "
                "by default the search runs again from the tuned gains at dt / 4 (at most twice), and tuned_config.json "
                "gets the step used");
}

}  // namespace ddtune
