#include "experiments/interrupt.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>

namespace ddtune {

namespace {

volatile std::sig_atomic_t g_interrupted = 0;

extern "C" void on_sigint(int) {
  g_interrupted = 1;
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C kills at once
  static const char msg[] = "\ninterrupt: stopping at the next safe point (Ctrl-C again to abort)\n";
  (void)!::write(STDERR_FILENO, msg, sizeof msg - 1);
}

}  // namespace

bool interrupt_requested() { return g_interrupted != 0; }

CallbackReturn CommandMonitor::StopOnInterrupt::operator()(const IterationSummary&) {
  return interrupt_requested() ? CallbackReturn::kStop : CallbackReturn::kContinue;
}

InterruptScope::InterruptScope() {
  g_interrupted = 0;
  std::signal(SIGINT, on_sigint);
}

InterruptScope::~InterruptScope() { std::signal(SIGINT, SIG_DFL); }

namespace {
double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

StageLog::StageLog(std::string label, bool quiet) : label_(std::move(label)), quiet_(quiet), t0_(now_s()) {}

void StageLog::operator()(const std::string& text) const {
  if (!quiet_) std::fprintf(stderr, "%s: %s (%.0f s)\n", label_.c_str(), text.c_str(), now_s() - t0_);
  if (interrupt_requested())
    throw Interrupted(label_ + ": interrupted after \"" + text + "\": nothing written (a partial analysis is not "
                      "published)");
}

CommandMonitor::CommandMonitor(std::string label, long budget, bool quiet, bool journaled)
    : label_(std::move(label)), progress_(label_, budget, quiet ? nullptr : stderr), journaled_(journaled) {
  monitor_.add(&progress_);
  monitor_.add(&stop_);
}

void CommandMonitor::end_search() { progress_.flush(monitor_.summary()); }

int CommandMonitor::finish() {
  end_search();
  const IterationSummary s = monitor_.summary();
  if (!interrupted()) return 0;
  std::fprintf(stderr, "%s: interrupted after %ld evaluations: the outputs hold the best point found so far "
                       "(marked \"interrupted\": true)%s\n",
               label_.c_str(), s.evaluations, journaled_ ? "; --resume continues from the journal" : "");
  return kExitInterrupted;
}

}  // namespace ddtune
