// The controller (docs/MODEL.md section 6): heading gate, angle wrap, analytic error
// derivatives, anti-windup modes, sampled mode.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/base/rng.h"
#include "core/rollout.h"
#include "tests/support/fixtures.h"

using namespace ddtune;
using nlohmann::json;

namespace {

Plant paper_plant(const ControllerOptions& c) {
  const Config cfg = test::paper_config(json::object());
  return Plant(cfg.scenario.robot, cfg.scenario.motor, c);
}

State<double> state(double x, double y, double phi, double v, double omega, double z_r = 0, double z_l = 0) {
  State<double> X{};
  X[kX] = x;
  X[kY] = y;
  X[kPhi] = phi;
  X[kV] = v;
  X[kOmega] = omega;
  X[kZr] = z_r;
  X[kZl] = z_l;
  return X;
}

// control() as the core calls it (the gains pre-multiplied into ControllerCoefficients).
ControlSignals<double> ctl(const Plant& p, const Gains& g, const TargetSample& tg, const State<double>& X, double c,
                           double s) {
  return control(p, ControllerCoefficients<double>(g), tg, X, c, s);
}

TrackingErrors<double> errors(const Plant& p, const TargetSample& tg, const State<double>& X) {
  return tracking_errors(p, tg, X, std::cos(X[kPhi]), std::sin(X[kPhi]));
}

bool all_finite(const ControlSignals<double>& u) {
  const TrackingErrors<double>& e = u.err;
  for (double x : {e.e_x, e.e_y, e.e_r, e.e_long, e.e_lat, e.e_phi, e.e_long_dot, e.e_phi_dot, u.Err_r, u.Err_l,
                   u.V_cmd_r, u.V_cmd_l, u.V_r, u.V_l, u.zdot_r, u.zdot_l})
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

TEST_CASE("the heading gate: e_phi = 0 and e_phi' = -omega strictly inside the gate radius") {
  ControllerOptions opt;  // gate radius 0.01 by default
  REQUIRE(opt.heading_gate_radius == 0.01);
  const Plant p = paper_plant(opt);
  const double omega = 0.3, bearing = 1.0;
  const State<double> X = state(0, 0, 0, 0.2, omega);
  auto target_at = [&](double r) { return TargetSample{r * std::cos(bearing), r * std::sin(bearing), 0.05, -0.02}; };

  SUBCASE("just below the radius") {
    const TrackingErrors<double> e = errors(p, target_at(0.01 * (1 - 1e-9)), X);
    CHECK(e.e_r < 0.01);
    CHECK(e.e_phi == 0.0);
    CHECK(e.e_phi_dot == -omega);
  }
  SUBCASE("just above the radius") {
    const TrackingErrors<double> e = errors(p, target_at(0.01 * (1 + 1e-9)), X);
    CHECK(e.e_r > 0.01);
    CHECK(e.e_phi == det::atan2(e.e_lat, e.e_long));
    CHECK(e.e_phi == doctest::Approx(bearing).epsilon(1e-12));
    CHECK(e.e_phi_dot != -omega);
  }
  SUBCASE("exactly at the radius (strict <: not gated)") {
    const TrackingErrors<double> e = errors(p, TargetSample{0.0, 0.01, 0, 0}, X);
    REQUIRE(e.e_r == 0.01);
    CHECK(e.e_phi == doctest::Approx(M_PI / 2).epsilon(1e-15));
  }
  SUBCASE("on the target, with gate radius 0: nothing is NaN") {
    ControllerOptions no_gate;
    no_gate.heading_gate_radius = 0.0;
    const Plant q = paper_plant(no_gate);
    const Config cfg = test::paper_config(json::object());
    const State<double> Xt = state(1.5, -2.0, 0.7, 0.4, omega);
    const TargetSample on{1.5, -2.0, 0.1, 0.2};
    const ControlSignals<double> u = ctl(q, cfg.gains, on, Xt, std::cos(0.7), std::sin(0.7));
    CHECK(all_finite(u));
    CHECK(u.err.e_r == 0.0);
    CHECK(u.err.e_phi == 0.0);
    CHECK(u.err.e_phi_dot == -omega);
    // and with the default gate too
    const ControlSignals<double> w = ctl(p, cfg.gains, on, Xt, std::cos(0.7), std::sin(0.7));
    CHECK(all_finite(w));
    CHECK(w.err.e_phi == 0.0);
  }
}

TEST_CASE("e_phi wraps to (-pi, pi]: a target behind the robot") {
  const Plant p = paper_plant(ControllerOptions{});
  const State<double> X = state(0, 0, 0, 0, 0);
  SUBCASE("directly behind: atan2(+0, negative) = +pi") {
    const TrackingErrors<double> e = errors(p, TargetSample{-1.0, 0.0, 0, 0}, X);
    CHECK(e.e_long == -1.0);
    CHECK(e.e_lat == 0.0);
    CHECK_FALSE(std::signbit(e.e_lat));
    CHECK(e.e_phi == M_PI);
  }
  SUBCASE("slightly to the left: just below +pi") {
    const TrackingErrors<double> e = errors(p, TargetSample{-1.0, 1e-6, 0, 0}, X);
    CHECK(e.e_phi < M_PI);
    CHECK(e.e_phi == doctest::Approx(M_PI - 1e-6).epsilon(1e-14));
  }
  SUBCASE("slightly to the right: just above -pi") {
    const TrackingErrors<double> e = errors(p, TargetSample{-1.0, -1e-6, 0, 0}, X);
    CHECK(e.e_phi > -M_PI);
    CHECK(e.e_phi == doctest::Approx(-M_PI + 1e-6).epsilon(1e-14));
  }
  SUBCASE("the wrap is of phi_T - phi, whatever the unwrapped heading") {
    // Heading 2 pi + 0.3, target at bearing 0.3 + 0.5: e_phi = 0.5, not 0.5 - 2 pi.
    const double phi = 2 * M_PI + 0.3;
    const TrackingErrors<double> e =
        errors(p, TargetSample{2 * std::cos(0.8), 2 * std::sin(0.8), 0, 0}, state(0, 0, phi, 0, 0));
    CHECK(e.e_phi == doctest::Approx(0.5).epsilon(1e-12));
  }
}

TEST_CASE("e_long' and e_phi' are the time derivatives of e_long and e_phi along a trajectory") {
  const Plant p = paper_plant(ControllerOptions{});
  const CircleTarget circle{{0.5, -0.3}, 2.0, 0.7, 0.2};
  Rng rng(2024);
  const double h = 1e-6;
  int checked = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const State<double> X = state(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-4, 4), rng.uniform(-1.5, 1.5),
                                  rng.uniform(-1.5, 1.5));
    const double t = rng.uniform(0, 10);
    const TrackingErrors<double> e = errors(p, circle.at(t), X);
    if (e.e_r < 0.3 || std::abs(e.e_phi) > M_PI - 1e-3) continue;  // away from the gate and the wrap
    // The state moves with its kinematic derivative, the target with its own.
    auto moved = [&](double s) {
      State<double> Y = X;
      Y[kX] += s * X[kV] * std::cos(X[kPhi]);
      Y[kY] += s * X[kV] * std::sin(X[kPhi]);
      Y[kPhi] += s * X[kOmega];
      return errors(p, circle.at(t + s), Y);
    };
    const TrackingErrors<double> a = moved(-h), b = moved(h);
    const double fd_long = (b.e_long - a.e_long) / (2 * h);
    const double fd_phi = (b.e_phi - a.e_phi) / (2 * h);
    CAPTURE(trial);
    CAPTURE(e.e_r);
    CAPTURE(e.e_phi);
    CHECK(e.e_long_dot == doctest::Approx(fd_long).epsilon(1e-7));
    CHECK(e.e_phi_dot == doctest::Approx(fd_phi).epsilon(1e-7));
    ++checked;
  }
  CHECK(checked >= 30);
}

TEST_CASE("anti-windup modes under saturation (control() directly)") {
  // K1 = 1 only: Err_r = Err_l = e_long = +-5 for a target at (+-5, 0) from the origin
  // heading 0; V_cmd = KP_tau Err + KI_tau z = 10 Err + 2 z.
  Gains g;
  g.K1 = 1.0;
  g.KP_tau = 10.0;
  g.KI_tau = 2.0;
  struct Case {
    const char* name;
    double target_x, z;
    bool clamped;  // saturated with Err V_cmd > 0
  };
  const std::vector<Case> cases = {
      {"Err > 0, V_cmd = 50: saturated, same sign", 5, 0, true},
      {"Err > 0, V_cmd = -50: saturated, opposite sign", 5, -50, false},
      {"Err > 0, V_cmd = 5: not saturated", 5, -22.5, false},
      {"Err > 0, V_cmd = 12 exactly: not saturated (strict >)", 5, -19, false},
      {"Err < 0, V_cmd = -50: saturated, same sign", -5, 0, true},
      {"Err < 0, V_cmd = 50: saturated, opposite sign", -5, 50, false},
  };
  for (const Case& cs : cases) {
    CAPTURE(cs.name);
    const TargetSample tg{cs.target_x, 0, 0, 0};
    const State<double> X = state(0, 0, 0, 0, 0, cs.z, cs.z);
    const double Err = cs.target_x;
    const double V_cmd = 10 * Err + 2 * cs.z;
    const double V = std::clamp(V_cmd, -12.0, 12.0);
    for (AntiWindup mode : {AntiWindup::kNone, AntiWindup::kClamp, AntiWindup::kBackCalculation}) {
      for (double K_aw : {1.0, 0.5}) {
        CAPTURE(static_cast<int>(mode));
        CAPTURE(K_aw);
        ControllerOptions opt;
        opt.anti_windup = mode;
        opt.K_aw = K_aw;
        const Plant p = paper_plant(opt);
        const ControlSignals<double> u = ctl(p, g, tg, X, 1.0, 0.0);
        REQUIRE(u.Err_r == Err);
        REQUIRE(u.Err_l == Err);
        REQUIRE(u.V_cmd_r == V_cmd);
        REQUIRE(u.V_r == V);
        double expected = Err;
        if (mode == AntiWindup::kClamp && cs.clamped) expected = 0.0;
        if (mode == AntiWindup::kBackCalculation) expected = Err + K_aw * (V - V_cmd) / 2.0;
        CHECK(u.zdot_r == doctest::Approx(expected).epsilon(1e-15));
        CHECK(u.zdot_l == doctest::Approx(expected).epsilon(1e-15));
      }
    }
  }
  SUBCASE("the loops are independent: right saturated, left not") {
    ControllerOptions opt;
    opt.anti_windup = AntiWindup::kClamp;
    const ControlSignals<double> u = ctl(paper_plant(opt), g, TargetSample{5, 0, 0, 0}, state(0, 0, 0, 0, 0, 0, -22.5),
                                             1.0, 0.0);
    CHECK(u.zdot_r == 0.0);
    CHECK(u.zdot_l == 5.0);
  }
  SUBCASE("back-calculation with KI_tau = 0: the correction is 0") {
    ControllerOptions opt;
    opt.anti_windup = AntiWindup::kBackCalculation;
    Gains g0 = g;
    g0.KI_tau = 0.0;
    const ControlSignals<double> u = ctl(paper_plant(opt), g0, TargetSample{5, 0, 0, 0}, state(0, 0, 0, 0, 0, 3, 3),
                                             1.0, 0.0);
    REQUIRE(u.V_cmd_r == 50.0);
    CHECK(u.zdot_r == 5.0);
    CHECK(u.zdot_l == 5.0);
  }
}

TEST_CASE("anti-windup modes over a saturating rollout") {
  struct Run {
    double max_abs_z = 0, excess = 0;  // excess: sum of max(0, |V_cmd| - V_max) over samples
    long saturated = 0, rule_violations = 0, clamped = 0;
  };
  auto run = [](const char* mode) {
    // A proportional-integral position loop without the derivative term (K3 = 0):
    // Err ~ e_long = 5 m at the start, V_cmd ~ 50 V, so the limiter holds for a long
    // time and an unprotected integrator winds up.
    Config cfg = test::paper_config({{"controller",
                                      {{"K1", 1.0}, {"K2", 6.0}, {"K3", 0.0}, {"K4", 0.1}, {"KP_tau", 10.0},
                                       {"KI_tau", 1.0}, {"anti_windup", mode}}}});
    const double Vmax = cfg.scenario.motor.V_max;
    const double KI = cfg.gains.KI_tau;
    const std::string m = mode;
    Run r;
    const RolloutStatus st = rollout_observed(cfg.scenario, cfg.gains, [&](const Sample<double>& s) {
      r.max_abs_z = std::max({r.max_abs_z, std::abs(s.X[kZr]), std::abs(s.X[kZl])});
      const double Err[2] = {s.u.Err_r, s.u.Err_l}, Vc[2] = {s.u.V_cmd_r, s.u.V_cmd_l}, V[2] = {s.u.V_r, s.u.V_l},
                   zd[2] = {s.u.zdot_r, s.u.zdot_l};
      for (int i = 0; i < 2; ++i) {
        const bool sat = std::abs(Vc[i]) > Vmax;
        r.saturated += sat;
        r.excess += std::max(0.0, std::abs(Vc[i]) - Vmax);
        double expected = Err[i];
        if (m == "clamp" && sat && Err[i] * Vc[i] > 0) {
          expected = 0.0;
          ++r.clamped;
        }
        if (m == "back_calculation") expected = Err[i] + (V[i] - Vc[i]) / KI;
        if (std::abs(zd[i] - expected) > 1e-12 * (1 + std::abs(expected))) ++r.rule_violations;
      }
    });
    CHECK_FALSE(st.diverged);
    return r;
  };
  const Run none = run("none"), clamp = run("clamp"), back = run("back_calculation");
  CAPTURE(none.max_abs_z);
  CAPTURE(clamp.max_abs_z);
  CAPTURE(back.max_abs_z);
  CHECK(none.saturated > 0);
  CHECK(clamp.clamped > 0);
  CHECK(none.rule_violations == 0);
  CHECK(clamp.rule_violations == 0);
  CHECK(back.rule_violations == 0);
  CHECK(none.saturated > 1000);  // of 2 x 5001 motor samples
  CHECK(clamp.max_abs_z < 0.5 * none.max_abs_z);
  // Back-calculation drives V_cmd towards the limit (z -> V_max - KP_tau Err, which
  // need not be small), so it shows as a smaller excess over the limit.
  CAPTURE(none.excess);
  CAPTURE(clamp.excess);
  CAPTURE(back.excess);
  CHECK(back.excess < 0.5 * none.excess);
  CHECK(clamp.excess < none.excess);
}

TEST_CASE("sampled mode holds V over each controller period") {
  SUBCASE("period = 10 dt") {
    Config cfg = test::paper_config({{"controller", {{"mode", "sampled"}, {"period", 0.01}}}});
    std::vector<double> Vr, Vl, zr, zdot_r;
    rollout_observed(cfg.scenario, cfg.gains, [&](const Sample<double>& s) {
      Vr.push_back(s.u.V_r);
      Vl.push_back(s.u.V_l);
      zr.push_back(s.X[kZr]);
      zdot_r.push_back(s.u.zdot_r);
    });
    REQUIRE(Vr.size() == 5001);
    const long n = 5000;
    long within_changes = 0, block_changes = 0, blocks = 0, z_mismatch = 0;
    for (long k = 0; k < n; ++k) {
      const long start = 10 * (k / 10);
      if (Vr[k] != Vr[start] || Vl[k] != Vl[start]) ++within_changes;
      if (k % 10 == 0 && k > 0) {
        ++blocks;
        if (Vr[k] != Vr[k - 1]) ++block_changes;
      }
      // z is integrated with the held Err: exactly linear over the step.
      if (std::abs(zr[k + 1] - zr[k] - 1e-3 * zdot_r[k]) > 1e-12 * (1 + std::abs(zr[k]))) ++z_mismatch;
    }
    CHECK(within_changes == 0);
    CAPTURE(blocks);
    CHECK(block_changes > blocks * 9 / 10);
    CHECK(z_mismatch == 0);
  }
  SUBCASE("period = dt: differs from continuous, but by O(dt)") {
    auto max_dev = [](double dt, json gains) {
      json sim = {{"dt", dt}};
      json sampled = gains;
      sampled["mode"] = "sampled";
      sampled["period"] = dt;
      Config cont = test::paper_config({{"simulation", sim}, {"controller", gains}});
      Config samp = test::paper_config({{"simulation", sim}, {"controller", sampled}});
      std::vector<std::array<double, 2>> a, b;
      rollout_observed(cont.scenario, cont.gains, [&](const Sample<double>& s) { a.push_back({s.X[kX], s.X[kY]}); });
      rollout_observed(samp.scenario, samp.gains, [&](const Sample<double>& s) { b.push_back({s.X[kX], s.X[kY]}); });
      REQUIRE(a.size() == b.size());
      double dev = 0;
      for (std::size_t k = 0; k < a.size(); ++k) dev = std::max(dev, std::hypot(a[k][0] - b[k][0], a[k][1] - b[k][1]));
      return dev;
    };
    // Paper gains: close (the robot travels about 7 m; the paths differ by < 1 cm).
    const double dev_paper = max_dev(1e-3, json::object());
    CAPTURE(dev_paper);
    CHECK(dev_paper > 0.0);
    CHECK(dev_paper < 1e-2);
    // A zero-order hold is a first-order error: with smooth, non-stiff gains
    // halving dt halves the difference. (With the paper gains K3 KP_tau = 100 the
    // loop pole is near -500 1/s and dt = 2 ms is not yet asymptotic.)
    const json smooth = {{"K1", 0.03}, {"K2", 6.0}, {"K3", 0.1}, {"K4", 0.1}, {"KP_tau", 1.0}, {"KI_tau", 0.5}};
    const double dev1 = max_dev(1e-3, smooth), dev2 = max_dev(2e-3, smooth);
    CAPTURE(dev1);
    CAPTURE(dev2);
    CHECK(dev1 > 0.0);
    CHECK(dev2 / dev1 == doctest::Approx(2.0).epsilon(0.1));
  }
}
