#include "tuner/search/pareto.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>

#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/algorithms/nspso.hpp>
#include <pagmo/batch_evaluators/member_bfe.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/utils/hypervolume.hpp>

#include "tuner/eval/batch.h"
#include "tuner/search/tuner.h"

namespace ddtune {

std::vector<ParetoObjective> default_pareto_objectives() {
  return {{"tracking", MetricId::kRmsError, ParetoObjective::kMean},
          {"effort", MetricId::kControlEffort, ParetoObjective::kMean},
          {"saturation", MetricId::kSaturationFraction, ParetoObjective::kMean}};
}

const std::vector<std::string>& pareto_algorithms() {
  static const std::vector<std::string> a = {"nsga2", "nspso"};
  return a;
}

bool dominates(const std::vector<double>& a, const std::vector<double>& b) {
  bool better = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] > b[i]) return false;
    if (a[i] < b[i]) better = true;
  }
  return better;
}

std::vector<std::size_t> non_dominated(const std::vector<std::vector<double>>& f) {
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < f.size(); ++i) {
    bool out = false;
    for (std::size_t j = 0; j < f.size() && !out; ++j)
      out = j != i && (dominates(f[j], f[i]) || (j < i && f[j] == f[i]));
    if (!out) keep.push_back(i);
  }
  return keep;
}

double hypervolume(const std::vector<std::vector<double>>& points, const std::vector<double>& ref) {
  std::vector<pagmo::vector_double> inside;
  for (const auto& p : points) {
    bool below = true;
    for (std::size_t i = 0; i < p.size(); ++i) below = below && p[i] < ref[i];
    if (below) inside.push_back(p);
  }
  if (inside.empty()) return 0.0;
  if (inside.size() == 1) {
    double v = 1;
    for (std::size_t i = 0; i < ref.size(); ++i) v *= ref[i] - inside[0][i];
    return v;
  }
  return pagmo::hypervolume(inside, false).compute(ref);
}

namespace {

// Objectives normalised over the front: 0 at the front's best, 1 at its worst
// (0 for an objective constant over the front).
std::vector<std::vector<double>> normalised(const std::vector<std::vector<double>>& front) {
  std::vector<std::vector<double>> n = front;
  if (front.empty()) return n;
  for (std::size_t i = 0; i < front[0].size(); ++i) {
    double lo = front[0][i], hi = front[0][i];
    for (const auto& p : front) lo = std::min(lo, p[i]), hi = std::max(hi, p[i]);
    for (auto& p : n) p[i] = hi > lo ? (p[i] - lo) / (hi - lo) : 0.0;
  }
  return n;
}

std::size_t argmin_weighted(const std::vector<std::vector<double>>& front, const std::vector<double>& w) {
  const auto n = normalised(front);
  std::size_t best = 0;
  double best_v = INFINITY;
  for (std::size_t k = 0; k < n.size(); ++k) {
    double v = 0;
    for (std::size_t i = 0; i < n[k].size(); ++i) v += (w.empty() ? 1.0 : w[i]) * n[k][i];
    if (v < best_v) best_v = v, best = k;
  }
  return best;
}

}  // namespace

std::size_t knee_point(const std::vector<std::vector<double>>& front) { return argmin_weighted(front, {}); }

std::size_t weighted_point(const std::vector<std::vector<double>>& front, const std::vector<double>& weights) {
  return argmin_weighted(front, weights);
}

std::vector<double> pareto_objectives(const TuningProblem& p, const ParetoOptions& o, const Evaluation<double>& e) {
  std::vector<double> f(o.objectives.size(), 0.0);
  for (std::size_t s = 0; s < p.scenarios.size(); ++s) {
    if (!e.status[s].diverged) continue;
    const double done = static_cast<double>(e.status[s].steps_done) /
                        static_cast<double>(std::max(1L, p.scenarios[s].scenario.sim.steps()));
    std::fill(f.begin(), f.end(), kDivergedObjective * (2.0 - done));
    return f;
  }
  for (std::size_t i = 0; i < o.objectives.size(); ++i) {
    const ParetoObjective& ob = o.objectives[i];
    double sum = 0, wsum = 0, mx = 0;
    for (std::size_t s = 0; s < p.scenarios.size(); ++s) {
      const CostScenario& cs = p.scenarios[s];
      const auto v = metric_value(e.metrics[s], ob.metric, cs.scenario.sim.duration, cs.scenario.sim.arrival_radius);
      if (!v) continue;
      sum += cs.weight * *v;
      wsum += cs.weight;
      mx = std::max(mx, *v);
    }
    f[i] = ob.aggregate == ParetoObjective::kMax ? mx : (wsum > 0 ? sum / wsum : 0.0);
  }
  if (o.constraints) {
    double pen = 0;
    for (double g : e.constraints) pen += g > 0 ? g * g : 0.0;
    for (double& x : f) x += Objective::kPenaltyWeight * pen;
  }
  for (double& x : f)
    if (!std::isfinite(x)) x = 2 * kDivergedObjective;
  return f;
}

namespace {

struct Context {
  PointObjectives f;
  std::vector<double> lower, upper;
  std::size_t nobj;
  BatchObjectives fb;  ///< the whole population at once, when set
};

// The pagmo user-defined problem: fitness one by one, batch_fitness through batch_map.
struct Udp {
  std::shared_ptr<const Context> ctx;
  pagmo::vector_double fitness(const pagmo::vector_double& x) const { return ctx->f(x); }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const { return {ctx->lower, ctx->upper}; }
  pagmo::vector_double::size_type get_nobj() const { return ctx->nobj; }
  pagmo::vector_double batch_fitness(const pagmo::vector_double& dvs) const {
    const std::size_t dim = ctx->lower.size();
    const std::size_t n = dvs.size() / dim;
    std::vector<std::vector<double>> xs(n);
    for (std::size_t i = 0; i < n; ++i)
      xs[i].assign(dvs.begin() + static_cast<long>(i * dim), dvs.begin() + static_cast<long>((i + 1) * dim));
    const std::vector<std::vector<double>> results =
        ctx->fb ? ctx->fb(xs) : batch_map(n, [&](std::size_t i) { return ctx->f(xs[i]); });
    pagmo::vector_double out;
    out.reserve(n * ctx->nobj);
    for (const auto& r : results) out.insert(out.end(), r.begin(), r.end());
    return out;
  }
  std::string get_name() const { return "ddtune pareto"; }
};

void check_search_options(const ParetoOptions& o, std::size_t nobj) {
  if (nobj < 2) throw std::invalid_argument("a Pareto search needs at least two objectives");
  if (std::find(pareto_algorithms().begin(), pareto_algorithms().end(), o.algorithm) == pareto_algorithms().end())
    throw std::invalid_argument("unknown algorithm " + o.algorithm);
  if (o.population < 8 || (o.algorithm == "nsga2" && o.population % 4 != 0))
    throw std::invalid_argument("population must be at least 8 (and a multiple of 4 for nsga2)");
  if (o.generations < 1) throw std::invalid_argument("generations must be at least 1");
  if (!o.weights.empty() && o.weights.size() != nobj) throw std::invalid_argument("one weight per objective");
  if (!o.reference.empty() && o.reference.size() != nobj)
    throw std::invalid_argument("one reference value per objective");
}

// The hypervolume's reference point when none is given: beyond the initial
// population's worst value of each objective (runs that diverged left out,
// unless all did) by a tenth of its range.
std::vector<double> initial_reference(const pagmo::population& pop, std::size_t nobj) {
  std::vector<double> reference;
  reference.assign(nobj, 0.0);
  for (std::size_t i = 0; i < nobj; ++i) {
    double lo = INFINITY, hi = -INFINITY;
    for (const auto& fx : pop.get_f())
      if (fx[i] < kDivergedObjective) lo = std::min(lo, fx[i]), hi = std::max(hi, fx[i]);
    if (!(hi >= lo)) {  // every run diverged: the whole initial range
      for (const auto& fx : pop.get_f()) lo = std::min(lo, fx[i]), hi = std::max(hi, fx[i]);
    }
    double pad = 0.1 * (hi - lo);
    if (pad == 0) pad = hi != 0 ? 0.1 * std::abs(hi) : 1.0;
    reference[i] = hi + pad;
  }
  return reference;
}

unsigned pagmo_seed(std::uint64_t s) { return static_cast<unsigned>(s ^ (s >> 32)); }

}  // namespace

ParetoResult pareto_search(const PointObjectives& f, const std::vector<double>& lower,
                           const std::vector<double>& upper, std::size_t nobj, const ParetoOptions& o,
                           const BatchObjectives& fb) {
  check_search_options(o, nobj);

  auto ctx = std::make_shared<Context>(Context{f, lower, upper, nobj, fb});
  pagmo::problem prob{Udp{ctx}};
  const pagmo::bfe bfe{pagmo::member_bfe{}};
  const unsigned seed = pagmo_seed(o.seed);
  pagmo::population pop(prob, bfe, static_cast<pagmo::population::size_type>(o.population), seed);
  pagmo::algorithm algo;
  if (o.algorithm == "nsga2") {
    pagmo::nsga2 a(1u, 0.95, 10., 0.01, 50., seed + 1);
    a.set_bfe(bfe);
    algo = pagmo::algorithm{a};
  } else {
    // memory = true: velocities and the archive carry over between the
    // one-generation evolve calls, as in one long run.
    pagmo::nspso a(1u, 0.6, 2.0, 2.0, 1.0, 0.5, 60u, "crowding distance", true, seed + 1);
    a.set_bfe(bfe);
    algo = pagmo::algorithm{a};
  }

  ParetoResult r;
  std::vector<ParetoPoint> archive;
  auto merge = [&] {
    std::vector<ParetoPoint> all = archive;
    for (std::size_t i = 0; i < pop.size(); ++i) all.push_back({pop.get_x()[i], pop.get_f()[i]});
    std::vector<std::vector<double>> fs;
    for (const auto& p : all) fs.push_back(p.f);
    archive.clear();
    for (std::size_t i : non_dominated(fs)) archive.push_back(all[i]);
  };
  merge();
  if (!o.reference.empty()) {
    r.reference = o.reference;
  } else {
    r.reference = initial_reference(pop, nobj);
  }
  auto record = [&](long gen) {
    std::vector<std::vector<double>> fs;
    for (const auto& p : archive) fs.push_back(p.f);
    r.history.push_back({gen, static_cast<long>(pop.get_problem().get_fevals()), hypervolume(fs, r.reference),
                         archive.size()});
  };
  record(0);
  for (long g = 1; g <= o.generations; ++g) {
    pop = algo.evolve(pop);
    merge();
    record(g);
  }
  std::sort(archive.begin(), archive.end(), [](const ParetoPoint& a, const ParetoPoint& b) { return a.f < b.f; });
  r.front = archive;
  r.evaluations = static_cast<long>(pop.get_problem().get_fevals());
  std::vector<std::vector<double>> fs;
  for (const auto& p : r.front) fs.push_back(p.f);
  r.knee = knee_point(fs);
  r.weighted = weighted_point(fs, o.weights);
  return r;
}

ParetoResult pareto_search(const TuningProblem& p, const SearchSpace& space, const ParetoOptions& o) {
  const PointObjectives f = [&p, &space, &o](const std::vector<double>& x) {
    return pareto_objectives(p, o, evaluate(p, space.gains(x), o.context.chunks));
  };
  // A population at once: its rollouts share SIMD lanes (evaluate_many), the
  // same bits as f point by point.
  const BatchObjectives fb = [&p, &space, &o](const std::vector<std::vector<double>>& xs) {
    std::vector<Gains> gains;
    for (const auto& x : xs) gains.push_back(space.gains(x));
    std::vector<std::vector<double>> out;
    for (const Evaluation<double>& e : evaluate_many(o.context, p, gains)) out.push_back(pareto_objectives(p, o, e));
    return out;
  };
  return pareto_search(f, space.lower(), space.upper(), o.objectives.size(), o, fb);
}

}  // namespace ddtune
