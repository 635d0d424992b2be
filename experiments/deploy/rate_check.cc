#include "experiments/deploy/rate_check.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "core/rollout.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "experiments/io/provenance.h"
#include "experiments/report/figures.h"
#include "experiments/report/reports.h"

namespace ddtune {

using nlohmann::ordered_json;

namespace {

// Largest |V_cmd| of a run (up to divergence).
double peak_command(const Scenario& sc, const Gains& g) {
  double peak = 0;
  rollout_observed(sc, g, [&](const Sample<double>& s) {
    peak = std::max({peak, std::abs(s.u.V_cmd_r), std::abs(s.u.V_cmd_l)});
  });
  return peak;
}

RatePoint evaluate_point(const TuningProblem& p, const std::vector<Requirement>& reqs, const Gains& g,
                         std::optional<double> rate) {
  RatePoint r;
  r.rate_hz = rate;
  r.eval = evaluate(p, g);
  r.requirements = check_requirements(p, reqs, r.eval);
  r.pass = all_pass(r.requirements);
  for (const CostScenario& cs : p.scenarios) r.peak_command.push_back(peak_command(cs.scenario, g));
  return r;
}


}  // namespace

std::vector<double> parse_rates(const std::string& text, const std::string& option) {
  std::vector<double> out;
  std::size_t i = 0;
  while (true) {
    const std::size_t end = std::min(text.find(',', i), text.size());
    const std::string item = text.substr(i, end - i);
    double v = 0;
    const auto r = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || r.ec != std::errc() || r.ptr != item.data() + item.size())
      throw ConfigError(option, "must be a comma-separated list of rates in Hz, not \"" + text + "\"");
    if (!(std::isfinite(v) && v > 0 && v <= 1e6)) throw ConfigError(option, "each rate must be in (0, 1e6] Hz");
    if (std::find(out.begin(), out.end(), v) != out.end())
      throw ConfigError(option, "rate " + format_double(v) + " Hz is given twice");
    out.push_back(v);
    if (end == text.size()) break;
    i = end + 1;
  }
  if (out.size() > 50) throw ConfigError(option, "at most 50 rates");
  return out;
}

TuningProblem sampled_problem(const TuningProblem& p, double rate_hz, const std::string& option) {
  TuningProblem q = p;
  const double period = 1.0 / rate_hz;
  if (!std::isfinite(period))
    throw ConfigError(option, "rate " + format_double(rate_hz) + " Hz is too low: its period 1 / rate is not a finite number");
  for (CostScenario& cs : q.scenarios) {
    if (cs.scenario.deployment) {  // deployed: the same latency in controller periods (one period late stays so)
      Deployment d = *cs.scenario.deployment;
      const double periods = d.latency_s * d.rate_hz;
      d.rate_hz = rate_hz;
      d.latency_s = std::round(periods * period / cs.scenario.sim.dt) * cs.scenario.sim.dt;
      if (const auto err = validate(d, cs.scenario.sim))
        throw ConfigError(option, "rate " + format_double(rate_hz) + " Hz: " +
                                      (err->path.back() == "rate_hz"
                                           ? "period " + format_double(period) + " s must be a whole multiple of simulation.dt"
                                           : err->dotted() + " " + err->what) +
                                      " (dt " + format_double(cs.scenario.sim.dt) + " s, scenario " + cs.name + ")");
      cs.scenario = deployed(cs.scenario, d);
      continue;
    }
    cs.scenario.controller.mode = ControllerMode::kSampled;
    cs.scenario.controller.period = period;
    if (const auto err = validate(cs.scenario.controller, cs.scenario.sim))
      throw ConfigError(option, "rate " + format_double(rate_hz) + " Hz: period " + format_double(period) + " s " + err->what +
                                    " (dt " + format_double(cs.scenario.sim.dt) + " s, scenario " + cs.name + ")");
  }
  return q;
}

RateCheck rate_check(const TuningSetup& setup, const Gains& g, const std::vector<double>& rates,
                     const std::string& option) {
  RateCheck out;
  std::vector<TuningProblem> problems;
  for (double r : rates) problems.push_back(sampled_problem(setup.problem, r, option));  // all checked before running
  out.configured = evaluate_point(setup.problem, setup.requirements, g, std::nullopt);
  for (std::size_t i = 0; i < rates.size(); ++i)
    out.rates.push_back(evaluate_point(problems[i], setup.requirements, g, rates[i]));
  std::vector<const RatePoint*> desc;
  for (const RatePoint& r : out.rates) desc.push_back(&r);
  std::sort(desc.begin(), desc.end(), [](const RatePoint* a, const RatePoint* b) { return *a->rate_hz > *b->rate_hz; });
  for (const RatePoint* r : desc) {
    if (!r->pass) break;
    out.lowest_passing_rate_hz = r->rate_hz;
  }
  return out;
}

double worst_saturation(const RatePoint& r) {
  double w = 0;
  for (const Metrics& m : r.eval.metrics) w = std::max(w, m.saturation_fraction);
  return w;
}

ordered_json rate_point_to_json(const RatePoint& r, const TuningProblem& p) {
  ordered_json j;
  if (r.rate_hz) {
    j["rate_hz"] = *r.rate_hz;
    j["period_s"] = 1.0 / *r.rate_hz;
  } else if (!p.scenarios.empty() && p.scenarios.front().scenario.controller.mode == ControllerMode::kSampled) {
    j["mode"] = "sampled";  // as configured
    j["rate_hz"] = 1.0 / p.scenarios.front().scenario.controller.period;
    j["period_s"] = p.scenarios.front().scenario.controller.period;
  } else {
    j["mode"] = "continuous";  // as configured
  }
  j["cost"] = r.eval.cost;
  j["diverged"] = r.eval.diverged;
  j["requirements_pass"] = r.pass;
  j["requirements"] = to_json(r.requirements);
  j["worst_saturation_fraction"] = worst_saturation(r);
  double peak = 0;
  for (double v : r.peak_command) peak = std::max(peak, v);
  j["peak_command"] = std::isfinite(peak) ? ordered_json(peak) : ordered_json(nullptr);
  ordered_json sc = ordered_json::array();
  for (std::size_t s = 0; s < p.scenarios.size(); ++s) {
    const double pc = r.peak_command[s];
    sc.push_back({{"name", p.scenarios[s].name},
                  {"cost", r.eval.scenario_cost[s]},
                  {"diverged", r.eval.status[s].diverged},
                  {"peak_command", std::isfinite(pc) ? ordered_json(pc) : ordered_json(nullptr)},
                  {"metrics", ordered_json::parse(to_json(r.eval.metrics[s]).dump())}});
  }
  j["scenarios"] = sc;
  return j;
}

ordered_json rate_check_to_json(const RateCheck& r, const TuningProblem& p, const Gains& g) {
  ordered_json j;
  j["gains"] = to_json(g);
  j["configured"] = rate_point_to_json(r.configured, p);
  ordered_json rates = ordered_json::array();
  for (const RatePoint& pt : r.rates) rates.push_back(rate_point_to_json(pt, p));
  j["rates"] = rates;
  j["lowest_passing_rate_hz"] = r.lowest_passing_rate_hz ? ordered_json(*r.lowest_passing_rate_hz) : ordered_json(nullptr);
  j["all_rates_pass"] = std::all_of(r.rates.begin(), r.rates.end(), [](const RatePoint& x) { return x.pass; });
  return j;
}

void write_rate_check(const std::filesystem::path& dir, const RateCheck& r, const TuningProblem& p, const Gains& g,
                      const Config& cfg, bool no_plots, const nlohmann::ordered_json& verdict) {
  ordered_json j = rate_check_to_json(r, p, g);
  if (!verdict.is_null()) j["verdict"] = verdict;
  j["provenance"] = provenance("rate_check", &cfg);
  write_file_atomic(dir / "rate_check.json", j.dump(2) + "\n");
  // Rates in increasing order, for the figure.
  std::vector<const RatePoint*> asc;
  for (const RatePoint& x : r.rates) asc.push_back(&x);
  std::sort(asc.begin(), asc.end(), [](const RatePoint* a, const RatePoint* b) { return *a->rate_hz < *b->rate_hz; });
  std::string csv = "rate_hz,period_s,cost,requirements_pass,worst_saturation_fraction\n";
  for (const RatePoint* x : asc)
    csv += format_double(*x->rate_hz) + "," + format_double(1.0 / *x->rate_hz) + "," + format_double(x->eval.cost) + "," + (x->pass ? "1" : "0") +
           "," + format_double(worst_saturation(*x)) + "\n";
  write_file_atomic(dir / "rate_check.csv", csv);
  if (no_plots || asc.empty()) return;
  const std::string d = gp_string("rate_check.csv");
  std::string s;
  s += "# Generated by ddtune; redraw from this folder with: gnuplot rate_check.gp\n";
  s += "set terminal pngcairo size 900,600 font 'Sans,10'\n";
  s += "set output " + gp_string("rate_check.png") + "\n";
  s += "set termoption noenhanced\nset datafile separator ','\nset grid\nset key top right\n";
  s += "set logscale x\nset xlabel 'controller rate [Hz]'\nset ylabel 'cost'\n";
  s += "set title " + gp_string("tuning-problem cost against controller rate (sampled mode)") + "\n";
  s += "plot " + d + " using 'rate_hz':'cost' with linespoints lw 2 pt 7 lc rgb '#1f77b4' title 'sampled', \\\n";
  s += "     " + d + " using 'rate_hz':($4 > 0 ? 1/0 : $3) with points pt 2 ps 2 lw 2 lc rgb '#d62728' "
       "title 'requirements fail', \\\n";
  s += "     " + format_double(r.configured.eval.cost) + " with lines dt 2 lc rgb 'black' title 'as configured'\n";
  draw_figure(s, dir, "rate_check", "rate-check");
}

}  // namespace ddtune
