"""Exact simplification and splitting of an obligation's formula, the first stage of a decision
(``decide``): negation normal form with every comparison written ``p ~ 0`` (p expanded), the
comparisons between numbers decided exactly, and ``A -> B & C`` split into ``A -> B``, ``A -> C``.

The normal form of ``maths.lie.atoms_nnf`` with each atom in one sign (``p ~ 0`` and
``-p ~' 0`` are one atom), computed in one walk that carries the polarity instead of sympy's
``to_nnf`` followed by sympy's ``And``/``Or`` constructors: these canonicalise and sort every
argument on every call (``Relational.canonical``, ``ordered``), which cost more than z3's
answer on the small parts a decision is made of.  (``atoms_nnf`` itself stays as it is: its
formulas are printed -- .kyx lemmas, reports -- with the atoms as the user wrote them.)  Here

- a comparison is normalised once per polarity (``Simplifier.memo``, shared by every part of a
  formula: the hypotheses of ``H -> B & C`` are converted once, not once per part);
- a conjunction or disjunction is flattened, ``true``/``false`` are absorbed, duplicates are
  dropped (first occurrence kept: the order is the input's, so it is deterministic), and
  ``p ~ 0`` beside its negation on the same ``p`` makes it ``false`` (``&``) or ``true``
  (``|``) -- sympy's constructors do the same on their canonical forms.

Only equivalences are applied, so a part is valid iff the formula it comes from is (parts:
the conjunction of the parts is equivalent to the formula).  A formula with a float, or with a
construct that is not a comparison or a connective, is left as it is (the backends say
unknown).
"""
from __future__ import annotations

import sympy

from ..maths.lie import unevaluated_lattice
from .base import Undecided, exact_sign

__all__ = ["REVERSED", "Simplifier", "simplify", "split", "split_pairs", "simplified_parts",
           "MAX_PARTS"]

MAX_PARTS = 64           # more parts than this: decided whole

_REL = sympy.core.relational.Relational
_MAKE = {"<": sympy.Lt, "<=": sympy.Le, ">": sympy.Gt, ">=": sympy.Ge, "==": sympy.Eq,
         "!=": sympy.Ne}
_NEGATED = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "==": "!=", "!=": "=="}
REVERSED = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}
_HOLDS = {"==": lambda s: s == 0, "!=": lambda s: s != 0, "<": lambda s: s < 0,
          "<=": lambda s: s <= 0, ">": lambda s: s > 0, ">=": lambda s: s >= 0}


def _conjuncts(f) -> list:
    return list(f.args) if isinstance(f, sympy.And) else [f]


def split_pairs(f, hyps: tuple = ()) -> list:
    """``H -> (B & C)`` -> ``[(H, B), (H, C)]`` (hypotheses as a tuple of conjuncts; nested
    implications merge theirs)."""
    if isinstance(f, sympy.And):
        out = []
        for a in f.args:
            out += split_pairs(a, hyps)
        return out
    if isinstance(f, sympy.Implies):
        a, b = f.args
        return split_pairs(b, hyps + tuple(_conjuncts(a)))
    return [(hyps, f)]


def split(f) -> list:
    """``H -> (B & C)`` -> ``[H -> B, H -> C]`` (nested implications merge their hypotheses)."""
    return [sympy.Implies(sympy.And(*h), c) if h else c for h, c in split_pairs(f)]


def _expanded(p):
    """``sympy.expand(p)``, without the call when ``p`` is a sum of terms that are rationals
    times powers of symbols with positive integer exponents: such a sum is expanded already
    (expand would return it unchanged)."""
    for term in sympy.Add.make_args(p):
        for factor in sympy.Mul.make_args(term):
            if factor.is_Rational or factor.is_Symbol:
                continue
            if factor.is_Pow and factor.base.is_Symbol and factor.exp.is_Integer and \
                    factor.exp > 0:
                continue
            return sympy.expand(p)
    return p


def _leading_sign(p) -> int:
    """The sign of the rational coefficient of p's term whose monomial comes first
    (``_monomial_key``): the same term in ``p`` and ``-p`` (so ``p ~ 0`` and ``-p ~' 0`` get
    one form), in every run."""
    best, sign = None, 1
    for t in sympy.Add.make_args(p):
        c, m = t.as_coeff_Mul()
        key = _monomial_key(m)
        if best is None or key < best:
            best, sign = key, (1 if c >= 0 else -1)
    return sign


def _monomial_key(m) -> tuple:
    """A key of a monomial that depends on its symbols' names and exponents only: its
    (name, exponent) pairs, sorted (str(m) for another shape)."""
    out = []
    for factor in sympy.Mul.make_args(m):
        base, k = factor.as_base_exp()
        if factor is sympy.S.One:
            continue
        if not isinstance(base, sympy.Symbol) or not k.is_Integer:
            return (("~" + str(m), 0),)
        out.append((base.name, int(k)))
    return tuple(sorted(out))


class Simplifier:
    """Negation normal form with normalised atoms, memoised (see the module docstring).  One
    instance may serve many formulas: ``memo`` maps (comparison, polarity) to its atom."""

    def __init__(self):
        self.memo: dict = {}

    def atom(self, rel, positive: bool):
        """``rel`` (or its negation) as ``p ~ 0`` with p expanded; true/false when p is a
        number whose sign is decided exactly."""
        key = (rel, positive)
        out = self.memo.get(key)
        if out is None:
            op = rel.rel_op if positive else _NEGATED[rel.rel_op]
            p = _expanded(rel.lhs if rel.rhs is sympy.S.Zero else rel.lhs - rel.rhs)
            out = None
            if not p.free_symbols:
                try:
                    out = sympy.true if _HOLDS[op](exact_sign(p)) else sympy.false
                except Undecided:
                    out = None
            if out is None:
                if _leading_sign(p) < 0:
                    p, op = _expanded(-p), REVERSED[op]
                out = _MAKE[op](p, 0, evaluate=False)
            self.memo[key] = out
        return out

    def nnf(self, f, positive: bool = True):
        """``f`` (``positive``) or its negation in negation normal form; ValueError on a
        construct that is not a comparison or a connective."""
        if f is sympy.true or f is sympy.false:
            return f if positive else (sympy.false if f is sympy.true else sympy.true)
        if isinstance(f, _REL):
            return self.atom(f, positive)
        if isinstance(f, sympy.Not):
            return self.nnf(f.args[0], not positive)
        if isinstance(f, (sympy.And, sympy.Or)):
            conj = isinstance(f, sympy.And) == positive
            return self.join(conj, [self.nnf(a, positive) for a in f.args])
        if isinstance(f, sympy.Implies):
            a, b = f.args
            return self.join(not positive, [self.nnf(a, not positive), self.nnf(b, positive)])
        if isinstance(f, (sympy.Equivalent, sympy.Xor, sympy.ITE)):
            from sympy.logic.boolalg import to_nnf
            return self.nnf(to_nnf(f if positive else sympy.Not(f), simplify=False), True)
        raise ValueError(f"not a first-order formula over comparisons: {f}")

    @staticmethod
    def join(conj: bool, args: list):
        """The conjunction (``conj``) or disjunction of formulas in NNF, flattened; see the
        module docstring."""
        cls, zero, unit = ((sympy.And, sympy.false, sympy.true) if conj else
                           (sympy.Or, sympy.true, sympy.false))
        out: dict = {}
        seen: set = set()
        for a in args:
            if a is zero:
                return zero
            if a is unit:
                continue
            for b in (a.args if isinstance(a, cls) else (a,)):
                if b in out:
                    continue
                if isinstance(b, _REL):
                    # (the right-hand side too: ``x < 1 | x >= 2`` is no tautology)
                    if (b.lhs, b.rhs, _NEGATED[b.rel_op]) in seen:
                        return zero
                    seen.add((b.lhs, b.rhs, b.rel_op))
                out[b] = None
        if not out:
            return unit
        if len(out) == 1:
            return next(iter(out))
        return unevaluated_lattice(cls, tuple(out))

    def parts(self, f) -> list:
        """The parts of ``f`` (``split_pairs``), each simplified as ``simplify`` does (a part
        that cannot be is left as it is); ``f`` whole, simplified, when it has more than
        ``MAX_PARTS`` parts."""
        pairs = split_pairs(f)
        if len(pairs) > MAX_PARTS:
            return [simplify(f, self)]
        floats = f.has(sympy.Float)
        out = []
        for hyps, c in pairs:
            if not floats or not any(g.has(sympy.Float) for g in hyps + (c,)):
                try:
                    out.append(self.join(False, [self.nnf(h, False) for h in hyps] +
                                         [self.nnf(c, True)]))
                    continue
                except (ValueError, TypeError, AttributeError):
                    pass
            out.append(sympy.Implies(sympy.And(*hyps), c) if hyps else c)
        return out


def simplify(f, simplifier: Simplifier | None = None):
    """An equivalent formula: NNF, atoms ``p ~ 0`` with p expanded, constant atoms decided.
    Unchanged when the formula is not built from comparisons and connectives, or has a float
    (floats are not exact numbers: left to the backends, which say unknown)."""
    if f.has(sympy.Float):
        return f
    try:
        return (simplifier or Simplifier()).nnf(f)
    except (ValueError, TypeError, AttributeError):
        return f


def simplified_parts(f, simplifier: Simplifier | None = None) -> list:
    """The parts of ``f``, each simplified (``Simplifier.parts``)."""
    return (simplifier or Simplifier()).parts(f)
