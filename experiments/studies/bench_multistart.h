// `ddtune bench --multistart`: what running the multistart's starts in lock
// step (tuner/eval/lockstep.h) buys on a tuning problem: the same multistart one
// start after another, then in lock step on one thread and on all threads,
// with a check that all three give the same gains and cost.
#pragma once

#include <nlohmann/json.hpp>

#include "cost/problem.h"
#include "tuner/eval/search_space.h"

namespace ddtune {

struct MultistartBench {
  long starts = 0, evaluations_per_start = 0, evaluations = 0;
  std::size_t scenarios = 0;
  int threads = 1;
  double sequential_s = 0, lockstep_one_s = 0, lockstep_all_s = 0;
  long rounds = 0;
  bool same = false;  ///< the three runs gave the same gains, cost and evaluations
};

/// Runs the three (`starts` LN_BOBYQA starts of `per_start` evaluations each,
/// seed 1, from space.start) and times them; `threads` for the last.
MultistartBench bench_multistart(const TuningProblem& p, const SearchSpace& space, long starts, long per_start,
                                 int threads);
nlohmann::json to_json(const MultistartBench& b);
void print(const MultistartBench& b);

}  // namespace ddtune
