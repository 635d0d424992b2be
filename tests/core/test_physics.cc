// The plant and the integrator (docs/MODEL.md sections 3-5 and 8): RK4 order,
// rest, energy dissipation, closed-form steady wheel speeds, inductive sub-steps.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "core/rollout.h"
#include "tests/support/fixtures.h"

using namespace ddtune;
using nlohmann::json;

namespace {

// Gains that keep the paper robot far from the 12 V limiter over 2 s towards
// (5, 5): about 0.3 V at t = 0, and a weak derivative term (K3 KP_tau = 0.1
// V/(m/s)), so the closed loop is smooth and not stiff at dt = 0.02.
json smooth_gains_patch() {
  return {{"K1", 0.03}, {"K2", 6.0}, {"K3", 0.1}, {"K4", 0.1}, {"KP_tau", 1.0}, {"KI_tau", 0.5}};
}

struct RunEnd {
  State<double> X_final{};
  double max_abs_V_cmd = 0;
  long samples = 0;
  bool diverged = false;
};

RunEnd run(const Scenario& sc, const Gains& g) {
  RunEnd r;
  const RolloutStatus st = rollout_observed(sc, g, [&](const Sample<double>& s) {
    r.max_abs_V_cmd = std::max({r.max_abs_V_cmd, std::abs(s.u.V_cmd_r), std::abs(s.u.V_cmd_l)});
    r.X_final = s.X;
    ++r.samples;
  });
  r.diverged = st.diverged;
  return r;
}

double kinetic_energy(const Plant& p, const State<double>& X) {
  return 0.5 * p.mass_eff * X[kV] * X[kV] + 0.5 * p.inertia_eff * X[kOmega] * X[kOmega];
}

}  // namespace

TEST_CASE("RK4 on the smooth closed loop converges with order 4 (Richardson ratio ~16)") {
  struct Variant {
    const char* name;
    json patch;
    double dt;  // coarsest step; then dt/2, dt/4
  };
  const std::vector<Variant> variants = {
      {"paper profile, cg_offset 0.05", json::object(), 0.02},
      {"cg_offset 0, viscous friction 0.01", {{"robot", {{"cg_offset", 0.0}, {"viscous_friction", 0.01}}}}, 0.02},
      // Not back_emf_through_gear = true: its back-emf pole at about -344 1/s decays
      // within the first steps and leaves errors at round-off level (~1e-13 m), with no
      // clean asymptotic ratio at any usable dt.
  };
  for (const Variant& var : variants) {
    SUBCASE(var.name) {
      json patch = {{"controller", smooth_gains_patch()}, {"simulation", {{"duration", 2.0}}}};
      patch.merge_patch(var.patch);
      Config cfg = test::paper_config(patch);
      std::vector<RunEnd> ends;
      for (double dt : {var.dt, var.dt / 2, var.dt / 4}) {
        cfg.scenario.sim.dt = dt;
        ends.push_back(run(cfg.scenario, cfg.gains));
        CAPTURE(dt);
        REQUIRE_FALSE(ends.back().diverged);
        REQUIRE(ends.back().samples == std::lround(2.0 / dt) + 1);
        // The limiter never acts, so the right-hand side is smooth.
        CHECK(ends.back().max_abs_V_cmd < cfg.scenario.motor.V_max);
      }
      CHECK(std::hypot(ends[2].X_final[kX], ends[2].X_final[kY]) > 0.05);  // it did move
      for (int i : {int(kX), int(kY), int(kPhi), int(kV)}) {
        const double d1 = ends[0].X_final[i] - ends[1].X_final[i];
        const double d2 = ends[1].X_final[i] - ends[2].X_final[i];
        CAPTURE(i);
        CAPTURE(d1);
        CAPTURE(d2);
        REQUIRE(std::abs(d2) > 1e-13);  // well above round-off
        const double ratio = d1 / d2;
        CAPTURE(ratio);
        CHECK(ratio > 12.0);
        CHECK(ratio < 20.0);
      }
    }
  }
}

TEST_CASE("zero gains leave the robot at rest exactly") {
  for (bool inductance : {false, true}) {
    CAPTURE(inductance);
    Config cfg = test::paper_config(
        {{"controller", {{"K1", 0.0}, {"K2", 0.0}, {"K3", 0.0}, {"K4", 0.0}, {"KP_tau", 0.0}, {"KI_tau", 0.0}}},
         {"motor", {{"inductance", inductance}}},
         {"simulation", {{"duration", 1.0}}}});
    long samples = 0, bad = 0;
    const RolloutStatus st = rollout_observed(cfg.scenario, cfg.gains, [&](const Sample<double>& s) {
      ++samples;
      const bool still = s.X[kX] == 0.0 && s.X[kY] == 0.0 && s.X[kPhi] == 0.0 && s.X[kV] == 0.0 &&
                         s.X[kOmega] == 0.0 && s.X[kZr] == 0.0 && s.X[kZl] == 0.0 && s.X[kIr] == 0.0 &&
                         s.X[kIl] == 0.0 && s.u.V_r == 0.0 && s.u.V_l == 0.0 && s.u.V_cmd_r == 0.0 &&
                         s.u.V_cmd_l == 0.0 && s.motor.i_r == 0.0 && s.motor.i_l == 0.0;
      if (!still) ++bad;
    });
    CHECK_FALSE(st.diverged);
    CHECK(samples == 1001);
    CHECK(bad == 0);
  }
}

TEST_CASE("with V = 0 and the gear-consistent back emf the kinetic energy never grows") {
  struct Variant {
    const char* name;
    double cg_offset;
    bool inductance;
  };
  for (const Variant& var : {Variant{"cg_offset 0", 0.0, false}, Variant{"cg_offset 0.05", 0.05, false},
                             Variant{"cg_offset 0.05, inductive motor", 0.05, true}}) {
    SUBCASE(var.name) {
      Config cfg = test::paper_config(
          {{"controller", {{"K1", 0.0}, {"K2", 0.0}, {"K3", 0.0}, {"K4", 0.0}, {"KP_tau", 0.0}, {"KI_tau", 0.0}}},
           {"robot", {{"cg_offset", var.cg_offset}}},
           {"motor", {{"back_emf_through_gear", true}, {"inductance", var.inductance}}},
           {"simulation", {{"duration", 0.5}, {"initial_state", {{"v", 1.0}, {"omega", 0.5}}}}}});
      const Scenario& sc = cfg.scenario;
      const Plant p(sc.robot, sc.motor, sc.controller);
      // With the inductive motor the stored magnetic energy L_a i^2 / 2 belongs to
      // the dissipated total too (it starts at 0, the currents at 0).
      auto energy = [&](const State<double>& X) {
        double E = kinetic_energy(p, X);
        if (var.inductance) E += 0.5 * sc.motor.L_a * (X[kIr] * X[kIr] + X[kIl] * X[kIl]);
        return E;
      };
      std::vector<double> E;
      double max_abs_V = 0;
      const RolloutStatus st = rollout_observed(sc, cfg.gains, [&](const Sample<double>& s) {
        E.push_back(energy(s.X));
        max_abs_V = std::max({max_abs_V, std::abs(s.u.V_r), std::abs(s.u.V_l)});
      });
      REQUIRE_FALSE(st.diverged);
      REQUIRE(E.size() == 501);
      CHECK(max_abs_V == 0.0);
      CHECK(E.front() == doctest::Approx(0.5 * p.mass_eff * 1.0 + 0.5 * p.inertia_eff * 0.25).epsilon(1e-15));
      long grew = 0, first_growth = -1;
      for (std::size_t k = 1; k < E.size(); ++k) {
        if (E[k] > E[k - 1] * (1 + 1e-12)) {
          ++grew;
          if (first_growth < 0) first_growth = static_cast<long>(k);
        }
      }
      CAPTURE(first_growth);
      CHECK(grew == 0);
      CHECK(E.back() < 0.5 * E.front());
    }
  }
}

namespace {

// Integrates the plant alone at constant voltages (no controller) with a
// hand-written RK4 of plant_derivative, from rest.
State<double> integrate_constant_voltage(const Plant& p, double V, double h, long steps) {
  State<double> X{};
  auto f = [&](const State<double>& Y) {
    return plant_derivative(p, Y, std::cos(Y[kPhi]), std::sin(Y[kPhi]), V, V, 0.0, 0.0);
  };
  State<double> k1, k2, k3, k4, tmp;
  for (long k = 0; k < steps; ++k) {
    k1 = f(X);
    for (int i = 0; i < kStateSize; ++i) tmp[i] = X[i] + 0.5 * h * k1[i];
    k2 = f(tmp);
    for (int i = 0; i < kStateSize; ++i) tmp[i] = X[i] + 0.5 * h * k2[i];
    k3 = f(tmp);
    for (int i = 0; i < kStateSize; ++i) tmp[i] = X[i] + h * k3[i];
    k4 = f(tmp);
    for (int i = 0; i < kStateSize; ++i) X[i] += h / 6 * (k1[i] + 2 * (k2[i] + k3[i]) + k4[i]);
  }
  return X;
}

}  // namespace

TEST_CASE("a steady voltage gives the closed-form steady wheel speed and current") {
  // Both wheels at V, omega = 0: v' = 0 needs tau = N K_t (V - K_bg w)/R_a - b_v w = 0,
  // so w_ss = N K_t V / (N K_t K_bg + b_v R_a), v_ss = R w_ss, i_ss = (V - K_bg w_ss)/R_a.
  const double V = 6.0;
  for (bool through_gear : {false, true}) {
    for (double bv : {0.0, 0.02}) {
      for (bool inductance : {false, true}) {
        CAPTURE(through_gear);
        CAPTURE(bv);
        CAPTURE(inductance);
        Config cfg = test::paper_config(
            {{"robot", {{"viscous_friction", bv}}},
             {"motor", {{"back_emf_through_gear", through_gear}, {"inductance", inductance}}}});
        const RobotParams& r = cfg.scenario.robot;
        const MotorParams& m = cfg.scenario.motor;
        const Plant p(r, m, cfg.scenario.controller);
        const double N = r.gear_ratio, Kt = m.K_t, Kbg = m.K_b * (through_gear ? N : 1.0);
        const double w_ss = N * Kt * V / (N * Kt * Kbg + bv * m.R_a);
        const double v_ss = r.wheel_radius * w_ss;
        const double i_ss = (V - Kbg * w_ss) / m.R_a;
        CAPTURE(v_ss);
        CAPTURE(i_ss);

        // The closed-form state is an equilibrium of the core's right-hand side.
        State<double> Xss{};
        Xss[kV] = v_ss;
        Xss[kIr] = Xss[kIl] = inductance ? i_ss : 0.0;
        const State<double> d = plant_derivative(p, Xss, 1.0, 0.0, V, V, 0.0, 0.0);
        CHECK(std::abs(d[kV]) < 1e-12 * (V / p.R));  // scale: the voltage term alone is O(V/R) m/s^2
        CHECK(d[kOmega] == 0.0);
        CHECK(std::abs(d[kIr]) < 1e-9);
        CHECK(std::abs(d[kIl]) < 1e-9);
        CHECK(d[kX] == doctest::Approx(v_ss).epsilon(1e-15));

        // Starting from rest it gets there (slowest pole about -6.5 1/s with g = 1).
        const State<double> X = integrate_constant_voltage(p, V, 1e-5, 500'000);  // 5 s
        CHECK(X[kV] == doctest::Approx(v_ss).epsilon(1e-9));
        CHECK(std::abs(X[kOmega]) < 1e-12);
        CHECK(X[kY] == 0.0);
        const MotorOutputs<double> mo = motor_outputs(p, X, V, V);
        CHECK(mo.i_r == doctest::Approx(i_ss).epsilon(1e-6).scale(std::abs(V / m.R_a)));
        CHECK(mo.i_l == doctest::Approx(i_ss).epsilon(1e-6).scale(std::abs(V / m.R_a)));
      }
    }
  }
}

TEST_CASE("the inductive motor at dt = 1 ms is within 1e-6 m of a 100 times finer step") {
  // Fixed target, 5 s, paper gains. The core splits every dt step into
  // substeps_per_step() RK4 sub-steps (12 for the paper's motor at dt = 1 ms);
  // the reference uses 100 times as many on the same dt sample grid, set on the
  // Scenario directly (the config caps substeps at 1000).
  struct Variant {
    const char* name;
    json patch;
    bool one_step_must_fail;  // substeps = 1 is outside 1e-6 here
  };
  const std::vector<Variant> variants = {
      // Here one RK4 step per dt happens to stay within 1e-6 (about 6e-7): see below.
      {"paper gains, target (5, 5)", json::object(), false},
      {"paper gains, target (-3, 4) (large heading error)", {{"target", {{"position", {-3.0, 4.0}}}}}, true},
      // (Also checked once: KP_tau = 100, the limiter saturating: 4.0e-7 with the automatic
      // sub-steps, 5.0e-3 with one step; left out to keep the suite fast.)
  };
  for (const Variant& var : variants) {
    SUBCASE(var.name) {
      json patch = {{"motor", {{"inductance", true}}}};
      patch.merge_patch(var.patch);
      const Config cfg = test::paper_config(patch);
      const Scenario& sc = cfg.scenario;
      const int m_auto = substeps_per_step(sc);
      CHECK(m_auto == 12);
      auto positions = [&](int substeps) {
        Scenario s = sc;
        s.sim.electrical_substeps = substeps;
        std::vector<std::array<double, 2>> p;
        p.reserve(5001);
        const RolloutStatus st = rollout_observed(s, cfg.gains, [&](const Sample<double>& smp) {
          p.push_back({smp.X[kX], smp.X[kY]});
        });
        return std::make_pair(st, p);
      };
      // Plain references, not structured bindings: lambdas (CAPTURE, max_dev)
      // capture them, which clang before 16 does not allow.
      const auto run_auto = positions(0), run_ref = positions(100 * m_auto), run_one = positions(1);
      const RolloutStatus &st_auto = run_auto.first, &st_ref = run_ref.first, &st_one = run_one.first;
      const auto &p_auto = run_auto.second, &p_ref = run_ref.second, &p_one = run_one.second;
      REQUIRE_FALSE(st_auto.diverged);
      REQUIRE_FALSE(st_ref.diverged);
      REQUIRE(p_auto.size() == 5001);
      REQUIRE(p_ref.size() == 5001);
      CHECK(std::hypot(p_ref.back()[0], p_ref.back()[1]) > 1.0);  // it moved

      auto max_dev = [&](const std::vector<std::array<double, 2>>& p) {
        double dev = 0;
        const std::size_t n = std::min(p.size(), p_ref.size());
        for (std::size_t k = 0; k < n; ++k)
          dev = std::max(dev, std::hypot(p[k][0] - p_ref[k][0], p[k][1] - p_ref[k][1]));
        return dev;
      };
      const double dev_auto = max_dev(p_auto);
      CAPTURE(dev_auto);
      CHECK(dev_auto < 1e-6);

      // One RK4 step per dt is stable but much less accurate: the sub-steps are needed.
      const double dev_one = st_one.diverged ? INFINITY : max_dev(p_one);
      CAPTURE(st_one.diverged);
      CAPTURE(dev_one);
      CHECK(dev_one > 10 * dev_auto);
      if (var.one_step_must_fail) CHECK(dev_one > 1e-6);
    }
  }
}

TEST_CASE("deployed at tuned gains, robots other than the paper's are within 1e-8 m of a 100 times finer step") {
  // The gains `ddtune tune tests/data/robots/R.json` gave on 2026-12-25 (the
  // default problem and deployment: 200 Hz, 5 ms late, odometry noise), on
  // their fixed_target scenario; the finer run keeps the controller's samples,
  // latency and noise draws (all in seconds), so only the integration differs.
  // Measured: 2.2e-10 (tiny6), 2.3e-10 (cart12, inductive: 2 exponential
  // sub-steps), 7.4e-12 (small12), 2.6e-12 (heavy24).
  struct Case {
    const char* robot;
    double K1, K2, K4, KP_tau, KI_tau, target;
  };
  const std::vector<Case> cases = {
      {"tiny6", 12.51950108820173, 0.9353961413620325, 0.14849458203481883, 0.20507836298522047, 7.86128417925694,
       0.33177450173272804},
      {"cart12", 9.250450861673821, 1.5814505586795287, 0.5105605692238371, 0.206978150645684, 4.424969737821341,
       0.5560616019671919},
      {"small12", 11.672170248472614, 4.805710036132736, 0.6403995361850565, 0.19586613117956975, 2.790328263682765,
       1.1612107560645486},
      {"heavy24", 11.737706709892588, 3.0872527325017836, 0.2821158987832596, 1.0582307460538463, 7.424995159407049,
       1.3270980069309124},
  };
  for (const Case& c : cases) {
    const std::string robot = c.robot;
    CAPTURE(robot);
    const json doc = {{"base", test::source_path("tests/data/robots/" + robot + ".json")},
                      {"controller",
                       {{"K1", c.K1}, {"K2", c.K2}, {"K3", 10.0}, {"K4", c.K4}, {"KP_tau", c.KP_tau}, {"KI_tau", c.KI_tau},
                        {"anti_windup", "clamp"}, {"integrator_init", "derivative_consistent"}}},
                      {"simulation", {{"dt", 0.001}, {"duration", 4.455}}},
                      {"target", {{"type", "stationary"}, {"position", {c.target, c.target}}}}};
    const Config cfg = parse_config(resolve_base(doc, "."));
    REQUIRE(cfg.scenario.deployment);  // the default deployment
    Scenario fine = cfg.scenario;
    fine.sim.dt = cfg.scenario.sim.dt / 100;
    REQUIRE_FALSE(validate(fine));
    std::vector<std::array<double, 2>> a, b;
    const RolloutStatus sa = rollout_observed(cfg.scenario, cfg.gains, [&](const Sample<double>& s) {
      a.push_back({s.X[kX], s.X[kY]});
    });
    const RolloutStatus sb = rollout_observed(fine, cfg.gains, [&](const Sample<double>& s) {
      if (s.k % 100 == 0) b.push_back({s.X[kX], s.X[kY]});
    });
    REQUIRE_FALSE(sa.diverged);
    REQUIRE_FALSE(sb.diverged);
    REQUIRE(a.size() == b.size());
    double dev = 0;
    for (std::size_t k = 0; k < a.size(); ++k) dev = std::max(dev, std::hypot(a[k][0] - b[k][0], a[k][1] - b[k][1]));
    CHECK(std::hypot(a.back()[0] - c.target, a.back()[1] - c.target) < 0.05);  // it went to the target
    MESSAGE(robot << ": " << dev << " m");
    CHECK(dev < 1e-8);
  }
}
