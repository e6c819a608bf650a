"""``skverify parameters``: for which values of the spec's parameters each claim holds
(prove/parameters.py: a reference proof, quantifier elimination of its premises by QEPCAD B,
checks by samples on both sides of every boundary)."""
from __future__ import annotations

from pathlib import Path

import click

from ..errors import SpecError
from .check import decider_options, make_decider
from .support import handle_errors, load_model, spec_argument, write_atomic

__all__ = ["parameters_command", "reference_at"]


def reference_at(model, at: tuple) -> dict:
    """``--at NAME=VALUE`` -> {parameter symbol: exact value} (VALUE through the spec's own
    formula parser: a number such as 1/2 or sqrt(2))."""
    out = {}
    for item in at:
        name, sep, text = item.partition("=")
        name = name.strip()
        sym = model.symbols.get(name)
        if not sep or sym is None or sym not in model.parameters:
            raise click.UsageError(f"--at {item}: expected NAME=VALUE with NAME a parameter "
                                   f"({', '.join(p.name for p in model.parameters)})")
        value = model.term(text, f"value of parameter '{name}' (--at)")
        if value.free_symbols or not value.is_real:
            raise click.UsageError(f"--at {item}: the value must be a real number")
        out[sym] = value
    return out


def _value(v) -> str:
    from ..spec.formula import to_infix
    return to_infix(v)


def _check_line(p, checks) -> str:
    """The samples of one parameter: where the claim is proved, where not, where a premise
    is refuted (each value once)."""
    seen, once = set(), []
    for c in checks:
        if c[0][p] not in seen:
            seen.add(c[0][p])
            once.append(c)
    groups = [("inside proved at", [c for c in once if c[1] and c[2] == "proved"]),
              ("inside NOT proved at", [c for c in once if c[1] and c[2] != "proved"]),
              ("outside a premise is refuted at", [c for c in once if not c[1]])]
    parts = []
    for label, cs in groups:
        if cs:
            parts.append(label + " " + ", ".join(
                _value(c[0][p]) + ("" if c[1] or c[4] else " (NO COUNTEREXAMPLE)")
                + (" (proved there by another proof)" if not c[1] and c[2] == "proved"
                   else "") for c in cs))
    return "; ".join(parts)


def render(model, analysis, verbose: bool) -> list:
    from ..prove.parameters import interval_text
    lines = ["parameters: " + ", ".join(f"{p.name}: {_value(model.constants[p].facts)}"
                                        for p in model.parameters),
             "reference proof at " + ", ".join(f"{p.name} = {_value(v)}"
                                              for p, v in analysis.reference.items()), ""]
    for cid, verdict in analysis.unproved:
        lines.append(f"{cid}: {verdict} at the reference values: no range computed")
    for r in analysis.ranges:
        exact = not r.uncomputed
        slices = " & ".join(f"({interval_text(p, ivs)})" if " | " in interval_text(p, ivs)
                            else interval_text(p, ivs) for p, ivs in r.sets.items())
        lines.append(f"{r.claim} holds {'iff' if exact else 'at most for'} (this proof"
                     + (", each parameter with the others at the reference" if
                        len(r.sets) > 1 else "") + f"): {slices}")
        if verbose and len(r.sets) > 1:
            lines.append(f"  the whole set: {_value(r.formula)}")
        for p, ivs in r.sets.items():
            mine = [c for c in r.checks if all(c[0][q] == analysis.reference[q]
                                               for q in analysis.reference if q != p)]
            lines.append(f"  {p.name}: {interval_text(p, ivs)}   [{_check_line(p, mine)}]")
        lines.append(f"  over {len(r.computed)} premises that mention a parameter (sets by "
                     f"QEPCAD); {len([q for q in r.premises if not q.parameters])} others, which "
                     f"hold for every value" + (f"; {len(r.uncomputed)} not computed (checked at the "
                                       f"samples only)" if r.uncomputed else ""))
        if verbose:
            for q in r.uncomputed:
                lines.append(f"    not computed: {q.id}: {q.reason}")
            for q in r.computed:
                lines.append(f"    {q.id}: {_value(q.formula)}")
            for values, expect, verdict, evidence, ok in r.checks:
                at = ", ".join(f"{k.name}={_value(v)}" for k, v in values.items())
                lines.append(f"    at {at}: {'inside' if expect else 'outside'}, {verdict}"
                             + (f"; {evidence}" if evidence else "")
                             + ("" if ok else "  <-- MISMATCH"))
    return lines


@click.command()
@spec_argument
@click.option("--at", "at", metavar="NAME=VALUE", multiple=True,
              help="Reference value of a parameter (repeatable), e.g. --at 's=sqrt(2)'; the "
                   "claims are first proved there. Default: a value of its range.")
@click.option("--samples", "samples", type=click.IntRange(min=1), default=7, show_default=True,
              help="Values checked per parameter (boundaries and a value in every cell).")
@decider_options
@click.option("-v", "--verbose", is_flag=True,
              help="Show every premise's set and every sample's verdict and evidence.")
@click.option("--plot", "plot", type=click.Path(path_type=Path, dir_okay=False),
              help="Also draw the sets and the samples (FILE.png, .svg or .pdf).")
@handle_errors
def parameters_command(spec, at, samples, timeout, backend, jobs, no_cache, verbose, plot):
    """For which values of SPEC's parameters (constants declared with 'parameter:') each
    claim holds: the claims are proved at reference values, each premise of those proofs is
    given its exact set of parameter values by quantifier elimination (QEPCAD B), the sets are
    intersected per claim and checked at sample values on both sides of every boundary (inside:
    the ordinary check proves the claim; outside: a premise is refuted by an exact
    counterexample).  Exit 0 when every check agrees, 1 otherwise."""
    from ..backends.qepcad import QepcadBackend
    from ..prove.parameters import analyse
    from ..prove.plans import drive
    model = load_model(spec)
    if not model.parameters:
        raise SpecError("no parameters: declare one under constants, e.g. "
                        "'c: {parameter: \"0 < c & c < 1\"}'", file=model.source, line=1)
    given = reference_at(model, at)
    if plot is not None and plot.suffix.lstrip(".").lower() not in ("png", "svg", "pdf"):
        raise click.UsageError(f"--plot {plot}: use a .png, .svg or .pdf file")
    if not QepcadBackend().available():
        raise click.ClickException("QEPCAD B (qepcad) is not installed: the parameter sets "
                                   "need quantifier elimination")
    decider = make_decider(backend, timeout, jobs, no_cache)
    with decider:
        try:
            analysis = analyse(model, lambda plan: drive(plan, decider), given, timeout,
                               samples, progress=lambda t: click.echo(f"... {t}", err=True))
        except ValueError as exc:
            raise click.UsageError(str(exc)) from None
    click.echo("\n".join(render(model, analysis, verbose)))
    if plot is not None:
        from ..sim.ranges import range_picture
        fmt = plot.suffix.lstrip(".").lower()
        try:
            data = range_picture(analysis, model.title, fmt)
        except ValueError as exc:
            raise click.UsageError(str(exc)) from None
        write_atomic(plot, data)
        click.echo(f"wrote {plot}")
    ok = not analysis.unproved and all(c[4] for r in analysis.ranges for c in r.checks)
    raise SystemExit(0 if ok else 1)
