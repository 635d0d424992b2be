// Progress lines for long searches: evaluations so far, the best merit and
// whether it is feasible, at most once per interval. Thread-safe (the starts of
// a multistart and the methods of a comparison share one). Printing only: it
// never changes what a search does, so results stay the same bits.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>

namespace ddtune {

class Progress {
 public:
  /// `budget` 0 means unknown (no "/ budget" is printed).
  Progress(std::string label, long budget, std::FILE* out = stderr, double interval_s = 1.0);

  /// Records `evaluations` more evaluations and a merit seen (feasible or not).
  void add(long evaluations, double merit, bool feasible);
  /// Prints a line now whatever the interval (the caller's final word).
  void flush();
  long evaluations() const { return evaluations_.load(); }

 private:
  void print_locked(double elapsed);
  std::string label_;
  long budget_;
  std::FILE* out_;
  double interval_;
  std::chrono::steady_clock::time_point t0_;
  std::atomic<long> evaluations_{0};
  std::mutex mu_;
  double best_ = INFINITY;
  bool best_feasible_ = false;
  double last_print_ = 0;
};

}  // namespace ddtune
