// Calibration against the paper (docs/MODEL.md section 11): with the paper's K1..K4,
// which KP_tau, KI_tau (and which integrator_init) make the fixed-target run
// look like the paper's report: about 13 s to 0.01 m, 2.5 m/s peak speed,
// 1.2 rad/s peak yaw rate, 8 N m peak torque at t = 0?
#pragma once

#include <nlohmann/json.hpp>

#include "experiments/config/config.h"
#include "tuner/eval/context.h"

namespace ddtune {

/// Fits KP_tau, KI_tau for each integrator_init on the fixed-target config
/// `cfg` (a 25 x 25 log grid, KP_tau in [0.1, 100], KI_tau in [0.01, 100], run in
/// parallel, then Nelder-Mead from the best grid point), and reports how close
/// each gets. The fit uses arrival time, peak speed and peak yaw rate; the peak
/// torque is reported but not fitted (see the JSON's notes).
nlohmann::ordered_json calibrate_to_paper(const Config& cfg, const EvalContext& ctx = {});

}  // namespace ddtune
