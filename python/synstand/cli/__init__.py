"""The `synstand` command. Each group of subcommands lives in its own module of this package
(thin: parse the options, call the library, print); errors print as one line, no traceback
(unless `synstand --debug`): exit 2 for bad input, 1 for a failed run.

Layer: the top; imports any layer below, nothing imports it.
"""

from __future__ import annotations

import errno
import importlib
import sys
import traceback
from typing import NoReturn

import click

from synstand.errors import InternalError, SynstandError

#: Each command's module and the first line of its help; the module adds the command (and its
#: siblings) to a group in `register(group)`. A module is imported when one of its commands is
#: run, so `synstand simulate` does not load the data side (scipy.signal, scikit-learn) or
#: matplotlib, and `synstand --help` lists the commands from this table without importing any
#: (tests/cli/test_cli_errors.py checks it against the commands' own help).
COMMANDS = {
    "params": ("synstand.cli.sim", "List every model parameter: dotted path, value, unit and allowed range."),
    "fig8": (
        "synstand.cli.sim",
        "The paper's Figure 8 experiment: shift one synergy's onset, print label, strategy and CoM metrics.",
    ),
    "subject": (
        "synstand.cli.data",
        "The reference subject: synthetic sit-to-stand trials (C3D) with known synergies.",
    ),
    "extract": ("synstand.cli.data", "Extract a synergy model from TRIALS (C3D) and write it as OUT."),
    "sweep": ("synstand.cli.sweep", "Run the sweep SPEC (TOML) into --out DIR, resumably."),
    "map": (
        "synstand.cli.sweep",
        "Strategy map of a 2-D slice of the sweep in DIR (PNG) and a short summary (--table: tables).",
    ),
    "simulate": (
        "synstand.cli.record",
        "Run one simulation; print its outcome; optionally record it (.rrd) or save it (parquet).",
    ),
    "record": (
        "synstand.cli.record",
        "Re-simulate a sweep's rows matching --where into one recording, with its strategy map.",
    ),
    "view": (
        "synstand.cli.record",
        "Open a .rrd in the Rerun viewer bundled with rerun-sdk (the file is validated first).",
    ),
    "reproduce": (
        "synstand.cli.reproduce",
        "Trials → extraction → simulations → Figure 8 sweep → figures, report.md with the paper's "
        "claims checked.",
    ),
    "calibrate": (
        "synstand.cli.calibrate",
        "Derive the nominal synergies of the closed-loop model by the calibration rule.",
    ),
    "motor-noise": (
        "synstand.cli.motor_noise",
        "Count the outcomes of the nominal rise under the subject's own trial-to-trial variability.",
    ),
    "ensemble": (
        "synstand.cli.ensemble",
        "The paper's Fig. 8 pattern and the δ3 boundaries (bisection to 0.5 ms) of each ensemble "
        "member: ensemble.json, ensemble.md and ensemble_bands.png in OUT.",
    ),
}
#: Each command's module (as before `COMMANDS`).
COMMAND_MODULES = {name: module for name, (module, _) in COMMANDS.items()}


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

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The command list of `--help`, from `COMMANDS` for the commands not yet loaded."""
        names = self.list_commands(ctx)
        if not names:
            return
        limit = formatter.width - 6 - max(len(n) for n in names)
        rows = []
        for n in names:
            cmd = self.commands.get(n) or click.Command(n, help=COMMANDS[n][1])
            if not cmd.hidden:
                rows.append((n, cmd.get_short_help_str(limit)))
        with formatter.section("Commands"):
            formatter.write_dl(rows)


#: Set by `--debug` (read by `run` when a command fails).
_debug = False


def _set_debug(ctx: click.Context, param: click.Parameter, value: bool) -> bool:
    global _debug
    _debug = _debug or value
    return value


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option(
    "--debug",
    is_flag=True,
    expose_value=False,
    is_eager=True,
    callback=_set_debug,
    help="On an error, show the Python traceback (for a bug report) besides the one-line message.",
)
@click.version_option(package_name="synstand")
def main() -> None:
    """synstand: sit-to-stand simulation driven by muscle synergies.

    Exit codes: 0 done; 2 bad input (nothing, or nothing more, was run: fix the named value);
    1 the run failed (results already written stay on disk); 130 interrupted.
    """


#: OSError numbers of a failed run (the disk, not the input): exit 1.
_RUN_FAILURES = {errno.ENOSPC, errno.EIO, errno.EDQUOT, errno.EROFS}


def _fail(code: int, message: str, bug: bool = False) -> NoReturn:
    """Print `message` (with --debug after the traceback of the exception being handled; for a
    bug, without --debug, how to get it) and exit with `code`."""
    if _debug:
        traceback.print_exc()
    elif bug:
        message += " (run `synstand --debug ...` for the traceback)"
    click.echo(f"error: {message}", err=True)
    sys.exit(code)


def run() -> None:
    """The console entry point: `main` with one-line errors (the traceback with --debug): exit
    code 2 on bad input, 1 on a failed run, 130 on Ctrl-C."""
    global _debug
    _debug = False
    try:
        main(standalone_mode=False)
    except click.exceptions.Exit as e:
        sys.exit(e.exit_code)
    except click.ClickException as e:
        if _debug:
            traceback.print_exc()
        e.show()
        sys.exit(e.exit_code)
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        sys.exit(130)
    except InternalError as e:
        _fail(1, str(e), bug=True)
    except SynstandError as e:
        _fail(2, str(e))
    except OSError as e:
        _fail(1 if e.errno in _RUN_FAILURES else 2, str(e))
    except ValueError as e:
        _fail(2, str(e))
    except KeyboardInterrupt:
        click.echo("interrupted: results already written stay on disk", err=True)
        sys.exit(130)
    except Exception as e:  # a bug
        _fail(1, f"the run failed: {type(e).__name__}: {e}; results already written stay on disk", bug=True)


if __name__ == "__main__":
    run()
