// Bytes for a scenario, a tuning problem, a search space, tuner options and a
// tuning summary, so that another process of the same binary can run them
// and send results back: the MPI backend (tuner/mpi/) ships the evaluation
// seam's plans and a comparison's methods this way.
//
// Plain values travel as their bytes (the same binary on every rank, so the
// same layout); vectors and strings with their length first; a polyline
// target as its waypoints and speed, rebuilt by the same constructor, hence
// the same bits. A decoded value runs exactly as the original: decode(encode(x))
// encodes to the same bytes (tests/tuner/test_wire.cc). Every member of these
// structs is written: a member added to one of them must be added here too.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "core/scenario.h"
#include "cost/problem.h"
#include "tuner/eval/search_space.h"
#include "tuner/search/tuner.h"

namespace ddtune::wire {

static_assert(std::is_trivially_copyable_v<RobotParams> && std::is_trivially_copyable_v<MotorParams> &&
              std::is_trivially_copyable_v<ControllerOptions> && std::is_trivially_copyable_v<SimOptions>);
static_assert(std::is_trivially_copyable_v<Gains> && std::is_trivially_copyable_v<Metrics> &&
              std::is_trivially_copyable_v<RolloutStatus>);

class Writer {
 public:
  template <typename T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void put_string(const std::string& v) {
    put(static_cast<std::uint64_t>(v.size()));
    bytes_.insert(bytes_.end(), v.begin(), v.end());
  }
  template <typename T>
  void put_vector(const std::vector<T>& v) {
    put(static_cast<std::uint64_t>(v.size()));
    for (const T& x : v) put(x);
  }
  std::vector<char>& bytes() { return bytes_; }

 private:
  std::vector<char> bytes_;
};

class Reader {
 public:
  explicit Reader(const std::vector<char>& b) : b_(b) {}
  template <typename T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    if (pos_ + sizeof(T) > b_.size()) throw std::runtime_error("wire: truncated message");
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string get_string() {
    const auto n = get<std::uint64_t>();
    if (pos_ + n > b_.size()) throw std::runtime_error("wire: truncated message");
    std::string v(b_.data() + pos_, b_.data() + pos_ + n);
    pos_ += n;
    return v;
  }
  template <typename T>
  std::vector<T> get_vector() {
    std::vector<T> v(get<std::uint64_t>());
    for (T& x : v) x = get<T>();
    return v;
  }

 private:
  const std::vector<char>& b_;
  std::size_t pos_ = 0;
};

void put_scenario(Writer& w, const Scenario& s);
Scenario get_scenario(Reader& r);
void put_problem(Writer& w, const TuningProblem& p);
TuningProblem get_problem(Reader& r);
void put_space(Writer& w, const SearchSpace& s);
SearchSpace get_space(Reader& r);
/// The options without the monitor (progress and stop requests stay with the caller).
void put_options(Writer& w, const TunerOptions& o);
TunerOptions get_options(Reader& r);
void put_summary(Writer& w, const TuneSummary& t);
TuneSummary get_summary(Reader& r);

}  // namespace ddtune::wire
