#include "core/target.h"

#include <algorithm>
#include <cmath>

#include "core/detmath.h"
#include "core/rng.h"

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

}  // namespace ddtune
