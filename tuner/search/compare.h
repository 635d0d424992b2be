// Side-by-side comparison of tuning methods on one problem and one budget.
// Methods run in parallel through batch_map (one method per job; a method's
// own evaluations then run serially in its thread), so the numbers do not
// depend on the thread count. Wall times are measured, hence not reproducible.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "tuner/search/tuner.h"

namespace ddtune {

struct CompareEntry {
  TuneSummary summary;
  /// The race on equal terms: evaluations and wall time this method needed to
  /// first come within 1 % of the best merit any method found (-1: never).
  long evaluations_to_within_1pct = -1;
  double wall_to_within_1pct_s = -1;
};

/// A method's job: given the problem, the space and options with the budget
/// and seed set, returns its summary (tune() for optimisers; the paper's gains
/// and the staircase are jobs too).
using MethodJob = std::function<TuneSummary(const TuningProblem&, const SearchSpace&, const TunerOptions&)>;

struct MethodSpec {
  std::string name;
  MethodJob job;
  /// For optimiser_method(name): the tuner method it runs. A job that is just
  /// tune() with that method can run in another process (MethodRunner).
  std::string optimiser;
};

/// A backend that runs a comparison's methods elsewhere, such as tuner/mpi/'s,
/// which hands the optimiser methods to MPI ranks. run() fills out[i] with
/// what methods[i].job would return (wall times aside) and returns true, or
/// returns false to decline (the methods then run here, on threads).
class MethodRunner {
 public:
  virtual ~MethodRunner() = default;
  virtual bool run(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options,
                   const std::vector<MethodSpec>& methods, std::vector<TuneSummary>& out) = 0;
};
/// Runs every method, then scores the race: on options.context.methods if
/// it takes them (MPI ranks), else on threads here.
std::vector<CompareEntry> compare_methods(const TuningProblem& problem, const SearchSpace& space,
                                          const TunerOptions& options, const std::vector<MethodSpec>& methods);

/// The spec for tune() with one method name.
MethodSpec optimiser_method(const std::string& name);

}  // namespace ddtune
