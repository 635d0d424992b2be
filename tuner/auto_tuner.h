// `auto`: the default method, a pipeline that gets a robot from its start gains
// to gains that meet the requirements (docs/TUNING.md, "auto").
//
//  1. Seed. The inner speed loop gets the SIMC PI design of the staircase's
//     step 1 (tuner/staircase.h) for the current K3; K1 starts at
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
//     others uniform in the log box) with 70 % of the budget, about 60
//     evaluations a start.
//  5. Polish: LN_BOBYQA from the best point with the rest, small first steps.
//  6. Report: the Gauss-Newton standard errors and identifiability of the
//     tuned gains (tuner/sensitivity.h) in the summary's details.
// Deterministic for a seed: the multistart merges its runs in index order.
#pragma once

#include "tuner/tuner.h"

namespace ddtune {

/// Steps 1-3: the space auto searches (start = the seed) and what was decided.
SearchSpace auto_space(const TuningProblem& p, const SearchSpace& given, nlohmann::json* details = nullptr);

TuneSummary run_auto(const TuningProblem& p, const SearchSpace& given, const TunerOptions& o);

}  // namespace ddtune
