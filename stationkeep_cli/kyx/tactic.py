"""Structural check of Bellerophon tactic text (the body of ``Tactic "name" ... End.``).

KeYmaera X rejects a whole archive when one of its tactics does not parse, so every archive we
emit is checked here too.  We check what does not depend on KeYmaera X's tactic registry:
balanced parentheses and strings, `;`/`|`/`*`/`+`/`?`/`using`/`partial` combinators, branching
``<(t1, t2, ...)`` with at least two branches (or labelled ``"Label": t`` branches), argument lists
of strings and positions (``1``, ``-1``, ``1.0.1``, ``'L``, ``'R``, ``'Llast``, with an optional
``=="..."``/``~="..."`` shape), and that the tactics that need a position are not used bare
(``implyR`` instead of ``implyR(1)``).  Unknown tactic names are not rejected (we do not have the
registry); neither are the contents of argument strings.
"""
from __future__ import annotations

import threading
from importlib import resources
from typing import Optional, Tuple

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

__all__ = ["check_tactic", "TacticError", "NEEDS_POSITION"]

#: Tactics of KeYmaera X 5.1.2 that take a position (so a bare name does not parse).
NEEDS_POSITION = frozenset({
    "implyR", "implyL", "andL", "andR", "orL", "orR", "notL", "notR", "equivL", "equivR",
    "allR", "allL", "existsL", "existsR", "composeb", "choiceb", "assignb", "testb", "randomb",
    "boxAnd", "composed", "choiced", "assignd", "testd", "randomd", "loop", "dC", "dI", "dW",
    "ODE", "solve", "hideL", "hideR", "cohideR", "cohideL", "dbx", "dG", "diffInvariant", "MR",
    "dIClose", "ODEinv", "iterated", "dV", "gEx", "closedRef", "kDomainDiamond", "dDR", "compatCut",
})


class TacticError(ValueError):
    """A structural error at `offset` (0-based) in the tactic text."""

    def __init__(self, message: str, offset: int):
        super().__init__(message)
        self.message = message
        self.offset = offset


_lock = threading.Lock()
_parser: Optional[Lark] = None


def _get() -> Lark:
    """The tactic parser, built once per process; its LALR tables (90 ms to build, a few ms
    to load) are kept beside this module's bytecode (``resources.lark_tables_file``)."""
    global _parser
    if _parser is None:
        from ..resources import lark_tables_file
        grammar = resources.files(__package__).joinpath("tactic.lark").read_text(encoding="utf-8")
        _parser = Lark(grammar, parser="lalr", lexer="contextual", maybe_placeholders=False,
                       propagate_positions=False,
                       cache=lark_tables_file(__file__, "tactic.lark-tables"))
    return _parser


def _names(tree: Tree):
    """(bare names with their tokens, names defined by `tactic N as ...`)."""
    bare, defined = [], set()
    stack = [tree]
    while stack:
        t = stack.pop()
        if not isinstance(t, Tree):
            continue
        if t.data == "atomic":
            bare.append(t.children[0])
        elif t.data == "define":
            defined.add(str(t.children[1]))
        stack.extend(t.children)
    return bare, defined


def check_tactic(text: str) -> None:
    """Raise :class:`TacticError` if `text` is not a structurally valid tactic."""
    parser = _get()
    try:
        with _lock:
            tree = parser.parse(text)
    except UnexpectedToken as e:
        tok = e.token
        if tok.type == "$END":
            raise TacticError("tactic ends unexpectedly (an unclosed `(` or `<(`, or a trailing "
                              "`;`?)", len(text.rstrip())) from None
        what = str(tok)
        hint = ""
        if tok.type == "RPAR" and "COMMA" in e.expected:
            hint = " (a branching `<(...)` needs at least two branches)"
        elif tok.type == "NAME" and str(tok) in NEEDS_POSITION:
            hint = f" (`{tok}` needs a position: `{tok}(1)`)"
        raise TacticError(f"tactic: unexpected `{what}`{hint}", tok.start_pos) from None
    except UnexpectedCharacters as e:
        ch = text[e.pos_in_stream] if e.pos_in_stream < len(text) else ""
        msg = "tactic: unterminated string" if ch == '"' else f"tactic: unexpected character `{ch}`"
        if text.startswith("/*", e.pos_in_stream):
            msg = "tactic: unterminated comment `/*`"
        raise TacticError(msg, e.pos_in_stream) from None
    except UnexpectedEOF:
        raise TacticError("tactic ends unexpectedly", len(text)) from None
    except UnexpectedInput as e:  # pragma: no cover - other lark errors
        raise TacticError(f"tactic: {e}", getattr(e, "pos_in_stream", 0) or 0) from None
    bare, defined = _names(tree)
    for tok in bare:
        name = str(tok)
        if name in NEEDS_POSITION and name not in defined:
            raise TacticError(f"tactic `{name}` needs a position, e.g. `{name}(1)` (KeYmaera X "
                              f"rejects the bare name)", tok.start_pos)


def offset_to_line_col(text: str, offset: int, line0: int, col0: int) -> Tuple[int, int]:
    """Line and column of `offset` in `text` that starts at (line0, col0) of its file."""
    before = text[:offset]
    nl = before.count("\n")
    if nl == 0:
        return line0, col0 + offset
    return line0 + nl, offset - before.rfind("\n")
