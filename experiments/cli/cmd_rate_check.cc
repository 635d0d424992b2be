// `ddtune rate-check CONFIG.json`: the discrete-time check of gains (docs/DEPLOY.md).
#include <cstdio>

#include "experiments/cli/commands.h"
#include "experiments/deploy/rate_check.h"
#include "experiments/io/output_set.h"
#include "experiments/studies/sensitivity_report.h"
#include "experiments/studies/verdict.h"

namespace ddtune {

namespace {

struct RateCheckOpts : CommonOptions {
  std::string gains, rates = "1000,500,200,100,50";
};

int run_rate_check(const RateCheckOpts& o) {
  const Config cfg = load_tuning_config(o.config);
  const TuningSetup setup = parse_tuning(cfg);
  const Gains g = o.gains.empty() ? cfg.gains : gains_from_tuning_json(o.gains, cfg.gains);
  const std::vector<double> rates = parse_rates(o.rates, "--rates");
  for (double r : rates) sampled_problem(setup.problem, r, "--rates");  // bad rates before the folder is touched
  OutputSet out(o.out, "--out", {"rate_check.json", "rate_check.csv"});
  std::fprintf(stderr, "rate-check: %zu scenarios, %zu requirements, %zu rates\n", setup.problem.scenarios.size(),
               setup.requirements.size(), rates.size());
  const RateCheck rc = rate_check(setup, g, rates, "--rates");
  const GainsVerdict verdict = judge_gains(cfg, setup, g);
  write_rate_check(out.staging(), rc, setup.problem, g, cfg, o.no_plots, to_json(verdict));
  out.commit();
  std::fprintf(stderr, "rate-check: %12s %12s %6s %18s\n", "rate [Hz]", "cost", "pass", "worst saturation");
  std::fprintf(stderr, "rate-check: %12s %12.6g %6s %18.3f\n", "configured", rc.configured.eval.cost,
               rc.configured.pass ? "yes" : "NO", worst_saturation(rc.configured));
  for (const RatePoint& p : rc.rates)
    std::fprintf(stderr, "rate-check: %12g %12.6g %6s %18.3f\n", *p.rate_hz, p.eval.cost, p.pass ? "yes" : "NO",
                 worst_saturation(p));
  if (rc.lowest_passing_rate_hz)
    std::fprintf(stderr, "rate-check: lowest passing rate %g Hz (every checked rate above it passes too)\n",
                 *rc.lowest_passing_rate_hz);
  else
    std::fprintf(stderr, "rate-check: warning: the gains fail the requirements even at the highest checked rate\n");
  std::fprintf(stderr, "rate-check: wrote %s/rate_check.json\n", o.out.c_str());
  print_verdict("rate-check", verdict.text);
  return 0;
}

}  // namespace

void register_rate_check(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<RateCheckOpts>();
  auto* sub = register_command(
      app, cmds, "rate-check",
      "Discrete-time check: run the tuning problem's scenarios and requirements with the controller sampled (zero-order "
      "hold) at each of --rates; write rate_check.json, rate_check.csv and the figure rate_check.png "
      "(docs/DEPLOY.md)",
      {.config = kTunedConfigHelp, .no_plots = "skip the gnuplot figure", .report = false, .quiet = false}, o,
      run_rate_check);
  sub->add_option("--gains", o->gains, "check the gains of this tuning.json (or staircase.json) instead of the config's");
  sub->add_option("--rates", o->rates,
                  "controller rates in Hz, comma-separated; each period 1/rate must be a whole multiple of "
                  "simulation.dt")
      ->capture_default_str();
}

}  // namespace ddtune
