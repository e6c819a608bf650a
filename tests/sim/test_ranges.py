"""The picture of a parametric analysis (sim/ranges.py): image bytes, every format."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.prove.parameters import Analysis, ClaimRange, intervals
from stationkeep_cli.sim.ranges import range_picture

k = sympy.Symbol("k", real=True)


def _analysis():
    r = ClaimRange("safety/disc", [], sympy.true,
                   {k: intervals(sympy.And(4 * k >= 1, k <= 1), k)})
    one = sympy.Integer(1)
    r.checks = [({k: one}, True, "proved", "", True),
                ({k: sympy.Rational(1, 5)}, False, "proved", "x fails at y=2", True),
                ({k: 2 * one}, False, "not proved", "x fails at y=1", True)]
    return Analysis({k: one}, [r], [])


@pytest.mark.parametrize("fmt, magic", [("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_the_picture_is_drawn_in_every_format(fmt, magic):
    assert range_picture(_analysis(), "disc", fmt).startswith(magic)


def test_an_unknown_format_is_refused():
    with pytest.raises(ValueError, match="unknown image format"):
        range_picture(_analysis(), "disc", "gif")
