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
/// The same for a lambda, written `[&]() DDTUNE_LAMBDA_INLINE { ... }`. Required
/// for every lambda of the model and the loop: a batched rollout is compiled for
/// several ISAs (core/batch_rollout.cc), and a vector value returned from a call
/// that was not inlined would cross between code built for different ABIs.
#define DDTUNE_LAMBDA_INLINE __attribute__((always_inline))
#else
#define DDTUNE_INLINE inline
#define DDTUNE_LAMBDA_INLINE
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

// Switches written once for every scalar. A condition on values is a bool for
// double and Jets and a lane mask for Vd<W> (core/base/simd.h); `select` picks per
// lane, `choose` evaluates only the branch that is needed (both, then a blend,
// when the lanes of a Vd disagree). Both give every lane the bits that the
// scalar code gives.

/// a and b, a or b: bools for double and Jets, lane masks for Vd (core/base/simd.h).
DDTUNE_INLINE bool mask_and(bool a, bool b) { return a && b; }
DDTUNE_INLINE bool mask_or(bool a, bool b) { return a || b; }

/// m ? a : b.
template <typename T>
DDTUNE_INLINE T select(bool m, const T& a, const T& b) {
  return m ? a : b;
}

/// m ? fa() : fb(), calling only the function whose value is used.
template <typename F, typename G>
DDTUNE_INLINE auto choose(bool m, const F& fa, const G& fb) {
  return m ? fa() : fb();
}

/// |x| by clearing the sign bit (exact).
DDTUNE_INLINE double fabs_of(double x) { return std::fabs(x); }
/// Whether the sign bit of x is set.
DDTUNE_INLINE bool signbit_of(double x) { return std::signbit(x); }
/// Whether bit b of x's IEEE representation is set.
DDTUNE_INLINE bool bit_set(double x, int b) {
  static_assert(sizeof(double) == sizeof(long long));
  long long bits;
  __builtin_memcpy(&bits, &x, sizeof bits);
  return ((bits >> b) & 1) != 0;
}

/// sqrt(x) with a zero (not infinite) derivative at x = 0.
/// Used for e_r = |p_T - p|, which is exactly 0 when the robot sits on the target.
template <typename T>
DDTUNE_INLINE T safe_sqrt(const T& x) {
  using std::sqrt;
  return choose(value_of(x) <= 0.0, []() DDTUNE_LAMBDA_INLINE { return T(0.0); },
                [&]() DDTUNE_LAMBDA_INLINE { return T(sqrt(x)); });
}

/// |x|; for Jets the derivative at 0 is taken from the positive side.
template <typename T>
DDTUNE_INLINE T abs_of(const T& x) {
  return select(value_of(x) < 0.0, T(-x), x);
}

/// sign(x) * min(|x|, limit): the paper's voltage limiter (Eqs. 36-37).
/// Non-smooth: its derivative is 0 wherever the limit is active.
template <typename T, typename L>
DDTUNE_INLINE T limit_symmetric(const T& x, const L& limit) {
  return select(value_of(x) > limit, T(limit), select(value_of(x) < -limit, T(-limit), x));
}

}  // namespace ddtune
