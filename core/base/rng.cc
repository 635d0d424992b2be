#include "core/base/rng.h"

#include <cmath>

#include "core/base/detmath.h"

namespace ddtune {

double Rng::normal() {
  // 1 - u is in (0, 1], so the log is finite.
  const double u1 = 1.0 - uniform();
  const double u2 = uniform();
  return std::sqrt(-2.0 * det::log(u1)) * det::cos(2.0 * M_PI * u2);
}

}  // namespace ddtune
