// The search space of a tuner: which of the six gains are free, their bounds,
// and the coordinates the optimiser sees (log10 of the gain by default: the
// paper's gains span 0.03 to 10).
#pragma once

#include <array>
#include <cmath>
#include <utility>
#include <optional>
#include <string>
#include <vector>

#include "core/base/detmath.h"
#include "core/params.h"

namespace ddtune {

enum class GainScale { kInvalid, kLog, kLinear };
template <>
struct EnumNames<GainScale> {
  static constexpr std::array<std::pair<GainScale, const char*>, 2> kEntries = {
      {{GainScale::kLog, "log"}, {GainScale::kLinear, "linear"}}};
};

struct FreeGain {
  int index;            ///< into GainsT (K1=0 .. KI_tau=5)
  double lower, upper;  ///< bounds in gain units, lower > 0 for kLog
  GainScale scale = GainScale::kLog;
  bool user_bounds = false;  ///< set by the configuration (auto keeps them)
};

struct SearchSpace {
  Gains start;                  ///< fixed gains, and the warm start of the free ones
  std::vector<FreeGain> free;

  int dim() const { return static_cast<int>(free.size()); }

  /// Gains at search coordinates x (dim() values); the fixed gains from `start`.
  template <typename T>
  GainsT<T> gains(const T* x) const {
    GainsT<T> g;
    for (int i = 0; i < Gains::kSize; ++i) g[i] = T(start[i]);
    for (std::size_t j = 0; j < free.size(); ++j)
      g[free[j].index] = free[j].scale == GainScale::kLog ? det::exp10(x[j]) : x[j];
    return g;
  }
  Gains gains(const std::vector<double>& x) const { return gains(x.data()); }

  /// Search coordinates of gains g, clamped into the bounds.
  std::vector<double> coordinates(const Gains& g) const;
  std::vector<double> lower() const;  ///< in search coordinates
  std::vector<double> upper() const;
};

/// Default bounds per gain (gain units): K1 [1e-3, 10], K2 [1e-2, 100], K3 [1e-2, 100],
/// K4 [1e-3, 10], KP_tau [1e-2, 1e3], KI_tau [1e-3, 1e3].
FreeGain default_free_gain(int index);

/// A space over the gains listed (all six if empty), with default bounds.
SearchSpace make_search_space(const Gains& start, const std::vector<int>& free = {});

/// One line per free gain within 2 % of the search box (in search coordinates)
/// of a bound, with a suggestion: the optimum may lie outside.
std::vector<std::string> bound_warnings(const SearchSpace& s, const Gains& g);

/// The first problem with a space (where, what), or nullopt.
std::optional<FieldError> validate(const SearchSpace& s);

}  // namespace ddtune
