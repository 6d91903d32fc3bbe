"""`synstand sweep` / `synstand map` from the command line: bad specs give one clear line
naming the key and a non-zero exit, never a traceback; a different spec into the same
directory is refused; map writes a picture and a short summary (tables with --table)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

HEAD = '[sweep]\nname = "bad"\nduration_s = 0.2\n'


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "synstand", *args], capture_output=True, text=True)


def assert_clean_error(p: subprocess.CompletedProcess, *needles: str) -> None:
    assert p.returncode != 0
    assert "Traceback" not in p.stderr and "Traceback" not in p.stdout
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, p.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])


BAD_SPECS = {
    "unknown_path": (
        HEAD + '[axes]\n"chair.heigth_m" = [0.5]\n',
        ['axes."chair.heigth_m"', "unknown parameter"],
    ),
    "unknown_synergy": (
        HEAD + '[axes]\n"synergy.13.onset_shift_s" = [0.0]\n',
        ['axes."synergy.13.onset_shift_s"'],
    ),
    "empty_axis": (
        HEAD + '[axes]\n"synergy.3.onset_shift_s" = []\n',
        ['axes."synergy.3.onset_shift_s"', "empty axis"],
    ),
    "empty_range": (
        HEAD + '[axes]\n"synergy.3.onset_shift_s" = { start = 0.0, stop = 0.1, num = 0 }\n',
        ["num", "empty axis"],
    ),
    "nan": (
        HEAD + '[axes]\n"synergy.3.onset_shift_s" = [0.0, nan]\n',
        ['axes."synergy.3.onset_shift_s"[1]', "not a finite number"],
    ),
    "out_of_range": (
        HEAD + '[axes]\n"chair.height_m" = [0.5, 7.0]\n',
        ['axes."chair.height_m"[1]', "out of range", "[0.1, 1.5]"],
    ),
    "out_of_range_consistency": (
        HEAD + '[axes]\n"postural.delay_s" = [0.1, 0.0005]\n',
        ['axes."postural.delay_s"[1]', "postural.delay_s"],
    ),
    "wrong_type_text": (HEAD + '[axes]\n"chair.height_m" = ["high"]\n', ['axes."chair.height_m"[0]', "text"]),
    "wrong_type_bool": (
        HEAD + '[axes]\n"chair.height_m" = [true]\n',
        ['axes."chair.height_m"[0]', "boolean"],
    ),
    "text_choice_axis": (
        HEAD + '[axes]\n"impedance.form" = ["none", "reference"]\n',
        ['axes."impedance.form"', "text choice", "[set]"],
    ),
    "bad_set_value": (
        HEAD + '[set]\n"impedance.form" = "sideways"\n[axes]\n"chair.height_m" = [0.5]\n',
        ['set."impedance.form"', "'sideways' is not allowed"],
    ),
    "wrong_type_axis": (
        HEAD + '[axes]\n"chair.height_m" = 0.5\n',
        ['axes."chair.height_m"', "expected a list"],
    ),
    "wrong_type_duration": (
        '[sweep]\nname = "bad"\nduration_s = "3 s"\n[axes]\n"chair.height_m" = [0.5]\n',
        ["sweep.duration_s"],
    ),
    "duplicate_axis_quoted_and_dotted": (
        HEAD + '[axes]\n"synergy.3.onset_shift_s" = [0.0]\nsynergy.3.onset_shift_s = [0.1]\n',
        ['axes."synergy.3.onset_shift_s"', "duplicate axis"],
    ),
    "duplicate_axis_same_key": (
        HEAD + '[axes]\n"chair.height_m" = [0.5]\n"chair.height_m" = [0.6]\n',
        ["invalid TOML", "duplicate axis"],
    ),
    "missing_name": ('[sweep]\nduration_s = 1.0\n[axes]\n"chair.height_m" = [0.5]\n', ["sweep.name"]),
    "unknown_sweep_key": (
        HEAD + 'threads = 4\n[axes]\n"chair.height_m" = [0.5]\n',
        ["sweep.threads", "unknown key"],
    ),
    "no_axes": (HEAD, ["axes", "missing or empty"]),
    "random_without_design": (
        HEAD + '[axes]\n"chair.height_m" = { min = 0.4, max = 0.6 }\n',
        ["design", "missing [design]"],
    ),
    "sobol_not_power_of_two": (
        HEAD + '[axes]\n"chair.height_m" = { min = 0.4, max = 0.6 }\n[design]\nkind = "sobol"\nn = '
        "100\nseed = 1\n",
        ["design.n", "power of 2"],
    ),
    "bad_design_kind": (
        HEAD
        + '[axes]\n"chair.height_m" = { min = 0.4, max = 0.6 }\n[design]\nkind = "grid"\nn = 8\nseed = 1\n',
        ["design.kind"],
    ),
    "missing_model_file": (
        '[sweep]\nname = "bad"\nmodel = "nope.toml"\n[axes]\n"chair.height_m" = [0.5]\n',
        ["sweep.model", "no such file"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_SPECS))
def test_bad_spec_gives_one_clear_line(tmp_path: Path, case: str) -> None:
    text, needles = BAD_SPECS[case]
    spec = tmp_path / f"{case}.toml"
    spec.write_text(text)
    p = cli("sweep", str(spec), "--out", str(tmp_path / "out"))
    assert_clean_error(p, *needles)
    assert not (tmp_path / "out" / "sweep.json").exists()


def test_missing_spec_file(tmp_path: Path) -> None:
    assert_clean_error(
        cli("sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")), "cannot read sweep spec"
    )


GOOD = (
    HEAD + '[axes]\n"synergy.3.onset_shift_s" = [-0.05, 0.0, 0.05]\n"synergy.1.onset_shift_s" = [0.0, 0.05]\n'
)


@pytest.mark.slow
def test_different_spec_into_same_directory_is_refused(tmp_path: Path) -> None:
    spec = tmp_path / "a.toml"
    spec.write_text(GOOD)
    out = tmp_path / "o"
    p = cli("sweep", str(spec), "--out", str(out), "--threads", "2", "--chunk-size", "2")
    assert p.returncode == 0, p.stderr
    assert "6 points" in p.stdout or "6/6" in p.stdout
    other = tmp_path / "b.toml"
    other.write_text(GOOD.replace("[-0.05, 0.0, 0.05]", "[-0.05, 0.0, 0.10]"))
    assert_clean_error(
        cli("sweep", str(other), "--out", str(out)), "holds a different sweep", "axis values", "another --out"
    )
    longer = tmp_path / "c.toml"
    longer.write_text(GOOD.replace("duration_s = 0.2", "duration_s = 0.3"))
    assert_clean_error(cli("sweep", str(longer), "--out", str(out)), "duration_s 0.2 → 0.3")
    assert_clean_error(cli("sweep", str(spec), "--out", str(out), "--chunk-size", "3"), "chunk size 2")
    # The same spec (comments may differ) resumes: nothing left to do.
    same = tmp_path / "d.toml"
    same.write_text("# a comment\n" + GOOD)
    p = cli("sweep", str(same), "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "0 chunks" in p.stdout.replace("\n", " ")
    # A directory that is not a sweep's is refused.
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "x.txt").write_text("x")
    assert_clean_error(cli("sweep", str(spec), "--out", str(junk)), "not a synstand sweep directory")
    assert sorted(f.name for f in junk.iterdir()) == ["x.txt"]  # nothing of ours left there


def test_dry_run_prints_points_and_estimate(tmp_path: Path) -> None:
    spec = tmp_path / "a.toml"
    spec.write_text(GOOD)
    p = cli("sweep", str(spec), "--dry-run", "--threads", "1")
    assert p.returncode == 0, p.stderr
    assert "6 points over 2 axes" in p.stdout
    assert "estimated" in p.stdout and "points/s" in p.stdout


@pytest.mark.slow
def test_map_draws_a_slice_and_prints_tables(tmp_path: Path) -> None:
    text = (
        HEAD + '[axes]\n"synergy.3.onset_shift_s" = [-0.10, -0.05, 0.0, 0.05, '
        '0.10]\n"synergy.1.onset_shift_s" = [-0.05, 0.0]\n"synergy.2.amplitude_scale" = [0.9, 1.0]\n'
    )
    spec = tmp_path / "m.toml"
    spec.write_text(text)
    out = tmp_path / "o"
    assert cli("sweep", str(spec), "--out", str(out), "--threads", "2").returncode == 0
    png = tmp_path / "map.png"
    xy = ("--x", "synergy.3.onset_shift_s", "--y", "synergy.1.onset_shift_s")
    p = cli("map", str(out), *xy, "--out", str(png))
    assert p.returncode == 0, p.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The third axis is fixed at its nominal value (1.0), and the paper's five points lie in the slice.
    assert "fixed: synergy.2.amplitude_scale = 1" in p.stdout
    assert "δ3 -100 ms" in p.stdout and "δ3 100 ms" in p.stdout
    # A short summary by default (10 cells: their classes, who stays up), the tables on request.
    lines = p.stdout.strip().splitlines()
    assert len(lines) <= 10, p.stdout
    assert "10 cells from 10 points" in p.stdout and "stays up:" in p.stdout and "outcome: " in p.stdout
    assert "share_stood_up" not in p.stdout
    p = cli("map", str(out), *xy, "--out", str(png), "--table")
    assert p.returncode == 0, p.stderr
    assert "share_stood_up" in p.stdout and "strategy boundaries" in p.stdout
    # Aggregated, faceted.
    p = cli(
        "map",
        str(out),
        "--x",
        "synergy.3.onset_shift_s",
        "--y",
        "synergy.1.onset_shift_s",
        "--facet",
        "synergy.2.amplitude_scale",
        "--aggregate",
        "--out",
        str(png),
    )
    assert p.returncode == 0, p.stderr
    # Fixed away from nominal: the paper's points are not in that slice.
    p = cli(
        "map",
        str(out),
        "--x",
        "synergy.3.onset_shift_s",
        "--y",
        "synergy.1.onset_shift_s",
        "--fix",
        "synergy.2.amplitude_scale=0.9",
        "--out",
        str(png),
    )
    assert p.returncode == 0, p.stderr
    assert "fixed: synergy.2.amplitude_scale = 0.9" in p.stdout and "not in this slice" in p.stdout
    assert_clean_error(
        cli("map", str(out), "--x", "chair.height_m", "--y", "synergy.1.onset_shift_s"),
        "chair.height_m",
        "not in this sweep",
    )
    assert_clean_error(
        cli("map", str(tmp_path / "nowhere"), "--x", "a", "--y", "b"), "not a synstand sweep directory"
    )
