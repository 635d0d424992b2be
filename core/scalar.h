// Scalar helpers that let one templated core run with double and with
// automatic-differentiation types (ceres::Jet) without core/ depending on Ceres.
//
// A Jet-like type is anything with a public member `a` holding its value; its
// math functions (sin, cos, atan2, sqrt, abs, ...) are found by argument-dependent
// lookup. Branches in the model compare values only, so a Jet takes the same path
// as the double run would.
#pragma once

#include <cmath>
#include <type_traits>

/// Forces inlining of the small functions of the RK4 stage (the compiler's
/// heuristics leave them as calls, which costs about a tenth of a step).
#if defined(__GNUC__)
#define DDTUNE_INLINE inline __attribute__((always_inline))
#else
#define DDTUNE_INLINE inline
#endif

namespace ddtune {

/// The plain value of a scalar: the number itself for arithmetic types, `.a` for Jets.
template <typename T>
constexpr double value_of(const T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    return static_cast<double>(x);
  } else {
    return x.a;
  }
}

/// sqrt(x) with a zero (not infinite) derivative at x = 0.
/// Used for e_r = |p_T - p|, which is exactly 0 when the robot sits on the target.
template <typename T>
T safe_sqrt(const T& x) {
  using std::sqrt;
  if (value_of(x) <= 0.0) return T(0.0);
  return sqrt(x);
}

/// |x|; for Jets the derivative at 0 is taken from the positive side.
template <typename T>
T abs_of(const T& x) {
  return value_of(x) < 0.0 ? T(-x) : x;
}

/// sign(x) * min(|x|, limit): the paper's voltage limiter (Eqs. 36-37).
/// Non-smooth: its derivative is 0 wherever the limit is active.
template <typename T>
T limit_symmetric(const T& x, double limit) {
  if (value_of(x) > limit) return T(limit);
  if (value_of(x) < -limit) return T(-limit);
  return x;
}

}  // namespace ddtune
