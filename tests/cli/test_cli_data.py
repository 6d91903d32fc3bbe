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
    for text in (
        "R² (uncentred VAF) by N",
        "chosen N =",
        "VAF ≥ 90 % rule",
        "activation order",
        "S1",
        "not the paper's physiology",
    ):
        assert text in r.output, text
    model = synstand.Model.default().with_synergies(out)
    assert model.n_synergies >= 1
    assert "synthetic_inputs = true" in out.read_text()


def test_extract_is_reproducible(trials, tmp_path):
    files = sorted(str(p) for p in trials.glob("trial_*.c3d"))
    texts = []
    for k in range(2):
        out = tmp_path / f"s{k}.toml"
        r = CliRunner().invoke(
            main, ["extract", *files, "--out", str(out), "--restarts", "2", "--n-max", "4", "--seed", "3"]
        )
        assert r.exit_code == 0, r.output
        texts.append(out.read_text())
    assert texts[0] == texts[1]


def test_malformed_input_is_one_line_error_without_traceback(tmp_path):
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"not a c3d")
    p = subprocess.run(
        [sys.executable, "-m", "synstand", "extract", str(bad), "--out", str(tmp_path / "x.toml")],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2
    assert "error: bad.c3d: not a readable C3D file" in p.stderr
    assert "Traceback" not in p.stderr


def test_subject_synergies_regenerates_byte_identical_files(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"r{k}.toml"
        r = CliRunner().invoke(
            main,
            ["subject", "synergies", "--trials", "2", "--restarts", "2", "--seed", "1", "--out", str(out)],
        )
        assert r.exit_code == 0, r.output
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    assert b'command = "synstand subject synergies --trials 2 --seed 1 --restarts 2"' in outs[0]


@pytest.mark.slow
def test_a_labs_own_labels_go_through_the_same_command(trials, tmp_path):
    """The same trials relabelled as a lab would have them (other labels, forward = −Y, plate force
    channels with the opposite sign, EMG channel subset order changed) give the same synergies."""
    from synstand.data import c3d as sio
    from synstand.data.synergy_file import read_synergy_toml

    base = sio.load_mapping(trials / "mapping.toml")
    lab = {
        "markers": {
            "ankle": "R_ANK",
            "knee": "R_KNE",
            "hip": "R_GTR",
            "lumbar": "L5S1",
            "shoulder": "R_ACR",
            "head": "VERTEX",
        },
        "axes": {"forward": "-y", "up": "+z"},
        "emg": {m: f"Sensor {k + 1}: {m.lower()}" for k, m in enumerate(reversed(list(base["emg"])))},
        "plates": {
            "seat": {"forward": {"label": "FP2.Fy", "scale": -1.0}, "up": {"label": "FP2.Fz", "scale": -1.0}},
            "feet": {"forward": {"label": "FP1.Fy", "scale": -1.0}, "up": {"label": "FP1.Fz", "scale": -1.0}},
        },
        "rates": {"markers_hz": 200.0, "analog_hz": 1000.0},
        "gaps": {"max_fill_s": 0.05},
        "mvc": dict(base["mvc"]),
    }
    labdir = tmp_path / "lab"
    labdir.mkdir()
    sio.write_mapping(tmp_path / "lab_mapping.toml", lab)
    files = sorted(trials.glob("trial_*.c3d"))
    for f in files:
        sio.write_trial(labdir / f.name, sio.read_trial(f, base), lab)
    out_a, out_b = tmp_path / "a.toml", tmp_path / "b.toml"
    args = ["--restarts", "2", "--n-max", "4", "--seed", "0"]
    ra = CliRunner().invoke(main, ["extract", *map(str, files), "--out", str(out_a), *args])
    rb = CliRunner().invoke(
        main,
        [
            "extract",
            *map(str, sorted(labdir.glob("*.c3d"))),
            "--out",
            str(out_b),
            "--mapping",
            str(tmp_path / "lab_mapping.toml"),
            *args,
        ],
    )
    assert ra.exit_code == 0 and rb.exit_code == 0, rb.output
    a, b = read_synergy_toml(out_a), read_synergy_toml(out_b)
    assert a["W"].shape == b["W"].shape
    assert abs(a["W"] - b["W"]).max() < 1e-6


def test_calibrate_passes_feasible_restarts_to_the_rule(tmp_path, monkeypatch) -> None:
    """`--feasible-restarts N` reaches the rule's settings (H36), and the bar's total becomes what
    the searches took; out of its range it is a usage error (exit 2)."""
    from synstand.study import calibrate as rule

    seen = {}

    def fake(model, settings, threads, checkpoint, progress):  # type: ignore[no-untyped-def]
        seen["settings"] = settings
        progress(5, rule.total_generations(settings), 1.0)
        return rule.Result(values=model_values(model), cost=1.0, generation=0, genes=[], seed=0)

    def model_values(model):  # type: ignore[no-untyped-def]
        return rule.Genome(model).values(rule.np.zeros(rule.Genome(model).dim))

    monkeypatch.setattr(rule, "calibrate", fake)
    out = tmp_path / "cal.toml"
    r = CliRunner().invoke(
        main, ["calibrate", "--feasible-restarts", "9", "--generations", "2", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    assert seen["settings"].feasible_restarts == 9 and out.exists()
    r = CliRunner().invoke(main, ["calibrate", "--feasible-restarts", "101", "--out", str(out)])
    assert r.exit_code == 2 and "--feasible-restarts" in r.output


def test_subject_generate_closed_loop_trials(tmp_path):
    out = tmp_path / "sim"
    r = CliRunner().invoke(
        main,
        ["subject", "generate", "--trials", "2", "--seed", "1", "--motion", "simulated", "--out", str(out)],
    )
    assert r.exit_code == 0, r.output
    assert "closed-loop trials:" in r.output and "stood and stayed up" in r.output
    assert "all trials are built on it" not in r.output  # the reference motion's table is not theirs
    assert len(list(out.glob("trial_*.c3d"))) == 2
    assert 'motion = "simulated"' in (out / "ground_truth_synergies.toml").read_text()
    bad = CliRunner().invoke(
        main, ["subject", "generate", "--motion", "replayed", "--out", str(tmp_path / "x")]
    )
    assert bad.exit_code == 2 and "'replayed' is not one of 'reference', 'simulated'" in bad.output


def test_extract_with_the_postural_replay_subtracts_more_torque(trials, tmp_path):
    files = sorted(str(p) for p in trials.glob("trial_*.c3d"))
    texts = {}
    for flag in ([], ["--postural-replay"]):
        out = tmp_path / f"s{len(flag)}.toml"
        r = CliRunner().invoke(
            main, ["extract", *files, "--out", str(out), "--restarts", "1", "--n-max", "3", *flag]
        )
        assert r.exit_code == 0, r.output
        texts[len(flag)] = out.read_text()
    assert "closed_loop_torque_subtracted = false" in texts[0]  # the default model: no impedance
    assert "closed_loop_torque_subtracted = true" in texts[1]
