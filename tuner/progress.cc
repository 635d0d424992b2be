#include "tuner/progress.h"

#include <cmath>

namespace ddtune {

Progress::Progress(std::string label, long budget, std::FILE* out, double interval_s)
    : label_(std::move(label)), budget_(budget), out_(out), interval_(interval_s),
      t0_(std::chrono::steady_clock::now()) {}

void Progress::add(long evaluations, double merit, bool feasible) {
  evaluations_ += evaluations;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  std::lock_guard<std::mutex> lock(mu_);
  if ((feasible && !best_feasible_) || (feasible == best_feasible_ && merit < best_)) {
    best_ = merit;
    best_feasible_ = feasible;
  }
  if (elapsed - last_print_ >= interval_) print_locked(elapsed);
}

void Progress::flush() {
  std::lock_guard<std::mutex> lock(mu_);
  print_locked(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count());
}

void Progress::print_locked(double elapsed) {
  last_print_ = elapsed;
  if (!out_) return;
  if (budget_ > 0)
    std::fprintf(out_, "%s: %ld/%ld evaluations, best %.6g (%s), %.0f s\n", label_.c_str(), evaluations_.load(),
                 budget_, best_, best_feasible_ ? "meets the constraints" : "constraints violated", elapsed);
  else
    std::fprintf(out_, "%s: %ld evaluations, best %.6g (%s), %.0f s\n", label_.c_str(), evaluations_.load(), best_,
                 best_feasible_ ? "meets the constraints" : "constraints violated", elapsed);
  std::fflush(out_);
}

}  // namespace ddtune
