"""A token scanner for whole archive files: finds entry boundaries (for entry-by-entry parsing)
and constructs of the old KeYmaera X 4 dialect (for error messages that name them).

It only skips strings and ``/* */`` comments and splits words/numbers/punctuation; it never
decides whether a file is valid -- the lark parser does.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Iterator, List, NamedTuple, Optional

KINDS = ("ArchiveEntry", "Lemma", "Theorem", "Exercise")

_TOKEN_RE = re.compile(r'''
    (?P<ws>[ \t\r\n]+)
  | (?P<comment>/\*[\s\S]*?\*/)
  | (?P<str>"(?:[^"\\]|\\"|\\(?!"))*")
  | (?P<word>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<num>[0-9]+(?:\.[0-9]+)?)
  | (?P<punct>.)
''', re.X | re.S)


class Tok(NamedTuple):
    kind: str
    value: str
    start: int
    end: int


def scan(text: str, end: Optional[int] = None) -> Iterator[Tok]:
    """Tokens of text[:end], skipping blanks and comments; stops at an unterminated
    comment or string."""
    for m in _TOKEN_RE.finditer(text, 0, len(text) if end is None else end):
        kind = m.lastgroup
        if kind == "ws" or kind == "comment":
            continue
        value = m.group(0)
        if kind == "punct" and (value == '"' or (value == "/" and text.startswith("/*", m.start()))):
            return
        yield Tok(kind, value, m.start(), m.end())


@dataclass
class Chunk:
    start: int
    end: int
    kind: str
    name: Optional[str]


_SPLIT_RE = re.compile(r'''
    "(?:[^"\\]|\\"|\\(?!"))*"
  | /\*(?:[^*]|\*+[^*/])*\*+/
  | //(?!\*)[^\n]*                       # a tactic's line comment (a quote in it is no string)
  | (?<![A-Za-z0-9_])(?P<kind>ArchiveEntry|Lemma|Theorem|Exercise)(?=[ \t\r\n])
''', re.X)
_NAME_RE = re.compile(r'''(?:[ \t\r\n]|/\*(?:[^*]|\*+[^*/])*\*+/)*
    (?:[A-Za-z][A-Za-z0-9_]*(?:[ \t\r\n]|/\*(?:[^*]|\*+[^*/])*\*+/)*:(?:[ \t\r\n]|/\*(?:[^*]|\*+[^*/])*\*+/)*)?
    "((?:[^"\\]|\\"|\\(?!"))*)"''', re.X)


_ANY_HEADER_RE = re.compile(r"(?<![A-Za-z0-9_])(ArchiveEntry|Lemma|Theorem|Exercise)(?![A-Za-z0-9_])")


def split_entries(text: str) -> List[Chunk]:
    """Entry chunks: from each entry keyword (followed by a blank) to the next one."""
    starts = []
    for m in _SPLIT_RE.finditer(text):
        if m.group("kind") is None:
            continue
        nm = _NAME_RE.match(text, m.end())
        name = nm.group(1).replace('\\"', '"') if nm else None
        starts.append((m.start(), m.group("kind"), name))
    chunks = []
    for k, (start, kind, name) in enumerate(starts):
        end = starts[k + 1][0] if k + 1 < len(starts) else len(text)
        chunks.append(Chunk(start, end, kind, name))
    return chunks


@dataclass
class Finding:
    kind: str
    pos: int
    line: int
    column: int
    message: str
    short: str


def _lc(text: str, pos: int):
    line = text.count("\n", 0, pos) + 1
    return line, pos - (text.rfind("\n", 0, pos) + 1) + 1


def find_legacy(text: str, end: Optional[int] = None, *, has_header: Optional[bool] = None) -> List[Finding]:
    """Old-dialect constructs in text[:end], in file order (a headerless file first)."""
    toks = list(scan(text, end))
    out: List[Finding] = []

    def add(kind, tok, message, short):
        line, col = _lc(text, tok.start)
        out.append(Finding(kind, tok.start, line, col, message, short))

    if has_header is None:
        has_header = _ANY_HEADER_RE.search(text) is not None
    if toks and not has_header and any(t.kind == "word" and t.value in
                                       ("Problem", "ProgramVariables", "Functions", "Definitions",
                                        "SharedDefinitions") for t in toks):
        add("headerless", toks[0],
            "headerless file: no `ArchiveEntry` (a KeYmaera X 4 problem file); wrap the blocks in "
            "`ArchiveEntry \"name\" ... End.`", "headerless file (no `ArchiveEntry`)")

    def nxt(i, k=1):
        return toks[i + k] if i + k < len(toks) else None

    for i, t in enumerate(toks):
        if t.value == "{" and i + 1 < len(toks) and toks[i + 1].value == "`":
            add("backtick", t, "tactic argument written {`...`} (KeYmaera X 4); write it as a "
                "string \"...\"", "tactic arguments written {`...`}")
            continue
        if t.kind != "word":
            continue
        n1 = nxt(i)
        dot_after = n1 is not None and n1.value == "." and n1.start == t.end
        if t.value == "Functions" and n1 is not None and n1.value == ".":
            add("functions", t, "`Functions.` block (KeYmaera X 4); write `Definitions ... End.` "
                "with `Real f();` declarations", "`Functions.` block")
        elif t.value in ("ProgramVariables", "Problem", "Definitions", "Variables") and dot_after:
            add(f"{t.value}.", t, f"`{t.value}.` with a dot (KeYmaera X 4); write `{t.value}` "
                f"without the dot", f"`{t.value}.` with a dot")
        elif t.value == "SharedDefinitions":
            add("shared", t, "top-level `SharedDefinitions` (KeYmaera X 4.x); write a top-level "
                "`Definitions ... End.` block before the first entry", "top-level `SharedDefinitions`")
        elif t.value in KINDS:
            j = i + 1
            if nxt(i) is not None and nxt(i).kind == "word" and nxt(i, 2) is not None and \
                    nxt(i, 2).value == ":":
                j = i + 3
            if j < len(toks) and toks[j].kind == "str" and j + 1 < len(toks) and toks[j + 1].value == ".":
                add("header.", t, f"`{t.value} {toks[j].value}.` with a dot (KeYmaera X 4); write "
                    f"`{t.value} {toks[j].value}` without the dot",
                    f"`{t.value} \"...\".` with a dot")
        elif t.value == "R" and n1 is not None and n1.kind == "word":
            k = _skip_parens(toks, i + 2)
            if k is not None and k < len(toks) and toks[k].value in (".", ",", ";", "="):
                add("R", t, f"`R {n1.value}.` declaration (KeYmaera X 4 sort `R`); write "
                    f"`Real {n1.value};`", "`R x.` declarations")
        elif t.value in ("Real", "Bool") and n1 is not None and n1.kind == "word":
            k = _skip_parens(toks, i + 2)
            if k is not None and k < len(toks) and toks[k].value == ".":
                shown = text[t.start:toks[k].end]
                if len(shown) > 40 or "\n" in shown:
                    shown = f"{t.value} {n1.value}."
                add("decl.", t, f"`{shown}` ends in a dot (KeYmaera X 4); declarations end with "
                    f"`;`: write `{shown[:-1]};`", "declarations ending in `.`")
    return out


def _skip_parens(toks, k):
    """Index after an optional balanced (...) group starting at k."""
    if k < len(toks) and toks[k].value == "(":
        depth = 0
        while k < len(toks):
            if toks[k].value == "(":
                depth += 1
            elif toks[k].value == ")":
                depth -= 1
                if depth == 0:
                    return k + 1
            k += 1
        return None
    return k
