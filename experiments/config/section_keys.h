// The keys of the configuration's study sections, `tuning`, `sensitivity` and
// `pareto`: one table a section, the only list of their keys. The parsers
// (tuning_config.cc, study_sections.cc) read defaults, ranges and choices from
// it and word their range errors with it; config_schema.cc renders it as the
// sections' JSON Schema in docs/config.schema.json. The robot-side sections
// have their tables in the core (core/base/fields.h); these sections are
// nested (arrays of scenarios, maps of metrics), so their table is a tree.
//
// A default that depends on other keys (tuning.budget on the method) is none
// here; the key's description says what it is.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace ddtune {

class StrictObject;

struct SectionKey {
  enum class Kind {
    kNumber,
    kInteger,
    kBoolean,
    kString,
    kChoice,   ///< one of `choices`
    kNumbers,  ///< an array of numbers, min_items..max_items long
    kObject,   ///< the keys in `keys`, no other
    kArray,    ///< an array of `keys[0]`
    kMap,      ///< an object whose keys are `choices` and whose values are `keys[0]`, or one of `alternatives`
    kRef,      ///< a section of the robot-side schema, at `ref` ("#/properties/target")
  };
  std::string name;  ///< the key; empty for an array's or map's element
  Kind kind = Kind::kNumber;
  std::string doc;
  bool required = false;
  /// kNumber: the range; kInteger: inclusive bounds (both present).
  std::optional<double> lo, hi;
  bool lo_open = false, hi_open = false;
  nlohmann::ordered_json fallback;  ///< the default; null: none (required, or given by other keys)
  std::vector<std::string> choices;
  std::vector<SectionKey> keys;
  std::vector<SectionKey> alternatives;  ///< kMap: the value is one of these (kNumber or kObject)
  std::size_t min_items = 0, max_items = 0;  ///< kArray, kNumbers, kMap; 0: no bound
  bool unique = false;                       ///< kArray: no item twice
  std::optional<double> multiple_of;         ///< kInteger: a multiple of this
  std::string ref;
  std::vector<std::string> ref_required;  ///< kRef: keys the referenced section must have here

  /// The key named `key` of an object; throws std::logic_error when there is none.
  const SectionKey& at(const std::string& key) const;
  /// A number's range as the parsers' messages write it: "> 0", ">= 0", "in [0, 1)".
  std::string range_text() const;
  bool in_range(double x) const;
};

/// The `tuning` section (docs/TUNING.md): read by tune, staircase, compare, pareto.
const SectionKey& tuning_keys();
/// The `sensitivity` section (docs/SENSITIVITY.md).
const SectionKey& sensitivity_keys();
/// The `pareto` section (docs/PARETO.md).
const SectionKey& pareto_keys();

/// A number key of `o` as `k` says: its default when absent (required when it
/// has none), "must be <range>" at its pointer when out of range.
double read_number(const StrictObject& o, const SectionKey& k);
/// An integer key: its default (or `fallback` when the table has none) when absent.
long read_integer(const StrictObject& o, const SectionKey& k, std::optional<long> fallback = std::nullopt);
/// A choice key: the index in k.choices (the default's when absent).
int read_choice(const StrictObject& o, const SectionKey& k);
bool read_boolean(const StrictObject& o, const SectionKey& k);

/// The key as a JSON Schema (draft 2020-12), with its description.
nlohmann::ordered_json key_schema(const SectionKey& k);

}  // namespace ddtune
