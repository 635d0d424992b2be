#include "experiments/commands.h"

namespace ddtune {

void register_commands(CLI::App& app, Commands& cmds) {
  register_simulate(app, cmds);
  register_bench(app, cmds);
  register_tune(app, cmds);
  register_compare(app, cmds);
  register_sensitivity(app, cmds);
  register_reproduce(app, cmds);
}

}  // namespace ddtune
