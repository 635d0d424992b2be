#include "experiments/io/journal_run.h"

#include <cstdio>

#include "experiments/io/output_set.h"

#ifndef DDTUNE_VERSION
#error "DDTUNE_VERSION is set by CMakeLists.txt for this file"
#endif

namespace ddtune {

std::string journal_header(const std::string& command, const Config& cfg, const TuningSetup& setup,
                           const std::string& extra) {
  char fp[17];
  std::snprintf(fp, sizeof fp, "%016llx", static_cast<unsigned long long>(problem_fingerprint(setup.problem)));
  return std::string("ddtune ") + DDTUNE_VERSION + " " + command + " config " + fnv1a64_hex(cfg.resolved.dump()) +
         " method " + setup.options.method + " budget " + std::to_string(setup.options.budget) + " seed " +
         std::to_string(setup.options.seed) + " starts " + std::to_string(setup.options.starts) + " problem " + fp +
         (extra.empty() ? "" : " " + extra);
}

CommandJournal::CommandJournal(OutputSet& out, const std::string& command, const Config& cfg,
                               const TuningSetup& setup, bool resume, const std::string& extra)
    : command_(command), resume_(resume) {
  try {
    journal_ = std::make_unique<Journal>(out.dir() / Journal::kFileName, journal_header(command, cfg, setup, extra), resume);
  } catch (const JournalError& e) {
    throw ConfigError(resume ? "--resume" : "--out", e.what());
  }
  if (resume)
    std::fprintf(stderr, "%s: resuming from %ld journaled evaluations%s\n", command.c_str(), journal_->preloaded(),
                 journal_->ignored() ? (" (" + std::to_string(journal_->ignored()) + " torn or bad lines ignored)").c_str()
                                     : "");
  flush_ = std::make_unique<FlushAtExit>(journal_.get());
  out.watch(journal_.get());
}

CommandJournal::~CommandJournal() {
  flush_.reset();
  if (journal_ && resume_)
    std::fprintf(stderr, "%s: journal: %ld evaluations replayed, %ld new%s\n", command_.c_str(), journal_->hits(),
                 journal_->appended(),
                 journal_->refused() ? (", " + std::to_string(journal_->refused()) +
                                        " records refused (not finite, impossible, or disagreeing with a re-evaluation)")
                                           .c_str()
                                     : "");
}

}  // namespace ddtune
