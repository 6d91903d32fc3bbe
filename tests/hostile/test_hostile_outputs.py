"""Outputs (issue 16): names unique by construction (fig8 files by index and value with their
axis's unit; two values printing alike never overwrite each other); an --out that is one of the
command's inputs, or inside a sweep folder the command does not own, is refused unless --force;
`fig8 SPEC` honours the spec's model and [set]."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from synstand import sweep
from synstand.study import fig8
from tests.cli_runner import run_cli

MODELS = Path(__file__).resolve().parents[2] / "models"


def fig8_spec(tmp_path: Path, axis: str, extra: str = "") -> Path:
    p = tmp_path / "f8.toml"
    p.write_text(f'[sweep]\nname = "f8"\nduration_s = 0.2\n{extra}\n[axes]\n{axis}\n')
    return p


def test_fig8_files_are_named_by_index_value_and_unit(tmp_path):
    # Two shifts that round to the same millisecond (-50 ms) wrote one file before.
    spec = fig8_spec(tmp_path, '"synergy.3.onset_shift_s" = [-0.0502, -0.0498, 0.1]')
    res = fig8.run(spec, tmp_path / "a")
    names = sorted(p.name for p in (tmp_path / "a").glob("fig8_[0-9]*.parquet"))
    assert names == ["fig8_0_-50.2ms.parquet", "fig8_1_-49.8ms.parquet", "fig8_2_100ms.parquet"]
    assert [r[0] for r in res.runs] == ["d3_-50.2ms", "d3_-49.8ms", "d3_100ms"]
    # A length axis is in metres, not "ms"; values alike to 12 digits stay apart by index.
    spec = fig8_spec(tmp_path, '"chair.height_m" = [0.45, 0.4500000000001]')
    res = fig8.run(spec, tmp_path / "b")
    names = sorted(p.name for p in (tmp_path / "b").glob("fig8_[0-9]*.parquet"))
    assert names == ["fig8_0_0.45m.parquet", "fig8_1_0.45m.parquet"]
    assert len({r[0] for r in res.runs}) == 2


def test_fig8_honours_the_specs_model_and_set(tmp_path, capsys, monkeypatch):
    extra = f'model = "{MODELS / "default.toml"}"\n[set]\n"postural.delay_s" = 0.12'
    spec = fig8_spec(tmp_path, '"synergy.3.onset_shift_s" = [0.0]', extra)
    res = fig8.run(spec, tmp_path / "a")
    assert res.model.get("postural.delay_s") == 0.12
    assert res.runs[0][1].get("postural.delay_s") == 0.12
    code, out, err = run_cli(
        ["fig8", str(spec), "--out", str(tmp_path / "c"), "--no-rrd"], capsys, monkeypatch
    )
    assert code == 0 and "λ = 120 ms" in out, err


def digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_extract_refuses_to_overwrite_an_input_trial(tmp_path, capsys, monkeypatch):
    a, b = tmp_path / "A.c3d", tmp_path / "B.c3d"
    a.write_bytes(b"trial A")
    b.write_bytes(b"trial B")
    before = digest(a)
    code, _, err = run_cli(["extract", str(a), str(b), "--out", str(a)], capsys, monkeypatch)
    assert code == 2 and f"--out {a}: it is one of this command's inputs" in err and "--force" in err
    assert digest(a) == before
    link = tmp_path / "link.c3d"
    link.symlink_to(b)  # the same file through a link
    code, _, err = run_cli(["extract", str(a), str(b), "--out", str(link)], capsys, monkeypatch)
    assert code == 2 and "one of this command's inputs" in err


@pytest.fixture(scope="module")
def stored(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sw")
    (d / "s.toml").write_text(
        '[sweep]\nname = "s"\nduration_s = 0.2\n[axes]\n"synergy.3.onset_shift_s" = [-0.05, 0.05]\n'
    )
    sweep.run(d / "s.toml", d / "out", threads=1)
    return d / "out"


def test_record_refuses_to_write_into_a_sweeps_own_files(stored, capsys, monkeypatch):
    part = sweep.part_path(stored, 0)
    before = digest(part)
    for target in (part, stored / "sweep.json", stored / "entries" / "x.rrd"):
        code, _, err = run_cli(["record", str(stored), "--out", str(target)], capsys, monkeypatch)
        assert code == 2 and "inside the sweep folder" in err and "over its own files" in err, err
    assert digest(part) == before and sweep.load(stored).height == 2
    # Beside its files, in the folder it reads, is fine.
    code, _, err = run_cli(["record", str(stored), "--out", str(stored / "rec.rrd")], capsys, monkeypatch)
    assert code == 0, err


def test_other_commands_do_not_write_into_a_sweep_folder(stored, tmp_path, capsys, monkeypatch):
    spec = fig8_spec(tmp_path, '"synergy.3.onset_shift_s" = [0.0]')
    cases = [
        ["fig8", str(spec), "--out", str(stored), "--no-rrd"],
        ["simulate", "--duration", "0.1", "--out", str(stored / "run.parquet")],
        ["sweep", str(spec), "--out", str(stored / "parts" / "nested")],
        ["map", str(tmp_path), "--x", "a", "--out", str(stored / "m.png")],
    ]
    for args in cases:
        code, _, err = run_cli(args, capsys, monkeypatch)
        assert code == 2 and "inside the sweep folder" in err and "Traceback" not in err, (args, err)
    assert sorted(p.name for p in stored.glob("fig8_*")) == []
    # --force writes where it is told.
    code, _, err = run_cli(
        ["simulate", "--duration", "0.1", "--out", str(stored / "run.parquet"), "--force"],
        capsys,
        monkeypatch,
    )
    assert code == 0 and (stored / "run.parquet").is_file(), err


def test_simulate_refuses_its_model_file_as_output(tmp_path, capsys, monkeypatch):
    m = tmp_path / "m.toml"
    m.write_text((MODELS / "default.toml").read_text())
    before = digest(m)
    for opt in ("--out", "--rrd"):
        code, _, err = run_cli(["simulate", "--model", str(m), opt, str(m)], capsys, monkeypatch)
        assert code == 2 and "one of this command's inputs" in err, err
    assert digest(m) == before
