#include "tuner/mpi/mpi_runner.h"

#include <mpi.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <type_traits>
#include <variant>
#include <vector>

#include "core/batch_rollout.h"
#include "core/scenario.h"
#include "tuner/eval/batch.h"
#include "tuner/search/compare.h"
#include "tuner/search/tuner.h"
#include "tuner/mpi/wire.h"

namespace ddtune::mpi {
namespace {

using wire::Reader;
using wire::Writer;
using namespace wire;

// ---- the protocol -------------------------------------------------------------

enum Command : std::int64_t { kStop = 0, kRun = 1, kMethods = 2 };

/// What every rank receives first, by a broadcast from rank 0.
struct Header {
  std::int64_t command = kStop;
  std::int64_t scenario_bytes = -1;  ///< -1: the scenarios of the previous plan
  std::int64_t plan_bytes = 0;       ///< jobs and chunks; kMethods: problem, space, options, method names
};

/// A plan as every rank holds it: its scenarios (a worker's own copies), jobs and chunks.
struct Plan {
  std::vector<Scenario> scenarios;
  std::vector<RolloutJob> jobs;
  BatchPlan chunks;
};

std::vector<char> encode_plan(const std::vector<RolloutJob>& jobs, const BatchPlan& chunks,
                              const std::vector<const Scenario*>& distinct) {
  Writer w;
  w.put(static_cast<std::uint64_t>(jobs.size()));
  for (const RolloutJob& j : jobs) {
    const auto at = static_cast<std::uint32_t>(std::find(distinct.begin(), distinct.end(), j.scenario) - distinct.begin());
    w.put(at);
    w.put(j.gains);
  }
  w.put(static_cast<std::uint64_t>(chunks.size()));
  for (const auto& c : chunks) {
    w.put(static_cast<std::uint32_t>(c.size()));
    for (std::size_t k : c) w.put(static_cast<std::uint64_t>(k));
  }
  return std::move(w.bytes());
}

void decode_plan(const std::vector<char>& bytes, Plan& plan) {
  Reader r(bytes);
  plan.jobs.assign(r.get<std::uint64_t>(), RolloutJob{});
  for (RolloutJob& j : plan.jobs) {
    const auto at = r.get<std::uint32_t>();
    if (at >= plan.scenarios.size()) throw std::runtime_error("mpi: job of an unknown scenario");
    j.scenario = &plan.scenarios[at];
    j.gains = r.get<Gains>();
  }
  plan.chunks.assign(r.get<std::uint64_t>(), {});
  for (auto& c : plan.chunks) {
    c.resize(r.get<std::uint32_t>());
    for (std::size_t& k : c) k = r.get<std::uint64_t>();
  }
}


struct State {
  bool installed = false;
  bool enabled = true;
  int size = 1;
  MPI_Win counter_win = MPI_WIN_NULL;
  std::int64_t* counter = nullptr;  ///< rank 0's window: the next chunk to hand out
  std::vector<char> last_scenarios;  ///< rank 0: what the workers hold
  ChunkRunnerStats stats;
};
State g;

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void bcast_bytes(std::vector<char>& b, std::int64_t n) {
  b.resize(static_cast<std::size_t>(n));
  // In pieces below INT_MAX bytes.
  for (std::int64_t off = 0; off < n;) {
    const int piece = static_cast<int>(std::min<std::int64_t>(n - off, 1 << 30));
    MPI_Bcast(b.data() + off, piece, MPI_BYTE, 0, MPI_COMM_WORLD);
    off += piece;
  }
}

/// Every rank's bytes, gathered to rank 0 (on rank 0: one entry per rank; its own is empty).
std::vector<std::vector<char>> gather_blobs(const std::vector<char>& mine, int rank) {
  const int nranks = g.size;
  int n = rank == 0 ? 0 : static_cast<int>(mine.size());
  std::vector<int> counts(rank == 0 ? static_cast<std::size_t>(nranks) : 0), displs(counts.size(), 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::vector<char> all;
  if (rank == 0) {
    for (int r = 1; r < nranks; ++r) displs[r] = displs[r - 1] + counts[r - 1];
    all.resize(static_cast<std::size_t>(displs.back() + counts.back()));
  }
  MPI_Gatherv(mine.data(), n, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, 0, MPI_COMM_WORLD);
  std::vector<std::vector<char>> out;
  if (rank == 0)
    for (int r = 0; r < nranks; ++r) out.emplace_back(all.begin() + displs[r], all.begin() + displs[r] + counts[r]);
  return out;
}

/// The next `take` indices (chunks or tasks) from the shared counter: [first, first + take), or first >= n when none are left.
std::int64_t fetch_tasks(std::int64_t take) {
  std::int64_t first = 0;
  MPI_Fetch_and_op(&take, &first, MPI_INT64_T, 0, 0, MPI_SUM, g.counter_win);
  MPI_Win_flush(0, g.counter_win);
  return first;
}

void reset_counter() {
  const std::int64_t zero = 0;
  std::int64_t previous = 0;
  MPI_Fetch_and_op(&zero, &previous, MPI_INT64_T, 0, 0, MPI_REPLACE, g.counter_win);
  MPI_Win_flush(0, g.counter_win);
}


/// Every rank: takes chunks from the shared counter, as many at a time as it
/// has threads, and runs them. Returns the chunk indices it ran, in order.
std::vector<std::size_t> take_and_run(const Plan& p, Metrics* metrics, RolloutStatus* status) {
  const auto n = static_cast<std::int64_t>(p.chunks.size());
  const std::int64_t take = std::max(1, omp_get_max_threads());
  std::vector<std::size_t> mine;
  for (;;) {
    const std::int64_t first = fetch_tasks(take);
    if (first >= n) break;
    std::vector<std::size_t> ids;
    for (std::int64_t c = first; c < std::min(n, first + take); ++c) ids.push_back(static_cast<std::size_t>(c));
    run_chunk_range(p.jobs, p.chunks, ids.data(), ids.size(), metrics, status);
    mine.insert(mine.end(), ids.begin(), ids.end());
  }
  return mine;
}

/// Every rank: the results of the chunks it ran, gathered to rank 0, which
/// stores them by job index. A worker sends, per chunk, its index and then
/// the metrics and status of its jobs in chunk order.
void gather(const Plan& p, const std::vector<std::size_t>& mine, Metrics* metrics, RolloutStatus* status, int rank) {
  Writer w;
  if (rank != 0) {
    w.put(static_cast<std::uint64_t>(mine.size()));
    for (std::size_t c : mine) {
      w.put(static_cast<std::uint64_t>(c));
      for (std::size_t k : p.chunks[c]) {
        w.put(metrics[k]);
        w.put(status[k]);
      }
    }
  }
  for (const std::vector<char>& b : gather_blobs(w.bytes(), rank)) {
    if (b.empty()) continue;
    Reader r(b);
    const auto count = r.get<std::uint64_t>();
    for (std::uint64_t i = 0; i < count; ++i)
      for (std::size_t k : p.chunks.at(r.get<std::uint64_t>())) {
        metrics[k] = r.get<Metrics>();
        status[k] = r.get<RolloutStatus>();
      }
  }
}

/// Rank 0: the header, as a non-blocking broadcast since the workers wait for
/// it with one (blocking and non-blocking collectives do not match).
void send_header(Header& h) {
  MPI_Request req;
  MPI_Ibcast(&h, sizeof h, MPI_BYTE, 0, MPI_COMM_WORLD, &req);
  MPI_Wait(&req, MPI_STATUS_IGNORE);
}

/// Rank 0's plans (core/batch_rollout.h, run_chunks).
bool run_distributed(const std::vector<RolloutJob>& jobs, const BatchPlan& chunks, Metrics* metrics,
                     RolloutStatus* status) {
  if (!g.enabled || chunks.size() < 2) return false;
  const double t0 = now();
  std::vector<const Scenario*> distinct;
  for (const RolloutJob& j : jobs)
    if (std::find(distinct.begin(), distinct.end(), j.scenario) == distinct.end()) distinct.push_back(j.scenario);
  Writer sw;
  sw.put(static_cast<std::uint64_t>(distinct.size()));
  for (const Scenario* s : distinct) put_scenario(sw, *s);
  std::vector<char> scen = std::move(sw.bytes());
  std::vector<char> plan_bytes = encode_plan(jobs, chunks, distinct);

  reset_counter();  // back to chunk 0; no worker reads it before the header below
  Header h;
  h.command = kRun;
  h.scenario_bytes = scen == g.last_scenarios ? -1 : static_cast<std::int64_t>(scen.size());
  h.plan_bytes = static_cast<std::int64_t>(plan_bytes.size());
  send_header(h);
  if (h.scenario_bytes >= 0) bcast_bytes(scen, h.scenario_bytes);
  bcast_bytes(plan_bytes, h.plan_bytes);
  if (h.scenario_bytes >= 0) g.last_scenarios = std::move(scen);

  Plan p;  // rank 0 runs its share on the caller's own scenarios
  p.jobs = jobs;
  p.chunks = chunks;
  const double t1 = now();
  const std::vector<std::size_t> mine = take_and_run(p, metrics, status);
  const double t2 = now();
  gather(p, mine, metrics, status, 0);
  const double t3 = now();
  g.stats.plans += 1;
  g.stats.chunks_here += static_cast<long>(mine.size());
  g.stats.chunks_total += static_cast<long>(chunks.size());
  g.stats.compute_seconds += t2 - t1;
  g.stats.exchange_seconds += (t1 - t0) + (t3 - t2);
  return true;
}

/// Every rank: runs optimiser tasks from the shared counter (as many at a time
/// as it has threads), each through `run(k)`, and returns their summaries.
template <typename Run>
std::vector<std::pair<std::size_t, TuneSummary>> take_tasks(std::size_t n, const Run& run) {
  const std::int64_t take = std::max(1, omp_get_max_threads());
  std::vector<std::pair<std::size_t, TuneSummary>> done;
  for (;;) {
    const std::int64_t first = fetch_tasks(take);
    if (first >= static_cast<std::int64_t>(n)) break;
    const auto a = static_cast<std::size_t>(first);
    const std::size_t b = std::min(n, a + static_cast<std::size_t>(take));
    std::vector<TuneSummary> sums = batch_map(b - a, [&](std::size_t i) { return run(a + i); });
    for (std::size_t i = 0; i < sums.size(); ++i) done.emplace_back(a + i, std::move(sums[i]));
  }
  return done;
}

/// Rank 0's comparisons (tuner/search/compare.h): the optimiser methods are tasks
/// for every rank; the others (the start gains, the staircase: closures over
/// the configuration) run here first, then rank 0 takes tasks too.
bool run_methods(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options,
                 const std::vector<MethodSpec>& methods, std::vector<TuneSummary>& out) {
  std::vector<std::size_t> remote, local;
  for (std::size_t i = 0; i < methods.size(); ++i) (methods[i].optimiser.empty() ? local : remote).push_back(i);
  if (!g.enabled || remote.empty()) return false;
  Writer w;
  put_problem(w, problem);
  put_space(w, space);
  put_options(w, options);
  w.put(static_cast<std::uint64_t>(remote.size()));
  for (std::size_t i : remote) w.put_string(methods[i].optimiser);
  std::vector<char> payload = std::move(w.bytes());
  reset_counter();
  Header h;
  h.command = kMethods;
  h.plan_bytes = static_cast<std::int64_t>(payload.size());
  send_header(h);
  bcast_bytes(payload, h.plan_bytes);

  // While the workers run methods, rank 0's own plans stay here.
  g.enabled = false;
  out.assign(methods.size(), TuneSummary{});
  std::vector<TuneSummary> mine = batch_map(local.size(), [&](std::size_t k) {
    return methods[local[k]].job(problem, space, options);
  });
  for (std::size_t k = 0; k < local.size(); ++k) out[local[k]] = std::move(mine[k]);
  for (auto& [k, sum] : take_tasks(remote.size(), [&](std::size_t k) {
         return methods[remote[k]].job(problem, space, options);
       }))
    out[remote[k]] = std::move(sum);
  const std::vector<std::vector<char>> blobs = gather_blobs({}, 0);
  g.enabled = true;
  for (const std::vector<char>& b : blobs) {
    if (b.empty()) continue;
    Reader r(b);
    const auto count = r.get<std::uint64_t>();
    for (std::uint64_t c = 0; c < count; ++c) {
      const auto k = r.get<std::uint64_t>();
      out[remote[k]] = get_summary(r);
    }
  }
  return true;
}

/// A worker's part of a comparison.
void serve_methods(const std::vector<char>& payload, int rank) {
  Reader r(payload);
  const TuningProblem problem = get_problem(r);
  const SearchSpace space = get_space(r);
  const TunerOptions options = get_options(r);
  std::vector<MethodSpec> specs(r.get<std::uint64_t>());
  for (MethodSpec& m : specs) m = optimiser_method(r.get_string());  // the job rank 0 would run
  const auto done = take_tasks(specs.size(), [&](std::size_t k) { return specs[k].job(problem, space, options); });
  Writer w;
  w.put(static_cast<std::uint64_t>(done.size()));
  for (const auto& [k, sum] : done) {
    w.put(static_cast<std::uint64_t>(k));
    put_summary(w, sum);
  }
  gather_blobs(w.bytes(), rank);
}

/// A worker's wait for the next header: a non-blocking broadcast polled with
/// short sleeps, so that an idle worker does not spin on a core that rank 0's
/// threads need between plans.
void wait_header(Header& h) {
  MPI_Request req;
  MPI_Ibcast(&h, sizeof h, MPI_BYTE, 0, MPI_COMM_WORLD, &req);
  int done = 0;
  long polls = 0;
  for (;;) {
    MPI_Test(&req, &done, MPI_STATUS_IGNORE);
    if (done) return;
    // Spin briefly (plans often come in quick succession), then sleep 0.2 ms.
    if (++polls > 2000) {
      const timespec ts{0, 200000};
      nanosleep(&ts, nullptr);
    }
  }
}

void stop_workers() {
  if (!g.installed) return;
  g.installed = false;
  g.enabled = false;  // the runners a context still holds decline from now on
  Header h;
  h.command = kStop;
  send_header(h);
}

void finish() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (finalized) return;
  stop_workers();
  if (g.counter_win != MPI_WIN_NULL) {
    MPI_Win_unlock_all(g.counter_win);
    MPI_Win_free(&g.counter_win);
  }
  MPI_Finalize();
}

class MpiRunner final : public ChunkRunner {
 public:
  bool run(const std::vector<RolloutJob>& jobs, const BatchPlan& plan, Metrics* metrics,
           RolloutStatus* status) override {
    return run_distributed(jobs, plan, metrics, status);
  }
  int processes() const override { return g.size; }
  void set_enabled(bool on) override { g.enabled = on; }
  ChunkRunnerStats stats() const override { return g.stats; }
};
MpiRunner g_runner;

class MpiMethodRunner final : public MethodRunner {
 public:
  bool run(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options,
           const std::vector<MethodSpec>& methods, std::vector<TuneSummary>& out) override {
    return run_methods(problem, space, options, methods, out);
  }
};
MpiMethodRunner g_method_runner;

bool env_set(const char* name) {
  const char* v = std::getenv(name);
  return v && *v;
}

}  // namespace

bool launched_by_mpi() { return env_set("OMPI_COMM_WORLD_SIZE") || env_set("PMI_SIZE") || env_set("PMIX_RANK"); }

Session::Session(int& argc, char**& argv) {
  if (!launched_by_mpi()) return;
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  active_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  g.size = size_;
  if (size_ < 2) return;
  void* base = nullptr;
  MPI_Win_allocate(rank_ == 0 ? static_cast<MPI_Aint>(sizeof(std::int64_t)) : 0, sizeof(std::int64_t), MPI_INFO_NULL,
                   MPI_COMM_WORLD, &base, &g.counter_win);
  g.counter = static_cast<std::int64_t*>(base);
  if (rank_ == 0) *g.counter = 0;
  MPI_Barrier(MPI_COMM_WORLD);
  MPI_Win_lock_all(0, g.counter_win);
  if (rank_ == 0) {
    g.installed = true;
  }
  std::atexit(finish);  // a std::exit still lets the workers go and finalizes
}

EvalContext Session::context() const {
  EvalContext c;
  if (g.installed) {
    c.chunks = &g_runner;
    c.methods = &g_method_runner;
  }
  return c;
}

Session::~Session() {
  if (active_) finish();
}

int Session::serve() {
  Plan p;
  std::vector<char> scen, plan_bytes;
  std::vector<Metrics> metrics;
  std::vector<RolloutStatus> status;
  for (;;) {
    Header h;
    wait_header(h);
    if (h.command == kStop) return 0;
    if (h.command == kMethods) {
      bcast_bytes(plan_bytes, h.plan_bytes);
      serve_methods(plan_bytes, rank_);
      continue;
    }
    if (h.scenario_bytes >= 0) {
      bcast_bytes(scen, h.scenario_bytes);
      Reader r(scen);
      p.scenarios.assign(r.get<std::uint64_t>(), Scenario{});
      for (Scenario& s : p.scenarios) s = get_scenario(r);
    }
    bcast_bytes(plan_bytes, h.plan_bytes);
    decode_plan(plan_bytes, p);
    metrics.assign(p.jobs.size(), Metrics{});
    status.assign(p.jobs.size(), RolloutStatus{});
    const std::vector<std::size_t> mine = take_and_run(p, metrics.data(), status.data());
    gather(p, mine, metrics.data(), status.data(), rank_);
  }
}

}  // namespace ddtune::mpi
