#include "experiments/studies/identification.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "experiments/config/config_error.h"
#include "experiments/config/json_input.h"
#include "experiments/config/run_limits.h"
#include "experiments/config/safe_text.h"
#include "experiments/io/provenance.h"

namespace ddtune {

namespace {

using nlohmann::ordered_json;

// trajectory.csv's columns that a log may carry and the fit does not use.
constexpr double kMaxLogValue = 1e9;
constexpr double kMinLogSpan = 0.1;  // [s]

constexpr const char* kIgnoredColumns[] = {"x_T", "y_T", "e_r", "e_phi", "V_r_cmd", "V_l_cmd",
                                           "tau_r", "tau_l", "z_r", "z_l"};

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\r')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\r')) --b;
  return s.substr(a, b - a);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(trim(cur));
  return out;
}

std::string known_columns() {
  std::string s = "t, V_r, V_l";
  for (int k = 0; k < kLogSignals; ++k) s += std::string(", ") + log_signal_name(k);
  return s;
}

ordered_json number_or_null(double x) { return std::isfinite(x) ? ordered_json(x) : ordered_json(nullptr); }

/// not_identifiable: each entry's parameters by name and the words.
ordered_json unidentifiable_json(const std::vector<Unidentifiable>& list) {
  ordered_json un = ordered_json::array();
  for (const Unidentifiable& u : list) {
    ordered_json names = ordered_json::array();
    for (int p : u.parameters) names.push_back(free_parameter_name(p));
    un.push_back({{"parameters", names}, {"why", u.why}});
  }
  return un;
}

}  // namespace

RobotLog parse_log(const std::string& text, const std::string& name, double v_max, std::size_t free_count) {
  RobotLog log;
  std::istringstream in(text);
  std::string line;
  long line_no = 0;
  std::vector<int> role;  // per column: -1 t, -2 V_r, -3 V_l, -4 ignored, >= 0 a signal
  bool header = false;
  double last_t = 0;
  auto at_line = [&](long n) { return name + ":" + std::to_string(n); };
  while (std::getline(in, line)) {
    ++line_no;
    const std::string l = trim(line);
    if (l.empty() || l[0] == '#') continue;
    const std::vector<std::string> f = split(l);
    if (!header) {
      header = true;
      bool seen_t = false, seen_r = false, seen_l = false, any = false;
      for (std::size_t c = 0; c < f.size(); ++c) {
        const std::string& h = f[c];
        for (std::size_t d = 0; d < c; ++d)
          if (f[d] == h) throw ConfigError(at_line(line_no), "column '" + h + "' appears twice");
        int r = -5;
        if (h == "t") r = -1, seen_t = true;
        else if (h == "V_r") r = -2, seen_r = true;
        else if (h == "V_l") r = -3, seen_l = true;
        for (int k = 0; k < kLogSignals; ++k)
          if (h == log_signal_name(k)) r = k, any = true;
        for (const char* ig : kIgnoredColumns)
          if (h == ig) r = -4;
        if (r == -5)
          throw ConfigError(at_line(line_no), "unknown column '" + h + "' (column " + std::to_string(c + 1) +
                                                  "; known: " + known_columns() + ", and trajectory.csv's others)");
        role.push_back(r);
      }
      if (!seen_t) throw ConfigError(at_line(line_no), "the required column 't' is missing");
      if (!seen_r) throw ConfigError(at_line(line_no), "the required column 'V_r' is missing");
      if (!seen_l) throw ConfigError(at_line(line_no), "the required column 'V_l' is missing");
      if (!any) throw ConfigError(at_line(line_no), "no measured signal: give at least one of " + known_columns().substr(12));
      for (int r : role)
        if (r >= 0) log.signal[static_cast<std::size_t>(r)].reserve(1024);
      continue;
    }
    if (f.size() != role.size())
      throw ConfigError(at_line(line_no), std::to_string(f.size()) + (f.size() == 1 ? " field" : " fields") +
                                              " where the header has " + std::to_string(role.size()));
    if (static_cast<long>(log.t.size()) >= kMaxTrajectoryRows)
      throw ConfigError(at_line(line_no), "more than " + std::to_string(kMaxTrajectoryRows) + " rows (the run limits)");
    for (std::size_t c = 0; c < f.size(); ++c) {
      if (role[c] == -4) continue;
      const std::string& s = f[c];
      // Decimal numbers only (strtod would also read hex, "infinity", "nan(...)").
      const bool decimal = !s.empty() && s.find_first_not_of("0123456789+-.eE") == std::string::npos;
      char* end = nullptr;
      errno = 0;
      const double v = decimal ? std::strtod(s.c_str(), &end) : NAN;
      if (!decimal || end != s.c_str() + s.size() || !std::isfinite(v))
        throw ConfigError(at_line(line_no), "column " + std::to_string(c + 1) + ": '" + printable(s) +
                                                "' is not a finite number");
      if (std::abs(v) > kMaxLogValue)
        throw ConfigError(at_line(line_no), "column " + std::to_string(c + 1) + ": " + format_double(v) +
                                                " is beyond +-1e9 (no robot's signal, time or voltage is that large)");
      switch (role[c]) {
        case -1:
          if (!log.t.empty() && !(v > last_t))
            throw ConfigError(at_line(line_no), "t = " + format_double(v) + " does not increase (the previous row has t = " +
                                                    format_double(last_t) + ")");
          last_t = v;
          log.t.push_back(v);
          break;
        case -2:
        case -3:
          if (std::abs(v) > v_max * (1 + 1e-9))
            throw ConfigError(at_line(line_no), std::string(role[c] == -2 ? "V_r" : "V_l") + " = " + format_double(v) +
                                                    " V is beyond the motor's V_max of " + format_double(v_max) + " V");
          (role[c] == -2 ? log.V_r : log.V_l).push_back(v);
          break;
        default: log.signal[static_cast<std::size_t>(role[c])].push_back(v); break;
      }
    }
  }
  if (!header) throw ConfigError(name, "empty: no header line");
  if (log.t.size() < free_count + 2 || log.t.size() < 3)
    throw ConfigError(name, std::to_string(log.t.size()) + " rows: a fit of " + std::to_string(free_count) +
                                " free parameters needs at least " + std::to_string(std::max<std::size_t>(free_count + 2, 3)));
  if (!(log.t.back() - log.t.front() >= kMinLogSpan))
    throw ConfigError(name, "the log spans " + format_double(log.t.back() - log.t.front()) +
                                " s: at least 0.1 s of motion is needed to identify anything");
  // The replay's steps (at most 1 ms each) within the run limits.
  const double steps = (log.t.back() - log.t.front()) / 1e-4;
  if (steps > static_cast<double>(kMaxTuningSteps))
    throw ConfigError(name, "the log spans " + format_double(log.t.back() - log.t.front()) +
                                " s, more than the replay's limit of " + format_double(kMaxTuningSteps * 1e-4) + " s");
  return log;
}

RobotLog read_log(const std::filesystem::path& path, double v_max, std::size_t free_count) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw ConfigError(name, "cannot read the log: No such file or directory");
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(name, "cannot read the log: is a directory");
  if (!std::filesystem::is_regular_file(path, ec)) throw ConfigError(name, "cannot read the log: not a regular file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > (std::uintmax_t{1} << 30)) throw ConfigError(name, "cannot read the log: larger than 1 GiB");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError(name, "cannot read the log");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_log(ss.str(), name, v_max, free_count);
}

std::vector<int> parse_free_list(const std::string& list, const std::string& where) {
  std::vector<int> out;
  for (const std::string& n : split(list)) {
    const int p = free_parameter_of(n);
    if (p < 0) {
      std::string names;
      for (int q = 0; q < kFreeParameters; ++q) names += (q ? ", " : "") + std::string(free_parameter_name(q));
      throw ConfigError(where, "unknown parameter '" + printable(n) + "' (one of " + names + ")");
    }
    for (int q : out)
      if (q == p) throw ConfigError(where, "parameter '" + n + "' is named twice");
    out.push_back(p);
  }
  if (out.empty()) throw ConfigError(where, "names no parameter");
  return out;
}

ordered_json identification_json(const IdentifyResult& r, const IdentifyOptions& o, const RobotLog& log,
                                 const std::string& log_name, const Config& guess) {
  ordered_json j;
  j["converged"] = r.converged;
  if (!r.message.empty()) j["message"] = r.message;
  double dmin = INFINITY, dmax = 0;
  for (std::size_t k = 1; k < log.rows(); ++k) {
    dmin = std::min(dmin, log.t[k] - log.t[k - 1]);
    dmax = std::max(dmax, log.t[k] - log.t[k - 1]);
  }
  ordered_json signals = ordered_json::array();
  for (int s = 0; s < kLogSignals; ++s)
    if (log.has(s)) signals.push_back(log_signal_name(s));
  j["log"] = {{"file", log_name},
              {"rows", log.rows()},
              {"duration_s", log.t.back() - log.t.front()},
              {"sampling_s", {{"min", dmin}, {"max", dmax}}},
              {"signals", signals},
              {"fit_rows", r.fit_rows},
              {"holdout_rows", r.holdout_rows},
              {"holdout_from_s", number_or_null(r.holdout_from)}};
  ordered_json free = ordered_json::array();
  for (int p : o.free) free.push_back(free_parameter_name(p));
  j["free"] = free;
  ordered_json est = ordered_json::object();
  for (const Estimate& e : r.estimates) {
    ordered_json x;
    x["value"] = e.value;
    x["guess"] = e.guess;
    x["unit"] = free_parameter_unit(e.parameter);
    const bool se = std::isfinite(e.standard_error);
    x["standard_error"] = number_or_null(e.standard_error);
    x["relative_standard_error"] = se && e.value != 0 ? number_or_null(e.standard_error / std::abs(e.value)) : ordered_json(nullptr);
    x["interval_95"] = se ? ordered_json::array({e.value - 1.96 * e.standard_error, e.value + 1.96 * e.standard_error})
                          : ordered_json(nullptr);
    bool named = false;
    for (const Unidentifiable& u : r.unidentifiable)
      for (int p : u.parameters) named = named || p == e.parameter;
    x["identifiable"] = se && !named;
    if (!se) x["standard_error_not_available"] = "the log does not excite this parameter (a zero singular direction of the fit)";
    x["bounds"] = ordered_json::array({e.lower, e.upper});
    x["at_bound"] = e.at_bound;
    est[free_parameter_name(e.parameter)] = x;
  }
  j["estimates"] = est;
  ordered_json corr = ordered_json::array();
  for (const auto& row : r.correlation) {
    ordered_json jr = ordered_json::array();
    for (double c : row) jr.push_back(number_or_null(c));
    corr.push_back(jr);
  }
  j["correlation"] = {{"parameters", free}, {"matrix", corr}};
  j["not_identifiable"] = unidentifiable_json(r.unidentifiable);
  j["warnings"] = r.warnings;
  for (const Estimate& e : r.estimates)
    if (e.parameter == kFreeIBody) {
      bool wd_free = false;
      for (int p : o.free) wd_free = wd_free || p == kFreeIWheelDiam;
      if (!wd_free)
        j["estimates"]["I_body"]["note"] = "the model has only I_body + 2 I_wheel_diam: I_body is fitted with "
                                           "I_wheel_diam at the guess's " + format_double(r.robot.I_wheel_diam) +
                                           " kg m^2 and absorbs twice that value's error";
    }
  auto per_signal = [&](const std::array<double, kLogSignals>& a) {
    ordered_json o2 = ordered_json::object();
    for (int s = 0; s < kLogSignals; ++s)
      if (log.has(s)) o2[log_signal_name(s)] = number_or_null(a[static_cast<std::size_t>(s)]);
    return o2;
  };
  j["noise"] = per_signal(r.noise);
  j["residual_rms"] = per_signal(r.rms_fit);
  j["residual_rms_guess"] = per_signal(r.rms_guess);
  j["holdout_rms"] = per_signal(r.rms_holdout);
  j["residual_scale"] = number_or_null(r.residual_scale);
  ordered_json starts = ordered_json::array();
  for (const StartResult& s : r.starts)
    starts.push_back({{"cost", number_or_null(s.cost)}, {"iterations", s.iterations}, {"termination", s.termination}});
  j["fit"] = {{"method",
               "multiple shooting: segments of the log replayed open loop from fitted states (RK4, step <= 1 ms; the inductive motor's fast states ETDRK4, step <= L_a / (2 R_a)), "
               "Ceres Levenberg-Marquardt with bounds on the noise-normalised errors of every logged signal, exact "
               "Jacobian (Jets); round 1 least squares from every start, round 2 with the noise levels of round 1's "
               "errors and a Huber loss"},
              {"segments", r.segments},
              {"segment_s", o.segment_s},
              {"huber", o.huber},
              {"holdout", o.holdout},
              {"seed", o.seed},
              {"cost_guess", number_or_null(r.cost_guess)},
              {"cost", number_or_null(r.cost)},
              {"best_start", r.best_start},
              {"starts", starts},
              {"refit",
               {{"cost", number_or_null(r.refit.cost)}, {"iterations", r.refit.iterations}, {"termination", r.refit.termination}}}};
  j["provenance"] = provenance("identification", &guess, o.seed);
  return j;
}

ordered_json identified_robot_json(const IdentifyResult& r, const Config& guess, const std::string& log_name) {
  ordered_json j;
  j["description"] = "Identified by `ddtune identify` from " + log_name + " (identification.json has the standard errors)";
  ordered_json robot = ordered_json::parse(guess.resolved.at("robot").dump());
  ordered_json motor = ordered_json::parse(guess.resolved.at("motor").dump());
  const RobotParams& a = r.robot;
  const MotorParams& m = r.motor;
  robot["m_body"] = a.m_body;
  robot["m_wheel"] = a.m_wheel;
  robot["I_body"] = a.I_body;
  robot["I_wheel"] = a.I_wheel;
  robot["I_wheel_diam"] = a.I_wheel_diam;
  robot["cg_offset"] = a.cg_offset;
  robot["wheel_radius"] = a.wheel_radius;
  robot["half_track"] = a.half_track;
  robot["viscous_friction"] = std::max(0.0, a.viscous_friction);  // a fit slightly below 0: a true 0 and noise
  motor["K_t"] = m.K_t;
  motor["K_b"] = m.K_b;
  motor["R_a"] = m.R_a;
  motor["L_a"] = m.L_a;
  j["robot"] = robot;
  j["motor"] = motor;
  return j;
}

std::string identification_csv(const IdentifyResult& r, const RobotLog& log) {
  std::string s = "t";
  for (int k = 0; k < kLogSignals; ++k)
    if (log.has(k)) s += std::string(",") + log_signal_name(k) + "_measured," + log_signal_name(k) + "_simulated";
  s += "\n";
  for (std::size_t i = 0; i < log.rows(); ++i) {
    s += format_double(log.t[i]);
    for (int k = 0; k < kLogSignals; ++k)
      if (log.has(k)) {
        const auto ku = static_cast<std::size_t>(k);
        s += "," + format_double(log.signal[ku][i]) + "," +
             format_double(i < r.simulated.size() ? r.simulated[i][ku] : NAN);
      }
    s += "\n";
  }
  return s;
}

std::string identification_figure_script(const RobotLog& log, double holdout_from, bool residuals) {
  int n = 0;
  for (int k = 0; k < kLogSignals; ++k) n += log.has(k);
  const int cols = n > 4 ? 3 : n > 1 ? 2 : 1;
  const int rows = (n + cols - 1) / cols;
  const std::string name = residuals ? "identification_residuals" : "identification";
  std::string s = "set terminal pngcairo size " + std::to_string(520 * cols) + "," + std::to_string(330 * rows + 60) +
                  " font 'Sans,10'\nset output '" + name + ".png'\nset datafile separator ','\n";
  s += "set multiplot layout " + std::to_string(rows) + "," + std::to_string(cols) + " title '" +
       std::string(residuals ? "simulated minus measured" : "measured (points) and the identified model (line)") +
       (std::isfinite(holdout_from) ? ", held out after the dashed line" : "") + "'\n";
  s += "set grid\nset key top right\nset xlabel 't [s]'\n";
  int col = 2;
  for (int k = 0; k < kLogSignals; ++k) {
    if (!log.has(k)) continue;
    s += "set ylabel '" + std::string(log_signal_name(k)) + " [" + log_signal_unit(k) + "]'\n";
    s += "unset arrow\n";
    if (std::isfinite(holdout_from))
      s += "set arrow from " + format_double(holdout_from) + ", graph 0 to " + format_double(holdout_from) +
           ", graph 1 nohead dashtype 2 lc rgb 'gray40'\n";
    if (residuals) {
      s += "plot 'identification.csv' using 1:($" + std::to_string(col + 1) + "-$" + std::to_string(col) +
           ") with lines lc rgb '#c0392b' title 'residual'\n";
    } else {
      s += "plot 'identification.csv' using 1:" + std::to_string(col) +
           " with points pt 7 ps 0.25 lc rgb '#7f8c8d' title 'measured', '' using 1:" + std::to_string(col + 1) +
           " with lines lw 1.5 lc rgb '#1f4e79' title 'model'\n";
    }
    col += 2;
  }
  s += "unset multiplot\nset output\n";
  return s;
}

std::vector<int> parse_signal_list(const std::string& list, const std::string& where) {
  std::vector<int> out;
  for (const std::string& n : split(list)) {
    int s = -1;
    for (int k = 0; k < kLogSignals; ++k)
      if (n == log_signal_name(k)) s = k;
    if (s < 0) throw ConfigError(where, "unknown signal '" + printable(n) + "' (one of " + known_columns().substr(12) + ")");
    for (int q : out)
      if (q == s) throw ConfigError(where, "signal '" + n + "' is named twice");
    out.push_back(s);
  }
  if (out.empty()) throw ConfigError(where, "names no signal");
  std::sort(out.begin(), out.end());
  return out;
}

std::string excitation_csv(const RobotLog& log) {
  std::string s = "t,V_r,V_l\n";
  for (std::size_t k = 0; k < log.rows(); ++k)
    s += format_double(log.t[k]) + "," + format_double(log.V_r[k]) + "," + format_double(log.V_l[k]) + "\n";
  return s;
}

std::string identification_csv_of_log(const RobotLog& log) {
  std::string s = "t,V_r,V_l";
  for (int k = 0; k < kLogSignals; ++k)
    if (log.has(k)) s += std::string(",") + log_signal_name(k);
  s += "\n";
  for (std::size_t i = 0; i < log.rows(); ++i) {
    s += format_double(log.t[i]) + "," + format_double(log.V_r[i]) + "," + format_double(log.V_l[i]);
    for (int k = 0; k < kLogSignals; ++k)
      if (log.has(k)) s += "," + format_double(log.signal[static_cast<std::size_t>(k)][i]);
    s += "\n";
  }
  return s;
}

std::string excitation_figure_script(const RobotLog& log, double v_max) {
  int col = 4;
  int cx = 0, cy = 0, cv = 0, cw = 0;
  for (int k = 0; k < kLogSignals; ++k)
    if (log.has(k)) {
      if (k == kLogX) cx = col;
      if (k == kLogY) cy = col;
      if (k == kLogV) cv = col;
      if (k == kLogOmega) cw = col;
      ++col;
    }
  std::string s = "set terminal pngcairo size 1500,450 font 'Sans,10'\nset output 'excitation.png'\n"
                  "set datafile separator ','\nset grid\nset key top right\n"
                  "set multiplot layout 1,3 title 'the excitation to apply (voltages held row to row) and what the model expects'\n";
  s += "set xlabel 't [s]'\nset ylabel 'V [V]'\nset yrange [" + format_double(-1.05 * v_max) + ":" +
       format_double(1.05 * v_max) + "]\n";
  s += "plot 'excitation_expected.csv' using 1:2 with steps lc rgb '#1f4e79' title 'V_r', '' using 1:3 with steps lc rgb '#c0392b' title 'V_l'\n";
  s += "set autoscale y\n";
  if (cx && cy) {
    s += "set xlabel 'x [m]'\nset ylabel 'y [m]'\nset size ratio -1\n";
    s += "plot 'excitation_expected.csv' using " + std::to_string(cx) + ":" + std::to_string(cy) +
         " with lines lc rgb '#1f4e79' title 'path (model)'\nset size noratio\n";
  } else {
    s += "set multiplot next\n";
  }
  if (cv || cw) {
    s += "set xlabel 't [s]'\nset ylabel 'v [m/s], omega [rad/s]'\nplot ";
    if (cv) s += "'excitation_expected.csv' using 1:" + std::to_string(cv) + " with lines lc rgb '#1f4e79' title 'v'";
    if (cw) s += std::string(cv ? ", " : "") + "'excitation_expected.csv' using 1:" + std::to_string(cw) +
                 " with lines lc rgb '#c0392b' title 'omega'";
    s += "\n";
  }
  s += "unset multiplot\nset output\n";
  return s;
}

ordered_json design_json(const DesignResult& r, const DesignOptions& o, const std::string& robot_name,
                         const Config& robot) {
  ordered_json j;
  j["robot"] = robot_name;
  j["seconds"] = o.seconds;
  j["rate_hz"] = o.rate_hz;
  ordered_json signals = ordered_json::array(), noise = ordered_json::object();
  for (int s : o.signals) {
    signals.push_back(log_signal_name(s));
    noise[log_signal_name(s)] = o.noise[static_cast<std::size_t>(s)];
  }
  j["signals"] = signals;
  j["noise"] = noise;
  ordered_json free = ordered_json::array();
  for (int p : o.free) free.push_back(free_parameter_name(p));
  j["free"] = free;
  j["limits"] = {{"speed_fraction", o.speed_fraction}, {"turn_fraction", o.turn_fraction}};
  j["candidates"] = o.candidates;
  j["chosen"] = r.chosen;
  ordered_json crit = ordered_json::array();
  for (double c : r.criterion) crit.push_back(number_or_null(c));
  j["criterion"] = crit;
  ordered_json pred = ordered_json::object();
  for (const Estimate& e : r.predicted) {
    const bool se = std::isfinite(e.standard_error);
    pred[free_parameter_name(e.parameter)] = {
        {"value", e.value},
        {"unit", free_parameter_unit(e.parameter)},
        {"standard_error", number_or_null(e.standard_error)},
        {"relative_standard_error", se && e.value != 0 ? number_or_null(e.standard_error / std::abs(e.value)) : ordered_json(nullptr)},
        {"identifiable", se}};
  }
  j["predicted"] = pred;
  j["not_identifiable"] = unidentifiable_json(r.unidentifiable);
  j["peak_speed"] = r.peak_speed;
  j["peak_yaw_rate"] = r.peak_yaw_rate;
  j["how"] = "seeded candidate sequences of held voltage pairs (straight runs, turns in place and arcs, 0.3-1.2 s each, "
             "|V_r + V_l| / 2 <= speed_fraction V_max, |V_r - V_l| / 2 <= turn_fraction V_max), each judged by the "
             "standard errors a fit of its log would have: the Fisher information of the free parameters along it at "
             "the robot's own values and these noise levels, the 2 s segments' states profiled out, the last 20 % held "
             "out as `identify` does; the chosen one has the smallest largest relative standard error";
  j["provenance"] = provenance("identification_design", &robot, o.seed);
  return j;
}

std::vector<UncertainParameter> uncertainty_from_identification(const std::filesystem::path& file,
                                                                 const std::vector<UncertainParameter>& base,
                                                                 std::vector<std::string>& notes) {
  const std::string name = file.string();
  const nlohmann::json j = read_json_file(file);
  auto at = [&](const std::string& ptr) { return name + ": " + ptr; };
  if (!j.is_object() || !j.contains("provenance") || !j["provenance"].is_object() ||
      j["provenance"].value("output", std::string()) != "identification")
    throw ConfigError(at("/provenance/output"), "not an identification.json of `ddtune identify`");
  if (!j.contains("estimates") || !j["estimates"].is_object() || j["estimates"].empty())
    throw ConfigError(at("/estimates"), "must be an object of estimates");
  const std::vector<std::string>& allowed = uncertain_parameter_names();
  std::vector<UncertainParameter> out = base;
  auto put = [&](const std::string& n, double spread) {
    for (UncertainParameter& u : out)
      if (u.name == n) {
        u.spread = spread;
        u.distribution = Distribution::kNormal;
        return;
      }
    out.push_back({n, spread, Distribution::kNormal});
  };
  char buf[160];
  for (auto it = j["estimates"].begin(); it != j["estimates"].end(); ++it) {
    const std::string key = it.key(), ptr = "/estimates/" + escape_pointer_token(key);
    if (free_parameter_of(key) < 0) throw ConfigError(at(ptr), "unknown parameter");
    const nlohmann::json& e = it.value();
    if (!e.is_object() || !e.contains("value") || !e["value"].is_number() || !std::isfinite(e["value"].get<double>()))
      throw ConfigError(at(ptr + "/value"), "must be a finite number");
    if (!e.contains("standard_error") || !(e["standard_error"].is_null() || e["standard_error"].is_number()))
      throw ConfigError(at(ptr + "/standard_error"), "must be a number or null");
    if (!e.contains("identifiable") || !e["identifiable"].is_boolean())
      throw ConfigError(at(ptr + "/identifiable"), "must be true or false");
    const double v = e["value"].get<double>();
    const bool known = e["identifiable"].get<bool>() && e["standard_error"].is_number();
    double spread = kUnidentifiedSpread;
    if (known) {
      const double se = e["standard_error"].get<double>();
      if (!std::isfinite(se) || se < 0) throw ConfigError(at(ptr + "/standard_error"), "must be finite and >= 0");
      spread = v != 0 ? std::clamp(se / std::abs(v), 1e-4, 0.5) : kUnidentifiedSpread;
    }
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      notes.push_back(key + " is not varied (not a robot-sample parameter)");
      continue;
    }
    put(key, spread);
    if (key == "K_t") put("K_b", spread);
    std::snprintf(buf, sizeof buf, "%s %.3g %%%s", key.c_str(), 100 * spread,
                  known ? "" : " (not identifiable from the log)");
    notes.push_back(buf);
  }
  return out;
}

}  // namespace ddtune
