// Generated controller code and parameter files (`ddtune export`, docs/DEPLOY.md).
//
// generate_c_controller() writes a dependency-free C99 header and source (plain
// C99 and <math.h>: no allocation, no globals, the integrator state in a struct
// the caller owns) implementing the sampled controller of docs/MODEL.md section 6
// with the gains, limits and options as named constants. Every floating-point
// operation is the one core/model.h and core/rollout.h do, in the same order, so
// that the code compiled with FMA contraction off (-ffp-contract=off) gives
// ddtune's sampled-mode run bit for bit (tests/experiments/test_export.cc).
//
// The integrator: in ddtune's sampled mode z is a state of the RK4 integration
// whose rate is held over the period. The generated step advances it over the
// period dt in `z_steps * substeps` equal steps of the RK4 formula for a
// constant rate, z += (h/6)(r + 2(r + r) + r) with h = dt / z_steps / substeps:
// mathematically z += dt r, written as the simulator computes it.
#pragma once

#include <string>

#include "core/params.h"

namespace ddtune {

/// Everything the generated code depends on, and where it came from.
struct ControllerExport {
  std::string prefix = "ddtune_controller";  ///< C identifier prefix and file stem
  Gains gains;
  ControllerOptions options;  ///< gate radius, anti-windup, K_aw, integrator_init (mode/period ignored)
  double V_max = 12;
  double rate_hz = 1000;  ///< controller rate, 1 / period
  long z_steps = 1;       ///< simulation steps dt per period
  int substeps = 1;       ///< RK4 sub-steps per simulation step
  // Provenance, for the header comments (free text is sanitised).
  std::string version, date, robot, cost;
  /// The deployment the gains were tuned and checked for ("200 Hz, 5 ms latency,
  /// noise ..."), and a "FAIL: ..." line when they fail there; empty: none.
  std::string deployment, verdict;
};

struct GeneratedCode {
  std::string header, source;  ///< PREFIX.h, PREFIX.c
};

/// True for a C identifier prefix export accepts: [a-z_][a-z0-9_]{0,39}.
bool is_c_prefix(const std::string& prefix);
/// True for a ROS 2 node name or parameter-file key export accepts: "/**", or
/// [A-Za-z_][A-Za-z0-9_]* optionally preceded by namespaces "/ns/".
bool is_ros_node_name(const std::string& name);

/// The C99 controller (see the file comment).
GeneratedCode generate_c_controller(const ControllerExport& e);
/// The ROS 2 parameter file (`node: ros__parameters: ...`).
std::string ros2_params_yaml(const ControllerExport& e, const std::string& node_name);
/// The number as a C double literal that reads back to the same double
/// (shortest round-trip digits, always with a '.' or an exponent).
std::string c_double(double x);

}  // namespace ddtune
