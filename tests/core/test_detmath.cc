// The deterministic elementary functions (core/base/detmath.h): error against libm
// over dense sweeps and at the awkward points, the special values, lanes equal
// to the scalar bit for bit, and the Jet derivatives.
#include <doctest/doctest.h>

#include <ceres/jet.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "core/base/detmath.h"
#include "core/base/rng.h"

using namespace ddtune;

namespace {

std::int64_t ordered(double x) {
  std::int64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b < 0 ? std::numeric_limits<std::int64_t>::min() - b : b;
}

/// Distance in units in the last place (0 for equal values, +0 and -0 equal).
double ulps(double a, double b) {
  if (a == b) return 0;
  const __int128 d = static_cast<__int128>(ordered(a)) - static_cast<__int128>(ordered(b));
  return static_cast<double>(d < 0 ? -d : d);
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// Deterministic test points: a dense grid on [-lim, lim] plus seeded uniform draws.
std::vector<double> points(double lim, int grid, int random, std::uint64_t seed) {
  std::vector<double> x;
  for (int i = 0; i <= grid; ++i) x.push_back(-lim + 2 * lim * i / grid);
  Rng rng(seed);
  for (int i = 0; i < random; ++i) x.push_back(-lim + 2 * lim * rng.uniform());
  return x;
}

}  // namespace

TEST_CASE("sin and cos stay within 1 ulp of libm for |x| <= 2^20 pi/2") {
  double worst_s = 0, worst_c = 0;
  for (const double lim : {1.0, 10.0, 1000.0, 1.6e6}) {
    for (double x : points(lim, 100000, 100000, 7)) {
      double s, c;
      det::sincos(x, s, c);
      worst_s = std::max(worst_s, ulps(s, std::sin(x)));
      worst_c = std::max(worst_c, ulps(c, std::cos(x)));
    }
  }
  // Near the multiples of pi/2 the libm value is correctly rounded and ours may
  // differ by one ulp; an error in the reduction or a kernel would show as many.
  CAPTURE(worst_s);
  CAPTURE(worst_c);
  CHECK(worst_s <= 1);
  CHECK(worst_c <= 1);
}

TEST_CASE("sin and cos at the awkward points") {
  const double pi = 3.14159265358979311600e+00;
  for (double x : {0.0, pi / 4, pi / 2, pi, 3 * pi / 2, 2 * pi, 1e-8, 1e-300, 4.9e-324, 1.0e5, 1.5e6}) {
    for (double sx : {x, -x}) {
      CAPTURE(sx);
      CHECK(ulps(det::sin(sx), std::sin(sx)) <= 1);
      CHECK(ulps(det::cos(sx), std::cos(sx)) <= 1);
    }
  }
  // sin keeps the sign of zero and tiny arguments are returned exactly.
  CHECK(std::signbit(det::sin(-0.0)));
  CHECK(same_bits(det::sin(1e-300), 1e-300));
  CHECK(det::cos(0.0) == 1.0);
  // Non-finite in, NaN out.
  CHECK(std::isnan(det::sin(HUGE_VAL)));
  CHECK(std::isnan(det::cos(-HUGE_VAL)));
  CHECK(std::isnan(det::sin(std::nan(""))));
}

TEST_CASE("beyond 2^20 pi/2 the error is bounded by |x| 2^-52 and results stay in [-1, 1]") {
  for (double x : {2e6, 1e9, 1e12, 1e15, 1e22, 1e300, 1.7e308}) {
    for (double sx : {x, -x}) {
      CAPTURE(sx);
      double s, c;
      det::sincos(sx, s, c);
      CHECK(std::fabs(s) <= 1.0);
      CHECK(std::fabs(c) <= 1.0);
      CHECK(std::fabs(s * s + c * c - 1.0) < 1e-15);
      if (std::fabs(sx) <= 1e12) {  // beyond, |x| 2^-52 exceeds 1 and says nothing
        CHECK(std::fabs(s - std::sin(sx)) <= std::fabs(sx) * 0x1p-52 + 1e-16);
        CHECK(std::fabs(c - std::cos(sx)) <= std::fabs(sx) * 0x1p-52 + 1e-16);
      }
    }
  }
}

TEST_CASE("atan2 stays within 1 ulp of libm") {
  double worst = 0;
  Rng rng(11);
  for (int i = 0; i < 400000; ++i) {
    // Magnitudes from 1e-12 to 1e12 and every quadrant.
    const double y = std::pow(10.0, -12 + 24 * rng.uniform()) * (rng.uniform() < 0.5 ? -1 : 1);
    const double x = std::pow(10.0, -12 + 24 * rng.uniform()) * (rng.uniform() < 0.5 ? -1 : 1);
    worst = std::max(worst, ulps(det::atan2(y, x), std::atan2(y, x)));
  }
  // A dense sweep of the angle on the unit circle, through the interval edges 7/16 and 11/16.
  for (int i = -200000; i <= 200000; ++i) {
    const double a = 3.14159265358979311600 * i / 200000;
    worst = std::max(worst, ulps(det::atan2(std::sin(a), std::cos(a)), std::atan2(std::sin(a), std::cos(a))));
    const double q = 0.4375 + 1e-9 * (i % 100), r = 0.6875 + 1e-9 * (i % 100);
    worst = std::max(worst, ulps(det::atan2(q, 1.0), std::atan2(q, 1.0)));
    worst = std::max(worst, ulps(det::atan2(r, 1.0), std::atan2(r, 1.0)));
  }
  CAPTURE(worst);
  CHECK(worst <= 1);
}

TEST_CASE("atan2 special values follow C99 Annex F") {
  const double inf = HUGE_VAL, pi = 3.14159265358979311600e+00;
  CHECK(same_bits(det::atan2(0.0, 0.0), 0.0));
  CHECK(same_bits(det::atan2(-0.0, 0.0), -0.0));
  CHECK(det::atan2(0.0, -0.0) == pi);
  CHECK(det::atan2(-0.0, -0.0) == -pi);
  CHECK(det::atan2(1.0, 0.0) == pi / 2);
  CHECK(det::atan2(-1.0, -0.0) == -pi / 2);
  CHECK(det::atan2(0.0, -1.0) == pi);
  CHECK(det::atan2(inf, inf) == std::atan2(inf, inf));
  CHECK(det::atan2(inf, -inf) == std::atan2(inf, -inf));
  CHECK(det::atan2(-inf, 1.0) == -pi / 2);
  CHECK(same_bits(det::atan2(1.0, inf), 0.0));
  CHECK(det::atan2(1.0, -inf) == pi);
  CHECK(std::isnan(det::atan2(std::nan(""), 0.0)));
  CHECK(std::isnan(det::atan2(0.0, std::nan(""))));
  // Near overflow (the scaled path) and in the subnormal range.
  CHECK(ulps(det::atan2(1e308, 1.5e308), std::atan2(1e308, 1.5e308)) <= 1);
  CHECK(ulps(det::atan2(1.7e308, 1.7e308), std::atan2(1.7e308, 1.7e308)) <= 1);
  CHECK(ulps(det::atan2(5e-324, 1e-320), std::atan2(5e-324, 1e-320)) <= 1);
}

TEST_CASE_TEMPLATE("every lane of a Vd gives the scalar's bits", V, Vd<2>, Vd<4>, Vd<8>) {
  constexpr int W = V::kLanes;
  const std::vector<double> x = points(50.0, 4000, 4000, 3);
  std::vector<double> y = points(3.0, 4000, 4000, 5);
  y.resize(x.size());
  bool all_same = true;
  for (std::size_t i = 0; i + W <= x.size(); i += W) {
    V vx, vy;
    for (int k = 0; k < W; ++k) {
      vx.set(k, x[i + k]);
      vy.set(k, y[i + k]);
    }
    V s, c;
    det::sincos(vx, s, c);
    const V a = det::atan2(vy, vx);
    for (int k = 0; k < W; ++k) {
      double ss, cc;
      det::sincos(x[i + k], ss, cc);
      all_same = all_same && same_bits(s[k], ss) && same_bits(c[k], cc) && same_bits(a[k], det::atan2(y[i + k], x[i + k]));
    }
  }
  CHECK(all_same);
}

TEST_CASE("Jets: values of the double functions, analytic derivatives") {
  using J = ceres::Jet<double, 2>;
  const J x(0.7, 0), y(-1.3, 1);
  const J s = det::sin(x), c = det::cos(x), a = det::atan2(y, x);
  CHECK(same_bits(s.a, det::sin(0.7)));
  CHECK(same_bits(c.a, det::cos(0.7)));
  CHECK(same_bits(a.a, det::atan2(-1.3, 0.7)));
  CHECK(s.v[0] == doctest::Approx(std::cos(0.7)).epsilon(1e-15));
  CHECK(c.v[0] == doctest::Approx(-std::sin(0.7)).epsilon(1e-15));
  // d atan2(y, x)/dx = -y / r^2, d/dy = x / r^2.
  const double r2 = 0.7 * 0.7 + 1.3 * 1.3;
  CHECK(a.v[0] == doctest::Approx(1.3 / r2).epsilon(1e-14));
  CHECK(a.v[1] == doctest::Approx(0.7 / r2).epsilon(1e-14));
}

namespace {

/// The error of `got` in ulps of the double nearest `ref` (a long-double value:
/// glibc's x87 functions, 64-bit significands, the same on every x86-64 host).
double ulp_error(double got, long double ref) {
  const double r = static_cast<double>(ref);
  if (got == r) return 0;
  const double ulp = std::nextafter(std::fabs(r), HUGE_VAL) - std::fabs(r);
  return static_cast<double>(std::fabs(static_cast<long double>(got) - ref) / ulp);
}

/// Positive doubles over every binade from `lo_exp` to `hi_exp` (seeded random
/// significands), plus the powers of two.
std::vector<double> binades(int lo_exp, int hi_exp, int per_binade, std::uint64_t seed) {
  std::vector<double> x;
  Rng rng(seed);
  for (int e = lo_exp; e <= hi_exp; ++e) {
    x.push_back(std::ldexp(1.0, e));
    for (int i = 0; i < per_binade; ++i) x.push_back(std::ldexp(1.0 + rng.uniform(), e));
  }
  return x;
}

}  // namespace

TEST_CASE("exp and 10^x are within 1 ulp over their whole range, subnormal results included") {
  double worst_e = 0, worst_t = 0;
  for (const double lim : {1e-6, 0.35, 1.0, 30.0, 700.0}) {
    for (double x : points(lim, 50000, 50000, 13)) {
      worst_e = std::max(worst_e, ulp_error(det::exp(x), std::exp(static_cast<long double>(x))));
      const double t = x * (308.0 / 709.0);
      worst_t = std::max(worst_t, ulp_error(det::exp10(t), std::pow(10.0L, static_cast<long double>(t))));
    }
  }
  // Near overflow and deep in the subnormal results.
  for (double x : {709.0, 709.78, 709.782712893383, -708.0, -720.0, -740.0, -745.0}) {
    CAPTURE(x);
    if (std::exp(static_cast<long double>(x)) >= 2.2250738585072014e-308L)
      CHECK(ulp_error(det::exp(x), std::exp(static_cast<long double>(x))) < 1);
    else  // a subnormal: rounded once, to an absolute error below the smallest subnormal
      CHECK(std::fabs(det::exp(x) - static_cast<double>(std::exp(static_cast<long double>(x)))) <= 4.9406564584124654e-324);
  }
  // 10^x near overflow and in the subnormal results.
  for (double t : {307.9, 308.2, 308.25, -307.6, -308.1, -310.5, -315.0, -320.2, -323.3}) {
    CAPTURE(t);
    const long double ref = std::pow(10.0L, static_cast<long double>(t));
    if (ref >= 2.2250738585072014e-308L)
      CHECK(ulp_error(det::exp10(t), ref) < 1);
    else
      CHECK(std::fabs(det::exp10(t) - static_cast<double>(ref)) <= 4.9406564584124654e-324);
  }
  MESSAGE("exp: worst " << worst_e << " ulp; 10^x: worst " << worst_t << " ulp");
  CHECK(worst_e < 1);
  CHECK(worst_t < 1);
}

TEST_CASE("log and log10 are within 1 ulp on every binade, subnormals included") {
  double worst_l = 0, worst_t = 0;
  for (double x : binades(-1074, 1023, 200, 17)) {
    worst_l = std::max(worst_l, ulp_error(det::log(x), std::log(static_cast<long double>(x))));
    worst_t = std::max(worst_t, ulp_error(det::log10(x), std::log10(static_cast<long double>(x))));
  }
  // Close to 1, where log x ~ x - 1 and the cancellation is worst.
  for (double x : points(1e-3, 20000, 20000, 19)) {
    worst_l = std::max(worst_l, ulp_error(det::log(1.0 + x), std::log(static_cast<long double>(1.0 + x))));
    worst_t = std::max(worst_t, ulp_error(det::log10(1.0 + x), std::log10(static_cast<long double>(1.0 + x))));
  }
  MESSAGE("log: worst " << worst_l << " ulp; log10: worst " << worst_t << " ulp");
  CHECK(worst_l < 1);
  CHECK(worst_t < 1);
}

TEST_CASE("exp, log, log10 and 10^x: powers of ten, special values, Jets") {
  for (int n = -22; n <= 22; ++n) {
    CAPTURE(n);
    const double p = std::strtod(("1e" + std::to_string(n)).c_str(), nullptr);  // correctly rounded
    CHECK(det::exp10(static_cast<double>(n)) == p);
    CHECK(det::log10(p) == n);
  }
  CHECK(det::exp(0.0) == 1.0);
  CHECK(det::log(1.0) == 0.0);
  CHECK(det::exp(-HUGE_VAL) == 0.0);
  CHECK(det::exp(HUGE_VAL) == HUGE_VAL);
  CHECK(det::exp(710.0) == HUGE_VAL);
  CHECK(det::exp(-746.0) == 0.0);
  CHECK(det::exp10(309.0) == HUGE_VAL);
  CHECK(det::exp10(-324.0) == 0.0);
  CHECK(std::isnan(det::exp(std::nan(""))));
  CHECK(std::isnan(det::exp10(std::nan(""))));
  for (double (*f)(const double&) : {&det::log<double>, &det::log10<double>}) {
    CHECK(f(0.0) == -HUGE_VAL);
    CHECK(f(-0.0) == -HUGE_VAL);
    CHECK(f(HUGE_VAL) == HUGE_VAL);
    CHECK(std::isnan(f(-1.0)));
    CHECK(std::isnan(f(-HUGE_VAL)));
    CHECK(std::isnan(f(std::nan(""))));
  }
  CHECK(det::log(4.9406564584124654e-324) == doctest::Approx(-744.4400719213812).epsilon(1e-15));
  using J = ceres::Jet<double, 1>;
  const J x(0.37, 0);
  CHECK(same_bits(det::exp(x).a, det::exp(0.37)));
  CHECK(same_bits(det::log(x).a, det::log(0.37)));
  CHECK(det::exp(x).v[0] == doctest::Approx(std::exp(0.37)).epsilon(1e-15));
  CHECK(det::log(x).v[0] == doctest::Approx(1 / 0.37).epsilon(1e-15));
  CHECK(det::log10(x).v[0] == doctest::Approx(1 / (0.37 * std::log(10.0))).epsilon(1e-15));
  CHECK(det::exp10(x).v[0] == doctest::Approx(std::log(10.0) * std::pow(10.0, 0.37)).epsilon(1e-15));
}
