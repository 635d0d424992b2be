#!/usr/bin/env bash
# Builds the test suite with clang++ (DDTUNE_SANITIZE_CXX, e.g. g++), AddressSanitizer and UBSan (DDTUNE_SANITIZE)
# into build-asan/ and runs its CTest entries there. Release flags as in the
# normal build, so the tuner tests stay fast enough. File by file
# (DDTUNE_UNITY_BUILD=OFF): this is also CI's check that every source compiles
# on its own, which the normal build's unity batches could hide (a missing
# #include that an earlier file of the batch supplies). Run from anywhere;
# docs/DEVELOPING.md, "Fuzzing and sanitizers".
set -euo pipefail
cd "$(dirname "$0")/../.."
# Ninja for a new folder, as experiments/setup.sh does.
generator=()
[ -f build-asan/CMakeCache.txt ] || ! command -v ninja >/dev/null 2>&1 || generator=(-G Ninja)
cmake "${generator[@]}" -S . -B build-asan -DCMAKE_CXX_COMPILER="${DDTUNE_SANITIZE_CXX:-clang++}" -DCMAKE_BUILD_TYPE=Release \
  -DDDTUNE_SANITIZE=ON -DDDTUNE_FUZZ=OFF -DDDTUNE_CI_EXTRA=OFF -DDDTUNE_UNITY_BUILD=OFF >/dev/null
start=$(date +%s)
cmake --build build-asan -j2
echo "sanitize: build took $(( $(date +%s) - start )) s"
start=$(date +%s)
# detect_leaks: leaks fail the run as well. halt_on_error: the first report fails it.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
ctest --test-dir build-asan --output-on-failure -j2
echo "sanitize: tests took $(( $(date +%s) - start )) s"
