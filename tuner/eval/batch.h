// Batch evaluation (pagmo's batch_fitness idea): n independent jobs in, n
// results out, stored by index. Every parallel feature goes through here, so
// the answer does not depend on the thread count: each job is a pure function of
// its index and any reduction happens afterwards, in index order, by the caller.
//
// Two levels:
//  - batch_map(n, job): any jobs, spread over OpenMP threads;
//  - evaluate_many(problem, gains): the evaluation seam for many gain sets. It
//    decides lanes and threads: every (gain set, scenario) run is a job, jobs
//    whose scenarios can share a batch are grouped into batches of
//    batch_lanes() SIMD lanes (core/batch_rollout.h), and the batches are
//    spread over threads. Result i is evaluate(problem, gains[i]) bit for bit,
//    for any thread count and any ISA.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "cost/problem.h"
#include "tuner/eval/context.h"

namespace ddtune {

/// results[i] = job(i) for i in [0, n), run with OpenMP (dynamic schedule, as
/// rollouts differ in cost, e.g. when one diverges early). `job` must be safe
/// to call concurrently (rollouts are).
template <typename Job>
auto batch_map(std::size_t n, const Job& job) -> std::vector<decltype(job(std::size_t{0}))> {
  std::vector<decltype(job(std::size_t{0}))> results(n);
  const long count = static_cast<long>(n);
#pragma omp parallel for schedule(dynamic, 1)
  for (long i = 0; i < count; ++i) results[static_cast<std::size_t>(i)] = job(static_cast<std::size_t>(i));
  return results;
}

/// evaluate(p, gains[i]) for every i, batched and threaded (see the file
/// comment), on ctx's chunk runner if it has one (the journal is not used).
std::vector<Evaluation<double>> evaluate_many(const EvalContext& ctx, const TuningProblem& p,
                                              const std::vector<Gains>& gains);

/// evaluate(*problems[i], gains[i]) for every i: pairs of problems and gains, e.g.
/// the same gains on perturbed robots (Monte Carlo robustness), whose
/// scenarios then share batches.
std::vector<Evaluation<double>> evaluate_many(const EvalContext& ctx, const std::vector<const TuningProblem*>& problems,
                                              const std::vector<Gains>& gains);

/// The metrics of scenario sc run with each of `gains`, batched and threaded:
/// result i is simulate_metrics(sc, gains[i]) bit for bit.
std::vector<Metrics> simulate_many(const EvalContext& ctx, const Scenario& sc, const std::vector<Gains>& gains);

/// evaluate_many through ctx's journal (tuner/eval/journal.h): gain sets the
/// journal holds are answered from it (cost, scenario costs and constraints
/// only, like journaled_evaluate), the others are evaluated together and
/// recorded. Without a journal, evaluate_many.
std::vector<Evaluation<double>> journaled_evaluate_many(const EvalContext& ctx, const TuningProblem& p,
                                                        std::uint64_t fingerprint, const std::vector<Gains>& gains);

}  // namespace ddtune
