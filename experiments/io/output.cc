#include "experiments/io/output.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <ctime>

#include "cost/metric_table.h"
#include "experiments/config/config_error.h"
#include "experiments/config/safe_text.h"

namespace ddtune {

const char* const kTrajectoryColumns =
    "t,x,y,phi,v,omega,x_T,y_T,e_r,e_phi,V_r,V_l,V_r_cmd,V_l_cmd,tau_r,tau_l,i_r,i_l,z_r,z_l";

std::optional<long long> source_date_epoch() {
  const char* e = std::getenv("SOURCE_DATE_EPOCH");
  if (!e) return std::nullopt;
  const std::string s = e;
  // Decimal digits only (no sign, no spaces), at most 9999-12-31T23:59:59Z.
  const bool digits = !s.empty() && s.size() <= 12 && s.find_first_not_of("0123456789") == std::string::npos;
  const long long v = digits ? std::stoll(s) : -1;
  if (v < 0 || v > kMaxSourceDateEpoch)
    throw ConfigError("SOURCE_DATE_EPOCH", "must be whole seconds since 1970 up to " +
                                               std::to_string(kMaxSourceDateEpoch) + " (the year 9999), not \"" +
                                               printable(s.substr(0, 40)) + "\"");
  return v;
}

std::string utc_now(const char* format) {
  std::time_t t = std::time(nullptr);
  if (const auto v = source_date_epoch()) t = static_cast<std::time_t>(*v);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, format, &tm);
  return buf;
}

TrajectoryWriter::TrajectoryWriter(long output_every) : every_(output_every) {
  csv_ = kTrajectoryColumns;
  csv_ += '\n';
}

void TrajectoryWriter::put(double x, bool last) {
  // The rollout stops before a non-finite sample (core/rollout.h), so every
  // value here is finite; were one not, its cell is left empty, never inf or nan.
  if (std::isfinite(x)) {
    char buf[32];
    const auto res = std::to_chars(buf, buf + sizeof buf, x);
    csv_.append(buf, res.ptr);
  }
  csv_ += last ? '\n' : ',';
}

void TrajectoryWriter::operator()(const Sample<double>& s) {
  if (s.k % every_ != 0) return;
  const auto& X = s.X;
  const auto& u = s.u;
  for (double x : {s.t, X[kX], X[kY], X[kPhi], X[kV], X[kOmega], s.target.x, s.target.y, u.err.e_r, u.err.e_phi,
                   u.V_r, u.V_l, u.V_cmd_r, u.V_cmd_l, s.motor.tau_r, s.motor.tau_l, s.motor.i_r, s.motor.i_l})
    put(x);
  put(X[kZr]);
  put(X[kZl], true);
}

}  // namespace ddtune
