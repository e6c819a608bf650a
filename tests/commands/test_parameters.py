"""``skverify parameters`` through click's test runner."""
from __future__ import annotations

import pytest

from stationkeep_cli.backends.qepcad import QepcadBackend

from cases import DISC_PARAMETRIC
from spectext import run, write

DISC = DISC_PARAMETRIC


def test_a_spec_without_parameters_is_an_input_error():
    r = run("parameters")
    assert r.exit_code == 2 and "no parameters" in r.output


def test_at_names_a_parameter(tmp_path):
    r = run("parameters", str(write(tmp_path, DISC)), "--at", "x=1")
    assert r.exit_code == 2 and "NAME a parameter (k)" in r.output


@pytest.mark.slow
@pytest.mark.skipif(not QepcadBackend().available(), reason="qepcad is not installed")
def test_the_disc_range_is_printed_and_checked(tmp_path):
    r = run("parameters", str(write(tmp_path, DISC)), "--at", "k=1", "--timeout", "20")
    assert r.exit_code == 0, r.output
    assert "safety/disc holds iff (this proof): 1/4 <= k & k <= 1" in r.stdout
    assert "outside a premise is refuted at" in r.stdout


def test_plot_needs_an_image_suffix(tmp_path):
    r = run("parameters", str(write(tmp_path, DISC)), "--at", "k=1", "--plot",
            str(tmp_path / "ranges.gif"))
    assert r.exit_code == 2 and "--plot" in r.output and not (tmp_path / "ranges.gif").exists()
