#include "tuner/auto_tuner.h"

#include <algorithm>
#include <cmath>

#include "core/limits.h"
#include "tuner/sensitivity.h"
#include "tuner/staircase.h"

namespace ddtune {

namespace {

enum { kK1 = 0, kK2, kK3, kK4, kKP, kKI };

// Evaluations per local search of the global phase: on the test robots 40 (26
// starts at the default budget) found gains meeting every requirement for 4 of
// 4 seeds where 60 (17 starts) did for 2 of 4.
constexpr long kEvaluationsPerStart = 40;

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

}  // namespace

SearchSpace auto_space(const TuningProblem& p, const SearchSpace& given, nlohmann::json* details) {
  SearchSpace s = given;
  const Scenario& base = p.scenarios.front().scenario;
  const RobotLimits lim = robot_limits(base.robot, base.motor);
  nlohmann::json d;
  d["robot_limits"] = {{"v_max", lim.v_max}, {"a_max", lim.a_max}, {"tau_m", lim.tau_m},
                       {"circle_rate", lim.circle_rate}, {"V_max", lim.V_max}};

  // 2. Gauge.
  const bool gauge = find(s, kK1) && find(s, kK3) && find(s, kKP) && find(s, kKI);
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
  if (find(s, kKP)) s.start.KP_tau = simc.KP_tau;
  if (find(s, kKI)) s.start.KI_tau = simc.KI_tau;
  if (find(s, kK1)) s.start.K1 = 0.5 * k1_scale;
  place(find(s, kK1), k1_scale, 1e-3, 1e2);
  place(find(s, kK2), lim.v_max, 1e-3, 1e2);
  place(find(s, kK4), lim.v_max, 1e-4, 1e1);
  place(find(s, kKP), simc.KP_tau, 1e-2, 1e2);
  place(find(s, kKI), simc.KI_tau, 1e-7, 1e2);
  nlohmann::json bounds = nlohmann::json::object();
  for (FreeGain& f : s.free) {
    s.start[f.index] = std::clamp(s.start[f.index], f.lower, f.upper);
    bounds[Gains::kNames[static_cast<std::size_t>(f.index)]] = {f.lower, f.upper};
  }
  d["bounds"] = bounds;
  if (details) *details = d;
  return s;
}

TuneSummary run_auto(const TuningProblem& p, const SearchSpace& given, const TunerOptions& o) {
  nlohmann::json details;
  const SearchSpace space = auto_space(p, given, &details);
  const auto t0 = std::chrono::steady_clock::now();

  // 4. Global: many short local searches (a 6 x 6 scan of KP_tau and K1 as
  // starts was tried and found feasible gains less often than uniform starts).
  TunerOptions g = o;
  g.method = "multistart";
  g.budget = std::max(1L, o.budget * 7 / 10);
  g.starts = std::clamp(g.budget / kEvaluationsPerStart, 2L, 64L);
  const TuneSummary global = tune(p, space, g);

  // 5. Polish from the best point with what is left.
  TunerOptions l = o;
  l.method = "LN_BOBYQA";
  l.budget = std::max(0L, o.budget - global.evaluations);
  l.initial_step = 0.02;  // decades
  l.xtol_rel = 1e-8;
  TuneSummary best = global;
  TuneSummary polish;
  const bool stopped = o.monitor && o.monitor->stopped();
  if (!stopped && l.budget >= minimum_budget("LN_BOBYQA", space.dim())) {
    SearchSpace from = space;
    from.start = global.gains;
    polish = tune(p, from, l);
    for (const HistoryPoint& h : polish.history)
      if (h.best_merit < best.history.back().best_merit || !(best.max_violation <= 0))
        best.history.push_back({global.evaluations + h.evaluations, h.best_merit, h.wall_s + global.wall_time_s});
    if (better_point(polish.merit, polish.max_violation, global.merit, global.max_violation)) {
      best.gains = polish.gains;
      best.evaluation = polish.evaluation;
      best.cost = polish.cost;
      best.merit = polish.merit;
      best.max_violation = polish.max_violation;
      best.evaluations_to_best = global.evaluations + polish.evaluations_to_best;
      best.wall_to_best_s = global.wall_time_s + polish.wall_to_best_s;
    }
    best.evaluations = global.evaluations + polish.evaluations;
  }
  best.method = "auto";
  best.space = space;
  best.warnings.clear();
  best.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  details["global"] = history_json(global);
  if (!polish.method.empty()) details["polish"] = history_json(polish);

  best.interrupted = o.monitor && o.monitor->stopped();
  if (best.interrupted) {  // the best point so far, without the analysis of step 6
    best.details = details;
    return best;
  }
  // 6. Standard errors and identifiability of the tuned gains.
  const LocalSensitivity ls = local_sensitivity(p, space, best.gains);
  details["identifiability"] = {{"gains", ls.fit_gains},
                                {"standard_error_log10", ls.standard_error_log10},
                                {"relative_standard_error", ls.relative_standard_error},
                                {"eigenvalues", ls.eigenvalues},
                                {"condition_number", ls.condition_number},
                                {"warnings", ls.warnings}};
  best.details = details;
  return best;
}

}  // namespace ddtune
