// The mutation list (tests/mutation/mutants.json) is kept up to date as the
// code moves: every mutant's text must occur exactly once in its file, so a
// refactor that moves or rewrites a mutated line fails here, in CI, and the
// list is updated with it (tests/mutation/README.md).
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#ifndef DDTUNE_SOURCE_DIR
#error "DDTUNE_SOURCE_DIR is set by CMakeLists.txt for the tests"
#endif

namespace {

std::string mutation_slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t pos = 0; !what.empty() && (pos = text.find(what, pos)) != std::string::npos; pos += what.size()) ++n;
  return n;
}

}  // namespace

TEST_CASE("mutation list: every mutant's text occurs exactly once in its file, across core, cost, tuner and experiments") {
  // Inside a mutation run the tree is mutated on purpose: this check would
  // "kill" every mutant (tests/mutation/run.py sets the variable).
  if (std::getenv("DDTUNE_MUTATION_RUN")) return;
  const std::filesystem::path root = DDTUNE_SOURCE_DIR;
  const nlohmann::json list = nlohmann::json::parse(mutation_slurp(root / "tests/mutation/mutants.json"));
  const nlohmann::json& mutants = list.at("mutants");
  CHECK(mutants.size() >= 40);
  std::set<std::string> ids, folders;
  for (const auto& m : mutants) {
    const std::string id = m.at("id"), file = m.at("file"), find = m.at("find"), replace = m.at("replace");
    CAPTURE(id);
    CHECK(ids.insert(id).second);  // ids are unique
    CHECK(find != replace);
    const std::string text = mutation_slurp(root / file);
    REQUIRE_MESSAGE(!text.empty(), "no file " << file);
    CHECK(occurrences(text, find) == 1);
    folders.insert(file.substr(0, file.find('/')));
  }
  for (const char* f : {"core", "cost", "tuner", "experiments"}) {
    CAPTURE(f);
    CHECK(folders.count(f) == 1);
  }
}
