// A command's journal (issue 8; tuner/eval/journal.h): `tune`, `compare` and
// `staircase` record every evaluation in `--out/.ddtune-journal`, written
// directly (not through the output set's staging folder) and kept after the
// outputs are published, so that `--resume` of a finished run replays it in a
// fraction of the time. A run without --resume starts the journal afresh.
//
//   OutputSet out(dir, "--out");
//   CommandJournal journal(out, "tune", cfg, setup, resume, "robust=...");  // after the lock is held
//   run(journal.context(ctx));  // the command's evaluation context, with this journal
//
// The header is the ddtune version, the command, a hash of the resolved config
// document, the method, budget, seed, the problem's fingerprint and `extra`
// (the command's own options); --resume refuses a journal with another header,
// or none, as ConfigError at "--resume" (exit 2).
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "experiments/config/config.h"
#include "experiments/config/tuning_config.h"
#include "experiments/io/interrupt.h"
#include "tuner/eval/context.h"
#include "tuner/eval/journal.h"

namespace ddtune {

class OutputSet;

/// The journal in out.dir(); `out` refuses to publish if a replayed record
/// proves forged (OutputSet::watch), and a forced exit flushes it.
class CommandJournal {
 public:
  CommandJournal(OutputSet& out, const std::string& command, const Config& cfg, const TuningSetup& setup,
                 bool resume, const std::string& extra = "");
  ~CommandJournal();
  CommandJournal(const CommandJournal&) = delete;
  CommandJournal& operator=(const CommandJournal&) = delete;

  Journal& journal() { return *journal_; }
  /// `base` with this journal: what the command's evaluations go through.
  EvalContext context(const EvalContext& base) { return base.with_journal(journal_.get()); }

 private:
  std::unique_ptr<Journal> journal_;
  std::unique_ptr<FlushAtExit> flush_;
  std::string command_;
  bool resume_ = false;  ///< say at the end how much was replayed
};

/// The header text of a command's journal (see above).
std::string journal_header(const std::string& command, const Config& cfg, const TuningSetup& setup,
                           const std::string& extra);

}  // namespace ddtune
