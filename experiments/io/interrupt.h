// Signals, progress lines and Ctrl-C (docs/INTERFACE.md, "Signals").
//
// main() calls install_signal_handling() before anything else: SIGINT, SIGTERM
// and SIGHUP are then blocked in every thread and taken by one thread of their
// own (sigwait), so nothing runs in a signal handler.
// - While a CommandMonitor lives (tune, compare, staircase), the first SIGINT
//   asks the running search to stop (tuner/eval/progress.h); the command writes what
//   it has (the best point so far, marked "interrupted": true), says so on
//   stderr and exits with kExitInterrupted (130).
// - Any other SIGINT (a second one, or one to a command that cannot publish a
//   partial result: sensitivity, reproduce, pareto, simulate, ...), and every
//   SIGTERM (143) or SIGHUP (129), is a forced exit at once: a publish in
//   progress is let finish (OutputSet holds publish_mutex() for it), the
//   journal is flushed, child processes (gnuplot) are killed, the staging
//   folders and temporaries registered with ExitCleanup are removed, and the
//   process ends with _exit. Nothing half-written and no temporary is left;
//   the folder's previous set stays.
//
//   CommandMonitor m("tune", budget, quiet);
//   options.monitor = m.monitor();
//   ... run, write the outputs ...
//   return m.finish();   // 0, or 130 after a SIGINT
#pragma once

#include <mutex>
#include <stdexcept>
#include <string>

#include "tuner/eval/progress.h"

namespace ddtune {

/// The shell's convention for a program ended by SIGINT (128 + 2).
constexpr int kExitInterrupted = 130;

/// True once SIGINT arrived while a CommandMonitor or an InterruptScope was alive.
bool interrupt_requested();

/// The exit statuses of a forced exit by SIGTERM and SIGHUP (128 + the signal).
constexpr int kExitTerminated = 143;
constexpr int kExitHangup = 129;

/// Blocks SIGINT, SIGTERM and SIGHUP in the calling thread (and so in every
/// thread it starts later) and starts the thread that handles them. Call once,
/// first in main(), before any other thread exists.
void install_signal_handling();

/// Registers `path` (a file or folder) to be removed by a forced exit, for its
/// lifetime; release() unregisters it early (say, once it has been renamed).
class ExitCleanup {
 public:
  ExitCleanup() = default;
  explicit ExitCleanup(std::string path);
  ~ExitCleanup();
  ExitCleanup(const ExitCleanup&) = delete;
  ExitCleanup& operator=(const ExitCleanup&) = delete;
  void reset(std::string path);
  void release();

 private:
  std::string path_;
};

class Journal;
/// Registers `journal` to be flushed by a forced exit, for its lifetime (a
/// command's journal, experiments/io/journal_run.h: what it buffered is kept).
class FlushAtExit {
 public:
  explicit FlushAtExit(Journal* journal);
  ~FlushAtExit();
  FlushAtExit(const FlushAtExit&) = delete;
  FlushAtExit& operator=(const FlushAtExit&) = delete;

 private:
  Journal* journal_;
};

/// Held while an output set is being published; a forced exit waits for it.
std::mutex& publish_mutex();

/// Runs `command` with /bin/sh -c, as std::system does (returns the wait
/// status, -1 if it could not start), with the child's signals at their
/// defaults; a forced exit kills the child.
int run_shell(const std::string& command);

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
  /// end_search(); after a SIGINT a line saying the outputs hold the best
  /// point so far. Returns the exit status: 130 when the outputs written are
  /// marked interrupted (`outputs_interrupted`), else 0 (a SIGINT after the
  /// search had ended changed nothing: stderr says so). `evaluations`: the
  /// count to report, -1 for the monitor's.
  int finish(bool outputs_interrupted, long evaluations = -1);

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
