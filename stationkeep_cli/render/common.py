"""What every renderer of .kyx text shares: KeYmaera X names for the model's symbols, the
Jinja templates, formula and string printing, and which obligations KeYmaera X can state."""
from __future__ import annotations

from functools import lru_cache
from typing import Mapping

import jinja2
import sympy

from ..obligation import Obligation
from ..resources import data_dir
from ..spec.formula import to_infix
from ..spec.model import HybridModel

__all__ = ["KYX_RESERVED", "template", "kyx_names", "formula_text", "conjunct_text",
           "renamings", "kyx_string", "constant_comment", "is_real_arithmetic", "mode_variable",
           "formula_names"]


KYX_RESERVED = {"true", "false", "Real", "Bool", "HP", "HG", "Axiom", "End", "Functions",
                "Definitions", "ProgramVariables", "Variables", "Problem", "Tactic", "implicit",
                "Sequent", "Formula", "Lemma", "Tool", "SharedDefinitions", "ArchiveEntry",
                "Theorem", "Exercise", "old", "abbrv", "expand", "const", "if", "else", "abs",
                "min", "max", "sqrt", "exp", "ln", "sin", "cos", "tan", "pi", "e"}

@lru_cache(maxsize=None)
def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FunctionLoader(_load_template), autoescape=False,
                              undefined=jinja2.StrictUndefined, trim_blocks=True,
                              lstrip_blocks=True, keep_trailing_newline=True)


def _load_template(name: str):
    ref = data_dir("templates").joinpath(name)
    return ref.read_text(encoding="utf-8")


def template(name: str) -> jinja2.Template:
    return _env().get_template(name)


def kyx_names(model: HybridModel) -> dict:
    """symbol -> a valid, unique KeYmaera X identifier ([a-zA-Z][a-zA-Z0-9]*, not reserved)."""
    out: dict = {}
    used: set = set()
    for sym in list(model.constants) + list(model.state) + list(model.controls):
        name = _identifier(sym.name, used)
        used.add(name)
        out[sym] = name
    return out


def _identifier(name: str, used) -> str:
    base = "".join(ch for ch in name if ch.isalnum()) or "v"
    if not base[0].isalpha():
        base = "v" + base
    out, k = base, 1
    while out in used or out in KYX_RESERVED:
        out = f"{base}v" if k == 1 else f"{base}v{k}"
        k += 1
    return out


def mode_variable(names: Mapping) -> str:
    """The KeYmaera X name of the mode variable q of a hybrid program (apart from the model's)."""
    return _identifier("q", set(names.values()))


def formula_names(f, names: Mapping) -> dict:
    """The renderer's names, plus one for each other free symbol of ``f`` (the fresh value
    ``v_any`` of a ``'*'`` reset becomes ``vany``)."""
    out = dict(names)
    used = set(out.values())
    for s in sorted(f.free_symbols - set(out), key=lambda x: x.name):
        out[s] = _identifier(s.name, used)
        used.add(out[s])
    return out


def formula_text(obj, names) -> str:
    return to_infix(obj, names=names)


def conjunct_text(f, names) -> str:
    """A formula printed as one conjunct of a conjunction (parenthesised when it must be)."""
    text = formula_text(f, names)
    return f"({text})" if isinstance(f, (sympy.Or, sympy.Implies, sympy.Equivalent)) else text


def renamings(names: Mapping) -> list[str]:
    return [f"{sym.name} is written {kname}" for sym, kname in names.items() if sym.name != kname]


def kyx_string(s: str) -> str:
    """A KeYmaera X string literal body: no double quotes, ASCII only."""
    return "".join(ch if (ch.isascii() and ch != '"') else "'" for ch in s)


def constant_comment(c) -> str:
    if c.value is None:
        return f"symbolic: assumed {to_infix(c.facts)}"
    return f"{to_infix(c.value)}: defined by {to_infix(c.facts)}"


def is_real_arithmetic(ob: Obligation) -> bool:
    """Can KeYmaera X's real arithmetic state the obligation (no pi, cos, sin, roots)?"""
    f = ob.closed_formula
    return not (f.has(sympy.pi, sympy.cos, sympy.sin) or any(
        not (p.exp.is_Integer and p.exp >= 0) for p in f.atoms(sympy.Pow)))
