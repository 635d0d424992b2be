// Lock-step searches: n sequential searches over one problem (each a chain of
// dependent evaluations, as the multistart's LN_BOBYQA runs are) advanced
// together, so that their evaluations share SIMD lanes, threads and ranks
// through the evaluation seam (tuner/eval/batch.h) instead of running one rollout
// after another.
//
// NLopt has no ask-and-tell interface: it calls its objective. So each search
// runs on a thread of its own, but it never evaluates there. It posts the gains
// it needs to a GainEvaluator and waits; when every search still running has
// posted, the thread that called run_lockstep() evaluates all posted gain sets
// at once (evaluate_many: lanes of batches, OpenMP threads or the context's
// ChunkRunner, such as MPI's) and wakes them. The search threads only wait and
// run the optimiser's arithmetic; rollouts, the journal and MPI stay on the
// calling thread.
//
// Determinism: an evaluation is a pure function of (problem, gains), the same
// bits whichever other gain sets share its batch (tests/core/
// test_batch_rollout.cc), so every search takes exactly the path it would take
// alone. run_lockstep(p, n, search) leaves the same results as calling
// search(k, e) for k = 0 .. n-1 one after another with a direct evaluator, for
// any thread count (tests/tuner/test_lockstep.cc).
#pragma once

#include <cstddef>
#include <functional>

#include "cost/problem.h"
#include "tuner/eval/context.h"

namespace ddtune {

/// Where a search's evaluations go (Objective's hook, tuner/search/tuner.h).
class GainEvaluator {
 public:
  virtual ~GainEvaluator() = default;
  /// As journaled_evaluate(p, g): cost, scenario costs, constraints and
  /// diverged exact; the metrics may be empty (a journal hit).
  virtual Evaluation<double> evaluate(const Gains& g) = 0;
  /// As evaluate(p, g): every metric (a summary's final evaluation).
  virtual Evaluation<double> evaluate_full(const Gains& g) = 0;
};

/// The evaluator a search running alone uses: journaled_evaluate / evaluate, in `ctx`.
class DirectEvaluator final : public GainEvaluator {
 public:
  DirectEvaluator(const TuningProblem& p, const EvalContext& ctx) : p_(p), ctx_(ctx) {}
  Evaluation<double> evaluate(const Gains& g) override;
  Evaluation<double> evaluate_full(const Gains& g) override;

 private:
  const TuningProblem& p_;
  EvalContext ctx_;
};

/// Runs search(k, evaluator) for every k in [0, n) in lock step (see the file
/// comment) and returns when all have returned. `search` must evaluate p only
/// through the evaluator it is given (it may do anything else: each call runs
/// on its own thread, so what it writes must be its own, e.g. results[k]). If a
/// search throws, the others still run to their end and the exception of the
/// lowest k is rethrown; if an evaluation throws, every waiting search gets a
/// std::runtime_error from its evaluator and that evaluation's exception is
/// rethrown. If threads cannot be created, the searches run one after another
/// on the calling thread (the same results).
/// The evaluations go through `ctx` (its journal and chunk runner); if
/// ctx.lockstep_stats is set, the run's statistics are stored there.
void run_lockstep(const EvalContext& ctx, const TuningProblem& p, std::size_t n,
                  const std::function<void(std::size_t, GainEvaluator&)>& search);

/// Statistics of a run_lockstep (EvalContext::lockstep_stats; for tests and
/// bench): rounds of evaluation and gain sets evaluated (journal hits included).
struct LockstepStats {
  long rounds = 0;
  long evaluations = 0;
};

}  // namespace ddtune
