// Target generators (docs/MODEL.md section 7): position p_T(t) and its analytic
// velocity p_T'(t), in the world frame. Targets do not depend on the gains, so
// they are evaluated in double whatever scalar the rollout runs with.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace ddtune {

using Vec2 = std::array<double, 2>;

/// p_T, p_T' and p_T'' at one time t.
struct TargetSample {
  double x = 0, y = 0;    ///< position [m]
  double vx = 0, vy = 0;  ///< velocity [m/s]
  double ax = 0, ay = 0;  ///< acceleration [m/s^2] (0 along a polyline's segments and at its vertices)
  double t = 0;           ///< the time sampled [s] (for time-varying laws, core/controllers.h)
};

/// A fixed point.
struct StationaryTarget {
  Vec2 position{0, 0};
  TargetSample at(double t) const { return {position[0], position[1], 0, 0, 0, 0, t}; }
  bool operator==(const StationaryTarget&) const = default;
};

/// start + speed t (cos heading, sin heading).
struct LineTarget {
  Vec2 start{0, 0};
  double speed = 0;    ///< [m/s]
  double heading = 0;  ///< [rad]
  TargetSample at(double t) const;
  bool operator==(const LineTarget&) const = default;
};

/// center + radius (cos(rate t + phase), sin(rate t + phase)).
struct CircleTarget {
  Vec2 center{0, 0};
  double radius = 1;  ///< [m]
  double rate = 0;    ///< Omega [rad/s]
  double phase = 0;   ///< a0 [rad]
  TargetSample at(double t) const;
  bool operator==(const CircleTarget&) const = default;
};

/// (x0 + x_speed t, y0 + amplitude sin(omega t + phase)); the paper's Eq. 49 is
/// amplitude 5, omega 0.2 pi, phase pi/4.
struct SineTarget {
  double x_speed = 1;    ///< [m/s]
  double amplitude = 0;  ///< [m]
  double omega = 0;      ///< [rad/s]
  double phase = 0;      ///< [rad]
  double x0 = 0, y0 = 0; ///< [m]
  TargetSample at(double t) const;
  bool operator==(const SineTarget&) const = default;
};

/// Constant speed along the segments of a polyline, stopping at the last
/// waypoint. At a vertex the velocity is that of the segment leaving it; at the
/// last point it is zero. Zero-length segments are dropped.
class PolylineTarget {
 public:
  PolylineTarget() = default;
  PolylineTarget(std::vector<Vec2> waypoints, double speed);
  TargetSample at(double t) const;
  const std::vector<Vec2>& waypoints() const { return points_; }
  double speed() const { return speed_; }
  double length() const { return cumulative_.empty() ? 0.0 : cumulative_.back(); }
  bool operator==(const PolylineTarget&) const = default;

 private:
  std::vector<Vec2> points_;
  std::vector<double> cumulative_;  // arc length at each waypoint
  double speed_ = 0;
};

/// Parameters of the seeded zigzag (the paper's "stochastic path of line sections").
struct ZigzagSpec {
  std::uint64_t seed = 1;
  int segments = 6;
  Vec2 segment_length{2, 4};  ///< [min, max] [m]
  Vec2 turn{0.5, 1.2};        ///< [min, max] magnitude of the heading change at a vertex [rad]
  double speed = 0.5;         ///< [m/s]
  Vec2 start{0, 0};           ///< first waypoint [m]
  double heading = 0;         ///< direction of the first segment [rad]
};

/// The zigzag's waypoints: segment lengths uniform in segment_length, turns of
/// magnitude uniform in turn with alternating sign, the first sign drawn from the
/// seed. Every draw uses Rng's explicit mapping, so a seed gives the same path
/// on every platform.
std::vector<Vec2> zigzag_waypoints(const ZigzagSpec& spec);

/// Any target; a zigzag is stored as the polyline it generates.
using Target = std::variant<StationaryTarget, LineTarget, CircleTarget, SineTarget, PolylineTarget>;

inline TargetSample evaluate(const Target& target, double t) {
  return std::visit([t](const auto& tg) { return tg.at(t); }, target);
}

}  // namespace ddtune
