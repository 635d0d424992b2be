// libFuzzer harness for the report's JSON input (experiments/report/html_report.h):
// the input becomes one of the files a study folder holds (the first byte
// chooses which: tuning.json, comparison.json, staircase.json,
// sensitivity.json, pareto.json, tuned_config.json, export_report.json,
// rate_check.json), and build_report renders the page without figures. A
// ConfigError (no readable file, malformed JSON) is the expected answer; any
// other exception escapes and aborts (a finding), as do crashes, hangs and
// sanitizer reports. The page must be one that the page's own rules allow: no
// <script and nothing the input wrote raw.
//
// Build and run: tests/fuzz/run.sh (docs/DEVELOPING.md, "Fuzzing and sanitizers").
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "experiments/config/config.h"
#include "experiments/report/html_report.h"

namespace {

const std::filesystem::path& study_dir() {
  static const std::filesystem::path p = [] {
    const auto d = std::filesystem::temp_directory_path() / ("ddtune-fuzz-report-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kFiles[] = {"tuning.json",      "comparison.json",  "staircase.json",
                                       "sensitivity.json", "pareto.json",      "tuned_config.json",
                                       "export_report.json", "rate_check.json"};
  if (size == 0) return 0;
  const std::string name = kFiles[data[0] % (sizeof kFiles / sizeof kFiles[0])];
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(study_dir(), ec)) std::filesystem::remove_all(e.path(), ec);
  std::ofstream(study_dir() / name, std::ios::binary) << text;
  try {
    ddtune::ReportOptions o;
    o.figures = false;
    o.date = "2026-01-01";
    const ddtune::ReportResult r = ddtune::build_report(study_dir(), "--report", o);
    if (r.html.find("<script") != std::string::npos) {
      std::fprintf(stderr, "the page holds a script\n");
      std::abort();
    }
  } catch (const ddtune::ConfigError&) {
    // expected: no file the report shows, or one it cannot read
  }
  return 0;
}
