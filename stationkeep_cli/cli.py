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
    cli(prog_name="skverify")
