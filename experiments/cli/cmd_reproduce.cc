// `ddtune reproduce`: the main job. Runs the paper's experiments (bundled
// experiments/paper/*.json) and the checks around them, writing JSON, CSV and
// PNG figures into --out, with a short README.md table.
#include <cmath>
#include <cstdio>
#include <omp.h>

#include "core/rollout.h"
#include "experiments/cli/commands.h"
#include "experiments/io/output.h"
#include "experiments/report/figures.h"
#include "experiments/studies/reproduce.h"
#include "experiments/studies/simulate.h"
#include "tuner/eval/batch.h"

namespace ddtune {

void register_reproduce(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<CommonOptions>();
  const CommandSpec spec{.config = nullptr, .report = false};
  register_command(app, cmds, "reproduce",
                   "Run the paper's experiments (and the checks around them) and write figures, JSON and a README.md "
                   "table into --out",
                   spec, o, [](const CommonOptions& o, const EvalContext& ctx) {
                     ReproduceOptions r;
                     r.context = ctx;
                     r.out = o.out;
                     r.no_plots = o.no_plots;
                     r.quiet = o.quiet;
                     return run_reproduce(r);
                   });
}

}  // namespace ddtune
