#include "tuner/eval/progress.h"

namespace ddtune {

SearchMonitor::SearchMonitor() : t0_(std::chrono::steady_clock::now()) {}

void SearchMonitor::add(IterationCallback* callback) {
  std::lock_guard<std::mutex> lock(mu_);
  callbacks_.push_back(callback);
}

void SearchMonitor::record(long evaluations, double merit, bool feasible) {
  std::lock_guard<std::mutex> lock(mu_);
  s_.evaluations += evaluations;
  if ((feasible && !s_.best_feasible) || (feasible == s_.best_feasible && merit < s_.best_merit)) {
    s_.best_merit = merit;
    s_.best_feasible = feasible;
  }
  s_.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  for (IterationCallback* c : callbacks_)
    if ((*c)(s_) == CallbackReturn::kStop) stopped_.store(true);
}

bool SearchMonitor::poll() {
  std::lock_guard<std::mutex> lock(mu_);
  s_.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  for (IterationCallback* c : callbacks_)
    if ((*c)(s_) == CallbackReturn::kStop) stopped_.store(true);
  return stopped_.load();
}

IterationSummary SearchMonitor::summary() const {
  std::lock_guard<std::mutex> lock(mu_);
  IterationSummary s = s_;
  s.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  return s;
}

Progress::Progress(std::string label, long budget, std::FILE* out, double interval_s)
    : label_(std::move(label)), budget_(budget), out_(out), interval_(interval_s) {}

CallbackReturn Progress::operator()(const IterationSummary& s) {
  if (s.elapsed_s - last_print_ >= interval_ && s.evaluations > last_evaluations_) print(s);
  return CallbackReturn::kContinue;
}

void Progress::flush(const IterationSummary& s) {
  if (s.evaluations > last_evaluations_) print(s);
}

void Progress::print(const IterationSummary& s) {
  last_print_ = s.elapsed_s;
  last_evaluations_ = s.evaluations;
  if (!out_) return;
  ++lines_;
  const char* feasible = s.best_feasible ? "meets the constraints" : "constraints violated";
  if (budget_ > 0)
    std::fprintf(out_, "%s: %ld/%ld evaluations, best %.6g (%s), %.0f s\n", label_.c_str(), s.evaluations, budget_,
                 s.best_merit, feasible, s.elapsed_s);
  else
    std::fprintf(out_, "%s: %ld evaluations, best %.6g (%s), %.0f s\n", label_.c_str(), s.evaluations, s.best_merit,
                 feasible, s.elapsed_s);
  std::fflush(out_);
}

}  // namespace ddtune
