// The batched loop with a type-erased observer (core/batch_rollout.h,
// rollout_lanes_observed), one version per ISA, compiled here once so that a
// caller's lambda does not instantiate the loop again (build time). The scalar
// ones are in core/observed.cc; the two files compile side by side.
#include <stdexcept>
#include <string>

#include "core/batch_rollout.h"

namespace ddtune {

namespace {

using LaneObserver = FunctionRef<void(int, const Sample<double>&)>;

template <int W>
DDTUNE_INLINE void observed_lanes(const Scenario* const* sc, const Gains* g, int count, LaneObserver observe,
                                  RolloutStatus* status) {
  const auto st = rollout_lanes<W>(sc, g, count, observe);
  for (int i = 0; i < W; ++i) status[i] = st[static_cast<std::size_t>(i)];
}

// One version per ISA, as in core/batch_rollout.cc: `flatten` inlines the loop
// into each, and only the observer's Sample<double> crosses the indirect call.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define DDTUNE_HAVE_ISA_VERSIONS 1
__attribute__((target("avx512f"), flatten)) void observed_avx512(const Scenario* const* sc, const Gains* g, int count,
                                                                 LaneObserver observe, RolloutStatus* status) {
  observed_lanes<8>(sc, g, count, observe, status);
}
__attribute__((target("avx2"), flatten)) void observed_avx2(const Scenario* const* sc, const Gains* g, int count,
                                                            LaneObserver observe, RolloutStatus* status) {
  observed_lanes<4>(sc, g, count, observe, status);
}
#endif

}  // namespace

std::array<RolloutStatus, kMaxBatchLanes> rollout_lanes_observed(const Scenario* const* sc, const Gains* g, int count,
                                                                 LaneObserver observe, BatchIsa isa) {
  const int lanes = isa == BatchIsa::kGeneric ? kMaxBatchLanes : batch_lanes(isa);
  if (count < 1 || count > lanes)
    throw std::invalid_argument("rollout_lanes_observed: count " + std::to_string(count) + " is not in 1.." +
                                std::to_string(lanes) + " for " + batch_isa_name(isa));
  std::array<RolloutStatus, kMaxBatchLanes> status{};
#ifdef DDTUNE_HAVE_ISA_VERSIONS
  if (isa == BatchIsa::kAvx512 && batch_isa_supported(isa)) {
    observed_avx512(sc, g, count, observe, status.data());
    return status;
  }
  if (isa == BatchIsa::kAvx2 && batch_isa_supported(isa)) {
    observed_avx2(sc, g, count, observe, status.data());
    return status;
  }
#endif
  for (int i = 0; i < count; ++i)
    status[static_cast<std::size_t>(i)] =
        rollout_observed(*sc[i], g[i], [&](const Sample<double>& s) { observe(i, s); });
  return status;
}

}  // namespace ddtune
