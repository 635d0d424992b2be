#include "core/limits.h"

#include <cmath>

#include "core/base/detmath.h"
#include "core/model.h"

namespace ddtune {

RobotLimits robot_limits(const RobotParams& robot, const MotorParams& motor) {
  const Plant p(robot, motor, ControllerOptions{});
  RobotLimits l;
  // Steady state of N K_t (V - Kbg w) / R_a = b_v w at V = V_max.
  const double w = p.Vmax / (p.Kbg + p.Ra * p.bv / p.NKt);
  l.v_max = p.R * w;
  l.v_no_load = max_speed(robot, motor);
  l.omega_max = l.v_max / p.L;
  l.a_max = 2.0 * p.NKt * p.Vmax / (p.Ra * p.R * p.mass_eff);
  l.tau_m = l.v_max / l.a_max;
  l.circle_rate = circle_rate_limit(robot, motor, 0.5 * l.v_max);
  l.V_max = p.Vmax;
  return l;
}

double circle_rate_limit(const RobotParams& robot, const MotorParams& motor, double v) {
  const Plant p(robot, motor, ControllerOptions{});
  auto feasible = [&](double W) {
    const double sum = -p.d_md * W * W * p.R;        // tau_r + tau_l
    const double diff = p.d_md * W * v * p.R / p.L;  // tau_r - tau_l
    const double tau[2] = {(sum + diff) / 2, (sum - diff) / 2};
    const double w[2] = {(v + p.L * W) / p.R, (v - p.L * W) / p.R};
    for (int i = 0; i < 2; ++i) {
      const double V = p.Ra * (tau[i] + p.bv * w[i]) / p.NKt + p.Kbg * w[i];
      if (!(std::abs(V) <= p.Vmax)) return false;
    }
    return true;
  };
  const double omega_max = max_yaw_rate(robot, motor);
  if (!feasible(0.0)) return 0.0;
  // Scan for the first infeasible rate, then bisect: the feasible set need not
  // be an interval in general, and the limit is the end of the first one.
  constexpr int kScan = 1000;
  double ok = 0.0;
  for (int i = 1; i <= kScan; ++i) {
    const double W = omega_max * i / kScan;
    if (!feasible(W)) {
      double bad = W;
      for (int k = 0; k < 60; ++k) {
        const double mid = 0.5 * (ok + bad);
        (feasible(mid) ? ok : bad) = mid;
      }
      return ok;
    }
    ok = W;
  }
  return omega_max;
}

double time_to_cover(const RobotLimits& lim, double distance) {
  // s(t) = v (t - tau (1 - exp(-t / tau))); s is increasing and convex, so
  // Newton from the full-speed time plus tau (an upper bound) converges monotonically.
  const double v = lim.v_max, tau = lim.tau_m;
  double t = distance / v + tau;
  for (int k = 0; k < 50; ++k) {
    const double s = v * (t - tau * (1.0 - det::exp(-t / tau)));
    const double ds = v * (1.0 - det::exp(-t / tau));
    const double step = (s - distance) / ds;
    t -= step;
    if (std::abs(step) < 1e-12 * t) break;
  }
  return t;
}

}  // namespace ddtune
