#include "tuner/eval/journal.h"

#include <type_traits>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <random>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "tuner/eval/result_json.h"

namespace ddtune {

namespace {

constexpr long kFlushRecords = 64;
// A journal is read whole on resume: at most this many bytes (about 2 million
// records of a six-scenario problem).
constexpr long long kMaxJournalBytes = 512LL << 20;
// 2: FNV-1a 64 with its real offset basis (format 1 had a digit missing).
constexpr const char* kFormat = "2";
constexpr double kFlushSeconds = 0.5;

// FNV-1a 64: offset basis 14695981039346656037 (0xcbf29ce484222325), prime 1099511628211.
constexpr std::uint64_t kFnvBasis = 0xcbf29ce484222325ull;
std::uint64_t fnv1a(const std::string& s, std::uint64_t h = kFnvBasis) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string hex16(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

bool parse_hex16(const std::string& s, std::uint64_t& v) {
  if (s.size() != 16) return false;
  v = 0;
  for (char c : s) {
    int d;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
    else return false;
    v = v << 4 | static_cast<std::uint64_t>(d);
  }
  return true;
}

std::uint64_t bits(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}
double from_bits(std::uint64_t b) {
  double x;
  std::memcpy(&x, &b, sizeof x);
  return x;
}

std::array<std::uint64_t, 7> key_of(std::uint64_t problem, const Gains& g) {
  std::array<std::uint64_t, 7> k{};
  k[0] = problem;
  for (int i = 0; i < Gains::kSize; ++i) k[static_cast<std::size_t>(i) + 1] = bits(g[i]);
  return k;
}

void write_all(int fd, const std::string& s, const std::filesystem::path& file) {
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = ::write(fd, s.data() + done, s.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("cannot write the journal " + file.string() + ": " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
}

std::string header_line(const std::string& header) {
  std::string text = header;
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  return std::string("ddtune-journal ") + kFormat + " " + hex16(fnv1a(header)) + " " + text + "\n";
}

// The whole journal, read through a descriptor opened without following a link
// and without blocking, and only if it is a regular file (a FIFO or a device
// would hang or never end).
std::string read_journal_file(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT)
      throw JournalError("no journal " + file.string() + " to resume (run without --resume to start afresh)");
    if (errno == ELOOP) throw JournalError(file.string() + " is a symbolic link, not a journal; remove it");
    throw JournalError("cannot open the journal " + file.string() + ": " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw JournalError(file.string() + " is not a regular file, not a journal; remove it");
  }
  if (st.st_nlink != 1) {  // a hard link: resuming would append to (and cut) another name's file
    ::close(fd);
    throw JournalError(file.string() + " has other hard links, so it is not this folder's own journal; remove it");
  }
  if (st.st_size > kMaxJournalBytes) {
    ::close(fd);
    throw JournalError(file.string() + " is larger than " + std::to_string(kMaxJournalBytes >> 20) +
                       " MiB, the limit of a journal; run without --resume to start afresh");
  }
  std::string text;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw JournalError("cannot read the journal " + file.string() + ": " + std::strerror(err));
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return text;
}

}  // namespace

std::string format_journal_record(const JournalRecord& r) {
  std::string s = "r " + hex16(r.problem);
  for (std::uint64_t g : r.gains) s += " " + hex16(g);
  s += " " + std::to_string(r.values.size());
  for (double v : r.values) s += " " + hex16(bits(v));
  return s + " " + hex16(fnv1a(s)) + "\n";
}

std::optional<JournalRecord> parse_journal_record(const std::string& line_in) {
  std::string line = line_in;
  if (!line.empty() && line.back() == '\n') line.pop_back();
  if (line.size() < 18 || line.compare(0, 2, "r ") != 0) return std::nullopt;
  const std::size_t sp = line.rfind(' ');
  std::uint64_t sum;
  if (!parse_hex16(line.substr(sp + 1), sum) || fnv1a(line.substr(0, sp)) != sum) return std::nullopt;
  std::istringstream in(line.substr(2, sp - 2));
  std::string tok;
  JournalRecord r;
  if (!(in >> tok) || !parse_hex16(tok, r.problem)) return std::nullopt;
  for (std::uint64_t& g : r.gains)
    if (!(in >> tok) || !parse_hex16(tok, g)) return std::nullopt;
  long n = -1;
  if (!(in >> n) || n < 0 || n > (1L << 24)) return std::nullopt;
  for (long i = 0; i < n; ++i) {
    std::uint64_t v;
    if (!(in >> tok) || !parse_hex16(tok, v)) return std::nullopt;
    r.values.push_back(from_bits(v));
  }
  if (in >> tok) return std::nullopt;
  return r;
}

std::size_t Journal::KeyHash::operator()(const std::array<std::uint64_t, 7>& k) const {
  std::uint64_t h = kFnvBasis;
  for (std::uint64_t v : k) h = (h ^ v) * 1099511628211ull;
  return static_cast<std::size_t>(h ^ (h >> 29));
}

Journal::Journal(std::filesystem::path file, const std::string& header, bool resume)
    : file_(std::move(file)), last_flush_(std::chrono::steady_clock::now()) {
  const std::string head = header_line(header);
  if (resume) {
    const std::string text = read_journal_file(file_);
    const std::size_t eol = text.find('\n');
    const std::string line = text.substr(0, eol);
    if (line.rfind("ddtune-journal ", 0) != 0) throw JournalError(file_.string() + " is not a ddtune journal");
    if (eol == std::string::npos || line + "\n" != head) {
      std::istringstream h(line);
      std::string magic, format, hash;
      h >> magic >> format >> hash;
      std::uint64_t given = 0;
      const std::string mine = hex16(fnv1a(header));
      std::string why;
      if (format != kFormat) why = "journal format " + format + ", this version writes " + kFormat;
      else if (eol == std::string::npos || !parse_hex16(hash, given)) why = "its first line is damaged or cut short";
      else if (hash != mine) why = "header " + hash + ", this run " + mine;
      else why = "the header's text differs from this run's, with the same hash " + hash;
      throw JournalError("the journal " + file_.string() + " is from another config, command, options or version (" +
                         why + "); run without --resume to start afresh");
    }
    std::uintmax_t good = head.size();
    std::size_t pos = head.size();
    while (pos < text.size()) {
      const std::size_t end = text.find('\n', pos);
      const bool complete = end != std::string::npos;  // a last line without its newline is torn
      const std::size_t next = complete ? end + 1 : text.size();
      const auto r = complete ? parse_journal_record(text.substr(pos, end - pos)) : std::nullopt;
      pos = next;
      if (!r) {
        ++ignored_;
        continue;
      }
      std::array<std::uint64_t, 7> k{};
      k[0] = r->problem;
      for (std::size_t i = 0; i < 6; ++i) k[i + 1] = r->gains[i];
      if (map_.emplace(k, r->values).second) order_.push_back(k);
      ++preloaded_;
      good = pos;
    }
    // Cut a torn tail so that appended records start on a line of their own.
    std::filesystem::resize_file(file_, good);
    fd_ = ::open(file_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC | O_NOFOLLOW);
  } else {
    std::error_code ec;
    if (std::filesystem::is_directory(std::filesystem::symlink_status(file_, ec)))
      throw JournalError(file_.string() + " is a folder, where the journal goes; remove or rename it");
    ::unlink(file_.c_str());  // a new file, never through a planted link
    fd_ = ::open(file_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd_ >= 0) {
      write_all(fd_, head, file_);
      ::fsync(fd_);
    }
  }
  if (fd_ < 0) throw std::runtime_error("cannot open the journal " + file_.string() + ": " + std::strerror(errno));
}

Journal::~Journal() {
  try {
    std::lock_guard<std::mutex> lock(mu_);
    flush_locked();
  } catch (...) {
  }
  if (fd_ >= 0) ::close(fd_);
}

bool Journal::lookup(std::uint64_t problem, const Gains& g, std::vector<double>& values) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = map_.find(key_of(problem, g));
  if (it == map_.end()) return false;
  for (double v : it->second)
    if (!std::isfinite(v)) {
      map_.erase(it);
      ++refused_;
      return false;
    }
  values = it->second;
  ++hits_;
  return true;
}

void Journal::insert(std::uint64_t problem, const Gains& g, const std::vector<double>& values) {
  JournalRecord r;
  r.problem = problem;
  for (int i = 0; i < Gains::kSize; ++i) r.gains[static_cast<std::size_t>(i)] = bits(g[i]);
  r.values = values;
  const std::string line = format_journal_record(r);
  std::lock_guard<std::mutex> lock(mu_);
  if (!map_.emplace(key_of(problem, g), values).second) return;
  buffer_ += line;
  ++buffered_;
  ++appended_;
  const auto now = std::chrono::steady_clock::now();
  if (buffered_ >= kFlushRecords || std::chrono::duration<double>(now - last_flush_).count() >= kFlushSeconds)
    flush_locked();
}

void Journal::refuse(std::uint64_t problem, const Gains& g) {
  std::lock_guard<std::mutex> lock(mu_);
  if (map_.erase(key_of(problem, g))) ++refused_;
}

void Journal::verify_once(std::uint64_t problem, int count,
                          const std::function<bool(const Gains&, const std::vector<double>&)>& agrees) {
  std::lock_guard<std::mutex> verifying(verify_mu_);  // the others wait: nothing of `problem` is replayed before
  if (std::find(verified_.begin(), verified_.end(), problem) != verified_.end()) return;
  verified_.push_back(problem);
  std::vector<std::pair<Gains, std::vector<double>>> sample;
  long total = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<const std::array<std::uint64_t, 7>*> mine;
    for (const auto& k : order_)
      if (k[0] == problem && map_.count(k)) mine.push_back(&k);
    total = static_cast<long>(mine.size());
    const std::size_t n = std::min(mine.size(), static_cast<std::size_t>(std::max(count, 0)));
    for (std::size_t i = 0; i < n; ++i) {  // evenly spread, the first and the last included
      const auto& k = *mine[n == 1 ? 0 : i * (mine.size() - 1) / (n - 1)];
      Gains g;
      for (int j = 0; j < Gains::kSize; ++j) g[j] = from_bits(k[static_cast<std::size_t>(j) + 1]);
      sample.emplace_back(g, map_.at(k));
    }
  }
  long disagree = 0;
  for (const auto& [g, values] : sample) disagree += agrees(g, values) ? 0 : 1;
  if (!disagree) return;
  long dropped = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto it = map_.begin(); it != map_.end();)
      if (it->first[0] == problem) {
        it = map_.erase(it);
        ++dropped;
      } else {
        ++it;
      }
    refused_ += dropped;
  }
  std::fprintf(stderr, "journal: %ld of %zu sampled records disagree with a re-evaluation (edited, or written by "
                       "another build): none of its %ld records of this problem is replayed\n",
               disagree, sample.size(), total);
}

bool Journal::should_verify(std::uint64_t problem, double cost, double violation) {
  std::lock_guard<std::mutex> lock(mu_);
  if (random_state_ == 0) random_state_ = (static_cast<std::uint64_t>(std::random_device{}()) << 32 | std::random_device{}()) | 1;
  auto [it, first] = lowest_.try_emplace(problem, cost, violation);
  bool low = first;
  if (cost < it->second.first) it->second.first = cost, low = true;
  if (violation < it->second.second) it->second.second = violation, low = true;
  random_state_ ^= random_state_ << 13;  // xorshift64: unpredictable from the seed, not from the file
  random_state_ ^= random_state_ >> 7;
  random_state_ ^= random_state_ << 17;
  return low || random_state_ % kRandomCheck == 0;
}

void Journal::mark_tampered() {
  std::lock_guard<std::mutex> lock(mu_);
  tampered_ = true;
}

bool Journal::tampered() const {
  std::lock_guard<std::mutex> lock(mu_);
  return tampered_;
}

long Journal::refused() const {
  std::lock_guard<std::mutex> lock(mu_);
  return refused_;
}

void Journal::flush() {
  std::lock_guard<std::mutex> lock(mu_);
  flush_locked();
}

void Journal::flush_locked() {
  last_flush_ = std::chrono::steady_clock::now();
  if (buffer_.empty()) return;
  write_all(fd_, buffer_, file_);
  ::fdatasync(fd_);
  buffer_.clear();
  buffered_ = 0;
}

long Journal::hits() const {
  std::lock_guard<std::mutex> lock(mu_);
  return hits_;
}
long Journal::appended() const {
  std::lock_guard<std::mutex> lock(mu_);
  return appended_;
}

std::uint64_t space_fingerprint(const SearchSpace& s, std::uint64_t tag) {
  std::string t = hex16(tag);
  for (int i = 0; i < Gains::kSize; ++i) t += "," + hex16(bits(s.start[i]));
  for (const FreeGain& f : s.free)
    t += ";" + std::to_string(f.index) + "," + hex16(bits(f.lower)) + "," + hex16(bits(f.upper)) + "," +
         std::to_string(static_cast<int>(f.scale));
  return fnv1a(t);
}

bool journal_lookup(Journal* j, std::uint64_t key, const double* x, int n, std::vector<double>& values) {
  if (!j) return false;
  Gains g;
  for (int i = 0; i < n && i < Gains::kSize; ++i) g[i] = x[i];
  return j->lookup(key, g, values);
}

void journal_insert(Journal* j, std::uint64_t key, const double* x, int n, const std::vector<double>& values) {
  if (!j) return;
  Gains g;
  for (int i = 0; i < n && i < Gains::kSize; ++i) g[i] = x[i];
  j->insert(key, g, values);
}

std::uint64_t problem_fingerprint(const TuningProblem& p) {
  std::string s;
  auto num = [&](double x) { s += hex16(bits(x)) + ","; };
  for (const CostScenario& cs : p.scenarios) {
    const Scenario& sc = cs.scenario;
    s += cs.name + "|";
    num(cs.weight);
    for (const CostTerm& t : cs.terms) {
      num(static_cast<double>(t.metric));
      num(t.weight);
      num(t.scale);
    }
    // Every stored field of every parameter struct, from the field tables: a
    // field added to a table is in the fingerprint without anyone listing it.
    auto fields = [&](const auto& x) {
      using S = std::decay_t<decltype(x)>;
      for (const FieldGroup<S>& g : field_table<S>())
        for (const Field<S>& f : g.fields) {
          if (!f.stored()) continue;
          s += std::string(f.name) + "=";
          if (f.get_list) {
            for (double v : f.get_list(x)) num(v);
          } else if (f.get_seed) {
            s += hex16(f.get_seed(x)) + ",";
          } else {
            num(f.get(x));
          }
        }
    };
    fields(sc.robot);
    fields(sc.motor);
    fields(sc.controller);
    fields(sc.sim);
    fields(sc.sim.initial_state);
    if (sc.deployment) fields(*sc.deployment);
    else s += "no deployment|";
    s += to_json(sc.target).dump() + "|";
  }
  for (const Constraint& c : p.constraints) {
    num(static_cast<double>(c.metric));
    num(c.max);
    num(c.scenario);
  }
  num(p.divergence_penalty);
  num(p.residual_period);
  for (int k : p.sample_of) num(k);
  num(p.samples);
  num(static_cast<double>(p.robust.kind));
  num(p.robust.alpha);
  return fnv1a(s);
}

Evaluation<double> journaled_evaluate(const EvalContext& ctx, const TuningProblem& p, const Gains& g) {
  if (!ctx.journal) return evaluate(p, g, ctx.chunks);
  return journaled_evaluate(ctx, p, problem_fingerprint(p), g);
}

namespace {

// Records of evaluations re-evaluated before the first replay of a problem.
constexpr int kVerifiedSample = 8;

// An evaluation as a journal record: cost, diverged, scenario costs, constraints.
std::vector<double> evaluation_record(const Evaluation<double>& e) {
  std::vector<double> v;
  v.push_back(e.cost);
  v.push_back(e.diverged ? 1.0 : 0.0);
  v.insert(v.end(), e.scenario_cost.begin(), e.scenario_cost.end());
  v.insert(v.end(), e.constraints.begin(), e.constraints.end());
  return v;
}

// What evaluate() can produce for p: the record's length, a cost and scenario
// costs >= 0 (every term is a weight times a metric >= 0), diverged 0 or 1,
// constraints metric / max - 1 >= -1; all finite (Journal::lookup).
bool plausible_evaluation_record(const TuningProblem& p, const std::vector<double>& v) {
  const std::size_t ns = p.scenarios.size();
  if (v.size() != 2 + ns + constraint_count(p)) return false;
  if (!(v[0] >= 0) || (v[1] != 0 && v[1] != 1)) return false;
  for (std::size_t i = 2; i < 2 + ns; ++i)
    if (!(v[i] >= 0)) return false;
  for (std::size_t i = 2 + ns; i < v.size(); ++i)
    if (!(v[i] >= -1)) return false;
  return true;
}

}  // namespace

std::optional<Evaluation<double>> journal_lookup_evaluation(const EvalContext& ctx, const TuningProblem& p,
                                                            std::uint64_t fingerprint, const Gains& g) {
  Journal* j = ctx.journal;
  if (!j) return std::nullopt;
  j->verify_once(fingerprint, kVerifiedSample, [&](const Gains& at, const std::vector<double>& stored) {
    const std::vector<double> now = evaluation_record(evaluate(p, at, ctx.chunks));
    return now.size() == stored.size() && std::memcmp(now.data(), stored.data(), now.size() * sizeof(double)) == 0;
  });
  std::vector<double> v;
  const std::size_t ns = p.scenarios.size();
  if (!j->lookup(fingerprint, g, v)) return std::nullopt;
  if (!plausible_evaluation_record(p, v)) {
    j->refuse(fingerprint, g);
    return std::nullopt;
  }
  double violation = -1;
  for (std::size_t i = 2 + ns; i < v.size(); ++i) violation = std::max(violation, v[i]);
  if (j->should_verify(fingerprint, v[0], violation)) {
    Evaluation<double> now = evaluate(p, g, ctx.chunks);
    const std::vector<double> r = evaluation_record(now);
    if (r.size() != v.size() || std::memcmp(r.data(), v.data(), r.size() * sizeof(double)) != 0) {
      j->mark_tampered();
      j->refuse(fingerprint, g);
      return now;  // the search goes on with the true value; the outputs are not published
    }
  }
  Evaluation<double> e;
  e.cost = v[0];
  e.diverged = v[1] != 0;
  e.scenario_cost.assign(v.begin() + 2, v.begin() + 2 + static_cast<long>(ns));
  e.constraints.assign(v.begin() + 2 + static_cast<long>(ns), v.end());
  return e;
}

void journal_insert_evaluation(Journal* j, std::uint64_t fingerprint, const Gains& g, const Evaluation<double>& e) {
  if (!j) return;
  j->insert(fingerprint, g, evaluation_record(e));
}

Evaluation<double> journaled_evaluate(const EvalContext& ctx, const TuningProblem& p, std::uint64_t fingerprint,
                                      const Gains& g) {
  if (!ctx.journal) return evaluate(p, g, ctx.chunks);
  if (auto hit = journal_lookup_evaluation(ctx, p, fingerprint, g)) return std::move(*hit);
  Evaluation<double> e = evaluate(p, g, ctx.chunks);
  journal_insert_evaluation(ctx.journal, fingerprint, g, e);
  return e;
}

}  // namespace ddtune
