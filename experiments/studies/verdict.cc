#include "experiments/studies/verdict.h"

#include <cstdio>

#include "cost/requirements.h"

namespace ddtune {

std::string verdict_text(bool requirements_pass, const Margins& m, const Config& cfg) {
  if (!requirements_pass) return "NOT fit to deploy: some requirements fail (the requirements table)";
  if (!m.deployed)
    return "NOT judged fit to deploy: the requirements pass with " + describe_deployment(cfg) +
           ", but no deployment (sampling, latency, noise) was checked; leave out --ideal, or give \"deployment\", "
           "to judge the gains for the robot";
  if (!margins_pass(m)) return "NOT fit to deploy: the requirements pass, but " + describe_margins(m);
  return "fit to deploy (the controller " + describe_deployment(cfg) + "): every requirement passes, " + describe_margins(m);
}

std::vector<std::string> violated_user_constraints(const TuningSetup& setup, const Gains& g) {
  const std::size_t added = requirement_constraints(setup.requirements, setup.requirement_margin).size();
  const std::size_t user = setup.problem.constraints.size() >= added ? setup.problem.constraints.size() - added : 0;
  std::vector<std::string> out;
  if (user == 0) return out;
  TuningProblem q = setup.problem;
  q.constraints.resize(user);
  const Evaluation<double> e = evaluate(q, g);
  std::size_t k = 0;
  for (const Constraint& c : q.constraints)
    for (std::size_t s = 0; s < q.scenarios.size(); ++s) {
      if (c.scenario >= 0 && static_cast<std::size_t>(c.scenario) != s) continue;
      const double v = e.constraints[k++];
      if (!(v <= 0)) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "%s on %s: %.4g > %.4g", metric_name(c.metric), q.scenarios[s].name.c_str(),
                      (v + 1.0) * c.max, c.max);
        out.push_back(e.status[s].diverged ? metric_name(c.metric) + std::string(" on ") + q.scenarios[s].name + ": the run diverged" : buf);
      }
    }
  return out;
}

GainsVerdict verdict_from(const Config& cfg, bool requirements_pass, const std::vector<std::string>& violated,
                          const Margins& m, const StepCheck* step, const std::string& run, const std::string& advice) {
  GainsVerdict v;
  v.requirements_pass = requirements_pass;
  v.deployed = m.deployed;
  v.margins_pass = margins_pass(m);
  v.step_resolved = !step || step->resolved;
  v.constraints_pass = violated.empty();
  v.deploy = v.requirements_pass && v.constraints_pass && v.deployed && v.margins_pass && v.step_resolved;
  v.text = !v.step_resolved ? "NOT fit to deploy: " + run + " is not resolved by the integration step (" +
                                  step->moved.front() + "); " + advice
           : !v.constraints_pass ? "NOT fit to deploy: your constraint " + violated.front() +
                                       (violated.size() > 1 ? " (and " + std::to_string(violated.size() - 1) + " more)" : std::string())
                                 : verdict_text(v.requirements_pass, m, cfg);
  return v;
}

GainsVerdict undecided_verdict(const std::string& text) {
  GainsVerdict v;
  v.step_resolved = false;
  v.constraints_pass = false;
  v.text = text;
  return v;
}

GainsVerdict judge_gains(const Config& cfg, const TuningSetup& setup, const Gains& g, Margins* margins) {
  const Evaluation<double> e = evaluate(setup.problem, g);
  MarginOptions mo;
  mo.seed = setup.options.seed;
  const Margins m = deployment_margins(setup.problem, setup.requirements, g, mo);
  const StepCheck step = step_check(setup.problem, setup.requirements, g);
  if (margins) *margins = m;
  return verdict_from(cfg, all_pass(check_requirements(setup.problem, setup.requirements, e)),
                      violated_user_constraints(setup, g), m, &step);
}

nlohmann::ordered_json to_json(const GainsVerdict& v) {
  return {{"deploy", v.deploy},
          {"requirements_pass", v.requirements_pass},
          {"margins_pass", v.margins_pass},
          {"step_resolved", v.step_resolved},
          {"constraints_pass", v.constraints_pass},
          {"text", v.text}};
}

std::string run_verdict_text(const Metrics& m, double arrival_radius) {
  std::string s = "NOT judged fit to deploy: one simulated run checks no requirements (tune, rate-check or export judge gains); this run ";
  if (m.diverged) return s + "diverged";
  char buf[256];
  if (m.settling_time)
    std::snprintf(buf, sizeof buf, "settled within %g m at %.3g s", arrival_radius, *m.settling_time);
  else
    std::snprintf(buf, sizeof buf, "did not settle within %g m", arrival_radius);
  s += buf;
  if (m.rms_error) {
    std::snprintf(buf, sizeof buf, ", RMS error %.4g m", *m.rms_error);
    s += buf;
  }
  std::snprintf(buf, sizeof buf, ", saturated %.1f %% of the time", 100 * m.saturation_fraction);
  return s + buf;
}

void print_verdict(const std::string& command, const std::string& text) {
  std::fprintf(stderr, "%s: verdict: %s\n", command.c_str(), text.c_str());
}

}  // namespace ddtune
