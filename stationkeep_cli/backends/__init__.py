"""Decision procedures behind one interface (see base.Backend).  Register new ones in REGISTRY.

The front door is ``Decider`` (decide.py): simplification, splitting, a sampling falsifier, a
persistent cache and a race of the installed backends in worker processes with hard deadlines.
``queries`` answers the obligation builders' auxiliary questions (no module outside backends/
talks to a solver)."""
from __future__ import annotations

__all__ = ["Backend", "Raw", "Result", "Verdict", "REGISTRY", "get_backends", "available_backends",
           "Decider", "missing_backends"]

# name -> the module that defines it, imported when the name is first asked for (PEP 562): a
# process that needs only ``procs`` or ``wire`` (``check`` forks its reachability build before
# anything decides) does not import the solvers' bindings (cvc5 alone takes ~70 ms) first
_EXPORTS = {"Backend": "base", "Raw": "base", "Result": "base", "Verdict": "base",
            "Decider": "decide", "REGISTRY": "registry", "available_backends": "registry",
            "get_backends": "registry", "missing_backends": "registry"}


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
