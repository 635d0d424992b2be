// `ddtune tune CONFIG.json --method M`: tune the gains for the configured robot.
#include <algorithm>
#include <cstdio>

#include "experiments/commands.h"
#include "experiments/output.h"
#include "experiments/reports.h"
#include "experiments/simulate.h"
#include "experiments/tuning_config.h"

namespace ddtune {

void register_tune(CLI::App& app, Commands& cmds) {
  auto* sub = app.add_subcommand(
      "tune",
      "Tune the gains for the configured robot on the tuning problem (the config's `tuning` section, or the bundled "
      "default scenarios); write tuning.json and tuned_config.json (ready for `simulate`)");
  struct Opts {
    std::string config, out = ".", method;
    long budget = 0;
    long seed = -1;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("config", o->config, "configuration file; robot and motor suffice")->required();
  sub->add_option("--out", o->out, "output folder")->capture_default_str();
  std::string methods;
  for (const auto& m : tuner_methods()) methods += (methods.empty() ? "" : ", ") + m;
  sub->add_option("--method", o->method, "tuning method (default: the config's tuning.method, else multistart): " + methods);
  sub->add_option("--budget", o->budget, "maximum cost evaluations (default: tuning.budget, else 300)");
  sub->add_option("--seed", o->seed, "seed of stochastic methods (default: tuning.seed, else 1)");
  sub->callback([&cmds, o] {
    cmds.run = [o] {
      const Config cfg = load_tuning_config(o->config);
      TuningSetup setup = parse_tuning(cfg);
      if (!o->method.empty()) {
        const auto& m = tuner_methods();
        if (std::find(m.begin(), m.end(), o->method) == m.end())
          throw ConfigError("--method", "unknown method \"" + o->method + "\" (see ddtune tune --help)");
        setup.options.method = o->method;
      }
      if (o->budget != 0) {
        if (o->budget < 1) throw ConfigError("--budget", "must be >= 1");
        setup.options.budget = o->budget;
      }
      if (o->seed >= 0) setup.options.seed = static_cast<std::uint64_t>(o->seed);
      make_output_dir(o->out, "--out");
      std::fprintf(stderr, "tune: %s, budget %ld evaluations, %zu scenarios, %d free gains\n",
                   setup.options.method.c_str(), setup.options.budget, setup.problem.scenarios.size(),
                   setup.space.dim());
      const TuneSummary s = tune(setup.problem, setup.space, setup.options);
      auto j = summary_to_json(s, setup.problem);
      j["start_gains"] = gains_to_json(setup.space.start);
      j["problem"] = problem_to_json(setup.problem);
      write_file_atomic(std::filesystem::path(o->out) / "tuning.json", j.dump(2) + "\n");
      nlohmann::json tuned = config_with_gains(cfg.resolved, s.gains);
      tuned.erase("tuning");
      write_file_atomic(std::filesystem::path(o->out) / "tuned_config.json", tuned.dump(2) + "\n");
      std::fprintf(stderr, "tune: cost %.6g after %ld evaluations (%.2f s); K1 %.4g K2 %.4g K3 %.4g K4 %.4g KP_tau %.4g KI_tau %.4g\n",
                   s.cost, s.evaluations, s.wall_time_s, s.gains.K1, s.gains.K2, s.gains.K3, s.gains.K4,
                   s.gains.KP_tau, s.gains.KI_tau);
      return 0;
    };
  });
}

}  // namespace ddtune
