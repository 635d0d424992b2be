// Shared helpers for tests that run the ddtune program: a temporary folder,
// file reading, and running the binary with its output captured.
#pragma once

#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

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
