// libFuzzer harness for the `tuning` and `sensitivity` sections: the fuzzed
// bytes, read by the strict JSON reader, become those sections of a base
// configuration (the paper robot with the tuning defaults), which
// parse_tuning, apply_overrides and parse_sensitivity then read. If the input
// is an object with a "tuning" or "sensitivity" key (a whole configuration,
// as in the seed corpus), those members are used; any other value is tried as
// the tuning section and, separately, as the sensitivity section.
//
// A ConfigError is expected; any other exception escapes and aborts (a
// finding). No tuner or simulation runs here: parsing and validation only.
#include <cstddef>
#include <cstdint>
#include <string>

#include "experiments/config/config.h"
#include "experiments/config/json_input.h"
#include "experiments/config/tuning_config.h"
#include "experiments/config/study_sections.h"

namespace {

using nlohmann::json;

const ddtune::Config& base_config() {
  static const ddtune::Config cfg = ddtune::tuning_config_from(json{{"base", "paper"}}, DDTUNE_FUZZ_BASE_DIR);
  return cfg;
}

/// The problem parse_sensitivity gets when the tuning section was refused.
const ddtune::TuningProblem& default_problem() {
  static const ddtune::TuningProblem p = ddtune::parse_tuning(base_config()).problem;
  return p;
}

void run(const json* tuning, const json* sensitivity) {
  ddtune::Config cfg = base_config();
  if (tuning) cfg.tuning = *tuning;
  if (sensitivity) cfg.sensitivity = *sensitivity;
  const ddtune::TuningProblem* problem = &default_problem();
  ddtune::TuningSetup setup;
  try {
    setup = ddtune::parse_tuning(cfg);
    ddtune::apply_overrides(setup, {});
    problem = &setup.problem;
  } catch (const ddtune::ConfigError&) {
  }
  try {
    (void)ddtune::parse_sensitivity(cfg, *problem);
  } catch (const ddtune::ConfigError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  json v;
  try {
    v = ddtune::parse_json_text(text, "fuzz.json");
  } catch (const ddtune::ConfigError&) {
    return 0;
  }
  const bool whole = v.is_object() && (v.contains("tuning") || v.contains("sensitivity"));
  if (whole) {
    run(v.contains("tuning") ? &v["tuning"] : nullptr, v.contains("sensitivity") ? &v["sensitivity"] : nullptr);
  } else {
    run(&v, nullptr);
    run(nullptr, &v);
  }
  return 0;
}
