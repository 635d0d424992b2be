// Output files' content (docs/INTERFACE.md): metrics.json, trajectory.csv, and
// the dates they carry. Writing them (atomically, as one set) is output_set.h's.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/metrics.h"
#include "tuner/eval/result_json.h"
#include "experiments/config/safe_text.h"  // format_double, which every writer of numbers uses

namespace ddtune {

/// The current time in UTC formatted with strftime's `format`, or the time of
/// SOURCE_DATE_EPOCH (seconds since 1970) when that is set to a valid value,
/// so that dated outputs can be the same bytes on every run
/// (reproducible-builds.org's convention).
std::string utc_now(const char* format);

/// 9999-12-31T23:59:59Z in seconds since 1970.
inline constexpr long long kMaxSourceDateEpoch = 253402300799LL;
/// SOURCE_DATE_EPOCH if set; ConfigError at "SOURCE_DATE_EPOCH" unless it is
/// decimal seconds in [0, kMaxSourceDateEpoch]. main() checks it first.
std::optional<long long> source_date_epoch();

/// metrics.json's content is to_json(const Metrics&), tuner/eval/result_json.h.

/// Observer that renders trajectory.csv rows (docs/INTERFACE.md column order).
class TrajectoryWriter {
 public:
  explicit TrajectoryWriter(long output_every);
  void operator()(const Sample<double>& s);
  const std::string& csv() const { return csv_; }

 private:
  void put(double x, bool last = false);
  long every_;
  std::string csv_;
};

/// The column names of trajectory.csv, in order.
extern const char* const kTrajectoryColumns;

}  // namespace ddtune
