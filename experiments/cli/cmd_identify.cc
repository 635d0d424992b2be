#include <algorithm>
#include <cmath>
#include <cstdio>

#include "experiments/cli/commands.h"
#include "experiments/report/html_report.h"
#include "experiments/config/config_error.h"
#include "experiments/config/safe_text.h"
#include "experiments/config/tuning_config.h"
#include "experiments/io/output_set.h"
#include "experiments/report/figures.h"
#include "experiments/studies/identification.h"

namespace ddtune {

namespace {

struct IdentifyOpts : CommonOptions {
  std::string robot, design, signals;
  double seconds = 30, rate = 100, max_speed = 0, max_yaw_rate = 0;
  int candidates = 16;
  std::string free;
  double holdout = 0.2;
  int starts = 4;
  long seed = 1;
  double segment = 2.0;
};

int run_design(const IdentifyOpts& o) {
  const Config cfg = load_run_config(o.design);
  DesignOptions d;
  if (!o.free.empty()) d.free = parse_free_list(o.free, "--free");
  if (static_cast<int>(d.free.size()) > kMaxFree) throw ConfigError("--free", "more than 12 parameters");
  if (!o.signals.empty()) d.signals = parse_signal_list(o.signals, "--signals");
  d.seconds = o.seconds;
  d.rate_hz = o.rate;
  d.candidates = o.candidates;
  d.seed = static_cast<std::uint64_t>(o.seed);
  d.segment_s = o.segment;
  // Speed and yaw-rate bounds as fractions of the voltage: a held voltage
  // pair drives the wheels toward fraction x v_max (no-load speed).
  const double v_max = max_speed(cfg.scenario.robot, cfg.scenario.motor);
  if (o.max_speed > 0) d.speed_fraction = std::min(0.9, o.max_speed / v_max);
  if (o.max_yaw_rate > 0) d.turn_fraction = std::min(0.9, o.max_yaw_rate * cfg.scenario.robot.half_track / v_max);
  if (d.seconds * d.rate_hz > 1e6) throw ConfigError("--seconds", "times --rate is more than 10^6 rows (the run limits)");
  OutputSet out(o.out, "--out", {"excitation.csv", "design.json"});
  if (!o.quiet)
    std::fprintf(stderr, "identify: designing a %.4g s excitation at %.4g Hz from %d candidates\n", d.seconds, d.rate_hz,
                 d.candidates);
  const DesignResult r = design_excitation(cfg.scenario.robot, cfg.scenario.motor, d);
  const std::string name = std::filesystem::path(o.design).filename().string();
  out.write("excitation.csv", excitation_csv(r.log));
  out.write("design.json", design_json(r, d, name, cfg).dump(2) + "\n");
  if (!o.no_plots) {
    out.write("excitation_expected.csv", identification_csv_of_log(r.log));
    draw_figure(excitation_figure_script(r.log, cfg.scenario.motor.V_max), out.staging(), "excitation", "identify");
  }
  out.commit();
  for (const Estimate& e : r.predicted) {
    if (std::isfinite(e.standard_error))
      std::fprintf(stderr, "identify: predicted %-16s %12.5g +- %-10.3g %s%s\n", free_parameter_name(e.parameter),
                   e.value, e.standard_error, free_parameter_unit(e.parameter),
                   e.value != 0 ? (" (" + format_double(std::round(1e5 * e.standard_error / std::abs(e.value)) / 1e3) + " %)").c_str()
                                : "");
    else
      std::fprintf(stderr, "identify: predicted %-16s %12.5g +- not available %s\n", free_parameter_name(e.parameter),
                   e.value, free_parameter_unit(e.parameter));
  }
  for (const Unidentifiable& u : r.unidentifiable) std::fprintf(stderr, "identify: not identifiable: %s\n", u.why.c_str());
  std::fprintf(stderr,
               "identify: wrote %s/excitation.csv (t, V_r, V_l: apply each row's voltages until the next, log the signals "
               "at %.4g Hz, then `ddtune identify LOG.csv --robot %s`); peak speed %.3g m/s, yaw rate %.3g rad/s\n",
               o.out.c_str(), d.rate_hz, o.design.c_str(), r.peak_speed, r.peak_yaw_rate);
  double largest = -1;
  std::string worst;
  for (const Estimate& e : r.predicted)
    if (std::isfinite(e.standard_error) && e.value != 0 && std::abs(e.standard_error / e.value) > largest) {
      largest = std::abs(e.standard_error / e.value);
      worst = free_parameter_name(e.parameter);
    }
  std::fprintf(stderr, "identify: verdict: %s%s\n",
               r.unidentifiable.empty() ? "excitation ready to record" : "excitation with gaps (some parameters not excited: above)",
               largest >= 0 ? ("; the largest predicted relative standard error is " + format_double(std::round(1e3 * 100 * largest) / 1e3) +
                               " % (" + worst + ")").c_str()
                            : "");
  return 0;
}

int run_identify(const IdentifyOpts& o) {
  if (!o.design.empty()) {
    if (!o.config.empty()) throw ConfigError("identify", "give a LOG.csv to fit or --design ROBOT.json, not both");
    return run_design(o);
  }
  if (o.config.empty()) throw ConfigError("identify", "a LOG.csv to fit (with --robot), or --design ROBOT.json");
  if (o.robot.empty()) throw ConfigError("--robot", "required with a LOG.csv: the robot as guessed");
  const Config guess = load_run_config(o.robot);
  IdentifyOptions io;
  if (!o.free.empty()) io.free = parse_free_list(o.free, "--free");
  if (static_cast<int>(io.free.size()) > kMaxFree) throw ConfigError("--free", "more than 12 parameters");
  for (int p : io.free)
    if (p == kFreeLa && !guess.scenario.motor.inductance)
      throw ConfigError("--free", "L_a does not enter the quasi-static motor (the guess's motor.inductance is false)");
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
  const auto identification = identification_json(r, io, log, name, guess);
  const nlohmann::json idj = nlohmann::json::parse(identification.dump());
  out.write("identification.json", identification.dump(2) + "\n");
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
      std::fprintf(stderr, "identify: %-16s %12.5g +- %-10s %-10s (guess %.5g)\n",
                   free_parameter_name(e.parameter), e.value, "n/a", free_parameter_unit(e.parameter), e.guess);
  }
  for (const Unidentifiable& u : r.unidentifiable) std::fprintf(stderr, "identify: not identifiable: %s\n", u.why.c_str());
  for (const std::string& w : r.warnings) std::fprintf(stderr, "identify: warning: %s\n", w.c_str());
  for (int s = 0; s < kLogSignals; ++s) {
    if (!log.has(s)) continue;
    const auto su = static_cast<std::size_t>(s);
    char held[32] = "none";
    if (std::isfinite(r.rms_holdout[su])) std::snprintf(held, sizeof held, "%.4g", r.rms_holdout[su]);
    std::fprintf(stderr, "identify: %-6s RMS error %.4g %s fitted (guess %.4g), %s held out; noise %.3g\n",
                 log_signal_name(s), r.rms_fit[su], log_signal_unit(s), r.rms_guess[su], held, r.noise[su]);
  }
  bool fit = false;
  const std::string verdict = identification_verdict(idj, fit);
  if (!r.converged) {
    std::fprintf(stderr, "identify: the fit did not converge (%s): no identified_robot.json\n", r.message.c_str());
    std::fprintf(stderr, "identify: verdict: %s\n", verdict.c_str());
    return 1;
  }
  std::fprintf(stderr, "identify: wrote %s/identified_robot.json (ready for `ddtune tune`)\n", o.out.c_str());
  std::fprintf(stderr, "identify: verdict: %s\n", verdict.c_str());
  return 0;
}

}  // namespace

void register_identify(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<IdentifyOpts>();
  const CommandSpec spec{.config = nullptr, .no_plots = "skip the figures", .report = false};
  CLI::App* sub = register_command(
      app, cmds, "identify",
      "Identify the robot's parameters from a logged run (docs/IDENTIFY.md): replay the logged voltages open loop, fit "
      "the free parameters by Ceres; write identification.json (estimates, standard errors, correlations, what the log "
      "cannot pin down, held-out fit), identified_robot.json (ready for tune) and figures; or with --design an "
      "excitation to record",
      spec, o, run_identify);
  sub->add_option("log", o->config,
                  "the logged run, CSV with a header: t, V_r, V_l and measured signals (x, y, phi, v, omega, i_r, i_l, "
                  "w_r, w_l); a `simulate` trajectory.csv is one");
  sub->add_option("--robot", o->robot, "the robot's configuration as guessed (robot and motor; the fit starts there)");
  sub->add_option("--design", o->design,
                  "instead of fitting: write excitation.csv, a voltage sequence for this robot whose log makes the free "
                  "parameters identifiable (judged by the standard errors its fit would have), and design.json");
  sub->add_option("--seconds", o->seconds, "with --design: the excitation's length [s]")
      ->check(CLI::Range(2.0, 600.0))
      ->capture_default_str();
  sub->add_option("--rate", o->rate, "with --design: the logging (and voltage) rate [Hz]")
      ->check(CLI::Range(10.0, 2000.0))
      ->capture_default_str();
  sub->add_option("--signals", o->signals,
                  "with --design: the signals the robot will log, comma-separated (default x,y,phi,v,omega,i_r,i_l)");
  sub->add_option("--max-speed", o->max_speed,
                  "with --design: the speed the held voltages drive toward at most [m/s] (default: half the no-load speed)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--max-yaw-rate", o->max_yaw_rate,
                  "with --design: the yaw rate the voltage difference drives toward at most [rad/s] (default: 0.3 "
                  "v_max / half_track)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--candidates", o->candidates, "with --design: candidate sequences judged")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  sub->add_option("--free", o->free,
                  "comma-separated parameters to fit (default: I_body, I_wheel, viscous_friction, "
                  "cg_offset, K_t (with K_b), R_a); also I_wheel_diam, m_body, m_wheel, wheel_radius, half_track, L_a")
      ->check(CLI::Validator([](std::string& v) { return v.empty() ? std::string("names no parameter") : std::string(); },
                             "LIST"));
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
