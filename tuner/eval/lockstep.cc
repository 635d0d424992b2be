#include "tuner/eval/lockstep.h"

#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include "tuner/eval/batch.h"
#include "tuner/eval/journal.h"

namespace ddtune {

Evaluation<double> DirectEvaluator::evaluate(const Gains& g) { return journaled_evaluate(ctx_, p_, g); }
Evaluation<double> DirectEvaluator::evaluate_full(const Gains& g) { return ddtune::evaluate(p_, g, ctx_.chunks); }

namespace {

// One search's mailbox.
struct Slot {
  bool pending = false;  // a request waits for the coordinator
  bool full = false;     // every metric wanted (not a journal record)
  Gains gains;
  Evaluation<double> result;
};

struct Rounds {
  std::mutex mu;
  std::condition_variable coordinator;  // a search posted or finished
  std::condition_variable searches;     // a round was answered, or the run failed
  std::vector<Slot> slots;
  std::size_t live = 0;     // searches not returned yet
  std::size_t waiting = 0;  // searches with a pending request
  bool go = false;          // every thread exists: start searching
  LockstepStats stats;      // rounds answered, gain sets posted
  bool failed = false;      // an evaluation threw: no more rounds
};

class PostingEvaluator final : public GainEvaluator {
 public:
  PostingEvaluator(Rounds& r, std::size_t k) : r_(r), k_(k) {}
  Evaluation<double> evaluate(const Gains& g) override { return post(g, false); }
  Evaluation<double> evaluate_full(const Gains& g) override { return post(g, true); }

 private:
  Evaluation<double> post(const Gains& g, bool full) {
    std::unique_lock<std::mutex> lock(r_.mu);
    if (r_.failed) throw std::runtime_error("lock-step evaluation failed");
    Slot& s = r_.slots[k_];
    s.gains = g;
    s.full = full;
    s.pending = true;
    ++r_.waiting;
    r_.coordinator.notify_one();
    r_.searches.wait(lock, [&] { return !s.pending || r_.failed; });
    if (s.pending) throw std::runtime_error("lock-step evaluation failed");
    return std::move(s.result);
  }
  Rounds& r_;
  std::size_t k_;
};

// Answers every pending request of one round, in search order: journal hits
// from the journal, the rest in one evaluate_many.
void answer(const EvalContext& ctx, const TuningProblem& p, std::uint64_t fingerprint, std::vector<Slot>& slots,
            const std::vector<std::size_t>& pending) {
  const bool journal = ctx.journal != nullptr;
  std::vector<Gains> todo;
  std::vector<std::size_t> where;
  for (std::size_t k : pending) {
    Slot& s = slots[k];
    if (journal && !s.full) {
      if (auto hit = journal_lookup_evaluation(ctx, p, fingerprint, s.gains)) {
        s.result = std::move(*hit);
        continue;
      }
    }
    todo.push_back(s.gains);
    where.push_back(k);
  }
  std::vector<Evaluation<double>> fresh = evaluate_many(ctx, p, todo);
  for (std::size_t i = 0; i < where.size(); ++i) {
    Slot& s = slots[where[i]];
    if (journal && !s.full) journal_insert_evaluation(ctx.journal, fingerprint, s.gains, fresh[i]);
    s.result = std::move(fresh[i]);
  }
}

void run_one_after_another(const EvalContext& ctx, const TuningProblem& p, std::size_t first, std::size_t n,
                           const std::function<void(std::size_t, GainEvaluator&)>& search) {
  DirectEvaluator direct(p, ctx);
  std::exception_ptr error;
  for (std::size_t k = first; k < n; ++k) {
    try {
      search(k, direct);
    } catch (...) {
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace

namespace {

// The coordinator: releases the searches, then answers each round's pending
// evaluations together until every search has finished or an evaluation
// failed. Returns the evaluation's error, if any.
std::exception_ptr coordinate(const EvalContext& ctx, const TuningProblem& p, std::size_t n, Rounds& r) {
  const std::uint64_t fingerprint = ctx.journal ? problem_fingerprint(p) : 0;
  std::exception_ptr eval_error;
  std::vector<std::size_t> pending;
  {
    std::unique_lock<std::mutex> lock(r.mu);
    r.live = n;
    r.go = true;
    r.searches.notify_all();
    for (;;) {
      r.coordinator.wait(lock, [&] { return r.live == 0 || r.waiting == r.live; });
      if (r.live == 0) break;
      pending.clear();
      for (std::size_t k = 0; k < n; ++k)
        if (r.slots[k].pending) pending.push_back(k);
      lock.unlock();
      try {
        answer(ctx, p, fingerprint, r.slots, pending);  // the slots of waiting searches are the coordinator's now
      } catch (...) {
        eval_error = std::current_exception();
      }
      lock.lock();
      ++r.stats.rounds;
      r.stats.evaluations += static_cast<long>(pending.size());
      if (eval_error) {
        r.failed = true;
        r.searches.notify_all();
        r.coordinator.wait(lock, [&] { return r.live == 0; });
        break;
      }
      for (std::size_t k : pending) r.slots[k].pending = false;
      r.waiting = 0;
      r.searches.notify_all();
    }
  }
  return eval_error;
}

}  // namespace

void run_lockstep(const EvalContext& ctx, const TuningProblem& p, std::size_t n,
                  const std::function<void(std::size_t, GainEvaluator&)>& search) {
  if (ctx.lockstep_stats) *ctx.lockstep_stats = LockstepStats{};
  if (n == 0) return;
  if (n == 1) return run_one_after_another(ctx, p, 0, 1, search);

  Rounds r;
  r.slots.resize(n);
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::thread> threads;
  threads.reserve(n);
  try {
    for (std::size_t k = 0; k < n; ++k) {
      threads.emplace_back([&r, &errors, &search, k] {
        {
          std::unique_lock<std::mutex> lock(r.mu);
          r.searches.wait(lock, [&] { return r.go; });
          if (r.failed) return;  // threads could not all be created: nothing runs here
        }
        PostingEvaluator e(r, k);
        try {
          search(k, e);
        } catch (...) {
          errors[k] = std::current_exception();
        }
        std::lock_guard<std::mutex> lock(r.mu);
        --r.live;
        r.coordinator.notify_one();
      });
    }
  } catch (...) {  // std::system_error (no more threads) or bad_alloc: none may stay joinable
    {
      std::lock_guard<std::mutex> lock(r.mu);
      r.go = true;
      r.failed = true;
    }
    r.searches.notify_all();
    for (std::thread& t : threads) t.join();
    return run_one_after_another(ctx, p, 0, n, search);
  }

  const std::exception_ptr eval_error = coordinate(ctx, p, n, r);
  for (std::thread& t : threads) t.join();
  if (ctx.lockstep_stats) *ctx.lockstep_stats = r.stats;
  if (eval_error) std::rethrow_exception(eval_error);
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace ddtune
