// Batch evaluation (pagmo's batch_fitness idea): n independent jobs in, n
// results out, stored by index. Every parallel feature goes through here, so
// the answer does not depend on the thread count: each job is a pure function of
// its index and any reduction happens afterwards, in index order, by the caller.
#pragma once

#include <cstddef>
#include <vector>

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

}  // namespace ddtune
