// Tunes a robot's six gains through the C++ API, as `ddtune tune` does without
// the files: a robot-and-motor document (a file given as the first argument,
// else the bundled "example_heavy" profile), the default tuning problem
// derived from its limits, one method from the registry, progress lines from
// an iteration callback, and the summary's report.
//
// Build against an installed package: see CMakeLists.txt next to this file.
#include <cstdio>
#include <ddtune/experiments/config/json_input.h>
#include <ddtune/experiments/config/tuning_config.h>
#include <ddtune/tuner/search/tuner.h>
#include <string>

int main(int argc, char** argv) {
  using namespace ddtune;
  try {
    const Config cfg = argc > 1 ? load_tuning_config(argv[1])
                                : tuning_config_from(nlohmann::json{{"base", "example_heavy"}}, ".");
    TuningSetup setup = parse_tuning(cfg);

    // Any name of tuner_registry(); a short budget keeps the example quick.
    setup.options.method = "LN_BOBYQA";
    setup.options.budget = argc > 2 ? std::stol(argv[2]) : 60;
    std::string error;
    if (!setup.options.IsValid(&error)) {
      std::fprintf(stderr, "tune_robot: %s\n", error.c_str());
      return 2;
    }
    const TunerMethod& method = *find_tuner_method(setup.options.method);
    std::printf("method %s: %s (%s)\n", method.name.c_str(), method.description, to_string(method.kind));

    SearchMonitor monitor;  // progress lines on stderr, at most once a second
    Progress progress("tune_robot", setup.options.budget);
    monitor.add(&progress);
    setup.options.monitor = &monitor;

    const double start_cost = evaluate(setup.problem, setup.space.start).cost;
    const TuneSummary s = tune(setup.problem, setup.space, setup.options);
    progress.flush(monitor.summary());
    std::printf("start cost %.6g\n%s", start_cost, s.FullReport().c_str());
    return s.cost <= start_cost ? 0 : 1;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "tune_robot: %s: %s\n", e.where().c_str(), e.message().c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tune_robot: %s\n", e.what());
    return 1;
  }
}
