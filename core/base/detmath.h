// Deterministic sin, cos and atan2, written once for double and for lanes (Vd<W>);
// exp, log, log10 and 10^x for double (and Jets).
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
#include <limits>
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

// ---- exp, log, log10 and 10^x (double only) ---------------------------------
//
// glibc picks an FMA version of exp, log and pow at run time where the CPU has
// one, and those differ from the plain versions in the last bit for about 1 in
// 1400 arguments (measured on glibc 2.36). These are the fdlibm algorithms, its
// published coefficients, with the same discipline as above.

DDTUNE_INLINE std::uint64_t bits_of(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}
DDTUNE_INLINE double from_bits(std::uint64_t b) {
  double x;
  std::memcpy(&x, &b, sizeof x);
  return x;
}

// y 2^k for y in [0.5, 2] and k in [-1077, 1024] (exp and 10^x give k in [-1075, 1024]), rounded once.
DDTUNE_INLINE double scale_by_power_of_two(double y, int k) {
  if (k > 1023) return y * from_bits(std::uint64_t{2046} << 52) * 2.0;
  if (k < -1021) return (y * from_bits(static_cast<std::uint64_t>(k + 54 + 1023) << 52)) * 5.5511151231257827e-17;  // 2^-54
  return y * from_bits(static_cast<std::uint64_t>(k + 1023) << 52);
}

// e^(hi - lo) for |hi - lo| <= 0.35 (fdlibm's e_exp kernel: a degree-10 rational
// approximation in r^2 written as c = r - r^2 P(r^2)).
DDTUNE_INLINE double exp_kernel(double hi, double lo) {
  constexpr double P1 = 1.66666666666666019037e-01, P2 = -2.77777777770155933842e-03,
                   P3 = 6.61375632143793436117e-05, P4 = -1.65339022054652515390e-06,
                   P5 = 4.13813679705723846039e-08;
  const double r = hi - lo;
  const double t = r * r;
  const double c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
  return 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
}

inline constexpr double kRound52 = 6755399441055744.0;  // 1.5 2^52: x + it - it rounds x to an integer
inline constexpr double kLn2Hi = 6.93147180369123816490e-01, kLn2Lo = 1.90821492927058770002e-10;
// log10(2) = hi + lo, hi with 40 significant bits (k hi is exact for |k| < 2^13).
inline constexpr double kLog10Of2Hi = 3.01029995663611771306e-01, kLog10Of2Lo = 3.69423907715893078616e-13;

DDTUNE_INLINE double exp_value(double x) {
  if (x != x) return x;
  if (x > 7.09782712893383973096e+02) return HUGE_VAL;
  if (x < -7.45133219101941108420e+02) return 0.0;
  constexpr double kInvLn2 = 1.44269504088896338700e+00;
  const double k = (x * kInvLn2 + kRound52) - kRound52;  // |k| <= 1075
  const double hi = x - k * kLn2Hi;                        // exact: k kLn2Hi has at most 43 bits
  const double lo = k * kLn2Lo;
  return scale_by_power_of_two(exp_kernel(hi, lo), static_cast<int>(k));
}

// x = 2^e m with m in [sqrt(2)/2, sqrt(2)); f = m - 1 (exact).
DDTUNE_INLINE void split_log_argument(double x, int& e, double& f) {
  e = 0;
  if (x < 2.2250738585072014e-308) {  // subnormal: make it normal first
    x *= 18014398509481984.0;         // 2^54
    e = -54;
  }
  const std::uint64_t b = bits_of(x);
  e += static_cast<int>(b >> 52) - 1023;
  double m = from_bits((b & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL);
  if (m > 1.4142135623730951) {
    m *= 0.5;
    e += 1;
  }
  f = m - 1.0;
}

// log(1 + f) - f + f^2/2 = s (f^2/2 + R(s^2)) with s = f / (2 + f) (fdlibm's e_log).
DDTUNE_INLINE double log1p_tail(double f, double hfsq) {
  constexpr double Lg1 = 6.666666666666735130e-01, Lg2 = 3.999999999940941908e-01,
                   Lg3 = 2.857142874366239149e-01, Lg4 = 2.222219843214978396e-01,
                   Lg5 = 1.818357216161805012e-01, Lg6 = 1.531383769920937332e-01,
                   Lg7 = 1.479819860511658591e-01;
  const double s = f / (2.0 + f);
  const double z = s * s;
  const double w = z * z;
  const double R = z * (Lg1 + w * (Lg3 + w * (Lg5 + w * Lg7))) + w * (Lg2 + w * (Lg4 + w * Lg6));
  return s * (hfsq + R);
}

// NaN, zero, negative and infinite arguments: the C99 Annex F values; false otherwise.
DDTUNE_INLINE bool log_special(double x, double& out) {
  if (x > 0 && x < HUGE_VAL) return false;
  out = x == 0 ? -HUGE_VAL : (x == HUGE_VAL ? x : std::numeric_limits<double>::quiet_NaN());
  return true;
}

DDTUNE_INLINE double log_value(double x) {
  double out;
  if (log_special(x, out)) return out;
  int e;
  double f;
  split_log_argument(x, e, f);
  const double dk = e;
  const double hfsq = 0.5 * f * f;
  return dk * kLn2Hi - ((hfsq - (log1p_tail(f, hfsq) + dk * kLn2Lo)) - f);
}

// 10^n for the integers n in [-22, 22], correctly rounded (the compiler rounds the literals).
inline constexpr double kPowersOfTen[45] = {
    1e-22, 1e-21, 1e-20, 1e-19, 1e-18, 1e-17, 1e-16, 1e-15, 1e-14, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9, 1e-8,
    1e-7,  1e-6,  1e-5,  1e-4,  1e-3,  1e-2,  1e-1,  1e0,   1e1,   1e2,   1e3,   1e4,   1e5,   1e6,  1e7,
    1e8,   1e9,   1e10,  1e11,  1e12,  1e13,  1e14,  1e15,  1e16,  1e17,  1e18,  1e19,  1e20,  1e21, 1e22};

// log10 x = e log10(2) + log(m) / ln 10, the last in two pieces (FreeBSD's e_log10
// split: hi keeps 32 bits, so hi ivln10hi is exact).
DDTUNE_INLINE double log10_value(double x) {
  double out;
  if (log_special(x, out)) return out;
  constexpr double kIvln10Hi = 4.34294481878168880939e-01, kIvln10Lo = 2.50829467116452752298e-11;
  int e;
  double f;
  split_log_argument(x, e, f);
  const double hfsq = 0.5 * f * f;
  const double r = log1p_tail(f, hfsq);
  const double hi = from_bits(bits_of(f - hfsq) & 0xffffffff00000000ULL);
  const double lo = ((f - hi) - hfsq) + r;
  const double y = e;
  const double y2 = y * kLog10Of2Hi;
  double val_hi = hi * kIvln10Hi;
  double val_lo = y * kLog10Of2Lo + (lo + hi) * kIvln10Lo + lo * kIvln10Hi;
  const double w = y2 + val_hi;
  val_lo += (y2 - w) + val_hi;
  val_hi = w;
  const double v = val_lo + val_hi;
  // An integer power of ten (as the double nearest it) gives its exponent exactly.
  const double n = (v + kRound52) - kRound52;
  if (n >= -22 && n <= 22 && x == kPowersOfTen[static_cast<int>(n) + 22]) return n;
  return v;
}

// a b = p + err exactly (Dekker's product with Veltkamp's split; no FMA).
DDTUNE_INLINE void two_product(double a, double b, double& p, double& err) {
  constexpr double kSplit = 134217729.0;  // 2^27 + 1
  const double ca = kSplit * a, cb = kSplit * b;
  const double ah = ca - (ca - a), al = a - ah;
  const double bh = cb - (cb - b), bl = b - bh;
  p = a * b;
  err = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
}

// 10^x: x = k log10(2) + r, 10^r = e^(r ln 10) with r ln 10 as a double-double.
DDTUNE_INLINE double exp10_value(double x) {
  if (x != x) return x;
  if (x > 308.25471555991675) return HUGE_VAL;
  if (x < -323.60724533877976) return 0.0;
  const double n = (x + kRound52) - kRound52;
  if (n == x && n >= -22 && n <= 22) return kPowersOfTen[static_cast<int>(n) + 22];
  constexpr double kLog2Of10 = 3.32192809488736218171e+00;
  constexpr double kLn10 = 2.30258509299404590109e+00, kLn10Lo = -2.1707562233822494e-16;
  const double k = (x * kLog2Of10 + kRound52) - kRound52;  // |k| <= 1075
  const double rh = x - k * kLog10Of2Hi;                    // exact: k kLog10Of2Hi has at most 51 bits
  const double rl = k * kLog10Of2Lo;
  const double r = rh - rl, r_tail = (rh - r) - rl;          // r + r_tail = x - k log10(2)
  double p, err;
  two_product(r, kLn10, p, err);
  err += r * kLn10Lo + r_tail * kLn10;
  const double hi = p + err, lo = (hi - p) - err;  // hi - lo = p + err
  return scale_by_power_of_two(exp_kernel(hi, lo), static_cast<int>(k));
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

/// e^x, log x, log10 x and 10^x within 1 ulp of the correctly rounded value
/// (tests/core/test_detmath.cc), C99 Annex F special values; log10 of the double
/// nearest 10^n (|n| <= 22) is n exactly and 10^n for such an integer n is the
/// double nearest it. A Jet takes the value of the double function and the
/// analytic derivative.
template <typename T>
DDTUNE_INLINE T exp(const T& x) {
  static_assert(!std::is_integral_v<T>, "det::exp of an integer: convert it to double first");
  if constexpr (std::is_arithmetic_v<T>) {
    return detail::exp_value(x);
  } else {
    T r = x;
    r.a = detail::exp_value(x.a);
    r.v = r.a * x.v;
    return r;
  }
}

template <typename T>
DDTUNE_INLINE T log(const T& x) {
  static_assert(!std::is_integral_v<T>, "det::log of an integer: convert it to double first");
  if constexpr (std::is_arithmetic_v<T>) {
    return detail::log_value(x);
  } else {
    T r = x;
    r.a = detail::log_value(x.a);
    r.v = x.v / x.a;
    return r;
  }
}

template <typename T>
DDTUNE_INLINE T log10(const T& x) {
  static_assert(!std::is_integral_v<T>, "det::log10 of an integer: convert it to double first");
  if constexpr (std::is_arithmetic_v<T>) {
    return detail::log10_value(x);
  } else {
    constexpr double kInvLn10 = 4.34294481903251827651e-01;
    T r = x;
    r.a = detail::log10_value(x.a);
    r.v = x.v * (kInvLn10 / x.a);
    return r;
  }
}

template <typename T>
DDTUNE_INLINE T exp10(const T& x) {
  static_assert(!std::is_integral_v<T>, "det::exp10 of an integer: convert it to double first");
  if constexpr (std::is_arithmetic_v<T>) {
    return detail::exp10_value(x);
  } else {
    constexpr double kLn10 = 2.30258509299404568402e+00;
    T r = x;
    r.a = detail::exp10_value(x.a);
    r.v = (kLn10 * r.a) * x.v;
    return r;
  }
}

}  // namespace det
}  // namespace ddtune
