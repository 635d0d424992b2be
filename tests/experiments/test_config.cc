// The configuration parser (docs/INTERFACE.md "Configuration file", docs/CONFIG.md):
// every error the parser and the range validators handle is reported as a
// ConfigError whose where() is the JSON pointer of the offending field; the
// documented defaults are applied; "base" merges key by key.
// GCC 12 at -O3 reports false -Warray-bounds positives inside libstdc++ where
// nlohmann::json initializer lists are inlined; they are noise here.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <unistd.h>
#include <vector>

#include "core/params.h"
#include "experiments/config/config.h"
#include "experiments/config/tuning_config.h"
#include "tests/support/fixtures.h"
#include "tests/support/process.h"

using namespace ddtune;
using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// A complete document without "base": every required key and nothing else.
json full_doc() {
  return {
      {"robot",
       {{"m_body", 27.0},
        {"m_wheel", 0.5},
        {"I_body", 0.732},
        {"I_wheel", 0.0025},
        {"I_wheel_diam", 0.0012},
        {"cg_offset", 0.05},
        {"wheel_radius", 0.0975},
        {"half_track", 0.164},
        {"gear_ratio", 53.0}}},
      {"motor", {{"R_a", 1.01}, {"L_a", 0.00088}, {"K_b", 0.12939}, {"K_t", 0.12939}, {"V_max", 12.0}}},
      {"controller", {{"K1", 0.03}, {"K2", 6.0}, {"K3", 10.0}, {"K4", 0.1}, {"KP_tau", 10.0}, {"KI_tau", 1.0}}},
      {"simulation", {{"duration", 5.0}}},
      {"target", {{"type", "stationary"}, {"position", {5.0, 5.0}}}},
  };
}

/// A "base": "paper" document with `patch` merged over it (RFC 7386, as
/// tests/support/fixtures.h does; a null in `patch` deletes a key).
json paper_doc(const json& patch = json::object()) {
  json doc = {{"base", "paper"},
              {"simulation", {{"dt", 0.001}, {"duration", 5.0}}},
              {"target", {{"type", "stationary"}, {"position", {5.0, 5.0}}}}};
  doc.merge_patch(patch);
  return doc;
}

/// `doc` with the value at JSON pointer `ptr` set to `v` (v may be null).
json with(json doc, const std::string& ptr, json v) {
  doc[json::json_pointer(ptr)] = std::move(v);
  return doc;
}

/// `doc` without the key at JSON pointer `ptr`.
json without(json doc, const std::string& ptr) {
  const json::json_pointer p(ptr);
  doc[p.parent_pointer()].erase(p.back());
  return doc;
}

/// `doc` with its target replaced by `target`.
json with_target(json doc, json target) {
  doc["target"] = std::move(target);
  return doc;
}

/// Parses `doc` as a configuration and returns the where() of the ConfigError
/// it throws; "(no error)" if it parses, "(not a ConfigError: ...)" if something
/// else is thrown.
std::string where_of(const json& doc, const std::filesystem::path& dir = ".") {
  try {
    (void)parse_config(resolve_base(doc, dir));
  } catch (const ConfigError& e) {
    return e.where();
  } catch (const std::exception& e) {
    return std::string("(not a ConfigError: ") + e.what() + ")";
  }
  return "(no error)";
}

/// The where() of the ConfigError thrown by parse_json_text.
std::string where_of_text(const std::string& text, const std::string& source) {
  try {
    (void)parse_json_text(text, source);
  } catch (const ConfigError& e) {
    return e.where();
  } catch (const std::exception& e) {
    return std::string("(not a ConfigError: ") + e.what() + ")";
  }
  return "(no error)";
}

/// The where() of the ConfigError thrown by load_config.
std::string where_of_file(const std::filesystem::path& path) {
  try {
    (void)load_config(path);
  } catch (const ConfigError& e) {
    return e.where();
  } catch (const std::exception& e) {
    return std::string("(not a ConfigError: ") + e.what() + ")";
  }
  return "(no error)";
}

Config parse(const json& doc, const std::filesystem::path& dir = ".") { return parse_config(resolve_base(doc, dir)); }

using test::TempDir;

const std::vector<std::string> kRobotRequired = {"m_body",    "m_wheel",      "I_body",     "I_wheel",   "I_wheel_diam",
                                                 "cg_offset", "wheel_radius", "half_track", "gear_ratio"};
const std::vector<std::string> kMotorRequired = {"R_a", "L_a", "K_b", "K_t", "V_max"};
const std::vector<std::string> kControllerRequired = {"K1", "K2", "K3", "K4", "KP_tau", "KI_tau"};

}  // namespace

// ------------------------------------------------------------------ sanity

TEST_CASE("config: the base-less test document and the paper document parse") {
  CHECK(where_of(full_doc()) == "(no error)");
  CHECK(where_of(paper_doc()) == "(no error)");
  CHECK_NOTHROW(test::paper_config(json::object()));  // not `{}`: that is null, and merge_patch(null) empties the document
}

TEST_CASE("config: ConfigError carries where and message separately") {
  try {
    (void)parse(with(paper_doc(), "/robot/m_body", -1.0));
    FAIL("no error thrown");
  } catch (const ConfigError& e) {
    CHECK(e.where() == "/robot/m_body");
    CHECK(e.message() == "must be > 0");
    CHECK(std::string(e.what()) == "/robot/m_body: must be > 0");
  }
}

// ------------------------------------------------------------------ required keys

TEST_CASE("config: each required robot key missing in a base-less document") {
  for (const auto& key : kRobotRequired) {
    CAPTURE(key);
    CHECK(where_of(without(full_doc(), "/robot/" + key)) == "/robot/" + key);
  }
}

TEST_CASE("config: each required motor key missing in a base-less document") {
  for (const auto& key : kMotorRequired) {
    CAPTURE(key);
    CHECK(where_of(without(full_doc(), "/motor/" + key)) == "/motor/" + key);
  }
}

TEST_CASE("config: each required controller key missing in a base-less document") {
  for (const auto& key : kControllerRequired) {
    CAPTURE(key);
    CHECK(where_of(without(full_doc(), "/controller/" + key)) == "/controller/" + key);
  }
}

TEST_CASE("config: simulation.duration, target, target.type and whole sections are required") {
  CHECK(where_of(without(full_doc(), "/simulation/duration")) == "/simulation/duration");
  CHECK(where_of(without(full_doc(), "/target/type")) == "/target/type");
  for (const char* section : {"robot", "motor", "controller", "simulation", "target"}) {
    CAPTURE(section);
    CHECK(where_of(without(full_doc(), std::string("/") + section)) == std::string("/") + section);
  }
  // The paper profile gives robot, motor and controller, but not these.
  CHECK(where_of(without(paper_doc(), "/simulation/duration")) == "/simulation/duration");
  CHECK(where_of(without(paper_doc(), "/target")) == "/target");
  CHECK(where_of(without(paper_doc(), "/simulation")) == "/simulation");
}

TEST_CASE("config: the optional robot and motor keys may be left out without a base") {
  // full_doc() has no viscous_friction, back_emf_through_gear, inductance,
  // informational motor keys, controller options, dt, initial_state, ...
  json doc = full_doc();
  CHECK_FALSE(doc["robot"].contains("viscous_friction"));
  CHECK_FALSE(doc["motor"].contains("back_emf_through_gear"));
  CHECK_FALSE(doc["motor"].contains("inductance"));
  CHECK(where_of(doc) == "(no error)");
}

// ------------------------------------------------------------------ unknown keys

TEST_CASE("config: unknown keys at the top level and in every section") {
  CHECK(where_of(with(paper_doc(), "/bogus", 1.0)) == "/bogus");
  CHECK(where_of(with(full_doc(), "/bogus", 1.0)) == "/bogus");
  for (const char* section : {"robot", "motor", "controller", "simulation", "target"}) {
    CAPTURE(section);
    const std::string ptr = std::string("/") + section + "/bogus";
    CHECK(where_of(with(paper_doc(), ptr, 1.0)) == ptr);
    CHECK(where_of(with(full_doc(), ptr, 1.0)) == ptr);
  }
  CHECK(where_of(with(paper_doc(), "/simulation/initial_state", {{"x", 1.0}, {"bogus", 1.0}})) ==
        "/simulation/initial_state/bogus");
  CHECK(where_of(with(paper_doc(), "/metrics", {{"from", 1.0}, {"bogus", 1.0}})) == "/metrics/bogus");
  CHECK(where_of(with(paper_doc(), "/metrics", {{"bogus", 1.0}})) == "/metrics/bogus");
}

TEST_CASE("config: typos are unknown keys, not silently ignored") {
  CHECK(where_of(with(paper_doc(), "/robot/m_bodyy", 27.0)) == "/robot/m_bodyy");
  CHECK(where_of(with(paper_doc(), "/motor/Inductance", true)) == "/motor/Inductance");
  CHECK(where_of(with(paper_doc(), "/controller/k1", 0.03)) == "/controller/k1");
  CHECK(where_of(with(paper_doc(), "/simulation/electrical_substeps", 2)) == "/simulation/electrical_substeps");
  CHECK(where_of(with(paper_doc(), "/simulation/initial_state", {{"theta", 1.0}})) ==
        "/simulation/initial_state/theta");
  // A key that belongs to another target type.
  CHECK(where_of(with(paper_doc(), "/target/speed", 1.0)) == "/target/speed");
}

TEST_CASE("config: an unknown key's pointer escapes / and ~") {
  CHECK(where_of(with(paper_doc(), "/robot", {{"a/b", 1.0}})) == "/robot/a~1b");
  CHECK(where_of(with(paper_doc(), "/robot", {{"a~b", 1.0}})) == "/robot/a~0b");
}

// ------------------------------------------------------------------ wrong types

TEST_CASE("config: a string where a number is expected") {
  CHECK(where_of(with(paper_doc(), "/robot/m_body", "27")) == "/robot/m_body");
  CHECK(where_of(with(paper_doc(), "/motor/V_max", "12")) == "/motor/V_max");
  CHECK(where_of(with(paper_doc(), "/controller/K1", "0.03")) == "/controller/K1");
  CHECK(where_of(with(paper_doc(), "/simulation/dt", "0.001")) == "/simulation/dt");
  CHECK(where_of(with(paper_doc(), "/simulation/duration", "5")) == "/simulation/duration");
  CHECK(where_of(with(paper_doc(), "/simulation/output_every", "10")) == "/simulation/output_every");
  CHECK(where_of(with(paper_doc(), "/simulation/substeps", "2")) == "/simulation/substeps");
  CHECK(where_of(with(paper_doc(), "/simulation/initial_state", {{"phi", "0"}})) == "/simulation/initial_state/phi");
  CHECK(where_of(with(paper_doc(), "/metrics", {{"from", "1"}})) == "/metrics/from");
  CHECK(where_of(with(paper_doc(), "/motor/rated_current", "2.85")) == "/motor/rated_current");
  CHECK(where_of(with(paper_doc(), "/robot/m_body", "NaN")) == "/robot/m_body");
  CHECK(where_of(with(paper_doc(), "/robot/m_body", "inf")) == "/robot/m_body");
}

TEST_CASE("config: other non-numbers where a number is expected") {
  CHECK(where_of(with(paper_doc(), "/robot/m_body", true)) == "/robot/m_body");
  CHECK(where_of(with(paper_doc(), "/robot/m_body", nullptr)) == "/robot/m_body");
  CHECK(where_of(with(paper_doc(), "/robot/m_body", json::array({27.0}))) == "/robot/m_body");
  CHECK(where_of(with(paper_doc(), "/robot/m_body", json::object())) == "/robot/m_body");
  CHECK(where_of(with(paper_doc(), "/controller/KI_tau", false)) == "/controller/KI_tau");
}

TEST_CASE("config: a number where a bool is expected") {
  CHECK(where_of(with(paper_doc(), "/motor/inductance", 1)) == "/motor/inductance");
  CHECK(where_of(with(paper_doc(), "/motor/back_emf_through_gear", 0)) == "/motor/back_emf_through_gear");
  CHECK(where_of(with(paper_doc(), "/motor/inductance", "true")) == "/motor/inductance");
  CHECK(where_of(with(paper_doc(), "/motor/inductance", nullptr)) == "/motor/inductance");
}

TEST_CASE("config: an integer where an enum string is expected") {
  CHECK(where_of(with(paper_doc(), "/controller/integrator_init", 0)) == "/controller/integrator_init");
  CHECK(where_of(with(paper_doc(), "/controller/anti_windup", 1)) == "/controller/anti_windup");
  CHECK(where_of(with(paper_doc(), "/controller/mode", 1)) == "/controller/mode");
  CHECK(where_of(with(paper_doc(), "/target/type", 0)) == "/target/type");
  CHECK(where_of(with(paper_doc(), "/controller/mode", true)) == "/controller/mode");
}

TEST_CASE("config: a section or document of the wrong type") {
  for (const char* section : {"robot", "motor", "controller", "simulation", "target", "metrics"}) {
    CAPTURE(section);
    const std::string ptr = std::string("/") + section;
    CHECK(where_of(with(paper_doc(), ptr, 5.0)) == ptr);
    CHECK(where_of(with(paper_doc(), ptr, json::array())) == ptr);
  }
  CHECK(where_of(with(paper_doc(), "/simulation/initial_state", json::array({0.0, 0.0}))) ==
        "/simulation/initial_state");
  CHECK(where_of(with(paper_doc(), "/description", 5)) == "/description");
  CHECK(where_of(json::array()) == "/");
  CHECK(where_of(json(5)) == "/");
}

TEST_CASE("config: wrong types inside arrays") {
  CHECK(where_of(with(paper_doc(), "/target/position", "5,5")) == "/target/position");
  CHECK(where_of(with(paper_doc(), "/target/position", {5.0, "5"})) == "/target/position/1");
  CHECK(where_of(with(paper_doc(), "/target/position", {nullptr, 5.0})) == "/target/position/0");
}

// ------------------------------------------------------------------ enums

TEST_CASE("config: each enum with an unknown value") {
  CHECK(where_of(with(paper_doc(), "/controller/integrator_init", "bogus")) == "/controller/integrator_init");
  CHECK(where_of(with(paper_doc(), "/controller/anti_windup", "bogus")) == "/controller/anti_windup");
  CHECK(where_of(with(paper_doc(), "/controller/mode", "bogus")) == "/controller/mode");
  CHECK(where_of(with(paper_doc(), "/target/type", "bogus")) == "/target/type");
  // Enum strings are case-sensitive.
  CHECK(where_of(with(paper_doc(), "/controller/integrator_init", "Zero")) == "/controller/integrator_init");
  CHECK(where_of(with(paper_doc(), "/controller/mode", "")) == "/controller/mode");
  CHECK(where_of(with(paper_doc(), "/target/type", "Stationary")) == "/target/type");
}

TEST_CASE("config: every documented enum value is accepted") {
  CHECK(parse(with(paper_doc(), "/controller/integrator_init", "zero")).scenario.controller.integrator_init ==
        IntegratorInit::kZero);
  CHECK(parse(with(paper_doc(), "/controller/integrator_init", "derivative_consistent"))
            .scenario.controller.integrator_init == IntegratorInit::kDerivativeConsistent);
  CHECK(parse(with(paper_doc(), "/controller/anti_windup", "none")).scenario.controller.anti_windup ==
        AntiWindup::kNone);
  CHECK(parse(with(paper_doc(), "/controller/anti_windup", "clamp")).scenario.controller.anti_windup ==
        AntiWindup::kClamp);
  CHECK(parse(with(paper_doc(), "/controller/anti_windup", "back_calculation")).scenario.controller.anti_windup ==
        AntiWindup::kBackCalculation);
  CHECK(parse(with(paper_doc(), "/controller/mode", "continuous")).scenario.controller.mode ==
        ControllerMode::kContinuous);
  CHECK(parse(with(paper_doc(), "/controller/mode", "sampled")).scenario.controller.mode == ControllerMode::kSampled);
}

// ------------------------------------------------------------------ non-finite numbers

TEST_CASE("config: non-finite numbers are errors at their field") {
  for (const char* ptr :
       {"/robot/m_body", "/robot/I_body", "/robot/cg_offset", "/robot/viscous_friction", "/motor/R_a", "/motor/L_a",
        "/motor/rated_torque", "/controller/K1", "/controller/KI_tau", "/controller/K_aw",
        "/controller/heading_gate_radius", "/controller/period", "/simulation/dt", "/simulation/duration",
        "/simulation/arrival_radius", "/simulation/initial_state/x", "/simulation/initial_state/omega",
        "/simulation/output_every", "/simulation/substeps", "/metrics/from"}) {
    CAPTURE(ptr);
    CHECK(where_of(with(paper_doc(), ptr, kNaN)) == ptr);
    CHECK(where_of(with(paper_doc(), ptr, kInf)) == ptr);
    CHECK(where_of(with(paper_doc(), ptr, -kInf)) == ptr);
  }
  CHECK(where_of(with(paper_doc(), "/target/position", {kNaN, 0.0})) == "/target/position/0");
  CHECK(where_of(with(paper_doc(), "/target/position", {0.0, kInf})) == "/target/position/1");
  CHECK(where_of(with_target(paper_doc(), {{"type", "line"}, {"speed", kNaN}})) == "/target/speed");
  CHECK(where_of(with_target(paper_doc(), {{"type", "sine"}, {"amplitude", 1.0}, {"omega", kInf}})) ==
        "/target/omega");
}

TEST_CASE("config: a number too large for a double in JSON text is a ConfigError") {
  // JSON has no NaN or infinity; the only way to write a non-finite number in
  // a file is an overflowing literal. It must be a bad input (ConfigError),
  // not some other exception.
  CHECK(where_of_text(R"({"robot": {"m_body": 1e999}})", "cfg.json") == "cfg.json");
  CHECK(where_of_text(R"({"robot": {"m_body": -1e999}})", "cfg.json") == "cfg.json");
}

// ------------------------------------------------------------------ ranges

TEST_CASE("config: masses, radii, dt, duration, V_max, R_a and the other positive parameters must be > 0") {
  for (const char* ptr :
       {"/robot/m_body", "/robot/m_wheel", "/robot/wheel_radius", "/robot/half_track", "/robot/gear_ratio",
        "/motor/R_a", "/motor/K_b", "/motor/K_t", "/motor/V_max", "/simulation/dt", "/simulation/duration",
        "/simulation/arrival_radius"}) {
    CAPTURE(ptr);
    CHECK(where_of(with(paper_doc(), ptr, 0.0)) == ptr);
    CHECK(where_of(with(paper_doc(), ptr, -1.0)) == ptr);
    CHECK(where_of(with(full_doc(), ptr, -1.0)) == ptr);
  }
}

TEST_CASE("config: inertias, cg_offset, friction and the other non-negative parameters must be >= 0") {
  for (const char* ptr : {"/robot/I_body", "/robot/I_wheel", "/robot/I_wheel_diam", "/robot/cg_offset",
                          "/robot/viscous_friction", "/motor/L_a", "/controller/heading_gate_radius",
                          "/controller/period", "/metrics/from"}) {
    CAPTURE(ptr);
    CHECK(where_of(with(paper_doc(), ptr, -1e-9)) == ptr);
    CHECK(where_of(with(paper_doc(), ptr, 0.0)) == "(no error)");
  }
}

TEST_CASE("config: the informational motor keys must be > 0") {
  for (const char* ptr : {"/motor/rated_current", "/motor/stall_current", "/motor/rated_torque",
                          "/motor/no_load_speed_rpm"}) {
    CAPTURE(ptr);
    CHECK(where_of(with(paper_doc(), ptr, 0.0)) == ptr);
    CHECK(where_of(with(paper_doc(), ptr, -2.0)) == ptr);
    CHECK(where_of(with(full_doc(), ptr, 3.0)) == "(no error)");
  }
}

TEST_CASE("config: L_a = 0 is an error with inductance true, allowed without") {
  CHECK(where_of(with(with(paper_doc(), "/motor/L_a", 0.0), "/motor/inductance", true)) == "/motor/L_a");
  CHECK(where_of(with(with(full_doc(), "/motor/L_a", 0.0), "/motor/inductance", true)) == "/motor/L_a");
  CHECK(where_of(with(with(paper_doc(), "/motor/L_a", 0.0), "/motor/inductance", false)) == "(no error)");
  CHECK(where_of(with(paper_doc(), "/motor/inductance", true)) == "(no error)");
}

TEST_CASE("config: the step count round(duration / dt) is at most 1e9 and at least 10") {
  json doc = with(paper_doc(), "/simulation/dt", 1e-3);
  CHECK(where_of(with(doc, "/simulation/duration", 1e6)) == "(no error)");  // exactly 1e9 steps
  CHECK(where_of(with(doc, "/simulation/duration", 1e6 + 1.0)) == "/simulation/duration");
  CHECK(where_of(with(doc, "/simulation/duration", 1e7)) == "/simulation/duration");
  CHECK(where_of(with(with(doc, "/simulation/dt", 1e-9), "/simulation/duration", 2.0)) == "/simulation/duration");
  // Fewer than ten steps (issue 23: a dt longer than the duration ran past it): dt at most duration / 10.
  CHECK(where_of(with(doc, "/simulation/duration", 4e-4)) == "/simulation/dt");
  CHECK(where_of(with(doc, "/simulation/duration", 1e-3)) == "/simulation/dt");
  json ideal = doc;
  ideal["deployment"] = "ideal";
  CHECK(where_of(with(ideal, "/simulation/duration", 1e-3)) == "/simulation/dt");
  CHECK(where_of(with(ideal, "/simulation/duration", 9e-3)) == "/simulation/dt");
  // Ten steps; 10 ms also holds two periods of the default deployment.
  CHECK(where_of(with(ideal, "/simulation/duration", 1e-2)) == "(no error)");
  CHECK(where_of(with(doc, "/simulation/duration", 1e-2)) == "(no error)");
}

TEST_CASE("config: output_every must be a whole number >= 1") {
  CHECK(where_of(with(paper_doc(), "/simulation/output_every", 0)) == "/simulation/output_every");
  CHECK(where_of(with(paper_doc(), "/simulation/output_every", 1.5)) == "/simulation/output_every");
  CHECK(where_of(with(paper_doc(), "/simulation/output_every", -3)) == "/simulation/output_every");
  CHECK(where_of(with(paper_doc(), "/simulation/output_every", 1e12)) == "/simulation/output_every");
  CHECK(parse(with(paper_doc(), "/simulation/output_every", 1)).scenario.sim.output_every == 1);
  CHECK(parse(with(paper_doc(), "/simulation/output_every", 10.0)).scenario.sim.output_every == 10);
}

TEST_CASE("config: simulation.substeps is a whole number in [0, 1000]") {
  CHECK(where_of(with(paper_doc(), "/simulation/substeps", -1)) == "/simulation/substeps");
  CHECK(where_of(with(paper_doc(), "/simulation/substeps", 1001)) == "/simulation/substeps");
  CHECK(where_of(with(paper_doc(), "/simulation/substeps", 2.5)) == "/simulation/substeps");
  CHECK(parse(with(paper_doc(), "/simulation/substeps", 0)).scenario.sim.electrical_substeps == 0);
  CHECK(parse(with(paper_doc(), "/simulation/substeps", 1000)).scenario.sim.electrical_substeps == 1000);
  CHECK(parse(with(paper_doc(), "/simulation/substeps", 4)).scenario.sim.electrical_substeps == 4);
}

TEST_CASE("config: validate(SimOptions) names the substeps field by its configuration key") {
  // The parser range-checks "substeps" itself, but the core validator must
  // name the same field (the key in the file is "substeps"); the I/O layer
  // renders its path as the JSON pointer.
  Config cfg = parse(paper_doc());
  cfg.scenario.sim.electrical_substeps = -1;
  const auto err = validate(cfg.scenario.sim);
  REQUIRE(err.has_value());
  CHECK(json_pointer(err->path) == "/simulation/substeps");
}

TEST_CASE("config: a sampled period must be a whole multiple of dt") {
  const json sampled = with(with(paper_doc(), "/controller/mode", "sampled"), "/simulation/dt", 0.001);
  CHECK(where_of(with(sampled, "/controller/period", 0.0015)) == "/controller/period");
  CHECK(where_of(with(sampled, "/controller/period", 0.0005)) == "/controller/period");
  CHECK(where_of(with(sampled, "/controller/period", 0.0100001)) == "/controller/period");
  CHECK(where_of(with(sampled, "/controller/period", -0.001)) == "/controller/period");
  CHECK(where_of(with(sampled, "/controller/period", 0.001)) == "(no error)");
  CHECK(where_of(with(sampled, "/controller/period", 0.003)) == "(no error)");  // 0.003 / 0.001 = 2.9999999999999996
  CHECK(where_of(with(sampled, "/controller/period", 0.02)) == "(no error)");
  CHECK(where_of(with(sampled, "/controller/period", 0.0)) == "(no error)");  // 0 = dt
  CHECK(where_of(sampled) == "(no error)");
}

TEST_CASE("config: metrics.from must be in [0, duration)") {
  CHECK(where_of(with(paper_doc(), "/metrics", {{"from", -1.0}})) == "/metrics/from");
  CHECK(where_of(with(paper_doc(), "/metrics", {{"from", 5.0}})) == "/metrics/from");
  CHECK(where_of(with(paper_doc(), "/metrics", {{"from", 6.0}})) == "/metrics/from");
  CHECK(parse(with(paper_doc(), "/metrics", {{"from", 2.0}})).scenario.sim.metrics_from == 2.0);
  CHECK(where_of(with(paper_doc(), "/metrics", json::object())) == "(no error)");
}

TEST_CASE("config: the gains and K_aw may have any finite value") {
  CHECK(where_of(with(paper_doc(), "/controller/K1", -1.0)) == "(no error)");
  CHECK(where_of(with(paper_doc(), "/controller/KI_tau", 0.0)) == "(no error)");
  CHECK(where_of(with(paper_doc(), "/controller/K_aw", -2.0)) == "(no error)");
}

// ------------------------------------------------------------------ targets

TEST_CASE("config: stationary target parameters") {
  const json d = paper_doc();
  CHECK(where_of(with_target(d, {{"type", "stationary"}})) == "/target/position");
  CHECK(where_of(with_target(d, {{"type", "stationary"}, {"position", {1.0}}})) == "/target/position");
  CHECK(where_of(with_target(d, {{"type", "stationary"}, {"position", {1.0, 2.0, 3.0}}})) == "/target/position");
  CHECK(where_of(with_target(d, {{"type", "stationary"}, {"position", json::array()}})) == "/target/position");
  CHECK(where_of(with_target(d, {{"type", "stationary"}, {"position", 1.0}})) == "/target/position");
  CHECK(where_of(with_target(d, {{"type", "stationary"}, {"position", {1.0, 2.0}}, {"heading", 0.0}})) ==
        "/target/heading");
}

TEST_CASE("config: line target parameters") {
  const json d = paper_doc();
  CHECK(where_of(with_target(d, {{"type", "line"}})) == "/target/speed");
  CHECK(where_of(with_target(d, {{"type", "line"}, {"speed", -0.1}})) == "/target/speed");
  CHECK(where_of(with_target(d, {{"type", "line"}, {"speed", 1.0}, {"start", {1.0}}})) == "/target/start");
  CHECK(where_of(with_target(d, {{"type", "line"}, {"speed", 1.0}, {"start", {1.0, 2.0, 3.0}}})) == "/target/start");
  CHECK(where_of(with_target(d, {{"type", "line"}, {"speed", 1.0}, {"heading", "north"}})) == "/target/heading");
  CHECK(where_of(with_target(d, {{"type", "line"}, {"speed", 1.0}, {"position", {1.0, 2.0}}})) ==
        "/target/position");
  CHECK(where_of(with_target(d, {{"type", "line"}, {"speed", 0.0}})) == "(no error)");
}

TEST_CASE("config: circle target parameters") {
  const json d = paper_doc();
  const json ok = {{"type", "circle"}, {"center", {0.0, 0.0}}, {"radius", 2.0}, {"rate", 0.5}};
  CHECK(where_of(with_target(d, ok)) == "(no error)");
  CHECK(where_of(with_target(d, without(ok, "/center"))) == "/target/center");
  CHECK(where_of(with_target(d, without(ok, "/radius"))) == "/target/radius");
  CHECK(where_of(with_target(d, without(ok, "/rate"))) == "/target/rate");
  CHECK(where_of(with_target(d, with(ok, "/radius", 0.0))) == "/target/radius");
  CHECK(where_of(with_target(d, with(ok, "/radius", -1.0))) == "/target/radius");
  CHECK(where_of(with_target(d, with(ok, "/center", {0.0}))) == "/target/center");
  CHECK(where_of(with_target(d, with(ok, "/phase", "0"))) == "/target/phase");
  CHECK(where_of(with_target(d, with(ok, "/speed", 1.0))) == "/target/speed");
  CHECK(where_of(with_target(d, with(ok, "/rate", -0.5))) == "(no error)");  // clockwise
}

TEST_CASE("config: sine target parameters") {
  const json d = paper_doc();
  const json ok = {{"type", "sine"}, {"amplitude", 5.0}, {"omega", 0.6283185307179586}};
  CHECK(where_of(with_target(d, ok)) == "(no error)");
  CHECK(where_of(with_target(d, without(ok, "/amplitude"))) == "/target/amplitude");
  CHECK(where_of(with_target(d, without(ok, "/omega"))) == "/target/omega");
  CHECK(where_of(with_target(d, with(ok, "/x_speed", "1"))) == "/target/x_speed");
  CHECK(where_of(with_target(d, with(ok, "/x0", true))) == "/target/x0");
  CHECK(where_of(with_target(d, with(ok, "/y0", nullptr))) == "/target/y0");
  CHECK(where_of(with_target(d, with(ok, "/phase", json::array()))) == "/target/phase");
  CHECK(where_of(with_target(d, with(ok, "/speed", 1.0))) == "/target/speed");
}

TEST_CASE("config: polyline target parameters") {
  const json d = paper_doc();
  const json ok = {{"type", "polyline"}, {"waypoints", {{0.0, 0.0}, {1.0, 0.0}, {1.0, 1.0}}}, {"speed", 0.5}};
  CHECK(where_of(with_target(d, ok)) == "(no error)");
  CHECK(where_of(with_target(d, without(ok, "/waypoints"))) == "/target/waypoints");
  CHECK(where_of(with_target(d, without(ok, "/speed"))) == "/target/speed");
  CHECK(where_of(with_target(d, with(ok, "/speed", -0.5))) == "/target/speed");
  CHECK(where_of(with_target(d, with(ok, "/waypoints", json::array()))) == "/target/waypoints");
  CHECK(where_of(with_target(d, with(ok, "/waypoints", 3.0))) == "/target/waypoints");
  CHECK(where_of(with_target(d, with(ok, "/waypoints", {{"x", 1.0}}))) == "/target/waypoints");
  CHECK(where_of(with_target(d, with(ok, "/waypoints/1", {1.0}))) == "/target/waypoints/1");
  CHECK(where_of(with_target(d, with(ok, "/waypoints/1", {1.0, 2.0, 3.0}))) == "/target/waypoints/1");
  CHECK(where_of(with_target(d, with(ok, "/waypoints/2", "1,1"))) == "/target/waypoints/2");
  CHECK(where_of(with_target(d, with(ok, "/waypoints/0", {0.0, "0"}))) == "/target/waypoints/0");
  CHECK(where_of(with_target(d, with(ok, "/waypoints/2", {kNaN, 1.0}))) == "/target/waypoints/2");
  CHECK(where_of(with_target(d, with(ok, "/waypoints/1", {1.0, kInf}))) == "/target/waypoints/1");
  CHECK(where_of(with_target(d, with(ok, "/heading", 0.0))) == "/target/heading");
}

TEST_CASE("config: zigzag target parameters") {
  const json d = paper_doc();
  const json ok = {{"type", "zigzag"},   {"seed", 1},         {"segments", 6},
                   {"segment_length", {2.0, 4.0}}, {"turn", {0.5, 1.2}}, {"speed", 0.5}};
  CHECK(where_of(with_target(d, ok)) == "(no error)");
  for (const char* key : {"seed", "segments", "segment_length", "turn", "speed"}) {
    CAPTURE(key);
    CHECK(where_of(with_target(d, without(ok, std::string("/") + key))) == std::string("/target/") + key);
  }
  CHECK(where_of(with_target(d, with(ok, "/segment_length", {4.0, 2.0}))) == "/target/segment_length");
  CHECK(where_of(with_target(d, with(ok, "/segment_length", {0.0, 2.0}))) == "/target/segment_length");
  CHECK(where_of(with_target(d, with(ok, "/segment_length", {-1.0, 2.0}))) == "/target/segment_length");
  CHECK(where_of(with_target(d, with(ok, "/segment_length", {2.0}))) == "/target/segment_length");
  CHECK(where_of(with_target(d, with(ok, "/segment_length", {1.0, 2.0, 3.0}))) == "/target/segment_length");
  CHECK(where_of(with_target(d, with(ok, "/segment_length", {2.0, 2.0}))) == "(no error)");
  CHECK(where_of(with_target(d, with(ok, "/turn", {1.2, 0.5}))) == "/target/turn");
  CHECK(where_of(with_target(d, with(ok, "/turn", {-0.1, 0.5}))) == "/target/turn");
  CHECK(where_of(with_target(d, with(ok, "/turn", {0.5, 4.0}))) == "/target/turn");
  CHECK(where_of(with_target(d, with(ok, "/turn", {0.5}))) == "/target/turn");
  CHECK(where_of(with_target(d, with(ok, "/speed", -0.5))) == "/target/speed");
  CHECK(where_of(with_target(d, with(ok, "/seed", -1))) == "/target/seed");
  CHECK(where_of(with_target(d, with(ok, "/seed", 1.5))) == "/target/seed");
  CHECK(where_of(with_target(d, with(ok, "/seed", "1"))) == "/target/seed");
  CHECK(where_of(with_target(d, with(ok, "/segments", 0))) == "/target/segments");
  CHECK(where_of(with_target(d, with(ok, "/segments", 2.5))) == "/target/segments");
  CHECK(where_of(with_target(d, with(ok, "/segments", 100001))) == "/target/segments");
  CHECK(where_of(with_target(d, with(ok, "/segments", "6"))) == "/target/segments");
  CHECK(where_of(with_target(d, with(ok, "/start", {1.0}))) == "/target/start");
  CHECK(where_of(with_target(d, with(ok, "/heading", "0"))) == "/target/heading");
  CHECK(where_of(with_target(d, with(ok, "/waypoints", {{0.0, 0.0}}))) == "/target/waypoints");
  CHECK(where_of(with_target(d, with(with(ok, "/start", {1.0, 2.0}), "/heading", 0.5))) == "(no error)");
}

// ------------------------------------------------------------------ base

TEST_CASE("config: an unknown base profile name and a base of the wrong type") {
  CHECK(where_of(with(paper_doc(), "/base", "no_such_robot")) == "/base");
  CHECK(where_of(with(paper_doc(), "/base", "")) == "/base");
  CHECK(where_of(with(paper_doc(), "/base", "Paper")) == "/base");
  CHECK(where_of(with(paper_doc(), "/base", 5)) == "/base");
  CHECK(where_of(with(paper_doc(), "/base", true)) == "/base");
  CHECK(where_of(with(paper_doc(), "/base", json::array({"paper"}))) == "/base");
  CHECK(where_of(with(paper_doc(), "/base", {{"name", "paper"}})) == "/base");
  CHECK(where_of(with(paper_doc(), "/base", nullptr)) == "/base");
}

TEST_CASE("config: a base file that is missing, malformed or nests too deep") {
  TempDir tmp("config_base_files");
  CHECK(where_of(with(paper_doc(), "/base", "missing.json"), tmp.path) == (tmp.path / "missing.json").string());
  tmp.write("broken.json", R"({"robot": {"m_body": 27)");
  CHECK(where_of(with(paper_doc(), "/base", "broken.json"), tmp.path) == (tmp.path / "broken.json").string());
  tmp.write("loop.json", R"({"base": "loop.json"})");
  CHECK(where_of(with(paper_doc(), "/base", "loop.json"), tmp.path) == "/base");
  tmp.write("array.json", R"([1, 2])");
  CHECK(where_of(with(paper_doc(), "/base", "array.json"), tmp.path) == "/");
}

TEST_CASE("config: a base file is resolved relative to the file that names it") {
  TempDir tmp("config_base_relative");
  tmp.write("sub/a.json", R"({"base": "b.json", "robot": {"m_body": 31}})");
  tmp.write("sub/b.json", R"({"base": "paper", "motor": {"V_max": 24}, "robot": {"m_body": 29, "m_wheel": 0.7}})");
  const Config cfg = parse(with(paper_doc(), "/base", "sub/a.json"), tmp.path);
  CHECK(cfg.scenario.robot.m_body == 31.0);      // a.json over b.json
  CHECK(cfg.scenario.robot.m_wheel == 0.7);      // b.json over paper
  CHECK(cfg.scenario.motor.V_max == 24.0);       // b.json over paper
  CHECK(cfg.scenario.robot.half_track == 0.164);  // paper
  CHECK(cfg.gains.K2 == 6.0);                    // paper
  // An absolute path works from anywhere.
  const Config abs = parse(with(paper_doc(), "/base", (tmp.path / "sub" / "b.json").string()), "/");
  CHECK(abs.scenario.robot.m_body == 29.0);
}

TEST_CASE("config: every bundled robot profile and paper experiment is a valid base") {
  REQUIRE_FALSE(bundled_profiles().empty());
  bool has_paper = false;
  for (const auto& profile : bundled_profiles()) {
    const std::string& name = profile.first;  // not a structured binding: CAPTURE's lambda captures it
    const std::string& text = profile.second;
    CAPTURE(name);
    CHECK(where_of_text(text, name) == "(no error)");  // every bundled file is valid JSON
    // Robot profiles (experiments/robots/NAME.json, keyed NAME) give no
    // simulation or target: add them. The paper's experiments (paper/NAME)
    // are complete. Other bundled files (e.g. tuning fragments) are not
    // configurations by themselves.
    const bool robot = name.find('/') == std::string::npos;
    if (!robot && name.rfind("paper/", 0) != 0) continue;
    has_paper = has_paper || name == "paper";
    json doc = {{"base", name}};
    const json resolved = resolve_base(doc, ".");
    if (!resolved.contains("simulation")) doc["simulation"] = {{"duration", 5.0}};
    if (!resolved.contains("target")) doc["target"] = {{"type", "stationary"}, {"position", {5.0, 5.0}}};
    if (!resolved.contains("controller")) {
      // A robot-only profile (e.g. example_heavy) is for `tune`: the tuning defaults complete it.
      CHECK_NOTHROW(tuning_config_from(doc, "."));
      continue;
    }
    CHECK(where_of(doc) == "(no error)");
  }
  CHECK(has_paper);
}

TEST_CASE("config: \"base\": \"paper\" lets a user override only one field") {
  const Config paper = parse(paper_doc());
  const Config cfg = parse(paper_doc({{"robot", {{"m_body", 30.0}}}}));
  CHECK(cfg.scenario.robot.m_body == 30.0);
  CHECK(cfg.scenario.robot.m_wheel == paper.scenario.robot.m_wheel);
  CHECK(cfg.scenario.robot.I_body == paper.scenario.robot.I_body);
  CHECK(cfg.scenario.robot.I_wheel == paper.scenario.robot.I_wheel);
  CHECK(cfg.scenario.robot.I_wheel_diam == paper.scenario.robot.I_wheel_diam);
  CHECK(cfg.scenario.robot.cg_offset == paper.scenario.robot.cg_offset);
  CHECK(cfg.scenario.robot.wheel_radius == paper.scenario.robot.wheel_radius);
  CHECK(cfg.scenario.robot.half_track == paper.scenario.robot.half_track);
  CHECK(cfg.scenario.robot.gear_ratio == paper.scenario.robot.gear_ratio);
  CHECK(cfg.scenario.motor.back_emf_through_gear == false);  // the paper profile's choice survives
  CHECK(cfg.scenario.motor.K_b == paper.scenario.motor.K_b);
  for (int i = 0; i < Gains::kSize; ++i) CHECK(cfg.gains[i] == paper.gains[i]);
  CHECK(cfg.resolved["robot"]["m_body"] == 30.0);
  CHECK_FALSE(cfg.resolved.contains("base"));

  // The paper profile's values (docs/MODEL.md section 1).
  CHECK(paper.scenario.robot.m_body == 27.0);
  CHECK(paper.scenario.robot.gear_ratio == 53.0);
  CHECK(paper.scenario.motor.R_a == 1.01);
  CHECK(paper.scenario.motor.L_a == 0.00088);
  CHECK(paper.scenario.motor.V_max == 12.0);
  CHECK(paper.gains.K1 == 0.03);
  CHECK(paper.gains.K4 == 0.1);

  // One gain, one motor option.
  CHECK(parse(paper_doc({{"controller", {{"K1", 0.5}}}})).gains.K1 == 0.5);
  CHECK(parse(paper_doc({{"controller", {{"K1", 0.5}}}})).gains.K2 == 6.0);
  CHECK(parse(paper_doc({{"motor", {{"inductance", true}}}})).scenario.motor.inductance == true);
}

// ------------------------------------------------------------------ defaults

TEST_CASE("config: defaults documented in docs/MODEL.md are applied") {
  const Config cfg = parse(full_doc());
  const Scenario& sc = cfg.scenario;
  CHECK(sc.controller.heading_gate_radius == 0.01);
  CHECK(sc.sim.dt == 1e-3);
  CHECK(sc.sim.arrival_radius == 0.01);
  CHECK(sc.motor.back_emf_through_gear == true);  // without base: the physical gearbox
  CHECK(sc.motor.inductance == false);
  CHECK(sc.robot.viscous_friction == 0.0);
  CHECK(sc.controller.integrator_init == IntegratorInit::kZero);
  CHECK(sc.controller.anti_windup == AntiWindup::kNone);
  CHECK(sc.controller.K_aw == 1.0);
  // No deployment and no controller.mode: the default deployment (docs/CONFIG.md),
  // a 200 Hz loop one period late with odometry noise and no current limit.
  CHECK(cfg.deployment_source == "default");
  REQUIRE(sc.deployment);
  CHECK(*sc.deployment == Deployment{});
  CHECK(sc.deployment->rate_hz == 200);
  CHECK(sc.deployment->latency_s == 0.005);
  CHECK(sc.deployment->noise_position == 0.002);
  CHECK(sc.deployment->noise_heading == 0.005);
  CHECK(sc.deployment->noise_speed == 0.01);
  CHECK(sc.deployment->noise_yaw_rate == 0.02);
  CHECK(sc.deployment->current_limit == 0);
  CHECK(sc.controller.mode == ControllerMode::kSampled);
  CHECK(sc.controller.period == 0.005);
  // "ideal": the continuous controller of MODEL.md section 6.
  json ideal = full_doc();
  ideal["deployment"] = "ideal";
  const Config ci = parse(ideal);
  CHECK_FALSE(ci.scenario.deployment);
  CHECK(ci.scenario.controller.mode == ControllerMode::kContinuous);
  CHECK(ci.scenario.controller.period == 0.0);
  CHECK(sc.sim.output_every == 1);
  CHECK(sc.sim.electrical_substeps == 0);
  CHECK(sc.sim.metrics_from == 0.0);
  CHECK(sc.sim.initial_state.x == 0.0);
  CHECK(sc.sim.initial_state.y == 0.0);
  CHECK(sc.sim.initial_state.phi == 0.0);
  CHECK(sc.sim.initial_state.v == 0.0);
  CHECK(sc.sim.initial_state.omega == 0.0);
  CHECK(sc.sim.duration == 5.0);
  CHECK(cfg.target_type == "stationary");
  CHECK(cfg.description.empty());
  CHECK(cfg.tuning.is_null());
  CHECK(cfg.sensitivity.is_null());

  // An initial_state with only some keys: the others are 0.
  const Config part = parse(with(full_doc(), "/simulation/initial_state", {{"phi", 0.5}}));
  CHECK(part.scenario.sim.initial_state.phi == 0.5);
  CHECK(part.scenario.sim.initial_state.x == 0.0);
  CHECK(part.scenario.sim.initial_state.v == 0.0);
}

TEST_CASE("config: target parameter defaults") {
  const Config line = parse(with_target(full_doc(), {{"type", "line"}, {"speed", 0.5}}));
  REQUIRE(std::holds_alternative<LineTarget>(line.scenario.target));
  const auto& l = std::get<LineTarget>(line.scenario.target);
  CHECK(l.start == Vec2{0, 0});
  CHECK(l.heading == 0.0);
  CHECK(l.speed == 0.5);

  const Config circle =
      parse(with_target(full_doc(), {{"type", "circle"}, {"center", {1.0, 2.0}}, {"radius", 3.0}, {"rate", 0.2}}));
  REQUIRE(std::holds_alternative<CircleTarget>(circle.scenario.target));
  CHECK(std::get<CircleTarget>(circle.scenario.target).phase == 0.0);

  const Config sine = parse(with_target(full_doc(), {{"type", "sine"}, {"amplitude", 5.0}, {"omega", 0.6}}));
  REQUIRE(std::holds_alternative<SineTarget>(sine.scenario.target));
  const auto& s = std::get<SineTarget>(sine.scenario.target);
  CHECK(s.x_speed == 1.0);
  CHECK(s.phase == 0.0);
  CHECK(s.x0 == 0.0);
  CHECK(s.y0 == 0.0);

  const Config zig = parse(with_target(full_doc(), {{"type", "zigzag"},
                                                     {"seed", 7},
                                                     {"segments", 4},
                                                     {"segment_length", {2.0, 4.0}},
                                                     {"turn", {0.5, 1.2}},
                                                     {"speed", 0.5}}));
  CHECK(zig.target_type == "zigzag");
  REQUIRE(std::holds_alternative<PolylineTarget>(zig.scenario.target));
  const auto& pl = std::get<PolylineTarget>(zig.scenario.target);
  CHECK(pl.waypoints().front() == Vec2{0, 0});  // start defaults to the origin
  CHECK(pl.speed() == 0.5);
}

TEST_CASE("config: description, tuning and sensitivity are passed through") {
  json doc = full_doc();
  doc["description"] = "a test robot";
  doc["tuning"] = {{"anything", {1, 2, 3}}};
  doc["sensitivity"] = {{"gains", {"K1"}}};
  const Config cfg = parse(doc);
  CHECK(cfg.description == "a test robot");
  CHECK(cfg.tuning == json({{"anything", {1, 2, 3}}}));
  CHECK(cfg.sensitivity == json({{"gains", {"K1"}}}));
}

// ------------------------------------------------------------------ JSON text and files

TEST_CASE("config: malformed JSON text is a ConfigError at its source name") {
  CHECK(where_of_text(R"({"robot": {"m_body": -1})", "my.json") == "my.json");
  CHECK(where_of_text("", "empty.json") == "empty.json");
  CHECK(where_of_text(R"({"robot": {"m_body": NaN}})", "nan.json") == "nan.json");
  CHECK(where_of_text(R"({"a": 1,})", "trailing comma") == "trailing comma");
  CHECK(where_of_text(R"({"a": 1} x)", "src") == "src");
  CHECK(where_of_text(R"({'a': 1})", "src") == "src");
  CHECK(where_of_text(R"({"a": 1})", "src") == "(no error)");
  try {
    (void)parse_json_text("{", "my.json");
  } catch (const ConfigError& e) {
    CHECK(e.message().rfind("malformed JSON", 0) == 0);
    CHECK(e.message().find('\n') == std::string::npos);
  }
}

TEST_CASE("config: load_config reports the file for a missing or malformed file, the pointer otherwise") {
  TempDir tmp("config_load_config");
  CHECK(where_of_file(tmp.path / "missing.json") == (tmp.path / "missing.json").string());
  tmp.write("broken.json", R"({"robot": {"m_body": -1})");
  CHECK(where_of_file(tmp.path / "broken.json") == (tmp.path / "broken.json").string());
  tmp.write("bad.json", paper_doc({{"robot", {{"m_body", -1.0}}}}).dump());
  CHECK(where_of_file(tmp.path / "bad.json") == "/robot/m_body");
  tmp.write("good.json", paper_doc().dump());
  CHECK(where_of_file(tmp.path / "good.json") == "(no error)");
}

TEST_CASE("config: a bad deployment is refused at its field, and must agree with controller.mode") {
  const json doc = with(paper_doc(), "/deployment", json::object());
  CHECK(where_of(doc) == "(no error)");
  CHECK(where_of(with(doc, "/deployment/rate_hz", 0)) == "/deployment/rate_hz");
  CHECK(where_of(with(doc, "/deployment/rate_hz", -50)) == "/deployment/rate_hz");
  CHECK(where_of(with(doc, "/deployment/rate_hz", 300)) == "/deployment/rate_hz");  // 3.33 ms is not a whole number of 1 ms steps
  CHECK(where_of(with(doc, "/deployment/rate_hz", "200")) == "/deployment/rate_hz");
  CHECK(where_of(with(doc, "/deployment/latency_s", -0.001)) == "/deployment/latency_s");
  CHECK(where_of(with(doc, "/deployment/latency_s", 0.0025)) == "/deployment/latency_s");  // not a whole number of steps
  CHECK(where_of(with(doc, "/deployment/latency_s", 1.0)) == "/deployment/latency_s");     // 200 periods
  CHECK(where_of(with(doc, "/deployment/latency_s", 0.007)) == "(no error)");              // 1.4 periods: fine
  CHECK(where_of(with(doc, "/deployment/noise/position", -1e-3)) == "/deployment/noise/position");
  CHECK(where_of(with(doc, "/deployment/noise/yaw_rate", -0.1)) == "/deployment/noise/yaw_rate");
  CHECK(where_of(with(doc, "/deployment/noise/bogus", 0.1)) == "/deployment/noise/bogus");
  CHECK(where_of(with(doc, "/deployment/current_limit", 0)) == "/deployment/current_limit");
  CHECK(where_of(with(doc, "/deployment/current_limit", -3)) == "/deployment/current_limit");
  CHECK(where_of(with(doc, "/deployment/current_limit", 5)) == "(no error)");
  CHECK(where_of(with(doc, "/deployment/bogus", 1)) == "/deployment/bogus");
  CHECK(where_of(with(paper_doc(), "/deployment", "real")) == "/deployment");
  CHECK(where_of(with(paper_doc(), "/deployment", 3)) == "/deployment");
  // The deployment samples the controller: controller.mode must not disagree.
  CHECK(where_of(with(doc, "/controller/mode", "continuous")) == "/controller/mode");
  CHECK(where_of(with(doc, "/controller/mode", "sampled")) == "(no error)");
  CHECK(where_of(with(with(doc, "/controller/mode", "sampled"), "/controller/period", 0.01)) == "/controller/period");
  CHECK(where_of(with(with(doc, "/controller/mode", "sampled"), "/controller/period", 0.005)) == "(no error)");
  CHECK(where_of(with(with(paper_doc(), "/deployment", "ideal"), "/controller/mode", "sampled")) == "/controller/mode");
  // The default deployment's period must fit dt: the error says where it came from.
  CHECK(where_of(with(paper_doc(), "/simulation/dt", 0.002)) == "/simulation/dt");
  CHECK(where_of(with(with(paper_doc(), "/simulation/dt", 0.002), "/deployment", "ideal")) == "(no error)");
  // latency_s defaults to one period of the given rate.
  const Config c50 = parse_config(resolve_base(with(doc, "/deployment/rate_hz", 50), "."));
  REQUIRE(c50.scenario.deployment);
  CHECK(c50.scenario.deployment->latency_s == doctest::Approx(0.02));
  CHECK(c50.scenario.controller.period == doctest::Approx(0.02));
}
