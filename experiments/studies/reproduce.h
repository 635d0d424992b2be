// The main job behind `ddtune reproduce`.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "tuner/eval/context.h"

namespace ddtune {

struct Config;

struct ReproduceOptions {
  std::string out = "results";
  bool no_plots = false;
  bool quiet = false;
  EvalContext context;  ///< where the evaluations go (tuner/eval/context.h)
};

/// Runs everything and writes into options.out; returns the exit status.
int run_reproduce(const ReproduceOptions& options);

/// The first stage of run_reproduce alone: the paper's three experiments
/// (their folders and figures) and paper_experiments.json, into options.out,
/// which must exist.
void write_paper_experiments(const ReproduceOptions& options);

/// Moves the measured times (keys naming "wall") out of a comparison.json and
/// a controllers.json document into the wall_times.json document
/// (docs/wall_times.schema.json), which reproduce writes beside them: the
/// tracked results then change only when the numbers do.
nlohmann::ordered_json take_wall_times(nlohmann::ordered_json& comparison, nlohmann::ordered_json& controllers,
                                       const Config& cfg, std::uint64_t seed);

}  // namespace ddtune
