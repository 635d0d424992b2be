// One table per parameter struct: each field's name, member, unit, range,
// whether it is required, its default and a one-line description.
//
// The table is the one place a parameter is described. From it come
// validation (validate() in core/params.h), the configuration parser
// (experiments/config/config.cc), the parameters a robustness study may scale
// (tuner/analysis/sensitivity.h), docs/CONFIG.md's field tables and
// docs/config.schema.json (experiments/config/config_schema.h). A default is the
// value of the member in a default-constructed struct, so it is written once,
// in the struct.
//
// A table is a list of groups; a group is the fields of one struct that share
// a place in the configuration, named by a field path such as
// {"simulation", "initial_state"}. The core knows field paths, not the file
// format: the I/O layer renders a path (as a JSON pointer, "/robot/m_body").
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "core/base/enum_names.h"

namespace ddtune {

/// What a field holds. The scalar kinds are read and written as a double; a
/// point, an interval and a list of points as a flat list of numbers
/// (x0, y0, x1, y1, ...); a seed as an unsigned 64-bit integer.
enum class FieldKind {
  kNumber,
  kInteger,
  kBoolean,
  kChoice,
  kPoint,     ///< [x, y], both finite
  kInterval,  ///< [min, max], min in `range`, min <= max <= `upper`
  kPoints,    ///< a non-empty list of [x, y] points
  kSeed,      ///< an integer in [0, 2^64 - 1]
};

/// The range of a number field (of an interval: of its min).
enum class Range { kFinite, kPositive, kNonNegative };

template <typename S>
struct Field {
  const char* name;  ///< the configuration key
  FieldKind kind = FieldKind::kNumber;
  const char* unit = "";  ///< SI unit, "-" for a ratio, "" for none
  Range range = Range::kFinite;
  bool required = false;
  const char* doc = "";
  /// Read and write the member as a double (an enum as its value, a bool as
  /// 0 or 1); null for an informational key that is checked but not stored.
  double (*get)(const S&) = nullptr;
  void (*set)(S&, double) = nullptr;
  std::vector<std::string> (*choices)() = nullptr;  ///< kChoice: names of values 1, 2, ...
  long lo = 0, hi = 0;                              ///< kInteger: inclusive range
  bool uncertain = false;  ///< a robot or motor parameter that robustness studies may scale
  /// kPoint, kInterval, kPoints: the member as a flat list of numbers.
  std::vector<double> (*get_list)(const S&) = nullptr;
  void (*set_list)(S&, const std::vector<double>&) = nullptr;
  /// kSeed: the member.
  std::uint64_t (*get_seed)(const S&) = nullptr;
  void (*set_seed)(S&, std::uint64_t) = nullptr;
  double upper = std::numeric_limits<double>::infinity();  ///< kInterval: the largest max
  const char* upper_name = "";                             ///< how `upper` is written ("pi")

  bool stored() const { return get != nullptr || get_list != nullptr || get_seed != nullptr; }
  bool is_list() const { return kind == FieldKind::kPoint || kind == FieldKind::kInterval || kind == FieldKind::kPoints; }
  /// The default of an optional stored field: the member of S{}.
  double default_value() const { return get ? get(S{}) : 1.0; }
  std::vector<double> default_list() const { return get_list ? get_list(S{}) : std::vector<double>{}; }
};

template <typename S>
struct FieldGroup {
  std::vector<std::string> path;  ///< where the fields stand, e.g. {"robot"}
  std::vector<Field<S>> fields;
};

template <typename S>
using FieldTable = std::vector<FieldGroup<S>>;

/// The table of S; specialised for RobotParams, MotorParams, Gains,
/// ControllerOptions, InitialState and SimOptions (core/params.cc) and for the
/// target types' parameter structs (core/target_fields.h, core/target.cc).
template <typename S>
const FieldTable<S>& field_table();

/// A field that failed validation: its field path and what is wrong.
struct FieldError {
  std::vector<std::string> path;  ///< e.g. {"robot", "m_body"}
  std::string what;
  /// "robot.m_body", for messages outside the configuration's I/O.
  std::string dotted() const {
    std::string s;
    for (const auto& p : path) s += (s.empty() ? "" : ".") + p;
    return s;
  }
};

/// Why `x` is not a valid value of `f`, or nullopt.
template <typename S>
std::optional<std::string> field_value_error(const Field<S>& f, double x) {
  switch (f.kind) {
    case FieldKind::kNumber:
      if (!std::isfinite(x)) return "must be a finite number";
      if (f.range == Range::kPositive && !(x > 0)) return "must be > 0";
      if (f.range == Range::kNonNegative && !(x >= 0)) return "must be >= 0";
      return std::nullopt;
    case FieldKind::kInteger:
      if (!(x >= static_cast<double>(f.lo) && x <= static_cast<double>(f.hi)))
        return "must be in [" + std::to_string(f.lo) + ", " + std::to_string(f.hi) + "]";
      return std::nullopt;
    case FieldKind::kChoice:
      if (!(x >= 1 && x <= static_cast<double>(f.choices().size()))) return "must be a valid choice";
      return std::nullopt;
    default: return std::nullopt;
  }
}

/// What an interval field requires, e.g. "[min, max] with 0 < min <= max <= pi".
template <typename S>
std::string interval_rule(const Field<S>& f) {
  std::string r = "[min, max] with ";
  if (f.range == Range::kPositive) r += "0 < ";
  if (f.range == Range::kNonNegative) r += "0 <= ";
  r += "min <= max";
  if (std::isfinite(f.upper)) r += std::string(" <= ") + f.upper_name;
  return r;
}

/// Why `v` (flat, x0, y0, x1, ...) is not a valid value of the list field `f`, or nullopt.
template <typename S>
std::optional<std::string> field_list_error(const Field<S>& f, const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return "must be finite";
  switch (f.kind) {
    case FieldKind::kPoint:
      if (v.size() != 2) return "must be an array of 2 numbers";
      return std::nullopt;
    case FieldKind::kInterval: {
      if (v.size() != 2) return "must be an array of 2 numbers";
      const bool lo_ok = f.range == Range::kPositive ? v[0] > 0 : f.range == Range::kNonNegative ? v[0] >= 0 : true;
      if (!lo_ok || !(v[0] <= v[1]) || !(v[1] <= f.upper)) return "must be " + interval_rule(f);
      return std::nullopt;
    }
    case FieldKind::kPoints:
      if (v.empty() || v.size() % 2 != 0) return "must be a non-empty array of [x, y] points";
      return std::nullopt;
    default: return std::nullopt;
  }
}

/// Why the stored field `f` of `s` is not valid, or nullopt.
template <typename S>
std::optional<std::string> field_error(const Field<S>& f, const S& s) {
  if (f.is_list()) return field_list_error(f, f.get_list(s));
  if (f.kind == FieldKind::kSeed) return std::nullopt;  // every uint64 is a seed
  return field_value_error(f, f.get(s));
}

/// The first stored field of `s` out of its range, in table order.
template <typename S>
std::optional<FieldError> validate_fields(const S& s) {
  for (const FieldGroup<S>& g : field_table<S>())
    for (const Field<S>& f : g.fields) {
      if (!f.stored()) continue;
      if (auto what = field_error(f, s)) {
        std::vector<std::string> path = g.path;
        path.emplace_back(f.name);
        return FieldError{std::move(path), *what};
      }
    }
  return std::nullopt;
}

/// The field of S named `name` in any group, or null.
template <typename S>
const Field<S>* find_field(const std::string& name) {
  for (const FieldGroup<S>& g : field_table<S>())
    for (const Field<S>& f : g.fields)
      if (name == f.name) return &f;
  return nullptr;
}

// ------------------------------------------------------------ building tables

namespace fields {

template <typename M>
struct MemberOf;
template <typename C, typename V>
struct MemberOf<V C::*> {
  using Class = C;
  using Value = V;
};
template <auto M>
using ClassOf = typename MemberOf<decltype(M)>::Class;
template <auto M>
using ValueOf = typename MemberOf<decltype(M)>::Value;

template <auto M>
double get(const ClassOf<M>& s) {
  if constexpr (std::is_enum_v<ValueOf<M>>) return static_cast<double>(static_cast<int>(s.*M));
  else return static_cast<double>(s.*M);
}

template <auto M>
void set(ClassOf<M>& s, double x) {
  using V = ValueOf<M>;
  if constexpr (std::is_enum_v<V>) s.*M = static_cast<V>(static_cast<int>(x));
  else if constexpr (std::is_same_v<V, bool>) s.*M = x != 0;
  else s.*M = static_cast<V>(x);
}

enum Presence { kOptional, kRequired };

/// A field stored in member M.
template <auto M>
Field<ClassOf<M>> stored(const char* name, FieldKind kind, const char* doc) {
  Field<ClassOf<M>> f{name, kind};
  f.doc = doc;
  f.get = &get<M>;
  f.set = &set<M>;
  return f;
}

template <auto M>
Field<ClassOf<M>> number(const char* name, const char* unit, Range range, Presence p, const char* doc,
                         bool uncertain = false) {
  Field<ClassOf<M>> f = stored<M>(name, FieldKind::kNumber, doc);
  f.unit = unit;
  f.range = range;
  f.required = p == kRequired;
  f.uncertain = uncertain;
  return f;
}

template <auto M>
Field<ClassOf<M>> integer(const char* name, long lo, long hi, const char* doc, Presence p = kOptional) {
  Field<ClassOf<M>> f = stored<M>(name, FieldKind::kInteger, doc);
  f.lo = lo;
  f.hi = hi;
  f.required = p == kRequired;
  return f;
}

template <auto M>
Field<ClassOf<M>> boolean(const char* name, const char* doc) {
  return stored<M>(name, FieldKind::kBoolean, doc);
}

/// A [x, y] member (Vec2, std::array<double, 2>).
template <auto M>
Field<ClassOf<M>> point(const char* name, const char* unit, Presence p, const char* doc) {
  Field<ClassOf<M>> f{name, FieldKind::kPoint, unit};
  f.required = p == kRequired;
  f.doc = doc;
  f.get_list = [](const ClassOf<M>& s) { return std::vector<double>{(s.*M)[0], (s.*M)[1]}; };
  f.set_list = [](ClassOf<M>& s, const std::vector<double>& v) { s.*M = {v.at(0), v.at(1)}; };
  return f;
}

/// A [min, max] member: min in `range`, min <= max <= `upper` (written `upper_name` in docs).
template <auto M>
Field<ClassOf<M>> interval(const char* name, const char* unit, Range range, Presence p, const char* doc,
                           double upper = std::numeric_limits<double>::infinity(), const char* upper_name = "") {
  Field<ClassOf<M>> f = point<M>(name, unit, p, doc);
  f.kind = FieldKind::kInterval;
  f.range = range;
  f.upper = upper;
  f.upper_name = upper_name;
  return f;
}

/// A std::vector of [x, y] points.
template <auto M>
Field<ClassOf<M>> points(const char* name, const char* unit, Presence p, const char* doc) {
  Field<ClassOf<M>> f{name, FieldKind::kPoints, unit};
  f.required = p == kRequired;
  f.doc = doc;
  f.get_list = [](const ClassOf<M>& s) {
    std::vector<double> v;
    for (const auto& q : s.*M) v.insert(v.end(), {q[0], q[1]});
    return v;
  };
  f.set_list = [](ClassOf<M>& s, const std::vector<double>& v) {
    (s.*M).clear();
    for (std::size_t i = 0; i + 1 < v.size(); i += 2) (s.*M).push_back({v[i], v[i + 1]});
  };
  return f;
}

/// A std::uint64_t seed.
template <auto M>
Field<ClassOf<M>> seed(const char* name, Presence p, const char* doc) {
  Field<ClassOf<M>> f{name, FieldKind::kSeed, "-"};
  f.required = p == kRequired;
  f.doc = doc;
  f.get_seed = [](const ClassOf<M>& s) { return static_cast<std::uint64_t>(s.*M); };
  f.set_seed = [](ClassOf<M>& s, std::uint64_t x) { s.*M = x; };
  return f;
}

/// An enum member: its names come from EnumNames, value k + 1 is name k.
template <auto M>
Field<ClassOf<M>> choice(const char* name, const char* doc) {
  Field<ClassOf<M>> f = stored<M>(name, FieldKind::kChoice, doc);
  f.choices = &enum_names<ValueOf<M>>;
  return f;
}

/// A key that is read and range-checked but stored nowhere (data-sheet values).
template <typename S>
Field<S> informational(const char* name, const char* unit, const char* doc) {
  Field<S> f{name};
  f.unit = unit;
  f.range = Range::kPositive;
  f.doc = doc;
  return f;
}

}  // namespace fields
}  // namespace ddtune
