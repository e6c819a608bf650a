"""Benchmark of ``skverify check`` on a spec (default: the embedded station-keeping spec).

Runs the real command as a subprocess, ``--runs`` times in each of three states, and prints the
median wall and CPU seconds (CPU of the command and every worker it started):

* cold:  an empty cache folder (nothing known; every obligation decided);
* warm decisions: the decision cache is full, the kept reports are removed (the claims are
  searched again, every answer comes from the cache);
* warm:  the unchanged spec again (the whole report is replayed).

Then, in this process, where the time of a cold run goes: loading the spec, building the
reachability obligations, and the proof search (obligations decided over the Decider).  Here
the stages run one after the other; in the command the build runs in a child process beside the
proof search of the other claims (prove/reach_build.py), so its wall time is not the sum.

    python bench/bench_check.py [SPEC] [--runs N] [--backend auto] [--timeout S]
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(cmd, env):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec", nargs="?", default=None, help="spec file (default: embedded)")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--timeout", type=float, default=30.0)
    args = ap.parse_args(argv)

    cmd = [sys.executable, "-m", "stationkeep_cli", "check", "--backend", args.backend,
           "--timeout", str(args.timeout)] + ([args.spec] if args.spec else [])
    figures = {"cold": [], "warm decisions": [], "warm": []}
    last = None
    for _ in range(args.runs):
        cache = Path(tempfile.mkdtemp(prefix="skverify-bench-"))
        env = {**os.environ, "SKVERIFY_CACHE_DIR": str(cache)}
        figures["cold"].append(_run(cmd, env)[:2])
        shutil.rmtree(cache / "reports", ignore_errors=True)
        figures["warm decisions"].append(_run(cmd, env)[:2])
        wall, cpu, last = _run(cmd, env)
        figures["warm"].append((wall, cpu))
        shutil.rmtree(cache, ignore_errors=True)
    print(f"skverify check {args.spec or '(embedded default)'}: {args.runs} runs each, "
          f"backend {args.backend}, {os.cpu_count()} cores")
    for name, rows in figures.items():
        wall = statistics.median(r[0] for r in rows)
        cpu = statistics.median(r[1] for r in rows)
        print(f"  {name:<15} wall {wall:6.2f} s   cpu {cpu:6.2f} s")
    print(f"  exit status {last.returncode}; {last.stdout.strip().splitlines()[-1]}")

    # where a cold run's time goes (this process; workers' CPU not counted in 'cpu')
    from stationkeep_cli.backends import Decider
    from stationkeep_cli.commands.support import load_model
    from stationkeep_cli.prove.plans import drive
    from stationkeep_cli.prove.reach_build import built_reach
    from stationkeep_cli.prove.spec_claims import model_plan
    cache = Path(tempfile.mkdtemp(prefix="skverify-bench-"))
    stages = []
    t, c = time.perf_counter(), time.process_time()
    model = load_model(Path(args.spec) if args.spec else None)
    stages.append(("load spec + model", time.perf_counter() - t, time.process_time() - c))
    t, c = time.perf_counter(), time.process_time()
    built_reach(model)
    stages.append(("reachability obligations", time.perf_counter() - t, time.process_time() - c))
    t, c = time.perf_counter(), time.process_time()
    with Decider(args.backend, timeout_s=args.timeout, cache_dir=cache) as decider:
        claims = drive(model_plan(model), decider)
        stats = dict(decider.stats)
    stages.append(("proof search", time.perf_counter() - t, time.process_time() - c))
    shutil.rmtree(cache, ignore_errors=True)
    print("  stages of a cold run (in-process):")
    for name, wall, cpu in stages:
        print(f"    {name:<26} wall {wall:6.2f} s   cpu (this process) {cpu:6.2f} s")
    print(f"    {len(claims)} claims, decider stats: "
          + ", ".join(f"{k}={v if not isinstance(v, float) else round(v, 2)}"
                      for k, v in stats.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
