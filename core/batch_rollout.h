// Batched rollouts: up to W runs in one pass of the loop, one per lane of a
// Vd<W> (core/base/simd.h), each with its own gains, robot and
// motor parameters and initial state.
//
// The loop is core/rollout.h's rollout_impl, instantiated with T = P = Vd<W>:
// the same operations in the same order on every lane, so lane i's samples,
// metrics and status are the same bits as the scalar rollout of lane i's
// scenario and gains (tests/core/test_batch_rollout.cc checks every option).
// A lane that diverges is retired (no longer updated nor observed); the batch
// ends when every lane has finished or diverged.
//
// Lanes must share what the loop treats as one: the target, the controller
// options, the simulation options other than the initial state, the motor
// model (inductance), the RK4 sub-step count and the deployment other than its
// noise seed (batch_compatible); and the law must be the NL-PID.
//
// rollout_batch_metrics is compiled for AVX-512 (8 lanes) and AVX2 (4 lanes),
// and the widest the machine runs is chosen at run time (core/batch_rollout.cc);
// on generic x86-64 it runs the lanes as scalar rollouts. All give the same bits.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "core/metrics.h"
#include "core/rollout.h"
#include "core/base/simd.h"

namespace ddtune {

/// The compiled versions of the batched loop, one per x86-64 ISA level.
enum class BatchIsa { kGeneric, kAvx2, kAvx512 };

/// "x86-64", "avx2" or "avx512f".
const char* batch_isa_name(BatchIsa isa);
/// The version used: the widest this machine runs, or a narrower one named by
/// the environment variable DDTUNE_BATCH_ISA (x86-64, avx2, avx512f).
BatchIsa batch_isa();
bool batch_isa_supported(BatchIsa isa);
/// Lanes per batch of a version: 4 (AVX2), 8 (AVX-512), or 1 for generic
/// x86-64, where a batch runs as scalar rollouts.
int batch_lanes(BatchIsa isa = batch_isa());
inline constexpr int kMaxBatchLanes = 8;

/// Whether the batched loop runs scenario s (the NL-PID law only; the baseline
/// laws of core/controllers.h run as scalar rollouts).
bool batchable(const Scenario& s);

/// Whether scenarios a and b can run as lanes of one batch (both batchable).
bool batch_compatible(const Scenario& a, const Scenario& b);

/// Runs sc[i] with gains g[i] for i < count (1 <= count <= batch_lanes(isa), all
/// batch_compatible with sc[0]) and stores their metrics and statuses: the same
/// bits as MetricsAccumulator over rollout(*sc[i], g[i], ...), for every isa.
void rollout_batch_metrics(const Scenario* const* sc, const Gains* g, int count, Metrics* metrics,
                           RolloutStatus* status, BatchIsa isa = batch_isa());

/// The batched loop with any observer, through the compiled version `isa`
/// (core/observed_lanes.cc): runs sc[i] with gains g[i] for i < count (1 <= count <=
/// kMaxBatchLanes, and <= batch_lanes(isa) for AVX2 and AVX-512; all
/// batch_compatible with sc[0]) and calls observe(i, sample) for every running
/// lane at every sample; returns the statuses (entries from count on are
/// unused). AVX2 and AVX-512 advance the lanes together (samples in lane order
/// at each step); generic x86-64 runs them one after another as scalar
/// rollouts, as rollout_batch_metrics does. Every version gives each lane the
/// scalar rollout's samples bit for bit. Throws std::invalid_argument for a
/// count out of range. For tests and tools that look at every sample of a
/// batch; the template rollout_lanes below is for the library's own loops.
std::array<RolloutStatus, kMaxBatchLanes> rollout_lanes_observed(const Scenario* const* sc, const Gains* g, int count,
                                                                 FunctionRef<void(int, const Sample<double>&)> observe,
                                                                 BatchIsa isa = batch_isa());

namespace detail {

/// Lane i of a batched sample, as the scalar rollout's observer sees it.
template <int W>
struct LaneSample {
  State<double> X;
  ControlSignals<double> u;
  MotorOutputs<double> motor;

  DDTUNE_INLINE LaneSample(const Sample<Vd<W>>& s, int i) {
    for (int j = 0; j < kStateSize; ++j) X[j] = s.X[j][i];
    const TrackingErrors<Vd<W>>& e = s.u.err;
    u.err = {e.e_x[i], e.e_y[i], e.e_r[i], e.e_long[i], e.e_lat[i], e.e_phi[i], e.e_long_dot[i], e.e_phi_dot[i]};
    u.Err_r = s.u.Err_r[i];
    u.Err_l = s.u.Err_l[i];
    u.V_cmd_r = s.u.V_cmd_r[i];
    u.V_cmd_l = s.u.V_cmd_l[i];
    u.V_r = s.u.V_r[i];
    u.V_l = s.u.V_l[i];
    u.zdot_r = s.u.zdot_r[i];
    u.zdot_l = s.u.zdot_l[i];
    motor = {s.motor.i_r[i], s.motor.i_l[i], s.motor.tau_r[i], s.motor.tau_l[i]};
  }
  DDTUNE_INLINE Sample<double> sample(const Sample<Vd<W>>& s) const { return {s.k, s.t, s.integrated, X, s.target, u, motor}; }
};

}  // namespace detail

/// The batched loop with any observer: `observe(int lane, const Sample<double>&)`
/// is called for every running lane at every sample, in lane order. Lanes at or
/// beyond `count` repeat lane 0 and are not observed. Returns each lane's status.
template <int W, typename Observer>
DDTUNE_INLINE std::array<RolloutStatus, W> rollout_lanes(const Scenario* const* sc, const Gains* g, int count,
                                                        Observer&& observe) {
  std::array<Plant, W> plants;
  GainsT<Vd<W>> gv;
  State<Vd<W>> X0;
  for (int i = 0; i < W; ++i) {
    const int src = i < count ? i : 0;
    const Scenario& s = *sc[src];
    plants[static_cast<std::size_t>(i)] = plant_of(s);
    const State<double> x0 = detail::initial_state<double>(s);
    for (int j = 0; j < kStateSize; ++j) X0[j].set(i, x0[j]);
    for (int j = 0; j < Gains::kSize; ++j) gv[j].set(i, g[src][j]);
  }
  const PlantT<Vd<W>> p = PlantT<Vd<W>>::gather(plants);
  detail::LaneState<Vd<W>> lanes;
  for (int i = 0; i < W; ++i) {
    lanes.active.m[i] = i < count ? -1 : 0;
    const Scenario& s = *sc[i < count ? i : 0];
    lanes.noise_seed[i] = s.deployment ? s.deployment->seed : 0;
  }
  auto obs = [&](const Sample<Vd<W>>& s, const M<W>& active) DDTUNE_LAMBDA_INLINE {
    for (int i = 0; i < W; ++i)
      if (active[i]) {
        const detail::LaneSample<W> ls(s, i);
        observe(i, ls.sample(s));
      }
  };
  const Scenario& s0 = *sc[0];
  detail::NoSampleHook* const kNoHook = nullptr;
  // The target is evaluated once per stage for all lanes, so dispatching on its
  // type at each call costs little, and the loop is compiled once, not per type.
  const detail::AnyTarget target{&s0.target};
  detail::rollout_impl(s0, p, X0, target, gv, obs, kNoHook, &lanes);
  std::array<RolloutStatus, W> st;
  for (int i = 0; i < W; ++i) st[static_cast<std::size_t>(i)] = lanes.status[i];
  return st;
}

}  // namespace ddtune

namespace ddtune {

/// One run of a batch plan: a scenario and the gains to run it with.
struct RolloutJob {
  const Scenario* scenario = nullptr;
  Gains gains;
};

/// How jobs are grouped into batches: each chunk holds the indices of at most
/// `lanes` batch_compatible jobs, in increasing order. A group's last chunk
/// with fewer than min_batch_jobs(lanes) jobs is split into one-job chunks
/// (scalar rollouts): a batch costs as much for 2 jobs as for W. Deterministic:
/// a function of the jobs and `lanes` only.
std::vector<std::vector<std::size_t>> plan_batches(const std::vector<RolloutJob>& jobs, int lanes = batch_lanes());

/// The fewest jobs worth a batch of `lanes` lanes: W/2 + 1 (5 of 8, 3 of 4).
/// Measured (docs/BENCHMARKS.md): an 8-lane AVX-512 batch costs 8 x 97.6 ns
/// a step against 177.5 ns for one scalar rollout, so it pays from 4.4 jobs;
/// a 4-lane AVX2 batch (4 x 115.6 ns) from 2.6.
std::size_t min_batch_jobs(int lanes);

/// Runs the jobs of one chunk and stores job k's metrics and status at
/// metrics[k], status[k] (k the job's index). A chunk of one job runs the scalar
/// rollout; larger ones run as lanes of one batch. Either gives the same bits.
void run_chunk(const std::vector<RolloutJob>& jobs, const std::vector<std::size_t>& chunk, Metrics* metrics,
               RolloutStatus* status);

/// A plan: chunks of job indices, as plan_batches makes them.
using BatchPlan = std::vector<std::vector<std::size_t>>;

/// Runs every chunk of `plan` (run_chunk), storing results by job index. The
/// chunks write disjoint entries, so where they run does not change a bit: on
/// `runner` if one is given and it takes the plan (the MPI backend of
/// tuner/mpi/, which spreads chunks over ranks), else on OpenMP
/// threads when the caller is not in a parallel region already (a tuner's one
/// evaluation at a time; under batch_map, as in compare or multistart, the
/// runs stay on their thread). Every evaluation seam ends here.
class ChunkRunner;
void run_chunks(const std::vector<RolloutJob>& jobs, const BatchPlan& plan, Metrics* metrics, RolloutStatus* status,
                ChunkRunner* runner);

/// What a ChunkRunner has done (for `ddtune bench --mpi`).
struct ChunkRunnerStats {
  long plans = 0;               ///< plans it ran
  long chunks_here = 0;         ///< chunks this process ran of them
  long chunks_total = 0;        ///< chunks of those plans
  double compute_seconds = 0;   ///< this process's time running its chunks
  double exchange_seconds = 0;  ///< time spent sending plans and gathering results
};

/// A backend for run_chunks, such as tuner/mpi/'s: it runs plans elsewhere.
class ChunkRunner {
 public:
  virtual ~ChunkRunner() = default;
  /// Runs the whole plan and returns true, or returns false to decline (the
  /// plan then runs here). Called only from outside OpenMP parallel regions.
  virtual bool run(const std::vector<RolloutJob>& jobs, const BatchPlan& plan, Metrics* metrics,
                   RolloutStatus* status) = 0;
  /// Processes that share the work (this one included).
  virtual int processes() const = 0;
  /// Off: every plan is declined (bench compares against one process).
  virtual void set_enabled(bool on) = 0;
  virtual ChunkRunnerStats stats() const = 0;
};

/// The chunks of `plan` with index c, c + stride, ... from `first`: what
/// run_chunks does locally, exposed for backends that run a share of a plan.
void run_chunk_range(const std::vector<RolloutJob>& jobs, const BatchPlan& plan, const std::size_t* chunk_ids,
                     std::size_t count, Metrics* metrics, RolloutStatus* status);

}  // namespace ddtune
