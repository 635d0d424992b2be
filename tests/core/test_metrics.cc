// Metrics (docs/MODEL.md section 9) on hand-made samples whose values are computed by hand.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "core/metrics.h"

using namespace ddtune;

namespace {

// n = 10 steps of dt = 0.1 (T = 1), arrival radius 0.5, V_max = 12, from (0, 0)
// heading -1 towards a stationary target at (4, 0).
Scenario hand_scenario() {
  Scenario sc;
  sc.motor.V_max = 12.0;
  sc.sim.dt = 0.1;
  sc.sim.duration = 1.0;
  sc.sim.arrival_radius = 0.5;
  sc.sim.initial_state.phi = -1.0;
  sc.target = StationaryTarget{{4.0, 0.0}};
  return sc;
}

// One sample per row, k = 0..10; row 10 is the final (not integrated) state.
struct Row {
  double e_r, e_phi, x, phi, v, omega, V_cmd_r, V_cmd_l, i_r, i_l, tau_r, tau_l;
};

// clang-format off
const std::vector<Row> kRows = {
    //  e_r   e_phi   x     phi   v     omega V_cmd_r V_cmd_l i_r  i_l  tau_r tau_l
    {3.0,   0.5,  0.0, -1.0,  0.0,  0.0,  20.0,   0.0,  2.0, -1.0,  1.0,  0.0},
    {2.0,   0.4,  1.0, -0.5,  1.0,  0.2,  15.0,   0.0,  2.0, -1.0,  2.0,  0.0},
    {1.0,   0.3,  2.0,  0.0,  2.0,  0.4,  12.0,   0.0,  2.0, -1.0,  3.0, -9.0},
    {0.4,   0.2,  3.0,  0.25, -3.5, -0.7, 12.5,   0.0,  2.0, -1.0,  4.0,  0.0},
    {0.6,   0.1,  4.4,  0.1,  1.0,  0.1,   5.0,   0.0,  2.0, -1.0,  5.0,  0.0},
    {0.3,   0.0,  4.2,  0.0,  0.5,  0.0, -13.0,   0.0,  2.0, -1.0,  6.0,  0.0},
    {0.2,   0.0,  4.0,  0.0,  0.2,  0.0, -12.0,   0.0,  2.0, -1.0,  7.0,  0.0},
    {0.1,   0.0,  4.0,  0.0,  0.1,  0.0,   0.0,   0.0,  2.0, -1.0,  8.0,  0.0},
    {0.05,  0.0,  4.0,  0.0,  0.0,  0.0,   1.0,  14.0,  2.0, -1.0,  8.5,  0.0},
    {0.02,  0.0,  4.0,  0.0,  0.0,  0.0,   2.0,   0.0,  2.0, -1.0,  8.0,  0.0},
    {0.01,  0.0,  4.0,  0.0,  0.0,  0.0,  30.0,   0.0, 50.0, -1.0,  1.0,  0.0},  // final state
};
// clang-format on

double limit(double v) { return std::max(-12.0, std::min(12.0, v)); }

// Feeds `rows` (k = 0..rows.size()-1) to an accumulator; the last one is the
// final state when `last_is_final`.
Metrics feed(const Scenario& sc, const std::vector<Row>& rows, bool last_is_final = true, bool diverged = false) {
  MetricsAccumulator<double> acc(sc);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Row& r = rows[k];
    State<double> X{};
    X[kX] = r.x;
    X[kPhi] = r.phi;
    X[kV] = r.v;
    X[kOmega] = r.omega;
    ControlSignals<double> u{};
    u.err.e_r = r.e_r;
    u.err.e_phi = r.e_phi;
    u.V_cmd_r = r.V_cmd_r;
    u.V_cmd_l = r.V_cmd_l;
    u.V_r = limit(r.V_cmd_r);
    u.V_l = limit(r.V_cmd_l);
    const MotorOutputs<double> m{r.i_r, r.i_l, r.tau_r, r.tau_l};
    const long kk = static_cast<long>(k);
    const bool integrated = !(last_is_final && k + 1 == rows.size());
    acc(Sample<double>{kk, static_cast<double>(kk) * sc.sim.dt, integrated, X, TargetSample{4.0, 0.0, 0, 0}, u, m});
  }
  return acc.finish(diverged);
}

}  // namespace

TEST_CASE("metrics of hand-made samples") {
  const Scenario sc = hand_scenario();
  const Metrics m = feed(sc, kRows);

  SUBCASE("errors over the whole run") {
    // sum_{k<10} e_r^2 = 9 + 4 + 1 + 0.16 + 0.36 + 0.09 + 0.04 + 0.01 + 0.0025 + 0.0004 = 14.6629
    REQUIRE(m.rms_error);
    CHECK(*m.rms_error == doctest::Approx(std::sqrt(14.6629 * 0.1 / 1.0)).epsilon(1e-14));
    // sum e_phi^2 = 0.25 + 0.16 + 0.09 + 0.04 + 0.01 = 0.55
    REQUIRE(m.rms_heading_error);
    CHECK(*m.rms_heading_error == doctest::Approx(std::sqrt(0.055)).epsilon(1e-14));
    REQUIRE(m.max_error);
    CHECK(*m.max_error == 3.0);
    REQUIRE(m.final_error);
    CHECK(*m.final_error == 0.01);
  }
  SUBCASE("arrival, and settling after leaving and re-entering the radius") {
    // First e_r < 0.5 at k = 3 (0.4); out again at k = 4 (0.6); inside from k = 5 on.
    REQUIRE(m.arrival_time);
    CHECK(*m.arrival_time == doctest::Approx(0.3).epsilon(1e-15));
    REQUIRE(m.settling_time);
    CHECK(*m.settling_time == doctest::Approx(0.5).epsilon(1e-15));
  }
  SUBCASE("overshoot and heading overshoot of a stationary target") {
    // Progress along (1, 0) peaks at x = 4.4, D = 4: (4.4 - 4) / 4 = 0.1.
    REQUIRE(m.overshoot);
    CHECK(*m.overshoot == doctest::Approx(0.1).epsilon(1e-12));
    // theta_f = atan2(0, 4) = 0, phi(0) = -1, sgn = +1: max phi = 0.25 over |0 - (-1)| = 0.25.
    REQUIRE(m.heading_overshoot);
    CHECK(*m.heading_overshoot == doctest::Approx(0.25).epsilon(1e-15));
  }
  SUBCASE("saturation (strict >, integrated samples only)") {
    // Right: 20, 15, 12.5, -13 exceed 12 (12 and -12 do not; the final 30 is not counted);
    // left: 14 at k = 8. Steps with either saturated: k = 0, 1, 3, 5, 8 -> 5 of 10.
    CHECK(m.saturation_fraction == 0.5);
    // (8 + 3 + 0.5 + 1 + 2) * 0.1 = 1.45 V s
    CHECK(m.saturation_excess == doctest::Approx(1.45).epsilon(1e-14));
  }
  SUBCASE("control effort and energy (left rectangle rule, final state excluded)") {
    // V_r = 12, 12, 12, 12, 5, -12, -12, 0, 1, 2; V_l = 12 at k = 8.
    // sum V^2 = 4 * 144 + 25 + 2 * 144 + 0 + 1 + 4 + 144 = 1038 -> 103.8 V^2 s
    CHECK(m.control_effort == doctest::Approx(103.8).epsilon(1e-14));
    // sum (2 V_r - V_l) = 2 * 32 - 12 = 52 -> 5.2 J
    CHECK(m.energy == doctest::Approx(5.2).epsilon(1e-14));
  }
  SUBCASE("voltage variation: the applied voltages' total variation in rail-to-rail swings per controller period") {
    // V_r = 12, 12, 12, 12, 5, -12, -12, 0, 1, 2 and 12 at the final state: |steps| 7 + 17 + 12 + 1 + 1 + 10 = 48;
    // V_l = 12 at k = 8 only: 12 + 12 = 24. (48 + 24) / (2 x 12 V x 2 motors x 1 s / 0.1 s) = 0.15 per period (dt).
    CHECK(m.voltage_variation == doctest::Approx(0.15).epsilon(1e-14));
  }
  SUBCASE("chatter: limiter reversals per second and motor") {
    // V_cmd_r saturated at k = 0 (+), 1 (+), 3 (+), 5 (-): one reversal at k = 5 (k = 6 is -12, not beyond;
    // the final 30 is not counted); V_cmd_l saturated once (+14 at k = 8): none. 1 / (2 x 1 s).
    CHECK(m.chatter == doctest::Approx(0.5).epsilon(1e-15));
  }
  SUBCASE("peaks: max abs over all samples, the final one included") {
    CHECK(m.peak_speed == 3.5);
    CHECK(m.peak_yaw_rate == 0.7);
    CHECK(m.peak_torque == 9.0);
    CHECK(m.peak_voltage == 12.0);
    CHECK(m.peak_current == 50.0);  // at the final state
    CHECK_FALSE(m.diverged);
  }
}

TEST_CASE("metrics.from windows the RMS and max metrics only") {
  Scenario sc = hand_scenario();
  sc.sim.metrics_from = 0.25;  // samples k >= 3
  const Metrics m = feed(sc, kRows);
  // sum_{3<=k<10} e_r^2 = 0.6629, over T - t0 = 0.75
  REQUIRE(m.rms_error);
  CHECK(*m.rms_error == doctest::Approx(std::sqrt(0.6629 * 0.1 / 0.75)).epsilon(1e-14));
  // sum_{3<=k<10} e_phi^2 = 0.04 + 0.01 = 0.05
  REQUIRE(m.rms_heading_error);
  CHECK(*m.rms_heading_error == doctest::Approx(std::sqrt(0.05 * 0.1 / 0.75)).epsilon(1e-14));
  REQUIRE(m.max_error);
  CHECK(*m.max_error == 0.6);
  // Not windowed: arrival, settling, effort, saturation, peaks.
  CHECK(*m.arrival_time == doctest::Approx(0.3).epsilon(1e-15));
  CHECK(*m.settling_time == doctest::Approx(0.5).epsilon(1e-15));
  CHECK(m.control_effort == doctest::Approx(103.8).epsilon(1e-14));
  CHECK(m.saturation_fraction == 0.5);
  CHECK(m.peak_speed == 3.5);
}

TEST_CASE("metrics that do not apply are null") {
  SUBCASE("settling is null when the final error is not below the radius; arrival stays") {
    std::vector<Row> rows = kRows;
    rows.back().e_r = 0.5;  // exactly the radius: not below (strict <)
    const Metrics m = feed(hand_scenario(), rows);
    CHECK(m.arrival_time.has_value());
    CHECK_FALSE(m.settling_time.has_value());
  }
  SUBCASE("arrival is null when the radius is never reached") {
    std::vector<Row> rows = kRows;
    for (Row& r : rows) r.e_r = std::max(r.e_r, 0.5);
    const Metrics m = feed(hand_scenario(), rows);
    CHECK_FALSE(m.arrival_time.has_value());
    CHECK_FALSE(m.settling_time.has_value());
  }
  SUBCASE("no overshoot gives 0, not null") {
    std::vector<Row> rows = kRows;
    for (Row& r : rows) r.x = std::min(r.x, 3.9);
    for (Row& r : rows) r.phi = std::min(r.phi, -0.1);
    const Metrics m = feed(hand_scenario(), rows);
    REQUIRE(m.overshoot);
    CHECK(*m.overshoot == 0.0);
    REQUIRE(m.heading_overshoot);
    CHECK(*m.heading_overshoot == 0.0);
  }
  SUBCASE("overshoot is null for a line target; heading overshoot uses its heading") {
    Scenario sc = hand_scenario();
    sc.target = LineTarget{{0, 0}, 1.0, 0.5};
    const Metrics m = feed(sc, kRows);
    CHECK_FALSE(m.overshoot.has_value());
    // theta_f = 0.5 > phi(0) = -1, max phi = 0.25 < 0.5: no overshoot.
    REQUIRE(m.heading_overshoot);
    CHECK(*m.heading_overshoot == 0.0);
    sc.target = LineTarget{{0, 0}, 1.0, 0.1};
    const Metrics m2 = feed(sc, kRows);
    REQUIRE(m2.heading_overshoot);
    CHECK(*m2.heading_overshoot == doctest::Approx(0.15 / 1.1).epsilon(1e-14));
  }
  SUBCASE("both overshoots are null for a circle target") {
    Scenario sc = hand_scenario();
    sc.target = CircleTarget{{0, 0}, 1.0, 0.5, 0.0};
    const Metrics m = feed(sc, kRows);
    CHECK_FALSE(m.overshoot.has_value());
    CHECK_FALSE(m.heading_overshoot.has_value());
    CHECK(m.rms_error.has_value());
  }
  SUBCASE("heading overshoot is null when theta_f = phi(0)") {
    Scenario sc = hand_scenario();
    sc.sim.initial_state.phi = 0.0;  // bearing of (4, 0) from the origin
    const Metrics m = feed(sc, kRows);
    CHECK(m.overshoot.has_value());
    CHECK_FALSE(m.heading_overshoot.has_value());
  }
  SUBCASE("a diverged run covers the steps done") {
    // Five integrated samples (k = 0..4), no final state: T = 5 dt = 0.5.
    const std::vector<Row> rows(kRows.begin(), kRows.begin() + 5);
    const Metrics m = feed(hand_scenario(), rows, /*last_is_final=*/false, /*diverged=*/true);
    CHECK(m.diverged);
    REQUIRE(m.rms_error);
    // 9 + 4 + 1 + 0.16 + 0.36 = 14.52
    CHECK(*m.rms_error == doctest::Approx(std::sqrt(14.52 * 0.1 / 0.5)).epsilon(1e-14));
    CHECK(m.saturation_fraction == doctest::Approx(3.0 / 5.0).epsilon(1e-15));
    CHECK(*m.final_error == 0.6);
    CHECK_FALSE(m.settling_time.has_value());
  }
}
