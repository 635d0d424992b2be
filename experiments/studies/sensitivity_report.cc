#include "experiments/studies/sensitivity_report.h"

#include <algorithm>
#include <cmath>

#include <cstdio>

#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "experiments/io/provenance.h"
#include "experiments/report/figures.h"
#include "experiments/report/reports.h"

namespace ddtune {

using nlohmann::json;
using nlohmann::ordered_json;

Gains gains_from_tuning_json(const std::filesystem::path& path, const Gains& fallback) {
  const json j = read_json_file(path);
  // Errors inside the file name the file as well as the pointer.
  try {
    // A tuning.json (or tuned_config.json) has "gains"; a staircase.json has "final_gains".
    const char* key = j.is_object() && !j.contains("gains") && j.contains("final_gains") ? "final_gains" : "gains";
    if (!j.is_object() || !j.contains(key)) throw ConfigError("/gains", "required key is missing");
    const StrictObject g(j.at(key), std::string("/") + key);
    Gains out = fallback;
    for (int i = 0; i < Gains::kSize; ++i) out[i] = g.number(Gains::kNames[static_cast<std::size_t>(i)]);
    g.finish();
    return out;
  } catch (const ConfigError& e) {
    throw ConfigError(path.string() + ": " + e.where(), e.message());
  }
}

namespace {

ordered_json by_gain(const std::vector<double>& v) {
  ordered_json j;
  for (std::size_t i = 0; i < v.size(); ++i) j[Gains::kNames[i]] = v[i];
  return j;
}

// Tornado of elasticities, sorted by magnitude, the largest at the top.
void tornado_figure(const ordered_json& j, const std::filesystem::path& out) {
  std::vector<std::pair<std::string, double>> el;
  for (auto it = j.at("local").at("elasticity").begin(); it != j.at("local").at("elasticity").end(); ++it)
    if (it.value().is_number()) el.emplace_back(it.key(), it.value().get<double>());  // null: not available
  std::stable_sort(el.begin(), el.end(),
                   [](const auto& a, const auto& b) { return std::abs(a.second) < std::abs(b.second); });
  std::string dat;
  int row = 0;
  for (const auto& e : el) dat += std::to_string(row++) + " " + e.first + " " + format_double(e.second) + "\n";
  write_file_atomic(out / "sensitivity_elasticity.dat", dat);
  std::string s = "set terminal pngcairo size 800,500 font 'Sans,11'\nset output 'sensitivity_tornado.png'\n"
                  "set termoption noenhanced\nset grid x\nset style fill solid 0.7\nunset key\n"
                  "set title 'Local elasticities d ln J / d ln k at the analysed gains (by magnitude)'\n"
                  "set xlabel 'elasticity'\nset ytics nomirror\nset yrange [-0.7:5.7]\n";
  if (el.empty()) {  // every derivative contradicted by its central difference: say so, draw no bars
    s += "set label 1 'not available: the forward-mode derivatives disagree with central differences\\n"
         "(saturated or chattering runs; sensitivity.json, local.not_available)' at graph 0.5,0.5 center\n"
         "set xrange [-1:1]\nunset ytics\nplot -10 notitle\n";
  } else {
    s += "plot 'sensitivity_elasticity.dat' using (0.5*$3):1:(0.5*abs($3)):(0.35):ytic(2) with boxxyerror lc rgb "
         "'#1f77b4'\n";
  }
  draw_figure(s, out, "sensitivity_tornado", "sensitivity");
}

void sweeps_figure(const ordered_json& j, const std::filesystem::path& out) {
  std::string sw;
  for (const auto& g : j.at("sweeps")) {
    sw += "# " + g.at("gain").get<std::string>() + "\n";
    for (std::size_t k = 0; k < g.at("factor").size(); ++k)
      sw += format_double(g.at("factor")[k].get<double>()) + " " + format_double(g.at("cost")[k].get<double>()) + "\n";
    sw += "\n\n";
  }
  write_file_atomic(out / "sensitivity_sweeps.dat", sw);
  const std::string s = "set terminal pngcairo size 900,550 font 'Sans,11'\nset output 'sensitivity_sweeps.png'\nset termoption noenhanced\n"
      "set grid\nset logscale xy\nset key outside right\nset xlabel 'gain / analysed value'\nset ylabel 'cost J'\n"
      "set title 'One-at-a-time sweeps (the others fixed)'\nnames = 'K1 K2 K3 K4 KP_tau KI_tau'\n"
      "plot for [i=0:5] 'sensitivity_sweeps.dat' index i using 1:2 with linespoints pt 7 ps 0.5 lw 2 title word(names, i+1)\n";
  draw_figure(s, out, "sensitivity_sweeps", "sensitivity");
}

// Sobol bars with their intervals.
void sobol_figure(const ordered_json& j, const std::filesystem::path& out) {
  std::string sb;
  int row = 0;
  double ylo = -0.1, yhi = 1.1;  // the y range holds every interval (bootstrap ends can pass 0 and 1)
  for (auto it = j.at("global").at("sobol").at("indices").begin(); it != j.at("global").at("sobol").at("indices").end();
       ++it, ++row) {
    const auto& v = it.value();
    sb += std::to_string(row) + " " + it.key() + " " + format_double(v.at("first").get<double>()) + " " +
          format_double(v.at("first_interval")[0].get<double>()) + " " +
          format_double(v.at("first_interval")[1].get<double>()) + " " + format_double(v.at("total").get<double>()) +
          " " + format_double(v.at("total_interval")[0].get<double>()) + " " +
          format_double(v.at("total_interval")[1].get<double>()) + "\n";
    for (const char* k : {"first_interval", "total_interval"})
      for (const auto& e : v.at(k))
        if (e.is_number()) {
          ylo = std::min(ylo, e.get<double>() - 0.05);
          yhi = std::max(yhi, e.get<double>() + 0.05);
        }
  }
  write_file_atomic(out / "sensitivity_sobol.dat", sb);
  const std::string s = "set terminal pngcairo size 900,500 font 'Sans,11'\nset output 'sensitivity_sobol.png'\nset termoption noenhanced\n"
      "set grid y\nset style fill solid 0.6\nset boxwidth 0.35\nset key outside top center horizontal\n"
      "set yrange [" + format_double(ylo) + ":" + format_double(yhi) + "]\n"
      "set ylabel 'Sobol index of ln J (share of its variance)'\nset xlabel 'gain'\n"
      "set title 'Sobol indices of ln J over the gain bounds (bars: bootstrap intervals)'\n"
      "set xrange [-0.6:5.6]\n"
      "plot 'sensitivity_sobol.dat' using ($1-0.18):3:xtic(2) with boxes title 'first order', \\\n"
      "     '' using ($1-0.18):3:4:5 with yerrorbars lc rgb 'black' pt 0 notitle, \\\n"
      "     '' using ($1+0.18):6 with boxes title 'total', \\\n"
      "     '' using ($1+0.18):6:7:8 with yerrorbars lc rgb 'black' pt 0 notitle\n";
  draw_figure(s, out, "sensitivity_sobol", "sensitivity");
}

// Histogram of the robustness cost.
void robustness_figure(const ordered_json& j, const std::filesystem::path& out) {
  std::string hc;
  for (const auto& c : j.at("robustness").at("cost_samples")) hc += format_double(c.get<double>()) + "\n";
  write_file_atomic(out / "sensitivity_robustness.dat", hc);
  const std::string s = "set terminal pngcairo size 800,500 font 'Sans,11'\nset output 'sensitivity_robustness.png'\n"
      "set termoption noenhanced\nset grid\nset style fill solid 0.6\nunset key\n"
      "stats 'sensitivity_robustness.dat' using 1 nooutput\nbw = (STATS_max - STATS_min) / 30.0 + 1e-12\n"
      "bin(x) = bw * floor(x / bw) + bw / 2\nset boxwidth bw\nset xlabel 'cost J'\nset ylabel 'samples'\n"
      "set title sprintf('Cost over %d robot-parameter samples (nominal %.4g)', STATS_records, " +
      format_double(j.at("robustness").at("nominal_cost").get<double>()) +
      ")\nplot 'sensitivity_robustness.dat' using (bin($1)):(1.0) smooth frequency with boxes\n";
  draw_figure(s, out, "sensitivity_robustness", "sensitivity");
}

void plots(const ordered_json& j, const std::filesystem::path& out) {
  tornado_figure(j, out);
  sweeps_figure(j, out);
  sobol_figure(j, out);
  robustness_figure(j, out);
}

// A number, or null when it is not finite (a standard error that is not available).
ordered_json finite_or_null(double x) { return std::isfinite(x) ? ordered_json(x) : ordered_json(nullptr); }
ordered_json finite_or_null(const std::vector<double>& v) {
  ordered_json a = ordered_json::array();
  for (double x : v) a.push_back(finite_or_null(x));
  return a;
}

// "local": derivatives by the Jets, their check against differences, Gauss-Newton.
ordered_json local_json(const TuningProblem& p, const SearchSpace& space, const Gains& gains, const EvalContext& ctx) {
  const LocalSensitivity L = local_sensitivity(p, space, gains);
  const DerivativeCheck D = check_derivatives(p, gains, L, 1e-4, ctx);
  // A forward-mode derivative that the central difference contradicts is not
  // reported as a number: null, and `not_available` says why (its warning).
  auto checked = [&D](const std::vector<double>& v) {
    ordered_json j;
    for (std::size_t i = 0; i < v.size(); ++i)
      j[Gains::kNames[i]] = D.agrees[i] && std::isfinite(v[i]) ? ordered_json(v[i]) : ordered_json(nullptr);
    return j;
  };
  ordered_json local;
  local["cost"] = L.cost;
  local["gradient"] = checked(L.gradient);
  local["elasticity"] = checked(L.elasticity);
  ordered_json why = ordered_json::object();
  for (std::size_t i = 0, w = 0; i < D.agrees.size(); ++i)
    if (!D.agrees[i]) why[Gains::kNames[i]] = w < D.warnings.size() ? D.warnings[w++] : std::string("not reliable");
  local["not_available"] = why;
  ordered_json terms = ordered_json::array();
  for (const auto& t : L.terms)
    terms.push_back({{"scenario", t.scenario}, {"metric", t.metric}, {"value", t.value},
                     {"gradient", checked(t.gradient)}, {"elasticity", checked(t.elasticity)}});
  local["terms"] = terms;
  ordered_json dc;
  dc["rel_step"] = D.rel_step;
  dc["finite_difference"] = by_gain(D.finite_difference);
  ordered_json agrees = ordered_json::object();
  for (int i = 0; i < Gains::kSize; ++i)
    agrees[Gains::kNames[static_cast<std::size_t>(i)]] = static_cast<bool>(D.agrees[static_cast<std::size_t>(i)]);
  dc["agrees"] = agrees;
  dc["all_agree"] = D.all_agree();
  dc["warnings"] = D.warnings;
  local["derivative_check"] = dc;
  for (const std::string& w : D.warnings) std::fprintf(stderr, "sensitivity: warning: %s\n", w.c_str());
  ordered_json gn;
  gn["available"] = L.fit_available;
  gn["not_available"] = L.fit_available ? ordered_json(nullptr) : ordered_json(L.fit_not_available);
  gn["gains"] = L.fit_gains;
  gn["coordinates"] = "log10 of each gain";
  gn["residual_variance"] = finite_or_null(L.residual_variance);
  gn["standard_error_log10"] = finite_or_null(L.standard_error_log10);  // null: not identifiable
  gn["relative_standard_error"] = finite_or_null(L.relative_standard_error);
  ordered_json corr = ordered_json::array();
  for (const std::vector<double>& row : L.correlation) corr.push_back(finite_or_null(row));
  gn["correlation"] = corr;
  gn["eigenvalues"] = L.eigenvalues;
  gn["eigenvectors"] = L.eigenvectors;
  gn["condition_number"] = std::isfinite(L.condition_number) ? ordered_json(L.condition_number) : ordered_json(nullptr);
  gn["warnings"] = L.warnings;
  local["gauss_newton"] = gn;
  return local;
}

// "sweeps": each gain scaled one at a time, every metric of every scenario.
ordered_json sweeps_json(const TuningProblem& p, const Gains& gains, const SensitivityOptions& o) {
  ordered_json sweeps = ordered_json::array();
  for (const Sweep& s : one_at_a_time(p, gains, o)) {
    ordered_json w;
    w["gain"] = s.gain;
    w["factor"] = s.factor;
    w["value"] = s.value;
    w["cost"] = s.cost;
    ordered_json metrics = ordered_json::object();
    for (std::size_t sc = 0; sc < p.scenarios.size(); ++sc) {
      ordered_json per = ordered_json::object();
      for (const std::string& name : metric_names()) {
        ordered_json col = ordered_json::array();
        for (const auto& e : s.evaluations) {
          const auto v = metric_value(e.metrics[sc], metric_from_name(name), 0.0);
          const bool null_time = (name == "arrival_time" && !e.metrics[sc].arrival_time) ||
                                 (name == "settling_time" && !e.metrics[sc].settling_time);
          col.push_back(v && !null_time ? ordered_json(*v) : ordered_json(nullptr));
        }
        per[name] = col;
      }
      metrics[p.scenarios[sc].name] = per;
    }
    w["metrics"] = metrics;
    sweeps.push_back(w);
  }
  return sweeps;
}

// "robustness": Monte Carlo over the uncertain robot parameters.
ordered_json robustness_json(const TuningProblem& p, const Gains& gains, const SensitivityOptions& o) {
  const Robustness R = robustness(p, gains, o);
  ordered_json rob;
  ordered_json params = ordered_json::array();
  for (std::size_t k = 0; k < o.uncertain.size(); ++k)
    params.push_back({{"name", o.uncertain[k].name}, {"spread", o.uncertain[k].spread},
                      {"distribution", enum_name(o.uncertain[k].distribution)},
                      {"spearman_with_cost", R.spearman[k]}});
  rob["parameters"] = params;
  rob["samples"] = o.samples;
  rob["seed"] = o.seed;
  rob["nominal_cost"] = R.nominal;
  rob["mean"] = R.mean;
  rob["stddev"] = R.stddev;
  ordered_json q = ordered_json::object();
  for (const auto& [pq, v] : R.quantiles) q["p" + std::to_string(static_cast<int>(std::lround(pq * 100)))] = v;
  rob["quantiles"] = q;
  rob["worst"] = R.worst;
  rob["cvar_alpha"] = o.cvar_alpha;
  rob["cvar"] = R.cvar;
  rob["diverged_fraction"] = R.diverged_fraction;
  rob["missed_arrival_fraction"] = R.missed_arrival_fraction;
  std::size_t driver = 0;
  for (std::size_t k = 1; k < R.spearman.size(); ++k)
    if (std::abs(R.spearman[k]) > std::abs(R.spearman[driver])) driver = k;
  rob["main_driver"] = R.spearman.empty() ? ordered_json(nullptr) : ordered_json(o.uncertain[driver].name);
  rob["cost_samples"] = R.cost;
  return rob;
}

// "global": Sobol and Morris indices of ln J over the search box.
ordered_json global_json(const TuningProblem& p, const SearchSpace& space, const SensitivityOptions& o) {
  const GlobalSensitivity G = global_sensitivity(p, space, o);
  ordered_json glob;
  glob["scenario"] = o.global_scenario >= 0 ? ordered_json(p.scenarios[static_cast<std::size_t>(o.global_scenario)].name)
                                            : ordered_json("all");
  glob["output"] = "ln J";
  glob["sampling"] = "uniform in the search coordinates (log10 of each gain by default) over the tuning bounds";
  ordered_json sob, idx = ordered_json::object();
  for (std::size_t k = 0; k < G.gains.size(); ++k) {
    const SobolIndex& s = G.sobol.indices[k];
    idx[G.gains[k]] = {{"first", s.first}, {"first_interval", {s.first_lo, s.first_hi}},
                       {"total", s.total}, {"total_interval", {s.total_lo, s.total_hi}}};
  }
  sob["base_samples"] = o.sobol.base_samples;
  sob["bootstrap"] = o.sobol.bootstrap;
  sob["confidence"] = o.sobol.confidence;
  sob["evaluations"] = G.sobol.evaluations;
  sob["mean"] = G.sobol.mean;
  sob["variance"] = G.sobol.variance;
  sob["indices"] = idx;
  glob["sobol"] = sob;
  ordered_json mor, eff = ordered_json::object();
  for (std::size_t k = 0; k < G.gains.size(); ++k)
    eff[G.gains[k]] = {{"mu", G.morris.effects[k].mu}, {"mu_star", G.morris.effects[k].mu_star},
                       {"sigma", G.morris.effects[k].sigma}};
  mor["trajectories"] = o.morris.trajectories;
  mor["levels"] = o.morris.levels;
  mor["evaluations"] = G.morris.evaluations;
  mor["effects"] = eff;
  glob["morris"] = mor;
  return glob;
}

}  // namespace

ordered_json run_sensitivity(const TuningSetup& setup, const SensitivityOptions& o, const Gains& gains,
                             const std::filesystem::path& out, bool with_plots, const Config* cfg,
                             const std::function<void(const std::string&)>& stage) {
  const auto done = [&stage](const std::string& what) {
    if (stage) stage(what);
  };
  const TuningProblem& p = setup.problem;
  ordered_json j;
  j["gains"] = to_json(gains);
  j["problem"] = to_json(p);

  j["local"] = local_json(p, setup.space, gains, o.context);
  done("local derivatives, derivative check and Gauss-Newton done");

  j["sweeps"] = sweeps_json(p, gains, o);
  done("one-at-a-time sweeps done");

  j["robustness"] = robustness_json(p, gains, o);
  done("Monte Carlo robustness done (" + std::to_string(o.samples) + " samples); Sobol and Morris indices next");

  j["global"] = global_json(p, setup.space, o);

  j["provenance"] = provenance("sensitivity", cfg, o.seed);
  write_file_atomic(out / "sensitivity.json", j.dump(2) + "\n");
  if (with_plots) plots(j, out);
  return j;
}

}  // namespace ddtune
