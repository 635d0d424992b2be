#include <doctest/doctest.h>

#include "core/rollout.h"
#include "tests/support/fixtures.h"

using namespace ddtune;

TEST_CASE("a target dead ahead keeps y = 0 and omega = 0 exactly") {
  for (const char* motor_model : {"quasi_static", "inductive"}) {
    CAPTURE(motor_model);
    Config cfg = test::paper_config({{"target", {{"position", {4.0, 0.0}}}},
                                     {"motor", {{"inductance", std::string(motor_model) == "inductive"}}}});
    double max_abs_y = 0, max_abs_omega = 0, max_x = 0;
    rollout_observed(cfg.scenario, cfg.gains, [&](const Sample<double>& s) {
      max_abs_y = std::max(max_abs_y, std::abs(s.X[kY]));
      max_abs_omega = std::max(max_abs_omega, std::abs(s.X[kOmega]));
      max_x = std::max(max_x, s.X[kX]);
    });
    CHECK(max_abs_y == 0.0);
    CHECK(max_abs_omega == 0.0);
    CHECK(max_x > 0.01);  // it did move towards the target
  }
}
