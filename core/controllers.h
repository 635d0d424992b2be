// Baseline tracking controllers behind one dispatch point with the paper's
// NL-PID (docs/CONTROLLERS.md). `controller.law` picks one; the default, "nlpid",
// is the paper's controller of core/model.h, called exactly as before, so every
// NL-PID result is unchanged bit for bit. Each law is written once for any
// scalar T (double, ceres::Jet), uses the same plant, motors, V_max limiter and
// targets, and reads its gains from the same six slots K1..KI_tau (so every
// tuner, search space and Jet path works unchanged); what each slot means is
// given per law below, and slots a law does not use are not tuned
// (law_free_gains).
//
// Reference pose of a target sample p_T, p_T', p_T'' (a point moving on the
// plane; the robot should be on it, heading along its velocity):
//   v_r = |p_T'|, theta_r = atan2(p_T'_y, p_T'_x), omega_r = (p_T'_x p_T''_y - p_T'_y p_T''_x) / v_r^2.
// A target slower than kReferenceMinSpeed has no heading: theta_r := phi (e_3 = 0)
// and omega_r := 0. Errors of the reference seen from the robot (Kanayama's):
//   e_1 = cos(phi) (x_r - x) + sin(phi) (y_r - y),  e_2 = -sin(phi) (x_r - x) + cos(phi) (y_r - y),
//   e_3 = wrap(theta_r - phi) in (-pi, pi].
// For the unicycle x' = v cos(phi), y' = v sin(phi), phi' = omega they obey
//   e_1' = omega e_2 - v + v_r cos(e_3),  e_2' = -omega e_1 + v_r sin(e_3),  e_3' = omega_r - omega.
//
// 1. Kanayama et al. (1990), "A stable tracking control method for an autonomous
//    mobile robot", Proc. IEEE ICRA, pp. 384-389, Eq. (4):
//      v = v_r cos(e_3) + K_x e_1,   omega = omega_r + v_r (K_y e_2 + K_theta sin(e_3))
//    Closed loop (unicycle): e_1' = omega e_2 - K_x e_1, e_2' = -omega e_1 + v_r sin(e_3),
//    e_3' = -v_r (K_y e_2 + K_theta sin(e_3)).
//    Slots: K1 = K_x [1/s], K2 = K_y [1/m^2], K3 = K_theta [1/m], K4 unused,
//    KP_tau, KI_tau: the inner PI per wheel (below).
//
// 2. Samson's time-varying law: the nonlinear tracking law of Samson (1993),
//    "Mobile robot control, part 2: control of chained systems and application
//    to path following and time-varying point stabilization of wheeled
//    vehicles", INRIA report (see also Samson and Ait-Abderrahim, ICRA 1991, and
//    De Luca, Oriolo, Samson, "Feedback control of a nonholonomic car-like
//    robot", 1998), whose gains vary in time with the reference, plus Samson's
//    time-varying term that keeps the robot moving when the reference stops:
//      k(t) = 2 zeta sqrt(omega_r^2 + b v_r^2 + g_0^2)
//      v = v_r cos(e_3) + k(t) e_1
//      omega = omega_r + b v_r sinc(e_3) e_2 + k(t) e_3 + k_t e_2 sin(t)
//    Closed loop (unicycle): e_1' = omega e_2 - k e_1, e_2' = -omega e_1 + v_r sin(e_3),
//    e_3' = -b v_r sinc(e_3) e_2 - k e_3 - k_t e_2 sin(t); without the last term
//    V = (e_1^2 + e_2^2)/2 + e_3^2/(2b) has V' = -k e_1^2 - (k/b) e_3^2. The
//    floor g_0 and the term k_t e_2 sin(t) (unit frequency, as Samson's sin t)
//    are ddtune's parameterisation of Samson's construction, written from the
//    cited literature's structure, not copied from the report.
//    Slots: K1 = zeta [-], K2 = b [1/m^2], K3 = k_t [1/(m s)], K4 = g_0 [1/s],
//    KP_tau, KI_tau: the inner PI per wheel.
//
// Inner PI per wheel (laws 1 and 2): the kinematic command (v_d, omega_d) as
// wheel speeds w_d = (v_d +- L omega_d) / R, then per wheel
//      Err = w_d - w,  V_cmd = KP_tau Err + KI_tau z,  z' = Err (anti-windup as configured),
//      V = sat_{V_max}(V_cmd).
//
// 3. Dynamic feedback linearisation with the robot and motor model inverted
//    (Oriolo, De Luca, Vendittelli (2002), "WMR control via dynamic feedback
//    linearization: design, implementation, and experimental validation", IEEE
//    TCST 10(6), pp. 835-852): the flat output p = (x, y) has
//    p'' = v' (cos phi, sin phi) + v omega (-sin phi, cos phi); with
//      a = p_T'' + k_p (p_T - p) + k_d (p_T' - p')
//      v'_d = a_x cos(phi) + a_y sin(phi),  omega_d = (a_y cos(phi) - a_x sin(phi)) / v_s
//    (v_s = v, held at +-kFblinMinSpeed near the singularity v = 0), the position
//    error obeys e'' + k_d e' + k_p e = 0 while omega follows omega_d. The
//    robot's v is the dynamic extension (a state of the plant, not of the
//    controller); omega follows omega_d through omega'_d = k_omega (omega_d - omega).
//    The torques that give (v'_d, omega'_d) come from inverting MODEL.md section 4,
//      tau_r + tau_l = R (m_eff v'_d - m_d d omega^2),  tau_r - tau_l = (R / L) (I_eff omega'_d + m_d d omega v),
//    and the voltages from inverting the motors (section 5, the algebraic motor;
//    L_a is ignored even with motor.inductance), wheel by wheel:
//      i = (tau + b_v w) / (N K_t),  V_cmd = R_a i + K_b g w,  V = sat_{V_max}(V_cmd).
//    No inner PI (the inversion does its work; the integrators stay 0).
//    Slots: K1 = k_p [1/s^2], K2 = k_d [1/s], K3 = k_omega [1/s]; K4, KP_tau, KI_tau unused.
//
// Non-smooth points besides the NL-PID's: the reference-heading switch below
// kReferenceMinSpeed, the wrap of e_3 at +-pi, the speed floor of law 3.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "core/model.h"

namespace ddtune {

// ---------------------------------------------------------------- the NL-PID (the paper's law)

template <typename T, typename P>
DDTUNE_INLINE TrackingErrors<T> tracking_errors(const PlantT<P>& p, const TargetSample& tg, const State<T>& X,
                                                const T& c, const T& s) {
  TrackingErrors<T> e;
  e.e_x = tg.x - X[kX];
  e.e_y = tg.y - X[kY];
  const T er2 = e.e_x * e.e_x + e.e_y * e.e_y;
  e.e_r = safe_sqrt(er2);
  e.e_long = e.e_x * c + e.e_y * s;
  e.e_lat = -e.e_x * s + e.e_y * c;
  const T& v = X[kV];
  const T& omega = X[kOmega];
  e.e_long_dot = tg.vx * c + tg.vy * s - v + omega * e.e_lat;
  const T e_lat_dot = -tg.vx * s + tg.vy * c - omega * e.e_long;
  // Heading gate: strict <, and always at e_r = 0 where atan2 has no direction.
  const auto gate = mask_or(value_of(e.e_r) < p.opt.heading_gate_radius, value_of(er2) == 0.0);
  e.e_phi = choose(gate, []() DDTUNE_LAMBDA_INLINE { return T(0.0); },
                   [&]() DDTUNE_LAMBDA_INLINE { return det::atan2(e.e_lat, e.e_long); });
  e.e_phi_dot = select(gate, T(-omega), T((e.e_long * e_lat_dot - e.e_lat * e.e_long_dot) / er2));
  return e;
}

/// Integrator rate of one motor loop under the anti-windup option.
template <typename T, typename P>
DDTUNE_INLINE T integrator_rate(const PlantT<P>& p, const T& Err, const T& V_cmd, const T& V, const T& KI) {
  switch (p.opt.anti_windup) {
    case AntiWindup::kClamp:
      return select(mask_and(value_of(abs_of(V_cmd)) > p.Vmax, value_of(Err) * value_of(V_cmd) > 0.0), T(0.0), Err);
    case AntiWindup::kBackCalculation:
      return select(value_of(KI) == 0.0, Err, T(Err + p.opt.K_aw * (V - V_cmd) / KI));
    default:
      return Err;
  }
}

/// The inner loop every law with a wheel-speed error shares (the NL-PID,
/// Kanayama, Samson): from u.Err_r, u.Err_l, the PI V_cmd = KP_tau Err +
/// KI_tau z, the V_max limiter, and the integrator rates under the
/// anti-windup option.
template <typename T, typename P>
DDTUNE_INLINE void wheel_pi_voltages(const PlantT<P>& p, const T& KP_tau, const T& KI_tau, const State<T>& X,
                                     ControlSignals<T>& u) {
  u.V_cmd_r = KP_tau * u.Err_r + KI_tau * X[kZr];
  u.V_cmd_l = KP_tau * u.Err_l + KI_tau * X[kZl];
  u.V_r = limit_symmetric(u.V_cmd_r, p.Vmax);
  u.V_l = limit_symmetric(u.V_cmd_l, p.Vmax);
  u.zdot_r = integrator_rate(p, u.Err_r, u.V_cmd_r, u.V_r, KI_tau);
  u.zdot_l = integrator_rate(p, u.Err_l, u.V_cmd_l, u.V_l, KI_tau);
}

/// The gains as the controller uses them, with the products K1 K2 and K3 K4
/// formed once per rollout rather than at every stage.
template <typename T>
struct ControllerCoefficients {
  T K1, K1K2, K3, K3K4, KP_tau, KI_tau;
  explicit ControllerCoefficients(const GainsT<T>& g)
      : K1(g.K1), K1K2(g.K1 * g.K2), K3(g.K3), K3K4(g.K3 * g.K4), KP_tau(g.KP_tau), KI_tau(g.KI_tau) {}
};

/// The controller (the paper's Eqs. 32-47) at (t, X) with cos/sin of phi given.
template <typename T, typename P>
DDTUNE_INLINE ControlSignals<T> control(const PlantT<P>& p, const ControllerCoefficients<T>& g, const TargetSample& tg,
                          const State<T>& X, const T& c, const T& s) {
  ControlSignals<T> u;
  u.err = tracking_errors(p, tg, X, c, s);
  const TrackingErrors<T>& e = u.err;
  const T dist = g.K1 * e.e_long + g.K3 * e.e_long_dot;
  const T head = g.K1K2 * e.e_phi + g.K3K4 * e.e_phi_dot;
  u.Err_r = dist + head;
  u.Err_l = dist - head;
  wheel_pi_voltages(p, g.KP_tau, g.KI_tau, X, u);
  return u;
}

// ---------------------------------------------------------------- the other laws

inline constexpr double kReferenceMinSpeed = 1e-6;  ///< [m/s]
inline constexpr double kFblinMinSpeed = 0.05;      ///< [m/s]

/// The law's JSON name ("nlpid", "kanayama", "samson", "fblin") and back (kInvalid if unknown).
const char* control_law_name(ControlLaw law);
ControlLaw control_law_from_name(const std::string& name);
const std::vector<std::string>& control_law_names();
/// The gain slots the law uses (indices into GainsT), for the search space.
std::vector<int> law_free_gains(ControlLaw law);
/// A stable start for tuning a law on a robot of the paper's size (the NL-PID: the paper's gains).
Gains law_default_gains(ControlLaw law);

/// The reference pose of a target sample (see the file comment).
struct ReferencePose {
  double theta = 0, v = 0, omega = 0;
  bool moving = false;  ///< v >= kReferenceMinSpeed: theta and omega are defined
};

inline ReferencePose reference_pose(const TargetSample& tg) {
  ReferencePose r;
  r.v = std::sqrt(tg.vx * tg.vx + tg.vy * tg.vy);
  r.moving = r.v >= kReferenceMinSpeed;
  if (r.moving) {
    r.theta = det::atan2(tg.vy, tg.vx);
    r.omega = (tg.vx * tg.ay - tg.vy * tg.ax) / (r.v * r.v);
  }
  return r;
}

/// Kanayama's errors (e_1, e_2, e_3) of the reference seen from the robot at pose (x, y, phi).
template <typename T>
struct PoseErrors {
  T e1, e2, e3;
};

template <typename T>
PoseErrors<T> pose_errors(const TargetSample& tg, const ReferencePose& r, const T& x, const T& y, const T& phi,
                          const T& c, const T& s) {
  const T dx = tg.x - x, dy = tg.y - y;
  PoseErrors<T> e{c * dx + s * dy, -s * dx + c * dy, T(0.0)};
  if (r.moving) {
    const T d = r.theta - phi;
    e.e3 = det::atan2(det::sin(d), det::cos(d));
  }
  return e;
}

/// A kinematic command: forward speed and yaw rate.
template <typename T>
struct KinematicCommand {
  T v, omega;
};

template <typename T>
KinematicCommand<T> kanayama_command(const GainsT<T>& g, const ReferencePose& r, const PoseErrors<T>& e) {
  return {r.v * det::cos(e.e3) + g.K1 * e.e1, r.omega + r.v * (g.K2 * e.e2 + g.K3 * det::sin(e.e3))};
}

/// sin(x)/x, with its Taylor series near 0 (smooth for Jets).
template <typename T>
T sinc_of(const T& x) {
  if (std::abs(value_of(x)) < 1e-4) return T(1.0) - x * x * (1.0 / 6.0);
  return det::sin(x) / x;
}

template <typename T>
KinematicCommand<T> samson_command(const GainsT<T>& g, const ReferencePose& r, const PoseErrors<T>& e, double t) {
  using std::sqrt;
  const T k = 2.0 * g.K1 * sqrt(r.omega * r.omega + g.K2 * (r.v * r.v) + g.K4 * g.K4);
  return {r.v * det::cos(e.e3) + k * e.e1,
          r.omega + g.K2 * r.v * sinc_of(e.e3) * e.e2 + k * e.e3 + g.K3 * e.e2 * det::sin(t)};
}

/// Law 3's outer loop: the wanted v' and omega at state (x, y, phi, v) (see the file comment).
template <typename T>
struct FblinCommand {
  T v_dot, omega;
};

template <typename T>
FblinCommand<T> fblin_command(const GainsT<T>& g, const TargetSample& tg, const T& x, const T& y, const T& v,
                              const T& c, const T& s) {
  const T ax = tg.ax + g.K1 * (tg.x - x) + g.K2 * (tg.vx - v * c);
  const T ay = tg.ay + g.K1 * (tg.y - y) + g.K2 * (tg.vy - v * s);
  T vs = v;
  if (std::abs(value_of(v)) < kFblinMinSpeed) vs = T(value_of(v) < 0 ? -kFblinMinSpeed : kFblinMinSpeed);
  return {ax * c + ay * s, (ay * c - ax * s) / vs};
}

namespace detail {

template <typename T>
void wheel_pi(const Plant& p, const GainsT<T>& g, const State<T>& X, const KinematicCommand<T>& cmd,
              ControlSignals<T>& u) {
  const T wr_d = (cmd.v + p.L * cmd.omega) * p.inv_R;
  const T wl_d = (cmd.v - p.L * cmd.omega) * p.inv_R;
  const T wr = (X[kV] + p.L * X[kOmega]) * p.inv_R;
  const T wl = (X[kV] - p.L * X[kOmega]) * p.inv_R;
  u.Err_r = wr_d - wr;
  u.Err_l = wl_d - wl;
  wheel_pi_voltages(p, g.KP_tau, g.KI_tau, X, u);
}

template <typename T>
void fblin_voltages(const Plant& p, const GainsT<T>& g, const TargetSample& tg, const State<T>& X, const T& c,
                    const T& s, ControlSignals<T>& u) {
  const T& v = X[kV];
  const T& omega = X[kOmega];
  const FblinCommand<T> cmd = fblin_command(g, tg, X[kX], X[kY], v, c, s);
  const T omega_dot = g.K3 * (cmd.omega - omega);
  const T tau_sum = p.R * (p.mass_eff * cmd.v_dot - p.d_md * omega * omega);
  const T tau_diff = (p.R / p.L) * (p.inertia_eff * omega_dot + p.d_md * omega * v);
  const T tau_r = 0.5 * (tau_sum + tau_diff), tau_l = 0.5 * (tau_sum - tau_diff);
  const T w_r = (v + p.L * omega) * p.inv_R, w_l = (v - p.L * omega) * p.inv_R;
  u.V_cmd_r = p.Ra * (tau_r + p.bv * w_r) / p.NKt + p.Kbg * w_r;
  u.V_cmd_l = p.Ra * (tau_l + p.bv * w_l) / p.NKt + p.Kbg * w_l;
  u.V_r = limit_symmetric(u.V_cmd_r, p.Vmax);
  u.V_l = limit_symmetric(u.V_cmd_l, p.Vmax);
  u.Err_r = u.Err_l = T(0.0);
  u.zdot_r = u.zdot_l = T(0.0);
}

}  // namespace detail

/// The gains of any law as the rollout holds them: the NL-PID's pre-multiplied
/// coefficients and the plain slots for the other laws.
template <typename T>
struct LawCoefficients {
  ControllerCoefficients<T> nlpid;
  GainsT<T> g;
  explicit LawCoefficients(const GainsT<T>& gains) : nlpid(gains), g(gains) {}
};

/// The one dispatch point: the configured law (p.opt.law) at (t, X), with cos
/// and sin of phi given; t is the target sample's time.
template <typename T>
DDTUNE_INLINE ControlSignals<T> control_law(const Plant& p, const LawCoefficients<T>& k, const TargetSample& tg,
                                            const State<T>& X, const T& c, const T& s) {
  if (p.opt.law == ControlLaw::kNlpid) return control(p, k.nlpid, tg, X, c, s);
  ControlSignals<T> u;
  u.err = tracking_errors(p, tg, X, c, s);
  if (p.opt.law == ControlLaw::kFblin) {
    detail::fblin_voltages(p, k.g, tg, X, c, s, u);
    return u;
  }
  const ReferencePose r = reference_pose(tg);
  const PoseErrors<T> e = pose_errors(tg, r, X[kX], X[kY], X[kPhi], c, s);
  const KinematicCommand<T> cmd =
      p.opt.law == ControlLaw::kKanayama ? kanayama_command(k.g, r, e) : samson_command(k.g, r, e, tg.t);
  detail::wheel_pi(p, k.g, X, cmd, u);
  return u;
}

/// Batched lanes (P = Vd<W>) run the NL-PID only (batch_compatible refuses the
/// other laws, which then run as scalar rollouts).
template <typename T, typename P>
DDTUNE_INLINE ControlSignals<T> control(const PlantT<P>& p, const LawCoefficients<T>& k, const TargetSample& tg,
                                        const State<T>& X, const T& c, const T& s) {
  if constexpr (is_lanes<T>::value) {
    return control(p, k.nlpid, tg, X, c, s);
  } else {
    return control_law(p, k, tg, X, c, s);
  }
}

}  // namespace ddtune
