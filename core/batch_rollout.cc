#include "core/batch_rollout.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <optional>

#include <omp.h>

namespace ddtune {

template MetricsT<double> simulate_metrics<double>(const Scenario&, const GainsT<double>&, RolloutStatus*);

bool batchable(const Scenario& s) { return s.controller.law == ControlLaw::kNlpid; }

bool batch_compatible(const Scenario& a, const Scenario& b) {
  if (!batchable(a) || !batchable(b)) return false;
  SimOptions sa = a.sim, sb = b.sim;
  sa.initial_state = sb.initial_state = InitialState{};
  // Lanes share the deployment but for its noise seed (each lane has its stream).
  std::optional<Deployment> da = a.deployment, db = b.deployment;
  if (da && db) da->seed = db->seed = 0;
  return a.target == b.target && a.controller == b.controller && sa == sb && da == db &&
         a.motor.inductance == b.motor.inductance && substeps_per_step(a) == substeps_per_step(b);
}

namespace {

template <int W>
DDTUNE_INLINE void run_lanes(const Scenario* const* sc, const Gains* g, int count, Metrics* metrics,
                             RolloutStatus* status) {
  std::optional<MetricsAccumulator<double>> acc[W];
  for (int i = 0; i < count; ++i) acc[i].emplace(*sc[i]);
  const auto st = rollout_lanes<W>(sc, g, count,
                                   [&](int i, const Sample<double>& s) DDTUNE_LAMBDA_INLINE { (*acc[i])(s); });
  for (int i = 0; i < count; ++i) {
    status[i] = st[static_cast<std::size_t>(i)];
    metrics[i] = acc[i]->finish(status[i].diverged);
  }
}

// Function multi-versioning by hand: one version per ISA with the lane count
// that fills its registers (AVX2: 4, AVX-512: 8), chosen at run time
// (batch_isa). `flatten` inlines the whole loop into each version, so no vector
// value crosses a call between code built for different ISAs. All versions
// compute the same bits as the scalar rollout: IEEE operations only, no FMA
// (-ffp-contract=off), lane by lane. Without AVX2 (generic x86-64) a batch is
// run as scalar rollouts: two SSE2 lanes measured no faster than one.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define DDTUNE_HAVE_ISA_VERSIONS 1
__attribute__((target("avx512f"), flatten)) void run_avx512(const Scenario* const* sc, const Gains* g, int count,
                                                            Metrics* m, RolloutStatus* st) {
  run_lanes<8>(sc, g, count, m, st);
}
__attribute__((target("avx2"), flatten)) void run_avx2(const Scenario* const* sc, const Gains* g, int count,
                                                       Metrics* m, RolloutStatus* st) {
  run_lanes<4>(sc, g, count, m, st);
}
#endif
void run_scalar(const Scenario* const* sc, const Gains* g, int count, Metrics* m, RolloutStatus* st) {
  for (int i = 0; i < count; ++i) {
    MetricsAccumulator<double> acc(*sc[i]);
    st[i] = rollout(*sc[i], g[i], acc);
    m[i] = acc.finish(st[i].diverged);
  }
}

bool supported(BatchIsa isa) {
#ifdef DDTUNE_HAVE_ISA_VERSIONS
  __builtin_cpu_init();
  switch (isa) {
    case BatchIsa::kAvx512: return __builtin_cpu_supports("avx512f");
    case BatchIsa::kAvx2: return __builtin_cpu_supports("avx2");
    default: return true;
  }
#else
  return isa == BatchIsa::kGeneric;
#endif
}

BatchIsa detect() {
  // DDTUNE_BATCH_ISA=x86-64|avx2|avx512f picks a narrower version (for
  // benchmarks and cross-checks); a wider one than the machine has is ignored.
  if (const char* want = std::getenv("DDTUNE_BATCH_ISA")) {
    for (BatchIsa isa : {BatchIsa::kGeneric, BatchIsa::kAvx2, BatchIsa::kAvx512})
      if (std::strcmp(want, batch_isa_name(isa)) == 0 && supported(isa)) return isa;
  }
  if (supported(BatchIsa::kAvx512)) return BatchIsa::kAvx512;
  if (supported(BatchIsa::kAvx2)) return BatchIsa::kAvx2;
  return BatchIsa::kGeneric;
}

}  // namespace

const char* batch_isa_name(BatchIsa isa) {
  switch (isa) {
    case BatchIsa::kAvx512: return "avx512f";
    case BatchIsa::kAvx2: return "avx2";
    default: return "x86-64";
  }
}

BatchIsa batch_isa() {
  static const BatchIsa isa = detect();
  return isa;
}

bool batch_isa_supported(BatchIsa isa) { return supported(isa); }

int batch_lanes(BatchIsa isa) {
  switch (isa) {
    case BatchIsa::kAvx512: return 8;
    case BatchIsa::kAvx2: return 4;
    default: return 1;
  }
}

void rollout_batch_metrics(const Scenario* const* sc, const Gains* g, int count, Metrics* metrics,
                           RolloutStatus* status, BatchIsa isa) {
#ifdef DDTUNE_HAVE_ISA_VERSIONS
  if (isa == BatchIsa::kAvx512 && supported(isa)) return run_avx512(sc, g, count, metrics, status);
  if (isa == BatchIsa::kAvx2 && supported(isa)) return run_avx2(sc, g, count, metrics, status);
#endif
  (void)isa;
  run_scalar(sc, g, count, metrics, status);
}

}  // namespace ddtune

namespace ddtune {

std::size_t min_batch_jobs(int lanes) { return lanes <= 1 ? 1 : static_cast<std::size_t>(lanes / 2 + 1); }

std::vector<std::vector<std::size_t>> plan_batches(const std::vector<RolloutJob>& jobs, int lanes) {
  // Classes of compatible scenarios, each represented by its first job's scenario.
  std::vector<const Scenario*> rep;
  std::vector<std::vector<std::size_t>> members;
  std::vector<std::vector<std::size_t>> chunks;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    if (!batchable(*jobs[k].scenario)) {  // a law the batched loop does not run: a scalar rollout of its own
      chunks.push_back({k});
      continue;
    }
    std::size_t c = 0;
    while (c < rep.size() && rep[c] != jobs[k].scenario && !batch_compatible(*rep[c], *jobs[k].scenario)) ++c;
    if (c == rep.size()) {
      rep.push_back(jobs[k].scenario);
      members.emplace_back();
    }
    members[c].push_back(k);
  }
  const auto w = static_cast<std::size_t>(lanes < 1 ? 1 : lanes);
  const std::size_t fill = min_batch_jobs(lanes);
  for (const auto& m : members)
    for (std::size_t a = 0; a < m.size(); a += w) {
      const std::size_t b = std::min(a + w, m.size());
      if (b - a >= fill) {
        chunks.emplace_back(m.begin() + static_cast<long>(a), m.begin() + static_cast<long>(b));
      } else {  // too few to pay for a whole batch: scalar rollouts, the same bits
        for (std::size_t k = a; k < b; ++k) chunks.push_back({m[k]});
      }
    }
  return chunks;
}

void run_chunk(const std::vector<RolloutJob>& jobs, const std::vector<std::size_t>& chunk, Metrics* metrics,
               RolloutStatus* status) {
  if (chunk.size() == 1) {
    const RolloutJob& j = jobs[chunk[0]];
    MetricsAccumulator<double> acc(*j.scenario);
    status[chunk[0]] = rollout(*j.scenario, j.gains, acc);
    metrics[chunk[0]] = acc.finish(status[chunk[0]].diverged);
    return;
  }
  const Scenario* sc[kMaxBatchLanes];
  Gains g[kMaxBatchLanes];
  Metrics m[kMaxBatchLanes];
  RolloutStatus st[kMaxBatchLanes];
  const int n = static_cast<int>(chunk.size());
  for (int i = 0; i < n; ++i) {
    sc[i] = jobs[chunk[static_cast<std::size_t>(i)]].scenario;
    g[i] = jobs[chunk[static_cast<std::size_t>(i)]].gains;
  }
  rollout_batch_metrics(sc, g, n, m, st);
  for (int i = 0; i < n; ++i) {
    metrics[chunk[static_cast<std::size_t>(i)]] = m[i];
    status[chunk[static_cast<std::size_t>(i)]] = st[i];
  }
}

void run_chunk_range(const std::vector<RolloutJob>& jobs, const BatchPlan& plan, const std::size_t* chunk_ids,
                     std::size_t count, Metrics* metrics, RolloutStatus* status) {
  const long n = static_cast<long>(count);
#pragma omp parallel for schedule(dynamic, 1) if (n > 1 && !omp_in_parallel())
  for (long c = 0; c < n; ++c) run_chunk(jobs, plan[chunk_ids[c]], metrics, status);
}

void run_chunks(const std::vector<RolloutJob>& jobs, const BatchPlan& plan, Metrics* metrics, RolloutStatus* status,
                ChunkRunner* runner) {
  if (runner && !omp_in_parallel() && runner->run(jobs, plan, metrics, status)) return;
  std::vector<std::size_t> ids(plan.size());
  std::iota(ids.begin(), ids.end(), std::size_t{0});
  run_chunk_range(jobs, plan, ids.data(), ids.size(), metrics, status);
}

}  // namespace ddtune
