"""The CLI's error contract (issue 13, item 4): exit 2 for bad input, 1 for a failed run, one
line and no traceback unless `--debug`; and `--help` lists the commands without importing them."""

from __future__ import annotations

import errno
import subprocess
import sys
from pathlib import Path

import click
import pytest

import synstand
from synstand import _core, cli
from tests.cli_runner import run_cli


def _boom(exc: BaseException):
    def f(*args, **kwargs):
        raise exc

    return f


def test_bad_input_exits_2_with_one_line_naming_value_and_unit(capsys, monkeypatch) -> None:
    code, _, err = run_cli(["simulate", "--set", "postural.delay_s=150"], capsys, monkeypatch)
    assert code == 2, err
    assert err.strip() == "error: postural.delay_s = 150 is out of range: allowed [0, 1] s"


def test_debug_shows_the_traceback_and_keeps_the_exit_code(capsys, monkeypatch) -> None:
    code, _, err = run_cli(["--debug", "simulate", "--set", "postural.delay_s=150"], capsys, monkeypatch)
    assert code == 2 and "Traceback" in err and "synstand.ParameterError" in err, err
    assert err.rstrip().endswith("error: postural.delay_s = 150 is out of range: allowed [0, 1] s")


def test_a_missing_file_is_bad_input(capsys, monkeypatch, tmp_path: Path) -> None:
    code, _, err = run_cli(["sweep", str(tmp_path / "none.toml"), "--dry-run"], capsys, monkeypatch)
    assert code == 2 and "cannot read sweep spec" in err and "bundled specs: " in err, err
    code, _, err = run_cli(["params", "--model", str(tmp_path / "none.toml")], capsys, monkeypatch)
    assert code == 2 and "none.toml" in err and "Traceback" not in err, err


@pytest.mark.parametrize(
    "exc, message",
    [
        (RuntimeError("boom"), "error: the run failed: RuntimeError: boom"),
        (synstand.InternalError("simulate: internal error (a bug in synstand)"), "error: simulate: internal"),
        (OSError(errno.ENOSPC, "No space left on device"), "No space left on device"),
    ],
)
def test_a_failed_run_exits_1(capsys, monkeypatch, exc: BaseException, message: str) -> None:
    monkeypatch.setattr(synstand.Model, "params", _boom(exc))
    code, _, err = run_cli(["params"], capsys, monkeypatch)
    assert code == 1 and message in err and "Traceback" not in err, err
    if not isinstance(exc, OSError):
        assert "synstand --debug" in err  # a bug: how to get the traceback for a report
    code, _, err = run_cli(["--debug", "params"], capsys, monkeypatch)
    assert code == 1 and "Traceback" in err, err


def test_a_panic_of_the_core_exits_1(capsys, monkeypatch) -> None:
    monkeypatch.setattr(synstand.Model, "params", lambda self: _core._guard_selftest())
    code, _, err = run_cli(["params"], capsys, monkeypatch)
    assert code == 1 and "internal error (a bug in synstand, please report it)" in err, err


def test_a_usage_error_exits_2(capsys, monkeypatch) -> None:
    code, _, err = run_cli(["simulate", "--stride", "0"], capsys, monkeypatch)
    assert code == 2 and "--stride" in err, err


def test_help_lists_the_commands_without_importing_them() -> None:
    code = (
        "import sys; from synstand import cli; sys.argv = ['synstand', '--help']\n"
        "try:\n    cli.run()\nexcept SystemExit:\n    pass\n"
        "print(sorted(m for m in sys.modules if m.startswith('synstand.cli.')))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert p.stdout.strip().splitlines()[-1] == "[]", p.stdout
    for name in cli.COMMANDS:
        assert name in p.stdout


def test_the_help_table_matches_each_commands_own_help() -> None:
    ctx = click.Context(cli.main)
    for name, (_, text) in cli.COMMANDS.items():
        cmd = cli.main.get_command(ctx, name)
        assert cmd is not None, name
        stand_in = click.Command(name, help=text)
        assert cmd.get_short_help_str(200) == stand_in.get_short_help_str(200), name
