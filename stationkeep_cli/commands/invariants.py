"""``skverify darboux``, ``skverify integrals`` and ``skverify invariant``: invariant generation
from the spec's modes (and, for ``invariant``, from an archive entry: prove/invgen.py).

Wiring and printing only; the mathematics is in ``darboux.py`` and ``prove/invgen.py``.

One piece (about 700 lines): the three commands share the usage errors, the model and variable
selection and the printing helpers (infix, tables, safety: snippets).  The spine registers both
commands on the ``skverify`` group (``cli.add_command``).
"""
from __future__ import annotations

import contextlib
import json
from dataclasses import dataclass

import click
import sympy

from .support import handle_errors, load_model, spec_argument
from ..errors import SkverifyError

__all__ = ["darboux_command", "integrals_command", "invariant_command", "decide_sign", "SIGNS"]

SIGNS = ("<= 0", ">= 0", "= 0", "indefinite", "unknown")


class DarbouxUsageError(SkverifyError):
    """A flag that does not fit the spec (unknown mode or variable, a sub-system that is not
    closed): one line on stderr, exit 2."""

    exit_code = 2

    def __init__(self, message: str):
        super().__init__(f"error: {message}")


def _mode(model, name: str):
    if name not in model.modes:
        raise DarbouxUsageError(f"unknown mode '{name}' (the spec has: "
                                f"{', '.join(model.modes)})")
    return model.modes[name]


def _variables(model, text: str | None) -> tuple:
    if not text:
        return tuple(model.state)
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise DarbouxUsageError("--vars needs a comma-separated list of variables, e.g. g,h,e")
    state = {v.name: v for v in model.state}
    out = []
    for n in names:
        if n not in state:
            raise DarbouxUsageError(f"--vars: '{n}' is not a state variable (the spec has: "
                                    f"{', '.join(state)})")
        if state[n] in out:
            raise DarbouxUsageError(f"--vars: '{n}' is listed twice")
        out.append(state[n])
    return tuple(out)


def _search(model, mode, variables, degree, *, modulo=False):
    from ..maths.darboux import NotClosedError, coherence_equalities, darboux_polynomials
    eqs = coherence_equalities(model.coherence)[0] if modulo else ()
    if modulo:
        eqs = tuple(q for q in eqs if q.free_symbols <= set(variables))
        if not eqs:
            raise DarbouxUsageError("--modulo-coherence: the coherence has no equation in the "
                                    "chosen variables")
    symbolic = sorted(c.name for x, c in model.constants.items() if c.symbolic
                      and any(e.has(x) for e in mode.field.values()))
    if symbolic:        # the search runs over a field of exact numbers
        raise DarbouxUsageError(f"mode {mode.name}: the field uses the symbolic constant "
                                f"{symbolic[0]} (give it an exact value for this search)")
    try:
        return darboux_polynomials(mode.field, variables, degree, constants={
            x: c for x, c in model.constants.items() if not c.symbolic}, modulo=eqs)
    except NotClosedError as exc:
        hint = ""
        if exc.offending:
            hint = f" (add {', '.join(s.name for s in exc.offending)} to --vars)"
        raise DarbouxUsageError(f"mode {mode.name}: {exc}{hint}") from None


def _infix(expr) -> str:
    from ..spec.formula import to_infix
    return to_infix(sympy.sympify(expr, strict=True))


def _table(rows: list, indent: str = "  ") -> list:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return [indent + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]


def _cofactor_text(c) -> str:
    """Cofactors are printed factored, as in the paper's Table 1: g*(e - 1)."""
    return _infix(sympy.factor(c))


def _darboux_json(mode, result) -> dict:
    return {"mode": mode.name, "degree": result.degree,
            "vars": [v.name for v in result.variables],
            "polynomials": [{"polynomial": _infix(p.polynomial),
                             "cofactor": _cofactor_text(p.cofactor)}
                            for p in result.polynomials]}


def _darboux_text(mode, result, verbose: bool) -> list:
    names = ", ".join(v.name for v in result.variables)
    lines = [f"Darboux polynomials of mode {mode.name} on ({names}), total degree <= "
             f"{result.degree}, over {result.ground_field}"
             + (" modulo the coherence equations" if result.modulo else "")]
    if result.polynomials:
        rows = [("polynomial", "cofactor", "")]
        for p in result.polynomials:
            extra = "first integral" if p.is_first_integral else ""
            if not p.irreducible:
                extra = "factors: " + ", ".join(
                    _infix(f) + (f"^{k}" if k > 1 else "") for f, k in p.factors)
            rows.append((_infix(p.polynomial), _cofactor_text(p.cofactor), extra))
        lines += _table(rows)
    else:
        lines.append("  none (no non-constant Darboux polynomial up to this degree)")
    lines.append(result.scope)
    if verbose:
        lines.append("spaces (all Darboux polynomials per cofactor, products included):")
        for sp in result.spaces:
            lines.append(f"  cofactor {_cofactor_text(sp.cofactor)}: "
                         + ", ".join(_infix(b) for b in sp.basis)
                         + (" (and constants)" if sp.cofactor == 0 else ""))
    template = ", ".join(_infix(t) for t in result.cofactor_template) or "none (cofactor 0)"
    lines.append(f"cofactor template: {template}")
    if result.modulo:
        lines.append("modulo: " + ", ".join(_infix(g) for g in result.modulo))
    for n in result.notes:
        lines.append(f"note: {n}")
    lines.append(f"({result.seconds:.2f} s, {result.branches} "
                 f"branch{'' if result.branches == 1 else 'es'})")
    return lines


@click.command("darboux")
@spec_argument
@click.option("--mode", "mode_name", required=True, metavar="NAME", help="The spec's mode.")
@click.option("--degree", type=click.IntRange(min=1, max=8), default=2, show_default=True,
              help="Largest total degree of the polynomials.")
@click.option("--vars", "vars_text", metavar="g,h,e",
              help="A sub-system closed under the mode's dynamics (default: every variable).")
@click.option("--modulo-coherence", is_flag=True,
              help="Search modulo the coherence equations (e.g. g^2 + h^2 = 1, d*e = 1).")
@click.option("--json", "as_json", is_flag=True, help="Print JSON (and nothing else) on stdout.")
@click.option("-v", "--verbose", is_flag=True, help="Also print every cofactor's space.")
@handle_errors
def darboux_command(spec, mode_name, degree, vars_text, modulo_coherence, as_json, verbose):
    """All Darboux polynomials p (p' = c*p) of a mode's vector field up to a degree.

    The basis has no scalar multiples and no products of listed polynomials; coefficients are
    exact.  Expressions are printed in the spec's syntax.

    Exit status: 0 done; 2 bad input (spec, unknown mode or variable, a sub-system that is not
    closed).
    """
    model = load_model(spec)
    mode = _mode(model, mode_name)
    variables = _variables(model, vars_text)
    result = _search(model, mode, variables, degree, modulo=modulo_coherence)
    if as_json:
        click.echo(json.dumps(_darboux_json(mode, result), indent=2))
        if not result.complete:
            click.echo(f"warning: {result.scope}", err=True)
    else:
        click.echo("\n".join(_darboux_text(mode, result, verbose)))


# ---------------------------------------------------------------------------------------------
# integrals

@dataclass(frozen=True)
class Derivative:
    mode: str
    expression: sympy.Expr        # L_f(V), simplified under coherence
    sign: str                     # one of SIGNS
    reason: str


def decide_sign(model, mode, expression, *, timeout_s: float = 10.0,
                label: str = "integral") -> tuple:
    """(sign, reason) of ``expression`` on ``mode``'s domain and the coherent states, decided
    by the z3 backend: "= 0", "<= 0", ">= 0", "indefinite" (both claims refuted) or
    "unknown".  A fraction N/D is decided through N*D (same sign where D != 0)."""
    from ..backends import Verdict
    from ..obligation import Obligation, Provenance

    expression = sympy.sympify(expression, strict=True)
    if expression == 0:
        return "= 0", "identically 0"
    num, den = sympy.fraction(sympy.together(expression))
    target = num if den == 1 else num * den
    hyp = sympy.And(mode.domain, model.coherence)
    if den != 1:
        hyp = sympy.And(hyp, sympy.Ne(den, 0))
    verdicts = {}
    for claim, rel in (("le", sympy.Le(target, 0)), ("ge", sympy.Ge(target, 0))):
        ob = Obligation(
            id=f"integrals/{label}/{mode.name}/{claim}",
            formula=sympy.Implies(hyp, rel),
            description=(f"the Lie derivative {_infix(expression)} of {label} in mode "
                         f"{mode.name} is {'<=' if claim == 'le' else '>='} 0 on the domain "
                         f"{_infix(mode.domain)} and the coherent states"),
            provenance=Provenance(theorem="integrals", mode=mode.name),
            kind="sign", context=model.constant_facts)
        verdicts[claim] = _decide(ob, timeout_s).verdict
    le, ge = verdicts["le"], verdicts["ge"]
    if le == Verdict.PROVED and ge == Verdict.PROVED:
        return "= 0", "z3: both <= 0 and >= 0 proved"
    if le == Verdict.PROVED:
        return "<= 0", "z3: proved"
    if ge == Verdict.PROVED:
        return ">= 0", "z3: proved"
    if le == Verdict.REFUTED and ge == Verdict.REFUTED:
        return "indefinite", "z3: both signs refuted (counterexamples)"
    return "unknown", f"z3: <= 0 {le}, >= 0 {ge}"


_ACTIVE: list = []          # the Decider of the running command (see _deciding)


@contextlib.contextmanager
def _deciding(timeout_s: float):
    """One Decider (z3, one worker, hard deadlines) for every decision of a command."""
    from ..backends.decide import Decider
    decider = Decider("z3", timeout_s=timeout_s, jobs=1)
    _ACTIVE.append(decider)
    try:
        yield decider
    finally:
        _ACTIVE.remove(decider)
        decider.close()


def _decide(ob, timeout_s: float):
    """One obligation decided through the deciders' front door (backends.decide.Decider, z3;
    a counterexample is re-checked exactly there)."""
    if _ACTIVE and _ACTIVE[-1].timeout_s == float(timeout_s):
        return _ACTIVE[-1].decide([ob])[0]
    with _deciding(timeout_s) as decider:
        return decider.decide([ob])[0]


@dataclass(frozen=True)
class Level:
    """The level c of the snippet W <= c: the smallest one whose sub-level set contains the
    spec's init (the maximum of W over init), or None when none was decided."""
    value: sympy.Expr | None
    init: sympy.Basic             # the init it contains (true: the spec has none)
    how: str                      # how c was chosen, for the report
    init_text: str = ""           # init as the spec writes it


def _level_candidates(model, W, init) -> list:
    """Exact candidates for the maximum of W over init: from init's own comparisons
    (W = a*e + k with a > 0 on a conjunct e <= 0 gives k), and rationals near the maximum of W
    over sampled states of init (rounded to small denominators, and up)."""
    import math
    from fractions import Fraction

    import numpy as np

    from ..prove.invariant_candidates import init_bound_levels
    from ..sim.falsify import sample_states
    from ..sim.numeric import CompiledTerm, constant_values
    out = {k if k.is_Rational else sympy.nsimplify(k) for k in init_bound_levels(W, init)}
    states, _ = sample_states(model, init, 400, np.random.default_rng(20170101))
    if states:
        f = CompiledTerm(W, model.state, constant_values(model))
        vals = [f.scalar(*[st[v.name] for v in model.variables]) for st in states]
        vals = [v for v in vals if math.isfinite(v)]
        if vals:
            m = max(vals)
            for den in (1, 2, 4, 10, 100, 1000):
                out.add(sympy.Rational(Fraction(m).limit_denominator(den)))
                out.add(sympy.Rational(math.ceil(m * den), den))
    return sorted((c for c in out if c.is_real), key=lambda c: float(c))


def _state_text(cex, model) -> str:
    from ..backends.base import format_value
    names = [v.name for v in model.variables]
    return ", ".join(f"{k} = {format_value(cex[k])}" for k in names if k in cex)


def _init_text(model, init) -> str:
    """The spec's own text of its (single) safety init, else the formula printed."""
    raw = model.spec.data.get("safety")
    if isinstance(raw, dict) and len(raw) == 1:
        entry = next(iter(raw.values()))
        if isinstance(entry, dict) and isinstance(entry.get("init"), str):
            return " ".join(entry["init"].split())
    return _infix(init)


def _level(model, source, W, form, timeout_s: float) -> Level:
    """The smallest c with init -> W <= c (under coherence), decided by z3 where it can."""
    from ..backends import Verdict
    from ..obligation import Obligation, Provenance
    inits = [p.init for p in model.safety.values()]
    if not inits:
        return Level(sympy.Integer(0), sympy.true,
                     "level 0: the spec has no safety init to contain")
    init = inits[0] if len(inits) == 1 else sympy.Or(*inits)
    hyp = sympy.And(init, model.coherence)
    w = _infix(W)

    def ob(tag, rel, text):
        return Obligation(id=f"integrals/{source.name}/level/{tag}",
                          formula=sympy.Implies(hyp, rel), description=text,
                          provenance=Provenance(theorem="integrals", mode=source.name),
                          kind="bound", context=model.constant_facts)
    # only W <= 0 is the sub-level set of V when W is V times a positive factor
    candidates = ([sympy.Integer(0)] if form.relation != "equal"
                  else _level_candidates(model, W, init))
    unknown = []
    for c in candidates:
        le = _decide(ob("le", sympy.Le(W, c), f"{w} <= {_infix(c)} on init"), timeout_s)
        if le.verdict == Verdict.PROVED:
            lt = _decide(ob("lt", sympy.Lt(W, c), f"{w} < {_infix(c)} on init"), timeout_s)
            if lt.verdict == Verdict.REFUTED and lt.counterexample is not None:
                how = (f"level {_infix(c)}: the maximum of {w} over the spec's init "
                       f"{_infix(init)}, decided exactly ({w} <= {_infix(c)} proved there by "
                       f"z3, "
                       f"attained at {_state_text(lt.counterexample, model)}): the smallest "
                       f"invariant "
                       f"sub-level set that contains init")
            else:
                attained = ("not attained there (< proved)" if lt.verdict == Verdict.PROVED
                            else f"whether it is attained: {lt.verdict}")
                how = (f"level {_infix(c)}: {w} <= {_infix(c)} proved by z3 on the spec's init "
                       f"{_infix(init)}, {attained}; the smallest of the levels tried (init's "
                       f"own bounds, rationals at and above the sampled maximum)")
            return Level(c, init, how, _init_text(model, init))
        if le.verdict != Verdict.REFUTED:
            unknown.append(f"{_infix(c)}: {le.verdict}")
    why = ("only the level 0 is invariant for this polynomial form (a positive multiple of V), "
           "and init is not inside W <= 0" if form.relation != "equal" else
           "no level tried bounds it on init" + (f" ({', '.join(unknown)})" if unknown else ""))
    return Level(None, init, f"no level: {w} is not bounded by a decided level on the spec's "
                 f"init {_infix(init)}: {why}")


def _integral_rows(model, source, result, timeout_s):
    from ..maths.darboux import coherence_equalities, polynomial_form, rational_first_integrals, rational_lie_derivative, simplify_under_coherence
    eqs, positive = coherence_equalities(model.coherence)
    out = []
    for k, integral in enumerate(rational_first_integrals(result), 1):
        form = polynomial_form(integral, eqs, positive=positive)
        derivatives = []
        for mode in model.modes.values():
            raw = rational_lie_derivative(integral.expression, mode.field)
            expr = simplify_under_coherence(raw, eqs)
            if form is not None and form.constant:
                sign, reason = "= 0", "the integral is constant on coherent states"
            else:
                sign, reason = decide_sign(model, mode, expr, timeout_s=timeout_s,
                                           label=f"{source.name}-{k}")
            derivatives.append(Derivative(mode.name, expr, sign, reason))
        out.append((integral, form, derivatives))
    return out


def _candidate(rows):
    """The integral (or its negative) whose polynomial form W has W <= 0 invariant in every
    mode: every derivative "= 0" or "<= 0" (">= 0" for the negative).  Exact forms first,
    then the fewest terms."""
    best = None
    for integral, form, derivs in rows:
        if form is None or form.constant:
            continue
        signs = {d.sign for d in derivs}
        for orientation, ok in ((1, {"= 0", "<= 0"}), (-1, {"= 0", ">= 0"})):
            if signs <= ok:
                W = sympy.expand(orientation * form.expression)
                key = (form.relation != "equal", len(sympy.Add.make_args(W)),
                       sympy.Poly(W).total_degree(), orientation < 0)
                if best is None or key < best[0]:
                    best = (key, integral, form, W, orientation, derivs)
    return None if best is None else best[1:]


def _safety_snippet(source, integral, form, W, orientation, level: Level) -> list:
    bound = _infix(sympy.Le(W, level.value, evaluate=False))
    init = bound if level.init is sympy.true else (level.init_text or _infix(level.init))
    neg = " (its negative)" if orientation < 0 else ""
    return ["safety:",
            f"  {source.name}_first_integral:   # from the first integral "
            f"{_infix(integral.expression)} of mode {source.name}{neg}",
            f"    init: {init}",
            f"    invariant: {bound}",
            f"    post: {bound}"]


@click.command("integrals")
@spec_argument
@click.option("--mode", "mode_name", required=True, metavar="NAME",
              help="The mode whose Darboux polynomials give the integrals.")
@click.option("--degree", type=click.IntRange(min=1, max=8), default=2, show_default=True,
              help="Largest total degree of the Darboux polynomials.")
@click.option("--vars", "vars_text", metavar="g,h,e",
              help="A sub-system closed under the mode's dynamics (default: every variable).")
@click.option("--timeout", "timeout_s", type=click.FloatRange(min=0.1), default=10.0,
              show_default=True, help="Time limit per sign decision (z3), in seconds.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON (and nothing else) on stdout.")
@handle_errors
def integrals_command(spec, mode_name, degree, vars_text, timeout_s, as_json):
    """Rational first integrals of a mode from Darboux polynomials with dependent cofactors.

    For each: its polynomial form under the coherence equations, and in every mode its Lie
    derivative (simplified under coherence) with the sign decided by z3 on the mode's domain.
    Ends with a ready safety: block for the best candidate W <= c, at the smallest level c
    whose sub-level set contains the spec's safety init: the maximum of W over init, decided by
    z3 (an exact candidate from init's own comparisons or near the sampled maximum is proved an
    upper bound and shown attained); level 0 when the spec has no safety init; no block when no
    level is decided.

    Exit status: 0 done (whatever the signs); 2 bad input (spec, unknown mode or variable, a
    sub-system that is not closed).
    """
    model = load_model(spec)
    source = _mode(model, mode_name)
    variables = _variables(model, vars_text)
    result = _search(model, source, variables, degree)
    with _deciding(timeout_s):
        rows = _integral_rows(model, source, result, timeout_s)
        cand = _candidate(rows)
        level = None
        if cand is not None and not as_json:
            level = _level(model, source, cand[2], cand[1], timeout_s)
    if as_json:
        data = _darboux_json(source, result)
        data["integrals"] = [{
            "integral": _infix(integral.expression),
            "polynomial_form": None if form is None else _infix(form.expression),
            "derivatives": {d.mode: {"expression": _infix(d.expression), "sign": d.sign}
                            for d in derivs}}
            for integral, form, derivs in rows]
        click.echo(json.dumps(data, indent=2))
        if not result.complete:
            click.echo(f"warning: {result.scope}", err=True)
        return
    names = ", ".join(v.name for v in result.variables)
    lines = [f"Rational first integrals of mode {source.name} from its Darboux polynomials on "
             f"({names}), degree <= {degree}"]
    lines += _darboux_text(source, result, False)[1:2 + len(result.polynomials)]
    if not rows:
        lines.append("no rational first integral: the cofactors are linearly independent")
    for k, (integral, form, derivs) in enumerate(rows, 1):
        lines.append(f"[{k}] V = {_infix(integral.expression)}")
        if form is None:
            lines.append("    polynomial form: none (a denominator that coherence does not "
                         "invert and that is not known to be positive)")
        else:
            if form.relation == "equal":
                rel = "equal to V on coherent states"
            else:
                rel = f"= ({_infix(form.multiplier)})*V on coherent states, the same sign"
            lines.append(f"    polynomial form: {_infix(form.expression)} ({rel}; {form.rule})")
            if form.constant:
                lines.append(f"    constant on coherent states (= {_infix(form.value)}): "
                             "no information")
        table = [(f"{d.mode}:", f"V' = {_infix(d.expression)}", d.sign, f"({d.reason})")
                 for d in derivs]
        lines += _table(table, indent="    ")
    if cand is None and rows:
        lines.append("no candidate: no integral has a sub-level set W <= 0 that is invariant "
                     "in every mode by the signs above")
    elif cand is not None:
        integral, form, W, orientation, derivs = cand
        signs = ", ".join(f"{d.mode} {d.sign if orientation > 0 else _flip(d.sign)}"
                          for d in derivs)
        if level.value is None:
            lines.append(f"best candidate: {_infix(W)} <= c (invariant in every mode: {signs}) "
                         f"for every level c; {level.how}")
        else:
            lines.append(f"best candidate: {_infix(sympy.Le(W, level.value, evaluate=False))} "
                         f"(invariant in every mode: {signs})")
            lines.append(f"  {level.how}; paste into the spec:")
            lines += _safety_snippet(source, integral, form, W, orientation, level)
    if not result.complete:
        lines.append(f"warning: {result.scope}")
    click.echo("\n".join(lines))


def _flip(sign: str) -> str:
    return {"<= 0": ">= 0", ">= 0": "<= 0"}.get(sign, sign)


# ---------------------------------------------------------------------------------------------
# invariant (generated)

def _spec_claim(model, claim: str | None):
    """The safety property ``--claim`` names (its name or ``safety/<name>``; default: the
    spec's first)."""
    if not model.safety:
        raise DarbouxUsageError("the spec has no safety claim (a safety: block with init and "
                                "post)")
    if claim is None:
        return next(iter(model.safety.values()))
    name = claim[len("safety/"):] if claim.startswith("safety/") else claim
    if name not in model.safety:
        raise DarbouxUsageError(f"--claim: unknown safety claim '{claim}' (the spec has: "
                                f"{', '.join('safety/' + n for n in model.safety)})")
    return model.safety[name]


def _archive_entry(path, entry: str | None):
    """The imported entry ``--entry`` names (default: the archive's first supported one)."""
    from ..kyximport.check import read_archive
    from ..kyximport.convert import convert_archive
    items = convert_archive(read_archive(path), file=str(path))
    usable = [i for i in items if hasattr(i, "modes") and hasattr(i, "pre")]
    if entry is not None:
        named = [i for i in items if i.entry == entry]
        if not named:
            raise DarbouxUsageError(f"--entry: no entry named '{entry}' in {path}")
        if named[0] not in usable:
            raise DarbouxUsageError(f"--entry: '{entry}' is not supported "
                                    f"({getattr(named[0], 'reason', 'not an ODE problem')})")
        return named[0]
    if not usable:
        raise DarbouxUsageError(f"{path}: no entry in the supported shape")
    return usable[0]


def _conjunct_lines(out, text) -> list:
    lines = []
    for k, c in enumerate(out.conjuncts, 1):
        proofs = ", ".join(f"{m} by {r}" for m, r in c.proofs.items())
        lines += [f"  [{k}] {text(c.formula)}", f"      found: {c.found_by}",
                  f"      proved: init implies it; invariant in {proofs}"
                  + (" (with the conjuncts before it cut in)" if k > 1 else "")]
    return lines


def _spec_snippet(prop, out) -> list:
    return ["safety:",
            f"  {prop.name}:   # invariant generated by skverify invariant",
            f"    init: {_infix(prop.init)}",
            f"    invariant: {out.text(_infix)}",
            f"    post: {_infix(prop.post)}"]


def _kyx_annotation(imp, out) -> str:
    from ..spec.formula import to_infix
    names = {s: imp.dl_names.get(s, s.name) for s in imp.symbols}
    parts = ", ".join(to_infix(p, names) for p in out.parts)
    where = "the loop: }*" if imp.loop else "the ODE: {x' = f & Q}"
    return f"@invariant({parts})   /* generated by skverify invariant; after {where} */"


def _generated_json(what: str, out, snippet: str, text) -> dict:
    return {"claim": what, "closed": out.closed,
            "invariant": None if out.invariant is None else out.text(text),
            "conjuncts": [{"formula": text(c.formula), "found_by": c.found_by,
                           "stage": c.stage, "proofs": dict(c.proofs)}
                          for c in out.conjuncts],
            "snippet": snippet if out.closed else None, "reason": out.reason,
            "candidates": out.tried, "true_initially": out.passed_init,
            "stages": list(out.stages), "seconds": round(out.seconds, 3)}


def _generate(problem, what: str, degree: int, timeout_s: float, budget_s: float):
    import time

    from ..backends.decide import Decider
    from ..obligation import Provenance
    from ..prove.invgen import generation_plan
    from ..prove.plans import drive
    plan = generation_plan(problem, degree=degree, prefix=f"invariant/{what}",
                           provenance=Provenance("invariant", lemma=what),
                           deadline=time.monotonic() + budget_s,
                           darboux_seconds=min(20.0, budget_s / 4))
    with Decider("auto", timeout_s=timeout_s, jobs=1) as decider:
        return drive(plan, decider)


@click.command("invariant")
@spec_argument
@click.option("--claim", metavar="ID", help="The spec's safety claim (name or safety/<name>; "
              "default: the first).")
@click.option("--entry", metavar="NAME", help="The archive entry (FILE.kyx; default: the first "
              "supported one).")
@click.option("--degree", type=click.IntRange(min=1, max=6), default=3, show_default=True,
              help="Largest degree of the Darboux polynomials and first integrals searched.")
@click.option("--timeout", "timeout_s", type=click.FloatRange(min=0.1), default=10.0,
              show_default=True, help="Time limit per decision, in seconds.")
@click.option("--budget", "budget_s", type=click.FloatRange(min=1.0), default=300.0,
              show_default=True, help="No new stage or proof pass after this many seconds.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON (and nothing else) on stdout.")
@handle_errors
def invariant_command(spec, claim, entry, degree, timeout_s, budget_s, as_json):
    """Generate an invariant for a safety claim of a spec or an entry of a .kyx archive.

    Candidates, cheap first: the atoms of init, post and the domains (both signs); level sets
    of first integrals through init; Darboux polynomials; Lyapunov quadratics of linear(ised)
    modes; the signs of the factors of the right-hand sides and of the atoms' Lie derivatives;
    the other polynomials of the Darboux cofactor spaces.  A system of independent subsystems
    is generated part by part first.  Each is kept only when the deciders prove that init implies it and the proof
    search (dW, dI, dbx, barrier, LZZ) that it is invariant in every mode with the ones kept
    before it cut in; the search stops when the conjunction implies the postcondition.  Prints
    the invariant, how each conjunct was found and proved, and a safety: block (spec) or an
    @invariant(...) annotation (archive) to paste.

    Exit status: 0 an invariant that implies the postcondition was found and proved; 1 none
    found (the proved conjuncts are listed); 2 bad input (spec, archive, unknown claim or
    entry); 130 interrupted (Ctrl-C).
    """
    is_kyx = spec is not None and spec.suffix in (".kyx", ".kya")
    if is_kyx:
        from ..kyximport.generated import imported_problem
        if claim is not None:
            raise DarbouxUsageError("--claim is for a spec; use --entry NAME for an archive")
        imp = _archive_entry(spec, entry)
        names = {s: imp.dl_names.get(s, s.name) for s in imp.symbols}
        from ..spec.formula import to_infix

        def text(f):
            return to_infix(f, names)
        what, problem = imp.entry, imported_problem(imp)
    else:
        from ..prove.invgen import spec_problem
        if entry is not None:
            raise DarbouxUsageError("--entry is for a .kyx archive; use --claim ID for a spec")
        model = load_model(spec)
        prop = _spec_claim(model, claim)
        text, what = _infix, f"safety/{prop.name}"
        try:
            problem = spec_problem(model, prop)
        except ValueError as exc:
            raise DarbouxUsageError(str(exc)) from None
    try:
        out = _generate(problem, what.replace(" ", "_"), degree, timeout_s, budget_s)
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        raise click.exceptions.Exit(130) from None
    snippet = (_kyx_annotation(imp, out) if is_kyx else "\n".join(_spec_snippet(prop, out))) \
        if out.closed else ""
    if as_json:
        click.echo(json.dumps(_generated_json(what, out, snippet, text), indent=2))
    else:
        click.echo("\n".join(_generated_text(what, out, snippet, text)))
    raise click.exceptions.Exit(0 if out.closed else 1)


def _generated_text(what: str, out, snippet: str, text) -> list:
    head = (f"{what}: invariant found and proved" if out.closed else
            f"{what}: no invariant found that implies the postcondition")
    lines = [head + f" ({out.tried} candidates, {out.passed_init} true initially; stages "
             f"{', '.join(out.stages)}; {out.seconds:.1f} s)"]
    if out.conjuncts:
        lines.append(f"invariant: {out.text(text)}")
        lines.append("conjuncts, in cut order:")
        lines += _conjunct_lines(out, text)
    if out.closed:
        lines.append("proved: init -> invariant, invariant in every mode, invariant -> post")
        lines.append("paste:")
        lines += ["  " + s for s in snippet.splitlines()]
    else:
        lines.append(f"reason: {out.reason}")
    lines += [f"note: {n}" for n in out.notes]
    return lines
