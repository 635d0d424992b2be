// Sensitivity and robustness (tuner/analysis/sensitivity.h, experiments/studies/sensitivity_report.h):
// sensitivity.json against docs/sensitivity.schema.json, Jet derivatives against
// central differences, the Gauss-Newton covariance against repeated fits, the
// seeded Monte Carlo (determinism for any thread count), the factor
// distributions, Spearman's rank correlation and the robust problem's cost.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <doctest/doctest.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/rng.h"
#include "cost/problem.h"
#include "cost/robot_problem.h"
#include "experiments/config/tuning_config.h"
#include "experiments/studies/sensitivity_report.h"
#include "tests/support/fixtures.h"
#include "tests/support/process.h"
#include "tests/support/schema.h"
#include "tuner/analysis/sensitivity.h"

using namespace ddtune;
using ddtune::test::SchemaValidator;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// ------------------------------------------------------------------ fixtures

/// A 3 s approach to a stationary target 1.4 m away.
json approach_scenario() {
  return json::parse(R"({
    "name": "approach",
    "simulation": {"dt": 0.002, "duration": 3},
    "target": {"type": "stationary", "position": [1.0, 1.0]},
    "terms": {"rms_error": 1, "overshoot": {"weight": 1, "scale": 0.05},
              "saturation_excess": {"weight": 1, "scale": 20}}
  })");
}

/// A 3 s circle of radius 1 m at 0.5 rad/s, the robot starting 0.36 m behind the
/// target and already moving: the distance never comes near the heading gate,
/// and with small KP_tau the motors never saturate, so the cost is smooth.
json circle_scenario() {
  return json::parse(R"({
    "name": "circle",
    "simulation": {"dt": 0.002, "duration": 3,
                   "initial_state": {"x": 0.8, "y": -0.3, "phi": 1.2, "v": 0.3}},
    "target": {"type": "circle", "center": [0, 0], "radius": 1, "rate": 0.5},
    "terms": {"rms_error": 1, "control_effort": {"weight": 0.01, "scale": 1},
              "energy": {"weight": 0.01, "scale": 1}}
  })");
}

/// The paper configuration with a tuning section of the given scenarios (and
/// extra tuning keys) and an optional sensitivity section.
Config config_with(const json& scenarios, const json& extra_tuning = json::object(),
                   const json& sensitivity = nullptr) {
  json tuning = {{"scenarios", scenarios}};
  tuning.merge_patch(extra_tuning);
  json patch = {{"tuning", tuning}};
  if (!sensitivity.is_null()) patch["sensitivity"] = sensitivity;
  return test::paper_config(patch);
}

/// Paper gains with a PI small enough that no motor saturates on the circle.
Gains smooth_gains(const Config& cfg) {
  Gains g = cfg.gains;
  g.KP_tau = 0.5;
  g.KI_tau = 0.2;
  return g;
}

using test::TempDir;

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs `body` with `threads` OpenMP threads and restores the previous setting.
template <typename Body>
auto sens_with_threads(int threads, const Body& body) {
  const int before = omp_get_max_threads();
  omp_set_num_threads(threads);
  auto r = body();
  omp_set_num_threads(before);
  return r;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size() && i < 20; ++i) s += v[i] + "\n";
  return s;
}

bool mentions(const std::vector<std::string>& errors, const std::string& needle) {
  return std::any_of(errors.begin(), errors.end(), [&](const std::string& e) { return e.find(needle) != std::string::npos; });
}

// ------------------------------------------------------------------ helpers

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double sd_of(const std::vector<double>& v) {
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

bool same_robustness(const Robustness& a, const Robustness& b) {
  return a.factors == b.factors && a.cost == b.cost && a.mean == b.mean && a.stddev == b.stddev &&
         a.worst == b.worst && a.cvar == b.cvar && a.nominal == b.nominal && a.quantiles == b.quantiles &&
         a.diverged_fraction == b.diverged_fraction && a.missed_arrival_fraction == b.missed_arrival_fraction &&
         a.spearman == b.spearman;
}

}  // namespace

// ------------------------------------------------------------------ tests

TEST_CASE("sensitivity: real output validates against the schema") {
  const json sens = json::parse(R"({
    "samples": 8, "seed": 3, "cvar_alpha": 0.75,
    "uncertain": {"m_body": {"spread": 0.1}, "R_a": {"spread": 0.2, "distribution": "uniform"},
                  "V_max": {"spread": 0.05, "distribution": "normal"}},
    "sweep": {"points": 5, "decades": 0.5},
    "sobol": {"base_samples": 8, "bootstrap": 20, "confidence": 0.9, "scenario": "approach"},
    "morris": {"trajectories": 3, "levels": 4}
  })");
  const json extra = {{"free", {"K1", "K3", "KP_tau", "KI_tau"}},
                      {"constraints", {{{"metric", "peak_voltage"}, {"max", 12}, {"scenario", "circle"}}}}};
  const Config cfg = config_with(json::array({approach_scenario(), circle_scenario()}), extra, sens);
  const TuningSetup setup = parse_tuning(cfg);
  const SensitivityOptions o = parse_sensitivity(cfg, setup.problem);
  REQUIRE(o.samples == 8);
  REQUIRE(o.global_scenario == 0);

  TempDir dir("sens_schema");
  const nlohmann::ordered_json returned = run_sensitivity(setup, o, cfg.gains, dir.path, false);
  REQUIRE(fs::exists(dir.path / "sensitivity.json"));
  for (const auto& f : fs::directory_iterator(dir.path))
    CHECK_MESSAGE(f.path().filename() == "sensitivity.json", "unexpected file without plots: " << f.path());
  const std::string text = read_text(dir.path / "sensitivity.json");
  CHECK(text == returned.dump(2) + "\n");
  const json out = json::parse(text);  // what a reader sees: NaN and infinity are null there

  const json schema = json::parse(read_text(fs::path(DDTUNE_SOURCE_DIR) / "docs" / "sensitivity.schema.json"));
  CHECK(schema.at("$schema") == "https://json-schema.org/draft/2020-12/schema");
  const SchemaValidator validator(schema, /*listed_keys_only=*/true);  // every key written is in the schema
  const auto errors = validator.validate(out);
  INFO(joined(errors));
  CHECK(errors.empty());

  // The output has what the schema's maps are for.
  CHECK(out["global"]["sobol"]["indices"].size() == 4);
  CHECK(out["global"]["morris"]["effects"].size() == 4);
  CHECK(out["sweeps"][0]["metrics"].contains("circle"));
  CHECK(out["robustness"]["parameters"].size() == 3);

  SUBCASE("the validator rejects a missing required key") {
    for (const char* ptr : {"/local/gauss_newton/condition_number", "/robustness/main_driver",
                            "/global/sobol/indices/K1/total_interval", "/sweeps/2/metrics/circle/energy",
                            "/problem/constraints/0/scenario"}) {
      json bad = out;
      const json::json_pointer p(ptr);
      REQUIRE(bad.contains(p));
      bad[p.parent_pointer()].erase(p.back());
      const auto e = validator.validate(bad);
      INFO(ptr << "\n" << joined(e));
      CHECK(mentions(e, "required key \"" + p.back() + "\" is missing"));
    }
  }
  SUBCASE("the validator rejects a wrong type") {
    for (const auto& entry : std::vector<std::pair<std::string, json>>{
             {"/robustness/samples", "8"},
             {"/robustness/samples", 8.5},
             {"/local/cost", nullptr},
             {"/global/sobol/indices/KP_tau/first", "0.1"},
             {"/sweeps/0/cost/1", nullptr},
             {"/local/gauss_newton/warnings", "none"},
             {"/local/terms/0/gradient/K2", json::array()}}) {
      const std::string& ptr = entry.first;  // not a structured binding: INFO's lambda captures it
      const json& value = entry.second;
      json bad = out;
      bad[json::json_pointer(ptr)] = value;
      const auto e = validator.validate(bad);
      INFO(ptr << " = " << value.dump() << "\n" << joined(e));
      CHECK(mentions(e, ptr + ": expected type"));
    }
  }
  SUBCASE("the validator rejects unknown keys and gains") {
    json bad = out;
    bad["local"]["extra"] = 1;
    bad["global"]["morris"]["effects"]["K7"] = out["global"]["morris"]["effects"]["K1"];
    const auto e = validator.validate(bad);
    INFO(joined(e));
    CHECK(mentions(e, "/local/extra"));
    CHECK(mentions(e, "/global/morris/effects/K7"));
  }
}

TEST_CASE("sensitivity: the derivative check passes where J is smooth and flags where the runs chatter") {
  // Smooth: the circle with small PI gains never saturates.
  {
    const Config cfg = config_with(json::array({circle_scenario()}));
    const TuningSetup setup = parse_tuning(cfg);
    const Gains g = smooth_gains(cfg);
    const LocalSensitivity L = local_sensitivity(setup.problem, setup.space, g);
    const DerivativeCheck D = check_derivatives(setup.problem, g, L);
    REQUIRE(D.finite_difference.size() == 6);
    CHECK(D.all_agree());
    CHECK(D.warnings.empty());
    for (int i = 0; i < Gains::kSize; ++i)
      CHECK(D.finite_difference[static_cast<std::size_t>(i)] ==
            doctest::Approx(L.gradient[static_cast<std::size_t>(i)]).epsilon(0.05).scale(1e-9));
  }
  // Chattering: the paper's gains on the robot-relative far target, 72 m away,
  // saturated all along. J is not smooth at the scale of a step, and forward
  // mode and central differences part by orders of magnitude.
  {
    const Config cfg = test::paper_config(json::object());
    TuningProblem p = robot_relative_problem(cfg.scenario);
    const auto far = std::find_if(p.scenarios.begin(), p.scenarios.end(), [](const CostScenario& c) { return c.name == "far"; });
    REQUIRE(far != p.scenarios.end());
    p.scenarios = {*far};
    p.constraints.clear();
    SearchSpace space;
    space.start = cfg.gains;
    const LocalSensitivity L = local_sensitivity(p, space, cfg.gains);
    const DerivativeCheck D = check_derivatives(p, cfg.gains, L);
    CHECK_FALSE(D.all_agree());
    REQUIRE_FALSE(D.warnings.empty());
    CHECK(D.warnings.front().find("is not reliable at these gains") != std::string::npos);
  }
}

TEST_CASE("sensitivity: local derivatives agree with central differences") {
  const Config cfg = config_with(json::array({circle_scenario()}));
  const TuningSetup setup = parse_tuning(cfg);
  const TuningProblem& p = setup.problem;
  const Gains g = smooth_gains(cfg);
  const Evaluation<double> e0 = evaluate(p, g);
  REQUIRE_FALSE(e0.diverged);
  REQUIRE(e0.metrics[0].saturation_fraction == 0.0);

  const LocalSensitivity L = local_sensitivity(p, setup.space, g);
  CHECK(L.cost == doctest::Approx(e0.cost).epsilon(1e-12));
  REQUIRE(L.gradient.size() == 6);
  REQUIRE(L.elasticity.size() == 6);

  // The rms_error term of the circle, for a per-term check.
  const auto term = std::find_if(L.terms.begin(), L.terms.end(),
                                 [](const LocalSensitivity::Term& t) { return t.metric == "rms_error"; });
  REQUIRE(term != L.terms.end());
  CHECK(term->value == doctest::Approx(*e0.metrics[0].rms_error).epsilon(1e-12));

  for (int i = 0; i < Gains::kSize; ++i) {
    const double h = 1e-4 * g[i];
    Gains gp = g, gm = g;
    gp[i] += h;
    gm[i] -= h;
    const Evaluation<double> ep = evaluate(p, gp), em = evaluate(p, gm);
    REQUIRE(ep.metrics[0].saturation_fraction == 0.0);
    REQUIRE(em.metrics[0].saturation_fraction == 0.0);
    const double fd = (ep.cost - em.cost) / (2 * h);
    const double ad = L.gradient[static_cast<std::size_t>(i)];
    INFO(Gains::kNames[static_cast<std::size_t>(i)] << ": Jet " << ad << ", central difference " << fd);
    CHECK(std::abs(fd - ad) <= 1e-4 * std::abs(ad) + 1e-8);
    // Elasticity: k / J dJ/dk, by definition and against the difference quotient.
    const double el = L.elasticity[static_cast<std::size_t>(i)];
    CHECK(el == doctest::Approx(g[i] / L.cost * ad).epsilon(1e-12));
    CHECK(std::abs(el - g[i] / e0.cost * fd) <= 1e-4 * std::abs(el) + 1e-8);
    // The rms_error term the same way.
    const double fd_rms = (*ep.metrics[0].rms_error - *em.metrics[0].rms_error) / (2 * h);
    const double ad_rms = term->gradient[static_cast<std::size_t>(i)];
    CHECK(std::abs(fd_rms - ad_rms) <= 1e-4 * std::abs(ad_rms) + 1e-8);
    CHECK(term->elasticity[static_cast<std::size_t>(i)] == doctest::Approx(g[i] / term->value * ad_rms).epsilon(1e-12));
  }
  // The gradient is not trivially zero.
  CHECK(std::abs(L.gradient[0]) > 1e-3);
}

TEST_CASE("sensitivity: Gauss-Newton covariance matches the sample covariance of repeated fits") {
  // y_i = a + b x_i + sigma z_i on x_i evenly in [0, 2] (a and b correlated).
  const int m = 50, draws = 2000;
  const double a = 0.7, b = -1.3, sigma = 0.2;
  std::vector<double> x(m), jac;
  for (int i = 0; i < m; ++i) {
    x[static_cast<std::size_t>(i)] = 2.0 * i / (m - 1);
    jac.push_back(1.0);  // d(model)/da
    jac.push_back(x[static_cast<std::size_t>(i)]);  // d(model)/db
  }
  // Analytic (J^T J)^-1.
  double sx = 0, sxx = 0;
  for (double xi : x) {
    sx += xi;
    sxx += xi * xi;
  }
  const double det = m * sxx - sx * sx;
  const double inv[2][2] = {{sxx / det, -sx / det}, {-sx / det, m / det}};

  Rng rng(20240611);
  std::vector<double> ea, eb;
  double mean_C[2][2] = {{0, 0}, {0, 0}};
  double mean_s2 = 0;
  for (int d = 0; d < draws; ++d) {
    std::vector<double> y(m);
    for (int i = 0; i < m; ++i) y[static_cast<std::size_t>(i)] = a + b * x[static_cast<std::size_t>(i)] + sigma * rng.normal();
    // Closed-form linear least squares.
    double sy = 0, sxy = 0;
    for (int i = 0; i < m; ++i) {
      sy += y[static_cast<std::size_t>(i)];
      sxy += x[static_cast<std::size_t>(i)] * y[static_cast<std::size_t>(i)];
    }
    const double bh = (m * sxy - sx * sy) / det, ah = (sy - bh * sx) / m;
    ea.push_back(ah);
    eb.push_back(bh);
    std::vector<double> r(m);
    double rr = 0;
    for (int i = 0; i < m; ++i) {
      r[static_cast<std::size_t>(i)] = y[static_cast<std::size_t>(i)] - ah - bh * x[static_cast<std::size_t>(i)];
      rr += r[static_cast<std::size_t>(i)] * r[static_cast<std::size_t>(i)];
    }
    double s2 = -1;
    const auto C = gauss_newton_covariance(jac, r, 2, &s2);
    REQUIRE(C.size() == 2);
    // One draw: s^2 = |r|^2 / (m - p) and C = s^2 (J^T J)^-1 exactly (up to rounding).
    CHECK(s2 == doctest::Approx(rr / (m - 2)).epsilon(1e-12));
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        CHECK(C[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] ==
              doctest::Approx(s2 * inv[i][j]).epsilon(1e-9));
    mean_s2 += s2 / draws;
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) mean_C[i][j] += C[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] / draws;
  }
  const double s2 = sigma * sigma;
  // E[s^2] = sigma^2: the mean over 2000 draws has relative sd sqrt(2 / 48) / sqrt(2000) ~ 0.5 %.
  CHECK(mean_s2 == doctest::Approx(s2).epsilon(0.02));
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) CHECK(mean_C[i][j] == doctest::Approx(s2 * inv[i][j]).epsilon(0.02));
  // The sample covariance of the 2000 estimates (relative sd of a variance ~ 3 %).
  const double ma = mean_of(ea), mb = mean_of(eb);
  CHECK(ma == doctest::Approx(a).epsilon(0.01));
  CHECK(mb == doctest::Approx(b).epsilon(0.01));
  double caa = 0, cbb = 0, cab = 0;
  for (int d = 0; d < draws; ++d) {
    caa += (ea[static_cast<std::size_t>(d)] - ma) * (ea[static_cast<std::size_t>(d)] - ma) / (draws - 1);
    cbb += (eb[static_cast<std::size_t>(d)] - mb) * (eb[static_cast<std::size_t>(d)] - mb) / (draws - 1);
    cab += (ea[static_cast<std::size_t>(d)] - ma) * (eb[static_cast<std::size_t>(d)] - mb) / (draws - 1);
  }
  CHECK(caa == doctest::Approx(s2 * inv[0][0]).epsilon(0.1));
  CHECK(cbb == doctest::Approx(s2 * inv[1][1]).epsilon(0.1));
  CHECK(std::abs(cab - s2 * inv[0][1]) <= 0.1 * s2 * std::sqrt(inv[0][0] * inv[1][1]));
  CHECK(inv[0][1] < 0);  // the design does correlate the estimates

  SUBCASE("an unidentifiable direction gets no variance, not infinity") {
    // Model a + b + c x: a and b enter only through their sum.
    std::vector<double> j3, r(static_cast<std::size_t>(m));
    for (int i = 0; i < m; ++i) {
      j3.insert(j3.end(), {1.0, 1.0, x[static_cast<std::size_t>(i)]});
      r[static_cast<std::size_t>(i)] = sigma * rng.normal();
    }
    const auto C = gauss_newton_covariance(j3, r, 3);
    for (const auto& row : C)
      for (double c : row) CHECK(std::isfinite(c));
    // Along (1, -1, 0) the pseudo-inverse gives zero variance.
    const double v = C[0][0] - C[0][1] - C[1][0] + C[1][1];
    CHECK(std::abs(v) < 1e-9 * C[2][2]);
  }
}

TEST_CASE("sensitivity: the Gauss-Newton report is honest: not available with the reason, never a negative eigenvalue") {
  const int m = 40;
  const std::vector<std::string> names{"a", "b", "c"};
  std::vector<double> x(m), r(m);
  for (int i = 0; i < m; ++i) {
    x[static_cast<std::size_t>(i)] = -1.0 + 2.0 * i / (m - 1);
    r[static_cast<std::size_t>(i)] = 0.01 * std::sin(7.0 * i);  // small, fixed "noise"
  }
  auto design = [&](double ca, double cb, double cc, double scale = 1.0) {
    std::vector<double> j;
    for (int i = 0; i < m; ++i) {
      const double xi = x[static_cast<std::size_t>(i)];
      j.insert(j.end(), {scale * ca, scale * cb * xi, scale * cc * xi * xi});
    }
    return j;
  };
  SUBCASE("well posed: the closed-form covariance, eigenvalues ascending and positive") {
    const std::vector<double> j = design(1, 1, 1);
    const GaussNewtonFit F = analyse_gauss_newton(j, r, 3, names);
    REQUIRE(F.available);
    CHECK(F.not_available.empty());
    REQUIRE(F.eigenvalues.size() == 3);
    CHECK(F.eigenvalues[0] > 0);
    CHECK(F.eigenvalues[0] <= F.eigenvalues[1]);
    CHECK(F.eigenvalues[1] <= F.eigenvalues[2]);
    // Against the normal equations solved directly (well conditioned here).
    double s2 = 0;
    for (double ri : r) s2 += ri * ri / (m - 3);
    const auto C = gauss_newton_covariance(j, r, 3);
    for (int i = 0; i < 3; ++i) {
      CHECK(F.identifiable[static_cast<std::size_t>(i)]);
      CHECK(F.standard_error[static_cast<std::size_t>(i)] ==
            doctest::Approx(std::sqrt(C[static_cast<std::size_t>(i)][static_cast<std::size_t>(i)])).epsilon(1e-12));
    }
    // Var(a) for a + b x + c x^2 on a symmetric grid: (Sxx^2 ... ) by Cramer; check one entry and symmetry.
    double S0 = m, S2 = 0, S4 = 0;
    for (double xi : x) {
      S2 += xi * xi;
      S4 += xi * xi * xi * xi;
    }
    const double var_a = s2 * S4 / (S0 * S4 - S2 * S2), var_b = s2 / S2;  // x odd moments vanish on the grid
    CHECK(C[0][0] == doctest::Approx(var_a).epsilon(1e-9));
    CHECK(C[1][1] == doctest::Approx(var_b).epsilon(1e-9));
    CHECK(C[0][1] == doctest::Approx(C[1][0]).epsilon(1e-12));
    CHECK(std::isfinite(F.condition_number));
    CHECK(F.condition_number == doctest::Approx(F.eigenvalues[2] / F.eigenvalues[0]).epsilon(1e-12));
    for (const auto& row : F.correlation)
      for (double c : row) CHECK((c >= -1 && c <= 1));
  }
  SUBCASE("rank deficient: the null direction's parameters have no standard error, not 0") {
    std::vector<double> j;
    for (int i = 0; i < m; ++i) j.insert(j.end(), {1.0, 1.0, x[static_cast<std::size_t>(i)]});  // a, b only as a + b
    const GaussNewtonFit F = analyse_gauss_newton(j, r, 3, names);
    REQUIRE(F.available);
    REQUIRE(F.eigenvalues.size() == 3);
    CHECK(F.eigenvalues[0] >= 0);  // sigma^2: never negative, unlike an eigen-solve of J^T J in rounding
    CHECK(F.eigenvalues[0] < 1e-8 * F.eigenvalues[2]);
    CHECK_FALSE(F.identifiable[0]);
    CHECK_FALSE(F.identifiable[1]);
    CHECK(F.identifiable[2]);
    CHECK(std::isnan(F.standard_error[0]));
    CHECK(std::isnan(F.standard_error[1]));
    CHECK(F.standard_error[2] > 0);
    CHECK(std::isinf(F.condition_number));
    const bool named = std::any_of(F.warnings.begin(), F.warnings.end(), [](const std::string& w) {
      return w.find("does not determine the combination +a -b") != std::string::npos ||
             w.find("does not determine the combination -a +b") != std::string::npos;
    });
    CHECK(named);
    for (const std::string& w : F.warnings) CHECK(w.size() < 200);  // no 230-digit fixed-point numbers
  }
  SUBCASE("tangents that grew without bound (a chattering run): not available, and why") {
    const GaussNewtonFit F = analyse_gauss_newton(design(1, 1, 1, 1e125), r, 3, names);
    CHECK_FALSE(F.available);
    CHECK(F.not_available.find("tangents reach 1e+125") != std::string::npos);
    CHECK(F.eigenvalues.empty());
    CHECK(F.standard_error.empty());
    REQUIRE(F.warnings.size() == 1);
    CHECK(F.warnings[0].rfind("Gauss-Newton fit not available: ", 0) == 0);
  }
  SUBCASE("a tangent that is not finite: not available") {
    std::vector<double> j = design(1, 1, 1);
    j[7] = NAN;
    const GaussNewtonFit F = analyse_gauss_newton(j, r, 3, names);
    CHECK_FALSE(F.available);
    CHECK(F.not_available.find("not finite") != std::string::npos);
  }
  SUBCASE("a zero Jacobian: not available (no standard error of 0)") {
    const GaussNewtonFit F = analyse_gauss_newton(std::vector<double>(3 * m, 0.0), r, 3, names);
    CHECK_FALSE(F.available);
    CHECK(F.not_available.find("zero") != std::string::npos);
    CHECK(F.standard_error.empty());
  }
  SUBCASE("no more residuals than parameters: not available") {
    const std::vector<double> j(9, 1.0), r3(3, 0.1);
    const GaussNewtonFit F = analyse_gauss_newton(j, r3, 3, names);
    CHECK_FALSE(F.available);
    CHECK(F.not_available.find("3 residuals for 3 free gains") != std::string::npos);
  }
  SUBCASE("extreme but legitimate column scales: the SVD keeps the well-scaled part") {
    const GaussNewtonFit F = analyse_gauss_newton(design(1e4, 1, 1e-4), r, 3, names);
    REQUIRE(F.available);
    for (double e : F.eigenvalues) CHECK(e >= 0);
    CHECK(F.identifiable[0]);
    CHECK(F.standard_error[0] > 0);
  }
}

TEST_CASE("sensitivity: robustness is identical for a seed and different for another") {
  const Config cfg = config_with(json::array({approach_scenario()}));
  const TuningSetup setup = parse_tuning(cfg);
  SensitivityOptions o;
  o.uncertain = default_uncertainty();
  o.samples = 12;
  o.seed = 5;
  const Robustness r1 = robustness(setup.problem, cfg.gains, o);
  const Robustness r2 = robustness(setup.problem, cfg.gains, o);
  REQUIRE(r1.cost.size() == 12);
  CHECK(same_robustness(r1, r2));
  const Robustness t1 = sens_with_threads(1, [&] { return robustness(setup.problem, cfg.gains, o); });
  const Robustness t2 = sens_with_threads(2, [&] { return robustness(setup.problem, cfg.gains, o); });
  CHECK(same_robustness(t1, t2));
  CHECK(same_robustness(t1, r1));
  // Sanity of the statistics.
  CHECK(r1.nominal == evaluate(setup.problem, cfg.gains).cost);
  CHECK(r1.worst == *std::max_element(r1.cost.begin(), r1.cost.end()));
  CHECK(r1.mean == doctest::Approx(mean_of(r1.cost)).epsilon(1e-12));
  CHECK(r1.stddev == doctest::Approx(sd_of(r1.cost)).epsilon(1e-12));
  CHECK(r1.quantiles.size() == 5);
  CHECK(r1.cvar <= r1.worst);
  CHECK(r1.cvar >= r1.quantiles[2].second);
  CHECK(r1.spearman.size() == o.uncertain.size());
  CHECK(r1.stddev > 0);

  SensitivityOptions other = o;
  other.seed = 6;
  const Robustness r3 = robustness(setup.problem, cfg.gains, other);
  CHECK(r3.nominal == r1.nominal);
  CHECK(r3.factors != r1.factors);
  CHECK(r3.cost != r1.cost);
  long differing = 0;
  for (std::size_t s = 0; s < r1.cost.size(); ++s) differing += r1.cost[s] != r3.cost[s];
  CHECK(differing == static_cast<long>(r1.cost.size()));
}

TEST_CASE("sensitivity: draw_factors respects spreads and distributions") {
  const std::vector<UncertainParameter> u = {{"m_body", 0.2, Distribution::kUniform},
                                             {"R_a", 0.1, Distribution::kNormal},
                                             {"K_t", 0.0, Distribution::kNormal},
                                             {"V_max", 0.0, Distribution::kUniform},
                                             {"half_track", 0.05, Distribution::kNormal}};
  const long n = 20000;
  const auto f = draw_factors(u, n, 11);
  REQUIRE(f.size() == static_cast<std::size_t>(n));
  std::vector<std::vector<double>> col(u.size());
  for (const auto& row : f) {
    REQUIRE(row.size() == u.size());
    for (std::size_t j = 0; j < u.size(); ++j) col[j].push_back(row[j]);
  }
  CHECK(draw_factors(u, n, 11) == f);
  CHECK(draw_factors(u, n, 12) != f);

  // Uniform: 1 + s z, z uniform in [-1, 1]; sd s / sqrt(3).
  {
    const auto& c = col[0];
    const double s = 0.2;
    CHECK(*std::min_element(c.begin(), c.end()) >= 1 - s);
    CHECK(*std::max_element(c.begin(), c.end()) <= 1 + s);
    // It does fill the interval.
    CHECK(*std::min_element(c.begin(), c.end()) < 1 - 0.99 * s);
    CHECK(*std::max_element(c.begin(), c.end()) > 1 + 0.99 * s);
    const double sd = s / std::sqrt(3.0);
    CHECK(std::abs(mean_of(c) - 1) < 4 * sd / std::sqrt(static_cast<double>(n)));
    CHECK(sd_of(c) == doctest::Approx(sd).epsilon(0.03));
  }
  // Normal truncated at |z| <= 3: sd of the truncated standard normal is
  // sqrt(1 - 2 * 3 phi(3) / (2 Phi(3) - 1)) ~ 0.9866.
  const double phi3 = std::exp(-4.5) / std::sqrt(2 * M_PI);
  const double mass = std::erf(3 / std::sqrt(2.0));
  const double trunc_sd = std::sqrt(1 - 2 * 3 * phi3 / mass);
  for (std::size_t j : {std::size_t{1}, std::size_t{4}}) {
    const auto& c = col[j];
    const double s = u[j].spread;
    for (double x : c) REQUIRE(std::abs(x - 1) <= 3 * s * (1 + 1e-12));
    // Not uniform: beyond 2 sigma there is about 4.3 % of the mass (uniform in [-3, 3] would give 33 %).
    const auto beyond = std::count_if(c.begin(), c.end(), [&](double x) { return std::abs(x - 1) > 2 * s; });
    CHECK(static_cast<double>(beyond) / n == doctest::Approx(0.0428).epsilon(0.15));
    CHECK(std::abs(mean_of(c) - 1) < 4 * s / std::sqrt(static_cast<double>(n)));
    CHECK(sd_of(c) == doctest::Approx(s * trunc_sd).epsilon(0.03));
  }
  // Zero spread: exactly 1, whatever the distribution.
  for (std::size_t j : {std::size_t{2}, std::size_t{3}})
    for (double x : col[j]) REQUIRE(x == 1.0);
}

TEST_CASE("sensitivity: spearman") {
  std::vector<double> a, b, rev;
  for (int i = 1; i <= 10; ++i) {
    a.push_back(i);
    b.push_back(std::exp(0.7 * i) - 3);  // monotone but far from linear
    rev.push_back(-i * i * i);
  }
  CHECK(spearman(a, b) == doctest::Approx(1.0).epsilon(1e-14));
  CHECK(spearman(b, a) == doctest::Approx(1.0).epsilon(1e-14));
  CHECK(spearman(a, rev) == doctest::Approx(-1.0).epsilon(1e-14));
  // Ties get average ranks: a = (1, 2, 2, 3, 4) has ranks (1, 2.5, 2.5, 4, 5),
  // b = (10, 30, 20, 40, 50) has (1, 3, 2, 4, 5). Pearson of the ranks:
  // s_ab = 9.5, s_aa = 9.5, s_bb = 10, rho = 9.5 / sqrt(95) = sqrt(0.95)
  // (the no-ties shortcut 1 - 6 sum d^2 / (n (n^2 - 1)) would give 0.975).
  CHECK(spearman({1, 2, 2, 3, 4}, {10, 30, 20, 40, 50}) == doctest::Approx(std::sqrt(0.95)).epsilon(1e-12));
  // Ties on both sides: ranks (1.5, 1.5, 3.5, 3.5) and (1.5, 3.5, 1.5, 3.5): 0.
  CHECK(std::abs(spearman({1, 1, 2, 2}, {5, 7, 5, 7})) < 1e-15);
  // Order of the pairs does not matter; a constant side gives 0.
  CHECK(spearman({4, 2, 3, 2, 1}, {50, 30, 40, 20, 10}) == doctest::Approx(std::sqrt(0.95)).epsilon(1e-12));
  CHECK(spearman({1, 2, 3}, {2, 2, 2}) == 0.0);
}

TEST_CASE("sensitivity: robust_problem's cost is the mean over samples") {
  json approach = approach_scenario();
  approach["weight"] = 2.0;
  json circle = circle_scenario();
  circle["weight"] = 0.5;
  const json extra = {{"constraints", {{{"metric", "peak_voltage"}, {"max", 12}}}}};
  const Config cfg = config_with(json::array({approach, circle}), extra);
  const TuningProblem p = parse_tuning(cfg).problem;
  const std::vector<UncertainParameter> u = {{"m_body", 0.1, Distribution::kNormal},
                                             {"R_a", 0.2, Distribution::kUniform},
                                             {"V_max", 0.05, Distribution::kNormal},
                                             {"wheel_radius", 0.1, Distribution::kNormal}};
  const long S = 5;
  const std::uint64_t seed = 9;
  const TuningProblem rp = robust_problem(p, u, S, seed);
  CHECK(rp.scenarios.size() == p.scenarios.size() * S);
  // Each constraint on one scenario holds on each of its S copies; one on all scenarios stays one.
  std::size_t expected = 0;
  for (const Constraint& c : p.constraints) expected += c.scenario < 0 ? 1 : S;
  REQUIRE(rp.constraints.size() == expected);
  for (std::size_t k = 0, i = 0; k < p.constraints.size(); ++k) {
    const Constraint& c = p.constraints[k];
    for (long s = 0; s < (c.scenario < 0 ? 1 : S); ++s, ++i) {
      CHECK(rp.constraints[i].metric == c.metric);
      CHECK(rp.constraints[i].max == c.max);
      CHECK(rp.constraints[i].scenario == (c.scenario < 0 ? -1 : static_cast<int>(c.scenario * S + s)));
      if (c.scenario >= 0)
        CHECK(rp.scenarios[static_cast<std::size_t>(rp.constraints[i].scenario)].name.rfind(
                  p.scenarios[static_cast<std::size_t>(c.scenario)].name + "#", 0) == 0);
    }
  }

  const auto f = draw_factors(u, S, seed);
  const Gains g = cfg.gains;
  double mean = 0;
  for (long s = 0; s < S; ++s) {
    TuningProblem ps = p;
    for (CostScenario& cs : ps.scenarios) {  // scaled by field, not through scale_parameter
      cs.scenario.robot.m_body *= f[static_cast<std::size_t>(s)][0];
      cs.scenario.motor.R_a *= f[static_cast<std::size_t>(s)][1];
      cs.scenario.motor.V_max *= f[static_cast<std::size_t>(s)][2];
      cs.scenario.robot.wheel_radius *= f[static_cast<std::size_t>(s)][3];
    }
    mean += evaluate(ps, g).cost / static_cast<double>(S);
  }
  const double robust = evaluate(rp, g).cost;
  CHECK(robust == doctest::Approx(mean).epsilon(1e-12));
  CHECK(std::abs(robust - evaluate(p, g).cost) > 1e-9);  // the samples do change the cost

  SUBCASE("scale_parameter scales exactly the named field") {
    const Scenario base = p.scenarios[0].scenario;
    auto fields = [](const Scenario& sc) {
      return std::vector<double>{sc.robot.m_body,    sc.robot.m_wheel,      sc.robot.I_body,     sc.robot.I_wheel,
                                 sc.robot.cg_offset, sc.robot.wheel_radius, sc.robot.half_track, sc.motor.R_a,
                                 sc.motor.L_a,       sc.motor.K_b,          sc.motor.K_t,        sc.motor.V_max};
    };
    const auto& names = uncertain_parameter_names();
    REQUIRE(names.size() == 12);
    for (std::size_t k = 0; k < names.size(); ++k) {
      Scenario sc = base;
      scale_parameter(sc, names[k], 1.5);
      const auto before = fields(base), after = fields(sc);
      for (std::size_t q = 0; q < before.size(); ++q) {
        INFO(names[k] << " field " << q);
        CHECK(after[q] == (q == k ? before[q] * 1.5 : before[q]));
      }
    }
  }
}

// The Gauss-Newton block is documented (tuner/analysis/sensitivity.h, sensitivity.json's
// "coordinates") as being in log10-gain coordinates at the analysed gains.

TEST_CASE("sensitivity: Gauss-Newton standard errors are of log10 k whatever the search scale") {
  const json free = {{"free", {"K1", "KP_tau", "KI_tau"}}};
  json linear = free;
  linear["scale"] = "linear";
  const Config cfg_log = config_with(json::array({circle_scenario()}), free);
  const Config cfg_lin = config_with(json::array({circle_scenario()}), linear);
  const TuningSetup log_setup = parse_tuning(cfg_log), lin_setup = parse_tuning(cfg_lin);
  const Gains g = smooth_gains(cfg_log);
  const LocalSensitivity a = local_sensitivity(log_setup.problem, log_setup.space, g);
  const LocalSensitivity b = local_sensitivity(lin_setup.problem, lin_setup.space, g);
  CHECK(a.residual_variance == doctest::Approx(b.residual_variance).epsilon(1e-12));
  REQUIRE(a.relative_standard_error.size() == 3);
  REQUIRE(b.relative_standard_error.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    INFO(a.fit_gains[i] << ": log space se_log10 " << a.standard_error_log10[i] << ", linear space "
                        << b.standard_error_log10[i]);
    CHECK(b.standard_error_log10[i] == doctest::Approx(a.standard_error_log10[i]).epsilon(1e-6));
    CHECK(b.relative_standard_error[i] == doctest::Approx(a.relative_standard_error[i]).epsilon(1e-6));
  }
}

TEST_CASE("sensitivity: Gauss-Newton is evaluated at the analysed gains, also outside the bounds") {
  // The configured bounds exclude the analysed KP_tau = 0.5 (a --gains file or a
  // narrowed box); the rest of the analysis (cost, gradient, sweeps) uses 0.5.
  const json extra = {{"free", {"K1", "KP_tau", "KI_tau"}}, {"bounds", {{"KP_tau", {1.0, 10.0}}}}};
  const Config cfg = config_with(json::array({circle_scenario()}), extra);
  const TuningSetup setup = parse_tuning(cfg);
  const Gains g = smooth_gains(cfg);
  REQUIRE(g.KP_tau < 1.0);
  const LocalSensitivity L = local_sensitivity(setup.problem, setup.space, g);
  std::vector<double> r;
  residuals(setup.problem, g, r);
  double rr = 0;
  for (double x : r) rr += x * x;
  const double s2 = rr / static_cast<double>(r.size() - 3);
  CHECK(L.cost == doctest::Approx(evaluate(setup.problem, g).cost).epsilon(1e-12));
  CHECK(L.residual_variance == doctest::Approx(s2).epsilon(1e-9));
}

TEST_CASE("sensitivity: the K1, K3 / KP_tau, KI_tau scaling leaves the cost unchanged and is flagged") {
  // Err = K1 (e_long +- K2 e_phi) + K3 (e_long' +- K4 e_phi') and
  // V = KP_tau Err + KI_tau z, z' = Err (z(0) = K3 (...) when derivative-consistent):
  // K1, K3 times c and KP_tau, KI_tau divided by c give the same voltages.
  const Config cfg = config_with(json::array({approach_scenario(), circle_scenario()}));
  const TuningSetup setup = parse_tuning(cfg);
  const Gains g = cfg.gains;
  const double J = evaluate(setup.problem, g).cost;
  Gains g2 = g;
  g2.K1 *= 2, g2.K3 *= 2, g2.KP_tau /= 2, g2.KI_tau /= 2;  // powers of two: exact
  CHECK(evaluate(setup.problem, g2).cost == J);
  Gains g3 = g;
  g3.K1 *= 3, g3.K3 *= 3, g3.KP_tau /= 3, g3.KI_tau /= 3;
  CHECK(evaluate(setup.problem, g3).cost == doctest::Approx(J).epsilon(1e-9));
  Gains g4 = g;  // K2, K4 are ratios inside the brackets: scaling them does change J
  g4.K2 *= 2;
  CHECK(evaluate(setup.problem, g4).cost != doctest::Approx(J).epsilon(1e-6));

  const LocalSensitivity L = local_sensitivity(setup.problem, setup.space, g);
  REQUIRE(L.eigenvalues.size() == 6);
  CHECK(L.eigenvalues[0] < 1e-8 * L.eigenvalues[5]);
  // The null direction is +-(1, 0, 1, 0, -1, -1) / 2 in log10 (K1, K2, K3, K4, KP_tau, KI_tau).
  const double expected[6] = {0.5, 0, 0.5, 0, -0.5, -0.5};
  const double sign = L.eigenvectors[0][0] > 0 ? 1 : -1;
  for (int j = 0; j < 6; ++j) CHECK(sign * L.eigenvectors[0][static_cast<std::size_t>(j)] == doctest::Approx(expected[j]).epsilon(1e-6).scale(1));
  const bool flagged = std::any_of(L.warnings.begin(), L.warnings.end(), [](const std::string& w) {
    return w.find("does not determine the combination") != std::string::npos &&
           (w.find("+K1 +K3 -KP_tau -KI_tau") != std::string::npos ||
            w.find("-K1 -K3 +KP_tau +KI_tau") != std::string::npos);
  });
  CHECK(flagged);
  CHECK(L.condition_number > 1e8);
  // Elasticities are consistent with the symmetry: e_K1 + e_K3 - e_KP - e_KI = 0.
  const auto& e = L.elasticity;
  CHECK(std::abs(e[0] + e[2] - e[4] - e[5]) <= 1e-6 * (std::abs(e[0]) + std::abs(e[2]) + std::abs(e[4]) + std::abs(e[5])));
}
