#include "tuner/eval/result_json.h"

#include <cmath>
#include <type_traits>
#include <variant>
#include <vector>

#include "core/target_fields.h"
#include "cost/metric_table.h"

namespace ddtune {

namespace {

template <typename S, typename V>
struct IsAlternative;
template <typename S, typename... Ts>
struct IsAlternative<S, std::variant<Ts...>> : std::bool_constant<(std::is_same_v<S, Ts> || ...)> {};

}  // namespace

nlohmann::json to_json(const Target& target) {
  // By the target tables (core/target_fields.h): a type's parameter struct is
  // the variant's alternative, or for a polyline its spec; a zigzag is the
  // polyline it made, so ZigzagSpec never matches.
  nlohmann::json j;
  for_each_target_type([&](const auto& t) {
    using S = typename std::decay_t<decltype(t)>::Spec;
    if constexpr (std::is_same_v<S, PolylineSpec>) {
      if (const auto* p = std::get_if<PolylineTarget>(&target)) {
        j["type"] = t.name;
        write_fields(PolylineSpec{p->waypoints(), p->speed()}, j);
      }
    } else if constexpr (IsAlternative<S, Target>::value) {
      if (const S* spec = std::get_if<S>(&target)) {
        j["type"] = t.name;
        write_fields(*spec, j);
      }
    }
  });
  return j;
}

using nlohmann::ordered_json;

ordered_json to_json(const Gains& g) {
  ordered_json j;
  for (int i = 0; i < Gains::kSize; ++i) j[Gains::kNames[static_cast<std::size_t>(i)]] = g[i];
  return j;
}

nlohmann::json to_json(const Metrics& m) {
  using nlohmann::json;
  // A number that is not finite (a metric of a diverged run, a sum that
  // overflowed) is written as null, like a metric that does not apply.
  json j;
  for_each_metric([&](const auto& row) {
    const std::optional<double> v = metric_as<double>(row.get(m));
    j[row.name] = v && std::isfinite(*v) ? json(*v) : json(nullptr);
  });
  j["diverged"] = m.diverged;
  return j;
}

ordered_json to_json(const RequirementResult& x) {
  return {{"metric", x.metric},
          {"scenario", x.scenario},
          {"limit", x.limit},
          {"value", x.value ? ordered_json(*x.value) : ordered_json(nullptr)},
          {"margin", x.margin ? ordered_json(*x.margin) : ordered_json(nullptr)},
          {"pass", x.pass}};
}

ordered_json to_json(const std::vector<RequirementResult>& r) {
  ordered_json a = ordered_json::array();
  for (const RequirementResult& x : r) a.push_back(to_json(x));
  return a;
}

ordered_json to_json(const TuningProblem& p) {
  ordered_json j;
  ordered_json sc = ordered_json::array();
  for (const CostScenario& cs : p.scenarios) {
    ordered_json terms = ordered_json::object();
    for (const CostTerm& t : cs.terms) terms[metric_name(t.metric)] = {{"weight", t.weight}, {"scale", t.scale}};
    sc.push_back({{"name", cs.name}, {"weight", cs.weight}, {"duration", cs.scenario.sim.duration},
                  {"dt", cs.scenario.sim.dt}, {"terms", terms},
                  {"stationary_target", std::holds_alternative<StationaryTarget>(cs.scenario.target)},
                  {"arrival_radius", cs.scenario.sim.arrival_radius},
                  {"V_max", cs.scenario.motor.V_max}});
  }
  j["scenarios"] = sc;
  ordered_json cons = ordered_json::array();
  for (const Constraint& c : p.constraints)
    cons.push_back({{"metric", metric_name(c.metric)}, {"max", c.max},
                    {"scenario", c.scenario >= 0 ? ordered_json(p.scenarios[static_cast<std::size_t>(c.scenario)].name)
                                                 : ordered_json("all")}});
  j["constraints"] = cons;
  j["divergence_penalty"] = p.divergence_penalty;
  return j;
}

ordered_json to_json(const Evaluation<double>& e, const TuningProblem& p) {
  ordered_json j = ordered_json::object();
  for (std::size_t s = 0; s < p.scenarios.size(); ++s) {
    ordered_json m = ordered_json::parse(to_json(e.metrics[s]).dump());
    j[p.scenarios[s].name] = {{"cost", e.scenario_cost[s]}, {"weight", p.scenarios[s].weight}, {"metrics", m}};
  }
  return j;
}

}  // namespace ddtune
