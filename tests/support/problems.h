// Shared test fixture: a tuning problem of one scenario.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "cost/problem.h"

namespace ddtune::test {

inline TuningProblem one_scenario(const Scenario& sc, std::vector<CostTerm> terms, std::string name = "circle") {
  TuningProblem p;
  CostScenario cs;
  cs.name = std::move(name);
  cs.scenario = sc;
  cs.terms = std::move(terms);
  p.scenarios.push_back(cs);
  return p;
}

}  // namespace ddtune::test
