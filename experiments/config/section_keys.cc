#include "experiments/config/section_keys.h"

#include <cmath>
#include <stdexcept>

#include "cost/problem.h"
#include "cost/requirements.h"
#include "experiments/config/config.h"
#include "experiments/config/safe_text.h"
#include "tuner/analysis/sensitivity.h"
#include "tuner/eval/search_space.h"
#include "tuner/search/pareto.h"
#include "tuner/search/tuner.h"

namespace ddtune {

using nlohmann::ordered_json;
using Kind = SectionKey::Kind;

namespace {

/// A key under construction: the kind and description, then what applies.
struct K {
  SectionKey k;
  K(std::string name, Kind kind, std::string doc) {
    k.name = std::move(name);
    k.kind = kind;
    k.doc = std::move(doc);
  }
  K& at_least(double lo, bool open = false) {
    k.lo = lo;
    k.lo_open = open;
    return *this;
  }
  K& at_most(double hi, bool open = false) {
    k.hi = hi;
    k.hi_open = open;
    return *this;
  }
  K& fallback(ordered_json v) {
    k.fallback = std::move(v);
    return *this;
  }
  K& required() {
    k.required = true;
    return *this;
  }
  K& choices(std::vector<std::string> c) {
    k.choices = std::move(c);
    return *this;
  }
  K& keys(std::vector<SectionKey> keys) {
    k.keys = std::move(keys);
    return *this;
  }
  K& items(std::size_t lo, std::size_t hi = 0) {
    k.min_items = lo;
    k.max_items = hi;
    return *this;
  }
  K& unique() {
    k.unique = true;
    return *this;
  }
  operator SectionKey() const { return k; }  // NOLINT: a builder converts to what it builds
};

K integer(std::string name, std::string doc, long lo, long hi, std::optional<long> fallback) {
  K k(std::move(name), Kind::kInteger, std::move(doc));
  k.at_least(static_cast<double>(lo)).at_most(static_cast<double>(hi));
  if (fallback) k.fallback(*fallback);
  return k;
}

/// A choice; an empty `fallback`: no default.
K choice(std::string name, std::string doc, std::vector<std::string> names, std::string fallback) {
  K k(std::move(name), Kind::kChoice, std::move(doc));
  k.choices(std::move(names));
  if (!fallback.empty()) k.fallback(std::move(fallback));
  return k;
}

K array_of(std::string name, std::string doc, SectionKey item) {
  item.name.clear();
  return K(std::move(name), Kind::kArray, std::move(doc)).keys({std::move(item)});
}

K ref(std::string name, std::string doc, std::string pointer, std::vector<std::string> required_keys = {}) {
  K k(std::move(name), Kind::kRef, std::move(doc));
  k.k.ref = std::move(pointer);
  k.k.ref_required = std::move(required_keys);
  return k;
}

std::vector<std::string> gain_names() { return {Gains::kNames.begin(), Gains::kNames.end()}; }

std::vector<std::string> requirement_metric_names() {
  std::vector<std::string> out{"diverged"};
  for (const auto& n : metric_names()) out.push_back(n);
  return out;
}

// tuning.terms and a scenario's terms: metric -> weight, or {weight, scale}.
SectionKey terms_key() {
  K m("terms", Kind::kMap,
      "the cost: metric name -> weight (>= 0), or {weight, scale}; a term is weight * (metric / scale)^2 "
      "(docs/TUNING.md)");
  m.choices(metric_names()).items(1);
  m.k.alternatives = {
      K("", Kind::kNumber, "the weight").at_least(0),
      K("", Kind::kObject, "a weighted, scaled term")
          .keys({K("weight", Kind::kNumber, "the term's weight").at_least(0).fallback(1.0),
                 K("scale", Kind::kNumber, "the metric's scale (its unit)").at_least(0, true).fallback(1.0)})};
  return m;
}

SectionKey scenario_key() {
  return K("", Kind::kObject, "one scenario: the configuration's robot, motor and controller with this run")
      .keys({K("name", Kind::kString, "unique; becomes a file name; default scenario_<index>"),
             K("weight", Kind::kNumber, "the scenario's weight in the cost").at_least(0).fallback(1.0),
             ref("simulation", "the run's integration and output; its duration is required", "#/properties/simulation",
                 {"duration"})
                 .required(),
             ref("target", "what the robot follows", "#/properties/target").required(),
             ref("metrics", "the metric options", "#/properties/metrics"),
             terms_key()});
}

SectionKey make_tuning_keys() {
  const std::vector<std::string> all_methods = tuner_methods();
  return K("tuning", Kind::kObject, "read by tune, staircase, compare and pareto (docs/TUNING.md)")
      .keys({
          K("description", Kind::kString, "free text, ignored by the program"),
          terms_key(),
          array_of("scenarios",
                   "the scenarios tuned on; absent: derived from the robot's limits (cost/robot_problem.h)",
                   scenario_key())
              .items(1),
          array_of("constraints", "metric <= max, on one scenario or on all",
                   K("", Kind::kObject, "one constraint")
                       .keys({choice("metric", "the metric", metric_names(), "").required(),
                              K("max", Kind::kNumber, "its upper bound").at_least(0, true).required(),
                              K("scenario", Kind::kString, "a scenario's name; absent: every scenario")})),
          K("requirement_margin", Kind::kNumber,
            "the search aims below each requirement's limit by this fraction of it")
              .at_least(0)
              .at_most(1, true)
              .fallback(0.15),
          array_of("requirements",
                   "pass/fail limits judged on the tuned gains; absent: the defaults from the robot's limits",
                   K("", Kind::kObject, "one requirement")
                       .keys({choice("metric", "a metric, or diverged", requirement_metric_names(), "")
                                  .required(),
                              K("limit", Kind::kNumber, "its limit (> 0, except for diverged)").at_least(0).required(),
                              K("scenario", Kind::kString, "a scenario's name; absent: every scenario")})),
          K("divergence_penalty", Kind::kNumber, "the cost of a diverged run").at_least(0, true).fallback(100.0),
          K("residual_period", Kind::kNumber, "the tracking residuals' sampling period [s]")
              .at_least(0, true)
              .fallback(0.1),
          array_of("free", "the gains searched, each once; absent: every gain the control law uses",
                   choice("", "a gain", gain_names(), ""))
              .items(1)
              .unique(),
          choice("scale", "how the free gains are searched", enum_names<GainScale>(), enum_names<GainScale>()[0]),
          K("bounds", Kind::kMap,
            "free gain name -> [lower, upper] (only gains in `free`); absent: a box around the start gains")
              .choices(gain_names())
              .keys({K("", Kind::kNumbers, "[lower, upper]").items(2, 2)}),
          choice("method", "the search method (ddtune tune --help)", all_methods, "auto"),
          integer("budget", "evaluations; default: the method's own (docs/TUNING.md)", 1, 100000000, std::nullopt),
          integer("seed", "the search's seed", 0, 1L << 53, 1),
          array_of("methods", "the methods compare runs", choice("", "a method", all_methods, ""))
              .fallback(ordered_json::array(
                  {"auto", "GN_CRS2_LM", "GN_ISRES", "multistart", "LN_BOBYQA", "LN_SBPLX", "LD_LBFGS", "ceres"})),
      });
}

SectionKey make_sensitivity_keys() {
  const SensitivityOptions d;
  const SobolOptions sobol;
  const MorrisOptions morris;
  return K("sensitivity", Kind::kObject, "read by sensitivity (docs/SENSITIVITY.md)")
      .keys({
          K("description", Kind::kString, "free text, ignored by the program"),
          K("uncertain", Kind::kMap, "robot or motor parameter -> its spread; absent: the default uncertainty")
              .choices(uncertain_parameter_names())
              .items(1)
              .keys({K("", Kind::kObject, "one uncertain parameter")
                         .keys({K("spread", Kind::kNumber, "relative spread (a standard deviation or half-width)")
                                    .at_least(0)
                                    .at_most(0.9)
                                    .required(),
                                choice("distribution", "the spread's distribution", enum_names<Distribution>(),
                                       enum_names<Distribution>()[0])})}),
          integer("samples", "Monte Carlo samples of the robustness study", 2, 1000000, d.samples),
          integer("seed", "the studies' seed", 0, 1L << 53, 1),
          K("cvar_alpha", Kind::kNumber, "the CVaR's level").at_least(0).at_most(1, true).fallback(d.cvar_alpha),
          K("sweep", Kind::kObject, "the one-gain-at-a-time sweeps")
              .keys({integer("points", "points a sweep", 2, 1001, d.sweep_points),
                     K("decades", Kind::kNumber, "half-width of a sweep in decades")
                         .at_least(0, true)
                         .at_most(4)
                         .fallback(d.sweep_decades)}),
          K("sobol", Kind::kObject, "the Sobol indices")
              .keys({integer("base_samples", "N, rows of the sample matrices", 2, 1L << 22, sobol.base_samples),
                     integer("bootstrap", "bootstrap replicates (0: no intervals)", 0, 100000, sobol.bootstrap),
                     K("confidence", Kind::kNumber, "the intervals' coverage")
                         .at_least(0, true)
                         .at_most(1, true)
                         .fallback(sobol.confidence),
                     K("scenario", Kind::kString, "a tuning scenario's name; absent: the whole problem")}),
          K("morris", Kind::kObject, "the Morris screening")
              .keys({integer("trajectories", "r", 2, 100000, morris.trajectories),
                     [&] {
                       K levels = integer("levels", "p, even", 2, 100, morris.levels);
                       levels.k.multiple_of = 2;
                       return levels;
                     }()}),
      });
}

SectionKey make_pareto_keys() {
  const ParetoOptions d;
  return K("pareto", Kind::kObject, "read by pareto (docs/PARETO.md)")
      .keys({
          K("description", Kind::kString, "free text, ignored by the program"),
          array_of("objectives", "the objectives; absent: the default three (docs/PARETO.md)",
                   K("", Kind::kObject, "one objective")
                       .keys({choice("metric", "the metric", metric_names(), "").required(),
                              K("name", Kind::kString, "unique; default: the metric's name"),
                              choice("aggregate", "over the scenarios", {"mean", "max"}, "mean")}))
              .items(2, 6),
          choice("algorithm", "pagmo2's algorithm", pareto_algorithms(), d.algorithm),
          integer("population", "individuals (nsga2: a multiple of 4)", 8, 10000, d.population),
          integer("generations", "generations", 1, 100000, d.generations),
          integer("seed", "default: tuning.seed", 0, 4294967295L, std::nullopt),
          K("constraints", Kind::kBoolean, "penalise the tuning problem's constraints").fallback(d.constraints),
          K("weights", Kind::kNumbers, "one weight (>= 0) an objective, for the weighted point; default all 1")
              .at_least(0),
          K("reference", Kind::kNumbers, "the hypervolume's reference point, one value an objective; default: "
                                         "automatic"),
      });
}

ordered_json number_schema(const SectionKey& k, const char* type) {
  ordered_json j = {{"type", type}};
  const bool integer = k.kind == Kind::kInteger;
  auto put = [&](const char* closed, const char* open, double v, bool is_open) {
    if (integer) j[closed] = static_cast<long>(v);
    else j[is_open ? open : closed] = v;
  };
  if (k.lo) put("minimum", "exclusiveMinimum", *k.lo, k.lo_open);
  if (k.hi) put("maximum", "exclusiveMaximum", *k.hi, k.hi_open);
  return j;
}

ordered_json items_bounds(ordered_json j, const SectionKey& k, const char* lo_word, const char* hi_word) {
  if (k.min_items) j[lo_word] = k.min_items;
  if (k.max_items) j[hi_word] = k.max_items;
  return j;
}

}  // namespace

const SectionKey& SectionKey::at(const std::string& key) const {
  for (const SectionKey& k : keys)
    if (k.name == key) return k;
  throw std::logic_error("section table " + name + " has no key " + key);
}

std::string SectionKey::range_text() const {
  const auto text = [&](double x) {
    return kind == Kind::kInteger ? std::to_string(static_cast<long>(x)) : format_double(x);
  };
  if (lo && hi)
    return std::string("in ") + (lo_open ? "(" : "[") + text(*lo) + ", " + text(*hi) + (hi_open ? ")" : "]");
  if (lo) return (lo_open ? "> " : ">= ") + text(*lo);
  if (hi) return (hi_open ? "< " : "<= ") + text(*hi);
  return "finite";
}

bool SectionKey::in_range(double x) const {
  if (!std::isfinite(x)) return false;
  if (lo && (lo_open ? !(x > *lo) : !(x >= *lo))) return false;
  if (hi && (hi_open ? !(x < *hi) : !(x <= *hi))) return false;
  return true;
}

const SectionKey& tuning_keys() {
  static const SectionKey k = make_tuning_keys();
  return k;
}

const SectionKey& sensitivity_keys() {
  static const SectionKey k = make_sensitivity_keys();
  return k;
}

const SectionKey& pareto_keys() {
  static const SectionKey k = make_pareto_keys();
  return k;
}

double read_number(const StrictObject& o, const SectionKey& k) {
  const double x = k.fallback.is_number() ? o.number(k.name, k.fallback.get<double>()) : o.number(k.name);
  if (!k.in_range(x)) throw ConfigError(o.pointer(k.name), "must be " + k.range_text());
  return x;
}

long read_integer(const StrictObject& o, const SectionKey& k, std::optional<long> fallback) {
  const long lo = static_cast<long>(*k.lo), hi = static_cast<long>(*k.hi);
  if (k.fallback.is_number() && fallback) throw std::logic_error(k.name + ": a default in the table and from the caller");
  if (k.fallback.is_number()) fallback = k.fallback.get<long>();
  if (!fallback && !o.has(k.name)) throw ConfigError(o.pointer(k.name), "required key is missing");
  return o.integer(k.name, fallback.value_or(lo), lo, hi);
}

int read_choice(const StrictObject& o, const SectionKey& k) {
  if (!k.fallback.is_string()) return o.choice(k.name, k.choices, -1);  // required
  for (std::size_t i = 0; i < k.choices.size(); ++i)
    if (k.choices[i] == k.fallback.get<std::string>()) return o.choice(k.name, k.choices, static_cast<int>(i));
  throw std::logic_error(k.name + ": the default \"" + k.fallback.get<std::string>() + "\" is not one of the choices");
}

bool read_boolean(const StrictObject& o, const SectionKey& k) {
  return o.boolean(k.name, k.fallback.is_boolean() && k.fallback.get<bool>());
}

ordered_json key_schema(const SectionKey& k) {
  ordered_json j;
  switch (k.kind) {
    case Kind::kNumber:
      j = number_schema(k, "number");
      break;
    case Kind::kInteger:
      j = number_schema(k, "integer");
      if (k.multiple_of) j["multipleOf"] = static_cast<long>(*k.multiple_of);
      break;
    case Kind::kBoolean:
      j = {{"type", "boolean"}};
      break;
    case Kind::kString:
      j = {{"type", "string"}};
      break;
    case Kind::kChoice:
      j = {{"enum", k.choices}};
      break;
    case Kind::kNumbers: {
      ordered_json item = {{"type", "number"}};
      if (k.lo) item[k.lo_open ? "exclusiveMinimum" : "minimum"] = *k.lo;
      j = items_bounds({{"type", "array"}, {"items", item}}, k, "minItems", "maxItems");
      break;
    }
    case Kind::kObject: {
      j = {{"type", "object"}, {"additionalProperties", false}, {"properties", ordered_json::object()}};
      std::vector<std::string> required;
      for (const SectionKey& c : k.keys) {
        j["properties"][c.name] = key_schema(c);
        if (c.required) required.push_back(c.name);
      }
      if (!required.empty()) j["required"] = required;
      break;
    }
    case Kind::kArray:
      j = items_bounds({{"type", "array"}, {"items", key_schema(k.keys.at(0))}}, k, "minItems", "maxItems");
      if (k.unique) j["uniqueItems"] = true;
      break;
    case Kind::kMap: {
      ordered_json value;
      if (k.alternatives.empty()) {
        value = key_schema(k.keys.at(0));
      } else {
        value["oneOf"] = ordered_json::array();
        for (const SectionKey& a : k.alternatives) value["oneOf"].push_back(key_schema(a));
      }
      j = {{"type", "object"}, {"propertyNames", {{"enum", k.choices}}}, {"additionalProperties", value}};
      if (k.min_items) j["minProperties"] = k.min_items;
      break;
    }
    case Kind::kRef:
      j = {{"$ref", k.ref}};
      if (!k.ref_required.empty()) j["required"] = k.ref_required;
      break;
  }
  if (!k.fallback.is_null()) j["default"] = k.fallback;
  if (!k.doc.empty()) j["description"] = k.doc;
  return j;
}

}  // namespace ddtune
