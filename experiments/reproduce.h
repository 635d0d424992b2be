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

}  // namespace ddtune
