"""The exact SOS stage (backends/sos.py) against z3 alone on barrier and positivity premises:
not a test.

    python bench/bench_sos.py [--timeout S]

Families written here (no corpus file): the strict barrier condition ``p = 0 -> p' < 0`` of a
level set ``p = V - c`` of a polynomial Lyapunov-like function V of degree 2 or 4 in 2..4
variables under a cubic field that contracts it (true), the same with the bound moved past the
least value found by sampling (false: never proved), and Motzkin's polynomial (nonnegative, not
a sum of squares at its degree: unknown).  Per instance: the SOS stage's answer and wall
seconds (its child included) and z3's verdict and CPU seconds.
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
from stationkeep_cli.backends.registry import REGISTRY  # noqa: E402
from stationkeep_cli.backends.sos import proved_by_sos, sos_available  # noqa: E402
from stationkeep_cli.obligation import Obligation, Provenance  # noqa: E402


def _instances(rng: random.Random) -> list:
    out = []
    for n, deg in ((2, 4), (3, 2), (3, 4), (4, 2)):
        xs = sympy.symbols(f"x1:{n + 1}")
        V = sum(x ** deg for x in xs) + sum(Q(rng.randint(-3, 3), 8) * xs[i] * xs[i + 1]
                                             for i in range(n - 1))
        field = {x: -x - x ** 3 + Q(rng.randint(-2, 2), 4) * xs[(i + 1) % n]
                 for i, x in enumerate(xs)}
        dV = sympy.expand(sum(sympy.diff(V, x) * f for x, f in field.items()))
        for c in (Q(1), Q(2)):
            out.append((f"barrier n={n} deg={deg} c={c}", True,
                        sympy.Implies(sympy.Eq(V - c, 0), dV < 0)))
        out.append((f"barrier n={n} deg={deg} shifted", False,
                    sympy.Implies(sympy.Eq(V - 1, 0), dV < -1000)))
    x, y = sympy.symbols("x y")
    out.append(("motzkin", None, x**4*y**2 + x**2*y**4 - 3*x**2*y**2 + 1 >= 0))
    out.append(("motzkin - 1/1000", False, x**4*y**2 + x**2*y**4 - 3*x**2*y**2 + Q(999, 1000) >= 0))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=5.0)
    args = ap.parse_args()
    if not sos_available():
        print("clarabel is not installed (pip install skverify[sos]): nothing to measure")
        return
    z3 = REGISTRY["z3"]()
    print(f"{'instance':32s} {'truth':6s} {'sos':8s} {'s':>6s} {'z3':8s} {'s':>6s}")
    for name, truth, f in _instances(random.Random(7)):
        ob = Obligation(name, f, "", Provenance("bench"), "barrier")
        t0 = time.monotonic()
        r = proved_by_sos(ob, args.timeout)
        t_sos = time.monotonic() - t0
        t0 = time.process_time()
        z = z3.check(ob, args.timeout)
        t_z3 = time.process_time() - t0
        if r is not None and truth is False:
            raise SystemExit(f"UNSOUND: {name} proved by sos")
        print(f"{name:32s} {str(truth):6s} {'proved' if r else '-':8s} {t_sos:6.2f} "
              f"{z.verdict.name.lower():8s} {t_z3:6.2f}")


if __name__ == "__main__":
    main()
