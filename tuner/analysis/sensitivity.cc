#include "tuner/analysis/sensitivity.h"

#include <ceres/jet.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "core/base/detmath.h"
#include "core/base/rng.h"
#include "tuner/eval/batch.h"
#include "tuner/eval/jet.h"
#include "tuner/eval/journal.h"

namespace ddtune {


namespace {

// Appends the names of S's fields marked uncertain (core/params.cc).
template <typename S>
void add_uncertain(std::vector<std::string>& out) {
  for (const auto& g : field_table<S>())
    for (const auto& f : g.fields)
      if (f.uncertain) out.emplace_back(f.name);
}

template <typename S>
bool scale_field(S& s, const std::string& name, double factor) {
  const Field<S>* f = find_field<S>(name);
  if (!f || !f->uncertain) return false;
  f->set(s, f->get(s) * factor);
  return true;
}

}  // namespace

const std::vector<std::string>& uncertain_parameter_names() {
  static const std::vector<std::string> n = [] {
    std::vector<std::string> out;
    add_uncertain<RobotParams>(out);
    add_uncertain<MotorParams>(out);
    return out;
  }();
  return n;
}

void scale_parameter(Scenario& sc, const std::string& name, double f) {
  if (!scale_field(sc.robot, name, f)) scale_field(sc.motor, name, f);
}

std::vector<UncertainParameter> default_uncertainty() {
  std::vector<UncertainParameter> u;
  for (const char* n : {"m_body", "I_body", "wheel_radius", "half_track", "R_a", "K_t", "K_b"})
    u.push_back({n, 0.1, Distribution::kNormal});
  u.push_back({"V_max", 0.05, Distribution::kNormal});
  return u;
}

std::vector<std::vector<double>> draw_factors(const std::vector<UncertainParameter>& u, long samples,
                                              std::uint64_t seed) {
  Rng rng(seed);
  std::vector<std::vector<double>> f(static_cast<std::size_t>(samples));
  for (auto& row : f) {
    for (const UncertainParameter& p : u) {
      double z;
      if (p.distribution == Distribution::kUniform) {
        z = rng.uniform(-1.0, 1.0);
      } else {
        do z = rng.normal();
        while (std::abs(z) > 3.0);
      }
      row.push_back(std::max(1e-3, 1.0 + p.spread * z));
    }
  }
  return f;
}

TuningProblem robust_problem(const TuningProblem& problem, const std::vector<UncertainParameter>& u, long samples,
                             std::uint64_t seed, const RobustObjective& objective) {
  const auto factors = draw_factors(u, samples, seed);
  TuningProblem out = problem;
  out.scenarios.clear();
  // Each constraint (the requirements among them) holds on every sample of its
  // scenario: scenario i's copies are i N .. i N + N - 1.
  out.constraints.clear();
  for (const Constraint& c : problem.constraints) {
    if (c.scenario < 0) {
      out.constraints.push_back(c);
      continue;
    }
    for (long s = 0; s < samples; ++s)
      out.constraints.push_back({c.metric, c.max, static_cast<int>(c.scenario * samples + s)});
  }
  out.samples = static_cast<int>(samples);
  out.robust = objective;
  for (const CostScenario& cs : problem.scenarios) {
    for (std::size_t s = 0; s < factors.size(); ++s) {
      out.sample_of.push_back(static_cast<int>(s));
      CostScenario c = cs;
      c.name = cs.name + "#" + std::to_string(s);
      c.weight = cs.weight / static_cast<double>(samples);
      for (std::size_t j = 0; j < u.size(); ++j) scale_parameter(c.scenario, u[j].name, factors[s][j]);
      out.scenarios.push_back(std::move(c));
    }
  }
  return out;
}

// ---------------------------------------------------------------- local

namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Thresholds of the Gauss-Newton report, relative to the largest eigenvalue
// sigma_max^2 of H = J^T J: below kPseudoInverseCut a direction is dropped from
// the pseudo-inverse; below kUnseen the fit cannot see it (a warning, and the
// gains along it have no standard error).
constexpr double kPseudoInverseCut = 1e-12;
constexpr double kUnseen = 1e-8;
// A tangent larger than this (residual units per unit of the coordinate, i.e.
// metres per decade of a gain) comes from a run that is not smooth at the scale
// of one step (saturation, chatter): Jets grow without bound there.
constexpr double kImplausibleTangent = 1e8;

std::string sci(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

}  // namespace

std::vector<std::vector<double>> gauss_newton_covariance(const std::vector<double>& jac, const std::vector<double>& r,
                                                         int p, double* s2_out) {
  const long m = static_cast<long>(r.size());
  const Eigen::MatrixXd J = Eigen::Map<const RowMajor>(jac.data(), m, p);
  const Eigen::VectorXd rv = Eigen::Map<const Eigen::VectorXd>(r.data(), m);
  const double s2 = m > p ? rv.squaredNorm() / static_cast<double>(m - p) : NAN;
  if (s2_out) *s2_out = s2;
  // From the SVD of J (a stable decomposition; squaring J into J^T J would
  // square its condition number): H^+ = V diag(1 / sigma^2) V^T over the
  // singular values above the cut.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  const double top = sv.size() ? sv[0] * sv[0] : 0.0;
  Eigen::VectorXd inv(sv.size());
  for (long i = 0; i < sv.size(); ++i) inv[i] = sv[i] * sv[i] > kPseudoInverseCut * top ? 1.0 / (sv[i] * sv[i]) : 0.0;
  const Eigen::MatrixXd C = s2 * svd.matrixV() * inv.asDiagonal() * svd.matrixV().transpose();
  std::vector<std::vector<double>> out(static_cast<std::size_t>(p), std::vector<double>(static_cast<std::size_t>(p)));
  for (int i = 0; i < p; ++i)
    for (int j = 0; j < p; ++j) out[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = C(i, j);
  return out;
}

GaussNewtonFit analyse_gauss_newton(const std::vector<double>& jac, const std::vector<double>& r, int p,
                                    const std::vector<std::string>& names) {
  GaussNewtonFit F;
  const std::size_t m = r.size(), np = static_cast<std::size_t>(p);
  auto unavailable = [&F](const std::string& why) {
    F.available = false;
    F.not_available = why;
    F.warnings.push_back("Gauss-Newton fit not available: " + why);
    return F;
  };
  if (p <= 0) return unavailable("no free gain with a logarithm (every free gain is 0 or negative)");
  if (m <= np) return unavailable(std::to_string(m) + " residuals for " + std::to_string(p) +
                                  " free gains: the residual variance needs more residuals than gains");
  double largest = 0, largest_r = 0;
  std::size_t bad = 0;
  for (double x : jac) {
    if (!std::isfinite(x)) ++bad;
    else largest = std::max(largest, std::abs(x));
  }
  for (double x : r) largest_r = std::max(largest_r, std::isfinite(x) ? std::abs(x) : INFINITY);
  if (!std::isfinite(largest_r)) return unavailable("a residual is not finite at these gains (the run diverged)");
  if (bad) return unavailable(std::to_string(bad) + " of the " + std::to_string(jac.size()) +
                              " Jacobian entries are not finite: the tangents overflow through saturated or "
                              "chattering runs; read the sweeps and the global indices instead");
  if (largest > kImplausibleTangent * std::max(1.0, largest_r))
    return unavailable("the tangents reach " + sci(largest) + " per decade of a gain while no residual exceeds " +
                       sci(largest_r) + ": the runs saturate or chatter, J is not smooth at the scale of one step "
                       "and forward-mode derivatives grow without bound there; read the sweeps and the global "
                       "indices instead");
  if (largest == 0) return unavailable("the Jacobian is zero: no free gain changes the tracking residuals at these gains");

  const Eigen::MatrixXd J = Eigen::Map<const RowMajor>(jac.data(), static_cast<long>(m), p);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();  // descending, >= 0
  const Eigen::MatrixXd V = svd.matrixV();
  const double top = sv[0] * sv[0];
  F.available = true;
  const auto C = gauss_newton_covariance(jac, r, p, &F.residual_variance);
  // Eigenvalues of H = sigma_i^2, ascending, with their unit eigenvectors (sign: largest component positive).
  std::vector<bool> seen(np, true);
  for (long k = p - 1; k >= 0; --k) {
    const double lambda = sv[k] * sv[k];
    std::vector<double> v(np);
    std::size_t big = 0;
    for (std::size_t j = 0; j < np; ++j) {
      v[j] = V(static_cast<long>(j), k);
      if (std::abs(v[j]) > std::abs(v[big])) big = j;
    }
    if (v[big] < 0)
      for (double& x : v) x = -x;
    F.eigenvalues.push_back(lambda);
    F.eigenvectors.push_back(v);
    if (lambda < kUnseen * top) {
      std::string combo;
      for (std::size_t j = 0; j < np; ++j)
        if (std::abs(v[j]) > 0.3) {
          combo += (combo.empty() ? "" : " ") + std::string(v[j] > 0 ? "+" : "-") + names[j];
          seen[j] = false;
        }
      F.warnings.push_back("the tracking fit does not determine the combination " + combo +
                           " of log10 gains (eigenvalue " + sci(lambda) + " of H, largest " + sci(top) +
                           "): their standard errors are not available");
    }
  }
  const double bottom = sv[p - 1] * sv[p - 1];
  F.condition_number = bottom > kPseudoInverseCut * top ? top / bottom : INFINITY;
  F.identifiable = seen;
  for (std::size_t i = 0; i < np; ++i)
    F.standard_error.push_back(seen[i] ? std::sqrt(std::max(0.0, C[i][i])) : NAN);
  F.correlation.assign(np, std::vector<double>(np, NAN));
  for (std::size_t i = 0; i < np; ++i)
    for (std::size_t j = 0; j < np; ++j) {
      const double d = F.standard_error[i] * F.standard_error[j];
      if (i == j && seen[i]) F.correlation[i][j] = 1.0;
      else if (d > 0) F.correlation[i][j] = std::clamp(C[i][j] / d, -1.0, 1.0);
    }
  for (std::size_t i = 0; i < np; ++i)
    for (std::size_t j = i + 1; j < np; ++j)
      if (std::abs(F.correlation[i][j]) > 0.9)
        F.warnings.push_back(names[i] + " and " + names[j] + " trade off: correlation " + sci(F.correlation[i][j]) +
                             " of their log10 estimates");
  return F;
}

// The Gauss-Newton fit of the tracking residuals into L (analyse_gauss_newton).
void gauss_newton_fit(const TuningProblem& problem, const SearchSpace& space, const Gains& g, LocalSensitivity& L) {
  // Gauss-Newton in log10 coordinates of the free gains (whatever the search
  // scale), at the gains as given (no clamping into the tuning bounds); a gain
  // that is not positive has no log and is left out of the fit.
  SearchSpace at;
  at.start = g;
  for (FreeGain f : space.free) {
    if (!(g[f.index] > 0)) continue;
    f.scale = GainScale::kLog;
    at.free.push_back(f);
  }
  const int p = at.dim();
  std::vector<double> x;
  for (const FreeGain& f : at.free) x.push_back(det::log10(g[f.index]));
  for (const FreeGain& f : at.free) L.fit_gains.emplace_back(Gains::kNames[static_cast<std::size_t>(f.index)]);
  std::vector<double> jac, rv;
  if (p > 0) {
    Jet6 xj[6];
    for (int j = 0; j < p; ++j) xj[j] = Jet6(x[static_cast<std::size_t>(j)], j);
    std::vector<Jet6> r;
    residuals(problem, at.gains(xj), r);
    for (const Jet6& ri : r) {
      rv.push_back(ri.a);
      for (int j = 0; j < p; ++j) jac.push_back(ri.v[j]);
    }
  }
  GaussNewtonFit F = analyse_gauss_newton(jac, rv, p, L.fit_gains);
  L.fit_available = F.available;
  L.fit_not_available = F.not_available;
  L.residual_variance = F.residual_variance;
  L.standard_error_log10 = F.standard_error;
  for (double se : F.standard_error) L.relative_standard_error.push_back(M_LN10 * se);
  L.correlation = std::move(F.correlation);
  L.eigenvalues = std::move(F.eigenvalues);
  L.eigenvectors = std::move(F.eigenvectors);
  L.condition_number = F.condition_number;
  L.warnings = std::move(F.warnings);
}

LocalSensitivity local_sensitivity(const TuningProblem& problem, const SearchSpace& space, const Gains& g) {
  LocalSensitivity L;
  GainsT<Jet6> gj;
  for (int i = 0; i < Gains::kSize; ++i) gj[i] = Jet6(g[i], i);
  const Evaluation<Jet6> e = evaluate(problem, gj);
  L.cost = e.cost.a;
  for (int i = 0; i < Gains::kSize; ++i) {
    L.gradient.push_back(e.cost.v[i]);
    L.elasticity.push_back(L.cost != 0 ? g[i] / L.cost * e.cost.v[i] : 0.0);
  }
  for (std::size_t s = 0; s < problem.scenarios.size(); ++s) {
    const CostScenario& cs = problem.scenarios[s];
    for (const CostTerm& t : cs.terms) {
      const auto v = metric_value(e.metrics[s], t.metric, cs.scenario.sim.duration, cs.scenario.sim.arrival_radius);
      if (!v) continue;
      LocalSensitivity::Term term{cs.name, metric_name(t.metric), v->a, {}, {}};
      for (int i = 0; i < Gains::kSize; ++i) {
        const double d = std::isfinite(v->v[i]) ? v->v[i] : 0.0;
        term.gradient.push_back(d);
        term.elasticity.push_back(v->a != 0 ? g[i] / v->a * d : 0.0);
      }
      L.terms.push_back(std::move(term));
    }
  }
  gauss_newton_fit(problem, space, g, L);
  return L;
}

// ---------------------------------------------------------------- derivative check

bool DerivativeCheck::all_agree() const {
  return std::all_of(agrees.begin(), agrees.end(), [](bool a) { return a; });
}

DerivativeCheck check_derivatives(const TuningProblem& problem, const Gains& g, const LocalSensitivity& L,
                                  double rel_step, const EvalContext& ctx) {
  DerivativeCheck D;
  D.rel_step = rel_step;
  std::vector<Gains> points;
  for (std::size_t idx = 0; idx < 2 * Gains::kSize; ++idx) {
    const int i = static_cast<int>(idx / 2);
    const double h = g[i] != 0 ? rel_step * std::abs(g[i]) : rel_step;
    points.push_back(g);
    points.back()[i] = g[i] + (idx % 2 == 0 ? h : -h);
  }
  const std::uint64_t fingerprint = ctx.journal ? problem_fingerprint(problem) : 0;
  std::vector<double> costs;
  for (const Evaluation<double>& e : journaled_evaluate_many(ctx, problem, fingerprint, points)) costs.push_back(e.cost);
  for (int i = 0; i < Gains::kSize; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double h = g[i] != 0 ? rel_step * std::abs(g[i]) : rel_step;
    const double fd = (costs[2 * k] - costs[2 * k + 1]) / (2 * h);
    const double ad = L.gradient[k];
    D.finite_difference.push_back(std::isfinite(fd) ? fd : 0.0);
    const double big = std::max(std::abs(fd), std::abs(ad));
    const bool close = std::isfinite(fd) && std::isfinite(ad) && std::abs(fd - ad) <= 0.5 * big + 1e-12 * (1 + L.cost);
    const bool tame = std::abs(L.elasticity[k]) <= 1e6;
    D.agrees.push_back(close && tame);
    if (!D.agrees.back()) {
      char buf[320];
      std::snprintf(buf, sizeof buf,
                    "dJ/d%s is not reliable at these gains: forward mode gives %.3g, a central difference (step %.0e "
                    "relative) %.3g; J is not smooth here (saturated or chattering runs): read the sweeps and the "
                    "global indices instead",
                    Gains::kNames[k], ad, rel_step, fd);
      D.warnings.emplace_back(buf);
    }
  }
  return D;
}

// ---------------------------------------------------------------- sweeps

std::vector<Sweep> one_at_a_time(const TuningProblem& problem, const Gains& g, const SensitivityOptions& o) {
  const int n = std::max(2, o.sweep_points);
  std::vector<double> t;
  for (int k = 0; k < n; ++k) t.push_back(-o.sweep_decades + 2.0 * o.sweep_decades * k / (n - 1));
  std::vector<Gains> points;
  for (std::size_t idx = 0; idx < static_cast<std::size_t>(Gains::kSize * n); ++idx) {
    const int i = static_cast<int>(idx) / n;
    points.push_back(g);
    points.back()[i] = g[i] * det::exp10(t[idx % static_cast<std::size_t>(n)]);
  }
  const std::vector<Evaluation<double>> evals = evaluate_many(o.context, problem, points);
  std::vector<Sweep> out;
  for (int i = 0; i < Gains::kSize; ++i) {
    Sweep s;
    s.gain = Gains::kNames[static_cast<std::size_t>(i)];
    for (int k = 0; k < n; ++k) {
      s.factor.push_back(det::exp10(t[static_cast<std::size_t>(k)]));
      s.value.push_back(g[i] * s.factor.back());
      const auto& e = evals[static_cast<std::size_t>(i * n + k)];
      s.cost.push_back(e.cost);
      s.evaluations.push_back(e);
    }
    out.push_back(std::move(s));
  }
  return out;
}

// ---------------------------------------------------------------- robustness

double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  auto ranks = [](const std::vector<double>& v) {
    std::vector<std::size_t> idx(v.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t i, std::size_t j) { return v[i] < v[j]; });
    std::vector<double> r(v.size());
    for (std::size_t k = 0; k < idx.size();) {
      std::size_t e = k;
      while (e + 1 < idx.size() && v[idx[e + 1]] == v[idx[k]]) ++e;
      for (std::size_t q = k; q <= e; ++q) r[idx[q]] = 0.5 * static_cast<double>(k + e);
      k = e + 1;
    }
    return r;
  };
  const auto ra = ranks(a), rb = ranks(b);
  const double n = static_cast<double>(a.size());
  const double ma = std::accumulate(ra.begin(), ra.end(), 0.0) / n, mb = std::accumulate(rb.begin(), rb.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

Robustness robustness(const TuningProblem& problem, const Gains& g, const SensitivityOptions& o) {
  Robustness R;
  const auto& u = o.uncertain;
  R.factors = draw_factors(u, o.samples, o.seed);
  R.nominal = evaluate(problem, g, o.context.chunks).cost;
  // Per sample: cost, diverged (0/1), missed an arrival (0/1). Through the
  // journal when a command has one (a resumed `sensitivity` or `tune --robust`
  // replays the samples it had), keyed by the perturbed problem and the gains.
  const std::size_t ns = R.factors.size();
  std::vector<TuningProblem> perturbed(ns, problem);
  std::vector<std::uint64_t> key(ns, 0);
  const std::array<double, Gains::kSize> x{g.K1, g.K2, g.K3, g.K4, g.KP_tau, g.KI_tau};
  std::vector<std::array<double, 3>> samples(ns);
  std::vector<const TuningProblem*> todo;
  std::vector<std::size_t> where;
  for (std::size_t s = 0; s < ns; ++s) {
    for (CostScenario& cs : perturbed[s].scenarios)
      for (std::size_t j = 0; j < u.size(); ++j) scale_parameter(cs.scenario, u[j].name, R.factors[s][j]);
    key[s] = o.context.journal ? problem_fingerprint(perturbed[s]) ^ 0x726f627573746e65ULL : 0;  // "robustne"
    std::vector<double> v;
    if (key[s] && journal_lookup(o.context.journal, key[s], x.data(), Gains::kSize, v) && v.size() == 3) {
      samples[s] = {v[0], v[1], v[2]};
    } else {
      todo.push_back(&perturbed[s]);
      where.push_back(s);
    }
  }
  // The samples' scenarios differ only in robot parameters, so they share batches.
  const std::vector<Evaluation<double>> evals = evaluate_many(o.context, todo, std::vector<Gains>(todo.size(), g));
  for (std::size_t k = 0; k < todo.size(); ++k) {
    const Evaluation<double>& e = evals[k];
    const TuningProblem& p = *todo[k];
    double missed = 0;
    for (std::size_t q = 0; q < p.scenarios.size(); ++q)
      if (std::holds_alternative<StationaryTarget>(p.scenarios[q].scenario.target) && !e.metrics[q].arrival_time) {
        missed = 1;
        break;
      }
    const std::array<double, 3> r{e.cost, e.diverged ? 1.0 : 0.0, missed};
    const std::size_t s = where[k];
    if (key[s]) journal_insert(o.context.journal, key[s], x.data(), Gains::kSize, {r[0], r[1], r[2]});
    samples[s] = r;
  }
  long diverged = 0, missed = 0;
  for (const auto& r : samples) {
    R.cost.push_back(r[0]);
    diverged += r[1] != 0;
    missed += r[2] != 0;
  }
  const double n = static_cast<double>(R.cost.size());
  R.diverged_fraction = static_cast<double>(diverged) / n;
  R.missed_arrival_fraction = static_cast<double>(missed) / n;
  R.mean = std::accumulate(R.cost.begin(), R.cost.end(), 0.0) / n;
  double ss = 0;
  for (double c : R.cost) ss += (c - R.mean) * (c - R.mean);
  R.stddev = R.cost.size() > 1 ? std::sqrt(ss / (n - 1)) : 0.0;
  std::vector<double> sorted = R.cost;
  std::sort(sorted.begin(), sorted.end());
  R.worst = sorted.back();
  for (double p : {0.05, 0.25, 0.5, 0.75, 0.95}) {
    // Linear interpolation between order statistics (type 7).
    const double h = (n - 1) * p;
    const std::size_t lo = static_cast<std::size_t>(std::floor(h));
    const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
    R.quantiles.push_back({p, sorted[lo] + (h - std::floor(h)) * (sorted[hi] - sorted[lo])});
  }
  const std::size_t tail = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil((1 - o.cvar_alpha) * n)));
  R.cvar = std::accumulate(sorted.end() - static_cast<long>(tail), sorted.end(), 0.0) / static_cast<double>(tail);
  for (std::size_t j = 0; j < u.size(); ++j) {
    std::vector<double> col;
    for (const auto& row : R.factors) col.push_back(row[j]);
    R.spearman.push_back(spearman(col, R.cost));
  }
  return R;
}

// ---------------------------------------------------------------- global

GlobalSensitivity global_sensitivity(const TuningProblem& problem, const SearchSpace& space,
                                     const SensitivityOptions& o) {
  GlobalSensitivity G;
  for (const FreeGain& f : space.free) G.gains.emplace_back(Gains::kNames[static_cast<std::size_t>(f.index)]);
  TuningProblem p = problem;
  if (o.global_scenario >= 0) {
    p.scenarios = {problem.scenarios[static_cast<std::size_t>(o.global_scenario)]};
    p.constraints.clear();
  }
  const std::vector<double> lo = space.lower(), hi = space.upper();
  const std::uint64_t fingerprint = o.context.journal ? problem_fingerprint(p) : 0;
  const BatchFunction f = [&](const std::vector<std::vector<double>>& us) {
    std::vector<Gains> gains;
    gains.reserve(us.size());
    for (const std::vector<double>& u : us) {
      std::vector<double> x(u.size());
      for (std::size_t j = 0; j < u.size(); ++j) x[j] = lo[j] + (hi[j] - lo[j]) * u[j];
      gains.push_back(space.gains(x));
    }
    // ln J: over the whole box the cost spans orders of magnitude (saturating and
    // diverging corners), and variance-based indices of J itself would be those corners'.
    const std::vector<Evaluation<double>> e = journaled_evaluate_many(o.context, p, fingerprint, gains);
    std::vector<double> y(e.size());
    for (std::size_t k = 0; k < e.size(); ++k) y[k] = det::log(std::max(e[k].cost, 1e-300));
    return y;
  };
  G.sobol = sobol_indices(f, space.dim(), o.sobol);
  G.morris = morris_effects(f, space.dim(), o.morris);
  return G;
}

}  // namespace ddtune
