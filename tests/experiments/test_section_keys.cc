// The study sections' key tables (experiments/config/section_keys.h): a
// section that uses every key of its table parses and validates against the
// schema generated from the same table; every refusal of the parser is a
// refusal of the schema, at the pointer the parser names, and range messages
// quote the table's range.
#include <doctest/doctest.h>

#include <functional>
#include <set>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "experiments/config/config_schema.h"
#include "experiments/config/section_keys.h"
#include "experiments/config/study_sections.h"
#include "experiments/config/tuning_config.h"
#include "tests/support/fixtures.h"
#include "tests/support/schema.h"

using namespace ddtune;
using nlohmann::json;

namespace {

/// Every key of every table, each set to a valid value that is not its default.
json full_sections() {
  return json::parse(R"({
    "tuning": {
      "description": "every key of the table",
      "terms": {"rms_error": 1, "energy": {"weight": 0.001, "scale": 10}},
      "scenarios": [{
        "name": "circle", "weight": 2,
        "simulation": {"dt": 0.0025, "duration": 2},
        "target": {"type": "circle", "center": [0, 0], "radius": 1, "rate": 0.5},
        "metrics": {"from": 0.5},
        "terms": {"rms_error": 1, "control_effort": {"weight": 0.05, "scale": 2}}
      }],
      "constraints": [{"metric": "peak_voltage", "max": 10, "scenario": "circle"}],
      "requirement_margin": 0.1,
      "requirements": [{"metric": "rms_error", "limit": 0.5, "scenario": "circle"}],
      "divergence_penalty": 50,
      "residual_period": 0.05,
      "free": ["KP_tau", "KI_tau"],
      "scale": "linear",
      "bounds": {"KP_tau": [0.01, 100]},
      "method": "LN_BOBYQA",
      "budget": 50,
      "seed": 3,
      "methods": ["LN_BOBYQA", "LN_SBPLX"]
    },
    "sensitivity": {
      "description": "every key of the table",
      "uncertain": {"m_body": {"spread": 0.1, "distribution": "uniform"}},
      "samples": 20, "seed": 4, "cvar_alpha": 0.8,
      "sweep": {"points": 5, "decades": 0.5},
      "sobol": {"base_samples": 64, "bootstrap": 10, "confidence": 0.9, "scenario": "circle"},
      "morris": {"trajectories": 4, "levels": 6}
    },
    "pareto": {
      "description": "every key of the table",
      "objectives": [{"metric": "rms_error", "name": "error", "aggregate": "max"}, {"metric": "energy"}],
      "algorithm": "nspso", "population": 12, "generations": 3, "seed": 5, "constraints": true,
      "weights": [1, 2], "reference": [10, 1000]
    }
  })");
}

/// The keys of table `k`, as pointers with "*" for an array's index or a
/// map's key; with `v`, only those `v` uses somewhere.
void table_paths(const SectionKey& k, const json* v, const std::string& at, std::set<std::string>& out) {
  using Kind = SectionKey::Kind;
  if (k.kind == Kind::kObject) {
    for (const SectionKey& c : k.keys) {
      if (v && !v->contains(c.name)) continue;
      out.insert(at + "/" + c.name);
      table_paths(c, v ? &v->at(c.name) : nullptr, at + "/" + c.name, out);
    }
    return;
  }
  if (k.kind != Kind::kArray && k.kind != Kind::kMap) return;
  const SectionKey& element = k.alternatives.empty() ? k.keys.at(0) : k.alternatives.at(1);
  if (!v) return table_paths(element, nullptr, at + "/*", out);
  for (const json& item : *v)
    if (!k.alternatives.empty() && !item.is_object()) out.insert(at + "/*");
    else table_paths(element, &item, at + "/*", out);
}

Config sections_config(const json& sections) {
  json patch = sections;
  return test::paper_config(patch);
}

/// Parses all three sections of `sections` as the commands do.
void parse_sections(const json& sections) {
  const Config cfg = sections_config(sections);
  const TuningSetup setup = parse_tuning(cfg);
  (void)parse_sensitivity(cfg, setup.problem);
  (void)parse_pareto(cfg, setup);
}

std::vector<std::string> section_schema_errors(const json& doc) {
  const test::SchemaValidator v(json::parse(config_schema().dump()));
  return v.validate(doc);
}

}  // namespace

TEST_CASE("section keys: a section that uses every key of its table parses and validates") {
  const json full = full_sections();
  for (const SectionKey* table : {&tuning_keys(), &sensitivity_keys(), &pareto_keys()}) {
    CAPTURE(table->name);
    std::set<std::string> all, used;
    table_paths(*table, nullptr, "/" + table->name, all);
    table_paths(*table, &full.at(table->name), "/" + table->name, used);
    std::string list;
    for (const auto& p : all)
      if (!used.count(p)) list += p + " ";
    CHECK_MESSAGE(list.empty(), "keys of the table the test document does not use: " << list);
    CHECK(all.size() >= 10);
  }
  CHECK_NOTHROW(parse_sections(full));
  const auto errors = section_schema_errors(full);
  CHECK_MESSAGE(errors.empty(), test::joined_errors(errors));

  // What the parser made of it: the values given, not the defaults.
  const Config cfg = sections_config(full);
  const TuningSetup setup = parse_tuning(cfg);
  CHECK(setup.requirement_margin == 0.1);
  CHECK(setup.problem.residual_period == 0.05);
  CHECK(setup.options.budget == 50);
  CHECK(setup.space.free.at(0).scale == GainScale::kLinear);
  CHECK(setup.methods == std::vector<std::string>{"LN_BOBYQA", "LN_SBPLX"});
  const SensitivityOptions so = parse_sensitivity(cfg, setup.problem);
  CHECK(so.cvar_alpha == 0.8);
  CHECK(so.sweep_decades == 0.5);
  CHECK(so.sobol.confidence == 0.9);
  CHECK(so.global_scenario == 0);
  CHECK(so.morris.levels == 6);
  CHECK(so.uncertain.at(0).distribution == Distribution::kUniform);
  const ParetoOptions po = parse_pareto(cfg, setup);
  CHECK(po.algorithm == "nspso");
  CHECK(po.seed == 5);
  CHECK(po.constraints);
  CHECK(po.objectives.at(0).aggregate == ParetoObjective::kMax);
}

TEST_CASE("section keys: the tables' defaults are what the parsers use when a key is absent") {
  const Config cfg = sections_config({{"tuning", json::object()}, {"sensitivity", json::object()},
                                  {"pareto", json::object()}});
  const TuningSetup setup = parse_tuning(cfg);
  CHECK(setup.requirement_margin == tuning_keys().at("requirement_margin").fallback.get<double>());
  CHECK(setup.problem.divergence_penalty == tuning_keys().at("divergence_penalty").fallback.get<double>());
  CHECK(setup.options.method == tuning_keys().at("method").fallback.get<std::string>());
  CHECK(setup.methods == tuning_keys().at("methods").fallback.get<std::vector<std::string>>());
  const SensitivityOptions so = parse_sensitivity(cfg, setup.problem);
  const SensitivityOptions sd;
  CHECK(so.samples == sd.samples);
  CHECK(so.samples == sensitivity_keys().at("samples").fallback.get<long>());
  CHECK(so.sobol.base_samples == sensitivity_keys().at("sobol").at("base_samples").fallback.get<long>());
  const ParetoOptions po = parse_pareto(cfg, setup);
  CHECK(po.population == pareto_keys().at("population").fallback.get<long>());
  CHECK(po.seed == setup.options.seed);  // pareto.seed: the tuning seed when absent
}

TEST_CASE("section keys: each refusal of the parser is one of the schema, at the pointer the parser names") {
  struct Case {
    const char* pointer;  ///< the value set (or, with `key`, the object the key is added to)
    json value;
    const char* where;  ///< the ConfigError's pointer
    const char* message_has = "";
  };
  const std::vector<Case> cases = {
      {"/tuning/requirement_margin", 1, "/tuning/requirement_margin", "in [0, 1)"},
      {"/tuning/divergence_penalty", 0, "/tuning/divergence_penalty", "> 0"},
      {"/tuning/residual_period", -1, "/tuning/residual_period", "> 0"},
      {"/tuning/budget", 0, "/tuning/budget", "[1, 100000000]"},
      {"/tuning/seed", -1, "/tuning/seed"},
      {"/tuning/scale", "Log", "/tuning/scale"},
      {"/tuning/method", "nope", "/tuning/method"},
      {"/tuning/methods/1", "nope", "/tuning/methods/1"},
      {"/tuning/terms/rms_errorx", 1, "/tuning/terms/rms_errorx"},
      {"/tuning/terms/rms_error", -1, "/tuning/terms/rms_error", ">= 0"},
      {"/tuning/scenarios/0/terms/control_effort/scale", 0, "/tuning/scenarios/0/terms/control_effort/scale", "> 0"},
      {"/tuning/scenarios/0/weight", -1, "/tuning/scenarios/0/weight", ">= 0"},
      {"/tuning/scenarios/0/extra", 1, "/tuning/scenarios/0/extra"},
      {"/tuning/bounds/K9", json::array({1, 2}), "/tuning/bounds/K9"},
      {"/tuning/bounds/KP_tau", json::array({1}), "/tuning/bounds/KP_tau"},
      {"/tuning/free/0", "K9", "/tuning/free/0"},
      {"/tuning/constraints/0/max", 0, "/tuning/constraints/0/max", "> 0"},
      {"/tuning/requirements/0/metric", "nope", "/tuning/requirements/0/metric"},
      {"/tuning/requirements/0/limit", -1, "/tuning/requirements/0/limit", ">= 0"},
      {"/tuning/extra", 1, "/tuning/extra"},
      {"/sensitivity/uncertain/m_body/spread", 1, "/sensitivity/uncertain/m_body/spread", "in [0, 0.9]"},
      {"/sensitivity/uncertain/m_bodyy", json{{"spread", 0.1}}, "/sensitivity/uncertain/m_bodyy"},
      {"/sensitivity/uncertain/m_body/distribution", "cauchy", "/sensitivity/uncertain/m_body/distribution"},
      {"/sensitivity/cvar_alpha", 1, "/sensitivity/cvar_alpha", "in [0, 1)"},
      {"/sensitivity/samples", 1, "/sensitivity/samples"},
      {"/sensitivity/sweep/decades", 0, "/sensitivity/sweep/decades", "in (0, 4]"},
      {"/sensitivity/sweep/points", 1002, "/sensitivity/sweep/points"},
      {"/sensitivity/sobol/confidence", 1, "/sensitivity/sobol/confidence", "in (0, 1)"},
      {"/sensitivity/morris/levels", 1, "/sensitivity/morris/levels"},
      {"/sensitivity/extra", 1, "/sensitivity/extra"},
      {"/pareto/population", 4, "/pareto/population"},
      {"/pareto/algorithm", "moead", "/pareto/algorithm"},
      {"/pareto/objectives/0/aggregate", "median", "/pareto/objectives/0/aggregate"},
      {"/pareto/objectives/0/metric", "nope", "/pareto/objectives/0/metric"},
      {"/pareto/constraints", 1, "/pareto/constraints"},
      {"/pareto/seed", 4294967296LL, "/pareto/seed"},
      {"/pareto/extra", 1, "/pareto/extra"},
      {"/tuning/free/1", "KP_tau", "/tuning/free/1"},
      {"/tuning/scenarios/0/simulation", json{{"dt", 0.0025}}, "/tuning/scenarios/0/simulation/duration"},
      {"/sensitivity/morris/levels", 5, "/sensitivity/morris/levels"},
      {"/pareto/weights/0", -1, "/pareto/weights"},
  };
  for (const Case& c : cases) {
    json doc = full_sections();
    doc[json::json_pointer(c.pointer)] = c.value;
    CAPTURE(c.pointer);
    CHECK_FALSE(section_schema_errors(doc).empty());
    bool thrown = false;
    try {
      parse_sections(doc);
    } catch (const ConfigError& e) {
      thrown = true;
      CHECK(e.where() == c.where);
      CHECK_MESSAGE(e.message().find(c.message_has) != std::string::npos, e.message());
    }
    CHECK_MESSAGE(thrown, "the parser took it");
  }
}

TEST_CASE("section keys: range words and membership agree (the one rule both sides use)") {
  const SectionKey& margin = tuning_keys().at("requirement_margin");
  CHECK(margin.range_text() == "in [0, 1)");
  CHECK(margin.in_range(0));
  CHECK_FALSE(margin.in_range(1));
  CHECK_FALSE(margin.in_range(std::nan("")));
  const SectionKey& decades = sensitivity_keys().at("sweep").at("decades");
  CHECK(decades.range_text() == "in (0, 4]");
  CHECK_FALSE(decades.in_range(0));
  CHECK(decades.in_range(4));
  CHECK(tuning_keys().at("seed").range_text() == "in [0, 9007199254740992]");
  CHECK_THROWS_AS((void)tuning_keys().at("no such key"), std::logic_error);
}
