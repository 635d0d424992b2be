// A command's journal (issue 8; tuner/eval/journal.h): `tune`, `compare` and
// `staircase` record every evaluation in `--out/.ddtune-journal`, written
// directly (not through the output set's staging folder) and kept after the
// outputs are published, so that `--resume` of a finished run replays it in a
// fraction of the time. A run without --resume starts the journal afresh.
//
//   OutputSet out(dir, "--out");
//   CommandJournal journal(dir, "tune", cfg, setup, resume, "robust=...");  // after the lock is held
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
#include "tuner/eval/journal.h"

namespace ddtune {

class CommandJournal {
 public:
  CommandJournal(const std::filesystem::path& out, const std::string& command, const Config& cfg,
                 const TuningSetup& setup, bool resume, const std::string& extra = "");
  ~CommandJournal();
  CommandJournal(const CommandJournal&) = delete;
  CommandJournal& operator=(const CommandJournal&) = delete;

  Journal& journal() { return *journal_; }

 private:
  std::unique_ptr<Journal> journal_;
  std::unique_ptr<JournalScope> scope_;
  std::string command_;
  bool resume_ = false;  ///< say at the end how much was replayed
};

/// The header text of a command's journal (see above).
std::string journal_header(const std::string& command, const Config& cfg, const TuningSetup& setup,
                           const std::string& extra);

}  // namespace ddtune
