"""z3 backend: nonlinear real arithmetic (nlsat), exact rationals and algebraic numbers.

The obligation's negation is handed to z3; unsat means PROVED, sat REFUTED with the model as an
exact counterexample (rationals, or algebraic numbers as roots of their polynomial), and
unknown/timeouts UNKNOWN.  Anything the converter does not know (pi, cos, sqrt, floats,
non-integer powers) is UNKNOWN, never PROVED.

Two strategies in turn (``STRATEGIES``), in one fresh context: z3's ``qfnra-nlsat`` tactic
alone for at most ``NLSAT_FIRST_S``, then, when it answered unknown (gave up, or used its
share) and time is left, z3's own QF_NRA strategy (``SolverFor``: nlsat first too, then other
configurations) for the rest of the time limit.  Measured (bench/bench_decide.py, issue 10 §5)
against QF_NRA alone (the former single solver): the same sat/unsat/unknown answer on about 700
distinct formulas (the obligations of ``check`` on the default spec and models/, tests/cases.py,
the check-kyx premises of benchmarks-basic and benchmarks-nonlinear2 at 10 s, true and false
ball/sphere families up to 5 variables and degree 24), the decided ones 1.3x faster in all (z3's
check alone 1.6-2x: the tactic skips the QF_NRA strategy's extra preprocessing).  The fall-back
keeps the answers that QF_NRA finds after nlsat gives up or has used its share.

Before both, a short first attempt (the first strategy for at most ``QUICK_S``) in a context
reused by the thread's decisions (``shared_context``): a fresh context costs about 2.3 ms, three
times what most decisions take in a reused one (about 175 decisions in check-kyx's basic and
essential benchmarks, 0.4 s).  What it does not answer is decided from the start in a fresh
context, as before.
"""
from __future__ import annotations

import os
import threading
import time

import sympy

from ..maths.algebraic import NotAlgebraic, defining_facts
from ..errors import Unsupported
from ..obligation import Obligation
from .base import Backend, Raw

__all__ = ["Z3Backend", "to_z3", "value", "version", "decision_context", "STRATEGIES",
           "NLSAT_FIRST_S", "shared_context", "QUICK_S"]

try:  # a backend whose library is missing is simply unavailable
    import z3
except ImportError:  # pragma: no cover
    z3 = None


def to_z3(f, ctx, table: dict, facts: list | None = None):
    """sympy term/formula -> z3 expression in context ``ctx``; ``table`` maps symbols to z3
    constants (filled as it goes).  An irrational algebraic number written inline (sqrt(2)/2)
    becomes a fresh constant whose defining facts are appended to ``facts``; without a
    ``facts`` list such numbers are Unsupported."""
    return _Converter(ctx, table, facts).term(f)


_COMPARE = {"==": "Z3_mk_eq", "<": "Z3_mk_lt", "<=": "Z3_mk_le", ">": "Z3_mk_gt",
            ">=": "Z3_mk_ge"}
_REFLECTED = {"==": "==", "!=": "!=", "<": ">", "<=": ">=", ">": "<", ">=": "<="}


class _Converter:
    """One conversion: every subterm converted once (``memo``: a polynomial's powers and
    repeated atoms are shared), sums, products and comparisons built by z3's C API directly
    (every argument is a real term already: the Python API's coercions are skipped)."""

    def __init__(self, ctx, table: dict, facts):
        self.ctx, self.ref, self.table, self.facts = ctx, ctx.ref(), table, facts
        self.memo: dict = {}

    def term(self, f):
        out = self.memo.get(f)
        if out is None:
            out = self.memo[f] = self._convert(f)
        return out

    def _nary(self, fn, args, wrap):
        arr = (z3.Ast * len(args))(*[a.as_ast() for a in args])
        return wrap(fn(self.ref, len(args), arr), self.ctx)

    def _convert(self, f):
        ctx = self.ctx
        if f.is_number if isinstance(f, sympy.Expr) else False:
            if not f.is_Rational:
                return _algebraic(f, ctx, self.table, self.facts)
        if f is sympy.true:
            return z3.BoolVal(True, ctx)
        if f is sympy.false:
            return z3.BoolVal(False, ctx)
        if isinstance(f, sympy.Symbol):
            if f not in self.table:
                self.table[f] = z3.Real(f.name, ctx)
            return self.table[f]
        if isinstance(f, sympy.Integer):
            return z3.RealVal(int(f), ctx)
        if isinstance(f, sympy.Rational):
            return z3.Q(int(f.p), int(f.q), ctx)
        if isinstance(f, sympy.Add):
            return self._nary(z3.Z3_mk_add, [self.term(a) for a in f.args], z3.ArithRef)
        if isinstance(f, sympy.Mul):
            return self._nary(z3.Z3_mk_mul, [self.term(a) for a in f.args], z3.ArithRef)
        if isinstance(f, sympy.Pow):
            base, ex = f.args
            if ex.is_Integer and ex >= 0:
                if int(ex) == 0:
                    return z3.RealVal(1, ctx)
                b = out = self.term(base)
                for _ in range(int(ex) - 1):         # ((b*b)*b)..., as b*b*b in Python
                    out = self._nary(z3.Z3_mk_mul, [out, b], z3.ArithRef)
                return out
            raise Unsupported(f"power {f} (only non-negative integer exponents)")
        return self._connective(f)

    def _connective(self, f):
        if isinstance(f, sympy.And):
            return self._nary(z3.Z3_mk_and, [self.term(a) for a in f.args], z3.BoolRef)
        if isinstance(f, sympy.Or):
            return self._nary(z3.Z3_mk_or, [self.term(a) for a in f.args], z3.BoolRef)
        if isinstance(f, sympy.Not):
            return z3.Not(self.term(f.args[0]))
        if isinstance(f, sympy.Implies):
            return z3.Implies(self.term(f.args[0]), self.term(f.args[1]))
        if isinstance(f, sympy.Equivalent):
            args = [self.term(a) for a in f.args]
            return z3.And([a == args[0] for a in args[1:]])
        if isinstance(f, sympy.core.relational.Relational):
            a, b, op = self.term(f.lhs), self.term(f.rhs), f.rel_op
            if type(b) is not type(a) and issubclass(type(b), type(a)):
                a, b, op = b, a, _REFLECTED[op]     # as Python orients ``a < b`` (0 > x)
            if op == "!=":
                return self._nary(z3.Z3_mk_distinct, [a, b], z3.BoolRef)
            fn = getattr(z3, _COMPARE[op])
            return z3.BoolRef(fn(self.ref, a.as_ast(), b.as_ast()), self.ctx)
        raise Unsupported(f"{type(f).__name__} {f} is not real arithmetic (z3)")


def _algebraic(number, ctx, table, facts):
    if facts is None:
        raise Unsupported(f"the irrational number {number}")
    key = ("algebraic", number)
    if key not in table:
        try:
            definition = defining_facts(number, sympy.Dummy("alg"))
        except NotAlgebraic as exc:
            raise Unsupported(str(exc)) from None
        const = z3.Real(f"_alg{sum(1 for k in table if isinstance(k, tuple))}", ctx)
        sym = next(iter(definition.free_symbols))
        sub_table = {sym: const}
        facts.append(to_z3(definition, ctx, sub_table, None))
        table[key] = const
    return table[key]


def decision_context():
    """A fresh z3 context for one decision (or one builder's question).  Not one context
    shared by a process's decisions, although creating one costs about 2-3 ms: z3's time then
    depends on the history of the process (nlsat orders variables by the context's terms), and
    ``reachability/reach3/invariance/closed`` of a test variant took 20 s after the default
    spec's obligations had been decided in the same context, 0.2 s in a fresh one (a premise
    that times out would be unknown, or a builder's question answered otherwise)."""
    return z3.Context()


def version() -> str:
    return z3.get_version_string() if z3 is not None else "absent"


def value(v) -> sympy.Expr:
    """z3 model value -> exact sympy number (rational, or a real root of an integer
    polynomial as a ``CRootOf``)."""
    if isinstance(v, z3.RatNumRef):
        return sympy.Rational(v.numerator_as_long(), v.denominator_as_long())
    if isinstance(v, z3.IntNumRef):
        return sympy.Integer(v.as_long())
    if isinstance(v, z3.AlgebraicNumRef):
        coeffs = v.poly()           # low to high
        x = sympy.Symbol("x")
        poly = sympy.Poly(sum(sympy.Integer(int(str(c))) * x ** i for i, c in enumerate(coeffs)), x)
        # z3's index is 1-based over the real roots in increasing order, as CRootOf's
        factors = sympy.factor_list(poly)[1]
        approx = sympy.Rational(str(v.approx(40).as_fraction()))
        best = None
        for fac, _m in factors:
            for r in sympy.Poly(fac, x).real_roots():
                if best is None or abs(sympy.N(r, 50) - approx) < abs(sympy.N(best, 50) - approx):
                    best = r
        return best
    raise Unsupported(f"z3 value {v} of an unknown kind")


_value = value   # the former private name


NLSAT_FIRST_S = 1.0   # the nlsat tactic's share of a decision.  Short: the fall-back starts its
# own stages again from its first (nlsat, about 5 s, then other configurations); with a 5 s
# share, two true families of bench/bench_decide.py that QF_NRA alone proves in 7-10 s were
# unknown at a 10 s time limit.  A part that nlsat needs more than 1 s for costs 1 s more.


def nlsat_solver(ctx):
    """z3's ``qfnra-nlsat`` tactic as a solver: nlsat after its own preprocessing only."""
    return z3.Tactic("qfnra-nlsat", ctx).solver()


def qf_nra_solver(ctx):
    """z3's QF_NRA strategy (the former single solver): a portfolio of nlsat configurations
    and other engines, with more preprocessing."""
    return z3.SolverFor("QF_NRA", ctx=ctx)


# (name, solver factory, at most this many seconds -- None: the rest of the time limit)
STRATEGIES = (("nlsat", nlsat_solver, NLSAT_FIRST_S), ("QF_NRA", qf_nra_solver, None))
_LEAST_S = 0.01       # a strategy is not started with less time than this


class Z3Backend(Backend):
    """``stages``: ``all`` (the short first attempt, then the strategies), ``quick`` (the
    first attempt alone: unknown when it does not answer) or ``full`` (the strategies alone),
    for a caller that tries something else between the two (kyximport/tasks.py)."""

    name = "z3"

    def __init__(self, stages: str = "all"):
        if stages not in ("all", "quick", "full"):
            raise ValueError(f"z3 stages: {stages!r}")
        self.stages = stages

    def available(self) -> bool:
        return z3 is not None

    def version(self) -> str:
        return version()

    def decide(self, ob: Obligation, timeout_s: float = 30.0) -> Raw:
        deadline = time.monotonic() + timeout_s
        if self.stages != "full":
            quick = _quick_attempt(ob, min(timeout_s, QUICK_S))
            if quick is not None:
                return quick
            if self.stages == "quick":
                return Raw("unknown", f"z3: no answer in the first {QUICK_S:g} s")
        ctx = decision_context()
        table: dict = {}
        negation = _negated_goal(ob, ctx, table)
        gave_up: list = []          # "strategy: z3's reason" of each unknown answer
        for name, make, most_s in STRATEGIES:
            left = deadline - time.monotonic()
            if gave_up and left < _LEAST_S:
                break
            budget = left if most_s is None else min(left, most_s)
            solver = make(ctx)
            solver.set("timeout", max(1, int(budget * 1000)))
            solver.add(negation)
            answer = solver.check()
            after = f", after {'; '.join(gave_up)}" if gave_up else ""
            if answer == z3.unsat:
                return Raw("proved", f"negation unsatisfiable ({name}{after})")
            if answer == z3.sat:
                return Raw("counterexample", f"counterexample (z3 model, {name}{after})",
                           _counterexample(solver.model(), table))
            gave_up.append(f"{name}: {solver.reason_unknown()}")
        return Raw("unknown", f"z3: {'; '.join(gave_up)}")


QUICK_S = 0.05        # the first attempt's share, in the thread's shared context
SHARED_USES = 500     # decisions in one shared context before it is replaced


def _negated_goal(ob: Obligation, ctx, table: dict):
    """The negation of the obligation's closed formula in ``ctx`` (algebraic constants'
    defining facts assumed); Unsupported when z3 has no term for a part of it."""
    facts: list = []
    goal = to_z3(ob.closed_formula, ctx, table, facts)
    if facts:
        goal = z3.Implies(z3.And(facts), goal)
    return z3.Not(goal)


_SHARED = threading.local()     # [process id, context, decisions made in it, its solvers]
_INHERITED: list = []           # contexts of a parent process (fork), never freed here


def shared_context():
    """This thread's reused z3 context (a new one in a forked child, and after
    ``SHARED_USES`` decisions).  Creating a context costs about 2.3 ms, more than most
    decisions (0.5-1 ms in a reused one): the first, short attempt of every decision runs
    here.  A parent's context is kept, never freed, in a child (its memory may be in use by
    another thread of the parent at the fork)."""
    pid = os.getpid()
    held = getattr(_SHARED, "held", None)
    if held is not None and held[0] != pid:
        _INHERITED.append(held)
        held = None
    if held is None or held[2] >= SHARED_USES:
        held = _SHARED.held = [pid, z3.Context(), 0, {}]
    held[2] += 1
    return held[1]


def _shared_solver(make, ctx):
    """The solver ``make`` gives in the shared context ``ctx``, made once and emptied for
    each decision (z3's tactic, 0.26 ms, not built again)."""
    solvers = _SHARED.held[3]
    solver = solvers.get(make)
    if solver is None:
        solver = solvers[make] = make(ctx)
    else:
        solver.reset()
    return solver


def _quick_attempt(ob: Obligation, budget: float) -> Raw | None:
    """The first strategy for at most ``budget`` seconds in the shared context: its answer
    when it is sat or unsat, else None (the decision then starts again in a fresh context,
    ``decision_context``: a reused context's history can make nlsat slow where a fresh one
    is fast, so no answer is left unknown because of it, only ``budget`` seconds spent).
    Sound either way: unsat is unsat in any context, and a model is re-checked exactly by
    ``Backend.check``."""
    if budget < _LEAST_S:
        return None
    ctx = shared_context()
    table: dict = {}
    negation = _negated_goal(ob, ctx, table)
    name, make, _ = STRATEGIES[0]
    solver = _shared_solver(make, ctx)
    solver.set("timeout", max(1, int(budget * 1000)))
    solver.add(negation)
    answer = solver.check()
    if answer == z3.unsat:
        return Raw("proved", f"negation unsatisfiable ({name})")
    if answer == z3.sat:
        return Raw("counterexample", f"counterexample (z3 model, {name})",
                   _counterexample(solver.model(), table))
    return None


def _counterexample(model, table: dict) -> dict:
    """The model's exact value of each of the formula's symbols (by name)."""
    symbols = [(k, c) for k, c in table.items() if isinstance(k, sympy.Symbol)]
    return {sym.name: value(model.eval(const, model_completion=True))
            for sym, const in sorted(symbols, key=lambda kv: kv[0].name)}
