// System identification (tuner/identify, experiments/studies/identification):
// recovery of known parameters from logs ddtune simulates itself, with and
// without noise; a parameter the log cannot see reported as such; the
// Jacobian against central differences; the log reader's bad input.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/base/rng.h"
#include "experiments/config/config_error.h"
#include "experiments/config/tuning_config.h"
#include "experiments/studies/identification.h"
#include "tests/support/fixtures.h"

using namespace ddtune;

namespace {

/// The paper's robot with a viscous friction (a value to recover).
void paper_robot(RobotParams& r, MotorParams& m) {
  const Config cfg = test::paper_config(nlohmann::json::object());
  r = cfg.scenario.robot;
  m = cfg.scenario.motor;
  r.viscous_friction = 0.002;
}

/// An excitation: seeded piecewise-constant voltages, held for 0.3 to 0.8 s,
/// both motors alike when `straight` (no turning); rows every `period` s.
RobotLog excitation(double seconds, double period, bool straight, std::uint64_t seed) {
  RobotLog log;
  Rng rng(seed);
  double hold_until = 0, vr = 0, vl = 0;
  for (long k = 0; k * period <= seconds + 1e-9; ++k) {
    const double t = static_cast<double>(k) * period;
    if (t >= hold_until) {
      hold_until = t + rng.uniform(0.3, 0.8);
      const double mean = rng.uniform(-8.0, 8.0), turn = straight ? 0.0 : rng.uniform(-4.0, 4.0);
      vr = mean + turn;
      vl = mean - turn;
    }
    log.t.push_back(t);
    log.V_r.push_back(vr);
    log.V_l.push_back(vl);
  }
  return log;
}

/// The log's signals from a replay through (r, m), with measurement noise of
/// the given standard deviations (0: exact), seeded.
void record(RobotLog& log, const RobotParams& r, const MotorParams& m, const std::vector<int>& signals,
            const std::vector<double>& noise, std::uint64_t seed) {
  // Measured signals must exist before the replay reads its start state.
  for (int s : signals) log.signal[static_cast<std::size_t>(s)].assign(log.rows(), 0.0);
  const auto sim = replay_log(r, m, log);
  Rng rng(seed);
  for (std::size_t i = 0; i < signals.size(); ++i) {
    auto& y = log.signal[static_cast<std::size_t>(signals[i])];
    for (std::size_t k = 0; k < log.rows(); ++k)
      y[k] = sim[k][static_cast<std::size_t>(signals[i])] + (noise[i] > 0 ? noise[i] * rng.normal() : 0.0);
  }
}

const Estimate& estimate_of(const IdentifyResult& res, int p) {
  for (const Estimate& e : res.estimates)
    if (e.parameter == p) return e;
  FAIL("no estimate");
  return res.estimates.front();
}

bool reported_unidentifiable(const IdentifyResult& res, int p) {
  for (const Unidentifiable& u : res.unidentifiable)
    for (int q : u.parameters)
      if (q == p) return true;
  return false;
}

const std::vector<int> kPoseAndCurrents = {kLogX, kLogY, kLogPhi, kLogV, kLogOmega, kLogIr, kLogIl};

}  // namespace

TEST_CASE("identify: the replay of a log reproduces its own signals, and a log's first state is its start") {
  RobotParams r;
  MotorParams m;
  paper_robot(r, m);
  RobotLog log = excitation(5.0, 0.01, false, 3);
  record(log, r, m, kPoseAndCurrents, std::vector<double>(7, 0.0), 1);
  const auto again = replay_log(r, m, log);
  for (std::size_t k = 0; k < log.rows(); ++k)
    for (int s : kPoseAndCurrents) CHECK(again[k][static_cast<std::size_t>(s)] == log.signal[static_cast<std::size_t>(s)][k]);
  CHECK(log.signal[kLogX][0] == 0.0);
  CHECK(std::abs(log.signal[kLogX].back()) + std::abs(log.signal[kLogY].back()) > 0.5);  // it moved
}

TEST_CASE("identify: a noise-free log gives back the parameters it was made with") {
  RobotParams truth;
  MotorParams motor;
  paper_robot(truth, motor);
  RobotLog log = excitation(20.0, 0.01, false, 5);
  record(log, truth, motor, kPoseAndCurrents, std::vector<double>(7, 0.0), 1);
  // The guess: every free parameter off by 20-50 %.
  RobotParams g = truth;
  MotorParams gm = motor;
  g.I_body *= 1.5;
  g.I_wheel *= 0.6;
  g.cg_offset = 0.0;
  g.viscous_friction = 0.0;
  set_parameter(g, gm, kFreeKt, 1.2 * motor.K_t);
  gm.R_a *= 0.8;
  IdentifyOptions o;
  o.starts = 2;
  const IdentifyResult res = identify(g, gm, log, o);
  INFO(res.message);
  REQUIRE(res.converged);
  CHECK(estimate_of(res, kFreeIBody).value == doctest::Approx(truth.I_body).epsilon(1e-6));
  CHECK(estimate_of(res, kFreeIWheel).value == doctest::Approx(truth.I_wheel).epsilon(1e-5));
  CHECK(estimate_of(res, kFreeCgOffset).value == doctest::Approx(truth.cg_offset).epsilon(1e-6));
  CHECK(estimate_of(res, kFreeViscous).value == doctest::Approx(truth.viscous_friction).epsilon(1e-5));
  CHECK(estimate_of(res, kFreeKt).value == doctest::Approx(motor.K_t).epsilon(1e-7));
  CHECK(estimate_of(res, kFreeRa).value == doctest::Approx(motor.R_a).epsilon(1e-7));
  CHECK(res.motor.K_b == doctest::Approx(motor.K_b).epsilon(1e-7));  // K_b follows K_t
  CHECK(res.unidentifiable.empty());
  CHECK(res.warnings.empty());
  for (int s : kPoseAndCurrents) CHECK(res.rms_fit[static_cast<std::size_t>(s)] < 1e-6);
  // I_body and I_wheel_diam enter the model only as I_body + 2 I_wheel_diam.
  // Freed both: I_wheel_diam is named and stays at the guess, and I_body,
  // which depends on it, has no standard error either.
  o.free.push_back(kFreeIWheelDiam);
  g.I_wheel_diam *= 3;
  const IdentifyResult both = identify(g, gm, log, o);
  const Estimate& wd = estimate_of(both, kFreeIWheelDiam);
  CHECK(reported_unidentifiable(both, kFreeIWheelDiam));
  CHECK(std::isnan(wd.standard_error));
  CHECK(wd.value == doctest::Approx(g.I_wheel_diam).epsilon(1e-3));
  CHECK(reported_unidentifiable(both, kFreeIBody));
  CHECK(std::isnan(estimate_of(both, kFreeIBody).standard_error));
  // Their sum is right.
  CHECK(estimate_of(both, kFreeIBody).value + 2 * wd.value ==
        doctest::Approx(truth.I_body + 2 * truth.I_wheel_diam).epsilon(1e-6));
  CHECK_FALSE(reported_unidentifiable(both, kFreeRa));
}

TEST_CASE("identify: with measurement noise the estimates fall within their stated uncertainty") {
  RobotParams truth;
  MotorParams motor;
  paper_robot(truth, motor);
  const std::vector<double> noise = {0.002, 0.002, 0.005, 0.01, 0.02, 0.05, 0.05};
  RobotLog log = excitation(30.0, 0.01, false, 9);
  record(log, truth, motor, kPoseAndCurrents, noise, 17);
  RobotParams g = truth;
  MotorParams gm = motor;
  g.I_body *= 1.3;
  g.I_wheel *= 1.4;
  g.cg_offset = 0.02;
  set_parameter(g, gm, kFreeKt, 0.9 * motor.K_t);
  gm.R_a *= 1.2;
  IdentifyOptions o;
  o.starts = 2;
  const IdentifyResult res = identify(g, gm, log, o);
  INFO(res.message);
  REQUIRE(res.converged);
  // The noise levels it estimates are the ones put in.
  for (std::size_t i = 0; i < kPoseAndCurrents.size(); ++i)
    CHECK(res.noise[static_cast<std::size_t>(kPoseAndCurrents[i])] == doctest::Approx(noise[i]).epsilon(0.05));
  // Every identifiable estimate within 3.5 standard errors of the truth
  // (seeded: the draw is fixed; 3.5 sigma leaves each a 1 in 2000 chance).
  const RobotParams& t = truth;
  const std::vector<std::pair<int, double>> want = {{kFreeIBody, t.I_body},       {kFreeIWheel, t.I_wheel},
                                                    {kFreeCgOffset, t.cg_offset}, {kFreeViscous, t.viscous_friction},
                                                    {kFreeKt, motor.K_t},         {kFreeRa, motor.R_a}};
  for (const auto& pv : want) {  // not a structured binding: CAPTURE is a lambda (clang 14)
    const int p = pv.first;
    const double v = pv.second;
    const Estimate& e = estimate_of(res, p);
    CAPTURE(std::string(free_parameter_name(p)));
    CAPTURE(e.value);
    CAPTURE(e.standard_error);
    REQUIRE(std::isfinite(e.standard_error));
    CHECK(e.standard_error > 0);
    CHECK(std::abs(e.value - v) < 3.5 * e.standard_error);
    CHECK(e.standard_error < 0.1 * std::abs(v));  // a 30 s log pins them down
  }
  // The fit's errors are the noise, on the fitted and on the held-out rows
  // (predicted from fitted segment states with the fitted parameters).
  for (std::size_t i = 0; i < kPoseAndCurrents.size(); ++i) {
    const auto s = static_cast<std::size_t>(kPoseAndCurrents[i]);
    CHECK(res.rms_fit[s] < 1.1 * noise[i]);
    CHECK(res.rms_holdout[s] < 2.0 * noise[i]);
    CHECK(res.rms_guess[s] > 2.0 * noise[i]);
  }
}

TEST_CASE("identify: a log without turning cannot see the yaw inertia, and says so") {
  RobotParams truth;
  MotorParams motor;
  paper_robot(truth, motor);
  RobotLog log = excitation(15.0, 0.01, true, 4);
  record(log, truth, motor, {kLogX, kLogY, kLogV, kLogOmega}, {0.002, 0.002, 0.01, 0.02}, 8);
  RobotParams g = truth;
  g.I_body *= 1.5;
  IdentifyOptions o;
  o.starts = 1;
  o.free = {kFreeIBody, kFreeIWheel, kFreeKt};
  const IdentifyResult res = identify(g, motor, log, o);
  // Only the noise's small yaw rates at the segments' starts excite it: not
  // available, or a relative standard error above 50 %, and named.
  CHECK(reported_unidentifiable(res, kFreeIBody));
  const Estimate& ib = estimate_of(res, kFreeIBody);
  CHECK((std::isnan(ib.standard_error) || ib.standard_error > 0.5 * std::abs(ib.value)));
  bool advised = false;
  for (const Unidentifiable& u : res.unidentifiable) advised = advised || u.why.find("turn") != std::string::npos;
  CHECK(advised);
  // The straight-line parameters are still found.
  CHECK(std::isfinite(estimate_of(res, kFreeKt).standard_error));
  CHECK_FALSE(reported_unidentifiable(res, kFreeKt));
}

TEST_CASE("identify: the Jets' Jacobian of the residuals agrees with central differences") {
 for (const bool inductive : {false, true}) {  // the inductive motor's replay takes ETDRK4 steps
  CAPTURE(inductive);
  RobotParams truth;
  MotorParams motor;
  paper_robot(truth, motor);
  motor.inductance = inductive;
  RobotLog log = excitation(6.0, 0.01, false, 2);
  record(log, truth, motor, kPoseAndCurrents, {0.002, 0.002, 0.005, 0.01, 0.02, 0.05, 0.05}, 3);
  IdentifyOptions o;  // the default free parameters
  std::vector<double> theta;
  for (int p : o.free) theta.push_back(1.1 * parameter_value(truth, motor, p) + (p == kFreeCgOffset ? 0.01 : 0.0));
  std::vector<double> J;
  const std::vector<double> r0 = identify_residuals(truth, motor, log, o, theta, &J);
  const std::size_t n = theta.size();
  REQUIRE(J.size() == r0.size() * n);
  for (std::size_t j = 0; j < n; ++j) {
    CAPTURE(std::string(free_parameter_name(o.free[j])));
    // (The inductive replay's longer chain of operations rounds at 1e-15: a 1e-6 step leaves
    // the smallest columns to round-off; 1e-4 keeps the truncation below the tolerance.)
    const double h = (inductive ? 1e-4 : 1e-6) * std::max(std::abs(theta[j]), 1e-3);
    std::vector<double> tp = theta, tm = theta;
    tp[j] += h;
    tm[j] -= h;
    const auto rp = identify_residuals(truth, motor, log, o, tp, nullptr);
    const auto rm = identify_residuals(truth, motor, log, o, tm, nullptr);
    double num = 0, diff = 0;
    for (std::size_t i = 0; i < r0.size(); ++i) {
      const double fd = (rp[i] - rm[i]) / (2 * h);
      num += fd * fd;
      diff += (fd - J[i * n + j]) * (fd - J[i * n + j]);
    }
    CHECK(std::sqrt(diff) <= 1e-5 * std::sqrt(num) + 1e-9);
  }
 }
}

TEST_CASE("identify: the log reader names the file, the line or column, and what is wrong") {
  const std::string head = "t,V_r,V_l,x,v\n";
  auto error_of = [](const std::string& text, double v_max = 12, std::size_t free = 2) {
    try {
      (void)parse_log(text, "run.csv", v_max, free);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string ok = head;
  for (int k = 0; k < 10; ++k) ok += std::to_string(0.02 * k) + ",1,1,0,0\n";
  CHECK(error_of(ok) == "no error");
  const RobotLog good = parse_log(ok, "run.csv", 12, 2);
  CHECK(good.rows() == 10);
  CHECK(good.has(kLogX));
  CHECK(good.has(kLogV));
  CHECK_FALSE(good.has(kLogPhi));
  // A simulate trajectory.csv's other columns are accepted.
  CHECK(error_of("t,x,y,phi,v,omega,x_T,y_T,e_r,e_phi,V_r,V_l,V_r_cmd,V_l_cmd,tau_r,tau_l,i_r,i_l,z_r,z_l\n"
                 "0,0,0,0,0,0,1,1,1,0,1,1,1,1,0,0,0,0,0,0\n0.1,0,0,0,0,0,1,1,1,0,1,1,1,1,0,0,0,0,0,0\n"
                 "0.2,0,0,0,0,0,1,1,1,0,1,1,1,1,0,0,0,0,0,0\n0.3,0,0,0,0,0,1,1,1,0,1,1,1,1,0,0,0,0,0,0\n") == "no error");
  auto with_row = [&](int at, const std::string& row) {
    std::string s = head;
    for (int k = 0; k < 10; ++k) s += k == at ? row + "\n" : std::to_string(0.02 * k) + ",1,1,0,0\n";
    return s;
  };
  CHECK(error_of(with_row(3, "0.06,nan,1,0,0")) == "run.csv:5: column 2: 'nan' is not a finite number");
  CHECK(error_of(with_row(3, "0.06,1,inf,0,0")) == "run.csv:5: column 3: 'inf' is not a finite number");
  CHECK(error_of(with_row(3, "0.06,1,1,abc,0")) == "run.csv:5: column 4: 'abc' is not a finite number");
  CHECK(error_of(with_row(3, "0.06,1,1,0x10,0")) == "run.csv:5: column 4: '0x10' is not a finite number");
  CHECK(error_of(with_row(3, "0.06,1,1,1e300,0")).find("run.csv:5: column 4: 1e+300 is beyond +-1e9") == 0);
  CHECK(error_of(with_row(3, "0.04,1,1,0,0")).find("run.csv:5: t = 0.04 does not increase") == 0);  // a repeat
  CHECK(error_of(with_row(3, "0.005,1,1,0,0")).find("does not increase") != std::string::npos);  // backwards
  CHECK(error_of(with_row(3, "0.06,13,1,0,0")) == "run.csv:5: V_r = 13 V is beyond the motor's V_max of 12 V");
  CHECK(error_of(with_row(3, "0.06,1,1,0")) == "run.csv:5: 4 fields where the header has 5");
  CHECK(error_of(with_row(3, "0.06")) == "run.csv:5: 1 field where the header has 5");
  CHECK(error_of("t,V_r,V_l,x\n0,1,1,0\n1e-11,1,1,0\n2e-11,1,1,0\n3e-11,1,1,0\n").find("spans 3e-11 s") != std::string::npos);
  CHECK(error_of("t,V_r,x\n0,1,0\n") == "run.csv:1: the required column 'V_l' is missing");
  CHECK(error_of("V_r,V_l,x\n1,1,0\n") == "run.csv:1: the required column 't' is missing");
  CHECK(error_of("t,V_r,V_l\n0,1,1\n").find("run.csv:1: no measured signal") == 0);
  CHECK(error_of("t,V_r,V_l,x,speed\n0,1,1,0,0\n").find("run.csv:1: unknown column 'speed'") == 0);
  CHECK(error_of("t,V_r,V_l,x,x\n0,1,1,0,0\n") == "run.csv:1: column 'x' appears twice");
  CHECK(error_of("t,V_r,V_l,x\n0,1,1,0\n0.1,1,1,0\n0.2,1,1,0\n", 12, 7).find("run.csv: 3 rows: a fit of 7 free") == 0);
  CHECK(error_of("").find("run.csv: empty") == 0);
  // The free list.
  CHECK_THROWS_WITH_AS(parse_free_list("I_body,mass", "--free"), doctest::Contains("unknown parameter 'mass'"),
                       ConfigError);
  CHECK_THROWS_WITH_AS(parse_free_list("I_body,I_body", "--free"), doctest::Contains("named twice"), ConfigError);
  CHECK(parse_free_list("cg_offset, R_a", "--free") == std::vector<int>{kFreeCgOffset, kFreeRa});
}

TEST_CASE("identify: an excitation's predicted standard errors match a Monte Carlo of refits of its logs") {
  RobotParams truth;
  MotorParams motor;
  paper_robot(truth, motor);
  DesignOptions d;
  d.free = {kFreeIBody, kFreeIWheel, kFreeCgOffset, kFreeKt, kFreeRa};
  d.seconds = 12;
  d.candidates = 4;
  const DesignResult design = design_excitation(truth, motor, d);
  REQUIRE(design.predicted.size() == d.free.size());
  for (const Estimate& e : design.predicted) REQUIRE(std::isfinite(e.standard_error));
  // The chosen candidate is the best by its criterion.
  for (double c : design.criterion) CHECK(design.criterion[static_cast<std::size_t>(design.chosen)] <= c);
  // Refits of 16 noisy recordings of it.
  constexpr int kRefits = 16;
  std::vector<std::vector<double>> values(d.free.size());
  IdentifyOptions o;
  o.free = d.free;
  o.starts = 1;
  for (int r = 0; r < kRefits; ++r) {
    RobotLog log = design.log;
    Rng rng(100 + static_cast<std::uint64_t>(r));
    for (int s : d.signals)
      for (double& y : log.signal[static_cast<std::size_t>(s)]) y += d.noise[static_cast<std::size_t>(s)] * rng.normal();
    const IdentifyResult fit = identify(truth, motor, log, o);
    REQUIRE(fit.converged);
    for (std::size_t j = 0; j < d.free.size(); ++j) values[j].push_back(fit.estimates[j].value);
  }
  for (std::size_t j = 0; j < d.free.size(); ++j) {
    double mean = 0, var = 0;
    for (double v : values[j]) mean += v / kRefits;
    for (double v : values[j]) var += (v - mean) * (v - mean) / (kRefits - 1);
    const double sd = std::sqrt(var), predicted = design.predicted[j].standard_error;
    CAPTURE(std::string(free_parameter_name(d.free[j])));
    CAPTURE(sd);
    CAPTURE(predicted);
    MESSAGE(std::string(free_parameter_name(d.free[j])) << ": refits' SD " << sd << ", predicted " << predicted);
    // 16 refits estimate a standard deviation to about 18 %: within a factor
    // 0.55 to 1.6 at 3 sigma; the mean within 4 standard errors of the truth.
    CHECK(sd > 0.55 * predicted);
    CHECK(sd < 1.6 * predicted);
    CHECK(std::abs(mean - design.predicted[j].value) < 4 * predicted / std::sqrt(kRefits) + 1e-12);
  }
}

TEST_CASE("identify: the inductive motor's replay (ETDRK4) is the answer at a 16 times finer step") {
  RobotParams r;
  MotorParams m;
  paper_robot(r, m);
  m.inductance = true;  // L_a / R_a = 0.87 ms: the replay's step is 0.44 ms
  RobotLog log = excitation(5.0, 0.01, false, 3);
  for (int s : kPoseAndCurrents) log.signal[static_cast<std::size_t>(s)].assign(log.rows(), 0.0);
  const double h = replay_step(m);
  CHECK(h == doctest::Approx(0.5 * m.L_a / m.R_a));
  const auto coarse = replay_log(r, m, log), fine = replay_log(r, m, log, h / 16);
  double dx = 0, di = 0, peak_i = 0;
  for (std::size_t k = 0; k < log.rows(); ++k) {
    dx = std::max({dx, std::abs(coarse[k][kLogX] - fine[k][kLogX]), std::abs(coarse[k][kLogY] - fine[k][kLogY])});
    di = std::max({di, std::abs(coarse[k][kLogIr] - fine[k][kLogIr]), std::abs(coarse[k][kLogIl] - fine[k][kLogIl])});
    peak_i = std::max(peak_i, std::abs(fine[k][kLogIr]));
  }
  MESSAGE("replay at " << h * 1e3 << " ms against " << h / 16 * 1e3 << " ms: position " << dx << " m, current " << di
                       << " A (peak " << peak_i << " A)");
  CHECK(dx < 1e-6);
  CHECK(di < 1e-6 * peak_i);
  CHECK(peak_i > 1);  // the voltage steps drive real current transients
}

TEST_CASE("identify: an inductive motor's parameters from a noisy log recorded at a finer step fall within their uncertainty") {
  RobotParams truth;
  MotorParams motor;
  paper_robot(truth, motor);
  motor.inductance = true;
  const std::vector<double> noise = {0.002, 0.002, 0.005, 0.01, 0.02, 0.05, 0.05};
  RobotLog log = excitation(10.0, 0.01, false, 11);
  // The log from a replay 16 times finer than the fit's own: the fit's step must not bias it.
  for (int s : kPoseAndCurrents) log.signal[static_cast<std::size_t>(s)].assign(log.rows(), 0.0);
  const auto sim = replay_log(truth, motor, log, replay_step(motor) / 16);
  Rng rng(23);
  for (std::size_t i = 0; i < kPoseAndCurrents.size(); ++i)
    for (std::size_t k = 0; k < log.rows(); ++k)
      log.signal[static_cast<std::size_t>(kPoseAndCurrents[i])][k] =
          sim[k][static_cast<std::size_t>(kPoseAndCurrents[i])] + noise[i] * rng.normal();
  RobotParams g = truth;
  MotorParams gm = motor;
  g.I_body *= 1.3;
  g.cg_offset = 0.02;
  set_parameter(g, gm, kFreeKt, 0.9 * motor.K_t);
  gm.R_a *= 1.2;
  IdentifyOptions o;
  o.starts = 4;
  const IdentifyResult res = identify(g, gm, log, o);
  INFO(res.message);
  REQUIRE(res.converged);
  const std::vector<std::pair<int, double>> want = {{kFreeIBody, truth.I_body}, {kFreeCgOffset, truth.cg_offset},
                                                    {kFreeKt, motor.K_t},       {kFreeRa, motor.R_a}};
  for (const auto& pv : want) {
    const Estimate& e = estimate_of(res, pv.first);
    CAPTURE(std::string(free_parameter_name(pv.first)));
    CAPTURE(e.value);
    CAPTURE(e.standard_error);
    REQUIRE(std::isfinite(e.standard_error));
    CHECK(std::abs(e.value - pv.second) < 3.5 * e.standard_error);
  }
  for (std::size_t i = 0; i < kPoseAndCurrents.size(); ++i)
    CHECK(res.rms_fit[static_cast<std::size_t>(kPoseAndCurrents[i])] < 1.1 * noise[i]);
}
