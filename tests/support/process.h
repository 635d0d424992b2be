// Shared helpers for tests that run the ddtune program: a temporary folder,
// file reading, and running the binary with its output captured.
#pragma once

#include <doctest/doctest.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace ddtune::test {

namespace fs = std::filesystem;

/// A folder under /tmp unique to this test and process, removed afterwards.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& test_name)
      : path(fs::path("/tmp") / ("ddtune_" + test_name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
};

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string quoted(const fs::path& p) {
  // Appended rather than "'" + s + "'", which GCC 12 -O3 flags with a false -Wrestrict.
  std::string q = "'";
  q += p.string();
  q += '\'';
  return q;
}

struct RunResult {
  int status = -1;  ///< exit status, -1 if the program did not exit normally
  std::string err;  ///< everything it wrote to stderr
  std::string out;  ///< everything it wrote to stdout
};

/// Runs `ENV ddtune ARGS` with stdout and stderr captured in files of `tmp`.
inline RunResult run_ddtune(const TempDir& tmp, const std::string& env, const std::string& args) {
  const fs::path out = tmp.path / "stdout.txt", err = tmp.path / "stderr.txt";
  const std::string cmd = env + " '" + DDTUNE_EXE + "' " + args + " >" + quoted(out) + " 2>" + quoted(err);
  const int rc = std::system(cmd.c_str());
  RunResult r;
  r.status = (rc != -1 && WIFEXITED(rc)) ? WEXITSTATUS(rc) : -1;
  r.err = slurp(err);
  r.out = slurp(out);
  fs::remove(out);
  fs::remove(err);
  return r;
}
inline RunResult run_ddtune(const TempDir& tmp, const std::string& args) { return run_ddtune(tmp, "", args); }

/// Starts `ddtune args...` in a child process with stdout to /dev/null and
/// stderr to `err`; returns its pid (for the kill and interrupt tests).
inline pid_t spawn_ddtune(const std::vector<std::string>& args, const std::string& err = "/dev/null") {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    std::vector<char*> argv;
    std::string exe = DDTUNE_EXE;
    argv.push_back(exe.data());
    std::vector<std::string> copy = args;
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (!std::freopen("/dev/null", "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) ::_exit(127);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

/// After killing a ddtune run: a run killed while it was starting gnuplot
/// (tune, compare and simulate draw figures) can leave a child that holds the
/// output folder's lock until it execs (the lock's descriptor is close-on-exec).
/// Waits until the lock of `dir` is free, at most 2 s.
inline void wait_until_unlocked(const fs::path& dir) {
  for (int i = 0; i < 200; ++i) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return;  // no folder yet
    const bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
    ::close(fd);
    if (free) return;
    ::usleep(10000);
  }
}

/// Number of files below `dir` (0 if it does not exist).
inline int files_in(const fs::path& dir) {
  if (!fs::exists(dir)) return 0;
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (!e.is_directory()) ++n;
  return n;
}

inline int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

/// The contract for bad input: exit 2, one line on stderr beginning with
/// "error: " and `expected_prefix` (the field or option named), and nothing
/// written below `out`.
inline void check_bad_input(const RunResult& r, const std::string& expected_prefix, const fs::path& out) {
  INFO("stderr was: " << r.err);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(!r.err.empty());
  CHECK(r.err.back() == '\n');
  CHECK(r.err.rfind("error: ", 0) == 0);
  CHECK(r.err.rfind(expected_prefix, 0) == 0);
  CHECK(files_in(out) == 0);
}

}  // namespace ddtune::test
