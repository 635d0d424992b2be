#include "core/base/detmath.h"
#include "tuner/eval/search_space.h"

#include <algorithm>
#include <cstdio>
#include <string>

namespace ddtune {
namespace {
double to_coord(const FreeGain& f, double g) {
  g = std::clamp(g, f.lower, f.upper);
  return f.scale == GainScale::kLog ? det::log10(g) : g;
}
}  // namespace

std::vector<double> SearchSpace::coordinates(const Gains& g) const {
  std::vector<double> x;
  for (const FreeGain& f : free) x.push_back(to_coord(f, g[f.index]));
  return x;
}

std::vector<double> SearchSpace::lower() const {
  std::vector<double> x;
  for (const FreeGain& f : free) x.push_back(to_coord(f, f.lower));
  return x;
}

std::vector<double> SearchSpace::upper() const {
  std::vector<double> x;
  for (const FreeGain& f : free) x.push_back(to_coord(f, f.upper));
  return x;
}

FreeGain default_free_gain(int index) {
  static constexpr double lo[] = {1e-3, 1e-2, 1e-2, 1e-3, 1e-2, 1e-3};
  static constexpr double hi[] = {10, 100, 100, 10, 1e3, 1e3};
  return {index, lo[index], hi[index], GainScale::kLog};
}

SearchSpace make_search_space(const Gains& start, const std::vector<int>& free) {
  SearchSpace s;
  s.start = start;
  if (free.empty()) {
    for (int i = 0; i < Gains::kSize; ++i) s.free.push_back(default_free_gain(i));
  } else {
    for (int i : free) s.free.push_back(default_free_gain(i));
  }
  return s;
}

std::vector<std::string> bound_warnings(const SearchSpace& s, const Gains& g) {
  std::vector<std::string> out;
  for (const FreeGain& f : s.free) {
    const double lo = to_coord(f, f.lower), hi = to_coord(f, f.upper), x = to_coord(f, g[f.index]);
    const bool at_lower = x - lo <= 0.02 * (hi - lo), at_upper = hi - x <= 0.02 * (hi - lo);
    if (!at_lower && !at_upper) continue;
    const std::string name = Gains::kNames[static_cast<std::size_t>(f.index)];
    const double bound = at_lower ? f.lower : f.upper;
    // Suggest a box one decade (log) or one box width (linear) wider on that side.
    const double wider = f.scale == GainScale::kLog ? (at_lower ? bound / 10 : bound * 10)
                                                    : (at_lower ? bound - (f.upper - f.lower) : bound + (f.upper - f.lower));
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "%s = %.4g is at its %s search bound %.4g: the best value may lie beyond it; try "
                  "\"tuning\": {\"bounds\": {\"%s\": [%.4g, %.4g]}}",
                  name.c_str(), g[f.index], at_lower ? "lower" : "upper", bound, name.c_str(),
                  at_lower ? wider : f.lower, at_lower ? f.upper : wider);
    out.emplace_back(buf);
  }
  return out;
}

std::optional<FieldError> validate(const SearchSpace& s) {
  if (s.free.empty()) return FieldError{{"tuning", "free"}, "must name at least one gain"};
  for (const FreeGain& f : s.free) {
    const std::vector<std::string> where = {"tuning", "bounds", Gains::kNames[static_cast<std::size_t>(f.index)]};
    if (!std::isfinite(f.lower) || !std::isfinite(f.upper) || !(f.lower < f.upper))
      return FieldError{where, "must be [lower, upper] with finite lower < upper"};
    if (f.scale == GainScale::kLog && !(f.lower > 0))
      return FieldError{where, "lower bound must be > 0 on a log scale"};
  }
  return std::nullopt;
}

}  // namespace ddtune
