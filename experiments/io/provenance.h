// The `provenance` object that every JSON output of ddtune carries
// (docs/INTERFACE.md, "Provenance"):
//
//   "provenance": {"ddtune_version": "0.1.0", "output": "tuning",
//                  "config_hash": "fnv1a64:0123456789abcdef", "seed": 1}
//
// `output` names the kind of file (tuning, comparison, controllers, staircase,
// pareto, sensitivity, metrics, bench, rate_check, export_report,
// paper_experiments, calibration, wall_times); it is also how a ddtune
// output given where a configuration is expected is recognised
// (experiments/config/config.h). `config_hash` is the FNV-1a 64 hash of
// the resolved configuration document (after `base` and the defaults were
// merged in; the same hash as the journal's header), null where no
// configuration was read; `seed` is the run's seed, null for a run that draws
// no random numbers.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace ddtune {

struct Config;

/// The provenance object of an output of kind `output`.
nlohmann::ordered_json provenance(const std::string& output, const Config* cfg,
                                  std::optional<std::uint64_t> seed = std::nullopt);

/// The ddtune version (CMake's PROJECT_VERSION).
const char* ddtune_version();

}  // namespace ddtune
