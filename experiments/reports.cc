#include "experiments/reports.h"

#include "experiments/output.h"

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

}  // namespace ddtune
