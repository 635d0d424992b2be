#include "tuner/mpi/wire.h"

#include <variant>

namespace ddtune::wire {

void put_scenario(Writer& w, const Scenario& s) {
  w.put(s.robot);
  w.put(s.motor);
  w.put(s.controller);
  w.put(s.sim);
  w.put(static_cast<std::uint32_t>(s.target.index()));
  std::visit(
      [&w](const auto& t) {
        using T = std::decay_t<decltype(t)>;
        if constexpr (std::is_same_v<T, PolylineTarget>) {
          w.put(t.speed());
          w.put(static_cast<std::uint64_t>(t.waypoints().size()));
          for (const Vec2& p : t.waypoints()) w.put(p);
        } else {
          static_assert(std::is_trivially_copyable_v<T>);
          w.put(t);
        }
      },
      s.target);
  w.put(static_cast<std::uint8_t>(s.deployment.has_value()));
  if (s.deployment) w.put(*s.deployment);
}

static_assert(std::is_trivially_copyable_v<Deployment>);

namespace {

template <std::size_t I = 0>
Target get_target(Reader& r, std::uint32_t index) {
  if constexpr (I == std::variant_size_v<Target>) {
    throw std::runtime_error("wire: unknown target kind");
  } else {
    if (index != I) return get_target<I + 1>(r, index);
    using T = std::variant_alternative_t<I, Target>;
    if constexpr (std::is_same_v<T, PolylineTarget>) {
      const auto speed = r.get<double>();
      const auto n = r.get<std::uint64_t>();
      std::vector<Vec2> points;
      for (std::uint64_t k = 0; k < n; ++k) points.push_back(r.get<Vec2>());
      return PolylineTarget(std::move(points), speed);  // the same construction, the same bits
    } else {
      return r.get<T>();
    }
  }
}

}  // namespace

Scenario get_scenario(Reader& r) {
  Scenario s;
  s.robot = r.get<RobotParams>();
  s.motor = r.get<MotorParams>();
  s.controller = r.get<ControllerOptions>();
  s.sim = r.get<SimOptions>();
  s.target = get_target(r, r.get<std::uint32_t>());
  if (r.get<std::uint8_t>() != 0) s.deployment = r.get<Deployment>();
  return s;
}

static_assert(std::is_trivially_copyable_v<CostTerm> && std::is_trivially_copyable_v<Constraint> &&
              std::is_trivially_copyable_v<RobustObjective> && std::is_trivially_copyable_v<FreeGain> &&
              std::is_trivially_copyable_v<HistoryPoint>);

void put_problem(Writer& w, const TuningProblem& p) {
  w.put(static_cast<std::uint64_t>(p.scenarios.size()));
  for (const CostScenario& cs : p.scenarios) {
    w.put_string(cs.name);
    put_scenario(w, cs.scenario);
    w.put(cs.weight);
    w.put_vector(cs.terms);
  }
  w.put_vector(p.constraints);
  w.put(p.divergence_penalty);
  w.put(p.residual_period);
  w.put_vector(p.sample_of);
  w.put(p.samples);
  w.put(p.robust);
}

TuningProblem get_problem(Reader& r) {
  TuningProblem p;
  p.scenarios.resize(r.get<std::uint64_t>());
  for (CostScenario& cs : p.scenarios) {
    cs.name = r.get_string();
    cs.scenario = get_scenario(r);
    cs.weight = r.get<double>();
    cs.terms = r.get_vector<CostTerm>();
  }
  p.constraints = r.get_vector<Constraint>();
  p.divergence_penalty = r.get<double>();
  p.residual_period = r.get<double>();
  p.sample_of = r.get_vector<int>();
  p.samples = r.get<int>();
  p.robust = r.get<RobustObjective>();
  return p;
}

void put_space(Writer& w, const SearchSpace& s) {
  w.put(s.start);
  w.put_vector(s.free);
}

SearchSpace get_space(Reader& r) {
  SearchSpace s;
  s.start = r.get<Gains>();
  s.free = r.get_vector<FreeGain>();
  return s;
}

void put_options(Writer& w, const TunerOptions& o) {
  w.put_string(o.method);
  w.put(o.budget);
  w.put(o.seed);
  w.put(o.xtol_rel);
  w.put(o.initial_step);
  w.put(o.parallel);
  w.put(o.starts);
  w.put(o.race_after);
  w.put(o.race_keep);
}

TunerOptions get_options(Reader& r) {
  TunerOptions o;
  o.method = r.get_string();
  o.budget = r.get<long>();
  o.seed = r.get<std::uint64_t>();
  o.xtol_rel = r.get<double>();
  o.initial_step = r.get<double>();
  o.parallel = r.get<bool>();
  o.starts = r.get<long>();
  o.race_after = r.get<long>();
  o.race_keep = r.get<long>();
  return o;
}

void put_summary(Writer& w, const TuneSummary& t) {
  w.put_string(t.method);
  w.put(t.gains);
  w.put(t.cost);
  w.put(t.merit);
  w.put(t.max_violation);
  w.put(t.evaluations);
  w.put(t.evaluations_to_best);
  w.put(t.wall_time_s);
  w.put(t.wall_to_best_s);
  w.put_vector(t.history);
  const Evaluation<double>& e = t.evaluation;
  w.put(e.cost);
  w.put_vector(e.scenario_cost);
  w.put_vector(e.metrics);
  w.put_vector(e.status);
  w.put_vector(e.constraints);
  w.put(e.diverged);
  w.put_string(t.details.dump());  // numbers in shortest round-trip form: the same doubles back
  w.put(static_cast<std::uint64_t>(t.warnings.size()));
  for (const std::string& x : t.warnings) w.put_string(x);
  put_space(w, t.space);
  w.put_vector(t.local_optima);
  w.put(t.interrupted);
}

TuneSummary get_summary(Reader& r) {
  TuneSummary t;
  t.method = r.get_string();
  t.gains = r.get<Gains>();
  t.cost = r.get<double>();
  t.merit = r.get<double>();
  t.max_violation = r.get<double>();
  t.evaluations = r.get<long>();
  t.evaluations_to_best = r.get<long>();
  t.wall_time_s = r.get<double>();
  t.wall_to_best_s = r.get<double>();
  t.history = r.get_vector<HistoryPoint>();
  Evaluation<double>& e = t.evaluation;
  e.cost = r.get<double>();
  e.scenario_cost = r.get_vector<double>();
  e.metrics = r.get_vector<Metrics>();
  e.status = r.get_vector<RolloutStatus>();
  e.constraints = r.get_vector<double>();
  e.diverged = r.get<bool>();
  t.details = nlohmann::json::parse(r.get_string());
  t.warnings.resize(r.get<std::uint64_t>());
  for (std::string& x : t.warnings) x = r.get_string();
  t.space = get_space(r);
  t.local_optima = r.get_vector<Gains>();
  t.interrupted = r.get<bool>();
  return t;
}

}  // namespace ddtune::wire
