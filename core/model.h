// The plant: robot dynamics, DC motors and the motor driver (MODEL.md sections
// 2-5, 6a), written once for any scalar type T, with the signals a controller
// hands it. The control laws, the paper's NL-PID among them, are in
// core/controllers.h; the equations of the NL-PID are quoted here because the
// non-smooth points below are the closed loop's.
//
// State (MODEL.md section 2), always nine slots; the currents are integrated only
// with motor.inductance = true (in the 7-state model they stay 0 and the
// currents are algebraic):
//   X = [x, y, phi, v, omega, z_r, z_l, i_r, i_l]
//
// Dynamics (MODEL.md section 4), centre of gravity a distance d ahead of the axle:
// @f[ (m + 2 I_w / R^2)\,\dot v - m_d d \omega^2 = (\tau_r + \tau_l)/R @f]
// @f[ (I + 2 L^2 I_w / R^2)\,\dot\omega + m_d d \omega v = L(\tau_r - \tau_l)/R @f]
// with m = m_d + 2 m_w and I = I_d + m_d d^2 + 2 m_w L^2 + 2 I_m.
//
// Motors (MODEL.md section 5): e = K_b g w, g = N or 1; i = (V - e)/R_a or
// L_a i' = V - R_a i - e; tau = N K_t i (viscous friction b_v w is subtracted
// inside the dynamics only).
//
// Controller (MODEL.md section 6, the paper's Eq. 46):
// @f[ Err_{1,2} = K_1 (e_{long} \pm K_2 e_\phi) + K_3 (\dot e_{long} \pm K_4 \dot e_\phi) @f]
// @f[ V_{cmd} = K_{P\tau} Err + K_{I\tau} z,\quad \dot z = Err,\quad V = \mathrm{sat}_{V_{max}}(V_{cmd}) @f]
//
// Non-smooth points, where derivatives with respect to the gains are zero or
// undefined: the V_max limiter (zero slope while saturated), the heading gate
// (e_phi jumps to 0 below heading_gate_radius), the clamp anti-windup switch and
// the +-pi wrap of atan2. Gradient-based tuners must be told (see tuner/).
#pragma once

#include <array>
#include <cmath>

#include "core/base/detmath.h"
#include "core/params.h"
#include "core/base/scalar.h"
#include "core/target.h"

namespace ddtune {

enum StateIndex { kX = 0, kY, kPhi, kV, kOmega, kZr, kZl, kIr, kIl, kStateSize };

template <typename T>
using State = std::array<T, kStateSize>;

// The fields of PlantT, listed once (for gathering lanes, see PlantT::gather).
#define DDTUNE_PLANT_FIELDS(X)                                                                                    \
  X(R) X(L) X(N) X(d_md) X(mass_eff) X(inertia_eff) X(Kt) X(Kbg) X(Ra) X(La) X(inv_Ra) X(inv_La) X(Vmax) X(bv) \
  X(inv_R) X(NKt) X(inv_mass_eff) X(inv_inertia_eff) X(v_max)

/// Constants of the closed loop derived once from the parameters. P is double,
/// or Vd<W> for a batch whose lanes have their own robot and motor parameters
/// (the options and the motor model are the same in every lane).
template <typename P>
struct PlantT {
  P R, L, N, d_md;        // wheel radius, half track, gear ratio, m_d d
  P mass_eff, inertia_eff;  // m + 2 I_w/R^2, I + 2 L^2 I_w/R^2
  P Kt, Kbg, Ra, La, inv_Ra, inv_La, Vmax, bv;
  P inv_R, NKt, inv_mass_eff, inv_inertia_eff;  // precomputed so the hot path multiplies
  P v_max;                // no-load speed, for divergence detection
  bool inductance = false;
  ControllerOptions opt;
  /// The motor driver's current limit I_max [A] (docs/MODEL.md section 6a); 0: none.
  double I_max = 0;

  PlantT() = default;
  PlantT(const RobotParams& r, const MotorParams& m, const ControllerOptions& c)
      : R(r.wheel_radius),
        L(r.half_track),
        N(r.gear_ratio),
        d_md(r.m_body * r.cg_offset),
        Kt(m.K_t),
        Kbg(m.K_b * (m.back_emf_through_gear ? r.gear_ratio : 1.0)),
        Ra(m.R_a),
        La(m.L_a),
        inv_Ra(1.0 / m.R_a),
        inv_La(m.L_a > 0 ? 1.0 / m.L_a : 0.0),
        Vmax(m.V_max),
        bv(r.viscous_friction),
        v_max(max_speed(r, m)),
        inductance(m.inductance),
        opt(c) {
    const double mass = r.m_body + 2 * r.m_wheel;
    const double d = r.cg_offset;
    const double inertia = r.I_body + r.m_body * d * d + 2 * r.m_wheel * r.half_track * r.half_track + 2 * r.I_wheel_diam;
    const double Rw = r.wheel_radius;
    mass_eff = mass + 2 * r.I_wheel / (Rw * Rw);
    inertia_eff = inertia + 2 * r.half_track * r.half_track * r.I_wheel / (Rw * Rw);
    inv_R = 1.0 / Rw;
    NKt = r.gear_ratio * m.K_t;
    inv_mass_eff = 1.0 / mass_eff;
    inv_inertia_eff = 1.0 / inertia_eff;
  }

  /// Lane i of the result holds lanes[i]'s constants (P = Vd<W>); the options and
  /// the motor model are lanes[0]'s.
  template <typename Lanes>
  static PlantT gather(const Lanes& lanes) {
    PlantT out;
    for (int i = 0; i < P::kLanes; ++i) {
#define DDTUNE_GATHER(f) out.f.set(i, lanes[i].f);
      DDTUNE_PLANT_FIELDS(DDTUNE_GATHER)
#undef DDTUNE_GATHER
    }
    out.inductance = lanes[0].inductance;
    out.opt = lanes[0].opt;
    out.I_max = lanes[0].I_max;
    return out;
  }
};
using Plant = PlantT<double>;

/// Tracking errors in the robot frame (MODEL.md section 6).
template <typename T>
struct TrackingErrors {
  T e_x, e_y, e_r;         ///< world-frame error and its norm [m]
  T e_long, e_lat, e_phi;  ///< robot-frame error [m], heading error [rad]
  T e_long_dot, e_phi_dot; ///< analytic time derivatives [m/s], [rad/s]
};

/// What the controller outputs at one (t, X).
template <typename T>
struct ControlSignals {
  TrackingErrors<T> err;
  T Err_r, Err_l;      ///< the paper's Err_1 (right), Err_2 (left)
  T V_cmd_r, V_cmd_l;  ///< PI output before the limiter [V]
  T V_r, V_l;          ///< applied voltages [V]
  T zdot_r, zdot_l;    ///< integrator rates, anti-windup applied
};

/// Motor currents and motor-side wheel torques N K_t i at a state.
template <typename T>
struct MotorOutputs {
  T i_r, i_l, tau_r, tau_l;
};

template <typename T, typename P>
DDTUNE_INLINE MotorOutputs<T> motor_outputs(const PlantT<P>& p, const State<T>& X, const T& V_r, const T& V_l) {
  MotorOutputs<T> m;
  if (p.inductance) {
    m.i_r = X[kIr];
    m.i_l = X[kIl];
  } else {
    const T w_r = (X[kV] + p.L * X[kOmega]) * p.inv_R;
    const T w_l = (X[kV] - p.L * X[kOmega]) * p.inv_R;
    m.i_r = (V_r - p.Kbg * w_r) * p.inv_Ra;
    m.i_l = (V_l - p.Kbg * w_l) * p.inv_Ra;
  }
  m.tau_r = p.NKt * m.i_r;
  m.tau_l = p.NKt * m.i_l;
  return m;
}

/// The voltage the motor driver applies for the voltage V asked of it at wheel
/// speed w and current i (docs/MODEL.md section 6a): with a current limit I_max,
/// the quasi-static motor's V is clipped to [e - R_a I_max, e + R_a I_max],
/// e = K_b g w (then to the supply, +-V_max, which wins when the wheel is driven
/// beyond its no-load speed); the inductive motor's V is held at most
/// e + R_a I_max while i >= I_max and at least e - R_a I_max while i <= -I_max,
/// which keeps i from growing past the limit. Without a limit, V itself.
/// Non-smooth where the limit switches.
template <typename T, typename P>
DDTUNE_INLINE T driver_voltage(const PlantT<P>& p, const T& V, const T& w, const T& i) {
  if (!(p.I_max > 0)) return V;
  const T e = p.Kbg * w;
  const T hi = e + p.Ra * p.I_max, lo = e - p.Ra * p.I_max;
  if (p.inductance) {
    const T a = select(mask_and(value_of(i) >= p.I_max, value_of(V) > value_of(hi)), hi, V);
    return select(mask_and(value_of(i) <= -p.I_max, value_of(a) < value_of(lo)), lo, a);
  }
  const T a = select(value_of(V) > value_of(hi), hi, select(value_of(V) < value_of(lo), lo, V));
  return limit_symmetric(a, p.Vmax);
}

/// The applied voltages of both motors at state X for the voltages asked (driver_voltage).
template <typename T, typename P>
DDTUNE_INLINE void driver_voltages(const PlantT<P>& p, const State<T>& X, T& V_r, T& V_l) {
  if (!(p.I_max > 0)) return;
  const T w_r = (X[kV] + p.L * X[kOmega]) * p.inv_R;
  const T w_l = (X[kV] - p.L * X[kOmega]) * p.inv_R;
  V_r = driver_voltage(p, V_r, w_r, X[kIr]);
  V_l = driver_voltage(p, V_l, w_l, X[kIl]);
}

/// Time derivative of the state for the voltages V asked of the motor driver
/// (applied as driver_voltage says) and integrator rates zdot.
template <typename T, typename P>
DDTUNE_INLINE State<T> plant_derivative(const PlantT<P>& p, const State<T>& X, const T& c, const T& s, const T& V_r, const T& V_l,
                          const T& zdot_r, const T& zdot_l) {
  const T& v = X[kV];
  const T& omega = X[kOmega];
  const T w_r = (v + p.L * omega) * p.inv_R;
  const T w_l = (v - p.L * omega) * p.inv_R;
  // The motor driver's current limit, if any (a no-op without one).
  const T Va_r = driver_voltage(p, V_r, w_r, X[kIr]);
  const T Va_l = driver_voltage(p, V_l, w_l, X[kIl]);
  State<T> dX;
  T i_r, i_l;
  if (p.inductance) {
    i_r = X[kIr];
    i_l = X[kIl];
    dX[kIr] = (Va_r - p.Ra * i_r - p.Kbg * w_r) * p.inv_La;
    dX[kIl] = (Va_l - p.Ra * i_l - p.Kbg * w_l) * p.inv_La;
  } else {
    i_r = (Va_r - p.Kbg * w_r) * p.inv_Ra;
    i_l = (Va_l - p.Kbg * w_l) * p.inv_Ra;
    dX[kIr] = T(0.0);
    dX[kIl] = T(0.0);
  }
  const T tau_r = p.NKt * i_r - p.bv * w_r;
  const T tau_l = p.NKt * i_l - p.bv * w_l;
  dX[kX] = v * c;
  dX[kY] = v * s;
  dX[kPhi] = omega;
  dX[kV] = ((tau_r + tau_l) * p.inv_R + p.d_md * omega * omega) * p.inv_mass_eff;
  dX[kOmega] = (p.L * (tau_r - tau_l) * p.inv_R - p.d_md * omega * v) * p.inv_inertia_eff;
  dX[kZr] = zdot_r;
  dX[kZl] = zdot_l;
  return dX;
}

}  // namespace ddtune
