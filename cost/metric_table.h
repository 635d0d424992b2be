// The metrics of one run (docs/MODEL.md section 9): one X-macro row each, the
// one place a metric is listed. A row is X(Id, member, unit, is_time, doc):
// MetricId::kId, the JSON name (the member of MetricsT<T> of that name), its
// unit, whether it is a time (null times count as the duration in costs, see
// metric_value), and a one-line definition. From it come the MetricId enum,
// the names accepted in configuration files, metric_value(), metrics.json
// (experiments/io/output.cc) and docs/metrics.schema.json; adding a metric is a
// member of MetricsT (core/metrics.h) that the accumulator fills and a row here.
#pragma once

#include <optional>
#include <utility>

#include "core/metrics.h"

// clang-format off
#define DDTUNE_METRICS(X) \
  X(RmsError, rms_error, "m", false, "sqrt(1/(T - t0) integral over [t0, T] of e_r^2 dt)") \
  X(MaxError, max_error, "m", false, "max of e_r over [t0, T]") \
  X(FinalError, final_error, "m", false, "e_r(T)") \
  X(ArrivalTime, arrival_time, "s", true, "first t with e_r < simulation.arrival_radius; null if never") \
  X(SettlingTime, settling_time, "s", true, "smallest t_k after which e_r stays below the arrival radius; null if e_r(T) is not below it") \
  X(Overshoot, overshoot, "-", false, "stationary target only: max(0, max_t s(t) - D) / D, s the progress towards the target, D its distance") \
  X(HeadingOvershoot, heading_overshoot, "-", false, "overshoot of the heading past theta_f (stationary or line target), relative to |theta_f - phi(0)|") \
  X(RmsHeadingError, rms_heading_error, "rad", false, "RMS of e_phi over [t0, T]") \
  X(SaturationFraction, saturation_fraction, "-", false, "fraction of steps with |V_r,cmd| > V_max or |V_l,cmd| > V_max") \
  X(SaturationExcess, saturation_excess, "V s", false, "integral of the commanded voltage beyond V_max, both wheels") \
  X(ControlEffort, control_effort, "V^2 s", false, "integral of V_r^2 + V_l^2 dt") \
  X(Energy, energy, "J", false, "integral of V_r i_r + V_l i_l dt (electrical energy drawn)") \
  X(PeakSpeed, peak_speed, "m/s", false, "max |v| over the run") \
  X(PeakYawRate, peak_yaw_rate, "rad/s", false, "max |omega| over the run") \
  X(PeakTorque, peak_torque, "N m", false, "max |N K_t i| over the run, both wheels") \
  X(PeakVoltage, peak_voltage, "V", false, "max |V| applied over the run, both wheels") \
  X(PeakCurrent, peak_current, "A", false, "max |i| over the run, both wheels") \
  X(VoltageVariation, voltage_variation, "-", false, "the applied voltages' total variation per controller period in rail-to-rail swings, mean of both motors: sum of |V(t_k) - V(t_k-1)| over both motors / (2 V_max x 2 T / T_c); a relay switching rails every period gives 1") \
  X(Chatter, chatter, "1/s", false, "limiter reversals per second and motor: samples whose command is saturated on the other side from that motor's last saturated sample, both motors, over 2 T; a relay between the rails gives its switching rate")
// clang-format on

namespace ddtune {

/// A metric by name (docs/MODEL.md section 9 keys), in the order of DDTUNE_METRICS.
enum class MetricId {
  kInvalid,
#define DDTUNE_METRIC_ID(id, member, unit, is_time, doc) k##id,
  DDTUNE_METRICS(DDTUNE_METRIC_ID)
#undef DDTUNE_METRIC_ID
  /// Not a metric: a constraint on a scenario's own cost (its weighted terms),
  /// as the staircase's guards use; not accepted in configuration files.
  kScenarioCost,
};

/// One row of the table; `get` reads the member from any MetricsT<T>.
template <typename Get>
struct MetricRow {
  MetricId id;
  const char* name;
  const char* unit;
  bool is_time;
  const char* doc;
  Get get;
};
template <typename Get>
MetricRow(MetricId, const char*, const char*, bool, const char*, Get) -> MetricRow<Get>;

/// Calls f(row) for every metric, in table order.
template <typename F>
void for_each_metric(F&& f) {
#define DDTUNE_METRIC_ROW(id, member, unit, is_time, doc) \
  f(MetricRow{MetricId::k##id, #member, unit, is_time, doc, [](const auto& m) { return m.member; }});
  DDTUNE_METRICS(DDTUNE_METRIC_ROW)
#undef DDTUNE_METRIC_ROW
}

/// A metric member as an optional of T (null where it does not apply).
template <typename T, typename V>
std::optional<T> metric_as(const std::optional<V>& v) {
  return v ? std::optional<T>(T(*v)) : std::nullopt;
}
template <typename T, typename V>
std::optional<T> metric_as(const V& v) {
  return T(v);
}

}  // namespace ddtune
