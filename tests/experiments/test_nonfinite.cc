// Hostile input, part 3 (review issue 8): gains so large that the controller's
// outputs overflow. Such a run is diverged, and no file ever holds inf or nan.
#include <doctest/doctest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "core/rollout.h"
#include "experiments/config/config.h"
#include "experiments/io/output.h"
#include "tests/support/program.h"

namespace {

using namespace ddtune;
using namespace ddtune::test::program;

json doc_with(const json& controller) {
  return {{"base", "paper"},
          {"controller", controller},
          {"simulation", {{"dt", 0.001}, {"duration", 2.0}}},
          {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
}

bool has_inf_or_nan(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s.find("inf") != std::string::npos || s.find("nan") != std::string::npos;
}

// Each makes V_cmd, Err or the integrator rates overflow to inf within the run
// (KP_tau = 1.7e308 alone or K1 = -1e300 alone stay finite: V is limited to 12 V).
const json kHostileGains[] = {{{"KP_tau", 1.7e308}, {"K1", 10.0}},
                              {{"K3", 1e308}, {"KI_tau", 1e308}},
                              {{"K1", 1.7e308}, {"K3", 1.7e308}}};

}  // namespace

TEST_CASE("rollout: non-finite controller outputs end the run as diverged; no bad sample is observed") {
  for (const json& c : kHostileGains) {
    CAPTURE(c.dump());
    const Config cfg = parse_config(resolve_base(doc_with(c), "."));
    long samples = 0;
    bool all_finite = true;
    const RolloutStatus st = rollout_observed(cfg.scenario, cfg.gains, [&](const Sample<double>& s) {
      ++samples;
      for (double x : s.X) all_finite = all_finite && std::isfinite(x);
      for (double x : {s.u.err.e_r, s.u.err.e_phi, s.u.Err_r, s.u.Err_l, s.u.V_cmd_r, s.u.V_cmd_l, s.u.V_r, s.u.V_l,
                       s.u.zdot_r, s.u.zdot_l, s.motor.i_r, s.motor.i_l, s.motor.tau_r, s.motor.tau_l})
        all_finite = all_finite && std::isfinite(x);
    });
    CHECK(st.diverged);
    CHECK(all_finite);
    CHECK(samples == st.steps_done);
    const Metrics m = simulate_metrics(cfg.scenario, cfg.gains);
    CHECK(m.diverged);
    const json j = to_json(m);
    for (const auto& item : j.items()) {
      const std::string key = item.key();
      const json& v = item.value();
      CAPTURE(key);
      CHECK((v.is_null() || v.is_boolean() || (v.is_number() && std::isfinite(v.get<double>()))));
    }
  }
}

TEST_CASE("rollout: a run that diverges at step 0 observes nothing; its optional metrics are empty") {
  const Config cfg = parse_config(resolve_base(doc_with({{"KP_tau", 1.7e308}, {"K1", 10.0}}), "."));
  const RolloutStatus st = rollout_observed(cfg.scenario, cfg.gains, [](const Sample<double>&) {});
  CHECK(st.diverged);
  CHECK(st.steps_done == 0);
  const Metrics m = simulate_metrics(cfg.scenario, cfg.gains);
  CHECK_FALSE(m.rms_error);
  CHECK_FALSE(m.final_error);
  CHECK_FALSE(m.max_error);
  CHECK(to_json(m)["rms_error"].is_null());
}

TEST_CASE("output: a number that is not finite is never printed") {
  const double inf = std::numeric_limits<double>::infinity();
  CHECK(format_double(inf) == "null");
  CHECK(format_double(-inf) == "null");
  CHECK(format_double(std::nan("")) == "null");
  CHECK(format_double(0.1) == "0.1");
  Metrics m;
  m.saturation_excess = inf;  // e.g. a sum of finite excesses that overflowed
  m.energy = std::nan("");
  m.rms_error = -inf;
  const json j = to_json(m);
  CHECK(j["saturation_excess"].is_null());
  CHECK(j["energy"].is_null());
  CHECK(j["rms_error"].is_null());
  CHECK(j["control_effort"] == 0.0);
  CHECK_FALSE(has_inf_or_nan(j.dump()));
  // Every other JSON output goes through nlohmann, which writes null for them.
  CHECK(json{{"a", inf}, {"b", std::nan("")}}.dump() == "{\"a\":null,\"b\":null}");
}

TEST_CASE("cli: simulate with overflowing gains reports a diverged run and writes no inf or nan") {
  TempDir tmp("nonfinite_sim");
  int i = 0;
  for (const json& c : kHostileGains) {
    CAPTURE(c.dump());
    std::string id = std::to_string(i++);
    const fs::path cfg = tmp.write(id + ".json", doc_with(c).dump());
    const fs::path out = tmp.path / id;
    const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
    INFO("stderr was: " << r.err);
    REQUIRE(r.status == 0);
    const std::string csv = slurp(out / "trajectory.csv"), metrics = slurp(out / "metrics.json");
    CHECK_FALSE(has_inf_or_nan(csv));
    // The metrics without the provenance object (whose very name holds "nan").
    json values = json::parse(metrics);
    values.erase("provenance");
    CHECK_FALSE(has_inf_or_nan(values.dump()));
    CHECK(values["diverged"] == true);
  }
}

TEST_CASE("cli: bench --config on a run that diverges at step 0 does not dereference an empty metric") {
  TempDir tmp("nonfinite_bench");
  const fs::path cfg = tmp.write("c.json", doc_with({{"KP_tau", 1.7e308}, {"K1", 10.0}}).dump());
  const RunResult r = run_ddtune(tmp, "bench --seconds 0.05 --threads 1 --config " + quoted(cfg));
  INFO("stderr was: " << r.err);
  CHECK(r.status == 0);
}
