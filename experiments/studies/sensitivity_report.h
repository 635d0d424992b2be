// `ddtune sensitivity`: the analysis, sensitivity.json
// (docs/sensitivity.schema.json) and its figures. The config section is
// parsed by experiments/config/study_sections.h, included here.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "experiments/config/config.h"
#include "experiments/config/study_sections.h"
#include "experiments/config/tuning_config.h"
#include "tuner/analysis/sensitivity.h"

#include <functional>
#include <string>

namespace ddtune {

/// Runs every analysis at `gains` and writes DIR/sensitivity.json (+ figures
/// if `plots`). Returns the JSON. `cfg`: the configuration read, for the
/// provenance's hash (experiments/io/provenance.h). `stage`, if set, is called
/// between the analyses with a few words (progress lines; it may throw to stop:
/// once the last analysis is done, the result is written whatever happens).
nlohmann::ordered_json run_sensitivity(const TuningSetup& setup, const SensitivityOptions& o, const Gains& gains,
                                       const std::filesystem::path& out, bool plots, const Config* cfg = nullptr,
                                       const std::function<void(const std::string&)>& stage = {});

/// Gains from a tuning.json or tuned_config.json (its "gains" object), or from a
/// staircase.json (its "final_gains"): what `--gains F` reads.
Gains gains_from_tuning_json(const std::filesystem::path& path, const Gains& fallback);

}  // namespace ddtune
