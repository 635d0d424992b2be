#!/usr/bin/env bash
# CTest entry `mpi` (registered only in a -DDDTUNE_MPI=ON build; docs/MPI.md). Checks the distributed backend of tuner/mpi/:
#  1. `mpirun -np 1` and `-np 2` (1 and 2 OpenMP threads per rank) write
#     byte-identical JSON to the one-process run for sensitivity (Sobol, Morris,
#     Monte Carlo), robust tuning, a lock-step multistart tune, compare and
#     pareto (the last four without their measured wall times);
#  2. a worker rank killed in the middle of a run makes the job fail and leaves
#     no output published; `--resume` then finishes it with the same bytes as an
#     uninterrupted run.
# Usage: run.sh DDTUNE_EXE
set -euo pipefail
exe=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Open MPI as root needs both variables; in containers without ptrace the
# shared-memory transport must not use cross-memory attach.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_MCA_rmaps_base_oversubscribe=1
mpi() {  # mpi NP THREADS ddtune-args...
  local np=$1 threads=$2
  shift 2
  OMP_NUM_THREADS=$threads mpirun -np "$np" --oversubscribe --bind-to none -x OMP_NUM_THREADS "$exe" "$@"
}
fail() { echo "mpi test: FAIL: $*" >&2; exit 1; }
same() {  # same REF OTHER: byte-identical files
  cmp -s "$1" "$2" || { diff <(head -c 4000 "$1") <(head -c 4000 "$2") | head -20 >&2; fail "$2 differs from $1"; }
}
# Without the keys whose names contain "wall" (measured wall times, which no
# two runs share; docs/INTERFACE.md), byte for byte.
unwalled() {
  python3 -c 'import json, sys
def strip(v):
    if isinstance(v, dict): return {k: strip(x) for k, x in v.items() if "wall" not in k}
    if isinstance(v, list): return [strip(x) for x in v]
    return v
print(json.dumps(strip(json.load(open(sys.argv[1]))), indent=1))' "$1" >"$1.unwalled"
}
same_unwalled() {
  unwalled "$1"
  unwalled "$2"
  same "$1.unwalled" "$2.unwalled"
}

sens_config() {  # sens_config BASE_SAMPLES BOOTSTRAP: a small sensitivity study on the paper robot
  cat <<JSON
{"base": "paper",
 "sensitivity": {"samples": 24, "sweep": {"points": 5},
                 "sobol": {"base_samples": $1, "bootstrap": $2, "scenario": "fixed_target"},
                 "morris": {"trajectories": 4}}}
JSON
}
sens_config 64 20 >"$work/sens.json"
cat >"$work/robot.json" <<'JSON'
{"base": "paper", "sensitivity": {"samples": 16},
 "tuning": {"methods": ["LN_BOBYQA", "LN_SBPLX", "GN_CRS2_LM", "GN_ISRES", "ceres"]}}
JSON

run_all() {  # run_all NAME ddtune-args...: one process, then mpirun -np 1 and 2 (--no-plots --out appended)
  local name=$1
  shift
  OMP_NUM_THREADS=2 "$exe" "$@" --no-plots --out "$work/$name.ref" >"$work/$name.ref.log" 2>&1 ||
    { cat "$work/$name.ref.log" >&2; fail "$name: the one-process run failed"; }
  for cfg in "1 1" "2 1" "2 2"; do
    read -r np threads <<<"$cfg"
    mpi "$np" "$threads" "$@" --no-plots --out "$work/$name.np$np.t$threads" >"$work/$name.log" 2>&1 ||
      { cat "$work/$name.log" >&2; fail "$name: mpirun -np $np ($threads threads) failed"; }
  done
}

echo "mpi test: sensitivity"
run_all sens sensitivity "$work/sens.json" --quiet
for v in np1.t1 np2.t1 np2.t2; do same "$work/sens.ref/sensitivity.json" "$work/sens.$v/sensitivity.json"; done

echo "mpi test: tune --robust"
run_all robust tune "$work/robot.json" --robust --robust-samples 16 --method LN_BOBYQA --budget 30 --seed 3 --quiet
for v in np1.t1 np2.t1 np2.t2; do
  same_unwalled "$work/robust.ref/tuning.json" "$work/robust.$v/tuning.json"
  same "$work/robust.ref/tuned_config.json" "$work/robust.$v/tuned_config.json"
done

echo "mpi test: tune, multistart in lock step (the starts' rounds spread over the ranks)"
run_all ms tune "$work/robot.json" --method multistart --budget 240 --seed 5 --quiet
for v in np1.t1 np2.t1 np2.t2; do
  same_unwalled "$work/ms.ref/tuning.json" "$work/ms.$v/tuning.json"
  same "$work/ms.ref/tuned_config.json" "$work/ms.$v/tuned_config.json"
done

echo "mpi test: compare"
run_all cmp compare "$work/robot.json" --budget 30 --seed 2 --quiet
for v in np1.t1 np2.t1 np2.t2; do same_unwalled "$work/cmp.ref/comparison.json" "$work/cmp.$v/comparison.json"; done

echo "mpi test: pareto"
run_all par pareto "$work/robot.json" --population 16 --generations 3 --seed 4 --no-single
for v in np1.t1 np2.t1 np2.t2; do same_unwalled "$work/par.ref/pareto.json" "$work/par.$v/pareto.json"; done

echo "mpi test: a worker killed mid-run"
sens_config 8192 0 >"$work/big.json"
mkdir -p "$work/killed"
set +e
mpi 2 1 sensitivity "$work/big.json" --quiet --no-plots --out "$work/killed" >"$work/killed.log" 2>&1 &
launcher=$!
victim=""
for _ in $(seq 1 300); do  # the rank-1 ddtune process, once it exists
  for p in $(pgrep -x ddtune); do
    if tr '\0' '\n' <"/proc/$p/environ" 2>/dev/null | grep -qx 'OMPI_COMM_WORLD_RANK=1'; then victim=$p; fi
  done
  [ -n "$victim" ] && break
  sleep 0.1
done
[ -n "$victim" ] || fail "no rank-1 process appeared"
# Into the Sobol stage: the journal (flushed every 0.5 s) holds the local,
# sweep and Monte Carlo records, then Sobol's in blocks of 512; kill once a
# block or so is in. Polled, not slept: how long the stages take depends on
# the machine (about 2 s on two ranks of one in 2026).
for _ in $(seq 1 1200); do
  [ "$(wc -l <"$work/killed/.ddtune-journal" 2>/dev/null || echo 0)" -ge 700 ] && break
  sleep 0.05
done
kill -9 "$victim" || fail "rank 1 had already ended: $(cat "$work/killed.log")"
wait "$launcher"
status=$?
set -e
[ "$status" -ne 0 ] || fail "the job whose rank 1 was killed exited 0"
[ ! -e "$work/killed/sensitivity.json" ] || fail "a killed job published sensitivity.json"
[ -s "$work/killed/.ddtune-journal" ] || fail "the killed job left no journal to resume"
echo "mpi test: killed job exited $status, nothing published, $(wc -l <"$work/killed/.ddtune-journal") journal lines; resuming"
mpi 2 1 sensitivity "$work/big.json" --quiet --no-plots --resume --out "$work/killed" >"$work/resumed.log" 2>&1 ||
  { cat "$work/resumed.log" >&2; fail "the resumed run failed"; }
OMP_NUM_THREADS=2 "$exe" sensitivity "$work/big.json" --quiet --no-plots --out "$work/big.ref" >/dev/null 2>&1
same "$work/big.ref/sensitivity.json" "$work/killed/sensitivity.json"
echo "mpi test: passed"
