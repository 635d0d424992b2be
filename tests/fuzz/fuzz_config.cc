// libFuzzer harness: bytes -> the strict JSON reader -> `base` resolution ->
// parse_config (which validates). A ConfigError is the expected answer to bad
// input; any other exception escapes and aborts (a finding), as do crashes and
// sanitizer reports. No simulation runs here: parsing and validation only.
//
// Build and run: tests/fuzz/run.sh (docs/DEVELOPING.md, "Fuzzing and sanitizers").
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <string>

#include "core/scenario.h"
#include "experiments/config/config.h"
#include "experiments/config/json_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    nlohmann::json doc = ddtune::parse_json_text(text, "fuzz.json");
    // Relative "base" files resolve against the bundled robots folder, so the
    // seed corpus's own bases are found.
    const ddtune::Config cfg = ddtune::parse_config(ddtune::resolve_base(std::move(doc), DDTUNE_FUZZ_BASE_DIR));
    // parse_config validates; a config it returns must pass validate() again.
    if (ddtune::validate(cfg.gains) || ddtune::validate(cfg.scenario)) {
      std::fprintf(stderr, "parse_config returned a config that validate() refuses\n");
      std::abort();
    }
  } catch (const ddtune::ConfigError&) {
    // expected: bad input named at its JSON pointer
  }
  return 0;
}
