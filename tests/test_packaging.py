"""A wheel built from the checkout carries the templates, the models and the grammars, so that an
installation elsewhere finds them (importlib.resources, not paths into the checkout)."""
from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# building a wheel takes 5 s or more: .ci/run runs these (`pytest -m slow`), the default run does not
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    base = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)]
    proc = subprocess.run(base + ["--no-build-isolation"], capture_output=True, text=True)
    if proc.returncode != 0:   # no `wheel` in this environment: let pip fetch the build tools
        proc = subprocess.run(base, capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot build a wheel here: {proc.stderr.strip()[-300:]}")
    (whl,) = out.glob("*.whl")
    return whl


def test_the_wheel_ships_its_data_and_runs_away_from_the_checkout(wheel, tmp_path):
    """One test, so that the wheel is built once (xdist may run two tests of one module
    fixture in two workers: two builds)."""
    wheel_ships_data_files(wheel)
    installed_wheel_finds_default_spec(wheel, tmp_path)


def wheel_ships_data_files(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for shipped in (ROOT / "models").glob("*.yaml"):
        assert f"stationkeep_cli/models/{shipped.name}" in names
    for shipped in (ROOT / "templates").glob("*.j2"):
        assert f"stationkeep_cli/templates/{shipped.name}" in names
    for grammar in (ROOT / "stationkeep_cli").rglob("*.lark"):
        assert grammar.relative_to(ROOT).as_posix() in names
    assert any(n.endswith("entry_points.txt") for n in names)
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    assert "skverify = stationkeep_cli.cli:main" in zipfile.ZipFile(wheel).read(entry).decode()


def installed_wheel_finds_default_spec(wheel, tmp_path):
    """Unpack the wheel away from the checkout and run `skverify check` from there."""
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = ("import sys; sys.path.insert(0, sys.argv[1]); "
            "import stationkeep_cli, pathlib; assert 'site' in stationkeep_cli.__file__; "
            "from stationkeep_cli.cli import main; "
            "sys.argv = ['skverify', 'check', '--only', 'safety/', '--no-cache']; main()")
    proc = subprocess.run([sys.executable, "-c", code, str(site)], capture_output=True, text=True,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # the safety claim and the claims it rests on (abstraction, coherence), all proved
    m = re.search(r"(\d+)/(\d+) claims proved", proc.stdout)
    assert m and m.group(1) == m.group(2) and int(m.group(1)) >= 1, proc.stdout
    assert re.search(r"^PROVED\s+safety/station_keeping\b", proc.stdout, re.M), proc.stdout
