// `ddtune tune CONFIG.json --method M`: tune the gains for the configured robot.
#include <algorithm>
#include <cstdio>

#include "experiments/commands.h"
#include "experiments/output.h"
#include "experiments/output_set.h"
#include "experiments/reports.h"
#include "experiments/sensitivity_report.h"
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
    bool robust = false;
    long robust_samples = 8;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("config", o->config, "configuration file; robot and motor suffice")->required();
  sub->add_option("--out", o->out, "output folder")->capture_default_str();
  std::string methods;
  for (const auto& m : tuner_methods()) methods += (methods.empty() ? "" : ", ") + m;
  sub->add_option("--method", o->method, "tuning method (default: the config's tuning.method, else multistart): " + methods);
  sub->add_option("--budget", o->budget, "maximum cost evaluations (default: tuning.budget, else 300)");
  sub->add_option("--seed", o->seed, "seed of stochastic methods (default: tuning.seed, else 1)");
  sub->add_flag("--robust", o->robust,
                "minimise the mean cost over seeded samples of the uncertain robot parameters (the config's "
                "sensitivity.uncertain, else 10 % on masses, inertias, geometry and motor constants); also tunes the "
                "nominal robot and compares both on sensitivity.samples fresh samples");
  sub->add_option("--robust-samples", o->robust_samples, "robot-parameter samples in the robust cost")
      ->capture_default_str()
      ->check(CLI::Range(1L, 1000L));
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
      OutputSet out(o->out, "--out");
      std::fprintf(stderr, "tune: %s, budget %ld evaluations, %zu scenarios, %d free gains\n",
                   setup.options.method.c_str(), setup.options.budget, setup.problem.scenarios.size(),
                   setup.space.dim());
      TuneSummary s;
      nlohmann::ordered_json robust_report;
      const SensitivityOptions so = parse_sensitivity(cfg, setup.problem);
      // The robust cost's samples use seed + 1, so the comparison below runs on fresh ones.
      const TuningProblem rp =
          o->robust ? robust_problem(setup.problem, so.uncertain, o->robust_samples, so.seed + 1) : TuningProblem{};
      if (o->robust) {
        std::fprintf(stderr, "tune: robust cost = mean over %ld robot samples (%zu scenario runs per evaluation)\n",
                     o->robust_samples, rp.scenarios.size());
        const TuneSummary nominal = tune(setup.problem, setup.space, setup.options);
        s = tune(rp, setup.space, setup.options);
        // Both on the same fresh samples (the sensitivity seed, not the ones tuned on).
        const Robustness rn = robustness(setup.problem, nominal.gains, so);
        const Robustness rr = robustness(setup.problem, s.gains, so);
        auto stats = [](const Robustness& r) {
          return nlohmann::ordered_json{{"nominal_cost", r.nominal}, {"mean", r.mean},  {"stddev", r.stddev},
                                        {"worst", r.worst},          {"cvar", r.cvar},  {"diverged_fraction", r.diverged_fraction},
                                        {"median", r.quantiles[2].second}};
        };
        robust_report = {{"robust_samples", o->robust_samples},
                         {"evaluation_samples", so.samples},
                         {"objective", "mean cost over the robust samples"},
                         {"nominal_gains", gains_to_json(nominal.gains)},
                         {"robust_gains", gains_to_json(s.gains)},
                         {"nominal_gains_on_samples", stats(rn)},
                         {"robust_gains_on_samples", stats(rr)}};
        std::fprintf(stderr, "tune: on %ld fresh samples: nominal gains mean %.4g cvar %.4g; robust gains mean %.4g cvar %.4g\n",
                     so.samples, rn.mean, rn.cvar, rr.mean, rr.cvar);
      } else {
        s = tune(setup.problem, setup.space, setup.options);
      }
      auto j = summary_to_json(s, o->robust ? rp : setup.problem);
      if (o->robust) j["robust"] = robust_report;
      j["start_gains"] = gains_to_json(setup.space.start);
      j["problem"] = problem_to_json(setup.problem);
      out.write("tuning.json", j.dump(2) + "\n");
      nlohmann::json tuned = config_with_gains(cfg.resolved, s.gains);
      tuned.erase("tuning");
      out.write("tuned_config.json", tuned.dump(2) + "\n");
      out.commit();
      std::fprintf(stderr, "tune: cost %.6g after %ld evaluations (%.2f s); K1 %.4g K2 %.4g K3 %.4g K4 %.4g KP_tau %.4g KI_tau %.4g\n",
                   s.cost, s.evaluations, s.wall_time_s, s.gains.K1, s.gains.K2, s.gains.K3, s.gains.K4,
                   s.gains.KP_tau, s.gains.KI_tau);
      return 0;
    };
  });
}

}  // namespace ddtune
