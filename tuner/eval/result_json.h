// JSON of the core's and cost's types. core/ and cost/ do not know the file
// format (core/base/fields.h), so each type's one rendering lives here, in
// the first layer that does: a `to_json` overload per type, as the outputs
// (tuning.json, comparison.json, metrics.json, staircase.json, the journal's
// problem fingerprint) write it. The tuner's own result types have theirs
// beside them (tuner/search/tuner.h, tuner/analysis/margins.h).
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/base/fields.h"
#include "core/metrics.h"
#include "core/params.h"
#include "core/target.h"
#include "cost/problem.h"
#include "cost/requirements.h"

namespace ddtune {

/// A target as configuration JSON (docs/MODEL.md section 7): its type and its
/// stored fields by core/target_fields.h's tables; a zigzag as the polyline it made.
nlohmann::json to_json(const Target& target);

/// The six gains under their names, in K1..KI_tau order.
nlohmann::ordered_json to_json(const Gains& g);

/// metrics.json's keys (docs/MODEL.md section 9): null where a metric does not
/// apply or is not finite; "diverged".
nlohmann::json to_json(const Metrics& m);

/// {metric, scenario, limit, value, margin, pass} (docs/INTERFACE.md); null value or margin: never reached.
nlohmann::ordered_json to_json(const RequirementResult& r);
nlohmann::ordered_json to_json(const std::vector<RequirementResult>& r);

/// The problem for the record: scenarios (name, weight, duration, dt, terms), constraints, divergence penalty.
nlohmann::ordered_json to_json(const TuningProblem& p);

/// An evaluation by scenario name: {cost, weight, metrics}.
nlohmann::ordered_json to_json(const Evaluation<double>& e, const TuningProblem& p);

/// The stored fields of S's table standing at `path` (all of them when empty)
/// into `j` under their names, in table order, as the configuration parser
/// (experiments/config/config.cc read_fields) reads them back.
template <typename S, typename Json>
void write_fields(const S& s, Json& j, const std::vector<std::string>& path = {}) {
  for (const FieldGroup<S>& g : field_table<S>()) {
    if (!path.empty() && g.path != path) continue;
    for (const Field<S>& f : g.fields) {
      if (!f.stored()) continue;
      switch (f.kind) {
        case FieldKind::kPoint:
        case FieldKind::kInterval: {
          const std::vector<double> v = f.get_list(s);
          j[f.name] = {v[0], v[1]};
          break;
        }
        case FieldKind::kPoints: {
          const std::vector<double> v = f.get_list(s);
          Json points = Json::array();
          for (std::size_t i = 0; i + 1 < v.size(); i += 2) points.push_back({v[i], v[i + 1]});
          j[f.name] = points;
          break;
        }
        case FieldKind::kSeed: j[f.name] = f.get_seed(s); break;
        case FieldKind::kInteger: j[f.name] = std::lround(f.get(s)); break;
        case FieldKind::kBoolean: j[f.name] = f.get(s) != 0; break;
        case FieldKind::kChoice: j[f.name] = f.choices()[static_cast<std::size_t>(f.get(s)) - 1]; break;
        case FieldKind::kNumber: j[f.name] = f.get(s); break;
      }
    }
  }
}

}  // namespace ddtune
