#include "experiments/simulate.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "core/rollout.h"
#include "experiments/output.h"
#include "experiments/output_set.h"
#include "experiments/provenance.h"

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

void make_output_dir(const std::filesystem::path& dir, const std::string& option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (const fs::path st = OutputSet::staged(dir); st != dir) {  // inside an open output set: its staging folder
    fs::create_directories(st, ec);
    if (ec) throw std::runtime_error("cannot create " + st.string() + ": " + ec.message());
    return;
  }
  const fs::file_status link = fs::symlink_status(dir, ec);
  if (fs::is_symlink(link) && !fs::exists(fs::status(dir, ec)))
    throw ConfigError(option, dir.string() + " is a symbolic link to " + fs::read_symlink(dir, ec).string() +
                                  ", which does not exist (remove the link or create its target folder)");
  if (fs::exists(link) && !fs::is_directory(fs::status(dir, ec)))
    throw ConfigError(option, dir.string() + " exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    // create_directories reports a dangling link or a file among the parents as "File exists".
    std::string why = ec ? ec.message() : "not a folder";
    if (ec == std::errc::file_exists) why = "a part of the path exists and is not a folder (or is a dangling link)";
    throw ConfigError(option, "cannot create output folder " + dir.string() + ": " + why);
  }
  // Probe: a file must be creatable here, found now rather than after the computing.
  std::string probe = (dir / ".ddtune-probe-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());  // O_CREAT | O_EXCL, mode 0600
  if (fd < 0)
    throw ConfigError(option, "cannot write into output folder " + dir.string() + ": " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

void write_simulation(const std::filesystem::path& dir, const SimulationOutput& out, const Config& cfg) {
  make_output_dir(dir, "--out");
  nlohmann::ordered_json metrics = nlohmann::ordered_json::parse(metrics_to_json(out.metrics).dump());
  metrics["provenance"] = provenance("metrics", &cfg);
  write_files_atomic({{dir / "trajectory.csv", out.trajectory_csv}, {dir / "metrics.json", metrics.dump(2) + "\n"}});
}

}  // namespace ddtune
