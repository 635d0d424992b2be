// The distributed backend of the evaluation seam: `mpirun -np N ddtune ...`.
//
// Every rank runs the same program. Rank 0 runs the command as a one-process
// run would; the other ranks serve it (Session::serve). Whenever rank 0's
// evaluation seam has a plan of two or more chunks (core/batch_rollout.h,
// run_chunks), it broadcasts the plan (the distinct scenarios, as bytes, only
// when they changed since the last plan; the jobs' scenario indices and gains;
// the chunks), and every rank, rank 0 included, takes chunks from a shared
// counter in rank 0's memory (MPI_Fetch_and_op), as many at a time as it has
// OpenMP threads, until none are left: dynamic balancing, so a rank whose
// lanes diverge early simply takes more. Rank 0 then gathers each rank's
// results and stores them by job index.
//
// Why the bits are those of a one-process run: a chunk's results are a pure
// function of its jobs (batch lanes equal the scalar rollout bit for bit), the
// same binary runs on every rank, and the reduction (evaluation_from, Sobol
// sums, ...) happens afterwards on rank 0 in index order. Which rank ran which
// chunk changes nothing.
//
// Faults: MPI_COMM_WORLD keeps MPI's default error handler, so a rank that dies
// ends the whole job; rank 0 writes its outputs only at the end, through an
// OutputSet (all or nothing), so a failed job publishes none of them. With
// `--resume`, the journal records evaluations block by block and a rerun goes
// on from the last completed block.
//
// Outside an MPI launcher (no OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK in
// the environment) nothing here touches MPI: the MPI build then behaves exactly
// as the default one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "tuner/eval/context.h"

namespace ddtune::mpi {

/// Whether an MPI launcher (mpirun, mpiexec, srun) started this process.
bool launched_by_mpi();

class Session {
 public:
  /// Initialises MPI when launched by one (MPI_THREAD_FUNNELED: only the main
  /// thread calls MPI) and, on rank 0 of two or more ranks, makes the chunk
  /// and method runners that context() hands out.
  Session(int& argc, char**& argv);
  /// Rank 0: stops the workers; then MPI_Finalize.
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  bool active() const { return active_; }
  int rank() const { return rank_; }
  int size() const { return size_; }

  /// The evaluation context of rank 0's command: its chunk runner spreads
  /// batches over the ranks, its method runner a comparison's optimisers
  /// (both decline once the workers are stopped). Without two or more ranks,
  /// the default context (everything here).
  EvalContext context() const;

  /// A worker rank's life: serves plans until rank 0 says stop. Returns the
  /// process's exit status (0).
  int serve();

 private:
  bool active_ = false;
  int rank_ = 0, size_ = 1;
};

}  // namespace ddtune::mpi
