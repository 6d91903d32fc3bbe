"""`synstand subject generate` and `synstand extract` end to end (small and fast)."""

import subprocess
import sys

import pytest
from click.testing import CliRunner

import synstand
from synstand.cli import main


@pytest.fixture(scope="module")
def trials(tmp_path_factory):
    out = tmp_path_factory.mktemp("subject")
    r = CliRunner().invoke(main, ["subject", "generate", "--trials", "3", "--seed", "0", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "synthetic" in r.output and "not the paper's physiology" in r.output
    return out


def test_extract_writes_a_loadable_synergy_file_and_a_summary(trials, tmp_path):
    files = sorted(str(p) for p in trials.glob("trial_*.c3d"))
    out = tmp_path / "syn.toml"
    r = CliRunner().invoke(main, ["extract", *files, "--out", str(out), "--restarts", "2", "--n-max", "5"])
    assert r.exit_code == 0, r.output
    for text in ("R² (uncentred VAF) by N", "chosen N =", "VAF ≥ 90 % rule", "activation order", "S1", "not the paper's physiology"):
        assert text in r.output, text
    model = synstand.Model.default().with_synergies(out)
    assert model.n_synergies >= 1
    assert "synthetic_inputs = true" in out.read_text()


def test_extract_is_reproducible(trials, tmp_path):
    files = sorted(str(p) for p in trials.glob("trial_*.c3d"))
    texts = []
    for k in range(2):
        out = tmp_path / f"s{k}.toml"
        r = CliRunner().invoke(main, ["extract", *files, "--out", str(out), "--restarts", "2", "--n-max", "4", "--seed", "3"])
        assert r.exit_code == 0, r.output
        texts.append(out.read_text())
    assert texts[0] == texts[1]


def test_malformed_input_is_one_line_error_without_traceback(tmp_path):
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"not a c3d")
    p = subprocess.run([sys.executable, "-m", "synstand", "extract", str(bad), "--out", str(tmp_path / "x.toml")],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert "error: bad.c3d: not a readable C3D file" in p.stderr
    assert "Traceback" not in p.stderr


def test_subject_synergies_regenerates_byte_identical_files(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"r{k}.toml"
        r = CliRunner().invoke(main, ["subject", "synergies", "--trials", "2", "--restarts", "2", "--seed", "1", "--out", str(out)])
        assert r.exit_code == 0, r.output
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    assert b'command = "synstand subject synergies --trials 2 --seed 1 --restarts 2"' in outs[0]
