// The metrics of one run (docs/MODEL.md section 9), one row each: id, JSON
// name, unit, whether it is a time (null times count as the duration in
// costs, see metric_value), a one-line definition, and how to read it from
// MetricsT<T>. The names accepted in configuration files, metric_value(),
// metrics.json (experiments/output.cc) and docs/metrics.schema.json all come
// from this table; adding a metric is a member of MetricsT (core/metrics.h)
// that the accumulator fills, an id in MetricId and a row here.
#pragma once

#include <optional>
#include <tuple>
#include <utility>

#include "core/metrics.h"

namespace ddtune {

/// A metric by name (docs/MODEL.md section 9 keys), in the order of kMetricTable.
enum class MetricId {
  kInvalid,
  kRmsError, kMaxError, kFinalError, kArrivalTime, kSettlingTime, kOvershoot, kHeadingOvershoot,
  kRmsHeadingError, kSaturationFraction, kSaturationExcess, kControlEffort, kEnergy, kPeakSpeed,
  kPeakYawRate, kPeakTorque, kPeakVoltage, kPeakCurrent,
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
  using M = MetricId;
  // clang-format off
  const auto table = std::make_tuple(
    MetricRow{M::kRmsError, "rms_error", "m", false, "sqrt(1/(T - t0) integral over [t0, T] of e_r^2 dt)",
              [](const auto& m) { return m.rms_error; }},
    MetricRow{M::kMaxError, "max_error", "m", false, "max of e_r over [t0, T]",
              [](const auto& m) { return m.max_error; }},
    MetricRow{M::kFinalError, "final_error", "m", false, "e_r(T)",
              [](const auto& m) { return m.final_error; }},
    MetricRow{M::kArrivalTime, "arrival_time", "s", true, "first t with e_r < simulation.arrival_radius; null if never",
              [](const auto& m) { return m.arrival_time; }},
    MetricRow{M::kSettlingTime, "settling_time", "s", true,
              "smallest t_k after which e_r stays below the arrival radius; null if e_r(T) is not below it",
              [](const auto& m) { return m.settling_time; }},
    MetricRow{M::kOvershoot, "overshoot", "-", false,
              "stationary target only: max(0, max_t s(t) - D) / D, s the progress towards the target, D its distance",
              [](const auto& m) { return m.overshoot; }},
    MetricRow{M::kHeadingOvershoot, "heading_overshoot", "-", false,
              "overshoot of the heading past theta_f (stationary or line target), relative to |theta_f - phi(0)|",
              [](const auto& m) { return m.heading_overshoot; }},
    MetricRow{M::kRmsHeadingError, "rms_heading_error", "rad", false, "RMS of e_phi over [t0, T]",
              [](const auto& m) { return m.rms_heading_error; }},
    MetricRow{M::kSaturationFraction, "saturation_fraction", "-", false,
              "fraction of steps with |V_r,cmd| > V_max or |V_l,cmd| > V_max",
              [](const auto& m) { return m.saturation_fraction; }},
    MetricRow{M::kSaturationExcess, "saturation_excess", "V s", false,
              "integral of the commanded voltage beyond V_max, both wheels",
              [](const auto& m) { return m.saturation_excess; }},
    MetricRow{M::kControlEffort, "control_effort", "V^2 s", false, "integral of V_r^2 + V_l^2 dt",
              [](const auto& m) { return m.control_effort; }},
    MetricRow{M::kEnergy, "energy", "J", false, "integral of V_r i_r + V_l i_l dt (electrical energy drawn)",
              [](const auto& m) { return m.energy; }},
    MetricRow{M::kPeakSpeed, "peak_speed", "m/s", false, "max |v| over the run",
              [](const auto& m) { return m.peak_speed; }},
    MetricRow{M::kPeakYawRate, "peak_yaw_rate", "rad/s", false, "max |omega| over the run",
              [](const auto& m) { return m.peak_yaw_rate; }},
    MetricRow{M::kPeakTorque, "peak_torque", "N m", false, "max |N K_t i| over the run, both wheels",
              [](const auto& m) { return m.peak_torque; }},
    MetricRow{M::kPeakVoltage, "peak_voltage", "V", false, "max |V| applied over the run, both wheels",
              [](const auto& m) { return m.peak_voltage; }},
    MetricRow{M::kPeakCurrent, "peak_current", "A", false, "max |i| over the run, both wheels",
              [](const auto& m) { return m.peak_current; }});
  // clang-format on
  std::apply([&f](const auto&... row) { (f(row), ...); }, table);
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
