"""The ``skverify`` command group: every command lives in ``commands/`` and is imported only
when it is used (``skverify check`` does not load the simulation or import code).

spec -> model -> claims -> obligations -> (render to .kyx | prove locally) -> report
"""
from __future__ import annotations

import click

from . import __version__
from .commands.support import EXIT_CODES

# name -> "module:attribute" of each command
LAZY_COMMANDS = {
    "check": "stationkeep_cli.commands.check:check_command",
    "generate": "stationkeep_cli.commands.check:generate_command",
    "lint": "stationkeep_cli.commands.lint:lint_command",
    "darboux": "stationkeep_cli.commands.invariants:darboux_command",
    "integrals": "stationkeep_cli.commands.invariants:integrals_command",
    "invariant": "stationkeep_cli.commands.invariants:invariant_command",
    "import": "stationkeep_cli.commands.kyx:import_command",
    "check-kyx": "stationkeep_cli.commands.kyx:check_kyx_command",
    "simulate": "stationkeep_cli.commands.sim:simulate_command",
    "plot": "stationkeep_cli.commands.sim:plot_command",
    "areas": "stationkeep_cli.commands.sim:areas_command",
    "parameters": "stationkeep_cli.commands.parameters:parameters_command",
}


class LazyGroup(click.Group):
    """A click group whose other commands are imported when they are first asked for (the
    pattern of click's documentation, "Lazily Loading Subcommands")."""

    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(LAZY_COMMANDS))

    def invoke(self, ctx):
        """Ctrl-C anywhere in a command (loading the spec, importing a stage) is exit 130, as
        during a proof search, not click's "Aborted!" with exit 1; a command that catches it
        itself reports the table so far first."""
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            raise click.exceptions.Exit(130) from None

    def get_command(self, ctx, name):
        if name in LAZY_COMMANDS and name not in self.commands:
            import importlib
            module, _, attr = LAZY_COMMANDS[name].partition(":")
            self.add_command(getattr(importlib.import_module(module), attr), name)
        return super().get_command(ctx, name)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]},
             epilog=EXIT_CODES)
@click.version_option(__version__, prog_name="skverify")
def cli():
    """Verify switched (hybrid) dynamical systems written as a YAML spec.

    With no SPEC argument every command works on the embedded default
    (models/station_keeping.yaml: the station-keeping Dubins vehicle).
    """


def main():  # the console script
    """Run the command, then end the process at once: the atexit handlers and non-daemon
    threads are waited for and the output flushed, as at an ordinary exit, but the
    interpreter does not tear down its modules and objects one by one (sympy's caches and
    terms: 0.1-0.25 s after a cold ``check`` had printed its report).  Every file is written
    and closed by then (support.write_atomic, the caches' writes)."""
    try:
        cli(prog_name="skverify")
    except SystemExit as exc:
        _end(exc.code)
    _end(0)


def _end(code) -> None:
    import atexit
    import os
    import sys
    import threading
    if code is None:
        status = 0
    elif isinstance(code, int):
        status = code
    else:                               # SystemExit("message"): printed, status 1
        print(code, file=sys.stderr)
        status = 1
    for thread in threading.enumerate():
        if thread is not threading.current_thread() and not thread.daemon:
            thread.join()
    atexit._run_exitfuncs()             # what the interpreter runs first at its exit
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # a closed pipe: Python's own exit says 120
            status = status or 120
    os._exit(status)
