// Watching a search: an iteration callback (the Ceres shape) sees the
// evaluations so far, the best merit so far and the elapsed time after every
// recorded evaluation, and may ask the search to stop. A SearchMonitor is
// shared by every run of one command (the starts of a multistart, the phases
// of auto, the methods of a comparison, the steps of a staircase): it adds
// their evaluations up, calls its callbacks under a lock and latches a stop.
//
//   SearchMonitor monitor;
//   Progress lines("tune", budget);        // a line on stderr at most once a second
//   monitor.add(&lines);
//   options.monitor = &monitor;            // TunerOptions
//   TuneSummary s = tune(problem, space, options);   // s.interrupted if a callback said stop
//
// Watching never changes what a search does: a run that is not stopped gives
// the same bits with or without a monitor. A stopped search returns the best
// point it had evaluated.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

namespace ddtune {

/// What a callback sees, summed over every search sharing the monitor.
struct IterationSummary {
  long evaluations = 0;        ///< evaluations recorded so far
  double best_merit = INFINITY;  ///< best merit so far (feasible points first)
  bool best_feasible = false;  ///< the best point meets the constraints
  double elapsed_s = 0;        ///< since the monitor was made
};

enum class CallbackReturn { kContinue, kStop };

class IterationCallback {
 public:
  virtual ~IterationCallback() = default;
  /// Called after every recorded evaluation, under the monitor's lock (never
  /// two at once). kStop ends every search sharing the monitor soon.
  virtual CallbackReturn operator()(const IterationSummary& s) = 0;
};

class SearchMonitor {
 public:
  SearchMonitor();
  /// Not owned; called in the order added.
  void add(IterationCallback* callback);
  /// Records `evaluations` more evaluations and a merit seen (thread-safe).
  void record(long evaluations, double merit, bool feasible);
  bool stopped() const { return stopped_.load(); }
  /// Runs the callbacks on the summary as it is, with no new evaluation: for a
  /// caller that records nothing here but must learn of a stop (say, Ctrl-C).
  /// Returns stopped().
  bool poll();
  IterationSummary summary() const;

 private:
  std::chrono::steady_clock::time_point t0_;
  std::vector<IterationCallback*> callbacks_;
  mutable std::mutex mu_;
  IterationSummary s_;
  std::atomic<bool> stopped_{false};
};

/// Progress lines: "label: 120/300 evaluations, best 0.41 (meets the
/// constraints), 3 s", at most once per interval, and only when there are new
/// evaluations since the last line.
class Progress final : public IterationCallback {
 public:
  /// `budget` 0 means unknown (no "/ budget" is printed); `out` null prints nothing.
  Progress(std::string label, long budget, std::FILE* out = stderr, double interval_s = 1.0);
  CallbackReturn operator()(const IterationSummary& s) override;
  /// A last line now whatever the interval, if anything is new (the caller's final word).
  void flush(const IterationSummary& s);
  long lines() const { return lines_; }

 private:
  void print(const IterationSummary& s);
  std::string label_;
  long budget_;
  std::FILE* out_;
  double interval_;
  double last_print_ = 0;
  long last_evaluations_ = 0;
  long lines_ = 0;
};

}  // namespace ddtune
