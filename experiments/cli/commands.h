// The subcommands of the ddtune program: each registers its options on the
// CLI11 app and, when chosen, runs. Kept apart from main() so each command is
// a function a test could call.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <type_traits>

#include "tuner/eval/context.h"

namespace ddtune {

struct TuneOverrides;
struct DeploymentOverride;

struct Commands {
  /// Set by the chosen subcommand's callback; main() calls it with the
  /// evaluation context of the process (tuner/mpi's under mpirun).
  std::function<int(const EvalContext&)> run;
};

void register_commands(CLI::App& app, Commands& cmds);

/// The options the commands share. A command's options derive from it; the
/// ones its CommandSpec names are registered by add_command.
struct CommonOptions {
  std::string config;  ///< the CONFIG positional
  std::string out;     ///< --out DIR (required)
  bool no_plots = false, report = false, quiet = false;
};

/// The CONFIG help of the commands that read tuned gains (rate-check, export).
inline constexpr const char* kTunedConfigHelp = "configuration file, e.g. the tuned_config.json of `ddtune tune`";

/// Which shared options a command takes, and the help texts that are its own
/// (designated initialisers name what differs from the defaults).
struct CommandSpec {
  const char* config = "configuration file; robot and motor suffice";  ///< the CONFIG positional; null: none
  bool out = true;                                                     ///< --out DIR, required
  const char* no_plots = "skip the gnuplot figures";                   ///< --no-plots; null: none
  bool report = true;                                                  ///< --report (add_report_flag)
  bool quiet = true;                                                   ///< --quiet (add_quiet_flag)
};

/// For the commands that take none of them (bench, schema).
inline constexpr CommandSpec kNoSharedOptions{.config = nullptr, .out = false, .no_plots = nullptr, .report = false,
                                              .quiet = false};

/// The subcommand `name` with the shared options of `spec` bound to `o`, in
/// this order: CONFIG, --out, --no-plots, --report, --quiet. The command adds
/// its own options to the returned subcommand.
CLI::App* add_command(CLI::App& app, const std::string& name, const std::string& help, CommonOptions& o,
                      const CommandSpec& spec);

/// add_command, and when the subcommand is chosen, `run(*o, ctx)` (or
/// `run(*o)` for a command that evaluates nothing) is what cmds.run runs (its
/// exit status).
template <typename Opts, typename Run>
CLI::App* register_command(CLI::App& app, Commands& cmds, const std::string& name, const std::string& help,
                           const CommandSpec& spec, const std::shared_ptr<Opts>& o, Run run) {
  CLI::App* sub = add_command(app, name, help, *o, spec);
  sub->callback([&cmds, o, run] {
    cmds.run = [o, run](const EvalContext& ctx) {
      if constexpr (std::is_invocable_v<Run, const Opts&, const EvalContext&>) {
        return run(*o, ctx);
      } else {
        (void)ctx;
        return run(*o);
      }
    };
  });
  return sub;
}

// One function per subcommand (experiments/cli/cmd_*.cc).
void register_simulate(CLI::App& app, Commands& cmds);
void register_bench(CLI::App& app, Commands& cmds);
void register_identify(CLI::App& app, Commands& cmds);
void register_reproduce(CLI::App& app, Commands& cmds);
void register_tune(CLI::App& app, Commands& cmds);
void register_compare(CLI::App& app, Commands& cmds);
void register_sensitivity(CLI::App& app, Commands& cmds);
void register_rate_check(CLI::App& app, Commands& cmds);
void register_export(CLI::App& app, Commands& cmds);
void register_report(CLI::App& app, Commands& cmds);
void register_pareto(CLI::App& app, Commands& cmds);
void register_schema(CLI::App& app, Commands& cmds);

/// --quiet: no progress lines on stderr (the long commands; experiments/io/interrupt.h).
void add_quiet_flag(CLI::App* sub, bool& quiet);
/// --report: also write report.html into --out before the output set is committed.
void add_report_flag(CLI::App* sub, bool& report);
class OutputSet;
/// For --report: write_report(out.dir()) into the output set's staging folder
/// (the run's files read first); a failure is a warning on stderr.
void write_run_report(const OutputSet& out, const char* command, bool figures);

/// --ideal (and --rate when `rate` is true): the deployment of the commands
/// that simulate (experiments/config/config.h, with_deployment).
void add_deployment_options(CLI::App* sub, DeploymentOverride& o, bool rate);

/// --budget and --seed (and --method when `method` is true), --ideal, --rate
/// and --resume into `o`, the same for tune, compare, staircase and pareto.
void add_tuning_options(CLI::App* sub, TuneOverrides& o, bool method);

/// register_command for a command that tunes (tune, compare, staircase,
/// pareto): its Opts hold `overrides`, set by add_tuning_options.
template <typename Opts, typename Run>
CLI::App* register_tuning_command(CLI::App& app, Commands& cmds, const std::string& name, const std::string& help,
                                  const CommandSpec& spec, const std::shared_ptr<Opts>& o, Run run, bool method) {
  CLI::App* sub = register_command(app, cmds, name, help, spec, o, run);
  add_tuning_options(sub, o->overrides, method);
  return sub;
}

}  // namespace ddtune
