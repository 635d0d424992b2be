#include "cost/requirements.h"

#include <algorithm>
#include <cmath>

namespace ddtune {

namespace {

constexpr const char* kDiverged = "diverged";

bool is_time_metric(MetricId id) { return id == MetricId::kArrivalTime || id == MetricId::kSettlingTime; }

std::optional<double> plain_value(const MetricsT<double>& m, MetricId id) {
  switch (id) {
    case MetricId::kArrivalTime: return m.arrival_time;
    case MetricId::kSettlingTime: return m.settling_time;
    default: return metric_value(m, id, 0.0);
  }
}

}  // namespace

bool is_requirement_metric(const std::string& name) {
  return name == kDiverged || metric_from_name(name) != MetricId::kInvalid;
}

std::vector<RequirementResult> check_requirements(const TuningProblem& p, const std::vector<Requirement>& reqs,
                                                  const Evaluation<double>& e) {
  std::vector<RequirementResult> out;
  for (const Requirement& r : reqs) {
    const MetricId id = metric_from_name(r.metric);
    for (std::size_t s = 0; s < p.scenarios.size(); ++s) {
      if (r.scenario >= 0 && static_cast<std::size_t>(r.scenario) != s) continue;
      RequirementResult res{r.metric, p.scenarios[s].name, r.limit, std::nullopt, std::nullopt, false};
      const bool diverged = e.status[s].diverged;
      if (r.metric == kDiverged) {
        res.value = diverged ? 1.0 : 0.0;
      } else if (!diverged) {
        res.value = plain_value(e.metrics[s], id);
        if (!res.value && !is_time_metric(id)) continue;  // does not apply here
      }
      if (res.value) {
        res.margin = r.limit != 0 ? (r.limit - *res.value) / r.limit : r.limit - *res.value;
        res.pass = *res.value <= r.limit;
      }
      out.push_back(res);
    }
  }
  return out;
}

bool all_pass(const std::vector<RequirementResult>& results) {
  return std::all_of(results.begin(), results.end(), [](const RequirementResult& r) { return r.pass; });
}

std::vector<Constraint> requirement_constraints(const std::vector<Requirement>& reqs, double margin) {
  std::vector<Constraint> out;
  for (const Requirement& r : reqs) {
    if (r.metric == kDiverged) continue;
    // Travelling at full speed saturates the limiter by design; a third of the
    // margin leaves a far target room to travel.
    const double m = r.metric == "saturation_fraction" ? margin / 3 : margin;
    out.push_back({metric_from_name(r.metric), r.limit * (1.0 - m), r.scenario});
  }
  return out;
}

double settle_limit(const Scenario& s, const RobotLimits& lim) {
  const auto* t = std::get_if<StationaryTarget>(&s.target);
  if (!t) return NAN;
  const double D = std::hypot(t->position[0] - s.sim.initial_state.x, t->position[1] - s.sim.initial_state.y);
  return 2.0 * D / lim.v_no_load + 2.0;
}

double peak_target_speed(const Scenario& s) {
  double peak = 0;
  const long n = static_cast<long>(std::ceil(s.sim.duration / 0.01));
  for (long k = 0; k <= n; ++k) {
    const TargetSample ts = evaluate(s.target, std::min(s.sim.duration, 0.01 * static_cast<double>(k)));
    peak = std::max(peak, std::hypot(ts.vx, ts.vy));
  }
  return peak;
}

std::vector<Requirement> default_requirements(const TuningProblem& p, const RobotLimits& lim) {
  std::vector<Requirement> out;
  for (std::size_t i = 0; i < p.scenarios.size(); ++i) {
    const Scenario& s = p.scenarios[i].scenario;
    const int k = static_cast<int>(i);
    if (std::holds_alternative<StationaryTarget>(s.target)) {
      const double settle = settle_limit(s, lim);
      out.push_back({"settling_time", settle, k});
      out.push_back({"overshoot", 0.05, k});
      out.push_back({"saturation_fraction", saturation_limit(s, lim), k});
    } else {
      out.push_back({"saturation_fraction", 0.5, k});
      out.push_back({"rms_error", 0.1 * peak_target_speed(s), k});
    }
    if (s.deployment) {
      out.push_back({"chatter", kChatterLimit, k});
      out.push_back({"voltage_variation", kVoltageVariationLimit, k});
      if (s.deployment->current_limit > 0) out.push_back({"peak_current", kCurrentLimitSlack * s.deployment->current_limit, k});
    }
    out.push_back({kDiverged, 0.0, k});
  }
  return out;
}

double saturation_limit(const Scenario& s, const RobotLimits& lim) {
  const double settle = settle_limit(s, lim);
  const auto* t = std::get_if<StationaryTarget>(&s.target);
  const double D = std::hypot(t->position[0] - s.sim.initial_state.x, t->position[1] - s.sim.initial_state.y);
  const double travel = std::min(time_to_cover(lim, D), settle);
  return std::min(1.0, (travel + 0.5 * (settle - travel)) / s.sim.duration);
}

}  // namespace ddtune
