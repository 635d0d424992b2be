#!/usr/bin/env bash
# Installs the Debian packages ddtune needs (only those missing), then configures
# and builds Release into build/. Run from the repository root, as root (or with
# sudo available). Used by both README commands and by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make libeigen3-dev libnlopt-cxx-dev libceres-dev nlohmann-json3-dev doctest-dev libcli11-dev gnuplot-nox)
# chromium: only for the test that loads `ddtune report`'s page in a headless
# browser (tests/experiments/test_report.cc; skipped when it is missing). The
# ddtune program itself never needs a browser.
packages+=(chromium)
# DDTUNE_CI_EXTRA=ON in the environment also registers the fuzzers
# (tests/fuzz/run.sh: clang, its libFuzzer and sanitizer runtimes, and its
# OpenMP) and the ASan/UBSan test suite (tests/sanitize/run.sh) as the CTest
# entries fuzz and sanitize. Off in CI for now: the sanitizer suite has not yet
# had a complete run within CI's time (README, "Fuzzing and sanitizers").
ci_extra=OFF
if [ "${DDTUNE_CI_EXTRA:-}" = ON ]; then
  ci_extra=ON
  packages+=(clang libclang-rt-dev libomp-dev)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DDDTUNE_CI_EXTRA="$ci_extra" >/dev/null
cmake --build build -j"$(nproc)"
