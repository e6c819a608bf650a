"""The discrete transitions of a spec in simulation (floats; no proof, no I/O).

A spec with ``transitions:`` is an automaton: the current mode flows until one of its
transitions' guards becomes true (the guard's relaxed margin, >= 0 where the guard holds up to
the simulation tolerance, crosses 0 upwards: an event located by root finding), and then that
transition is taken at once (the first in spec order when several are enabled): the reset is
applied to the state *before* the jump, simultaneously, and the target mode flows on.  A guard
that already holds where a mode is entered is taken at once too.  ``x: '*'`` (any value) keeps
the old value -- one of the values the program allows, chosen deterministically -- and the jump's
description says so.  A mode whose flow leaves its domain with no guard enabled is *blocked*.

Zeno runs (jumps that accumulate, e.g. a bouncing ball with c < 1, whose bounces come ever
faster and converge in finite time) are cut: ``zeno`` jumps within ``zeno_window`` time units
stop the run, with an estimate of the accumulation time from the last intervals.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .numeric import CompiledFormula, CompiledVector, constant_values
from ..spec.formula import to_infix

__all__ = ["CompiledTransition", "compile_transitions", "zeno_message", "reset_text",
           "initial_mode"]


def reset_text(transition) -> str:
    """``v := -c*v, q := ...`` as the spec wrote it (``x := *`` for any value)."""
    parts = [f"{x.name} := {'*' if e is None else to_infix(e)}"
             for x, e in transition.reset.items()]
    return ", ".join(parts) if parts else "no reset"


class CompiledTransition:
    """One transition compiled over the model's state: its guard (truth and relaxed margin)
    and its reset (the new state from the old one; ``*`` keeps the old value)."""

    def __init__(self, transition, model, index: int, consts=None):
        consts = constant_values(model) if consts is None else consts
        self.transition = transition
        self.index = index                      # its place among its source's transitions
        self.source, self.target = transition.source, transition.target
        self.names = tuple(v.name for v in model.variables)
        self.guard = CompiledFormula(transition.guard, model.state, consts)
        self.equalities = [i for i, a in enumerate(self.guard.atoms) if a.rel == "="]
        new = [x if transition.reset.get(x) is None else transition.reset[x]
               for x in model.state]
        self._reset = CompiledVector(new, model.state, consts)
        self.havocked = tuple(x.name for x in transition.havocked)
        self.changed = tuple(x.name for x in transition.reset)
        self.text = (f"{self.source} -> {self.target} when {to_infix(transition.guard)}: "
                     f"{reset_text(transition)}")

    def enabled(self, m, tol: float, strict_tol: float) -> bool:
        return bool(self.guard.holds(*m, tol=tol, strict_tol=strict_tol))

    def margin(self, m, tol: float, strict_tol: float) -> float:
        return float(self.guard.relaxed_margin(*m, tol=tol, strict_tol=strict_tol))

    def apply(self, m) -> np.ndarray:
        return np.asarray(self._reset.scalar(*m), dtype=float)

    def detail(self, before, after) -> str:
        """The jump as the report prints it: the transition, then each reset value."""
        vals = []
        for i, n in enumerate(self.names):
            if n in self.havocked:
                vals.append(f"{n} := * keeps {before[i]:.6g} (any value is allowed; the "
                            f"simulation keeps the old one)")
            elif n in self.changed:
                vals.append(f"{n} {before[i]:.6g} -> {after[i]:.6g}")
        return self.text + (f" ({'; '.join(vals)})" if vals else "")


def compile_transitions(model, modes: Sequence[str] | None = None) -> dict:
    """mode name -> its CompiledTransitions, in spec order."""
    consts = constant_values(model)
    names = list(modes) if modes is not None else list(model.modes)
    return {n: [CompiledTransition(tr, model, i, consts)
                for i, tr in enumerate(model.modes[n].transitions)] for n in names}


def initial_mode(model, inside) -> str | None:
    """The mode a run starts in: the spec's ``initial_mode``, else the first mode whose domain
    holds at the start (``inside(name)``), else None."""
    if getattr(model, "initial_mode", None) is not None:
        return model.initial_mode
    return next((n for n in model.modes if inside(n)), None)


def zeno_message(times: Sequence[float], zeno: int, window: float) -> str | None:
    """A message when the last ``zeno`` jump times lie within ``window`` (a Zeno run), with the
    accumulation time estimated from the last three (a geometric series of intervals)."""
    if zeno < 2 or len(times) < zeno:
        return None
    span = times[-1] - times[-zeno]
    if span >= window:
        return None
    t = times[-1]
    msg = (f"Zeno run: {zeno} jumps within {span:.3g} time units by t={t:.6g}; "
           f"the run is cut here")
    distinct = sorted(set(times))[-3:]
    if len(distinct) == 3:
        d1, d2 = distinct[1] - distinct[0], distinct[2] - distinct[1]
        if 0 < d2 < d1:
            r = d2 / d1
            t_inf = distinct[2] + d2 * r / (1 - r)
            msg += f" (the jump times accumulate near t={t_inf:.6g})"
    if times[-1] == times[-2]:
        msg += "; the last jumps took no time"
    return msg
