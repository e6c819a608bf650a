#!/usr/bin/env python
"""check-kyx over the KeYmaera X corpus: per archive, entries proved / false / not proved /
unknown / unsupported / error, CPU and wall seconds, and the share of CPU spent in tasks whose
obligations ended unknown (time limits).

    python bench/bench_corpus.py [CORPUS_DIR_OR_FILES ...] [-j N] [--timeout S] [--backend B]
                                 [--json OUT] [--verbose] [--baseline OLD.json] [--top N]
                                 [--decider [--cache-dir DIR | --no-cache]]

Default: every archive of corpus/modern (``$SKVERIFY_KYX_CORPUS``, else ``../shared/kyx/corpus``
next to the checkout), with the basic and essential benchmark sets first.  Each archive runs as
``skverify check-kyx`` does (the same library call, one worker pool per archive); the wall time
includes parsing and import.  ``cpu s`` is this process plus the workers' tasks.  ``parse s``
is the CPU time of parsing the archive alone, part of ``cpu s`` (timed around check-kyx's own
parse, not a second one; it used to be asserted in test_kyx_corpus.py).

``--decider``: the obligations go to one ``backends.Decider`` (persistent workers shared by
all archives, racing the backends with ``--backend auto``, the result cache in ``--cache-dir``;
``cache`` counts its hits) instead of ``tasks.check`` in the runner's workers.

The verdicts of entries are kept between runs (``check-kyx``'s entry cache,
kyximport/entry_cache.py, in ``--cache-dir`` or the user cache directory; keyed by the entry,
skverify's code and the options): a rerun of an unchanged corpus decides nothing, and an entry
whose problem was already decided (in an earlier archive of the same run) is not decided again.
``cache`` counts those entries (plus the decider's hits with ``--decider``); ``--no-cache``
decides everything (and the decider caches nothing).

``--baseline OLD.json`` (a --json output of an earlier run) lists the entries proved there and
not here, and the entries that changed between proved and false (either way: one of the two
runs would be unsound).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from stationkeep_cli.kyx import parser as kyx_parser  # noqa: E402
from stationkeep_cli.kyximport.check import VERDICTS, check_archive  # noqa: E402
from stationkeep_cli.kyximport.runner import cpu_count  # noqa: E402

FIRST = ("benchmarks-basic.kyx", "benchmarks-essential.kyx")
COLS = ("entries", "proved", "false", "not_proved", "unknown", "unsupported", "error",
        "wall s", "cpu s", "unk cpu %", "parse s", "cache")
HEAD = {"not_proved": "notprov", "unsupported": "unsupp", "unk cpu %": "unk%cpu"}


def corpus_dir() -> Path:
    env = os.environ.get("SKVERIFY_KYX_CORPUS")
    if env:
        return Path(env)
    return HERE.parent.parent / "shared" / "kyx" / "corpus"


def archives(args) -> list[Path]:
    paths = [Path(a) for a in args] or [corpus_dir() / "modern"]
    out = []
    for p in paths:
        if p.is_dir():
            files = sorted(list(p.glob("*.kyx")) + list(p.glob("*.kya")))
            files.sort(key=lambda f: (f.name not in FIRST, FIRST.index(f.name) if f.name in FIRST
                                      else 0, f.name))
            out += files
        else:
            out.append(p)
    return out


def _fmt(v) -> str:
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def _print_first_and_false(rows: list) -> None:
    """The basic + essential sets' proved count (issue 13's target) and every entry reported
    false, with its counterexample (to be read: a true entry reported false is unsound)."""
    first = [r for r in rows if r["archive"] in FIRST]
    if first:
        print(f"{' + '.join(r['archive'] for r in first)}: "
              f"{sum(r['proved'] for r in first)} of {sum(r['entries'] for r in first)} proved")
    for r in rows:
        for o in r["outcomes"]:
            if o["verdict"] == "false":
                print(f"    false: {r['archive']} {o['entry']}: {o['counterexample']}"
                      f"{'' if o['time'] in (None, '0') else ', t = ' + o['time']}")


def _print_unknown_cpu(rows: list, top: int = 5) -> None:
    """The entries that spent the most CPU in tasks that ended unknown (time limits), with
    their verdict and CPU: where the time-outs are (issue 10, section 5)."""
    worst = sorted(((o["unknown_cpu_seconds"], o["cpu_seconds"], r["archive"], o)
                    for r in rows for o in r["outcomes"] if o.get("unknown_cpu_seconds")),
                   key=lambda t: -t[0])[:top]
    if worst:
        print("most CPU in time-outs (unknown s / cpu s, verdict, entry):")
    for unk, cpu, archive, o in worst:
        print(f"    {unk:7.1f} / {cpu:7.1f}  {o['verdict']:<10} {archive} {o['entry']}")


def _print_top_cpu(rows: list, top: int) -> None:
    """The entries that cost the most CPU (their tasks' CPU in the workers; the parent's
    share -- parsing, conversion, planning -- is in the archive's ``cpu s`` only)."""
    worst = sorted(((o["cpu_seconds"], r["archive"], o) for r in rows for o in r["outcomes"]
                    if o.get("cpu_seconds")), key=lambda t: -t[0])[:top]
    tasks = sum(o.get("cpu_seconds") or 0.0 for r in rows for o in r["outcomes"])
    parent = sum(r["cpu s"] for r in rows) - tasks
    if worst:
        print(f"most CPU (cpu s, verdict, entry; the tasks' CPU, the parent's "
              f"{parent:.2f} s apart):")
    for cpu, archive, o in worst:
        print(f"    {cpu:7.2f}  {o['verdict']:<10} {archive} {o['entry']}")


class _ParseClock:
    """The CPU time of the archive parser's calls (``kyx.parser.parse_archive`` and
    ``parse_archive_entries``, as check-kyx's conversion calls them), summed."""

    def __init__(self):
        self.seconds = 0.0
        for name in ("parse_archive", "parse_archive_entries"):
            setattr(kyx_parser, name, self._timed(getattr(kyx_parser, name)))

    def _timed(self, fn):
        def timed(*args, **kw):
            t0 = time.process_time()
            try:
                return fn(*args, **kw)
            finally:
                self.seconds += time.process_time() - t0
        return timed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="*")
    ap.add_argument("-j", "--jobs", type=int, default=cpu_count())
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--backend", default="z3")
    ap.add_argument("--json", dest="json_out")
    ap.add_argument("--baseline")
    ap.add_argument("--verbose", action="store_true", help="print every entry's verdict too")
    ap.add_argument("--top", type=int, default=5, help="print the N entries costing most CPU")
    ap.add_argument("--decider", action="store_true")
    ap.add_argument("--cache-dir", type=Path)
    ap.add_argument("--no-cache", action="store_true")
    args = ap.parse_args(argv)
    files = archives(args.paths)
    if not files:
        print("no archives found (set SKVERIFY_KYX_CORPUS)", file=sys.stderr)
        return 2
    print(f"{'archive':<40}" + "".join(f"{HEAD.get(c, c):>8}" for c in COLS))
    total = {c: 0 for c in COLS}
    total.update({"wall s": 0.0, "cpu s": 0.0, "parse s": 0.0})
    unknown_cpu = 0.0
    rows = []
    decider = None
    entries = None
    if not args.no_cache:
        from stationkeep_cli.commands.kyx import entry_cache
        entries = entry_cache("z3" if args.backend == "auto" else args.backend, args.timeout,
                              cache_dir=args.cache_dir)
        if entries is not None and args.decider:
            entries.salt += ":decider"
    if args.decider:
        from stationkeep_cli.backends import Decider
        decider = Decider(args.backend, timeout_s=args.timeout, jobs=args.jobs,
                          cache=not args.no_cache, cache_dir=args.cache_dir)
    start = time.perf_counter()
    parsing = _ParseClock()
    for f in files:
        parsed = parsing.seconds
        hits = decider.stats["cache_hits"] if decider else 0
        kept = entries.hits if entries is not None else 0
        rep = check_archive(f, jobs=args.jobs, timeout=args.timeout,
                            backend="z3" if args.backend == "auto" else args.backend,
                            decider=decider, cache=entries)
        hits = (decider.stats["cache_hits"] - hits) if decider else 0
        hits += (entries.hits - kept) if entries is not None else 0
        parse_s = parsing.seconds - parsed
        c = rep.counts()
        unk = sum(o.unknown_cpu_seconds for o in rep.outcomes)
        unknown_cpu += unk
        row = {"entries": len(rep.outcomes), **{v: c[v] for v in VERDICTS},
               "wall s": round(rep.wall_seconds, 2), "cpu s": round(rep.cpu_seconds, 2),
               "unk cpu %": round(100 * unk / rep.cpu_seconds, 1) if rep.cpu_seconds else 0.0,
               "parse s": round(parse_s, 3), "cache": hits}
        for k in COLS:
            if k != "unk cpu %":
                total[k] += row[k]
        rows.append({"archive": f.name, **row, "unknown_cpu_s": round(unk, 2),
                     "outcomes": [o.as_json() for o in rep.outcomes]})
        print(f"{f.name[:39]:<40}" + "".join(f"{_fmt(row[k]):>8}" for k in COLS), flush=True)
        if args.verbose:
            for o in rep.outcomes:
                print(f"    {o.verdict:<11} {o.seconds:6.2f}s  {o.entry}")
                if o.verdict not in ("proved",):
                    print(f"        {o.reason[:300]}")
    if decider is not None:
        decider.close()
    for k in ("wall s", "cpu s", "parse s"):
        total[k] = round(total[k], 2)
    total["unk cpu %"] = round(100 * unknown_cpu / total["cpu s"], 1) if total["cpu s"] else 0.0
    print(f"{'TOTAL':<40}" + "".join(f"{_fmt(total[k]):>8}" for k in COLS))
    _print_first_and_false(rows)
    _print_unknown_cpu(rows)
    _print_top_cpu(rows, args.top)
    try:
        load = " load average %.1f %.1f %.1f;" % os.getloadavg()
    except OSError:
        load = ""
    ru_self = resource.getrusage(resource.RUSAGE_SELF)
    ru_kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    overall_cpu = ru_self.ru_utime + ru_self.ru_stime + ru_kids.ru_utime + ru_kids.ru_stime
    total["overall cpu s"] = round(overall_cpu, 2)
    print(f"(-j {args.jobs}, --timeout {args.timeout:g} s, --backend {args.backend}"
          f"{', decider' if decider else ''};{load} {time.perf_counter() - start:.1f} s wall and "
          f"{overall_cpu:.1f} s CPU overall (getrusage: this process and all its children); "
          f"cpu s = this process + the tasks' CPU (a task decided by the decider counts its "
          f"wall time); unk%cpu = share of that in tasks whose obligations ended unknown)")
    if args.baseline:
        old = json.loads(Path(args.baseline).read_text())
        before = {(r["archive"], o["index"]): o for r in old["archives"] for o in r["outcomes"]}
        now = {(r["archive"], o["index"]): o for r in rows for o in r["outcomes"]}
        lost = [k for k, o in before.items() if o["verdict"] == "proved"
                and k in now and now[k]["verdict"] != "proved"]
        flipped = [k for k, o in before.items() if k in now and
                   {o["verdict"], now[k]["verdict"]} in ({"proved", "false"},
                                                         {"proved", "refuted"})]
        print(f"baseline {args.baseline}: {sum(o['verdict'] == 'proved' for o in before.values())} "
              f"proved there; {len(lost)} of them not proved here; {len(flipped)} proved <-> false")
        for k in lost + flipped:
            print(f"    {k[0]} #{k[1]} {before[k]['entry']}: {before[k]['verdict']} -> "
                  f"{now[k]['verdict']}: {now[k]['reason'][:200]}")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({"jobs": args.jobs, "timeout": args.timeout,
                                                   "backend": args.backend, "archives": rows,
                                                   "total": total}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
