#include "experiments/commands.h"
#include "experiments/simulate.h"

namespace ddtune {

void register_simulate(CLI::App& app, Commands& cmds) {
  auto* sub = app.add_subcommand("simulate", "Simulate one configured run; write trajectory.csv and metrics.json");
  auto config = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  sub->add_option("config", *config, "configuration file (JSON, see docs/CONFIG.md)")->required();
  sub->add_option("--out", *out, "output folder (created if missing)")->required();
  sub->callback([&cmds, config, out] {
    cmds.run = [config, out] {
      const Config cfg = load_config(*config);
      write_simulation(*out, run_simulation(cfg));
      return 0;
    };
  });
}

}  // namespace ddtune
