// Metrics of one run (MODEL.md section 9), accumulated sample by sample.
//
// Samples are the controller evaluated at every step start t_k, k = 0..n-1
// ("integrated" samples), plus once at the final state X_n. Integrals use the
// left rectangle rule over the integrated samples; maxima and peaks run over all
// samples; RMS metrics keep only t_k >= t0 and divide by T - t0.
//
// Templated on the scalar so that smooth metrics (RMS, effort, energy, peaks)
// carry derivatives; times (arrival, settling) and the saturation fraction are
// piecewise constant in the gains and kept as double.
#pragma once

#include <cmath>
#include <optional>

#include "core/model.h"
#include "core/scenario.h"

namespace ddtune {

template <typename T>
struct MetricsT {
  std::optional<T> rms_error, max_error, final_error;
  std::optional<double> arrival_time, settling_time;
  std::optional<T> overshoot, heading_overshoot, rms_heading_error;
  double saturation_fraction = 0;
  T saturation_excess{0}, control_effort{0}, energy{0};
  T peak_speed{0}, peak_yaw_rate{0}, peak_torque{0}, peak_voltage{0}, peak_current{0};
  /// The applied voltages' total variation per controller period, in
  /// rail-to-rail swings, mean of both motors:
  /// (sum_k |V_r(t_k) - V_r(t_{k-1})| + the same for V_l) / (2 V_max x 2 T / T_c),
  /// k = 1..n, T_c the controller period (dt for the continuous controller).
  /// A relay switching rails every period gives 1; noise of standard deviation
  /// s through the controller about 0.6 s / V_max, at any rate. [-]
  T voltage_variation{0};
  /// Limiter reversals per second and motor: the samples k = 0..n-1 at which a
  /// motor's command is saturated (|V_cmd| > V_max, as saturation_fraction) on
  /// the other side from its last saturated sample, counted for both motors,
  /// over 2 T. A relay between the rails at f reversals a second gives f; a
  /// bang-bang transient a handful per run. Piecewise constant in the gains. [1/s]
  double chatter = 0;
  bool diverged = false;
};
using Metrics = MetricsT<double>;

/// One sample handed to observers: the state at t_k and everything the
/// controller and motors compute there.
template <typename T>
struct Sample {
  long k;               ///< step index
  double t;             ///< k dt
  bool integrated;      ///< a step-start sample (k < n); false for the final state
  const State<T>& X;
  TargetSample target;
  const ControlSignals<T>& u;
  MotorOutputs<T> motor;
};

template <typename T>
class MetricsAccumulator {
 public:
  MetricsAccumulator(const Scenario& sc) : dt_(sc.sim.dt), t0_(sc.sim.metrics_from), radius_(sc.sim.arrival_radius),
        duration_(sc.sim.duration), vmax_(sc.motor.V_max), p0_{sc.sim.initial_state.x, sc.sim.initial_state.y},
        phi0_(sc.sim.initial_state.phi),
        period_(sc.controller.mode == ControllerMode::kSampled && sc.controller.period > 0 ? sc.controller.period
                                                                                             : sc.sim.dt) {
    if (const auto* st = std::get_if<StationaryTarget>(&sc.target)) {
      const double dx = st->position[0] - p0_[0], dy = st->position[1] - p0_[1];
      dist_ = std::hypot(dx, dy);
      if (dist_ > 0) {
        ux_ = dx / dist_;
        uy_ = dy / dist_;
        theta_f_ = det::atan2(dy, dx);
      }
    } else if (const auto* ln = std::get_if<LineTarget>(&sc.target)) {
      theta_f_ = ln->heading;
    }
  }

  void operator()(const Sample<T>& s) {
    const auto& e = s.u.err;
    const T& er = e.e_r;
    if (s.t >= t0_) {
      if (s.integrated) {
        sum_er2_ += er * er * dt_;
        sum_ephi2_ += e.e_phi * e.e_phi * dt_;
      }
      if (!has_max_ || value_of(er) > value_of(max_er_)) {
        max_er_ = er;
        has_max_ = true;
      }
    }
    final_er_ = er;
    if (value_of(er) < radius_) {
      if (!arrival_) arrival_ = s.t;
    } else {
      last_outside_ = s.k;
    }
    last_k_ = s.k;
    if (dist_ > 0) {
      const T prog = (s.X[kX] - p0_[0]) * ux_ + (s.X[kY] - p0_[1]) * uy_;
      if (!has_prog_ || value_of(prog) > value_of(max_prog_)) {
        max_prog_ = prog;
        has_prog_ = true;
      }
    }
    if (theta_f_) {
      const double sgn = *theta_f_ > phi0_ ? 1.0 : -1.0;
      const T dev = sgn * (s.X[kPhi] - *theta_f_);
      if (!has_dev_ || value_of(dev) > value_of(max_dev_)) {
        max_dev_ = dev;
        has_dev_ = true;
      }
    }
    const T ar = abs_of(s.u.V_cmd_r) - vmax_, al = abs_of(s.u.V_cmd_l) - vmax_;
    if (s.integrated) {
      ++integrated_;
      if (value_of(ar) > 0 || value_of(al) > 0) ++saturated_;
      if (value_of(ar) > 0) m_.saturation_excess += ar * dt_;
      if (value_of(al) > 0) m_.saturation_excess += al * dt_;
      m_.control_effort += (s.u.V_r * s.u.V_r + s.u.V_l * s.u.V_l) * dt_;
      m_.energy += (s.u.V_r * s.motor.i_r + s.u.V_l * s.motor.i_l) * dt_;
    }
    peak(m_.peak_speed, s.X[kV]);
    peak(m_.peak_yaw_rate, s.X[kOmega]);
    peak(m_.peak_torque, s.motor.tau_r);
    peak(m_.peak_torque, s.motor.tau_l);
    peak(m_.peak_voltage, s.u.V_r);
    peak(m_.peak_voltage, s.u.V_l);
    peak(m_.peak_current, s.motor.i_r);
    peak(m_.peak_current, s.motor.i_l);
    if (s.k > 0) variation_ += abs_of(s.u.V_r - last_V_r_) + abs_of(s.u.V_l - last_V_l_);
    last_V_r_ = s.u.V_r;
    last_V_l_ = s.u.V_l;
    if (s.integrated) {
      reversal(side_r_, value_of(s.u.V_cmd_r));
      reversal(side_l_, value_of(s.u.V_cmd_l));
    }
  }

  /// The metrics of the samples seen; `diverged` as the rollout reported.
  MetricsT<T> finish(bool diverged) const {
    using std::sqrt;
    MetricsT<T> m = m_;
    m.diverged = diverged;
    if (last_k_ < 0) return m;
    // T is the duration of a complete run, the time of the samples integrated otherwise.
    const double T_end = diverged ? static_cast<double>(integrated_) * dt_ : duration_;
    if (T_end > t0_) {
      m.rms_error = safe_sqrt(T(sum_er2_ / (T_end - t0_)));
      m.rms_heading_error = safe_sqrt(T(sum_ephi2_ / (T_end - t0_)));
    }
    if (has_max_) m.max_error = max_er_;
    m.final_error = final_er_;
    m.arrival_time = arrival_;
    if (value_of(final_er_) < radius_) m.settling_time = static_cast<double>(last_outside_ + 1) * dt_;
    if (has_prog_) {
      const T over = (max_prog_ - dist_) / dist_;
      m.overshoot = value_of(over) > 0 ? over : T(0.0);
    }
    if (has_dev_ && *theta_f_ != phi0_) {
      const T over = max_dev_ / std::abs(*theta_f_ - phi0_);
      m.heading_overshoot = value_of(over) > 0 ? over : T(0.0);
    }
    m.saturation_fraction = integrated_ > 0 ? static_cast<double>(saturated_) / static_cast<double>(integrated_) : 0.0;
    if (T_end > 0) {
      m.voltage_variation = variation_ * (period_ / (4.0 * vmax_ * T_end));
      m.chatter = static_cast<double>(reversals_) / (2.0 * T_end);
    }
    return m;
  }

 private:
  // A saturated command on the other side from the motor's last one is a reversal.
  void reversal(int& side, double V_cmd) {
    const int now = V_cmd > vmax_ ? 1 : V_cmd < -vmax_ ? -1 : 0;
    if (now != 0) {
      if (side == -now) ++reversals_;
      side = now;
    }
  }

  static void peak(T& best, const T& x) {
    const T a = abs_of(x);
    if (value_of(a) > value_of(best)) best = a;
  }

  double dt_, t0_, radius_, duration_, vmax_;
  Vec2 p0_;
  double phi0_;
  double period_;  // the controller period T_c
  double dist_ = 0, ux_ = 0, uy_ = 0;
  std::optional<double> theta_f_;

  MetricsT<T> m_;
  T sum_er2_{0}, sum_ephi2_{0}, max_er_{0}, final_er_{0}, max_prog_{0}, max_dev_{0};
  T variation_{0}, last_V_r_{0}, last_V_l_{0};
  bool has_max_ = false, has_prog_ = false, has_dev_ = false;
  std::optional<double> arrival_;
  long last_outside_ = -1, last_k_ = -1, integrated_ = 0, saturated_ = 0, reversals_ = 0;
  int side_r_ = 0, side_l_ = 0;  // the side of each motor's last saturated command
};

}  // namespace ddtune
