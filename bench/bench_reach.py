"""Time the build of a spec's reachability obligations (what ``check`` does in its main
process before the proof search starts), each run in a fresh interpreter (a cold sympy cache).

    python bench/bench_reach.py [SPEC] [--runs 5] [--tree DIR ...] [--phases]

Prints, per source tree (default: this checkout; ``--tree`` adds others, e.g. an older
checkout, to compare on the same machine at the same load -- the runs are interleaved), the
median wall and CPU seconds of the build (the CPU of the main process; the Darboux searches run
in contained children beside it and are counted in wall only) and a digest of the obligations
(ids and formulas), which must be the same for every tree that builds the same obligations.
``--phases``: where the main process's time goes (this checkout, one run).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")

RUN = r"""
import hashlib, json, sys, time
import sympy
import stationkeep_cli.backends.procs      # what check imports before it forks the build
from stationkeep_cli.commands.support import load_model
from stationkeep_cli.obligations.reach import reachability_obligations
model = load_model(None if sys.argv[1] == "-" else __import__("pathlib").Path(sys.argv[1]))
w, c = time.perf_counter(), time.process_time()
obs = reachability_obligations(model)
wall, cpu = time.perf_counter() - w, time.process_time() - c
digest = hashlib.sha256(repr([(o.id, sympy.srepr(o.formula)) for o in obs]).encode()).hexdigest()
print(json.dumps({"wall": wall, "cpu": cpu, "n": len(obs), "digest": digest[:16]}))
"""

PHASES = r"""
import collections, functools, sys, time
import stationkeep_cli.backends.procs
from stationkeep_cli.commands.support import load_model
import stationkeep_cli.obligations.reach as R
import stationkeep_cli.obligations.existence as E
T, N = collections.defaultdict(float), collections.Counter()
def wrap(owner, name, key):
    f = getattr(owner, name)
    @functools.wraps(f)
    def g(*a, **k):
        t = time.process_time()
        try:
            return f(*a, **k)
        finally:
            T[key] += time.process_time() - t
            N[key] += 1
    setattr(owner, name, g)
B = R.ReachabilityBuilder
for n in ("_progress_ob", "_lzz_conditions", "_existence_obs", "darboux_pairs", "_time_bound",
          "chain", "special", "tr"):
    wrap(B, n, "builder." + n)
wrap(R, "_unsat", "in-process z3 queries (_unsat)")
model = load_model(None if sys.argv[1] == "-" else __import__("pathlib").Path(sys.argv[1]))
c = time.process_time()
R.reachability_obligations(model)
print(f"  build: cpu {time.process_time() - c:.3f} s (main process); inclusive times:")
for k, v in sorted(T.items(), key=lambda kv: -kv[1]):
    print(f"    {k:<36} {v:6.3f} s  ({N[k]} calls)")
"""


def one(tree: str, spec: str) -> dict:
    env = {**os.environ, "PYTHONPATH": tree}
    out = subprocess.run([sys.executable, "-c", RUN, spec], env=env, cwd="/", text=True,
                         capture_output=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec", nargs="?", default="-", help="spec file (default: embedded)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--tree", action="append", default=[], help="another source tree")
    ap.add_argument("--phases", action="store_true")
    args = ap.parse_args(argv)
    spec = os.path.abspath(args.spec) if args.spec != "-" else "-"
    trees = [os.path.abspath(HERE)] + [os.path.abspath(t) for t in args.tree]
    rows: dict = {t: [] for t in trees}
    for _ in range(args.runs):
        for t in trees:
            rows[t].append(one(t, spec))
    print(f"reachability build of {args.spec if args.spec != '-' else '(embedded default)'}: "
          f"{args.runs} fresh runs each, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    for t in trees:
        r = rows[t]
        print(f"  {t}: wall {statistics.median(x['wall'] for x in r):6.3f} s   cpu "
              f"{statistics.median(x['cpu'] for x in r):6.3f} s   {r[0]['n']} obligations, "
              f"digest {r[0]['digest']}")
    if args.phases:
        subprocess.run([sys.executable, "-c", PHASES, spec], cwd="/", check=True,
                       env={**os.environ, "PYTHONPATH": trees[0]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
