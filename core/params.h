// Parameter value types of the simulation core (docs/MODEL.md sections 1, 5, 6, 8, 9).
//
// Every struct is a plain value; units are given per field. Each struct's
// fields (name, unit, range, default, doc) are listed once, in its table
// (core/base/fields.h, defined in params.cc); `validate()` checks the table's ranges
// and the rules between fields and names the offending field by its field path
// ({"robot", "m_body"}), which the I/O layer renders as "/robot/m_body".
#pragma once

#include <array>
#include <optional>
#include <string>
#include <utility>

#include "core/base/enum_names.h"
#include "core/base/fields.h"

namespace ddtune {

/// The mechanical robot (docs/MODEL.md section 1, the paper's Table 1).
struct RobotParams {
  double m_body = 0;        ///< m_d, platform mass [kg]
  double m_wheel = 0;       ///< m_w, one driven wheel with rotor [kg]
  double I_body = 0;        ///< I_d, platform yaw inertia about its CG [kg m^2]
  double I_wheel = 0;       ///< I_w, one wheel's inertia about its axle [kg m^2]
  double I_wheel_diam = 0;  ///< I_m, one wheel's inertia about a diameter [kg m^2]
  double cg_offset = 0;     ///< d, axle midpoint to CG, forward [m]
  double wheel_radius = 0;  ///< R [m]
  double half_track = 0;    ///< L, half the wheel separation [m]
  double gear_ratio = 1;    ///< N, motor turns per wheel turn [-]
  double viscous_friction = 0;  ///< b_v, per wheel [N m s/rad]

  bool operator==(const RobotParams&) const = default;
};

/// One DC motor (both wheels use the same), docs/MODEL.md section 5.
struct MotorParams {
  double R_a = 0;    ///< armature resistance [ohm]
  double L_a = 0;    ///< armature inductance [H]
  double K_b = 0;    ///< back-emf constant [V s/rad]
  double K_t = 0;    ///< torque constant [N m/A]
  double V_max = 12; ///< supply voltage, the limiter's bound [V]
  bool back_emf_through_gear = true;  ///< e = K_b N w_wheel (true) or K_b w_wheel (paper)
  bool inductance = false;            ///< 9-state model with armature currents

  bool operator==(const MotorParams&) const = default;
};

/// The six gains' indices in GainsT (operator[], kNames), for code that names a gain by number.
enum GainIndex : int { kK1 = 0, kK2 = 1, kK3 = 2, kK4 = 3, kKPtau = 4, kKItau = 5 };

/// The six tuning parameters (docs/MODEL.md section 6). Templated so that a
/// rollout can be differentiated with respect to them.
template <typename T>
struct GainsT {
  T K1{0}, K2{0}, K3{0}, K4{0}, KP_tau{0}, KI_tau{0};

  static constexpr int kSize = 6;

  bool operator==(const GainsT& o) const = default;
  static constexpr std::array<const char*, kSize> kNames = {"K1", "K2", "K3", "K4", "KP_tau", "KI_tau"};

  /// Gain i in the order of kNames.
  T& operator[](int i) { return *member(*this, i); }
  const T& operator[](int i) const { return *member(*this, i); }

 private:
  template <typename Self>
  static auto member(Self& s, int i) {
    switch (i) {
      case 0: return &s.K1;
      case 1: return &s.K2;
      case 2: return &s.K3;
      case 3: return &s.K4;
      case 4: return &s.KP_tau;
      default: return &s.KI_tau;
    }
  }
};
using Gains = GainsT<double>;

enum class IntegratorInit { kInvalid, kZero, kDerivativeConsistent };
enum class AntiWindup { kInvalid, kNone, kClamp, kBackCalculation };
enum class ControllerMode { kInvalid, kContinuous, kSampled };
/// The tracking law (core/controllers.h, docs/CONTROLLERS.md); the paper's NL-PID by default.
enum class ControlLaw { kInvalid, kNlpid, kKanayama, kSamson, kFblin };

// Names in declaration order (core/base/enum_names.h).
template <>
struct EnumNames<IntegratorInit> {
  static constexpr std::array<std::pair<IntegratorInit, const char*>, 2> kEntries = {
      {{IntegratorInit::kZero, "zero"}, {IntegratorInit::kDerivativeConsistent, "derivative_consistent"}}};
};
template <>
struct EnumNames<AntiWindup> {
  static constexpr std::array<std::pair<AntiWindup, const char*>, 3> kEntries = {
      {{AntiWindup::kNone, "none"}, {AntiWindup::kClamp, "clamp"}, {AntiWindup::kBackCalculation, "back_calculation"}}};
};
template <>
struct EnumNames<ControllerMode> {
  static constexpr std::array<std::pair<ControllerMode, const char*>, 2> kEntries = {
      {{ControllerMode::kContinuous, "continuous"}, {ControllerMode::kSampled, "sampled"}}};
};
template <>
struct EnumNames<ControlLaw> {
  static constexpr std::array<std::pair<ControlLaw, const char*>, 4> kEntries = {
      {{ControlLaw::kNlpid, "nlpid"}, {ControlLaw::kKanayama, "kanayama"}, {ControlLaw::kSamson, "samson"},
       {ControlLaw::kFblin, "fblin"}}};
};

/// Controller options other than the gains (docs/MODEL.md section 6).
struct ControllerOptions {
  double heading_gate_radius = 0.01;  ///< below this e_r, e_phi := 0 [m]
  IntegratorInit integrator_init = IntegratorInit::kZero;
  AntiWindup anti_windup = AntiWindup::kNone;
  double K_aw = 1.0;                  ///< back-calculation gain [-]
  ControllerMode mode = ControllerMode::kContinuous;
  double period = 0.0;                ///< sampled mode: T_c, a multiple of dt [s]; 0 = dt
  ControlLaw law = ControlLaw::kNlpid;  ///< `controller.law`
  bool operator==(const ControllerOptions&) const = default;
};

/// How the controller runs on the robot (docs/MODEL.md section 6a, the
/// configuration's `deployment`): sampled at rate_hz with a zero-order hold
/// (the scenario's controller.mode is `sampled` with period 1 / rate_hz), its
/// voltage applied latency_s after the measurement it was computed from, its
/// readings of x, y, phi, v and omega perturbed by seeded Gaussian noise, and
/// the motor driver holding |i| <= current_limit. The plant stays continuous.
/// A Scenario without one is the idealised controller its options describe.
struct Deployment {
  double rate_hz = 200;           ///< controller rate [Hz]
  double latency_s = 0.005;       ///< measurement to applied voltage [s]; a whole multiple of dt
  double noise_position = 0.002;  ///< standard deviation of the x and y readings [m]
  double noise_heading = 0.005;   ///< of the phi reading [rad]
  double noise_speed = 0.01;      ///< of the v reading [m/s]
  double noise_yaw_rate = 0.02;   ///< of the omega reading [rad/s]
  double current_limit = 0;       ///< the driver's limit on |i| [A]; 0: none
  std::uint64_t seed = 1;         ///< the measurement noise's stream
  bool operator==(const Deployment&) const = default;
  /// Whether any reading is noisy.
  bool noisy() const { return noise_position > 0 || noise_heading > 0 || noise_speed > 0 || noise_yaw_rate > 0; }
};

/// Initial pose and velocity (integrators and currents start as docs/MODEL.md says).
struct InitialState {
  double x = 0, y = 0, phi = 0, v = 0, omega = 0;
  bool operator==(const InitialState&) const = default;
};

/// Integration and output options (docs/MODEL.md section 8).
struct SimOptions {
  double dt = 1e-3;           ///< RK4 step [s]
  double duration = 0;        ///< T [s]
  InitialState initial_state;
  double arrival_radius = 0.01;  ///< [m]
  long output_every = 1;         ///< trajectory row every n-th step
  double metrics_from = 0;       ///< t0 of the RMS metrics (config `metrics.from`) [s]
  /// RK4 sub-steps per dt for the inductive motor; 0 = automatic (see rollout.h).
  int electrical_substeps = 0;

  /// n = round(duration / dt)
  long steps() const;
  bool operator==(const SimOptions&) const = default;
};

// The field tables (core/base/fields.h).
template <> const FieldTable<RobotParams>& field_table<RobotParams>();
template <> const FieldTable<MotorParams>& field_table<MotorParams>();
template <> const FieldTable<Gains>& field_table<Gains>();
template <> const FieldTable<ControllerOptions>& field_table<ControllerOptions>();
template <> const FieldTable<InitialState>& field_table<InitialState>();
template <> const FieldTable<SimOptions>& field_table<SimOptions>();
template <> const FieldTable<Deployment>& field_table<Deployment>();

/// Limits that keep every run finishable (docs/CONFIG.md, "Limits on input").
inline constexpr double kMaxSteps = 1e9;   ///< round(duration / dt)
inline constexpr int kMaxSubsteps = 1000;  ///< RK4 sub-steps per dt, given or automatic
inline constexpr long kMaxLatencyPeriods = 62;  ///< deployment.latency_s in controller periods
/// Fewest steps of a run: dt <= duration / kMinSteps (a larger dt would step past the duration).
inline constexpr double kMinSteps = 10;
/// Fewest steps in the metrics window: metrics.from <= duration - kMinMetricsSteps dt.
inline constexpr double kMinMetricsSteps = 10;

/// The automatic sub-step count of the inductive motor (see core/rollout.h),
/// as a double (it may be huge or not finite for bad input): with exponential
/// stages (core/exponential.h) max(2, ceil(2 dt R_a / L_a)), 3 for the
/// paper's motor at dt = 1 ms; with classical RK4 ceil(10 dt R_a / L_a), 12.
double automatic_substeps(const MotorParams& m, double dt, bool exponential);

std::optional<FieldError> validate(const RobotParams& r);
std::optional<FieldError> validate(const MotorParams& m);
std::optional<FieldError> validate(const Gains& g);
std::optional<FieldError> validate(const ControllerOptions& c, const SimOptions& s);
std::optional<FieldError> validate(const SimOptions& s);
/// The deployment's own ranges, its latency a whole multiple of dt and its
/// period 1 / rate_hz a whole multiple of dt, within the run.
std::optional<FieldError> validate(const Deployment& d, const SimOptions& s);

/// The simulation steps of a deployment's latency, round(latency_s / dt).
long latency_steps(const Deployment& d, double dt);
/// Whether x / dt is a whole number >= `min` (relative tolerance 1e-9).
bool whole_steps(double x, double dt, double min = 1);

/// No-load speeds used to scale scenarios and to detect divergence (docs/MODEL.md section 5):
/// v_max = R V_max / (K_b g), omega_max = v_max / L.
double max_speed(const RobotParams& r, const MotorParams& m);
double max_yaw_rate(const RobotParams& r, const MotorParams& m);

}  // namespace ddtune
