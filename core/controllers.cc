#include "core/controllers.h"

namespace ddtune {

namespace {
Gains make_gains(double a, double b, double c, double d, double e, double f) {
  Gains g;
  g.K1 = a, g.K2 = b, g.K3 = c, g.K4 = d, g.KP_tau = e, g.KI_tau = f;
  return g;
}
}  // namespace

const std::vector<std::string>& control_law_names() {
  static const std::vector<std::string> n = {"nlpid", "kanayama", "samson", "fblin"};
  return n;
}

const char* control_law_name(ControlLaw law) {
  switch (law) {
    case ControlLaw::kNlpid: return "nlpid";
    case ControlLaw::kKanayama: return "kanayama";
    case ControlLaw::kSamson: return "samson";
    case ControlLaw::kFblin: return "fblin";
    default: return "invalid";
  }
}

ControlLaw control_law_from_name(const std::string& name) {
  const auto& n = control_law_names();
  for (std::size_t i = 0; i < n.size(); ++i)
    if (n[i] == name) return static_cast<ControlLaw>(i + 1);
  return ControlLaw::kInvalid;
}

std::vector<int> law_free_gains(ControlLaw law) {
  switch (law) {
    case ControlLaw::kKanayama: return {kK1, kK2, kK3, kKPtau, kKItau};
    case ControlLaw::kFblin: return {kK1, kK2, kK3};
    default: return {kK1, kK2, kK3, kK4, kKPtau, kKItau};
  }
}

Gains law_default_gains(ControlLaw law) {
  Gains g;
  switch (law) {
    case ControlLaw::kKanayama:  // K_x, K_y, K_theta, -, KP_tau, KI_tau
      g = make_gains(1.0, 2.0, 2.0, 1.0, 2.0, 5.0);
      break;
    case ControlLaw::kSamson:  // zeta, b, k_t, g_0, KP_tau, KI_tau
      g = make_gains(0.7, 2.0, 0.5, 0.5, 2.0, 5.0);
      break;
    case ControlLaw::kFblin:  // k_p, k_d, k_omega, -, -, -
      g = make_gains(1.0, 2.0, 10.0, 1.0, 1.0, 1.0);
      break;
    default:  // the paper's gains (experiments/robots/paper.json)
      g = make_gains(0.03, 6.0, 10.0, 0.1, 3.0, 0.7);
      break;
  }
  return g;
}

}  // namespace ddtune
