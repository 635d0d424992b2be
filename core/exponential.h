// The inductive motor's fast subsystem, integrated exponentially
// (docs/MODEL.md section 8).
//
// With the inductive motor the states y = (v, omega, i_r, i_l) obey
// y' = A y + N(t, X): A is the linear part of plant_derivative in y (armature
// resistance and back-EMF, the torques' effect on v and omega, viscous
// friction), a constant of the plant; N holds the rest (the applied voltages,
// the cg offset's omega^2 and v omega terms, a current limit). The electrical
// time constant L_a / R_a (0.87 ms for the paper's motor) is as short as the
// step, and every change of the held voltage starts a current transient that
// moves v and omega within the step: classical RK4 needs about 12 sub-steps
// a millisecond to follow it to 1e-6 m. Cox and Matthews' exponential RK4
// (ETDRK4, J. Comput. Phys. 176, 430-455, 2002) integrates the linear part
// exactly and only N by RK4's stages:
//
//   a  = E2 y + H N1,            N1 = N(t,       y)
//   b  = E2 y + H N2,            N2 = N(t + h/2, a)
//   c  = E2 a + H (2 N3 - N1),   N3 = N(t + h/2, b)
//   y+ = E y + W1 N1 + W2 (N2 + N3) + W3 N4,   N4 = N(t + h, c)
//
// with E = e^(hA), E2 = e^(hA/2), H = (h/2) phi1(hA/2), W1 = h (phi1 - 3 phi2
// + 4 phi3), W2 = h (2 phi2 - 4 phi3), W3 = h (4 phi3 - phi2) at hA, and
// phi_k(Z) = sum_j Z^j / (j + k)!. For A = 0 these are RK4's weights. The
// other states (pose, integrators) take classical RK4 at the same stages.
//
// The weights are computed once a rollout, from A alone, in plain loops of
// +, -, * and / (the same bits on every host, no libm): the top row of the
// exponential of the augmented matrix [[Z, I, 0, 0], [0, 0, I, 0],
// [0, 0, 0, I], 0], which is (e^Z, phi1(Z), phi2(Z), phi3(Z)), by Taylor
// series at Z / 2^s (norm at most 1/2) and s doublings of the augmented
// matrix, then one doubling more from hA/2 to hA.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "core/base/scalar.h"

namespace ddtune {

/// The fast states.
inline constexpr int kFastStates = 4;

/// An N x N matrix of T (row-major): doubles in the rollout, Jets in the
/// identification's replay (tuner/identify), whose weights carry derivatives
/// in the plant's parameters.
template <std::size_t N, typename T = double>
using MatNT = std::array<std::array<T, N>, N>;
template <std::size_t N>
using MatN = MatNT<N, double>;
using Mat4 = MatN<kFastStates>;
using Mat2 = MatN<2>;

/// ETDRK4's weights for a step h (see the file comment).
template <std::size_t N, typename T = double>
struct ExponentialWeightsN {
  MatNT<N, T> E{}, E2{}, H{}, W1{}, W2{}, W3{};
};
using ExponentialWeights = ExponentialWeightsN<kFastStates>;

namespace detail {

template <std::size_t N, typename T>
inline MatNT<N, T> mat_mul(const MatNT<N, T>& a, const MatNT<N, T>& b) {
  MatNT<N, T> c{};
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t j = 0; j < N; ++j) {
      T s(0.0);
      for (std::size_t k = 0; k < N; ++k) s += a[i][k] * b[k][j];
      c[i][j] = s;
    }
  return c;
}

template <std::size_t N, typename T>
inline MatNT<N, T> mat_lin(double a, const MatNT<N, T>& x, double b, const MatNT<N, T>& y) {
  MatNT<N, T> c{};
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t j = 0; j < N; ++j) c[i][j] = a * x[i][j] + b * y[i][j];
  return c;
}

template <std::size_t N, typename T>
inline MatNT<N, T> mat_scale(double a, const MatNT<N, T>& x) {
  MatNT<N, T> c{};
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t j = 0; j < N; ++j) c[i][j] = a * x[i][j];
  return c;
}

template <std::size_t N, typename T>
inline MatNT<N, T> mat_identity() {
  MatNT<N, T> c{};
  for (std::size_t i = 0; i < N; ++i) c[i][i] = T(1.0);
  return c;
}

/// The top row (e^(tZ), t phi1(tZ), t^2 phi2(tZ), t^3 phi3(tZ)) of the
/// exponential of t times the augmented matrix.
template <std::size_t N, typename T>
struct AugmentedRow {
  MatNT<N, T> E, Q1, Q2, Q3;
};

/// The row at 2t from the row at t: the square of the augmented exponential,
/// whose lower block rows are (I, tI, t^2/2 I), (0, I, tI), (0, 0, I).
template <std::size_t N, typename T>
inline AugmentedRow<N, T> doubled(const AugmentedRow<N, T>& r, double t) {
  AugmentedRow<N, T> d;
  d.E = mat_mul(r.E, r.E);
  d.Q1 = mat_lin(1, mat_mul(r.E, r.Q1), 1, r.Q1);
  d.Q2 = mat_lin(1, mat_mul(r.E, r.Q2), 1, mat_lin(t, r.Q1, 1, r.Q2));
  d.Q3 = mat_lin(1, mat_mul(r.E, r.Q3), 1, mat_lin(0.5 * t * t, r.Q1, 1, mat_lin(t, r.Q2, 1, r.Q3)));
  return d;
}

}  // namespace detail

/// ETDRK4's weights for the linear part A over a step h. For Jets the
/// scaling (s) is chosen on the values, so the derivatives are those of the
/// same finite sums.
template <std::size_t N, typename T>
inline ExponentialWeightsN<N, T> exponential_weights(const MatNT<N, T>& A, double h) {
  using namespace detail;
  // Z = hA / 2, scaled by 2^-s to a 1-norm of at most 1/2.
  const MatNT<N, T> Z = mat_scale(0.5 * h, A);
  double norm = 0;
  for (std::size_t j = 0; j < N; ++j) {
    double col = 0;
    for (std::size_t i = 0; i < N; ++i) col += std::abs(value_of(Z[i][j]));
    norm = std::max(norm, col);
  }
  int s = 0;
  double t = 1;
  while (norm * t > 0.5 && s < 1000) {
    t *= 0.5;
    ++s;
  }
  const MatNT<N, T> Y = mat_scale(t, Z);
  // phi_k(Y) = sum_{j >= 0} Y^j / (j + k)!, 24 terms (the remainder is below
  // 1e-30 at norm 1/2); phi_0 is e^Y.
  MatNT<N, T> power = mat_identity<N, T>();
  MatNT<N, T> phi[4] = {{}, {}, {}, {}};
  double fact[28];
  fact[0] = 1;
  for (int j = 1; j < 28; ++j) fact[j] = fact[j - 1] * j;
  for (int j = 0; j < 24; ++j) {
    for (int k = 0; k < 4; ++k) phi[k] = mat_lin(1, phi[k], 1.0 / fact[j + k], power);
    power = mat_mul(power, Y);
  }
  AugmentedRow<N, T> row{phi[0], mat_scale(t, phi[1]), mat_scale(t * t, phi[2]), mat_scale(t * t * t, phi[3])};
  for (int i = 0; i < s; ++i, t *= 2) row = doubled(row, t);
  // t = 1: the row at Z = hA / 2; one more doubling gives hA, where Q_k = 2^k phi_k(hA).
  ExponentialWeightsN<N, T> w;
  w.E2 = row.E;
  w.H = mat_scale(0.5 * h, row.Q1);
  const AugmentedRow<N, T> full = doubled(row, 1.0);
  w.E = full.E;
  const MatNT<N, T> p1 = mat_scale(0.5, full.Q1), p2 = mat_scale(0.25, full.Q2), p3 = mat_scale(0.125, full.Q3);
  w.W1 = mat_scale(h, mat_lin(1, p1, 1, mat_lin(-3, p2, 4, p3)));
  w.W2 = mat_scale(h, mat_lin(2, p2, -4, p3));
  w.W3 = mat_scale(h, mat_lin(4, p3, -1, p2));
  return w;
}

}  // namespace ddtune
