// Shared test scenarios. The smooth circle: a circle of radius 1 m at 0.5
// rad/s, dt 2 ms; the robot starts 0.36 m behind the target, already moving,
// so the RMS error measures tracking rather than the first approach, and with
// moderate gains the limiter and the heading gate never act (tests/cost/
// test_problem.cc checks that), so every metric is smooth in the gains.
#pragma once

#include <nlohmann/json.hpp>

#include "tests/support/fixtures.h"

namespace ddtune::test {

/// The smooth circle as a configuration patch (simulation and target), `duration` s long.
inline nlohmann::json smooth_circle_patch(double duration) {
  return {{"simulation",
           {{"dt", 0.002}, {"duration", duration}, {"initial_state", {{"x", 0.8}, {"y", -0.3}, {"phi", 1.2}, {"v", 0.3}}}}},
          {"target",
           {{"type", "circle"}, {"position", nullptr}, {"center", {0.0, 0.0}}, {"radius", 1.0}, {"rate", 0.5},
            {"phase", 0.0}}}};
}

/// The paper robot on the smooth circle, with `extra` merged in last.
inline Config smooth_circle_config(double duration, const nlohmann::json& extra = nlohmann::json::object()) {
  nlohmann::json patch = smooth_circle_patch(duration);
  patch.merge_patch(extra);
  return paper_config(patch);
}

}  // namespace ddtune::test
