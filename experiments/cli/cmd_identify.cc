#include <cmath>
#include <cstdio>

#include "experiments/cli/commands.h"
#include "experiments/config/config_error.h"
#include "experiments/config/tuning_config.h"
#include "experiments/io/output_set.h"
#include "experiments/report/figures.h"
#include "experiments/studies/identification.h"

namespace ddtune {

namespace {

struct IdentifyOpts : CommonOptions {
  std::string robot;
  std::string free;
  double holdout = 0.2;
  int starts = 4;
  long seed = 1;
  double segment = 2.0;
};

int run_identify(const IdentifyOpts& o) {
  const Config guess = load_run_config(o.robot);
  IdentifyOptions io;
  if (!o.free.empty()) io.free = parse_free_list(o.free, "--free");
  if (static_cast<int>(io.free.size()) > kMaxFree) throw ConfigError("--free", "more than 12 parameters");
  if (guess.scenario.motor.K_t <= 0) throw ConfigError(o.robot + ": /motor/K_t", "must be positive to be identified");
  io.holdout = o.holdout;
  io.starts = o.starts;
  io.segment_s = o.segment;
  io.seed = static_cast<std::uint64_t>(o.seed);
  const RobotLog log = read_log(o.config, guess.scenario.motor.V_max, io.free.size());
  OutputSet out(o.out, "--out", {"identification.json", "identified_robot.json", "identification.csv"});
  if (!o.quiet) {
    std::string names;
    for (int p : io.free) names += (names.empty() ? "" : ", ") + std::string(free_parameter_name(p));
    std::fprintf(stderr, "identify: %zu rows over %.4g s, %d starts, free: %s\n", log.rows(),
                 log.t.back() - log.t.front(), io.starts, names.c_str());
  }
  const IdentifyResult r = identify(guess.scenario.robot, guess.scenario.motor, log, io);
  const std::string name = std::filesystem::path(o.config).filename().string();
  out.write("identification.json", identification_json(r, io, log, name, guess).dump(2) + "\n");
  if (r.converged) out.write("identified_robot.json", identified_robot_json(r, guess, name).dump(2) + "\n");
  out.write("identification.csv", identification_csv(r, log));
  if (!o.no_plots) {
    draw_figure(identification_figure_script(log, r.holdout_from, false), out.staging(), "identification", "identify");
    draw_figure(identification_figure_script(log, r.holdout_from, true), out.staging(), "identification_residuals",
                "identify");
  }
  out.commit();
  // The summary.
  for (const Estimate& e : r.estimates) {
    if (std::isfinite(e.standard_error))
      std::fprintf(stderr, "identify: %-16s %12.5g +- %-10.3g %-10s (guess %.5g)%s\n", free_parameter_name(e.parameter),
                   e.value, e.standard_error, free_parameter_unit(e.parameter), e.guess, e.at_bound ? " AT A BOUND" : "");
    else
      std::fprintf(stderr, "identify: %-16s %12.5g +- not available %-10s (guess %.5g)\n",
                   free_parameter_name(e.parameter), e.value, free_parameter_unit(e.parameter), e.guess);
  }
  for (const Unidentifiable& u : r.unidentifiable) std::fprintf(stderr, "identify: not identifiable: %s\n", u.why.c_str());
  for (int s = 0; s < kLogSignals; ++s) {
    if (!log.has(s)) continue;
    const auto su = static_cast<std::size_t>(s);
    std::fprintf(stderr, "identify: %-6s RMS error %.4g %s fitted (guess %.4g), %s held out; noise %.3g\n",
                 log_signal_name(s), r.rms_fit[su], log_signal_unit(s), r.rms_guess[su],
                 std::isfinite(r.rms_holdout[su]) ? format_double(r.rms_holdout[su]).c_str() : "none",
                 r.noise[su]);
  }
  if (!r.converged) {
    std::fprintf(stderr, "identify: the fit did not converge (%s): no identified_robot.json\n", r.message.c_str());
    return 1;
  }
  std::fprintf(stderr, "identify: wrote %s/identified_robot.json (ready for `ddtune tune`)\n", o.out.c_str());
  return 0;
}

}  // namespace

void register_identify(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<IdentifyOpts>();
  const CommandSpec spec{.config = "the logged run, CSV with a header: t, V_r, V_l and measured signals (x, y, phi, v, "
                                   "omega, i_r, i_l, w_r, w_l); a `simulate` trajectory.csv is one",
                         .no_plots = "skip the figures",
                         .report = false};
  CLI::App* sub = register_command(
      app, cmds, "identify",
      "Identify the robot's parameters from a logged run (docs/IDENTIFY.md): replay the logged voltages open loop, fit "
      "the free parameters by Ceres; write identification.json (estimates, standard errors, correlations, what the log "
      "cannot pin down, held-out fit), identified_robot.json (ready for tune) and figures",
      spec, o, run_identify);
  sub->add_option("--robot", o->robot, "the robot's configuration as guessed (robot and motor; the fit starts there)")
      ->required();
  sub->add_option("--free", o->free,
                  "comma-separated parameters to fit (default: I_body, I_wheel, I_wheel_diam, viscous_friction, "
                  "cg_offset, K_t (with K_b), R_a); also m_body, m_wheel, wheel_radius, half_track, L_a");
  sub->add_option("--holdout", o->holdout, "the last fraction of the log kept out of the fit and predicted")
      ->check(CLI::Range(0.0, 0.5))
      ->capture_default_str();
  sub->add_option("--starts", o->starts, "fits from the guess and from starts with every free parameter moved up to 2x")
      ->check(CLI::Range(1, 32))
      ->capture_default_str();
  sub->add_option("--segment", o->segment,
                  "multiple shooting: seconds of log replayed from each fitted state (0: the whole log from its first row)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  sub->add_option("--seed", o->seed, "seed of the starts")->check(CLI::Range(0L, 1L << 62))->capture_default_str();
}

}  // namespace ddtune
