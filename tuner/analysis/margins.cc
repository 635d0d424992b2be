#include "core/base/detmath.h"
#include "tuner/analysis/margins.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace ddtune {

namespace {

bool passes(const TuningProblem& p, const std::vector<Requirement>& reqs, const Gains& g) {
  return all_pass(check_requirements(p, reqs, evaluate(p, g)));
}

// The first deployment of the problem (they agree but for their noise streams).
const Deployment* first_deployment(const TuningProblem& p) {
  for (const CostScenario& cs : p.scenarios)
    if (cs.scenario.deployment) return &*cs.scenario.deployment;
  return nullptr;
}

double smallest_dt(const TuningProblem& p) {
  double dt = INFINITY;
  for (const CostScenario& cs : p.scenarios) dt = std::min(dt, cs.scenario.sim.dt);
  return dt;
}

Gains scaled(const Gains& g, double c) {
  Gains out = g;
  for (int i = 0; i < Gains::kSize; ++i) out[i] = g[i] * c;
  return out;
}

std::uint64_t splitmix(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

std::uint64_t noise_seed(std::uint64_t base, std::size_t index) {
  return splitmix(splitmix(base) ^ (0x5851f42d4c957f2dULL * (static_cast<std::uint64_t>(index) + 1)));
}

std::optional<TuningProblem> with_latency(const TuningProblem& p, double latency_s) {
  TuningProblem q = p;
  for (CostScenario& cs : q.scenarios) {
    if (!cs.scenario.deployment) continue;
    cs.scenario.deployment->latency_s = latency_s;
    if (validate(*cs.scenario.deployment, cs.scenario.sim)) return std::nullopt;
  }
  return q;
}

std::optional<TuningProblem> with_rate(const TuningProblem& p, double rate_hz) {
  TuningProblem q = p;
  for (CostScenario& cs : q.scenarios) {
    if (!cs.scenario.deployment) continue;
    Deployment d = *cs.scenario.deployment;
    const double periods = d.latency_s * d.rate_hz;
    d.rate_hz = rate_hz;
    d.latency_s = periods / rate_hz;
    // The latency rounded to whole steps (a period is a whole number of them
    // when the rate fits; a fraction of a period may not be).
    d.latency_s = std::round(d.latency_s / cs.scenario.sim.dt) * cs.scenario.sim.dt;
    if (validate(d, cs.scenario.sim)) return std::nullopt;
    cs.scenario = deployed(cs.scenario, d);
  }
  return q;
}

TuningProblem with_noise_seeds(const TuningProblem& p, std::uint64_t base) {
  TuningProblem q = p;
  for (std::size_t s = 0; s < q.scenarios.size(); ++s)
    if (q.scenarios[s].scenario.deployment) q.scenarios[s].scenario.deployment->seed = noise_seed(base, s);
  return q;
}

namespace {

// The latency margin into m: every whole step from the deployment's latency
// up, to the first failure, and the check at twice the latency.
void latency_margin(const TuningProblem& p, const std::vector<Requirement>& reqs, const Gains& g,
                    const Deployment& dep, bool nominal, double dt, Margins& m) {
  const Deployment* d = &dep;
  // Every whole step from the deployment's latency up, to the first failure
  // (at most 8 times the latency, at least one period, and 62 periods): the
  // margin is a latency up to which every latency passes.
  m.latency_s = d->latency_s;
  const double period = 1.0 / d->rate_hz;
  const long first = std::lround(d->latency_s / dt);
  const long last = std::min(std::lround(8.0 * std::max(d->latency_s, period) / dt),
                             std::lround(static_cast<double>(kMaxLatencyPeriods) * period / dt));
  for (long k = first; k <= last; ++k) {
    const double L = static_cast<double>(k) * dt;
    const auto q = with_latency(p, L);
    if (!q) break;
    const bool ok = k == first ? nominal : passes(*q, reqs, g);
    m.latencies.push_back({L, ok});
    if (!ok) break;
    m.delay_margin_s = L;
  }
  // The margin requirement's own check: twice the latency (one period when there is none).
  const double twice = std::round(kDelayMarginFactor * std::max(d->latency_s, 0.5 * period) / dt) * dt;
  if (m.delay_margin_s && *m.delay_margin_s >= twice - 1e-12) {
    m.passes_at_twice_latency = true;
  } else if (const auto q = with_latency(p, twice)) {
    m.passes_at_twice_latency = passes(*q, reqs, g);
  }
  m.twice_latency_s = twice;
}

}  // namespace

Margins deployment_margins(const TuningProblem& p, const std::vector<Requirement>& reqs, const Gains& g,
                           const MarginOptions& o) {
  Margins m;
  const Deployment* d = first_deployment(p);
  m.deployed = d != nullptr;
  const bool nominal = passes(p, reqs, g);
  const double dt = smallest_dt(p);

  if (d && o.latency) latency_margin(p, reqs, g, *d, nominal, dt, m);

  if (d && o.rate) {
    // From the deployment's rate down: a faster loop is not a margin (it reads
    // the noise more often), a slower one is.
    std::vector<double> grid = {d->rate_hz};
    for (double r : {500.0, 200.0, 100.0, 50.0, 20.0, 10.0})
      if (r < d->rate_hz * (1 - 1e-9)) grid.push_back(r);
    for (double r : grid) {
      const auto q = with_rate(p, r);
      if (!q) continue;
      const bool ok = r == d->rate_hz ? nominal : passes(*q, reqs, g);
      m.rates.push_back({r, ok});
      if (!ok) break;
      m.lowest_passing_rate_hz = r;
    }
  }

  if (o.gain && nominal) {
    auto scan = [&](const std::vector<double>& factors) -> double {
      double last = 1.0, fail = -1;
      for (double c : factors) {
        const bool ok = passes(p, reqs, scaled(g, c));
        m.scales.push_back({c, ok});
        if (!ok) {
          fail = c;
          break;
        }
        last = c;
      }
      if (fail < 0) return last;
      // Bisect the factor (geometrically) to 1 %.
      double a = last, b = fail;
      while (std::abs(det::log(b / a)) > 0.01) {
        const double mid = std::sqrt(a * b);
        const bool ok = passes(p, reqs, scaled(g, mid));
        m.scales.push_back({mid, ok});
        (ok ? a : b) = mid;
      }
      return a;
    };
    m.gain_margin_up = scan({1.25, 1.5, 2.0, 3.0, 4.0});
    m.gain_margin_down = scan({0.8, 0.67, 0.5, 0.33, 0.25});
  }

  if (d && o.noise_seeds > 0) {
    m.noise_seeds = o.noise_seeds;
    for (int k = 0; k < o.noise_seeds; ++k)
      m.noise_seeds_passing += passes(with_noise_seeds(p, noise_seed(o.seed, 1000 + static_cast<std::size_t>(k))), reqs, g);
  }
  return m;
}

bool margins_pass(const Margins& m) {
  if (!m.deployed) return true;
  return m.noise_seeds_passing == m.noise_seeds && m.passes_at_twice_latency;
}

nlohmann::ordered_json to_json(const Margins& m) {
  using J = nlohmann::ordered_json;
  auto opt = [](const std::optional<double>& x) { return x ? J(*x) : J(nullptr); };
  auto pairs = [](const std::vector<std::pair<double, bool>>& v, const char* key) {
    J a = J::array();
    for (const auto& [x, ok] : v) a.push_back({{key, x}, {"pass", ok}});
    return a;
  };
  J j;
  j["deployed"] = m.deployed;
  j["pass"] = margins_pass(m);
  if (m.deployed) {
    j["latency_s"] = m.latency_s;
    j["delay_margin_s"] = opt(m.delay_margin_s);
    j["twice_latency_s"] = m.twice_latency_s;
    j["passes_at_twice_latency"] = m.passes_at_twice_latency;
    j["latencies_checked"] = pairs(m.latencies, "latency_s");
    j["lowest_passing_rate_hz"] = opt(m.lowest_passing_rate_hz);
    j["rates_checked"] = pairs(m.rates, "rate_hz");
    j["noise_seeds"] = m.noise_seeds;
    j["noise_seeds_passing"] = m.noise_seeds_passing;
  }
  j["gain_margin_up"] = opt(m.gain_margin_up);
  j["gain_margin_down"] = opt(m.gain_margin_down);
  j["scales_checked"] = pairs(m.scales, "factor");
  return j;
}

std::optional<TuningProblem> with_step(const TuningProblem& p, int factor) {
  if (factor < 1) return std::nullopt;
  TuningProblem q = p;
  for (CostScenario& cs : q.scenarios) {
    SimOptions& sim = cs.scenario.sim;
    sim.dt /= factor;
    sim.output_every *= factor;  // the same trajectory rows (metrics do not depend on them)
    if (cs.scenario.deployment && validate(*cs.scenario.deployment, sim)) return std::nullopt;
  }
  return q;
}

StepCheck step_check(const TuningProblem& p, const std::vector<Requirement>& reqs, const Gains& g, int factor) {
  StepCheck c;
  c.factor = factor;
  c.dt = smallest_dt(p);
  c.fine_dt = c.dt / factor;
  const std::optional<TuningProblem> fine = with_step(p, factor);
  const Evaluation<double> e = evaluate(p, g);
  const std::vector<RequirementResult> r = check_requirements(p, reqs, e);
  c.cost = e.cost;
  c.requirements_pass = all_pass(r);
  if (!fine) {
    c.resolved = false;
    c.moved.push_back("a deployment cannot take dt / " + std::to_string(factor));
    return c;
  }
  const Evaluation<double> f = evaluate(*fine, g);
  const std::vector<RequirementResult> rf = check_requirements(*fine, reqs, f);
  c.fine_cost = f.cost;
  c.fine_requirements_pass = all_pass(rf);
  c.relative_change = (f.cost - e.cost) / std::max(std::abs(f.cost), 1e-12);
  char buf[256];
  if (!(std::abs(c.relative_change) <= kStepCostTolerance)) {
    std::snprintf(buf, sizeof buf, "cost %.6g at dt, %.6g at dt / %d (%+.1f %%)", e.cost, f.cost, factor,
                  100 * c.relative_change);
    c.moved.emplace_back(buf);
  }
  for (std::size_t i = 0; i < r.size() && i < rf.size(); ++i)
    if (r[i].pass != rf[i].pass)
      c.moved.push_back(r[i].scenario + " " + r[i].metric + " " + (r[i].pass ? "passes" : "fails") + " at dt, " +
                        (rf[i].pass ? "passes" : "fails") + " at dt / " + std::to_string(factor));
  for (std::size_t s = 0; s < p.scenarios.size() && s < e.metrics.size() && s < f.metrics.size(); ++s) {
    const SimOptions& sim = p.scenarios[s].scenario.sim;
    for (const MetricId id : {MetricId::kControlEffort}) {
      const auto a = metric_value(e.metrics[s], id, sim.duration, sim.arrival_radius);
      const auto b = metric_value(f.metrics[s], id, sim.duration, sim.arrival_radius);
      if (!a || !b) continue;
      const double rel = (*a - *b) / std::max(std::abs(*b), 1e-9);
      if (std::abs(rel) > kStepMetricTolerance) {
        std::snprintf(buf, sizeof buf, "%s %s %.4g at dt, %.4g at dt / %d (%+.0f %%)",
                      p.scenarios[s].name.c_str(), metric_name(id), *a, *b, factor, 100 * rel);
        c.moved.emplace_back(buf);
      }
    }
  }
  c.resolved = c.moved.empty();
  return c;
}

nlohmann::ordered_json to_json(const StepCheck& s) {
  nlohmann::ordered_json j;
  j["dt"] = s.dt;
  j["fine_dt"] = s.fine_dt;
  j["cost"] = s.cost;
  j["fine_cost"] = s.fine_cost;
  j["relative_change"] = std::isfinite(s.relative_change) ? nlohmann::ordered_json(s.relative_change)
                                                          : nlohmann::ordered_json(nullptr);
  j["requirements_pass"] = s.requirements_pass;
  j["fine_requirements_pass"] = s.fine_requirements_pass;
  j["resolved"] = s.resolved;
  j["moved"] = s.moved;
  return j;
}

std::string describe_step_check(const StepCheck& s) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "dt %g ms against %g ms: cost %.6g against %.6g (%+.2f %%), requirements %s", 1e3 * s.dt,
                1e3 * s.fine_dt, s.cost, s.fine_cost, 100 * s.relative_change,
                s.requirements_pass == s.fine_requirements_pass ? "alike" : "differ");
  std::string out = buf;
  if (s.resolved) return out + "; resolved";
  out += "; NOT RESOLVED:";
  for (std::size_t i = 0; i < s.moved.size(); ++i) out += (i ? "; " : " ") + s.moved[i];
  return out;
}

std::string describe_margins(const Margins& m) {
  char buf[400];
  std::string out;
  if (m.deployed) {
    if (m.delay_margin_s)
      std::snprintf(buf, sizeof buf, "every latency up to %g ms passes (the deployment's: %g ms)", 1e3 * *m.delay_margin_s,
                    1e3 * m.latency_s);
    else
      std::snprintf(buf, sizeof buf, "fails at its own %g ms latency", 1e3 * m.latency_s);
    out += buf;
    std::snprintf(buf, sizeof buf, ", %s at twice the latency (%g ms)", m.passes_at_twice_latency ? "passes" : "FAILS",
                  1e3 * m.twice_latency_s);
    out += buf;
    if (m.lowest_passing_rate_hz)
      std::snprintf(buf, sizeof buf, ", passes down to %g Hz", *m.lowest_passing_rate_hz);
    else
      std::snprintf(buf, sizeof buf, ", fails at every rate checked");
    out += buf;
    std::snprintf(buf, sizeof buf, ", %d of %d fresh noise seeds pass", m.noise_seeds_passing, m.noise_seeds);
    out += buf;
  }
  if (m.gain_margin_up && m.gain_margin_down) {
    std::snprintf(buf, sizeof buf, "%sall six gains x%.3g to x%.3g pass", out.empty() ? "" : ", ", *m.gain_margin_down,
                  *m.gain_margin_up);
    out += buf;
  }
  return out;
}

}  // namespace ddtune
