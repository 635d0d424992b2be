// The deployed controller (docs/MODEL.md section 6a, core/rollout.h): the
// latency of the applied voltage, the noisy readings and the driver's current
// limit, each against a hand computation; and a deployment without latency,
// noise or limit is the plain sampled run, bit for bit.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/base/noise.h"
#include "core/rollout.h"
#include "tests/support/fixtures.h"

using namespace ddtune;
using nlohmann::json;

namespace {

struct DeployTrace {
  std::vector<State<double>> X;
  std::vector<double> V_r, V_l, V_cmd_r, i_r, e_r;
};

DeployTrace deployed_trace(const Scenario& sc, const Gains& g) {
  DeployTrace t;
  rollout_observed(sc, g, [&](const Sample<double>& s) {
    t.X.push_back(s.X);
    t.V_r.push_back(s.u.V_r);
    t.V_l.push_back(s.u.V_l);
    t.V_cmd_r.push_back(s.u.V_cmd_r);
    t.i_r.push_back(s.motor.i_r);
    t.e_r.push_back(s.u.err.e_r);
  });
  return t;
}

/// The paper robot at rest at the origin, a stationary target 1 m ahead, and
/// gains whose first command is K1 KP_tau e_long = 2 V on both motors.
Config ahead_target_config(double duration = 0.05) {
  return test::paper_config({{"simulation", {{"dt", 0.001}, {"duration", duration}}},
                             {"target", {{"type", "stationary"}, {"position", {1.0, 0.0}}}},
                             {"controller",
                              {{"K1", 0.5}, {"K2", 1.0}, {"K3", 0.1}, {"K4", 0.1}, {"KP_tau", 4.0}, {"KI_tau", 1.0},
                               {"integrator_init", "zero"}}}});
}

Deployment quiet_deployment(double rate_hz, double latency_s) {
  Deployment d;
  d.rate_hz = rate_hz;
  d.latency_s = latency_s;
  d.noise_position = d.noise_heading = d.noise_speed = d.noise_yaw_rate = 0;
  return d;
}

bool bits_equal(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

TEST_CASE("latency: the voltage computed at t_k is applied from t_k + latency on, 0 before the first; the integrators are not delayed") {
  const Config cfg = ahead_target_config();
  // 1 kHz (every step) with 2 steps of latency, and 500 Hz (every 2 steps) with 3.
  for (const auto& rl : std::vector<std::pair<double, double>>{{1000.0, 0.002}, {500.0, 0.003}}) {
    const double rate = rl.first, latency = rl.second;  // not a structured binding: clang 14 cannot capture those in CAPTURE
    CAPTURE(rate);
    const long H = std::lround(1.0 / rate / 0.001), L = std::lround(latency / 0.001);
    const Scenario sc = deployed(cfg.scenario, quiet_deployment(rate, latency));
    REQUIRE_FALSE(validate(sc));
    const DeployTrace t = deployed_trace(sc, cfg.gains);
    // By hand: at rest, target dead ahead: e_long = 1, e_phi = e_long' = e_phi' = 0, z = 0,
    // so Err = K1 = 0.5 and V_cmd = KP_tau Err = 2 V on both motors.
    CHECK(t.V_cmd_r[0] == doctest::Approx(2.0).epsilon(1e-15));
    for (long k = 0; k < L; ++k) {
      CAPTURE(k);
      CHECK(t.V_r[static_cast<std::size_t>(k)] == 0.0);
      CHECK(t.V_l[static_cast<std::size_t>(k)] == 0.0);
      // Nothing moves before the first voltage arrives.
      CHECK(t.X[static_cast<std::size_t>(k)][kX] == 0.0);
      CHECK(t.X[static_cast<std::size_t>(k)][kV] == 0.0);
    }
    CHECK(t.V_r[static_cast<std::size_t>(L)] == doctest::Approx(2.0).epsilon(1e-15));
    CHECK(t.X[static_cast<std::size_t>(L + 1)][kV] > 0.0);
    // Every applied voltage is the limited command of the sample `latency` before
    // (V_cmd of a sample is the command computed there, undelayed).
    for (std::size_t k = static_cast<std::size_t>(L); k < t.V_r.size(); ++k) {
      const long j = (static_cast<long>(k) - L) / H * H;
      CAPTURE(k);
      CHECK(bits_equal(t.V_r[k], limit_symmetric(t.V_cmd_r[static_cast<std::size_t>(j)], 12.0)));
    }
    // z' = Err from t_0 on, not delayed: after one period z_r = H dt Err(0).
    CHECK(t.X[static_cast<std::size_t>(H)][kZr] == doctest::Approx(static_cast<double>(H) * 0.001 * 0.5).epsilon(1e-14));
  }
}

TEST_CASE("a deployment without latency, noise or current limit is the plain sampled run, bit for bit") {
  const Config cfg = ahead_target_config(1.0);
  Scenario plain = cfg.scenario;
  plain.controller.mode = ControllerMode::kSampled;
  plain.controller.period = 0.005;
  const DeployTrace a = deployed_trace(plain, cfg.gains);
  const DeployTrace b = deployed_trace(deployed(cfg.scenario, quiet_deployment(200, 0.0)), cfg.gains);
  REQUIRE(a.X.size() == b.X.size());
  CHECK(std::memcmp(a.X.data(), b.X.data(), a.X.size() * sizeof(State<double>)) == 0);
  CHECK(a.V_r == b.V_r);
}

TEST_CASE("current limit: the driver clips the voltage to e +- R_a I_max (quasi-static) and holds |i| at I_max (inductive)") {
  const Config cfg = test::paper_config({{"simulation", {{"dt", 0.001}, {"duration", 0.5}}},
                                         {"target", {{"type", "stationary"}, {"position", {5.0, 0.0}}}}});
  Gains g = cfg.gains;
  g.KP_tau = 100;  // saturates at rest: V = 12 V asked
  Deployment d = quiet_deployment(1000, 0.0);
  d.current_limit = 4.0;
  SUBCASE("quasi-static") {
    const DeployTrace t = deployed_trace(deployed(cfg.scenario, d), g);
    // At rest e = 0: V = R_a I_max = 1.01 x 4 = 4.04 V, i = 4 A (12 V would give 11.9 A).
    CHECK(t.V_r[0] == doctest::Approx(4.04).epsilon(1e-15));
    CHECK(t.i_r[0] == doctest::Approx(4.0).epsilon(1e-15));
    double peak = 0;
    for (std::size_t k = 0; k < t.i_r.size(); ++k) {
      peak = std::max(peak, std::abs(t.i_r[k]));
      // Moving at wheel speed w: V = K_b g w + R_a I_max while 12 V is asked.
      const double w = (t.X[k][kV] + 0.164 * t.X[k][kOmega]) / 0.0975;
      if (t.V_cmd_r[k] > 12 && 0.12939 * w + 4.04 < 12) CHECK(t.V_r[k] == doctest::Approx(0.12939 * w + 4.04).epsilon(1e-12));
    }
    CHECK(peak <= 4.0 * (1 + 1e-12));
    // Without the limit the same run draws 11.9 A at once.
    const DeployTrace free = deployed_trace(deployed(cfg.scenario, quiet_deployment(1000, 0.0)), g);
    CHECK(free.i_r[0] == doctest::Approx(12.0 / 1.01).epsilon(1e-12));
  }
  SUBCASE("inductive") {
    Scenario sc = cfg.scenario;
    sc.motor.inductance = true;
    const DeployTrace t = deployed_trace(deployed(sc, d), g);
    double peak = 0;
    for (double i : t.i_r) peak = std::max(peak, std::abs(i));
    // These gains reverse the voltage between the rails every few steps. The
    // current would swing to +-12 A and more with L_a / R_a = 0.87 ms; the driver
    // holds it at 4 A, passing I_max only by what one RK4 sub-step (0.083 ms)
    // adds before a stage sees the limit reached.
    CHECK(peak > 3.99);
    CHECK(peak < 4.0 * 1.05);
    const DeployTrace free = deployed_trace(deployed(sc, quiet_deployment(1000, 0.0)), g);
    double free_peak = 0;
    for (double i : free.i_r) free_peak = std::max(free_peak, std::abs(i));
    CHECK(free_peak > 10.0);
  }
}

TEST_CASE("current limit: both bounds are e +- R_a I_max, also for a motor whose R_a is not 1") {
  // The paper's R_a is 1.01, where R_a I_max and I_max nearly coincide; at
  // R_a = 0.5 a bound without R_a would let the current reach 2 I_max.
  const Config cfg = test::paper_config({{"motor", {{"R_a", 0.5}}}});
  Deployment d = quiet_deployment(1000, 0.0);
  d.current_limit = 4.0;
  const Scenario sc = deployed(cfg.scenario, d);
  for (const bool inductive : {false, true}) {
    CAPTURE(inductive);
    Scenario s = sc;
    s.motor.inductance = inductive;
    const Plant p = plant_of(s);
    REQUIRE(p.I_max == 4.0);
    REQUIRE(p.Ra == 0.5);
    for (const double w : {0.0, 20.0, -20.0}) {
      CAPTURE(w);
      const double e = p.Kbg * w;
      const double hi = std::clamp(e + 0.5 * 4.0, -p.Vmax, p.Vmax), lo = std::clamp(e - 0.5 * 4.0, -p.Vmax, p.Vmax);
      if (!inductive) {
        // Quasi-static: the voltage asked is clipped to [e - R_a I_max, e + R_a I_max], then to the supply.
        CHECK(driver_voltage(p, 100.0, w, 0.0) == doctest::Approx(hi).epsilon(1e-15));
        CHECK(driver_voltage(p, -100.0, w, 0.0) == doctest::Approx(lo).epsilon(1e-15));
        CHECK(driver_voltage(p, e + 0.5, w, 0.0) == e + 0.5);  // inside the band: as asked
        // The current that voltage drives, (V - e) / R_a: I_max in either direction.
        if (std::abs(e) + 2.0 < p.Vmax) {
          CHECK((driver_voltage(p, 100.0, w, 0.0) - e) / p.Ra == doctest::Approx(4.0).epsilon(1e-12));
          CHECK((driver_voltage(p, -100.0, w, 0.0) - e) / p.Ra == doctest::Approx(-4.0).epsilon(1e-12));
        }
      } else {
        // Inductive: held at the band's edge only while the current is at the limit.
        CHECK(driver_voltage(p, 100.0, w, 4.0) == e + 2.0);
        CHECK(driver_voltage(p, -100.0, w, -4.0) == e - 2.0);
        CHECK(driver_voltage(p, -100.0, w, 3.9) == -100.0);
      }
    }
  }
}

TEST_CASE("noise: readings are the state plus seeded Gaussian draws; the same seed gives the same run, another seed another") {
  // The stream: standard normal (mean 0, variance 1) within sampling error.
  NoiseStream ns(7);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    double d[5];
    ns.next(d);
    for (double x : d) {
      sum += x;
      sum2 += x * x;
    }
  }
  const double mean = sum / (5.0 * n), var = sum2 / (5.0 * n) - mean * mean;
  CHECK(std::abs(mean) < 0.01);  // 4.5 standard errors of 1 / sqrt(1e6)
  CHECK(std::abs(var - 1.0) < 0.01);

  const Config cfg = ahead_target_config(2.0);
  Deployment d = quiet_deployment(200, 0.005);
  d.noise_position = 0.002;
  d.noise_heading = 0.005;
  d.noise_speed = 0.01;
  d.noise_yaw_rate = 0.02;
  const DeployTrace a = deployed_trace(deployed(cfg.scenario, d), cfg.gains);
  const DeployTrace b = deployed_trace(deployed(cfg.scenario, d), cfg.gains);
  CHECK(std::memcmp(a.X.data(), b.X.data(), a.X.size() * sizeof(State<double>)) == 0);
  Deployment d2 = d;
  d2.seed = 2;
  const DeployTrace c = deployed_trace(deployed(cfg.scenario, d2), cfg.gains);
  CHECK(c.X.back()[kX] != a.X.back()[kX]);
  // The metrics' errors are those of the true state, not of the readings.
  for (std::size_t k = 0; k < a.X.size(); k += 97)
    CHECK(a.e_r[k] == doctest::Approx(std::hypot(1.0 - a.X[k][kX], -a.X[k][kY])).epsilon(1e-15));
  // The first command reads noisy x, y: it is not the noise-free 2 V (but close).
  CHECK(a.V_cmd_r[0] != 2.0);
  CHECK(a.V_cmd_r[0] == doctest::Approx(2.0).epsilon(0.05));
}
