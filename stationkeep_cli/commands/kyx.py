"""``skverify import`` and ``skverify check-kyx``: KeYmaera X archives, checked locally."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from .support import handle_errors, save_run, write_atomic
from ..kyximport.runner import cpu_count

__all__ = ["import_command", "check_kyx_command", "render_table", "entry_cache"]

KYX_EXIT = """Exit status (check-kyx): 0 iff every checked entry is proved and at least one was
checked (entries outside the supported shape are listed as unsupported and not checked; with
--strict they fail too); 1 otherwise (some entry false, not proved, unknown, or in
error: an entry that does not parse, an internal error); 2 bad input (the file cannot be read, is
empty or has no entry that can be located, or a flag); 130 interrupted (Ctrl-C: the table so far
is printed).

\b
--json prints one object: file, jobs, wall_seconds, interrupted, summary (a count per verdict:
proved, false, not_proved, unknown, unsupported, error) and entries, each with: entry (name),
index, verdict (one of those), reason, seconds (summed wall time of its tasks), cpu_seconds,
unknown_cpu_seconds (CPU of its tasks that ended unknown), backend, spec (the name import
writes), invariant and invariant_source (the invariant that proved it or the one reported),
methods (mode -> rule that proved its invariance), premise (the failing premise, or where the
counterexample comes from), counterexample (dL name -> exact value: the initial state of a
false entry, or the state where the premise fails), time (false entries: the duration of the
counterexample run, exact; "0" for a state of the precondition outside the postcondition) and
trajectory (violated in simulation only: [t, {name: value}] samples, floats) and cached (true
when the verdict was kept from an earlier run: its seconds are 0); the object's cached counts
those entries."""

IMPORT_EXIT = """Exit status (import): 0 when every entry was written or skipped as unsupported; 1 when
some entry does not parse or hit an internal error; 2 bad input (the file cannot be read, has no
entry, or a flag)."""

# a plain path: read_archive reports a missing file or a directory as one `file: error:` line
_archive_argument = click.argument("archive", type=click.Path(path_type=Path))
_jobs_option = click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
                            help="Worker processes [default: the number of CPUs].")
_timeout_option = click.option("--timeout", type=click.FloatRange(min=0.1), default=10.0,
                               show_default=True,
                               help="Time limit per obligation, in seconds (a worker stuck past "
                                    "it is killed; the search for a counterexample run of an "
                                    "entry gets 1.5x).")
_backend_option = click.option("--backend", default="z3", show_default=True,
                               type=click.Choice(["z3", "cvc5", "qepcad", "all", "auto"]),
                               help="Decision procedure for the obligations: one backend, all "
                                    "(every backend, verdicts combined), or auto (the installed "
                                    "backends race per obligation, answers cached; "
                                    "$SKVERIFY_NO_CACHE=1 bypasses the cache).")


def entry_cache(backend: str, timeout: float, hints: bool = True, generate: bool = True,
                cache_dir: Path | None = None):
    """The kept verdicts of check-kyx for these options (kyximport/entry_cache.py), salted by
    skverify's code and the deciders' versions (memo.report_key); None with
    ``$SKVERIFY_NO_CACHE``."""
    import os

    from ..kyximport.entry_cache import EntryCache
    from ..resources import cache_directory
    from .memo import report_key
    if os.environ.get("SKVERIFY_NO_CACHE"):
        return None
    salt = report_key(b"check-kyx entry", dict(backend=backend, timeout=timeout, hints=hints,
                                                generate=generate))
    return EntryCache(cache_directory(cache_dir) / "kyx-entries", salt)


def _load(archive: Path, text: str | None = None):
    from ..kyximport.check import ArchiveError, read_archive
    from ..kyximport.convert import Skipped, convert_archive
    text = read_archive(archive) if text is None else text
    items = convert_archive(text, str(archive))
    if not items:
        raise ArchiveError(f"{archive}: error: no archive entry in the file")
    if all(isinstance(it, Skipped) and it.entry is None and it.verdict == "error"
           for it in items):
        # no entry could be located at all: the file is bad input (empty, headerless, ...)
        msg = items[0].reason
        msg = msg[len("does not parse: "):] if msg.startswith("does not parse: ") else msg
        raise ArchiveError(msg.splitlines()[0] if msg else f"{archive}: error: no entry")
    return items


def _check_backend(backend: str):
    from ..backends import get_backends
    if backend == "auto":
        from ..backends import Decider
        try:
            Decider("auto", cache=False).close()
        except ValueError as exc:
            raise click.UsageError(str(exc)) from None
        return
    try:
        get_backends(backend)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None


@click.command("import", epilog=IMPORT_EXIT)
@_archive_argument
@click.option("-o", "--output", "outdir", type=click.Path(path_type=Path, file_okay=False),
              default=Path("."), show_default=True, help="Folder for the specs.")
@_jobs_option
@_timeout_option
@_backend_option
@handle_errors
def import_command(archive, outdir, jobs, timeout, backend):
    """Turn the entries of a KeYmaera X archive into skverify specs.

    Every entry of the shape  pre -> [ODE] post  or  pre -> [{ODE_1 ++ ... ++ ODE_n}*] post
    (polynomial right-hand sides, optional domains, tests before the ODEs as guards) becomes
    DIR/<name>.yaml, with the invariant from @invariant(...) or from a loop(...)/dC(...)/
    diffInvariant(...) argument of its tactics.  When the entry gives none, the postcondition,
    the precondition, both, and the domain are tried (that runs the checker) and the first that
    is proved inductive is written; otherwise the entry is skipped.  Prints the files written
    and the skipped entries with the reason.

    The specs have no method: key, so skverify check decides them by the same proof search as
    check-kyx (dW, dI, Darboux, barrier, differential cuts, LZZ); check-kyx also uses the
    guards and tests of loop branches, which the spec drops (more runs: sound, but it may
    then prove less).  An entry shown false (a real counterexample) is skipped with it, and so
    is one read through a polynomial abstraction that over-approximates it (exp, sin, cos:
    check-kyx decides those).

    A loop of one ODE followed by its jumps (pre -> [{ODE; {?G1; resets1 ++ ...}}*] post, as
    the bouncing ball) becomes a spec with transitions once check-kyx proves it, with the loop
    invariant that proved it.  Other entries of dL's box fragment are checked by check-kyx
    only (listed as skipped).
    """
    from ..kyximport.check import check_imported
    from ..kyximport.convert import BoxProblem, Imported
    from ..report import plural
    _check_backend(backend)
    items = _load(archive)
    # every entry is checked: guesses to pick the invariant, given invariants to report
    # whether the spec written will prove
    convertible = [it for it in items if isinstance(it, (Imported, BoxProblem))]
    decided = {}
    if convertible:
        outcomes, interrupted = check_imported(convertible, jobs=jobs or cpu_count(),
                                               timeout=timeout, backend=backend)
        decided = {o.index: o for o in outcomes}
        if interrupted:
            click.echo("interrupted", err=True)
            sys.exit(130)
    written, skipped, bad = [], [], 0
    for it in items:
        if isinstance(it, BoxProblem):
            path, why = _automaton_spec(it, decided[it.index], outdir)
            if path is None:
                skipped.append((it.entry, why))
            else:
                written.append(path)
                click.echo(str(path))
            continue
        if not isinstance(it, Imported):
            skipped.append((it.entry, it.reason))
            bad += it.verdict == "error"
            continue
        path, why, error = _imported_spec(it, decided, outdir)
        bad += error
        if path is None:
            skipped.append((it.entry, why))
            continue
        written.append(path)
        click.echo(str(path))
    if skipped:
        click.echo(f"skipped {len(skipped)} of {plural(len(items), 'entry', 'entries')}:")
        for name, reason in skipped:
            click.echo(f"  {name or '<header>'}: {reason}")
    sys.exit(1 if bad else 0)


def _imported_spec(it, decided: dict, outdir: Path) -> tuple:
    """The spec of an imported entry written to ``outdir``: (its path, None, False), or (None,
    why it is skipped, whether that is an error)."""
    from ..kyximport.check import roundtrip_problems
    if it.over_approximates:
        # the spec would be the abstraction, whose states include some the entry never
        # reaches: `skverify check` could refute it where the entry is true
        return None, (f"{it.over_approximates}: it over-approximates the entry, so a spec "
                      "of it is not written (check-kyx decides it)"), False
    cand = it.given_candidates[0] if it.given_candidates else None
    if cand is None:
        o = decided[it.index]
        if o.verdict != "proved":
            what = {"false": "the problem is false",
                    "not_proved": "not proved"}.get(o.verdict, o.verdict)
            return None, f"{what}: {o.reason}", o.verdict == "error"
        cand = it.candidates[o.candidate]
    problems = roundtrip_problems(it, cand)
    if problems:
        return None, "internal: the spec does not round-trip: " + "; ".join(problems), True
    path = outdir / f"{it.spec_name}.yaml"
    # no method key: skverify check searches the same rules (method: auto)
    write_atomic(path, _generated_comment(it.spec_yaml(cand), cand))
    return path, None, False


def _generated_comment(text: str, cand) -> str:
    """A spec whose invariant was generated (kyximport/generated.py) says so in a comment above
    its invariant: key."""
    from ..kyximport.generated import GENERATED_SOURCE
    if not cand.source.startswith(GENERATED_SOURCE):
        return text
    return text.replace("\n    invariant: ", "\n    # invariant generated by skverify (the entry "
                        "gives none; skverify invariant)\n    invariant: ", 1)


def _automaton_spec(box, outcome, outdir: Path):
    """A proved box-fragment entry in the automaton shape (kyximport/automaton.py) -> the
    spec written (its path, None) or (None, why not)."""
    from ..errors import SpecError, Unsupported
    from ..kyximport.automaton import automaton_shape, automaton_spec_yaml
    from ..kyximport.boxcheck import loop_invariant_of
    from ..spec.loader import load_spec_text
    from ..spec.model import build_model
    if outcome.verdict != "proved":
        what = {"false": "the problem is false", "not_proved": "not proved"}.get(
            outcome.verdict, outcome.verdict)
        return None, f"{what}: {outcome.reason}"
    try:
        automaton_shape(box)
    except Unsupported as exc:
        return None, f"proved by check-kyx, but no spec is written ({box.why_not_spec}; {exc})"
    inv = loop_invariant_of(box, outcome)
    if inv is None:
        return None, "proved, but its loop invariant is not known to the spec writer"
    text = automaton_spec_yaml(box, inv)
    try:
        build_model(load_spec_text(text, f"<{box.spec_name}.yaml>"))
    except SpecError as exc:
        return None, f"internal: the spec does not load: {exc}"
    path = outdir / f"{box.spec_name}.yaml"
    write_atomic(path, text)
    return path, ""


_MARK = {"proved": "proved", "false": "FALSE", "not_proved": "not proved", "unknown": "unknown",
         "unsupported": "unsupported", "error": "ERROR"}


def render_table(report, *, verbose: bool = False, jobs: int | None = None) -> str:
    lines = []
    for o in report.outcomes:
        idle = (o.verdict == "unsupported" and not o.seconds) or o.reason == "interrupted"
        secs = "      -  " if idle else f"{o.seconds:7.2f}s"
        lines.append(f"{_MARK[o.verdict]:<11}  {secs}  {o.backend or '-':<5}  {o.entry or '<header>'}")
        if o.verdict != "proved" or verbose:
            if o.reason:
                lines.append(f"{'':13}{o.reason}")
            if o.counterexample and o.verdict in ("false", "not_proved", "unknown"):
                what = ("initial state" if o.verdict == "false" else
                        "initial state of the simulated run" if o.trajectory else "state")
                cex = ", ".join(f"{k}={v}" for k, v in o.counterexample.items())
                lines.append(f"{'':13}{what}: {cex}")
            if o.verdict == "false" and o.time is not None:
                lines.append(f"{'':13}time: t = {o.time}" if o.time[:1].isdigit()
                             else f"{'':13}time: {o.time}")
            if verbose and o.methods:
                lines.append(f"{'':13}by: " + ", ".join(f"{m}: {how}" for m, how in o.methods.items()))
    c = report.counts()
    summary = (f"{c['proved']} proved, {c['false']} false, {c['not_proved']} not proved, "
               f"{c['unknown']} unknown, {c['unsupported']} unsupported")
    if c["error"]:
        summary += f", {c['error']} error"
    n = len(report.outcomes)        # (report.plural's wording, without importing report)
    tail = f" ({n} {'entry' if n == 1 else 'entries'}, {report.wall_seconds:.1f} s wall"
    kept = sum(o.cached for o in report.outcomes)
    if kept:
        tail += f", {kept} kept from an earlier run"
    tail += f", -j {jobs})" if jobs else ")"
    lines.append(f"{report.file}: {summary}{tail}")
    if report.interrupted:
        lines.append("interrupted: the entries not finished are listed as unknown")
    return "\n".join(lines)


def render_json(report, jobs: int | None = None) -> str:
    return json.dumps({"file": report.file, "entries": [o.as_json() for o in report.outcomes],
                       "summary": report.counts(), "wall_seconds": round(report.wall_seconds, 3),
                       "cached": sum(o.cached for o in report.outcomes),
                       "jobs": jobs, "interrupted": report.interrupted}, indent=2)


@click.command("check-kyx", epilog=KYX_EXIT)
@_archive_argument
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report (and nothing else).")
@_jobs_option
@_timeout_option
@_backend_option
@click.option("--strict", is_flag=True,
              help="Exit 1 unless every entry is proved (unsupported entries fail too).")
@click.option("--save-runs", "runs_dir", type=click.Path(path_type=Path, file_okay=False),
              default=None,
              help="Save the trajectory of every violation seen in simulation as "
                   "DIR/<spec>.json and DIR/<spec>.csv.")
@click.option("-v", "--verbose", is_flag=True,
              help="Also show the invariant and the rule per mode (dW, dI, dbx, barrier, dC(...), "
                   "lzz) of proved entries.")
@click.option("--no-hints", "no_hints", is_flag=True,
              help="Ignore every @invariant and tactic invariant of the archive: only the "
                   "guesses and the invariant generator (to measure the generator alone).")
@click.option("--no-cache", "no_cache", is_flag=True,
              help="Decide every entry again (the verdicts of an unchanged entry, skverify and "
                   "options are otherwise kept from the last run; $SKVERIFY_NO_CACHE=1 too).")
@handle_errors
def check_kyx_command(archive, as_json, jobs, timeout, backend, strict, verbose, runs_dir,
                      no_hints, no_cache):
    """Import every entry of a KeYmaera X archive and check it locally.

    Prints one line per entry -- verdict, seconds (the summed time of its tasks), backend, name --
    and a summary  N proved, N false, N not proved, N unknown, N unsupported.

    \b
    proved       every premise of an invariant proved (init, invariance by the rule shown
                 with -v, post);
    false        a real counterexample, shown with its initial state and time: a state of the
                 precondition outside the postcondition (t = 0), a short run found exactly,
                 or a run of an exactly solved ODE (closed-form solution) certified exactly;
    not proved   every invariant candidate and method tried and failed (the first failing
                 premise and its state are shown); a violation seen only in a numerical
                 simulation is reported here as "violated in simulation", never as false;
    unknown      a time limit was hit (or a solver gave up) before every method was tried;
    unsupported  outside the shape (the construct is named).

    A failed premise of one method is never "false".  Obligations run in parallel over -j
    worker processes, each with its own time limit; Ctrl-C stops with the table so far.

    An entry whose hints and guesses are not proved, and that is not shown false, gets an
    invariant generated (skverify invariant: atoms, first-integral level sets, Darboux
    polynomials, Lyapunov quadratics, factors of the field, SOS barriers when cvxpy is
    installed; independent subsystems part by part), checked like the others; --no-hints
    ignores the hints.
    """
    import time

    from ..kyximport.outcome import ArchiveReport, kept_outcomes, read_archive
    jobs = jobs or cpu_count()
    start = time.perf_counter()
    text = read_archive(archive)
    cache = None if no_cache else entry_cache(backend, timeout, hints=not no_hints)
    # every verdict kept: nothing is parsed, decided or even imported (no sympy, no solver)
    outcomes, keys = kept_outcomes(text, cache) if cache is not None else (None, None)
    interrupted = False
    progress = None
    if outcomes is None:
        from ..kyximport.check import check_imported
        _check_backend(backend)
        items = _load(archive, text)
        if not as_json and sys.stderr.isatty():
            total = len(items)
            count = [0]

            def progress(o):
                count[0] += 1
                click.echo(f"\r[{count[0]}/{total}] {(o.entry or '')[:60]:<60}", err=True,
                           nl=False)
        outcomes, interrupted = check_imported(items, jobs=jobs, timeout=timeout,
                                               backend=backend, on_done=progress,
                                               hints=not no_hints, cache=cache, text_keys=keys)
    if progress is not None:
        click.echo("\r" + " " * 72 + "\r", err=True, nl=False)
    report = ArchiveReport(str(archive), outcomes, time.perf_counter() - start, interrupted)
    click.echo(render_json(report, jobs) if as_json else render_table(report, verbose=verbose,
                                                                      jobs=jobs))
    if runs_dir is not None:
        _save_runs(runs_dir, outcomes)
    if interrupted:
        sys.exit(130)
    sys.exit(exit_status(report.counts(), strict))


def exit_status(c: dict, strict: bool = False) -> int:
    """0 iff every checked entry is proved (and some entry was checked); with ``strict`` no
    entry may be unsupported either."""
    checked = sum(c.values()) - c["unsupported"]
    if checked == 0 or c["proved"] != checked:
        return 1
    if strict and c["unsupported"]:
        return 1
    return 0


def _save_runs(folder: Path, outcomes) -> None:
    for o in outcomes:
        if o.trajectory:
            save_run(folder, o.spec_name or f"entry{o.index}",
                     {"entry": o.entry, "verdict": o.verdict, "reason": o.reason,
                      "initial_state": o.counterexample}, o.trajectory)