// The templated core with ceres::Jet: values equal the double run, derivatives
// agree with central differences of the double run.
#include <doctest/doctest.h>

#include <ceres/jet.h>

#include <cmath>
#include <string>

#include "core/rollout.h"
#include "tests/support/fixtures.h"
#include "tuner/eval/jet.h"

using namespace ddtune;
using nlohmann::json;

namespace {

// 2 s towards (5, 5) with gains far from the limiter (about 0.3 V at t = 0) and
// from the heading gate: every metric checked is smooth in the gains.
Config smooth_config(json extra = json::object()) {
  json patch = {{"controller", {{"K1", 0.03}, {"K2", 6.0}, {"K3", 0.1}, {"K4", 0.1}, {"KP_tau", 1.0}, {"KI_tau", 0.5}}},
                {"simulation", {{"duration", 2.0}}}};
  patch.merge_patch(extra);
  return test::paper_config(patch);
}

}  // namespace

TEST_CASE("Jet rollouts: values equal the double run, derivatives match central differences") {
  struct Variant {
    const char* name;
    json patch;
  };
  for (const Variant& var : {Variant{"quasi-static motor", json::object()},
                             Variant{"inductive motor", {{"motor", {{"inductance", true}}},
                                                         {"simulation", {{"duration", 1.0}}}}}}) {
    SUBCASE(var.name) {
      const Config cfg = smooth_config(var.patch);
      const Scenario& sc = cfg.scenario;
      const Gains g = cfg.gains;
      const Metrics md = simulate_metrics(sc, g);
      REQUIRE_FALSE(md.diverged);
      REQUIRE(md.saturation_fraction == 0.0);
      REQUIRE(md.peak_voltage < sc.motor.V_max);

      GainsT<Jet6> gj;
      for (int i = 0; i < 6; ++i) gj[i] = Jet6(g[i], i);
      const MetricsT<Jet6> mj = simulate_metrics(sc, gj);
      REQUIRE_FALSE(mj.diverged);

      struct Metric {
        const char* name;
        double value;
        Jet6 jet;
        double (*of)(const Metrics&);
      };
      const Metric metrics[] = {
          {"rms_error", *md.rms_error, *mj.rms_error, [](const Metrics& m) { return *m.rms_error; }},
          {"control_effort", md.control_effort, mj.control_effort, [](const Metrics& m) { return m.control_effort; }},
          {"energy", md.energy, mj.energy, [](const Metrics& m) { return m.energy; }},
          {"rms_heading_error", *md.rms_heading_error, *mj.rms_heading_error,
           [](const Metrics& m) { return *m.rms_heading_error; }},
      };
      // Central differences of the double run, 1e-4 relative step per gain: the
      // rollout's round-off noise (~1e-13 relative) swamps a 1e-6 step for the
      // smallest derivatives (d rms / d K4 is off by ~1e-4 relative there), while
      // the O(h^2) truncation error at 1e-4 is ~1e-8 relative.
      Metrics plus[6], minus[6];
      double step[6];
      for (int i = 0; i < 6; ++i) {
        step[i] = 1e-4 * std::abs(g[i]);
        Gains gp = g, gm = g;
        gp[i] += step[i];
        gm[i] -= step[i];
        plus[i] = simulate_metrics(sc, gp);
        minus[i] = simulate_metrics(sc, gm);
      }
      for (const Metric& mt : metrics) {
        CAPTURE(std::string(mt.name));
        CHECK(mt.jet.a == doctest::Approx(mt.value).epsilon(1e-12).scale(0));
        for (int i = 0; i < 6; ++i) {
          const double fd = (mt.of(plus[i]) - mt.of(minus[i])) / (2 * step[i]);
          CAPTURE(std::string(GainsT<double>::kNames[i]));
          CAPTURE(mt.jet.v[i]);
          CAPTURE(fd);
          CHECK(mt.jet.v[i] == doctest::Approx(fd).epsilon(1e-5).scale(0));
        }
      }
    }
  }
}

TEST_CASE("Jet on the target: e_r = 0 gives finite derivatives") {
  // safe_sqrt makes the derivative of e_r zero, not infinite, at the target.
  const Config cfg = test::paper_config(json::object());
  ControllerOptions opt;
  opt.heading_gate_radius = 0.0;
  const Plant p(cfg.scenario.robot, cfg.scenario.motor, opt);
  State<Jet6> X;
  for (auto& x : X) x = Jet6(0.0);
  X[kX] = Jet6(5.0, 0);
  X[kY] = Jet6(5.0, 1);
  X[kOmega] = Jet6(0.2, 2);
  GainsT<Jet6> g;
  for (int i = 0; i < 6; ++i) g[i] = Jet6(cfg.gains[i]);  // constants: derivatives w.r.t. x, y, omega
  const ControlSignals<Jet6> u = control(p, ControllerCoefficients<Jet6>(g), TargetSample{5, 5, 0.1, 0}, X, Jet6(1.0), Jet6(0.0));
  for (const Jet6& j : {u.err.e_r, u.err.e_phi, u.err.e_phi_dot, u.V_r, u.V_l, u.zdot_r, u.zdot_l}) {
    CHECK(std::isfinite(j.a));
    for (int i = 0; i < 6; ++i) CHECK(std::isfinite(j.v[i]));
  }
  CHECK(u.err.e_r.a == 0.0);
  CHECK(u.err.e_phi_dot.a == -0.2);
}
