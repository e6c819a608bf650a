"""Falsification by simulation (no I/O): seeded samples of initial states, simulated, checked
against the spec's claims.  A trajectory that breaks a claim is *violated-in-simulation*: floating
point evidence, never a refutation (the engine's "false" needs an exactly certified run); finding
none proves nothing.

Claims:

* ``safety/<name>``: from coherent states satisfying ``init``, the hybrid program stays in
  ``invariant`` (left only when it fails by more than the tolerance) up to
  ``simulation.falsify_until``;
* ``reachability/<lemma>`` (when the spec has a ``reachability:`` block): from coherent states
  satisfying ``from``, the lemma's mode, flowing inside its domain (the lemma's ``domain`` or the
  mode's), reaches ``to`` within the SP time bound p(x0)/epsilon.

Samples are drawn uniformly from a box over the variables without ``abstracts`` (angles: their
range; others: ``simulation.sample``, default [-10, 10]), completed through the abstraction
links, and kept when the claim's initial set and the coherence hold (rejection sampling).  The
generator of each claim is seeded by (seed, crc32(claim id)), so a claim's samples do not depend
on which other claims run.
"""
from __future__ import annotations

import math
import time
import zlib
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
import sympy

from .constants import constants_from_spec
from .numeric import (CompiledFormula, CompiledTerm, bind_constants, constant_values,
                      derive_state, state_columns, unbound_constants)
from .simspec import reachability_spec, simulation_spec
from .simulate import SimOptions, Simulator, Trajectory, WatchSet
from ..spec.formula import to_infix

__all__ = ["Claim", "Finding", "ClaimResult", "claims", "falsify", "sample_states",
           "FALSIFY_OPTIONS"]

# coarser than `simulate`'s defaults: many short runs
FALSIFY_OPTIONS = SimOptions(rtol=1e-9, atol=1e-11, dt=0.05, max_step=0.25)


@dataclass(frozen=True)
class Claim:
    id: str                  # safety/<name> or reachability/<lemma>
    kind: str                # invariant | lemma
    initial: sympy.Basic     # the claim's initial set (coherence is added)
    target: sympy.Basic      # the invariant, or the lemma's target
    line: int | None
    description: str
    mode: str | None = None
    domain: sympy.Basic | None = None
    progress: sympy.Expr | None = None
    epsilon: sympy.Expr | None = None
    per_mode: dict | None = None     # mode -> its invariant (an automaton's claim, issue 13)


@dataclass
class Finding:
    claim: str
    kind: str       # left-invariant | init-outside | missed-target | left-domain | blow-up | ...
    t: float
    message: str
    start: dict
    trajectory: Trajectory


@dataclass
class ClaimResult:
    claim: Claim
    requested: int
    samples: int
    counterexamples: int
    first: Finding | None
    seconds: float
    notes: list
    worst_fraction: float | None = None     # lemmas: max over runs of t_hit / (p(x0)/epsilon)
    ended_early: int = 0                   # runs that stopped (blow-up, blocked) before the horizon

    @property
    def status(self) -> str:
        if self.counterexamples:
            return "violated-in-simulation"
        return "not-falsified" if self.samples else "no-samples"

    def to_json(self) -> dict:
        out = {"claim": self.claim.id, "status": self.status, "requested": self.requested,
               "samples": self.samples, "counterexamples": self.counterexamples,
               "seconds": round(self.seconds, 3), "notes": list(self.notes),
               "ended_early": self.ended_early}
        if self.worst_fraction is not None:
            out["worst_fraction_of_time_bound"] = self.worst_fraction
        if self.first is not None:
            f = self.first
            out["first"] = {"kind": f.kind, "t": f.t, "message": f.message,
                            "start": {k: float(v) for k, v in f.start.items()}}
        return out


def claims(model, only: Sequence[str] = ()) -> list[Claim]:
    out = []
    for name, prop in model.safety.items():
        # no invariant given (one is to be generated): the runs must keep the postcondition
        target = prop.invariant if prop.invariant is not None else prop.post
        out.append(Claim(f"safety/{name}", "invariant", prop.init, target,
                         prop.line, f"stays in {to_infix(target)}",
                         per_mode=dict(prop.mode_invariants) if prop.mode_invariants else None))
    reach = reachability_spec(model)
    if reach is not None:
        for name, lem in reach.lemmas.items():
            out.append(Claim(f"reachability/{name}", "lemma", lem.from_, lem.to, lem.line,
                             f"mode {lem.mode} reaches {to_infix(lem.to)}",
                             mode=lem.mode, domain=lem.domain, progress=lem.progress,
                             epsilon=lem.epsilon))
    if only:
        out = [c for c in out if any(c.id.startswith(p) or p.startswith(c.id + "/") or p == c.id
                                     for p in only)]
    return out


def _box(model, sim):
    box = []
    for v in model.variables:
        if v.abstracts is not None:
            continue
        if v.name in sim.sample:
            lo, hi = sim.sample[v.name][0], sim.sample[v.name][1]
        elif v.range is not None:
            lo, hi = v.range[0], v.range[1]
        else:
            lo, hi = -10, 10
        box.append((v.name, float(sympy.sympify(lo, strict=True)),
                    float(sympy.sympify(hi, strict=True))))
    return box


def sample_states(model, initial: sympy.Basic, n: int, rng, *, max_batches: int = 60):
    """Up to n coherent states satisfying ``initial`` (name -> float dicts), and the number of
    candidates drawn."""
    sim = simulation_spec(model)
    box = _box(model, sim)
    consts = constant_values(model)
    test = CompiledFormula(sympy.And(model.coherence, initial), model.state, consts)
    found, drawn = [], 0
    batch = max(256, 8 * n)
    for _ in range(max_batches):
        if len(found) >= n:
            break
        given = {}
        for name, lo, hi in box:
            x = rng.uniform(lo, hi, size=batch)
            given[name] = np.where(x <= lo, (lo + hi) / 2, x)   # keep open ends open
        drawn += batch
        values = derive_state(model, given)
        ok = test.holds(*state_columns(model, values))
        for i in np.flatnonzero(ok):
            found.append({v.name: float(values[v.name][i]) for v in model.variables})
            if len(found) >= n:
                break
    return found, drawn


def _seeded(seed: int, claim_id: str):
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(claim_id.encode())])


def _fmt(state, names) -> str:
    return ", ".join(f"{k}={state[k]:.6g}" for k in names if k in state)


def falsify(model, n: int, seed: int = 0, only: Sequence[str] = (),
            options: SimOptions = FALSIFY_OPTIONS) -> list[ClaimResult]:
    """Falsify each claim with ``n`` seeded runs; symbolic constants without a value in
    simulation.constants are sampled too (a few values satisfying their assumptions, the runs
    split among them; see ``constant_choices``)."""
    if not unbound_constants(model):
        return _falsify_bound(model, n, seed, only, options)
    given = constants_from_spec(model)
    choices = constant_choices(model, given, min(n, 6), _seeded(seed, "constants"))
    if not choices:
        free = ", ".join(c.name for c in unbound_constants(model) if c.name not in given)
        return [ClaimResult(c, n, 0, 0, None, 0.0, [f"no values of the symbolic constants "
                                                     f"{free} satisfying their assumptions were "
                                                     f"found to simulate with"])
                for c in claims(model, only)]
    per = [n // len(choices) + (1 if i < n % len(choices) else 0) for i in range(len(choices))]
    merged: dict = {}
    for values, k in zip(choices, per):
        bound = bind_constants(model, {**given, **values})
        text = ", ".join(f"{a}={to_infix(b)}" for a, b in values.items())
        for r in _falsify_bound(bound, k, seed, only, options):
            r.notes = [f"constants {text}: " + note for note in r.notes]
            if r.first is not None:
                r.first.message = f"with {text}: {r.first.message}"
            merged[r.claim.id] = _merge(merged.get(r.claim.id), r)
    return list(merged.values())


def _merge(a, b):
    """Two results of one claim (runs with different constants) as one."""
    if a is None:
        return b
    a.requested += b.requested
    a.samples += b.samples
    a.counterexamples += b.counterexamples
    a.first = a.first or b.first
    a.seconds += b.seconds
    a.notes += b.notes
    a.ended_early += b.ended_early
    if b.worst_fraction is not None:
        a.worst_fraction = max(a.worst_fraction or 0.0, b.worst_fraction)
    return a


def constant_choices(model, given, k: int, rng, *, tries: int = 2000) -> list[dict]:
    """Up to k assignments of the symbolic constants not in ``given`` (name -> exact rational,
    hundredths in [-10, 10] or in simulation.sample's interval for that name) that satisfy
    every assumption exactly, drawn with ``rng``."""
    free = [c for c in unbound_constants(model) if c.name not in given]
    raw = (model.spec.data.get("simulation") or {}).get("sample") or {}
    box = {c.name: _sample_interval(model, raw.get(c.name)) for c in free}
    exact = dict(constant_values(model))
    exact.update({c.symbol: given[c.name] for c in unbound_constants(model) if c.name in given})
    facts = sympy.And(*[c.facts for c in unbound_constants(model)]).subs(exact)
    out = []
    for _ in range(tries):
        if len(out) >= k:
            break
        values = {c.name: sympy.Rational(int(round(rng.uniform(*box[c.name]) * 100)), 100)
                  for c in free}
        if facts.subs({c.symbol: values[c.name] for c in free}) is sympy.true:
            out.append(values)
    return out


def _sample_interval(model, text) -> tuple:
    """A constant's sampling interval: simulation.sample's, else [-10, 10]."""
    if not isinstance(text, str):
        return (-10.0, 10.0)
    from ..spec.formula import FormulaContext, parse_interval
    ctx = FormulaContext(symbols={}, file=model.source, what="simulation.sample")
    lo, hi, _, _ = parse_interval(text, ctx)
    return (float(lo), float(hi))


def _falsify_bound(model, n: int, seed: int, only: Sequence[str],
                   options: SimOptions) -> list[ClaimResult]:
    """``falsify`` on a model whose constants all have values."""
    sim_spec = simulation_spec(model)
    base = [v.name for v in model.variables if v.abstracts is None]
    tol = sim_spec.tolerance
    opts = replace(options, tol=tol)
    consts = constant_values(model)
    results = []
    for claim in claims(model, only):
        clock = time.perf_counter()
        rng = _seeded(seed, claim.id)
        starts, drawn = sample_states(model, claim.initial, n, rng)
        notes = []
        if len(starts) < n:
            notes.append(f"only {len(starts)} of {n} sample{'' if n == 1 else 's'} satisfy the "
                         f"initial set in {drawn} candidate{'' if drawn == 1 else 's'} from the box " +
                         ", ".join(f"{nm} in [{lo:g}, {hi:g}]" for nm, lo, hi in _box(model, sim_spec)))
        if claim.kind == "invariant":
            res = _falsify_invariant(model, claim, starts, opts, sim_spec, base)
        else:
            res = _falsify_lemma(model, claim, starts, opts, consts, base, notes)
        res.requested = n
        res.notes = notes + res.notes
        res.seconds = time.perf_counter() - clock
        results.append(res)
    return results


def _falsify_invariant(model, claim, starts, opts, sim_spec, base) -> ClaimResult:
    tol = opts.tol
    watch = [WatchSet("invariant", "invariant", claim.target, tol)]
    simulator = Simulator(model, watch=watch, options=opts)
    inv = CompiledFormula(claim.target, model.state, constant_values(model))
    count, first, early = 0, None, 0
    for x0 in starts:
        vals = [x0[v.name] for v in model.variables]
        if not bool(inv.holds(*vals)):
            count += 1
            if first is None:
                tr = simulator.run(x0, until=0.0)
                first = Finding(claim.id, "init-outside", 0.0,
                                f"starts outside {to_infix(claim.target)} "
                                f"({inv.failing(*vals)[0]} fails) at {_fmt(x0, base)}", x0, tr)
            continue
        tr = simulator.run(x0, until=sim_spec.falsify_until)
        if tr.status not in ("until",):
            early += 1
        visits = tr.visits["invariant"]
        left = visits[0][1] if visits else 0.0
        if left is None and claim.per_mode and tr.hybrid:
            i = _left_own_invariant(model, claim, tr, tol)
            if i is not None:
                count += 1
                left = float(tr.t[i])
                if first is None:
                    mode = tr.mode[i]
                    at = {nm: float(tr.m[i, j]) for j, nm in enumerate(tr.model_names)}
                    first = Finding(claim.id, "left-invariant", float(left),
                                    f"from {_fmt(x0, base)} the run leaves the invariant "
                                    f"{to_infix(claim.per_mode[mode])} of mode {mode} at "
                                    f"t={left:.6g} ({_fmt(at, tr.model_names)})", x0, tr)
                continue
        if left is not None:
            count += 1
            if first is None:
                cols = [tr.m[:, j] for j in range(tr.m.shape[1])]
                out = np.flatnonzero(~inv.holds(*cols, tol=tol) & (tr.t >= left))
                i = int(out[0]) if out.size else min(int(np.searchsorted(tr.t, left)),
                                                     len(tr.t) - 1)
                at = {nm: float(tr.m[i, j]) for j, nm in enumerate(tr.model_names)}
                failing = inv.failing(*tr.m[i], tol=tol)
                first = Finding(claim.id, "left-invariant", float(left),
                                f"from {_fmt(x0, base)} the trajectory leaves "
                                f"{to_infix(claim.target)} at t={left:.6g} "
                                f"({', '.join(failing) or 'the invariant'} fails at "
                                f"t={tr.t[i]:.6g}: {_fmt(at, tr.model_names)})", x0, tr)
    notes = []
    if early:
        one = early == 1
        notes.append(f"{early} run{'' if one else 's'} ended before t={sim_spec.falsify_until:g} "
                     f"(blow-up, a Zeno run or no mode can flow); "
                     f"{'it was' if one else 'they were'} checked "
                     f"up to where {'it' if one else 'they'} ended")
    return ClaimResult(claim, len(starts), len(starts), count, first, 0.0, notes, None, early)


def _left_own_invariant(model, claim, tr, tol: float):
    """An automaton's run with per-mode invariants: the first sample where the state fails
    (by more than tol) the invariant of the mode it is in (its index), or None."""
    consts = constant_values(model)
    cols = [tr.m[:, j] for j in range(tr.m.shape[1])]
    bad = np.zeros(len(tr.t), dtype=bool)
    labels = np.asarray(tr.mode, dtype=object)
    for mode, formula in claim.per_mode.items():
        here = labels == mode
        if here.any():
            f = CompiledFormula(formula, model.state, consts)
            bad |= here & ~np.asarray(f.holds(*cols, tol=tol), dtype=bool)
    hit = np.flatnonzero(bad)
    return int(hit[0]) if hit.size else None


def _falsify_lemma(model, claim, starts, opts, consts, base, notes) -> ClaimResult:
    tol = opts.tol
    watch = [WatchSet("target", "goal", claim.target, tol)]
    simulator = Simulator(model, modes=[claim.mode], domain=claim.domain, watch=watch,
                          options=opts)
    target = CompiledFormula(claim.target, model.state, consts)
    domain = CompiledFormula(claim.domain if claim.domain is not None
                             else model.modes[claim.mode].domain, model.state, consts)
    progress = eps = None
    if claim.progress is not None and claim.epsilon is not None:
        progress = CompiledTerm(claim.progress, model.state, consts)
        eps = float(sympy.sympify(claim.epsilon, strict=True).subs(consts))
    else:
        notes.append("no progress/epsilon: checked against simulation.until instead of "
                     "p(x0)/epsilon")
    horizon_default = simulation_spec(model).until
    count, first, worst, early = 0, None, 0.0, 0
    for x0 in starts:
        vals = [x0[v.name] for v in model.variables]
        if bool(target.holds(*vals, tol=tol)):
            continue
        if progress is not None:
            p0 = progress.scalar(*vals)
            if not p0 >= 0:
                count += 1
                if first is None:
                    first = Finding(claim.id, "progress-negative", 0.0,
                                    f"p(x0) = {to_infix(claim.progress)} = {p0:.6g} < 0 at "
                                    f"{_fmt(x0, base)}", x0, simulator.run(x0, until=0.0))
                continue
            bound = p0 / eps
            horizon = bound * (1 + 1e-6) + 1e-6
        else:
            bound = None
            horizon = horizon_default
        tr = simulator.run(x0, until=horizon)
        cols = [tr.m[:, j] for j in range(tr.m.shape[1])]
        strict = opts.strict_tol
        near_target = target.holds(*cols, tol=tol)
        # dL: the state that reaches the target satisfies it and the domain; strict comparisons
        # of either must hold by more than float noise (an open set is not reached on its edge)
        hits = (target.holds(*cols, tol=tol, strict_tol=strict)
                & domain.holds(*cols, tol=tol, strict_tol=strict))
        idx = np.flatnonzero(hits)
        if idx.size:
            t_hit = float(tr.t[idx[0]])
            if bound:
                worst = max(worst, t_hit / bound)
            continue
        count += 1
        if near_target.any():
            i = int(np.flatnonzero(near_target)[0])
            kind = "target-only-on-boundary"
            failing = (domain.failing(*tr.m[i], tol=tol, strict_tol=strict)
                       + target.failing(*tr.m[i], tol=tol, strict_tol=strict))
            why = (f"comes to the boundary of {to_infix(claim.target)} at t={tr.t[i]:.6g} but "
                   f"not into it within the domain ({', '.join(failing)} fails there): in dL the "
                   f"run's last state must satisfy both")
        elif tr.status == "until":
            kind = "missed-target"
            why = (f"does not reach {to_infix(claim.target)} within p(x0)/epsilon = {bound:.6g}"
                   if bound is not None else
                   f"does not reach {to_infix(claim.target)} by t={horizon:g}")
        elif tr.status == "blow-up":
            kind, why = "blow-up", f"blows up before reaching the target: {tr.message}"
        else:
            kind = "left-domain"
            why = (f"leaves the domain of {claim.mode} at t={tr.t_end:.6g} outside the target "
                   f"({tr.message})")
        if first is None:
            first = Finding(claim.id, kind, tr.t_end, f"from {_fmt(x0, base)} mode {claim.mode} "
                            f"{why}", x0, tr)
    hit_any = count < len(starts)
    return ClaimResult(claim, len(starts), len(starts), count, first, 0.0, [],
                       worst if progress is not None and hit_any else None, early)
