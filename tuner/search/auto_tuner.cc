#include "tuner/search/auto_tuner.h"

#include <algorithm>
#include <cmath>

#include "core/limits.h"
#include "tuner/eval/batch.h"
#include "tuner/eval/journal.h"
#include "tuner/analysis/sensitivity.h"
#include "tuner/search/staircase.h"

namespace ddtune {

namespace {

// Evaluations per local search of the global phase: on the test robots 40 (26
// starts at the default budget) found gains meeting every requirement for 4 of
// 4 seeds where 60 (17 starts) did for 2 of 4.
constexpr long kEvaluationsPerStart = 40;

// Racing in the global phase: after BOBYQA's initial design (2 dim + 1 points)
// and two model steps, only the kRaceKeep best starts go on. On 12 tunes
// (paper, heavy24, small12, tiny6 x seeds 1-3; 26 starts each) the start that
// won the unraced multistart ranked 1st or 2nd at that point (at most 5th
// after the initial design alone); on those, 5 inductive tunes and 16 random
// variants of the test robots racing kept the unraced winner every time.
constexpr long kRaceKeep = 8;

// The polish stops when BOBYQA's steps fall below this (relative, in log10
// coordinates). On those 12 tunes 1e-5 against 1e-8 took 55-116 polish
// evaluations instead of 84-542 and changed the cost by at most 3.8e-5
// (relative), every requirement's pass unchanged.
constexpr double kPolishXtol = 1e-5;

// The deployed problem's second multistart (global_and_polish): its box is the
// first one's best point times or divided by this factor, with this many starts.
constexpr double kLocalBoxFactor = 3.0;
constexpr long kLocalStarts = 24;
long race_after(int dim) { return 2L * dim + 3; }

FreeGain* find(SearchSpace& s, int index) {
  for (FreeGain& f : s.free)
    if (f.index == index) return &f;
  return nullptr;
}

void place(FreeGain* f, double scale, double lo, double hi) {
  if (!f || f->user_bounds || f->scale != GainScale::kLog || !(scale > 0) || !std::isfinite(scale)) return;
  f->lower = scale * lo;
  f->upper = scale * hi;
}

nlohmann::json history_json(const TuneSummary& s) {
  return {{"method", s.method}, {"evaluations", s.evaluations}, {"merit", s.merit}, {"cost", s.cost},
          {"max_constraint_violation", s.max_violation}, {"details", s.details}};
}

double max_violation_of(const std::vector<double>& g) {
  double s = 0;
  for (double v : g) s = std::max(s, v);
  return s;
}

// Appends a later search phase, started from `into`'s best point after
// `before` evaluations and `wall` seconds, to `into`: the history points that
// improve on it, its best point when better (better_point), and its evaluations.
void adopt_phase(TuneSummary& into, const TuneSummary& later, long before, double wall) {
  for (const HistoryPoint& h : later.history)
    if (h.best_merit < into.history.back().best_merit || !(into.max_violation <= 0))
      into.history.push_back({before + h.evaluations, h.best_merit, h.wall_s + wall});
  if (better_point(later.merit, later.max_violation, into.merit, into.max_violation)) {
    into.gains = later.gains;
    into.evaluation = later.evaluation;
    into.cost = later.cost;
    into.merit = later.merit;
    into.max_violation = later.max_violation;
    into.evaluations_to_best = before + later.evaluations_to_best;
    into.wall_to_best_s = wall + later.wall_to_best_s;
  }
  into.evaluations = before + later.evaluations;
}

bool deployed_problem(const TuningProblem& p) {
  return std::any_of(p.scenarios.begin(), p.scenarios.end(),
                     [](const CostScenario& cs) { return cs.scenario.deployment.has_value(); });
}

// Steps 4 and 5 on problem p: the global multistart with 70 % of o.budget, then
// the polish from its best point with the rest. details gets "global" and
// "polish"; local_optima holds the polished point, then the multistart's.
//
// On a deployed problem (noisy readings, latency) the landscape is rugged: the
// settling time and the limiter counts jump where the noise lifts the error
// over the radius or the command over the rail. There the global budget is
// split: a first multistart (half of its starts), then a second one in the box
// within a factor kLocalBoxFactor of the first one's best point. On the test
// robots (seeds 1-2) this met more requirements than one multistart of all the
// starts, or more starts in the whole box.
TuneSummary global_and_polish(const TuningProblem& p, const SearchSpace& space, const TunerOptions& o,
                              nlohmann::json& details) {
  // 4. Global: many short local searches (a 6 x 6 scan of KP_tau and K1 as
  // starts was tried and found feasible gains less often than uniform starts).
  const bool deployed = deployed_problem(p);
  TunerOptions g = o;
  g.method = "multistart";
  g.budget = std::max(1L, o.budget * 7 / 10);
  g.starts = std::clamp(g.budget / kEvaluationsPerStart, 2L, 64L);
  g.race_after = race_after(space.dim());
  g.race_keep = kRaceKeep;
  TuneSummary global = tune(p, space, g);
  if (deployed && !(o.monitor && o.monitor->stopped())) {
    SearchSpace local = space;
    local.start = global.gains;
    nlohmann::json box = nlohmann::json::array();  // each gain's second box, beside the whole one
    for (FreeGain& f : local.free) {
      const double x = global.gains[f.index];
      if (f.scale != GainScale::kLog || !(x > 0)) continue;
      const double lower = f.lower, upper = f.upper;
      f.lower = std::max(f.lower, x / kLocalBoxFactor);
      f.upper = std::min(f.upper, x * kLocalBoxFactor);
      box.push_back({{"gain", Gains::kNames[static_cast<std::size_t>(f.index)]}, {"center", x}, {"lower", f.lower},
                     {"upper", f.upper}, {"search_lower", lower}, {"search_upper", upper}});
    }
    TunerOptions l2 = g;
    l2.budget = g.budget - global.evaluations;
    l2.starts = kLocalStarts;
    l2.seed = o.seed + 1;
    if (l2.budget >= l2.starts * (g.race_after + 1)) {
      const TuneSummary second = tune(p, local, l2);
      details["global_local_box"] = history_json(second);
      details["global_local_box"]["box"] = box;
      details["global_local_box"]["box_factor"] = kLocalBoxFactor;
      adopt_phase(global, second, global.evaluations, global.wall_time_s);
      global.wall_time_s += second.wall_time_s;
      for (const Gains& x : second.local_optima) global.local_optima.push_back(x);
    }
  }

  // 5. Polish from the best point with what is left.
  TunerOptions l = o;
  l.method = "LN_BOBYQA";
  l.budget = std::max(0L, o.budget - global.evaluations);
  l.initial_step = 0.02;  // decades
  l.xtol_rel = kPolishXtol;
  TuneSummary best = global;
  TuneSummary polish;
  const bool stopped = o.monitor && o.monitor->stopped();
  if (!stopped && l.budget >= minimum_budget("LN_BOBYQA", space.dim())) {
    SearchSpace from = space;
    from.start = global.gains;
    polish = tune(p, from, l);
    adopt_phase(best, polish, global.evaluations, global.wall_time_s);
  }
  best.local_optima.clear();
  best.local_optima.push_back(best.gains);
  for (const Gains& x : global.local_optima)
    if (!(x == best.gains)) best.local_optima.push_back(x);
  details["global"] = history_json(global);
  details["global"]["budget"] = g.budget;
  if (!polish.method.empty()) {
    details["polish"] = history_json(polish);
    details["polish"]["xtol_rel"] = l.xtol_rel;
    details["polish"]["initial_step_decades"] = l.initial_step;
  }
  return best;
}

// Step 6: standard errors and identifiability of the tuned gains.
void add_identifiability(const TuningProblem& p, const SearchSpace& space, const Gains& g, nlohmann::json& details) {
  const LocalSensitivity ls = local_sensitivity(p, space, g);
  // Non-finite numbers (a standard error that is not available, an infinite
  // condition number) are null.
  auto finite = [](const std::vector<double>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (double x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
    return a;
  };
  details["identifiability"] = {
      {"available", ls.fit_available},
      {"not_available", ls.fit_available ? nlohmann::json(nullptr) : nlohmann::json(ls.fit_not_available)},
      {"gains", ls.fit_gains},
      {"standard_error_log10", finite(ls.standard_error_log10)},
      {"relative_standard_error", finite(ls.relative_standard_error)},
      {"eigenvalues", ls.eigenvalues},
      {"condition_number", std::isfinite(ls.condition_number) ? nlohmann::json(ls.condition_number) : nlohmann::json(nullptr)},
      {"warnings", ls.warnings}};
}

}  // namespace

SearchSpace auto_space(const TuningProblem& p, const SearchSpace& given, nlohmann::json* details) {
  SearchSpace s = given;
  const Scenario& base = p.scenarios.front().scenario;
  const RobotLimits lim = robot_limits(base.robot, base.motor);
  nlohmann::json d;
  d["robot_limits"] = {{"v_max", lim.v_max}, {"a_max", lim.a_max}, {"tau_m", lim.tau_m},
                       {"circle_rate", lim.circle_rate}, {"V_max", lim.V_max}};

  // 2. Gauge.
  const bool gauge = find(s, kK1) && find(s, kK3) && find(s, kKPtau) && find(s, kKItau);
  if (!(s.start.K3 > 0) && find(s, kK3)) s.start.K3 = 1.0;
  if (gauge) {
    s.free.erase(std::remove_if(s.free.begin(), s.free.end(), [](const FreeGain& f) { return f.index == kK3; }),
                 s.free.end());
    d["gauge"] = "K3 held at " + std::to_string(s.start.K3) +
                 ": K1, K3 x c with KP_tau, KI_tau / c leave the voltages unchanged";
  } else {
    d["gauge"] = "none (K1, K3, KP_tau and KI_tau are not all free)";
  }

  // 1. Seed, 3. bounds.
  const double K3 = s.start.K3 > 0 ? s.start.K3 : 1.0;
  const SimcDesign simc = simc_speed_loop(base.robot, base.motor, K3);
  d["simc"] = {{"K3", K3}, {"K", simc.K}, {"tau_m", simc.tau_m}, {"Kc", simc.Kc}, {"tau_I", simc.tau_I},
               {"KP_tau", simc.KP_tau}, {"KI_tau", simc.KI_tau}};
  const double k1_scale = K3 / lim.tau_m;
  if (find(s, kKPtau)) s.start.KP_tau = simc.KP_tau;
  if (find(s, kKItau)) s.start.KI_tau = simc.KI_tau;
  if (find(s, kK1)) s.start.K1 = 0.5 * k1_scale;
  if (base.deployment && deployed_problem(p)) {
    // The deployed seed: the PI's integral path carries the distance and heading
    // terms (KI_tau K3 the position gain), its proportional path only a light
    // speed damping (KP_tau K3), so noisy speed and yaw-rate readings meet a small
    // gain. The ratios are those of the feasible CRS2 optima of the test robots
    // at the default deployment (docs/TUNING.md, "The deployed problem").
    if (find(s, kK1)) s.start.K1 = 0.1 * k1_scale;
    if (find(s, kK2)) s.start.K2 = 2.0 * lim.v_max;
    if (find(s, kK4)) s.start.K4 = 0.5 * lim.v_max;
    if (find(s, kKPtau)) s.start.KP_tau = 0.08 * simc.KP_tau;
    if (find(s, kKItau)) s.start.KI_tau = 0.25 * simc.KI_tau;
    d["seed"] = "deployed: K1 0.1 K3 / tau_m, K2 2 v_max, K4 0.5 v_max, KP_tau 0.08 and KI_tau 0.25 times SIMC's";
  } else {
    d["seed"] = "SIMC: KP_tau, KI_tau of the speed loop, K1 0.5 K3 / tau_m";
  }
  place(find(s, kK1), k1_scale, 1e-3, 1e2);
  place(find(s, kK2), lim.v_max, 1e-3, 1e2);
  place(find(s, kK4), lim.v_max, 1e-4, 1e1);
  if (base.deployment && deployed_problem(p)) {
    // Noisy speed readings through KP_tau K3 above SIMC's speed-loop gain make
    // the voltages wander (voltage_variation); an integral path too weak to
    // carry the position loop leaves the proportional gains to amplify the noise.
    place(find(s, kKPtau), simc.KP_tau, 1e-3, 1.0);
    place(find(s, kKItau), simc.KI_tau, 1e-3, 1e1);
  } else {
    place(find(s, kKPtau), simc.KP_tau, 1e-2, 1e2);
    place(find(s, kKItau), simc.KI_tau, 1e-7, 1e2);
  }
  nlohmann::json bounds = nlohmann::json::object();
  for (FreeGain& f : s.free) {
    s.start[f.index] = std::clamp(s.start[f.index], f.lower, f.upper);
    bounds[Gains::kNames[static_cast<std::size_t>(f.index)]] = {f.lower, f.upper};
  }
  d["bounds"] = bounds;
  if (details) *details = d;
  return s;
}

std::optional<TuningProblem> quasi_static_surrogate(const TuningProblem& p, nlohmann::json* details) {
  TuningProblem q = p;
  double tau_e = 0, tau_m = INFINITY, dt = INFINITY;
  bool any = false;
  for (CostScenario& cs : q.scenarios) {
    Scenario& sc = cs.scenario;
    if (!sc.motor.inductance) continue;
    any = true;
    tau_e = std::max(tau_e, sc.motor.L_a / sc.motor.R_a);
    tau_m = std::min(tau_m, robot_limits(sc.robot, sc.motor).tau_m);
    dt = std::min(dt, sc.sim.dt);
    sc.motor.inductance = false;
    sc.sim.electrical_substeps = 0;  // one RK4 step per dt
  }
  if (!any) return std::nullopt;
  if (details)
    *details = {{"model", "quasi-static motor (L_a -> 0)"},
                {"tau_e", tau_e},
                {"tau_m", tau_m},
                {"tau_e_over_tau_m", tau_e / tau_m},
                {"tau_e_over_dt", tau_e / dt}};
  return q;
}

TuneSummary refine(const TuningProblem& p, const SearchSpace& space, const std::vector<Gains>& candidates,
                   const TunerOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto since = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  std::vector<Gains> c;
  for (const Gains& g : candidates) {
    if (static_cast<long>(c.size()) >= kRefineCandidates) break;
    if (std::find(c.begin(), c.end(), g) == c.end()) c.push_back(g);
  }
  if (c.empty()) c.push_back(space.start);
  // All candidates at once: lanes of batches (tuner/eval/batch.h), the same bits as one by one.
  const std::vector<Evaluation<double>> e = journaled_evaluate_many(o.context, p, problem_fingerprint(p), c);
  const Objective merit(p, space);
  std::size_t b = 0;
  TuneSummary best;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const double m = merit.merit_of(e[k]), v = max_violation_of(e[k].constraints);
    if (o.monitor) o.monitor->record(1, m, v <= 0);
    if (k == 0 || better_point(m, v, best.merit, best.max_violation)) {
      b = k;
      best.merit = m;
      best.max_violation = v;
      best.history.push_back({static_cast<long>(k) + 1, m, since()});
    }
  }
  best.method = "auto";
  best.gains = c[b];
  best.space = space;
  best.cost = e[b].cost;
  best.evaluations = static_cast<long>(c.size());
  best.evaluations_to_best = static_cast<long>(b) + 1;
  best.wall_to_best_s = since();

  // The polish on p from the best candidate.
  TunerOptions l = o;
  l.method = "LN_BOBYQA";
  l.budget = o.budget - best.evaluations;
  l.initial_step = kRefineStep;
  l.xtol_rel = kPolishXtol;
  TuneSummary polish;
  const bool stopped = o.monitor && o.monitor->stopped();
  if (!stopped && l.budget >= minimum_budget("LN_BOBYQA", space.dim())) {
    SearchSpace from = space;
    from.start = best.gains;
    polish = tune(p, from, l);
    const double offset_s = since() - polish.wall_time_s;
    for (const HistoryPoint& h : polish.history)
      if (h.best_merit < best.history.back().best_merit)
        best.history.push_back({best.evaluations + h.evaluations, h.best_merit, h.wall_s + offset_s});
    if (better_point(polish.merit, polish.max_violation, best.merit, best.max_violation)) {
      best.gains = polish.gains;
      best.cost = polish.cost;
      best.merit = polish.merit;
      best.max_violation = polish.max_violation;
      best.evaluations_to_best = best.evaluations + polish.evaluations_to_best;
      best.wall_to_best_s = offset_s + polish.wall_to_best_s;
    }
    best.evaluations += polish.evaluations;
  }
  if (!polish.method.empty() && best.gains == polish.gains)
    best.evaluation = polish.evaluation;
  else  // a journal record has cost and constraints only: evaluate again for the metrics
    best.evaluation = e[b].metrics.size() == p.scenarios.size() ? e[b] : evaluate(p, c[b], o.context.chunks);
  best.local_optima = {best.gains};
  best.wall_time_s = since();
  best.interrupted = o.monitor && o.monitor->stopped();
  nlohmann::json cand = nlohmann::json::array();
  for (const Evaluation<double>& x : e)
    cand.push_back({{"cost", x.cost}, {"merit", merit.merit_of(x)}, {"max_constraint_violation", max_violation_of(x.constraints)}});
  best.details = {{"candidates", c.size()}, {"candidate_results", cand}, {"best_candidate", b}};
  if (!polish.method.empty()) best.details["polish"] = history_json(polish);
  return best;
}

namespace {

TuneSummary auto_impl(const TuningProblem& p, const SearchSpace& given, const TunerOptions& o, bool multifidelity) {
  nlohmann::json details;
  const SearchSpace space = auto_space(p, given, &details);
  const auto t0 = std::chrono::steady_clock::now();
  nlohmann::json surrogate_details;
  const long true_budget = std::max(minimum_budget("LN_BOBYQA", space.dim()) + kRefineCandidates, o.budget / 10);
  const std::optional<TuningProblem> qs =
      multifidelity && o.budget >= kMinSurrogateBudget ? quasi_static_surrogate(p, &surrogate_details) : std::nullopt;
  TuneSummary best;
  if (!qs) {
    best = global_and_polish(p, space, o, details);
    details["evaluations"] = {{"global", details["global"]["evaluations"]},
                              {"polish", details.contains("polish") ? details["polish"]["evaluations"] : nlohmann::json(0)}};
  } else {
    // 4-5 on the quasi-static motor, then 7-8 on the true (inductive) model.
    TunerOptions so = o;
    so.budget = o.budget - true_budget;
    const TuneSummary cheap = global_and_polish(*qs, space, so, surrogate_details);
    surrogate_details["cost"] = cheap.cost;
    surrogate_details["evaluations"] = cheap.evaluations;
    TunerOptions r = o;
    r.budget = true_budget;
    best = refine(p, space, cheap.local_optima, r);
    details["surrogate"] = surrogate_details;
    details["refine"] = best.details;
    details["evaluations"] = {{"quasi_static", cheap.evaluations}, {"true_model", best.evaluations}};
    for (HistoryPoint& h : best.history) {
      h.evaluations += cheap.evaluations;
      h.wall_s += cheap.wall_time_s;
    }
    best.evaluations += cheap.evaluations;
    best.evaluations_to_best += cheap.evaluations;
    best.wall_to_best_s += cheap.wall_time_s;
  }
  best.method = "auto";
  best.space = space;
  best.warnings.clear();
  best.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  best.interrupted = o.monitor && o.monitor->stopped();
  if (!best.interrupted) add_identifiability(p, space, best.gains, details);  // not when stopped: the best so far
  best.details = details;
  return best;
}

}  // namespace

TuneSummary run_auto(const TuningProblem& p, const SearchSpace& given, const TunerOptions& o) {
  return auto_impl(p, given, o, false);
}

TuneSummary run_auto_multifidelity(const TuningProblem& p, const SearchSpace& given, const TunerOptions& o) {
  return auto_impl(p, given, o, true);
}

TuneSummary run_auto_robust(const TuningProblem& nominal, const TuningProblem& robust, const SearchSpace& given,
                            const TunerOptions& o, TuneSummary* nominal_out) {
  const auto t0 = std::chrono::steady_clock::now();
  TunerOptions no = o;
  no.method = "auto";
  const TuneSummary n = tune(nominal, given, no);
  TunerOptions r = o;
  r.budget = robust_refine_budget(o.budget, n.space.dim());
  TuneSummary best = refine(robust, n.space, n.local_optima, r);
  nlohmann::json d;
  d["warm_start"] = "the nominal robot's local optima (auto), best first, evaluated on the robot samples; LN_BOBYQA "
                    "on the samples from the best";
  d["nominal"] = history_json(n);
  d["refine"] = best.details;
  d["evaluations"] = {{"nominal", n.evaluations}, {"robust", best.evaluations}};
  best.method = "auto";
  best.space = n.space;
  best.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  best.interrupted = best.interrupted || (o.monitor && o.monitor->stopped());
  if (!best.interrupted) add_identifiability(robust, n.space, best.gains, d);
  best.details = d;
  for (const std::string& w : bound_warnings(best.space, best.gains)) best.warnings.push_back(w);
  if (nominal_out) *nominal_out = n;
  return best;
}

long robust_refine_budget(long budget, int dim) {
  return std::max(minimum_budget("LN_BOBYQA", dim) + kRefineCandidates, budget / kRobustBudgetDivisor);
}

}  // namespace ddtune
