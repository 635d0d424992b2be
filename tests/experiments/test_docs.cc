// The documentation against the tree: README.md and docs/*.md quote tables of
// results/README.md (which `reproduce` regenerates) between the markers
//   <!-- copied from results/README.md -->  ...  <!-- end of copy -->
// and each quoted block must still be there, line for line, so that a run of
// `reproduce` that changes a number fails here until the copy is updated. Every
// relative link and image must name a file of the tree, and .ci/run must run
// the README's test command.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#ifndef DDTUNE_SOURCE_DIR
#error "DDTUNE_SOURCE_DIR is set by CMakeLists.txt for the tests"
#endif

namespace {

namespace fs = std::filesystem;

std::string docs_slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> docs_lines(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

// README.md and every docs/*.md.
std::vector<fs::path> markdown_files(const fs::path& root) {
  std::vector<fs::path> v{root / "README.md"};
  for (const auto& e : fs::directory_iterator(root / "docs"))
    if (e.path().extension() == ".md") v.push_back(e.path());
  return v;
}

// The blocks between the copy markers, each as its lines.
std::vector<std::vector<std::string>> copied_blocks(const std::vector<std::string>& lines) {
  std::vector<std::vector<std::string>> blocks;
  bool in = false;
  for (const std::string& l : lines) {
    if (l == "<!-- copied from results/README.md -->") {
      in = true;
      blocks.emplace_back();
    } else if (l == "<!-- end of copy -->") {
      in = false;
    } else if (in) {
      blocks.back().push_back(l);
    }
  }
  return blocks;
}

bool contains_run(const std::vector<std::string>& text, const std::vector<std::string>& run) {
  if (run.empty()) return false;
  for (std::size_t i = 0; i + run.size() <= text.size(); ++i) {
    bool all = true;
    for (std::size_t k = 0; all && k < run.size(); ++k) all = text[i + k] == run[k];
    if (all) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("docs: every table copied from results/README.md is still there, line for line") {
  const fs::path root = DDTUNE_SOURCE_DIR;
  const std::vector<std::string> results = docs_lines(docs_slurp(root / "results" / "README.md"));
  REQUIRE(results.size() > 50);
  int blocks = 0;
  for (const fs::path& md : markdown_files(root)) {
    const std::vector<std::string> lines = docs_lines(docs_slurp(md));
    int open = 0, close = 0;
    for (const std::string& l : lines) {
      open += l == "<!-- copied from results/README.md -->";
      close += l == "<!-- end of copy -->";
    }
    CAPTURE(md.string());
    CHECK(open == close);
    for (const std::vector<std::string>& b : copied_blocks(lines)) {
      ++blocks;
      CAPTURE(b.empty() ? std::string() : b.front());
      CHECK_MESSAGE(contains_run(results, b), "a copied table differs from results/README.md: copy it again");
    }
  }
  CHECK(blocks >= 4);  // README: the comparison; docs/RESULTS.md: comparison, tracking laws, sensitivity
}

TEST_CASE("docs: every relative link and image of README.md and docs/*.md names a file of the tree") {
  const fs::path root = DDTUNE_SOURCE_DIR;
  const std::regex link(R"(\]\(([^)#\s]+)(#[^)]*)?\))");
  int checked = 0;
  for (const fs::path& md : markdown_files(root)) {
    const std::string text = docs_slurp(md);
    bool fence = false;
    for (const std::string& l : docs_lines(text)) {
      if (l.rfind("```", 0) == 0) fence = !fence;
      if (fence) continue;
      for (std::sregex_iterator it(l.begin(), l.end(), link), end; it != end; ++it) {
        const std::string target = (*it)[1];
        if (target.find("://") != std::string::npos || target.rfind("mailto:", 0) == 0) continue;
        ++checked;
        CAPTURE(md.string());
        CAPTURE(target);
        CHECK(fs::exists(md.parent_path() / target));
      }
    }
  }
  CHECK(checked >= 10);
}

TEST_CASE("docs: .ci/run runs exactly the README's test command") {
  const fs::path root = DDTUNE_SOURCE_DIR;
  const std::vector<std::string> readme = docs_lines(docs_slurp(root / "README.md"));
  std::string test_command;
  for (std::size_t i = 0; i + 1 < readme.size(); ++i)
    if (readme[i].rfind("# 2. build and run the whole test suite", 0) == 0) test_command = readme[i + 1];
  REQUIRE_FALSE(test_command.empty());
  const std::vector<std::string> ci = docs_lines(docs_slurp(root / ".ci" / "run"));
  REQUIRE_FALSE(ci.empty());
  CHECK(ci.back() == test_command);
}
