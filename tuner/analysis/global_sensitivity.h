// Global sensitivity analysis on the unit hypercube: Sobol' indices and Morris
// elementary effects. The caller maps u in [0,1]^d to its parameter ranges.
//
// Sobol' indices (variance-based). For Y = f(U), U uniform on [0,1]^d,
//   @f[ S_i = \frac{V[E(Y|U_i)]}{V(Y)}, \qquad
//       S_{Ti} = \frac{E[V(Y|U_{\sim i})]}{V(Y)}. @f]
// Sampling follows Saltelli et al. (2010): two independent N x d matrices A
// and B, and for each factor i the matrix A_B^(i), which is A with column i
// taken from B; N (d + 2) evaluations in all. With y_A = f(A_j), y_B = f(B_j),
// y_i = f(A_B^(i)_j) for rows j = 1..N:
//   @f[ V_i = \frac{1}{N}\sum_j y_{B,j}\,(y_{i,j} - y_{A,j}) @f]
// (Saltelli et al. 2010, table 2 (b)) and the total effect by Jansen (1999),
//   @f[ V_{Ti} = \frac{1}{2N}\sum_j (y_{A,j} - y_{i,j})^2 , @f]
// with S_i = V_i / V, S_Ti = V_Ti / V. V and the mean are the (1/(2N))
// population variance and the mean of the 2N values y_A and y_B. A factor f
// does not read gives y_i == y_A bit for bit, hence S_i = S_Ti = 0 exactly.
// The first-order estimator can be slightly negative, and S_i <= S_Ti only
// holds in expectation.
//
// Points are plain Monte Carlo from the seeded ddtune::Rng (no low-discrepancy
// sequence): rows are then independent, which is what the bootstrap assumes.
// Confidence intervals are bootstrap percentile intervals (Efron and
// Tibshirani 1993, ch. 13): `bootstrap` replicates, each resampling the N row
// indices j with replacement (the row's y_A, y_B and all y_i move together)
// and recomputing V, V_i and V_Ti; the bounds are the (1 - c)/2 and (1 + c)/2
// quantiles of the replicates (linear interpolation between order statistics,
// Hyndman and Fan 1996 type 7). The interval reflects sampling error only; a
// point estimate may lie outside its own interval when the estimator is biased.
//
// Morris elementary effects (Morris 1991, with mu* of Campolongo et al. 2007).
// A p-level grid {0, 1/(p-1), ..., 1} with p even and the step
//   @f[ \Delta = \frac{p}{2(p-1)} @f]
// (p/2 grid intervals). Each of r trajectories starts from a base point whose
// coordinates are uniform random grid levels, visits the factors in a uniform
// random order and moves factor i by +Delta if its level is in the lower half
// of the grid and by -Delta otherwise; this is Morris's random x* with random
// directions D*, and every point stays on the grid. d + 1 points per
// trajectory, r (d + 1) evaluations. The elementary effect of the step in i is
//   @f[ EE_i = \frac{f(u + \Delta_i e_i) - f(u)}{\Delta_i},\quad \Delta_i = \pm\Delta , @f]
// and over the r trajectories mu = mean EE_i, mu* = mean |EE_i| (Campolongo et
// al. 2007) and sigma = the sample standard deviation of EE_i (divisor r - 1).
// Trajectories are not optimised for spread (Campolongo's selection step).
//
// Determinism: every random draw happens serially before the evaluations (and
// the bootstrap draws serially after them); all points go through one
// batch_map, and every sum runs in index order, so results are the same bits
// for any OpenMP thread count.
//
// References:
//  - Saltelli A., Annoni P., Azzini I., Campolongo F., Ratto M., Tarantola S.
//    (2010) Variance based sensitivity analysis of model output. Design and
//    estimator for the total sensitivity index. Comput. Phys. Commun. 181, 259-270.
//  - Jansen M.J.W. (1999) Analysis of variance designs for model output.
//    Comput. Phys. Commun. 117, 35-43.
//  - Morris M.D. (1991) Factorial sampling plans for preliminary computational
//    experiments. Technometrics 33(2), 161-174.
//  - Campolongo F., Cariboni J., Saltelli A. (2007) An effective screening
//    design for sensitivity analysis of large models. Environ. Model. Softw.
//    22, 1509-1518.
//  - Efron B., Tibshirani R.J. (1993) An Introduction to the Bootstrap.
//  - Hyndman R.J., Fan Y. (1996) Sample quantiles in statistical packages.
//    Am. Stat. 50(4), 361-365.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "core/params.h"

namespace ddtune {

/// f(u) for one point u in [0,1]^d (u.size() == d). Called concurrently from
/// batch_map, so it must be thread-safe.
using PointFunction = std::function<double(const std::vector<double>& u)>;

/// f over many points at once: y[k] = f(u[k]). The analyses hand every point
/// to one call, so the function decides lanes and threads (evaluate_many).
using BatchFunction = std::function<std::vector<double>(const std::vector<std::vector<double>>& u)>;

struct SobolOptions {
  long base_samples = 1024;  ///< N, rows of A and B; >= 2
  long bootstrap = 200;      ///< bootstrap replicates; 0 gives NaN intervals
  double confidence = 0.95;  ///< interval coverage, in (0, 1)
  std::uint64_t seed = 1;    ///< for the sample and the bootstrap
};

/// Point estimates and bootstrap percentile bounds of one factor's indices.
struct SobolIndex {
  double first = 0, first_lo = 0, first_hi = 0;  ///< S_i and its interval
  double total = 0, total_lo = 0, total_hi = 0;  ///< S_Ti and its interval
};

struct SobolResult {
  std::vector<SobolIndex> indices;  ///< one per factor, in factor order
  long evaluations = 0;             ///< N (d + 2)
  double variance = 0;              ///< V, over f(A) and f(B); 0 makes every index NaN
  double mean = 0;                  ///< over f(A) and f(B)
};

/// First-order and total Sobol' indices of f on [0,1]^d, see the file comment.
/// Throws std::invalid_argument if d < 1 or validate(o) fails.
SobolResult sobol_indices(const BatchFunction& f, int d, const SobolOptions& o);
/// The same with f evaluated point by point (through batch_map).
SobolResult sobol_indices(const PointFunction& f, int d, const SobolOptions& o);

struct MorrisOptions {
  int trajectories = 20;  ///< r; >= 2 (sigma needs two)
  int levels = 4;         ///< p; even, >= 2
  std::uint64_t seed = 1;
};

/// Statistics of one factor's r elementary effects, in units of f per unit of u.
struct MorrisEffect {
  double mu = 0, mu_star = 0, sigma = 0;
};

struct MorrisResult {
  std::vector<MorrisEffect> effects;  ///< one per factor, in factor order
  long evaluations = 0;               ///< r (d + 1)
};

/// Morris elementary effects of f on [0,1]^d, see the file comment.
/// Throws std::invalid_argument if d < 1 or validate(o) fails.
MorrisResult morris_effects(const BatchFunction& f, int d, const MorrisOptions& o);
MorrisResult morris_effects(const PointFunction& f, int d, const MorrisOptions& o);

/// The first bad field (where, what), or nullopt; `where` is the field name,
/// e.g. "base_samples".
std::optional<FieldError> validate(const SobolOptions& o);
std::optional<FieldError> validate(const MorrisOptions& o);

}  // namespace ddtune
