"""Benchmark of ``skverify parameters``: where the time of a parametric analysis goes.

In this process, over one Decider (an empty cache folder unless ``--warm``): the reference
proof, the quantifier eliminations (QEPCAD B, one per premise that mentions a parameter) and
the sample checks (the ordinary check at every sample value).  Prints the seconds of each
stage, the number of premises eliminated and of sample values checked.

    python bench/bench_parameters.py [SPEC] [--at NAME=VALUE ...] [--warm]

Default: models/station_keeping_parametric.yaml at s = sqrt(2), e1 = e2 = e3 = 1/2.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "models" / "station_keeping_parametric.yaml"
DEFAULT_AT = ["s=sqrt(2)", "e1=1/2", "e2=1/2", "e3=1/2"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec", nargs="?", default=str(DEFAULT))
    ap.add_argument("--at", action="append", default=None)
    ap.add_argument("--warm", action="store_true", help="keep the decision cache")
    args = ap.parse_args()
    if not args.warm:
        os.environ["SKVERIFY_CACHE_DIR"] = tempfile.mkdtemp(prefix="skverify-bench-")

    from stationkeep_cli.backends import Decider
    from stationkeep_cli.commands.parameters import reference_at
    from stationkeep_cli.commands.support import load_model
    from stationkeep_cli.prove import parameters as par
    from stationkeep_cli.prove.plans import drive

    model = load_model(Path(args.spec))
    given = reference_at(model, tuple(args.at or (DEFAULT_AT if args.spec == str(DEFAULT)
                                                 else ())))
    stages: dict = {}
    last = [time.monotonic(), None]

    def progress(text: str) -> None:
        now = time.monotonic()
        if last[1] is not None:
            stages[last[1]] = stages.get(last[1], 0.0) + now - last[0]
        last[0], last[1] = now, text.split(":")[0].split(" ")[0]

    start = time.monotonic()
    with Decider("auto", timeout_s=30) as decider:
        analysis = par.analyse(model, lambda p: drive(p, decider), given, progress=progress)
    progress("end")
    total = time.monotonic() - start
    premises = {q.id for r in analysis.ranges for q in r.premises if q.parameters}
    samples = {tuple(sorted((k.name, str(v)) for k, v in c[0].items()))
               for r in analysis.ranges for c in r.checks}
    print(f"{args.spec}: {total:.1f}s in all")
    for name, secs in stages.items():
        print(f"  {name:<12} {secs:7.1f}s")
    print(f"  {len(premises)} premises with a parameter, {len(samples)} sample values, "
          f"{sum(len(r.uncomputed) for r in analysis.ranges)} premise sets not computed")


if __name__ == "__main__":
    main()
