// Target generators (docs/MODEL.md section 7): analytic velocities, polyline
// vertices and end, and the seeded zigzag.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/base/rng.h"
#include "core/target.h"
#include "tests/support/fixtures.h"

using namespace ddtune;
using nlohmann::json;

namespace {

// Checks p_T'(t) against the central difference of p_T at the given times.
void check_velocity_is_derivative(const Target& target, const std::vector<double>& times) {
  const double h = 1e-6;
  for (double t : times) {
    CAPTURE(t);
    const TargetSample s = evaluate(target, t);
    const TargetSample a = evaluate(target, t - h), b = evaluate(target, t + h);
    const double fd_x = (b.x - a.x) / (2 * h), fd_y = (b.y - a.y) / (2 * h);
    const double scale = 1e-6 * (1 + std::hypot(s.vx, s.vy));
    CAPTURE(s.vx);
    CAPTURE(fd_x);
    CAPTURE(s.vy);
    CAPTURE(fd_y);
    CHECK(std::abs(s.vx - fd_x) < scale);
    CHECK(std::abs(s.vy - fd_y) < scale);
  }
}

double angle_diff(double a, double b) { return std::remainder(a - b, 2 * M_PI); }

}  // namespace

TEST_CASE("each target's analytic velocity is the time derivative of its position") {
  const std::vector<double> times = {0.0, 0.37, 1.0, 2.5, 7.3, 12.9};
  SUBCASE("stationary") {
    const Target tg = StationaryTarget{{5, 5}};
    check_velocity_is_derivative(tg, times);
    const TargetSample s = evaluate(tg, 3.0);
    CHECK(s.x == 5.0);
    CHECK(s.y == 5.0);
    CHECK(s.vx == 0.0);
    CHECK(s.vy == 0.0);
  }
  SUBCASE("line") {
    const Target tg = LineTarget{{1, -2}, 0.7, 0.6};
    check_velocity_is_derivative(tg, times);
    const TargetSample s = evaluate(tg, 2.0);
    CHECK(s.x == doctest::Approx(1 + 1.4 * std::cos(0.6)));
    CHECK(s.y == doctest::Approx(-2 + 1.4 * std::sin(0.6)));
  }
  SUBCASE("circle") {
    const Target tg = CircleTarget{{1, 2}, 3.0, 0.45, 0.3};
    check_velocity_is_derivative(tg, times);
    const TargetSample s = evaluate(tg, 1.0);
    CHECK(std::hypot(s.x - 1, s.y - 2) == doctest::Approx(3.0));
    CHECK(std::hypot(s.vx, s.vy) == doctest::Approx(3.0 * 0.45));
  }
  SUBCASE("sine (the paper's Eq. 49)") {
    SineTarget sine;
    sine.x_speed = 1.0;
    sine.amplitude = 5.0;
    sine.omega = 0.2 * M_PI;
    sine.phase = M_PI / 4;
    sine.x0 = 0.5;
    sine.y0 = -1.0;
    const Target tg = sine;
    check_velocity_is_derivative(tg, times);
    const TargetSample s = evaluate(tg, 2.0);
    CHECK(s.x == doctest::Approx(2.5));
    CHECK(s.y == doctest::Approx(-1 + 5 * std::sin(0.4 * M_PI + M_PI / 4)));
  }
  SUBCASE("polyline away from vertices") {
    // Segments of length 3, 4, 5 at speed 0.5: vertices at t = 6, 14, 24.
    const Target tg = PolylineTarget({{0, 0}, {3, 0}, {3, 4}, {-1, 7}}, 0.5);
    check_velocity_is_derivative(tg, {0.5, 3.0, 5.9, 6.1, 10.0, 13.9, 14.1, 20.0, 23.9});
  }
  SUBCASE("zigzag (as parsed from a config) away from vertices") {
    Config cfg = test::paper_config({{"target",
                                      {{"type", "zigzag"},
                                       {"position", nullptr},
                                       {"seed", 7},
                                       {"segments", 5},
                                       {"segment_length", {2.0, 4.0}},
                                       {"turn", {0.5, 1.2}},
                                       {"speed", 0.8}}}});
    const auto* poly = std::get_if<PolylineTarget>(&cfg.scenario.target);
    REQUIRE(poly != nullptr);
    ZigzagSpec spec;
    spec.seed = 7;
    spec.segments = 5;
    spec.segment_length = {2.0, 4.0};
    spec.turn = {0.5, 1.2};
    spec.speed = 0.8;
    CHECK(poly->waypoints() == zigzag_waypoints(spec));
    CHECK(poly->speed() == 0.8);
    // Mid-points of every segment, and just after / before each vertex.
    std::vector<double> times;
    double s = 0;
    const auto& w = poly->waypoints();
    for (std::size_t i = 0; i + 1 < w.size(); ++i) {
      const double len = std::hypot(w[i + 1][0] - w[i][0], w[i + 1][1] - w[i][1]);
      times.push_back((s + 0.01) / 0.8);
      times.push_back((s + 0.5 * len) / 0.8);
      times.push_back((s + len - 0.01) / 0.8);
      s += len;
    }
    check_velocity_is_derivative(cfg.scenario.target, times);
  }
}

TEST_CASE("a polyline uses the leaving segment's velocity at a vertex and stops at its last point") {
  // Segment lengths 3, 4, 5 (exact), speed 0.5: s = 0.5 t hits the vertices exactly at t = 6, 14, 24.
  const PolylineTarget tg({{0, 0}, {3, 0}, {3, 4}, {-1, 7}}, 0.5);
  CHECK(tg.length() == 12.0);
  struct Vertex {
    double t, x, y, vx, vy;
  };
  for (const Vertex& v : {Vertex{0, 0, 0, 0.5, 0}, Vertex{6, 3, 0, 0, 0.5}, Vertex{14, 3, 4, -0.4, 0.3}}) {
    CAPTURE(v.t);
    const TargetSample s = tg.at(v.t);
    CHECK(s.x == doctest::Approx(v.x));
    CHECK(s.y == doctest::Approx(v.y));
    CHECK(s.vx == doctest::Approx(v.vx));
    CHECK(s.vy == doctest::Approx(v.vy));
  }
  // Just before a vertex: the arriving segment's velocity.
  const TargetSample before = tg.at(6.0 - 1e-9);
  CHECK(before.vx == doctest::Approx(0.5));
  CHECK(before.vy == doctest::Approx(0.0));
  // At the end and after it: the last point, at rest.
  for (double t : {24.0, 24.5, 100.0}) {
    CAPTURE(t);
    const TargetSample s = tg.at(t);
    CHECK(s.x == -1.0);
    CHECK(s.y == 7.0);
    CHECK(s.vx == 0.0);
    CHECK(s.vy == 0.0);
  }
  // Zero-length segments are dropped and do not stop the target.
  const PolylineTarget dup({{0, 0}, {3, 0}, {3, 0}, {3, 4}}, 0.5);
  CHECK(dup.waypoints().size() == 3);
  const TargetSample s = dup.at(6.0);
  CHECK(s.vx == 0.0);
  CHECK(s.vy == doctest::Approx(0.5));
}

TEST_CASE("the zigzag is a deterministic function of its seed") {
  ZigzagSpec spec;
  spec.seed = 42;
  spec.segments = 6;
  spec.segment_length = {2, 4};
  spec.turn = {0.5, 1.2};
  spec.speed = 0.5;
  const std::vector<Vec2> a = zigzag_waypoints(spec);
  const std::vector<Vec2> b = zigzag_waypoints(spec);
  REQUIRE(a.size() == 7);
  CHECK(a == b);

  SUBCASE("pinned waypoints for seed 42 (catches a platform or mapping change)") {
    // Recorded once from this implementation; hex literals are exact.
    const std::vector<Vec2> pinned = {
        {0x0p+0, 0x0p+0},
        {0x1.6104d9866d114p+1, 0x0p+0},                    // 2.7579605013253374, 0
        // x moved by one ulp (from ...33cp+2) when cos/sin became core/base/detmath.h's instead of libm's
        {0x1.3a8c8e02033c1p+2, -0x1.981c71ebf495dp+1},     // 4.914828779187645, -3.1883680727125197
        {0x1.0bd9f756940fep+3, -0x1.3605ed518bd59p+1},     // 8.3703571978553519, -2.4220558784651698
    };
    for (std::size_t i = 0; i < pinned.size(); ++i) {
      CAPTURE(i);
      CHECK(a[i][0] == pinned[i][0]);
      CHECK(a[i][1] == pinned[i][1]);
    }
    // The first segment (heading 0) is the generator's first length draw, after the sign draw.
    Rng rng(42);
    rng.next();
    CHECK(a[1][0] == rng.uniform(2.0, 4.0));
  }

  SUBCASE("another seed gives another path") {
    ZigzagSpec other = spec;
    other.seed = 43;
    const std::vector<Vec2> c = zigzag_waypoints(other);
    REQUIRE(c.size() == a.size());
    CHECK(c[0] == a[0]);  // the start is not random
    int differing = 0;
    for (std::size_t i = 1; i < c.size(); ++i) differing += c[i] != a[i];
    CHECK(differing == 6);
  }

  SUBCASE("segment lengths and turns are in range, turn signs alternate") {
    int first_positive = 0, first_negative = 0;
    for (std::uint64_t seed : {0ULL, 1ULL, 2ULL, 42ULL, 12345ULL, 0xffffffffffffffffULL}) {
      CAPTURE(seed);
      ZigzagSpec s = spec;
      s.seed = seed;
      s.segments = 40;
      s.start = {1.0, -2.0};
      s.heading = 0.3;
      const std::vector<Vec2> w = zigzag_waypoints(s);
      REQUIRE(w.size() == 41);
      CHECK(w[0] == Vec2{1.0, -2.0});
      std::vector<double> headings;
      for (std::size_t i = 0; i + 1 < w.size(); ++i) {
        const double dx = w[i + 1][0] - w[i][0], dy = w[i + 1][1] - w[i][1];
        const double len = std::hypot(dx, dy);
        CAPTURE(i);
        CHECK(len >= 2.0 - 1e-12);
        CHECK(len < 4.0 + 1e-12);
        headings.push_back(std::atan2(dy, dx));
      }
      CHECK(std::abs(angle_diff(headings[0], 0.3)) < 1e-12);
      double prev_sign = 0;
      int positive = 0;
      for (std::size_t i = 1; i < headings.size(); ++i) {
        const double turn = angle_diff(headings[i], headings[i - 1]);
        CAPTURE(i);
        CAPTURE(turn);
        CHECK(std::abs(turn) >= 0.5 - 1e-12);
        CHECK(std::abs(turn) < 1.2 + 1e-12);
        const double sign = turn > 0 ? 1.0 : -1.0;
        if (prev_sign != 0) CHECK(sign == -prev_sign);
        prev_sign = sign;
        positive += turn > 0;
      }
      CHECK((positive == 19 || positive == 20));  // 39 alternating turns
      (headings.size() > 1 && angle_diff(headings[1], headings[0]) > 0 ? first_positive : first_negative) += 1;
    }
    // The first sign is drawn from the seed: both occur among these seeds.
    CHECK(first_positive > 0);
    CHECK(first_negative > 0);
  }
}
