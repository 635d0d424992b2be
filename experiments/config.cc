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
    base = read_json_file(p);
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
    RobotParams& r = cfg.scenario.robot;
    r.m_body = o.number("m_body");
    r.m_wheel = o.number("m_wheel");
    r.I_body = o.number("I_body");
    r.I_wheel = o.number("I_wheel");
    r.I_wheel_diam = o.number("I_wheel_diam");
    r.cg_offset = o.number("cg_offset");
    r.wheel_radius = o.number("wheel_radius");
    r.half_track = o.number("half_track");
    r.gear_ratio = o.number("gear_ratio");
    r.viscous_friction = o.number("viscous_friction", 0.0);
    o.finish();
  }
  {
    const StrictObject o = top.object("motor");
    MotorParams& m = cfg.scenario.motor;
    m.R_a = o.number("R_a");
    m.L_a = o.number("L_a");
    m.K_b = o.number("K_b");
    m.K_t = o.number("K_t");
    m.V_max = o.number("V_max");
    m.back_emf_through_gear = o.boolean("back_emf_through_gear", true);
    m.inductance = o.boolean("inductance", false);
    // Informational data-sheet values (Table 1); not used by the model.
    for (const char* info : {"rated_current", "stall_current", "rated_torque", "no_load_speed_rpm"}) {
      const double x = o.number(info, 1.0);
      require(x > 0, o.pointer(info), "must be > 0");
    }
    o.finish();
  }
  {
    const StrictObject o = top.object("controller");
    Gains& g = cfg.gains;
    for (int i = 0; i < Gains::kSize; ++i) g[i] = o.number(Gains::kNames[static_cast<std::size_t>(i)]);
    ControllerOptions& c = cfg.scenario.controller;
    c.heading_gate_radius = o.number("heading_gate_radius", c.heading_gate_radius);
    c.integrator_init = static_cast<IntegratorInit>(1 + o.choice("integrator_init", {"zero", "derivative_consistent"}, 0));
    c.anti_windup = static_cast<AntiWindup>(1 + o.choice("anti_windup", {"none", "clamp", "back_calculation"}, 0));
    c.K_aw = o.number("K_aw", c.K_aw);
    c.mode = static_cast<ControllerMode>(1 + o.choice("mode", {"continuous", "sampled"}, 0));
    c.period = o.number("period", 0.0);
    c.law = static_cast<ControlLaw>(1 + o.choice("law", control_law_names(), 0));
    o.finish();
  }
  {
    const StrictObject o = top.object("simulation");
    SimOptions& s = cfg.scenario.sim;
    s.dt = o.number("dt", s.dt);
    s.duration = o.number("duration");
    if (o.has("initial_state")) {
      const StrictObject is = o.object("initial_state");
      s.initial_state.x = is.number("x", 0.0);
      s.initial_state.y = is.number("y", 0.0);
      s.initial_state.phi = is.number("phi", 0.0);
      s.initial_state.v = is.number("v", 0.0);
      s.initial_state.omega = is.number("omega", 0.0);
      is.finish();
    }
    s.arrival_radius = o.number("arrival_radius", s.arrival_radius);
    s.output_every = o.integer("output_every", 1, 1, 1000000000L);
    s.electrical_substeps = static_cast<int>(o.integer("substeps", 0, 0, 1000));
    o.finish();
  }
  cfg.scenario.target = parse_target(top.object("target"), cfg.target_type);
  if (top.has("metrics")) {
    const StrictObject o = top.object("metrics");
    cfg.scenario.sim.metrics_from = o.number("from", 0.0);
    o.finish();
  }
  if (top.has("tuning")) cfg.tuning = resolved.at("tuning");
  if (top.has("sensitivity")) cfg.sensitivity = resolved.at("sensitivity");
  if (top.has("pareto")) cfg.pareto = resolved.at("pareto");
  top.finish();

  if (auto e = validate(cfg.gains)) throw ConfigError(e->where, e->what);
  if (auto e = validate(cfg.scenario)) throw ConfigError(e->where, e->what);
  return cfg;
}

Config load_config(const std::filesystem::path& path) {
  json doc = read_json_file(path);
  return parse_config(resolve_base(std::move(doc), path.parent_path()));
}

}  // namespace ddtune
