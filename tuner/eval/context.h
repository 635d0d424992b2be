// The evaluation context (issue 24): everything an evaluation goes through
// besides the problem and the gains, passed down as a value, in the shape of
// pagmo's batch fitness evaluator or Ceres' Solver::Options. Nothing here is
// process-wide: a command builds one (tuner/mpi's Session supplies the MPI
// backends, the command its journal) and hands it to the tuners, the
// staircase, the analyses and the studies, which pass it on to the
// evaluation seam (tuner/eval/batch.h, tuner/eval/journal.h).
//
// The default context evaluates here and now: no journal, rollouts batched
// into SIMD lanes (the lane width is the CPU's, chosen at run time;
// DDTUNE_BATCH_ISA narrows it) and spread over OpenMP threads. Every member
// only changes where and whether a rollout runs, never its bits: a result is
// the same with any context (tests/tuner/test_lockstep.cc, tests/mpi).
#pragma once

namespace ddtune {

class ChunkRunner;   // core/batch_rollout.h
class Journal;       // tuner/eval/journal.h
class MethodRunner;  // tuner/search/compare.h
struct LockstepStats;  // tuner/eval/lockstep.h

struct EvalContext {
  /// The memo journal evaluations go through (answers and records them); none: every evaluation is computed.
  Journal* journal = nullptr;
  /// Where batches of rollouts run (MPI ranks); none: OpenMP threads of this process.
  ChunkRunner* chunks = nullptr;
  /// Where a comparison's optimiser methods run (MPI ranks); none: threads of this process.
  MethodRunner* methods = nullptr;
  /// If set, run_lockstep stores its rounds and evaluations here (tests, bench).
  LockstepStats* lockstep_stats = nullptr;

  /// This context with another journal (a command's, say).
  EvalContext with_journal(Journal* j) const {
    EvalContext c = *this;
    c.journal = j;
    return c;
  }
};

}  // namespace ddtune
