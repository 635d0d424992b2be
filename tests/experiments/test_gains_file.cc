// --gains F (sensitivity, rate-check, export): the gains of a tuning.json, a
// tuned_config.json or a staircase.json, each gain required, an error naming
// the file and the field.
#include <doctest/doctest.h>

#include <fstream>
#include <string>

#include "experiments/config/config.h"
#include "experiments/studies/sensitivity_report.h"
#include "tests/support/process.h"

namespace {

void write_text_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

const char* const kSixGains = R"({"K1": 1.5, "K2": 2.5, "K3": 3.5, "K4": 4.5, "KP_tau": 5.5, "KI_tau": 6.5})";

}  // namespace

TEST_CASE("--gains file: a tuning.json's gains, a staircase.json's final_gains, and a clear error otherwise") {
  using ddtune::ConfigError;
  using ddtune::Gains;
  const ddtune::test::TempDir tmp("gains_file");
  const Gains fallback{};
  const auto expect_six = [](const Gains& g) {
    for (int i = 0; i < Gains::kSize; ++i) CHECK(g[i] == 1.5 + i);
  };
  write_text_file(tmp.path / "tuning.json", std::string(R"({"method": "auto", "gains": )") + kSixGains + "}");
  expect_six(ddtune::gains_from_tuning_json(tmp.path / "tuning.json", fallback));
  write_text_file(tmp.path / "staircase.json",
                  std::string(R"({"sweeps": 1, "final_gains": )") + kSixGains + R"(, "final_cost": 1.0})");
  expect_six(ddtune::gains_from_tuning_json(tmp.path / "staircase.json", fallback));
  // "gains" wins when a file has both (a tuning.json with a staircase inside it, say).
  write_text_file(tmp.path / "both.json", std::string(R"({"gains": )") + kSixGains +
                                              R"(, "final_gains": {"K1": 9, "K2": 9, "K3": 9, "K4": 9, "KP_tau": 9, "KI_tau": 9}})");
  expect_six(ddtune::gains_from_tuning_json(tmp.path / "both.json", fallback));

  write_text_file(tmp.path / "none.json", R"({"method": "auto"})");
  try {
    (void)ddtune::gains_from_tuning_json(tmp.path / "none.json", fallback);
    FAIL("no gains: must be refused");
  } catch (const ConfigError& e) {
    CHECK(e.where() == (tmp.path / "none.json").string() + ": /gains");
  }
  // A staircase.json missing one gain names that gain under final_gains.
  write_text_file(tmp.path / "short.json", R"({"final_gains": {"K1": 1, "K2": 2, "K3": 3, "K4": 4, "KP_tau": 5}})");
  try {
    (void)ddtune::gains_from_tuning_json(tmp.path / "short.json", fallback);
    FAIL("a missing gain: must be refused");
  } catch (const ConfigError& e) {
    CHECK(e.where() == (tmp.path / "short.json").string() + ": /final_gains/KI_tau");
  }
}
