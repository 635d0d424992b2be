#!/usr/bin/env python3
"""The project's own mutation runner (tests/mutation/README.md).

Each mutant of tests/mutation/mutants.json replaces one exact text (which must
occur exactly once in its file) by another: one realistic bug at a time. The
runner copies the tree into a scratch folder, builds it once, then for each
mutant applies it, rebuilds incrementally, runs the four CTest entries (cost,
core, tuner, experiments: fastest first, stopping at the first failure) and
restores the file. A mutant is killed when a test fails, survives when all
pass; one that does not build is reported as such (not counted as killed).

  python3 tests/mutation/run.py               # every mutant
  python3 tests/mutation/run.py --only ID,ID  # some
  python3 tests/mutation/run.py --check       # only check that every text still matches once

Not part of CI (it takes about two minutes a mutant on two cores).
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
ENTRIES = ["cost", "core", "tuner", "experiments"]


def load(path):
    with open(path) as f:
        return json.load(f)["mutants"]


def check(mutants, root):
    bad = []
    for m in mutants:
        with open(os.path.join(root, m["file"])) as f:
            n = f.read().count(m["find"])
        if n != 1:
            bad.append(f"{m['id']}: its text occurs {n} times in {m['file']} (must be once)")
    return bad


def run(cmd, cwd, timeout=None):
    # DDTUNE_MUTATION_RUN: the test of the list itself steps aside (the tree is mutated on purpose).
    env = dict(os.environ, DDTUNE_MUTATION_RUN="1")
    return subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=timeout, env=env)


def failing_test(build):
    """The first doctest case with an ERROR in the last CTest log, if any."""
    log = os.path.join(build, "Testing", "Temporary", "LastTest.log")
    try:
        text = open(log, errors="replace").read()
    except OSError:
        return ""
    case = ""
    for line in text.splitlines():
        if line.startswith("TEST CASE:"):
            case = line[len("TEST CASE:"):].strip()
        elif "ERROR:" in line and case:
            return case
    return ""


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--list", default=os.path.join(ROOT, "tests", "mutation", "mutants.json"))
    ap.add_argument("--scratch", default="/tmp/ddtune-mutation")
    ap.add_argument("--only", default="", help="comma-separated mutant ids")
    ap.add_argument("--check", action="store_true", help="only check the list against the tree")
    ap.add_argument("--jobs", default=str(os.cpu_count() or 2))
    ap.add_argument("--timeout", type=int, default=1200, help="seconds a mutant's tests may take (a hang is a kill)")
    a = ap.parse_args()

    mutants = load(a.list)
    bad = check(mutants, ROOT)
    if bad:
        print("mutation: the list no longer matches the code:\n  " + "\n  ".join(bad), file=sys.stderr)
        return 1
    if a.check:
        print(f"mutation: {len(mutants)} mutants, each text found exactly once")
        return 0
    if a.only:
        order = a.only.split(",")
        wanted = set(order)
        mutants = sorted((m for m in mutants if m["id"] in wanted), key=lambda m: order.index(m["id"]))
        missing = wanted - {m["id"] for m in mutants}
        if missing:
            print("mutation: no mutant " + ", ".join(sorted(missing)), file=sys.stderr)
            return 1

    src = os.path.join(a.scratch, "src")
    build = os.path.join(a.scratch, "build")
    os.makedirs(a.scratch, exist_ok=True)
    # A scratch copy of the tracked files (results/ and docs/ included: some tests read them).
    files = run(["git", "ls-files", "-z"], ROOT).stdout.split("\0")
    for rel in files:
        if not rel:
            continue
        dst = os.path.join(src, rel)
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        s = os.path.join(ROOT, rel)
        if not os.path.exists(dst) or open(s, "rb").read() != open(dst, "rb").read():
            shutil.copy(s, dst)  # a new mtime: the incremental build must see the change
    gen = ["-G", "Ninja"] if shutil.which("ninja") and not os.path.exists(os.path.join(build, "CMakeCache.txt")) else []
    r = run(["cmake", *gen, "-S", src, "-B", build, "-DCMAKE_BUILD_TYPE=Release"], ROOT)
    if r.returncode:
        print(r.stdout, file=sys.stderr)
        return 1
    t0 = time.time()
    r = run(["cmake", "--build", build, "-j", a.jobs], ROOT)
    if r.returncode:
        print(r.stdout[-4000:], file=sys.stderr)
        return 1
    print(f"mutation: unmutated build in {time.time() - t0:.0f} s; {len(mutants)} mutants", flush=True)
    # The unmutated tree must pass, or no kill means anything.
    r = run(["ctest", "--test-dir", build, "-R", "^(" + "|".join(ENTRIES) + ")$", "-j", a.jobs], ROOT)
    if r.returncode:
        print("mutation: the unmutated tree fails its tests:\n" + r.stdout[-3000:], file=sys.stderr)
        return 1

    killed = survived = broken = 0
    rows = []
    for m in mutants:
        path = os.path.join(src, m["file"])
        original = open(path).read()
        t = time.time()
        try:
            with open(path, "w") as f:
                f.write(original.replace(m["find"], m["replace"], 1))
            r = run(["cmake", "--build", build, "-j", a.jobs], ROOT)
            if r.returncode:
                verdict, by = "does not build", ""
                broken += 1
            else:
                verdict, by = "survived", ""
                for entry in ENTRIES:
                    try:
                        r = run(["ctest", "--test-dir", build, "-R", f"^{entry}$"], ROOT, timeout=a.timeout)
                        failed = r.returncode != 0
                    except subprocess.TimeoutExpired:
                        failed = True
                    if failed:
                        verdict, by = "killed", f"{entry}: {failing_test(build) or 'a timeout or crash'}"
                        break
                killed += verdict == "killed"
                survived += verdict == "survived"
        finally:
            with open(path, "w") as f:
                f.write(original)
        line = f"{m['id']:24s} {verdict:14s} {time.time() - t:5.0f} s  {by}"
        rows.append(line)
        print(line, flush=True)
    # Rebuild the unmutated tree so the scratch build is left as it was.
    run(["cmake", "--build", build, "-j", a.jobs], ROOT)
    valid = killed + survived
    rate = 100.0 * killed / valid if valid else 0.0
    print(f"mutation: {killed} of {valid} killed ({rate:.1f} %), {survived} survived, {broken} did not build; "
          f"{time.time() - t0:.0f} s in all")
    return 0 if survived == 0 else 3


if __name__ == "__main__":
    sys.exit(main())
