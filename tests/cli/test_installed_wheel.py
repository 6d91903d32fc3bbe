"""Works where it is installed (issue 13, item 1): the built wheel installed into a fresh venv in
an empty folder runs every command there (`fig8`, `subject generate`, `extract`, `reproduce
--quick`, and `params`, `simulate`, `view --check`, `sweep` of a bundled spec, `map`, `record`,
`subject synergies`, `calibrate`), with no source tree on its path."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 900) -> str:
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, (
        f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    )
    return p.stdout


def test_wheel_in_a_fresh_venv_runs_the_main_commands(repo_root: Path, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    # The quick-to-compile profile of `make setup` is enough to test packaging (same code, no fat
    # LTO); the repository's target folder keeps it compiled between runs.
    env.setdefault("CARGO_TARGET_DIR", str(repo_root / "target"))
    dist = tmp_path / "dist"
    maturin = [sys.executable, "-m", "maturin"]
    _run(
        [*maturin, "build", "--profile", "ci", "--out", str(dist), "--interpreter", sys.executable],
        repo_root,
        env,
    )
    (wheel,) = dist.glob("synstand-*.whl")
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    py, exe = venv / "bin" / "python", venv / "bin" / "synstand"
    _run([str(py), "-m", "pip", "install", "--quiet", str(wheel)], tmp_path, env)
    work = tmp_path / "elsewhere"
    work.mkdir()
    # The default install (no extras) runs the main job; a step that needs an extra says which.
    _run([str(exe), "fig8", "--no-rrd", "--out", "bare"], work, env)
    p = subprocess.run(
        [str(exe), "subject", "generate", "--trials", "1", "--out", "s0"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 2 and "pip install 'synstand[c3d]'" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr and "synstand[c3d]" in p.stderr.strip().splitlines()[-1], p.stderr
    _run([str(py), "-m", "pip", "install", "--quiet", f"{wheel}[all]"], tmp_path, env)
    origin = _run([str(py), "-c", "import synstand; print(synstand.__file__)"], work, env)
    assert str(repo_root) not in origin, origin
    _run([str(exe), "fig8", "--no-rrd", "--out", "f8"], work, env)
    assert len(list((work / "f8").glob("fig8_*.parquet"))) == 6  # five runs and the summary
    _run([str(exe), "subject", "generate", "--trials", "2", "--out", "subj"], work, env)
    trials = sorted(str(p) for p in (work / "subj").glob("*.c3d"))
    assert len(trials) == 2
    _run([str(exe), "extract", *trials, "--out", "extracted.toml"], work, env)
    assert (work / "extracted.toml").stat().st_size > 0
    _run([str(exe), "reproduce", "--quick", "--no-record", "--out", "rep"], work, env)
    assert (work / "rep" / "report.md").exists()
    # The other commands, each once, on small inputs.
    assert "chair.height_m" in _run([str(exe), "params", "--grep", "chair.height"], work, env)
    _run([str(exe), "simulate", "--duration", "1", "--rrd", "run.rrd", "--out", "run.parquet"], work, env)
    assert "/world/joints" in _run([str(exe), "view", "--check", "run.rrd"], work, env)
    # A bundled spec by the path the repository's sweeps/ has (no such folder here).
    _run([str(exe), "sweep", "sweeps/paper_fig8.toml", "--out", "sw"], work, env)
    _run([str(exe), "map", "sw", "--x", "synergy.3.onset_shift_s", "--out", "map.png"], work, env)
    assert (work / "map.png").stat().st_size > 0
    _run([str(exe), "record", "sw", "--out", "rec.rrd", "--limit", "2", "--stride", "10"], work, env)
    assert (work / "rec.rrd").stat().st_size > 0
    synergies = ["subject", "synergies", "--trials", "2", "--restarts", "1", "--out", "syn.toml"]
    _run([str(exe), *synergies], work, env)
    assert "[[synergy]]" in (work / "syn.toml").read_text()
    _run([str(exe), "calibrate", "--generations", "1", "--out", "cal.toml"], work, env)
    assert (work / "cal.toml").stat().st_size > 0
