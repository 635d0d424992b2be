#include "tuner/search/compare.h"

#include <cmath>
#include <omp.h>

#include "tuner/eval/batch.h"

namespace ddtune {

MethodSpec optimiser_method(const std::string& name) {
  return {name,
          [name](const TuningProblem& p, const SearchSpace& s, const TunerOptions& o) {
            TunerOptions mine = o;
            mine.method = name;
            // The methods run side by side, one per thread; a multistart's
            // starts still share batch lanes there (lock step, tuner/eval/lockstep.h).
            return tune(p, s, mine);
          },
          name};
}

std::vector<CompareEntry> compare_methods(const TuningProblem& problem, const SearchSpace& space,
                                          const TunerOptions& options, const std::vector<MethodSpec>& methods) {
  std::vector<CompareEntry> out(methods.size());
  std::vector<TuneSummary> elsewhere;
  MethodRunner* runner = options.context.methods;
  if (runner && !omp_in_parallel() && runner->run(problem, space, options, methods, elsewhere)) {
    for (std::size_t i = 0; i < methods.size(); ++i) out[i].summary = std::move(elsewhere[i]);
  } else {
    out = batch_map(methods.size(), [&](std::size_t i) {
      CompareEntry e;
      e.summary = methods[i].job(problem, space, options);
      return e;
    });
  }
  for (std::size_t i = 0; i < methods.size(); ++i) out[i].summary.method = methods[i].name;
  double best = INFINITY;
  for (const CompareEntry& e : out) best = std::min(best, e.summary.merit);
  const double threshold = best + 0.01 * std::abs(best);
  for (CompareEntry& e : out) {
    for (const HistoryPoint& h : e.summary.history) {
      if (h.best_merit <= threshold) {
        e.evaluations_to_within_1pct = h.evaluations;
        e.wall_to_within_1pct_s = h.wall_s;
        break;
      }
    }
  }
  return out;
}

}  // namespace ddtune
