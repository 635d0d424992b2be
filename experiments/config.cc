#include "experiments/config.h"

#include "core/controllers.h"

#include <algorithm>
#include <cmath>

namespace ddtune {

using nlohmann::json;

namespace {

std::string type_name(const json& v) {
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}


Vec2 vec2(const StrictObject& o, const std::string& key) {
  const std::vector<double> v = o.numbers(key, 2, 2);
  return {v[0], v[1]};
}

Vec2 vec2(const StrictObject& o, const std::string& key, Vec2 fallback) {
  return o.has(key) ? vec2(o, key) : fallback;
}

void require(bool ok, const std::string& where, const std::string& what) {
  if (!ok) throw ConfigError(where, what);
}

Target parse_target(const StrictObject& o, std::string& type) {
  static const std::vector<std::string> kTypes = {"stationary", "line", "circle", "sine", "polyline", "zigzag"};
  type = kTypes[static_cast<std::size_t>(o.choice("type", kTypes, -1))];
  Target target;
  if (type == "stationary") {
    target = StationaryTarget{vec2(o, "position")};
  } else if (type == "line") {
    LineTarget t;
    t.start = vec2(o, "start", {0, 0});
    t.speed = o.number("speed");
    t.heading = o.number("heading", 0.0);
    target = t;
  } else if (type == "circle") {
    CircleTarget t;
    t.center = vec2(o, "center");
    t.radius = o.number("radius");
    require(t.radius > 0, o.pointer("radius"), "must be > 0");
    t.rate = o.number("rate");
    t.phase = o.number("phase", 0.0);
    target = t;
  } else if (type == "sine") {
    SineTarget t;
    t.x_speed = o.number("x_speed", 1.0);
    t.amplitude = o.number("amplitude");
    t.omega = o.number("omega");
    t.phase = o.number("phase", 0.0);
    t.x0 = o.number("x0", 0.0);
    t.y0 = o.number("y0", 0.0);
    target = t;
  } else if (type == "polyline") {
    const json& wp = o.raw("waypoints");
    require(wp.is_array() && !wp.empty(), o.pointer("waypoints"), "must be a non-empty array of [x, y] points");
    std::vector<Vec2> pts;
    for (std::size_t i = 0; i < wp.size(); ++i) {
      const std::string where = o.pointer("waypoints") + "/" + std::to_string(i);
      require(wp[i].is_array() && wp[i].size() == 2 && wp[i][0].is_number() && wp[i][1].is_number(), where,
              "must be an [x, y] pair of numbers");
      const double x = wp[i][0].get<double>(), y = wp[i][1].get<double>();
      require(std::isfinite(x) && std::isfinite(y), where, "must be finite");
      pts.push_back({x, y});
    }
    const double speed = o.number("speed");
    require(speed >= 0, o.pointer("speed"), "must be >= 0");
    target = PolylineTarget(std::move(pts), speed);
  } else {  // zigzag
    ZigzagSpec z;
    const json& seed = o.raw("seed");
    require(seed.is_number_unsigned() || (seed.is_number_integer() && seed.get<long long>() >= 0), o.pointer("seed"),
            "must be a non-negative integer");
    z.seed = seed.get<std::uint64_t>();
    z.segments = static_cast<int>(o.integer("segments", -1, 1, 100000));
    z.segment_length = vec2(o, "segment_length");
    require(z.segment_length[0] > 0 && z.segment_length[0] <= z.segment_length[1], o.pointer("segment_length"),
            "must be [min, max] with 0 < min <= max");
    z.turn = vec2(o, "turn");
    require(z.turn[0] >= 0 && z.turn[0] <= z.turn[1] && z.turn[1] <= M_PI, o.pointer("turn"),
            "must be [min, max] with 0 <= min <= max <= pi");
    z.speed = o.number("speed");
    require(z.speed >= 0, o.pointer("speed"), "must be >= 0");
    z.start = vec2(o, "start", {0, 0});
    z.heading = o.number("heading", 0.0);
    target = PolylineTarget(zigzag_waypoints(z), z.speed);
  }
  if (type == "line") require(std::get<LineTarget>(target).speed >= 0, o.pointer("speed"), "must be >= 0");
  o.finish();
  return target;
}

}  // namespace

// ---------------------------------------------------------------- field tables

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
      const double current = f.stored() ? f.get(s) : 1.0;
      double x = current;
      switch (f.kind) {
        case FieldKind::kNumber: x = f.required ? o.number(key) : o.number(key, current); break;
        case FieldKind::kInteger:
          x = static_cast<double>(o.integer(key, f.required ? f.lo - 1 : static_cast<long>(current), f.lo, f.hi));
          break;
        case FieldKind::kBoolean: x = o.boolean(key, current != 0) ? 1 : 0; break;
        case FieldKind::kChoice: x = 1 + o.choice(key, f.choices(), f.required ? -1 : static_cast<int>(current) - 1); break;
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

// ---------------------------------------------------------------- StrictObject

StrictObject::StrictObject(const json& j, std::string pointer) : j_(j), ptr_(std::move(pointer)) {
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
      throw ConfigError(pointer(key), "must be one of " + list + ", not \"" + s + "\"");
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
      throw ConfigError("/base", "unknown profile \"" + name + "\" (bundled: " + list + "; or a path ending in .json)");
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
  if (top.has("tuning")) cfg.tuning = resolved.at("tuning");
  if (top.has("sensitivity")) cfg.sensitivity = resolved.at("sensitivity");
  if (top.has("pareto")) cfg.pareto = resolved.at("pareto");
  top.finish();

  if (auto e = validate(cfg.gains)) throw config_error(*e);
  if (auto e = validate(cfg.scenario)) throw config_error(*e);
  return cfg;
}

namespace {

// What a ddtune output is and what to pass instead, by the kind its provenance
// names (experiments/provenance.h) or, for outputs written before provenance,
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
  if (!kind.empty()) throw ConfigError(where, "this is a ddtune " + kind + " output, not a configuration");
}

json read_config_file(const std::filesystem::path& path) {
  json doc = read_json_file(path);
  reject_ddtune_output(doc, path.string());
  return doc;
}

Config load_config(const std::filesystem::path& path) {
  json doc = read_config_file(path);
  return parse_config(resolve_base(std::move(doc), path.parent_path()));
}

}  // namespace ddtune
