"""A divisor that may be 0: KeYmaera X's p/0 is some unspecified value, so an entry that holds
whatever that value is must never be reported false -- a run through "the divisor is 0, every
changed variable anything" is more runs than the entry has (fine for a proof, not a
counterexample).  True entries here are proved or not proved, never false."""
from __future__ import annotations

from stationkeep_cli.kyximport.check import check_imported
from stationkeep_cli.kyximport.convert import convert_archive

ARCHIVE = r"""
ArchiveEntry "true: y' = 1 keeps y >= 0 whatever 1/0 is"
Definitions Real m; End.
ProgramVariables Real x; Real y; End.
Problem m >= 1 & x = 0 & y = 0 -> [{x' = 1/(m^2-1), y' = 1}] y >= 0
End.
End.

ArchiveEntry "true: the loop of it"
Definitions Real m; End.
ProgramVariables Real x; Real y; End.
Problem m >= 1 & x = 0 & y = 0 -> [{{x' = 1/(m^2-1), y' = 1}}*] y >= 0
End.
End.

ArchiveEntry "true: x' = 0 written with a division by m - 1"
Definitions Real m; End.
ProgramVariables Real x; Real y; End.
Problem m >= 1 & x = 0 & y = 0 -> [y := 1; {x' = y/(m-1)*0}] x = 0
End.
End.

ArchiveEntry "true: y := y + 1 after x := 1/(m^2-1)"
Definitions Real m; End.
ProgramVariables Real x; Real y; End.
Problem m >= 1 & y = 0 -> [x := 1/(m^2-1); y := y + 1;] y >= 1
End.
End.
"""


def test_an_entry_true_whatever_p_over_0_is_is_never_false():
    out, interrupted = check_imported(convert_archive(ARCHIVE, "z.kyx"), jobs=1, timeout=5)
    assert not interrupted
    for o in out:
        assert o.verdict != "false", (o.entry, o.reason, o.counterexample)
