#include "core/target.h"

#include "core/target_fields.h"

#include <algorithm>
#include <cmath>

#include "core/base/detmath.h"
#include "core/base/rng.h"

namespace ddtune {

TargetSample LineTarget::at(double t) const {
  const double c = det::cos(heading), s = det::sin(heading);
  return {start[0] + speed * t * c, start[1] + speed * t * s, speed * c, speed * s, 0, 0, t};
}

TargetSample CircleTarget::at(double t) const {
  const double a = rate * t + phase;
  double c, s;
  det::sincos(a, s, c);
  return {center[0] + radius * c, center[1] + radius * s, -radius * rate * s, radius * rate * c,
          -radius * rate * rate * c, -radius * rate * rate * s, t};
}

TargetSample SineTarget::at(double t) const {
  const double a = omega * t + phase;
  double sa, ca;
  det::sincos(a, sa, ca);
  return {x0 + x_speed * t, y0 + amplitude * sa, x_speed, amplitude * omega * ca, 0, -amplitude * omega * omega * sa, t};
}

PolylineTarget::PolylineTarget(std::vector<Vec2> waypoints, double speed) : speed_(speed) {
  for (const Vec2& p : waypoints) {
    if (!points_.empty()) {
      const double len = std::hypot(p[0] - points_.back()[0], p[1] - points_.back()[1]);
      if (len == 0.0) continue;
      cumulative_.push_back(cumulative_.back() + len);
    } else {
      cumulative_.push_back(0.0);
    }
    points_.push_back(p);
  }
}

TargetSample PolylineTarget::at(double t) const {
  if (points_.empty()) return {0, 0, 0, 0, 0, 0, t};
  const double s = speed_ * std::max(t, 0.0);
  if (points_.size() == 1 || s >= cumulative_.back() || speed_ <= 0) {
    const Vec2& p = s >= cumulative_.back() ? points_.back() : points_.front();
    return {p[0], p[1], 0, 0, 0, 0, t};
  }
  // Segment i holds arc lengths [cumulative_[i], cumulative_[i+1]).
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), s);
  const std::size_t i = static_cast<std::size_t>(it - cumulative_.begin()) - 1;
  const Vec2& a = points_[i];
  const Vec2& b = points_[i + 1];
  const double len = cumulative_[i + 1] - cumulative_[i];
  const double ux = (b[0] - a[0]) / len, uy = (b[1] - a[1]) / len;
  const double u = s - cumulative_[i];
  return {a[0] + u * ux, a[1] + u * uy, speed_ * ux, speed_ * uy, 0, 0, t};
}

std::vector<Vec2> zigzag_waypoints(const ZigzagSpec& spec) {
  Rng rng(spec.seed);
  std::vector<Vec2> pts;
  pts.reserve(static_cast<std::size_t>(spec.segments) + 1);
  pts.push_back(spec.start);
  double heading = spec.heading;
  double sign = (rng.next() >> 63) ? 1.0 : -1.0;
  for (int k = 0; k < spec.segments; ++k) {
    if (k > 0) {
      heading += sign * rng.uniform(spec.turn[0], spec.turn[1]);
      sign = -sign;
    }
    const double len = rng.uniform(spec.segment_length[0], spec.segment_length[1]);
    const Vec2& p = pts.back();
    pts.push_back({p[0] + len * det::cos(heading), p[1] + len * det::sin(heading)});
  }
  return pts;
}

// ---------------------------------------------------------------- the tables
// docs/CONFIG.md's target table and the target part of docs/config.schema.json
// are generated from these lines (`ddtune schema --write docs`).

using namespace fields;

template <>
const FieldTable<StationaryTarget>& field_table<StationaryTarget>() {
  using T = StationaryTarget;
  static const FieldTable<T> t = {{{"target"}, {point<&T::position>("position", "m", kRequired, "the fixed target point")}}};
  return t;
}

template <>
const FieldTable<LineTarget>& field_table<LineTarget>() {
  using T = LineTarget;
  static const FieldTable<T> t = {{{"target"},
      {point<&T::start>("start", "m", kOptional, "position at t = 0"),
       number<&T::speed>("speed", "m/s", Range::kNonNegative, kRequired, "s"),
       number<&T::heading>("heading", "rad", Range::kFinite, kOptional, "direction theta of travel")}}};
  return t;
}

template <>
const FieldTable<CircleTarget>& field_table<CircleTarget>() {
  using T = CircleTarget;
  static const FieldTable<T> t = {{{"target"},
      {point<&T::center>("center", "m", kRequired, "the circle's centre"),
       number<&T::radius>("radius", "m", Range::kPositive, kRequired, "rho"),
       number<&T::rate>("rate", "rad/s", Range::kFinite, kRequired, "Omega; negative = clockwise"),
       number<&T::phase>("phase", "rad", Range::kFinite, kOptional, "a0, angle at t = 0")}}};
  return t;
}

template <>
const FieldTable<SineTarget>& field_table<SineTarget>() {
  using T = SineTarget;
  static const FieldTable<T> t = {{{"target"},
      {number<&T::x_speed>("x_speed", "m/s", Range::kFinite, kOptional, "s_x: x_T = x0 + s_x t"),
       number<&T::amplitude>("amplitude", "m", Range::kFinite, kRequired, "A: y_T = y0 + A sin(w t + psi)"),
       number<&T::omega>("omega", "rad/s", Range::kFinite, kRequired, "w"),
       number<&T::phase>("phase", "rad", Range::kFinite, kOptional, "psi"),
       number<&T::x0>("x0", "m", Range::kFinite, kOptional, "x_T at t = 0"),
       number<&T::y0>("y0", "m", Range::kFinite, kOptional, "the sine's centre line")}}};
  return t;
}

template <>
const FieldTable<PolylineSpec>& field_table<PolylineSpec>() {
  using T = PolylineSpec;
  static const FieldTable<T> t = {{{"target"},
      {points<&T::waypoints>("waypoints", "m", kRequired,
                             "the path; the target starts at the first point and stops at the last"),
       number<&T::speed>("speed", "m/s", Range::kNonNegative, kRequired, "constant speed along the segments")}}};
  return t;
}

template <>
const FieldTable<ZigzagSpec>& field_table<ZigzagSpec>() {
  using T = ZigzagSpec;
  static const FieldTable<T> t = {{{"target"},
      {seed<&T::seed>("seed", kRequired, "the generator's seed; a seed gives the same path on every platform"),
       integer<&T::segments>("segments", 1, 100000, "number of line sections", kRequired),
       interval<&T::segment_length>("segment_length", "m", Range::kPositive, kRequired,
                                    "section lengths, drawn uniformly"),
       interval<&T::turn>("turn", "rad", Range::kNonNegative, kRequired,
                          "magnitude of the heading change at each vertex, drawn uniformly, alternating sign", M_PI,
                          "pi"),
       number<&T::speed>("speed", "m/s", Range::kNonNegative, kRequired, "constant speed along the path"),
       point<&T::start>("start", "m", kOptional, "first waypoint"),
       number<&T::heading>("heading", "rad", Range::kFinite, kOptional, "direction of the first section")}}};
  return t;
}

}  // namespace ddtune
