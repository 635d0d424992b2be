#include "tuner/eval/target_json.h"

#include <cmath>
#include <type_traits>
#include <variant>
#include <vector>

#include "core/target_fields.h"

namespace ddtune {

namespace {

template <typename S, typename V>
struct IsAlternative;
template <typename S, typename... Ts>
struct IsAlternative<S, std::variant<Ts...>> : std::bool_constant<(std::is_same_v<S, Ts> || ...)> {};

/// The stored fields of `s` into `j` under their table's names, as the
/// configuration parser (experiments/config/config.cc read_fields) reads them back.
template <typename S>
void write_fields(const S& s, nlohmann::json& j) {
  for (const FieldGroup<S>& g : field_table<S>())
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
          nlohmann::json points = nlohmann::json::array();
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

}  // namespace

nlohmann::json target_to_json(const Target& target) {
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

}  // namespace ddtune
