#include "experiments/output.h"

#include "experiments/config.h"
#include "experiments/interrupt.h"
#include "experiments/output_set.h"
#include "experiments/safe_text.h"

#include "cost/metric_table.h"

#include <fcntl.h>
#include <cstdlib>
#include <ctime>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include <vector>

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

std::string format_double(double x) {
  if (!std::isfinite(x)) return "null";  // never inf or nan in a file; gnuplot skips it as not a number
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, res.ptr);
}

nlohmann::json metrics_to_json(const Metrics& m) {
  using nlohmann::json;
  // A number that is not finite (a metric of a diverged run, a sum that
  // overflowed) is written as null, like a metric that does not apply.
  json j;
  for_each_metric([&](const auto& row) {
    const std::optional<double> v = metric_as<double>(row.get(m));
    j[row.name] = v && std::isfinite(*v) ? json(*v) : json(nullptr);
  });
  j["diverged"] = m.diverged;
  return j;
}

namespace {

// Writes `content` to a new temporary file beside `path` and returns its name:
// `.NAME.tmp-XXXXXX` with a random suffix, created by mkstemp (O_CREAT | O_EXCL,
// so an existing file or a planted symbolic link is never opened or followed).
std::filesystem::path write_temp(const std::filesystem::path& path, const std::string& content) {
  std::string name = ".";  // appended, not "." + s + "...": GCC 12 -O3 flags that with a false -Wrestrict
  name += path.filename().string();
  name += ".tmp-XXXXXX";
  std::string tmpl = (path.parent_path() / name).string();
  const int fd = ::mkostemp(tmpl.data(), O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot create a temporary file for " + path.string() + ": " + std::strerror(errno));
  bool ok = ::fchmod(fd, 0644) == 0;
  for (std::size_t done = 0; ok && done < content.size();) {
    const ssize_t w = ::write(fd, content.data() + done, content.size() - done);
    if (w < 0 && errno == EINTR) continue;
    ok = w > 0;
    if (ok) done += static_cast<std::size_t>(w);
  }
  ok = ::close(fd) == 0 && ok;
  if (!ok) {
    ::unlink(tmpl.c_str());
    throw std::runtime_error("cannot write " + path.string());
  }
  return tmpl;
}

}  // namespace

void write_files_atomic(const std::vector<std::pair<std::filesystem::path, std::string>>& given) {
  // Below the folder of an open OutputSet, files go into its staging folder.
  std::vector<std::pair<std::filesystem::path, std::string>> files;
  for (const auto& [path, content] : given) files.emplace_back(OutputSet::staged(path), content);
  std::vector<std::filesystem::path> temps;
  std::vector<ExitCleanup> cleanup(files.size());  // a forced exit removes the temporaries
  std::error_code ec;
  try {
    for (const auto& [path, content] : files) {
      temps.push_back(write_temp(path, content));
      cleanup[temps.size() - 1].reset(temps.back().string());
    }
  } catch (...) {
    for (const auto& t : temps) std::filesystem::remove(t, ec);
    throw;
  }
  // All written: now rename. If one rename fails, undo the ones done and drop
  // the remaining temporaries, so a reader finds either every file or none new.
  for (std::size_t i = 0; i < files.size(); ++i) {
    std::filesystem::rename(temps[i], files[i].first, ec);
    if (ec) {
      const std::string what = "cannot rename " + temps[i].string() + " to " + files[i].first.string() + ": " +
                               ec.message();
      std::error_code ignore;
      for (std::size_t j = 0; j < i; ++j) std::filesystem::remove(files[j].first, ignore);
      for (std::size_t j = i; j < files.size(); ++j) std::filesystem::remove(temps[j], ignore);
      throw std::runtime_error(what);
    }
  }
}

void write_file_atomic(const std::filesystem::path& path, const std::string& content) {
  write_files_atomic({{path, content}});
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
