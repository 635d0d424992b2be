// The subcommands of the ddtune program: each registers its options on the
// CLI11 app and, when chosen, runs. Kept apart from main() so each command is
// a function a test could call.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace ddtune {

struct TuneOverrides;

struct Commands {
  std::function<int()> run;  ///< set by the chosen subcommand's callback
};

void register_commands(CLI::App& app, Commands& cmds);

// One function per subcommand (experiments/cmd_*.cc).
void register_simulate(CLI::App& app, Commands& cmds);
void register_bench(CLI::App& app, Commands& cmds);
void register_reproduce(CLI::App& app, Commands& cmds);
void register_tune(CLI::App& app, Commands& cmds);
void register_compare(CLI::App& app, Commands& cmds);
void register_sensitivity(CLI::App& app, Commands& cmds);
void register_rate_check(CLI::App& app, Commands& cmds);
void register_export(CLI::App& app, Commands& cmds);
void register_report(CLI::App& app, Commands& cmds);
void register_pareto(CLI::App& app, Commands& cmds);
void register_schema(CLI::App& app, Commands& cmds);

/// --quiet: no progress lines on stderr (the long commands; experiments/interrupt.h).
void add_quiet_flag(CLI::App* sub, bool& quiet);
/// --report: also write report.html into --out before the output set is committed.
void add_report_flag(CLI::App* sub, bool& report);
/// For --report: write_report(out) into the open output set; a failure is a warning on stderr.
void write_run_report(const std::string& out, const char* command, bool figures);

/// --budget and --seed (and --method when `method` is true) into `o`, the same
/// for tune, compare and staircase.
void add_tuning_options(CLI::App* sub, TuneOverrides& o, bool method);

}  // namespace ddtune
