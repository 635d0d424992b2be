// The main job behind `ddtune reproduce`.
#pragma once

#include <string>

namespace ddtune {

struct ReproduceOptions {
  std::string out = "results";
  bool no_plots = false;
  bool quiet = false;
};

/// Runs everything and writes into options.out; returns the exit status.
int run_reproduce(const ReproduceOptions& options);

/// The first stage of run_reproduce alone: the paper's three experiments
/// (their folders and figures) and paper_experiments.json, into options.out,
/// which must exist.
void write_paper_experiments(const ReproduceOptions& options);

}  // namespace ddtune
