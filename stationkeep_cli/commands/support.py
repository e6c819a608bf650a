"""Shared pieces of the click commands: error handling, the SPEC argument, atomic writes."""
from __future__ import annotations

import functools
import os
import stat
import tempfile
from pathlib import Path

import click

from ..errors import SkverifyError

__all__ = ["EXIT_CODES", "save_run", "handle_errors", "spec_argument", "write_atomic", "load_model"]


EXIT_CODES = """Exit status: 0 every claim proved; 1 some claim false, not proved, unknown or
conditional (resting on an undischarged assumption); 2 bad input (the spec or a flag);
130 interrupted (Ctrl-C)."""


def handle_errors(fn):
    """Turn SkverifyError into one line on stderr and its exit status (2 for bad input)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except SkverifyError as err:
            click.echo(str(err), err=True)
            raise click.exceptions.Exit(err.exit_code) from None
    return wrapper


# a plain path: the loader reports a missing file or a directory as one `file: error:` line
# (click's own check prints four lines of usage)
spec_argument = click.argument("spec", required=False, type=click.Path(path_type=Path))


def load_model(spec: Path | None):
    from ..spec.model import build_model
    from ..spec.loader import load_spec
    return build_model(load_spec(spec))


def _umask() -> int:
    """The process's umask.  Linux shows it in /proc (no side effect); elsewhere reading it
    means setting it, and straight back."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _plain_open_mode(path: Path) -> int:
    """The mode ``open(path, "w")`` leaves: an existing file keeps its own, a new one gets
    0o666 under the umask."""
    try:
        st = path.stat()
    except OSError:
        st = None
    if st is not None and stat.S_ISREG(st.st_mode):
        return stat.S_IMODE(st.st_mode)
    return 0o666 & ~_umask()


def write_atomic(path: Path, content: str | bytes) -> None:
    """Write text (UTF-8) or bytes through a temporary file in the same folder and rename:
    never half-written.  The file gets the mode a plain ``open(path, "w")`` would give it
    (an existing file's own, else 0o666 under the umask); mkstemp's 0o600 would otherwise
    stay with the renamed file.  A symbolic link is followed, as ``open`` would: its target
    is rewritten and the link stays a link."""
    path = Path(path)
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    data = content.encode("utf-8") if isinstance(content, str) else content
    try:
        os.fchmod(fd, _plain_open_mode(path))
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def save_run(folder: Path, name: str, meta: dict, trajectory: list) -> Path:
    """A simulated run as ``folder/<name>.json`` (``meta`` and the trajectory) and
    ``folder/<name>.csv`` (t and each variable); returns the JSON file's path."""
    import json
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)
    path = Path(folder) / f"{safe}.json"
    write_atomic(path, json.dumps({**meta, "trajectory": trajectory}, indent=1, default=str))
    keys = list(trajectory[0][1]) if trajectory else []
    rows = ["t," + ",".join(keys)]
    rows += [",".join([repr(t)] + [repr(v[k]) for k in keys]) for t, v in trajectory]
    write_atomic(Path(folder) / f"{safe}.csv", "\n".join(rows) + "\n")
    return path
