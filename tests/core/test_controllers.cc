// The baseline tracking laws (core/controllers.h): each tracks a straight line
// exactly when started on it, each closed loop with the kinematic model obeys
// its paper's error equations (checked against a numerical derivative), Jets
// run through every law, and the NL-PID behind the dispatch is unchanged.
#include <doctest/doctest.h>

#include <ceres/jet.h>

#include <cmath>
#include <string>

#include "core/controllers.h"
#include "core/rollout.h"
#include "tests/support/fixtures.h"
#include "tuner/eval/jet.h"  // the Jet rollout is compiled in the library, not here

using namespace ddtune;
using nlohmann::json;
using Jet6 = ceres::Jet<double, 6>;

namespace {

Gains gains_of(double a, double b, double c, double d, double e, double f) {
  Gains g;
  g.K1 = a, g.K2 = b, g.K3 = c, g.K4 = d, g.KP_tau = e, g.KI_tau = f;
  return g;
}

// Kinematic command of a kinematic law at pose q = (x, y, phi) and time t.
KinematicCommand<double> command(ControlLaw law, const Gains& g, const TargetSample& tg, const std::array<double, 3>& q) {
  const double c = std::cos(q[2]), s = std::sin(q[2]);
  const ReferencePose r = reference_pose(tg);
  const PoseErrors<double> e = pose_errors(tg, r, q[0], q[1], q[2], c, s);
  return law == ControlLaw::kKanayama ? kanayama_command(g, r, e) : samson_command(g, r, e, tg.t);
}

PoseErrors<double> errors_at(const TargetSample& tg, const std::array<double, 3>& q) {
  return pose_errors(tg, reference_pose(tg), q[0], q[1], q[2], std::cos(q[2]), std::sin(q[2]));
}

// The unicycle under a kinematic law, RK4, from q0 for n steps of h.
std::array<double, 3> unicycle(ControlLaw law, const Gains& g, const Target& target, std::array<double, 3> q, double h,
                               int n) {
  auto f = [&](const std::array<double, 3>& x, double t) {
    const KinematicCommand<double> u = command(law, g, evaluate(target, t), x);
    return std::array<double, 3>{u.v * std::cos(x[2]), u.v * std::sin(x[2]), u.omega};
  };
  for (int k = 0; k < n; ++k) {
    const double t = k * h;
    auto add = [](std::array<double, 3> a, double w, const std::array<double, 3>& b) {
      for (int i = 0; i < 3; ++i) a[i] += w * b[i];
      return a;
    };
    const auto k1 = f(q, t), k2 = f(add(q, h / 2, k1), t + h / 2), k3 = f(add(q, h / 2, k2), t + h / 2),
               k4 = f(add(q, h, k3), t + h);
    for (int i = 0; i < 3; ++i) q[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  }
  return q;
}

const Gains kKanayama = gains_of(1.5, 4.0, 3.0, 1.0, 2.0, 5.0);
const Gains kSamson = gains_of(0.8, 3.0, 0.7, 0.4, 2.0, 5.0);
const Gains kFblin = gains_of(2.0, 3.0, 20.0, 1.0, 1.0, 1.0);

Config law_config(const std::string& law, const Gains& g, json target, json sim) {
  json c = {{"law", law}, {"integrator_init", "zero"}};
  for (int i = 0; i < Gains::kSize; ++i) c[Gains::kNames[static_cast<std::size_t>(i)]] = g[i];
  json patch = {{"controller", c}, {"simulation", sim}, {"target", target}};
  return test::paper_config(patch);
}

}  // namespace

TEST_CASE("controllers: names, slots and the integrator_init check") {
  for (const std::string& n : control_law_names()) CHECK(control_law_name(control_law_from_name(n)) == n);
  CHECK(control_law_from_name("pid") == ControlLaw::kInvalid);
  CHECK(law_free_gains(ControlLaw::kKanayama) == std::vector<int>{0, 1, 2, 4, 5});
  CHECK(law_free_gains(ControlLaw::kFblin) == std::vector<int>{0, 1, 2});
  json patch = {{"controller", {{"law", "kanayama"}}}};  // the paper profile's derivative_consistent stays
  CHECK_THROWS_WITH_AS(test::paper_config(patch), doctest::Contains("/controller/integrator_init"), ConfigError);
}

TEST_CASE("controllers: each kinematic law keeps the unicycle exactly on a straight line it starts on") {
  const Target line = LineTarget{{1.0, -2.0}, 0.7, 0.4};
  for (ControlLaw law : {ControlLaw::kKanayama, ControlLaw::kSamson}) {
    CAPTURE(control_law_name(law));
    const Gains& g = law == ControlLaw::kKanayama ? kKanayama : kSamson;
    const std::array<double, 3> q = unicycle(law, g, line, {1.0, -2.0, 0.4}, 0.01, 500);
    const PoseErrors<double> e = errors_at(evaluate(line, 5.0), q);
    CHECK(std::abs(e.e1) < 1e-12);
    CHECK(std::abs(e.e2) < 1e-12);
    CHECK(std::abs(e.e3) < 1e-12);
  }
}

TEST_CASE("controllers: each law on the full plant tracks a straight line it starts on") {
  // Started on the line at the line's speed. The feedback-linearising law
  // inverts the robot and motor model, so it stays on the line to round-off;
  // the PI-based laws start with z = 0, so the wheels first slow down (a
  // transient of a few mm that the integrators remove).
  const json target = {{"type", "line"}, {"position", nullptr}, {"start", {0.0, 1.0}}, {"speed", 0.5}, {"heading", 0.3}};
  const json sim = {{"dt", 0.001}, {"duration", 4.0},
                    {"initial_state", {{"x", 0.0}, {"y", 1.0}, {"phi", 0.3}, {"v", 0.5}, {"omega", 0.0}}}};
  {
    const Config cfg = law_config("fblin", kFblin, target, sim);
    const Metrics m = simulate_metrics(cfg.scenario, cfg.gains);
    REQUIRE_FALSE(m.diverged);
    CHECK(*m.max_error < 1e-9);
    CHECK(m.saturation_fraction == 0.0);
  }
  for (const char* law : {"kanayama", "samson"}) {
    CAPTURE(std::string(law));
    const Config cfg = law_config(law, std::string(law) == "kanayama" ? kKanayama : kSamson, target, sim);
    const Metrics m = simulate_metrics(cfg.scenario, cfg.gains);
    REQUIRE_FALSE(m.diverged);
    CHECK(*m.max_error < 0.02);
    CHECK(*m.final_error < 1e-3);
  }
}

TEST_CASE("controllers: the kinematic closed loops obey their papers' error equations (numerical derivative)") {
  // A circle target (omega_r != 0, p_T'' != 0) and a pose off the reference.
  const Target circle = CircleTarget{{0.5, 0.2}, 2.0, 0.3, 0.1};
  const std::array<double, 3> q = {2.1, 0.9, 2.2};
  const double t = 1.3, h = 1e-5;
  for (ControlLaw law : {ControlLaw::kKanayama, ControlLaw::kSamson}) {
    CAPTURE(control_law_name(law));
    const Gains& g = law == ControlLaw::kKanayama ? kKanayama : kSamson;
    const TargetSample tg = evaluate(circle, t);
    const KinematicCommand<double> u = command(law, g, tg, q);
    const std::array<double, 3> qdot = {u.v * std::cos(q[2]), u.v * std::sin(q[2]), u.omega};
    std::array<double, 3> qp = q, qm = q;
    for (int i = 0; i < 3; ++i) qp[i] += h * qdot[i], qm[i] -= h * qdot[i];
    const PoseErrors<double> ep = errors_at(evaluate(circle, t + h), qp), em = errors_at(evaluate(circle, t - h), qm);
    const double d1 = (ep.e1 - em.e1) / (2 * h), d2 = (ep.e2 - em.e2) / (2 * h), d3 = (ep.e3 - em.e3) / (2 * h);
    const PoseErrors<double> e = errors_at(tg, q);
    const ReferencePose r = reference_pose(tg);
    CHECK(r.omega == doctest::Approx(0.3));  // the circle's rate
    double f1, f2, f3;
    if (law == ControlLaw::kKanayama) {  // Kanayama et al. (1990)
      f1 = u.omega * e.e2 - g.K1 * e.e1;
      f2 = -u.omega * e.e1 + r.v * std::sin(e.e3);
      f3 = -r.v * (g.K2 * e.e2 + g.K3 * std::sin(e.e3));
    } else {  // Samson, k(t) = 2 zeta sqrt(omega_r^2 + b v_r^2 + g0^2)
      const double k = 2 * g.K1 * std::sqrt(r.omega * r.omega + g.K2 * r.v * r.v + g.K4 * g.K4);
      f1 = u.omega * e.e2 - k * e.e1;
      f2 = -u.omega * e.e1 + r.v * std::sin(e.e3);
      f3 = -g.K2 * r.v * std::sin(e.e3) / e.e3 * e.e2 - k * e.e3 - g.K3 * e.e2 * std::sin(t);
    }
    CHECK(d1 == doctest::Approx(f1).epsilon(1e-6));
    CHECK(d2 == doctest::Approx(f2).epsilon(1e-6));
    CHECK(d3 == doctest::Approx(f3).epsilon(1e-6));
  }
  SUBCASE("fblin: with the dynamic extension v' = v'_d and omega = omega_d, e'' = -k_d e' - k_p e") {
    // State (x, y, phi, v); the position error e = p_T - p and e' = p_T' - v (cos, sin).
    const Gains& g = kFblin;
    const std::array<double, 4> s0 = {2.1, 0.9, 2.2, 0.6};
    auto edot = [&](const std::array<double, 4>& s, double tt) {
      const TargetSample tg = evaluate(circle, tt);
      return std::array<double, 2>{tg.vx - s[3] * std::cos(s[2]), tg.vy - s[3] * std::sin(s[2])};
    };
    auto flow = [&](const std::array<double, 4>& s, double tt) {
      const TargetSample tg = evaluate(circle, tt);
      const double c = std::cos(s[2]), sn = std::sin(s[2]);
      const FblinCommand<double> u = fblin_command(g, tg, s[0], s[1], s[3], c, sn);
      return std::array<double, 4>{s[3] * c, s[3] * sn, u.omega, u.v_dot};
    };
    const std::array<double, 4> sd = flow(s0, t);
    std::array<double, 4> sp = s0, sm = s0;
    for (int i = 0; i < 4; ++i) sp[i] += h * sd[i], sm[i] -= h * sd[i];
    const auto ep = edot(sp, t + h), em = edot(sm, t - h), e1 = edot(s0, t);
    const TargetSample tg = evaluate(circle, t);
    const double ex = tg.x - s0[0], ey = tg.y - s0[1];
    CHECK((ep[0] - em[0]) / (2 * h) == doctest::Approx(-g.K2 * e1[0] - g.K1 * ex).epsilon(1e-6));
    CHECK((ep[1] - em[1]) / (2 * h) == doctest::Approx(-g.K2 * e1[1] - g.K1 * ey).epsilon(1e-6));
  }
}

TEST_CASE("controllers: Jets run through every law; derivatives match central differences") {
  const json target = {{"type", "circle"}, {"position", nullptr}, {"center", {0.0, 0.0}}, {"radius", 1.5}, {"rate", 0.3}};
  const json sim = {{"dt", 0.002}, {"duration", 2.0}, {"initial_state", {{"x", 1.3}, {"y", -0.2}, {"phi", 1.4}}}};
  struct Case {
    const char* law;
    Gains g;
  };
  for (const Case& cs : {Case{"kanayama", kKanayama}, Case{"samson", kSamson}, Case{"fblin", kFblin}}) {
    CAPTURE(std::string(cs.law));
    const Config cfg = law_config(cs.law, cs.g, target, sim);
    const Metrics md = simulate_metrics(cfg.scenario, cfg.gains);
    REQUIRE_FALSE(md.diverged);
    GainsT<Jet6> gj;
    for (int i = 0; i < 6; ++i) gj[i] = Jet6(cs.g[i], i);
    const MetricsT<Jet6> mj = simulate_metrics(cfg.scenario, gj);
    REQUIRE_FALSE(mj.diverged);
    CHECK(mj.rms_error->a == doctest::Approx(*md.rms_error).epsilon(1e-12));
    CHECK(mj.control_effort.a == doctest::Approx(md.control_effort).epsilon(1e-12));
    for (int i = 0; i < 6; ++i) {
      CAPTURE(i);
      const double step = 1e-4 * cs.g[i];
      Gains gp = cs.g, gm = cs.g;
      gp[i] += step;
      gm[i] -= step;
      const Metrics mp = simulate_metrics(cfg.scenario, gp), mm = simulate_metrics(cfg.scenario, gm);
      const double fd = (*mp.rms_error - *mm.rms_error) / (2 * step);
      const double fe = (mp.control_effort - mm.control_effort) / (2 * step);
      CHECK(mj.rms_error->v[i] == doctest::Approx(fd).epsilon(1e-4).scale(1e-6 * std::abs(*md.rms_error)));
      CHECK(mj.control_effort.v[i] == doctest::Approx(fe).epsilon(1e-4).scale(1e-6 * md.control_effort));
      const auto used = law_free_gains(control_law_from_name(cs.law));
      if (std::find(used.begin(), used.end(), i) == used.end()) CHECK(mj.rms_error->v[i] == 0.0);
    }
  }
}

TEST_CASE("controllers: the NL-PID behind the dispatch is the NL-PID of core/model.h, bit for bit") {
  const Config cfg = test::paper_config(json::object());
  const Plant p(cfg.scenario.robot, cfg.scenario.motor, cfg.scenario.controller);
  State<double> X{};
  X[kX] = 0.3, X[kY] = -0.1, X[kPhi] = 0.2, X[kV] = 0.1, X[kOmega] = -0.05, X[kZr] = 0.4, X[kZl] = -0.2;
  const TargetSample tg{5, 5, 0.1, 0.0};
  const ControlSignals<double> a = control(p, ControllerCoefficients<double>(cfg.gains), tg, X, std::cos(0.2), std::sin(0.2));
  const ControlSignals<double> b = control(p, LawCoefficients<double>(cfg.gains), tg, X, std::cos(0.2), std::sin(0.2));
  CHECK(a.V_r == b.V_r);
  CHECK(a.V_l == b.V_l);
  CHECK(a.zdot_r == b.zdot_r);
  CHECK(a.zdot_l == b.zdot_l);
  CHECK(a.Err_r == b.Err_r);
}
