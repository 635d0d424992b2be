// The target types of a configuration's `target` section and their parameter
// tables (core/base/fields.h): one table per parameter struct, from which the
// parser (experiments/config/config.cc), validation, docs/CONFIG.md's target table
// and the target part of docs/config.schema.json are derived. Adding a target
// type is a struct, its table (core/target.cc), a make_target overload and a
// row in for_each_target_type.
#pragma once

#include <string>
#include <vector>

#include "core/base/fields.h"
#include "core/target.h"

namespace ddtune {

/// The parameters of a polyline target (PolylineTarget keeps derived data).
struct PolylineSpec {
  std::vector<Vec2> waypoints;
  double speed = 0;  ///< [m/s]
};

template <> const FieldTable<StationaryTarget>& field_table<StationaryTarget>();
template <> const FieldTable<LineTarget>& field_table<LineTarget>();
template <> const FieldTable<CircleTarget>& field_table<CircleTarget>();
template <> const FieldTable<SineTarget>& field_table<SineTarget>();
template <> const FieldTable<PolylineSpec>& field_table<PolylineSpec>();
template <> const FieldTable<ZigzagSpec>& field_table<ZigzagSpec>();

inline Target make_target(const StationaryTarget& s) { return s; }
inline Target make_target(const LineTarget& s) { return s; }
inline Target make_target(const CircleTarget& s) { return s; }
inline Target make_target(const SineTarget& s) { return s; }
inline Target make_target(const PolylineSpec& s) { return PolylineTarget(s.waypoints, s.speed); }
inline Target make_target(const ZigzagSpec& s) { return PolylineTarget(zigzag_waypoints(s), s.speed); }

/// One target type: its `type` name and its parameter struct S.
template <typename S>
struct TargetType {
  using Spec = S;
  const char* name;
  const char* doc;
};

/// Calls f(TargetType<S>{...}) for every target type, in the order of the docs.
template <typename F>
void for_each_target_type(F&& f) {
  f(TargetType<StationaryTarget>{"stationary", "a fixed point"});
  f(TargetType<LineTarget>{"line", "a point moving along a straight line at constant speed"});
  f(TargetType<CircleTarget>{"circle", "a point moving around a circle at a constant rate"});
  f(TargetType<SineTarget>{"sine", "x at constant speed, y a sine of time"});
  f(TargetType<PolylineSpec>{"polyline", "constant speed along given waypoints"});
  f(TargetType<ZigzagSpec>{"zigzag", "a seeded random path of line sections (the paper's stochastic path)"});
}

/// The `type` names, in the order of for_each_target_type.
inline std::vector<std::string> target_type_names() {
  std::vector<std::string> out;
  for_each_target_type([&out](const auto& t) { out.emplace_back(t.name); });
  return out;
}

}  // namespace ddtune
