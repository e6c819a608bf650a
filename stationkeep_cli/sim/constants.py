"""Values for the symbolic constants of a spec, for simulation only (``c: {assume: ...}``).

A proof treats ``c`` as any real satisfying its assumption; a simulation needs one number.  The
values come from ``simulation.constants`` in the spec (``{g: 981/100, c: 4/5}``), overridden by
``--constants "c=1/2"`` on the command line; each is an exact term of the spec grammar and must
satisfy the constant's assumption (checked exactly).  A symbolic constant left without a value is
an error naming both places.
"""
from __future__ import annotations

from typing import Mapping

import sympy

from ..errors import SpecError
from ..spec.formula import FormulaContext, parse_term, to_infix
from .numeric import bind_constants, constant_values
from .simspec import parse_assignments

__all__ = ["simulation_model", "constants_from_spec"]


def _symbolic(model) -> list:
    return [c for c in model.constants.values() if c.value is None]


def constants_from_spec(model) -> dict[str, sympy.Expr]:
    """``simulation.constants``: name -> exact value (names checked, values numbers)."""
    spec = model.spec
    raw = (spec.data.get("simulation") or {}).get("constants")
    if raw is None:
        return {}
    path = ("simulation", "constants")
    if not isinstance(raw, dict):
        raise spec.error("simulation.constants must be a mapping from symbolic constants to "
                         "numbers, e.g. {c: 4/5}", *path)
    names = {c.name for c in _symbolic(model)}
    exact = constant_values(model)
    out = {}
    for name, text in raw.items():
        if name not in names:
            raise spec.error(f"simulation.constants: '{name}' is not a symbolic constant "
                             f"(symbolic constants: {', '.join(sorted(names)) or 'none'})",
                             *path, name)
        ctx = FormulaContext(symbols={c.name: c for c in exact}, file=spec.file,
                             line=spec.line(*path, name), column=spec.column(*path, name),
                             what=f"value of {name} in simulation.constants")
        value = parse_term(text, ctx).subs(exact)
        if value.free_symbols or not value.is_real:
            raise spec.error(f"simulation.constants: the value of '{name}' is not a real "
                             f"number: {text}", *path, name)
        out[name] = value
    return out


def simulation_model(model, text: str | None = None, *, flag: str = "--constants"):
    """The model with every symbolic constant given a value (the spec's simulation.constants,
    then ``text``: "c=1/2, g=10"); the model itself when it has none."""
    symbolic = _symbolic(model)
    if not symbolic:
        if text is not None:
            raise SpecError(f"{flag}: the spec has no symbolic constants", file=flag)
        return model
    values: dict = constants_from_spec(model)
    if text is not None:
        values.update(parse_assignments(text, model, file=flag, what=flag,
                                        names=[c.name for c in symbolic], kind="constant"))
    missing = [c for c in symbolic if c.name not in values]
    if missing:
        c = missing[0]
        raise SpecError(f"constant '{c.name}' is symbolic ({to_infix(c.facts)}): a simulation "
                        f"needs a value: give it under simulation.constants (e.g. "
                        f"{{{c.name}: 1}}) or with {flag} \"{c.name}=...\"",
                        file=model.source, line=c.line)
    _check_assumptions(model, values, symbolic, flag)
    return bind_constants(model, values)


def _check_assumptions(model, values: Mapping, symbolic, flag: str) -> None:
    """Each value must satisfy its constant's assumption (exact arithmetic on numbers)."""
    subs = dict(constant_values(model))
    subs.update({c.symbol: values[c.name] for c in symbolic})
    for c in symbolic:
        holds = c.facts.subs(subs)
        if holds is not sympy.true:
            raise SpecError(f"{c.name}={to_infix(values[c.name])} does not satisfy the "
                            f"assumption {to_infix(c.facts)} of constant '{c.name}'",
                            file=model.source, line=c.line)
