#include "experiments/studies/bench_multistart.h"

#include <omp.h>

#include <chrono>
#include <cstdio>

#include "tuner/eval/lockstep.h"
#include "tuner/search/tuner.h"

namespace ddtune {

MultistartBench bench_multistart(const TuningProblem& p, const SearchSpace& space, long starts, long per_start,
                                 int threads) {
  MultistartBench b;
  b.starts = starts;
  b.evaluations_per_start = per_start;
  b.scenarios = p.scenarios.size();
  b.threads = threads;
  TunerOptions o;
  o.method = "multistart";
  o.starts = starts;
  o.budget = starts * per_start;
  o.seed = 1;
  LockstepStats stats;
  o.context.lockstep_stats = &stats;  // the last lock-step run's
  const int saved = omp_get_max_threads();
  auto timed = [&](bool lockstep, int t, double& seconds) {
    o.parallel = lockstep;
    omp_set_num_threads(t);
    const auto t0 = std::chrono::steady_clock::now();
    TuneSummary s = tune(p, space, o);
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s;
  };
  const TuneSummary seq = timed(false, threads, b.sequential_s);
  const TuneSummary one = timed(true, 1, b.lockstep_one_s);
  const TuneSummary all = timed(true, threads, b.lockstep_all_s);
  b.rounds = stats.rounds;
  omp_set_num_threads(saved);
  b.evaluations = seq.evaluations;
  auto same = [](const TuneSummary& x, const TuneSummary& y) {
    return x.gains == y.gains && x.cost == y.cost && x.evaluations == y.evaluations;
  };
  b.same = same(seq, one) && same(seq, all);
  return b;
}

nlohmann::json to_json(const MultistartBench& b) {
  const auto rate = [&](double s) { return s > 0 ? static_cast<double>(b.evaluations) / s : 0.0; };
  return {{"starts", b.starts},
          {"evaluations_per_start", b.evaluations_per_start},
          {"evaluations", b.evaluations},
          {"scenarios", b.scenarios},
          {"rounds", b.rounds},
          {"one_after_another", {{"seconds", b.sequential_s}, {"evaluations_per_second", rate(b.sequential_s)},
                                 {"threads", b.threads}}},
          {"lock_step_single_thread", {{"seconds", b.lockstep_one_s}, {"evaluations_per_second", rate(b.lockstep_one_s)},
                                       {"threads", 1}}},
          {"lock_step_all_threads", {{"seconds", b.lockstep_all_s}, {"evaluations_per_second", rate(b.lockstep_all_s)},
                                     {"threads", b.threads}}},
          {"speedup", b.lockstep_all_s > 0 ? b.sequential_s / b.lockstep_all_s : 0.0},
          {"same_result", b.same}};
}

void print(const MultistartBench& b) {
  const auto rate = [&](double s) { return s > 0 ? static_cast<double>(b.evaluations) / s : 0.0; };
  std::printf("multistart (tune's problem, %zu scenarios): %ld LN_BOBYQA starts x %ld evaluations\n", b.scenarios,
              b.starts, b.evaluations_per_start);
  std::printf("  one start after another, %2d threads: %8.3f s  %8.1f evaluations/s\n", b.threads, b.sequential_s,
              rate(b.sequential_s));
  std::printf("  lock step, 1 thread:                 %8.3f s  %8.1f evaluations/s\n", b.lockstep_one_s,
              rate(b.lockstep_one_s));
  std::printf("  lock step, %2d threads:               %8.3f s  %8.1f evaluations/s  (%.2fx; %ld rounds)\n",
              b.threads, b.lockstep_all_s, rate(b.lockstep_all_s),
              b.lockstep_all_s > 0 ? b.sequential_s / b.lockstep_all_s : 0.0, b.rounds);
  std::printf("  the same gains and cost all three ways: %s\n", b.same ? "yes" : "NO");
}

}  // namespace ddtune
