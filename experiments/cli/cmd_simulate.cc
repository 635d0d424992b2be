#include "experiments/cli/commands.h"
#include "experiments/config/run_limits.h"
#include "experiments/config/tuning_config.h"
#include "experiments/io/output_set.h"
#include "experiments/report/figures.h"
#include "experiments/studies/sensitivity_report.h"
#include "experiments/studies/simulate.h"
#include "experiments/studies/verdict.h"

namespace ddtune {

void register_simulate(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<CommonOptions>();
  const CommandSpec spec{.config = "configuration file (JSON, see docs/CONFIG.md); a robot-and-motor file runs tune's "
                                   "start gains on its fixed target",
                         .no_plots = "skip the figure",
                         .report = false,
                         .quiet = false};
  register_command(
      app, cmds, "simulate",
      "Simulate one configured run; write trajectory.csv, metrics.json and the paper-style figure trajectory.png "
      "(path, v, omega, phi, torques, voltages)",
      spec, o, [](const CommonOptions& o) {
        const Config cfg = load_run_config(o.config);
        check_trajectory_rows(cfg.scenario.sim);
        // simulate does not use the tuning and sensitivity sections, but a typo in
        // them must not pass silently: check them as the tuning commands would.
        if (!cfg.tuning.is_null() || !cfg.sensitivity.is_null()) {
          const Config tc = load_tuning_config(o.config);
          parse_sensitivity(tc, parse_tuning(tc).problem);
        }
        OutputSet set(o.out, "--out", {"trajectory.csv", "metrics.json"});  // before computing: an unwritable or busy folder is found at once
        const SimulationOutput run = run_simulation(cfg);
        write_simulation(set.staging(), run, cfg);
        if (!o.no_plots)
          draw_figure(paper_figure_script("trajectory.csv", "trajectory",
                                          run_figure_title(std::filesystem::path(o.config).filename().string(), cfg),
                                          cfg.scenario.motor.V_max),
                      set.staging(), "trajectory", "simulate");
        set.commit();
        print_verdict("simulate", run_verdict_text(run.metrics, cfg.scenario.sim.arrival_radius));
        return 0;
      });
}

}  // namespace ddtune
