#include "experiments/commands.h"
#include "experiments/output_set.h"
#include "experiments/run_limits.h"
#include "experiments/sensitivity_report.h"
#include "experiments/simulate.h"
#include "experiments/tuning_config.h"

namespace ddtune {

void register_simulate(CLI::App& app, Commands& cmds) {
  auto* sub = app.add_subcommand("simulate", "Simulate one configured run; write trajectory.csv and metrics.json");
  auto config = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  sub->add_option("config", *config,
                  "configuration file (JSON, see docs/CONFIG.md); a robot-and-motor file runs tune's start gains "
                  "on its fixed target")
      ->required();
  sub->add_option("--out", *out, "output folder (created if missing)")->required();
  sub->callback([&cmds, config, out] {
    cmds.run = [config, out] {
      const Config cfg = load_run_config(*config);
      check_trajectory_rows(cfg.scenario.sim);
      // simulate does not use the tuning and sensitivity sections, but a typo in
      // them must not pass silently: check them as the tuning commands would.
      if (!cfg.tuning.is_null() || !cfg.sensitivity.is_null()) {
        const Config tc = load_tuning_config(*config);
        parse_sensitivity(tc, parse_tuning(tc).problem);
      }
      OutputSet set(*out, "--out");  // before computing: an unwritable or busy folder is found at once
      write_simulation(*out, run_simulation(cfg), cfg);
      set.commit();
      return 0;
    };
  });
}

}  // namespace ddtune
