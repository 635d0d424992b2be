#include "experiments/io/interrupt.h"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include "tuner/eval/journal.h"

extern char** environ;

namespace ddtune {

namespace {

std::atomic<bool> g_interrupted{false};
std::atomic<int> g_cooperative{0};  // live InterruptScopes

// What a forced exit removes or kills; one mutex for both lists.
struct ExitRegistry {
  std::mutex mu;
  std::vector<std::string> paths;
  std::vector<pid_t> children;
  std::vector<Journal*> journals;  // flushed first
};
ExitRegistry& exit_registry() {
  static ExitRegistry* r = new ExitRegistry;  // never destroyed: the signal thread may use it during exit
  return *r;
}

void say(const char* text) {
  for (std::size_t done = 0, n = std::char_traits<char>::length(text); done < n;) {
    const ssize_t w = ::write(STDERR_FILENO, text + done, n - done);
    if (w <= 0 && errno != EINTR) return;
    if (w > 0) done += static_cast<std::size_t>(w);
  }
}

[[noreturn]] void forced_exit(int status, const char* why) {
  say(why);
  std::lock_guard<std::mutex> publishing(publish_mutex());  // a publish in progress completes first
  ExitRegistry& r = exit_registry();
  std::lock_guard<std::mutex> g(r.mu);
  for (Journal* j : r.journals) {
    try {
      j->flush();
    } catch (...) {
    }
  }
  for (pid_t pid : r.children) {
    ::kill(-pid, SIGKILL);  // the child's whole process group (run_shell)
    ::kill(pid, SIGKILL);
    int st = 0;
    while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
  }
  for (const std::string& p : r.paths)
    for (int attempt = 0; attempt < 3; ++attempt) {  // a file created while removing: once more
      std::error_code ec;
      std::filesystem::remove_all(p, ec);
      if (!std::filesystem::exists(std::filesystem::symlink_status(p, ec))) break;
    }
  ::_exit(status);
}

sigset_t handled_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  return set;
}

void signal_thread() {
  const sigset_t set = handled_signals();
  for (;;) {
    int sig = 0;
    if (::sigwait(&set, &sig) != 0) continue;
    if (sig == SIGINT && g_cooperative.load() > 0 && !g_interrupted.exchange(true)) {
      say("\ninterrupt: stopping at the next safe point (Ctrl-C again to abort)\n");
      continue;
    }
    g_interrupted = true;
    if (sig == SIGINT) forced_exit(kExitInterrupted, "\ninterrupted: stopped; nothing new is published\n");
    if (sig == SIGTERM) forced_exit(kExitTerminated, "\nterminated (SIGTERM): stopped; nothing new is published\n");
    forced_exit(kExitHangup, "\nhangup (SIGHUP): stopped; nothing new is published\n");
  }
}

}  // namespace

bool interrupt_requested() { return g_interrupted.load(); }

void install_signal_handling() {
  const sigset_t set = handled_signals();
  ::pthread_sigmask(SIG_BLOCK, &set, nullptr);
  (void)exit_registry();
  std::thread(signal_thread).detach();
}

std::mutex& publish_mutex() {
  static std::mutex* m = new std::mutex;  // never destroyed (see registry())
  return *m;
}

FlushAtExit::FlushAtExit(Journal* journal) : journal_(journal) {
  ExitRegistry& r = exit_registry();
  std::lock_guard<std::mutex> g(r.mu);
  r.journals.push_back(journal_);
}

FlushAtExit::~FlushAtExit() {
  ExitRegistry& r = exit_registry();
  std::lock_guard<std::mutex> g(r.mu);
  const auto it = std::find(r.journals.begin(), r.journals.end(), journal_);
  if (it != r.journals.end()) r.journals.erase(it);
}

ExitCleanup::ExitCleanup(std::string path) { reset(std::move(path)); }
ExitCleanup::~ExitCleanup() { release(); }

void ExitCleanup::reset(std::string path) {
  release();
  ExitRegistry& r = exit_registry();
  std::lock_guard<std::mutex> g(r.mu);
  path_ = std::move(path);
  r.paths.push_back(path_);
}

void ExitCleanup::release() {
  if (path_.empty()) return;
  ExitRegistry& r = exit_registry();
  std::lock_guard<std::mutex> g(r.mu);
  const auto it = std::find(r.paths.begin(), r.paths.end(), path_);
  if (it != r.paths.end()) r.paths.erase(it);
  path_.clear();
}

int run_shell(const std::string& command) {
  posix_spawnattr_t attr;
  if (::posix_spawnattr_init(&attr) != 0) return -1;
  sigset_t none, defaults = handled_signals();
  sigemptyset(&none);
  sigaddset(&defaults, SIGPIPE);
  ::posix_spawnattr_setsigmask(&attr, &none);
  ::posix_spawnattr_setsigdefault(&attr, &defaults);
  ::posix_spawnattr_setpgroup(&attr, 0);  // a group of its own: a forced exit kills gnuplot too, not only the shell
  ::posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETPGROUP);
  std::string sh = "sh", c = "-c", cmd = command;
  char* argv[] = {sh.data(), c.data(), cmd.data(), nullptr};
  pid_t pid = -1;
  ExitRegistry& r = exit_registry();
  {
    std::lock_guard<std::mutex> g(r.mu);  // spawned and registered together: a forced exit kills it
    const int rc = ::posix_spawn(&pid, "/bin/sh", nullptr, &attr, argv, environ);
    ::posix_spawnattr_destroy(&attr);
    if (rc != 0) return -1;
    r.children.push_back(pid);
  }
  int status = 0;
  pid_t w;
  while ((w = ::waitpid(pid, &status, 0)) < 0 && errno == EINTR) {
  }
  std::lock_guard<std::mutex> g(r.mu);
  r.children.erase(std::find(r.children.begin(), r.children.end(), pid));
  return w == pid ? status : -1;
}

CallbackReturn CommandMonitor::StopOnInterrupt::operator()(const IterationSummary&) {
  return interrupt_requested() ? CallbackReturn::kStop : CallbackReturn::kContinue;
}

InterruptScope::InterruptScope() {
  g_interrupted = false;
  ++g_cooperative;
}

InterruptScope::~InterruptScope() { --g_cooperative; }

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

int CommandMonitor::finish(bool outputs_interrupted, long evaluations) {
  end_search();
  const IterationSummary s = monitor_.summary();
  if (!interrupted()) return 0;
  if (!outputs_interrupted) {
    std::fprintf(stderr, "%s: Ctrl-C came after the search had ended: the outputs are complete (not interrupted)\n",
                 label_.c_str());
    return 0;
  }
  std::fprintf(stderr, "%s: interrupted after %ld evaluations: the outputs hold the best point found so far "
                       "(marked \"interrupted\": true)%s\n",
               label_.c_str(), evaluations >= 0 ? evaluations : s.evaluations,
               journaled_ ? "; --resume continues from the journal" : "");
  return kExitInterrupted;
}

}  // namespace ddtune
