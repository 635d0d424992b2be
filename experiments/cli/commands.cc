#include "experiments/cli/commands.h"

#include "experiments/config/tuning_config.h"

namespace ddtune {

void register_commands(CLI::App& app, Commands& cmds) {
  register_simulate(app, cmds);
  register_bench(app, cmds);
  register_tune(app, cmds);
  register_compare(app, cmds);
  register_pareto(app, cmds);
  register_sensitivity(app, cmds);
  register_identify(app, cmds);
  register_rate_check(app, cmds);
  register_export(app, cmds);
  register_report(app, cmds);
  register_schema(app, cmds);
  register_reproduce(app, cmds);
}

CLI::App* add_command(CLI::App& app, const std::string& name, const std::string& help, CommonOptions& o,
                      const CommandSpec& spec) {
  CLI::App* sub = app.add_subcommand(name, help);
  if (spec.config) sub->add_option("config", o.config, spec.config)->required();
  if (spec.out) sub->add_option("--out", o.out, "output folder (created if missing)")->required();
  if (spec.no_plots) sub->add_flag("--no-plots", o.no_plots, spec.no_plots);
  if (spec.report) add_report_flag(sub, o.report);
  if (spec.quiet) add_quiet_flag(sub, o.quiet);
  return sub;
}

void add_quiet_flag(CLI::App* sub, bool& quiet) {
  sub->add_flag("--quiet", quiet, "no progress lines on stderr (the summary at the end is still printed)");
}

void add_deployment_options(CLI::App* sub, DeploymentOverride& o, bool rate) {
  sub->add_flag("--ideal", o.ideal,
                "the idealised continuous controller (no sampling, latency, noise or current limit), as in the "
                "paper; the same as \"deployment\": \"ideal\" (default: the config's deployment, else the default "
                "deployment of docs/CONFIG.md: 200 Hz, one period late, odometry noise)");
  if (rate)
    sub->add_option_function<double>(
        "--rate", [&o](const double& v) { o.rate_hz = v; },
        "the deployed controller's rate in Hz (deployment.rate_hz; the latency stays one period unless the config "
        "gives deployment.latency_s); its period must be a whole multiple of each scenario's dt");
}

void add_tuning_options(CLI::App* sub, TuneOverrides& o, bool method) {
  if (method) {
    std::string methods;
    for (const auto& m : tuner_methods()) methods += (methods.empty() ? "" : ", ") + m;
    sub->add_option_function<std::string>(
        "--method", [&o](const std::string& v) { o.method = v; },
        "tuning method (default: the config's tuning.method, else auto): " + methods);
  }
  sub->add_option_function<long>(
      "--budget", [&o](const long& v) { o.budget = v; },
      "maximum cost evaluations (default: tuning.budget, else 1500 for auto and 300 for the other methods)");
  sub->add_option_function<long>("--seed", [&o](const long& v) { o.seed = v; },
                                 "seed of stochastic methods, >= 0 (default: tuning.seed, else 1)");
  add_deployment_options(sub, o.deployment, true);
  sub->add_flag("--resume", o.resume,
                "continue a killed run from the journal in --out (.ddtune-journal): same config and options, same "
                "outputs as an uninterrupted run");
}

}  // namespace ddtune
