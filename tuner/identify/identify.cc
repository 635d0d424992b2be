#include "tuner/identify/identify.h"

#include <ceres/ceres.h>
#include <ceres/jet.h>
#include <glog/logging.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "core/base/detmath.h"
#include "core/base/rng.h"
#include "core/exponential.h"
#include "core/model.h"
#include "core/rollout.h"

namespace ddtune {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct ParameterInfo {
  const char* name;
  const char* unit;
  bool positive;
  const char* excite;  // what a log must do to see it
};

constexpr ParameterInfo kParameters[kFreeParameters] = {
    {"m_body", "kg", true, "accelerate and brake hard on straight lines"},
    {"m_wheel", "kg", true, "accelerate and brake hard on straight lines"},
    {"I_body", "kg m^2", true, "turn: drive circles of several radii, or turn in place both ways"},
    {"I_wheel", "kg m^2", true, "accelerate and brake hard on straight lines"},
    {"I_wheel_diam", "kg m^2", true,
     "no manoeuvre separates it from I_body (the model has only I_body + 2 I_wheel_diam): leave it out of --free"},
    {"cg_offset", "m", false, "turn while driving: circles at several speeds"},
    {"viscous_friction", "N m s/rad", true,
     "log the motor currents (i_r, i_l) and hold several constant speeds for a few seconds each"},
    {"wheel_radius", "m", true, "log the wheel speeds (w_r, w_l) beside the pose or the speed"},
    {"half_track", "m", true, "log the wheel speeds (w_r, w_l) beside the yaw rate, and turn"},
    {"K_t", "N m/A", true, "log the motor currents (i_r, i_l), and vary speed and load"},
    {"R_a", "ohm", true, "log the motor currents (i_r, i_l), and vary speed and load"},
    {"L_a", "H", true, "log the motor currents at a high rate through fast voltage steps"},
};

constexpr const char* kSignalNames[kLogSignals] = {"x", "y", "phi", "v", "omega", "i_r", "i_l", "w_r", "w_l"};
constexpr const char* kSignalUnits[kLogSignals] = {"m", "m", "rad", "m/s", "rad/s", "A", "A", "rad/s", "rad/s"};

/// The most shooting-state components (x, y, phi, v, omega, i_r, i_l).
constexpr int kMaxShoot = 7;
using Jet = ceres::Jet<double, kMaxFree + kMaxShoot>;
/// The Jet of the common case (7 free parameters, 5 shooting components).
constexpr int kSmallJet = 12;
using SmallJet = ceres::Jet<double, kSmallJet>;

/// The smallest noise level a signal gets: a noise-free log would otherwise
/// weigh its signals by their rounding.
double noise_floor(double peak) { return 1e-6 * peak + 1e-9; }

/// The plant of (r0, m0) with the free parameters `free` at `theta` (T).
template <typename T>
PlantT<T> plant_with(const RobotParams& r0, const MotorParams& m0, const std::vector<int>& free, const T* theta) {
  T m_body(r0.m_body), m_wheel(r0.m_wheel), I_body(r0.I_body), I_wheel(r0.I_wheel), I_wd(r0.I_wheel_diam),
      d(r0.cg_offset), bv(r0.viscous_friction), Rw(r0.wheel_radius), L(r0.half_track), Kt(m0.K_t), Kb(m0.K_b),
      Ra(m0.R_a), La(m0.L_a);
  for (std::size_t i = 0; i < free.size(); ++i) {
    const T& v = theta[i];
    switch (free[i]) {
      case kFreeMBody: m_body = v; break;
      case kFreeMWheel: m_wheel = v; break;
      case kFreeIBody: I_body = v; break;
      case kFreeIWheel: I_wheel = v; break;
      case kFreeIWheelDiam: I_wd = v; break;
      case kFreeCgOffset: d = v; break;
      case kFreeViscous: bv = v; break;
      case kFreeWheelRadius: Rw = v; break;
      case kFreeHalfTrack: L = v; break;
      case kFreeKt:
        Kt = v;
        Kb = v * (m0.K_b / m0.K_t);
        break;
      case kFreeRa: Ra = v; break;
      case kFreeLa: La = v; break;
      default: break;
    }
  }
  PlantT<T> p;
  const T N(r0.gear_ratio);
  p.R = Rw;
  p.L = L;
  p.N = N;
  p.d_md = m_body * d;
  const T mass = m_body + 2.0 * m_wheel;
  const T inertia = I_body + m_body * d * d + 2.0 * m_wheel * L * L + 2.0 * I_wd;
  p.mass_eff = mass + 2.0 * I_wheel / (Rw * Rw);
  p.inertia_eff = inertia + 2.0 * L * L * I_wheel / (Rw * Rw);
  p.Kt = Kt;
  p.Kbg = m0.back_emf_through_gear ? T(Kb * N) : Kb;
  p.Ra = Ra;
  p.La = La;
  p.inv_Ra = 1.0 / Ra;
  p.inv_La = m0.inductance ? T(1.0 / La) : T(0.0);
  p.Vmax = T(m0.V_max);
  p.bv = bv;
  p.inv_R = 1.0 / Rw;
  p.NKt = N * Kt;
  p.inv_mass_eff = 1.0 / p.mass_eff;
  p.inv_inertia_eff = 1.0 / p.inertia_eff;
  p.v_max = T(max_speed(r0, m0));
  p.inductance = m0.inductance;
  p.I_max = 0;
  return p;
}

/// The replay's integration step bound: 1 ms, and kReplayElectricalSteps
/// L_a / R_a with inductance (the electrical transient after each voltage
/// change is integrated exactly by ETDRK4, core/exponential.h: the bound keeps
/// the stages' nonlinear rest and the pose's classical RK4 accurate).
constexpr double kReplayElectricalSteps = 0.5;

}  // namespace

double replay_step(const MotorParams& m) {
  double h = 1e-3;
  if (m.inductance && m.L_a > 0 && m.R_a > 0) h = std::min(h, kReplayElectricalSteps * m.L_a / m.R_a);
  return h;
}

namespace {

/// ETDRK4's weights of a replay's fast states for one step h (the two 2 x 2
/// blocks of core/rollout.h's fast_blocks), in the parameters' scalar T.
template <typename T>
struct ReplayWeights {
  double h = -1;
  ExponentialWeightsN<2, T> w[2];
  void at(const T (&B)[2][2][2], double step) {
    if (step == h) return;
    h = step;
    for (int b = 0; b < 2; ++b)
      w[b] = exponential_weights(MatNT<2, T>{{{B[b][0][0], B[b][0][1]}, {B[b][1][0], B[b][1][1]}}}, step);
  }
};

/// M y for one weight matrix per block and fast states y (fast_coordinates).
template <typename T>
FastVec<T> block_mul(const ExponentialWeightsN<2, T> (&w)[2], MatNT<2, T> ExponentialWeightsN<2, T>::*M, const FastVec<T>& y) {
  FastVec<T> out;
  for (int b = 0; b < 2; ++b)
    for (int r = 0; r < 2; ++r) out[2 * b + r] = (w[b].*M)[r][0] * y[2 * b] + (w[b].*M)[r][1] * y[2 * b + 1];
  return out;
}
template <typename T>
FastVec<T> fast_add(const FastVec<T>& a, const FastVec<T>& b) {
  FastVec<T> c;
  for (int r = 0; r < kFastStates; ++r) c[r] = a[r] + b[r];
  return c;
}

template <typename T>
std::array<T, kLogSignals> signals_of(const PlantT<T>& p, const State<T>& X, double V_r, double V_l) {
  const MotorOutputs<T> mo = motor_outputs(p, X, T(V_r), T(V_l));
  return {X[kX],
          X[kY],
          X[kPhi],
          X[kV],
          X[kOmega],
          mo.i_r,
          mo.i_l,
          (X[kV] + p.L * X[kOmega]) * p.inv_R,
          (X[kV] - p.L * X[kOmega]) * p.inv_R};
}

/// The signals at rows from .. to - 1 of a replay from state X at row `from`
/// (see the file comment of identify.h); false if the state stops being finite.
template <typename T>
bool replay_rows(const PlantT<T>& p, const RobotLog& log, double h_max, std::size_t from, std::size_t to, State<T> X,
                 std::vector<std::array<T, kLogSignals>>& out) {
  out.clear();
  out.reserve(to - from);
  const T zero(0.0);
  // The inductive motor: the fast states (v, omega and the currents) by
  // ETDRK4, the others by classical RK4 at the same stages, as the rollout's
  // sampled controller does (core/rollout.h): the voltage is held over a row.
  const bool fast = p.inductance;
  T B[2][2][2];
  ReplayWeights<T> W;
  if (fast) fast_blocks(p, B);
  using EW = ExponentialWeightsN<2, T>;
  for (std::size_t k = from; k < to; ++k) {
    out.push_back(signals_of(p, X, log.V_r[k], log.V_l[k]));
    if (k + 1 == to) break;
    const double span = log.t[k + 1] - log.t[k];
    const int m = std::max(1, static_cast<int>(std::ceil(span / h_max - 1e-9)));
    const double h = span / m;
    const T Vr(log.V_r[k]), Vl(log.V_l[k]);
    T n_s(0.0), n_d(0.0);
    if (fast) {
      W.at(B, h);
      n_s = (Vr + Vl) * p.inv_La;
      n_d = (Vr - Vl) * p.inv_La;
    }
    auto f = [&](const State<T>& Y) {
      T s, c;
      det::sincos(Y[kPhi], s, c);
      return plant_derivative(p, Y, c, s, Vr, Vl, zero, zero);
    };
    for (int j = 0; j < m; ++j) {
      const State<T> k1 = f(X);
      State<T> Y;
      FastVec<T> y0, E2y0, N1, N2, N3, ya;
      if (fast) {
        y0 = fast_coordinates(X);
        E2y0 = block_mul(W.w, &EW::E2, y0);
        N1 = fast_remainder(p, X, n_s, n_d);
      }
      for (int i = 0; i < kStateSize; ++i) Y[i] = X[i] + (0.5 * h) * k1[i];
      if (fast) {
        ya = fast_add(E2y0, block_mul(W.w, &EW::H, N1));
        put_fast_coordinates(Y, ya);
      }
      const State<T> k2 = f(Y);
      if (fast) N2 = fast_remainder(p, Y, n_s, n_d);
      for (int i = 0; i < kStateSize; ++i) Y[i] = X[i] + (0.5 * h) * k2[i];
      if (fast) put_fast_coordinates(Y, fast_add(E2y0, block_mul(W.w, &EW::H, N2)));
      const State<T> k3 = f(Y);
      if (fast) N3 = fast_remainder(p, Y, n_s, n_d);
      for (int i = 0; i < kStateSize; ++i) Y[i] = X[i] + h * k3[i];
      if (fast) {
        FastVec<T> d;
        for (int r = 0; r < kFastStates; ++r) d[r] = 2.0 * N3[r] - N1[r];
        put_fast_coordinates(Y, fast_add(block_mul(W.w, &EW::E2, ya), block_mul(W.w, &EW::H, d)));
      }
      const State<T> k4 = f(Y);
      FastVec<T> N4;
      if (fast) N4 = fast_remainder(p, Y, n_s, n_d);
      State<T> Xn;
      for (int i = 0; i < kStateSize; ++i) Xn[i] = X[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
      if (fast) {
        FastVec<T> n23;
        for (int r = 0; r < kFastStates; ++r) n23[r] = N2[r] + N3[r];
        put_fast_coordinates(Xn, fast_add(fast_add(block_mul(W.w, &EW::E, y0), block_mul(W.w, &EW::W1, N1)),
                                          fast_add(block_mul(W.w, &EW::W2, n23), block_mul(W.w, &EW::W3, N4))));
      }
      X = Xn;
    }
    double z = 0;
    for (int i = 0; i < kStateSize; ++i) z += 0.0 * value_of(X[i]);
    if (z != 0.0) return false;
  }
  return true;
}

/// phi unwrapped: a step of more than pi between rows is taken as a wrap.
std::vector<double> unwrapped(const std::vector<double>& phi) {
  std::vector<double> out = phi;
  double shift = 0;
  for (std::size_t k = 1; k < phi.size(); ++k) {
    const double d = phi[k] - phi[k - 1];
    if (d > kPi) shift -= 2 * kPi;
    if (d < -kPi) shift += 2 * kPi;
    out[k] = phi[k] + shift;
  }
  return out;
}

/// A first noise level from a signal's second differences over the fitted
/// rows (white noise of variance s^2 gives differences of variance 6 s^2;
/// the signal's own curvature and jumps add to it, so this errs large: the
/// fit's second round takes the first round's residuals instead), with a floor.
double noise_level(const std::vector<double>& y, std::size_t rows) {
  double sum = 0, peak = 0;
  long n = 0;
  for (std::size_t k = 1; k + 1 < rows; ++k) {
    const double d2 = y[k + 1] - 2 * y[k] + y[k - 1];
    sum += d2 * d2;
    ++n;
  }
  for (std::size_t k = 0; k < rows; ++k) peak = std::max(peak, std::abs(y[k]));
  const double s = n > 0 ? std::sqrt(sum / (6.0 * static_cast<double>(n))) : 0.0;
  return std::max(s, noise_floor(peak));
}

/// Rows [from, to) replayed from one shooting state.
struct Segment {
  std::size_t from = 0, to = 0;
};

/// Everything a residual evaluation needs. Multiple shooting: the fitted
/// rows are cut into segments of about `segment_s` seconds, each replayed
/// from a state of its own (the shooting state's components `shoot`, fitted
/// beside the parameters; the others from the log), so an error does not
/// grow along the whole log.
struct Fit {
  RobotParams robot;
  MotorParams motor;
  const RobotLog* log = nullptr;
  std::vector<int> free;
  std::vector<double> p0, scale;     // theta = p0 + scale u
  std::vector<int> signals;          // the logged signals, in order
  std::array<std::vector<double>, kLogSignals> measured;  // phi unwrapped
  std::array<double, kLogSignals> sigma{};
  std::array<double, kLogSignals> sigma_rough{};  // the first noise levels (second differences), which err large
  std::size_t fit_rows = 0;          // rows 0 .. fit_rows - 1 are fitted
  std::vector<Segment> segments, holdout;
  std::vector<int> shoot;            // the state indices a segment's start fits
  double h_max = 1e-3;
  double huber = 3.0;
  /// The Huber loss on (round 2). Round 1 starts far from the optimum, where
  /// most errors are beyond the knee and the loss's square-root form makes
  /// Gauss-Newton steps short: plain least squares there.
  bool robust = false;
  /// The weak prior's weight: residuals kPrior u_j pull each free parameter
  /// toward the guess, by so little that a parameter the log determines does
  /// not move, while along a direction the log does not see the fit stays at
  /// the point nearest the guess (in units of each parameter's scale) instead
  /// of drifting (I_body and I_wheel_diam enter the model only as
  /// I_body + 2 I_wheel_diam).
  static constexpr double kPrior = 1e-3;
  std::size_t n() const { return free.size(); }
  std::size_t ns() const { return shoot.size(); }
};

/// The Huber loss as a correction of the residual (and its gradient's factor):
/// r' = sign(r) sqrt(rho(r^2)), so that r'^2 is the loss.
double huber_factor(double r, double delta, double& corrected) {
  const double a = std::abs(r);
  if (a <= delta) {
    corrected = r;
    return 1.0;
  }
  const double c = std::sqrt(2 * delta * a - delta * delta);
  corrected = r < 0 ? -c : c;
  return delta / c;
}

/// The state at a segment's start: the shooting values `x0` at `shoot`, the
/// log's or zero elsewhere (a component nothing logged depends on).
template <typename T>
State<T> start_state(const Fit& f, const T* x0) {
  State<T> X;
  X.fill(T(0.0));
  for (std::size_t i = 0; i < f.shoot.size(); ++i) X[static_cast<std::size_t>(f.shoot[i])] = x0[i];
  return X;
}

/// The residuals of one segment at parameters theta and shooting state x0.
template <typename T>
bool segment_residuals(const Fit& f, const Segment& seg, const T* theta, const T* x0, std::vector<T>& res, bool robust) {
  const PlantT<T> p = plant_with(f.robot, f.motor, f.free, theta);
  std::vector<std::array<T, kLogSignals>> sim;
  if (!replay_rows(p, *f.log, f.h_max, seg.from, seg.to, start_state(f, x0), sim)) return false;
  res.clear();
  res.reserve((seg.to - seg.from) * f.signals.size());
  for (std::size_t k = seg.from; k < seg.to; ++k)
    for (int s : f.signals) {
      const auto su = static_cast<std::size_t>(s);
      T r = (sim[k - seg.from][su] - f.measured[su][k]) * (1.0 / f.sigma[su]);
      if (robust) {
        double corrected;
        const double g = huber_factor(value_of(r), f.huber, corrected);
        if (g != 1.0) r = g * r + (corrected - g * value_of(r));  // value r', slope g r'
      }
      res.push_back(r);
    }
  return true;
}

/// One segment's residuals as a Ceres block of two parameter blocks: u (the
/// free parameters, scaled) and the segment's shooting state.
template <typename Jet>
class SegmentCost final : public ceres::CostFunction {
 public:
  SegmentCost(const Fit& f, const Segment& seg) : f_(f), seg_(seg) {
    set_num_residuals(static_cast<int>((seg.to - seg.from) * f.signals.size()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(f.n()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(f.ns()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const std::size_t n = f_.n(), ns = f_.ns();
    const double* u = parameters[0];
    const double* x0 = parameters[1];
    if (!jacobians || (!jacobians[0] && !jacobians[1])) {
      std::vector<double> theta(n), res;
      for (std::size_t j = 0; j < n; ++j) theta[j] = f_.p0[j] + f_.scale[j] * u[j];
      if (!segment_residuals(f_, seg_, theta.data(), x0, res, f_.robust)) return false;
      std::copy(res.begin(), res.end(), residuals);
      return true;
    }
    std::vector<Jet> theta(n), x(ns);
    for (std::size_t j = 0; j < n; ++j) {
      theta[j] = Jet(f_.p0[j] + f_.scale[j] * u[j]);
      theta[j].v[static_cast<Eigen::Index>(j)] = f_.scale[j];
    }
    for (std::size_t j = 0; j < ns; ++j) {
      x[j] = Jet(x0[j]);
      x[j].v[static_cast<Eigen::Index>(n + j)] = 1.0;
    }
    std::vector<Jet> res;
    if (!segment_residuals(f_, seg_, theta.data(), x.data(), res, f_.robust)) return false;
    for (std::size_t i = 0; i < res.size(); ++i) {
      residuals[i] = res[i].a;
      if (jacobians[0])
        for (std::size_t j = 0; j < n; ++j) jacobians[0][i * n + j] = res[i].v[static_cast<Eigen::Index>(j)];
      if (jacobians[1])
        for (std::size_t j = 0; j < ns; ++j) jacobians[1][i * ns + j] = res[i].v[static_cast<Eigen::Index>(n + j)];
    }
    return true;
  }

 private:
  const Fit& f_;
  Segment seg_;
};

/// The weak prior on u (Fit::kPrior).
class PriorCost final : public ceres::CostFunction {
 public:
  explicit PriorCost(std::size_t n) : n_(n) {
    set_num_residuals(static_cast<int>(n));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(n));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    for (std::size_t i = 0; i < n_; ++i) {
      residuals[i] = Fit::kPrior * parameters[0][i];
      if (jacobians && jacobians[0])
        for (std::size_t j = 0; j < n_; ++j) jacobians[0][i * n_ + j] = i == j ? Fit::kPrior : 0.0;
    }
    return true;
  }

 private:
  std::size_t n_;
};

const char* termination_name(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE: return "converged";
    case ceres::NO_CONVERGENCE: return "iteration limit";
    case ceres::FAILURE: return "failure";
    case ceres::USER_SUCCESS: return "converged";
    case ceres::USER_FAILURE: return "stopped";
  }
  return "unknown";
}

/// Rows [from, to) cut into segments of about `seconds` (at least `min_rows` rows each).
std::vector<Segment> cut(const RobotLog& log, std::size_t from, std::size_t to, double seconds, std::size_t min_rows) {
  std::vector<Segment> out;
  std::size_t a = from;
  while (a < to) {
    std::size_t b = a + 1;
    while (b < to && (log.t[b] - log.t[a] < seconds || b - a < min_rows)) ++b;
    if (to - b < min_rows) b = to;  // no short tail
    out.push_back({a, b});
    a = b;
  }
  return out;
}

Fit make_fit(const RobotParams& r, const MotorParams& m, const RobotLog& log, const IdentifyOptions& o) {
  Fit f;
  f.robot = r;
  f.motor = m;
  f.log = &log;
  f.free = o.free;
  f.h_max = replay_step(m);
  f.huber = o.huber;
  const std::size_t rows = log.rows();
  // The fitted rows: all but the held-out last fraction of the time span.
  f.fit_rows = rows;
  if (o.holdout > 0) {
    const double t_end = log.t.front() + (1.0 - o.holdout) * (log.t.back() - log.t.front());
    std::size_t k = 0;
    while (k < rows && log.t[k] <= t_end) ++k;
    f.fit_rows = std::max<std::size_t>(std::min(k, rows), 2);
  }
  for (int s = 0; s < kLogSignals; ++s) {
    if (!log.has(s)) continue;
    f.signals.push_back(s);
    const auto su = static_cast<std::size_t>(s);
    f.measured[su] = s == kLogPhi ? unwrapped(log.signal[su]) : log.signal[su];
    f.sigma[su] = noise_level(f.measured[su], f.fit_rows);
    f.sigma_rough[su] = f.sigma[su];
  }
  // The shooting state: the pose's logged components (phi also when x and y
  // are: the heading moves them), the speeds, and the currents of the inductive motor.
  if (log.has(kLogX)) f.shoot.push_back(kX);
  if (log.has(kLogY)) f.shoot.push_back(kY);
  if (log.has(kLogPhi) || (log.has(kLogX) && log.has(kLogY))) f.shoot.push_back(kPhi);
  f.shoot.push_back(kV);
  f.shoot.push_back(kOmega);
  if (m.inductance) {
    f.shoot.push_back(kIr);
    f.shoot.push_back(kIl);
  }
  const std::size_t min_rows = std::max<std::size_t>(4, f.shoot.size() + 1);
  const double seconds = o.segment_s > 0 ? o.segment_s : 1e300;
  f.segments = cut(log, 0, f.fit_rows, seconds, min_rows);
  if (f.fit_rows < rows) f.holdout = cut(log, f.fit_rows, rows, seconds, min_rows);
  const Plant p(r, m, ControllerOptions{});
  for (int q : f.free) {
    const double v = parameter_value(r, m, q);
    double s = std::abs(v);
    if (!(s > 0)) {
      if (q == kFreeViscous) s = 0.1 * p.NKt * p.Kbg * p.inv_Ra;
      else if (q == kFreeCgOffset) s = 0.1 * r.half_track;
      else s = 1e-3;
    }
    f.p0.push_back(v);
    f.scale.push_back(s);
  }
  return f;
}

/// A segment's shooting state as the log gives it at row k (the speeds from
/// the wheel speeds where v or omega are not logged; the currents from the
/// log, else the quasi-static value at the guess), for the start of a fit.
std::vector<double> logged_state(const Fit& f, std::size_t k) {
  const RobotLog& log = *f.log;
  auto at = [&](int s) { return f.measured[static_cast<std::size_t>(s)][k]; };
  State<double> X{};
  if (log.has(kLogX)) X[kX] = at(kLogX);
  if (log.has(kLogY)) X[kY] = at(kLogY);
  if (log.has(kLogPhi)) X[kPhi] = at(kLogPhi);
  else if (log.has(kLogX) && log.has(kLogY) && k + 1 < log.rows())
    X[kPhi] = det::atan2(f.measured[kLogY][k + 1] - at(kLogY), f.measured[kLogX][k + 1] - at(kLogX));
  const double R = f.robot.wheel_radius, L = f.robot.half_track;
  if (log.has(kLogV)) X[kV] = at(kLogV);
  else if (log.has(kLogWr) && log.has(kLogWl)) X[kV] = 0.5 * R * (at(kLogWr) + at(kLogWl));
  if (log.has(kLogOmega)) X[kOmega] = at(kLogOmega);
  else if (log.has(kLogWr) && log.has(kLogWl)) X[kOmega] = 0.5 * R * (at(kLogWr) - at(kLogWl)) / L;
  if (f.motor.inductance) {
    const Plant p(f.robot, f.motor, ControllerOptions{});
    const double w_r = (X[kV] + L * X[kOmega]) / R, w_l = (X[kV] - L * X[kOmega]) / R;
    X[kIr] = log.has(kLogIr) ? at(kLogIr) : (log.V_r[k] - p.Kbg * w_r) * p.inv_Ra;
    X[kIl] = log.has(kLogIl) ? at(kLogIl) : (log.V_l[k] - p.Kbg * w_l) * p.inv_Ra;
  }
  std::vector<double> x0;
  for (int i : f.shoot) x0.push_back(X[static_cast<std::size_t>(i)]);
  return x0;
}

/// The bounds of parameter j of the fit, in theta.
std::pair<double, double> bounds_of(const Fit& f, std::size_t j) {
  const int q = f.free[j];
  const double v = f.p0[j], s = f.scale[j];
  if (q == kFreeCgOffset) return {-2 * f.robot.half_track, 2 * f.robot.half_track};
  // Viscous friction may come out slightly negative (a true 0 plus noise):
  // a bound at 0 would be active there, and Ceres' projected steps crawl
  // along it. The robot file gets max(0, value) (identified_robot_json).
  if (q == kFreeViscous) return {-(std::abs(v) + 100 * s), std::abs(v) + 100 * s};
  return {1e-3 * s, v + 100 * s};
}

/// One solve: u and the segments' shooting states, in place.
StartResult solve(const Fit& f, std::vector<double>& u, std::vector<std::vector<double>>& x0, int max_iterations) {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  // The smaller Jet when it has room for the parameters and the shooting state (a third of the cost).
  const bool small = f.n() + f.ns() <= static_cast<std::size_t>(kSmallJet);
  for (std::size_t s = 0; s < f.segments.size(); ++s) {
    ceres::CostFunction* c = small ? static_cast<ceres::CostFunction*>(new SegmentCost<SmallJet>(f, f.segments[s]))
                                   : static_cast<ceres::CostFunction*>(new SegmentCost<Jet>(f, f.segments[s]));
    problem.AddResidualBlock(c, nullptr, u.data(), x0[s].data());
  }
  problem.AddResidualBlock(new PriorCost(f.n()), nullptr, u.data());
  for (std::size_t j = 0; j < f.n(); ++j) {
    const auto [lo, hi] = bounds_of(f, j);
    problem.SetParameterLowerBound(u.data(), static_cast<int>(j), (lo - f.p0[j]) / f.scale[j]);
    problem.SetParameterUpperBound(u.data(), static_cast<int>(j), (hi - f.p0[j]) / f.scale[j]);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = max_iterations;
  so.num_threads = 1;  // the starts run in parallel; one thread a solve keeps the bits independent of their number
  so.minimizer_progress_to_stdout = std::getenv("DDTUNE_CERES_LOG") != nullptr;
  so.logging_type = so.minimizer_progress_to_stdout ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  // Near Gauss-Newton from the first step (the default 1e4 leaves a damping
  // that shrinks slowly, and the fit converges linearly); a rejected step
  // shrinks it as usual.
  so.initial_trust_region_radius = 1e10;
  so.function_tolerance = 1e-8;
  so.parameter_tolerance = 1e-10;
  so.gradient_tolerance = 1e-12;
  ceres::Solver::Summary sum;
  ceres::Solve(so, &problem, &sum);
  StartResult r;
  r.cost = sum.IsSolutionUsable() ? 2 * sum.final_cost : kNaN;
  r.iterations = static_cast<int>(sum.iterations.size());
  r.converged = sum.termination_type == ceres::CONVERGENCE && sum.IsSolutionUsable();
  r.termination = termination_name(sum.termination_type);
  return r;
}

/// The held-out segments' shooting states at fixed parameters u (each
/// segment's state fitted to its own rows, as a prediction would start from
/// an estimate of the state, not from one noisy reading).
std::vector<std::vector<double>> fit_holdout_states(const Fit& f, std::vector<double> u) {
  std::vector<std::vector<double>> out;
  for (const Segment& seg : f.holdout) {
    std::vector<double> x0 = logged_state(f, seg.from);
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    const bool small = f.n() + f.ns() <= static_cast<std::size_t>(kSmallJet);
    ceres::CostFunction* c = small ? static_cast<ceres::CostFunction*>(new SegmentCost<SmallJet>(f, seg))
                                   : static_cast<ceres::CostFunction*>(new SegmentCost<Jet>(f, seg));
    problem.AddResidualBlock(c, nullptr, u.data(), x0.data());
    problem.SetParameterBlockConstant(u.data());
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = 20;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary sum;
    ceres::Solve(so, &problem, &sum);
    out.push_back(x0);
  }
  return out;
}

std::string join_names(const std::vector<int>& ps) {
  std::string s;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (i > 0) s += i + 1 == ps.size() ? " and " : ", ";
    s += kParameters[ps[i]].name;
  }
  return s;
}

std::string advice_for(const std::vector<int>& ps) {
  std::vector<std::string> seen;
  for (int p : ps) {
    const std::string a = kParameters[p].excite;
    if (std::find(seen.begin(), seen.end(), a) == seen.end()) seen.push_back(a);
  }
  std::string s;
  for (std::size_t i = 0; i < seen.size(); ++i) s += (i ? "; " : "") + seen[i];
  return s;
}

/// The model's signals at every row: the fitted segments from their shooting
/// states `x0`, the held-out ones from `x_hold` (the log's state at their
/// start when empty).
std::vector<std::array<double, kLogSignals>> simulate_all(const Fit& f, const RobotParams& r, const MotorParams& m,
                                                          const std::vector<std::vector<double>>& x0,
                                                          const std::vector<std::vector<double>>& x_hold = {}) {
  const PlantT<double> p = plant_with<double>(r, m, {}, nullptr);
  std::vector<std::array<double, kLogSignals>> out, part;
  std::array<double, kLogSignals> bad;
  bad.fill(kNaN);
  auto run = [&](const Segment& seg, const std::vector<double>& x) {
    if (!replay_rows(p, *f.log, f.h_max, seg.from, seg.to, start_state(f, x.data()), part)) part.assign(seg.to - seg.from, bad);
    out.insert(out.end(), part.begin(), part.end());
  };
  for (std::size_t s = 0; s < f.segments.size(); ++s) run(f.segments[s], x0[s]);
  for (std::size_t h = 0; h < f.holdout.size(); ++h)
    run(f.holdout[h], h < x_hold.size() ? x_hold[h] : logged_state(f, f.holdout[h].from));
  return out;
}

/// The parameters' uncertainty at (theta, the segments' states x0), with the
/// shooting states profiled out: per segment, the parameters' Jacobian
/// columns (in the scaled u) projected off the span of the shooting states'
/// columns (a pivoted QR), stacked, then an SVD (stable where J^T J would
/// square the condition number). `known_noise`: the residuals are in units
/// of the true noise (a design's prediction), so s = 1; otherwise s^2 is the
/// residual variance per degree of freedom.
struct Uncertainty {
  Eigen::MatrixXd cov;                  // of u, times s^2
  std::vector<bool> unseen;             // a parameter along a direction the log does not excite
  std::vector<Eigen::VectorXd> null_dirs;  // those directions, in u
  std::vector<Unidentifiable> unseen_groups;
  double residual_scale = kNaN;
};

Uncertainty uncertainty_at(const Fit& f, const std::vector<double>& theta, const std::vector<std::vector<double>>& x0,
                           bool known_noise) {
  const std::size_t n = f.n(), ns = f.ns(), S = f.segments.size();
  Uncertainty out;
  std::vector<Eigen::MatrixXd> blocks;
  double rss = 0;
  long m_total = 0;
  for (std::size_t s = 0; s < S; ++s) {
    std::vector<Jet> th(n), x(ns);
    for (std::size_t j = 0; j < n; ++j) {
      th[j] = Jet(theta[j]);
      th[j].v[static_cast<Eigen::Index>(j)] = f.scale[j];
    }
    for (std::size_t j = 0; j < ns; ++j) {
      x[j] = Jet(x0[s][j]);
      x[j].v[static_cast<Eigen::Index>(n + j)] = 1.0;
    }
    std::vector<Jet> res;
    if (!segment_residuals(f, f.segments[s], th.data(), x.data(), res, false)) continue;
    const auto m = static_cast<Eigen::Index>(res.size());
    Eigen::MatrixXd Ja(m, static_cast<Eigen::Index>(n)), Jb(m, static_cast<Eigen::Index>(ns));
    for (Eigen::Index i = 0; i < m; ++i) {
      const Jet& e = res[static_cast<std::size_t>(i)];
      rss += e.a * e.a;
      for (std::size_t j = 0; j < n; ++j) Ja(i, static_cast<Eigen::Index>(j)) = e.v[static_cast<Eigen::Index>(j)];
      for (std::size_t j = 0; j < ns; ++j) Jb(i, static_cast<Eigen::Index>(j)) = e.v[static_cast<Eigen::Index>(n + j)];
    }
    m_total += m;
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Jb);
    qr.setThreshold(1e-10);
    const Eigen::Index rank = qr.rank();
    Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(m, rank);
    blocks.push_back(Ja - Q * (Q.transpose() * Ja));
    m_total -= rank;  // the shooting states' degrees of freedom
  }
  Eigen::Index rows_a = 0;
  for (const auto& b : blocks) rows_a += b.rows();
  Eigen::MatrixXd A(rows_a, static_cast<Eigen::Index>(n));
  Eigen::Index at = 0;
  for (const auto& b : blocks) {
    A.middleRows(at, b.rows()) = b;
    at += b.rows();
  }
  const long dof = m_total - static_cast<long>(n);
  out.residual_scale = known_noise ? 1.0 : dof > 0 ? std::sqrt(rss / static_cast<double>(dof)) : kNaN;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  const Eigen::MatrixXd V = svd.matrixV();
  const double smax = sv.size() > 0 ? sv(0) : 0.0;
  out.cov = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  out.unseen.assign(n, false);
  for (Eigen::Index i = 0; i < sv.size(); ++i) {
    if (!(sv(i) > 1e-7 * smax) || !(smax > 0)) {
      // A direction the log does not excite: the parameters along it.
      out.null_dirs.push_back(V.col(i));
      std::vector<int> along, partners;
      for (std::size_t j = 0; j < n; ++j) {
        const double c = std::abs(V(static_cast<Eigen::Index>(j), i));
        if (c > 0.1) out.unseen[j] = true;
        if (c > 0.3) along.push_back(f.free[j]);
        else if (c > 1e-3) partners.push_back(f.free[j]);
      }
      if (!along.empty()) {
        std::string why = join_names(along) + (along.size() == 1 ? " does" : " do") + " not change the logged signals";
        if (!partners.empty()) why += " except together with " + join_names(partners);
        why += " (kept nearest the guess; no standard error): " + advice_for(along);
        out.unseen_groups.push_back({along, why});
      }
      continue;
    }
    out.cov += V.col(i) * V.col(i).transpose() / (sv(i) * sv(i));
  }
  const double s2 = std::isfinite(out.residual_scale) ? out.residual_scale * out.residual_scale : 1.0;
  out.cov *= s2;
  return out;
}

/// The estimates at theta with their standard errors, the correlations, and
/// what the log cannot pin down, from an Uncertainty.
void describe_uncertainty(const Fit& f, const Uncertainty& unc, const std::vector<double>& theta,
                          std::vector<Estimate>& estimates, std::vector<std::vector<double>>& correlation,
                          std::vector<Unidentifiable>& unidentifiable) {
  const std::size_t n = f.n();
  const Eigen::MatrixXd& cov = unc.cov;
  const std::vector<bool>& unseen = unc.unseen;
  unidentifiable = unc.unseen_groups;
  // A parameter with a component along a direction the log does not see is
  // determined only given the parameters held there: moving the held one by
  // its scale shifts it by scale_j v_j / v_k, and where that exceeds its own
  // standard error its standard error would claim what the log does not say.
  std::vector<bool> conditional(n, false);
  for (const Eigen::VectorXd& d : unc.null_dirs) {
    Eigen::Index k = 0;
    for (Eigen::Index i = 1; i < d.size(); ++i)
      if (std::abs(d(i)) > std::abs(d(k))) k = i;
    for (std::size_t j = 0; j < n; ++j) {
      if (unseen[j] || conditional[j] || static_cast<Eigen::Index>(j) == k) continue;
      const double shift = f.scale[j] * std::abs(d(static_cast<Eigen::Index>(j)) / d(k));
      const double var = cov(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(j));
      if (shift > f.scale[j] * std::sqrt(std::max(var, 0.0))) {
        conditional[j] = true;
        unidentifiable.push_back(
            {{f.free[j]}, std::string(kParameters[f.free[j]].name) + " is determined only given " +
                              kParameters[f.free[static_cast<std::size_t>(k)]].name +
                              " at its guess (they change the logged signals together; no standard error): " +
                              kParameters[f.free[static_cast<std::size_t>(k)]].excite});
      }
    }
  }
  estimates.clear();
  for (std::size_t j = 0; j < n; ++j) {
    Estimate e;
    e.parameter = f.free[j];
    e.guess = f.p0[j];
    e.value = theta[j];
    const auto [lo, hi] = bounds_of(f, j);
    e.lower = lo;
    e.upper = hi;
    e.at_bound = theta[j] <= lo + 1e-9 * (hi - lo) || theta[j] >= hi - 1e-9 * (hi - lo);
    const double var = cov(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(j));
    e.standard_error = unseen[j] || conditional[j] || !(var >= 0) ? kNaN : f.scale[j] * std::sqrt(var);
    estimates.push_back(e);
  }
  correlation.assign(n, std::vector<double>(n, kNaN));
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      if (unseen[a] || unseen[b] || conditional[a] || conditional[b]) continue;
      const double d = std::sqrt(cov(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(a)) *
                                 cov(static_cast<Eigen::Index>(b), static_cast<Eigen::Index>(b)));
      correlation[a][b] = d > 0 ? cov(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) / d : kNaN;
    }
  // Poorly determined parameters, and pairs that move together.
  auto relative = [&](std::size_t j) {
    // Relative to the value, or to a tenth of the parameter's scale near 0
    // (a viscous friction of 0 is known to within its scale).
    return estimates[j].standard_error / std::max(std::abs(estimates[j].value), 0.1 * f.scale[j]);
  };
  for (std::size_t j = 0; j < n; ++j) {
    if (unseen[j] || conditional[j] || !std::isfinite(estimates[j].standard_error)) continue;
    const double rel = relative(j);
    if (rel > 0.5) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.3g %%", 100 * rel);
      unidentifiable.push_back({{f.free[j]}, std::string(kParameters[f.free[j]].name) +
                                                 " is poorly determined (relative standard error " + buf +
                                                 "): " + kParameters[f.free[j]].excite});
    }
  }
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b) {
      const double c = correlation[a][b];
      // Strongly correlated and not both pinned down to a few percent.
      if (std::isfinite(c) && std::abs(c) > 0.95 && std::max(relative(a), relative(b)) > 0.05) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.3f", c);
        const std::vector<int> pair = {f.free[a], f.free[b]};
        unidentifiable.push_back({pair, join_names(pair) + " move together (correlation " + buf + "): " +
                                            advice_for(pair)});
      }
    }
}

}  // namespace

const char* log_signal_name(int s) { return s >= 0 && s < kLogSignals ? kSignalNames[s] : "?"; }
const char* log_signal_unit(int s) { return s >= 0 && s < kLogSignals ? kSignalUnits[s] : "?"; }
const char* free_parameter_name(int p) { return p >= 0 && p < kFreeParameters ? kParameters[p].name : "?"; }
const char* free_parameter_unit(int p) { return p >= 0 && p < kFreeParameters ? kParameters[p].unit : "?"; }

int free_parameter_of(const std::string& name) {
  for (int p = 0; p < kFreeParameters; ++p)
    if (name == kParameters[p].name) return p;
  return -1;
}

std::vector<int> default_free_parameters() {
  return {kFreeIBody, kFreeIWheel, kFreeViscous, kFreeCgOffset, kFreeKt, kFreeRa};
}

double parameter_value(const RobotParams& r, const MotorParams& m, int p) {
  switch (p) {
    case kFreeMBody: return r.m_body;
    case kFreeMWheel: return r.m_wheel;
    case kFreeIBody: return r.I_body;
    case kFreeIWheel: return r.I_wheel;
    case kFreeIWheelDiam: return r.I_wheel_diam;
    case kFreeCgOffset: return r.cg_offset;
    case kFreeViscous: return r.viscous_friction;
    case kFreeWheelRadius: return r.wheel_radius;
    case kFreeHalfTrack: return r.half_track;
    case kFreeKt: return m.K_t;
    case kFreeRa: return m.R_a;
    case kFreeLa: return m.L_a;
    default: return kNaN;
  }
}

void set_parameter(RobotParams& r, MotorParams& m, int p, double v) {
  switch (p) {
    case kFreeMBody: r.m_body = v; break;
    case kFreeMWheel: r.m_wheel = v; break;
    case kFreeIBody: r.I_body = v; break;
    case kFreeIWheel: r.I_wheel = v; break;
    case kFreeIWheelDiam: r.I_wheel_diam = v; break;
    case kFreeCgOffset: r.cg_offset = v; break;
    case kFreeViscous: r.viscous_friction = v; break;
    case kFreeWheelRadius: r.wheel_radius = v; break;
    case kFreeHalfTrack: r.half_track = v; break;
    case kFreeKt:
      m.K_b *= v / m.K_t;
      m.K_t = v;
      break;
    case kFreeRa: m.R_a = v; break;
    case kFreeLa: m.L_a = v; break;
    default: break;
  }
}

std::vector<std::array<double, kLogSignals>> replay_log(const RobotParams& robot, const MotorParams& motor,
                                                        const RobotLog& log, double step) {
  IdentifyOptions o;
  o.free.clear();
  o.holdout = 0;
  o.segment_s = 0;
  Fit f = make_fit(robot, motor, log, o);
  if (step > 0) f.h_max = step;
  return simulate_all(f, robot, motor, {logged_state(f, 0)});
}

std::vector<double> identify_residuals(const RobotParams& guess_robot, const MotorParams& guess_motor,
                                       const RobotLog& log, const IdentifyOptions& o, const std::vector<double>& theta,
                                       std::vector<double>* jacobian) {
  const Fit f = make_fit(guess_robot, guess_motor, log, o);
  const std::size_t n = f.n();
  std::vector<double> out;
  if (jacobian) jacobian->clear();
  for (const Segment& seg : f.segments) {
    const std::vector<double> x0 = logged_state(f, seg.from);
    if (!jacobian) {
      std::vector<double> res;
      segment_residuals(f, seg, theta.data(), x0.data(), res, false);
      out.insert(out.end(), res.begin(), res.end());
      continue;
    }
    std::vector<Jet> th(n), x(x0.begin(), x0.end());
    for (std::size_t j = 0; j < n; ++j) {
      th[j] = Jet(theta[j]);
      th[j].v[static_cast<Eigen::Index>(j)] = 1.0;
    }
    std::vector<Jet> r;
    segment_residuals(f, seg, th.data(), x.data(), r, false);
    for (const Jet& e : r) {
      out.push_back(e.a);
      for (std::size_t j = 0; j < n; ++j) jacobian->push_back(e.v[static_cast<Eigen::Index>(j)]);
    }
  }
  return out;
}

IdentifyResult identify(const RobotParams& guess_robot, const MotorParams& guess_motor, const RobotLog& log,
                        const IdentifyOptions& o) {
  // A rank-deficient step logs a WARNING from Ceres' linear solver (the
  // Levenberg-Marquardt step is then retried): what the log cannot see is
  // reported in not_identifiable instead.
  FLAGS_minloglevel = google::GLOG_FATAL;
  IdentifyResult out;
  out.robot = guess_robot;
  out.motor = guess_motor;
  Fit f = make_fit(guess_robot, guess_motor, log, o);
  const std::size_t n = f.n(), S = f.segments.size();
  out.fit_rows = f.fit_rows;
  out.holdout_rows = log.rows() - f.fit_rows;
  out.holdout_from = out.holdout_rows > 0 ? log.t[f.fit_rows] : kNaN;
  out.segments = S;

  std::vector<std::vector<double>> x0_log(S);
  for (std::size_t s = 0; s < S; ++s) x0_log[s] = logged_state(f, f.segments[s].from);
  auto data_cost = [&](const std::vector<double>& theta, const std::vector<std::vector<double>>& x0) {
    double c = 0;
    for (std::size_t s = 0; s < S; ++s) {
      std::vector<double> res;
      if (!segment_residuals(f, f.segments[s], theta.data(), x0[s].data(), res, true)) return kNaN;
      for (double x : res) c += x * x;
    }
    return c;
  };

  // Round 1 only ranks the starts and measures the noise.
  constexpr int kRound1Iterations = 25;
  // The starts: the guess, then each free parameter moved by a factor 2^U(-1, 1)
  // (a signed one by U(-1, 1) of its scale), within its bounds.
  const int starts = std::max(1, o.starts);
  std::vector<std::vector<double>> u_end(static_cast<std::size_t>(starts), std::vector<double>(n, 0.0));
  for (int s = 1; s < starts; ++s) {
    Rng rng(o.seed * 1000003ULL + static_cast<std::uint64_t>(s));
    for (std::size_t j = 0; j < n; ++j) {
      const double z = rng.uniform(-1.0, 1.0);
      const int q = f.free[j];
      double th = kParameters[q].positive && f.p0[j] > 0 ? f.p0[j] * det::exp(z * 0.6931471805599453)
                                                          : f.p0[j] + z * f.scale[j];
      const auto [lo, hi] = bounds_of(f, j);
      th = std::clamp(th, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo));
      u_end[static_cast<std::size_t>(s)][j] = (th - f.p0[j]) / f.scale[j];
    }
  }
  std::vector<std::vector<std::vector<double>>> x_end(static_cast<std::size_t>(starts), x0_log);
  out.starts.resize(static_cast<std::size_t>(starts));
  // Round 1, every start (in parallel; each solve on one thread, so the
  // result does not depend on the number of threads).
#pragma omp parallel for schedule(dynamic, 1)
  for (int s = 0; s < starts; ++s)
    out.starts[static_cast<std::size_t>(s)] =
        solve(f, u_end[static_cast<std::size_t>(s)], x_end[static_cast<std::size_t>(s)], std::min(o.max_iterations, kRound1Iterations));
  int best = -1;
  for (int s = 0; s < starts; ++s) {
    const double c = out.starts[static_cast<std::size_t>(s)].cost;
    if (std::isfinite(c) && (best < 0 || c < out.starts[static_cast<std::size_t>(best)].cost)) best = s;
  }
  if (best < 0) {
    out.converged = false;
    out.message = "no start gave a usable fit (the replay diverged at every start)";
    for (int s = 0; s < kLogSignals; ++s) out.noise[static_cast<std::size_t>(s)] = log.has(s) ? f.sigma[static_cast<std::size_t>(s)] : kNaN;
    return out;
  }
  out.best_start = best;
  std::vector<double> u = u_end[static_cast<std::size_t>(best)];
  std::vector<std::vector<double>> x0 = x_end[static_cast<std::size_t>(best)];
  auto theta_of = [&](const std::vector<double>& uu) {
    std::vector<double> th(n);
    for (std::size_t j = 0; j < n; ++j) th[j] = f.p0[j] + f.scale[j] * uu[j];
    return th;
  };
  // Round 2: each signal's noise level from round 1's errors (the second
  // differences err large), then the fit again from round 1's point.
  {
    const std::vector<double> th = theta_of(u);
    const PlantT<double> p = plant_with(f.robot, f.motor, f.free, th.data());
    std::array<double, kLogSignals> sum{};
    std::size_t count = 0;
    for (std::size_t s = 0; s < S; ++s) {
      std::vector<std::array<double, kLogSignals>> sim;
      if (!replay_rows(p, log, f.h_max, f.segments[s].from, f.segments[s].to, start_state(f, x0[s].data()), sim)) continue;
      for (std::size_t k = f.segments[s].from; k < f.segments[s].to; ++k, ++count)
        for (int c : f.signals) {
          const auto cu = static_cast<std::size_t>(c);
          const double d = sim[k - f.segments[s].from][cu] - f.measured[cu][k];
          sum[cu] += d * d;
        }
    }
    for (int c : f.signals) {
      const auto cu = static_cast<std::size_t>(c);
      double peak = 0;
      for (std::size_t k = 0; k < f.fit_rows; ++k) peak = std::max(peak, std::abs(f.measured[cu][k]));
      if (count > 0) f.sigma[cu] = std::max(std::sqrt(sum[cu] / static_cast<double>(count)), noise_floor(peak));
    }
  }
  f.robust = true;
  out.refit = solve(f, u, x0, o.max_iterations);
  for (int s = 0; s < kLogSignals; ++s) out.noise[static_cast<std::size_t>(s)] = log.has(s) ? f.sigma[static_cast<std::size_t>(s)] : kNaN;
  out.cost = out.refit.cost;
  out.converged = out.refit.converged;
  if (!out.converged) out.message = "the fit stopped by " + out.refit.termination + " after " + std::to_string(out.refit.iterations) + " iterations";
  out.cost_guess = data_cost(f.p0, x0_log);
  std::vector<double> theta = theta_of(u);
  for (std::size_t j = 0; j < n; ++j) set_parameter(out.robot, out.motor, f.free[j], theta[j]);

  const Uncertainty unc = uncertainty_at(f, theta, x0, false);
  out.residual_scale = unc.residual_scale;
  // Along a direction the log does not see, the fit only drifted: back to
  // the point of that line nearest the guess (u = 0), which the signals do
  // not tell apart from it.
  for (const Eigen::VectorXd& d : unc.null_dirs) {
    double dot = 0;
    for (std::size_t j = 0; j < n; ++j) dot += d(static_cast<Eigen::Index>(j)) * u[j];
    for (std::size_t j = 0; j < n; ++j) u[j] -= dot * d(static_cast<Eigen::Index>(j));
  }
  for (std::size_t j = 0; j < n; ++j) {
    const auto [lo, hi] = bounds_of(f, j);
    theta[j] = std::clamp(f.p0[j] + f.scale[j] * u[j], lo, hi);
    set_parameter(out.robot, out.motor, f.free[j], theta[j]);
  }
  describe_uncertainty(f, unc, theta, out.estimates, out.correlation, out.unidentifiable);

  // The fitted model and the guess at every row, and their errors.
  out.simulated = simulate_all(f, out.robot, out.motor, x0, fit_holdout_states(f, u));
  const auto guess_sim = simulate_all(f, guess_robot, guess_motor, x0_log);
  for (int s = 0; s < kLogSignals; ++s) {
    const auto su = static_cast<std::size_t>(s);
    out.rms_fit[su] = out.rms_holdout[su] = out.rms_guess[su] = kNaN;
    if (!log.has(s)) continue;
    auto rms = [&](const std::vector<std::array<double, kLogSignals>>& sim, std::size_t from, std::size_t to) {
      double sum = 0;
      for (std::size_t k = from; k < to; ++k) {
        const double d = sim[k][su] - f.measured[su][k];
        sum += d * d;
      }
      return to > from ? std::sqrt(sum / static_cast<double>(to - from)) : kNaN;
    };
    out.rms_fit[su] = rms(out.simulated, 0, f.fit_rows);
    out.rms_guess[su] = rms(guess_sim, 0, f.fit_rows);
    if (out.holdout_rows > 0) out.rms_holdout[su] = rms(out.simulated, f.fit_rows, log.rows());
    // The second differences err large, so errors well above them are the model's, not the noise's.
    const double rough = f.sigma_rough[su];
    if (out.rms_fit[su] > 2.0 * rough && rough > noise_floor(0.0)) {
      char buf[640];
      std::snprintf(buf, sizeof buf,
                    "%s: the model's errors (RMS %.3g %s) are %.3g times the most noise the signal's own roughness "
                    "allows (%.3g): the model does not fit the log (voltage changes between logged rows, a log "
                    "slower than the controller, or dynamics the model lacks), so the estimates may be biased and "
                    "the standard errors are too small",
                    log_signal_name(s), out.rms_fit[su], log_signal_unit(s), out.rms_fit[su] / rough, rough);
      out.warnings.push_back(buf);
    }
  }
  // Rows far from evenly spaced: the voltages are taken as held from row to row.
  std::vector<double> gaps;
  for (std::size_t k = 1; k < log.rows(); ++k) gaps.push_back(log.t[k] - log.t[k - 1]);
  if (!gaps.empty()) {
    std::vector<double> sorted = gaps;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double longest = *std::max_element(gaps.begin(), gaps.end());
    std::size_t long_gaps = 0;
    for (double g : gaps) long_gaps += g > 1.5 * median;
    if (long_gaps > 0) {
      char buf[640];
      std::snprintf(buf, sizeof buf,
                    "%zu of %zu intervals between rows are longer than 1.5 times the usual %.3g s (the longest %.3g s): "
                    "the voltages are held from row to row, so a voltage change inside such a gap is lost",
                    long_gaps, gaps.size(), median, longest);
      out.warnings.push_back(buf);
    }
  }
  return out;
}

DesignResult design_excitation(const RobotParams& robot, const MotorParams& motor, const DesignOptions& o) {
  FLAGS_minloglevel = google::GLOG_FATAL;
  const auto rows = static_cast<std::size_t>(std::llround(o.seconds * o.rate_hz)) + 1;
  const double period = 1.0 / o.rate_hz;
  const int C = std::max(1, o.candidates);
  std::vector<RobotLog> logs(static_cast<std::size_t>(C));
  std::vector<std::vector<Estimate>> est(static_cast<std::size_t>(C));
  std::vector<std::vector<std::vector<double>>> corr(static_cast<std::size_t>(C));
  std::vector<std::vector<Unidentifiable>> unid(static_cast<std::size_t>(C));
  IdentifyOptions io;
  io.free = o.free;
  io.segment_s = o.segment_s;
  // The candidates: seeded sequences of held voltage pairs, each block a
  // straight run, a turn in place or an arc, 0.3 to 1.2 s long.
#pragma omp parallel for schedule(dynamic, 1)
  for (int c = 0; c < C; ++c) {
    RobotLog& log = logs[static_cast<std::size_t>(c)];
    Rng rng(o.seed * 7919ULL + static_cast<std::uint64_t>(c));
    double until = 0, vr = 0, vl = 0;
    for (std::size_t k = 0; k < rows; ++k) {
      const double t = static_cast<double>(k) * period;
      if (t >= until - 1e-12) {
        until = t + rng.uniform(0.3, 1.2);
        const double kind = rng.uniform();
        double mean = rng.uniform(-o.speed_fraction, o.speed_fraction);
        double turn = rng.uniform(-o.turn_fraction, o.turn_fraction);
        if (kind < 1.0 / 3) turn = 0;        // straight
        else if (kind < 2.0 / 3) mean = 0;   // turn in place
        vr = (mean + turn) * motor.V_max;
        vl = (mean - turn) * motor.V_max;
      }
      log.t.push_back(t);
      log.V_r.push_back(vr);
      log.V_l.push_back(vl);
    }
    for (int s : o.signals) log.signal[static_cast<std::size_t>(s)].assign(rows, 0.0);
    const auto sim = replay_log(robot, motor, log);
    for (int s : o.signals)
      for (std::size_t k = 0; k < rows; ++k) log.signal[static_cast<std::size_t>(s)][k] = sim[k][static_cast<std::size_t>(s)];
    Fit f = make_fit(robot, motor, log, io);
    for (int s : o.signals) f.sigma[static_cast<std::size_t>(s)] = o.noise[static_cast<std::size_t>(s)];
    std::vector<std::vector<double>> x0;
    for (const Segment& seg : f.segments) x0.push_back(logged_state(f, seg.from));
    const Uncertainty unc = uncertainty_at(f, f.p0, x0, true);
    describe_uncertainty(f, unc, f.p0, est[static_cast<std::size_t>(c)], corr[static_cast<std::size_t>(c)],
                         unid[static_cast<std::size_t>(c)]);
  }
  // The criterion: the largest relative standard error among the parameters
  // that some candidate determines (one no excitation of this kind can see,
  // I_wheel_diam beside I_body, does not decide).
  const std::size_t n = o.free.size();
  const Fit f0 = make_fit(robot, motor, logs[0], io);
  std::vector<bool> seen(n, false);
  for (int c = 0; c < C; ++c)
    for (std::size_t j = 0; j < n; ++j) seen[j] = seen[j] || std::isfinite(est[static_cast<std::size_t>(c)][j].standard_error);
  DesignResult out;
  for (int c = 0; c < C; ++c) {
    double worst = 0;
    for (std::size_t j = 0; j < n; ++j) {
      if (!seen[j]) continue;
      const Estimate& e = est[static_cast<std::size_t>(c)][j];
      const double rel = e.standard_error / std::max(std::abs(e.value), 0.1 * f0.scale[j]);
      worst = std::isfinite(rel) ? std::max(worst, rel) : std::numeric_limits<double>::infinity();
    }
    out.criterion.push_back(worst);
    if (c == 0 || worst < out.criterion[static_cast<std::size_t>(out.chosen)]) out.chosen = c;
  }
  const auto ch = static_cast<std::size_t>(out.chosen);
  out.log = logs[ch];
  out.predicted = est[ch];
  out.correlation = corr[ch];
  out.unidentifiable = unid[ch];
  const auto sim = replay_log(robot, motor, out.log);
  for (const auto& r : sim) {
    out.peak_speed = std::max(out.peak_speed, std::abs(r[kLogV]));
    out.peak_yaw_rate = std::max(out.peak_yaw_rate, std::abs(r[kLogOmega]));
  }
  return out;
}

}  // namespace ddtune
