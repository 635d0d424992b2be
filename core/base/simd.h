// Lanes: W doubles processed together, for the batched rollout (core/batch_rollout.h).
//
// Vd<W> is a thin value type over a GCC/Clang vector extension
// (`__attribute__((vector_size))`): +, -, *, / and comparisons work lane by
// lane with IEEE double semantics, exactly as the same operation on one double
// does, so a lane of a batched computation has the same bits as the scalar
// computation written with the same operations in the same order. Why this and
// not the alternatives:
//  - GCC's <experimental/simd> (libstdc++ 12) is not usable with clang 14, with
//    which CI builds the sanitizer suite;
//  - Eigen arrays would do, but their expression templates may reorder nothing
//    yet give no control over masks and blends, which the model's switches need;
//  - raw intrinsics tie the code to one ISA. The vector extension compiles to
//    SSE2 on generic x86-64 and to AVX2/AVX-512 inside functions compiled for
//    those targets (function multi-versioning in core/batch_rollout.cc), with the
//    same results: no FMA is formed (the build uses -ffp-contract=off) and
//    IEEE +, -, *, /, sqrt are correctly rounded on every ISA.
//
// Masks (M<W>) hold all-ones or all-zeros per lane, as the comparisons return.
// The model's switches (limiter, heading gate, anti-windup) are written with
// `select` and `choose` (core/base/scalar.h), which take bool for double and Jets.
#pragma once

#include <cstdint>
#include <cstring>

#include "core/base/scalar.h"

// GCC notes that a function returning a 32- or 64-byte vector by value has
// another ABI with AVX than without; these functions are all inlined and never
// cross a translation unit compiled with other flags.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace ddtune {

// The vector types per lane count (a vector_size that depends on a template
// parameter is not accepted by every compiler, so each width is spelled out).
template <int W>
struct VecTypes;
template <>
struct VecTypes<2> {
  typedef double D __attribute__((vector_size(16)));
  typedef std::int64_t I __attribute__((vector_size(16)));
};
template <>
struct VecTypes<4> {
  typedef double D __attribute__((vector_size(32)));
  typedef std::int64_t I __attribute__((vector_size(32)));
};
template <>
struct VecTypes<8> {
  typedef double D __attribute__((vector_size(64)));
  typedef std::int64_t I __attribute__((vector_size(64)));
};

template <int W>
struct M {
  using V = typename VecTypes<W>::I;
  V m;
  friend DDTUNE_INLINE M operator&(const M& a, const M& b) { return {a.m & b.m}; }
  friend DDTUNE_INLINE M operator|(const M& a, const M& b) { return {a.m | b.m}; }
  friend DDTUNE_INLINE M operator!(const M& a) { return {~a.m}; }
  friend DDTUNE_INLINE M operator!=(const M& a, const M& b) { return {a.m ^ b.m}; }
  DDTUNE_INLINE bool operator[](int i) const { return m[i] != 0; }
};

template <int W>
DDTUNE_INLINE bool any(const M<W>& a) {
  std::int64_t r = 0;
  for (int i = 0; i < W; ++i) r |= a.m[i];
  return r != 0;
}
template <int W>
DDTUNE_INLINE bool all(const M<W>& a) {
  std::int64_t r = -1;
  for (int i = 0; i < W; ++i) r &= a.m[i];
  return r != 0;
}
DDTUNE_INLINE bool any(bool a) { return a; }
template <int W>
DDTUNE_INLINE M<W> mask_and(const M<W>& a, const M<W>& b) {
  return a & b;
}
template <int W>
DDTUNE_INLINE M<W> mask_or(const M<W>& a, const M<W>& b) {
  return a | b;
}
DDTUNE_INLINE bool all(bool a) { return a; }

template <int W>
struct Vd {
  using V = typename VecTypes<W>::D;
  using I = typename VecTypes<W>::I;
  static constexpr int kLanes = W;
  V v;

  Vd() = default;
  DDTUNE_INLINE Vd(double x) {  // NOLINT: broadcast, implicit like double -> Jet
    for (int i = 0; i < W; ++i) v[i] = x;
  }
  DDTUNE_INLINE explicit Vd(V x) : v(x) {}
  DDTUNE_INLINE double operator[](int i) const { return v[i]; }
  DDTUNE_INLINE void set(int i, double x) { v[i] = x; }

  DDTUNE_INLINE Vd& operator+=(const Vd& o) { v += o.v; return *this; }
  DDTUNE_INLINE Vd& operator-=(const Vd& o) { v -= o.v; return *this; }
  DDTUNE_INLINE Vd& operator*=(const Vd& o) { v *= o.v; return *this; }
  friend DDTUNE_INLINE Vd operator+(const Vd& a, const Vd& b) { return Vd(a.v + b.v); }
  friend DDTUNE_INLINE Vd operator-(const Vd& a, const Vd& b) { return Vd(a.v - b.v); }
  friend DDTUNE_INLINE Vd operator*(const Vd& a, const Vd& b) { return Vd(a.v * b.v); }
  friend DDTUNE_INLINE Vd operator/(const Vd& a, const Vd& b) { return Vd(a.v / b.v); }
  friend DDTUNE_INLINE Vd operator-(const Vd& a) { return Vd(-a.v); }
  friend DDTUNE_INLINE M<W> operator<(const Vd& a, const Vd& b) { return {a.v < b.v}; }
  friend DDTUNE_INLINE M<W> operator>(const Vd& a, const Vd& b) { return {a.v > b.v}; }
  friend DDTUNE_INLINE M<W> operator<=(const Vd& a, const Vd& b) { return {a.v <= b.v}; }
  friend DDTUNE_INLINE M<W> operator>=(const Vd& a, const Vd& b) { return {a.v >= b.v}; }
  friend DDTUNE_INLINE M<W> operator==(const Vd& a, const Vd& b) { return {a.v == b.v}; }
  friend DDTUNE_INLINE M<W> operator!=(const Vd& a, const Vd& b) { return {a.v != b.v}; }

  DDTUNE_INLINE I bits() const { return (I)v; }  // same-size vector cast: the bits
  static DDTUNE_INLINE Vd from_bits(I b) { return Vd((V)b); }
};

template <typename T>
struct is_lanes : std::false_type {};
template <int W>
struct is_lanes<Vd<W>> : std::true_type {};

/// The mask type of comparisons on T's values: bool for double and Jets.
template <typename T>
struct mask_of {
  using type = bool;
};
template <int W>
struct mask_of<Vd<W>> {
  using type = M<W>;
};
template <typename T>
using mask_t = typename mask_of<T>::type;

template <int W>
DDTUNE_INLINE Vd<W> value_of(const Vd<W>& x) {
  return x;
}

/// Lane-wise a where m, else b.
template <int W>
DDTUNE_INLINE Vd<W> select(const M<W>& m, const Vd<W>& a, const Vd<W>& b) {
  return Vd<W>::from_bits((m.m & a.bits()) | (~m.m & b.bits()));
}

/// m ? fa() : fb() per lane; calls only one of them when all lanes agree.
template <int W, typename F, typename G>
DDTUNE_INLINE auto choose(const M<W>& m, const F& fa, const G& fb) {
  if (all(m)) return fa();
  if (!any(m)) return fb();
  return select(m, fa(), fb());
}

template <int W>
DDTUNE_INLINE Vd<W> sqrt(const Vd<W>& x) {
  Vd<W> r;
  for (int i = 0; i < W; ++i) r.v[i] = __builtin_sqrt(x.v[i]);
  return r;
}

/// |x| by clearing the sign bit (exact; for -0 gives +0 like std::fabs).
template <int W>
DDTUNE_INLINE Vd<W> fabs_of(const Vd<W>& x) {
  return Vd<W>::from_bits(x.bits() & INT64_MAX);
}

/// Lanes whose sign bit is set (negative numbers, -0, NaNs with the sign bit).
template <int W>
DDTUNE_INLINE M<W> signbit_of(const Vd<W>& x) {
  return {x.bits() < 0};
}

/// Lanes where bit `b` of the representation is set.
template <int W>
DDTUNE_INLINE M<W> bit_set(const Vd<W>& x, int b) {
  const typename Vd<W>::I one = (x.bits() >> b) & 1;
  return {one != 0};
}

}  // namespace ddtune

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
