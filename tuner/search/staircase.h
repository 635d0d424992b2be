// The paper's six-step tuning procedure (docs/MODEL.md section 10), automated.
//
// Each step fixes a scenario scaled from the robot's own limits, v_max =
// max_speed(robot, motor) and omega_max = max_yaw_rate(robot, motor), and a
// criterion (a TuningProblem with one CostScenario), and changes only the
// gains the paper assigns to it. The robot starts at rest at the origin,
// heading 0; robot, motor, controller options and dt come from the user's
// base scenario.
//
//  1. KP_tau, KI_tau: a linear PI design (SIMC, Skogestad 2003) on the
//     linearised straight-line speed loop. On a line (omega = 0, so the
//     CG-offset term vanishes) with quasi-static motors both wheels share
//     @f[ m_{eff} \dot v = \frac{2}{R}\Big(\frac{N K_t}{R_a}\big(V - K_b g \frac{v}{R}\big) - b_v \frac{v}{R}\Big) @f]
//     i.e. @f$ \tau_m \dot v + v = K V @f$ with
//     @f[ K = \frac{N K_t R}{N K_t K_b g + b_v R_a},\qquad
//         \tau_m = \frac{R^2 m_{eff} R_a}{2 (N K_t K_b g + b_v R_a)} @f]
//     (K = R / (K_b g) without friction). On a line e_long' = v_T - v, so the
//     speed path of the controller is V = KP_tau K3 (v_T - v) + KI_tau K3
//     integral(v_T - v): a PI with Kc = KP_tau K3 and tau_I = KP_tau / KI_tau.
//     SIMC for a first-order plant without delay: Kc = tau_m / (K tau_c),
//     tau_I = min(tau_m, 4 tau_c), with tau_c = tau_m / 2 (closed loop twice
//     as fast as the open loop), hence Kc = 2 / K, tau_I = tau_m and
//     KP_tau = Kc / K3, KI_tau = Kc / (tau_I K3) with the current K3. The
//     armature inductance, if modelled, is neglected (L_a / R_a << tau_m).
//  2. K1 on a line along x starting 1 m ahead at 0.1 v_max, 10 s.
//  3. K3 on the same line at 0.9 v_max.
//  4. K2 on a line at heading pi/4 through the robot, starting 1 m ahead along
//     it, at 0.5 v_max, 10 s (an initial heading error of pi/4).
//  5. K4 on a circle through the robot at the constant rate 0.9 Omega_c, see
//     circle_rate_limit(), target speed 0.5 v_max, 10 s.
//  6. All six with tune() (LN_BOBYQA) on a sine of maximum speed 0.9 v_max.
//
// Guarded sweeps (the default; `literal` runs the paper's one pass). An
// engineer does not accept a step that undoes an earlier one: each step's
// search scores gains by its own criterion subject to guards, as constraints
// (feasible first, then merit = criterion + 1000 sum max(0, g)^2): every other
// step's criterion may not exceed (1 + tolerance) times its cost when that step
// was last accepted, and the check (the tuning problem's scenarios, the large
// fixed target among them, with its requirements: settling, overshoot, no
// chattering on the limiter) must hold. The six steps are swept again until a
// sweep improves no step (at most max_sweeps); every step of every sweep is
// recorded.
//
// Steps 2-5 are one-dimensional: a 9-point grid in log10 over the gain's
// default bounds plus the start value, evaluated in parallel with batch_map,
// then golden-section search in the bracket around the best candidate. No step
// makes its own criterion worse: the start gains are always a candidate and are
// kept unless another candidate is strictly better. Deterministic: no random
// numbers (step 6 seeds NLopt), results reduced in index order, so the gains are
// the same bits for any OMP_NUM_THREADS.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/limits.h"
#include "core/params.h"
#include "core/scenario.h"
#include "cost/problem.h"
#include "tuner/eval/context.h"
#include "tuner/eval/progress.h"

namespace ddtune {

struct StaircaseStep;

struct StaircaseOptions {
  long budget_per_step = 40;  ///< evaluations per 1-D step; step 6 gets twice this
  std::uint64_t seed = 1;     ///< passed to tune() in step 6
  /// The paper's procedure as printed: one pass, each step judged by its own
  /// criterion alone (no guards, no check).
  bool literal = false;
  int max_sweeps = 4;         ///< six-step sweeps at most, until a sweep improves nothing
  double tolerance = 0.05;    ///< how much worse an earlier step's criterion may get
  long budget = 0;            ///< all evaluations at most (checked between steps; 0: no cap)
  /// The large-error check every step must not fail: its scenarios and
  /// constraints (the requirements of the tuning problem), or none.
  const TuningProblem* check = nullptr;
  /// Stop requests (checked before each step; step 6's search reports to it);
  /// not owned, none if null.
  SearchMonitor* monitor = nullptr;
  /// Called after each step (progress lines); none if empty.
  std::function<void(const StaircaseStep&)> on_step;
  /// Where the evaluations go (journal, MPI; tuner/eval/context.h).
  EvalContext context;
};

struct StaircaseStep {
  int number = 0;                        ///< 1..6
  int sweep = 1;                         ///< 1, 2, ...
  bool accepted = false;                 ///< the step changed the gains
  /// When it changed them although its own criterion rose: which guard's
  /// violation fell (acceptance is by the guarded merit); empty otherwise.
  std::string accepted_because;
  std::string title;                     ///< e.g. "inner motor loop (KP_tau, KI_tau)"
  std::vector<std::string> gains_tuned;  ///< e.g. {"K1"}
  std::string criterion;                 ///< the terms and weights, e.g. "rms_error + 0.5 final_error"
  nlohmann::json scenario;               ///< target type and parameters, duration, v_max, omega_max
  Gains before, after;
  double cost_before = 0, cost_after = 0;  ///< of this step's own criterion
  long evaluations = 0;
  std::string method;
  nlohmann::json details;                ///< method-specific numbers (SIMC design, grid, NLopt result)
};

struct StaircaseResult {
  std::vector<StaircaseStep> steps;  ///< every step of every sweep, in order
  int sweeps = 0;
  Gains final_gains;
  long evaluations = 0;  ///< over all steps
  bool interrupted = false;  ///< stopped by the monitor before the sweeps were done
};

/// The step-1 design (see the file comment), all in SI units.
struct SimcDesign {
  double K = 0;       ///< plant gain, speed per volt [m/(s V)]
  double tau_m = 0;   ///< mechanical time constant [s]
  double tau_c = 0;   ///< desired closed-loop time constant, tau_m / 2 [s]
  double Kc = 0;      ///< PI gain on the speed error [V s/m]
  double tau_I = 0;   ///< integral time [s]
  double KP_tau = 0;  ///< Kc / K3
  double KI_tau = 0;  ///< Kc / (tau_I K3)
};

/// SIMC PI design of the straight-line speed loop for the current K3 (> 0).
SimcDesign simc_speed_loop(const RobotParams& robot, const MotorParams& motor, double K3);

/// The longest step scenario's duration (step 6, the sine), in s: a step runs
/// at most round(kStaircaseLongestStep / base dt) steps.
inline constexpr double kStaircaseLongestStep = 20.0;

/// Runs the six steps from `start` on the robot of `base` (its target, duration,
/// initial state and metrics.from are replaced per step). Never throws for a
/// valid base scenario and finite gains.
StaircaseResult run_staircase(const Scenario& base, const Gains& start, const StaircaseOptions& o);

}  // namespace ddtune
