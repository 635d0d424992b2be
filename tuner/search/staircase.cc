#include "tuner/search/staircase.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <type_traits>
#include <variant>

#include "core/base/detmath.h"
#include "core/model.h"
#include "core/target_fields.h"
#include "cost/problem.h"
#include "tuner/eval/batch.h"
#include "tuner/eval/journal.h"
#include "tuner/eval/result_json.h"
#include "tuner/eval/search_space.h"
#include "tuner/search/tuner.h"

namespace ddtune {

namespace {

constexpr int kGridPoints = 9;         // coarse log10 grid of the 1-D steps
constexpr double kLogTolerance = 1e-3; // golden section stops below this bracket width (decades)
constexpr double kPi = 3.14159265358979323846;

std::string number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

/// "rms_error + 0.5 final_error"
std::string describe(const std::vector<CostTerm>& terms) {
  std::string s;
  for (const CostTerm& t : terms) {
    if (!s.empty()) s += " + ";
    const double w = t.weight / t.scale;
    if (w != 1.0) s += number(w) + " ";
    s += metric_name(t.metric);
  }
  return s;
}

/// One step's criterion and what is recorded about its scenario.
struct Criterion {
  TuningProblem problem;
  std::string text;
  nlohmann::json scenario;
};

Criterion make_criterion(const Scenario& base, const Target& target, double duration, std::vector<CostTerm> terms,
                         nlohmann::json extra) {
  Scenario sc = base;
  sc.target = target;
  sc.sim.duration = duration;
  sc.sim.initial_state = InitialState{};
  sc.sim.metrics_from = 0;
  Criterion c;
  c.text = describe(terms);
  c.problem.scenarios.push_back(CostScenario{"staircase", sc, 1.0, std::move(terms)});
  c.scenario = {{"target", to_json(target)}, {"duration", duration}, {"dt", sc.sim.dt},
                {"initial_state", {0, 0, 0, 0, 0}}};
  c.scenario.update(extra);
  return c;
}

/// How a step scores gains: its own criterion, and (guarded) the earlier
/// criteria and the check as constraints. Compared feasible first, then by merit.
struct Score {
  double own = 0;        ///< the step's own criterion
  double merit = 0;      ///< own + penalty of the guards' violations
  double violation = 0;  ///< max(0, max_i g_i) over the guards
  int worst = -1;        ///< the guard of that violation (index into the problem's constraints), -1 if none
  double penalty = 0;    ///< the guards' part of the merit
};
bool better(const Score& a, const Score& b) { return better_point(a.merit, a.violation, b.merit, b.violation); }

Score score_from(const Evaluation<double>& e) {
  Score s;
  s.own = e.scenario_cost.front();
  s.merit = e.cost;
  for (std::size_t i = 0; i < e.constraints.size(); ++i) {
    const double c = e.constraints[i];
    s.penalty += Objective::kPenaltyWeight * (c > 0 ? c * c : 0);
    if (c > s.violation) {
      s.violation = c;
      s.worst = static_cast<int>(i);
    }
  }
  s.merit += s.penalty;
  return s;
}

/// The scores of candidates, evaluated together (batched, through the journal:
/// cost and constraints only on a memo hit).
std::vector<Score> scores_of(const EvalContext& ctx, const TuningProblem& p, const std::vector<Gains>& cand) {
  const std::uint64_t fingerprint = ctx.journal ? problem_fingerprint(p) : 0;
  std::vector<Score> out;
  for (const Evaluation<double>& e : journaled_evaluate_many(ctx, p, fingerprint, cand)) out.push_back(score_from(e));
  return out;
}

Score score_of(const EvalContext& ctx, const TuningProblem& p, const Gains& g) {
  return score_from(journaled_evaluate(ctx, p, g));
}

/// Result of a search over one or more gains.
struct SearchResult {
  Gains gains;
  Score before, after;
  long evaluations = 0;
  nlohmann::json details;
};

/// Gain `index` over log10 of its default bounds: the start value and a
/// 9-point grid (in parallel), then golden section in the bracket formed by the
/// neighbours of the best candidate. Ties keep the earlier candidate, the start
/// first, so a flat criterion leaves the gain alone.
// The golden section's first bracket: of the points inside the bounds, sorted
// by coordinate (the start, coordinate 0, joins them when it lies strictly
// inside), the best point's two neighbours.
std::pair<double, double> grid_bracket(const std::vector<double>& coord, const std::vector<Score>& score, double lo,
                                       double hi) {
  std::vector<std::pair<double, Score>> pts;
  for (std::size_t i = 0; i < coord.size(); ++i)
    if (i > 0 || (coord[0] > lo && coord[0] < hi)) pts.emplace_back(coord[i], score[i]);
  std::stable_sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::size_t b = 0;
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (better(pts[i].second, pts[b].second)) b = i;
  return {pts[b > 0 ? b - 1 : 0].first, pts[std::min(b + 1, pts.size() - 1)].first};
}

// The grid's candidates (the start, candidate 0, left out) as staircase.json records them.
nlohmann::json grid_json(const std::vector<Gains>& cand, const std::vector<Score>& score, int index) {
  nlohmann::json grid = nlohmann::json::array();
  for (std::size_t i = 1; i < cand.size(); ++i)
    grid.push_back({{"gain", cand[i][index]}, {"cost", score[i].own}, {"merit", score[i].merit}});
  return grid;
}

SearchResult search_one_gain(const EvalContext& ctx, const TuningProblem& p, const Gains& start, int index,
                             long budget) {
  const FreeGain f = default_free_gain(index);
  const double lo = det::log10(f.lower), hi = det::log10(f.upper);
  auto gains_at = [&](double x) {
    Gains g = start;
    g[index] = det::exp10(x);
    return g;
  };

  // Candidate 0 is the start exactly; then the grid.
  std::vector<Gains> cand{start};
  std::vector<double> coord{start[index] > 0 ? det::log10(start[index]) : -std::numeric_limits<double>::infinity()};
  for (int i = 0; i < kGridPoints; ++i) {
    const double x = lo + (hi - lo) * i / (kGridPoints - 1);
    cand.push_back(gains_at(x));
    coord.push_back(x);
  }
  const std::vector<Score> score = scores_of(ctx, p, cand);
  long evaluations = static_cast<long>(cand.size());

  std::size_t best = 0;
  for (std::size_t i = 1; i < cand.size(); ++i)
    if (better(score[i], score[best])) best = i;
  Gains best_gains = cand[best];
  Score best_score = score[best];

  const std::pair<double, double> first_bracket = grid_bracket(coord, score, lo, hi);
  double a = first_bracket.first, c = first_bracket.second;

  // Golden section on [a, c].
  const double r = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = c - r * (c - a), x2 = a + r * (c - a);
  auto consider = [&](double x, const Score& fx) {
    if (better(fx, best_score)) {
      best_score = fx;
      best_gains = gains_at(x);
    }
  };
  long golden = 0;
  if (budget - evaluations >= 2 && c - a > kLogTolerance) {
    const std::vector<Score> f12 = scores_of(ctx, p, {gains_at(x1), gains_at(x2)});
    Score f1 = f12[0], f2 = f12[1];
    evaluations += 2;
    golden += 2;
    consider(x1, f1);
    consider(x2, f2);
    while (evaluations < budget && c - a > kLogTolerance) {
      if (!better(f2, f1)) {  // minimum in [a, x2]
        c = x2;
        x2 = x1;
        f2 = f1;
        x1 = c - r * (c - a);
        f1 = score_of(ctx, p, gains_at(x1));
        consider(x1, f1);
      } else {  // minimum in [x1, c]
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + r * (c - a);
        f2 = score_of(ctx, p, gains_at(x2));
        consider(x2, f2);
      }
      ++evaluations;
      ++golden;
    }
  }

  SearchResult res;
  res.gains = best_gains;
  res.before = score[0];
  res.after = best_score;
  res.evaluations = evaluations;
  res.details = {{"bounds", {f.lower, f.upper}},
                 {"grid", grid_json(cand, score, index)},
                 {"bracket_log10", {first_bracket.first, first_bracket.second}},
                 {"golden_evaluations", golden},
                 {"final_bracket_log10", {a, c}}};
  return res;
}

/// The criteria of the six steps on a robot (the same every sweep).
struct StepPlan {
  int number;
  std::string title;
  std::vector<int> gains;  ///< indices tuned (step 1: KP_tau, KI_tau by SIMC; step 6: all)
  Criterion criterion;
};

std::vector<StepPlan> plan_steps(const Scenario& base) {
  const double v_max = max_speed(base.robot, base.motor);
  const double omega_max = max_yaw_rate(base.robot, base.motor);
  const nlohmann::json limits = {{"v_max", v_max}, {"omega_max", omega_max}};
  auto with_limits = [&](nlohmann::json j) {
    j.update(limits);
    return j;
  };
  std::vector<StepPlan> steps;
  const LineTarget slow_line{{1.0, 0.0}, 0.1 * v_max, 0.0};
  steps.push_back({1, "inner motor loop (KP_tau, KI_tau)", {kKPtau, kKItau},
                   make_criterion(base, slow_line, 10.0, {{MetricId::kRmsError, 1.0, 1.0}},
                                  with_limits({{"target_speed", 0.1 * v_max}}))});
  steps.push_back({2, "distance error, slow straight line (K1)", {kK1},
                   make_criterion(base, slow_line, 10.0,
                                  {{MetricId::kRmsError, 1.0, 1.0}, {MetricId::kFinalError, 0.5, 1.0}},
                                  with_limits({{"target_speed", 0.1 * v_max}}))});
  const LineTarget fast_line{{1.0, 0.0}, 0.9 * v_max, 0.0};
  steps.push_back({3, "distance error, fast straight line (K3)", {kK3},
                   make_criterion(base, fast_line, 10.0,
                                  {{MetricId::kRmsError, 1.0, 1.0},
                                   {MetricId::kSaturationFraction, 1.0, 1.0},
                                   {MetricId::kMaxError, 0.1, 1.0}},
                                  with_limits({{"target_speed", 0.9 * v_max}}))});
  const double theta = kPi / 4;
  const LineTarget angled{{det::cos(theta), det::sin(theta)}, 0.5 * v_max, theta};
  steps.push_back({4, "straight line at a constant angle (K2)", {kK2},
                   make_criterion(base, angled, 10.0,
                                  {{MetricId::kRmsError, 1.0, 1.0},
                                   {MetricId::kRmsHeadingError, 1.0, 1.0},
                                   {MetricId::kHeadingOvershoot, 1.0, 1.0}},
                                  with_limits({{"target_speed", 0.5 * v_max}}))});
  {
    const double v_c = 0.5 * v_max;
    const double rate_limit = std::min(omega_max, circle_rate_limit(base.robot, base.motor, v_c));
    const double rate = 0.9 * rate_limit;
    // A robot that cannot turn at that speed at all gets a circle of radius 1 m
    // at a tenth of omega_max, so the step still runs (its criterion is then
    // only indicative).
    const double rho = rate > 0 ? v_c / rate : 1.0;
    const CircleTarget circle{{0.0, rho}, rho, rate > 0 ? rate : 0.1 * omega_max, -kPi / 2};
    steps.push_back({5, "constant angular velocity (K4)", {kK4},
                     make_criterion(base, circle, 10.0,
                                    {{MetricId::kRmsHeadingError, 1.0, 1.0}, {MetricId::kRmsError, 1.0, 1.0}},
                                    with_limits({{"target_speed", v_c}, {"rate_limit", rate_limit}}))});
  }
  {
    const double x_speed = 0.6 * v_max, w = 0.2 * kPi;
    const double A = std::sqrt((0.9 * v_max) * (0.9 * v_max) - x_speed * x_speed) / w;
    const SineTarget sine{x_speed, A, w, 0.0, 0.0, 0.0};
    steps.push_back({6, "sinusoidal path, all gains", {kK1, kK2, kK3, kK4, kKPtau, kKItau},
                     make_criterion(base, sine, kStaircaseLongestStep,
                                    {{MetricId::kRmsError, 1.0, 1.0},
                                     {MetricId::kRmsHeadingError, 0.5, 1.0},
                                     {MetricId::kSaturationFraction, 0.1, 1.0}},
                                    with_limits({{"max_target_speed", 0.9 * v_max}}))});
  }
  return steps;
}

/// Step `k`'s criterion guarded: scenario 0 its own (weight 1); then, with
/// weight 0, every other step's criterion that has a reference cost, held to
/// (1 + tolerance) times it, and the check's scenarios with its constraints.
/// `labels` gets each constraint's description, in the order of p.constraints.
TuningProblem guarded(const std::vector<StepPlan>& plan, std::size_t k, const std::vector<double>& ref,
                      const StaircaseOptions& o, std::vector<std::string>& labels) {
  TuningProblem p = plan[k].criterion.problem;
  labels.assign(p.constraints.size(), "a constraint of this step's criterion");
  if (o.literal) return p;
  char limit[64];
  for (std::size_t j = 0; j < plan.size(); ++j) {
    if (j == k || !(ref[j] >= 0)) continue;
    CostScenario cs = plan[j].criterion.problem.scenarios.front();
    cs.weight = 0;
    cs.name = "step" + std::to_string(plan[j].number);
    p.scenarios.push_back(cs);
    // A criterion at 0 cannot get worse by a fraction; allow a small absolute slack.
    const double held = std::max((1 + o.tolerance) * ref[j], 1e-9);
    p.constraints.push_back({MetricId::kScenarioCost, held, static_cast<int>(p.scenarios.size() - 1)});
    std::snprintf(limit, sizeof limit, "%.4g", held);
    labels.push_back("step " + std::to_string(plan[j].number) + "'s criterion (" + plan[j].criterion.text + ") held to " +
                     limit);
  }
  if (o.check) {
    const int offset = static_cast<int>(p.scenarios.size());
    for (CostScenario cs : o.check->scenarios) {
      cs.weight = 0;
      p.scenarios.push_back(cs);
    }
    auto add = [&](const Constraint& c, std::size_t s) {
      p.constraints.push_back({c.metric, c.max, offset + static_cast<int>(s)});
      std::snprintf(limit, sizeof limit, "%.4g", c.max);
      labels.push_back(std::string("the check's ") + metric_name(c.metric) + " on " + o.check->scenarios[s].name +
                       " <= " + limit);
    };
    for (const Constraint& c : o.check->constraints) {
      if (c.scenario >= 0) {
        add(c, static_cast<std::size_t>(c.scenario));
      } else {
        for (std::size_t s = 0; s < o.check->scenarios.size(); ++s) add(c, s);
      }
    }
  }
  return p;
}

/// Why a step that changed the gains was accepted although its own criterion
/// rose: the guarded merit (own cost + the penalty on the guards' violations)
/// decides, a point that meets every guard first (better_point), so the
/// penalty fell by more than the own cost rose. Empty when its own cost did not rise.
std::string acceptance_reason(const Score& before, const Score& after, const std::vector<std::string>& labels) {
  if (!(after.own > before.own)) return "";
  auto worst = [&](const Score& s) {
    char v[64];
    std::snprintf(v, sizeof v, "%.4g", s.violation);
    const std::string name = s.worst >= 0 && static_cast<std::size_t>(s.worst) < labels.size()
                                 ? labels[static_cast<std::size_t>(s.worst)]
                                 : std::string("?");
    return std::string(v) + ", " + name;
  };
  char buf[160];
  std::snprintf(buf, sizeof buf, "its own cost rose by %.3g, but the penalty on the guards' violations fell by %.3g",
                after.own - before.own, before.penalty - after.penalty);
  std::string out = buf;
  if (after.violation > 0) {
    out += " (largest relative violation " + worst(before) + "; now " + worst(after) + ")";
  } else {
    out += ": every guard is met now (the largest relative violation was " + worst(before) + ")";
  }
  return out;
}

StaircaseStep make_step(const StepPlan& plan, int sweep, const Gains& before) {
  StaircaseStep s;
  s.number = plan.number;
  s.sweep = sweep;
  s.title = plan.title;
  for (int i : plan.gains) s.gains_tuned.emplace_back(Gains::kNames[static_cast<std::size_t>(i)]);
  s.criterion = plan.criterion.text;
  s.scenario = plan.criterion.scenario;
  s.before = before;
  return s;
}

/// Step 1: the SIMC design for the current K3, kept if it scores better.
SearchResult simc_step(const EvalContext& ctx, const Scenario& base, const TuningProblem& p, const Gains& g,
                       nlohmann::json& method) {
  SearchResult r;
  r.gains = g;
  std::vector<Gains> cand{g};
  if (g.K3 > 0) {
    const SimcDesign d = simc_speed_loop(base.robot, base.motor, g.K3);
    Gains designed = g;
    designed.KP_tau = d.KP_tau;
    designed.KI_tau = d.KI_tau;
    cand.push_back(designed);
    r.details = {{"K", d.K},   {"tau_m", d.tau_m},   {"tau_c", d.tau_c},  {"Kc", d.Kc},
                 {"tau_I", d.tau_I}, {"KP_tau", d.KP_tau}, {"KI_tau", d.KI_tau}, {"K3", g.K3}};
  }
  const std::vector<Score> score = scores_of(ctx, p, cand);
  r.evaluations = static_cast<long>(cand.size());
  r.before = r.after = score[0];
  method = "SIMC PI design (tau_c = tau_m / 2) on the linearised straight-line speed loop";
  if (cand.size() < 2) {
    method = method.get<std::string>() + "; not applicable (K3 <= 0): start gains kept";
  } else if (!better(score[0], score[1])) {
    r.gains = cand[1];
    r.after = score[1];
  } else {
    method = method.get<std::string>() + "; start gains kept: the design scored worse";
  }
  return r;
}

/// Step 6: all gains with LN_BOBYQA.
SearchResult all_gains_step(const TuningProblem& p, const Gains& g, const StaircaseOptions& o) {
  SearchResult r;
  const EvalContext& ctx = o.context;
  r.before = score_of(ctx, p, g);
  TunerOptions to;
  to.method = "LN_BOBYQA";
  to.budget = (o.literal ? 2 : 6) * o.budget_per_step;
  to.seed = o.seed;
  to.context = ctx;
  // A monitor of its own that stops when the staircase's does: its merits are
  // of this step's criterion, which the caller's progress lines must not mix in.
  // The parent records nothing of the staircase's, so it is polled: its own
  // callbacks (Ctrl-C) decide whether it stops.
  struct ForwardStop final : IterationCallback {
    SearchMonitor* parent;
    explicit ForwardStop(SearchMonitor* m) : parent(m) {}
    CallbackReturn operator()(const IterationSummary&) override {
      return parent && parent->poll() ? CallbackReturn::kStop : CallbackReturn::kContinue;
    }
  } forward(o.monitor);
  SearchMonitor step_monitor;
  step_monitor.add(&forward);
  to.monitor = &step_monitor;
  const TuneSummary t = tune(p, make_search_space(g), to);
  r.evaluations = 1 + t.evaluations;
  r.details = t.details;
  const Score after = score_of(ctx, p, t.gains);
  r.gains = better(after, r.before) ? t.gains : g;
  r.after = better(after, r.before) ? after : r.before;
  return r;
}


}  // namespace

SimcDesign simc_speed_loop(const RobotParams& robot, const MotorParams& motor, double K3) {
  const Plant p(robot, motor, ControllerOptions{});
  // tau_m v' + v = K V from m_eff v' = (2/R) (N K_t (V - Kbg v/R) / R_a - b_v v/R).
  const double damping = p.NKt * p.Kbg + p.bv * p.Ra;  // R_a times the wheel's torque-per-speed slope
  SimcDesign d;
  d.K = p.NKt * p.R / damping;
  d.tau_m = p.R * p.R * p.mass_eff * p.Ra / (2.0 * damping);
  d.tau_c = d.tau_m / 2.0;
  d.Kc = d.tau_m / (d.K * d.tau_c);
  d.tau_I = std::min(d.tau_m, 4.0 * d.tau_c);
  d.KP_tau = d.Kc / K3;
  d.KI_tau = d.Kc / (d.tau_I * K3);
  return d;
}

StaircaseResult run_staircase(const Scenario& base, const Gains& start, const StaircaseOptions& o) {
  const std::vector<StepPlan> plan = plan_steps(base);
  std::vector<double> ref(plan.size(), -1.0);  // each criterion's cost when its step was last accepted
  StaircaseResult out;
  Gains g = start;
  const int sweeps = o.literal ? 1 : std::max(1, o.max_sweeps);
  for (int sweep = 1; sweep <= sweeps; ++sweep) {
    bool improved = false;
    for (std::size_t k = 0; k < plan.size(); ++k) {
      if (o.budget > 0 && out.evaluations >= o.budget) break;
      if (o.monitor && o.monitor->poll()) break;
      std::vector<std::string> labels;
      const TuningProblem p = guarded(plan, k, ref, o, labels);
      StaircaseStep s = make_step(plan[k], sweep, g);
      SearchResult r;
      nlohmann::json method = "log-grid (" + std::to_string(kGridPoints) + " points) + golden section";
      if (plan[k].number == 1) {
        r = simc_step(o.context, base, p, g, method);
      } else if (plan[k].number == 6) {
        method = "LN_BOBYQA";
        r = all_gains_step(p, g, o);
      } else {
        r = search_one_gain(o.context, p, g, plan[k].gains.front(), o.budget_per_step);
      }
      s.method = method.get<std::string>();
      s.after = r.gains;
      s.cost_before = r.before.own;
      s.cost_after = r.after.own;
      s.evaluations = r.evaluations;
      s.details = r.details;
      s.details["guarded_merit_before"] = r.before.merit;
      s.details["guarded_merit_after"] = r.after.merit;
      s.details["guard_violation_after"] = r.after.violation;
      const bool changed = !(s.after == s.before);
      s.accepted = changed;
      if (changed) s.accepted_because = acceptance_reason(r.before, r.after, labels);
      if (changed && r.after.merit < r.before.merit * (1 - 1e-6)) improved = true;
      // A step whose guards were already violated may raise its own cost to meet them.
      if (changed || ref[k] < 0) ref[k] = r.after.own;
      g = s.after;
      out.evaluations += s.evaluations;
      out.steps.push_back(s);
      if (o.on_step) o.on_step(out.steps.back());
    }
    out.sweeps = sweep;
    out.interrupted = o.monitor && o.monitor->stopped();
    if (out.interrupted) break;
    if (!improved || (o.budget > 0 && out.evaluations >= o.budget)) break;
  }
  out.final_gains = g;
  return out;
}

}  // namespace ddtune
