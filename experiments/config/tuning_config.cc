#include "experiments/config/tuning_config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "experiments/config/run_limits.h"
#include "experiments/config/section_keys.h"
#include "experiments/config/safe_text.h"

#include "core/controllers.h"
#include "cost/robot_problem.h"
#include "tuner/analysis/margins.h"

namespace ddtune {

using nlohmann::json;

namespace {

const json& default_document() {
  static const json d = [] {
    for (const auto& [key, text] : bundled_profiles())
      if (key == "tuning/default") return parse_json_text(text, key);
    throw std::runtime_error("bundled tuning/default missing");
  }();
  return d;
}

const json& default_tuning() { return default_document().at("tuning"); }



MetricId metric_at(const std::string& name, const std::string& where) {
  const MetricId id = metric_from_name(name);
  if (id == MetricId::kInvalid) {
    std::string list;
    for (const auto& n : metric_names()) list += (list.empty() ? "" : ", ") + n;
    throw ConfigError(where, "unknown metric \"" + name + "\" (one of " + list + ")");
  }
  return id;
}

const SectionKey& tk(const std::string& key) { return tuning_keys().at(key); }

std::vector<CostTerm> parse_terms(const StrictObject& o) {
  const SectionKey& table = tk("terms");
  const SectionKey &weight = table.alternatives.at(0), &scaled = table.alternatives.at(1);
  const StrictObject t = o.object(table.name);
  std::vector<CostTerm> terms;
  const json& raw = t.raw_object();
  for (auto it = raw.begin(); it != raw.end(); ++it) {
    CostTerm term;
    term.metric = metric_at(it.key(), t.pointer(it.key()));
    if (it.value().is_number()) {
      term.weight = t.number(it.key());
      if (!weight.in_range(term.weight)) throw ConfigError(t.pointer(it.key()), "weight must be " + weight.range_text());
    } else {
      const StrictObject w = t.object(it.key());
      term.weight = read_number(w, scaled.at("weight"));
      term.scale = read_number(w, scaled.at("scale"));
      w.finish();
    }
    terms.push_back(term);
  }
  if (terms.empty()) throw ConfigError(o.pointer(table.name), "must name at least one metric");
  t.finish();
  return terms;
}

// A scenario: the config's robot, motor and controller with this simulation,
// target and metrics; its errors are re-pointed into the tuning section.
CostScenario parse_scenario(const Config& cfg, const StrictObject& o, std::size_t i,
                            const std::vector<CostTerm>* default_terms) {
  CostScenario cs;
  cs.name = o.string("name", "scenario_" + std::to_string(i));
  check_name(cs.name, o.pointer("name"));
  cs.weight = read_number(o, tk("scenarios").keys.at(0).at("weight"));
  json doc = {{"robot", cfg.resolved.at("robot")},
              {"motor", cfg.resolved.at("motor")},
              {"controller", cfg.resolved.at("controller")},
              {"simulation", o.raw("simulation")},
              {"target", o.raw("target")}};
  if (o.has("metrics")) doc["metrics"] = o.raw("metrics");
  if (cfg.resolved.contains("deployment")) doc["deployment"] = cfg.resolved.at("deployment");
  try {
    cs.scenario = parse_config(doc).scenario;
  } catch (const ConfigError& e) {
    throw ConfigError(o.pointer() + e.where(), e.message());
  }
  check_tuning_steps(cs.scenario.sim, o.pointer());
  if (o.has("terms")) {
    cs.terms = parse_terms(o);
  } else if (default_terms) {
    cs.terms = *default_terms;
  } else {
    throw ConfigError(o.pointer("terms"), "required key is missing (or give tuning.terms for all scenarios)");
  }
  o.finish();
  return cs;
}

int gain_index(const std::string& name, const std::string& where) {
  for (int i = 0; i < Gains::kSize; ++i)
    if (name == Gains::kNames[static_cast<std::size_t>(i)]) return i;
  throw ConfigError(where, "unknown gain \"" + name + "\" (one of K1, K2, K3, K4, KP_tau, KI_tau)");
}

int scenario_index(const TuningProblem& p, const std::string& name, const std::string& where) {
  const auto& sc = p.scenarios;
  const auto it = std::find_if(sc.begin(), sc.end(), [&](const CostScenario& s) { return s.name == name; });
  if (it == sc.end()) throw ConfigError(where, "no scenario named \"" + name + "\"");
  return static_cast<int>(it - sc.begin());
}

std::string fmt3(const char* format, double a, double b, double c) {
  char buf[160];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

}  // namespace

std::vector<std::string> feasibility_warnings(const TuningProblem& p, const RobotLimits& lim) {
  std::vector<std::string> out;
  for (const CostScenario& cs : p.scenarios) {
    const Scenario& s = cs.scenario;
    const double v = peak_target_speed(s);
    if (v > 0.9 * lim.v_max)
      out.push_back("scenario \"" + cs.name + "\": the target moves at up to " +
                    fmt3("%.3g m/s, %.0f %% of the robot's top speed %.3g m/s", v, 100 * v / lim.v_max, lim.v_max));
    if (const auto* c = std::get_if<CircleTarget>(&s.target)) {
      const double speed = std::abs(c->rate * c->radius);
      const double limit = circle_rate_limit(s.robot, s.motor, speed);
      if (std::abs(c->rate) > limit)
        out.push_back("scenario \"" + cs.name + "\": " +
                      fmt3("a circle at %.3g rad/s and %.3g m/s is above the steady-circle limit %.3g rad/s", c->rate,
                          speed, limit));
    }
    if (std::holds_alternative<StationaryTarget>(s.target)) {
      const double settle = settle_limit(s, lim);
      if (s.sim.duration < settle)
        out.push_back("scenario \"" + cs.name + "\": " +
                      fmt3("duration %.3g s is shorter than the settling limit %.3g s (2 D / v_max + 2 s, v_max %.3g "
                          "m/s)", s.sim.duration, settle, lim.v_max));
    }
  }
  return out;
}

void apply_overrides(TuningSetup& setup, const TuneOverrides& o, const std::vector<std::string>* methods) {
  TunerOptions& opt = setup.options;
  if (o.method) {
    if (!find_tuner_method(*o.method))
      throw ConfigError("--method", "unknown method \"" + *o.method + "\" (see ddtune tune --help)");
    opt.method = *o.method;
  }
  if (o.seed) {
    const SectionKey& k = tk("seed");  // compared as integers: 2^53 + 1 is not 2^53
    if (*o.seed < static_cast<long>(*k.lo) || *o.seed > static_cast<long>(*k.hi))
      throw ConfigError("--seed", "must be " + k.range_text());
    opt.seed = static_cast<std::uint64_t>(*o.seed);
  }
  std::string where = "/tuning/budget";
  if (o.budget) {
    const SectionKey& k = tk("budget");
    if (*o.budget < static_cast<long>(*k.lo) || *o.budget > static_cast<long>(*k.hi))
      throw ConfigError("--budget", "must be " + k.range_text());
    opt.budget = *o.budget;
    where = "--budget";
  } else if (!setup.budget_given) {
    opt.budget = default_budget(opt.method);
  }
  const std::vector<std::string> one{opt.method};
  for (const std::string& m : methods ? *methods : one) {
    const long min = minimum_budget(m, setup.space.dim());
    if (opt.budget < min)
      throw ConfigError(where, m + " needs a budget of at least " + std::to_string(min) + " evaluations for " +
                                   std::to_string(setup.space.dim()) + " free gains (got " +
                                   std::to_string(opt.budget) + ")");
  }
}

Config load_tuning_config(const std::filesystem::path& path) {
  return tuning_config_from(read_config_file(path), path.parent_path());
}

Config load_run_config(const std::filesystem::path& path) {
  json doc = resolve_base(read_config_file(path), path.parent_path());
  for (const char* section : {"controller", "simulation", "target"})
    if (!doc.contains(section)) doc[section] = default_document().at(section);
  return parse_config(doc);
}

Config tuning_config_from(json user, const std::filesystem::path& dir) {
  user = resolve_base(std::move(user), dir);
  json doc = default_document();
  doc.erase("description");
  // A target is one whole choice: the file's replaces the default's (merging
  // would mix two target types' parameters).
  const bool own_target = user.is_object() && user.contains("target");
  if (own_target) doc.erase("target");
  // A user's own scenarios replace the default ones; their other tuning keys merge.
  merge_over(doc, user);
  Config cfg = parse_config(doc);
  cfg.target_from_default = !own_target;
  return cfg;
}

namespace {

// The scenarios: the robot-relative defaults, or the section's own (names unique).
void parse_scenarios(const Config& cfg, const StrictObject& t, const std::vector<CostTerm>* default_terms,
                     TuningSetup& setup) {
  setup.limits = robot_limits(cfg.scenario.robot, cfg.scenario.motor);
  setup.from_default = !t.has("scenarios");
  if (setup.from_default) {
    setup.problem = robot_relative_problem(cfg.scenario);
    if (default_terms)
      for (CostScenario& cs : setup.problem.scenarios) cs.terms = *default_terms;
  } else {
    const json& scen = t.raw("scenarios");
    if (!scen.is_array() || scen.empty()) throw ConfigError("/tuning/scenarios", "must be a non-empty array");
    for (std::size_t i = 0; i < scen.size(); ++i) {
      const StrictObject o(scen[i], "/tuning/scenarios/" + std::to_string(i));
      setup.problem.scenarios.push_back(parse_scenario(cfg, o, i, default_terms));
      for (std::size_t k = 0; k < i; ++k)
        if (setup.problem.scenarios[k].name == setup.problem.scenarios.back().name)
          throw ConfigError(o.pointer("name"), "scenario name used twice (names become file names)");
    }
    setup.warnings = feasibility_warnings(setup.problem, setup.limits);
  }

}

// "constraints": metric <= max on one scenario or all.
void parse_constraints(const StrictObject& t, TuningSetup& setup) {
  if (t.has("constraints")) {
    const json& cons = t.raw("constraints");
    if (!cons.is_array()) throw ConfigError("/tuning/constraints", "must be an array");
    for (std::size_t i = 0; i < cons.size(); ++i) {
      const StrictObject o(cons[i], "/tuning/constraints/" + std::to_string(i));
      Constraint c;
      c.metric = metric_at(o.string("metric"), o.pointer("metric"));
      c.max = read_number(o, tk("constraints").keys.at(0).at("max"));
      if (o.has("scenario")) c.scenario = scenario_index(setup.problem, o.string("scenario"), o.pointer("scenario"));
      o.finish();
      setup.problem.constraints.push_back(c);
    }
  }
}

// "requirements": given, or the defaults from the robot's limits.
void parse_requirements(const StrictObject& t, TuningSetup& setup) {
  if (t.has("requirements")) {
    const json& reqs = t.raw("requirements");
    if (!reqs.is_array()) throw ConfigError("/tuning/requirements", "must be an array");
    for (std::size_t i = 0; i < reqs.size(); ++i) {
      const StrictObject o(reqs[i], "/tuning/requirements/" + std::to_string(i));
      Requirement r;
      r.metric = o.string("metric");
      if (!is_requirement_metric(r.metric)) {
        std::string list = "diverged";
        for (const auto& n : metric_names()) list += ", " + n;
        throw ConfigError(o.pointer("metric"), "unknown metric \"" + r.metric + "\" (one of " + list + ")");
      }
      r.limit = read_number(o, tk("requirements").keys.at(0).at("limit"));
      if (r.metric != "diverged" && !(r.limit > 0)) throw ConfigError(o.pointer("limit"), "must be > 0");
      if (o.has("scenario")) r.scenario = scenario_index(setup.problem, o.string("scenario"), o.pointer("scenario"));
      o.finish();
      setup.requirements.push_back(r);
    }
  } else {
    setup.requirements = default_requirements(setup.problem, setup.limits);
  }
}

// The search space: "free", "scale", "bounds".
SearchSpace parse_space(const Config& cfg, const StrictObject& t) {
  std::vector<int> free;
  if (t.has("free")) {
    const json& f = t.raw("free");
    if (!f.is_array() || f.empty()) throw ConfigError("/tuning/free", "must be a non-empty array of gain names");
    for (std::size_t i = 0; i < f.size(); ++i) {
      const std::string where = "/tuning/free/" + std::to_string(i);
      if (!f[i].is_string()) throw ConfigError(where, "must be a gain name");
      const int idx = gain_index(f[i].get<std::string>(), where);
      if (std::find(free.begin(), free.end(), idx) != free.end()) throw ConfigError(where, "gain listed twice");
      free.push_back(idx);
    }
  }
  // Another law than the NL-PID leaves some slots unused (core/controllers.h): not searched.
  if (free.empty() && cfg.scenario.controller.law != ControlLaw::kNlpid) free = law_free_gains(cfg.scenario.controller.law);
  SearchSpace space = make_search_space(cfg.gains, free);
  const GainScale scale_all = static_cast<GainScale>(1 + read_choice(t, tk("scale")));
  for (FreeGain& g : space.free) g.scale = scale_all;
  if (t.has("bounds")) {
    const StrictObject b = t.object("bounds");
    for (FreeGain& g : space.free) {
      const std::string name = Gains::kNames[static_cast<std::size_t>(g.index)];
      if (!b.has(name)) continue;
      const SectionKey& pair = tk("bounds").keys.at(0);
      const std::vector<double> v = b.numbers(name, pair.min_items, pair.max_items);
      g.lower = v[0];
      g.upper = v[1];
      g.user_bounds = true;
    }
    b.finish();
  }
  if (auto e = validate(space)) throw config_error(*e);

  return space;
}

// The tuner's options: "method", "budget", "seed", "methods".
void parse_tuner_options(const StrictObject& t, TuningSetup& setup) {
  TunerOptions& opt = setup.options;
  opt.method = tk("method").choices.at(static_cast<std::size_t>(read_choice(t, tk("method"))));
  setup.budget_given = t.has("budget");
  opt.budget = read_integer(t, tk("budget"), default_budget(opt.method));
  opt.seed = static_cast<std::uint64_t>(read_integer(t, tk("seed")));
  if (t.has("methods")) {
    const json& m = t.raw("methods");
    if (!m.is_array()) throw ConfigError("/tuning/methods", "must be an array of method names");
    for (std::size_t i = 0; i < m.size(); ++i) {
      const std::string where = "/tuning/methods/" + std::to_string(i);
      if (!m[i].is_string() || !find_tuner_method(m[i].get<std::string>()))
        throw ConfigError(where, "must be a method name (see ddtune tune --help)");
      setup.methods.push_back(m[i].get<std::string>());
    }
  } else {
    setup.methods = tk("methods").fallback.get<std::vector<std::string>>();
  }
}

}  // namespace

TuningSetup parse_tuning(const Config& cfg) {
  TuningSetup setup;
  setup.from_default = cfg.tuning.is_null();
  const json& section = setup.from_default ? default_tuning() : cfg.tuning;
  const StrictObject t(section, "/tuning");

  std::vector<CostTerm> default_terms;
  const bool has_default_terms = t.has("terms");
  if (has_default_terms) default_terms = parse_terms(t);

  parse_scenarios(cfg, t, has_default_terms ? &default_terms : nullptr, setup);
  // Each scenario reads its own measurement noise: streams derived from the
  // deployment's seed and the scenario's index (tuner/analysis/margins.h).
  for (std::size_t i = 0; i < setup.problem.scenarios.size(); ++i)
    if (auto& d = setup.problem.scenarios[i].scenario.deployment) d->seed = noise_seed(d->seed, i);

  parse_constraints(t, setup);
  setup.requirement_margin = read_number(t, tk("requirement_margin"));
  parse_requirements(t, setup);
  for (const Constraint& c : requirement_constraints(setup.requirements, setup.requirement_margin))
    setup.problem.constraints.push_back(c);
  setup.problem.divergence_penalty = read_number(t, tk("divergence_penalty"));
  setup.problem.residual_period = read_number(t, tk("residual_period"));

  setup.space = parse_space(cfg, t);
  parse_tuner_options(t, setup);
  if (t.has("description")) (void)t.string("description");
  t.finish();
  return setup;
}

}  // namespace ddtune
