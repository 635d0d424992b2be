// The configuration file (docs/INTERFACE.md, "Configuration file"): strict JSON to
// a Scenario plus gains.
//
// Strict means: unknown keys are errors, required keys must be present, enums
// are strings from a fixed list, numbers must be finite JSON numbers and in
// range. Every error is a ConfigError naming the JSON pointer of the field.
// Every field, its unit, default and range is documented in docs/CONFIG.md.
//
// `"base": NAME` starts from a bundled profile (experiments/robots/NAME.json,
// compiled into the program) or, if NAME ends in ".json", from that file
// relative to the including file; the including file's objects are merged over
// the base key by key (RFC 7386 merge patch, without null deletion).
#pragma once

#include <filesystem>
#include <optional>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/scenario.h"
#include "experiments/config/config_error.h"
#include "experiments/config/json_input.h"
#include "experiments/config/safe_text.h"

namespace ddtune {

/// Throws ConfigError(where, ...) unless is_safe_name(name) (safe_text.h).
void check_name(const std::string& name, const std::string& where);

/// A field path as a JSON pointer: {"robot", "m_body"} is "/robot/m_body".
std::string json_pointer(const std::vector<std::string>& path);

/// The ConfigError of a failed validation, at the field's JSON pointer.
ConfigError config_error(const FieldError& e);

/// A parsed configuration.
struct Config {
  Scenario scenario;
  Gains gains;
  std::string target_type;      ///< as written: "stationary", ..., "zigzag"
  std::string description;      ///< free text, optional
  nlohmann::json tuning;        ///< raw `tuning` section (null if absent), read by tuner/
  nlohmann::json sensitivity;   ///< raw `sensitivity` section (null if absent)
  nlohmann::json pareto;        ///< raw `pareto` section (null if absent), read by `ddtune pareto`
  nlohmann::json resolved;      ///< the whole document after `base` was merged in
  bool target_from_default = false;  ///< load_tuning_config: the file gave no target of its own
  /// Where the scenario's deployment came from: "config" (the file's
  /// `deployment` object), "default" (neither `deployment` nor
  /// `controller.mode` given: the documented default deployment), "ideal"
  /// (`"deployment": "ideal"`: the continuous controller) or "controller" (no
  /// `deployment`, the controller as `controller.mode` says).
  std::string deployment_source = "default";
};

/// Command-line choices of the deployment (`--ideal`, `--rate`), applied over the file's.
struct DeploymentOverride {
  bool ideal = false;               ///< the idealised continuous controller
  std::optional<double> rate_hz;    ///< the deployment's rate (its latency stays one period unless the file gives one)
  bool any() const { return ideal || rate_hz.has_value(); }
};

/// `cfg` parsed again with the override written into its document (errors
/// name the option). A `--rate` over an ideal or controller-defined file
/// deploys it with the default deployment at that rate.
Config with_deployment(const Config& cfg, const DeploymentOverride& o);

/// The scenario's deployment as a configuration writes it: the full object
/// (every key, so that a file written from it pins what was assumed),
/// "ideal" for the continuous controller without one, null for a sampled
/// controller without one (the controller section says it all).
nlohmann::ordered_json deployment_to_json(const Scenario& s);

/// One line saying how the controller runs: "sampled at 200 Hz, latency 5 ms,
/// noise 0.002 m, 0.005 rad, 0.01 m/s, 0.02 rad/s, no current limit (the default
/// deployment)".
std::string describe_deployment(const Config& cfg);

/// Profiles compiled into the program: (name, JSON text).
const std::vector<std::pair<std::string, std::string>>& bundled_profiles();

/// Merges `patch` over `base`: objects key by key, recursively; anything else
/// (arrays included) replaced. RFC 7386 without null deletion.
void merge_over(nlohmann::json& base, const nlohmann::json& patch);

/// Resolves `base` chains of a document read from `dir` (for relative bases).
nlohmann::json resolve_base(nlohmann::json doc, const std::filesystem::path& dir);

class StrictObject;

/// Reads the fields of S's table (core/base/fields.h) whose group stands at `o`'s
/// pointer: required keys must be present, absent optional keys keep the
/// member's value. Ranges are checked by validate(), except for keys that are
/// not stored (data-sheet values), checked here. Instantiated for the core's
/// parameter structs.
template <typename S>
void read_fields(const StrictObject& o, S& s);

/// Parses and validates a resolved document. Throws ConfigError.
Config parse_config(const nlohmann::json& resolved);

/// Throws ConfigError at `where` when `doc` is an output of ddtune (its
/// `provenance` names one, or it has the keys of one), saying what to pass instead.
void reject_ddtune_output(const nlohmann::json& doc, const std::string& where);

/// read_json_file, then reject_ddtune_output: every configuration file and
/// file base is read through this.
nlohmann::json read_config_file(const std::filesystem::path& path);

/// Reads, resolves and parses a file. Throws ConfigError (malformed JSON included).
Config load_config(const std::filesystem::path& path);

/// Helper for strict reading of one JSON object: each getter marks its key
/// used; finish() reports the first key nobody asked for.
class StrictObject {
 public:
  StrictObject(const nlohmann::json& j, std::string pointer);
  bool has(const std::string& key) const;
  const nlohmann::json& raw(const std::string& key) const;  ///< required, any type
  double number(const std::string& key) const;              ///< required
  double number(const std::string& key, double fallback) const;
  long integer(const std::string& key, long fallback, long lo, long hi) const;
  bool boolean(const std::string& key, bool fallback) const;
  std::string string(const std::string& key) const;  ///< required
  std::string string(const std::string& key, const std::string& fallback) const;
  /// One of `allowed`; returns its index.
  int choice(const std::string& key, const std::vector<std::string>& allowed, int fallback) const;
  std::vector<double> numbers(const std::string& key, std::size_t min_size, std::size_t max_size) const;
  StrictObject object(const std::string& key) const;  ///< required sub-object
  std::string pointer(const std::string& key) const { return ptr_ + "/" + key; }
  /// The object itself; marks every key used (for maps with user-chosen keys).
  const nlohmann::json& raw_object() const;
  const std::string& pointer() const { return ptr_; }
  void finish() const;

 private:
  double as_number(const nlohmann::json& v, const std::string& key) const;
  const nlohmann::json& j_;
  std::string ptr_;
  mutable std::vector<std::string> used_;
};

}  // namespace ddtune
