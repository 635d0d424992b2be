#include "experiments/deploy/c_export.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <stdexcept>

namespace ddtune {

namespace {

// The C99 text of ddtune's deterministic sin/cos and atan2 (core/base/detmath.h), as
// static functions of the generated file: the same operations in the same order
// as the scalar core, so the exported controller gives the simulator's bits
// whatever the target's libm (which it needs for fabs, fmod and sqrt only, all
// exact).
std::string det_math_c(const std::string& p) {
  std::string c;
  c += "/* Deterministic sin/cos and atan2 (ddtune core/base/detmath.h): IEEE +, -, *, / only, so the\n"
       " * results are the same bits as the simulator's on any C99 compiler without FMA contraction. */\n";
  c += "static int " + p + "_bit(double x, int b) {\n"
       "  unsigned long long u;\n  memcpy(&u, &x, sizeof u);\n  return (int)((u >> b) & 1u);\n}\n\n";
  c += "static void " + p + "_sincos(double x_in, double *s, double *c) {\n"
       "  const double x = fabs(x_in) > 1647099.3291652855 && isfinite(x_in) ? fmod(x_in, 6.28318530717958623200e+00) : x_in;\n"
       "  const double kr = x * 6.36619772367581382433e-01 + 6755399441055744.0;\n"
       "  const double k = kr - 6755399441055744.0;\n"
       "  double r = x - k * 1.57079632673412561417e+00;\n"
       "  double t = r;\n"
       "  double w = k * 6.07710050630396597660e-11;\n"
       "  r = t - w;\n"
       "  w = k * 2.02226624879595063154e-21 - ((t - r) - w);\n"
       "  t = r;\n"
       "  w = k * 2.02226624871116645580e-21;\n"
       "  r = t - w;\n"
       "  w = k * 8.47842766036889956997e-32 - ((t - r) - w);\n"
       "  {\n"
       "    const double hi = r - w;\n"
       "    const double lo = (r - hi) - w;\n"
       "    const double z = hi * hi;\n"
       "    const double v = z * hi;\n"
       "    const double rs = 8.33333333332248946124e-03 + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)));\n"
       "    const double ks = hi - ((z * (0.5 * lo - v * rs) - lo) - v * -1.66666666666666324348e-01);\n"
       "    const double rc = z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * (2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));\n"
       "    const double hz = 0.5 * z;\n"
       "    const double wc = 1.0 - hz;\n"
       "    const double kc = wc + (((1.0 - wc) - hz) + (z * rc - hi * lo));\n"
       "    const int odd = " + p + "_bit(kr, 0), two = " + p + "_bit(kr, 1);\n"
       "    const double s0 = odd ? kc : ks, c0 = odd ? ks : kc;\n"
       "    *s = two ? -s0 : s0;\n"
       "    *c = (two != odd) ? -c0 : c0;\n"
       "  }\n}\n\n";
  c += "static double " + p + "_atan2(double y, double x) {\n"
       "  const double ax = fabs(x), ay = fabs(y);\n"
       "  const int swap = ay > ax;\n"
       "  const double scale = (swap ? ay : ax) > 1e300 ? 0.00390625 : 1.0;\n"
       "  const double num = (swap ? ax : ay) * scale, den = (swap ? ay : ax) * scale;\n"
       "  const int zero = ax == 0.0 && ay == 0.0;\n"
       "  const int inf = ax == HUGE_VAL && ay == HUGE_VAL;\n"
       "  const int high = num >= 0.6875 * den && !zero, mid = num >= 0.4375 * den && !zero;\n"
       "  const double N = high ? num - den : (mid ? 2.0 * num - den : num);\n"
       "  const double D = high ? num + den : (mid ? 2.0 * den + num : den);\n"
       "  const double tt = (zero || inf) ? 0.0 : N / D;\n"
       "  const double ahi = high ? 7.85398163397448278999e-01 : (mid ? 4.63647609000806093515e-01 : 0.0);\n"
       "  const double alo = high ? 3.06161699786838301793e-17 : (mid ? 2.26987774529616870924e-17 : 0.0);\n"
       "  const double z = tt * tt;\n"
       "  const double w = z * z;\n"
       "  const double s1 = z * (3.33333333333329318027e-01 + w * (1.42857142725034663711e-01 + w * (9.09088713343650656196e-02 + w * (6.66107313738753120669e-02 + w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)))));\n"
       "  const double s2 = w * (-1.99999999998764832476e-01 + w * (-1.11111104054623557880e-01 + w * (-7.69187620504482999495e-02 + w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02))));\n"
       "  double a = ahi - ((tt * (s1 + s2) - alo) - tt);\n"
       "  if (swap) a = 1.57079632679489655800e+00 - (a - 6.12323399573676603587e-17);\n"
       "  if (signbit(x) && !(ax == 0.0 && ay != 0.0)) a = 3.1415926535897931160e+00 - (a - 1.2246467991473531772e-16);\n"
       "  return signbit(y) ? -a : a;\n}\n\n";
  return c;
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// Free text for a comment: printable ASCII on one line, no comment terminator.
std::string comment_text(const std::string& s) {
  std::string out;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    out += (u >= 0x20 && u < 0x7f) ? c : ' ';
  }
  // Neither end a comment nor open one inside it (-Wcomment).
  for (const char* bad : {"*/", "/*"})
    for (std::size_t pos; (pos = out.find(bad)) != std::string::npos;) out.replace(pos, 2, bad[0] == '*' ? "* /" : "/ *");
  if (out.size() > 200) out = out.substr(0, 197) + "...";
  return out;
}

// Every number the generated files hold must be finite (c_double refuses
// others too); named here so that the error says which.
void check_finite(const ControllerExport& e) {
  auto check = [](double x, const std::string& name) {
    if (!std::isfinite(x))
      throw std::invalid_argument("export: " + name + " is not a finite number; no code or parameter file is written");
  };
  for (int i = 0; i < Gains::kSize; ++i) check(e.gains[i], Gains::kNames[static_cast<std::size_t>(i)]);
  check(e.gains.K1 * e.gains.K2, "K1 K2");
  check(e.gains.K3 * e.gains.K4, "K3 K4");
  check(e.V_max, "V_max");
  check(e.rate_hz, "the rate");
  check(1.0 / e.rate_hz, "the period 1 / rate");
  check(e.options.heading_gate_radius, "heading_gate_radius");
  check(e.options.K_aw, "K_aw");
}

// A YAML 1.1 and 1.2 double-quoted scalar: a key such as null, true, yes, Off
// or ~ stays the string it is instead of becoming None, True or False.
std::string yaml_quoted(const std::string& s) {
  static const char kHex[] = "0123456789abcdef";
  std::string out = "\"";
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 0xf];
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string yaml_double(double x) {
  // A YAML float ROS 2 reads as a double (never an integer): c_double's digits.
  return c_double(x);
}

}  // namespace

std::string c_double(double x) {
  if (!std::isfinite(x)) throw std::invalid_argument("c_double: not a finite number");
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

bool is_c_prefix(const std::string& p) {
  if (p.empty() || p.size() > 40) return false;
  if (!(std::islower(static_cast<unsigned char>(p[0])) || p[0] == '_')) return false;
  return std::all_of(p.begin(), p.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
  });
}

bool is_ros_node_name(const std::string& name) {
  if (name == "/**") return true;
  if (name.empty() || name.size() > 200 || name.back() == '/') return false;
  std::size_t i = name[0] == '/' ? 1 : 0;
  while (i < name.size()) {
    const std::size_t end = std::min(name.find('/', i), name.size());
    if (end == i) return false;
    if (!(std::isalpha(static_cast<unsigned char>(name[i])) || name[i] == '_')) return false;
    for (std::size_t k = i; k < end; ++k)
      if (!(std::isalnum(static_cast<unsigned char>(name[k])) || name[k] == '_')) return false;
    i = end + 1;
  }
  return true;
}

namespace {

// The comment block both files start with: generator, robot, cost, controller, verdict.
std::string provenance_comment(const ControllerExport& e, AntiWindup aw) {
  std::string prov;
  prov += " * Generated by ddtune " + comment_text(e.version) + " (`ddtune export`) on " + comment_text(e.date) +
          ". Do not edit: regenerate.\n";
  if (!e.robot.empty()) prov += " * Robot: " + comment_text(e.robot) + "\n";
  if (!e.cost.empty()) prov += " * Cost: " + comment_text(e.cost) + "\n";
  prov += std::string(" * Controller: ddtune's sampled mode (docs/MODEL.md section 6) at ") + c_double(e.rate_hz) +
          " Hz, anti_windup " + enum_name(aw) + ", integrator_init " + enum_name(e.options.integrator_init) +
          ".\n";
  if (!e.deployment.empty()) prov += " * Tuned and checked for: " + comment_text(e.deployment) + "\n";
  if (!e.verdict.empty()) prov += " * " + comment_text(e.verdict) + "\n";

  return prov;
}

std::string c_header(const ControllerExport& e, AntiWindup aw, const std::string& prov) {
  const std::string p = e.prefix, P = upper(e.prefix);
  const Gains& g = e.gains;
  const double period = 1.0 / e.rate_hz;
  auto def = [&](const std::string& name, const std::string& value, const std::string& what) {
    return "#define " + P + "_" + name + " (" + value + ")  /* " + what + " */\n";
  };
  std::string h;
  h += "/* " + p + ".h: the nonlinear PID tracking controller of a differential-drive robot\n";
  h += " * (Zangina et al.) with gains tuned by ddtune.\n" + prov;
  h += " *\n";
  h += " * Plain C99 and <math.h>: no allocation, no globals; the integrator state is the\n";
  h += " * caller's " + p + "_state. Call " + p + "_init once with the first target sample and\n";
  h += " * measurement, then " + p + "_step every period with the target sample at that time,\n";
  h += " * the measured state and the period dt; apply the two voltages until the next call.\n";
  h += " * Compiled with -ffp-contract=off it reproduces ddtune's sampled-mode runs bit for bit.\n";
  h += " */\n";
  h += "#ifndef " + P + "_H\n#define " + P + "_H\n\n";
  h += "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n";
  h += "/* Tuned gains (docs/MODEL.md section 6). */\n";
  h += def("K1", c_double(g.K1), "weight of the distance term [1/m]");
  h += def("K2", c_double(g.K2), "heading weight in the proportional term [m/rad]");
  h += def("K3", c_double(g.K3), "weight of the derivative term [s/m]");
  h += def("K4", c_double(g.K4), "heading weight in the derivative term [m/rad]");
  h += def("KP_TAU", c_double(g.KP_tau), "PI proportional gain, V per unit of Err [V]");
  h += def("KI_TAU", c_double(g.KI_tau), "PI integral gain [V/s]");
  h += def("K1K2", c_double(g.K1 * g.K2), "K1 K2, as ddtune forms it");
  h += def("K3K4", c_double(g.K3 * g.K4), "K3 K4, as ddtune forms it");
  h += "/* Limits and options. */\n";
  h += def("V_MAX", c_double(e.V_max), "supply voltage, the limiter's bound [V]");
  h += def("HEADING_GATE_RADIUS", c_double(e.options.heading_gate_radius), "below it e_phi = 0 [m]");
  if (aw == AntiWindup::kBackCalculation) h += def("K_AW", c_double(e.options.K_aw), "back-calculation gain [-]");
  h += def("RATE_HZ", c_double(e.rate_hz), "controller rate [Hz]");
  h += def("PERIOD", c_double(period), "controller period dt = 1 / rate [s]");
  h += def("Z_STEPS", std::to_string(e.z_steps), "integrator: simulation steps per period");
  h += def("Z_SUBSTEPS", std::to_string(e.substeps), "integrator: RK4 sub-steps per simulation step");
  h += "\n/* The target at the sample time: position [m] and velocity [m/s], world frame. */\n";
  h += "typedef struct {\n  double x, y, vx, vy;\n} " + p + "_target;\n\n";
  h += "/* The measured state: position [m], heading [rad], speed [m/s], yaw rate [rad/s]. */\n";
  h += "typedef struct {\n  double x, y, phi, v, omega;\n} " + p + "_measurement;\n\n";
  h += "/* The controller's state, owned by the caller: the two PI integrators. */\n";
  h += "typedef struct {\n  double z_r, z_l;\n} " + p + "_state;\n\n";
  h += "/* Motor voltages after the limiter [V]: right and left. */\n";
  h += "typedef struct {\n  double V_r, V_l;\n} " + p + "_output;\n\n";
  h += "/* Integrator initialisation (" + std::string(enum_name(e.options.integrator_init)) + ") from the first sample. */\n";
  h += "void " + p + "_init(" + p + "_state *state, const " + p + "_target *target, const " + p +
       "_measurement *meas);\n\n";
  h += "/* One controller period: the voltages for the sample, and the integrators advanced over dt [s]. */\n";
  h += p + "_output " + p + "_step(" + p + "_state *state, const " + p + "_target *target, const " + p +
       "_measurement *meas, double dt);\n\n";
  h += "#ifdef __cplusplus\n}\n#endif\n\n#endif /* " + P + "_H */\n";

  return h;
}

// The source's tracking errors (with the heading gate) and limiter, the integrator rate under `aw`.
std::string c_errors_limiter_rate(const ControllerExport& e, AntiWindup aw) {
  const std::string p = e.prefix, P = upper(e.prefix);
  const Gains& g = e.gains;
  std::string c;
  c += "/* Tracking errors in the robot frame and their derivatives, with the heading gate. */\n";
  c += "typedef struct {\n  double e_long, e_phi, e_long_dot, e_phi_dot;\n} " + p + "_errors;\n\n";
  c += "static " + p + "_errors " + p + "_tracking_errors(const " + p + "_target *t, const " + p +
       "_measurement *m, double c, double s) {\n";
  c += "  " + p + "_errors e;\n";
  c += "  const double e_x = t->x - m->x;\n";
  c += "  const double e_y = t->y - m->y;\n";
  c += "  const double er2 = e_x * e_x + e_y * e_y;\n";
  c += "  const double e_r = er2 <= 0.0 ? 0.0 : sqrt(er2);\n";
  c += "  const double e_lat = -e_x * s + e_y * c;\n";
  c += "  double e_lat_dot;\n";
  c += "  e.e_long = e_x * c + e_y * s;\n";
  c += "  e.e_long_dot = t->vx * c + t->vy * s - m->v + m->omega * e_lat;\n";
  c += "  e_lat_dot = -t->vx * s + t->vy * c - m->omega * e.e_long;\n";
  c += "  if (e_r < " + P + "_HEADING_GATE_RADIUS || er2 == 0.0) {\n";
  c += "    e.e_phi = 0.0; /* no direction to the target */\n";
  c += "    e.e_phi_dot = -m->omega;\n";
  c += "  } else {\n";
  c += "    e.e_phi = " + p + "_atan2(e_lat, e.e_long);\n";
  c += "    e.e_phi_dot = (e.e_long * e_lat_dot - e_lat * e.e_long_dot) / er2;\n";
  c += "  }\n";
  c += "  return e;\n}\n\n";
  c += "/* sign(x) min(|x|, V_max) */\nstatic double " + p + "_limit(double x) {\n";
  c += "  if (x > " + P + "_V_MAX) return " + P + "_V_MAX;\n";
  c += "  if (x < -" + P + "_V_MAX) return -" + P + "_V_MAX;\n";
  c += "  return x;\n}\n\n";
  c += "/* Integrator rate under the anti-windup option (" + std::string(enum_name(aw)) + "). */\n";
  c += "static double " + p + "_integrator_rate(double err, double v_cmd, double v) {\n";
  switch (aw) {
    case AntiWindup::kClamp:
      c += "  (void)v;\n";
      c += "  if (fabs(v_cmd) > " + P + "_V_MAX && err * v_cmd > 0) return 0.0; /* saturated and winding up */\n";
      c += "  return err;\n";
      break;
    case AntiWindup::kBackCalculation:
      if (g.KI_tau == 0.0) {
        c += "  (void)v_cmd;\n  (void)v;\n  return err; /* KI_tau = 0: no correction */\n";
      } else {
        c += "  return err + " + P + "_K_AW * (v - v_cmd) / " + P + "_KI_TAU;\n";
      }
      break;
    default:
      c += "  (void)v_cmd;\n  (void)v;\n  return err;\n";
  }
  c += "}\n\n";
  return c;
}

// The source's p_init and p_step.
std::string c_init_step(const ControllerExport& e) {
  const std::string p = e.prefix, P = upper(e.prefix);
  const bool dc = e.options.integrator_init == IntegratorInit::kDerivativeConsistent;
  std::string c;
  c += "void " + p + "_init(" + p + "_state *state, const " + p + "_target *target, const " + p +
       "_measurement *meas) {\n";
  if (dc) {
    c += "  /* derivative_consistent: z(0) = K3 (e_long(0) +- K4 e_phi(0)) */\n";
    c += "  double c0, s0;\n";
    c += "  " + p + "_sincos(meas->phi, &s0, &c0);\n";
    c += "  const " + p + "_errors e = " + p + "_tracking_errors(target, meas, c0, s0);\n";
    c += "  state->z_r = " + P + "_K3 * (e.e_long + " + P + "_K4 * e.e_phi);\n";
    c += "  state->z_l = " + P + "_K3 * (e.e_long - " + P + "_K4 * e.e_phi);\n";
  } else {
    c += "  /* zero: z(0) = 0 */\n  (void)target;\n  (void)meas;\n";
    c += "  state->z_r = 0.0;\n  state->z_l = 0.0;\n";
  }
  c += "}\n\n";
  c += p + "_output " + p + "_step(" + p + "_state *state, const " + p + "_target *target, const " + p +
       "_measurement *meas, double dt) {\n";
  c += "  double c, s;\n";
  c += "  " + p + "_sincos(meas->phi, &s, &c);\n";
  c += "  const " + p + "_errors e = " + p + "_tracking_errors(target, meas, c, s);\n";
  c += "  /* Err_1 (right, +) and Err_2 (left, -) of the paper's Eq. 46 */\n";
  c += "  const double dist = " + P + "_K1 * e.e_long + " + P + "_K3 * e.e_long_dot;\n";
  c += "  const double head = " + P + "_K1K2 * e.e_phi + " + P + "_K3K4 * e.e_phi_dot;\n";
  c += "  const double err_r = dist + head;\n";
  c += "  const double err_l = dist - head;\n";
  c += "  /* PI and limiter */\n";
  c += "  const double v_cmd_r = " + P + "_KP_TAU * err_r + " + P + "_KI_TAU * state->z_r;\n";
  c += "  const double v_cmd_l = " + P + "_KP_TAU * err_l + " + P + "_KI_TAU * state->z_l;\n";
  c += "  " + p + "_output out;\n";
  c += "  double rate_r, rate_l, h6;\n";
  c += "  long i;\n";
  c += "  out.V_r = " + p + "_limit(v_cmd_r);\n";
  c += "  out.V_l = " + p + "_limit(v_cmd_l);\n";
  c += "  rate_r = " + p + "_integrator_rate(err_r, v_cmd_r, out.V_r);\n";
  c += "  rate_l = " + p + "_integrator_rate(err_l, v_cmd_l, out.V_l);\n";
  c += "  /* z += dt rate, as ddtune's RK4 computes it for a rate held over dt (see the header) */\n";
  c += "  h6 = dt / " + P + "_Z_STEPS / " + P + "_Z_SUBSTEPS / 6.0;\n";
  c += "  for (i = 0; i < (long)" + P + "_Z_STEPS * " + P + "_Z_SUBSTEPS; ++i) {\n";
  c += "    state->z_r = state->z_r + h6 * (rate_r + 2.0 * (rate_r + rate_r) + rate_r);\n";
  c += "    state->z_l = state->z_l + h6 * (rate_l + 2.0 * (rate_l + rate_l) + rate_l);\n";
  c += "  }\n";
  c += "  return out;\n}\n";
  return c;
}

}  // namespace

GeneratedCode generate_c_controller(const ControllerExport& e) {
  if (!is_c_prefix(e.prefix)) throw std::invalid_argument("generate_c_controller: bad prefix");
  check_finite(e);
  const std::string p = e.prefix;
  const AntiWindup aw = e.options.anti_windup == AntiWindup::kInvalid ? AntiWindup::kNone : e.options.anti_windup;
  const std::string prov = provenance_comment(e, aw);
  const std::string h = c_header(e, aw, prov);
  std::string c;
  c += "/* " + p + ".c: see " + p + ".h.\n" + prov + " */\n";
  c += "#include \"" + p + ".h\"\n\n#include <math.h>\n#include <string.h>\n\n";
  c += det_math_c(p);
  c += c_errors_limiter_rate(e, aw);
  c += c_init_step(e);
  return {h, c};
}

std::string ros2_params_yaml(const ControllerExport& e, const std::string& node_name) {
  if (!is_ros_node_name(node_name)) throw std::invalid_argument("ros2_params_yaml: bad node name");
  check_finite(e);
  const AntiWindup aw = e.options.anti_windup == AntiWindup::kInvalid ? AntiWindup::kNone : e.options.anti_windup;
  std::string y;
  y += "# ROS 2 parameters of the tuned controller. Generated by ddtune " + comment_text(e.version) + " on " +
       comment_text(e.date) + ".\n";
  if (!e.robot.empty()) y += "# Robot: " + comment_text(e.robot) + "\n";
  if (!e.cost.empty()) y += "# Cost: " + comment_text(e.cost) + "\n";
  // The node name always quoted: a name YAML reads as null or a boolean (null, true, yes, Off, ~) stays a name.
  y += yaml_quoted(node_name) + ":\n  ros__parameters:\n";
  y += "    rate_hz: " + yaml_double(e.rate_hz) + "\n";
  y += "    period_s: " + yaml_double(1.0 / e.rate_hz) + "\n";
  y += "    gains:\n";
  for (int i = 0; i < Gains::kSize; ++i)
    y += std::string("      ") + Gains::kNames[static_cast<std::size_t>(i)] + ": " + yaml_double(e.gains[i]) + "\n";
  y += "    limits:\n";
  y += "      V_max: " + yaml_double(e.V_max) + "\n";
  y += "    heading_gate_radius: " + yaml_double(e.options.heading_gate_radius) + "\n";
  y += std::string("    anti_windup: \"") + enum_name(aw) + "\"\n";
  y += "    K_aw: " + yaml_double(e.options.K_aw) + "\n";
  y += std::string("    integrator_init: \"") + enum_name(e.options.integrator_init) + "\"\n";
  return y;
}

}  // namespace ddtune
