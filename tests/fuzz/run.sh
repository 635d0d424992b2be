#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz/*.cc) with clang, ASan and UBSan
# into build-fuzz/ and runs each for DDTUNE_FUZZ_SECONDS (default 60) seconds
# on the seed corpus (the bundled configurations, listed by CMake in
# build-fuzz/<fuzzer>.seeds). Fails on the first crash, sanitizer report or
# uncaught exception; the input that did it is left in build-fuzz/artifacts/.
# Run from anywhere; docs/DEVELOPING.md, "Fuzzing and sanitizers".
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds="${DDTUNE_FUZZ_SECONDS:-30}"
cxx="${DDTUNE_FUZZ_CXX:-clang++}"
command -v "$cxx" >/dev/null || { echo "fuzz: $cxx not found (apt-get install clang)" >&2; exit 1; }

# -O1 with line tables: quick to compile, readable stack traces; assertions on.
# Ninja for a new folder, as experiments/setup.sh does.
generator=()
[ -f build-fuzz/CMakeCache.txt ] || ! command -v ninja >/dev/null 2>&1 || generator=(-G Ninja)
cmake "${generator[@]}" -S . -B build-fuzz -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
  -DDDTUNE_FUZZ=ON -DDDTUNE_SANITIZE=ON -DDDTUNE_CI_EXTRA=OFF >/dev/null
start=$(date +%s)
cmake --build build-fuzz -j2 --target fuzz_config fuzz_tuning fuzz_journal fuzz_report
echo "fuzz: build took $(( $(date +%s) - start )) s"

mkdir -p build-fuzz/artifacts
for fuzzer in fuzz_config fuzz_tuning fuzz_journal fuzz_report; do
  corpus="build-fuzz/corpus/$fuzzer"  # first folder: libFuzzer writes new inputs here
  mkdir -p "$corpus"
  mapfile -t seeds < "build-fuzz/$fuzzer.seeds"
  echo "fuzz: $fuzzer for ${seconds} s"
  start=$(date +%s)
  # -rss_limit_mb: a parser that needs more than this for inputs of
  # -max_len bytes is a finding too.
  ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}" \
    "build-fuzz/$fuzzer" -max_total_time="$seconds" -max_len=8192 -rss_limit_mb=2048 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="build-fuzz/artifacts/$fuzzer-" "$corpus" "${seeds[@]}" \
    2> "build-fuzz/$fuzzer.log" || {
      tail -n 60 "build-fuzz/$fuzzer.log" >&2
      echo "fuzz: $fuzzer FAILED (log: build-fuzz/$fuzzer.log, input: build-fuzz/artifacts/)" >&2
      exit 1
    }
  grep -E '^(#[0-9]+.*DONE|stat::number_of_executed_units|Done )' "build-fuzz/$fuzzer.log" || true
  echo "fuzz: $fuzzer ok after $(( $(date +%s) - start )) s"
done
