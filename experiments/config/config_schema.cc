#include "experiments/config/config_schema.h"

#include <stdexcept>

#include "core/params.h"
#include "core/target_fields.h"
#include "cost/metric_table.h"
#include "experiments/config/safe_text.h"
#include "experiments/config/section_keys.h"

namespace ddtune {

using nlohmann::ordered_json;

namespace {

std::string with_unit(const std::string& doc, const char* unit) {
  const std::string u = unit;
  return u.empty() || u == "-" ? doc : doc + " [" + u + "]";
}

ordered_json point() {
  return {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2}};
}

ordered_json flat_to_json(const std::vector<double>& v) {
  ordered_json a = ordered_json::array();
  for (double x : v) a.push_back(x);
  return a;
}

template <typename S>
ordered_json field_schema(const Field<S>& f) {
  ordered_json j;
  std::string doc = with_unit(f.doc, f.unit);
  if (f.required) doc += " Required in the merged document.";
  switch (f.kind) {
    case FieldKind::kNumber:
      j["type"] = "number";
      if (f.range == Range::kPositive) j["exclusiveMinimum"] = 0;
      if (f.range == Range::kNonNegative) j["minimum"] = 0;
      if (!f.required && f.stored()) j["default"] = f.default_value();
      break;
    case FieldKind::kInteger:
      j["type"] = "integer";
      j["minimum"] = f.lo;
      j["maximum"] = f.hi;
      if (!f.required) j["default"] = static_cast<long>(f.default_value());
      break;
    case FieldKind::kBoolean:
      j["type"] = "boolean";
      j["default"] = f.default_value() != 0;
      break;
    case FieldKind::kChoice: {
      const auto names = f.choices();
      j["enum"] = names;
      j["default"] = names.at(static_cast<std::size_t>(f.default_value()) - 1);
      break;
    }
    case FieldKind::kPoint:
    case FieldKind::kInterval:
      j = point();
      if (f.kind == FieldKind::kInterval) doc += " Must be " + interval_rule(f) + ".";
      if (!f.required) j["default"] = flat_to_json(f.default_list());
      break;
    case FieldKind::kPoints:
      j = {{"type", "array"}, {"minItems", 1}, {"items", point()}};
      break;
    case FieldKind::kSeed:
      j = {{"type", "integer"}, {"minimum", 0}};
      break;
  }
  j["description"] = doc;
  return j;
}

// The fields of S standing at `path`, added to an object schema's properties.
template <typename S>
void add_fields(ordered_json& object, const std::vector<std::string>& path) {
  for (const FieldGroup<S>& g : field_table<S>())
    if (g.path == path)
      for (const Field<S>& f : g.fields) object["properties"][f.name] = field_schema(f);
}

ordered_json object_schema(const std::string& description) {
  return {{"type", "object"}, {"description", description}, {"additionalProperties", false},
          {"properties", ordered_json::object()}};
}

// The target section: one object per type, from the target tables (core/target_fields.h).
ordered_json target_schema() {
  ordered_json one_of = ordered_json::array();
  for_each_target_type([&](const auto& t) {
    using S = typename std::decay_t<decltype(t)>::Spec;
    ordered_json v = {{"type", "object"}, {"description", std::string(t.name) + ": " + t.doc},
                      {"additionalProperties", false}, {"properties", {{"type", {{"const", t.name}}}}}};
    std::vector<std::string> required = {"type"};
    for (const FieldGroup<S>& g : field_table<S>())
      for (const Field<S>& f : g.fields) {
        v["properties"][f.name] = field_schema(f);
        if (f.required) required.emplace_back(f.name);
      }
    v["required"] = required;
    one_of.push_back(v);
  });
  return {{"type", "object"},
          {"description", "what the robot follows (docs/CONFIG.md, target); `type` selects the parameters"},
          {"properties", {{"type", {{"enum", target_type_names()}}}}},
          {"required", {"type"}},
          {"oneOf", one_of}};
}

// A top-level schema: an object with no keys but those it lists.
ordered_json document_schema(const char* title, const char* description) {
  return {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
          {"title", title},
          {"description", description},
          {"type", "object"},
          {"additionalProperties", false}};
}

std::string cell_default(double x) { return "`" + format_double(x) + "`"; }

// The rows of the fields of S standing at `path`; `prefix` opens each row
// (the target table's type column), `first_prefix` the first one.
template <typename S>
std::string md_rows(const std::vector<std::string>& path, const std::string& first_prefix = "",
                    const std::string& other_prefix = "") {
  std::string out;
  bool first = true;
  for (const FieldGroup<S>& g : field_table<S>()) {
    if (g.path != path) continue;
    for (const Field<S>& f : g.fields) {
      const std::string prefix = first ? first_prefix : other_prefix;
      first = false;
      std::string unit = f.unit, def, range;
      switch (f.kind) {
        case FieldKind::kNumber:
          def = f.required ? "required" : f.stored() ? cell_default(f.default_value()) : "none";
          range = f.range == Range::kPositive ? "> 0" : f.range == Range::kNonNegative ? ">= 0" : "finite";
          break;
        case FieldKind::kInteger:
          unit = "-";
          def = f.required ? "required" : cell_default(f.default_value());
          range = "whole number in [" + std::to_string(f.lo) + ", " + std::to_string(f.hi) + "]";
          break;
        case FieldKind::kBoolean:
          unit = "bool";
          def = f.default_value() != 0 ? "`true`" : "`false`";
          break;
        case FieldKind::kChoice: {
          unit = "enum";
          const auto names = f.choices();
          def = "`\"" + names.at(static_cast<std::size_t>(f.default_value()) - 1) + "\"`";
          for (const auto& n : names) range += (range.empty() ? "`\"" : ", `\"") + n + "\"`";
          break;
        }
        case FieldKind::kPoint:
        case FieldKind::kInterval: {
          const std::vector<double> d = f.default_list();
          def = f.required ? "required" : "`[" + format_double(d.at(0)) + ", " + format_double(d.at(1)) + "]`";
          range = f.kind == FieldKind::kPoint ? "[x, y]" : interval_rule(f);
          break;
        }
        case FieldKind::kPoints:
          def = "required";
          range = "a non-empty array of [x, y]";
          break;
        case FieldKind::kSeed:
          def = f.required ? "required" : "`" + std::to_string(f.get_seed(S{})) + "`";
          range = "integer in [0, 2^64 - 1]";
          break;
      }
      out += prefix + "| `" + std::string(f.name) + "` | " + unit + " | " + def + " | " + range + " | " + f.doc + " |\n";
    }
  }
  return out;
}

const char* const kMdHeader = "| key | unit | default | range | meaning |\n|---|---|---|---|---|\n";

std::string target_md() {
  std::string out = "| `type` | key | unit | default | range | meaning |\n|---|---|---|---|---|---|\n";
  for_each_target_type([&](const auto& t) {
    using S = typename std::decay_t<decltype(t)>::Spec;
    out += md_rows<S>({"target"}, "| `\"" + std::string(t.name) + "\"` ", "| ");
  });
  return out;
}

}  // namespace

ordered_json config_schema() {
  ordered_json robot = object_schema("mechanical parameters (docs/MODEL.md section 1)");
  add_fields<RobotParams>(robot, {"robot"});
  ordered_json motor = object_schema("the two identical DC motors (docs/MODEL.md section 5)");
  add_fields<MotorParams>(motor, {"motor"});
  ordered_json controller = object_schema("gains and controller options (docs/MODEL.md section 6)");
  add_fields<Gains>(controller, {"controller"});
  add_fields<ControllerOptions>(controller, {"controller"});
  ordered_json initial = object_schema("the robot's pose and velocity at t = 0; default all 0");
  add_fields<InitialState>(initial, {"simulation", "initial_state"});
  ordered_json simulation = object_schema("integration and output (docs/MODEL.md section 8)");
  add_fields<SimOptions>(simulation, {"simulation"});
  simulation["properties"]["initial_state"] = initial;
  ordered_json metrics = object_schema("metric options (docs/MODEL.md section 9)");
  add_fields<SimOptions>(metrics, {"metrics"});
  ordered_json noise = object_schema("standard deviations of the controller's readings, one draw per sample");
  add_fields<Deployment>(noise, {"deployment", "noise"});
  ordered_json dep_object = object_schema("how the controller runs on the robot (docs/MODEL.md section 6a)");
  add_fields<Deployment>(dep_object, {"deployment"});
  dep_object["properties"]["noise"] = noise;
  const ordered_json deployment = {
      {"description",
       "the deployed controller (docs/CONFIG.md, deployment): an object, or \"ideal\" for the idealised continuous "
       "controller; absent (and no controller.mode): the default deployment, every key at its default"},
      {"oneOf", {dep_object, {{"const", "ideal"}}}}};

  ordered_json s = document_schema(
      "ddtune configuration",
      "A configuration file as written (docs/CONFIG.md). Generated from the field tables by `ddtune schema --write "
      "docs`; do not edit. No key is required here because `base` and the defaults of `tune` may supply any "
      "section; after merging, robot, motor, controller, simulation and target must be present with the keys "
      "marked required.");
  s["properties"] = {
      {"base", {{"type", "string"}, {"description", "a bundled profile name, or a path ending in .json"}}},
      {"description", {{"type", "string"}, {"description", "free text, ignored by the program"}}},
      {"robot", robot},
      {"motor", motor},
      {"controller", controller},
      {"simulation", simulation},
      {"target", target_schema()},
      {"metrics", metrics},
      {"deployment", deployment},
      {"tuning", key_schema(tuning_keys())},
      {"sensitivity", key_schema(sensitivity_keys())},
      {"pareto", key_schema(pareto_keys())},
  };
  return s;
}

ordered_json provenance_schema() {
  return {{"type", "object"},
          {"description", "where the file came from (docs/INTERFACE.md, Provenance)"},
          {"required", {"ddtune_version", "output", "config_hash", "seed"}},
          {"properties",
           {{"ddtune_version", {{"type", "string"}}},
            {"output", {{"type", "string"}}},
            {"config_hash", {{"type", {"string", "null"}}}},
            {"seed", {{"type", {"integer", "null"}}, {"minimum", 0}}}}},
          {"additionalProperties", false}};
}

ordered_json metrics_schema() {
  ordered_json props = ordered_json::object();
  std::vector<std::string> required;
  for_each_metric([&](const auto& row) {
    props[row.name] = {{"type", {"number", "null"}}, {"description", with_unit(row.doc, row.unit)}};
    required.emplace_back(row.name);
  });
  props["diverged"] = {{"type", "boolean"}, {"description", "the run stopped on a non-finite or runaway state"}};
  required.emplace_back("diverged");
  props["provenance"] = provenance_schema();
  ordered_json s = document_schema(
      "ddtune metrics.json",
      "The metrics of one run (docs/MODEL.md section 9); null where a metric does not apply or is not finite; "
      "metrics.json adds its provenance. Generated from cost/metric_table.h by `ddtune schema --write docs`; do "
      "not edit.");
  s["required"] = required;
  s["properties"] = props;
  return s;
}

std::vector<std::pair<std::string, std::string>> config_md_blocks() {
  return {
      {"robot", kMdHeader + md_rows<RobotParams>({"robot"})},
      {"motor", kMdHeader + md_rows<MotorParams>({"motor"})},
      {"controller", kMdHeader + md_rows<Gains>({"controller"}) + md_rows<ControllerOptions>({"controller"})},
      {"simulation", kMdHeader + md_rows<SimOptions>({"simulation"}) +
                         "| `initial_state` | object | all 0 | see below | the robot's pose and velocity at t = 0 |\n"},
      {"initial_state", kMdHeader + md_rows<InitialState>({"simulation", "initial_state"})},
      {"target", target_md()},
      {"metrics", kMdHeader + md_rows<SimOptions>({"metrics"})},
      {"deployment", kMdHeader + md_rows<Deployment>({"deployment"}) +
                         "| `noise` | object | see below | see below | the readings' standard deviations |\n"},
      {"noise", kMdHeader + md_rows<Deployment>({"deployment", "noise"})},
  };
}

std::string update_config_md(const std::string& text) {
  std::string out = text;
  for (const auto& [name, block] : config_md_blocks()) {
    const std::string open = "<!-- generated: " + name + " -->\n", close = "<!-- end generated: " + name + " -->";
    const auto a = out.find(open);
    const auto b = a == std::string::npos ? a : out.find(close, a);
    if (b == std::string::npos) throw std::runtime_error("docs/CONFIG.md: missing the markers of block " + name);
    out.replace(a + open.size(), b - a - open.size(), block);
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> generated_docs(const std::string& config_md) {
  return {{"config.schema.json", config_schema().dump(2) + "\n"},
          {"metrics.schema.json", metrics_schema().dump(2) + "\n"},
          {"CONFIG.md", update_config_md(config_md)}};
}

}  // namespace ddtune
