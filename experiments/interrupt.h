// Progress lines and Ctrl-C for the long commands (tune, compare, staircase,
// sensitivity, reproduce). While a CommandMonitor lives, SIGINT does not kill
// the program: it asks the running search to stop (tuner/progress.h), the
// command writes what it has (the best point so far, marked "interrupted":
// true), says so on stderr and exits with kExitInterrupted. A second SIGINT
// kills at once (the default action is restored by the first).
//
//   CommandMonitor m("tune", budget, quiet);
//   options.monitor = m.monitor();
//   ... run, write the outputs ...
//   return m.finish();   // 0, or 130 after a SIGINT
#pragma once

#include <stdexcept>
#include <string>

#include "tuner/progress.h"

namespace ddtune {

/// The shell's convention for a program ended by SIGINT (128 + 2).
constexpr int kExitInterrupted = 130;

/// True once SIGINT arrived while a CommandMonitor or an InterruptScope was alive.
bool interrupt_requested();

/// Thrown at a stage boundary of a command that cannot publish a partial
/// result (sensitivity, reproduce): main() prints what() and exits with 130;
/// the output set is not committed, so nothing is published.
class Interrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// SIGINT sets interrupt_requested() instead of killing, while alive.
class InterruptScope {
 public:
  InterruptScope();
  ~InterruptScope();
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;
};

/// Stage lines "label: text (12 s)" on stderr unless quiet, for commands made
/// of a few long stages; each call is a stage boundary: after a SIGINT it
/// throws Interrupted.
class StageLog {
 public:
  StageLog(std::string label, bool quiet);
  void operator()(const std::string& text) const;

 private:
  std::string label_;
  bool quiet_;
  double t0_;
  InterruptScope scope_;
};

class CommandMonitor {
 public:
  /// `budget` 0: unknown. `quiet`: no progress lines (the interrupt still works).
  /// `journaled`: the command keeps a journal, so --resume can continue it.
  CommandMonitor(std::string label, long budget, bool quiet, bool journaled = true);
  CommandMonitor(const CommandMonitor&) = delete;
  CommandMonitor& operator=(const CommandMonitor&) = delete;

  SearchMonitor* monitor() { return &monitor_; }
  bool interrupted() const { return interrupt_requested(); }
  /// The last progress line now, if anything is new since the last one (call
  /// when the search is done, before the command's summary).
  void end_search();
  /// end_search(); after a SIGINT a line saying the
  /// outputs hold the best point so far. Returns the exit status: 0 or 130.
  int finish();

 private:
  struct StopOnInterrupt final : IterationCallback {
    CallbackReturn operator()(const IterationSummary&) override;
  };
  InterruptScope scope_;
  std::string label_;
  SearchMonitor monitor_;
  Progress progress_;
  StopOnInterrupt stop_;
  bool journaled_;
};

}  // namespace ddtune
