// `auto`: the default method, a pipeline that gets a robot from its start gains
// to gains that meet the requirements (docs/TUNING.md, "auto").
//
//  1. Seed. The inner speed loop gets the SIMC PI design of the staircase's
//     step 1 (tuner/search/staircase.h) for the current K3; K1 starts at
//     0.5 K3 / tau_m (tau_m the robot's mechanical time constant).
//  2. Gauge. The controller has an exact symmetry: with K1, K3 multiplied by c
//     and KP_tau, KI_tau divided by c, Err and z scale by c and
//     V = KP_tau Err + KI_tau z is unchanged (for every integrator_init and
//     anti_windup mode). The cost is constant along that curve, so when all
//     four are free K3 is held at its start value and the other five searched.
//  3. Bounds. Unless the configuration sets them, each gain's box is placed
//     around the robot's own scales: K1 in K3 / tau_m x [1e-3, 1e2],
//     K2 in v_max (1 s) x [1e-3, 1e2], K4 in v_max (1 s) x [1e-4, 1e1],
//     KP_tau and KI_tau in their SIMC values x [1e-2, 1e2] and x [1e-5, 1e2].
//  4. Global search: a seeded multistart of LN_BOBYQA (start 0 the seed, the
//     others uniform in the log box) with 70 % of the budget, 40 evaluations a
//     start, raced: after 2 dim + 3 evaluations only the 8 best starts go on
//     (TunerOptions::race_after, race_keep), each along its own path.
//  5. Polish: LN_BOBYQA from the best point with the rest, small first steps,
//     until its steps fall below 1e-5 (relative, log10 coordinates).
//  6. Report: the Gauss-Newton standard errors and identifiability of the
//     tuned gains (tuner/analysis/sensitivity.h) in the summary's details.
// run_auto_multifidelity (opt-in, not the default: see docs/TUNING.md), when
// some motor is inductive and the budget is at least kMinSurrogateBudget: 4-5
// run on quasi_static_surrogate(p) with 90 % of the budget, then
//  7. re-rank its local optima on p, all at once (lanes of batches), and
//  8. refine: LN_BOBYQA on p from the best with the remaining 10 %.
// The surrogate only guides the search: every reported number is p's.
// Deterministic for a seed: the multistart merges its runs in index order.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "tuner/search/tuner.h"

namespace ddtune {

/// Steps 1-3: the space auto searches (start = the seed) and what was decided.
SearchSpace auto_space(const TuningProblem& p, const SearchSpace& given, nlohmann::json* details = nullptr);

TuneSummary run_auto(const TuningProblem& p, const SearchSpace& given, const TunerOptions& o);

/// auto with the multi-fidelity search for inductive motors (steps 4-5 on the
/// quasi-static surrogate, 7-8 on p; the same as run_auto when no motor is
/// inductive). About 5x less compute than run_auto on the inductive test
/// robots, but a worse answer there (docs/TUNING.md, "Multi-fidelity"), so
/// `tune` does not use it. Deterministic for a seed, for any thread count.
TuneSummary run_auto_multifidelity(const TuningProblem& p, const SearchSpace& given, const TunerOptions& o);

/// Local optima re-ranked on the true problem: at most this many (tune --robust,
/// the inductive motor's multi-fidelity search).
inline constexpr long kRefineCandidates = 8;
/// First step of the refining LN_BOBYQA [decades]: the cheaper model's optimum
/// is near, not at, the true one.
inline constexpr double kRefineStep = 0.05;
/// run_auto_robust: the search on the robot samples gets budget / this.
inline constexpr long kRobustBudgetDivisor = 5;
/// Below this budget auto searches the true model only.
inline constexpr long kMinSurrogateBudget = 160;

/// The cheaper model auto searches first when some motor is inductive: the same
/// problem with every motor quasi-static (motor.inductance false, one RK4 step
/// per dt), the singular-perturbation limit L_a -> 0 of the inductive motor.
/// Its trajectories are within O(tau_e / tau) of the inductive ones, tau_e =
/// L_a / R_a and tau the fastest slow time scale (the mechanical time constant
/// tau_m, the closed loop's); `details` gets tau_e, tau_m and their ratios to
/// each other and to dt. nullopt when no scenario is inductive.
std::optional<TuningProblem> quasi_static_surrogate(const TuningProblem& p, nlohmann::json* details = nullptr);

/// Local search on p from the best of `candidates` (local optima of a cheaper
/// model, best first; the first kRefineCandidates distinct ones): they are
/// evaluated on p together (evaluate_many: lanes of batches, the same bits as
/// one by one), then LN_BOBYQA runs on p from the best with the rest of
/// o.budget (first steps kRefineStep). Every number in the summary is p's.
TuneSummary refine(const TuningProblem& p, const SearchSpace& space, const std::vector<Gains>& candidates,
                   const TunerOptions& o);

/// A warm-started robust search (library only; `tune --robust` does not use
/// it, see docs/TUNING.md "Robust tuning"): auto on the nominal problem
/// (o.budget), then refine() on the robust problem from the nominal local
/// optima with robust_refine_budget(o.budget) evaluations. *nominal_out gets
/// the nominal run. Deterministic for a seed, for any thread count.
TuneSummary run_auto_robust(const TuningProblem& nominal, const TuningProblem& robust, const SearchSpace& given,
                            const TunerOptions& o, TuneSummary* nominal_out = nullptr);
/// max(budget / kRobustBudgetDivisor, what refine needs for dim free gains).
long robust_refine_budget(long budget, int dim);

}  // namespace ddtune
