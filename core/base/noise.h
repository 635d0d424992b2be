// The measurement noise of a deployed controller (docs/MODEL.md section 6a).
//
// At every controller sample the controller reads x, y, phi, v and omega, each
// plus an independent Gaussian error of the deployment's standard deviation.
// The draws of one run come from one stream, seeded by `deployment.seed`:
// xoshiro256** (core/base/rng.h), six uniforms u_1..u_6 per sample, and the
// Box-Muller transform of each pair (u_{2j-1}, u_{2j}),
// @f[ n = \sqrt{-2 \ln(1 - u_{2j-1})}\,(\cos 2\pi u_{2j}, \sin 2\pi u_{2j}) @f]
// giving n_x, n_y (pair 1), n_phi, n_v (pair 2) and n_omega (pair 3; its
// second value is unused). ln is written out here and sin/cos are det::'s, so
// with sqrt (IEEE, exact) the draws are the same bits on every host, ISA, libm
// and thread count; the draws do not depend on the gains, so runs of different
// gains with the same seed see the same noise (common random numbers).
#pragma once

#include <cstdint>
#include <cstring>

#include "core/base/detmath.h"
#include "core/base/rng.h"

namespace ddtune {

namespace det {

/// ln x for a finite x > 0 given as a normal double, from IEEE operations only:
/// x = 2^e m with m in (sqrt(1/2), sqrt(2)], ln m = 2 atanh(s), s = (m - 1) / (m + 1),
/// |s| <= 0.172, by its series to s^25 (truncation below 1e-19 relative).
inline double log_normal_positive(double x) {
  std::uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  int e = static_cast<int>((bits >> 52) & 0x7ff) - 1023;
  bits = (bits & 0x000fffffffffffffULL) | (1023ULL << 52);
  double m;
  std::memcpy(&m, &bits, sizeof m);
  if (m > 1.41421356237309504880) {
    m *= 0.5;
    ++e;
  }
  const double f = m - 1.0;  // exact
  const double s = f / (2.0 + f);
  const double z = s * s;
  double p = 1.0 / 25;
  for (int k = 11; k >= 0; --k) p = 1.0 / (2 * k + 1) + z * p;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;  // ln 2 in 32 bits
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  const double de = static_cast<double>(e);
  return de * kLn2Hi + (2.0 * s * p + de * kLn2Lo);
}

}  // namespace det

/// Standard normal draws for the five readings, one set per controller sample.
class NoiseStream {
 public:
  explicit NoiseStream(std::uint64_t seed = 1) : rng_(seed) {}

  /// The next sample's draws n_x, n_y, n_phi, n_v, n_omega.
  void next(double n[5]) {
    double pair[6];
    for (int j = 0; j < 3; ++j) {
      const double u1 = 1.0 - rng_.uniform();  // (0, 1]: the log is finite
      const double u2 = rng_.uniform();
      const double r = std::sqrt(-2.0 * det::log_normal_positive(u1));
      double s, c;
      det::sincos(kTwoPi * u2, s, c);
      pair[2 * j] = r * c;
      pair[2 * j + 1] = r * s;
    }
    for (int i = 0; i < 5; ++i) n[i] = pair[i];
  }

 private:
  static constexpr double kTwoPi = 6.28318530717958647692;
  Rng rng_;
};

}  // namespace ddtune
