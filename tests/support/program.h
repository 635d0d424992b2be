// What the tests that run the built program (DDTUNE_EXE) as a user would share:
// its process helpers (tests/support/process.h), temporary folders and file
// reads (tests/support/fixtures.h), and the names they use, in one namespace
// a test file opens with `using namespace ddtune::test::program;`.
#pragma once

// GCC 12 at -O3 reports false -Warray-bounds positives inside libstdc++ where
// nlohmann::json initializer lists are inlined; they are noise in these tests.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/fixtures.h"
#include "tests/support/process.h"

namespace ddtune::test::program {

namespace fs = std::filesystem;
using nlohmann::json;
using ddtune::test::check_bad_input;
using ddtune::test::count_lines;
using ddtune::test::files_in;
using ddtune::test::quoted;
using ddtune::test::run_ddtune;
using ddtune::test::RunResult;
using ddtune::test::slurp;
using ddtune::test::TempDir;

}  // namespace ddtune::test::program
