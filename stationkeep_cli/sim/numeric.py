"""Floating-point evaluation of a model's own sympy formulas: for simulation, sampling and plots.

Nothing here proves anything.  Formulas are the sympy objects the spec grammar built (never user
text): each atomic comparison is normalised to ``expr REL 0`` (REL one of <, <=, =, !=) after
negations are pushed to the atoms, and ``expr`` is compiled once with ``sympy.lambdify``.  The
named constants of the model (e.g. s = sqrt(2)) are substituted by their exact values first.

Two readings of a formula:

* ``holds(cols, tol)``: truth, each atom relaxed by ``tol`` (``tol=0`` is the plain reading:
  strict comparisons stay strict);
* ``margin(cols)``: a signed robustness value, positive inside (``min`` over ``&``, ``max`` over
  ``|``, ``-expr`` for ``expr <= 0``, ``-|expr|`` for ``expr = 0``); continuous where the atoms
  are, so it serves as an event function.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Mapping, Sequence

import numpy as np
import sympy
from sympy.logic.boolalg import Boolean, BooleanFalse, BooleanTrue

from ..spec.formula import to_infix

__all__ = ["Atom", "CompiledFormula", "CompiledTerm", "CompiledVector", "constant_values", "derive_state",
           "state_columns", "bind_constants", "unbound_constants"]

_REL = {"<": "<", "<=": "<=", "==": "=", "!=": "!="}


def constant_values(model) -> dict:
    """symbol -> exact value of every named constant of the model that has one (a symbolic
    constant, ``c: {assume: ...}``, has a value only once ``bind_constants`` gave it one)."""
    return {sym: c.value for sym, c in model.constants.items() if c.value is not None}


def unbound_constants(model) -> list:
    """The symbolic constants that have no value (simulation cannot evaluate them)."""
    return [c for c in model.constants.values() if c.value is None]


def bind_constants(model, values: Mapping[str, sympy.Expr]):
    """The model with its symbolic constants given exact ``values`` (name -> number), for
    simulation only: the constants keep their assumptions as facts."""
    if not values:
        return model
    consts = {sym: (replace(c, value=sympy.sympify(values[c.name], strict=True))
                    if c.value is None and c.name in values else c)
              for sym, c in model.constants.items()}
    return replace(model, constants=consts)


@dataclass(frozen=True)
class Atom:
    """``expr REL 0``; ``inside`` is the sign convention: margin = -expr for < and <=."""

    rel: str            # "<", "<=", "=", "!="
    expr: sympy.Expr    # constants substituted
    text: str           # the atom as written back in spec syntax
    surface: str        # its boundary, lhs = rhs

    def margin(self, v):
        if self.rel in ("<", "<="):
            return -v
        if self.rel == "=":
            return -np.abs(v)
        return np.abs(v)

    def relaxed_margin(self, v, tol: float = 0.0, strict_tol: float | None = None):
        """A continuous value that is >= 0 exactly where ``holds(v, tol, strict_tol)`` is
        true (up to its boundary): the event function of 'the atom becomes true'."""
        if strict_tol is not None and self.rel in ("<", "!="):
            return (-v - strict_tol) if self.rel == "<" else (np.abs(v) - strict_tol)
        if self.rel in ("<", "<="):
            return tol - v
        if self.rel == "=":
            return tol - np.abs(v)
        return np.abs(v) + tol

    def holds(self, v, tol: float = 0.0, strict_tol: float | None = None):
        """Truth of the atom, relaxed by tol; with strict_tol, strict comparisons must hold by
        more than strict_tol (an open domain stays open up to float noise)."""
        if strict_tol is not None and self.rel in ("<", "!="):
            return (v < -strict_tol) if self.rel == "<" else (np.abs(v) > strict_tol)
        if self.rel == "<":
            return v < tol
        if self.rel == "<=":
            return v <= tol
        if self.rel == "=":
            return np.abs(v) <= tol
        return (np.abs(v) > 0) if tol == 0 else np.ones_like(np.asarray(v), dtype=bool)


def _atom(rel: sympy.core.relational.Relational, consts) -> Atom:
    lhs, rhs = rel.lhs, rel.rhs
    op = rel.rel_op
    if op in (">", ">="):
        lhs, rhs, op = rhs, lhs, {">": "<", ">=": "<="}[op]
    expr = sympy.sympify(lhs - rhs, strict=True)
    expr = sympy.expand(expr.subs(consts)) if consts else expr
    return Atom(_REL[op], expr, to_infix(rel),
                to_infix(sympy.Eq(rel.lhs, rel.rhs, evaluate=False)))


@functools.lru_cache(maxsize=4096)
def _lambdified(args: tuple, expr, modules: str):
    """``sympy.lambdify``, kept per (arguments, term, modules): a simulator compiles some 250
    terms, and simulate, falsify and plot build simulators of the same model again and again
    (the compiled functions are pure; a term is a hashable sympy object or a tuple of them)."""
    return sympy.lambdify(args, list(expr) if isinstance(expr, tuple) else expr,
                          modules=modules)


class CompiledTerm:
    """A sympy term over ``args`` compiled for numpy arrays (``__call__``) and for Python
    floats (``scalar``)."""

    def __init__(self, expr: sympy.Expr, args: Sequence[sympy.Symbol], consts=None):
        expr = sympy.sympify(expr, strict=True)      # a sympy object (or a number), never text
        self.expr = expr.subs(consts) if consts else expr
        self.args = tuple(args)
        self._np = _lambdified(self.args, self.expr, "numpy")
        self._math = _lambdified(self.args, self.expr, "math")

    def __call__(self, *cols):
        with np.errstate(all="ignore"):
            out = np.asarray(self._np(*cols), dtype=float)
        if cols:
            shape = np.broadcast_shapes(*(np.shape(c) for c in cols))
            if out.shape != shape:
                out = np.broadcast_to(out, shape)
        return out

    def scalar(self, *vals) -> float:
        try:
            return float(self._math(*vals))
        except (ZeroDivisionError, ValueError, OverflowError):
            return math.nan


class CompiledVector:
    """A list of sympy terms over ``args``, compiled for Python floats: ``scalar`` returns a
    float array."""

    def __init__(self, exprs, args: Sequence[sympy.Symbol], consts=None):
        exprs = [sympy.sympify(e, strict=True) for e in exprs]
        self.exprs = [e.subs(consts) for e in exprs] if consts else exprs
        self.args = tuple(args)
        self._math = _lambdified(self.args, tuple(self.exprs), "math")

    def scalar(self, *vals) -> np.ndarray:
        try:
            return np.array(self._math(*vals), dtype=float)
        except (ZeroDivisionError, ValueError, OverflowError):
            return np.full(len(self.exprs), math.nan)


class CompiledFormula:
    """A sympy Boolean over ``args`` (the state symbols), compiled for evaluation."""

    def __init__(self, formula: Boolean, args: Sequence[sympy.Symbol], consts=None,
                 text: str | None = None):
        self.formula = formula
        self.args = tuple(args)
        self.text = text if text is not None else to_infix(formula)
        self.atoms: list[Atom] = []
        self._tree = self._compile(sympy.to_nnf(formula, simplify=False), consts or {})
        self._terms = [CompiledTerm(a.expr, self.args) for a in self.atoms]

    def _compile(self, f, consts):
        if f is sympy.true or isinstance(f, BooleanTrue):
            return ("true",)
        if f is sympy.false or isinstance(f, BooleanFalse):
            return ("false",)
        if isinstance(f, sympy.And):
            return ("and", [self._compile(a, consts) for a in f.args])
        if isinstance(f, sympy.Or):
            return ("or", [self._compile(a, consts) for a in f.args])
        if isinstance(f, sympy.core.relational.Relational):
            self.atoms.append(_atom(f, consts))
            return ("atom", len(self.atoms) - 1)
        raise ValueError(f"cannot evaluate {f!r} numerically")  # pragma: no cover - NNF

    # -- evaluation ----------------------------------------------------------------------
    def atom_values(self, *cols) -> list:
        return [t(*cols) for t in self._terms]

    def atom_scalar(self, i: int, *vals) -> float:
        return self._terms[i].scalar(*vals)

    def _walk(self, node, vals, leaf, join_and, join_or, shape):
        kind = node[0]
        if kind == "true":
            return leaf(None, True, shape)
        if kind == "false":
            return leaf(None, False, shape)
        if kind == "atom":
            return leaf(node[1], vals[node[1]], shape)
        parts = [self._walk(n, vals, leaf, join_and, join_or, shape) for n in node[1]]
        out = parts[0]
        for p in parts[1:]:
            out = (join_and if kind == "and" else join_or)(out, p)
        return out

    def holds(self, *cols, tol: float = 0.0, strict_tol: float | None = None, values=None):
        vals = values if values is not None else self.atom_values(*cols)
        shape = np.broadcast(*cols).shape if cols else ()

        def leaf(i, v, shp):
            if i is None:
                return np.full(shp, v, dtype=bool)
            with np.errstate(invalid="ignore"):
                return np.asarray(self.atoms[i].holds(v, tol, strict_tol), dtype=bool)
        return self._walk(self._tree, vals, leaf, np.logical_and, np.logical_or, shape)

    def margin(self, *cols, values=None):
        vals = values if values is not None else self.atom_values(*cols)
        shape = np.broadcast(*cols).shape if cols else ()

        def leaf(i, v, shp):
            if i is None:
                return np.full(shp, np.inf if v else -np.inf)
            return np.asarray(self.atoms[i].margin(v), dtype=float)
        return self._walk(self._tree, vals, leaf, np.fmin, np.fmax, shape)

    def relaxed_margin(self, *cols, tol: float = 0.0, strict_tol: float | None = None):
        """min over &, max over | of the atoms' relaxed margins: >= 0 where ``holds`` with the
        same tolerances is true (continuous: it serves as an event function)."""
        vals = self.atom_values(*cols)
        shape = np.broadcast(*cols).shape if cols else ()

        def leaf(i, v, shp):
            if i is None:
                return np.full(shp, np.inf if v else -np.inf)
            return np.asarray(self.atoms[i].relaxed_margin(v, tol, strict_tol), dtype=float)
        return self._walk(self._tree, vals, leaf, np.fmin, np.fmax, shape)

    def failing(self, *vals, tol: float = 0.0, strict_tol: float | None = None) -> list[str]:
        """The atoms that fail at one state (for messages)."""
        out = []
        for i, a in enumerate(self.atoms):
            v = self._terms[i].scalar(*vals)
            if not bool(a.holds(v, tol, strict_tol)):
                out.append(a.text)
        return out


_ABSTRACTIONS: dict = {}


def _abstraction_terms(model) -> list:
    """(variable, free symbols, compiled term) for each abstracted variable, compiled once."""
    hit = _ABSTRACTIONS.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1]
    consts = constant_values(model)
    out = []
    for v in model.variables:
        if v.abstracts is not None:
            free = sorted(v.abstracts.free_symbols - set(consts), key=lambda s: s.name)
            out.append((v, free, CompiledTerm(v.abstracts, free, consts)))
    if len(_ABSTRACTIONS) > 64:
        _ABSTRACTIONS.clear()
    _ABSTRACTIONS[id(model)] = (model, out)
    return out


def derive_state(model, given: Mapping[str, np.ndarray | float]) -> dict:
    """Complete a (partial) assignment of the state through the abstraction links
    (g = cos(phi), h = sin(phi), e = 1/d): name -> value (arrays broadcast).  Returns the
    completed mapping; names that cannot be derived are left out."""
    values = dict(given)
    pending = [t for t in _abstraction_terms(model) if t[0].name not in values]
    progress = True
    while pending and progress:
        progress = False
        for item in list(pending):
            v, free, term = item
            if all(s.name in values for s in free):
                values[v.name] = term(*[np.asarray(values[s.name], dtype=float) for s in free])
                pending.remove(item)
                progress = True
    return values


def state_columns(model, values: Mapping[str, np.ndarray | float]) -> list:
    """The state, in the model's variable order, as a list of arrays (for compiled formulas)."""
    return [np.asarray(values[v.name], dtype=float) for v in model.variables]
