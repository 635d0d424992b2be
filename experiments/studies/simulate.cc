#include "experiments/studies/simulate.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "core/rollout.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "experiments/io/provenance.h"

namespace ddtune {

SimulationOutput run_simulation(const Config& cfg) {
  const Scenario& sc = cfg.scenario;
  MetricsAccumulator<double> acc(sc);
  TrajectoryWriter writer(sc.sim.output_every);
  const RolloutStatus st = rollout_observed(sc, cfg.gains, [&](const Sample<double>& s) {
    acc(s);
    writer(s);
  });
  return {acc.finish(st.diverged), writer.csv()};
}

void write_simulation(const std::filesystem::path& dir, const SimulationOutput& out, const Config& cfg) {
  make_output_dir(dir, "--out");
  nlohmann::ordered_json metrics = nlohmann::ordered_json::parse(to_json(out.metrics).dump());
  metrics["provenance"] = provenance("metrics", &cfg);
  write_files_atomic({{dir / "trajectory.csv", out.trajectory_csv}, {dir / "metrics.json", metrics.dump(2) + "\n"}});
}

}  // namespace ddtune
