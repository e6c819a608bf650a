"""Exact interval arithmetic (backends/intervals.py) against z3 alone on implications over
bounded sets: not a test.

    python bench/bench_intervals.py [--timeout S]

Families written here (no corpus file): a box or a ball as hypothesis, a dense polynomial of
degree 6..20 with decimal coefficients as conclusion, its bound 2 % above the maximum sampled
on the set ("above": usually true -- the sampled maximum may miss the true one) and 2 % below
it ("below": false).  Per instance: the answer and CPU seconds of ``decide_on_boxes`` (boxes
examined; a counterexample is re-checked exactly: "cex ok") and of the z3 backend called
directly.
"""
from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

import sympy
from sympy import Rational as Q

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from stationkeep_cli.backends.base import falsifies  # noqa: E402
from stationkeep_cli.backends.intervals import decide_on_boxes  # noqa: E402
from stationkeep_cli.backends.registry import REGISTRY  # noqa: E402
from stationkeep_cli.backends.simplify import simplified_parts  # noqa: E402
from stationkeep_cli.obligation import Obligation, Provenance  # noqa: E402

x, y = sympy.symbols("x y", real=True)


def _polynomial(rng, degree: int):
    return sum(Q(rng.randint(-9999, 9999), 10 ** rng.randint(3, 5)) * x**i * y**(d - i)
               for d in range(degree + 1) for i in range(d + 1) if rng.random() < 0.7)


def _sampled_max(p, hyp, rng) -> float:
    f = sympy.lambdify((x, y), p)
    best = -float("inf")
    for _ in range(20000):
        if hyp == "box":
            px, py = rng.uniform(-1, -0.5), rng.uniform(1, 1.5)
        else:
            while True:
                px, py = rng.uniform(-1.4, -0.6), rng.uniform(1.6, 2.4)
                if (1 + px)**2 + (py - 2)**2 <= 0.16:
                    break
        best = max(best, f(px, py))
    return best


def _instances(rng):
    box = (Q(-1) <= x) & (x <= Q(-1, 2)) & (Q(1) <= y) & (y <= Q(3, 2))
    ball = (1 + x)**2 + (-2 + y)**2 <= Q(4, 25)
    for degree in (6, 10, 14, 20):
        for name, hyp in (("box", box), ("ball", ball)):
            p = _polynomial(rng, degree)
            m = _sampled_max(p, name, rng)
            for truth, factor in (("above", 1.02), ("below", 0.98)):
                bound = m + (factor - 1) * max(1.0, abs(m))
                yield (f"{name} degree {degree} {truth}",
                       sympy.Implies(hyp, p <= Q(round(bound * 10**6), 10**6)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--timeout", type=float, default=5.0)
    args = ap.parse_args()
    z3 = REGISTRY["z3"]()
    print(f"{'instance':28s} {'intervals':>14s} {'cpu s':>7s} {'boxes':>6s}  {'z3':>8s} {'cpu s':>7s}")
    for name, formula in _instances(random.Random(20261218)):
        ob = Obligation(id=name, formula=formula, description="", provenance=Provenance("bench"),
                        kind="implication")
        t = time.process_time()
        answers = [decide_on_boxes(p, deadline=time.monotonic() + args.timeout)
                   for p in simplified_parts(formula)]
        cpu = time.process_time() - t
        verdict = ("proved" if all(a and a.verdict == "proved" for a in answers) else
                   next((a.verdict for a in answers if a and a.verdict != "proved"), "n/a"))
        boxes = sum(a.boxes for a in answers if a)
        for a in answers:
            if a and a.verdict == "counterexample":
                verdict = "cex ok" if falsifies(ob, a.point) is True else "CEX BAD"
        t = time.process_time()
        r = z3.check(ob, args.timeout)
        print(f"{name:28s} {verdict:>14s} {cpu:7.2f} {boxes:6d}  {str(r.verdict):>8s} "
              f"{time.process_time() - t:7.2f}", flush=True)


if __name__ == "__main__":
    main()
