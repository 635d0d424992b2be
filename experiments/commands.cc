#include "experiments/commands.h"

#include "experiments/tuning_config.h"

namespace ddtune {

void register_commands(CLI::App& app, Commands& cmds) {
  register_simulate(app, cmds);
  register_bench(app, cmds);
  register_tune(app, cmds);
  register_compare(app, cmds);
  register_pareto(app, cmds);
  register_sensitivity(app, cmds);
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
  sub->add_flag("--resume", o.resume,
                "continue a killed run from the journal in --out (.ddtune-journal): same config and options, same "
                "outputs as an uninterrupted run");
}

}  // namespace ddtune
