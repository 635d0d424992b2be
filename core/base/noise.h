// The measurement noise of a deployed controller (docs/MODEL.md section 6a).
//
// At every controller sample the controller reads x, y, phi, v and omega, each
// plus an independent Gaussian error of the deployment's standard deviation.
// The draws of one run come from one stream, seeded by `deployment.seed`:
// xoshiro256** (core/base/rng.h), six uniforms u_1..u_6 per sample, and the
// Box-Muller transform of each pair (u_{2j-1}, u_{2j}),
// @f[ n = \sqrt{-2 \ln(1 - u_{2j-1})}\,(\cos 2\pi u_{2j}, \sin 2\pi u_{2j}) @f]
// giving n_x, n_y (pair 1), n_phi, n_v (pair 2) and n_omega (pair 3; its
// second value is unused). ln, sin and cos are det::'s (core/base/detmath.h), so
// with sqrt (IEEE, exact) the draws are the same bits on every host, ISA, libm
// and thread count; the draws do not depend on the gains, so runs of different
// gains with the same seed see the same noise (common random numbers).
#pragma once

#include <cstdint>

#include "core/base/detmath.h"
#include "core/base/rng.h"

namespace ddtune {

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
      const double r = std::sqrt(-2.0 * det::log(u1));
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
