// The one simulation loop (MODEL.md section 8): fixed-step classical RK4 on the
// whole closed loop, handing every sample to an observer.
//
// Grid: n = round(duration / dt) steps, t_k = k dt by multiplication; stages at
// t_k, t_k + dt/2 (twice) and t_k + dt. In `continuous` mode the controller is
// part of the right-hand side and evaluated at every stage; in `sampled` mode
// V and the integrator rates are computed at t_k = j T_c and held.
//
// The inductive motor (9 states) has the electrical time constant L_a / R_a =
// 0.87 ms, comparable to dt = 1 ms. Each dt step is split into m equal
// sub-steps; samples (metrics, trajectory) stay on the dt grid. Under a
// sampled controller without a current limit (exponential_motor) the fast
// states (v, omega, i_r, i_l) take exponential RK4 stages (core/exponential.h),
// m = max(2, ceil(2 dt R_a / L_a)) (3 for the paper's motor at 1 ms);
// otherwise classical RK4 on the whole closed loop, m = ceil(10 dt R_a / L_a)
// (12). `simulation.substeps` overrides m for any model.
//
// The rollout is a pure function of (scenario, gains): no globals, no allocation
// in the time loop, safe to call from many threads at once.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <type_traits>
#include <variant>

#include "core/controllers.h"
#include "core/exponential.h"
#include "core/base/function_ref.h"
#include "core/metrics.h"
#include "core/model.h"
#include "core/base/noise.h"
#include "core/scenario.h"

namespace ddtune {

/// How a rollout ended.
struct RolloutStatus {
  long steps_done = 0;  ///< completed steps (n for a complete run)
  bool diverged = false;
};

/// RK4 sub-steps per dt used for a scenario (see the file comment).
inline int substeps_per_step(const Scenario& sc) {
  if (sc.sim.electrical_substeps > 0) return sc.sim.electrical_substeps;
  if (!sc.motor.inductance) return 1;
  // validate() bounds m by kMaxSubsteps; clamped here too, so that the
  // conversion is defined for any input (huge, infinite or NaN).
  const double m = automatic_substeps(sc.motor, sc.sim.dt, exponential_motor(sc));
  if (!(m >= 1)) return 1;
  return m < kMaxSubsteps ? static_cast<int>(m) : kMaxSubsteps;
}

/// The closed loop's constants for a scenario: its robot, motor and controller
/// options, and its deployment's current limit.
inline Plant plant_of(const Scenario& sc) {
  Plant p(sc.robot, sc.motor, sc.controller);
  if (sc.deployment) p.I_max = sc.deployment->current_limit;
  return p;
}

/// The inductive motor's fast states (core/exponential.h), in the order of
/// the rows and columns of their linear part.
inline constexpr int kFastIndex[kFastStates] = {kV, kOmega, kIr, kIl};

/// The linear part A of plant_derivative in the fast states, by central
/// differences at rest, one fast state at +-1 (exact: the rest of the model is
/// quadratic in them and cancels), without a current limit.
template <typename P>
DDTUNE_INLINE void fast_linear_part(const PlantT<P>& p, P (&A)[kFastStates][kFastStates]) {
  PlantT<P> q = p;
  q.I_max = 0;
  const P zero(0.0), one(1.0);
  for (int c = 0; c < kFastStates; ++c) {
    State<P> Xp, Xm;
    Xp.fill(zero);
    Xm.fill(zero);
    Xp[kFastIndex[c]] = one;
    Xm[kFastIndex[c]] = -one;
    const State<P> fp = plant_derivative(q, Xp, one, zero, zero, zero, zero, zero);
    const State<P> fm = plant_derivative(q, Xm, one, zero, zero, zero, zero, zero);
    for (int r = 0; r < kFastStates; ++r) A[r][c] = 0.5 * (fp[kFastIndex[r]] - fm[kFastIndex[r]]);
  }
}

/// The fast states in the coordinates that make A block diagonal
/// (core/exponential.h): y = (v, i_s, omega, i_d) with i_s = i_r + i_l and
/// i_d = i_r - i_l. The sum of the currents drives v and the difference omega
/// (the robot is symmetric about its centre line), so block 0 is (v, i_s) and
/// block 1 (omega, i_d).
template <typename T>
using FastVec = std::array<T, kFastStates>;

template <typename T>
DDTUNE_INLINE FastVec<T> fast_coordinates(const State<T>& X) {
  return {X[kV], X[kIr] + X[kIl], X[kOmega], X[kIr] - X[kIl]};
}

template <typename T>
DDTUNE_INLINE void put_fast_coordinates(State<T>& X, const FastVec<T>& y) {
  X[kV] = y[0];
  X[kOmega] = y[2];
  X[kIr] = 0.5 * (y[1] + y[3]);
  X[kIl] = 0.5 * (y[1] - y[3]);
}

/// The two 2 x 2 blocks of A in fast_coordinates, B[b][r][c], from
/// fast_linear_part: A' = S A S^-1 with S the change of coordinates. The
/// entries between the blocks are zero for any symmetric robot (test_exponential
/// checks it) and are not kept.
template <typename P>
DDTUNE_INLINE void fast_blocks(const PlantT<P>& p, P (&B)[2][2][2]) {
  P A[kFastStates][kFastStates];
  fast_linear_part(p, A);
  // Original order (v, omega, i_r, i_l) = rows 0..3 of A.
  B[0][0][0] = A[0][0];
  B[0][0][1] = 0.5 * (A[0][2] + A[0][3]);
  B[0][1][0] = A[2][0] + A[3][0];
  B[0][1][1] = 0.5 * ((A[2][2] + A[2][3]) + (A[3][2] + A[3][3]));
  B[1][0][0] = A[1][1];
  B[1][0][1] = 0.5 * (A[1][2] - A[1][3]);
  B[1][1][0] = A[2][1] - A[3][1];
  B[1][1][1] = 0.5 * ((A[2][2] - A[2][3]) - (A[3][2] - A[3][3]));
}

/// The rest N = y' - A' y of the fast states in fast_coordinates at state X:
/// the cg offset's m_d d omega^2 and -m_d d omega v terms, and the applied
/// voltages' (V_r + V_l) / L_a = `n_s` and (V_r - V_l) / L_a = `n_d` (held
/// over a step, so the caller computes them once). Without a current limit.
template <typename T, typename P>
DDTUNE_INLINE FastVec<T> fast_remainder(const PlantT<P>& p, const State<T>& X, const T& n_s, const T& n_d) {
  const T& v = X[kV];
  const T& omega = X[kOmega];
  return {p.d_md * omega * omega * p.inv_mass_eff, n_s, -(p.d_md * omega * v) * p.inv_inertia_eff, n_d};
}

namespace detail {

/// Lanes (or the one scalar) whose state is not finite or whose |v| exceeds v_limit.
template <typename T, typename P>
DDTUNE_INLINE auto state_is_bad(const State<T>& X, const P& v_limit) {
  // 0 * x is 0 for a finite x and NaN otherwise: the sum is 0 exactly when all are finite.
  auto z = 0.0 * value_of(X[0]);
  for (int i = 1; i < kStateSize; ++i) z += 0.0 * value_of(X[i]);
  return mask_or(z != 0.0, fabs_of(value_of(X[kV])) > v_limit);
}

/// cos and sin of a stage heading phi0 + d from (c0, s0) = (cos phi0, sin phi0):
/// for |d| <= 0.05 rad by the angle-addition formula with degree-8/9 Taylor
/// polynomials of cos d and sin d (truncation below 3e-20, so the result is the
/// exact value to within a few ulps); larger increments call sincos of
/// phi_stage. One RK4 step turns the robot by omega dt / 2 or omega dt, well
/// inside 0.05 rad below 50 rad/s at dt = 1 ms, so 3 of the 4 sincos calls per
/// step are saved; with sub-steps, a sub-step's start heading is the previous
/// one's rotated by its turn in the same way, so one sincos a step remains.
/// Valid for Jets too (the polynomials carry derivatives).
template <typename T>
DDTUNE_INLINE void stage_heading(const T& c0, const T& s0, const T& d, const T& phi_stage, T& c, T& s) {
  const auto big = fabs_of(value_of(d)) > 0.05;
  if (all(big)) {
    det::sincos(phi_stage, s, c);
    return;
  }
  const T d2 = d * d;
  const T cd = 1.0 - d2 * (1.0 / 2 - d2 * (1.0 / 24 - d2 * (1.0 / 720 - d2 * (1.0 / 40320))));
  const T sd = d * (1.0 - d2 * (1.0 / 6 - d2 * (1.0 / 120 - d2 * (1.0 / 5040 - d2 * (1.0 / 362880)))));
  c = c0 * cd - s0 * sd;
  s = s0 * cd + c0 * sd;
  if (any(big)) {
    T cb, sb;
    det::sincos(phi_stage, sb, cb);
    c = select(big, cb, c);
    s = select(big, sb, s);
  }
}

// The controller's and motors' outputs at a sample: tracking errors, Err,
// V_cmd, V, the integrator rates, currents and torques, and the target. A gain
// near the largest double can make them infinite while the (limited) state
// stays finite. 0 * x is 0 for a finite x and NaN otherwise, so the sum is NaN
// exactly when one of them is not finite (no branch per value, no overflow).
template <typename T>
DDTUNE_INLINE auto outputs_are_bad(const ControlSignals<T>& u, const MotorOutputs<T>& mo, const TargetSample& tg) {
  const TrackingErrors<T>& e = u.err;
  auto z = 0.0 * value_of(e.e_x) + (0.0 * tg.x + 0.0 * tg.y);
  for (const T* x : {&e.e_y, &e.e_r, &e.e_long, &e.e_lat, &e.e_phi, &e.e_long_dot, &e.e_phi_dot, &u.Err_r, &u.Err_l,
                     &u.V_cmd_r, &u.V_cmd_l, &u.V_r, &u.V_l, &u.zdot_r, &u.zdot_l, &mo.i_r, &mo.i_l, &mo.tau_r,
                     &mo.tau_l})
    z += 0.0 * value_of(*x);
  return z != 0.0;
}

template <typename T>
DDTUNE_INLINE void axpy(State<T>& out, const State<T>& X, double h, const State<T>& dX) {
  for (int i = 0; i < kStateSize; ++i) out[i] = X[i] + h * dX[i];
}

// Held controller outputs in sampled mode.
template <typename T>
struct Held {
  T V_r{0}, V_l{0}, V_cmd_r{0}, V_cmd_l{0}, zdot_r{0}, zdot_l{0};
};

// The default of rollout_impl's `sample_hook`: nothing replaces the held outputs.
struct NoSampleHook {};

/// Where a batch of lanes stands: the lanes still running, each lane's status,
/// and each lane's measurement-noise seed (its scenario's deployment.seed).
template <typename T>
struct LaneState {
  mask_t<T> active;
  RolloutStatus status[T::kLanes];
  std::uint64_t noise_seed[T::kLanes] = {};
};

/// The controller's readings of a deployed run (docs/MODEL.md section 6a): the
/// state plus the noise of core/base/noise.h, one draw per controller sample. A
/// batch has a stream per lane, or one for all when the lanes share a seed
/// (the common case: one scenario, many gains), which gives the same bits.
template <typename T, typename P, bool kBatch>
class NoisyReadings {
 public:
  static constexpr int kStreams = [] {
    if constexpr (kBatch) return T::kLanes;
    else return 1;
  }();

  NoisyReadings(const Deployment& d, const std::uint64_t* seeds)
      : sd_{d.noise_position, d.noise_position, d.noise_heading, d.noise_speed, d.noise_yaw_rate} {
    for (int i = 0; i < kStreams; ++i) {
      stream_[i] = NoiseStream(seeds[i]);
      shared_ = shared_ && seeds[i] == seeds[0];
    }
  }

  /// The readings at the next controller sample of the true state X.
  DDTUNE_INLINE State<T> read(const State<T>& X) {
    static constexpr int kIndex[5] = {kX, kY, kPhi, kV, kOmega};
    State<T> R = X;
    double n[5];
    if constexpr (kBatch) {
      if (shared_) {
        stream_[0].next(n);
        for (int c = 0; c < 5; ++c) R[kIndex[c]] = X[kIndex[c]] + P(sd_[c] * n[c]);
      } else {
        P add[5];
        for (int i = 0; i < kStreams; ++i) {
          stream_[i].next(n);
          for (int c = 0; c < 5; ++c) add[c].set(i, sd_[c] * n[c]);
        }
        for (int c = 0; c < 5; ++c) R[kIndex[c]] = X[kIndex[c]] + add[c];
      }
    } else {
      stream_[0].next(n);
      for (int c = 0; c < 5; ++c) R[kIndex[c]] = X[kIndex[c]] + sd_[c] * n[c];
    }
    return R;
  }

 private:
  double sd_[5];
  NoiseStream stream_[kStreams];
  bool shared_ = true;
};

/// The one rollout loop, for a scalar run (T double or a Jet, P double) and for a
/// batch of lanes (T = P = Vd<W>, `lanes` not null: the lanes' own plants and
/// initial states; a lane that diverges stops being updated and observed while
/// the others go on). `observe(sample)` for a scalar run, `observe(sample,
/// active)` for a batch.
///
/// A class only to name the loop's parts (set-up, the controller at a step
/// start, one step's RK4 sub-steps, the end); every member is forced inline, so
/// the loop compiles to what one function gave (bench; the bit tests of
/// tests/core compare scalar, Jet and lane runs).
template <typename T, typename P, typename TG, typename Observer, typename SampleHook>
class RolloutLoop {
 public:
  static constexpr bool kBatch = is_lanes<T>::value;

  DDTUNE_INLINE RolloutLoop(const Scenario& sc, const PlantT<P>& p, const State<T>& X0, const TG& target,
                            const GainsT<T>& g, Observer& observe, SampleHook* sample_hook, LaneState<T>* lanes)
      : sc_(sc), p_(p), target_(target), g_(g), observe_(observe), sample_hook_(sample_hook), lanes_(lanes),
        gc_(g), n_(sc.sim.steps()), dt_(sc.sim.dt), m_(substeps_per_step(sc)), h_(dt_ / m_), v_limit_(10.0 * p.v_max),
        sampled_(sc.controller.mode == ControllerMode::kSampled), exponential_(exponential_motor(sc)),
        hold_(sampled_ && sc.controller.period > 0 ? std::lround(sc.controller.period / dt_) : 1),
        dep_(sc.deployment ? &*sc.deployment : nullptr), latency_(sampled_ && dep_ ? latency_steps(*dep_, dt_) : 0),
        n_pending_(std::min(latency_ / hold_ + 2, kMaxLatencyPeriods + 2)),  // valid scenarios: never clipped
        X_(X0), tg_(target.at(0.0)) {
    (void)sample_hook_;
    (void)lanes_;
    start_deployment();
    init_integrators();
    if (exponential_) init_fast();
  }

  /// The inductive motor's fast subsystem (core/exponential.h): ETDRK4's
  /// weights for the two blocks of A in fast_coordinates, M[b][r][c], lane by lane.
  struct Fast {
    P E[2][2][2], E2[2][2][2], H[2][2][2], W1[2][2][2], W2[2][2][2], W3[2][2][2];
  };
  using Vec = FastVec<T>;

  DDTUNE_INLINE RolloutStatus run() {
    for (long k = 0; k < n_; ++k) {
      T c, s;
      ControlSignals<T> u;
      if (sample_at(k, true, c, s, u) || step(k, c, s, u)) return {k, true};
    }
    T c, s;
    ControlSignals<T> u;
    if (sample_at(n_, false, c, s, u)) return {n_, true};  // the last sample, at t = n dt (no step follows it)
    if constexpr (kBatch) {
      for (int i = 0; i < T::kLanes; ++i)
        if (lanes_->active[i]) lanes_->status[i] = {n_, false};
    }
    return {n_, false};
  }

 private:
  // The deployment (docs/MODEL.md section 6a): latency, noisy readings and the
  // driver's current limit (PlantT::I_max) on top of the sampled controller.
  // The first sample's readings are drawn before the integrators start: a
  // deployed controller initialises them from what it reads.
  DDTUNE_INLINE void start_deployment() {
    if (sampled_ && dep_ && dep_->noisy()) {
      if constexpr (kBatch) {
        noise_.emplace(*dep_, lanes_->noise_seed);
      } else {
        noise_.emplace(*dep_, &dep_->seed);
      }
    }
    if (noise_) first_reading_ = noise_->read(X_);
  }

  // The blocks of A (fast_blocks), then each block's weights, lane by lane
  // (a lane with the previous lane's blocks reuses them).
  DDTUNE_INLINE void init_fast() {
    P B[2][2][2];
    fast_blocks(p_, B);
    auto put = [&](int b, const ExponentialWeightsN<2>& w, auto&& set) {
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 2; ++c) {
          set(fast_.E[b][r][c], w.E[r][c]), set(fast_.E2[b][r][c], w.E2[r][c]), set(fast_.H[b][r][c], w.H[r][c]);
          set(fast_.W1[b][r][c], w.W1[r][c]), set(fast_.W2[b][r][c], w.W2[r][c]), set(fast_.W3[b][r][c], w.W3[r][c]);
        }
    };
    for (int b = 0; b < 2; ++b) {
      if constexpr (kBatch) {
        Mat2 last{};
        ExponentialWeightsN<2> w;
        for (int i = 0; i < T::kLanes; ++i) {
          Mat2 a;
          for (int r = 0; r < 2; ++r)
            for (int c = 0; c < 2; ++c) a[r][c] = B[b][r][c][i];
          if (i == 0 || a != last) w = exponential_weights(a, h_);
          last = a;
          put(b, w, [i](P& x, double v) { x.set(i, v); });
        }
      } else {
        const Mat2 a{{{B[b][0][0], B[b][0][1]}, {B[b][1][0], B[b][1][1]}}};
        put(b, exponential_weights(a, h_), [](P& x, double v) { x = v; });
      }
    }
  }

  // M y for the weight blocks M of fast_ and fast states y (fast_coordinates).
  static DDTUNE_INLINE Vec mul(const P (&M)[2][2][2], const Vec& y) {
    Vec out;
    for (int b = 0; b < 2; ++b)
      for (int r = 0; r < 2; ++r) out[2 * b + r] = M[b][r][0] * y[2 * b] + M[b][r][1] * y[2 * b + 1];
    return out;
  }

  static DDTUNE_INLINE Vec add(const Vec& a, const Vec& b) {
    Vec c;
    for (int r = 0; r < kFastStates; ++r) c[r] = a[r] + b[r];
    return c;
  }

  DDTUNE_INLINE void init_integrators() {
    if (sc_.controller.integrator_init != IntegratorInit::kDerivativeConsistent) return;
    const State<T>& R = first_reading_ ? *first_reading_ : X_;
    T s0, c0;
    det::sincos(R[kPhi], s0, c0);
    const TrackingErrors<T> e = tracking_errors(p_, tg_, R, c0, s0);
    X_[kZr] = g_.K3 * (e.e_long + g_.K4 * e.e_phi);
    X_[kZl] = g_.K3 * (e.e_long - g_.K4 * e.e_phi);
  }

  // A scalar run stops at the first bad value; a batch retires the bad lanes and
  // stops when none is left. Returns true when the run is over.
  template <typename Bad>
  DDTUNE_INLINE bool retire(const Bad& bad, long k) {
    if constexpr (kBatch) {
      const auto now = bad & lanes_->active;
      for (int i = 0; i < T::kLanes; ++i)
        if (now[i]) lanes_->status[i] = {k, true};
      lanes_->active = lanes_->active & !bad;
      return !any(lanes_->active);
    } else {
      return static_cast<bool>(bad);
    }
  }

  DDTUNE_INLINE void emit(const Sample<T>& smp) {
    if constexpr (kBatch) {
      observe_(smp, lanes_->active);
    } else {
      observe_(smp);
    }
  }

  // In sampled mode, every `hold` steps: the controller's outputs from the
  // readings (the true state without noise), held until the next sample, and
  // the voltages queued for `latency` steps later.
  DDTUNE_INLINE void sample(long k, const State<T>& Xk, const TargetSample& tk, const ControlSignals<T>& u) {
    if (noise_) {
      State<T> R = k == 0 ? *first_reading_ : noise_->read(Xk);
      if (k == 0) {  // the integrators as initialised
        R[kZr] = Xk[kZr];
        R[kZl] = Xk[kZl];
      }
      T cr, sr;
      det::sincos(R[kPhi], sr, cr);
      const ControlSignals<T> ur = control(p_, gc_, tk, R, cr, sr);
      held_ = {ur.V_r, ur.V_l, ur.V_cmd_r, ur.V_cmd_l, ur.zdot_r, ur.zdot_l};
      if constexpr (!std::is_same_v<SampleHook, NoSampleHook>) (*sample_hook_)(k, R, tk, held_);
    } else {
      held_ = {u.V_r, u.V_l, u.V_cmd_r, u.V_cmd_l, u.zdot_r, u.zdot_l};
      if constexpr (!std::is_same_v<SampleHook, NoSampleHook>) (*sample_hook_)(k, Xk, tk, held_);
    }
    if (latency_ > 0) pending_[static_cast<std::size_t>((k / hold_) % n_pending_)] = {held_.V_r, held_.V_l};
  }

  // The controller at a step start: in sampled mode its outputs are replaced by
  // the held values, refreshed every `hold` steps from the readings, and the
  // voltage is the one computed `latency` steps before (0 before the first).
  DDTUNE_INLINE ControlSignals<T> controller_at(long k, const State<T>& Xk, const TargetSample& tk, const T& c,
                                                const T& s) {
    ControlSignals<T> u = control(p_, gc_, tk, Xk, c, s);  // on the true state: the metrics' errors
    if (!sampled_) {
      asked_r_ = u.V_r;
      asked_l_ = u.V_l;
      return u;
    }
    if (k % hold_ == 0) sample(k, Xk, tk, u);
    if (latency_ == 0) {
      asked_r_ = held_.V_r;
      asked_l_ = held_.V_l;
    } else if (k >= latency_ && (k - latency_) % hold_ == 0) {
      const auto& a = pending_[static_cast<std::size_t>(((k - latency_) / hold_) % n_pending_)];
      asked_r_ = a[0];
      asked_l_ = a[1];
    }
    u.V_r = asked_r_;
    u.V_l = asked_l_;
    driver_voltages(p_, Xk, u.V_r, u.V_l);
    u.V_cmd_r = held_.V_cmd_r;
    u.V_cmd_l = held_.V_cmd_l;
    u.zdot_r = held_.zdot_r;
    u.zdot_l = held_.zdot_l;
    return u;
  }

  // Right-hand side at a stage whose heading has cos c, sin s.
  DDTUNE_INLINE State<T> rhs(const State<T>& Xs, const TargetSample& ts, const T& c, const T& s) const {
    if (sampled_) return plant_derivative(p_, Xs, c, s, asked_r_, asked_l_, held_.zdot_r, held_.zdot_l);
    const ControlSignals<T> u = control(p_, gc_, ts, Xs, c, s);
    return plant_derivative(p_, Xs, c, s, u.V_r, u.V_l, u.zdot_r, u.zdot_l);
  }

  // Step k: m classical RK4 sub-steps from t_k, the first stage with the step
  // start's controller outputs `u` and heading (c, s). Returns true when the
  // run is over (a bad state).
  DDTUNE_INLINE bool step(long k, const T& c, const T& s, const ControlSignals<T>& u) {
    const double t = static_cast<double>(k) * dt_;
    const double t_next = static_cast<double>(k + 1) * dt_;
    const double h = h_;
    TargetSample ts = tg_;  // target at the current sub-step start
    T cj = c, sj = s;       // heading cos/sin at the sub-step start
    T cs, ss;               // ... and at the current stage
    State<T> k1, k2, k3, k4, tmp;
    // The fast states' voltage terms (fast_remainder), held over the step.
    T n_s{0.0}, n_d{0.0};
    if (exponential_) {
      n_s = (asked_r_ + asked_l_) * p_.inv_La;
      n_d = (asked_r_ - asked_l_) * p_.inv_La;
    }
    for (int j = 0; j < m_; ++j) {
      const double tj = t + j * h;
      const TargetSample tmid = target_.at(tj + 0.5 * h);
      const TargetSample tend = j + 1 == m_ ? target_.at(t_next) : target_.at(tj + h);
      k1 = j == 0 ? plant_derivative(p_, X_, c, s, asked_r_, asked_l_, u.zdot_r, u.zdot_l) : rhs(X_, ts, cj, sj);
      // The stages' headings differ from the sub-step start by a small increment;
      // rotate (cj, sj) by it instead of calling sincos (see stage_heading).
      // The inductive motor's fast states take the exponential stages
      // (core/exponential.h); the others classical RK4's.
      const bool fast = exponential_;
      Vec y0, E2y0, N1, N2, N3, ya;
      if (fast) {
        y0 = fast_coordinates(X_);
        E2y0 = mul(fast_.E2, y0);
        N1 = fast_remainder(p_, X_, n_s, n_d);
      }
      axpy(tmp, X_, 0.5 * h, k1);
      if (fast) {
        ya = add(E2y0, mul(fast_.H, N1));
        put_fast_coordinates(tmp, ya);
      }
      stage_heading(cj, sj, T(0.5 * h * k1[kPhi]), tmp[kPhi], cs, ss);
      k2 = rhs(tmp, tmid, cs, ss);
      if (fast) N2 = fast_remainder(p_, tmp, n_s, n_d);
      axpy(tmp, X_, 0.5 * h, k2);
      if (fast) put_fast_coordinates(tmp, add(E2y0, mul(fast_.H, N2)));
      stage_heading(cj, sj, T(0.5 * h * k2[kPhi]), tmp[kPhi], cs, ss);
      k3 = rhs(tmp, tmid, cs, ss);
      if (fast) N3 = fast_remainder(p_, tmp, n_s, n_d);
      axpy(tmp, X_, h, k3);
      if (fast) {
        Vec d;
        for (int r = 0; r < kFastStates; ++r) d[r] = 2.0 * N3[r] - N1[r];
        put_fast_coordinates(tmp, add(mul(fast_.E2, ya), mul(fast_.H, d)));
      }
      stage_heading(cj, sj, T(h * k3[kPhi]), tmp[kPhi], cs, ss);
      k4 = rhs(tmp, tend, cs, ss);
      Vec N4;
      if (fast) N4 = fast_remainder(p_, tmp, n_s, n_d);
      for (int i = 0; i < kStateSize; ++i) tmp[i] = X_[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
      if (fast) {
        Vec n23;
        for (int r = 0; r < kFastStates; ++r) n23[r] = N2[r] + N3[r];
        put_fast_coordinates(tmp, add(add(mul(fast_.E, y0), mul(fast_.W1, N1)), add(mul(fast_.W2, n23), mul(fast_.W3, N4))));
      }
      const auto bad = state_is_bad(tmp, v_limit_);
      if (any(bad) && retire(bad, k)) return true;
      T turn = tmp[kPhi] - X_[kPhi];  // this sub-step's, for the next one's heading
      if constexpr (kBatch) {
        // Retired lanes keep their last good state (they are no longer observed).
        for (int i = 0; i < kStateSize; ++i) X_[i] = select(lanes_->active, tmp[i], X_[i]);
        turn = select(lanes_->active, turn, T(0.0));
      } else {
        X_ = tmp;
      }
      if (j + 1 < m_) {  // the next sub-step's heading: (cj, sj) rotated by the turn, as a stage's
        T cn, sn;
        stage_heading(cj, sj, turn, X_[kPhi], cn, sn);
        cj = cn;
        sj = sn;
      }
      ts = tend;
    }
    tg_ = ts;
    return false;
  }

  // The sample at step k (t = k dt, followed by a step when `more`): the
  // heading's cos and sin, the controller's outputs u and the motors', checked
  // and observed. Returns true when the run is over (bad outputs).
  DDTUNE_INLINE bool sample_at(long k, bool more, T& c, T& s, ControlSignals<T>& u) {
    det::sincos(X_[kPhi], s, c);
    u = controller_at(k, X_, tg_, c, s);
    const MotorOutputs<T> mo = motor_outputs(p_, X_, u.V_r, u.V_l);
    const auto out_bad = outputs_are_bad(u, mo, tg_);
    if (any(out_bad) && retire(out_bad, k)) return true;
    emit(Sample<T>{k, static_cast<double>(k) * dt_, more, X_, tg_, u, mo});
    return false;
  }

  const Scenario& sc_;
  const PlantT<P>& p_;
  const TG& target_;
  const GainsT<T>& g_;
  Observer& observe_;
  SampleHook* sample_hook_;
  LaneState<T>* lanes_;
  const LawCoefficients<T> gc_;  // the law dispatch of core/controllers.h
  const long n_;
  const double dt_;
  const int m_;
  const double h_;
  const P v_limit_;
  const bool sampled_;
  const bool exponential_;  // the inductive motor's fast states by exponential RK4 (core/exponential.h)
  const long hold_;
  const Deployment* dep_;
  const long latency_;
  const long n_pending_;
  Fast fast_{};
  State<T> X_;
  TargetSample tg_;
  std::optional<NoisyReadings<T, P, kBatch>> noise_;
  std::optional<State<T>> first_reading_;
  // Voltages computed but not yet applied: the one computed at sample j (step
  // j hold) is applied from step j hold + latency on, until the next takes over.
  // (A fixed array in the object: a heap block need not have a lane type's alignment.)
  std::array<std::array<T, 2>, kMaxLatencyPeriods + 2> pending_;
  Held<T> held_;
  T asked_r_{0.0}, asked_l_{0.0};  // the voltages the driver is asked for (applied, before its current limit)
};

/// The rollout of RolloutLoop (see there).
template <typename T, typename P, typename TG, typename Observer, typename SampleHook = NoSampleHook>
DDTUNE_INLINE RolloutStatus rollout_impl(const Scenario& sc, const PlantT<P>& p, const State<T>& X0, const TG& target,
                                         const GainsT<T>& g, Observer& observe, SampleHook* sample_hook = nullptr,
                                         LaneState<T>* lanes = nullptr) {
  RolloutLoop<T, P, TG, Observer, SampleHook> loop(sc, p, X0, target, g, observe, sample_hook, lanes);
  return loop.run();
}

/// The initial state of a scenario (integrators and currents 0).
template <typename T>
State<T> initial_state(const Scenario& sc) {
  State<T> X;
  for (T& x : X) x = T(0.0);
  const auto& s0 = sc.sim.initial_state;
  X[kX] = T(s0.x);
  X[kY] = T(s0.y);
  X[kPhi] = T(s0.phi);
  X[kV] = T(s0.v);
  X[kOmega] = T(s0.omega);
  return X;
}

/// Any target, its type dispatched at each call: the loop is then compiled once
/// for every target type rather than once per type. The same at() runs, so the
/// samples are the same bits as with the target's own type.
struct AnyTarget {
  const Target* target;
  TargetSample at(double t) const { return evaluate(*target, t); }
};

/// rollout() with the target dispatched at each call (AnyTarget).
template <typename T, typename Observer>
RolloutStatus rollout_any_target(const Scenario& sc, const GainsT<T>& g, Observer&& observe) {
  const Plant p = plant_of(sc);
  const State<T> X0 = initial_state<T>(sc);
  return rollout_impl(sc, p, X0, AnyTarget{&sc.target}, g, observe);
}

}  // namespace detail

/// Simulates `sc` with gains `g`, calling `observe(const Sample<T>&)` at every
/// step start and at the final state. Stops early, with `diverged`, when a state
/// becomes non-finite or |v| exceeds 10 v_max, or when the controller's or the
/// motors' outputs at a sample are not finite; the bad sample is not observed.
/// The scenario must be valid (see validate()).
///
/// For double the loop is compiled once per target type (the target inlined:
/// the hot path). Other scalar types (Jets: the metrics rollout and the
/// residuals) dispatch on the target's type at each evaluation instead, so
/// their loop is compiled once (build time: tuner/eval/jet_residuals.cc 78 -> 26
/// CPU s); the values are the same, and a Jet evaluation measured as fast
/// either way (within 2 %, the same binary otherwise).
template <typename T, typename Observer>
RolloutStatus rollout(const Scenario& sc, const GainsT<T>& g, Observer&& observe) {
  if constexpr (!std::is_same_v<T, double>) {
    return detail::rollout_any_target(sc, g, observe);
  } else {
    const Plant p = plant_of(sc);
    const State<T> X0 = detail::initial_state<T>(sc);
    return std::visit([&](const auto& target) { return detail::rollout_impl(sc, p, X0, target, g, observe); },
                      sc.target);
  }
}

/// A sampled-mode run whose controller is replaced at every sample t_k = j T_c
/// by `hook(long k, const State<double>& X, const TargetSample& target,
/// detail::Held<double>& held)`, which may overwrite the held outputs (V_r, V_l)
/// that the plant sees until the next sample (the sampled-mode controller's own
/// outputs are there on entry). For running external controller code, such as
/// the C code of `ddtune export`, in closed loop against the plant.
template <typename Hook, typename Observer>
RolloutStatus rollout_sampled_with(const Scenario& sc, const Gains& g, Hook&& hook, Observer&& observe) {
  const Plant p = plant_of(sc);
  const State<double> X0 = detail::initial_state<double>(sc);
  return std::visit([&](const auto& target) { return detail::rollout_impl(sc, p, X0, target, g, observe, &hook); },
                    sc.target);
}

/// The metrics of one run; its status in *status if given. The generic
/// evaluate<T> (cost/problem.h) runs its scenarios through here, so the
/// metrics rollout is instantiated once per scalar type (build time).
template <typename T>
MetricsT<T> simulate_metrics(const Scenario& sc, const GainsT<T>& g, RolloutStatus* status = nullptr) {
  MetricsAccumulator<T> acc(sc);
  const RolloutStatus st = rollout(sc, g, acc);
  if (status) *status = st;
  return acc.finish(st.diverged);
}

// Instantiated once, in core/batch_rollout.cc (build time).
extern template MetricsT<double> simulate_metrics<double>(const Scenario&, const GainsT<double>&, RolloutStatus*);

/// rollout() with any observer, compiled once (core/observed.cc): the same
/// samples and status, bit for bit, at the price of one indirect call a sample.
/// For tools and tests that look at every sample (trajectories, peaks, traces):
/// each lambda given to the template rollout() instantiates the whole loop
/// again, which is what made the build slow.
RolloutStatus rollout_observed(const Scenario& sc, const Gains& g, FunctionRef<void(const Sample<double>&)> observe);

/// rollout_sampled_with() compiled once (core/observed.cc), for the same reason.
RolloutStatus rollout_sampled_observed(
    const Scenario& sc, const Gains& g,
    FunctionRef<void(long, const State<double>&, const TargetSample&, detail::Held<double>&)> hook,
    FunctionRef<void(const Sample<double>&)> observe);

}  // namespace ddtune
