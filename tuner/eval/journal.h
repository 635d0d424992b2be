// A resumable memo journal of evaluations (issue 8). Every evaluation of a
// tuning problem is a pure function of (problem, gains), and every search here
// is deterministic for a seed, so a killed run is resumed by replaying it with
// the answers it already had: the journal maps (problem fingerprint, exact
// gain bits) to what the searches use (cost, per-scenario costs, constraints,
// divergence). Replay reaches the same points with the same numbers and then
// continues computing, so the outputs are those of an uninterrupted run.
//
// File format (text, one record a line):
//   ddtune-journal 2 <header hash, 16 hex> <header text>\n
//   r <problem, 16 hex> <6 gains as IEEE bit patterns, 16 hex each> <n> <n values, 16 hex each> <checksum>\n
// The checksum is FNV-1a 64 (offset basis 0xcbf29ce484222325) of the line
// before " <checksum>"; format 1 had a wrong basis. A line that does
// not parse or whose checksum does not match (a torn last line of a killed run,
// a damaged line) is ignored; on resume the file is cut after the last good
// line before appending. Records are buffered and written + fsync'd at most
// every 0.5 s or every 64 records, and at close.
//
// Scope: the journal in use is the evaluation context's (EvalContext::journal,
// tuner/eval/context.h; a command puts its own there); the tuner's seams
// (Objective's plain evaluations, the staircase's scores) call
// journaled_evaluate(ctx, ...). Callers that need metrics (summaries,
// reports) call evaluate() directly: a memo hit has no metrics.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "cost/problem.h"
#include "tuner/eval/context.h"
#include "tuner/eval/search_space.h"

namespace ddtune {

struct JournalRecord {
  std::uint64_t problem = 0;
  std::array<std::uint64_t, 6> gains{};  ///< bit patterns
  std::vector<double> values;
};

/// One line (with its checksum and the newline), and back (nullopt for a torn or bad line).
std::string format_journal_record(const JournalRecord& r);
std::optional<JournalRecord> parse_journal_record(const std::string& line);

/// Thrown when a journal cannot be resumed (another config or version, none, unreadable).
struct JournalError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Journal {
 public:
  static constexpr const char* kFileName = ".ddtune-journal";

  /// Opens `file`. Without `resume` it is created afresh (an old one is
  /// replaced); with it, it must exist with the same `header`, its good records
  /// are preloaded and new ones appended. `header` names the version, config,
  /// command and options; its hash is what is compared.
  Journal(std::filesystem::path file, const std::string& header, bool resume);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  /// Thread-safe. A record holding a value that is not finite is refused:
  /// dropped, counted in refused(), and reported as a miss (so it is computed
  /// again; nothing non-finite is replayed).
  bool lookup(std::uint64_t problem, const Gains& g, std::vector<double>& values);
  void insert(std::uint64_t problem, const Gains& g, const std::vector<double>& values);
  /// Writes and fsyncs the buffered records.
  void flush();

  /// Drops the record of (problem, g), counted in refused() (a record whose
  /// values a caller found impossible).
  void refuse(std::uint64_t problem, const Gains& g);
  /// Once per `problem`, before its first replayed record: `agrees(gains,
  /// values)` re-evaluates a sample of up to `count` of its preloaded records,
  /// spread over the file. If one disagrees, every record of `problem` is
  /// dropped (counted in refused()) and the run says so on stderr: a journal
  /// that was edited, or written by another build, is not replayed. Thread-safe.
  void verify_once(std::uint64_t problem, int count,
                   const std::function<bool(const Gains&, const std::vector<double>&)>& agrees);

  /// Whether a record about to be replayed is re-evaluated first: one whose
  /// cost or largest constraint is below every earlier replayed record's of
  /// `problem` (a forged low would steer the search), and a random 1 in
  /// kRandomCheck of the others (the draws come from std::random_device, so a
  /// forger cannot know which; an honest journal gives the same bits either way).
  bool should_verify(std::uint64_t problem, double cost, double violation);
  /// A replayed record disagreed with its re-evaluation: the run's outputs
  /// must not be published (OutputSet::commit refuses them).
  void mark_tampered();
  bool tampered() const;

  static constexpr int kRandomCheck = 16;

  long preloaded() const { return preloaded_; }
  long refused() const;
  long ignored() const { return ignored_; }
  long hits() const;
  long appended() const;
  const std::filesystem::path& file() const { return file_; }

 private:
  struct KeyHash {
    std::size_t operator()(const std::array<std::uint64_t, 7>& k) const;
  };
  void flush_locked();
  std::filesystem::path file_;
  int fd_ = -1;
  mutable std::mutex mu_;
  std::unordered_map<std::array<std::uint64_t, 7>, std::vector<double>, KeyHash> map_;
  std::vector<std::array<std::uint64_t, 7>> order_;  ///< preloaded keys in file order
  std::mutex verify_mu_;
  std::vector<std::uint64_t> verified_;  ///< problems whose sample was checked
  long refused_ = 0;
  bool tampered_ = false;
  std::unordered_map<std::uint64_t, std::pair<double, double>> lowest_;  ///< per problem: cost, violation replayed
  std::uint64_t random_state_ = 0;
  std::string buffer_;
  long buffered_ = 0, preloaded_ = 0, ignored_ = 0, hits_ = 0, appended_ = 0;
  std::chrono::steady_clock::time_point last_flush_;
};

/// A 64-bit hash of everything in a problem that an evaluation depends on.
std::uint64_t problem_fingerprint(const TuningProblem& p);

/// evaluate<double>(p, g) through ctx's journal (and on its chunk runner):
/// cost, scenario_cost, constraints and diverged are exact; metrics and status
/// are empty on a memo hit (and then must not be used).
Evaluation<double> journaled_evaluate(const EvalContext& ctx, const TuningProblem& p, const Gains& g);
/// Memo of any vector-valued function of a point x (n <= 6 search coordinates)
/// under a key (e.g. problem_fingerprint(p) ^ space_fingerprint(s, tag) for the
/// gradient evaluations, which depend on the search space): false / nothing
/// without a journal (j null).
std::uint64_t space_fingerprint(const SearchSpace& s, std::uint64_t tag);
bool journal_lookup(Journal* j, std::uint64_t key, const double* x, int n, std::vector<double>& values);
void journal_insert(Journal* j, std::uint64_t key, const double* x, int n, const std::vector<double>& values);

/// The same with the problem's fingerprint computed once by the caller.
Evaluation<double> journaled_evaluate(const EvalContext& ctx, const TuningProblem& p, std::uint64_t fingerprint,
                                      const Gains& g);

/// The journal's record of g (cost, diverged, scenario costs, constraints; no
/// metrics), if ctx's journal holds one (a record checked by re-evaluation
/// runs on ctx's chunk runner).
std::optional<Evaluation<double>> journal_lookup_evaluation(const EvalContext& ctx, const TuningProblem& p,
                                                            std::uint64_t fingerprint, const Gains& g);
/// Records e as g's evaluation in journal j (nothing if j is null).
void journal_insert_evaluation(Journal* j, std::uint64_t fingerprint, const Gains& g, const Evaluation<double>& e);

}  // namespace ddtune
