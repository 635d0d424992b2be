// Input and output safety found by review: keys written twice, failed writes
// leaving nothing behind, and `simulate` checking the sections it does not use.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <doctest/doctest.h>

#include "experiments/config/config.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "tests/support/process.h"

using namespace ddtune;
using ddtune::test::TempDir;

TEST_CASE("config: a key written twice in one object is an error at its pointer") {
  auto where = [](const std::string& text) {
    try {
      parse_json_text(text, "t.json");
    } catch (const ConfigError& e) {
      return e.where() + " | " + e.message();
    }
    return std::string("accepted");
  };
  CHECK(where(R"({"robot": {"m_body": 27, "m_body": 28}})") == "/robot/m_body | key written twice in one object");
  CHECK(where(R"({"a": [{"x": 1}, {"y": 1, "y": 2}]})") == "/a/1/y | key written twice in one object");
  CHECK(where(R"({"a": [[1, 2], {"k": 1}], "b": {"k": 1, "j": 2}, "c": 3})") == "accepted");
  CHECK(where(R"({"a": 1, "a": 1})") == "/a | key written twice in one object");
}

TEST_CASE("output: a failed write of several files leaves neither them nor temporaries") {
  TempDir tmp("output_all_or_nothing");
  std::filesystem::create_directories(tmp.path / "b.json");  // the rename onto it must fail
  CHECK_THROWS(write_files_atomic({{tmp.path / "a.csv", "1\n"}, {tmp.path / "b.json", "{}\n"}}));
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(tmp.path)) {
    CAPTURE(e.path().string());
    CHECK(e.path().filename() == "b.json");  // only the folder we made
    ++entries;
  }
  CHECK(entries == 1);
  write_files_atomic({{tmp.path / "a.csv", "1\n"}, {tmp.path / "c.json", "{}\n"}});
  CHECK(ddtune::test::slurp(tmp.path / "a.csv") == "1\n");
  CHECK(ddtune::test::slurp(tmp.path / "c.json") == "{}\n");
}

TEST_CASE("cli config: simulate rejects a typo in the tuning or sensitivity section") {
  TempDir tmp("simulate_checks_sections");
  const auto bad_t = tmp.write("t.json", R"({"base": "paper/fixed_target", "tuning": {"budgett": 3}})");
  const auto bad_s = tmp.write("s.json", R"({"base": "paper/fixed_target", "sensitivity": {"sampels": 3}})");
  const auto good = tmp.write("g.json", R"({"base": "paper/fixed_target", "sensitivity": {"samples": 3}})");
  auto r = ddtune::test::run_ddtune(tmp, "simulate " + bad_t.string() + " --out " + (tmp.path / "o1").string());
  CHECK(r.status == 2);
  CHECK(r.err == "error: /tuning/budgett: unknown key\n");
  CHECK_FALSE(std::filesystem::exists(tmp.path / "o1"));
  r = ddtune::test::run_ddtune(tmp, "simulate " + bad_s.string() + " --out " + (tmp.path / "o2").string());
  CHECK(r.status == 2);
  CHECK(r.err == "error: /sensitivity/sampels: unknown key\n");
  r = ddtune::test::run_ddtune(tmp, "simulate " + good.string() + " --out " + (tmp.path / "o3").string());
  CHECK(r.status == 0);
  CHECK(std::filesystem::exists(tmp.path / "o3" / "metrics.json"));
}
