// `ddtune bench`: throughput of the simulation core on the paper's fixed-target
// run (20 s at dt = 1 ms, 20 000 RK4 steps), one thread and all threads, the
// scalar rollout and the batched one (core/batch_rollout.h), for the
// quasi-static and the inductive motor; with --multistart also a multistart
// one start after another and in lock step (experiments/studies/bench_multistart.h).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <omp.h>
#include <vector>

#include "core/batch_rollout.h"
#include "core/rollout.h"
#include "experiments/cli/commands.h"
#include "experiments/config/config.h"
#include "experiments/config/run_limits.h"
#include "experiments/config/tuning_config.h"
#include "experiments/io/provenance.h"
#include "experiments/studies/bench_multistart.h"

namespace ddtune {
namespace {

// --config's run, within the run limits of the other commands (experiments/config/run_limits.h).
Config bench_config(const std::string& path) {
  if (!path.empty()) {
    Config cfg = load_run_config(path);
    check_bench_steps(cfg.scenario.sim);
    return cfg;
  }
  const nlohmann::json doc = {{"base", "paper"},
                              {"simulation", {{"dt", 0.001}, {"duration", 20.0}}},
                              {"target", {{"type", "stationary"}, {"position", {5.0, 5.0}}}}};
  return parse_config(resolve_base(doc, "."));
}

struct Throughput {
  double rollouts_per_second, steps_per_second, seconds;
  long rollouts;
  int threads;
  double ns_per_step() const { return 1e9 / steps_per_second; }  // per step per rollout, all threads together
};

// Runs work units (one scalar rollout, or one batch of `lanes` rollouts) in
// rounds of `threads` until at least `min_seconds` passed.
Throughput measure(const Scenario& sc, const Gains& g, int threads, double min_seconds, int lanes) {
  using clock = std::chrono::steady_clock;
  const long steps = sc.sim.steps();
  volatile double sink = 0;
  long done = 0;
  const auto t0 = clock::now();
  double elapsed = 0;
  // Lanes run slightly different gains, as a sensitivity study's do.
  std::vector<Gains> gains(static_cast<std::size_t>(std::max(lanes, 1)), g);
  for (std::size_t i = 0; i < gains.size(); ++i) gains[i].K1 *= 1.0 + 1e-3 * static_cast<double>(i);
  const std::vector<const Scenario*> scs(gains.size(), &sc);
  std::vector<double> results(static_cast<std::size_t>(threads));
  while (elapsed < min_seconds) {
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int i = 0; i < threads; ++i) {
      if (lanes == 0) {
        results[static_cast<std::size_t>(i)] = simulate_metrics(sc, g).rms_error.value_or(0.0);
      } else {
        Metrics m[kMaxBatchLanes];
        RolloutStatus st[kMaxBatchLanes];
        rollout_batch_metrics(scs.data(), gains.data(), lanes, m, st);
        results[static_cast<std::size_t>(i)] = m[0].rms_error.value_or(0.0);
      }
    }
    for (double r : results) sink = sink + r;
    done += threads * std::max(lanes, 1);
    elapsed = std::chrono::duration<double>(clock::now() - t0).count();
  }
  const double rps = static_cast<double>(done) / elapsed;
  return {rps, rps * static_cast<double>(steps), elapsed, done, threads};
}

nlohmann::json to_json(const Throughput& t, bool with_threads) {
  nlohmann::json j = {{"rollouts_per_second", t.rollouts_per_second},
                      {"steps_per_second", t.steps_per_second},
                      {"ns_per_step", t.ns_per_step()},
                      {"rollouts", t.rollouts}};
  if (with_threads) j["threads"] = t.threads;
  return j;
}

/// The four measurements of one scenario: scalar and batched, one thread and all.
struct BenchRows {
  Throughput one, all, batch_one, batch_all;
};

BenchRows bench_rows(const Scenario& sc, const Gains& g, int threads, double seconds) {
  const int lanes = batch_lanes();
  return {measure(sc, g, 1, seconds, 0), measure(sc, g, threads, seconds, 0), measure(sc, g, 1, seconds, lanes),
          measure(sc, g, threads, seconds, lanes)};
}

nlohmann::json rows_json(const BenchRows& r, long steps) {
  return {{"steps_per_rollout", steps},
          {"single_thread", to_json(r.one, false)},
          {"all_threads", to_json(r.all, true)},
          {"batch",
           {{"lanes", batch_lanes()},
            {"isa", batch_isa_name(batch_isa())},
            {"single_thread", to_json(r.batch_one, false)},
            {"all_threads", to_json(r.batch_all, true)}}}};
}

void print_rows(const char* label, const BenchRows& r) {
  std::printf("%s\n", label);
  std::printf("  scalar, 1 thread:   %10.1f rollouts/s  %7.1f ns/step per rollout\n", r.one.rollouts_per_second,
              r.one.ns_per_step());
  std::printf("  scalar, %2d threads: %10.1f rollouts/s  %7.1f ns/step per rollout\n", r.all.threads,
              r.all.rollouts_per_second, r.all.ns_per_step());
  std::printf("  batch (%d lanes, %s), 1 thread:   %10.1f rollouts/s  %7.1f ns/step per rollout\n", batch_lanes(),
              batch_isa_name(batch_isa()), r.batch_one.rollouts_per_second, r.batch_one.ns_per_step());
  std::printf("  batch (%d lanes, %s), %2d threads: %10.1f rollouts/s  %7.1f ns/step per rollout\n", batch_lanes(),
              batch_isa_name(batch_isa()), r.batch_all.threads, r.batch_all.rollouts_per_second,
              r.batch_all.ns_per_step());
}

/// `bench --mpi`: one plan of chunks (the batch lanes of perturbed gains)
/// through run_chunks, first on this process alone, then over every rank of
/// the context's ChunkRunner (tuner/mpi/), each repeated for `min_seconds`.
struct MpiBench {
  int ranks = 1, threads = 1;
  long chunks = 0, rollouts = 0;
  double local_seconds = 0, distributed_seconds = 0;  ///< per plan
  double exchange_seconds = 0, compute_seconds = 0;   ///< rank 0's, per plan
  double efficiency() const { return local_seconds / (ranks * distributed_seconds); }
};

MpiBench bench_mpi(const Scenario& sc, const Gains& g, double min_seconds, ChunkRunner* runner) {
  using clock = std::chrono::steady_clock;
  MpiBench b;
  b.ranks = runner ? runner->processes() : 1;
  b.threads = omp_get_max_threads();
  const long lanes = batch_lanes();
  b.chunks = 8L * b.ranks * b.threads;
  std::vector<RolloutJob> jobs;
  for (long k = 0; k < b.chunks * lanes; ++k) {
    Gains gk = g;
    gk.K1 *= 1.0 + 1e-3 * static_cast<double>(k % 97);
    gk.KP_tau *= 1.0 + 1e-3 * static_cast<double>(k % 89);
    jobs.push_back({&sc, gk});
  }
  b.rollouts = static_cast<long>(jobs.size());
  const BatchPlan plan = plan_batches(jobs);
  std::vector<Metrics> m(jobs.size());
  std::vector<RolloutStatus> st(jobs.size());
  auto time_plans = [&](bool distributed) {
    if (runner) runner->set_enabled(distributed);
    const ChunkRunnerStats before = runner ? runner->stats() : ChunkRunnerStats{};
    long plans = 0;
    const auto t0 = clock::now();
    double elapsed = 0;
    while (plans == 0 || elapsed < min_seconds) {
      run_chunks(jobs, plan, m.data(), st.data(), runner);
      ++plans;
      elapsed = std::chrono::duration<double>(clock::now() - t0).count();
    }
    if (distributed && runner) {
      const ChunkRunnerStats after = runner->stats();
      b.exchange_seconds = (after.exchange_seconds - before.exchange_seconds) / static_cast<double>(plans);
      b.compute_seconds = (after.compute_seconds - before.compute_seconds) / static_cast<double>(plans);
    }
    return elapsed / static_cast<double>(plans);
  };
  b.local_seconds = time_plans(false);
  b.distributed_seconds = runner ? time_plans(true) : b.local_seconds;
  if (runner) runner->set_enabled(true);
  return b;
}

nlohmann::json to_json(const MpiBench& b) {
  const double rps = static_cast<double>(b.rollouts) / b.distributed_seconds;
  return {{"ranks", b.ranks},
          {"threads_per_rank", b.threads},
          {"chunks", b.chunks},
          {"rollouts", b.rollouts},
          {"one_rank_seconds", b.local_seconds},
          {"seconds", b.distributed_seconds},
          {"rollouts_per_second", rps},
          {"rollouts_per_second_per_rank", rps / b.ranks},
          {"parallel_efficiency", b.efficiency()},
          {"rank0_compute_seconds", b.compute_seconds},
          {"rank0_exchange_seconds", b.exchange_seconds}};
}

void print_mpi(const MpiBench& b) {
  const double rps = static_cast<double>(b.rollouts) / b.distributed_seconds;
  std::printf("mpi: %d rank(s) x %d thread(s), one plan of %ld chunks (%ld rollouts)\n", b.ranks, b.threads, b.chunks,
              b.rollouts);
  std::printf("  one rank:  %8.4f s per plan\n", b.local_seconds);
  std::printf("  %2d ranks: %8.4f s per plan, %10.1f rollouts/s, %8.1f per rank, parallel efficiency %.3f\n",
              b.ranks, b.distributed_seconds, rps, rps / b.ranks, b.efficiency());
  if (b.ranks > 1)
    std::printf("  rank 0: %.4f s computing its chunks, %.6f s sending the plan and gathering results\n",
                b.compute_seconds, b.exchange_seconds);
  else
    std::printf("  (one process: run it as `mpirun -np N ddtune bench --mpi` with an MPI build)\n");
}

/// bench's options: --config is an option here, not the CONFIG positional.
struct BenchOpts : CommonOptions {
  bool json = false, mpi = false, multistart = false;
  double seconds = 2.0;
  int threads = 0;
};

int run_bench(const BenchOpts& o, const EvalContext& ctx) {
  const Config cfg = bench_config(o.config);
  if (o.mpi) {
    const MpiBench b = bench_mpi(cfg.scenario, cfg.gains, o.seconds, ctx.chunks);
    if (o.json) {
      nlohmann::json j = {{"scenario", o.config.empty() ? "paper fixed target, 20 s, dt 1 ms" : o.config},
                          {"mpi", to_json(b)}};
      j["provenance"] = provenance("bench", &cfg);
      std::cout << j.dump(2) << "\n";
    } else {
      print_mpi(b);
    }
    return 0;
  }
  const int threads = o.threads > 0 ? o.threads : omp_get_max_threads();
  const long steps = cfg.scenario.sim.steps();
  const BenchRows base = bench_rows(cfg.scenario, cfg.gains, threads, o.seconds);
  // The same run with the inductive (9-state) motor, RK4 sub-stepped.
  Scenario ind = cfg.scenario;
  ind.motor.inductance = true;
  // Only if the inductive run is itself valid (its automatic sub-steps within kMaxSubsteps).
  const bool has_inductive = !cfg.scenario.motor.inductance && ind.motor.L_a > 0 && !validate(ind);
  const BenchRows inductive = has_inductive ? bench_rows(ind, cfg.gains, threads, o.seconds) : base;
  const std::string name = o.config.empty() ? "paper fixed target, 20 s, dt 1 ms" : o.config;
  std::optional<MultistartBench> ms;
  if (o.multistart) {
    const TuningSetup setup = parse_tuning(cfg);
    ms = bench_multistart(setup.problem, setup.space, 16, 20, threads);
  }
  if (o.json) {
    nlohmann::json j = rows_json(base, steps);
    j["scenario"] = name;
    j["motor"] = cfg.scenario.motor.inductance ? "inductive" : "quasi_static";
    if (has_inductive) {
      j["inductive"] = rows_json(inductive, steps);
      j["inductive"]["substeps"] = substeps_per_step(ind);
    }
    if (ms) j["multistart"] = to_json(*ms);
    j["provenance"] = provenance("bench", &cfg);
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("scenario: %s (%ld steps per rollout)\n", name.c_str(), steps);
    print_rows(cfg.scenario.motor.inductance ? "inductive motor:" : "quasi-static motor:", base);
    if (has_inductive) {
      char label[96];
      std::snprintf(label, sizeof label, "inductive motor (%d %s sub-steps per dt):", substeps_per_step(ind), exponential_motor(ind) ? "exponential RK4" : "RK4");
      print_rows(label, inductive);
    }
    if (ms) print(*ms);
  }
  return 0;
}

}  // namespace

void register_bench(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<BenchOpts>();
  auto* sub = register_command(app, cmds, "bench", "Measure rollouts and RK4 steps per second (paper fixed-target run)",
                               kNoSharedOptions, o, run_bench);
  sub->add_flag("--json", o->json, "print JSON instead of text");
  sub->add_option("--seconds", o->seconds, "minimum measuring time per phase [s]")->check(CLI::Range(0.05, 600.0));
  sub->add_option("--config", o->config, "benchmark this configuration instead of the paper's fixed-target run");
  sub->add_option("--threads", o->threads, "threads for the all-threads phase (default: OpenMP's maximum)")
      ->check(CLI::Range(0, 1024));
  sub->add_flag("--mpi", o->mpi,
                "measure the MPI backend instead: one plan of batches on rank 0 alone, then over every rank "
                "(run as `mpirun -np N ddtune bench --mpi`)");
  sub->add_flag("--multistart", o->multistart,
                "also time a multistart (16 LN_BOBYQA starts x 20 evaluations on tune's problem for this robot) one "
                "start after another and in lock step");
}

}  // namespace ddtune
