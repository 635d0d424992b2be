#!/usr/bin/env bash
# Installs the Debian packages ddtune needs (only those missing), then configures
# and builds Release into build/. Run from the repository root, as root (or with
# sudo available). Used by both README commands and by .ci/run.
#
#   bash experiments/setup.sh            the tool: build/ddtune and the test binary
#   bash experiments/setup.sh --checks   also what the whole test suite needs (the
#                                        README's test command and CI): clang with
#                                        its libFuzzer, sanitizer and OpenMP runtimes
#                                        for the CTest entries `fuzz` (tests/fuzz/run.sh)
#                                        and `sanitize` (tests/sanitize/run.sh), and
#                                        chromium for the test that opens `ddtune
#                                        report`'s page in a headless browser. The
#                                        ddtune program itself never needs a browser.
#                                        Also Open MPI: the program is built with its
#                                        MPI backend (-DDDTUNE_MPI=ON) for the CTest
#                                        entry `mpi` (tests/mpi/run.sh); outside
#                                        mpirun it behaves as the default build.
set -euo pipefail
cd "$(dirname "$0")/.."

checks=OFF
case "${1:-}" in
  "") ;;
  --checks) checks=ON ;;
  *) echo "setup: unknown option '$1' (only --checks)" >&2; exit 2 ;;
esac
# DDTUNE_CI_EXTRA=ON in the environment is the same as --checks (older scripts).
[ "${DDTUNE_CI_EXTRA:-}" = ON ] && checks=ON

packages=(cmake g++ make ninja-build libeigen3-dev libnlopt-cxx-dev libceres-dev nlohmann-json3-dev doctest-dev libcli11-dev gnuplot-nox libpagmo-dev)
[ "$checks" = ON ] && packages+=(clang libclang-rt-dev libomp-dev chromium libopenmpi-dev openmpi-bin)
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

# Ninja for a new build folder: it compiles a target's files while the
# libraries they link are still being built, which make does not (a clean
# build of the test command: 203 s against 221 with make, 2 cores). A folder
# configured before keeps its generator.
generator=()
[ -f build/CMakeCache.txt ] || ! command -v ninja >/dev/null 2>&1 || generator=(-G Ninja)
cmake "${generator[@]}" -S . -B build -DCMAKE_BUILD_TYPE=Release -DDDTUNE_CI_EXTRA="$checks" -DDDTUNE_MPI="$checks" >/dev/null
build_start=$(date +%s)
cmake --build build -j"$(nproc)"
echo "setup: build took $(( $(date +%s) - build_start )) s"
