"""Independent parts of a generation problem (invgen.py): a system made of subsystems that do not
affect each other, each with its own part of init, domain and postcondition.

The state variables are split into the connected components of a graph: ``x`` and ``y`` are
joined when ``y`` occurs in the right-hand side of ``x'`` (in some mode), and the variables of
one conjunct of a domain, of init, or of one part of the postcondition (a conjunct of a
conjunction, a disjunct of a disjunction) are joined.  Constants (parameters) join nothing.
With two components or more, each component c gives a sub-problem: the fields of c's variables,
the conjuncts of each domain and of init over c (and those over no state variable: constant
facts), the parts of post over c; for a conjunctive post every component with a part of post
must close, for a disjunctive one a single component suffices.

Why an invariant of a part is one of the whole (the decomposition only proposes; check.py proves
the combined candidate again on the whole system like any other): the right-hand sides of c's
variables mention only c's variables and constants, so the projection onto c of a solution of
the product within its domain ``Q = Q_c & Q_rest`` is a solution of c's own flow within ``Q_c``
-- the product flow restricted to a component is that component's flow.  A set over c's
variables that is invariant for c's flow under ``Q_c`` is therefore invariant for the product
under ``Q``, and a conjunction of such sets, one per component, is invariant too (each conjunct
on its own; Platzer & Tan, "Differential equation invariance axiomatization", JACM 2020: a
conjunction of invariants is invariant, and dC adds the proved ones to the domain).  Init
implies each component's part of init, and post follows from the components' parts of post
(decided again on the whole problem by invgen.py).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import sympy

from .invariant_candidates import Problem, normal_form

__all__ = ["Part", "independent_parts"]


@dataclass(frozen=True)
class Part:
    """One component: its variables and its sub-problem (post ``true`` when post has no part
    over it)."""

    variables: tuple
    problem: Problem
    has_post: bool


def _join(parent: dict, names) -> None:
    names = list(names)
    for a, b in zip(names, names[1:]):
        ra, rb = _root(parent, a), _root(parent, b)
        if ra != rb:
            parent[rb] = ra


def _root(parent: dict, x):
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


def _post_parts(post) -> tuple[str, list]:
    """('and' | 'or', the parts) of the postcondition (as written when it is a conjunction or a
    disjunction, else of its negation normal form)."""
    f = post if isinstance(post, (sympy.And, sympy.Or)) else normal_form(post)
    if isinstance(f, sympy.Or):
        return "or", list(f.args)
    return "and", list(sympy.And.make_args(f))


def _over(f, variables: set, state: set) -> bool:
    return (f.free_symbols & state) <= variables


def independent_parts(problem: Problem) -> tuple[str, list] | None:
    """('and' | 'or', [Part]) when the problem splits into two or more independent components
    (see the module docstring), else None.  'and': every part with a post part must close;
    'or': one such part suffices."""
    state = set(problem.state)
    if len(state) < 2 or any(o.ideal for o in problem.odes):
        return None
    parent = {x: x for x in problem.state}
    for o in problem.odes:
        for x, rhs in o.field.items():
            if x in state:
                terms = sympy.sympify(rhs, strict=True).free_symbols
                _join(parent, [x] + sorted(terms & state, key=str))
        for d in sympy.And.make_args(o.domain):
            _join(parent, sorted(d.free_symbols & state, key=str))
    for a in sympy.And.make_args(problem.init):
        _join(parent, sorted(a.free_symbols & state, key=str))
    how, posts = _post_parts(problem.post)
    for p in posts:
        if not p.free_symbols & state:
            return None                   # a part of post about no state: not split
        _join(parent, sorted(p.free_symbols & state, key=str))
    groups: dict = {}
    for x in problem.state:
        groups.setdefault(_root(parent, x), []).append(x)
    if len(groups) < 2:
        return None
    parts = [_part(problem, tuple(vs), posts, how) for vs in groups.values()]
    return how, parts


def _part(problem: Problem, variables: tuple, posts: list, how: str) -> Part:
    state, mine = set(problem.state), set(variables)
    others = state - mine

    def restricted(f):
        return sympy.And(*[a for a in sympy.And.make_args(f) if _over(a, mine, state)])

    odes = tuple(replace(o, field={x: e for x, e in o.field.items() if x not in others},
                         domain=restricted(o.domain),
                         gens=tuple(g for g in o.gens if g not in others))
                 for o in problem.odes)
    own = [p for p in posts if _over(p, mine, state)]
    post = (sympy.Or if how == "or" else sympy.And)(*own) if own else sympy.true
    used = set().union(*[sympy.sympify(e, strict=True).free_symbols
                         for o in odes for e in o.field.values()],
                       restricted(problem.init).free_symbols, post.free_symbols)
    sub = replace(problem, odes=odes, init=restricted(problem.init), post=post,
                  post_domain=restricted(problem.post_domain), state=variables,
                  parameters=tuple(p for p in problem.parameters if p in used))
    return Part(variables, sub, bool(own))
