// `ddtune reproduce`: the main job. Runs the paper's experiments (bundled
// experiments/paper/*.json) and the checks around them, writing JSON, CSV and
// PNG figures into --out, with a short README.md table.
#include <cmath>
#include <cstdio>
#include <omp.h>

#include "core/rollout.h"
#include "experiments/commands.h"
#include "experiments/figures.h"
#include "experiments/output.h"
#include "experiments/reproduce.h"
#include "experiments/simulate.h"
#include "tuner/batch.h"

namespace ddtune {

void register_reproduce(CLI::App& app, Commands& cmds) {
  auto* sub = app.add_subcommand("reproduce",
                                 "Run the paper's experiments (and the checks around them) and write figures, JSON and "
                                 "a README.md table into --out");
  auto o = std::make_shared<ReproduceOptions>();
  sub->add_option("--out", o->out, "output folder (created if missing)")->required();
  sub->add_flag("--no-plots", o->no_plots, "skip the gnuplot figures");
  sub->add_flag("--quiet", o->quiet, "no progress lines on stderr");
  sub->callback([&cmds, o] {
    cmds.run = [o] { return run_reproduce(*o); };
  });
}

}  // namespace ddtune
