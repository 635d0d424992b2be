#include "experiments/simulate.h"

#include "core/rollout.h"
#include "experiments/output.h"

namespace ddtune {

SimulationOutput run_simulation(const Config& cfg) {
  const Scenario& sc = cfg.scenario;
  MetricsAccumulator<double> acc(sc);
  TrajectoryWriter writer(sc.sim.output_every);
  const RolloutStatus st = rollout(sc, cfg.gains, [&](const Sample<double>& s) {
    acc(s);
    writer(s);
  });
  return {acc.finish(st.diverged), writer.csv()};
}

void make_output_dir(const std::filesystem::path& dir, const std::string& option) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw ConfigError(option, "cannot create output folder " + dir.string() + (ec ? ": " + ec.message() : ""));
}

void write_simulation(const std::filesystem::path& dir, const SimulationOutput& out) {
  make_output_dir(dir, "--out");
  write_files_atomic({{dir / "trajectory.csv", out.trajectory_csv},
                      {dir / "metrics.json", metrics_to_json(out.metrics).dump(2) + "\n"}});
}

}  // namespace ddtune
