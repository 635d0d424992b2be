cmake_minimum_required(VERSION 3.20)
project(ddtune VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -fno-math-errno lets sqrt inline; it changes no result. No -ffast-math and no
# -march=native: results must be the same bits on every machine of this kind.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
# -ffp-contract=off: no fused multiply-add, so that a C compiler given the same
# flag reproduces the simulation bit for bit (the generated controller of
# `ddtune export`, tests/experiments/test_export.cc); x86-64 without -march has
# no FMA anyway, so this changes no result there.
# -Wno-psabi: GCC and clang note that a function passing a 32- or 64-byte vector
# by value would have another ABI under AVX; the lane types of core/base/simd.h are
# only used in always-inlined functions (see core/batch_rollout.cc).
add_compile_options(-Wall -Wextra -Wno-psabi -fno-math-errno -ffp-contract=off)
# GCC 12 at -O3 reports -Warray-bounds and -Wrestrict inside libstdc++'s
# std::map and std::string when nlohmann::json initializer lists are inlined
# (GCC bugs 105651, 107138), and -Wmaybe-uninitialized on std::optional
# members (GCC bug 80635): false positives in system headers that a user
# cannot act on, so a newcomer's build stays quiet.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12)
  add_compile_options(-Wno-array-bounds -Wno-restrict -Wno-maybe-uninitialized)
endif()
# Sanitizers and fuzzing (docs/DEVELOPING.md, "Fuzzing and sanitizers"); both OFF by default.
option(DDTUNE_SANITIZE "Build every target with AddressSanitizer and UBSan" OFF)
option(DDTUNE_FUZZ "Build the libFuzzer harnesses in tests/fuzz (clang only)" OFF)
option(DDTUNE_CI_EXTRA "Register the fuzz and sanitize CTest entries (experiments/setup.sh --checks sets it)" OFF)
if(DDTUNE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
endif()
if(DDTUNE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "DDTUNE_FUZZ needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++ "
                        "(the compiler is ${CMAKE_CXX_COMPILER_ID})")
  endif()
  # Coverage instrumentation for the libraries the fuzzers call; the fuzzer
  # targets themselves link with -fsanitize=fuzzer (libFuzzer's main).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
# JSON pointers in nlohmann errors; must be the same in every target (it changes the ABI).
add_compile_definitions(JSON_DIAGNOSTICS=1)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
# pagmo2 (Debian libpagmo-dev): the multi-objective search of `ddtune pareto` (tuner/search/pareto.cc).
find_package(Pagmo REQUIRED)

# BUILD_TESTING=OFF builds the libraries and the tool without doctest.
option(BUILD_TESTING "Build the test suite (needs doctest)" ON)
if(BUILD_TESTING)
  find_package(doctest REQUIRED)
endif()
include(GNUInstallDirs)

# core/: the simulation, Eigen only.
add_library(ddtune_core
  core/batch_rollout.cc core/controllers.cc core/observed.cc core/observed_lanes.cc core/limits.cc core/params.cc core/base/rng.cc core/scenario.cc core/target.cc)
# Installed, the headers are under include/ddtune/ (core/, cost/, tuner/,
# experiments/): `#include <ddtune/tuner/search/tuner.h>`, and their own includes
# ("core/params.h") resolve through include/ddtune.
target_include_directories(ddtune_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/ddtune>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ddtune_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
target_compile_features(ddtune_core PUBLIC cxx_std_20)
# JSON_DIAGNOSTICS changes nlohmann's ABI: every user of the libraries needs it too.
target_compile_definitions(ddtune_core PUBLIC JSON_DIAGNOSTICS=1)

# cost/: metrics to costs, constraints and residuals.
add_library(ddtune_cost cost/problem.cc cost/requirements.cc cost/robot_problem.cc)
target_link_libraries(ddtune_cost PUBLIC ddtune_core OpenMP::OpenMP_CXX)

# tuner/: search spaces, NLopt and Ceres adapters, the staircase, comparisons.
#   eval/      the evaluation seam: search spaces, batches, the journal, lockstep lanes, Jets, progress
#   analysis/  sensitivity (local and global) and stability margins
#   search/    the tuner registry and its methods: NLopt, Ceres, auto, the staircase, comparisons, Pareto
#   identify/  system identification: a logged run replayed open loop, the robot's parameters fitted (Ceres)
#   mpi/       the wire format (in this library) and the MPI backend (ddtune_mpi, below)
file(GLOB DDTUNE_TUNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tuner/eval/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/tuner/analysis/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/tuner/search/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/tuner/identify/*.cc)
list(APPEND DDTUNE_TUNER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/tuner/mpi/wire.cc)
add_library(ddtune_tuner ${DDTUNE_TUNER_SOURCES})
target_link_libraries(ddtune_tuner PUBLIC ddtune_cost NLopt::nlopt Ceres::ceres OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json
                      PRIVATE Pagmo::pagmo)

# The bundled robot profiles, compiled into the program so that "base" works
# from any directory.
file(GLOB DDTUNE_PROFILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/experiments/robots/*.json
                              ${CMAKE_CURRENT_SOURCE_DIR}/experiments/paper/*.json
                              ${CMAKE_CURRENT_SOURCE_DIR}/experiments/tuning/*.json)
string(REPLACE ";" "|" DDTUNE_PROFILES_ARG "${DDTUNE_PROFILES}")
set(DDTUNE_PROFILES_CC ${CMAKE_CURRENT_BINARY_DIR}/bundled_profiles.cc)
add_custom_command(
  OUTPUT ${DDTUNE_PROFILES_CC}
  COMMAND ${CMAKE_COMMAND} -DOUT=${DDTUNE_PROFILES_CC} "-DFILES=${DDTUNE_PROFILES_ARG}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/experiments/embed_profiles.cmake
  DEPENDS ${DDTUNE_PROFILES} ${CMAKE_CURRENT_SOURCE_DIR}/experiments/embed_profiles.cmake
  COMMENT "Embedding bundled robot profiles" VERBATIM)

# experiments/: one library a folder, each linking only the ones below it
# (config <- io <- report <- deploy <- studies <- the program's cli/):
#   config/   the configuration: JSON input, field tables to parsed structs, the schema, run limits
#   io/       output sets and atomic files, output content, provenance, journals, signals
#   report/   the reports' JSON, figures (gnuplot), the HTML report
#   deploy/   the generated C controller, the sampled-rate check
#   studies/  simulate, reproduce, comparisons, sensitivity, calibration, benchmarks
#   cli/      main and one thin file a command (CLI11 stays private to the program)
add_library(ddtune_config
  experiments/config/config.cc experiments/config/config_schema.cc experiments/config/json_input.cc
  experiments/config/run_limits.cc experiments/config/safe_text.cc experiments/config/section_keys.cc
  experiments/config/study_sections.cc experiments/config/tuning_config.cc
  ${DDTUNE_PROFILES_CC})
target_link_libraries(ddtune_config PUBLIC ddtune_tuner nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
add_library(ddtune_io
  experiments/io/interrupt.cc experiments/io/journal_run.cc experiments/io/output.cc experiments/io/output_set.cc
  experiments/io/provenance.cc)
target_link_libraries(ddtune_io PUBLIC ddtune_config)
add_library(ddtune_report
  experiments/report/figures.cc experiments/report/html_report.cc experiments/report/reports.cc)
target_link_libraries(ddtune_report PUBLIC ddtune_io)
add_library(ddtune_deploy experiments/deploy/c_export.cc experiments/deploy/rate_check.cc)
target_link_libraries(ddtune_deploy PUBLIC ddtune_report)
add_library(ddtune_studies
  experiments/studies/bench_multistart.cc experiments/studies/calibration.cc experiments/studies/comparison.cc
  experiments/studies/controller_compare.cc experiments/studies/identification.cc experiments/studies/reproduce.cc
  experiments/studies/sensitivity_report.cc
  experiments/studies/simulate.cc experiments/studies/verdict.cc)
target_link_libraries(ddtune_studies PUBLIC ddtune_deploy)
set(DDTUNE_EXPERIMENTS_LIBS ddtune_config ddtune_io ddtune_report ddtune_deploy ddtune_studies)
# (For the whole target, not per file: a file with its own definitions would
# leave the unity build's batches below.)
target_compile_definitions(ddtune_io PRIVATE DDTUNE_VERSION="${PROJECT_VERSION}")
target_compile_definitions(ddtune_report PRIVATE DDTUNE_VERSION="${PROJECT_VERSION}")


# Unity build (build time): the libraries' and the tests' sources compile in
# batches of up to 8 files, so that nlohmann-json's and CLI11's templates are
# parsed and instantiated once a batch instead of once a file (a clean build of
# everything took about 1300 CPU seconds file by file). The files that hold
# the heavy instantiations of the loop compile on their own, side by side.
# -DDDTUNE_UNITY_BUILD=OFF compiles file by file (quicker rebuilds after
# editing one file).
option(DDTUNE_UNITY_BUILD "Compile each target's sources in batches (faster clean build)" ON)
set(DDTUNE_UNITY_BATCH 8)
set_target_properties(ddtune_core ddtune_cost ddtune_tuner ${DDTUNE_EXPERIMENTS_LIBS} PROPERTIES
                      UNITY_BUILD ${DDTUNE_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE ${DDTUNE_UNITY_BATCH})
set_source_files_properties(core/batch_rollout.cc core/observed.cc core/observed_lanes.cc tuner/eval/jet.cc tuner/eval/jet_residuals.cc
                            tuner/analysis/sensitivity.cc tuner/identify/identify.cc cost/problem.cc ${DDTUNE_PROFILES_CC}
                            PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# The command line, configuration, output and report layer (experiments/) and
# the tests compile at -O1 in Release: none of their code is on a hot path
# (every rollout, cost and search runs in core/, cost/ and tuner/ at -O3), and
# -O1 halves their compile time. The bits are the same at every level: IEEE
# operations only, no fast-math, no FMA contraction.
set(DDTUNE_LIGHT_OPT $<$<CONFIG:Release>:-O1>)
foreach(lib ${DDTUNE_EXPERIMENTS_LIBS})
  target_compile_options(${lib} PRIVATE ${DDTUNE_LIGHT_OPT})
endforeach()

file(GLOB DDTUNE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/experiments/cli/*.cc)
add_executable(ddtune ${DDTUNE_CLI_SOURCES})
target_link_libraries(ddtune PRIVATE ddtune_studies)
set_target_properties(ddtune PROPERTIES UNITY_BUILD ${DDTUNE_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE ${DDTUNE_UNITY_BATCH})
target_compile_options(ddtune PRIVATE ${DDTUNE_LIGHT_OPT})

# The distributed backend (tuner/mpi/): `mpirun -np N ddtune ...` spreads the
# evaluation seam's chunks over ranks. Off by default; only the program links
# MPI, the libraries and their installed package do not.
option(DDTUNE_MPI "Build the MPI backend into the ddtune program (needs an MPI, e.g. Debian's libopenmpi-dev)" OFF)
if(DDTUNE_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  add_library(ddtune_mpi STATIC tuner/mpi/mpi_runner.cc)
  target_link_libraries(ddtune_mpi PUBLIC ddtune_tuner MPI::MPI_CXX OpenMP::OpenMP_CXX)
  target_link_libraries(ddtune PRIVATE ddtune_mpi)
  target_compile_definitions(ddtune PRIVATE DDTUNE_MPI=1)
endif()
target_compile_definitions(ddtune PRIVATE DDTUNE_VERSION="${PROJECT_VERSION}")
target_link_libraries(ddtune PRIVATE CLI11::CLI11)

# ddtune::ddtune: everything (core, cost, tuner and the configuration and output
# layer of experiments/, with the bundled profiles compiled in).
add_library(ddtune_all INTERFACE)
set_target_properties(ddtune_all PROPERTIES EXPORT_NAME ddtune)
target_link_libraries(ddtune_all INTERFACE ddtune_studies)
add_library(ddtune::ddtune ALIAS ddtune_all)
foreach(lib core cost tuner config io report deploy studies)
  set_target_properties(ddtune_${lib} PROPERTIES EXPORT_NAME ${lib})
endforeach()

# `cmake --install build --prefix P`: P/include/ddtune/, P/lib/, P/bin/ddtune,
# P/share/ddtune/ (the bundled profiles), P/lib/cmake/ddtune/ (find_package(ddtune)).
install(TARGETS ddtune_core ddtune_cost ddtune_tuner ${DDTUNE_EXPERIMENTS_LIBS} ddtune_all EXPORT ddtuneTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS ddtune RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(dir core cost tuner experiments/config experiments/io experiments/report experiments/deploy experiments/studies)
  install(DIRECTORY ${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/ddtune/${dir} FILES_MATCHING PATTERN "*.h")
endforeach()
foreach(dir robots paper tuning)
  install(DIRECTORY experiments/${dir}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/ddtune/${dir} FILES_MATCHING PATTERN "*.json")
endforeach()
set(DDTUNE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ddtune)
install(EXPORT ddtuneTargets NAMESPACE ddtune:: DESTINATION ${DDTUNE_CMAKE_DIR})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/ddtuneConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/ddtuneConfig.cmake
                              INSTALL_DESTINATION ${DDTUNE_CMAKE_DIR} PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ddtuneConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ddtuneConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/ddtuneConfigVersion.cmake
        DESTINATION ${DDTUNE_CMAKE_DIR})

if(BUILD_TESTING)
enable_testing()
file(GLOB_RECURSE DDTUNE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cc)
# tests/fuzz holds the libFuzzer harnesses (each has its own entry point).
list(FILTER DDTUNE_TEST_SOURCES EXCLUDE REGEX "/tests/fuzz/")
add_executable(ddtune_tests ${DDTUNE_TEST_SOURCES})
target_link_libraries(ddtune_tests PRIVATE ddtune_studies Ceres::ceres doctest::doctest)
target_include_directories(ddtune_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(ddtune_tests PRIVATE DDTUNE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                                                DDTUNE_EXE="$<TARGET_FILE:ddtune>")
add_dependencies(ddtune_tests ddtune)
target_compile_options(ddtune_tests PRIVATE ${DDTUNE_LIGHT_OPT})
set_target_properties(ddtune_tests PROPERTIES UNITY_BUILD ${DDTUNE_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE ${DDTUNE_UNITY_BATCH})
# doctest's main must be alone (it defines DOCTEST_CONFIG_IMPLEMENT).
set_source_files_properties(tests/main.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# One CTest entry per test folder, each running every doctest case of its files
# (doctest_discover_tests mangles test names that contain commas).
foreach(dir core cost tuner experiments)
  add_test(NAME ${dir} COMMAND ddtune_tests --source-file=*tests/${dir}/* --no-version=true)
endforeach()
# The installed package: install into a temporary prefix, then configure, build
# and run examples/tune_robot against it with find_package(ddtune). Not in
# sanitizer or fuzzing builds (their libraries need the instrumented runtime).
if(NOT DDTUNE_SANITIZE AND NOT DDTUNE_FUZZ)
  add_test(NAME install COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_CURRENT_BINARY_DIR}
           -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DCXX=${CMAKE_CXX_COMPILER}
           -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/install/run.cmake)
  set_tests_properties(install PROPERTIES TIMEOUT 900)
endif()
# The MPI backend against one process, and a rank killed mid-run (tests/mpi/run.sh).
if(DDTUNE_MPI)
  add_test(NAME mpi COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/mpi/run.sh $<TARGET_FILE:ddtune>)
  set_tests_properties(mpi PROPERTIES TIMEOUT 1200)
endif()
endif()

# libFuzzer harnesses (tests/fuzz/run.sh builds and runs them).
if(DDTUNE_FUZZ)
  foreach(fuzzer fuzz_config fuzz_tuning fuzz_journal fuzz_report)
    add_executable(${fuzzer} tests/fuzz/${fuzzer}.cc)
    target_link_libraries(${fuzzer} PRIVATE ddtune_studies)
    target_compile_definitions(${fuzzer} PRIVATE
      DDTUNE_FUZZ_BASE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/experiments/robots")
    target_compile_options(${fuzzer} PRIVATE -fsanitize=fuzzer)
    target_link_options(${fuzzer} PRIVATE -fsanitize=fuzzer)
  endforeach()
  # The seed corpus: the bundled configurations, read in place, plus
  # tests/fuzz/seeds_tuning (tuning and sensitivity sections, which no bundled
  # file has). Written to build-fuzz/<fuzzer>.seeds, one folder a line, for
  # tests/fuzz/run.sh; new inputs go to build-fuzz/corpus/<fuzzer>/.
  set(DDTUNE_FUZZ_SEEDS
    ${CMAKE_CURRENT_SOURCE_DIR}/experiments/robots ${CMAKE_CURRENT_SOURCE_DIR}/experiments/paper
    ${CMAKE_CURRENT_SOURCE_DIR}/experiments/tuning ${CMAKE_CURRENT_SOURCE_DIR}/tests/data/robots
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/seeds_tuning)
  string(REPLACE ";" "\n" DDTUNE_FUZZ_SEEDS_LINES "${DDTUNE_FUZZ_SEEDS}")
  foreach(fuzzer fuzz_config fuzz_tuning)
    file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/${fuzzer}.seeds "${DDTUNE_FUZZ_SEEDS_LINES}\n")
  endforeach()
  # The journal reader's seeds: record lines of a real run (tests/fuzz/seeds_journal);
  # the report's: pruned results/ files, each behind the byte that picks its name.
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/fuzz_journal.seeds "${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/seeds_journal\n")
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/fuzz_report.seeds "${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/seeds_report\n")
endif()

# CI only: the fuzzers and the ASan/UBSan test suite as two CTest entries,
# each building its own folder (build-fuzz/, build-asan/). RUN_SERIAL: each
# builds with -j2 and must not share the two cores with other tests.
if(DDTUNE_CI_EXTRA)
  add_test(NAME fuzz COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/run.sh
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME sanitize COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/sanitize/run.sh
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(fuzz sanitize PROPERTIES RUN_SERIAL TRUE TIMEOUT 3600)
endif()
