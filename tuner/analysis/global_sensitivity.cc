#include "tuner/analysis/global_sensitivity.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

#include "core/base/rng.h"
#include "tuner/eval/batch.h"

namespace ddtune {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void throw_if_invalid(int d, const std::optional<FieldError>& e) {
  if (d < 1) throw std::invalid_argument("d: must be >= 1, got " + std::to_string(d));
  if (e) throw std::invalid_argument(e->dotted() + ": " + e->what);
}

/// Uniform integer in [0, n): floor(n * uniform()), which is < n because
/// uniform() < 1 and n < 2^53; portable, unlike std::uniform_int_distribution.
std::size_t uniform_index(Rng& rng, std::size_t n) {
  const auto k = static_cast<std::size_t>(static_cast<double>(n) * rng.uniform());
  return std::min(k, n - 1);
}

/// Quantile q in [0, 1] of sorted finite values, Hyndman-Fan type 7.
double quantile_sorted(const std::vector<double>& v, double q) {
  const double h = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

/// The percentile interval of the replicates; NaN if there are none or any is not finite.
std::pair<double, double> percentile_interval(std::vector<double> v, double confidence) {
  if (v.empty() || !std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); }))
    return {kNaN, kNaN};
  std::sort(v.begin(), v.end());
  return {quantile_sorted(v, 0.5 * (1 - confidence)), quantile_sorted(v, 0.5 * (1 + confidence))};
}

/// Evaluations laid out in blocks of N: y[0..N) = f(A), y[N..2N) = f(B),
/// y[(2+i)N..(3+i)N) = f(A_B^(i)).
struct SobolEstimate {
  double mean = 0, variance = 0;
  std::vector<double> first, total;
};

/// The estimators of the file comment over the rows rows[0..N) (the identity
/// for the point estimate, a resample for a bootstrap replicate); every sum in
/// order of k.
SobolEstimate estimate(const std::vector<double>& y, std::size_t n, int d, const std::vector<std::size_t>& rows) {
  const std::size_t m = rows.size();
  SobolEstimate e;
  double sum = 0;
  for (std::size_t k = 0; k < m; ++k) sum += y[rows[k]] + y[n + rows[k]];
  e.mean = sum / static_cast<double>(2 * m);
  double ss = 0;
  for (std::size_t k = 0; k < m; ++k) {
    const double a = y[rows[k]] - e.mean, b = y[n + rows[k]] - e.mean;
    ss += a * a + b * b;
  }
  e.variance = ss / static_cast<double>(2 * m);
  e.first.resize(static_cast<std::size_t>(d));
  e.total.resize(static_cast<std::size_t>(d));
  for (int i = 0; i < d; ++i) {
    const std::size_t block = (2 + static_cast<std::size_t>(i)) * n;
    double vi = 0, vti = 0;
    for (std::size_t k = 0; k < m; ++k) {
      const double ya = y[rows[k]], yb = y[n + rows[k]], yi = y[block + rows[k]];
      vi += yb * (yi - ya);
      vti += (ya - yi) * (ya - yi);
    }
    vi /= static_cast<double>(m);
    vti /= static_cast<double>(2 * m);
    // A constant f has no variance to apportion: 0/0 is NaN, said so in the header.
    e.first[static_cast<std::size_t>(i)] = e.variance > 0 ? vi / e.variance : kNaN;
    e.total[static_cast<std::size_t>(i)] = e.variance > 0 ? vti / e.variance : kNaN;
  }
  return e;
}

}  // namespace

std::optional<FieldError> validate(const SobolOptions& o) {
  if (o.base_samples < 2) return FieldError{{"base_samples"}, "must be >= 2"};
  if (o.bootstrap < 0) return FieldError{{"bootstrap"}, "must be >= 0"};
  if (!(o.confidence > 0 && o.confidence < 1)) return FieldError{{"confidence"}, "must be in (0, 1)"};
  return std::nullopt;
}

std::optional<FieldError> validate(const MorrisOptions& o) {
  if (o.trajectories < 2) return FieldError{{"trajectories"}, "must be >= 2"};
  if (o.levels < 2 || o.levels % 2 != 0) return FieldError{{"levels"}, "must be even and >= 2"};
  return std::nullopt;
}

SobolResult sobol_indices(const BatchFunction& f, int d, const SobolOptions& o) {
  throw_if_invalid(d, validate(o));
  const auto n = static_cast<std::size_t>(o.base_samples);
  const auto dd = static_cast<std::size_t>(d);

  // All draws, serially: row j of A, then row j of B, for j = 0..N-1.
  Rng rng(o.seed);
  std::vector<std::vector<double>> a(n, std::vector<double>(dd)), b(n, std::vector<double>(dd));
  for (std::size_t j = 0; j < n; ++j) {
    for (double& x : a[j]) x = rng.uniform();
    for (double& x : b[j]) x = rng.uniform();
  }

  const std::size_t total_points = n * (dd + 2);
  std::vector<std::vector<double>> points;
  points.reserve(total_points);
  for (std::size_t p = 0; p < total_points; ++p) {
    const std::size_t block = p / n, j = p % n;
    if (block == 0) {
      points.push_back(a[j]);
    } else if (block == 1) {
      points.push_back(b[j]);
    } else {
      points.push_back(a[j]);
      points.back()[block - 2] = b[j][block - 2];
    }
  }
  const std::vector<double> y = f(points);

  std::vector<std::size_t> rows(n);
  std::iota(rows.begin(), rows.end(), std::size_t{0});
  const SobolEstimate point = estimate(y, n, d, rows);

  SobolResult r;
  r.evaluations = static_cast<long>(total_points);
  r.mean = point.mean;
  r.variance = point.variance;
  r.indices.resize(dd);
  for (std::size_t i = 0; i < dd; ++i) {
    r.indices[i].first = point.first[i];
    r.indices[i].total = point.total[i];
  }

  // Bootstrap, serially (it is cheap next to the evaluations), continuing the stream.
  const auto reps = static_cast<std::size_t>(o.bootstrap);
  std::vector<std::vector<double>> first(dd, std::vector<double>(reps)), total(dd, std::vector<double>(reps));
  for (std::size_t rep = 0; rep < reps; ++rep) {
    for (std::size_t& row : rows) row = uniform_index(rng, n);
    const SobolEstimate e = estimate(y, n, d, rows);
    for (std::size_t i = 0; i < dd; ++i) {
      first[i][rep] = e.first[i];
      total[i][rep] = e.total[i];
    }
  }
  for (std::size_t i = 0; i < dd; ++i) {
    std::tie(r.indices[i].first_lo, r.indices[i].first_hi) = percentile_interval(first[i], o.confidence);
    std::tie(r.indices[i].total_lo, r.indices[i].total_hi) = percentile_interval(total[i], o.confidence);
  }
  return r;
}

namespace {
BatchFunction pointwise(const PointFunction& f) {
  return [f](const std::vector<std::vector<double>>& u) {
    return batch_map(u.size(), [&](std::size_t k) { return f(u[k]); });
  };
}
}  // namespace

SobolResult sobol_indices(const PointFunction& f, int d, const SobolOptions& o) {
  return sobol_indices(pointwise(f), d, o);
}

MorrisResult morris_effects(const PointFunction& f, int d, const MorrisOptions& o) {
  return morris_effects(pointwise(f), d, o);
}

MorrisResult morris_effects(const BatchFunction& f, int d, const MorrisOptions& o) {
  throw_if_invalid(d, validate(o));
  const auto dd = static_cast<std::size_t>(d);
  const auto r = static_cast<std::size_t>(o.trajectories);
  const int p = o.levels, half = p / 2;
  const double delta = static_cast<double>(p) / (2.0 * (p - 1));
  // Coordinates are computed from integer levels, never by adding delta, so
  // every point lies exactly on the grid.
  const auto level_value = [p](int k) { return static_cast<double>(k) / (p - 1); };

  // All draws, serially: per trajectory the d base levels, then the factor order.
  std::vector<std::vector<double>> points;
  points.reserve(r * (dd + 1));
  std::vector<std::vector<std::size_t>> order(r);
  std::vector<std::vector<double>> step(r);  // signed Delta_i of each move, in visiting order
  Rng rng(o.seed);
  for (std::size_t t = 0; t < r; ++t) {
    std::vector<int> level(dd);
    for (int& k : level) k = static_cast<int>(uniform_index(rng, static_cast<std::size_t>(p)));
    order[t].resize(dd);
    std::iota(order[t].begin(), order[t].end(), std::size_t{0});
    for (std::size_t s = dd; s-- > 1;) std::swap(order[t][s], order[t][uniform_index(rng, s + 1)]);

    std::vector<double> u(dd);
    for (std::size_t i = 0; i < dd; ++i) u[i] = level_value(level[i]);
    points.push_back(u);
    for (std::size_t i : order[t]) {
      const bool up = level[i] < half;
      level[i] += up ? half : -half;
      u[i] = level_value(level[i]);
      step[t].push_back(up ? delta : -delta);
      points.push_back(u);
    }
  }

  const std::vector<double> y = f(points);

  // ee[i][t]: the elementary effect of factor i in trajectory t.
  std::vector<std::vector<double>> ee(dd, std::vector<double>(r));
  for (std::size_t t = 0; t < r; ++t) {
    const std::size_t base = t * (dd + 1);
    for (std::size_t s = 0; s < dd; ++s) ee[order[t][s]][t] = (y[base + s + 1] - y[base + s]) / step[t][s];
  }

  MorrisResult res;
  res.evaluations = static_cast<long>(points.size());
  res.effects.resize(dd);
  for (std::size_t i = 0; i < dd; ++i) {
    double sum = 0, sum_abs = 0;
    for (double e : ee[i]) {
      sum += e;
      sum_abs += std::fabs(e);
    }
    const double mu = sum / static_cast<double>(r);
    double ss = 0;
    for (double e : ee[i]) ss += (e - mu) * (e - mu);
    res.effects[i] = {mu, sum_abs / static_cast<double>(r), std::sqrt(ss / static_cast<double>(r - 1))};
  }
  return res;
}

}  // namespace ddtune
