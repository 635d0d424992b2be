// Batched rollouts (core/batch_rollout.h) against the scalar rollout: lane i of
// a batch is the scalar run of lane i's scenario and gains, bit for bit, for
// every option, every target, lanes with their own robots, and lanes that
// diverge while others go on; and the evaluation seam (tuner/eval/batch.h) against
// evaluate() for any thread count.
#include <doctest/doctest.h>

#include <algorithm>
#include <omp.h>

#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/batch_rollout.h"
#include "cost/problem.h"
#include "tests/support/fixtures.h"
#include "tuner/eval/batch.h"
#include "tuner/analysis/global_sensitivity.h"

using namespace ddtune;
using nlohmann::json;

namespace {

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || same(*a, *b));
}

bool same_metrics(const Metrics& a, const Metrics& b) {
  return same(a.rms_error, b.rms_error) && same(a.max_error, b.max_error) && same(a.final_error, b.final_error) &&
         same(a.arrival_time, b.arrival_time) && same(a.settling_time, b.settling_time) &&
         same(a.overshoot, b.overshoot) && same(a.heading_overshoot, b.heading_overshoot) &&
         same(a.rms_heading_error, b.rms_heading_error) && same(a.saturation_fraction, b.saturation_fraction) &&
         same(a.saturation_excess, b.saturation_excess) && same(a.control_effort, b.control_effort) &&
         same(a.energy, b.energy) && same(a.peak_speed, b.peak_speed) && same(a.peak_yaw_rate, b.peak_yaw_rate) &&
         same(a.peak_torque, b.peak_torque) && same(a.peak_voltage, b.peak_voltage) &&
         same(a.peak_current, b.peak_current) && same(a.chatter, b.chatter) && same(a.voltage_variation, b.voltage_variation) && a.diverged == b.diverged;
}

/// Everything an observer sees at one sample, flattened.
std::vector<double> flatten(const Sample<double>& s) {
  std::vector<double> v(s.X.begin(), s.X.end());
  const auto& e = s.u.err;
  for (double x : {s.t, e.e_x, e.e_y, e.e_r, e.e_long, e.e_lat, e.e_phi, e.e_long_dot, e.e_phi_dot, s.u.Err_r,
                   s.u.Err_l, s.u.V_cmd_r, s.u.V_cmd_l, s.u.V_r, s.u.V_l, s.u.zdot_r, s.u.zdot_l, s.motor.i_r,
                   s.motor.i_l, s.motor.tau_r, s.motor.tau_l})
    v.push_back(x);
  return v;
}

bool same_trace(const std::vector<std::vector<double>>& a, const std::vector<std::vector<double>>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k].size() != b[k].size() || std::memcmp(a[k].data(), b[k].data(), a[k].size() * sizeof(double)) != 0)
      return false;
  return true;
}

const std::vector<std::pair<std::string, json>>& targets() {
  static const std::vector<std::pair<std::string, json>> t = {
      {"stationary", {{"type", "stationary"}, {"position", {2.0, 1.5}}}},
      // (merge patches over the stationary default: "position": null removes its key)
      {"line", {{"type", "line"}, {"position", nullptr}, {"speed", 0.4}, {"heading", 0.6}, {"start", {0.5, -0.5}}}},
      {"circle",
       {{"type", "circle"}, {"position", nullptr}, {"center", {0.0, 1.0}}, {"radius", 1.0}, {"rate", 0.5}}},
      {"sine",
       {{"type", "sine"}, {"position", nullptr}, {"x_speed", 0.5}, {"amplitude", 1.0}, {"omega", 0.6},
        {"phase", 0.3}}},
      {"zigzag",
       {{"type", "zigzag"}, {"position", nullptr}, {"seed", 3}, {"segments", 4}, {"segment_length", {0.5, 1.0}},
        {"turn", {0.5, 1.2}}, {"speed", 0.4}}},
  };
  return t;
}

/// Eight lanes: own gains, three with their own robot or motor parameters, one
/// (lane 6) with gains that make the run diverge, one (lane 7) starting off the path.
struct LaneSet {
  std::vector<Scenario> sc;
  std::vector<Gains> g;
};

LaneSet lanes_for(const Config& cfg, bool own_noise_seeds = false) {
  LaneSet L;
  for (int i = 0; i < kMaxBatchLanes; ++i) {
    Scenario s = cfg.scenario;
    if (own_noise_seeds && s.deployment) s.deployment->seed = 11 + static_cast<std::uint64_t>(i % 3);
    Gains g = cfg.gains;
    g.K1 *= 1.0 + 0.15 * i;
    g.KP_tau *= 1.0 + 0.1 * (i % 3);
    g.KI_tau *= 0.5 + 0.25 * i;
    if (i == 2) s.robot.m_body *= 1.3;
    if (i == 3) s.motor.K_t *= 1.1;  // not R_a: with inductance it sets the sub-step count
    if (i == 5) s.robot.half_track *= 1.2;
    if (i == 6) g.KI_tau = 1e307;  // V_cmd = KP Err + KI z overflows: diverges at once
    if (i == 7) s.sim.initial_state = {0.2, -0.1, 0.4, 0.0, 0.0};
    L.sc.push_back(s);
    L.g.push_back(g);
  }
  return L;
}

/// Every batch of the compiled version `isa` (its lane count) over the eight
/// lanes of lanes_for(cfg), against scalar rollouts, sample by sample.
void check_lanes_equal_scalar(const Config& cfg, BatchIsa isa, bool own_noise_seeds = false) {
  const LaneSet L = lanes_for(cfg, own_noise_seeds);
  const int W = isa == BatchIsa::kGeneric ? kMaxBatchLanes : batch_lanes(isa);
  for (int first = 0; first + W <= kMaxBatchLanes; first += W) {
    std::vector<const Scenario*> sc;
    for (int i = 0; i < W; ++i) sc.push_back(&L.sc[static_cast<std::size_t>(first + i)]);
    std::vector<std::vector<std::vector<double>>> trace(static_cast<std::size_t>(W));
    const auto st = rollout_lanes_observed(
        sc.data(), L.g.data() + first, W,
        [&](int i, const Sample<double>& s) { trace[static_cast<std::size_t>(i)].push_back(flatten(s)); }, isa);
    for (int i = 0; i < W; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      std::vector<std::vector<double>> ref;
      const RolloutStatus rs = rollout_observed(*sc[ui], L.g[static_cast<std::size_t>(first + i)],
                                                [&](const Sample<double>& s) { ref.push_back(flatten(s)); });
      CAPTURE(first + i);
      CHECK(st[ui].diverged == rs.diverged);
      CHECK(st[ui].steps_done == rs.steps_done);
      CHECK(same_trace(trace[ui], ref));
      if (!same_trace(trace[ui], ref)) {
        std::size_t k = 0;
        while (k < std::min(trace[ui].size(), ref.size()) && trace[ui][k] == ref[k]) ++k;
        std::size_t f = 0;
        if (k < std::min(trace[ui].size(), ref.size()))
          while (f < ref[k].size() && same(trace[ui][k][f], ref[k][f])) ++f;
        MESSAGE("lane " << first + i << " sizes " << trace[ui].size() << " " << ref.size() << " first diff sample "
                        << k << " field " << f);
      }
    }
  }
}

/// The vector versions this machine runs (AVX2: 4 lanes, AVX-512: 8).
std::vector<BatchIsa> vector_isas() {
  std::vector<BatchIsa> v;
  for (BatchIsa isa : {BatchIsa::kAvx2, BatchIsa::kAvx512})
    if (batch_isa_supported(isa)) v.push_back(isa);
  if (v.empty()) MESSAGE("no AVX2 on this machine: only the generic version (scalar rollouts) is checked");
  return v;
}

}  // namespace

TEST_CASE("every batch lane is the scalar rollout of its scenario and gains, bit for bit") {
  for (const auto& entry : targets()) {
    const std::string& tname = entry.first;  // not a structured binding: clang 14 cannot capture those in CAPTURE
    const json& target = entry.second;
    for (const bool inductive : {false, true}) {
      for (const char* mode : {"continuous", "sampled"}) {
        for (const char* aw : {"none", "clamp", "back_calculation"}) {
          const char* init = inductive ? "derivative_consistent" : "zero";
          CAPTURE(tname);
          CAPTURE(inductive);
          CAPTURE(std::string(mode));
          CAPTURE(std::string(aw));
          json ctl = {{"anti_windup", aw}, {"mode", mode}, {"integrator_init", init}};
          if (std::string(mode) == "sampled") ctl["period"] = 0.005;
          const Config cfg = test::paper_config({{"target", target},
                                                 {"motor", {{"inductance", inductive}}},
                                                 {"controller", ctl},
                                                 {"simulation", {{"duration", inductive ? 0.6 : 2.0}}}});
          check_lanes_equal_scalar(cfg, BatchIsa::kGeneric);
          for (BatchIsa isa : vector_isas()) {
            CAPTURE(batch_isa_name(isa));
            check_lanes_equal_scalar(cfg, isa);
          }
        }
      }
    }
  }
}

TEST_CASE("a deployed controller (latency, noise, current limit) in batch lanes is the scalar rollout, bit for bit") {
  for (const auto& entry : targets()) {
    const std::string& tname = entry.first;
    const json& target = entry.second;
    for (const bool inductive : {false, true}) {
      for (const bool own_seeds : {false, true}) {
        CAPTURE(tname);
        CAPTURE(inductive);
        CAPTURE(own_seeds);
        Config cfg = test::paper_config({{"target", target},
                                         {"motor", {{"inductance", inductive}}},
                                         {"controller", {{"anti_windup", "clamp"}}},
                                         {"simulation", {{"duration", inductive ? 0.6 : 2.0}}}});
        Deployment d;  // 200 Hz, one period late, the default noise
        d.latency_s = 0.007;  // not a whole number of periods
        d.current_limit = 6.0;
        cfg.scenario = deployed(cfg.scenario, d);
        check_lanes_equal_scalar(cfg, BatchIsa::kGeneric, own_seeds);
        for (BatchIsa isa : vector_isas()) {
          CAPTURE(batch_isa_name(isa));
          check_lanes_equal_scalar(cfg, isa, own_seeds);
        }
      }
    }
  }
}

TEST_CASE("lane 6 diverges while the others finish; fewer jobs than lanes") {
  const Config cfg = test::paper_config({{"simulation", {{"duration", 2.0}}}});
  const LaneSet L = lanes_for(cfg);
  std::vector<const Scenario*> sc;
  for (const Scenario& s : L.sc) sc.push_back(&s);
  std::vector<BatchIsa> isas = vector_isas();
  isas.push_back(BatchIsa::kGeneric);
  for (BatchIsa isa : isas) {
    CAPTURE(batch_isa_name(isa));
    const int W = isa == BatchIsa::kGeneric ? kMaxBatchLanes : batch_lanes(isa);
    // Lane 6 sits in the second batch of a 4-lane version.
    const int first = W == kMaxBatchLanes ? 0 : kMaxBatchLanes - W;
    const auto st = rollout_lanes_observed(sc.data() + first, L.g.data() + first, W,
                                           [](int, const Sample<double>&) {}, isa);
    for (int i = first; i < first + W; ++i) {
      CAPTURE(i);
      CHECK(st[static_cast<std::size_t>(i - first)].diverged == (i == 6));
      if (i == 6) CHECK(st[static_cast<std::size_t>(i - first)].steps_done < cfg.scenario.sim.steps());
    }
    // Three jobs in a batch: the idle lanes are neither observed nor reported.
    int observed_other = 0;
    const auto st3 = rollout_lanes_observed(sc.data(), L.g.data(), 3,
                                            [&](int i, const Sample<double>&) { observed_other += i >= 3; }, isa);
    CHECK(observed_other == 0);
    CHECK(st3[2].steps_done == cfg.scenario.sim.steps());
    CHECK_THROWS_AS(rollout_lanes_observed(sc.data(), L.g.data(), 0, [](int, const Sample<double>&) {}, isa),
                    std::invalid_argument);
    CHECK_THROWS_AS(rollout_lanes_observed(sc.data(), L.g.data(), W + 1, [](int, const Sample<double>&) {}, isa),
                    std::invalid_argument);
  }
}

TEST_CASE("every compiled ISA version gives the scalar metrics") {
  for (const auto& entry : targets()) {
    const std::string& tname = entry.first;
    const json& target = entry.second;
    CAPTURE(tname);
    const Config cfg = test::paper_config({{"target", target}, {"simulation", {{"duration", 2.0}}}});
    const LaneSet L = lanes_for(cfg);
    for (BatchIsa isa : {BatchIsa::kGeneric, BatchIsa::kAvx2, BatchIsa::kAvx512}) {
      if (!batch_isa_supported(isa)) continue;  // e.g. no AVX-512 on this machine
      CAPTURE(batch_isa_name(isa));
      const int W = batch_lanes(isa);
      for (int first = 0; first + W <= kMaxBatchLanes; first += W) {
        const Scenario* sc[kMaxBatchLanes];
        for (int i = 0; i < W; ++i) sc[i] = &L.sc[static_cast<std::size_t>(first + i)];
        Metrics m[kMaxBatchLanes];
        RolloutStatus st[kMaxBatchLanes];
        rollout_batch_metrics(sc, L.g.data() + first, W, m, st, isa);
        for (int i = 0; i < W; ++i) {
          CAPTURE(first + i);
          CHECK(same_metrics(m[i], simulate_metrics(*sc[i], L.g[static_cast<std::size_t>(first + i)])));
        }
      }
    }
  }
}

TEST_CASE("batch_compatible: what lanes may differ in") {
  const Config cfg = test::paper_config(json::object());
  Scenario a = cfg.scenario, b = cfg.scenario;
  b.robot.m_body *= 2;
  b.motor.K_t *= 1.1;
  b.sim.initial_state.x = 1;
  CHECK(batch_compatible(a, b));
  Scenario c = a;
  c.sim.duration += 1;
  CHECK_FALSE(batch_compatible(a, c));
  Scenario d = a;
  d.controller.anti_windup = AntiWindup::kClamp;
  CHECK_FALSE(batch_compatible(a, d));
  Scenario e = a;
  e.target = LineTarget{{0, 0}, 0.5, 0};
  CHECK_FALSE(batch_compatible(a, e));
  Scenario f = a;
  f.motor.inductance = true;
  CHECK_FALSE(batch_compatible(a, f));
  // Inductive motors whose R_a / L_a give another RK4 sub-step count.
  Scenario g = f, h = f;
  h.motor.R_a *= 3;
  REQUIRE(substeps_per_step(g) != substeps_per_step(h));
  CHECK_FALSE(batch_compatible(g, h));
  // A deployment: lanes may differ in its noise seed only.
  Scenario da = deployed(a, Deployment{}), db = da;
  db.deployment->seed = 99;
  CHECK(batch_compatible(da, db));
  CHECK_FALSE(batch_compatible(a, da));
  db.deployment->latency_s = 0.01;
  CHECK_FALSE(batch_compatible(da, db));
  Scenario k = a;
  k.controller.law = ControlLaw::kKanayama;
  CHECK_FALSE(batch_compatible(k, k));
  CHECK_FALSE(batchable(k));
}

TEST_CASE("plan_batches: full batches, one-job chunks for a short remainder, every job once") {
  const Config cfg = test::paper_config(json::object());
  Scenario other = cfg.scenario;
  other.sim.duration += 1;  // another class: never in a batch with the first
  CHECK(min_batch_jobs(8) == 5);
  CHECK(min_batch_jobs(4) == 3);
  CHECK(min_batch_jobs(1) == 1);
  for (int lanes : {1, 4, 8}) {
    CAPTURE(lanes);
    // 19 jobs of the first class (8 + 8 + 3 with 8 lanes) and 6 of the other, interleaved.
    std::vector<RolloutJob> jobs;
    for (int k = 0; k < 25; ++k) jobs.push_back({k % 4 == 3 ? &other : &cfg.scenario, cfg.gains});
    const auto plan = plan_batches(jobs, lanes);
    std::vector<int> seen(jobs.size(), 0);
    for (const auto& chunk : plan) {
      REQUIRE(!chunk.empty());
      CHECK(chunk.size() <= static_cast<std::size_t>(lanes));
      CHECK((chunk.size() == 1 || chunk.size() >= min_batch_jobs(lanes)));
      CHECK(std::is_sorted(chunk.begin(), chunk.end()));
      for (std::size_t k : chunk) {
        ++seen[k];
        CHECK(jobs[k].scenario == jobs[chunk[0]].scenario);
      }
    }
    CHECK(std::all_of(seen.begin(), seen.end(), [](int n) { return n == 1; }));
    // 8 lanes: 8 + 8 + 3 singles, and the other class's 6 in one batch; 4 lanes:
    // 4 + 4 + 4 + 4 + 3, and 4 + 2 singles; 1 lane: every job alone.
    if (lanes == 8) CHECK(plan.size() == 2 + 3 + 1);
    if (lanes == 4) CHECK(plan.size() == 5 + 1 + 2);
    if (lanes == 1) CHECK(plan.size() == jobs.size());
  }
}

TEST_CASE("evaluate_many is evaluate() per gain set, for 1 and 2 threads") {
  // Two scenarios of different targets plus robot samples (a robust-style problem).
  const Config cfg = test::paper_config({{"simulation", {{"duration", 1.5}}}});
  TuningProblem p;
  for (int k = 0; k < 5; ++k) {
    CostScenario cs;
    cs.name = "s" + std::to_string(k);
    cs.scenario = cfg.scenario;
    cs.scenario.robot.m_body *= 1.0 + 0.1 * k;
    if (k == 4) cs.scenario.target = CircleTarget{{0, 1}, 1, 0.5, 0};
    cs.terms = {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.01, 1}};
    p.scenarios.push_back(cs);
  }
  std::vector<Gains> gains;
  for (int i = 0; i < 11; ++i) {
    Gains g = cfg.gains;
    g.K1 *= 0.5 + 0.1 * i;
    g.KI_tau *= 0.7 + 0.05 * i;
    gains.push_back(g);
  }
  gains[4].KI_tau = 1e307;  // diverges
  const int threads = omp_get_max_threads();
  std::vector<std::vector<Evaluation<double>>> runs;
  for (int t : {1, 2}) {
    omp_set_num_threads(t);
    runs.push_back(evaluate_many(EvalContext{}, p, gains));
  }
  omp_set_num_threads(threads);
  for (std::size_t i = 0; i < gains.size(); ++i) {
    CAPTURE(i);
    const Evaluation<double> ref = evaluate<double>(p, gains[i]);  // the scalar template, scenario by scenario
    const Evaluation<double> one = evaluate(p, gains[i]);          // the batched overload
    for (const auto& run : runs) {
      CHECK(same(run[i].cost, ref.cost));
      CHECK(run[i].diverged == ref.diverged);
      for (std::size_t s = 0; s < p.scenarios.size(); ++s) CHECK(same_metrics(run[i].metrics[s], ref.metrics[s]));
    }
    CHECK(same(one.cost, ref.cost));
  }
  CHECK(runs[0][4].diverged);
}

TEST_CASE("Sobol indices through the batch seam equal those computed point by point") {
  const Config cfg = test::paper_config({{"simulation", {{"duration", 1.0}}}});
  TuningProblem p;
  CostScenario cs;
  cs.name = "fixed";
  cs.scenario = cfg.scenario;
  cs.terms = {{MetricId::kRmsError, 1, 1}};
  p.scenarios.push_back(cs);
  auto gains_at = [&](const std::vector<double>& u) {
    Gains g = cfg.gains;
    g.K1 *= 0.5 + u[0];
    g.KP_tau *= 0.5 + u[1];
    return g;
  };
  const PointFunction point = [&](const std::vector<double>& u) { return evaluate<double>(p, gains_at(u)).cost; };
  const BatchFunction batch = [&](const std::vector<std::vector<double>>& us) {
    std::vector<Gains> g;
    for (const auto& u : us) g.push_back(gains_at(u));
    std::vector<double> y;
    for (const auto& e : evaluate_many(EvalContext{}, p, g)) y.push_back(e.cost);
    return y;
  };
  SobolOptions o;
  o.base_samples = 16;
  o.bootstrap = 20;
  const SobolResult a = sobol_indices(point, 2, o), b = sobol_indices(batch, 2, o);
  for (int i = 0; i < 2; ++i) {
    CHECK(same(a.indices[static_cast<std::size_t>(i)].first, b.indices[static_cast<std::size_t>(i)].first));
    CHECK(same(a.indices[static_cast<std::size_t>(i)].total, b.indices[static_cast<std::size_t>(i)].total));
  }
  CHECK(same(a.variance, b.variance));
}
