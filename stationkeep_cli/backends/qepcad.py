"""QEPCAD B backend: quantifier elimination by partial cylindrical algebraic decomposition.

QEPCAD B (Debian package ``qepcad``, binary ``qepcad``; the Debian build finds its help file in
``/usr/lib/qepcad`` without the ``qe`` environment variable) runs as a subprocess in its own
process group with a hard time limit (QEPCAD's ``-t`` plus a kill of the group: a timeout is
UNKNOWN).

It is asked the *existential closure of the negation*: ``(E x1)...(E xn)[ ~ phi ]`` (the same
question as "is ``(A x1)...(A xn) phi`` true?").  QEPCAD's answer ``FALSE`` means PROVED;
``TRUE`` means REFUTED, and the counterexample is QEPCAD's own witness cell
(``d-witness-list``): its sample point, printed as polynomials in a primitive element ``alpha``
("the unique root of P between a and b") or as roots of rational polynomials, is turned into
exact sympy numbers and re-checked exactly (``Backend.check``).  A witness that does not falsify
the obligation is an ERROR (a bug); a refutation without a witness that can be read and
re-checked exactly is UNKNOWN, never REFUTED.  Anything else (an error message, a crash,
running out of cells, a timeout) is UNKNOWN.

Processes: QEPCAD B starts ``Singular`` helpers, each in a session of its own (so a kill of
QEPCAD's process group does not reach them, and they outlive QEPCAD's own ``-t`` exit).  The
whole decision therefore runs in a contained child (``procs``: a child subreaper whose whole
process tree is killed at the deadline and when the answer is in).

Input: only polynomials with rational coefficients (exact: ``3/4 x^2 y``; an irrational
algebraic number written inline becomes a fresh variable with its defining facts, ``purify``); comparisons whose two
sides differ by a constant are decided here; ``true``/``false`` are simplified away (QEPCAD has
no Boolean constants).  Variables are renamed ``v1..vn`` and ordered by Brown's heuristic
(eliminate first the variable of lowest degree, then lowest total degree of its terms, then
fewest terms): QEPCAD projects the last variable of its list first.

Limits: QEPCAD's garbage-collected space is fixed at start (``+N``; ``CELLS`` below: 4 million
words, then 50 million = 400 MB when that runs out, of which QEPCAD uses half at a time);
problems needing more fail with "Too few cells reclaimed" and are UNKNOWN.  CAD is doubly
exponential in the number of variables: beyond about 6 variables of degree > 2 expect timeouts.
QEPCAD's default McCallum projection needs a "well-oriented" input; when it is not, QEPCAD says
so ("Delineating polynomial should be added") and the problem is run again with Hong's
projection (complete, larger); any other error message makes the answer UNKNOWN.

Quantifier elimination with free variables (``eliminate``, for the parametric verdicts of
prove/parameters.py): ``(A x1)...(A xn)[ phi ]`` with the parameters free, under QEPCAD's
``assume``; its solution formula is read back exactly (``parse_solution``).

One piece (about 650 lines): the session writer, the readers of QEPCAD's output (witness
cells, solution formulas, its polynomial syntax) and the two entry points share QEPCAD's syntax
both ways; split, the readers would have to be exported for one caller each.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import time

import sympy

from ..errors import Unsupported
from ..obligation import Obligation
from .base import Backend, Raw
from .procs import contained_call, kill_tree
from .purify import purify

__all__ = ["QepcadBackend", "to_qepcad", "variable_order", "parse_witness", "binary", "version"]

# +N: garbage-collected space in words.  Start small (start-up time grows with it: 0.03 s at 4
# million, 0.3 s at 50 million) and retry with more when QEPCAD runs out ("Too few cells
# reclaimed").  SKVERIFY_QEPCAD_CELLS=N fixes one size instead.
CELLS = (4_000_000, 50_000_000)
CELLS_ENV = "SKVERIFY_QEPCAD_CELLS"
BINARY_ENV = "SKVERIFY_QEPCAD"  # path to the qepcad binary, if not on PATH


def _binary() -> str | None:
    """The qepcad binary: ``$SKVERIFY_QEPCAD`` when set (``/nonexistent`` hides an installed
    one), else ``qepcad`` on ``PATH``."""
    return os.environ.get(BINARY_ENV) or shutil.which("qepcad")


binary = _binary


def version() -> str:
    """The binary's path, size and modification time (QEPCAD B prints no version without
    running a session)."""
    b = _binary()
    try:
        st = os.stat(b) if b else None
    except OSError:
        st = None
    return f"{b}:{st.st_size}:{int(st.st_mtime)}" if st else "absent"


# ---------------------------------------------------------------------------------------
# sympy -> QEPCAD
# ---------------------------------------------------------------------------------------

def _check_polynomial(e) -> None:
    if isinstance(e, (sympy.Symbol, sympy.Rational)):
        return
    if isinstance(e, (sympy.Add, sympy.Mul)):
        for a in e.args:
            _check_polynomial(a)
        return
    if isinstance(e, sympy.Pow) and e.args[1].is_Integer and e.args[1] >= 0:
        _check_polynomial(e.args[0])
        return
    raise Unsupported(f"{type(e).__name__} {e} is not a polynomial with rational coefficients "
                      f"(qepcad)")


def _atoms_to_polys(f):
    """Replace each comparison ``a op b`` by ``Rel(expand(a - b), 0)``; constant comparisons are
    decided (true/false) and the Boolean structure re-simplified by sympy's constructors."""
    if f is sympy.true or f is sympy.false:
        return f
    if isinstance(f, sympy.core.relational.Relational):
        _check_polynomial(f.lhs)
        _check_polynomial(f.rhs)
        d = sympy.expand(f.lhs - f.rhs)
        if d.is_Rational:
            s = sympy.sign(d)
            return sympy.true if {"==": s == 0, "!=": s != 0, "<": s < 0, "<=": s <= 0,
                                  ">": s > 0, ">=": s >= 0}[f.rel_op] else sympy.false
        return sympy.Rel(d, 0, f.rel_op, evaluate=False)
    if isinstance(f, (sympy.And, sympy.Or, sympy.Not, sympy.Implies, sympy.Equivalent)):
        return type(f)(*[_atoms_to_polys(a) for a in f.args])
    raise Unsupported(f"{type(f).__name__} {f} is not real arithmetic (qepcad)")


def _polys(f) -> list:
    return [sympy.Poly(a.lhs, *sorted(a.lhs.free_symbols, key=lambda s: s.name))
            for a in f.atoms(sympy.core.relational.Relational)]


def variable_order(f) -> list:
    """Brown's heuristic: QEPCAD's variable list, the variable to eliminate first last."""
    polys = _polys(f)
    syms = sorted(f.free_symbols, key=lambda s: s.name)

    def key(v):
        deg = max((p.degree(v) for p in polys if v in p.gens), default=0)
        tdeg = max((sum(m) for p in polys if v in p.gens
                    for m in p.monoms() if m[p.gens.index(v)] > 0), default=0)
        nterms = sum(1 for p in polys if v in p.gens
                     for m in p.monoms() if m[p.gens.index(v)] > 0)
        return (deg, tdeg, nterms)
    # highest key first (lifted first), lowest key last (projected first); ties by name
    return sorted(syms, key=lambda v: tuple(-k for k in key(v)))


def _poly_text(expr, names) -> str:
    gens = sorted(expr.free_symbols, key=lambda s: s.name)
    poly = sympy.Poly(expr, *gens)
    if poly.domain not in (sympy.ZZ, sympy.QQ):  # pragma: no cover - _check_polynomial first
        raise Unsupported(f"coefficients of {expr} are not rational (qepcad)")
    parts = []
    for monom, coeff in poly.terms():
        coeff = sympy.Rational(coeff)
        factors = [names[g] if k == 1 else f"{names[g]}^{k}" for g, k in zip(gens, monom) if k]
        mag = abs(coeff)
        if factors:
            body = " ".join(([str(mag)] if mag != 1 else []) + factors)
        else:
            body = str(mag)
        sign = "-" if coeff < 0 else "+"
        parts.append((sign, body))
    text = ("- " if parts[0][0] == "-" else "") + parts[0][1]
    for sign, body in parts[1:]:
        text += f" {sign} {body}"
    return text


_REL = {"==": "=", "!=": "/=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}


def to_qepcad(f, names) -> str:
    """A quantifier-free sympy formula whose atoms are ``p rel 0`` -> QEPCAD syntax (every
    subformula bracketed, so that no precedence is relied upon)."""
    conv = lambda x: to_qepcad(x, names)  # noqa: E731
    if isinstance(f, sympy.core.relational.Relational):
        return f"[ {_poly_text(f.lhs, names)} {_REL[f.rel_op]} 0 ]"
    if isinstance(f, sympy.And):
        return "[ " + " /\\ ".join(conv(a) for a in f.args) + " ]"
    if isinstance(f, sympy.Or):
        return "[ " + " \\/ ".join(conv(a) for a in f.args) + " ]"
    if isinstance(f, sympy.Not):
        return f"[ ~ {conv(f.args[0])} ]"
    if isinstance(f, sympy.Implies):
        return f"[ {conv(f.args[0])} ==> {conv(f.args[1])} ]"
    if isinstance(f, sympy.Equivalent):
        args = list(f.args)
        if len(args) == 2:
            return f"[ {conv(args[0])} <==> {conv(args[1])} ]"
        return "[ " + " /\\ ".join(f"[ {conv(args[0])} <==> {conv(a)} ]" for a in args[1:]) + " ]"
    raise Unsupported(f"{type(f).__name__} {f} cannot be written for qepcad")


def qepcad_input(formula, order, projection: str | None = None) -> tuple[str, dict]:
    """The whole QEPCAD session for ``exists order: formula`` (formula already the negation);
    ``projection`` one of QEPCAD's projection operators (``h``: Hong's) for every level,
    or None for its default (McCallum's)."""
    names = {v: f"v{i + 1}" for i, v in enumerate(order)}
    varlist = "(" + ",".join(names[v] for v in order) + ")"
    prefix = "".join(f"(E {names[v]})" for v in order)
    body = to_qepcad(formula, names)
    lines = ["[ skverify ]", varlist, "0", f"{prefix}{body}."]
    if projection is not None and len(order) > 1:
        lines.append("proj-operator (" + ",".join([projection] * (len(order) - 1)) + ")")
    lines += ["go", "go", "go", "d-witness-list", "go", "quit"]
    return "\n".join(lines) + "\n", names


# ---------------------------------------------------------------------------------------
# QEPCAD's output -> exact numbers
# ---------------------------------------------------------------------------------------
_X = sympy.Symbol("x")
_ALPHA = sympy.Symbol("alpha")
_NUM = r"-?\d+(?:/\d+)?"
_ROOT = re.compile(rf"the unique root of (.+?) between ({_NUM}) and ({_NUM})\s*$")


def _parse_poly(text: str, symbols: dict) -> sympy.Expr:
    """QEPCAD's printed polynomial (``1/2 alpha^3 - 9/2 alpha``, products by juxtaposition)."""
    tokens = re.findall(r"\d+(?:/\d+)?|[A-Za-z]\w*|\^|[+-]|\S", text)
    total = sympy.Integer(0)
    sign = 1
    term = None
    i = 0

    def flush():
        nonlocal total, term
        if term is not None:
            total += sign * term
        term = None
    while i < len(tokens):
        t = tokens[i]
        if t in "+-":
            flush()
            sign = 1 if t == "+" else -1
            i += 1
            continue
        if re.fullmatch(r"\d+(?:/\d+)?", t):
            factor = sympy.Rational(t)
        elif re.fullmatch(r"[A-Za-z]\w*", t):
            if t not in symbols:
                raise ValueError(f"unknown name {t!r} in {text!r}")
            factor = symbols[t]
        else:
            raise ValueError(f"unexpected {t!r} in {text!r}")
        i += 1
        if i < len(tokens) and tokens[i] == "^":
            if i + 1 >= len(tokens) or not tokens[i + 1].isdigit():
                raise ValueError(f"bad exponent in {text!r}")
            factor = factor ** int(tokens[i + 1])
            i += 2
        term = factor if term is None else term * factor
    flush()
    return sympy.expand(total)


def _unique_root(poly_text: str, lo: str, hi: str, symbols: dict) -> sympy.Expr:
    expr = _parse_poly(poly_text, symbols)
    if expr.free_symbols - {_X}:
        raise ValueError(f"not a rational univariate polynomial: {poly_text!r}")
    lo_v, hi_v = sympy.Rational(lo), sympy.Rational(hi)
    roots = set()
    for fac, _m in sympy.factor_list(sympy.Poly(expr, _X))[1]:
        for r in sympy.Poly(fac, _X).real_roots():
            if bool(sympy.Ge(r, lo_v)) and bool(sympy.Le(r, hi_v)):
                roots.add(r)
    if len(roots) != 1:
        raise ValueError(f"{len(roots)} roots of {poly_text} in [{lo}, {hi}]")
    return roots.pop()


def parse_witness(text: str, n: int) -> list | None:
    """The first witness cell's sample point in QEPCAD's ``d-cell`` output -> exact coordinates
    (missing trailing coordinates: the formula's truth does not depend on them, None), or None
    when there is no witness or it cannot be read exactly."""
    start = text.find("----------   Sample point  ----------")
    if start < 0:
        return None
    block = text[start:].split("----------------------------------------------------")[0]
    # join continuation lines ("      = ...") to the line they continue
    entries: list[list[str]] = []
    for line in block.splitlines()[1:]:
        stripped = line.strip()
        if not stripped or stripped.startswith("The sample point is"):
            continue
        if stripped.startswith("="):
            if entries:
                entries[-1].append(stripped[1:].strip())
            continue
        if "=" in stripped:
            head, _, value = stripped.partition("=")
            entries.append([head.strip(), value.strip()])
    symbols = {"x": _X, "alpha": _ALPHA}
    alpha = None
    coords: dict[int, sympy.Expr] = {}
    try:
        for head, *values in entries:
            exact = _exact_value(values, symbols, alpha)
            if head == "alpha":
                alpha = exact
            else:
                m = re.fullmatch(r"Coordinate (\d+)", head)
                if not m:
                    continue
                coords[int(m.group(1))] = exact
    except ValueError:
        return None
    if any(v is None for v in coords.values()):
        return None
    return [coords.get(i + 1) for i in range(n)]


def _normal(v: sympy.Expr) -> sympy.Expr:
    """A coordinate given as a polynomial in a primitive element -> the root of its own minimal
    polynomial (a rational, a radical or a CRootOf), for printing; unchanged when that fails."""
    if v.is_Rational or isinstance(v, sympy.CRootOf):
        return v
    try:
        mp = sympy.Poly(sympy.minimal_polynomial(v, _X), _X)
        approx = sympy.N(v, 60)
        roots = sorted(mp.real_roots(), key=lambda r: abs(sympy.N(r, 60) - approx))
        if len(roots) > 1 and abs(sympy.N(roots[1], 60) - approx) < sympy.Float(10) ** -20:
            return v
        return roots[0]
    except Exception:  # noqa: BLE001 - sympy raises several kinds here; keep the exact original
        return v


def _exact_value(values, symbols, alpha):
    """The first of the printed forms of one number that can be read exactly (decimal
    approximations ``1.4142135624-`` are skipped)."""
    for v in values:
        m = _ROOT.match(v)
        if m:
            poly_text = m.group(1)
            if "alpha" in poly_text:
                continue          # a root over Q(alpha): use the rational form printed after it
            return _unique_root(poly_text, m.group(2), m.group(3), symbols)
        if re.search(r"\d\.\d", v):
            continue              # a decimal approximation
        expr = _parse_poly(v, symbols)
        if _ALPHA in expr.free_symbols:
            if alpha is None:
                raise ValueError("alpha used before it is defined")
            expr = sympy.expand(expr.subs(_ALPHA, alpha))
        if expr.free_symbols:
            raise ValueError(f"not a number: {v!r}")
        return expr
    return None


# ---------------------------------------------------------------------------------------
# The backend
# ---------------------------------------------------------------------------------------
_ANSWER = re.compile(r"An equivalent quantifier-free formula:\s*\n\s*(\S[^\n]*)")
_FAILURES = ("Error", "Failure", "failure", "well-oriented", "well oriented", "Too few cells")
_NOT_WELL_ORIENTED = "Delineating polynomial should be added"


GRACE_S = 1.5   # QEPCAD's own -t is in whole seconds, plus its start-up


class QepcadBackend(Backend):
    name = "qepcad"

    def available(self) -> bool:
        b = _binary()
        return b is not None and os.access(b, os.X_OK)

    def version(self) -> str:
        return version()

    def decide(self, ob: Obligation, timeout_s: float = 30.0) -> Raw:
        out = contained_call(_decide, (ob, timeout_s), timeout_s + GRACE_S)
        if out[0] == "ok":
            return out[1]
        if out[0] == "timeout":
            return Raw("unknown", f"timeout after {timeout_s:g}s (qepcad killed)")
        return Raw("unknown", f"qepcad failed: {out[1]}")


def _decide(ob: Obligation, timeout_s: float) -> Raw:
    """The decision itself (in a contained child)."""
    binary = _binary()
    try:
        formula, _fresh = purify(ob.closed_formula)   # inline sqrt(2): constant + facts
        # atoms first: an unsupported atom must be reported before sympy's constructors get
        # a chance to evaluate it (Not(cos(x) <= 1) would become false: "proved")
        negation = sympy.Not(_atoms_to_polys(formula))
    except Unsupported as exc:
        return Raw("unknown", f"unsupported: {exc}")
    if negation is sympy.false:
        return Raw("proved", "valid by constant arithmetic (decided before qepcad)")
    if negation is sympy.true:
        cex = {s.name: sympy.Integer(0) for s in ob.closed_formula.free_symbols}
        return Raw("counterexample", "false by constant arithmetic", cex)
    order = variable_order(negation)
    deadline = time.monotonic() + timeout_s
    projection = None
    while True:
        try:
            text, _names = qepcad_input(negation, order, projection)
        except Unsupported as exc:
            return Raw("unknown", f"unsupported: {exc}")
        ok, out = _run(binary, text, max(0.1, deadline - time.monotonic()))
        if not ok:
            return Raw("unknown", out)
        # McCallum's projection fails on inputs that are not well-oriented (a projection
        # factor vanishes identically over a cell): QEPCAD says "Error! Delineating
        # polynomial should be added over cell ...".  Hong's projection (Collins' improved)
        # has no such condition: try again with it.
        if projection is None and _NOT_WELL_ORIENTED in out and deadline > time.monotonic():
            projection = "h"
            continue
        break
    m = _ANSWER.search(out)
    failure = next((f for f in _FAILURES if f in out), None)
    if failure is not None:
        line = next(ln for ln in out.splitlines() if failure in ln)
        return Raw("unknown", f"qepcad: {line.strip()}")
    if m is None:
        return Raw("unknown", "qepcad gave no answer (output not understood)")
    answer = m.group(1).strip()
    if answer == "FALSE":
        return Raw("proved", "qepcad: the closed formula is TRUE (CAD)")
    if answer != "TRUE":
        return Raw("unknown", f"qepcad answered {answer!r}")
    point = parse_witness(out, len(order))
    if point is None:
        return Raw("counterexample", "qepcad: the closed formula is FALSE (CAD) but no exact "
                                     "witness could be read", None)
    values = {v: val for v, val in zip(order, point) if val is not None}
    # variables simplified away, or that the witness cell leaves open: any value will do
    cex = {sym.name: _normal(values.get(sym, sympy.Integer(0)))
           for sym in sorted(ob.closed_formula.free_symbols, key=lambda v: v.name)}
    return Raw("counterexample", "counterexample (qepcad witness)", cex)


def _run(binary: str, text: str, timeout_s: float) -> tuple[bool, str]:
    """Run qepcad (own process group, hard time limit), growing its space when it runs out;
    (True, stdout) or (False, reason)."""
    deadline = time.monotonic() + timeout_s
    steps = (int(os.environ[CELLS_ENV]),) if os.environ.get(CELLS_ENV) else CELLS
    out = ""
    for cells in steps:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        status, out = _run_once(binary, text, left, cells)
        if status != "space":
            return status == "ok", out
    return False, f"qepcad ran out of space ({steps[-1]} cells; set {CELLS_ENV} for more)" \
        if "Too few cells" in out else f"timeout after {timeout_s:g}s (qepcad)"


def _run_once(binary: str, text: str, timeout_s: float, cells: int) -> tuple[str, str]:
    limit = max(1, int(timeout_s + 0.999))
    cmd = [binary, "-noecho", "-t", str(limit), f"+N{cells}"]
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
    except OSError as exc:
        return "error", f"qepcad could not be started: {exc}"
    try:
        out, _ = proc.communicate(text, timeout=timeout_s + 1.0)
    except subprocess.TimeoutExpired:
        _kill(proc)
        return "error", f"timeout after {timeout_s:g}s (qepcad killed)"
    finally:
        if proc.poll() is None:  # pragma: no cover - interrupted
            _kill(proc)
    if "Too few cells reclaimed" in out:
        return "space", out
    if "TIMEOUT" in out:
        return "error", f"timeout after {timeout_s:g}s (qepcad)"
    if _ANSWER.search(out) is None:
        tail = " | ".join(ln.strip() for ln in out.splitlines() if ln.strip())[-300:]
        return "error", f"qepcad exited with status {proc.returncode} without an answer: {tail}"
    return "ok", out


def _kill(proc) -> None:
    kill_tree(proc.pid)      # qepcad, its group and the Singular helpers it started
    try:
        proc.communicate(timeout=5)
    except Exception:  # noqa: BLE001 - best effort after a kill
        pass


# ---------------------------------------------------------------------------------------
# Quantifier elimination with free variables (parametric verdicts, prove/parameters.py)
# ---------------------------------------------------------------------------------------
_SOLUTION = re.compile(r"An equivalent quantifier-free formula:\s*\n(.*?)\n\s*\n?=+\s+The End",
                       re.S)


def eliminate(formula, free, assume=sympy.true, timeout_s: float = 30.0) -> tuple:
    """``forall (the other symbols). formula`` as a quantifier-free formula in the symbols
    ``free`` (valid where ``assume`` holds, QEPCAD's ``assume``): ("ok", sympy formula) or
    ("unknown", reason).  Exact: QEPCAD's solution formula, its polynomials read back with
    rational coefficients; an answer it cannot give in Tarski form (``_root_``) is unknown."""
    b = _binary()
    if b is None or not os.access(b, os.X_OK):
        return ("unknown", "qepcad is not installed")
    out = contained_call(_eliminate, (formula, tuple(free), assume, timeout_s),
                         timeout_s + GRACE_S)
    if out[0] == "ok":
        return out[1]
    if out[0] == "timeout":
        return ("unknown", f"timeout after {timeout_s:g}s (qepcad killed)")
    return ("unknown", f"qepcad failed: {out[1]}")


def elimination_input(formula, free, assume, projection: str | None = None) -> tuple[str, dict]:
    """The QEPCAD session for ``forall bound: formula`` with ``free`` free (listed first)."""
    bound = [v for v in variable_order(formula) if v not in free]
    order = list(free) + bound
    names = {v: f"v{i + 1}" for i, v in enumerate(order)}
    prefix = "".join(f"(A {names[v]})" for v in bound)
    lines = ["[ skverify ]", "(" + ",".join(names[v] for v in order) + ")", str(len(free)),
             f"{prefix}{to_qepcad(formula, names)}."]
    if assume is not sympy.true:
        lines.append(f"assume {to_qepcad(assume, names)}")
    if projection is not None and len(order) > 1:
        lines.append("proj-operator (" + ",".join([projection] * (len(order) - 1)) + ")")
    lines += ["go", "go", "go", "go", "quit"]
    return "\n".join(lines) + "\n", names


def _eliminate(formula, free, assume, timeout_s: float) -> tuple:
    """The elimination itself (in a contained child)."""
    try:
        f = _atoms_to_polys(purify(formula)[0])
        a = _atoms_to_polys(purify(assume)[0]) if assume is not sympy.true else assume
    except Unsupported as exc:
        return ("unknown", f"unsupported: {exc}")
    if f is sympy.true or f is sympy.false:
        return ("ok", f)
    free = [v for v in free if v in f.free_symbols]   # none: a closed formula, decided
    deadline = time.monotonic() + timeout_s
    projection = None
    while True:
        if not free:
            text, names = qepcad_input(sympy.Not(f), variable_order(sympy.Not(f)), projection)
        else:
            text, names = elimination_input(f, free, a, projection)
        ok, out = _run(_binary(), text, max(0.1, deadline - time.monotonic()))
        if not ok:
            return ("unknown", out)
        if projection is None and _NOT_WELL_ORIENTED in out and deadline > time.monotonic():
            projection = "h"
            continue
        break
    failure = next((x for x in _FAILURES if x in out), None)
    if failure is not None:
        line = next(ln for ln in out.splitlines() if failure in ln)
        return ("unknown", f"qepcad: {line.strip()}")
    if not free:
        m = _ANSWER.search(out)
        answer = m.group(1).strip() if m else ""
        return ("ok", sympy.true) if answer == "FALSE" else ("ok", sympy.false) \
            if answer == "TRUE" else ("unknown", f"qepcad answered {answer!r}")
    m = _SOLUTION.search(out)
    if m is None:
        return ("unknown", "qepcad gave no solution formula (output not understood)")
    try:
        return ("ok", parse_solution(m.group(1), {n: v for v, n in names.items()}))
    except ValueError as exc:
        return ("unknown", f"qepcad's solution formula not read: {exc}")


_SOL_TOKEN = re.compile(r"\s*(/\\|\\/|==>|<==>|<=|>=|/=|[\[\]~<>=]|TRUE|FALSE|[^\[\]~<>=/\\]+)")
_SOL_REL = {"=": sympy.Eq, "/=": sympy.Ne, "<": sympy.Lt, ">": sympy.Gt, "<=": sympy.Le,
            ">=": sympy.Ge}


def parse_solution(text: str, symbols: dict):
    """QEPCAD's solution formula (``v1 > 0 /\\ v1^2 - 2 <= 0``, ``[ ... ] \\/ [ ... ]``, ``~``,
    ``TRUE``/``FALSE``) -> a sympy formula over ``symbols`` (name -> symbol)."""
    text = " ".join(text.split())
    if "_root_" in text:
        raise ValueError("an extended Tarski formula (_root_)")
    tokens, pos = [], 0
    while pos < len(text):
        m = _SOL_TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise ValueError(f"unexpected text at {text[pos:pos + 20]!r}")
        tok = m.group(1).strip()
        if tok:
            tokens.append(tok)
        pos = m.end()
    value, rest = _sol_or(tokens, symbols)
    if rest:
        raise ValueError(f"trailing {' '.join(rest)!r}")
    return value


def _sol_or(tokens, symbols):
    return _sol_chain(tokens, symbols, "\\/")


def _sol_chain(tokens, symbols, op: str):
    """A chain ``a op b op ...`` (``\\/`` over conjunctions, ``/\\`` over unary terms)."""
    inner, combine = (_sol_unary, sympy.And) if op == "/\\" else \
        (lambda t, syms: _sol_chain(t, syms, "/\\"), sympy.Or)
    left, rest = inner(tokens, symbols)
    parts = [left]
    while rest and rest[0] == op:
        nxt, rest = inner(rest[1:], symbols)
        parts.append(nxt)
    return combine(*parts), rest


def _sol_unary(tokens, symbols):
    if not tokens:
        raise ValueError("unexpected end")
    head = tokens[0]
    if head == "~":
        inner, rest = _sol_unary(tokens[1:], symbols)
        return sympy.Not(inner), rest
    if head == "[":
        inner, rest = _sol_or(tokens[1:], symbols)
        if not rest or rest[0] != "]":
            raise ValueError("unbalanced [")
        return inner, rest[1:]
    if head in ("TRUE", "FALSE"):
        return (sympy.true if head == "TRUE" else sympy.false), tokens[1:]
    if len(tokens) < 3 or tokens[1] not in _SOL_REL:
        raise ValueError(f"not a comparison at {' '.join(tokens[:3])!r}")
    lhs = _parse_poly(head, symbols)
    rhs = _parse_poly(tokens[2], symbols)
    return _SOL_REL[tokens[1]](lhs, rhs), tokens[3:]
