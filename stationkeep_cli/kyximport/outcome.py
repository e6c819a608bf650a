"""What check-kyx reports (one :class:`Outcome` per entry, the :class:`ArchiveReport`) and the
reading of an archive file -- without sympy or a solver, so that a rerun whose every verdict is
kept (entry_cache.py) imports nothing heavy.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SkverifyError

__all__ = ["Outcome", "ArchiveReport", "VERDICTS", "OUTCOME_FIELDS", "ArchiveError",
           "read_archive", "kept_outcomes"]

VERDICTS = ("proved", "false", "not_proved", "unknown", "unsupported", "error")


@dataclass
class Outcome:
    entry: str | None
    index: int
    verdict: str                        # one of VERDICTS
    reason: str = ""
    seconds: float = 0.0
    backend: str = ""
    spec_name: str | None = None
    invariant: str | None = None        # the invariant that proved it (or failed)
    invariant_source: str | None = None
    premise: str | None = None          # the failing premise
    counterexample: dict | None = None  # dL name -> exact value text
    methods: dict = field(default_factory=dict)   # mode -> dW / dI / LZZ
    kind: str = "ArchiveEntry"
    candidate: int | None = None        # index into Imported.candidates of `invariant`
    cpu_seconds: float = 0.0            # CPU time of its tasks in the workers
    time: str | None = None             # false by a certified run: its duration (exact)
    trajectory: list | None = None      # violated in simulation: [(t, {name: float})]
    unknown_cpu_seconds: float = 0.0    # CPU of its tasks that ended unknown (time limits)
    cached: bool = False                # kept from an earlier run (entry_cache.py)

    def as_json(self) -> dict:
        return {"entry": self.entry, "index": self.index, "verdict": self.verdict,
                "seconds": round(self.seconds, 3), "cpu_seconds": round(self.cpu_seconds, 3),
                "backend": self.backend,
                "reason": self.reason, "spec": self.spec_name, "invariant": self.invariant,
                "invariant_source": self.invariant_source, "premise": self.premise,
                "counterexample": self.counterexample, "time": self.time,
                "methods": self.methods, "unknown_cpu_seconds": round(self.unknown_cpu_seconds, 3),
                "trajectory": self.trajectory, "cached": self.cached}


OUTCOME_FIELDS = {f.name for f in dataclasses.fields(Outcome)}


@dataclass
class ArchiveReport:
    file: str
    outcomes: list
    wall_seconds: float
    interrupted: bool = False
    cpu_seconds: float = 0.0        # this process and the workers' tasks

    def counts(self) -> dict:
        c = {v: 0 for v in VERDICTS}
        for o in self.outcomes:
            c[o.verdict] += 1
        return c


def kept_outcomes(text: str, cache) -> tuple[list | None, list]:
    """(every entry's kept outcome when all of them are kept, else None; the text keys) -- a
    rerun of an unchanged archive without parsing it."""
    from .entry_cache import text_keys
    keys = text_keys(text, cache.salt)
    out = []
    for i, key in enumerate(keys):
        fields = cache.get(key)
        if fields is None:
            return None, keys
        o = Outcome(**{k: v for k, v in fields.items() if k in OUTCOME_FIELDS})
        o.index, o.cached = i, True
        out.append(o)
    cache.hits += len(out)
    return (out or None), keys


class ArchiveError(SkverifyError):
    """An archive file that cannot be read."""


def read_archive(path) -> str:
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ArchiveError(f"{p}: error: no such file") from None
    except IsADirectoryError:
        raise ArchiveError(f"{p}: error: is a directory, expected a .kyx archive") from None
    except OSError as exc:
        raise ArchiveError(f"{p}: error: cannot read: {exc.strerror}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ArchiveError(f"{p}:{line}: error: not UTF-8 text") from None
