#include "tuner/compare.h"

#include <cmath>

#include "tuner/batch.h"

namespace ddtune {

MethodSpec optimiser_method(const std::string& name) {
  return {name, [name](const TuningProblem& p, const SearchSpace& s, const TunerOptions& o) {
            TunerOptions mine = o;
            mine.method = name;
            mine.parallel = false;  // one thread per method; the methods run side by side
            return tune(p, s, mine);
          }};
}

std::vector<CompareEntry> compare_methods(const TuningProblem& problem, const SearchSpace& space,
                                          const TunerOptions& options, const std::vector<MethodSpec>& methods) {
  std::vector<CompareEntry> out = batch_map(methods.size(), [&](std::size_t i) {
    CompareEntry e;
    e.summary = methods[i].job(problem, space, options);
    e.summary.method = methods[i].name;
    return e;
  });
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
