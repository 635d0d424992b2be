#include "experiments/report/reports.h"

#include <cstdio>

#include "experiments/io/output.h"
#include "experiments/io/provenance.h"
#include "tuner/eval/target_json.h"
#include "tuner/search/staircase.h"

namespace ddtune {

using nlohmann::ordered_json;

ordered_json gains_to_json(const Gains& g) {
  ordered_json j;
  for (int i = 0; i < Gains::kSize; ++i) j[Gains::kNames[static_cast<std::size_t>(i)]] = g[i];
  return j;
}

ordered_json evaluation_to_json(const Evaluation<double>& e, const TuningProblem& p) {
  ordered_json j = ordered_json::object();
  for (std::size_t s = 0; s < p.scenarios.size(); ++s) {
    ordered_json m = ordered_json::parse(metrics_to_json(e.metrics[s]).dump());
    j[p.scenarios[s].name] = {{"cost", e.scenario_cost[s]}, {"weight", p.scenarios[s].weight}, {"metrics", m}};
  }
  return j;
}

ordered_json summary_to_json(const TuneSummary& s, const TuningProblem& p) {
  ordered_json j;
  j["method"] = s.method;
  j["gains"] = gains_to_json(s.gains);
  j["cost"] = s.cost;
  j["merit"] = s.merit;
  j["max_constraint_violation"] = s.max_violation;
  j["constraints"] = s.evaluation.constraints;
  j["evaluations"] = s.evaluations;
  j["evaluations_to_best"] = s.evaluations_to_best;
  j["wall_time_s"] = s.wall_time_s;
  j["wall_to_best_s"] = s.wall_to_best_s;
  j["interrupted"] = s.interrupted;
  ordered_json h = ordered_json::array();
  for (const HistoryPoint& pt : s.history) h.push_back({{"evaluations", pt.evaluations}, {"best_merit", pt.best_merit},
                                                        {"wall_s", pt.wall_s}});
  j["history"] = h;
  j["per_scenario"] = evaluation_to_json(s.evaluation, p);
  j["details"] = ordered_json::parse(s.details.is_null() ? "{}" : s.details.dump());
  return j;
}

ordered_json problem_to_json(const TuningProblem& p) {
  ordered_json j;
  ordered_json sc = ordered_json::array();
  for (const CostScenario& cs : p.scenarios) {
    ordered_json terms = ordered_json::object();
    for (const CostTerm& t : cs.terms) terms[metric_name(t.metric)] = {{"weight", t.weight}, {"scale", t.scale}};
    sc.push_back({{"name", cs.name}, {"weight", cs.weight}, {"duration", cs.scenario.sim.duration},
                  {"dt", cs.scenario.sim.dt}, {"terms", terms}});
  }
  j["scenarios"] = sc;
  ordered_json cons = ordered_json::array();
  for (const Constraint& c : p.constraints)
    cons.push_back({{"metric", metric_name(c.metric)}, {"max", c.max},
                    {"scenario", c.scenario >= 0 ? ordered_json(p.scenarios[static_cast<std::size_t>(c.scenario)].name)
                                                 : ordered_json("all")}});
  j["constraints"] = cons;
  j["divergence_penalty"] = p.divergence_penalty;
  return j;
}

nlohmann::json config_with_gains(const nlohmann::json& resolved, const Gains& g) {
  nlohmann::json j = resolved;
  for (int i = 0; i < Gains::kSize; ++i) j["controller"][Gains::kNames[static_cast<std::size_t>(i)]] = g[i];
  return j;
}

ordered_json requirements_to_json(const std::vector<RequirementResult>& r) {
  ordered_json a = ordered_json::array();
  for (const RequirementResult& x : r)
    a.push_back({{"metric", x.metric},
                 {"scenario", x.scenario},
                 {"limit", x.limit},
                 {"value", x.value ? ordered_json(*x.value) : ordered_json(nullptr)},
                 {"margin", x.margin ? ordered_json(*x.margin) : ordered_json(nullptr)},
                 {"pass", x.pass}});
  return a;
}

std::string requirements_table(const std::vector<RequirementResult>& r) { return requirements_table(requirements_to_json(r)); }

std::string requirements_table(const ordered_json& r) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "  %-14s %-20s %12s %12s %9s\n", "scenario", "metric", "value", "limit", "margin");
  out += line;
  for (const auto& x : r) {
    char value[32], margin[32];
    if (x.at("value").is_number()) std::snprintf(value, sizeof value, "%.4g", x.at("value").get<double>());
    else std::snprintf(value, sizeof value, "never");
    if (x.at("margin").is_number()) std::snprintf(margin, sizeof margin, "%+.0f %%", 100 * x.at("margin").get<double>());
    else std::snprintf(margin, sizeof margin, "-");
    std::snprintf(line, sizeof line, "  %-14s %-20s %12s %12.4g %9s  %s\n", x.at("scenario").get<std::string>().c_str(),
                  x.at("metric").get<std::string>().c_str(), value, x.at("limit").get<double>(), margin,
                  x.at("pass").get<bool>() ? "pass" : "FAIL");
    out += line;
  }
  return out;
}

ordered_json tuned_config_json(const Config& cfg, const TuningProblem& problem, const Gains& g) {
  const nlohmann::json& r = cfg.resolved;
  ordered_json out;
  // Every section the run used, so that a later command on this file (simulate,
  // rate-check, export, tune) sees the same problem: the deployment written out
  // in full (what was assumed), and the tuning, sensitivity and pareto sections.
  for (const char* key : {"description", "robot", "motor", "controller", "simulation", "target", "metrics",
                          "deployment", "tuning", "sensitivity", "pareto"}) {
    if (std::string(key) == "deployment") {
      const ordered_json d = deployment_to_json(cfg.scenario);
      if (!d.is_null()) out[key] = d;
      continue;
    }
    if (!r.contains(key)) continue;
    if (std::string(key) == "controller") {
      ordered_json c;
      for (int i = 0; i < Gains::kSize; ++i) c[Gains::kNames[static_cast<std::size_t>(i)]] = g[i];
      for (auto it = r.at(key).begin(); it != r.at(key).end(); ++it)
        if (!c.contains(it.key())) c[it.key()] = ordered_json::parse(it.value().dump());
      out[key] = c;
    } else {
      out[key] = ordered_json::parse(r.at(key).dump());
    }
  }
  if (cfg.target_from_default && !problem.scenarios.empty()) {
    const Scenario& s = problem.scenarios.front().scenario;
    ordered_json sim = out.contains("simulation") ? out["simulation"] : ordered_json::object();
    sim["dt"] = s.sim.dt;
    sim["duration"] = s.sim.duration;
    sim["initial_state"] = {{"x", s.sim.initial_state.x}, {"y", s.sim.initial_state.y},
                            {"phi", s.sim.initial_state.phi}, {"v", s.sim.initial_state.v},
                            {"omega", s.sim.initial_state.omega}};
    sim["arrival_radius"] = s.sim.arrival_radius;
    out["simulation"] = sim;
    out["target"] = ordered_json::parse(target_to_json(s.target).dump());
    if (s.sim.metrics_from > 0) out["metrics"] = {{"from", s.sim.metrics_from}};
    else out.erase("metrics");
  }
  return out;
}

nlohmann::ordered_json tuning_json(const TuningJsonParts& t) {
  const TuningSetup& setup = *t.setup;
  nlohmann::ordered_json j = summary_to_json(*t.summary, t.tuned_on ? *t.tuned_on : setup.problem);
  if (t.robust) {
    j["robust"] = *t.robust;
    j["nominal_cost"] = t.nominal_cost;
  }
  j["start_gains"] = gains_to_json(setup.space.start);
  j["start_cost"] = t.start_cost;
  j["requirements"] = requirements_to_json(*t.requirements);
  j["requirements_pass"] = all_pass(*t.requirements);
  j["requirement_margin"] = setup.requirement_margin;
  j["warnings"] = *t.warnings;
  j["seed"] = setup.options.seed;
  j["budget"] = setup.options.budget;
  if (t.rate_check) j["rate_check"] = *t.rate_check;
  j["deployment"] = deployment_to_json(t.cfg->scenario);
  j["deployment_source"] = t.cfg->deployment_source;
  j["margins"] = margins_to_json(*t.margins);
  if (t.step_check) j["step_check"] = *t.step_check;
  if (t.verdict) j["verdict"] = *t.verdict;
  j["problem"] = problem_to_json(setup.problem);
  j["provenance"] = provenance("tuning", t.cfg, setup.options.seed);
  return j;
}

}  // namespace ddtune
