// A small JSON Schema validator for tests: enough of draft 2020-12 for the
// schemas in docs/ (config, metrics, tuning, comparison, staircase,
// sensitivity, bench). An unsupported keyword is itself an error, so nothing
// is skipped silently.
#pragma once

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace ddtune::test {

using nlohmann::json;

/// Validates `v` against `schema` (a subset of draft 2020-12: $ref to local
/// pointers, type (string or array), enum, const, required, properties,
/// patternProperties, additionalProperties (false or a schema), propertyNames,
/// minProperties, exclusiveMaximum, uniqueItems, multipleOf, items,
/// minItems, maxItems, minimum, maximum, exclusiveMinimum, oneOf; annotations
/// are ignored). An
/// unsupported keyword is itself an error, so nothing is skipped silently.
/// Appends one message per violation, prefixed with the JSON pointer.
class SchemaValidator {
 public:
  /// `listed_keys_only`: an object schema with `properties` and neither
  /// `additionalProperties` nor `patternProperties` takes no other key (as if
  /// additionalProperties were false), so an output key missing from a
  /// hand-maintained schema is an error.
  explicit SchemaValidator(json root, bool listed_keys_only = false)
      : root_(std::move(root)), listed_keys_only_(listed_keys_only) {}

  std::vector<std::string> validate(const json& v) const {
    std::vector<std::string> errors;
    check(root_, v, "", errors);
    return errors;
  }

 private:
  static bool has_type(const json& v, const std::string& t) {
    if (t == "null") return v.is_null();
    if (t == "boolean") return v.is_boolean();
    if (t == "string") return v.is_string();
    if (t == "object") return v.is_object();
    if (t == "array") return v.is_array();
    if (t == "number") return v.is_number();
    if (t == "integer")
      return v.is_number_integer() || (v.is_number_float() && std::isfinite(v.get<double>()) &&
                                       v.get<double>() == std::floor(v.get<double>()));
    throw std::runtime_error("schema: unknown type " + t);
  }

  void check(const json& s, const json& v, const std::string& at, std::vector<std::string>& err) const {
    static const std::set<std::string> known = {
        "$schema", "$id", "$defs", "$comment", "title", "description", "examples", "default",
        "$ref", "type", "enum", "const", "required", "properties", "patternProperties",
        "additionalProperties", "items", "minItems", "maxItems", "minimum", "maximum", "exclusiveMinimum",
        "exclusiveMaximum", "oneOf", "propertyNames", "minProperties", "uniqueItems", "multipleOf"};
    if (s.is_boolean()) {
      if (!s.get<bool>()) err.push_back(at + ": not allowed (schema false)");
      return;
    }
    if (!s.is_object()) throw std::runtime_error("schema at " + at + " is not an object");
    for (auto it = s.begin(); it != s.end(); ++it)
      if (!known.count(it.key())) throw std::runtime_error("schema keyword not supported by the test: " + it.key());
    if (s.contains("$ref")) {
      const std::string ref = s["$ref"].get<std::string>();
      if (ref.rfind("#", 0) != 0) throw std::runtime_error("only local $ref: " + ref);
      check(root_.at(json::json_pointer(ref.substr(1))), v, at, err);
    }
    if (s.contains("type")) {
      const json& t = s["type"];
      bool ok = false;
      if (t.is_string()) ok = has_type(v, t.get<std::string>());
      else
        for (const auto& ti : t) ok = ok || has_type(v, ti.get<std::string>());
      if (!ok) {
        err.push_back(at + ": expected type " + t.dump() + ", got " + v.type_name());
        return;  // the rest would only repeat the mismatch
      }
    }
    if (s.contains("enum") && std::find(s["enum"].begin(), s["enum"].end(), v) == s["enum"].end())
      err.push_back(at + ": " + v.dump() + " not in enum " + s["enum"].dump());
    if (s.contains("const") && s["const"] != v) err.push_back(at + ": expected const " + s["const"].dump());
    if (v.is_number()) {
      const double x = v.get<double>();
      if (s.contains("minimum") && !(x >= s["minimum"].get<double>()))
        err.push_back(at + ": " + v.dump() + " below minimum " + s["minimum"].dump());
      if (s.contains("maximum") && !(x <= s["maximum"].get<double>()))
        err.push_back(at + ": " + v.dump() + " above maximum " + s["maximum"].dump());
      if (s.contains("exclusiveMinimum") && !(x > s["exclusiveMinimum"].get<double>()))
        err.push_back(at + ": " + v.dump() + " not above " + s["exclusiveMinimum"].dump());
      if (s.contains("exclusiveMaximum") && !(x < s["exclusiveMaximum"].get<double>()))
        err.push_back(at + ": " + v.dump() + " not below " + s["exclusiveMaximum"].dump());
      if (s.contains("multipleOf") && std::fmod(x, s["multipleOf"].get<double>()) != 0)
        err.push_back(at + ": " + v.dump() + " not a multiple of " + s["multipleOf"].dump());
    }
    if (s.contains("oneOf")) {
      int passing = 0;
      for (const auto& branch : s["oneOf"]) {
        std::vector<std::string> e;
        check(branch, v, at, e);
        passing += e.empty() ? 1 : 0;
      }
      if (passing != 1) err.push_back(at + ": matches " + std::to_string(passing) + " of the oneOf branches, not 1");
    }
    if (v.is_object()) {
      if (s.contains("required"))
        for (const auto& k : s["required"])
          if (!v.contains(k.get<std::string>())) err.push_back(at + ": required key \"" + k.get<std::string>() + "\" is missing");
      if (s.contains("minProperties") && v.size() < s["minProperties"].get<std::size_t>())
        err.push_back(at + ": fewer than " + s["minProperties"].dump() + " keys");
      if (s.contains("propertyNames"))
        for (auto it = v.begin(); it != v.end(); ++it) check(s["propertyNames"], it.key(), at + "/" + it.key(), err);
      for (auto it = v.begin(); it != v.end(); ++it) {
        const std::string child = at + "/" + it.key();
        bool matched = false;
        if (s.contains("properties") && s["properties"].contains(it.key())) {
          matched = true;
          check(s["properties"][it.key()], it.value(), child, err);
        }
        if (s.contains("patternProperties"))
          for (auto p = s["patternProperties"].begin(); p != s["patternProperties"].end(); ++p)
            if (std::regex_search(it.key(), std::regex(p.key()))) {
              matched = true;
              check(p.value(), it.value(), child, err);
            }
        if (!matched && s.contains("additionalProperties")) check(s["additionalProperties"], it.value(), child, err);
        else if (!matched && listed_keys_only_ && s.contains("properties") && !s.contains("patternProperties"))
          err.push_back(child + ": key not listed in the schema");
      }
    }
    if (v.is_array()) {
      if (s.contains("minItems") && v.size() < s["minItems"].get<std::size_t>())
        err.push_back(at + ": fewer than " + s["minItems"].dump() + " items");
      if (s.contains("maxItems") && v.size() > s["maxItems"].get<std::size_t>())
        err.push_back(at + ": more than " + s["maxItems"].dump() + " items");
      if (s.contains("items"))
        for (std::size_t i = 0; i < v.size(); ++i) check(s["items"], v[i], at + "/" + std::to_string(i), err);
      if (s.value("uniqueItems", false))
        for (std::size_t i = 0; i < v.size(); ++i)
          for (std::size_t k = 0; k < i; ++k)
            if (v[i] == v[k]) err.push_back(at + "/" + std::to_string(i) + ": the same as item " + std::to_string(k));
    }
  }

  json root_;
  bool listed_keys_only_ = false;
};

/// The first errors, one a line, for a test's message.
inline std::string joined_errors(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size() && i < 20; ++i) s += v[i] + "\n";
  return s;
}

}  // namespace ddtune::test
