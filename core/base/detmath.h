// Deterministic sin, cos and atan2, written once for double and for lanes (Vd<W>).
//
// Why: the simulation's results must be the same bits on every machine and in
// every code path. libm's sin/cos/atan2 are not specified to the last bit and
// differ between library versions; a vectorised lane must also give exactly what
// the scalar core gives. These functions use only IEEE +, -, *, /, comparisons,
// blends and bit operations (no FMA: the build uses -ffp-contract=off), so a
// double and every lane of a Vd<W> compute the same bits on any x86-64 ISA and
// with any libm. Branch-free except one rare, lane-independent fix-up (below).
//
// Algorithms (the classical fdlibm ones, its published coefficients, rewritten
// branch-free):
//  - sin, cos: k = nearest integer to x 2/pi (by adding and subtracting 1.5 2^52),
//    r = x - k pi/2 by a three-stage Cody-Waite reduction with pi/2 split into
//    33-bit pieces (each k * piece is exact for |k| < 2^20) carried as a
//    double-double (r_hi, r_lo); then degree-13 (sin) and degree-14 (cos) minimax
//    kernels on |r| <= pi/4 and the quadrant k mod 4 read from the low bits of
//    the rounded sum.
//  - atan2: with num = min(|y|,|x|), den = max(|y|,|x|), atan(num/den) is
//    reduced around 0, 1/2 or 1 (atan(1/2) and pi/4 as hi + lo) to atan(tt) with
//    tt = (num - c den)/(den + c num), one division, an odd degree-21
//    polynomial, then the octant and quadrant corrections with pi/2 and pi as
//    hi + lo. The special points follow C99 Annex F: atan2(+-0, +0) = +-0,
//    atan2(+-0, -0) = +-pi, atan2(+-inf, +-inf) = +-pi/4 or +-3pi/4, NaN in, NaN out.
//
// Accuracy against glibc's libm (tests/core/test_detmath.cc, a dense sweep and the
// awkward points): sin and cos within 1 ulp for |x| <= 2^20 pi/2 (about 1.6e6 rad);
// atan2 within 1 ulp everywhere. Larger |x| is first reduced exactly modulo the
// double nearest 2 pi (std::fmod is exact, so this step is also the same bits
// everywhere): the absolute error is then at most about |x| 2^-52, and the result
// is finite and in [-1, 1] for every finite x; non-finite x gives NaN. The
// simulator's headings (phi = integral of omega) stay far below 1.6e6 rad.
//
// Jets (ceres::Jet or any type with members `a` and `v`): value from the double
// functions, derivative from the analytic formula, so a Jet run has exactly the
// values of the double run.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "core/base/scalar.h"
#include "core/base/simd.h"

namespace ddtune {
namespace det {
namespace detail {

// The argument bound below which the Cody-Waite reduction is exact to 1 ulp.
inline constexpr double kReduceMax = 1647099.3291652855;  // 2^20 pi/2
inline constexpr double kTwoPi = 6.28318530717958623200e+00;

// Exact reduction modulo the double nearest 2 pi, in the rare lanes beyond kReduceMax.
DDTUNE_INLINE double reduce_huge(double x) {
  return std::fabs(x) > kReduceMax && std::isfinite(x) ? std::fmod(x, kTwoPi) : x;
}
template <int W>
DDTUNE_INLINE Vd<W> reduce_huge(const Vd<W>& x) {
  if (!any(fabs_of(x) > Vd<W>(kReduceMax))) return x;
  Vd<W> r = x;
  for (int i = 0; i < W; ++i) r.set(i, reduce_huge(x[i]));
  return r;
}

// sin(x + y), cos(x + y) for |x + y| <= pi/4, y a tail below ulp(x)/2.
template <typename T>
DDTUNE_INLINE T kernel_sin(const T& x, const T& y) {
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const T z = x * x;
  const T v = z * x;
  const T r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
  return x - ((z * (0.5 * y - v * r) - y) - v * S1);
}
template <typename T>
DDTUNE_INLINE T kernel_cos(const T& x, const T& y) {
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const T z = x * x;
  const T r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
  const T hz = 0.5 * z;
  const T w = 1.0 - hz;
  return w + (((1.0 - w) - hz) + (z * r - x * y));
}

template <typename T>
DDTUNE_INLINE void sincos_value(const T& x_in, T& s, T& c) {
  constexpr double kInvPio2 = 6.36619772367581382433e-01, kRound = 6755399441055744.0;  // 1.5 2^52
  constexpr double P1 = 1.57079632673412561417e+00;
  constexpr double P2 = 6.07710050630396597660e-11, P2T = 2.02226624879595063154e-21;
  constexpr double P3 = 2.02226624871116645580e-21, P3T = 8.47842766036889956997e-32;
  const T x = reduce_huge(x_in);
  const T kr = x * kInvPio2 + kRound;  // k in the low mantissa bits
  const T k = kr - kRound;
  // Three Cody-Waite stages; r + (-w) carries x - k pi/2 to about 118 bits.
  T r = x - k * P1;  // exact
  T t = r;
  T w = k * P2;
  r = t - w;
  w = k * P2T - ((t - r) - w);
  t = r;
  w = k * P3;
  r = t - w;
  w = k * P3T - ((t - r) - w);
  const T hi = r - w;
  const T lo = (r - hi) - w;
  const T ks = kernel_sin(hi, lo), kc = kernel_cos(hi, lo);
  const auto odd = bit_set(kr, 0), two = bit_set(kr, 1);
  // Quadrant q = k mod 4: sin = (s, c, -s, -c)[q], cos = (c, -s, -c, s)[q].
  const T s0 = select(odd, kc, ks), c0 = select(odd, ks, kc);
  s = select(two, -s0, s0);
  c = select(two != odd, -c0, c0);
}

template <typename T>
DDTUNE_INLINE T atan2_value(const T& y, const T& x) {
  constexpr double kAtanHi0 = 4.63647609000806093515e-01, kAtanLo0 = 2.26987774529616870924e-17;
  constexpr double kAtanHi1 = 7.85398163397448278999e-01, kAtanLo1 = 3.06161699786838301793e-17;
  constexpr double kPio2Hi = 1.57079632679489655800e+00, kPio2Lo = 6.12323399573676603587e-17;
  constexpr double kPiHi = 3.1415926535897931160e+00, kPiLo = 1.2246467991473531772e-16;
  constexpr double a0 = 3.33333333333329318027e-01, a1 = -1.99999999998764832476e-01,
                   a2 = 1.42857142725034663711e-01, a3 = -1.11111104054623557880e-01,
                   a4 = 9.09088713343650656196e-02, a5 = -7.69187620504482999495e-02,
                   a6 = 6.66107313738753120669e-02, a7 = -5.83357013379057348645e-02,
                   a8 = 4.97687799461593236017e-02, a9 = -3.65315727442169155270e-02,
                   a10 = 1.62858201153657823623e-02;
  constexpr double kInf = HUGE_VAL;
  const T ax = fabs_of(x), ay = fabs_of(y);
  const auto swap = ay > ax;
  // num <= den, scaled by 2^-8 (exactly) when den is near overflow, so that
  // den + num and 2 den + num below stay finite.
  const T scale = select(select(swap, ay, ax) > T(1e300), T(0.00390625), T(1.0));
  const T num = select(swap, ax, ay) * scale, den = select(swap, ay, ax) * scale;
  const auto zero = mask_and(ax == T(0.0), ay == T(0.0));
  const auto inf = mask_and(ax == T(kInf), ay == T(kInf));
  // atan(num / den) = a_j + atan(tt) around a_j = 0 (q = num/den < 7/16), atan(1/2)
  // (q < 11/16) or pi/4, with tt = (num - c den) / (den + c num) formed from num
  // and den directly, so one division serves.
  const auto high = mask_and(num >= 0.6875 * den, !zero), mid = mask_and(num >= 0.4375 * den, !zero);
  const T N = select(high, num - den, select(mid, 2.0 * num - den, num));
  const T D = select(high, num + den, select(mid, 2.0 * den + num, den));
  const T tt = select(mask_or(zero, inf), T(0.0), N / D);
  const T ahi = select(high, T(kAtanHi1), select(mid, T(kAtanHi0), T(0.0)));
  const T alo = select(high, T(kAtanLo1), select(mid, T(kAtanLo0), T(0.0)));
  const T z = tt * tt;
  const T w = z * z;
  const T s1 = z * (a0 + w * (a2 + w * (a4 + w * (a6 + w * (a8 + w * a10)))));
  const T s2 = w * (a1 + w * (a3 + w * (a5 + w * (a7 + w * a9))));
  T a = ahi - ((tt * (s1 + s2) - alo) - tt);
  a = select(swap, kPio2Hi - (a - kPio2Lo), a);
  // x < 0 (or -0): pi - a; but on the y axis (x = -0, y != 0) the angle is +-pi/2 as for +0.
  const auto left = mask_and(signbit_of(x), !mask_and(ax == T(0.0), ay != T(0.0)));
  a = select(left, kPiHi - (a - kPiLo), a);
  return select(signbit_of(y), -a, a);
}

template <typename T>
constexpr bool is_value_v = std::is_arithmetic_v<T> || is_lanes<T>::value;

}  // namespace detail

/// sin x and cos x together (see the file comment for the error bounds).
template <typename T>
DDTUNE_INLINE void sincos(const T& x, T& s, T& c) {
  if constexpr (detail::is_value_v<T>) {
    detail::sincos_value(x, s, c);
  } else {  // a Jet: d sin = cos dx, d cos = -sin dx
    double sv, cv;
    detail::sincos_value(x.a, sv, cv);
    s = x;
    s.a = sv;
    s.v = cv * x.v;
    c = x;
    c.a = cv;
    c.v = -sv * x.v;
  }
}

template <typename T>
DDTUNE_INLINE T sin(const T& x) {
  T s, c;
  sincos(x, s, c);
  return s;
}

template <typename T>
DDTUNE_INLINE T cos(const T& x) {
  T s, c;
  sincos(x, s, c);
  return c;
}

/// The angle of (x, y) in [-pi, pi] (see the file comment).
template <typename T>
DDTUNE_INLINE T atan2(const T& y, const T& x) {
  if constexpr (detail::is_value_v<T>) {
    return detail::atan2_value(y, x);
  } else {  // a Jet: d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
    T r = y;
    r.a = detail::atan2_value(y.a, x.a);
    const double inv = 1.0 / (x.a * x.a + y.a * y.a);
    r.v = (inv * x.a) * y.v - (inv * y.a) * x.v;
    return r;
  }
}

}  // namespace det
}  // namespace ddtune
