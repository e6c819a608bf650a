"""Formulas across a pipe without sympy's evaluation: ``dumps(obj) -> bytes``, ``loads``.

Pickle rebuilds a sympy expression by calling its class on its arguments, which evaluates it
again: a relation asks the assumptions system about its sides (``x - y >= 0``: is ``x - y``
nonnegative?), ``And`` simplifies its arguments against each other and sorts them.  On the
obligations a check sends to its workers that cost more than deciding many of them.  The
objects sent were built (and evaluated) once already, so their arguments are canonical: here
the connectives, relations, sums, products and powers are rebuilt from their arguments as they
are, the way the constructors build the evaluated object at their end (``_from_args``,
``Basic.__new__``, ``evaluate=False``) -- the same tree, equal (``==``, same ``srepr``) to the
one sent.  Any other object (symbols, numbers, functions, ``CRootOf``, the rest of a message)
is pickled as usual.
"""
from __future__ import annotations

import io
import pickle

from sympy import Add, And, Basic, Implies, Mul, Not, Or, Pow
from sympy.core.relational import (Equality, GreaterThan, LessThan, StrictGreaterThan,
                                   StrictLessThan, Unequality)

from ..maths.lie import unevaluated_lattice

__all__ = ["dumps", "loads"]


def _assoc(cls, args):
    """A sum or product as AssocOp.__new__ makes it from its flattened arguments."""
    return cls._from_args(args)


def _plain(cls, args):
    """A relation, ``Not`` or ``Implies``: Basic.__new__ on its arguments (what the
    constructors return unevaluated)."""
    return Basic.__new__(cls, *args)


def _power(base, exp):
    return Pow(base, exp, evaluate=False)


_ASSOC = (Add, Mul)
_LATTICE = (And, Or)
_PLAIN = (Equality, Unequality, StrictLessThan, LessThan, StrictGreaterThan, GreaterThan,
          Not, Implies)


class _Pickler(pickle.Pickler):
    def reducer_override(self, obj):
        t = type(obj)
        if t in _ASSOC:
            return _assoc, (t, obj.args)
        if t in _PLAIN:
            return _plain, (t, obj.args)
        if t in _LATTICE:
            return unevaluated_lattice, (t, obj.args)   # as LatticeOp.__new__ makes it
        if t is Pow:
            return _power, obj.args
        return NotImplemented


def dumps(obj) -> bytes:
    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


def loads(data: bytes):
    return pickle.loads(data)
