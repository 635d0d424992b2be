// `ddtune compare` and `ddtune staircase`.
#include <cstdio>

#include "experiments/commands.h"
#include "experiments/comparison.h"
#include "experiments/output.h"
#include "experiments/output_set.h"
#include "experiments/simulate.h"

namespace ddtune {

namespace {
struct TuneOpts {
  std::string config, out = ".";
  long budget = 0, seed = -1;
  bool no_plots = false;
};

void add_common(CLI::App* sub, TuneOpts& o) {
  sub->add_option("config", o.config, "configuration file; robot and motor suffice")->required();
  sub->add_option("--out", o.out, "output folder")->capture_default_str();
  sub->add_option("--budget", o.budget, "evaluations per method (default: tuning.budget, else 300)");
  sub->add_option("--seed", o.seed, "seed of stochastic methods (default: tuning.seed, else 1)");
  sub->add_flag("--no-plots", o.no_plots, "skip the gnuplot figures");
}

TuningSetup setup_from(const Config& cfg, const TuneOpts& o) {
  TuningSetup setup = parse_tuning(cfg);
  if (o.budget != 0) {
    if (o.budget < 1) throw ConfigError("--budget", "must be >= 1");
    setup.options.budget = o.budget;
  }
  if (o.seed >= 0) setup.options.seed = static_cast<std::uint64_t>(o.seed);
  return setup;
}
}  // namespace

void register_compare(CLI::App& app, Commands& cmds) {
  auto* sub = app.add_subcommand("compare",
                                 "Compare the config's gains (\"paper\"), the automated staircase and each optimiser "
                                 "(tuning.methods) on one combined cost and budget; write comparison.json and figures");
  auto o = std::make_shared<TuneOpts>();
  add_common(sub, *o);
  sub->callback([&cmds, o] {
    cmds.run = [o] {
      const Config cfg = load_tuning_config(o->config);
      const TuningSetup setup = setup_from(cfg, *o);
      OutputSet out(o->out, "--out");
      std::fprintf(stderr, "compare: %zu methods + paper + staircase, budget %ld each, in parallel\n",
                   setup.methods.size(), setup.options.budget);
      const auto j = run_comparison(cfg, setup, o->out, o->no_plots);
      out.commit();
      for (const auto& m : j.at("methods"))
        std::fprintf(stderr, "compare: %-12s cost %10.5g  evaluations %5ld  wall %6.2f s\n",
                     m.at("method").get<std::string>().c_str(), m.at("cost").get<double>(),
                     m.at("evaluations").get<long>(), m.at("wall_time_s").get<double>());
      return 0;
    };
  });

  auto* st = app.add_subcommand("staircase",
                                "Run the paper's six-step tuning procedure, automated (MODEL.md section 10); write "
                                "staircase.json and staircase.png");
  auto so = std::make_shared<TuneOpts>();
  auto per_step = std::make_shared<long>(40);
  add_common(st, *so);
  st->add_option("--budget-per-step", *per_step, "evaluations per one-gain step (step 6 gets twice this)")
      ->capture_default_str()
      ->check(CLI::Range(4L, 100000L));
  st->callback([&cmds, so, per_step] {
    cmds.run = [so, per_step] {
      const Config cfg = load_tuning_config(so->config);
      const TuningSetup setup = setup_from(cfg, *so);
      OutputSet out(so->out, "--out");
      StaircaseOptions opt;
      opt.budget_per_step = *per_step;
      opt.seed = setup.options.seed;
      const auto j = write_staircase(cfg, setup, opt, so->out, so->no_plots);
      out.commit();
      for (const auto& s : j.at("steps"))
        std::fprintf(stderr, "staircase: step %d %-40s cost %.5g -> %.5g\n", s.at("step").get<int>(),
                     s.at("title").get<std::string>().c_str(), s.at("cost_before").get<double>(),
                     s.at("cost_after").get<double>());
      return 0;
    };
  });
}

}  // namespace ddtune
