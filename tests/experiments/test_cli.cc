// The command line on bad and good input (docs/INTERFACE.md "Build and run" and
// "ddtune simulate"): runs the built program (DDTUNE_EXE) as a user would.
//
// Bad input: exit status 2, exactly one line on stderr, "error: <where>: <what>"
// with <where> the JSON pointer of the field (or the file / option), and no
// output file. Good input: trajectory.csv and metrics.json as specified.
#include <doctest/doctest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "tests/support/program.h"

namespace {

using namespace ddtune;
using namespace ddtune::test::program;



/// A good configuration over the bundled paper profile, with `patch` merged in.
std::string paper_config_text(const json& patch = json::object()) {
  json doc = {{"base", "paper"},
              {"simulation", {{"dt", 0.001}, {"duration", 2.0}, {"output_every", 10}}},
              {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
  doc.merge_patch(patch);
  return doc.dump(2);
}

/// Checks the bad-input contract: exit 2, one line "error: <prefix>...", no file in `out`.
std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::string shortest(double x) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, res.ptr);
}

}  // namespace

// ------------------------------------------------------------------ bad input

TEST_CASE("cli config: truncated JSON is a bad input at the file") {
  TempDir tmp("cli_config_truncated_json");
  const fs::path cfg = tmp.write("cfg.json", R"({"robot": {"m_body": -1})");
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  check_bad_input(r, "error: " + cfg.string() + ": malformed JSON", out);
}

TEST_CASE("cli config: an unknown key is a bad input at its pointer") {
  TempDir tmp("cli_config_unknown_key");
  const fs::path cfg = tmp.write("cfg.json", paper_config_text({{"robot", {{"m_bodyy", 27}}}}));
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  check_bad_input(r, "error: /robot/m_bodyy: ", out);
}

TEST_CASE("cli config: a bad deployment is a bad input at its pointer for simulate and tune, nothing written") {
  TempDir tmp("cli_config_bad_deployment");
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"deployment", {{"rate_hz", -1}}}}, "error: /deployment/rate_hz: "},
      {{{"deployment", {{"latency_s", 0.0015}}}}, "error: /deployment/latency_s: "},
      {{{"deployment", {{"rate_hz", 300}}}}, "error: /deployment/rate_hz: "},
      {{{"deployment", {{"noise", {{"speed", -0.01}}}}}}, "error: /deployment/noise/speed: "},
      {{{"deployment", {{"current_limit", 0}}}}, "error: /deployment/current_limit: "},
      {{{"deployment", json::object()}, {"controller", {{"mode", "continuous"}}}}, "error: /controller/mode: "},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string& expected = c.second;
    CAPTURE(expected);
    const fs::path cfg = tmp.write("cfg" + std::to_string(i) + ".json", paper_config_text(c.first));
    for (const char* cmd : {"simulate", "tune"}) {
      const fs::path out = tmp.path / ("out" + std::to_string(i++));
      check_bad_input(run_ddtune(tmp, std::string(cmd) + " " + quoted(cfg) + " --out " + quoted(out)), expected, out);
    }
  }
  const fs::path cfg = tmp.write("ok.json", paper_config_text(json::object()));
  const fs::path out = tmp.path / "both";
  check_bad_input(run_ddtune(tmp, "tune " + quoted(cfg) + " --ideal --rate 100 --out " + quoted(out)),
                  "error: --rate: cannot be given with --ideal", out);
}

TEST_CASE("cli config: m_body = -1 is a bad input at /robot/m_body") {
  TempDir tmp("cli_config_negative_mass");
  const fs::path cfg = tmp.write("cfg.json", paper_config_text({{"robot", {{"m_body", -1}}}}));
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  check_bad_input(r, "error: /robot/m_body: ", out);
}

TEST_CASE("cli config: the string \"NaN\" for a number is a bad input at its pointer") {
  TempDir tmp("cli_config_nan_string");
  const fs::path cfg = tmp.write("cfg.json", paper_config_text({{"robot", {{"m_body", "NaN"}}}}));
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  check_bad_input(r, "error: /robot/m_body: ", out);
}

TEST_CASE("cli config: an overflowing number literal (1e999) is a bad input") {
  // JSON cannot spell NaN or infinity; 1e999 is the one way a file can hold a
  // non-finite number. docs/INTERFACE.md: numbers must be finite, a bad input exits 2.
  TempDir tmp("cli_config_overflow");
  std::string text = paper_config_text({{"robot", {{"m_body", 12345}}}});
  text.replace(text.find("12345"), 5, "1e999");
  const fs::path cfg = tmp.write("cfg.json", text);
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  INFO("stderr was: " << r.err);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  // The field's pointer or, as for any malformed JSON text, the file.
  const bool names_field = r.err.rfind("error: /robot/m_body: ", 0) == 0;
  const bool names_file = r.err.rfind("error: " + cfg.string() + ": ", 0) == 0;
  CHECK((names_field || names_file));
  CHECK(files_in(out) == 0);
}

TEST_CASE("cli config: a missing config file is a bad input at the file") {
  TempDir tmp("cli_config_missing_file");
  const fs::path cfg = tmp.path / "does_not_exist.json";
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  check_bad_input(r, "error: " + cfg.string() + ": ", out);
}

TEST_CASE("cli config: an unknown command-line option is a bad input") {
  TempDir tmp("cli_config_unknown_option");
  const fs::path cfg = tmp.write("cfg.json", paper_config_text());
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out) + " --bogus-option");
  check_bad_input(r, "error: command line: ", out);
  CHECK(r.err.find("--bogus-option") != std::string::npos);
}

TEST_CASE("cli config: a missing --out is a bad input for every command that writes files") {
  TempDir tmp("cli_config_missing_out");
  const fs::path cfg = tmp.write("cfg.json", paper_config_text());
  for (const std::string cmd :
       {"simulate", "tune", "compare", "staircase", "sensitivity", "pareto", "rate-check", "export"}) {
    CAPTURE(cmd);
    const RunResult r = run_ddtune(tmp, cmd + " " + quoted(cfg) + " --no-plots");
    check_bad_input(r, "error: command line: ", tmp.path / "out");
    CHECK(r.err.find("--out") != std::string::npos);
  }
  const RunResult r = run_ddtune(tmp, "reproduce --no-plots --quiet");
  check_bad_input(r, "error: command line: ", tmp.path / "out");
  CHECK(files_in(tmp.path) == 1);  // only cfg.json: the refused runs wrote nothing beside it
}

TEST_CASE("cli: the long commands take --quiet, with one help text") {
  TempDir tmp("cli_quiet_help");
  for (const std::string cmd : {"tune", "compare", "staircase", "sensitivity", "pareto", "reproduce"}) {
    CAPTURE(cmd);
    const RunResult r = run_ddtune(tmp, cmd + " --help");
    CHECK(r.status == 0);
    CHECK(r.out.find("--quiet") != std::string::npos);
    CHECK(r.out.find("no progress lines on stderr (the summary at the end is still printed)") != std::string::npos);
    CHECK(r.out.find("--out") != std::string::npos);
    CHECK(r.out.find("REQUIRED") != std::string::npos);
  }
}

TEST_CASE("cli config: --out naming an existing file is a bad input at --out") {
  TempDir tmp("cli_config_out_is_file");
  const fs::path cfg = tmp.write("cfg.json", paper_config_text({{"simulation", {{"duration", 0.01}}}}));
  const fs::path out = tmp.write("not_a_folder", "x");
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  INFO("stderr was: " << r.err);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.rfind("error: --out: ", 0) == 0);
  CHECK(slurp(out) == "x");
}

TEST_CASE("cli config: a bad input creates no file even when --out does not exist yet") {
  TempDir tmp("cli_config_out_absent");
  const fs::path cfg = tmp.write("cfg.json", paper_config_text({{"simulation", {{"dt", 0}}}}));
  const fs::path out = tmp.path / "out" / "nested";
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  check_bad_input(r, "error: /simulation/dt: ", out);
  CHECK(files_in(tmp.path) == 1);  // only cfg.json
}

// ------------------------------------------------------------------ good input

TEST_CASE("cli config: a good run writes trajectory.csv and metrics.json as specified") {
  TempDir tmp("cli_config_good_run");
  const fs::path cfg = tmp.write("cfg.json", paper_config_text());  // dt 1 ms, 2 s, every 10th step
  const fs::path out = tmp.path / "out" / "nested";                 // created by the program
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  INFO("stderr was: " << r.err);
  REQUIRE(r.status == 0);
  // One line: the verdict every command ends with (a single run is not judged).
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.rfind("simulate: verdict: NOT judged fit to deploy: one simulated run", 0) == 0);

  // Exactly the two outputs, the figure (and its script) when gnuplot can draw
  // it, and the output set's manifest (docs/CONFIG.md, "Output folders"), no
  // temporary file or staging folder left behind.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(out)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  if (std::system("gnuplot --version >/dev/null 2>&1") == 0)
    CHECK(names == std::vector<std::string>{".ddtune-manifest.json", "metrics.json", "trajectory.csv", "trajectory.gp",
                                            "trajectory.png"});
  else
    CHECK(names == std::vector<std::string>{".ddtune-manifest.json", "metrics.json", "trajectory.csv"});

  // trajectory.csv
  const std::string csv = slurp(out / "trajectory.csv");
  REQUIRE(!csv.empty());
  CHECK(csv.back() == '\n');
  std::vector<std::string> lines = split(csv.substr(0, csv.size() - 1), '\n');
  REQUIRE(lines.size() >= 2);
  CHECK(lines[0] == "t,x,y,phi,v,omega,x_T,y_T,e_r,e_phi,V_r,V_l,V_r_cmd,V_l_cmd,tau_r,tau_l,i_r,i_l,z_r,z_l");
  // Rows k = 0, 10, ..., 2000 (n = 2000 is a multiple of output_every).
  CHECK(lines.size() == 1 + 201);
  int bad_round_trips = 0;
  for (std::size_t row = 1; row < lines.size(); ++row) {
    const std::vector<std::string> cells = split(lines[row], ',');
    CAPTURE(row);
    REQUIRE(cells.size() == 20);
    for (const std::string& cell : cells) {
      char* end = nullptr;
      const double x = std::strtod(cell.c_str(), &end);
      const bool ok = !cell.empty() && end == cell.c_str() + cell.size() && shortest(x) == cell;
      if (!ok && bad_round_trips++ < 5) CHECK_MESSAGE(ok, "cell '" << cell << "' re-prints as '" << shortest(x) << "'");
    }
    // t_k = k dt, computed by multiplication.
    const long k = static_cast<long>(row - 1) * 10;
    CHECK(std::strtod(cells[0].c_str(), nullptr) == static_cast<double>(k) * 0.001);
  }
  CHECK(bad_round_trips == 0);
  CHECK(split(lines[1], ',')[0] == "0");
  CHECK(split(lines[1], ',')[6] == "1");  // x_T
  CHECK(split(lines[1], ',')[7] == "1");  // y_T

  // metrics.json: the 18 keys of docs/MODEL.md section 9, ddtune's two of the
  // deployed controller (voltage_variation, chatter) and the provenance object
  // every output carries (docs/INTERFACE.md), nothing else.
  const json m = json::parse(slurp(out / "metrics.json"));
  REQUIRE(m.is_object());
  const std::vector<std::string> keys = {"rms_error",         "max_error",           "final_error",
                                         "arrival_time",      "settling_time",       "overshoot",
                                         "heading_overshoot", "rms_heading_error",   "saturation_fraction",
                                         "saturation_excess", "control_effort",      "energy",
                                         "peak_speed",        "peak_yaw_rate",       "peak_torque",
                                         "peak_voltage",      "peak_current",        "diverged"};
  CHECK(keys.size() == 18);
  CHECK(m.size() == 21);
  CHECK(m.at("provenance").at("output") == "metrics");
  for (const std::string& key : keys) {
    CAPTURE(key);
    CHECK(m.contains(key));
  }
  CHECK(m["diverged"] == false);
  CHECK(m["max_error"].is_number());
  CHECK(m["max_error"].get<double>() == doctest::Approx(std::sqrt(2.0)));
}

TEST_CASE("cli: tune refuses budgets and seeds it would silently change") {
  TempDir tmp("cli_budget");
  const std::string robot = ddtune::test::source_path("tests/data/robots/small12.json");
  for (const char* args : {"--budget 0", "--seed -5", "--budget 10", "--method multistart --budget 20"}) {
    CAPTURE(args);
    const auto r = run_ddtune(tmp, "tune '" + robot + "' " + args + " --out " + quoted(tmp.path / "o"));
    CHECK(r.status == 2);
    CHECK(ddtune::test::count_lines(r.err) == 1);
    CHECK(r.err.rfind("error: --", 0) == 0);
    CHECK(files_in(tmp.path / "o") == 0);
  }
}

TEST_CASE("cli: tune keeps the user's own scenario in tuned_config.json and writes the gains in order") {
  TempDir tmp("cli_tuned_config");
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "tuning": {"method": "LN_BOBYQA", "budget": 20,
    "scenarios": [{"name": "mine", "simulation": {"duration": 2, "dt": 0.0025},
                   "target": {"type": "line", "start": [0, 1], "speed": 1, "heading": 0},
                   "terms": {"rms_error": 1}}],
    "requirements": [{"metric": "rms_error", "limit": 5, "scenario": "mine"}]}})");
  const auto r = run_ddtune(tmp, "tune " + quoted(cfg) + " --out " + quoted(tmp.path / "o"));
  REQUIRE(r.status == 0);
  const std::string text = slurp(tmp.path / "o" / "tuned_config.json");
  const auto j = nlohmann::json::parse(text);
  CHECK(j.at("target").at("type") == "line");
  CHECK(j.at("simulation").at("duration") == 2.0);
  CHECK(text.find("\"K1\"") < text.find("\"K2\""));
  CHECK(text.find("\"KP_tau\"") < text.find("\"KI_tau\""));
  const auto t = nlohmann::json::parse(slurp(tmp.path / "o" / "tuning.json"));
  REQUIRE(t.at("requirements").size() == 1);
  CHECK(t.at("requirements")[0].at("scenario") == "mine");
  CHECK(t.at("requirements")[0].at("pass") == t.at("requirements_pass"));
  CHECK(r.err.find("requirements") != std::string::npos);
}
