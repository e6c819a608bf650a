#!/usr/bin/env python
"""The invariant generator (prove/invgen.py, issue 14) over the ODE entries of the KeYmaera X
corpus: per archive, the entries check-kyx proves with the archive's hints (``@invariant``,
tactic invariants, and the obvious guesses) against those the generator proves alone (no hint
read), CPU seconds per entry, and which stage found each conjunct and which rule proved it.

    python bench/bench_invgen.py [ARCHIVES_OR_DIRS ...] [--timeout S] [--budget S]
                                 [--degree N] [--json OUT] [--verbose] [--no-baseline]

Default: the archives of corpus/modern with ODE entries (``$SKVERIFY_KYX_CORPUS``, else
``../shared/kyx/corpus``).  An ODE entry is one that converts to the loop-of-ODEs shape
(kyximport/convert.Imported).  "hints" is ``check_archive`` (one worker, ``--timeout`` per
obligation); "generated" runs the generator on each entry with its own decider (z3, one worker,
closed after the entry, so that the entry's CPU includes the decider's: ``cpu s``).

Soundness: an entry check-kyx shows false must never be proved by the generator (the column
``false!`` counts them: it must be 0).  The aim of issue 14: of the entries proved with hints,
at least 80 % are proved by the generator alone.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from stationkeep_cli.backends.decide import Decider  # noqa: E402
from stationkeep_cli.kyximport.check import check_imported, read_archive  # noqa: E402
from stationkeep_cli.kyximport.convert import convert_archive  # noqa: E402
from stationkeep_cli.kyximport.generated import generate_for_entry  # noqa: E402

FIRST = ("benchmarks-basic.kyx", "benchmarks-essential.kyx", "benchmarks-nonlinear2.kyx")


def corpus_dir() -> Path:
    env = os.environ.get("SKVERIFY_KYX_CORPUS")
    return Path(env) if env else HERE.parent.parent / "shared" / "kyx" / "corpus"


def archives(args) -> list:
    paths = [Path(a) for a in args] or [corpus_dir() / "modern"]
    out = []
    for p in paths:
        if p.is_dir():
            files = sorted(list(p.glob("*.kyx")) + list(p.glob("*.kya")),
                           key=lambda f: (f.name not in FIRST, f.name))
            out += files
        else:
            out.append(p)
    return out


def _cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def ode_entries(path: Path) -> list:
    try:
        items = convert_archive(read_archive(path), file=str(path))
    except Exception as exc:  # noqa: BLE001 - an archive that does not read is skipped
        print(f"{path.name}: skipped ({exc})", file=sys.stderr)
        return []
    return [i for i in items if hasattr(i, "modes") and hasattr(i, "candidates")]


def with_hints(entries: list, timeout: float) -> dict:
    """index -> check-kyx verdict (hints and guesses)."""
    outcomes, _ = check_imported(entries, jobs=1, timeout=timeout, backend="z3", generate=False)
    return {o.index: o.verdict for o in outcomes}


def generated(imp, args) -> dict:
    cpu0, wall0 = _cpu(), time.monotonic()
    with Decider("z3", timeout_s=args.timeout, jobs=1, cache=False) as decider:
        out = generate_for_entry(imp, decider, degree=args.degree, budget_s=args.budget,
                                 darboux_seconds=min(10.0, args.budget / 4))
    return {"entry": imp.entry, "closed": out.closed, "cpu": _cpu() - cpu0,
            "wall": time.monotonic() - wall0,
            "conjuncts": [{"stage": c.stage, "rules": sorted(set(c.proofs.values())),
                           "found_by": c.found_by} for c in out.conjuncts],
            "reason": out.reason, "candidates": out.tried}


def run_archive(path: Path, args) -> dict | None:
    entries = ode_entries(path)
    if not entries:
        return None
    hints = {} if args.no_baseline else with_hints(entries, args.timeout)
    rows = []
    for imp in entries:
        row = generated(imp, args)
        row["hints"] = hints.get(imp.index)
        rows.append(row)
        if args.verbose:
            print(f"  {imp.entry[:60]:60s} hints {row['hints'] or '-':10s} generated "
                  f"{'proved' if row['closed'] else 'no':6s} {row['cpu']:6.1f} s  "
                  + ", ".join(f"{c['stage']}/{'+'.join(c['rules'])}" for c in row["conjuncts"]),
                  flush=True)
    return {"archive": path.name, "entries": rows}


def summary(report: dict) -> dict:
    rows = report["entries"]
    hinted = [r for r in rows if r["hints"] == "proved"]
    return {"entries": len(rows), "hints": len(hinted),
            "generated": sum(r["closed"] for r in rows),
            "both": sum(r["closed"] for r in hinted),
            "false!": sum(r["closed"] for r in rows if r["hints"] == "false"),
            "cpu": sum(r["cpu"] for r in rows)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="*")
    ap.add_argument("--timeout", type=float, default=5.0, help="seconds per decision")
    ap.add_argument("--budget", type=float, default=60.0, help="generator seconds per entry")
    ap.add_argument("--degree", type=int, default=3)
    ap.add_argument("--json", dest="json_out")
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--no-baseline", action="store_true", help="skip the check-kyx run")
    args = ap.parse_args(argv)
    reports, totals = [], Counter()
    print(f"{'archive':34s} {'ODE':>4s} {'hints':>5s} {'gen':>4s} {'both':>4s} {'false!':>6s} "
          f"{'cpu s':>7s} {'cpu/entry':>9s}")
    for path in archives(args.paths):
        if args.verbose:
            print(path.name, flush=True)
        rep = run_archive(path, args)
        if rep is None:
            continue
        s = summary(rep)
        rep["summary"] = s
        reports.append(rep)
        totals.update(s)
        print(f"{path.name[:34]:34s} {s['entries']:4d} {s['hints']:5d} {s['generated']:4d} "
              f"{s['both']:4d} {s['false!']:6d} {s['cpu']:7.1f} {s['cpu'] / s['entries']:9.2f}",
              flush=True)
    methods = Counter(f"{c['stage']}/{'+'.join(c['rules'])}" for rep in reports
                      for r in rep["entries"] if r["closed"] for c in r["conjuncts"])
    n = max(1, totals["entries"])
    print(f"{'total':34s} {totals['entries']:4d} {totals['hints']:5d} {totals['generated']:4d} "
          f"{totals['both']:4d} {totals['false!']:6d} {totals['cpu']:7.1f} "
          f"{totals['cpu'] / n:9.2f}")
    if totals["hints"]:
        print(f"proved with hints and by the generator alone: {totals['both']}/{totals['hints']}"
              f" = {100 * totals['both'] / totals['hints']:.0f} % (aim: 80 %)")
    print("stage/rule per conjunct of the proved entries: "
          + ", ".join(f"{k} {v}" for k, v in methods.most_common()))
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(reports, indent=1), encoding="utf-8")
    return 1 if totals["false!"] else 0


if __name__ == "__main__":
    sys.exit(main())
