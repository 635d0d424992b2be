// `ddtune compare --controllers nlpid,kanayama,samson,fblin`: the tracking laws
// of core/controllers.h, each tuned by the same method, budget and seed on the
// same problem (robot, motors, limiter, scenarios, cost, requirements), side by
// side (docs/CONTROLLERS.md). A library function, so that `reproduce` runs
// exactly what the command runs.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/params.h"
#include "experiments/config/config.h"
#include "experiments/config/tuning_config.h"

namespace ddtune {

/// "nlpid,kanayama,..." as laws; a ConfigError at `where` for an unknown or repeated name.
std::vector<ControlLaw> parse_controller_list(const std::string& list, const std::string& where);

/// Tunes each law (in parallel through batch_map; each tune serially in its
/// job), checks the requirements; writes controllers.json, controllers.csv,
/// controllers/LAW_tuned_config.json and (unless no_plots) controllers.png into
/// `out`. The config's own law starts from the config's gains and search
/// space; another law from law_default_gains and default bounds over its slots
/// (law_free_gains), with integrator_init zero. Returns controllers.json.
nlohmann::ordered_json run_controller_comparison(const Config& cfg, const TuningSetup& setup,
                                                 const std::vector<ControlLaw>& laws,
                                                 const std::filesystem::path& out, bool no_plots);

}  // namespace ddtune
