"""``skverify check`` and ``skverify generate``: the pipeline, one call per stage.

spec -> model -> claims (obligations, decided by proof search) -> (render to .kyx | report)
"""
from __future__ import annotations

import sys
from pathlib import Path

import click

from ..errors import SpecError
from .support import EXIT_CODES, handle_errors, load_model, save_run, spec_argument, write_atomic

__all__ = ["check_command", "generate_command", "decider_options", "make_decider"]

CHECK_EPILOG = EXIT_CODES + """

Verdicts of claims: proved (by the rule named), false (a real counterexample, certified
exactly), not proved (every method tried; each one's first failing premise is named), unknown
(a time limit or an unsupported construct), conditional (every obligation proved, but the proof
assumes what is listed). Obligations, the premises of one method: proved, failed (a state where
that premise does not hold: it says nothing about the claim), unknown, error."""



def decider_options(fn):
    """--backend, --timeout, --jobs, --no-cache: how obligations are decided."""
    for opt in reversed([
        click.option("--timeout", "timeout", type=click.FloatRange(min=0.1), default=30.0,
                     show_default=True, help="Time limit per obligation, in seconds (hard: the "
                     "decision runs in a worker process that is killed at the limit)."),
        click.option("--backend", "backend", default="auto", show_default=True,
                     type=click.Choice(["auto", "z3", "cvc5", "qepcad", "all"]),
                     help="Decision procedure: 'auto' races the installed ones (first proof or "
                          "exactly re-checked counterexample wins); 'all' runs every installed "
                          "one on every obligation and reports disagreements."),
        click.option("-j", "--jobs", "jobs", type=click.IntRange(min=1), default=None,
                     help="Worker processes (default: the number of cores)."),
        click.option("--no-cache", "no_cache", is_flag=True,
                     help="Do not read or write the result cache (under $XDG_CACHE_HOME/skverify)."),
    ]):
        fn = opt(fn)
    return fn


def make_decider(backend: str, timeout: float, jobs, no_cache: bool):
    from ..backends import Decider
    try:
        return Decider(backend, timeout_s=timeout, jobs=jobs, cache=not no_cache)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None


@click.command(epilog=CHECK_EPILOG)
@spec_argument
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report (and nothing else) on stdout.")
@click.option("--junit", "junit", type=click.Path(path_type=Path, dir_okay=False),
              help="Also write a JUnit XML report (one test case per claim) to this file.")
@decider_options
@click.option("--only", "only", metavar="PREFIX", multiple=True,
              help="Check only the claims whose id starts with PREFIX (repeatable), and what "
                   "they rest on.")
@click.option("-v", "--verbose", is_flag=True,
              help="Show every obligation tried, also the premises of methods that did not apply.")
@click.option("--falsify", "falsify_n", type=click.IntRange(min=0), default=0, metavar="N",
              help="Before the proof, simulate N seeded samples per claim (safety invariants, "
                   "reachability lemmas); a trajectory that breaks one is reported as "
                   "violated-in-simulation (exit 1) and saved. Never counts as a proof.")
@click.option("--seed", "seed", type=int, default=0, show_default=True,
              help="Seed of --falsify's samples (runs are reproducible).")
@click.option("--falsify-dir", "falsify_dir", type=click.Path(path_type=Path, file_okay=False),
              default=Path("skverify-falsify"), show_default=True,
              help="Folder for --falsify's counterexample trajectories, and for runs seen "
                   "violating a claim in a simulation during the proof search (CSV and JSON).")
@handle_errors
def check(spec, as_json, junit, timeout, backend, jobs, no_cache, only, verbose, falsify_n,
          seed, falsify_dir):
    """Decide every claim of SPEC locally, exactly: safety properties, the coherence
    invariant, the abstraction links, the reachability lemmas and Theorem 2.

    Each claim is decided by proof search (dW, dI, Darboux, barrier, differential cuts, LZZ;
    first that holds) and, when no proof is found, by a search for a real counterexample.
    Prints one line per claim, then the obligations, then a summary.
    """
    memo_key = None
    if not no_cache and not falsify_n:
        memo_key = _report_key(spec, dict(command="check", json=as_json, junit=bool(junit),
                                          backend=backend, timeout=timeout, only=list(only),
                                          verbose=verbose))
        if memo_key and _replay(memo_key, junit):
            return

    model = load_model(spec)
    if not model.safety and "reachability" not in (model.spec.data or {}):
        raise SpecError("nothing to check: the spec has no 'safety:' and no 'reachability:' "
                        "block", file=model.source, line=1)
    if not only and not falsify_n:   # the longest part: started before the imports below
        from ..prove.reach_build import start_build
        start_build(model)
    from ..prove.plans import drive
    from ..prove.spec_claims import claim_ids, interrupted_claims, model_plan, select
    from ..report import exit_code, render_json, render_junit, render_text
    if only and not select(model, tuple(only)):
        raise SpecError(f"--only {' '.join(only)}: no claim matches (the claims are: "
                        f"{', '.join(claim_ids(model))})", file=model.source)
    violated_in_simulation = False
    if falsify_n:   # simulation first: a counterexample trajectory, never a proof
        from ..commands.sim import run_falsification
        ftext, fjson, violated_in_simulation = run_falsification(model, falsify_n, seed,
                                                                falsify_dir, only=only)
        if not as_json:
            click.echo(ftext + "\n")
    decider = make_decider(backend, timeout, jobs, no_cache)
    recorder = Recorder(decider)
    interrupted = False
    try:
        with decider:
            claims = drive(model_plan(model, tuple(only)), recorder)
    except KeyboardInterrupt:        # (drive closed the plan: a build's children are gone)
        interrupted = True
        claims = interrupted_claims(model, _listable(model, tuple(only)), recorder.decided)
    stats = dict(getattr(decider, "stats", {}) or {})
    notes = [f"backend {n} is not installed: not used"
             for n in stats.get("missing_backends", ())]
    for c in claims:                 # a run seen violating a claim in simulation only: kept
        run = getattr(c, "witness", None)
        if run is not None and not run.certified and run.trajectory:
            path = save_run(falsify_dir, c.id.replace("/", "-"),
                            {"claim": c.id, "verdict": c.verdict.value, "reason": run.reason,
                             "initial_state": {k: str(v) for k, v in run.state.items()}},
                            run.trajectory)
            notes.append(f"{c.id}: the run seen in simulation is saved in {path}")
    if as_json:
        report = render_json(model.source, claims, stats=stats, interrupted=interrupted)
        if falsify_n:
            import json
            report = json.dumps({**json.loads(report), "falsification": fjson}, indent=2)
    else:
        report = render_text(model.source, claims, verbose=verbose, stats=stats,
                             interrupted=interrupted, notes=notes)
    click.echo(report)
    junit_text = render_junit(model.source, claims) if junit else None
    if junit:
        write_atomic(junit, junit_text)
    status = max(exit_code(claims, interrupted), 1 if violated_in_simulation else 0)
    if memo_key and not interrupted and all(c.verdict.value != "unknown" for c in claims):
        from ..commands.memo import store_report
        store_report(memo_key, report, status, {"junit": junit_text})
    sys.exit(status)


def _report_key(spec: Path | None, options: dict) -> str | None:
    """The memo key of a report (memo.py), None when the spec cannot be read (the ordinary
    path then reports why)."""
    from ..commands.memo import report_key
    from ..spec.loader import default_spec_path
    try:
        data = Path(spec).read_bytes() if spec is not None else default_spec_path().read_bytes()
    except OSError:
        return None
    return report_key(data, {**options, "spec": str(spec)})


def _replay(key: str, junit: Path | None) -> bool:
    """Print a kept report (and write its JUnit file) and exit with its status; False on a
    miss."""
    from ..commands.memo import load_report
    hit = load_report(key)
    if hit is None or (junit and not isinstance(hit.get("junit"), str)):
        return False
    click.echo(hit["stdout"])
    if junit:
        write_atomic(junit, hit["junit"])
    click.echo("(the whole report from the cache: spec, skverify, deciders and options "
               "unchanged; --no-cache decides again)", err=True)
    sys.exit(hit["exit"])


def _listable(model, only: tuple) -> tuple:
    """The claims an interrupted run lists: ``only``, without the reachability claims while
    their obligations are not built (listing them would build them first, after Ctrl-C)."""
    from ..obligations.reach import obligations_built
    from ..prove.spec_claims import claim_ids
    if obligations_built(model) or "reachability" not in (model.spec.data or {}):
        return only
    listed = tuple(c for c in claim_ids(model, reachability=False)
                   if not only or any(c.startswith(p) for p in only))
    return listed or ("-",)             # a prefix no claim id has: none ("()" would be all)


class Recorder:
    """A decider that remembers every (obligation, result) it has returned (the table so far,
    when a run is interrupted)."""

    def __init__(self, decider):
        self.decider = decider
        self.decided: list = []

    def start(self):
        self.decider.start()

    def decide(self, obligations):
        results = self.decider.decide(obligations)
        self.decided.extend(zip(obligations, results))
        return results


@click.command(epilog=EXIT_CODES)
@spec_argument
@click.option("-o", "--output", "outdir", type=click.Path(path_type=Path, file_okay=False),
              default=Path("."), show_default=True, help="Folder for the .kyx archives.")
@decider_options
@handle_errors
def generate(spec, outdir, timeout, backend, jobs, no_cache):
    """Render KeYmaera X archives (.kyx) for SPEC's theorems.

    The claims are decided first (as by `check`, with the same cache): each mode's tactic is
    the one of the rule that proved it there, and every obligation of those proofs becomes a
    Lemma. Each archive is re-parsed by skverify's own KeYmaera X parser before it is written;
    a file that does not parse is never left behind (exit 1).
    """
    from ..prove.plans import drive
    from ..prove.spec_claims import model_plan
    from ..render import archive_obligations, render_archives, self_check

    model = load_model(spec)
    with make_decider(backend, timeout, jobs, no_cache) as decider:
        claims = drive(model_plan(model), decider)
    model = _with_generated_invariants(model, claims)
    obligations = archive_obligations(model, claims)
    proofs = {c.id: c.proofs for c in claims}
    archives = render_archives(model, obligations, proofs)
    for name, text in archives.items():
        self_check(name, text, model, obligations)
    for name, text in archives.items():
        path = outdir / name
        write_atomic(path, text)
        click.echo(str(path))
    _echo_programs(model)
    unstated = {f"safety/{p.name}" for p in model.safety.values() if p.invariant is None}  # none found
    for c in claims:
        if c.id in unstated:
            click.echo(f"warning: {c.id}: the spec gives no invariant and none was generated; "
                       f"no ArchiveEntry is written for it (only the Lemmas of its proof, if any)",
                       err=True)
        elif c.id == "reachability" and not c.attempts:  # the block could not be built
            # (symbolic constants: one unknown claim with no obligations; the chain theorem
            # of a block that was built has the same id, and its lemmas are written)
            click.echo(f"warning: reachability is {c.verdict} here ({c.reason}); no entry is "
                       f"written for its lemmas", err=True)
        elif c.kind == "safety" and c.verdict.value != "proved":
            click.echo(f"warning: {c.id} is {c.verdict} here; its archive entry uses ODE(1) "
                       f"where no rule proved a mode", err=True)


def _with_generated_invariants(model, claims):
    """The model with each invariant the tool generated (the spec gave none) written in, so
    that its archive entry states and uses it."""
    from dataclasses import replace
    found = {c.id: c.invariant for c in claims if c.invariant is not None}
    if not found:
        return model
    safety = {n: (replace(p, invariant=found[f"safety/{n}"]) if p.invariant is None
                  and f"safety/{n}" in found else p) for n, p in model.safety.items()}
    return replace(model, safety=safety)


def _echo_programs(model) -> None:
    """The hybrid program of each claim about an automaton (its dL encoding with the mode
    variable q; the archive numbers the modes q = 1, 2, ... in spec order)."""
    from ..render.hybrid import is_automaton
    for prop in model.safety.values():
        if is_automaton(model, prop):
            from ..obligations.safety import program_text
            click.echo(f"safety/{prop.name}: program {program_text(model, prop)}")


# Commands of the other stages: name -> "module:attribute", imported only when used (so that
# `skverify check` does not pay for the simulation or import code).


check_command = check
generate_command = generate
