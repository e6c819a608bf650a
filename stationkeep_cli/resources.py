"""Files shipped with the package: the Jinja templates and the example models.

In a wheel they are the subpackages ``stationkeep_cli.templates`` and ``stationkeep_cli.models``
(mapped from the repository's top-level ``templates/`` and ``models/`` in pyproject.toml).  In an
editable install or a plain checkout they are the top-level folders beside the package.
"""
from __future__ import annotations

import importlib
import os
from importlib import resources
from pathlib import Path

__all__ = ["data_dir", "lark_tables_file"]


def data_dir(name: str):
    """A Traversable for ``templates`` or ``models``."""
    try:
        importlib.import_module(f"stationkeep_cli.{name}")
        return resources.files(f"stationkeep_cli.{name}")
    except ModuleNotFoundError:
        return Path(__file__).resolve().parent.parent / name


def cache_directory(cache_dir: Path | None = None) -> Path:
    """Where skverify keeps its caches (decisions, kept reports): ``cache_dir``, else
    ``$SKVERIFY_CACHE_DIR``, else ``$XDG_CACHE_HOME/skverify`` (default ``~/.cache/skverify``)."""
    if cache_dir is not None:
        return Path(cache_dir)
    env = os.environ.get("SKVERIFY_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "skverify"


def lark_tables_file(module_file: str, name: str) -> str | bool:
    """Where lark keeps the LALR tables of a grammar used by the module ``module_file`` (lark
    checks a hash of the grammar, its options and lark's version, and builds them again on
    any difference): the file ``name`` in that module's ``__pycache__``, as Python keeps the
    .pyc files, so that a new or cleared cache directory (``$SKVERIFY_CACHE_DIR``) costs no
    rebuild; when Python writes no bytecode or that folder is not writable, a file in the
    user cache directory (``cache_directory() / "lark"``); False (built in memory) when
    neither can be written."""
    folder = os.path.join(os.path.dirname(os.path.abspath(module_file)), "__pycache__")
    path = os.path.join(folder, name)
    if os.path.exists(path):
        return path
    import sys
    if not sys.dont_write_bytecode:
        try:
            os.makedirs(folder, exist_ok=True)
            if os.access(folder, os.W_OK):
                return path
        except OSError:
            pass
    user = cache_directory() / "lark"
    try:
        user.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return str(user / name) if os.access(user, os.W_OK) else False
