// The inductive motor's exponential RK4 (core/exponential.h): the weights
// against closed forms, RK4's weights at A = 0, the identities between them,
// and rollouts of the inductive motor under the default deployment against a
// 100 times finer step, with the convergence order.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/base/rng.h"
#include "core/exponential.h"
#include "core/rollout.h"
#include "experiments/config/tuning_config.h"
#include "tests/support/fixtures.h"

using namespace ddtune;
using nlohmann::json;

namespace {

/// phi_k(z) for a scalar z, in long double from the closed forms (|z| >= 0.5) or the series.
long double phi_ld(int k, long double z) {
  if (std::fabs(static_cast<double>(z)) < 0.5) {
    long double s = 0, term = 1;
    for (int j = 1; j <= k; ++j) term /= j;
    for (int j = 0; j < 40; ++j) {
      s += term;
      term *= z / (j + k + 1);
    }
    return s;
  }
  long double p = std::exp(z);
  long double fact = 1;
  for (int j = 0; j < k; ++j) {
    p = (p - 1 / fact) / z;
    fact *= j + 1;
  }
  return p;
}

double max_abs_diff(const Mat4& a, const Mat4& b) {
  double d = 0;
  for (int i = 0; i < kFastStates; ++i)
    for (int j = 0; j < kFastStates; ++j) d = std::max(d, std::abs(a[i][j] - b[i][j]));
  return d;
}

Mat4 diagonal(double a, double b, double c, double d) {
  Mat4 m{};
  m[0][0] = a, m[1][1] = b, m[2][2] = c, m[3][3] = d;
  return m;
}

/// The largest distance between the positions of two runs, sample by sample.
double position_gap(const Scenario& sc, const Gains& g, int m, int m_ref) {
  auto positions = [&](int substeps) {
    Scenario s = sc;
    s.sim.electrical_substeps = substeps;
    std::vector<std::array<double, 2>> p;
    const RolloutStatus st = rollout_observed(s, g, [&](const Sample<double>& smp) { p.push_back({smp.X[kX], smp.X[kY]}); });
    REQUIRE_FALSE(st.diverged);
    return p;
  };
  const auto a = positions(m), b = positions(m_ref);
  REQUIRE(a.size() == b.size());
  double gap = 0;
  for (std::size_t k = 0; k < a.size(); ++k) gap = std::max(gap, std::hypot(a[k][0] - b[k][0], a[k][1] - b[k][1]));
  return gap;
}

}  // namespace

TEST_CASE("exponential weights: a diagonal A gives the scalar phi functions, A = 0 gives RK4's weights") {
  const double h = 1e-3;
  // Rates from the non-stiff to the very stiff (hA from -1e-4 to -1e3), one
  // matrix each: scaling and squaring shares one scale s among the entries,
  // and each squaring doubles the relative error of the small ones.
  for (const double rate : {-0.1, -1150.0, -20000.0, -1e6}) {
    CAPTURE(rate);
    const ExponentialWeights w = exponential_weights(diagonal(rate, 0.5 * rate, 0.0, 0.25 * rate), h);
    const double scale[4] = {1, 0.5, 0, 0.25};
    for (int i = 0; i < 4; ++i) {
      CAPTURE(i);
      const long double z = static_cast<long double>(h) * rate * scale[i];
      const double p1 = static_cast<double>(phi_ld(1, z)), p2 = static_cast<double>(phi_ld(2, z)),
                   p3 = static_cast<double>(phi_ld(3, z));
      CHECK(w.E[i][i] == doctest::Approx(static_cast<double>(std::exp(z))).epsilon(1e-12).scale(1e-300));
      CHECK(w.E2[i][i] == doctest::Approx(static_cast<double>(std::exp(z / 2))).epsilon(1e-12).scale(1e-300));
      CHECK(w.H[i][i] == doctest::Approx(0.5 * h * static_cast<double>(phi_ld(1, z / 2))).epsilon(1e-13));
      CHECK(w.W1[i][i] == doctest::Approx(h * (p1 - 3 * p2 + 4 * p3)).epsilon(1e-12));
      CHECK(w.W2[i][i] == doctest::Approx(h * (2 * p2 - 4 * p3)).epsilon(1e-12));
      CHECK(w.W3[i][i] == doctest::Approx(h * (4 * p3 - p2)).epsilon(1e-12));
      for (int j = 0; j < 4; ++j)
        if (j != i) CHECK(w.E[i][j] == 0.0);
    }
  }
  // A = 0 (the quasi-static limit): RK4's h/2, h/6, h/3, h/6 exactly.
  const ExponentialWeights r = exponential_weights(Mat4{}, h);
  for (int i = 0; i < 4; ++i) {
    CHECK(r.E[i][i] == 1.0);
    CHECK(r.H[i][i] == doctest::Approx(h / 2).epsilon(1e-15));
    CHECK(r.W1[i][i] == doctest::Approx(h / 6).epsilon(1e-15));
    CHECK(r.W2[i][i] == doctest::Approx(h / 3).epsilon(1e-15));
    CHECK(r.W3[i][i] == doctest::Approx(h / 6).epsilon(1e-15));
  }
}

TEST_CASE("exponential weights: a coupled A (the paper's motor and wheels) obeys e^(hA) = (e^(hA/2))^2 and hA phi1 = E - I") {
  // The paper's inductive plant's linear part, as the rollout builds it.
  const Config cfg = test::paper_config({{"motor", {{"inductance", true}}}});
  const Plant p = plant_of(cfg.scenario);
  double linear[kFastStates][kFastStates];
  fast_linear_part(p, linear);
  Mat4 A{};
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) A[r][c] = linear[r][c];
  CHECK(A[2][2] == doctest::Approx(-p.Ra / p.La));  // the electrical pole
  CHECK(A[0][2] != 0.0);                            // the current's torque moves v
  CHECK(A[2][0] != 0.0);                            // the back-EMF of v
  for (double h : {1e-4, 5e-4, 1e-3, 2e-2}) {
    CAPTURE(h);
    const ExponentialWeights w = exponential_weights(A, h);
    Mat4 sq{}, hA_phi1{}, E_minus_I = w.E;
    for (int i = 0; i < 4; ++i) E_minus_I[i][i] -= 1;
    // phi1(hA) from the weights: W1 + 2 W2 + W3 = h phi1(hA).
    Mat4 phi1{};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) phi1[i][j] = (w.W1[i][j] + 2 * w.W2[i][j] + w.W3[i][j]) / h;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) {
          sq[i][j] += w.E2[i][k] * w.E2[k][j];
          hA_phi1[i][j] += h * A[i][k] * phi1[k][j];
        }
    CHECK(max_abs_diff(sq, w.E) < 1e-13);
    CHECK(max_abs_diff(hA_phi1, E_minus_I) < 1e-12);
  }
}

TEST_CASE("the inductive motor under the default deployment: within 1e-6 m of a 100 times finer step, at order 4") {
  // Robots with armature inductance (the paper's motor, the test AGV and
  // cart) at the gains `ddtune tune` found for each with its defaults (the
  // default deployment: 200 Hz, one period late, noise), on a fixed target 3 m
  // away and on a circle. The automatic sub-step count is
  // max(2, ceil(2 dt R_a / L_a)): 3, 2 and 2; the reference takes 100 times
  // as many. (At the paper's start
  // gains the deployed loop chatters, and runs that far apart at any step are
  // no test of the integrator: quasi-static runs differ as much.)
  struct Case {
    std::string robot;
    Gains tuned;
  };
  const std::vector<Case> cases = {
      {"paper", {10.266994454025015, 212.0215605180908, 10.0, 5.412654701800414, 0.021989984605503974,
                 0.4250348646134188}},
      {test::source_path("tests/data/robots/agv24i.json"),
       {12.946271640231254, 1.9546218500508803, 10.0, 0.7058784027239551, 0.2965847888528756, 7.785888679706964}},
      {test::source_path("tests/data/robots/cart12.json"),
       {9.841426182506684, 1.6664922039872359, 10.0, 0.5212542852660251, 0.1890812951478284, 4.589450442409534}}};
  const json fixed = {{"type", "stationary"}, {"position", {3.0, 1.0}}};
  const json circle = {{"type", "circle"}, {"center", {0, 0}}, {"radius", 1.5}, {"rate", 0.3}};
  for (const Case& c : cases)
    for (const json& target : {fixed, circle}) {
      CAPTURE(c.robot);
      CAPTURE(target.dump());
      const Config cfg = tuning_config_from({{"base", c.robot},
                                             {"motor", {{"inductance", true}}},
                                             {"simulation", {{"dt", 0.001}, {"duration", 5}}},
                                             {"target", target}},
                                            ".");
      REQUIRE(cfg.scenario.deployment);
      REQUIRE(exponential_motor(cfg.scenario));
      const int m = substeps_per_step(cfg.scenario);
      const double motor_rate = cfg.scenario.motor.R_a / cfg.scenario.motor.L_a;
      CHECK(m == std::max(2, static_cast<int>(std::ceil(2 * 0.001 * motor_rate))));
      const double gap_auto = position_gap(cfg.scenario, c.tuned, 0, 100 * m);
      // Halve the sub-step from 2 to 4: the error falls by about 2^4.
      const double gap_two = position_gap(cfg.scenario, c.tuned, 2, 100 * m);
      const double gap_four = position_gap(cfg.scenario, c.tuned, 4, 100 * m);
      CAPTURE(m);
      CAPTURE(gap_auto);
      CAPTURE(gap_two);
      CAPTURE(gap_four);
      CHECK(gap_auto < 1e-6);
      CHECK(gap_two > 8 * gap_four);  // order 4 (at least 3 asked)
    }
}

TEST_CASE("the fast states' block form: A' y + N equals plant_derivative's fast rows, and the blocks do not couple") {
  // fast_blocks and fast_remainder (core/rollout.h) split the inductive
  // plant's fast rows into (v, i_r + i_l) and (omega, i_r - i_l) blocks and
  // the rest; the rollout integrates them in that form. At random states of
  // each inductive robot (a cg offset included), the form must give the rows
  // plant_derivative computes, and the full A must have no entry between the blocks.
  for (const std::string& robot : {std::string("paper"), test::source_path("tests/data/robots/agv24i.json"),
                                  test::source_path("tests/data/robots/cart12.json")}) {
    CAPTURE(robot);
    const Config cfg = tuning_config_from({{"base", robot}, {"motor", {{"inductance", true}}}, {"robot", {{"cg_offset", 0.03}}}}, ".");
    const Plant p = plant_of(cfg.scenario);
    REQUIRE(p.d_md != 0.0);
    double A[kFastStates][kFastStates];
    fast_linear_part(p, A);
    // In the coordinates (v, i_s, omega, i_d): S A S^-1 between the blocks.
    CHECK(A[0][2] == A[0][3]);  // v sees i_r and i_l alike
    CHECK(A[1][2] == -A[1][3]);  // omega their difference
    CHECK(A[2][0] == A[3][0]);  // the back-EMF of v in both
    CHECK(A[2][1] == -A[3][1]);  // omega's opposite
    CHECK(A[0][1] == 0.0);
    CHECK(A[1][0] == 0.0);
    CHECK(A[2][3] == 0.0);
    CHECK(A[3][2] == 0.0);
    double B[2][2][2];
    fast_blocks(p, B);
    Rng rng(7);
    for (int trial = 0; trial < 200; ++trial) {
      State<double> X{};
      for (double& x : X) x = rng.uniform(-3.0, 3.0);
      const double V_r = rng.uniform(-12.0, 12.0), V_l = rng.uniform(-12.0, 12.0);
      const double c = std::cos(X[kPhi]), s = std::sin(X[kPhi]);
      const State<double> f = plant_derivative(p, X, c, s, V_r, V_l, 0.0, 0.0);
      const FastVec<double> want = {f[kV], f[kIr] + f[kIl], f[kOmega], f[kIr] - f[kIl]};
      const FastVec<double> y = fast_coordinates(X);
      const FastVec<double> n = fast_remainder(p, X, (V_r + V_l) * p.inv_La, (V_r - V_l) * p.inv_La);
      for (int b = 0; b < 2; ++b)
        for (int r = 0; r < 2; ++r) {
          const int i = 2 * b + r;
          const double got = B[b][r][0] * y[2 * b] + B[b][r][1] * y[2 * b + 1] + n[i];
          CAPTURE(i);
          CHECK(got == doctest::Approx(want[i]).epsilon(1e-12).scale(1e-6 * std::abs(p.inv_La)));
        }
      // And the change of coordinates round-trips the state to the last bits
      // of the larger current (the sum and difference round at its scale).
      State<double> back = X;
      put_fast_coordinates(back, y);
      const double larger = std::max(std::abs(X[kIr]), std::abs(X[kIl]));
      CHECK(std::abs(back[kIr] - X[kIr]) <= 0x1p-52 * larger);
      CHECK(std::abs(back[kIl] - X[kIl]) <= 0x1p-52 * larger);
      CHECK(back[kV] == X[kV]);
      CHECK(back[kOmega] == X[kOmega]);
    }
  }
}
