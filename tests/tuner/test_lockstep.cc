// Lock-step searches (tuner/eval/lockstep.h): searches whose evaluations are
// answered in shared rounds take exactly the paths they take alone, the
// multistart gives the same bits in lock step as one start after another (for
// 1 and 2 threads), rounds are as many as the longest search's evaluations,
// and a failing search neither hangs nor hides its exception.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "tests/support/fixtures.h"
#include "tests/support/scenarios.h"
#include "tests/support/problems.h"
#include "tuner/eval/lockstep.h"
#include "tuner/search/tuner.h"

using namespace ddtune;

namespace {

TuningProblem circle_problem(Config* out = nullptr) {
  const Config cfg = test::smooth_circle_config(2.0);
  if (out) *out = cfg;
  return test::one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}});
}

// Search k: length(k) evaluations, each gain set depending on the previous
// cost (a chain, as an optimiser's is); the trace is what it saw.
struct Chain {
  std::vector<std::vector<double>> trace;
  static int length(std::size_t k) { return 1 + static_cast<int>((k * 7) % 5); }
  void operator()(std::size_t k, GainEvaluator& e, const Gains& start) {
    Gains g = start;
    g.KP_tau *= 1.0 + 0.1 * static_cast<double>(k);
    for (int i = 0; i < length(k); ++i) {
      const Evaluation<double> r = i + 1 == length(k) ? e.evaluate_full(g) : e.evaluate(g);
      trace[k].push_back(r.cost);
      for (double c : r.constraints) trace[k].push_back(c);
      if (i + 1 == length(k)) trace[k].push_back(r.metrics.at(0).rms_error.value_or(-1.0));
      g.K1 *= 1.0 + 0.01 * (r.cost - static_cast<double>(static_cast<long>(r.cost)));
      g.KI_tau *= 0.9;
    }
  }
};

// The multistart on the circle problem's three gains K3, KP_tau, KI_tau.
TunerOptions multistart_options(long budget, long starts) {
  TunerOptions o;
  o.method = "multistart";
  o.budget = budget;
  o.starts = starts;
  return o;
}

}  // namespace

TEST_CASE("lockstep: chains of dependent evaluations see the same bits as one after another") {
  Config cfg;
  const TuningProblem p = circle_problem(&cfg);
  const std::size_t n = 11;  // more than one batch of 8 lanes, not a multiple of it
  Chain alone;
  alone.trace.resize(n);
  DirectEvaluator direct(p, EvalContext{});
  for (std::size_t k = 0; k < n; ++k) alone(k, direct, cfg.gains);

  const int saved = omp_get_max_threads();
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    omp_set_num_threads(threads);
    Chain together;
    together.trace.resize(n);
    LockstepStats stats;
    run_lockstep(EvalContext{.lockstep_stats = &stats}, p, n, [&](std::size_t k, GainEvaluator& e) { together(k, e, cfg.gains); });
    for (std::size_t k = 0; k < n; ++k) {
      CAPTURE(k);
      REQUIRE(together.trace[k].size() == alone.trace[k].size());
      for (std::size_t i = 0; i < alone.trace[k].size(); ++i) CHECK(together.trace[k][i] == alone.trace[k][i]);
    }
    long total = 0;
    int longest = 0;
    for (std::size_t k = 0; k < n; ++k) {
      total += Chain::length(k);
      longest = std::max(longest, Chain::length(k));
    }
    // Every live search posts once a round: rounds = the longest chain.
    CHECK(stats.rounds == longest);
    CHECK(stats.evaluations == total);
  }
  omp_set_num_threads(saved);
}

TEST_CASE("lockstep: the multistart in lock step equals the multistart one start after another") {
  Config cfg;
  const TuningProblem p = circle_problem(&cfg);
  SearchSpace space = make_search_space(cfg.gains, {2, 4, 5});  // K3, KP_tau, KI_tau
  TunerOptions o;
  o.method = "multistart";
  o.budget = 150;
  o.starts = 5;
  o.seed = 3;
  o.parallel = false;
  const TuneSummary serial = tune(p, space, o);
  o.parallel = true;
  const int saved = omp_get_max_threads();
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    omp_set_num_threads(threads);
    LockstepStats stats;
    o.context.lockstep_stats = &stats;
    const TuneSummary ls = tune(p, space, o);
    // Each start posts its evaluations (fewer if it repeats a point: Objective
    // caches the last one) and its summary's full evaluation.
    CHECK(stats.evaluations <= ls.evaluations + o.starts);
    CHECK(stats.rounds > 0);
    CHECK(stats.rounds <= o.budget / o.starts + 1);  // a start has budget / starts
    for (int i = 0; i < Gains::kSize; ++i) CHECK(ls.gains[i] == serial.gains[i]);
    CHECK(ls.cost == serial.cost);
    CHECK(ls.merit == serial.merit);
    CHECK(ls.evaluations == serial.evaluations);
    CHECK(ls.evaluations_to_best == serial.evaluations_to_best);
    REQUIRE(ls.local_optima.size() == serial.local_optima.size());
    for (std::size_t k = 0; k < ls.local_optima.size(); ++k) CHECK(ls.local_optima[k] == serial.local_optima[k]);
    REQUIRE(ls.history.size() == serial.history.size());
    for (std::size_t k = 0; k < ls.history.size(); ++k) {
      CHECK(ls.history[k].evaluations == serial.history[k].evaluations);
      CHECK(ls.history[k].best_merit == serial.history[k].best_merit);
    }
    CHECK(ls.evaluation.metrics.size() == serial.evaluation.metrics.size());
    CHECK(ls.evaluation.metrics.at(0).rms_error.value() == serial.evaluation.metrics.at(0).rms_error.value());
  }
  omp_set_num_threads(saved);
}

TEST_CASE("lockstep: a search that throws or evaluates nothing ends the run, the others finish") {
  Config cfg;
  const TuningProblem p = circle_problem(&cfg);
  std::vector<int> done(6, 0);
  LockstepStats stats;
  auto run = [&] {
    run_lockstep(EvalContext{.lockstep_stats = &stats}, p, done.size(), [&](std::size_t k, GainEvaluator& e) {
      if (k == 1) return;  // nothing to evaluate
      for (std::size_t i = 0; i < k; ++i) {
        (void)e.evaluate(cfg.gains);
        if (k == 3 && i == 1) throw std::logic_error("search 3");
        if (k == 4 && i == 0) throw std::out_of_range("search 4");
      }
      done[k] = 1;
    });
  };
  CHECK_THROWS_WITH_AS(run(), "search 3", std::logic_error);  // the lowest k's exception
  CHECK(done == std::vector<int>{1, 0, 1, 0, 0, 1});
  CHECK(stats.rounds == 5);  // search 5's five evaluations

  run_lockstep(EvalContext{}, p, 0, [](std::size_t, GainEvaluator&) { FAIL("no search to run"); });
  int once = 0;
  run_lockstep(EvalContext{}, p, 1, [&](std::size_t, GainEvaluator& e) { once += e.evaluate(cfg.gains).cost > 0; });
  CHECK(once == 1);
}

namespace {
struct StopAt final : IterationCallback {
  long limit;
  explicit StopAt(long n) : limit(n) {}
  CallbackReturn operator()(const IterationSummary& s) override {  // under the monitor's lock
    return s.evaluations >= limit ? CallbackReturn::kStop : CallbackReturn::kContinue;
  }
};
}  // namespace

TEST_CASE("lockstep: a stop request ends every start; the summary is the best point evaluated") {
  Config cfg;
  const TuningProblem p = circle_problem(&cfg);
  SearchSpace space = make_search_space(cfg.gains, {2, 4, 5});
  TunerOptions o = multistart_options(160, 8);
  SearchMonitor monitor;
  StopAt stop(20);
  monitor.add(&stop);
  o.monitor = &monitor;
  const TuneSummary cut = tune(p, space, o);
  CHECK(cut.interrupted);
  // Each start finishes the evaluation it is waiting for, then stops.
  CHECK(cut.evaluations >= 20);
  CHECK(cut.evaluations <= 20 + o.starts);
  CHECK(cut.cost == evaluate(p, cut.gains).cost);
}

TEST_CASE("multistart racing: the kept starts take their unraced paths, the others end at the cut") {
  Config cfg;
  const TuningProblem p = circle_problem(&cfg);
  SearchSpace space = make_search_space(cfg.gains, {2, 4, 5});
  TunerOptions o = multistart_options(240, 8);  // 30 evaluations each
  o.seed = 5;
  const TuneSummary unraced = tune(p, space, o);
  const std::size_t winner = unraced.details.at("best_start").get<std::size_t>();
  // Every start's best point, as the unraced multistart found it.
  auto found_unraced = [&](const Gains& g) {
    for (const Gains& x : unraced.local_optima)
      if (x == g) return true;
    return false;
  };

  const int saved = omp_get_max_threads();
  int winner_kept = 0, winner_dropped = 0;
  // A cut after BOBYQA's initial design in 3 dimensions (7 points) and two
  // steps, and one so early that the winner may be cut.
  for (const std::pair<long, long>& cut : std::vector<std::pair<long, long>>{{9, 1}, {9, 3}, {9, 7}, {2, 1}, {2, 2}, {4, 1}}) {
    const long after = cut.first, keep = cut.second;  // not a structured binding: clang 14 cannot capture one
    CAPTURE(after);
    CAPTURE(keep);
    TunerOptions r = o;
    r.race_after = after;
    r.race_keep = keep;
    std::vector<TuneSummary> runs;
    for (int parallel : {0, 1, 2}) {  // one start after another; lock step on 1 and on 2 threads
      CAPTURE(parallel);
      r.parallel = parallel > 0;
      omp_set_num_threads(std::max(parallel, 1));
      SearchMonitor monitor;
      r.monitor = &monitor;
      runs.push_back(tune(p, space, r));
      const TuneSummary& s = runs.back();
      // Each evaluation reaches the monitor once, replayed ones included.
      CHECK(monitor.summary().evaluations == s.evaluations);
      const nlohmann::json& race = s.details.at("race");
      const auto kept = race.at("kept").get<std::vector<std::size_t>>();
      REQUIRE(static_cast<long>(kept.size()) == keep);
      // NLopt's path does not depend on maxeval: every recorded evaluation of
      // a kept start is asked for again, in the same order.
      CHECK(race.at("replayed").get<long>() == race.at("recorded").get<long>());
      CHECK(race.at("recorded").get<long>() >= keep * (r.race_after - 1));
      // A kept start ends where it ends unraced.
      long same = 0;
      for (const Gains& g : s.local_optima) same += found_unraced(g);
      CHECK(same >= keep);
      CHECK(s.evaluations < unraced.evaluations);
      if (std::find(kept.begin(), kept.end(), winner) != kept.end()) {
        ++winner_kept;
        for (int i = 0; i < Gains::kSize; ++i) CHECK(s.gains[i] == unraced.gains[i]);
        CHECK(s.cost == unraced.cost);
      } else {  // the answer can only be worse than the unraced one
        ++winner_dropped;
        CHECK_FALSE(better_point(s.merit, s.max_violation, unraced.merit, unraced.max_violation));
      }
      CHECK(s.cost == evaluate(p, s.gains).cost);
    }
    for (const TuneSummary& s : runs) {  // the same bits for any parallelism
      for (int i = 0; i < Gains::kSize; ++i) CHECK(s.gains[i] == runs[0].gains[i]);
      CHECK(s.evaluations == runs[0].evaluations);
      CHECK(s.details == runs[0].details);
    }
  }
  omp_set_num_threads(saved);
  CHECK(winner_kept > 0);
  CHECK(winner_dropped > 0);

  // Keeping every start is no race.
  TunerOptions all = o;
  all.race_after = 9;
  all.race_keep = o.starts;
  const TuneSummary same = tune(p, space, all);
  CHECK(same.evaluations == unraced.evaluations);
  for (int i = 0; i < Gains::kSize; ++i) CHECK(same.gains[i] == unraced.gains[i]);
  CHECK_FALSE(same.details.contains("race"));
}

TEST_CASE("multistart racing: a stop request in either phase ends the run with the best point evaluated") {
  Config cfg;
  const TuningProblem p = circle_problem(&cfg);
  SearchSpace space = make_search_space(cfg.gains, {2, 4, 5});
  TunerOptions o = multistart_options(240, 8);
  o.race_after = 9;
  o.race_keep = 3;
  // 8 x 9 evaluations before the cut: the first stop comes before it, the
  // second after; in lock step and one start after another.
  for (const std::pair<long, bool>& c : std::vector<std::pair<long, bool>>{{20, true}, {100, true}, {20, false}, {100, false}}) {
    const long at = c.first;
    const bool parallel = c.second;
    CAPTURE(at);
    CAPTURE(parallel);
    o.parallel = parallel;
    SearchMonitor monitor;
    StopAt stop(at);
    monitor.add(&stop);
    o.monitor = &monitor;
    const TuneSummary cut = tune(p, space, o);
    CHECK(cut.interrupted);
    CHECK(cut.evaluations >= at);
    CHECK(cut.evaluations <= at + o.starts);
    CHECK(monitor.summary().evaluations == cut.evaluations);
    CHECK(cut.cost == evaluate(p, cut.gains).cost);
  }
}
