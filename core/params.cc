#include "core/params.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace ddtune {

using namespace fields;

// ---------------------------------------------------------------- the tables
// Units in brackets in the struct comments are the units here; docs/CONFIG.md
// and docs/config.schema.json are generated from these lines (`ddtune schema`).

template <>
const FieldTable<RobotParams>& field_table<RobotParams>() {
  using R = RobotParams;
  static const FieldTable<R> t = {{{"robot"},
      {number<&R::m_body>("m_body", "kg", Range::kPositive, kRequired, "m_d, platform mass; at least 1e-4 kg", true),
       number<&R::m_wheel>("m_wheel", "kg", Range::kPositive, kRequired, "m_w, mass of one driven wheel with its motor rotor; at least 1e-6 kg", true),
       number<&R::I_body>("I_body", "kg m^2", Range::kNonNegative, kRequired, "I_d, platform yaw inertia about its centre of gravity", true),
       number<&R::I_wheel>("I_wheel", "kg m^2", Range::kNonNegative, kRequired, "I_w, one wheel's inertia about its axle", true),
       number<&R::I_wheel_diam>("I_wheel_diam", "kg m^2", Range::kNonNegative, kRequired,
                                "I_m, one wheel's inertia about a diameter"),
       number<&R::cg_offset>("cg_offset", "m", Range::kNonNegative, kRequired, "d, distance from the axle midpoint forward to the centre of gravity (the paper's b)", true),
       number<&R::wheel_radius>("wheel_radius", "m", Range::kPositive, kRequired, "R; at least 1e-4 m", true),
       number<&R::half_track>("half_track", "m", Range::kPositive, kRequired, "L, half the distance between the wheels (the paper's alpha); at least 1e-4 m", true),
       number<&R::gear_ratio>("gear_ratio", "-", Range::kPositive, kRequired, "N, motor turns per wheel turn; at least 0.01"),
       number<&R::viscous_friction>("viscous_friction", "N m s/rad", Range::kNonNegative, kOptional,
                                    "b_v per wheel; subtracts b_v w from each wheel torque")}}};
  return t;
}

template <>
const FieldTable<MotorParams>& field_table<MotorParams>() {
  using M = MotorParams;
  static const FieldTable<M> t = {{{"motor"},
      {number<&M::R_a>("R_a", "ohm", Range::kPositive, kRequired, "armature resistance; at least 1e-4 ohm", true),
       number<&M::L_a>("L_a", "H", Range::kNonNegative, kRequired,
                       "armature inductance (used only with `inductance`; then it must be > 0)", true),
       number<&M::K_b>("K_b", "V s/rad", Range::kPositive, kRequired, "back-emf constant; at least 1e-6 V s/rad", true),
       number<&M::K_t>("K_t", "N m/A", Range::kPositive, kRequired, "torque constant; at least 1e-6 N m/A", true),
       number<&M::V_max>("V_max", "V", Range::kPositive, kRequired, "supply voltage, the limiter's bound; at least 1e-3 V", true),
       boolean<&M::back_emf_through_gear>("back_emf_through_gear",
                                          "back emf e = K_b N w_wheel (`true`, the physical gearbox) or K_b w_wheel (`false`, the paper's Eq. 19; the paper profile sets it)"),
       boolean<&M::inductance>("inductance", "`false`: quasi-static current i = (V - e)/R_a, 7 states; `true`: L_a i' = V - R_a i - e, 9 states"),
       informational<M>("rated_current", "A", "data-sheet value, informational (not used by the model)"),
       informational<M>("stall_current", "A", "data-sheet value, informational (not used by the model)"),
       informational<M>("rated_torque", "N m", "data-sheet value, informational (not used by the model)"),
       informational<M>("no_load_speed_rpm", "rpm", "data-sheet value, informational (not used by the model)")}}};
  return t;
}

template <>
const FieldTable<Gains>& field_table<Gains>() {
  static const FieldTable<Gains> t = {{{"controller"},
      {number<&Gains::K1>("K1", "1/m", Range::kFinite, kRequired, "weight of the distance term e_long +- K2 e_phi"),
       number<&Gains::K2>("K2", "m/rad", Range::kFinite, kRequired, "weight of the heading error against the distance error"),
       number<&Gains::K3>("K3", "s/m", Range::kFinite, kRequired, "weight of the derivative term e_long' +- K4 e_phi'"),
       number<&Gains::K4>("K4", "m/rad", Range::kFinite, kRequired, "weight of the heading-error rate against the distance-error rate"),
       number<&Gains::KP_tau>("KP_tau", "V", Range::kFinite, kRequired, "proportional gain of each motor's PI"),
       number<&Gains::KI_tau>("KI_tau", "V/s", Range::kFinite, kRequired, "integral gain of each motor's PI")}}};
  return t;
}

template <>
const FieldTable<ControllerOptions>& field_table<ControllerOptions>() {
  using C = ControllerOptions;
  static const FieldTable<C> t = {{{"controller"},
      {number<&C::heading_gate_radius>("heading_gate_radius", "m", Range::kNonNegative, kOptional,
                                       "below this distance (strict <) e_phi := 0 and e_phi' := -omega; 0 disables the gate"),
       choice<&C::integrator_init>("integrator_init", "z(0) = 0 (`zero`), or z_r(0) = K3 (e_long(0) + K4 e_phi(0)) and z_l(0) with - (`derivative_consistent`)"),
       choice<&C::anti_windup>("anti_windup", "integrator treatment while a motor saturates"),
       number<&C::K_aw>("K_aw", "-", Range::kFinite, kOptional, "back-calculation gain (used with `back_calculation`)"),
       choice<&C::mode>("mode", "controller evaluated at every RK4 stage (`continuous`), or sampled every `period` and held (`sampled`)"),
       number<&C::period>("period", "s", Range::kNonNegative, kOptional,
                          "sampling period T_c (0 = dt), ignored in `continuous` mode; with `sampled` 0 or a whole multiple of `simulation.dt` (relative tolerance 1e-9), at most `simulation.duration`"),
       choice<&C::law>("law", "the tracking law; the six gain slots mean what docs/CONTROLLERS.md says for the law; `derivative_consistent` needs `nlpid`")}}};
  return t;
}

template <>
const FieldTable<InitialState>& field_table<InitialState>() {
  using I = InitialState;
  static const FieldTable<I> t = {{{"simulation", "initial_state"},
      {number<&I::x>("x", "m", Range::kFinite, kOptional, "position of the axle midpoint"),
       number<&I::y>("y", "m", Range::kFinite, kOptional, "position of the axle midpoint"),
       number<&I::phi>("phi", "rad", Range::kFinite, kOptional, "heading from the x axis"),
       number<&I::v>("v", "m/s", Range::kFinite, kOptional, "forward speed"),
       number<&I::omega>("omega", "rad/s", Range::kFinite, kOptional, "yaw rate")}}};
  return t;
}

template <>
const FieldTable<SimOptions>& field_table<SimOptions>() {
  using S = SimOptions;
  static const FieldTable<S> t = {
      {{"simulation"},
       {number<&S::dt>("dt", "s", Range::kPositive, kOptional, "the RK4 step; samples, metrics and trajectory rows are on this grid; at most `duration` / 10"),
        number<&S::duration>("duration", "s", Range::kPositive, kRequired, "T; the run is n = round(duration / dt) steps, t_k = k dt, 10 <= n <= 1e9 (`dt` at most duration / 10)"),
        number<&S::arrival_radius>("arrival_radius", "m", Range::kPositive, kOptional,
                                   "the distance of `arrival_time` and `settling_time`"),
        integer<&S::output_every>("output_every", 1, 1000000000L, "write every n-th step to `trajectory.csv`: rows k = 0, n, 2n, ... up to the last step"),
        integer<&S::electrical_substeps>("substeps", 0, kMaxSubsteps,
                                         "sub-steps per dt; 0 = automatic: 1 for the quasi-static motor; with the inductive motor max(2, ceil(2 dt R_a / L_a)) exponential RK4 sub-steps under a sampled controller without a current limit (the default deployment; 3 for the paper's motor at dt = 1 ms), otherwise ceil(10 dt R_a / L_a) classical ones (12)")}},
      {{"metrics"},
       {number<&S::metrics_from>("from", "s", Range::kNonNegative, kOptional,
                                 "t0: the RMS metrics use only samples with t >= t0; at most `simulation.duration` - 10 `simulation.dt`, so that the window holds at least 10 steps")}}};
  return t;
}

template <>
const FieldTable<Deployment>& field_table<Deployment>() {
  using D = Deployment;
  static const FieldTable<D> t = {
      {{"deployment"},
       {number<&D::rate_hz>("rate_hz", "Hz", Range::kPositive, kOptional,
                            "the controller's rate: sampled with the zero-order hold every 1 / rate_hz, a whole multiple of `simulation.dt`"),
        number<&D::latency_s>("latency_s", "s", Range::kNonNegative, kOptional,
                              "from the measurement at t_k to the voltage computed from it being applied; a whole multiple of `simulation.dt`. Default: one period, 1 / rate_hz"),
        number<&D::current_limit>("current_limit", "A", Range::kNonNegative, kOptional,
                                  "the motor driver's limit on abs(i) (it lowers the applied voltage so that the current stays inside, docs/MODEL.md section 6a); must be > 0 when given; absent: no limit"),
        seed<&D::seed>("seed", kOptional, "the measurement noise's random stream (tune gives each of its scenarios its own stream, derived from this seed and the scenario's index)")}},
      {{"deployment", "noise"},
       {number<&D::noise_position>("position", "m", Range::kNonNegative, kOptional, "standard deviation of the x and y readings"),
        number<&D::noise_heading>("heading", "rad", Range::kNonNegative, kOptional, "standard deviation of the phi reading"),
        number<&D::noise_speed>("speed", "m/s", Range::kNonNegative, kOptional, "standard deviation of the v reading"),
        number<&D::noise_yaw_rate>("yaw_rate", "rad/s", Range::kNonNegative, kOptional, "standard deviation of the omega reading")}}};
  return t;
}

// ---------------------------------------------------------------- validation

bool whole_steps(double x, double dt, double min) {
  const double ratio = x / dt;
  return std::isfinite(ratio) && std::abs(ratio - std::round(ratio)) <= 1e-9 * std::max(1.0, ratio) &&
         std::round(ratio) >= min;
}

long latency_steps(const Deployment& d, double dt) { return std::lround(d.latency_s / dt); }

std::optional<FieldError> validate(const Deployment& d, const SimOptions& s) {
  if (auto err = validate_fields(d)) return err;
  if (1.0 / d.rate_hz > s.duration) return FieldError{{"deployment", "rate_hz"}, "its period 1 / rate_hz must be at most simulation.duration"};
  if (!whole_steps(1.0 / d.rate_hz, s.dt))
    return FieldError{{"deployment", "rate_hz"}, "its period 1 / rate_hz must be a whole multiple of simulation.dt"};
  if (d.latency_s > s.duration) return FieldError{{"deployment", "latency_s"}, "must be at most simulation.duration"};
  if (!whole_steps(d.latency_s, s.dt, 0))
    return FieldError{{"deployment", "latency_s"}, "must be a whole multiple of simulation.dt"};
  if (d.latency_s * d.rate_hz > static_cast<double>(kMaxLatencyPeriods) + 1e-9)
    return FieldError{{"deployment", "latency_s"}, "must be at most " + std::to_string(kMaxLatencyPeriods) +
                                                     " controller periods (62 / rate_hz)"};
  return std::nullopt;
}

long SimOptions::steps() const { return std::lround(duration / dt); }

double automatic_substeps(const MotorParams& m, double dt, bool exponential) {
  return exponential ? std::max(2.0, std::ceil(2 * dt * m.R_a / m.L_a)) : std::ceil(dt * m.R_a / m.L_a / 0.1);
}

namespace {

// The smallest values of the positive robot and motor parameters (their table
// descriptions say so). Below them the model's constants (1 / R_a,
// R V_max / (K_b N), 1 / (m + 2 I_w / R^2), ...) overflow or underflow into
// inf, 0 or NaN limits and costs; no real robot is near them.
struct Minimum {
  const char* name;
  double min;
  const char* text;  ///< the bound as messages write it
};
constexpr Minimum kRobotMinimums[] = {{"m_body", 1e-4, "1e-4 kg"},     {"m_wheel", 1e-6, "1e-6 kg"},
                                      {"wheel_radius", 1e-4, "1e-4 m"}, {"half_track", 1e-4, "1e-4 m"},
                                      {"gear_ratio", 0.01, "0.01"}};
constexpr Minimum kMotorMinimums[] = {
    {"R_a", 1e-4, "1e-4 ohm"}, {"K_b", 1e-6, "1e-6 V s/rad"}, {"K_t", 1e-6, "1e-6 N m/A"}, {"V_max", 1e-3, "1e-3 V"}};

template <typename S, std::size_t N>
std::optional<FieldError> check_minimums(const S& s, const Minimum (&mins)[N], const char* section) {
  for (const Minimum& m : mins) {
    const Field<S>* f = find_field<S>(m.name);
    if (f && !(f->get(s) >= m.min))
      return FieldError{{section, m.name}, std::string("must be at least ") + m.text +
                                               " (a smaller value is no real robot's and makes the model degenerate)"};
  }
  return std::nullopt;
}

}  // namespace

std::optional<FieldError> validate(const RobotParams& r) {
  if (auto err = validate_fields(r)) return err;
  return check_minimums(r, kRobotMinimums, "robot");
}

std::optional<FieldError> validate(const MotorParams& m) {
  if (auto err = validate_fields(m)) return err;
  if (auto err = check_minimums(m, kMotorMinimums, "motor")) return err;
  if (m.inductance && !(m.L_a > 0)) return FieldError{{"motor", "L_a"}, "must be > 0 when inductance is true"};
  return std::nullopt;
}

std::optional<FieldError> validate(const Gains& g) { return validate_fields(g); }

std::optional<FieldError> validate(const SimOptions& s) {
  if (auto err = validate_fields(s)) return err;
  if (auto err = validate_fields(s.initial_state)) return err;
  const double ratio = s.duration / s.dt;
  const double n = std::round(ratio);
  if (n > kMaxSteps) return FieldError{{"simulation", "duration"}, "round(duration / dt) must be at most 1e9 steps"};
  // A run of at least kMinSteps steps (relative tolerance 1e-9: 0.01 / 0.001 is 10).
  if (!(ratio >= kMinSteps * (1 - 1e-9)))
    return FieldError{{"simulation", "dt"}, "must be at most simulation.duration / 10 (a run of at least 10 steps)"};
  // The metrics window, from metrics.from to the last step n dt, holds at least kMinMetricsSteps steps.
  if (!(n - s.metrics_from / s.dt >= kMinMetricsSteps * (1 - 1e-9)))
    return FieldError{{"metrics", "from"}, "must be at most simulation.duration - 10 simulation.dt (the metrics "
                                           "window must hold at least 10 steps)"};
  return std::nullopt;
}

std::optional<FieldError> validate(const ControllerOptions& c, const SimOptions& s) {
  if (auto err = validate_fields(c)) return err;
  if (c.law != ControlLaw::kNlpid && c.law != ControlLaw::kInvalid && c.integrator_init == IntegratorInit::kDerivativeConsistent)
    return FieldError{{"controller", "integrator_init"},
                      "derivative_consistent is the NL-PID's (controller.law nlpid); use zero with another law"};
  if (c.mode == ControllerMode::kSampled && c.period > 0) {
    // Bounded first, so that the ratio below is at most the step count (an
    // infinite ratio would pass the whole-multiple test).
    if (c.period > s.duration) return FieldError{{"controller", "period"}, "must be at most simulation.duration"};
    const double ratio = c.period / s.dt;
    if (std::abs(ratio - std::round(ratio)) > 1e-9 * ratio || std::round(ratio) < 1)
      return FieldError{{"controller", "period"}, "must be a whole multiple of simulation.dt"};
  }
  return std::nullopt;
}

double max_speed(const RobotParams& r, const MotorParams& m) {
  const double g = m.back_emf_through_gear ? r.gear_ratio : 1.0;
  return r.wheel_radius * m.V_max / (m.K_b * g);
}

double max_yaw_rate(const RobotParams& r, const MotorParams& m) { return max_speed(r, m) / r.half_track; }

}  // namespace ddtune
