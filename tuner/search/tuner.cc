#include "tuner/search/tuner.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <nlopt.hpp>
#include <optional>

#include "core/base/rng.h"
#include "tuner/search/auto_tuner.h"
#include "tuner/eval/batch.h"
#include "tuner/search/ceres_tuner.h"
#include "tuner/eval/jet.h"
#include "tuner/eval/journal.h"
#include "tuner/eval/lockstep.h"
#include "tuner/eval/result_json.h"

namespace ddtune {


namespace {

struct AlgorithmInfo {
  const char* name;
  nlopt::algorithm algorithm;
  bool constraints;  // handles inequality constraints natively
  bool gradient;
  TunerMethod::Kind kind;
  const char* description;
};

using K = TunerMethod::Kind;

// The NLopt part of the registry (tuner_registry() adds multistart, ceres and auto).
const std::vector<AlgorithmInfo>& nlopt_algorithms() {
  static const std::vector<AlgorithmInfo> a = {
      {"GN_CRS2_LM", nlopt::GN_CRS2_LM, false, false, K::kGlobal, "controlled random search"},
      {"GN_DIRECT_L", nlopt::GN_DIRECT_L, false, false, K::kGlobal, "DIRECT-L, deterministic box division"},
      {"GN_ISRES", nlopt::GN_ISRES, true, false, K::kGlobal, "evolution strategy with constraints"},
      {"GN_MLSL_LDS", nlopt::GN_MLSL_LDS, false, false, K::kGlobal, "multi-level single linkage, BOBYQA locally"},
      {"LN_BOBYQA", nlopt::LN_BOBYQA, false, false, K::kLocal, "quadratic trust-region model"},
      {"LN_SBPLX", nlopt::LN_SBPLX, false, false, K::kLocal, "subplex (Nelder-Mead on subspaces)"},
      {"LN_COBYLA", nlopt::LN_COBYLA, true, false, K::kLocal, "linear models with constraints"},
      {"LN_NELDERMEAD", nlopt::LN_NELDERMEAD, false, false, K::kLocal, "Nelder-Mead simplex"},
      {"LD_LBFGS", nlopt::LD_LBFGS, false, true, K::kLocal, "L-BFGS on the Jet gradient"},
      {"LD_SLSQP", nlopt::LD_SLSQP, true, true, K::kLocal, "sequential quadratic programming with constraints"},
      {"LD_MMA", nlopt::LD_MMA, true, true, K::kLocal, "method of moving asymptotes with constraints"},
  };
  return a;
}

const AlgorithmInfo* find_nlopt(const std::string& name) {
  for (const auto& a : nlopt_algorithms())
    if (name == a.name) return &a;
  return nullptr;
}

long local_minimum(int dim) { return 2L * dim + 2; }
long gradient_minimum(int dim) { return 2L * (1 + dim); }

TuneSummary run_nlopt_method(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options);
TuneSummary run_multistart(const TuningProblem& p, const SearchSpace& s, const TunerOptions& o);

double violation_sq(const std::vector<double>& g) {
  double s = 0;
  for (double v : g) s += v > 0 ? v * v : 0;
  return s;
}
double max_violation(const std::vector<double>& g) {
  double s = 0;
  for (double v : g) s = std::max(s, v);
  return s;
}

}  // namespace

const char* to_string(TunerMethod::Kind kind) {
  switch (kind) {
    case K::kLocal: return "local";
    case K::kGlobal: return "global";
    case K::kMultistart: return "multistart";
    case K::kLeastSquares: return "least squares";
    case K::kAuto: return "auto";
  }
  return "?";
}

const std::vector<TunerMethod>& tuner_registry() {
  static const std::vector<TunerMethod> r = [] {
    std::vector<TunerMethod> v;
    for (const AlgorithmInfo& a : nlopt_algorithms())
      v.push_back({a.name, a.kind, a.constraints, a.gradient, 300, a.gradient ? gradient_minimum : local_minimum,
                   a.description, run_nlopt_method});
    v.push_back({"multistart", K::kMultistart, false, false, 300, [](int dim) { return 2 * local_minimum(dim); },
                 "seeded LN_BOBYQA runs from the start and uniform points", run_multistart});
    v.push_back({"ceres", K::kLeastSquares, false, true, 300, gradient_minimum,
                 "Levenberg-Marquardt on the residuals (Ceres)", run_ceres});
    // auto's multistart and polish (LN_BOBYQA) see the constraints through the merit's penalty.
    v.push_back({"auto", K::kAuto, false, false, 1500, [](int dim) { return 8 * local_minimum(dim); },
                 "robot-scaled bounds, multistart, then a BOBYQA polish", run_auto});
    return v;
  }();
  return r;
}

const TunerMethod* find_tuner_method(const std::string& name) {
  for (const TunerMethod& m : tuner_registry())
    if (m.name == name) return &m;
  return nullptr;
}

const std::vector<std::string>& tuner_methods() {
  static const std::vector<std::string> m = [] {
    std::vector<std::string> v;
    for (const TunerMethod& t : tuner_registry()) v.push_back(t.name);
    return v;
  }();
  return m;
}

long default_budget(const std::string& method) {
  const TunerMethod* m = find_tuner_method(method);
  return m ? m->default_budget : 300;
}

long minimum_budget(const std::string& method, int dim) {
  const TunerMethod* m = find_tuner_method(method);
  return m ? m->minimum_budget(dim) : local_minimum(dim);
}

bool is_gradient_method(const std::string& method) {
  const TunerMethod* m = find_tuner_method(method);
  return m && m->needs_gradients;
}

bool TunerOptions::IsValid(std::string* error) const {
  std::string e;
  if (!find_tuner_method(method)) {
    e = "unknown method \"" + method + "\" (one of";
    for (const std::string& m : tuner_methods()) e += " " + m;
    e += ")";
  } else if (budget < 1) {
    e = "budget must be >= 1 (got " + std::to_string(budget) + ")";
  } else if (!(xtol_rel > 0) || !std::isfinite(xtol_rel)) {
    e = "xtol_rel must be finite and > 0";
  } else if (!(initial_step >= 0) || !std::isfinite(initial_step)) {
    e = "initial_step must be finite and >= 0";
  } else if (starts < 0) {
    e = "starts must be >= 0 (0: budget / 60)";
  } else if (race_after < 0 || race_keep < 0) {
    e = "race_after and race_keep must be >= 0 (0: no race)";
  }
  if (!e.empty() && error) *error = e;
  return e.empty();
}

bool better_point(double merit, double violation, double other_merit, double other_violation) {
  const bool f = violation <= 0, of = other_violation <= 0;
  if (f != of) return f;
  return merit < other_merit;
}

// ---------------------------------------------------------------- Objective

Objective::Objective(const TuningProblem& p, const SearchSpace& s, const EvalContext& ctx, SearchMonitor* monitor,
                     GainEvaluator* evaluator)
    : problem_(p), space_(s), ctx_(ctx), t0_(std::chrono::steady_clock::now()), monitor_(monitor),
      evaluator_(evaluator) {}

double Objective::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
}

double Objective::merit_of(const Evaluation<double>& e) const {
  return e.cost + kPenaltyWeight * violation_sq(e.constraints);
}

void Objective::record(const double* x, double cost, double vsq, double vmax, long charge) {
  if (record_point(x, cost, vsq, vmax, charge)) best_evaluation_.reset();
}

bool Objective::record_point(const double* x, double cost, double vsq, double vmax, long charge) {
  evaluations_ += charge;
  const double m = cost + kPenaltyWeight * vsq;
  if (unreported_ > 0)
    unreported_ -= std::min(unreported_, charge);
  else if (monitor_)
    monitor_->record(charge, m, vmax <= 0);
  if (best_x_.empty() || better_point(m, vmax, best_merit_, best_violation_)) {
    best_merit_ = m;
    best_cost_ = cost;
    best_violation_ = vmax;
    best_x_.assign(x, x + space_.dim());
    best_at_ = evaluations_;
    best_wall_ = elapsed();
    history_.push_back({evaluations_, m, best_wall_});
    return true;
  }
  return false;
}

void Objective::record(const double* x, const Evaluation<double>& e) {
  if (record_point(x, e.cost, violation_sq(e.constraints), max_violation(e.constraints), 1)) {
    if (e.metrics.size() == problem_.scenarios.size())
      best_evaluation_ = e;
    else
      best_evaluation_.reset();  // a journal record: cost and constraints only
  }
}

const Evaluation<double>& Objective::evaluation_at(const double* x) {
  if (cache_x_.size() != static_cast<std::size_t>(space_.dim()) || !std::equal(cache_x_.begin(), cache_x_.end(), x)) {
    // cost and constraints only on a memo hit
    cache_ = evaluator_ ? evaluator_->evaluate(space_.gains(x)) : journaled_evaluate(ctx_, problem_, space_.gains(x));
    cache_x_.assign(x, x + space_.dim());
  }
  return cache_;
}

double Objective::merit(const double* x) {
  const Evaluation<double>& e = evaluation_at(x);
  record(x, e);
  return merit_of(e);
}

double Objective::merit_and_gradient(const double* x, double* grad) {
  const int n = space_.dim();
  // Journal record: merit, gradient (n), cost, constraints.
  const std::uint64_t key = ctx_.journal ? problem_fingerprint(problem_) ^ space_fingerprint(space_, 1) : 0;
  std::vector<double> memo;
  if (key && journal_lookup(ctx_.journal, key, x, n, memo) && memo.size() >= static_cast<std::size_t>(n) + 2) {
    std::copy(memo.begin() + 1, memo.begin() + 1 + n, grad);
    const std::vector<double> gv(memo.begin() + 2 + n, memo.end());
    record(x, memo[static_cast<std::size_t>(n) + 1], violation_sq(gv), max_violation(gv), 1 + n);
    return memo[0];
  }
  Jet6 xj[6];
  for (int j = 0; j < n; ++j) xj[j] = Jet6(x[j], j);
  const Evaluation<Jet6> e = evaluate(problem_, space_.gains(xj));
  Jet6 m = e.cost;
  for (const Jet6& g : e.constraints)
    if (g.a > 0) m += kPenaltyWeight * g * g;
  for (int j = 0; j < n; ++j) grad[j] = std::isfinite(m.v[j]) ? m.v[j] : 0.0;
  std::vector<double> gv;
  for (const Jet6& g : e.constraints) gv.push_back(g.a);
  if (key) {
    memo.assign(1, m.a);
    memo.insert(memo.end(), grad, grad + n);
    memo.push_back(e.cost.a);
    memo.insert(memo.end(), gv.begin(), gv.end());
    journal_insert(ctx_.journal, key, x, n, memo);
  }
  record(x, e.cost.a, violation_sq(gv), max_violation(gv), 1 + n);
  return m.a;
}

TuneSummary Objective::summary(const std::string& method) const {
  TuneSummary s;
  s.method = method;
  s.gains = best_x_.empty() ? space_.start : space_.gains(best_x_);
  // When the best point is the warm start itself, report the start's gains
  // exactly rather than through log10 and back (0.03, not 0.029999999999999999).
  bool start_inside = true;
  for (const FreeGain& f : space_.free)
    start_inside = start_inside && space_.start[f.index] >= f.lower && space_.start[f.index] <= f.upper;
  if (start_inside && best_x_ == space_.coordinates(space_.start)) s.gains = space_.start;
  // An evaluation is a pure function of (problem, gains): the best point's own
  // evaluation is what evaluating it again would give, bit for bit.
  if (best_evaluation_ && !best_x_.empty() && s.gains == space_.gains(best_x_))
    s.evaluation = *best_evaluation_;
  else
    s.evaluation = evaluator_ ? evaluator_->evaluate_full(s.gains) : evaluate(problem_, s.gains, ctx_.chunks);
  s.cost = s.evaluation.cost;
  s.merit = merit_of(s.evaluation);
  s.max_violation = max_violation(s.evaluation.constraints);
  s.evaluations = evaluations_;
  s.evaluations_to_best = best_at_;
  s.wall_time_s = elapsed();
  s.wall_to_best_s = best_wall_;
  s.history = history_;
  s.interrupted = stopped();
  return s;
}

// ---------------------------------------------------------------- NLopt

namespace {

struct NloptContext {
  Objective* obj;
  std::size_t constraint_index;
  bool gradient;
  long budget;                // evaluations this run may use (a gradient call costs 1 + n)
  bool budget_spent = false;  // the run was stopped at the budget, not interrupted
};

double nlopt_objective(unsigned n, const double* x, double* grad, void* data) {
  auto* ctx = static_cast<NloptContext*>(data);
  if (ctx->obj->stopped()) throw nlopt::forced_stop();  // nothing more is evaluated
  // NLopt's maxeval is not a hard limit everywhere: CRS2-LM can follow a failed
  // trial point with a mutation in the same iteration, one evaluation past it.
  if (ctx->obj->evaluations() + (grad ? 1 + static_cast<long>(n) : 1) > ctx->budget) {
    ctx->budget_spent = true;
    throw nlopt::forced_stop();
  }
  if (grad) return ctx->obj->merit_and_gradient(x, grad);
  return ctx->obj->merit(x);
}

// Native constraints g_i(x) <= 0; gradients by Jets when asked.
void nlopt_constraints(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* ctx = static_cast<NloptContext*>(data);
  if (ctx->obj->stopped()) throw nlopt::forced_stop();
  if (!grad) {
    const Evaluation<double>& e = ctx->obj->evaluation_at(x);
    for (unsigned i = 0; i < m; ++i) result[i] = e.constraints[i];
    return;
  }
  // Journal record: the m constraints, then their m x n gradient.
  Journal* journal = ctx->obj->context().journal;
  const std::uint64_t key =
      journal ? problem_fingerprint(ctx->obj->problem()) ^ space_fingerprint(ctx->obj->space(), 2) : 0;
  std::vector<double> memo;
  if (key && journal_lookup(journal, key, x, static_cast<int>(n), memo) && memo.size() == m * (n + 1)) {
    std::copy(memo.begin(), memo.begin() + m, result);
    std::copy(memo.begin() + m, memo.end(), grad);
    return;
  }
  Jet6 xj[6];
  for (unsigned j = 0; j < n; ++j) xj[j] = Jet6(x[j], static_cast<int>(j));
  const Evaluation<Jet6> e = evaluate(ctx->obj->problem(), ctx->obj->space().gains(xj));
  for (unsigned i = 0; i < m; ++i) {
    result[i] = e.constraints[i].a;
    for (unsigned j = 0; j < n; ++j) grad[i * n + j] = std::isfinite(e.constraints[i].v[j]) ? e.constraints[i].v[j] : 0;
  }
  if (key) {
    memo.assign(result, result + m);
    memo.insert(memo.end(), grad, grad + m * n);
    journal_insert(journal, key, x, static_cast<int>(n), memo);
  }
}

nlohmann::json run_nlopt(Objective& obj, const AlgorithmInfo& info, const TunerOptions& o, long budget,
                         std::vector<double> x) {
  const SearchSpace& s = obj.space();
  const unsigned n = static_cast<unsigned>(s.dim());
  nlopt::srand(o.seed);  // NLopt's generator is thread-local: seeding here makes this run reproducible
  nlopt::opt opt(info.algorithm, n);
  opt.set_lower_bounds(s.lower());
  opt.set_upper_bounds(s.upper());
  NloptContext ctx{&obj, 0, info.gradient, obj.evaluations() + budget};
  opt.set_min_objective(nlopt_objective, &ctx);
  const std::size_t m = constraint_count(obj.problem());
  if (info.constraints && m > 0)
    opt.add_inequality_mconstraint(nlopt_constraints, &ctx, std::vector<double>(m, 1e-6));
  // NLopt counts calls; a gradient call is charged 1 + n evaluations (see TunerOptions).
  opt.set_maxeval(static_cast<int>(info.gradient ? std::max(1L, budget / (1 + n)) : budget));
  opt.set_xtol_rel(o.xtol_rel);
  if (o.initial_step > 0) opt.set_initial_step(o.initial_step);
  if (info.algorithm == nlopt::GN_MLSL_LDS) {
    nlopt::opt local(nlopt::LN_BOBYQA, n);
    local.set_xtol_rel(1e-4);
    local.set_maxeval(static_cast<int>(std::max(20L, budget / 10)));
    opt.set_local_optimizer(local);
  }
  double minf = 0;
  std::string result;
  nlohmann::json code = nullptr;  // NLopt's numeric code, null when it threw
  try {
    const nlopt::result r = opt.optimize(x, minf);
    code = static_cast<int>(r);
    result = nlopt_result_to_string(static_cast<nlopt_result>(r));  // "XTOL_REACHED", ...
  } catch (const nlopt::forced_stop&) {
    // The budget, or a callback asked to stop; the best point so far is kept by Objective.
    result = ctx.budget_spent ? nlopt_result_to_string(NLOPT_MAXEVAL_REACHED) : "interrupted";
    if (ctx.budget_spent) code = static_cast<int>(NLOPT_MAXEVAL_REACHED);
  } catch (const std::exception& e) {
    result = std::string("stopped: ") + e.what();  // the best point so far is kept by Objective
  }
  return {{"nlopt_result", result}, {"nlopt_result_code", code}, {"algorithm", info.name}};
}

// A search's plain evaluations, in order (a racing multistart's first phase).
struct EvaluationRecord {
  std::vector<Gains> gains;
  std::vector<Evaluation<double>> results;
};

// Forwards to `inner` and keeps what it answered.
class RecordingEvaluator final : public GainEvaluator {
 public:
  RecordingEvaluator(GainEvaluator& inner, EvaluationRecord& record) : inner_(inner), record_(record) {}
  Evaluation<double> evaluate(const Gains& g) override {
    Evaluation<double> e = inner_.evaluate(g);
    record_.gains.push_back(g);
    record_.results.push_back(e);
    return e;
  }
  Evaluation<double> evaluate_full(const Gains& g) override { return inner_.evaluate_full(g); }

 private:
  GainEvaluator& inner_;
  EvaluationRecord& record_;
};

// Answers from a record while the search asks for the same gains in the same
// order (a deterministic search restarted from the same point does), then
// forwards to `inner`.
class ReplayingEvaluator final : public GainEvaluator {
 public:
  ReplayingEvaluator(GainEvaluator& inner, const EvaluationRecord& record) : inner_(inner), record_(record) {}
  Evaluation<double> evaluate(const Gains& g) override {
    if (next_ < record_.gains.size() && record_.gains[next_] == g) {
      ++replayed_;
      return record_.results[next_++];
    }
    next_ = record_.gains.size();  // off the recorded path (never expected): evaluate from here on
    return inner_.evaluate(g);
  }
  Evaluation<double> evaluate_full(const Gains& g) override { return inner_.evaluate_full(g); }
  long replayed() const { return replayed_; }

 private:
  GainEvaluator& inner_;
  const EvaluationRecord& record_;
  std::size_t next_ = 0;
  long replayed_ = 0;
};

// Seeded multistart: start 0 is the warm start, the others uniform in the box
// (search coordinates); each runs LN_BOBYQA with an equal share of the budget.
// The local runs go in lock step (tuner/eval/lockstep.h) and are merged in index
// order, so the result does not depend on the thread count.
//
// Racing (o.race_after, o.race_keep): every start first runs to race_after
// evaluations (NLopt's path does not depend on maxeval, so this is the prefix
// of its full run); the race_keep best of those stopped there then run again
// from their start with the full share, their first race_after evaluations
// answered from the record, so each continues exactly along its own path.
// After a race: the wall times of the kept starts' histories. The replayed
// prefix's are the first run's; the rest came after the first phase.
void race_wall_times(std::vector<TuneSummary>& runs, const std::vector<TuneSummary>& first,
                     const std::vector<std::size_t>& kept, double first_phase_s) {
  for (std::size_t k : kept)
    for (std::size_t i = 0; i < runs[k].history.size(); ++i) {
      HistoryPoint& h = runs[k].history[i];
      const std::vector<HistoryPoint>& before = first[k].history;
      if (i < before.size() && before[i].evaluations == h.evaluations)
        h.wall_s = before[i].wall_s;
      else
        h.wall_s += first_phase_s;
    }
}

// The starts of a multistart: the space's start, then uniform points in the
// box from Rng(seed), coordinate by coordinate.
std::vector<std::vector<double>> multistart_points(const SearchSpace& s, long starts, std::uint64_t seed) {
  Rng rng(seed);
  const std::vector<double> lo = s.lower(), hi = s.upper();
  std::vector<std::vector<double>> x0(static_cast<std::size_t>(starts));
  x0[0] = s.coordinates(s.start);
  for (long k = 1; k < starts; ++k)
    for (int j = 0; j < s.dim(); ++j) x0[static_cast<std::size_t>(k)].push_back(rng.uniform(lo[j], hi[j]));
  return x0;
}

// The starts' runs merged as if done one after another: the history of new
// bests, the local optima best first, the best point (its start in best_k).
TuneSummary merge_starts(const std::vector<TuneSummary>& runs, std::size_t& best_k,
                         std::chrono::steady_clock::time_point t0) {
  // Merge as if the runs were done one after another.
  TuneSummary best = runs[0];
  best.history.clear();
  long offset = 0;
  double best_merit = INFINITY;
  best_k = 0;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    for (const HistoryPoint& h : runs[k].history) {
      if (h.best_merit < best_merit) {
        best_merit = h.best_merit;
        best.history.push_back({offset + h.evaluations, h.best_merit, h.wall_s});
      }
    }
    if (better_point(runs[k].merit, runs[k].max_violation, runs[best_k].merit, runs[best_k].max_violation)) best_k = k;
    offset += runs[k].evaluations;
  }
  std::vector<std::size_t> order(runs.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t c) {
    return better_point(runs[a].merit, runs[a].max_violation, runs[c].merit, runs[c].max_violation);
  });
  best.local_optima.clear();
  for (std::size_t k : order) best.local_optima.push_back(runs[k].gains);
  const TuneSummary& b = runs[best_k];
  best.gains = b.gains;
  best.evaluation = b.evaluation;
  best.cost = b.cost;
  best.merit = b.merit;
  best.max_violation = b.max_violation;
  best.evaluations = offset;
  best.evaluations_to_best = best.history.empty() ? 0 : best.history.back().evaluations;
  best.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  best.wall_to_best_s = best.history.empty() ? 0 : best.history.back().wall_s;
  return best;
}

TuneSummary run_multistart(const TuningProblem& p, const SearchSpace& s, const TunerOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  // At most one start per evaluation: a share of 0 would be NLopt's "no limit".
  const long starts = std::min(o.budget, o.starts > 0 ? o.starts : std::clamp(o.budget / 60, 2L, 16L));
  const long share = o.budget / starts;
  std::vector<std::vector<double>> x0 = multistart_points(s, starts, o.seed);
  const AlgorithmInfo& local = *find_nlopt("LN_BOBYQA");
  const bool racing = o.race_after > 0 && o.race_keep > 0 && o.race_keep < starts && o.race_after < share;
  std::vector<EvaluationRecord> records(racing ? x0.size() : 0);
  std::vector<std::string> nlopt_result(x0.size());
  std::vector<long> replayed(x0.size(), 0);
  std::vector<TuneSummary> first;  // each start's run to the cut (the monitor has its evaluations)
  // Start k on `evaluator` with `budget` evaluations, recording (first phase)
  // or replaying (second) when racing.
  auto run_one = [&](std::size_t k, GainEvaluator& evaluator, long budget, bool replay) {
    std::optional<RecordingEvaluator> recording;
    std::optional<ReplayingEvaluator> replaying;
    GainEvaluator* e = &evaluator;
    if (racing && !replay) e = &recording.emplace(evaluator, records[k]);
    if (racing && replay) e = &replaying.emplace(evaluator, records[k]);
    Objective obj(p, s, o.context, o.monitor, e);
    if (replay) obj.replaying(first[k].evaluations);
    TunerOptions lo_opt = o;
    lo_opt.seed = o.seed + k;
    const nlohmann::json d = run_nlopt(obj, local, lo_opt, budget, x0[k]);
    nlopt_result[k] = d.value("nlopt_result", "");
    TuneSummary summary = obj.summary("multistart");
    if (replaying) replayed[k] = replaying->replayed();
    return summary;
  };
  // Runs run_one for each start in `which`, in lock step or one after another.
  std::vector<TuneSummary> runs(x0.size());
  auto run_all = [&](const std::vector<std::size_t>& which, long budget, bool replay) {
    if (o.parallel && which.size() > 1) {  // in lock step: the starts' evaluations share lanes, threads and ranks; the same bits
      run_lockstep(o.context, p, which.size(),
                   [&](std::size_t i, GainEvaluator& e) { runs[which[i]] = run_one(which[i], e, budget, replay); });
    } else {
      DirectEvaluator direct(p, o.context);
      for (std::size_t k : which) runs[k] = run_one(k, direct, budget, replay);
    }
  };
  std::vector<std::size_t> all(x0.size());
  for (std::size_t k = 0; k < all.size(); ++k) all[k] = k;
  run_all(all, racing ? o.race_after : share, false);
  std::vector<std::size_t> kept;
  if (racing) {
    // The starts stopped by the cut, best first; the first race_keep go on.
    std::vector<std::size_t> cut;
    for (std::size_t k : all)
      if (nlopt_result[k] == "MAXEVAL_REACHED") cut.push_back(k);
    std::stable_sort(cut.begin(), cut.end(), [&](std::size_t a, std::size_t c) {
      return better_point(runs[a].merit, runs[a].max_violation, runs[c].merit, runs[c].max_violation);
    });
    cut.resize(std::min(cut.size(), static_cast<std::size_t>(o.race_keep)));
    std::sort(cut.begin(), cut.end());
    first = runs;
    const double first_phase_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!(o.monitor && o.monitor->stopped())) {
      kept = cut;
      run_all(cut, share, true);
      race_wall_times(runs, first, cut, first_phase_s);
    }
  }
  std::size_t best_k = 0;
  TuneSummary best = merge_starts(runs, best_k, t0);
  best.details = {{"starts", starts}, {"local", "LN_BOBYQA"}, {"evaluations_per_start", share},
                  {"best_start", best_k}};
  if (racing) {
    long recorded = 0, hits = 0;
    for (std::size_t k : kept) {
      recorded += static_cast<long>(records[k].gains.size());
      hits += replayed[k];
    }
    best.details["race"] = {{"after", o.race_after}, {"kept", kept}, {"recorded", recorded}, {"replayed", hits}};
  }
  best.method = "multistart";
  best.interrupted = o.monitor && o.monitor->stopped();
  return best;
}

TuneSummary run_nlopt_method(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options) {
  const AlgorithmInfo* info = find_nlopt(options.method);
  Objective obj(problem, space, options.context, options.monitor);
  const nlohmann::json details = run_nlopt(obj, *info, options, options.budget, space.coordinates(space.start));
  TuneSummary s = obj.summary(options.method);
  s.details = details;
  return s;
}
}  // namespace

TuneSummary tune(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("tune: " + error);
  TuneSummary s = find_tuner_method(options.method)->run(problem, space, options);
  s.interrupted = s.interrupted || (options.monitor && options.monitor->stopped());
  if (s.space.free.empty()) s.space = space;
  const long min = minimum_budget(options.method, space.dim());
  if (options.budget < min)
    s.warnings.push_back("budget " + std::to_string(options.budget) + " is below the " + std::to_string(min) +
                         " evaluations " + options.method + " needs for " + std::to_string(space.dim()) +
                         " free gains: the result may be the start gains");
  for (const std::string& w : bound_warnings(s.space, s.gains)) s.warnings.push_back(w);
  return s;
}

namespace {
std::string printf_string(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string printf_string(const char* fmt, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  return buf;
}
}  // namespace

std::string TuneSummary::BriefReport() const {
  return printf_string("%s: cost %.6g, merit %.6g, %s, %ld evaluations in %.2f s%s", method.c_str(), cost, merit,
                       max_violation <= 0 ? "constraints met" : "constraints violated", evaluations, wall_time_s,
                       interrupted ? ", INTERRUPTED (best point so far)" : "");
}

std::string TuneSummary::FullReport() const {
  std::string r = BriefReport() + "\n";
  const TunerMethod* m = find_tuner_method(method);
  if (m)
    r += printf_string("  method: %s (%s; %s constraints; %s gradients)\n", m->description, to_string(m->kind),
                       m->handles_constraints ? "handles" : "penalises", m->needs_gradients ? "uses" : "no");
  r += "  gains:";
  for (int i = 0; i < Gains::kSize; ++i) r += printf_string(" %s %.6g", Gains::kNames[static_cast<std::size_t>(i)], gains[i]);
  r += "\n";
  r += printf_string("  best found after %ld of %ld evaluations (%.2f s); max constraint violation %.3g\n",
                     evaluations_to_best, evaluations, wall_to_best_s, max_violation);
  for (std::size_t i = 0; i < evaluation.scenario_cost.size(); ++i)
    r += printf_string("  scenario %zu: cost %.6g%s\n", i, evaluation.scenario_cost[i],
                       i < evaluation.status.size() && evaluation.status[i].diverged ? " (diverged)" : "");
  if (!details.is_null()) r += "  details: " + details.dump() + "\n";
  for (const std::string& w : warnings) r += "  warning: " + w + "\n";
  return r;
}

TuneSummary evaluate_fixed(const TuningProblem& problem, const Gains& gains, const std::string& label) {
  SearchSpace s = make_search_space(gains);
  Objective obj(problem, s);
  const std::vector<double> x = s.coordinates(gains);
  obj.record(x.data(), evaluate(problem, gains));
  TuneSummary out = obj.summary(label);
  out.gains = gains;  // exactly, not through log10 and back
  out.evaluation = evaluate(problem, gains);
  out.cost = out.evaluation.cost;
  out.merit = obj.merit_of(out.evaluation);
  return out;
}

using nlohmann::ordered_json;

ordered_json to_json(const TuneSummary& s, const TuningProblem& p) {
  ordered_json j;
  j["method"] = s.method;
  j["gains"] = to_json(s.gains);
  j["cost"] = s.cost;
  j["merit"] = s.merit;
  j["max_constraint_violation"] = s.max_violation;
  j["constraints"] = s.evaluation.constraints;
  j["evaluations"] = s.evaluations;
  j["evaluations_to_best"] = s.evaluations_to_best;
  j["wall_time_s"] = s.wall_time_s;
  j["wall_to_best_s"] = s.wall_to_best_s;
  j["interrupted"] = s.interrupted;
  ordered_json h = ordered_json::array();
  for (const HistoryPoint& pt : s.history) h.push_back({{"evaluations", pt.evaluations}, {"best_merit", pt.best_merit},
                                                        {"wall_s", pt.wall_s}});
  j["history"] = h;
  j["per_scenario"] = to_json(s.evaluation, p);
  j["details"] = ordered_json::parse(s.details.is_null() ? "{}" : s.details.dump());
  return j;
}

}  // namespace ddtune
