// `ddtune sensitivity CONFIG.json`.
#include <cstdio>

#include "experiments/cli/commands.h"
#include "experiments/studies/verdict.h"
#include "experiments/io/interrupt.h"
#include "experiments/io/journal_run.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "experiments/studies/sensitivity_report.h"
#include "experiments/studies/simulate.h"

namespace ddtune {

void register_sensitivity(CLI::App& app, Commands& cmds) {
  struct Opts : CommonOptions {
    std::string gains;
    bool plots = false, resume = false;
  };
  auto o = std::make_shared<Opts>();
  const CommandSpec spec{.config = "configuration file (its tuning and sensitivity sections, or the defaults)",
                         .no_plots = "skip the figures (tornado, sweeps, Sobol bars, robustness histogram)"};
  auto* sub = register_command(
      app, cmds, "sensitivity",
      "How the cost depends on each gain and on uncertain robot parameters: local derivatives and elasticities, "
      "Gauss-Newton identifiability, one-at-a-time sweeps, Monte Carlo robustness, Sobol and Morris indices; write "
      "sensitivity.json (docs/SENSITIVITY.md)",
      spec, o, [](const Opts& o, const EvalContext& ctx) {
        const Config cfg = load_tuning_config(o.config);
        const TuningSetup setup = parse_tuning(cfg);
        SensitivityOptions so = parse_sensitivity(cfg, setup.problem);
        const Gains g = o.gains.empty() ? cfg.gains : gains_from_tuning_json(o.gains, cfg.gains);
        OutputSet out(o.out, "--out", {"sensitivity.json"});
        // The gains analysed (from --gains or the config) are part of the header.
        std::string extra = "gains";
        for (int i = 0; i < Gains::kSize; ++i) extra += " " + format_double(g[i]);
        CommandJournal journal(out, "sensitivity", cfg, setup, o.resume, extra);
        so.context = journal.context(ctx);
        std::fprintf(stderr, "sensitivity: local, sweeps, %ld Monte Carlo samples, Sobol (%ld base samples), Morris\n",
                     so.samples, so.sobol.base_samples);
        const StageLog stage("sensitivity", o.quiet);
        run_sensitivity(setup, so, g, out.staging(), !o.no_plots, &cfg, [&stage](const std::string& t) { stage(t); });
        if (o.report) write_run_report(out, "sensitivity", !o.no_plots);
        out.commit();
        std::fprintf(stderr, "sensitivity: wrote %s/sensitivity.json\n", o.out.c_str());
        print_verdict("sensitivity", "NOT judged fit to deploy: a sensitivity study describes how the cost moves with "
                                     "the gains and the robot's parameters; it does not judge the gains (tune, "
                                     "rate-check and export do)");
        return 0;
      });
  sub->add_option("--gains", o->gains, "analyse the gains of this tuning.json (or staircase.json) instead of the config's");
  sub->add_flag("--plots", o->plots, "the default, kept for old scripts: draw the figures");
  sub->add_flag("--resume", o->resume,
                "continue a killed run from the journal in --out (.ddtune-journal): the Monte Carlo, Sobol and Morris "
                "evaluations it had are replayed; same outputs as an uninterrupted run");
}

}  // namespace ddtune
