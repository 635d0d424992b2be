// One table per parameter struct: each field's name, member, unit, range,
// whether it is required, its default and a one-line description.
//
// The table is the one place a parameter is described. From it come
// validation (validate() in core/params.h), the configuration parser
// (experiments/config.cc), the parameters a robustness study may scale
// (tuner/sensitivity.h), docs/CONFIG.md's field tables and
// docs/config.schema.json (experiments/config_schema.h). A default is the
// value of the member in a default-constructed struct, so it is written once,
// in the struct.
//
// A table is a list of groups; a group is the fields of one struct that share
// a place in the configuration, named by a field path such as
// {"simulation", "initial_state"}. The core knows field paths, not the file
// format: the I/O layer renders a path (as a JSON pointer, "/robot/m_body").
#pragma once

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "core/enum_names.h"

namespace ddtune {

enum class FieldKind { kNumber, kInteger, kBoolean, kChoice };

/// The range of a number field.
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

  bool stored() const { return get != nullptr; }
  /// The default of an optional stored field: the member of S{}.
  double default_value() const { return get ? get(S{}) : 1.0; }
};

template <typename S>
struct FieldGroup {
  std::vector<std::string> path;  ///< where the fields stand, e.g. {"robot"}
  std::vector<Field<S>> fields;
};

template <typename S>
using FieldTable = std::vector<FieldGroup<S>>;

/// The table of S; specialised (defined in core/params.cc) for RobotParams,
/// MotorParams, Gains, ControllerOptions, InitialState and SimOptions.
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

/// The first stored field of `s` out of its range, in table order.
template <typename S>
std::optional<FieldError> validate_fields(const S& s) {
  for (const FieldGroup<S>& g : field_table<S>())
    for (const Field<S>& f : g.fields) {
      if (!f.stored()) continue;
      if (auto what = field_value_error(f, f.get(s))) {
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
Field<ClassOf<M>> integer(const char* name, long lo, long hi, const char* doc) {
  Field<ClassOf<M>> f = stored<M>(name, FieldKind::kInteger, doc);
  f.lo = lo;
  f.hi = hi;
  return f;
}

template <auto M>
Field<ClassOf<M>> boolean(const char* name, const char* doc) {
  return stored<M>(name, FieldKind::kBoolean, doc);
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
