"""Timings of the deciders' front door (backends/decide.py): not a test.

    python bench/bench_decide.py [--quick]

1. the default spec's obligations: cold cache vs warm, ``auto`` (the race) vs ``z3`` alone;
2. tests/cases.py (true and false claims): the same;
3. QEPCAD B's share of the race (``qepcad_suits``): each backend alone on families of true
   claims by number of variables and degree, time limit 5 s;
4. z3's strategies (``z3backend.STRATEGIES``: the nlsat tactic first, z3's QF_NRA strategy as
   the fall-back) against QF_NRA alone (the former single solver), the z3 backend called
   directly on the obligations of 1 and 2 and on the families of 3 (time limit 5 s): answers,
   where they differ, and seconds (best of three for 1 and 2).

Wall seconds, and CPU seconds of this process plus every process it started (workers, racers,
solver children: ``RUSAGE_CHILDREN`` after the Decider is closed and its workers reaped).
"""
from __future__ import annotations

import math
import resource
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import sympy

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from stationkeep_cli.backends import Decider, Verdict  # noqa: E402
from stationkeep_cli.backends.decide import qepcad_suits  # noqa: E402
from stationkeep_cli.obligation import Obligation, Provenance  # noqa: E402


def cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def run(obs, backend, cache_dir, timeout_s=30.0):
    c0, t0 = cpu(), time.perf_counter()
    with Decider(backend, timeout_s=timeout_s, cache_dir=cache_dir) as d:
        results = d.decide(obs)
        stats = dict(d.stats)
    return time.perf_counter() - t0, cpu() - c0, results, stats


def table(title, obs):
    print(f"\n## {title} ({len(obs)} obligations)\n")
    print("| backend | run | wall s | CPU s | verdicts | cache hits | sampled | unknown s |")
    print("|---|---|---|---|---|---|---|---|")
    for backend in ("auto", "z3"):
        cache = tempfile.mkdtemp(prefix="skverify-bench-")
        for label in ("cold", "warm"):
            wall, cpu_s, results, st = run(obs, backend, cache)
            verdicts = ", ".join(f"{n} {v}" for v, n in sorted(Counter(
                str(r.verdict) for r in results).items()))
            print(f"| {backend} | {label} | {wall:.2f} | {cpu_s:.2f} | {verdicts} | "
                  f"{st['cache_hits']} | {st['sampled']} | {st['unknown_seconds']:.2f} |")


def families():
    """True claims: (name, n variables, degree, formula)."""
    out = []
    for n in (1, 2, 3, 4, 5):
        xs = sympy.symbols(f"x1:{n + 1}", real=True)
        for d in (2, 4, 8, 16, 24):
            # AM-GM: sum x_i^d + c >= (n + 1) * prod |x_i|^(d/(n+1))... kept polynomial:
            # sum x_i^d + 1 >= d-th power mean bound, written as a disc containment
            s = sum(x ** 2 for x in xs)
            f = sympy.Implies(s <= 1, sum(x ** d for x in xs) <= 1)
            out.append((f"ball-in-{d}", n, d, f))
        if n <= 4:
            f = sympy.Ge(sum(x ** 4 for x in xs) + 1, 2 * xs[0] ** 2 if n else 0)
            out.append(("quartic", n, 4, f))
    return out


def qepcad_share(timeout_s=5.0):
    print("\n## each backend alone, true claims (time limit 5 s): wall s, '-' = not proved\n")
    print("| family | n | degree | qepcad_suits | z3 | cvc5 | qepcad |")
    print("|---|---|---|---|---|---|---|")
    for name, n, d, f in families():
        ob = Obligation(f"{name}/{n}/{d}", f, "", Provenance("bench"), "implication")
        row = []
        for backend in ("z3", "cvc5", "qepcad"):
            try:
                with Decider(backend, timeout_s=timeout_s, cache=False, jobs=1) as dec:
                    t0 = time.perf_counter()
                    r = dec.decide([ob])[0]
                    wall = time.perf_counter() - t0
            except ValueError:
                row.append("absent")
                continue
            row.append(f"{wall:.2f}" if r.verdict is Verdict.PROVED else "-")
        print(f"| {name} | {n} | {d} | {qepcad_suits(f)} | " + " | ".join(row) + " |")


def z3_strategies(title, obs, timeout_s=5.0, repeats=3):
    from stationkeep_cli.backends import z3backend
    configurations = {"nlsat, then QF_NRA": z3backend.STRATEGIES,
                      "QF_NRA alone": (("QF_NRA", z3backend.qf_nra_solver, None),)}
    best = {name: [math.inf] * len(obs) for name in configurations}
    answers = {name: [None] * len(obs) for name in configurations}
    backend = z3backend.Z3Backend()
    try:
        for _ in range(repeats):
            for i, ob in enumerate(obs):
                for name, strategies in configurations.items():
                    z3backend.STRATEGIES = strategies
                    r = backend.check(ob, timeout_s)
                    best[name][i] = min(best[name][i], r.seconds)
                    answers[name][i] = str(r.verdict)
    finally:
        z3backend.STRATEGIES = configurations["nlsat, then QF_NRA"]
    print(f"\n## z3 strategies: {title} ({len(obs)} obligations, time limit {timeout_s:g} s)\n")
    print("| strategies | verdicts | seconds | answers unlike QF_NRA alone |")
    print("|---|---|---|---|")
    for name in configurations:
        verdicts = ", ".join(f"{n} {v}" for v, n in sorted(Counter(answers[name]).items()))
        differ = sum(a != b for a, b in zip(answers[name], answers["QF_NRA alone"]))
        print(f"| {name} | {verdicts} | {sum(best[name]):.2f} | {differ} |")


def main():
    from cases import CASES
    from stationkeep_cli.commands.support import load_model
    from stationkeep_cli.obligations import build_obligations
    t0 = time.perf_counter()
    default = build_obligations(load_model(None))
    print(f"default spec: {len(default)} obligations built in {time.perf_counter() - t0:.2f} s")
    table("default spec", default)
    table("tests/cases.py", [c.obligation() for c in CASES])
    z3_strategies("default spec", default)
    z3_strategies("tests/cases.py", [c.obligation() for c in CASES])
    if "--quick" not in sys.argv:
        qepcad_share()
        z3_strategies("families of 3", [Obligation(f"{name}/{n}/{d}", f, "", Provenance("bench"),
                                                   "implication")
                                        for name, n, d, f in families()], repeats=1)


if __name__ == "__main__":
    main()
