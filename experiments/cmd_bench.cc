// `ddtune bench`: throughput of the simulation core on the paper's fixed-target
// run (20 s at dt = 1 ms, 20 000 RK4 steps), one thread and all threads.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <omp.h>
#include <vector>

#include "core/rollout.h"
#include "experiments/commands.h"
#include "experiments/config.h"
#include "experiments/provenance.h"
#include "experiments/tuning_config.h"

namespace ddtune {
namespace {

Config bench_config(const std::string& path) {
  if (!path.empty()) return load_run_config(path);
  const nlohmann::json doc = {{"base", "paper"},
                              {"simulation", {{"dt", 0.001}, {"duration", 20.0}}},
                              {"target", {{"type", "stationary"}, {"position", {5.0, 5.0}}}}};
  return parse_config(resolve_base(doc, "."));
}

struct Throughput {
  double rollouts_per_second, steps_per_second, seconds;
  long rollouts;
  int threads;
};

// Runs rollouts in rounds of `threads` until at least `min_seconds` passed.
Throughput measure(const Scenario& sc, const Gains& g, int threads, double min_seconds) {
  using clock = std::chrono::steady_clock;
  const long steps = sc.sim.steps();
  volatile double sink = 0;
  long done = 0;
  const auto t0 = clock::now();
  double elapsed = 0;
  std::vector<double> results(static_cast<std::size_t>(threads));
  while (elapsed < min_seconds) {
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int i = 0; i < threads; ++i) results[static_cast<std::size_t>(i)] = simulate_metrics(sc, g).rms_error.value_or(0.0);
    for (double r : results) sink = sink + r;
    done += threads;
    elapsed = std::chrono::duration<double>(clock::now() - t0).count();
  }
  const double rps = static_cast<double>(done) / elapsed;
  return {rps, rps * static_cast<double>(steps), elapsed, done, threads};
}

}  // namespace

void register_bench(CLI::App& app, Commands& cmds) {
  auto* sub = app.add_subcommand("bench", "Measure rollouts and RK4 steps per second (paper fixed-target run)");
  struct Opts {
    bool json = false;
    double seconds = 2.0;
    std::string config;
    int threads = 0;
  };
  auto o = std::make_shared<Opts>();
  sub->add_flag("--json", o->json, "print JSON instead of text");
  sub->add_option("--seconds", o->seconds, "minimum measuring time per phase [s]")->check(CLI::Range(0.05, 600.0));
  sub->add_option("--config", o->config, "benchmark this configuration instead of the paper's fixed-target run");
  sub->add_option("--threads", o->threads, "threads for the all-threads phase (default: OpenMP's maximum)")
      ->check(CLI::Range(0, 1024));
  sub->callback([&cmds, o] {
    cmds.run = [o] {
      const Config cfg = bench_config(o->config);
      const int threads = o->threads > 0 ? o->threads : omp_get_max_threads();
      const Throughput one = measure(cfg.scenario, cfg.gains, 1, o->seconds);
      const Throughput all = measure(cfg.scenario, cfg.gains, threads, o->seconds);
      const long steps = cfg.scenario.sim.steps();
      if (o->json) {
        nlohmann::json j = {
            {"scenario", o->config.empty() ? "paper fixed target, 20 s, dt 1 ms" : o->config},
            {"steps_per_rollout", steps},
            {"single_thread",
             {{"rollouts_per_second", one.rollouts_per_second}, {"steps_per_second", one.steps_per_second},
              {"ns_per_step", 1e9 / one.steps_per_second}, {"rollouts", one.rollouts}}},
            {"all_threads",
             {{"threads", all.threads}, {"rollouts_per_second", all.rollouts_per_second},
              {"steps_per_second", all.steps_per_second}, {"ns_per_step", 1e9 / all.steps_per_second},
              {"rollouts", all.rollouts}}},
            {"provenance", provenance("bench", &cfg)}};
        std::cout << j.dump(2) << "\n";
      } else {
        std::printf("scenario: %s (%ld steps per rollout)\n",
                    o->config.empty() ? "paper fixed target, 20 s, dt 1 ms" : o->config.c_str(), steps);
        std::printf("single thread: %10.1f rollouts/s  %12.0f steps/s  %7.1f ns/step\n", one.rollouts_per_second,
                    one.steps_per_second, 1e9 / one.steps_per_second);
        std::printf("%2d threads:    %10.1f rollouts/s  %12.0f steps/s  %7.1f ns/step per thread\n", all.threads,
                    all.rollouts_per_second, all.steps_per_second, 1e9 * all.threads / all.steps_per_second);
      }
      return 0;
    };
  });
}

}  // namespace ddtune
