#include "experiments/config/study_sections.h"

#include <algorithm>

#include "experiments/config/section_keys.h"

namespace ddtune {

using nlohmann::json;

namespace {

std::string joined(const std::vector<std::string>& names) {
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  return list;
}

std::vector<UncertainParameter> parse_uncertain(const StrictObject& s) {
  const SectionKey& table = sensitivity_keys().at("uncertain");
  const SectionKey& one = table.keys.at(0);
  const StrictObject u = s.object(table.name);
  std::vector<UncertainParameter> out;
  const json& raw = u.raw_object();
  for (auto it = raw.begin(); it != raw.end(); ++it) {
    if (std::find(table.choices.begin(), table.choices.end(), it.key()) == table.choices.end())
      throw ConfigError(u.pointer(it.key()), "unknown parameter (one of " + joined(table.choices) + ")");
    const StrictObject p = u.object(it.key());
    UncertainParameter up;
    up.name = it.key();
    up.spread = read_number(p, one.at("spread"));
    up.distribution = static_cast<Distribution>(1 + read_choice(p, one.at("distribution")));
    p.finish();
    out.push_back(up);
  }
  if (out.empty()) throw ConfigError(s.pointer(table.name), "must name at least one parameter");
  return out;
}

void parse_sobol(const StrictObject& s, const TuningProblem& problem, SensitivityOptions& o) {
  const SectionKey& table = sensitivity_keys().at("sobol");
  const StrictObject w = s.object(table.name);
  o.sobol.base_samples = read_integer(w, table.at("base_samples"));
  o.sobol.bootstrap = read_integer(w, table.at("bootstrap"));
  o.sobol.confidence = read_number(w, table.at("confidence"));
  if (w.has("scenario")) {
    const std::string name = w.string("scenario");
    const auto& sc = problem.scenarios;
    const auto it = std::find_if(sc.begin(), sc.end(), [&](const CostScenario& c) { return c.name == name; });
    if (it == sc.end()) throw ConfigError(w.pointer("scenario"), "no tuning scenario named \"" + name + "\"");
    o.global_scenario = static_cast<int>(it - sc.begin());
  }
  w.finish();
}

ParetoObjective parse_objective(const StrictObject& ob, const std::vector<ParetoObjective>& before) {
  const SectionKey& table = pareto_keys().at("objectives").keys.at(0);
  ParetoObjective x;
  const std::string metric = ob.string("metric");
  x.metric = metric_from_name(metric);
  if (x.metric == MetricId::kInvalid)
    throw ConfigError(ob.pointer("metric"), "unknown metric \"" + metric + "\" (one of " + joined(metric_names()) + ")");
  x.name = ob.string("name", metric);
  check_name(x.name, ob.pointer("name"));
  for (const ParetoObjective& y : before)
    if (y.name == x.name) throw ConfigError(ob.pointer("name"), "objective \"" + x.name + "\" named twice");
  x.aggregate = read_choice(ob, table.at("aggregate")) == 0 ? ParetoObjective::kMean : ParetoObjective::kMax;
  ob.finish();
  return x;
}

}  // namespace

SensitivityOptions parse_sensitivity(const Config& cfg, const TuningProblem& problem) {
  SensitivityOptions o;
  o.uncertain = default_uncertainty();
  if (cfg.sensitivity.is_null()) return o;
  const SectionKey& table = sensitivity_keys();
  const StrictObject s(cfg.sensitivity, "/sensitivity");
  if (s.has("description")) (void)s.string("description");
  if (s.has("uncertain")) o.uncertain = parse_uncertain(s);
  o.samples = read_integer(s, table.at("samples"));
  o.seed = static_cast<std::uint64_t>(read_integer(s, table.at("seed")));
  o.cvar_alpha = read_number(s, table.at("cvar_alpha"));
  if (s.has("sweep")) {
    const SectionKey& sweep = table.at("sweep");
    const StrictObject w = s.object(sweep.name);
    o.sweep_points = static_cast<int>(read_integer(w, sweep.at("points")));
    o.sweep_decades = read_number(w, sweep.at("decades"));
    w.finish();
  }
  if (s.has("sobol")) parse_sobol(s, problem, o);
  if (s.has("morris")) {
    const SectionKey& morris = table.at("morris");
    const StrictObject w = s.object(morris.name);
    o.morris.trajectories = static_cast<int>(read_integer(w, morris.at("trajectories")));
    o.morris.levels = static_cast<int>(read_integer(w, morris.at("levels")));
    if (o.morris.levels % 2) throw ConfigError(w.pointer("levels"), "must be even");
    w.finish();
  }
  o.sobol.seed = o.seed;
  o.morris.seed = o.seed;
  s.finish();
  return o;
}

ParetoOptions parse_pareto(const Config& cfg, const TuningSetup& setup) {
  ParetoOptions o;
  o.seed = setup.options.seed;
  if (cfg.pareto.is_null()) return o;
  const SectionKey& table = pareto_keys();
  const StrictObject p(cfg.pareto, "/pareto");
  if (p.has("description")) (void)p.string("description");
  if (p.has("objectives")) {
    const SectionKey& objectives = table.at("objectives");
    const json& a = p.raw("objectives");
    if (!a.is_array() || a.size() < objectives.min_items || a.size() > objectives.max_items)
      throw ConfigError(p.pointer("objectives"), "must be an array of " + std::to_string(objectives.min_items) +
                                                     " to " + std::to_string(objectives.max_items) + " objectives");
    o.objectives.clear();
    for (std::size_t i = 0; i < a.size(); ++i)
      o.objectives.push_back(
          parse_objective(StrictObject(a[i], p.pointer("objectives") + "/" + std::to_string(i)), o.objectives));
  }
  o.algorithm = table.at("algorithm").choices.at(static_cast<std::size_t>(read_choice(p, table.at("algorithm"))));
  o.population = read_integer(p, table.at("population"));
  o.generations = read_integer(p, table.at("generations"));
  o.seed = static_cast<std::uint64_t>(read_integer(p, table.at("seed"), static_cast<long>(o.seed)));
  o.constraints = read_boolean(p, table.at("constraints"));
  if (p.has("weights")) {
    o.weights = p.numbers("weights", o.objectives.size(), o.objectives.size());
    for (double w : o.weights)
      if (!(w >= 0)) throw ConfigError(p.pointer("weights"), "every weight must be >= 0");
  }
  if (p.has("reference")) o.reference = p.numbers("reference", o.objectives.size(), o.objectives.size());
  p.finish();
  return o;
}

}  // namespace ddtune
