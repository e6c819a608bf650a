"""The truth value of a quantifier-free formula, given the truth of its comparisons: two-valued
(``truth``) or three-valued, with None for undecided (``truth3``, Kleene's strong logic)."""
from __future__ import annotations

import sympy
from sympy.logic.boolalg import BooleanFalse, BooleanTrue

__all__ = ["truth", "truth3"]


def truth(f, atom_value) -> bool:
    """Truth of a formula given ``atom_value(relational) -> bool`` (ValueError on a connective
    it does not know)."""
    if f is sympy.true or isinstance(f, BooleanTrue):
        return True
    if f is sympy.false or isinstance(f, BooleanFalse):
        return False
    if isinstance(f, sympy.core.relational.Relational):
        return atom_value(f)
    if isinstance(f, sympy.And):
        return all(truth(a, atom_value) for a in f.args)
    if isinstance(f, sympy.Or):
        return any(truth(a, atom_value) for a in f.args)
    if isinstance(f, sympy.Not):
        return not truth(f.args[0], atom_value)
    if isinstance(f, sympy.Implies):
        return (not truth(f.args[0], atom_value)) or truth(f.args[1], atom_value)
    if isinstance(f, sympy.Equivalent):
        vals = {truth(a, atom_value) for a in f.args}
        return len(vals) == 1
    if isinstance(f, sympy.Xor):
        return sum(truth(a, atom_value) for a in f.args) % 2 == 1
    raise ValueError(f"unsupported connective {type(f).__name__}")


def truth3(f, atom_value):
    """Three-valued (True / False / None = undecided) truth, given ``atom_value(relational)
    -> bool | None``; None also for a connective it does not know."""
    if f is sympy.true or isinstance(f, BooleanTrue):
        return True
    if f is sympy.false or isinstance(f, BooleanFalse):
        return False
    if isinstance(f, sympy.core.relational.Relational):
        return atom_value(f)
    if isinstance(f, sympy.Not):
        v = truth3(f.args[0], atom_value)
        return None if v is None else not v
    if isinstance(f, sympy.Implies):     # not rebuilt as Or(Not(a), b): Not(x = y) is a new atom
        a, b = (truth3(g, atom_value) for g in f.args)
        if a is False or b is True:
            return True
        return False if (a is True and b is False) else None
    if isinstance(f, (sympy.And, sympy.Or)):
        vals = [truth3(a, atom_value) for a in f.args]
        stop = isinstance(f, sympy.Or)     # True decides an Or, False an And
        if stop in vals:
            return stop
        return None if None in vals else (not stop)
    return None
