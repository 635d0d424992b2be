// Template definitions for cost/problem.h (residuals). problem.h includes this
// file at its end; included first, this file includes problem.h, so either
// order compiles alone.
#pragma once

#include <algorithm>
#include <cmath>

#include "cost/problem.h"

namespace ddtune {

namespace detail {
inline long residual_stride(const TuningProblem& p, const Scenario& sc) {
  return std::max(1L, std::lround(p.residual_period / sc.sim.dt));
}
inline long residual_samples(const TuningProblem& p, const Scenario& sc) {
  const long n = sc.sim.steps(), stride = residual_stride(p, sc);
  const long first = static_cast<long>(std::ceil(sc.sim.metrics_from / sc.sim.dt - 1e-9));
  const long k0 = (first + stride - 1) / stride;  // first sample index k0 * stride >= first
  return std::max(0L, n / stride - k0 + 1);       // k = k0*stride .. floor(n/stride)*stride
}
inline std::size_t penalty_terms(const CostScenario& cs) {
  std::size_t c = 0;
  for (const CostTerm& t : cs.terms) c += t.metric != MetricId::kRmsError;
  return c;
}
}  // namespace detail

template <typename T>
void residuals(const TuningProblem& p, const GainsT<T>& g, std::vector<T>& out, double* cost) {
  out.assign(residual_count(p), T(0.0));
  const long n = static_cast<long>(p.scenarios.size());
  // Scenario s writes out[start[s] ...] and its cost term, so they can run on
  // threads; the cost is summed in scenario order afterwards.
  std::vector<std::size_t> start(p.scenarios.size());
  for (std::size_t s = 0, pos = 0; s < p.scenarios.size(); ++s) {
    start[s] = pos;
    const CostScenario& cs = p.scenarios[s];
    pos += 2 * static_cast<std::size_t>(detail::residual_samples(p, cs.scenario)) + detail::penalty_terms(cs);
  }
  std::vector<double> scenario_cost(p.scenarios.size(), 0.0);
#pragma omp parallel for schedule(dynamic, 1) if (n > 1 && !omp_in_parallel())
  for (long si = 0; si < n; ++si) {
    const auto s = static_cast<std::size_t>(si);
    const CostScenario& cs = p.scenarios[s];
    const Scenario& sc = cs.scenario;
    const long stride = detail::residual_stride(p, sc);
    const long count = detail::residual_samples(p, sc);
    const long first = static_cast<long>(std::ceil(sc.sim.metrics_from / sc.sim.dt - 1e-9));
    const double span = sc.sim.duration - sc.sim.metrics_from;
    double w_rms = 0;
    for (const CostTerm& t : cs.terms)
      if (t.metric == MetricId::kRmsError) w_rms += t.weight / (t.scale * t.scale);
    // With no rms_error term, the tracking residuals still carry weight 1: they
    // are what least squares fits.
    if (w_rms == 0) w_rms = 1;
    const double w = std::sqrt(cs.weight * w_rms * stride * sc.sim.dt / span);
    const std::size_t base = start[s];
    long written = 0;
    T last_x(0.0), last_y(0.0);
    MetricsAccumulator<T> acc(sc);
    const RolloutStatus st = rollout(sc, g, [&](const Sample<T>& smp) {
      acc(smp);
      if (smp.k >= first && smp.k % stride == 0 && written < count) {
        last_x = w * smp.u.err.e_x;
        last_y = w * smp.u.err.e_y;
        out[base + 2 * static_cast<std::size_t>(written)] = last_x;
        out[base + 2 * static_cast<std::size_t>(written) + 1] = last_y;
        ++written;
      }
    });
    for (; written < count; ++written) {
      out[base + 2 * static_cast<std::size_t>(written)] = last_x;
      out[base + 2 * static_cast<std::size_t>(written) + 1] = last_y;
    }
    std::size_t pos = base + 2 * static_cast<std::size_t>(count);
    const MetricsT<T> m = acc.finish(st.diverged);
    if (cost) scenario_cost[s] = cs.weight * value_of(detail::scenario_cost(cs, m, st, p.divergence_penalty));
    for (const CostTerm& t : cs.terms) {
      if (t.metric == MetricId::kRmsError) continue;
      if (st.diverged) {
        out[pos++] = T(std::sqrt(cs.weight * p.divergence_penalty));
        continue;
      }
      const auto v = metric_value(m, t.metric, sc.sim.duration, sc.sim.arrival_radius);
      out[pos++] = v ? safe_sqrt(T(cs.weight * t.weight / t.scale) * *v) : T(0.0);
    }
  }
  if (cost) {
    *cost = 0;
    for (double c : scenario_cost) *cost += c;
  }
}

}  // namespace ddtune
