"""backends/wire.py: formulas cross the workers' pipe unchanged, without being evaluated."""
import pickle

import sympy

from stationkeep_cli.backends import wire

x, y, z = sympy.symbols("x y z")


def _same_tree(a, b):
    assert type(a) is type(b)
    assert a == b and hash(a) == hash(b) and sympy.srepr(a) == sympy.srepr(b)
    if isinstance(a, (sympy.And, sympy.Or)):
        assert a._argset == b._argset
    if isinstance(a, sympy.Basic):
        for p, q in zip(a.args, b.args):
            _same_tree(p, q)


def test_round_trip_is_the_same_tree():
    f = sympy.Implies(sympy.And(x > 0, sympy.Eq(x**2 + y**2, 1), y <= sympy.sqrt(2) / 2),
                      sympy.Or(sympy.Ne(x * y - z, 0), sympy.Not(sympy.Lt(z, 3, evaluate=False)),
                               x**3 - sympy.Rational(1, 3) * y >= 0))
    back = wire.loads(wire.dumps((7, "ob", f, {"k": [f]})))
    assert back[0] == 7 and back[1] == "ob"
    _same_tree(f, back[2])
    _same_tree(f, back[3]["k"][0])


def test_an_unevaluated_relation_stays_unevaluated():
    """Pickle evaluates Eq(0, 0) to True on the way (the worker then decided another formula
    than the one built, under another raw cache key); the wire keeps it."""
    f = sympy.Implies(x > 0, sympy.Eq(0, 0, evaluate=False))
    assert pickle.loads(pickle.dumps(f)) != f
    _same_tree(f, wire.loads(wire.dumps(f)))


def test_false_formulas_stay_false_and_other_objects_pickle_as_usual():
    f = sympy.And(x > 1, x < 0)
    back = wire.loads(wire.dumps([f, sympy.CRootOf(x**3 - 2, 0), sympy.sin(x) + 1, None]))
    _same_tree(f, back[0])
    assert back[1] == sympy.CRootOf(x**3 - 2, 0) and back[2] == sympy.sin(x) + 1
    assert back[3] is None
    # the rebuilt false formula is still unsatisfiable at every sampled point
    assert not any(back[0].subs(x, v) for v in (-2, -1, 0, 1, 2, sympy.Rational(1, 2)))
