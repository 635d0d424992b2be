#include "tuner/search/ceres_tuner.h"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <cmath>

#include "tuner/eval/jet.h"
#include "tuner/eval/journal.h"

namespace ddtune {
namespace {


// The whole problem as one residual block over the free search coordinates.
class TrackingCost final : public ceres::CostFunction {
 public:
  TrackingCost(Objective& obj, long budget) : obj_(obj), budget_(budget) {
    set_num_residuals(static_cast<int>(residual_count(obj.problem())));
    mutable_parameter_block_sizes()->push_back(obj.space().dim());
  }

  bool Evaluate(double const* const* parameters, double* residual_out, double** jacobians) const override {
    const double* x = parameters[0];
    const int n = obj_.space().dim();
    // Past the budget the evaluation fails; Ceres treats that as a failed step and stops soon.
    const long charge = jacobians && jacobians[0] ? 1 + n : 1;
    if (obj_.evaluations() + charge > budget_ || obj_.stopped()) return false;
    const std::size_t m = static_cast<std::size_t>(num_residuals());
    double cost = 0;
    const bool with_jacobian = jacobians && jacobians[0];
    // Journal record: cost, the m residuals, then (with the Jacobian) its m x n entries.
    Journal* journal = obj_.context().journal;
    const std::uint64_t key =
        journal ? problem_fingerprint(obj_.problem()) ^ space_fingerprint(obj_.space(), with_jacobian ? 4 : 3) : 0;
    const std::size_t values = 1 + m + (with_jacobian ? m * static_cast<std::size_t>(n) : 0);
    std::vector<double> memo;
    if (key && journal_lookup(journal, key, x, n, memo) && memo.size() == values) {
      cost = memo[0];
      std::copy(memo.begin() + 1, memo.begin() + 1 + static_cast<long>(m), residual_out);
      if (with_jacobian) std::copy(memo.begin() + 1 + static_cast<long>(m), memo.end(), jacobians[0]);
    } else if (with_jacobian) {
      Jet6 xj[6];
      for (int j = 0; j < n; ++j) xj[j] = Jet6(x[j], j);
      std::vector<Jet6> r;
      residuals(obj_.problem(), obj_.space().gains(xj), r, &cost);
      for (std::size_t i = 0; i < m; ++i) {
        residual_out[i] = r[i].a;
        for (int j = 0; j < n; ++j) jacobians[0][i * n + j] = std::isfinite(r[i].v[j]) ? r[i].v[j] : 0.0;
      }
    } else {
      std::vector<double> r;
      residuals(obj_.problem(), obj_.space().gains(x), r, &cost);
      std::copy(r.begin(), r.end(), residual_out);
    }
    if (key && memo.size() != values) {
      memo.assign(1, cost);
      memo.insert(memo.end(), residual_out, residual_out + m);
      if (with_jacobian) memo.insert(memo.end(), jacobians[0], jacobians[0] + m * static_cast<std::size_t>(n));
      journal_insert(journal, key, x, n, memo);
    }
    // Constraints are not part of the least-squares model; the merit recorded
    // for the comparison still charges them (evaluated by the summary).
    obj_.record(x, cost, 0.0, 0.0, with_jacobian ? 1 + n : 1);
    return true;
  }

 private:
  Objective& obj_;
  long budget_;
};

// Ends the solve at the next iteration once a callback asked to stop.
class StopCallback final : public ceres::IterationCallback {
 public:
  explicit StopCallback(const Objective& obj) : obj_(obj) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return obj_.stopped() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  const Objective& obj_;
};

}  // namespace

TuneSummary run_ceres(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options) {
  Objective obj(problem, space, options.context, options.monitor);
  std::vector<double> x = space.coordinates(space.start);
  ceres::Problem cp;
  cp.AddResidualBlock(new TrackingCost(obj, options.budget), nullptr, x.data());
  const std::vector<double> lo = space.lower(), hi = space.upper();
  for (int j = 0; j < space.dim(); ++j) {
    cp.SetParameterLowerBound(x.data(), j, lo[static_cast<std::size_t>(j)]);
    cp.SetParameterUpperBound(x.data(), j, hi[static_cast<std::size_t>(j)]);
  }
  ceres::Solver::Options so;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = static_cast<int>(std::max(1L, options.budget));
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.function_tolerance = 1e-10;
  so.parameter_tolerance = options.xtol_rel;
  StopCallback stop(obj);
  so.callbacks.push_back(&stop);
  ceres::Solver::Summary cs;
  FLAGS_minloglevel = google::GLOG_FATAL;  // a budget stop logs an ERROR; it is reported in details instead
  ceres::Solve(so, &cp, &cs);
  TuneSummary s = obj.summary("ceres");
  s.details = {{"brief_report", cs.BriefReport()},
               {"termination", ceres::TerminationTypeToString(cs.termination_type)},
               {"iterations", static_cast<int>(cs.iterations.size())},
               {"initial_least_squares_cost", cs.initial_cost},
               {"final_least_squares_cost", cs.final_cost},
               {"residuals", static_cast<long>(residual_count(problem))},
               {"budget_exhausted", obj.evaluations() + 1 + space.dim() > options.budget}};
  return s;
}

}  // namespace ddtune
