"""The `synstand` command. Each group of subcommands lives in its own module of this package
(thin: parse the options, call the library, print); errors of the model or of the input print as
one line and exit non-zero, no traceback.

Layer: the top; imports any layer below, nothing imports it.
"""

from __future__ import annotations

import importlib
import sys

import click

from synstand.errors import SynstandError

#: Each command's module; the module adds it (and its siblings) to a group in `register(group)`.
#: A module is imported when one of its commands is needed, so `synstand simulate` does not load
#: the data side (scipy.signal, scikit-learn) or matplotlib.
COMMAND_MODULES = {
    "params": "synstand.cli.sim",
    "fig8": "synstand.cli.sim",
    "subject": "synstand.cli.data",
    "extract": "synstand.cli.data",
    "sweep": "synstand.cli.sweep",
    "map": "synstand.cli.sweep",
    "simulate": "synstand.cli.record",
    "record": "synstand.cli.record",
    "view": "synstand.cli.record",
    "reproduce": "synstand.cli.reproduce",
    "calibrate": "synstand.cli.calibrate",
    "ensemble": "synstand.cli.ensemble",
}


class _LazyGroup(click.Group):
    """A group whose commands are registered by their module on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Every command name, sorted (as click lists them)."""
        return sorted(set(COMMAND_MODULES) | set(self.commands))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """The command, its module registered first if it was not yet."""
        if cmd_name not in self.commands and cmd_name in COMMAND_MODULES:
            name = COMMAND_MODULES[cmd_name]
            try:
                module = importlib.import_module(name)
            except ModuleNotFoundError as e:
                if e.name == name:  # that command group is not part of this build
                    return None
                raise
            module.register(self)
        return self.commands.get(cmd_name)


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="synstand")
def main() -> None:
    """synstand: sit-to-stand simulation driven by muscle synergies."""


def run() -> None:
    """The console entry point: `main` with one-line errors; exit code 2 on bad input, 130 on Ctrl-C."""
    try:
        main(standalone_mode=False)
    except click.exceptions.Exit as e:
        sys.exit(e.exit_code)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        sys.exit(130)
    except SynstandError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(2)
    except (OSError, ValueError) as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("interrupted: results already written stay on disk", err=True)
        sys.exit(130)


if __name__ == "__main__":
    run()
