#include "experiments/studies/calibration.h"

#include <cmath>
#include <cstdio>
#include <nlopt.hpp>
#include <string>

#include "core/base/detmath.h"
#include "core/rollout.h"
#include "experiments/config/tuning_config.h"
#include "experiments/io/output.h"
#include "experiments/io/provenance.h"
#include "tuner/eval/batch.h"

namespace ddtune {
namespace {

constexpr double kArrival = 13.0, kPeakSpeed = 2.5, kPeakYaw = 1.2, kPeakTorque = 8.0;

// Squared relative misfit; a run that never arrives is charged as arriving at
// the end of the run plus its remaining distance at the paper's peak speed.
double misfit(const Metrics& m, double duration) {
  if (m.diverged) return 1e6;
  const double arrival = m.arrival_time ? *m.arrival_time : duration + m.final_error.value_or(0.0) / kPeakSpeed;
  auto sq = [](double x) { return x * x; };
  return sq((arrival - kArrival) / kArrival) + sq((m.peak_speed - kPeakSpeed) / kPeakSpeed) +
         sq((m.peak_yaw_rate - kPeakYaw) / kPeakYaw);
}

struct FitContext {
  Scenario sc;
  Gains g;
};

double nm_objective(unsigned, const double* x, double*, void* data) {
  auto* c = static_cast<FitContext*>(data);
  Gains g = c->g;
  g.KP_tau = det::exp10(x[0]);
  g.KI_tau = det::exp10(x[1]);
  return misfit(simulate_metrics(c->sc, g), c->sc.sim.duration);
}

// The peak wheel torque the paper reports for its fixed-target run (docs/MODEL.md section 11).
constexpr double kPaperPeakTorque = 8.0;  // N m

// Why the paper's printed peak torque (MODEL.md section 11: 8 N m) cannot be
// matched by gains, in this robot's numbers.
std::string peak_torque_note(const Config& cfg) {
  const RobotParams& rb = cfg.scenario.robot;
  const MotorParams& mo = cfg.scenario.motor;
  const double stall_torque = rb.gear_ratio * mo.K_t * mo.V_max / mo.R_a;     // N K_t V_max / R_a
  const double volts_for_paper = kPaperPeakTorque * mo.R_a / (rb.gear_ratio * mo.K_t);  // V at t = 0 for 8 N m
  const double ungeared = mo.K_t * mo.V_max / mo.R_a;                          // K_t i at stall
  const Config paper = tuning_config_from(nlohmann::json{{"base", "paper"}}, ".");
  const bool table1 = rb == paper.scenario.robot && mo == paper.scenario.motor;
  static const char* const kWords[] = {"", "", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
                                       "eleven", "twelve"};
  const double ratio = stall_torque / kPaperPeakTorque;
  const long whole = std::lround(ratio);
  char times[64];
  if (whole >= 2 && whole <= 12)
    std::snprintf(times, sizeof times, "%s times", kWords[whole]);
  else
    std::snprintf(times, sizeof times, "%.2g times", ratio);
  char tail[400];
  std::snprintf(tail, sizeof tail,
                ", %s the paper's 8 N m. 8 N m would need about %.2g V at t = 0, or a torque without the gear ratio "
                "(K_t i = %.2g N m at stall): the printed torque cannot be matched by gains.",
                times, volts_for_paper, ungeared);
  return "At t = 0 the robot is at rest, so with the quasi-static motor the wheel torque is N K_t V / R_a; any gains "
         "that saturate the " + format_double(mo.V_max) + " V limiter at the start give N K_t V_max / R_a = " +
         format_double(stall_torque) + " N m with " + (table1 ? "Table 1's values" : "this robot's values") + tail;
}

}  // namespace

nlohmann::ordered_json calibrate_to_paper(const Config& cfg, const EvalContext& eval) {
  using nlohmann::ordered_json;
  ordered_json out;
  out["targets"] = {{"arrival_time", kArrival}, {"peak_speed", kPeakSpeed}, {"peak_yaw_rate", kPeakYaw},
                    {"peak_torque", kPeakTorque}};
  out["fit"] = "minimise the sum of squared relative misfits of arrival_time, peak_speed and peak_yaw_rate over "
               "log10 KP_tau in [-1, 2] and log10 KI_tau in [-2, 2]: a 25 x 25 grid, then Nelder-Mead (60 "
               "evaluations) from the best grid point";
  out["gains_fixed"] = {{"K1", cfg.gains.K1}, {"K2", cfg.gains.K2}, {"K3", cfg.gains.K3}, {"K4", cfg.gains.K4}};
  const int n = 25;
  for (const auto& [init, label] : EnumNames<IntegratorInit>::kEntries) {
    FitContext ctx{cfg.scenario, cfg.gains};
    ctx.sc.controller.integrator_init = init;
    std::vector<Gains> points;
    for (std::size_t idx = 0; idx < static_cast<std::size_t>(n * n); ++idx) {
      points.push_back(ctx.g);
      points.back().KP_tau = det::exp10(-1.0 + 3.0 * static_cast<double>(idx / n) / (n - 1));
      points.back().KI_tau = det::exp10(-2.0 + 4.0 * static_cast<double>(idx % n) / (n - 1));
    }
    std::vector<double> grid;
    for (const Metrics& m : simulate_many(eval, ctx.sc, points)) grid.push_back(misfit(m, ctx.sc.sim.duration));
    std::size_t best = 0;
    for (std::size_t i = 1; i < grid.size(); ++i)
      if (grid[i] < grid[best]) best = i;
    std::vector<double> x = {-1.0 + 3.0 * static_cast<double>(best / n) / (n - 1),
                             -2.0 + 4.0 * static_cast<double>(best % n) / (n - 1)};
    nlopt::opt opt(nlopt::LN_NELDERMEAD, 2);
    opt.set_lower_bounds({-1.0, -2.0});
    opt.set_upper_bounds({2.0, 2.0});
    opt.set_min_objective(nm_objective, &ctx);
    opt.set_maxeval(60);
    opt.set_initial_step(3.0 / (n - 1));
    double f = grid[best];
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      f = nm_objective(2, x.data(), nullptr, &ctx);
    }
    Gains g = cfg.gains;
    g.KP_tau = det::exp10(x[0]);
    g.KI_tau = det::exp10(x[1]);
    const Metrics m = simulate_metrics(ctx.sc, g);
    out[label] = {{"KP_tau", g.KP_tau},
                  {"KI_tau", g.KI_tau},
                  {"misfit", f},
                  {"grid_best_misfit", grid[best]},
                  {"arrival_time", m.arrival_time ? ordered_json(*m.arrival_time) : ordered_json(nullptr)},
                  {"final_error", m.final_error ? ordered_json(*m.final_error) : ordered_json(nullptr)},
                  {"peak_speed", m.peak_speed},
                  {"peak_yaw_rate", m.peak_yaw_rate},
                  {"peak_torque", m.peak_torque},
                  {"metrics", ordered_json::parse(to_json(m).dump())}};
  }
  out["notes"] = {{"peak_torque", peak_torque_note(cfg)}};
  out["provenance"] = provenance("calibration", &cfg);  // a grid and Nelder-Mead: no random numbers
  return out;
}

}  // namespace ddtune
