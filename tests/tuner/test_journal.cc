// The memo journal (tuner/eval/journal.h): record format, torn and bad lines, the
// header check, and replays that give the same bits as the run they replay.
#include <doctest/doctest.h>

#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "cost/problem.h"
#include "tests/support/fixtures.h"
#include "tests/support/scenarios.h"
#include "tests/support/problems.h"
#include "tests/support/process.h"
#include "tuner/eval/journal.h"
#include "tuner/search/tuner.h"

using namespace ddtune;
using ddtune::test::one_scenario;
using ddtune::test::TempDir;

namespace {

std::vector<std::string> lines_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> v;
  for (std::string l; std::getline(in, l);) v.push_back(l + "\n");
  return v;
}

Config journal_circle_config(double duration) { return test::smooth_circle_config(duration); }

using test::gain_index;

void write_text(const std::filesystem::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

std::uint64_t bits_of(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

void check_same_summary(const TuneSummary& a, const TuneSummary& b) {
  for (int i = 0; i < Gains::kSize; ++i) CHECK(bits_of(a.gains[i]) == bits_of(b.gains[i]));
  CHECK(bits_of(a.cost) == bits_of(b.cost));
  CHECK(bits_of(a.merit) == bits_of(b.merit));
  CHECK(a.evaluations == b.evaluations);
  CHECK(a.evaluations_to_best == b.evaluations_to_best);
  REQUIRE(a.history.size() == b.history.size());
  for (std::size_t k = 0; k < a.history.size(); ++k) {
    CHECK(a.history[k].evaluations == b.history[k].evaluations);
    CHECK(bits_of(a.history[k].best_merit) == bits_of(b.history[k].best_merit));
  }
  CHECK(a.details.dump() == b.details.dump());
}


// The options with their evaluations going through journal j.
TunerOptions journaled_options(TunerOptions o, Journal* j) {
  o.context.journal = j;
  return o;
}
}  // namespace

TEST_CASE("journal: records round trip exactly, torn and damaged lines are rejected") {
  JournalRecord r;
  r.problem = 0x0123456789abcdefull;
  const double gains[6] = {0.1, 1.0 / 3.0, 1e-300, -0.0, 5e-324, 12345.678};
  for (std::size_t i = 0; i < 6; ++i) r.gains[i] = bits_of(gains[i]);
  r.values = {1.0 / 7.0, INFINITY, -INFINITY, std::nan(""), 0.0, -2.5e-310};
  const std::string line = format_journal_record(r);
  REQUIRE(line.back() == '\n');
  const auto back = parse_journal_record(line);
  REQUIRE(back);
  CHECK(back->problem == r.problem);
  CHECK(back->gains == r.gains);
  REQUIRE(back->values.size() == r.values.size());
  for (std::size_t i = 0; i < r.values.size(); ++i) CHECK(bits_of(back->values[i]) == bits_of(r.values[i]));
  // Any cut line is rejected (the checksum is last), and so is any changed digit.
  for (std::size_t n = 0; n + 1 < line.size(); ++n) CHECK_FALSE(parse_journal_record(line.substr(0, n)));
  std::string bad = line;
  bad[20] = bad[20] == '0' ? '1' : '0';
  CHECK_FALSE(parse_journal_record(bad));
  CHECK_FALSE(parse_journal_record("garbage\n"));
}

TEST_CASE("journal: resume preloads good lines, ignores a torn last line and bad lines, refuses another header") {
  TempDir tmp("journal_file");
  const auto file = tmp.path / Journal::kFileName;
  Gains g{1, 2, 3, 4, 5, 6};
  {
    Journal j(file, "header A", false);
    for (int k = 0; k < 100; ++k) {
      g.K1 = k;
      j.insert(7, g, {double(k), 0.5 * k});
    }
  }
  std::vector<std::string> lines = lines_of(file);
  REQUIRE(lines.size() == 101);
  // Damage line 10 (record k = 9), tear the last (k = 99).
  lines[10][30] = lines[10][30] == 'a' ? 'b' : 'a';
  std::string text;
  for (const auto& l : lines) text += l;
  text.resize(text.size() - 7);
  write_text(file, text);
  {
    CHECK_THROWS_AS(Journal(file, "header B", true), JournalError);
    Journal j(file, "header A", true);
    CHECK(j.preloaded() == 98);
    CHECK(j.ignored() == 2);
    std::vector<double> v;
    g.K1 = 5;
    REQUIRE(j.lookup(7, g, v));
    CHECK(v == std::vector<double>{5.0, 2.5});
    g.K1 = 9;
    CHECK_FALSE(j.lookup(7, g, v));
    g.K1 = 99;
    CHECK_FALSE(j.lookup(7, g, v));
    CHECK_FALSE(j.lookup(8, Gains{}, v));
    j.insert(7, g, {99.0, 49.5});
  }
  // The torn tail was cut: the appended record is a line of its own and is read back.
  {
    Journal j(file, "header A", true);
    CHECK(j.preloaded() == 99);
    CHECK(j.ignored() == 1);
    std::vector<double> v;
    REQUIRE(j.lookup(7, g, v));
    CHECK(v == std::vector<double>{99.0, 49.5});
  }
  CHECK_THROWS_AS(Journal(tmp.path / "none", "header A", true), JournalError);
}

TEST_CASE("journal: problems with different scenarios, constraints or robust settings have different fingerprints") {
  const Config cfg = journal_circle_config(2.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  const std::uint64_t f = problem_fingerprint(p);
  CHECK(problem_fingerprint(p) == f);
  TuningProblem q = p;
  q.scenarios[0].scenario.sim.duration = 2.5;
  CHECK(problem_fingerprint(q) != f);
  q = p;
  q.constraints = {{MetricId::kPeakVoltage, 10.0, -1}};
  CHECK(problem_fingerprint(q) != f);
  q = p;
  q.scenarios[0].terms[0].weight = 2;
  CHECK(problem_fingerprint(q) != f);
  q = p;
  q.scenarios[0].scenario.robot.m_body *= 1.01;
  CHECK(problem_fingerprint(q) != f);
  q = p;
  q.scenarios[0].scenario.controller.law = ControlLaw::kKanayama;
  CHECK(problem_fingerprint(q) != f);
}

TEST_CASE("journal: a replay from a full or a cut journal gives the bits of the run, with no new evaluations") {
  TempDir tmp("journal_replay");
  const auto file = tmp.path / Journal::kFileName;
  const Config cfg = journal_circle_config(2.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}});
  p.constraints = {{MetricId::kPeakVoltage, 10.0, -1}};
  SearchSpace space = make_search_space(cfg.gains, {gain_index("K3"), gain_index("KP_tau"), gain_index("KI_tau")});
  for (const char* method : {"LN_BOBYQA", "LN_COBYLA", "LD_SLSQP", "multistart", "ceres", "GN_ISRES"}) {
    CAPTURE(method);
    TunerOptions o;
    o.method = method;
    o.budget = 40;
    const TuneSummary plain = tune(p, space, o);
    TuneSummary first, replay, resumed;
    long written = 0;
    {
      Journal j(file, method, false);
      first = tune(p, space, journaled_options(o, &j));
      written = j.appended();
    }
    check_same_summary(plain, first);
    CHECK(written > 0);
    {
      Journal j(file, method, true);
      replay = tune(p, space, journaled_options(o, &j));
      CHECK(j.appended() == 0);
      CHECK(j.hits() >= written);
    }
    check_same_summary(first, replay);
    // Keep the header and the first third of the records, plus a torn line.
    std::vector<std::string> lines = lines_of(file);
    std::string text;
    for (std::size_t k = 0; k < 1 + (lines.size() - 1) / 3; ++k) text += lines[k];
    text += lines.back().substr(0, lines.back().size() / 2);
    write_text(file, text);
    {
      Journal j(file, method, true);
      resumed = tune(p, space, journaled_options(o, &j));
      CHECK(j.appended() > 0);
    }
    check_same_summary(first, resumed);
  }
}

TEST_CASE("journal: two runs at once in one process, each with its own context's journal, record only their own") {
  // The journal is part of the evaluation context a run is given, not of the
  // process: two searches on two threads, on two problems, each with a journal
  // of its own, give the bits of plain runs and write only their own records.
  TempDir tmp("journal_two_contexts");
  const Config cfg = journal_circle_config(1.5);
  const TuningProblem pa = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  const TuningProblem pb = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.1, 1}});
  REQUIRE(problem_fingerprint(pa) != problem_fingerprint(pb));
  const SearchSpace space = make_search_space(cfg.gains, {gain_index("K3"), gain_index("KP_tau")});
  TunerOptions o;
  o.method = "LN_BOBYQA";
  o.budget = 30;
  const TuneSummary plain_a = tune(pa, space, o), plain_b = tune(pb, space, o);
  TuneSummary a, b;
  long appended_a = 0, appended_b = 0;
  {
    Journal ja(tmp.path / "a", "a", false), jb(tmp.path / "b", "b", false);
    std::thread ta([&] { a = tune(pa, space, journaled_options(o, &ja)); });
    std::thread tb([&] { b = tune(pb, space, journaled_options(o, &jb)); });
    ta.join();
    tb.join();
    appended_a = ja.appended();
    appended_b = jb.appended();
  }
  check_same_summary(plain_a, a);
  check_same_summary(plain_b, b);
  CHECK(appended_a > 0);
  CHECK(appended_b > 0);
  for (const auto& [file, fp] : {std::pair{tmp.path / "a", problem_fingerprint(pa)},
                                 std::pair{tmp.path / "b", problem_fingerprint(pb)}}) {
    const std::vector<std::string> lines = lines_of(file);
    REQUIRE(lines.size() > 1);
    for (std::size_t k = 1; k < lines.size(); ++k) {
      const std::optional<JournalRecord> r = parse_journal_record(lines[k]);
      REQUIRE(r);
      CHECK(r->problem == fp);
    }
  }
  CHECK(static_cast<long>(lines_of(tmp.path / "a").size()) == appended_a + 1);  // the header, then one line a record
}

TEST_CASE("journal: the header hash is FNV-1a 64 with its published offset basis and test vectors") {
  TempDir tmp("journal_fnv");
  const auto file = tmp.path / Journal::kFileName;
  // FNV-1a 64 of "" is the offset basis, of "a" af63dc4c8601ec8c, of "foobar"
  // 85944171f73967e8 (the FNV reference test vectors).
  for (const auto& [text, hash] : std::vector<std::pair<std::string, std::string>>{
           {"", "cbf29ce484222325"}, {"a", "af63dc4c8601ec8c"}, {"foobar", "85944171f73967e8"}}) {
    { Journal j(file, text, false); }
    CHECK(lines_of(file).at(0) == "ddtune-journal 2 " + hash + " " + text + "\n");
  }
}

TEST_CASE("journal: a header cut short, a FIFO and a link are refused with a message that says which") {
  TempDir tmp("journal_hostile");
  const auto file = tmp.path / Journal::kFileName;
  { Journal j(file, "header A", false); }
  const std::string head = lines_of(file).at(0);
  write_text(file, head.substr(0, 25));  // inside the hash, no newline
  try {
    Journal j(file, "header A", true);
    FAIL("a cut header was accepted");
  } catch (const JournalError& e) {
    const std::string what = e.what();
    CHECK(what.find("cut short") != std::string::npos);
  }
  write_text(file, "ddtune-journal 1 0123456789abcdef header A\n");
  CHECK_THROWS_WITH_AS(Journal(file, "header A", true), doctest::Contains("journal format 1"), JournalError);
  std::filesystem::remove(file);
  REQUIRE(::mkfifo(file.c_str(), 0600) == 0);  // would block a reader forever
  CHECK_THROWS_WITH_AS(Journal(file, "header A", true), doctest::Contains("not a regular file"), JournalError);
  std::filesystem::remove(file);
  write_text(tmp.path / "other", head);
  std::filesystem::create_symlink(tmp.path / "other", file);
  CHECK_THROWS_WITH_AS(Journal(file, "header A", true), doctest::Contains("symbolic link"), JournalError);
}

TEST_CASE("journal: forged records (valid checksum) with impossible or wrong values are refused, not replayed") {
  TempDir tmp("journal_forged");
  const auto file = tmp.path / Journal::kFileName;
  const Config cfg = journal_circle_config(1.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  p.constraints = {{MetricId::kPeakVoltage, 10.0, -1}};
  const std::uint64_t fp = problem_fingerprint(p);
  const Evaluation<double> truth = evaluate(p, cfg.gains);
  Gains other = cfg.gains;
  other.K3 *= 1.5;
  const Evaluation<double> truth_other = evaluate(p, other);
  auto record = [](const Evaluation<double>& e) {
    std::vector<double> v{e.cost, e.diverged ? 1.0 : 0.0};
    v.insert(v.end(), e.scenario_cost.begin(), e.scenario_cost.end());
    v.insert(v.end(), e.constraints.begin(), e.constraints.end());
    return v;
  };
  // Impossible values: each is refused on its own and computed again.
  for (const double forged : std::initializer_list<double>{std::nan(""), INFINITY, -1e300, -0.5}) {
    CAPTURE(forged);
    {
      Journal j(file, "h", false);
      std::vector<double> v = record(truth);
      v[0] = forged;
      j.insert(fp, cfg.gains, v);
      j.insert(fp, other, record(truth_other));
    }
    Journal j(file, "h", true);
    const EvalContext ctx{.journal = &j};
    const Evaluation<double> e = journaled_evaluate(ctx, p, fp, cfg.gains);
    CHECK(bits_of(e.cost) == bits_of(truth.cost));
    CHECK(j.refused() >= 1);
    CHECK(bits_of(journaled_evaluate(ctx, p, fp, other).cost) == bits_of(truth_other.cost));
  }
  // A plausible but wrong value: the sample re-evaluated before the first
  // replay finds it, and no record of the problem is replayed.
  {
    Journal j(file, "h", false);
    std::vector<double> v = record(truth);
    v[0] *= 0.5;
    v[2] *= 0.5;
    j.insert(fp, cfg.gains, v);
    j.insert(fp, other, record(truth_other));
  }
  {
    Journal j(file, "h", true);
    const EvalContext ctx{.journal = &j};
    CHECK(bits_of(journaled_evaluate(ctx, p, fp, other).cost) == bits_of(truth_other.cost));
    CHECK(bits_of(journaled_evaluate(ctx, p, fp, cfg.gains).cost) == bits_of(truth.cost));
    CHECK(j.refused() == 2);
    CHECK(j.hits() == 0);
  }
  // An honest journal: everything replayed, nothing refused.
  {
    Journal j(file, "h", false);
    j.insert(fp, cfg.gains, record(truth));
    j.insert(fp, other, record(truth_other));
  }
  Journal j(file, "h", true);
  const EvalContext ctx{.journal = &j};
  CHECK(bits_of(journaled_evaluate(ctx, p, fp, cfg.gains).cost) == bits_of(truth.cost));
  CHECK(bits_of(journaled_evaluate(ctx, p, fp, other).cost) == bits_of(truth_other.cost));
  CHECK(j.refused() == 0);
  CHECK(j.hits() == 2);
}

namespace {

// Every stored field of every parameter struct of `x`, changed in turn: `check`
// gets the struct with one field changed and the field's name.
template <typename S, typename Check>
int each_field_changed(const S& x, Check check) {
  int n = 0;
  for (const FieldGroup<S>& g : field_table<S>())
    for (const Field<S>& f : g.fields) {
      if (!f.stored()) continue;
      S y = x;
      if (f.get_list) {
        std::vector<double> v = f.get_list(y);
        if (v.empty()) v.push_back(0.5);
        else v[0] = v[0] * 1.5 + 0.25;
        f.set_list(y, v);
      } else if (f.get_seed) {
        f.set_seed(y, f.get_seed(y) + 1);
      } else if (f.kind == FieldKind::kBoolean) {
        f.set(y, f.get(y) != 0 ? 0.0 : 1.0);
      } else if (f.kind == FieldKind::kChoice) {
        f.set(y, f.get(y) == 1 ? 2.0 : 1.0);
      } else {
        f.set(y, f.get(y) == 0 ? 1.0 : f.get(y) * 1.5 + 1.0);
      }
      check(y, std::string(f.name));
      ++n;
    }
  return n;
}

}  // namespace

TEST_CASE("journal: the fingerprint changes with every field of the field tables and every part of the problem") {
  Config cfg = journal_circle_config(2.0);
  cfg.scenario = deployed(cfg.scenario, Deployment{});
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  p.constraints = {{MetricId::kPeakVoltage, 10.0, -1}};
  const std::uint64_t f = problem_fingerprint(p);
  int fields = 0;
  auto scenario_field = [&](auto member) {
    return [&, member](const auto& changed, const std::string& name) {
      TuningProblem q = p;
      member(q.scenarios[0].scenario) = changed;
      CAPTURE(name);
      CHECK(problem_fingerprint(q) != f);
    };
  };
  const Scenario& sc = p.scenarios[0].scenario;
  fields += each_field_changed(sc.robot, scenario_field([](Scenario& s) -> RobotParams& { return s.robot; }));
  fields += each_field_changed(sc.motor, scenario_field([](Scenario& s) -> MotorParams& { return s.motor; }));
  fields += each_field_changed(sc.controller, scenario_field([](Scenario& s) -> ControllerOptions& { return s.controller; }));
  fields += each_field_changed(sc.sim, scenario_field([](Scenario& s) -> SimOptions& { return s.sim; }));
  fields += each_field_changed(sc.sim.initial_state,
                               scenario_field([](Scenario& s) -> InitialState& { return s.sim.initial_state; }));
  fields += each_field_changed(*sc.deployment, scenario_field([](Scenario& s) -> Deployment& { return *s.deployment; }));
  CHECK(fields >= 40);  // 43 when written: the tables are walked, not listed
  // The rest of the problem, part by part.
  std::vector<std::pair<std::string, std::function<void(TuningProblem&)>>> parts = {
      {"no deployment", [](TuningProblem& q) { q.scenarios[0].scenario = idealised(q.scenarios[0].scenario); }},
      {"target", [](TuningProblem& q) { q.scenarios[0].scenario.target = StationaryTarget{{1.0, 2.0}}; }},
      {"scenario name", [](TuningProblem& q) { q.scenarios[0].name = "other"; }},
      {"scenario weight", [](TuningProblem& q) { q.scenarios[0].weight = 2; }},
      {"term metric", [](TuningProblem& q) { q.scenarios[0].terms[0].metric = MetricId::kControlEffort; }},
      {"term weight", [](TuningProblem& q) { q.scenarios[0].terms[0].weight = 2; }},
      {"term scale", [](TuningProblem& q) { q.scenarios[0].terms[0].scale = 2; }},
      {"constraint metric", [](TuningProblem& q) { q.constraints[0].metric = MetricId::kRmsError; }},
      {"constraint max", [](TuningProblem& q) { q.constraints[0].max = 11; }},
      {"constraint scenario", [](TuningProblem& q) { q.constraints[0].scenario = 0; }},
      {"divergence_penalty", [](TuningProblem& q) { q.divergence_penalty = 7; }},
      {"residual_period", [](TuningProblem& q) { q.residual_period = 0.2; }},
      {"sample_of", [](TuningProblem& q) { q.sample_of = {0}; }},
      {"samples", [](TuningProblem& q) { q.samples = 2; }},
      {"robust kind", [](TuningProblem& q) { q.robust.kind = RobustObjective::kCvar; }},
      {"robust alpha", [](TuningProblem& q) { q.robust.alpha += 0.05; }},
  };
  for (const auto& part : parts) {
    CAPTURE(part.first);
    TuningProblem q = p;
    part.second(q);
    CHECK(problem_fingerprint(q) != f);
  }
}

TEST_CASE("journal: a plausible forged record the search would follow is re-evaluated, and the run is marked") {
  // A forged low cost at a point the initial sample does not check: replaying
  // it would steer the search. Every record that is the lowest replayed so far
  // is re-evaluated before it is used, so the forgery is found.
  TempDir tmp("journal_forged_low");
  const auto file = tmp.path / Journal::kFileName;
  const Config cfg = journal_circle_config(1.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  const std::uint64_t fp = problem_fingerprint(p);
  std::vector<Gains> points;
  for (int k = 0; k < 40; ++k) {
    Gains g = cfg.gains;
    g.K1 *= 1.0 + 0.01 * k;
    points.push_back(g);
  }
  auto record = [&](const Gains& g) {
    const Evaluation<double> e = evaluate(p, g);
    std::vector<double> v{e.cost, e.diverged ? 1.0 : 0.0};
    v.insert(v.end(), e.scenario_cost.begin(), e.scenario_cost.end());
    return v;
  };
  {
    Journal j(file, "h", false);
    for (int k = 0; k < 40; ++k) {
      std::vector<double> v = record(points[static_cast<std::size_t>(k)]);
      if (k == 1) {  // not among the 8 spread over the file (0, 5, 11, ...)
        v[0] = 1e-3;
        v[2] = 1e-3;
      }
      j.insert(fp, points[static_cast<std::size_t>(k)], v);
    }
  }
  Journal j(file, "h", true);
  const EvalContext ctx{.journal = &j};
  for (const Gains& g : points) {
    const Evaluation<double> e = journaled_evaluate(ctx, p, fp, g);
    CHECK(e.cost > 1e-2);  // the forged value is never returned
  }
  CHECK(j.tampered());
  CHECK(j.refused() >= 1);
  // An honest journal is never marked, whatever the random checks draw.
  {
    Journal h(file, "h", false);
    for (const Gains& g : points) h.insert(fp, g, record(g));
  }
  Journal h(file, "h", true);
  const EvalContext honest{.journal = &h};
  for (const Gains& g : points) (void)journaled_evaluate(honest, p, fp, g);
  CHECK_FALSE(h.tampered());
  CHECK(h.refused() == 0);
  CHECK(h.hits() == 40);
}

TEST_CASE("journal: a hard link, an oversized file or a folder where the journal goes are refused") {
  TempDir tmp("journal_links");
  const auto file = tmp.path / Journal::kFileName;
  { Journal j(file, "h", false); }
  const auto other = tmp.path / "other";
  std::filesystem::create_hard_link(file, other);
  CHECK_THROWS_WITH_AS(Journal(file, "h", true), doctest::Contains("hard links"), JournalError);
  std::filesystem::remove(other);
  { Journal j(file, "h", true); }  // its own again
  std::filesystem::resize_file(file, (512ull << 20) + 1);  // sparse
  CHECK_THROWS_WITH_AS(Journal(file, "h", true), doctest::Contains("larger than 512 MiB"), JournalError);
  std::filesystem::remove(file);
  std::filesystem::create_directories(file / "inner");
  CHECK_THROWS_WITH_AS(Journal(file, "h", false), doctest::Contains("is a folder"), JournalError);
}
