"""The deciders' front door: ``Decider(backend).decide(obligations) -> [Result]``.

Each obligation's meaning is its closed formula (free symbols universally quantified).  One
decision, from the formula to the verdict, runs in a persistent *worker* process (forked once per
Decider, reused; ``jobs`` of them, the number of cores by default), which the parent kills --
with every process below it -- when the obligation's time limit (plus a small grace) has passed:
the result is then UNKNOWN "time limit".  Ctrl-C (KeyboardInterrupt in the parent) kills every
worker and re-raises at once.  Obligations and results cross the pipe through ``wire``
(rebuilt as sent, not evaluated again).  Inside a worker, for one obligation:

1. **exact simplification** (``simplify``): negation normal form with every atom ``p ~ 0`` in
   one sign, comparisons between numbers decided exactly (algebraic numbers included), an atom
   beside its negation folded -- one walk with memoised atoms (``_SIMPLIFIER``, one per
   worker), not sympy's canonicalising constructors;
2. **splitting**: ``A -> B & C`` is decided as ``A -> B`` and ``A -> C`` (nested implications and
   conjunctions likewise), each part on its own and cached on its own; the obligation is proved
   iff every part is, and a counterexample of one part is one of the whole -- it is re-checked
   exactly against the whole formula;
3. **the cache** (below), part by part;
4. **a cheap falsifier**, first: exact evaluation (rationals, in integers over a common
   denominator) at a fixed, seeded sequence of ``MAX_POINTS`` sample points -- small integers,
   halves, thirds, ... -- put on the equations of the hypothesis where one variable can be
   solved for (linear: rational; quadratic: a square root); any hit is re-checked exactly
   (``falsifies``) against the whole obligation.  Bounded by a number of points, not by time
   (deterministic, and cheap on the valid parts, most of them, which no point can falsify):
   only the first ``FIRST_POINTS`` are tried before z3's head start, the rest only for a part
   that z3 did not decide in it (a rational counterexample found cheaply is worth more than
   z3's, often algebraic, whose re-check costs a minimal polynomial; a proof is z3's anyway);
5. **the race**: z3 first has a head start of ``HEAD_START_S`` alone, in the worker itself
   (``_head_start``: most parts are decided by z3 in milliseconds, less than a fork costs);
   then, after the rest of the sample points, the chosen backends decide each remaining part
   in parallel, each in a contained
   child process of the worker (``procs``): the first proof or the first exactly re-checked
   counterexample wins and the others are killed (``auto``; QEPCAD B joins only when the formula
   is small enough for cylindrical algebraic decomposition, ``qepcad_suits``); before the
   race, a part of the right shape gets at most ``SOS_SHARE`` of the time left for an exact
   sum-of-squares certificate (``sos``: proofs only).  With ``all``
   every backend decides every part and the verdicts are combined by ``discharge.combine`` (a
   proof against a counterexample is an ERROR naming the backends).

**Cache**: a persistent store of PROVED and REFUTED answers (never UNKNOWN) under
``cache_dir``, else ``$SKVERIFY_CACHE_DIR``, else ``$XDG_CACHE_HOME/skverify`` (default
``~/.cache/skverify``).  The key is the canonical form of the (simplified) part -- atoms
``p ~ 0`` in one sign (``p``'s first term positive), symbols renamed ``v0, v1, ...`` in an
order that does not
depend on their names (a degree signature, ties by first occurrence in sympy's canonical
printing) -- plus the backend choice and the backends' versions.  A refutation is stored with its
counterexample (exact: rationals, or a real root of an integer polynomial by index), which is
mapped back to the obligation's own names and re-checked exactly on load; an entry that fails to
load or to re-check, or a damaged file (each record carries its key and a checksum), is
ignored (a miss), never trusted.

One piece (about 1200 lines): splitting, sampling, the cache and the race are the stages of one
decision and share its worker protocol (simplification is in ``simplify``).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import random
import re
import select
import signal
import time
import weakref
from collections import deque
from fractions import Fraction
from multiprocessing import Pipe
from multiprocessing.connection import wait as wait_connections
from pathlib import Path
from typing import Sequence

import sympy

from ..maths.algebraic import NOT_ALGEBRAIC
from ..maths.terms import quick_terms, rational_terms
from ..obligation import Obligation, Provenance
from ..resources import cache_directory
from .base import Result, Verdict, exact_sign, Undecided, falsifies
from .intervals import INTERVAL_SHARE, decide_on_boxes
from .sos import SOS_SHARE, part_proved_by_sos
from . import procs, wire
from .procs import Child, become_subreaper, fork, kill_descendants, kill_tree
from .simplify import (REVERSED, Simplifier, simplified_parts, simplify, split,  # noqa: F401
                       split_pairs)

__all__ = ["Decider", "CHOICES", "qepcad_suits", "canonical", "split", "simplify",
           "sample_counterexample", "cache_directory"]

CHOICES = ("auto", "all", "z3", "cvc5", "qepcad")
GRACE_S = 0.5            # the parent kills a worker at timeout_s + GRACE_S
HEAD_START_S = 0.2       # auto: z3 runs alone this long before the others join the race
FIRST_POINTS = 16        # sample points tried before z3's head start ...
MAX_POINTS = 300         # ... and the rest of them, when z3 did not decide, before the race
FORMAT = 1               # cache record format

_REL = sympy.core.relational.Relational
_SIMPLIFIER = Simplifier()   # one per worker: its atoms are shared by the obligations it decides
_SIMPLIFIER_MAX = 20000      # memo entries kept at most (then it starts afresh)


# ---------------------------------------------------------------------------------------
# canonical form (cache key)
# ---------------------------------------------------------------------------------------
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")


_KIND = {"<": "strict", ">": "strict", "<=": "weak", ">=": "weak", "==": "eq", "!=": "ne"}


def _signature(sym, atoms) -> tuple:
    out = []
    for a in atoms:
        p = a.lhs - a.rhs
        if sym not in p.free_symbols:
            continue
        terms = sympy.Add.make_args(p)
        degs = sorted(t.as_powers_dict().get(sym, 0) for t in terms)
        degs = tuple(int(d) if getattr(d, "is_Integer", False) else -1 for d in degs)
        out.append((_KIND[a.rel_op], len(terms), degs))
    return tuple(sorted(out, key=repr))


_MISS = object()
_ATOM_TERMS: dict = {}      # atom -> _atom_terms(atom), in a worker (atoms recur across parts)


def _atom_terms(a):
    """(symbols, [(coefficient, exponents)]) of an atom ``p ~ 0`` whose ``p = lhs - rhs`` is
    already an expanded polynomial with rational coefficients, one term per summand of ``p``
    (so ``expand`` and ``Poly`` would read the same terms): what ``_signature`` and ``_ctext``
    read off it, without building a ``Poly``; None for any other atom (they then ask sympy)."""
    hit = _ATOM_TERMS.get(a, _MISS)
    if hit is not _MISS:
        return hit
    p = a.lhs - a.rhs
    syms = sorted(p.free_symbols, key=lambda s: s.name)
    out = None
    if syms:
        quick = _quick_terms(p, {s: i for i, s in enumerate(syms)})
        if quick is not None and len(quick) == len(sympy.Add.make_args(p)):
            out = (syms, quick)
    if len(_ATOM_TERMS) > _ATOMS_MAX:
        _ATOM_TERMS.clear()
    _ATOM_TERMS[a] = out
    return out


def _signatures(syms, atoms) -> dict:
    """symbol -> repr(_signature(symbol, atoms)), every symbol at once (one pass over the
    atoms, their terms from ``_atom_terms``)."""
    entries: dict = {s: [] for s in syms}
    slow = []
    for a in atoms:
        info = _atom_terms(a)
        if info is None:
            slow.append(a)
            continue
        names, terms = info
        kind = _KIND[a.rel_op]
        for i, s in enumerate(names):
            if s in entries:
                entries[s].append((kind, len(terms), tuple(sorted(m[i] for _, m in terms))))
    for s in syms:
        if slow:
            entries[s] += list(_signature(s, slow))
        entries[s] = repr(tuple(sorted(entries[s], key=repr)))
    return entries


def _relations(f) -> set:
    """``f.atoms(Relational)`` of a formula of connectives over polynomial relations (those
    with ``_atom_terms``), read off the connectives only (sympy's walk, for anything else)."""
    out: set = set()
    todo = [f]
    while todo:
        g = todo.pop()
        if isinstance(g, _REL):
            if _atom_terms(g) is None:
                return f.atoms(_REL)
            out.add(g)
        elif isinstance(g, (sympy.And, sympy.Or, sympy.Not, sympy.Implies)):
            todo.extend(g.args)
        elif g is not sympy.true and g is not sympy.false:
            return f.atoms(_REL)
    return out


def _first_occurrence(text: str, syms) -> dict:
    names = {s.name: s for s in syms}
    pos: dict = {}
    for i, m in enumerate(_TOKEN.finditer(text)):
        s = names.get(m.group())
        if s is not None and s not in pos:
            pos[s] = i
    return pos


def _atom_text(f, index: dict) -> str | None:
    """``_ctext`` of an atom from ``_atom_terms``; None when it has no such terms."""
    info = _atom_terms(f)
    if info is None:
        return None
    names, quick = info
    where = [index[s] for s in names]
    full = len(index)
    terms = []
    for c, m in quick:
        e = [0] * full
        for j, k in zip(where, m):
            if k:
                e[j] = k
        terms.append((tuple(e), c))
    terms.sort(key=lambda t: t[0])
    op = f.rel_op
    if terms and terms[0][1] < 0:                       # p ~ 0 and -p ~' 0: one text
        terms, op = [(e, -c) for e, c in terms], REVERSED[op]
    return op + repr([(e, str(c)) for e, c in terms])


def _ctext(f, index: dict) -> str:
    """An exact text of ``f`` given the symbols' indices: atoms as their polynomials' sorted
    term lists in those variables, connectives with their arguments' texts sorted."""
    if f is sympy.true:
        return "T"
    if f is sympy.false:
        return "F"
    if isinstance(f, (sympy.And, sympy.Or)):
        tag = "&" if isinstance(f, sympy.And) else "|"
        return tag + "(" + ",".join(sorted(_ctext(a, index) for a in f.args)) + ")"
    if isinstance(f, _REL):
        quick = _atom_text(f, index)
        if quick is not None:
            return quick
        p = sympy.expand(f.lhs - f.rhs)
        gens = sorted(p.free_symbols, key=lambda s: index[s])
        if gens:
            try:
                poly = sympy.Poly(p, *gens)
                full = [0] * len(index)
                terms = []
                for m, c in poly.terms():
                    e = list(full)
                    for g, k in zip(gens, m):
                        e[index[g]] = k
                    terms.append((tuple(e), c))
                terms.sort(key=lambda t: t[0])
                op = f.rel_op
                if terms and terms[0][1].is_negative:      # p ~ 0 and -p ~' 0: one text
                    terms, op = [(e, -c) for e, c in terms], REVERSED[op]
                return op + repr([(e, str(c)) for e, c in terms])
            except sympy.PolynomialError:
                pass
    names = {s: sympy.Symbol(f"v{i}") for s, i in index.items()}
    return "?" + sympy.srepr(f.xreplace(names))


def canonical(f) -> tuple[str, list]:
    """(text, symbols in canonical order): an exact text of ``f`` in which the symbols are
    numbered in an order that depends on the formula's structure (degree signatures), names
    only breaking ties (by first occurrence in sympy's printing)."""
    syms = sorted(f.free_symbols, key=lambda s: s.name)
    sigs = _signatures(syms, _relations(f))
    if len(set(sigs.values())) < len(syms):
        pos = _first_occurrence(str(f), syms)
    else:
        pos = {}
    order = sorted(syms, key=lambda s: (sigs[s], pos.get(s, 0)))
    return _ctext(f, {s: i for i, s in enumerate(order)}), order


# ---------------------------------------------------------------------------------------
# the cheap falsifier
# ---------------------------------------------------------------------------------------
_VALUES = [Fraction(0), Fraction(1), Fraction(-1), Fraction(2), Fraction(-2), Fraction(1, 2),
           Fraction(-1, 2), Fraction(3), Fraction(-3), Fraction(1, 3), Fraction(-1, 3),
           Fraction(3, 2), Fraction(-3, 2), Fraction(4), Fraction(-4), Fraction(1, 4),
           Fraction(-1, 4), Fraction(5), Fraction(-5), Fraction(10), Fraction(-10)]


class _NotRational(Exception):
    pass


def _compile(p, syms):
    """p (polynomial, rational coefficients) -> [(coefficient, exponents)]."""
    terms = rational_terms(p, syms)
    if terms is None:
        raise _NotRational
    return [(c, m) for m, c in terms.items()]


def _quick_terms(p, index: dict):
    """The term list ``[(coefficient, exponents)]`` of an expanded polynomial read off its
    sympy tree (``maths.terms.quick_terms``: no ``Poly``); None when ``p`` has another shape
    (then ``Poly`` decides).  Equal monomials are merged."""
    terms = quick_terms(p, index)
    return None if terms is None else [(c, m) for m, c in terms.items()]


def _peval(terms, point) -> float:
    """The floating-point value at ``point`` of ``_Terms.floats``."""
    total = 0.0
    for c, exps in terms:
        for i, k in exps:
            c *= point[i] ** k
        total += c
    return total


class _Terms:
    """A compiled polynomial for exact evaluation at rational points in integers: coefficients
    over one denominator (``scale``), the point over one denominator (``_scaled``), so that a
    value costs one ``Fraction`` instead of one per operation, and a sign none."""

    __slots__ = ("terms", "floats", "scale", "ints", "degree")

    def __init__(self, terms: list):
        self.terms = terms                       # [(Fraction, exponents)]
        self.floats = [(_float(c), tuple((i, k) for i, k in enumerate(m) if k))
                       for c, m in terms]                # for floating-point filters
        scale = 1
        for c, _ in terms:
            scale = scale * c.denominator // math.gcd(scale, c.denominator)
        self.scale = scale
        self.ints = [(int(c * scale), [(i, k) for i, k in enumerate(m) if k], sum(m))
                     for c, m in terms]
        self.degree = max((d for _, _, d in self.ints), default=0)

    def numerator(self, point) -> int:
        """The value at ``point`` (``_scaled``) times ``scale * den**degree`` (> 0)."""
        nums, den = point
        top = self.degree
        total = 0
        for a, exps, d in self.ints:
            t = a * den ** (top - d) if d != top else a
            for i, k in exps:
                t *= nums[i] ** k
            total += t
        return total

    def value(self, point) -> Fraction:
        return Fraction(self.numerator(point), self.scale * point[1] ** self.degree)


def _float(c: Fraction) -> float:
    try:
        return float(c)
    except OverflowError:
        return math.copysign(math.inf, c)


def _scaled(values) -> tuple:
    """Rational values -> (integer numerators, common denominator)."""
    den = 1
    for v in values:
        den = den * v.denominator // math.gcd(den, v.denominator)
    return [v.numerator * (den // v.denominator) for v in values], den


_OPS = {"==": lambda v: v == 0, "!=": lambda v: v != 0, "<": lambda v: v < 0,
        "<=": lambda v: v <= 0, ">": lambda v: v > 0, ">=": lambda v: v >= 0}


_EPS = 1e-9
# floating-point guesses at irrational points: |v| <= 1e-9 is taken for 0 (a filter only, it
# may miss a counterexample but never makes one: every hit is checked exactly)
_NUMERIC = {"==": lambda v: abs(v) <= _EPS, "!=": lambda v: abs(v) > _EPS,
            "<": lambda v: v < -_EPS, "<=": lambda v: v <= _EPS, ">": lambda v: v > _EPS,
            ">=": lambda v: v >= -_EPS}


def _evaluator(f, syms, ops=None, compiled: dict | None = None):
    """f (NNF, atoms p ~ 0) -> a function point -> bool.  ``ops`` None: exact (rational
    points, given as ``_scaled``); _STRICT / _LENIENT: floating-point filters whose atoms are
    true only when robustly
    true / whenever they may be true (NNF is monotone in its atoms, so the whole formula is
    under- / over-approximated: a filter only, every hit is then checked exactly).
    ``compiled``: atom -> term list, shared between evaluators."""
    exact = ops is None or ops is _OPS
    ops = _OPS if ops is None else ops
    compiled = {} if compiled is None else compiled
    if f is sympy.true:
        return lambda pt: True
    if f is sympy.false:
        return lambda pt: False
    if isinstance(f, (sympy.And, sympy.Or)):
        parts = [_evaluator(a, syms, ops, compiled) for a in f.args]
        if isinstance(f, sympy.And):
            return lambda pt: all(g(pt) for g in parts)
        return lambda pt: any(g(pt) for g in parts)
    if isinstance(f, _REL):
        if f not in compiled:
            compiled[f] = _compiled_atom(f, syms)
        poly = compiled[f]
        op = ops[f.rel_op]
        if exact:          # the sign of the value is the numerator's
            return lambda pt: op(poly.numerator(pt))
        terms = poly.floats
        return lambda pt: op(_peval(terms, pt))
    raise _NotRational


_ATOMS: dict = {}         # (atom, symbols) -> _Terms, in a worker (atoms recur across parts)
_ATOMS_MAX = 20000


def _compiled_atom(f, syms) -> "_Terms":
    key = (f, tuple(syms))
    out = _ATOMS.get(key)
    if out is None:
        if len(_ATOMS) > _ATOMS_MAX:
            _ATOMS.clear()
        p = f.lhs if f.rhs == 0 else sympy.expand(f.lhs - f.rhs)
        out = _ATOMS[key] = _Terms(_compile(p, syms))
    return out


def _solvers(equations, syms):
    """For equations ``p = 0`` the sample points must satisfy: (variable index, coefficients of
    degree 0, 1[, 2] in that variable, compiled)."""
    out = []
    used: set = set()
    for p in equations:
        try:
            terms = _compile(p, syms)
        except _NotRational:
            continue
        best = None
        for i in range(len(syms)):
            d = max((m[i] for _, m in terms), default=0)
            if i not in used and d in (1, 2) and (best is None or d < best[1]):
                best = (i, d)
        if best is None:
            continue
        i, d = best
        compiled = [_Terms([(c, m[:i] + (0,) + m[i + 1:]) for c, m in terms if m[i] == k])
                    for k in range(d + 1)]                          # c0, c1[, c2]
        used.add(i)
        out.append((i, compiled))
    return out


def _term_expr(terms, syms):
    """A compiled term list as a sympy polynomial expression."""
    return sympy.Add(*[sympy.Rational(c.numerator, c.denominator) *
                       sympy.Mul(*[s ** k for s, k in zip(syms, m) if k]) for c, m in terms])


def _exact(v):
    return sympy.Rational(v.numerator, v.denominator) if isinstance(v, Fraction) else v


def _on_equations(pt, syms, solvers, rng, roots=None, exact=True):
    """Solve the equations' variables at the point (in order); -> (values, irrational, roots)
    or None when a solution does not exist (or is not found cheaply).  Once a value is a square
    root, the rest is solved in floating point unless ``exact`` (sympy, exact); ``roots`` fixes
    the choices of the square roots' signs (to redo a point exactly)."""
    vals = list(pt)
    irrational = floating = False
    chosen: list = []
    roots = list(roots) if roots is not None else None
    try:
        for i, compiled in solvers:
            if not irrational:
                step = _rational_step(compiled, vals, roots, rng, chosen)
                if step is None:
                    return None
                if not isinstance(step, tuple):
                    vals[i] = step
                    continue
                root, c1, c2, disc = step               # an irrational square root
                if not exact:
                    irrational = floating = True
                    vals = [float(v) for v in vals]
                    vals[i] = (-c1[0] / c1[1] + root * (disc[0] / disc[1]) ** 0.5) / (
                        2 * c2[0] / c2[1])
                else:
                    irrational = True
                    c1, c2, disc = (sympy.Rational(*q) for q in (c1, c2, disc))
                    vals[i] = sympy.expand((-c1 + root * sympy.sqrt(disc)) / (2 * c2))
                continue
            if floating:
                c = [_peval(t.floats, vals) for t in compiled]
            else:
                subs = {s: _exact(v) for s, v in zip(syms, vals)}
                c = [sympy.expand(_term_expr(t.terms, syms).xreplace(subs)) for t in compiled]
            value = _irrational_step(c, roots, rng, chosen, floating)
            if value is None:
                return None
            vals[i] = value
    except (Undecided, ZeroDivisionError, OverflowError, TypeError):
        return None
    return vals, irrational, chosen


def _root_sign(roots, rng, chosen: list) -> int:
    root = roots.pop(0) if roots else (1 if rng.random() < 0.5 else -1)
    chosen.append(root)
    return root


def _rational_step(compiled, vals, roots, rng, chosen: list):
    """One equation's variable at a rational point, in integers (coefficient k is
    ``N_k / D_k``, ``D_k > 0``): its value (a Fraction), None (no real solution), or, for an
    irrational square root, (sign chosen, c1, c2, discriminant), each as (N, D)."""
    point = _scaled(vals)
    num = [t.numerator(point) for t in compiled]
    den = [t.scale * point[1] ** t.degree for t in compiled]
    if len(num) == 2 or num[2] == 0:
        if num[1] == 0:
            return None
        return Fraction(-num[0] * den[1], den[0] * num[1])
    (n0, n1, n2), (d0, d1, d2) = num, den
    top = n1 * n1 * d2 * d0 - 4 * n2 * n0 * d1 * d1      # discriminant = top / bottom
    bottom = d1 * d1 * d2 * d0
    if top < 0:
        return None
    root = _root_sign(roots, rng, chosen)
    square = math.isqrt(top * bottom)                # top/bottom is a square iff top*bottom is
    if square * square == top * bottom:
        # (-c1 + root * square / bottom) / (2 c2)
        return Fraction((-n1 * bottom + root * square * d1) * d2, d1 * bottom * 2 * n2)
    return root, (n1, d1), (n2, d2), (top, bottom)


def _irrational_step(c: list, roots, rng, chosen: list, floating: bool):
    """One equation's variable from its coefficients at a point with a square root already:
    floats (``floating``) or sympy numbers (exact); None when there is no real solution."""
    def sign(v):
        return (v > 0) - (v < 0) if floating else exact_sign(v)
    if len(c) == 2 or sign(c[2]) == 0:
        if sign(c[1]) == 0:
            return None
        return -c[0] / c[1]
    c0, c1, c2 = c
    disc = c1 * c1 - 4 * c2 * c0
    if sign(disc) < 0:
        return None
    root = _root_sign(roots, rng, chosen)
    if floating:
        return (-c1 + root * disc ** 0.5) / (2 * c2)
    return sympy.expand((-c1 + root * sympy.sqrt(disc)) / (2 * c2))


def _sampling_tests(f, syms: list, nnf) -> tuple:
    """(exact test, floating-point filter, equation solvers) for the points where ``f`` is
    false (``nnf`` None: ``f`` is the closed formula); raises _NotRational."""
    shared: dict = {}
    if nnf is None:
        neg = simplify(sympy.Not(f))
        exact = _evaluator(neg, syms, None, shared)
        test = lambda pt: exact(_scaled(pt))  # noqa: E731
        maybe = _evaluator(neg, syms, _NUMERIC, shared)
        eqs = [a for a in (neg.args if isinstance(neg, sympy.And) else [neg])
               if isinstance(a, _REL) and a.rel_op == "=="]
    else:
        holds = _evaluator(nnf, syms, None, shared)
        robust = _evaluator(nnf, syms, _NUMERIC, shared)
        test = lambda pt: not holds(_scaled(pt))  # noqa: E731
        maybe = lambda pt: not robust(pt)  # noqa: E731
        eqs = [a for a in (nnf.args if isinstance(nnf, sympy.Or) else [nnf])
               if isinstance(a, _REL) and a.rel_op == "!="]
    return test, maybe, _solvers([sympy.expand(a.lhs - a.rhs) for a in eqs], syms)


def _sample_points(n: int, max_points: int, rng):
    """The sampled points: a grid of the first small values, then random ones."""
    import itertools
    k = 2
    while k < len(_VALUES) and (k + 1) ** n <= max_points // 2:
        k += 1
    grid = itertools.product(_VALUES[:k], repeat=n)
    randoms = ([rng.choice(_VALUES) for _ in range(n)] for _ in itertools.count())
    return itertools.chain(grid, randoms)


class _RootSigns:
    """The signs of the square roots chosen at one sample point: pseudo-random (a 64-bit
    linear congruential sequence), seeded by the point's index, so that the points from
    ``start`` on are the same whether or not those before them were evaluated."""

    def __init__(self, index: int):
        self.state = ((index + 1) * 0x9E3779B97F4A7C15) & _MASK64

    def random(self) -> float:
        self.state = (self.state * 6364136223846793005 + 1442695040888963407) & _MASK64
        return (self.state >> 11) / float(1 << 53)


_MASK64 = (1 << 64) - 1
_SEED = 20261217


def sample_counterexample(ob: Obligation, *, nnf=None, budget_s: float | None = None,
                          max_points: int = 300, start: int = 0, stop: int | None = None,
                          irrational_points: int = 2, names: frozenset | None = None):
    """A state that falsifies ``ob`` exactly (re-checked with ``falsifies``), found
    by exact evaluation at sampled points, or None.  ``nnf``: a formula that implies the
    obligation's closed formula, already simplified (one part of it): the points are sought
    where it is false.  The points are a fixed sequence of ``max_points`` (``_sample_points``,
    seeded): those from ``start`` to ``stop`` are evaluated, so that a decision can try the
    first few, then a backend, then the rest.  ``budget_s``: a bound on the wall time too.
    ``names``: the names of the obligation's free symbols, when the caller knows them."""
    f = ob.closed_formula if nnf is None else nnf
    syms = sorted(f.free_symbols, key=lambda s: s.name)
    if not syms:
        return None
    try:
        test, maybe, solvers = _sampling_tests(f, syms, nnf)
    except _NotRational:
        return None
    whole = names if names is not None else {s.name for s in ob.closed_formula.free_symbols}
    stop = max_points if stop is None else min(stop, max_points)
    end = None if budget_s is None else time.monotonic() + budget_s
    seen: set = set()
    irrational_tries = 0
    points = _sample_points(len(syms), max_points, random.Random(_SEED))
    for count, pt in enumerate(points):
        if count >= stop or (end is not None and time.monotonic() > end):
            return None
        if count < start:
            continue
        signs = _RootSigns(count)
        solved = _on_equations(pt, syms, solvers, signs, exact=False)
        if solved is None:
            continue
        vals, irrational, chosen = solved
        key = tuple(str(v) for v in vals)
        if key in seen:
            continue
        seen.add(key)
        if irrational:
            # a point with square roots: a floating-point filter, then sympy, exactly (a few)
            try:
                if not maybe([float(v) for v in vals]):
                    continue
            except (OverflowError, TypeError, ValueError, ZeroDivisionError):
                continue
            if irrational_tries >= irrational_points:
                continue
            irrational_tries += 1
            again = _on_equations(pt, syms, solvers, signs, roots=chosen, exact=True)
            if again is None:
                continue
            vals = again[0]
        else:
            try:
                if not test(vals):
                    continue
            except ZeroDivisionError:
                continue
        values = {s.name: _exact(v) for s, v in zip(syms, vals)}
        values.update({n: sympy.Integer(0) for n in whole if n not in values})
        if falsifies(ob, values) is True:
            return values
    return None


# ---------------------------------------------------------------------------------------
# QEPCAD B's share of the race
# ---------------------------------------------------------------------------------------

def qepcad_suits(f) -> bool:
    """Is the formula small enough for cylindrical algebraic decomposition?  Doubly exponential
    in the number of variables: few variables of any moderate degree, or more of low degree.
    Measured (bench/bench_decide.py, true claims, 5 s): QEPCAD B alone proves
    ``|x| <= 1 -> sum x_i^16 <= 1`` in 3 variables in 1 s where z3 and cvc5 time out, and is
    the fastest in 4 variables of degree 4 and 8; in 3 variables of degree 24 all three time
    out.  It joins the race (after z3's head start) below these limits."""
    n = len(f.free_symbols) + len({a for a in f.atoms(sympy.Pow) if a.is_number})
    deg = 0
    for a in f.atoms(_REL):
        p = sympy.expand(a.lhs - a.rhs)
        gens = sorted(p.free_symbols, key=lambda s: s.name)
        terms = _quick_terms(p, {s: i for i, s in enumerate(gens)})
        try:
            deg = max(deg, max((sum(m) for _, m in terms), default=0) if terms is not None
                      else sympy.Poly(p, *gens).total_degree() if gens else 0)
        except sympy.PolynomialError:
            return False
    limits = {0: 10 ** 6, 1: 200, 2: 60, 3: 24, 4: 10, 5: 4, 6: 3, 7: 2}
    return n in limits and deg <= limits[n]


# ---------------------------------------------------------------------------------------
# the cache
# ---------------------------------------------------------------------------------------

def _quadratic_to_json(v):
    """``a + b*sqrt(c)`` (rationals, ``c`` not a square, ``b != 0``) as the record
    ``_value_to_json`` makes from its minimal polynomial, read off the form: the primitive
    integer multiple of ``(x - a)**2 - b**2*c`` (leading coefficient positive), the root of
    index 1 (the larger) when ``b > 0``; None for any other value (then sympy decides)."""
    a, rest = v.as_coeff_Add()
    b, root = rest.as_coeff_Mul()
    if not (a.is_Rational and b.is_Rational and b != 0 and root.is_Pow
            and root.exp is sympy.S.Half and root.base.is_Rational and root.base > 0):
        return None
    c = Fraction(int(root.base.p), int(root.base.q))
    if math.isqrt(c.numerator) ** 2 == c.numerator and \
            math.isqrt(c.denominator) ** 2 == c.denominator:
        return None
    a, b = Fraction(int(a.p), int(a.q)), Fraction(int(b.p), int(b.q))
    coeffs = [Fraction(1), -2 * a, a * a - b * b * c]
    scale = 1
    for q in coeffs:
        scale = scale * q.denominator // math.gcd(scale, q.denominator)
    ints = [int(q * scale) for q in coeffs]
    g = math.gcd(*ints)
    return {"root": [str(k // g) for k in ints], "index": 1 if b > 0 else 0}


def _value_to_json(v):
    if v.is_Rational:
        return {"q": str(v)}
    quick = _quadratic_to_json(v)
    if quick is not None:
        return quick
    x = sympy.Symbol("x")
    if isinstance(v, sympy.CRootOf):
        poly, index = sympy.Poly(v.poly.as_expr().subs(v.poly.gens[0], x), x), int(v.index)
    else:
        # the minimal polynomial is irreducible: simple roots, CRootOf's real ones in order
        poly = sympy.Poly(sympy.minimal_polynomial(v, x), x)
        roots = poly.real_roots(radicals=False)
        approx = sympy.N(v, 60)
        dist = sorted(range(len(roots)), key=lambda i: abs(sympy.N(roots[i], 60) - approx))
        if not dist or (len(dist) > 1 and abs(sympy.N(roots[dist[1]], 60) - approx)
                        < sympy.Float(10) ** -30):
            raise ValueError("no unambiguous root")
        index = dist[0]
    coeffs = [str(sympy.Rational(c)) for c in poly.all_coeffs()]
    return {"root": coeffs, "index": index}


def _value_from_json(d):
    if set(d) == {"q"}:
        fr = Fraction(str(d["q"]))
        return sympy.Rational(fr.numerator, fr.denominator)
    coeffs = [Fraction(str(c)) for c in d["root"]]
    x = sympy.Symbol("x")
    poly = sympy.Poly([sympy.Rational(c.numerator, c.denominator) for c in coeffs], x)
    return sympy.CRootOf(poly, int(d["index"]), radicals=True)   # quadratics as radicals


def _digest(rec: dict) -> str:
    return hashlib.sha256(json.dumps(rec, sort_keys=True).encode()).hexdigest()


class _Cache:
    def __init__(self, directory: Path | None):
        self.dir = directory

    def _path(self, key: str) -> Path:
        return self.dir / key[:2] / f"{key}.json"

    def get(self, key: str):
        if self.dir is None:
            return None
        try:
            with open(self._path(key), encoding="utf-8") as fh:
                rec = json.load(fh)
            if not isinstance(rec, dict) or rec.get("format") != FORMAT:
                return None
            check = rec.pop("check", None)
            if rec.get("key") != key or check != _digest(rec):
                return None               # damaged, or stored under another key
            verdict = rec["verdict"]
            if verdict not in ("proved", "refuted"):
                return None
            cex = None
            if verdict == "refuted":
                cex = {str(k): _value_from_json(v) for k, v in rec["counterexample"].items()}
            return verdict, str(rec.get("backend", "?")), str(rec.get("reason", "")), cex
        except Exception:  # noqa: BLE001 - a corrupt or foreign file is a miss, never a crash
            return None

    def put(self, key: str, verdict: str, backend: str, reason: str, cex=None) -> None:
        if self.dir is None:
            return
        rec = {"format": FORMAT, "key": key, "verdict": verdict, "backend": backend,
               "reason": reason}
        try:
            if cex is not None:
                rec["counterexample"] = {str(k): _value_to_json(v) for k, v in cex.items()}
            rec["check"] = _digest(rec)
            path = self._path(key)
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            with open(tmp, "w", encoding="utf-8") as fh:
                json.dump(rec, fh)
            os.replace(tmp, path)
        except Exception:  # noqa: BLE001 - caching is best effort
            return


_VERSIONS: dict = {}


def _versions(names) -> list:
    from .registry import REGISTRY
    out = []
    for n in names:
        if n not in _VERSIONS:
            _VERSIONS[n] = REGISTRY[n]().version()
        out.append(f"{n}={_VERSIONS[n]}")
    return out


def _key(text: str, choice: str, names) -> str:
    blob = json.dumps([FORMAT, text, choice, _versions(names)])
    return hashlib.sha256(blob.encode()).hexdigest()


# ---------------------------------------------------------------------------------------
# one obligation, in a worker
# ---------------------------------------------------------------------------------------

def _run_backend(name: str, ob: Obligation, timeout_s: float) -> Result:
    from .registry import REGISTRY
    return REGISTRY[name]().check(ob, timeout_s)


def _race(ob: Obligation, names: list, everyone: bool, deadline: float,
          head_start_s: float = 0.0) -> list:
    """Each backend in a contained child; the first proof or re-checked counterexample wins
    (unless ``everyone``).  -> the results received (late ones are UNKNOWN 'time limit').
    ``head_start_s``: the first backend runs alone that long before the others start (most
    obligations are decided by z3 in milliseconds: the others would only take CPU from the
    other workers)."""
    children: dict = {}
    waiting = list(names)
    start = time.monotonic()
    try:
        results = []
        pending: dict = {}
        while pending or waiting:
            now = time.monotonic()
            if waiting:
                if now >= start + head_start_s or (children and not pending):
                    launch, waiting = waiting, []
                elif not children:
                    launch, waiting = waiting[:1], waiting[1:]
                else:
                    launch = []
                for n in launch:
                    c = Child(_run_backend, n, ob, max(0.05, deadline - now))
                    children[c] = pending[c] = n
            left = deadline - time.monotonic()
            if left <= 0:
                break
            if waiting:
                left = min(left, max(0.0, start + head_start_s - time.monotonic()))
            ready, _, _ = select.select(list(pending), [], [], left)
            decisive = False
            for child in ready:
                child.read_some()
                if not child.done:
                    continue
                name = pending.pop(child)
                out = child.result()
                child.kill()
                if out[0] == "ok":
                    r = out[1]
                else:
                    r = Result(ob.id, name, Verdict.UNKNOWN, None, f"{name} failed: {out[1]}")
                results.append(r)
                decisive |= r.verdict in (Verdict.PROVED, Verdict.REFUTED)
            if decisive and not everyone:
                return results
        for name in list(pending.values()) + waiting:
            results.append(Result(ob.id, name, Verdict.UNKNOWN, None, "time limit"))
        return results
    finally:
        for child in children:
            child.kill()


def _head_start(ob: Obligation, racers: list, choice: str, deadline: float):
    """z3 alone first, in this worker (no child process: most obligations are decided by z3 in
    milliseconds, and a fork costs more than that): for ``HEAD_START_S`` with ``auto``, for the
    whole time with ``z3`` alone.  -> [its result] when it decides (a counterexample re-checked
    exactly, by ``Backend.check``), else None (the race follows, z3 in it again).  z3 starts no
    process; should it overrun its own time limit, the parent kills this worker at the
    deadline."""
    if choice not in ("auto", "z3") or racers[:1] != ["z3"]:
        return None
    left = deadline - time.monotonic()
    budget = min(HEAD_START_S, left) if choice == "auto" else left
    if budget <= 0.01:
        return None
    try:
        r = _run_backend("z3", ob, budget)
    except Exception:  # noqa: BLE001 - z3 failed here: the race decides (z3 in a child again)
        return None
    if r.verdict in (Verdict.PROVED, Verdict.REFUTED) or choice == "z3":
        return [r]
    if r.verdict is Verdict.UNKNOWN and NOT_ALGEBRAIC in (r.reason or ""):
        return [r]      # a number no backend reads (pi: maths/algebraic.py): no race for it
    return None


def _part_ob(ob_id: str, f, kind: str) -> Obligation:
    return Obligation(id=ob_id, formula=f, description="", provenance=Provenance("decide"),
                      kind=kind)


def _fill(whole: Obligation, cex: dict) -> dict:
    names = {s.name for s in whole.closed_formula.free_symbols}
    out = {n: cex.get(n, sympy.Integer(0)) for n in sorted(names)}
    return out


def raw_key(f, choice: str, names) -> str | None:
    """A cache key of the formula exactly as built (no simplification: cheap, and the same in
    every run that builds the same formula); None when it holds a float."""
    try:
        text = _raw_text(f)
    except (ValueError, RecursionError):
        return None
    return _key("raw:" + text, choice, names)


_RAW_TEXT: dict = {}      # sympy node -> _raw_text(node): a function of the node (== is structural)
_RAW_MAX = 50000


def _raw_text(e) -> str:
    """The exact text of a node for ``raw_key``: its type, names, assumptions and numbers,
    its arguments' texts in order (memoised: obligations share their context and atoms)."""
    text = _RAW_TEXT.get(e)
    if text is not None:
        return text
    if isinstance(e, sympy.Dummy):      # distinct dummies may share a name
        text = f"D{e.name}:{e.dummy_index}:{sorted(e.assumptions0.items())}"
    elif isinstance(e, sympy.Symbol):
        text = f"S{type(e).__name__}:{e.name}:{sorted(e.assumptions0.items())}"
    elif isinstance(e, sympy.Rational):
        text = f"Q{e.p}/{e.q}"
    elif isinstance(e, sympy.Float):
        raise ValueError("float")
    elif not e.args:
        text = f"{type(e).__name__}:{e}"
    else:
        text = (f"{type(e).__name__}:{getattr(e, 'rel_op', '')}("
                + "".join(_raw_text(a) for a in e.args) + ")")
    if len(_RAW_TEXT) > _RAW_MAX:
        _RAW_TEXT.clear()
    _RAW_TEXT[e] = text
    return text


class _Task:
    """One obligation's decision in a worker: its settings, cache, clock and counters."""

    def __init__(self, ob: Obligation, cfg: dict):
        self.ob = ob
        self.start = time.monotonic()
        self.timeout_s = cfg["timeout_s"]
        self.deadline = self.start + cfg["timeout_s"]
        self.choice, self.names = cfg["choice"], cfg["names"]
        self.cache = _Cache(Path(cfg["cache_dir"]) if cfg["cache_dir"] else None)
        self.info = {"parts": 0, "cached_parts": 0, "sampled": False}
        self._names: frozenset | None = None
        if self.cache.dir is None:
            self.rkey = None
        elif "raw_key" in cfg:               # the parent's, of the formula it sent
            self.rkey = cfg["raw_key"]
        else:
            self.rkey = raw_key(ob.closed_formula, self.choice, self.names)

    def symbol_names(self) -> frozenset:
        """The names of the obligation's free symbols (computed once)."""
        if self._names is None:
            self._names = frozenset(s.name for s in self.ob.closed_formula.free_symbols)
        return self._names

    def done(self, verdict, backend, cex, reason, details=(), cached=False, store=True):
        """The answer (Result, info); a proof or refutation is kept under the raw key."""
        if store and self.rkey and verdict in (Verdict.PROVED, Verdict.REFUTED):
            self.cache.put(self.rkey, str(verdict), backend, reason, cex)
        return (Result(self.ob.id, backend, verdict, cex, reason, time.monotonic() - self.start,
                       tuple(details), cached), self.info)


def _decide_task(ob: Obligation, cfg: dict) -> tuple:
    """The decision of one obligation (in a worker): (Result, info)."""
    task = _Task(ob, cfg)
    if len(_SIMPLIFIER.memo) > _SIMPLIFIER_MAX:
        _SIMPLIFIER.memo.clear()
    answer = _raw_cache_answer(task)
    if answer is not None:
        return answer
    parts = [p for p in simplified_parts(ob.closed_formula, _SIMPLIFIER) if p is not sympy.true]
    task.info["parts"] = len(parts)
    answer = _simplification_answer(task, parts)
    if answer is not None:
        return answer
    parts = list(dict.fromkeys(parts))
    part_results: list = []
    keyed, answer = _look_up_parts(task, parts, part_results)
    if answer is not None:
        return answer
    if not keyed:
        backends = "+".join(sorted({r.backend for r in part_results})) or "cache"
        return task.done(Verdict.PROVED, backends, None,
                         part_results[0].reason if len(part_results) == 1 else
                         f"all {len(part_results)} parts proved", part_results, cached=True)
    answer = _sample_parts(task, keyed, 0, FIRST_POINTS)
    if answer is None:
        answer = _race_parts(task, keyed, part_results)
    return answer if answer is not None else _combined_answer(task, part_results)


def _raw_cache_answer(task: _Task):
    """The answer kept for the formula exactly as built (a refutation re-checked), or None."""
    if not task.rkey:
        return None
    hit = task.cache.get(task.rkey)
    if hit is None:
        return None
    verdict, backend, reason, cex = hit
    if verdict == "proved":
        return task.done(Verdict.PROVED, backend, None, reason, cached=True, store=False)
    full = _fill(task.ob, cex)
    if falsifies(task.ob, full) is True:
        return task.done(Verdict.REFUTED, backend, full, reason, cached=True, store=False)
    return None


def _simplification_answer(task: _Task, parts: list):
    """The answer when exact simplification decides the obligation, or None."""
    if not parts:
        return task.done(Verdict.PROVED, "simplification", None, "valid by exact simplification")
    if any(p is sympy.false for p in parts):
        zero = _fill(task.ob, {})
        if falsifies(task.ob, zero) is True:
            return task.done(Verdict.REFUTED, "simplification", zero,
                             "false by exact simplification (re-checked exactly)")
        # (a part that is false everywhere stays: the backends refute it or say unknown)
    return None


def _part_key(task: _Task, p) -> tuple:
    """(cache key, symbol order) of one simplified part; (None, None) without a cache or key."""
    key, order = None, None
    if task.cache.dir is not None:
        try:
            text, order = canonical(p)
            key = _key(text, task.choice, task.names)
        except Exception:  # noqa: BLE001 - no key, no cache
            key = None
    return key, order


def _look_up_parts(task: _Task, parts: list, part_results: list) -> tuple:
    """The cache, part by part: (parts left as (part, key, order), a refuting answer or None);
    cached proofs go to ``part_results``."""
    keyed = []
    for p in parts:
        key, order = _part_key(task, p)
        hit = task.cache.get(key) if key else None
        if hit is not None:
            verdict, backend, reason, cex = hit
            if verdict == "proved":
                task.info["cached_parts"] += 1
                part_results.append(Result(task.ob.id, backend, Verdict.PROVED, None, reason,
                                           cached=True))
                continue
            named = {order[int(i)].name: v for i, v in cex.items()
                     if str(i).isdigit() and int(i) < len(order)}
            full = _fill(task.ob, named)
            if falsifies(task.ob, full) is True:
                task.info["cached_parts"] += 1
                return keyed, task.done(Verdict.REFUTED, backend, full, reason, (), cached=True)
        keyed.append((p, key, order))
    return keyed, None


def _sample_parts(task: _Task, keyed: list, start: int, stop: int):
    """The cheap falsifier, part by part, at the sample points from ``start`` to ``stop``
    (``sample_counterexample``; stopping at the deadline): a refuting answer, or None."""
    sampled = "counterexample by exact evaluation at a sampled point (re-checked exactly)"
    for p, key, order in keyed:
        left = task.deadline - time.monotonic()
        if left <= 0:
            return None
        cex = sample_counterexample(task.ob, nnf=p, budget_s=left, max_points=MAX_POINTS,
                                    start=start, stop=stop, names=task.symbol_names())
        if cex is not None:
            task.info["sampled"] = True
            if key:
                _store(task.cache, key, order, "refuted", "sampling", sampled, cex)
            return task.done(Verdict.REFUTED, "sampling", cex, sampled)
    return None


def _racers(p, choice: str, names: list) -> list:
    """The backends that race on part ``p``: QEPCAD B only where it suits (``auto``)."""
    if choice != "auto":
        return names
    return [n for n in names if n != "qepcad" or qepcad_suits(p)] or names[:1]


def _race_parts(task: _Task, keyed: list, part_results: list):
    """The race, part by part: a refuting answer, or None with each part's result appended
    to ``part_results`` (stopping at the deadline)."""
    from .discharge import combine
    ob, choice, names = task.ob, task.choice, task.names
    for p, key, order in keyed:
        pob = _part_ob(ob.id, p, ob.kind)
        if time.monotonic() >= task.deadline:
            part_results.append(Result(ob.id, "+".join(_racers(p, choice, names)),
                                       Verdict.UNKNOWN, None, "time limit"))
            break
        if choice in ("auto", "z3"):
            answer, boxed = _interval_part(task, p, key, order)
            if answer is not None:
                return answer
            if boxed is not None:
                part_results.append(boxed)
                continue
        results = _head_start(pob, names, choice, task.deadline)   # z3 is never left out
        if results is None or results[0].verdict is Verdict.UNKNOWN:
            answer = _sample_parts(task, [(p, key, order)], FIRST_POINTS, MAX_POINTS)
            if answer is not None:
                return answer
        if results is None and choice == "auto":   # an exact SOS certificate (proofs only)
            reason = part_proved_by_sos(p, task.deadline - time.monotonic(), SOS_SHARE)
            if reason is not None:
                results = [Result(ob.id, "sos", Verdict.PROVED, None, reason)]
        if results is None:
            results = _race(pob, _racers(p, choice, names), choice == "all", task.deadline)
        r = combine(pob, results)
        if r.verdict is Verdict.REFUTED:
            full = _fill(ob, dict(r.counterexample or {}))
            if falsifies(ob, full) is True:
                if key:
                    _store(task.cache, key, order, "refuted", r.backend, r.reason,
                           r.counterexample)
                return task.done(Verdict.REFUTED, r.backend, full, r.reason, results)
            r = Result(ob.id, r.backend, Verdict.ERROR, full,
                       "a counterexample of a part does not falsify the whole obligation: a bug",
                       r.seconds, tuple(results))
        elif r.verdict is Verdict.PROVED and key:
            _store(task.cache, key, order, "proved", r.backend, r.reason)
        part_results.append(r)
    return None


def _interval_part(task: _Task, p, key, order) -> tuple:
    """Branch and prune with exact interval arithmetic (``intervals``) on a part whose
    counterexamples lie in a bounded box, for at most ``INTERVAL_SHARE`` of the time left:
    (a refuting answer or None, the part's PROVED result or None)."""
    left = task.deadline - time.monotonic()
    if left <= 0.05:
        return None, None
    try:
        a = decide_on_boxes(p, deadline=time.monotonic() + INTERVAL_SHARE * left)
    except (ValueError, TypeError, ZeroDivisionError, RecursionError):
        a = None
    if a is None or a.verdict == "unknown":
        return None, None
    if a.verdict == "proved":
        if key:
            _store(task.cache, key, order, "proved", "intervals", a.reason)
        return None, Result(task.ob.id, "intervals", Verdict.PROVED, None, a.reason)
    cex = _fill(task.ob, a.point)
    if falsifies(task.ob, cex) is not True:
        return None, None
    reason = a.reason + " (re-checked exactly)"
    if key:
        _store(task.cache, key, order, "refuted", "intervals", reason, cex)
    return task.done(Verdict.REFUTED, "intervals", cex, reason), None


def _combined_answer(task: _Task, part_results: list) -> tuple:
    """The answer from every part's result: proved if all are, else the worst verdict."""
    verdict = max(r.verdict for r in part_results)
    backends = "+".join(dict.fromkeys(r.backend for r in part_results))
    if verdict is Verdict.PROVED:
        reason = part_results[0].reason if len(part_results) == 1 else \
            f"all {len(part_results)} parts proved"
        return task.done(Verdict.PROVED, backends, None, reason, part_results,
                         cached=all(r.cached for r in part_results))
    worst = [r for r in part_results if r.verdict is verdict]
    if len(part_results) > 1:
        reason = f"{len(worst)} of {len(part_results)} parts {verdict}: {worst[0].reason}"
    else:
        reason = worst[0].reason
    return task.done(verdict, backends,
                     worst[0].counterexample if verdict is Verdict.ERROR else None,
                     reason, part_results, store=False)


def _store(cache, key, order, verdict, backend, reason, cex=None):
    if cex is not None:
        index = {s.name: i for i, s in enumerate(order)}
        cex = {index[n]: v for n, v in cex.items() if n in index}
    cache.put(key, verdict, backend, reason, cex)


def _worker_main(conn) -> None:  # pragma: no cover - runs in the worker
    try:
        os.setpgid(0, 0)
    except OSError:
        pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    become_subreaper()
    while True:
        try:
            msg = wire.loads(conn.recv_bytes())
        except (EOFError, OSError):
            break
        if msg is None:
            break
        tid, ob_id, formula, kind, cfg = msg
        ob = _part_ob(ob_id, formula, kind)
        spawned = procs.SPAWNED
        try:
            out = _decide_task(ob, cfg)
        except Exception as exc:  # noqa: BLE001 - an internal error is UNKNOWN, never a proof
            out = (Result(ob_id, "decider", Verdict.UNKNOWN, None,
                          f"internal error: {type(exc).__name__}: {exc}"), {})
        finally:
            if procs.SPAWNED != spawned:
                kill_descendants()
        try:
            data = wire.dumps((tid, out))
        except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable value
            data = wire.dumps((tid, (Result(ob_id, "decider", Verdict.UNKNOWN, None,
                                            f"internal error: {exc}"), {})))
        conn.send_bytes(data)
    kill_descendants()


# ---------------------------------------------------------------------------------------
# the Decider (parent side)
# ---------------------------------------------------------------------------------------

class _Worker:
    def __init__(self, others):
        parent, child = Pipe()
        try:
            pid = fork()               # a Ctrl-C meanwhile: the new worker is killed, then raised
        except KeyboardInterrupt:
            parent.close()
            child.close()
            raise
        if pid == 0:  # pragma: no cover - the worker
            try:
                parent.close()
                for w in others:
                    try:
                        w.conn.close()
                    except OSError:
                        pass
                _worker_main(child)
            finally:
                os._exit(0)
        child.close()
        try:
            os.setpgid(pid, pid)
        except OSError:
            pass
        self.pid = pid
        self.conn = parent
        self.alive = True

    def kill(self) -> None:
        if not self.alive:
            return
        self.alive = False
        kill_tree(self.pid)
        try:
            self.conn.close()
        except OSError:
            pass
        try:
            os.waitpid(self.pid, 0)
        except ChildProcessError:
            pass


def _kill_all(workers: list) -> None:
    for w in list(workers):
        w.kill()
    workers.clear()


class Decider:
    """Decides batches of obligations (see the module docstring).  ``backend``: "auto" (race the
    installed backends), "all" (every installed backend, verdicts combined), or one of "z3",
    "cvc5", "qepcad" (ValueError when not installed)."""

    def __init__(self, backend: str = "auto", *, timeout_s: float = 30.0, jobs: int | None = None,
                 cache: bool = True, cache_dir: Path | None = None):
        from .registry import REGISTRY
        if backend not in CHOICES:
            raise ValueError(f"unknown backend '{backend}' (expected one of: "
                             f"{', '.join(CHOICES)})")
        # one backend asked for: only it is looked for (cvc5's bindings cost 30-70 ms to load,
        # in every worker of a check-kyx run that decides with z3 alone)
        looked = list(REGISTRY) if backend in ("auto", "all") else \
            [n for n in REGISTRY if n == backend]
        installed = [n for n in looked if REGISTRY[n]().available()]
        only = os.environ.get("SKVERIFY_BACKENDS")
        wanted = [w.strip() for w in only.split(",") if w.strip()] if only else list(REGISTRY)
        if backend in ("auto", "all"):
            names = [n for n in installed if n in wanted]
            if not names:
                raise ValueError("no decision procedure is installed (z3, cvc5 or qepcad)")
        else:
            if backend not in installed:
                raise ValueError(f"backend '{backend}' is not installed")
            names = [backend]
        self.backend = backend
        self.names = names
        self.timeout_s = float(timeout_s)
        self.jobs = max(1, int(jobs or os.cpu_count() or 1))
        self.cache_dir = cache_directory(cache_dir) if cache else None
        missing = [n for n in REGISTRY if n not in installed] if backend in ("auto", "all") else []
        self.stats = {"decided": 0, "cache_hits": 0, "unknown_seconds": 0.0, "seconds": 0.0,
                      "missing_backends": missing, "backends": list(names), "parts": 0,
                      "cache_part_hits": 0, "sampled": 0, "time_limits": 0,
                      "wall_seconds": 0.0}
        self._workers: list[_Worker] = []
        self._finalizer = weakref.finalize(self, _kill_all, self._workers)

    # -- context manager -------------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self) -> None:
        """Kill every worker (and everything below it); idempotent."""
        _kill_all(self._workers)

    def start(self) -> None:
        """Fork the workers now (else the first ``decide`` does): before a thread of this
        process starts, so that no worker is forked while another thread holds a lock."""
        while len(self._workers) < self.jobs:
            self._workers.append(_Worker(self._workers))
    # -- deciding --------------------------------------------------------------------------
    def _cfg(self) -> dict:
        return {"choice": self.backend, "names": self.names, "timeout_s": self.timeout_s,
                "cache_dir": str(self.cache_dir) if self.cache_dir is not None else None}

    def decide(self, obligations: Sequence[Obligation]) -> list[Result]:
        obs = list(obligations)
        results: list = [None] * len(obs)
        if not obs:
            return []
        started = time.monotonic()
        try:
            return self._decide(obs, results)
        finally:
            self.stats["wall_seconds"] += time.monotonic() - started

    def _decide(self, obs: list, results: list) -> list[Result]:
        cfg = self._cfg()
        queue = deque()
        cache = _Cache(self.cache_dir)
        keys: dict = {}                  # index -> raw key (sent: the worker need not redo it)
        for i, ob in enumerate(obs):
            # a proof of the very same formula: no worker needed (refutations are re-checked
            # in the workers, under the time limit)
            t0 = time.monotonic()
            key = raw_key(ob.closed_formula, self.backend, self.names) if cache.dir else None
            keys[i] = key
            hit = cache.get(key) if key else None
            if hit is not None and hit[0] == "proved":
                self._record(i, ob, Result(ob.id, hit[1], Verdict.PROVED, None, hit[2],
                                           cached=True), {}, time.monotonic() - t0, results)
            else:
                queue.append(i)
        busy: dict = {}                  # worker -> (index, start, hard deadline)
        try:
            while queue or busy:
                idle = [w for w in self._workers if w not in busy]
                while queue and (idle or len(self._workers) < self.jobs):
                    if idle:
                        w = idle.pop()
                    else:
                        w = _Worker(self._workers)
                        self._workers.append(w)
                    i = queue.popleft()
                    ob = obs[i]
                    t0 = time.monotonic()
                    limit = self._limit(ob)
                    w.conn.send_bytes(wire.dumps((i, ob.id, ob.closed_formula, ob.kind,
                                                  {**cfg, "timeout_s": limit,
                                                   "raw_key": keys[i]})))
                    busy[w] = (i, t0, t0 + limit + GRACE_S)
                now = time.monotonic()
                wait_s = max(0.0, min(d for _, _, d in busy.values()) - now)
                ready = wait_connections([w.conn for w in busy], timeout=wait_s)
                by_conn = {w.conn: w for w in busy}
                now = time.monotonic()
                for conn in ready:
                    w = by_conn[conn]
                    i, t0, _ = busy.pop(w)
                    try:
                        _tid, (res, info) = wire.loads(conn.recv_bytes())
                    except (EOFError, OSError):
                        res, info = Result(obs[i].id, self.backend, Verdict.UNKNOWN, None,
                                           "the worker process died"), {}
                        self._drop(w)
                    self._record(i, obs[i], res, info, now - t0, results)
                for w, (i, t0, hard) in list(busy.items()):
                    if hard <= now:
                        busy.pop(w)
                        self._drop(w)
                        self.stats["time_limits"] += 1
                        res = Result(obs[i].id, self.backend, Verdict.UNKNOWN, None,
                                     f"time limit ({self._limit(obs[i]):g}s)")
                        self._record(i, obs[i], res, {}, now - t0, results)
        except BaseException:
            self.close()
            raise
        return results

    def _limit(self, ob: Obligation) -> float:
        """The obligation's time limit: the Decider's, or less when the obligation asks for
        less (a search for a counterexample, not a premise of a proof)."""
        own = getattr(ob, "time_limit", None)
        return self.timeout_s if own is None else min(self.timeout_s, float(own))

    def _drop(self, w: _Worker) -> None:
        w.kill()
        if w in self._workers:
            self._workers.remove(w)

    def _record(self, i, ob, res: Result, info: dict, wall: float, results: list) -> None:
        import dataclasses
        if res.obligation_id != ob.id:
            res = dataclasses.replace(res, obligation_id=ob.id)
        res = dataclasses.replace(res, seconds=wall)
        results[i] = res
        st = self.stats
        st["decided"] += 1
        st["seconds"] += wall
        st["cache_hits"] += bool(res.cached)
        st["parts"] += info.get("parts", 0)
        st["cache_part_hits"] += info.get("cached_parts", 0)
        st["sampled"] += bool(info.get("sampled"))
        if res.verdict is Verdict.UNKNOWN:
            st["unknown_seconds"] += wall
