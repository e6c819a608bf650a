"""Verdicts of archive entries kept for a rerun (``check-kyx``, bench/bench_corpus.py).

An entry's verdict is a function of what it says, of skverify's code and of the options
(backend, time limit, hints, generation): the same three give the same verdict, so a rerun need
not parse, convert or decide anything.  Two keys per entry, both salted by the caller with the
code and the options (``commands.memo.report_key`` hashes every source file of the package and
the deciders' versions, so any change to skverify is a new key):

* the **text key**: the whole archive's text and the entry's place in it.  A rerun of an
  unchanged archive finds every entry by this key alone, from ``legacy.split_entries`` -- no
  parse.  The key covers the whole text, not the entry's chunk: the chunks come from a
  splitter, not the parser (a ``"`` in a tactic's ``//`` comment made one entry's chunk miss
  another entry's Problem, and an edit of that Problem kept its old key and verdict); any
  edit anywhere is a new text key for every entry, which the problem key then finds.
* the **problem key**: the converted problem (``Imported`` / ``BoxProblem``: precondition,
  modes, postcondition, candidates, names; every sympy object as ``srepr`` determines it) without the entry's
  name and position.  The same problem written twice (as in ``benchmarks-basic.kyx`` and
  ``benchmarks-essential.kyx``, whose tactics differ) is decided once.

Kept: every verdict except ``unknown`` (a time limit a quieter machine may not hit) and a
planned entry's ``error`` (an internal failure, a worker that died).  A record carries its key;
a damaged or foreign file is a miss.  Nothing here imports sympy's heavy parts or a solver: a
hit costs a hash and a file read.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
from pathlib import Path

__all__ = ["EntryCache", "text_keys", "problem_key", "KEPT"]

FORMAT = 1
KEPT = ("proved", "false", "not_proved", "unsupported")
_NOT_PROBLEM = {"entry", "index", "file", "spec_name", "kind"}


def _digest(*parts: str) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode("utf-8", "surrogatepass"))
        h.update(b"\0")
    return h.hexdigest()


def text_keys(text: str, salt: str) -> list[str]:
    """The text key of every entry chunk of an archive, in file order (empty without entries)."""
    from ..kyx.legacy import split_entries
    from ..kyx.lexical import strip_bom
    text = strip_bom(text)
    chunks = split_entries(text)
    if not chunks:
        return []
    whole = _digest("archive", text)
    return [_digest("text", salt, whole, str(i), ch.name or "") for i, ch in enumerate(chunks)]


@functools.lru_cache(maxsize=1)
def _rebuilt_classes() -> frozenset:
    """The classes whose objects their class and arguments determine: arithmetic, relations,
    connectives (a ``Poly`` keeps its domain apart from its arguments: printed by srepr)."""
    import sympy
    from sympy.core import relational as R
    return frozenset({sympy.Add, sympy.Mul, sympy.Pow, R.Equality, R.Unequality,
                      R.StrictLessThan, R.LessThan, R.StrictGreaterThan, R.GreaterThan,
                      sympy.And, sympy.Or, sympy.Not, sympy.Implies, sympy.Equivalent,
                      sympy.Xor})


def _sympy_text(e, memo: dict) -> str:
    """A text that determines the sympy object ``e``, as ``srepr`` does: arithmetic, relations
    and connectives by their class and arguments, a symbol by its name and assumptions, an
    integer or rational by its digits, anything else by ``srepr``.  A fifth of srepr's time
    (its printer dispatch), shared subterms printed once."""
    t = type(e)
    out = memo.get((t, e))
    if out is not None:
        return out
    import sympy
    if t is sympy.Symbol:
        out = f"Symbol({e.name!r},{sorted(e.assumptions0.items())!r})"
    elif t is sympy.Integer or isinstance(e, sympy.Integer):
        out = f"Integer({e.p})"
    elif isinstance(e, sympy.Rational):
        out = f"Rational({e.p},{e.q})"
    elif t in _rebuilt_classes():
        out = f"{t.__name__}({','.join(_sympy_text(a, memo) for a in e.args)})"
    else:
        out = sympy.srepr(e)
    memo[(t, e)] = out
    return out


def _canonical(x, memo: dict | None = None) -> str:
    """A text that determines ``x``: sympy objects by ``_sympy_text``, dataclasses by their
    fields."""
    import sympy
    if memo is None:
        memo = {}
    if isinstance(x, sympy.Basic):
        return _sympy_text(x, memo)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        inner = ",".join(f"{f.name}={_canonical(getattr(x, f.name), memo)}"
                         for f in dataclasses.fields(x))
        return f"{type(x).__name__}({inner})"
    if isinstance(x, dict):
        return "{" + ",".join(f"{_canonical(k, memo)}:{_canonical(v, memo)}"
                              for k, v in x.items()) + "}"
    if isinstance(x, (list, tuple)):
        return "[" + ",".join(_canonical(v, memo) for v in x) + "]"
    if isinstance(x, (set, frozenset)):
        return "{" + ",".join(sorted(_canonical(v, memo) for v in x)) + "}"
    return f"{type(x).__name__}:{x!r}"


def problem_key(item, salt: str) -> str:
    """The key of an ``Imported``/``BoxProblem`` by its content, not its name or position."""
    memo: dict = {}
    fields = [f"{f.name}={_canonical(getattr(item, f.name), memo)}"
              for f in dataclasses.fields(item) if f.name not in _NOT_PROBLEM]
    return _digest("problem", salt, type(item).__name__, *fields)


class EntryCache:
    """Kept outcomes (``check.Outcome`` as a dict of its fields) under ``directory``."""

    def __init__(self, directory: Path, salt: str):
        self.directory = Path(directory)
        self.salt = salt
        self.hits = 0

    def _path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str | None) -> dict | None:
        """The outcome's fields kept under ``key``, or None (a miss: absent, damaged, foreign)."""
        if key is None:
            return None
        try:
            data = json.loads(self._path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(data, dict) or data.get("format") != FORMAT or \
                data.get("key") != key or not isinstance(data.get("outcome"), dict) or \
                data["outcome"].get("verdict") not in KEPT + ("error",):
            return None
        return data["outcome"]

    def put(self, keys, fields: dict) -> None:
        """Keep an outcome under each key (never fails the run: an unwritable cache is
        skipped)."""
        for key in keys:
            if key is None:
                continue
            path = self._path(key)
            try:
                blob = json.dumps({"format": FORMAT, "key": key, "outcome": fields})
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(f".{os.getpid()}.tmp")
                tmp.write_text(blob, encoding="utf-8")
                os.replace(tmp, path)
            except (OSError, TypeError, ValueError):
                return
