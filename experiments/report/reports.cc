#include "experiments/report/reports.h"

#include <cstdio>

#include "experiments/io/output.h"
#include "experiments/io/provenance.h"
#include "tuner/eval/result_json.h"
#include "tuner/search/staircase.h"

namespace ddtune {

using nlohmann::ordered_json;

nlohmann::json config_with_gains(const nlohmann::json& resolved, const Gains& g) {
  nlohmann::json j = resolved;
  const nlohmann::ordered_json gains = to_json(g);  // items() keeps a pointer: not to a temporary
  for (const auto& [name, value] : gains.items()) j["controller"][name] = value;
  return j;
}

std::string requirements_table(const std::vector<RequirementResult>& r) { return requirements_table(to_json(r)); }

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
      ordered_json c = to_json(g);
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
    ordered_json initial = ordered_json::object();
    write_fields(s.sim.initial_state, initial);
    sim["initial_state"] = initial;
    sim["arrival_radius"] = s.sim.arrival_radius;
    out["simulation"] = sim;
    out["target"] = ordered_json::parse(to_json(s.target).dump());  // a target's keys in sorted order, as always
    if (s.sim.metrics_from > 0) out["metrics"] = {{"from", s.sim.metrics_from}};
    else out.erase("metrics");
  }
  return out;
}

nlohmann::ordered_json tuning_json(const TuningJsonParts& t) {
  const TuningSetup& setup = *t.setup;
  nlohmann::ordered_json j = to_json(*t.summary, t.tuned_on ? *t.tuned_on : setup.problem);
  if (t.robust) {
    j["robust"] = *t.robust;
    j["nominal_cost"] = t.nominal_cost;
  }
  j["start_gains"] = to_json(setup.space.start);
  j["start_cost"] = t.start_cost;
  j["requirements"] = to_json(*t.requirements);
  j["requirements_pass"] = all_pass(*t.requirements);
  j["requirement_margin"] = setup.requirement_margin;
  j["warnings"] = *t.warnings;
  j["seed"] = setup.options.seed;
  j["budget"] = setup.options.budget;
  if (t.rate_check) j["rate_check"] = *t.rate_check;
  j["deployment"] = deployment_to_json(t.cfg->scenario);
  j["deployment_source"] = t.cfg->deployment_source;
  j["margins"] = to_json(*t.margins);
  if (t.step_check) j["step_check"] = *t.step_check;
  if (t.step_refinements && !t.step_refinements->empty()) j["step_refinements"] = *t.step_refinements;
  if (t.verdict) j["verdict"] = *t.verdict;
  j["problem"] = to_json(setup.problem);
  j["provenance"] = provenance("tuning", t.cfg, setup.options.seed);
  return j;
}

}  // namespace ddtune
