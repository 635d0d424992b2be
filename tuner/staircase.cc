#include "tuner/staircase.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/model.h"
#include "cost/problem.h"
#include "tuner/batch.h"
#include "tuner/search_space.h"
#include "tuner/tuner.h"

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
  c.scenario = {{"target", target_to_json(target)}, {"duration", duration}, {"dt", sc.sim.dt},
                {"initial_state", {0, 0, 0, 0, 0}}};
  c.scenario.update(extra);
  return c;
}

double cost_of(const TuningProblem& p, const Gains& g) { return evaluate<double>(p, g).cost; }

/// Result of a search over one or more gains.
struct SearchResult {
  Gains gains;
  double cost_before = 0, cost_after = 0;
  long evaluations = 0;
  nlohmann::json details;
};

/// Gain `index` over log10 of its default bounds: the start value and a
/// 9-point grid (in parallel), then golden section in the bracket formed by the
/// neighbours of the best candidate. Ties keep the earlier candidate, the start
/// first, so a flat criterion leaves the gain alone.
SearchResult search_one_gain(const TuningProblem& p, const Gains& start, int index, long budget) {
  const FreeGain f = default_free_gain(index);
  const double lo = std::log10(f.lower), hi = std::log10(f.upper);
  auto gains_at = [&](double x) {
    Gains g = start;
    g[index] = std::pow(10.0, x);
    return g;
  };

  // Candidate 0 is the start exactly; then the grid.
  std::vector<Gains> cand{start};
  std::vector<double> coord{start[index] > 0 ? std::log10(start[index]) : -std::numeric_limits<double>::infinity()};
  for (int i = 0; i < kGridPoints; ++i) {
    const double x = lo + (hi - lo) * i / (kGridPoints - 1);
    cand.push_back(gains_at(x));
    coord.push_back(x);
  }
  const std::vector<double> cost = batch_map(cand.size(), [&](std::size_t i) { return cost_of(p, cand[i]); });
  long evaluations = static_cast<long>(cand.size());

  std::size_t best = 0;
  for (std::size_t i = 1; i < cand.size(); ++i)
    if (cost[i] < cost[best]) best = i;
  Gains best_gains = cand[best];
  double best_cost = cost[best];

  // Points inside the bounds, sorted by coordinate (the start joins them when
  // it lies strictly inside): the bracket is the best point's two neighbours.
  std::vector<std::pair<double, double>> pts;  // (coordinate, cost)
  for (std::size_t i = 0; i < cand.size(); ++i)
    if (i > 0 || (coord[0] > lo && coord[0] < hi)) pts.emplace_back(coord[i], cost[i]);
  std::stable_sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::size_t b = 0;
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (pts[i].second < pts[b].second) b = i;
  double a = pts[b > 0 ? b - 1 : 0].first;
  double c = pts[std::min(b + 1, pts.size() - 1)].first;
  const nlohmann::json bracket = {a, c};

  // Golden section on [a, c].
  const double r = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = c - r * (c - a), x2 = a + r * (c - a);
  auto consider = [&](double x, double fx) {
    if (fx < best_cost) {
      best_cost = fx;
      best_gains = gains_at(x);
    }
  };
  long golden = 0;
  if (budget - evaluations >= 2 && c - a > kLogTolerance) {
    const std::vector<double> f12 = batch_map(2, [&](std::size_t i) { return cost_of(p, gains_at(i == 0 ? x1 : x2)); });
    double f1 = f12[0], f2 = f12[1];
    evaluations += 2;
    golden += 2;
    consider(x1, f1);
    consider(x2, f2);
    while (evaluations < budget && c - a > kLogTolerance) {
      if (f1 <= f2) {  // minimum in [a, x2]
        c = x2;
        x2 = x1;
        f2 = f1;
        x1 = c - r * (c - a);
        f1 = cost_of(p, gains_at(x1));
        consider(x1, f1);
      } else {  // minimum in [x1, c]
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + r * (c - a);
        f2 = cost_of(p, gains_at(x2));
        consider(x2, f2);
      }
      ++evaluations;
      ++golden;
    }
  }

  nlohmann::json grid = nlohmann::json::array();
  for (std::size_t i = 1; i < cand.size(); ++i) grid.push_back({{"gain", cand[i][index]}, {"cost", cost[i]}});
  SearchResult res;
  res.gains = best_gains;
  res.cost_before = cost[0];
  res.cost_after = best_cost;
  res.evaluations = evaluations;
  res.details = {{"bounds", {f.lower, f.upper}},
                 {"grid", grid},
                 {"bracket_log10", bracket},
                 {"golden_evaluations", golden},
                 {"final_bracket_log10", {a, c}}};
  return res;
}

StaircaseStep make_step(int number, std::string title, std::vector<std::string> gains, const Criterion& crit,
                        const Gains& before) {
  StaircaseStep s;
  s.number = number;
  s.title = std::move(title);
  s.gains_tuned = std::move(gains);
  s.criterion = crit.text;
  s.scenario = crit.scenario;
  s.before = before;
  return s;
}

void finish(StaircaseStep& s, const SearchResult& r) {
  s.after = r.gains;
  s.cost_before = r.cost_before;
  s.cost_after = r.cost_after;
  s.evaluations = r.evaluations;
  s.details = r.details;
}

}  // namespace

nlohmann::json target_to_json(const Target& target) {
  if (const auto* st = std::get_if<StationaryTarget>(&target))
    return {{"type", "stationary"}, {"position", {st->position[0], st->position[1]}}};
  if (const auto* l = std::get_if<LineTarget>(&target))
    return {{"type", "line"}, {"start", {l->start[0], l->start[1]}}, {"speed", l->speed}, {"heading", l->heading}};
  if (const auto* c = std::get_if<CircleTarget>(&target))
    return {{"type", "circle"}, {"center", {c->center[0], c->center[1]}}, {"radius", c->radius},
            {"rate", c->rate},  {"phase", c->phase}};
  if (const auto* s = std::get_if<SineTarget>(&target))
    return {{"type", "sine"}, {"x_speed", s->x_speed}, {"amplitude", s->amplitude}, {"omega", s->omega},
            {"phase", s->phase}, {"x0", s->x0}, {"y0", s->y0}};
  const auto& p = std::get<PolylineTarget>(target);
  nlohmann::json w = nlohmann::json::array();
  for (const Vec2& v : p.waypoints()) w.push_back({v[0], v[1]});
  return {{"type", "polyline"}, {"waypoints", w}, {"speed", p.speed()}};
}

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
  const double v_max = max_speed(base.robot, base.motor);
  const double omega_max = max_yaw_rate(base.robot, base.motor);
  const nlohmann::json limits = {{"v_max", v_max}, {"omega_max", omega_max}};
  auto with_limits = [&](nlohmann::json j) {
    j.update(limits);
    return j;
  };
  StaircaseResult out;
  Gains g = start;

  // The step-2 line also serves as the step-1 criterion.
  const LineTarget slow_line{{1.0, 0.0}, 0.1 * v_max, 0.0};
  const Criterion slow =
      make_criterion(base, slow_line, 10.0, {{MetricId::kRmsError, 1.0, 1.0}, {MetricId::kFinalError, 0.5, 1.0}},
                     with_limits({{"target_speed", 0.1 * v_max}}));

  // 1. Inner motor loop: SIMC on the linearised speed loop.
  {
    const Criterion crit = make_criterion(base, slow_line, 10.0, {{MetricId::kRmsError, 1.0, 1.0}},
                                          with_limits({{"target_speed", 0.1 * v_max}}));
    StaircaseStep s = make_step(1, "inner motor loop (KP_tau, KI_tau)", {"KP_tau", "KI_tau"}, crit, g);
    s.method = "SIMC PI design (tau_c = tau_m / 2) on the linearised straight-line speed loop";
    Gains designed = g;
    if (g.K3 > 0) {
      const SimcDesign d = simc_speed_loop(base.robot, base.motor, g.K3);
      designed.KP_tau = d.KP_tau;
      designed.KI_tau = d.KI_tau;
      s.details = {{"K", d.K},   {"tau_m", d.tau_m},   {"tau_c", d.tau_c},  {"Kc", d.Kc},
                   {"tau_I", d.tau_I}, {"KP_tau", d.KP_tau}, {"KI_tau", d.KI_tau}, {"K3", g.K3}};
    }
    const std::vector<Gains> cand{g, designed};
    const std::vector<double> cost =
        g.K3 > 0 ? batch_map(cand.size(), [&](std::size_t i) { return cost_of(crit.problem, cand[i]); })
                 : std::vector<double>{cost_of(crit.problem, g)};
    s.evaluations = static_cast<long>(cost.size());
    s.cost_before = cost[0];
    if (g.K3 <= 0) {
      s.method += "; not applicable (K3 <= 0): start gains kept";
      s.after = g;
      s.cost_after = cost[0];
    } else if (cost[1] <= cost[0]) {
      s.after = designed;
      s.cost_after = cost[1];
    } else {
      s.method += "; start gains kept: the design was worse on the criterion (" + number(cost[1]) + ")";
      s.after = g;
      s.cost_after = cost[0];
    }
    g = s.after;
    out.steps.push_back(s);
  }

  // 2-5: one gain each.
  auto one_gain = [&](int number, std::string title, int index, const Criterion& crit) {
    StaircaseStep s = make_step(number, std::move(title), {Gains::kNames[static_cast<std::size_t>(index)]}, crit, g);
    s.method = "log-grid (" + std::to_string(kGridPoints) + " points) + golden section";
    finish(s, search_one_gain(crit.problem, g, index, o.budget_per_step));
    g = s.after;
    out.steps.push_back(s);
  };

  one_gain(2, "distance error, slow straight line (K1)", 0, slow);

  const LineTarget fast_line{{1.0, 0.0}, 0.9 * v_max, 0.0};
  one_gain(3, "distance error, fast straight line (K3)", 2,
           make_criterion(base, fast_line, 10.0,
                          {{MetricId::kRmsError, 1.0, 1.0},
                           {MetricId::kSaturationFraction, 1.0, 1.0},
                           {MetricId::kMaxError, 0.1, 1.0}},
                          with_limits({{"target_speed", 0.9 * v_max}})));

  const double theta = kPi / 4;
  const LineTarget angled{{std::cos(theta), std::sin(theta)}, 0.5 * v_max, theta};
  one_gain(4, "straight line at a constant angle (K2)", 1,
           make_criterion(base, angled, 10.0,
                          {{MetricId::kRmsError, 1.0, 1.0},
                           {MetricId::kRmsHeadingError, 1.0, 1.0},
                           {MetricId::kHeadingOvershoot, 1.0, 1.0}},
                          with_limits({{"target_speed", 0.5 * v_max}})));

  {
    const double v_c = 0.5 * v_max;
    const double rate_limit = std::min(omega_max, circle_rate_limit(base.robot, base.motor, v_c));
    const double rate = 0.9 * rate_limit;
    // A robot that cannot turn at that speed at all gets a circle of radius 1 m
    // at a tenth of omega_max, so the step still runs (its criterion is then
    // only indicative).
    const double rho = rate > 0 ? v_c / rate : 1.0;
    const CircleTarget circle{{0.0, rho}, rho, rate > 0 ? rate : 0.1 * omega_max, -kPi / 2};
    one_gain(5, "constant angular velocity (K4)", 3,
             make_criterion(base, circle, 10.0,
                            {{MetricId::kRmsHeadingError, 1.0, 1.0}, {MetricId::kRmsError, 1.0, 1.0}},
                            with_limits({{"target_speed", v_c}, {"rate_limit", rate_limit}})));
  }

  // 6. Sine of maximum speed 0.9 v_max: all six gains with BOBYQA.
  {
    const double x_speed = 0.6 * v_max, w = 0.2 * kPi;
    const double A = std::sqrt(std::pow(0.9 * v_max, 2) - x_speed * x_speed) / w;
    const SineTarget sine{x_speed, A, w, 0.0, 0.0, 0.0};
    const Criterion crit = make_criterion(base, sine, 20.0,
                                          {{MetricId::kRmsError, 1.0, 1.0},
                                           {MetricId::kRmsHeadingError, 0.5, 1.0},
                                           {MetricId::kSaturationFraction, 0.1, 1.0}},
                                          with_limits({{"max_target_speed", 0.9 * v_max}}));
    StaircaseStep s = make_step(6, "sinusoidal path, all gains",
                                {"K1", "K2", "K3", "K4", "KP_tau", "KI_tau"}, crit, g);
    s.method = "LN_BOBYQA";
    TunerOptions to;
    to.method = "LN_BOBYQA";
    to.budget = 2 * o.budget_per_step;
    to.seed = o.seed;
    const SearchSpace space = make_search_space(g);
    s.cost_before = cost_of(crit.problem, g);
    const TuneSummary t = tune(crit.problem, space, to);
    s.evaluations = 1 + t.evaluations;
    s.details = t.details;
    if (t.cost < s.cost_before) {
      s.after = t.gains;
      s.cost_after = t.cost;
    } else {
      s.method += "; start gains kept: no better point found";
      s.after = g;
      s.cost_after = s.cost_before;
    }
    g = s.after;
    out.steps.push_back(s);
  }

  out.final_gains = g;
  for (const StaircaseStep& s : out.steps) out.evaluations += s.evaluations;
  return out;
}

}  // namespace ddtune
