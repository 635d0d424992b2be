#include "experiments/config/config.h"

#include "core/controllers.h"
#include "core/limits.h"
#include "core/target_fields.h"
#include "experiments/config/safe_text.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

namespace ddtune {

using nlohmann::json;

namespace {

// The robot's limits (core/limits.h) scale the robot-relative tuning problem
// and its requirements: they must be finite and > 0. Each parameter has its
// minimum (core/params.cc); this catches the combinations of extreme values
// (a huge wheel radius with a tiny mass, ...) that still overflow.
void check_robot_limits(const Scenario& sc) {
  const RobotLimits l = robot_limits(sc.robot, sc.motor);
  for (double x : {l.v_max, l.v_no_load, l.omega_max, l.a_max, l.tau_m})
    if (!(std::isfinite(x) && x > 0)) {
      char buf[240];
      std::snprintf(buf, sizeof buf,
                    "with this motor gives a top speed of %g m/s, a top acceleration of %g m/s^2 and a spin rate of "
                    "%g rad/s: these limits must be finite and > 0 (extreme parameter values)",
                    l.v_max, l.a_max, l.omega_max);
      throw ConfigError("/robot", buf);
    }
}

std::string type_name(const json& v) {
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}


// The flat numbers (x0, y0, x1, y1, ...) of a list field at o[key]: a pair of
// numbers, or (kPoints) an array of such pairs.
std::vector<double> read_list(const StrictObject& o, const std::string& key, FieldKind kind) {
  if (kind != FieldKind::kPoints) return o.numbers(key, 2, 2);
  const json& wp = o.raw(key);
  if (!wp.is_array() || wp.empty()) throw ConfigError(o.pointer(key), "must be a non-empty array of [x, y] points");
  std::vector<double> out;
  for (std::size_t i = 0; i < wp.size(); ++i) {
    const std::string where = o.pointer(key) + "/" + std::to_string(i);
    if (!(wp[i].is_array() && wp[i].size() == 2 && wp[i][0].is_number() && wp[i][1].is_number()))
      throw ConfigError(where, "must be an [x, y] pair of numbers");
    const double x = wp[i][0].get<double>(), y = wp[i][1].get<double>();
    if (!(std::isfinite(x) && std::isfinite(y))) throw ConfigError(where, "must be finite");
    out.insert(out.end(), {x, y});
  }
  return out;
}

std::uint64_t read_seed(const StrictObject& o, const std::string& key) {
  const json& seed = o.raw(key);
  if (!(seed.is_number_unsigned() || (seed.is_number_integer() && seed.get<long long>() >= 0)))
    throw ConfigError(o.pointer(key), "must be a non-negative integer");
  return seed.get<std::uint64_t>();
}

// The target of type `type`'s parameters at `o`, validated by its table.
template <typename S>
Target read_target(const StrictObject& o) {
  S spec;
  read_fields(o, spec);
  if (auto e = validate_fields(spec)) throw config_error(*e);
  return make_target(spec);
}

Target parse_target(const StrictObject& o, std::string& type) {
  const std::vector<std::string> types = target_type_names();
  type = types[static_cast<std::size_t>(o.choice("type", types, -1))];
  std::optional<Target> target;
  for_each_target_type([&](const auto& t) {
    using S = typename std::decay_t<decltype(t)>::Spec;
    if (type == t.name) target = read_target<S>(o);
  });
  o.finish();
  return *target;
}

// The deployment (docs/MODEL.md section 6a, docs/CONFIG.md "deployment"): the
// file's object, "ideal", or, when the file says neither this nor
// controller.mode, the default. Returns Config::deployment_source.
std::string parse_deployment(const StrictObject& top, const json& resolved, Scenario& sc) {
  const json& ctl = resolved.at("controller");
  const bool mode_given = ctl.is_object() && ctl.contains("mode");
  const bool period_given = ctl.is_object() && ctl.contains("period");
  if (!top.has("deployment")) {
    if (mode_given || period_given) return "controller";
    sc = deployed(sc, Deployment{});
    return "default";
  }
  const json& d = resolved.at("deployment");
  if (d.is_string()) {
    if (d.get<std::string>() != "ideal")
      throw ConfigError("/deployment", "must be an object or \"ideal\", not \"" + printable(d.get<std::string>()) + "\"");
    if (sc.controller.mode == ControllerMode::kSampled)
      throw ConfigError("/controller/mode", "\"sampled\" disagrees with \"deployment\": \"ideal\" (the continuous controller)");
    sc = idealised(sc);
    return "ideal";
  }
  const StrictObject o = top.object("deployment");
  Deployment dep;
  read_fields(o, dep);
  if (o.has("noise")) {
    const StrictObject n = o.object("noise");
    read_fields(n, dep);
    n.finish();
  }
  o.finish();
  // One period late unless the file says otherwise (a valid rate's period is a whole number of steps).
  if (!o.has("latency_s") && dep.rate_hz > 0) dep.latency_s = 1.0 / dep.rate_hz;
  if (o.has("current_limit") && !(dep.current_limit > 0))
    throw ConfigError("/deployment/current_limit", "must be > 0 (leave it out for no limit)");
  if (mode_given && sc.controller.mode != ControllerMode::kSampled)
    throw ConfigError("/controller/mode", "\"continuous\" disagrees with the deployment, which samples the controller at "
                                          "deployment.rate_hz (leave controller.mode out, or write \"deployment\": \"ideal\")");
  if (period_given && dep.rate_hz > 0) {
    const double period = 1.0 / dep.rate_hz;
    const double given = sc.controller.period > 0 ? sc.controller.period : sc.sim.dt;
    if (std::abs(given - period) > 1e-9 * period)
      throw ConfigError("/controller/period", "disagrees with deployment.rate_hz (period 1 / rate_hz = " +
                                                  std::to_string(period) + " s); leave controller.period out");
  }
  sc = deployed(sc, dep);
  return "config";
}

}  // namespace

// ---------------------------------------------------------------- field tables

void check_name(const std::string& name, const std::string& where) {
  if (!is_safe_name(name))
    throw ConfigError(where, "must be 1 to " + std::to_string(kMaxNameLength) +
                                 " characters from A-Z a-z 0-9 _ . - and not start with '.' (it becomes part of file names)");
}

std::string json_pointer(const std::vector<std::string>& path) {
  std::string p;
  for (const auto& token : path) p += "/" + escape_pointer_token(token);
  return p;
}

ConfigError config_error(const FieldError& e) { return ConfigError(json_pointer(e.path), e.what); }

template <typename S>
void read_fields(const StrictObject& o, S& s) {
  for (const FieldGroup<S>& g : field_table<S>()) {
    if (json_pointer(g.path) != o.pointer()) continue;
    for (const Field<S>& f : g.fields) {
      const std::string key = f.name;
      if (f.is_list()) {
        if (f.required || o.has(key)) f.set_list(s, read_list(o, key, f.kind));
        continue;
      }
      if (f.kind == FieldKind::kSeed) {
        if (f.required || o.has(key)) f.set_seed(s, read_seed(o, key));
        continue;
      }
      const double current = f.stored() ? f.get(s) : 1.0;
      double x = current;
      switch (f.kind) {
        case FieldKind::kNumber: x = f.required ? o.number(key) : o.number(key, current); break;
        case FieldKind::kInteger:
          x = static_cast<double>(o.integer(key, f.required ? f.lo - 1 : static_cast<long>(current), f.lo, f.hi));
          break;
        case FieldKind::kBoolean: x = o.boolean(key, current != 0) ? 1 : 0; break;
        case FieldKind::kChoice: x = 1 + o.choice(key, f.choices(), f.required ? -1 : static_cast<int>(current) - 1); break;
        default: break;  // list and seed kinds: above
      }
      if (f.stored()) f.set(s, x);
      else if (auto what = field_value_error(f, x)) throw ConfigError(o.pointer(key), *what);
    }
  }
}

template void read_fields(const StrictObject&, RobotParams&);
template void read_fields(const StrictObject&, MotorParams&);
template void read_fields(const StrictObject&, Gains&);
template void read_fields(const StrictObject&, ControllerOptions&);
template void read_fields(const StrictObject&, InitialState&);
template void read_fields(const StrictObject&, SimOptions&);
template void read_fields(const StrictObject&, Deployment&);
template void read_fields(const StrictObject&, StationaryTarget&);
template void read_fields(const StrictObject&, LineTarget&);
template void read_fields(const StrictObject&, CircleTarget&);
template void read_fields(const StrictObject&, SineTarget&);
template void read_fields(const StrictObject&, PolylineSpec&);
template void read_fields(const StrictObject&, ZigzagSpec&);

// ---------------------------------------------------------------- StrictObject

// The pointer is kept printable (a parent's pointer(key) holds the raw key; printable is idempotent).
StrictObject::StrictObject(const json& j, std::string pointer) : j_(j), ptr_(printable(pointer)) {
  if (!j_.is_object()) throw ConfigError(ptr_.empty() ? "/" : ptr_, "must be an object, not " + type_name(j_));
}

bool StrictObject::has(const std::string& key) const {
  if (!j_.contains(key)) return false;
  used_.push_back(key);
  return true;
}

const json& StrictObject::raw(const std::string& key) const {
  if (!has(key)) throw ConfigError(pointer(key), "required key is missing");
  return j_.at(key);
}

double StrictObject::as_number(const json& v, const std::string& key) const {
  if (!v.is_number()) throw ConfigError(pointer(key), "must be a number, not " + type_name(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw ConfigError(pointer(key), "must be a finite number");
  return x;
}

double StrictObject::number(const std::string& key) const { return as_number(raw(key), key); }

double StrictObject::number(const std::string& key, double fallback) const {
  return has(key) ? as_number(j_.at(key), key) : fallback;
}

long StrictObject::integer(const std::string& key, long fallback, long lo, long hi) const {
  if (fallback < lo && !has(key)) throw ConfigError(pointer(key), "required key is missing");
  if (!has(key)) return fallback;
  const double x = as_number(j_.at(key), key);
  if (x != std::floor(x)) throw ConfigError(pointer(key), "must be a whole number");
  if (x < static_cast<double>(lo) || x > static_cast<double>(hi))
    throw ConfigError(pointer(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<long>(x);
}

bool StrictObject::boolean(const std::string& key, bool fallback) const {
  if (!has(key)) return fallback;
  const json& v = j_.at(key);
  if (!v.is_boolean()) throw ConfigError(pointer(key), "must be true or false, not " + type_name(v));
  return v.get<bool>();
}

std::string StrictObject::string(const std::string& key) const {
  const json& v = raw(key);
  if (!v.is_string()) throw ConfigError(pointer(key), "must be a string, not " + type_name(v));
  return v.get<std::string>();
}

std::string StrictObject::string(const std::string& key, const std::string& fallback) const {
  return j_.contains(key) ? string(key) : fallback;
}

int StrictObject::choice(const std::string& key, const std::vector<std::string>& allowed, int fallback) const {
  if (fallback < 0 || has(key)) {
    const std::string s = string(key);
    const auto it = std::find(allowed.begin(), allowed.end(), s);
    if (it == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "\"" : ", \"") + a + "\"";
      throw ConfigError(pointer(key), "must be one of " + list + ", not \"" + printable(s) + "\"");
    }
    return static_cast<int>(it - allowed.begin());
  }
  return fallback;
}

std::vector<double> StrictObject::numbers(const std::string& key, std::size_t min_size, std::size_t max_size) const {
  const json& v = raw(key);
  const std::string what = min_size == max_size ? "an array of " + std::to_string(min_size) + " numbers"
                                                : "an array of numbers";
  if (!v.is_array() || v.size() < min_size || v.size() > max_size) throw ConfigError(pointer(key), "must be " + what);
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string where = pointer(key) + "/" + std::to_string(i);
    if (!v[i].is_number()) throw ConfigError(where, "must be a number, not " + type_name(v[i]));
    const double x = v[i].get<double>();
    if (!std::isfinite(x)) throw ConfigError(where, "must be a finite number");
    out.push_back(x);
  }
  return out;
}

const json& StrictObject::raw_object() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) used_.push_back(it.key());
  return j_;
}

StrictObject StrictObject::object(const std::string& key) const { return StrictObject(raw(key), pointer(key)); }

void StrictObject::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it)
    if (std::find(used_.begin(), used_.end(), it.key()) == used_.end())
      throw ConfigError(ptr_ + "/" + escape_pointer_token(it.key()), "unknown key");
}

// ---------------------------------------------------------------- documents

void merge_over(json& base, const json& patch) {
  if (!base.is_object() || !patch.is_object()) {
    base = patch;
    return;
  }
  for (auto it = patch.begin(); it != patch.end(); ++it) {
    if (base.contains(it.key())) merge_over(base[it.key()], it.value());
    else base[it.key()] = it.value();
  }
}

namespace {

json resolve_base_depth(json doc, const std::filesystem::path& dir, int depth) {
  if (!doc.is_object()) throw ConfigError("/", "must be an object, not " + type_name(doc));
  if (!doc.contains("base")) return doc;
  if (depth > 8) throw ConfigError("/base", "base profiles nest deeper than 8 levels");
  const json& b = doc.at("base");
  if (!b.is_string()) throw ConfigError("/base", "must be a string, not " + type_name(b));
  const std::string name = b.get<std::string>();
  json base;
  std::filesystem::path base_dir = dir;
  if (name.size() > 5 && name.substr(name.size() - 5) == ".json") {
    const std::filesystem::path p = std::filesystem::path(name).is_absolute() ? std::filesystem::path(name) : dir / name;
    base = read_config_file(p);
    base_dir = p.parent_path();
  } else {
    const auto& profiles = bundled_profiles();
    const auto it = std::find_if(profiles.begin(), profiles.end(), [&](const auto& pr) { return pr.first == name; });
    if (it == profiles.end()) {
      std::string list;
      for (const auto& pr : profiles) list += (list.empty() ? "\"" : ", \"") + pr.first + "\"";
      throw ConfigError("/base", "unknown profile \"" + printable(name) + "\" (bundled: " + list + "; or a path ending in .json)");
    }
    base = parse_json_text(it->second, "bundled profile " + name);
  }
  base = resolve_base_depth(std::move(base), base_dir, depth + 1);
  doc.erase("base");
  merge_over(base, doc);
  return base;
}

}  // namespace

json resolve_base(json doc, const std::filesystem::path& dir) { return resolve_base_depth(std::move(doc), dir, 0); }

Config parse_config(const json& resolved) {
  Config cfg;
  cfg.resolved = resolved;
  const StrictObject top(resolved, "");
  cfg.description = top.string("description", "");

  {
    const StrictObject o = top.object("robot");
    read_fields(o, cfg.scenario.robot);
    o.finish();
  }
  {
    const StrictObject o = top.object("motor");
    read_fields(o, cfg.scenario.motor);
    o.finish();
  }
  {
    const StrictObject o = top.object("controller");
    read_fields(o, cfg.gains);
    read_fields(o, cfg.scenario.controller);
    o.finish();
  }
  {
    const StrictObject o = top.object("simulation");
    read_fields(o, cfg.scenario.sim);
    if (o.has("initial_state")) {
      const StrictObject is = o.object("initial_state");
      read_fields(is, cfg.scenario.sim.initial_state);
      is.finish();
    }
    o.finish();
  }
  cfg.scenario.target = parse_target(top.object("target"), cfg.target_type);
  if (top.has("metrics")) {
    const StrictObject o = top.object("metrics");
    read_fields(o, cfg.scenario.sim);
    o.finish();
  }
  cfg.deployment_source = parse_deployment(top, resolved, cfg.scenario);
  if (top.has("tuning")) cfg.tuning = resolved.at("tuning");
  if (top.has("sensitivity")) cfg.sensitivity = resolved.at("sensitivity");
  if (top.has("pareto")) cfg.pareto = resolved.at("pareto");
  top.finish();

  if (auto e = validate(cfg.gains)) throw config_error(*e);
  if (auto e = validate(cfg.scenario)) {
    // The default deployment was not written in the file: say where it came from.
    if (cfg.deployment_source == "default" && !e->path.empty() && e->path.front() == "deployment")
      throw ConfigError("/simulation/dt", "the default deployment (a 200 Hz controller, one period late) needs a period "
                                          "of a whole number of steps: " + e->what +
                                          "; give a deployment.rate_hz that fits, another dt, or \"deployment\": \"ideal\"");
    throw config_error(*e);
  }
  check_robot_limits(cfg.scenario);
  return cfg;
}

Config with_deployment(const Config& cfg, const DeploymentOverride& o) {
  if (!o.any()) return cfg;
  if (o.ideal && o.rate_hz) throw ConfigError("--rate", "cannot be given with --ideal (the continuous controller has no rate)");
  if (o.rate_hz && !(std::isfinite(*o.rate_hz) && *o.rate_hz > 0 && *o.rate_hz <= 1e6))
    throw ConfigError("--rate", "must be in (0, 1e6] Hz");
  json doc = cfg.resolved;
  if (o.ideal) {
    doc["deployment"] = "ideal";
    doc["controller"].erase("mode");
    doc["controller"].erase("period");
  } else {
    if (!doc.contains("deployment") || !doc["deployment"].is_object()) doc["deployment"] = json::object();
    doc["deployment"]["rate_hz"] = *o.rate_hz;
    doc["controller"].erase("mode");
    doc["controller"].erase("period");
  }
  try {
    Config out = parse_config(doc);
    out.target_from_default = cfg.target_from_default;
    return out;
  } catch (const ConfigError& e) {
    if (o.rate_hz && e.where() == "/deployment/rate_hz") {
      char buf[200];
      std::snprintf(buf, sizeof buf, "rate %g Hz: period %g s ", *o.rate_hz, 1.0 / *o.rate_hz);
      const std::size_t at = e.message().find("must");
      throw ConfigError("--rate", buf + (at == std::string::npos ? e.message() : e.message().substr(at)));
    }
    if (o.rate_hz && (e.where().rfind("/deployment", 0) == 0 || e.where() == "/simulation/dt"))
      throw ConfigError("--rate", e.message());
    throw;
  }
}

nlohmann::ordered_json deployment_to_json(const Scenario& s) {
  if (!s.deployment) {
    if (s.controller.mode == ControllerMode::kSampled) return nullptr;
    return "ideal";
  }
  const Deployment& d = *s.deployment;
  nlohmann::ordered_json out = {{"rate_hz", d.rate_hz},
                                {"latency_s", d.latency_s},
                                {"noise",
                                 {{"position", d.noise_position},
                                  {"heading", d.noise_heading},
                                  {"speed", d.noise_speed},
                                  {"yaw_rate", d.noise_yaw_rate}}}};
  if (d.current_limit > 0) out["current_limit"] = d.current_limit;
  out["seed"] = d.seed;
  return out;
}

std::string describe_deployment(const Config& cfg) {
  const Scenario& s = cfg.scenario;
  char buf[320];
  if (!s.deployment) {
    if (s.controller.mode == ControllerMode::kSampled) {
      std::snprintf(buf, sizeof buf, "sampled every %g s, no latency, no noise (controller.mode)",
                    s.controller.period > 0 ? s.controller.period : s.sim.dt);
      return buf;
    }
    return cfg.deployment_source == "ideal" ? "the idealised continuous controller (deployment \"ideal\")"
                                            : "the idealised continuous controller (controller.mode)";
  }
  const Deployment& d = *s.deployment;
  std::string limit = d.current_limit > 0 ? "current limit " + std::to_string(d.current_limit).substr(0, 6) + " A"
                                          : std::string("no current limit");
  std::snprintf(buf, sizeof buf, "sampled at %g Hz, latency %g ms, noise %g m, %g rad, %g m/s, %g rad/s, %s%s",
                d.rate_hz, 1e3 * d.latency_s, d.noise_position, d.noise_heading, d.noise_speed, d.noise_yaw_rate,
                limit.c_str(), cfg.deployment_source == "default" ? " (the default deployment; \"deployment\" or --ideal to change)" : "");
  return buf;
}

namespace {

// What a ddtune output is and what to pass instead, by the kind its provenance
// names (experiments/io/provenance.h) or, for outputs written before provenance,
// by keys only that output has.
struct OutputKind {
  const char* kind;
  std::vector<const char*> keys;
  const char* advice;
};

const std::vector<OutputKind>& output_kinds() {
  static const std::vector<OutputKind> k = {
      {"tuning", {"requirements", "start_gains", "rate_check"},
       "this is a tuning result (tuning.json); pass its tuned_config.json, or give it to --gains"},
      {"comparison", {"best_method", "methods"},
       "this is a comparison result (comparison.json); pass the configuration it was run on"},
      {"staircase", {"steps", "sweeps", "final_gains"},
       "this is a staircase result (staircase.json); pass the configuration it was run on"},
      {"sensitivity", {"local", "sweeps", "robustness"},
       "this is a sensitivity result (sensitivity.json); pass the configuration it was run on, and its tuning.json "
       "to --gains"},
      {"metrics", {"rms_error", "diverged", "peak_speed"},
       "this is the metrics.json of a simulation; pass the configuration it was run on"},
      {"bench", {"steps_per_rollout", "single_thread"}, "this is a bench result; pass a configuration file"},
      {"rate_check", {"rates", "lowest_passing_rate_hz"},
       "this is a rate check result (rate_check.json); pass the configuration it was run on"},
      {"export_report", {"generator", "rate_check"},
       "this is an export report (export_report.json); pass the configuration it was run on"},
      {"paper_experiments", {"paper_experiments"},
       "this is a reproduce result (paper_experiments.json); pass one of the bundled paper/* profiles as base"},
      {"calibration", {"targets", "fit", "gains_fixed"},
       "this is a reproduce result (calibration.json); pass a configuration file"},
      {"controllers", {"controllers", "best", "problem"},
       "this is a controller comparison (controllers.json); pass one of its controllers/LAW_tuned_config.json"},
      {"pareto", {"front", "hypervolume", "knee", "marked"},
       "this is a Pareto result (pareto.json); pass one of its knee_tuned_config.json, weighted_tuned_config.json or "
       "front/NNN_tuned_config.json"},
      {"wall_times", {"methods", "controllers", "provenance"},
       "this is reproduce's wall_times.json (measured times); pass a configuration file"},
  };
  return k;
}

}  // namespace

void reject_ddtune_output(const json& doc, const std::string& where) {
  if (!doc.is_object()) return;
  std::string kind;
  if (doc.contains("provenance") && doc["provenance"].is_object() && doc["provenance"].contains("output") &&
      doc["provenance"]["output"].is_string())
    kind = doc["provenance"]["output"].get<std::string>();
  for (const OutputKind& k : output_kinds()) {
    bool all = true;
    for (const char* key : k.keys) all = all && doc.contains(key);
    if (kind == k.kind || (kind.empty() && all && !doc.contains("robot"))) throw ConfigError(where, k.advice);
  }
  if (!kind.empty()) throw ConfigError(where, "this is a ddtune " + printable(kind) + " output, not a configuration");
}

json read_config_file(const std::filesystem::path& path) {
  json doc = read_json_file(path);
  reject_ddtune_output(doc, printable(path.string()));
  return doc;
}

Config load_config(const std::filesystem::path& path) {
  json doc = read_config_file(path);
  return parse_config(resolve_base(std::move(doc), path.parent_path()));
}

}  // namespace ddtune
