"""Every example in the README and docs/ runs as written.

- The ```python blocks of each page run in order, in one fresh interpreter, in an empty folder.
- Every `synstand ...` command a page shows names a real command and only options it has.
- The commands that are quick run as written, in a folder laid out like a clone (a copy of
  sweeps/), in the order a reader meets them: `params`, `simulate … --rrd run.rrd`, `fig8 …`,
  `view … --check` of what fig8 wrote.
The spec examples of docs/sweeps.md are parsed by tests/sweep/test_docs_specs.py.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import click
import pytest

from synstand import cli
from tests.cli_runner import run_cli

REPO_ROOT = Path(__file__).resolve().parents[2]
PAGES = [REPO_ROOT / "README.md", *sorted((REPO_ROOT / "docs").glob("*.md"))]

#: Commands shown in the pages that are run exactly as written (each must appear in a page).
RUN_AS_WRITTEN = [
    "synstand params --grep postural",
    "synstand simulate --set chair.height_m=0.5 --shift 3=-0.05 --rrd run.rrd",
    "synstand fig8 sweeps/paper_fig8.toml --out out",
    "synstand view out/paper_fig8.rrd --check",
]


def python_blocks(page: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", page.read_text(), re.S)


def shown_commands(page: Path) -> list[str]:
    """Every `synstand …` command of a page: lines of ```sh blocks (comments dropped) and inline
    code spans."""
    text = page.read_text()
    found = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.splitlines():
            line = line.split(" #", 1)[0].strip()
            if line.startswith("synstand "):
                found.append(line)
    outside = re.sub(r"```.*?```", "", text, flags=re.S)
    found += [m for m in re.findall(r"`(synstand [^`]+)`", outside)]
    return found


def resolve(words: list[str]) -> tuple[click.Command, list[str]]:
    """The (sub)command that `synstand WORDS` runs, and the words after its name."""
    cmd: click.Command = cli.main
    ctx = click.Context(cli.main)
    rest = list(words)
    while isinstance(cmd, click.Group) and rest and not rest[0].startswith("-"):
        sub = cmd.get_command(ctx, rest[0])
        if sub is None:
            raise AssertionError(f"no command {rest[0]!r}")
        cmd, rest = sub, rest[1:]
    return cmd, rest


def option_names(cmd: click.Command) -> set[str]:
    names = {"--help", "-h"}
    for p in cmd.params:
        if isinstance(p, click.Option):
            names.update(p.opts + p.secondary_opts)
    return names


@pytest.mark.parametrize("page", [p for p in PAGES if python_blocks(p)], ids=lambda p: p.name)
def test_python_blocks_run(page: Path, tmp_path: Path) -> None:
    script = tmp_path / "example.py"
    script.write_text("\n\n".join(python_blocks(page)))
    p = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0, f"{page.name}:\n{p.stderr}"


def test_the_readme_and_recordings_pages_have_python_examples() -> None:
    assert python_blocks(REPO_ROOT / "README.md")
    assert python_blocks(REPO_ROOT / "docs" / "recordings.md")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_shown_commands_exist_with_their_options(page: Path) -> None:
    for line in shown_commands(page):
        words = shlex.split(line.replace("…", "").replace("[", " ").replace("]", " "))[1:]
        cmd, rest = resolve(words)
        unknown = [
            w.split("=")[0] for w in rest if w.startswith("--") and w.split("=")[0] not in option_names(cmd)
        ]
        assert not unknown, f"{page.name}: `{line}`: {cmd.name} has no option {unknown}"


def test_the_readme_shows_the_main_uses() -> None:
    shown = " ".join(shown_commands(REPO_ROOT / "README.md"))
    for use in (
        "simulate",
        "sweep",
        "map",
        "view",
        "record",
        "extract",
        "reproduce",
        "calibrate",
        "fig8 --boundaries",
    ):
        assert f"synstand {use}" in shown or f"synstand {use.split()[0]} [{use.split()[-1]}]" in shown, use


def test_quick_commands_run_as_written(tmp_path: Path, capsys, monkeypatch) -> None:
    shown = {c for p in PAGES for c in shown_commands(p)}
    shutil.copytree(REPO_ROOT / "sweeps", tmp_path / "sweeps")  # a folder laid out like a clone
    monkeypatch.chdir(tmp_path)
    for line in RUN_AS_WRITTEN:
        assert line in shown, f"not shown in the docs any more: {line}"
        code, out, err = run_cli(shlex.split(line)[1:], capsys, monkeypatch)
        assert code == 0, f"`{line}` exited {code}: {err}"
    assert (tmp_path / "run.rrd").is_file() and (tmp_path / "out" / "paper_fig8.rrd").is_file()
