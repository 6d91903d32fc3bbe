"""`synstand reproduce --quick`: the report, its claim table recomputed from the saved outputs,
the figures."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import synstand
from synstand.data import extract
from synstand.study import claims, metrics, reproduce

pytestmark = pytest.mark.slow  # the module fixtures generate and extract a subject (≥ 10 s)

D3 = metrics.D3_S


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    from synstand.cli import main

    d = tmp_path_factory.mktemp("reproduce")
    res = CliRunner().invoke(main, ["reproduce", "--quick", "--out", str(d)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "claims" in res.output
    return d


def _split(line: str) -> list[str]:
    cells = re.split(r"(?<!\\)\|", line.strip())[1:-1]
    return [c.strip().replace("\\|", "|") for c in cells]


def table(out: Path) -> dict[str, dict[str, str]]:
    """The claim table of report.md: claim text → {paper, extracted, extracted_holds, nominal,
    nominal_holds, criterion}."""
    text = (out / "report.md").read_text()
    body = text.split("## Claims", 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in body.splitlines() if ln.startswith("|")]
    head = _split(lines[0])
    assert head[0].startswith("claim") and head[3] == "holds" and head[5] == "holds"
    rows = {}
    for ln in lines[2:]:
        c = _split(ln)
        assert len(c) == 7, ln
        rows[c[0]] = dict(
            paper=c[1],
            extracted=c[2],
            extracted_holds=c[3].strip("*"),
            nominal=c[4],
            nominal_holds=c[5].strip("*"),
            criterion=c[6],
        )
    return rows


def row(out: Path, key: str) -> dict[str, str]:
    claims = json.loads((out / "claims.json").read_text())
    claim = next(r["claim"] for r in claims if r["key"] == key)
    return table(out)[claim]


def floats(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+\.\d+", text)]


def test_report_has_the_claim_table(out):
    t = table(out)
    claims = json.loads((out / "claims.json").read_text())
    assert len(t) == len(claims) >= 15
    for r in t.values():
        assert r["extracted_holds"] in ("yes", "no", "n/a") and r["nominal_holds"] in ("yes", "no", "n/a")
    text = (out / "report.md").read_text()
    assert "synthetic" in text.lower() and "not a validation" in text
    # Both sets are simulated and reported, with the nominal run's outcome per δ3.
    for key in ("extracted", "nominal"):
        assert f"Simulations with the {metrics.SET_TITLES[key]}" in text


def test_r2_rows_equal_a_fresh_extraction_of_the_saved_activations(out):
    z = np.load(out / "extraction.npz")
    a = extract.extract(
        z["activations"],
        n_range=[int(n) for n in z["n_range"]],
        restarts=int(z["restarts"]),
        seed=int(z["seed"]),
        t=z["t_rel"],
        muscle_scale=str(z["muscle_scale"]),
    )
    r = row(out, "r2_rises")
    got = dict((int(n), float(v)) for n, v in re.findall(r"N=(\d+): (\d\.\d+)", r["extracted"]))
    assert got == {n: round(float(v.mean()), 4) for n, v in a.r2.items()}
    rising = (
        all(a.r2[k].mean() < a.r2[k + 1].mean() for k in (1, 2, 3)) and a.r2[5].mean() - a.r2[4].mean() < 0.01
    )
    assert r["extracted_holds"] == ("yes" if rising else "no")
    assert row(out, "r2_four")["extracted"].startswith(f"R²(4) = {a.r2[4].mean():.2%}")
    n = row(out, "n_chosen")
    assert n["extracted"].startswith(f"N = {a.n}")
    assert n["extracted_holds"] == ("yes" if a.n == 4 else "no")
    assert n["nominal_holds"] == "n/a"


def test_order_and_roles_come_from_the_synergy_files(out):
    for key, model in (
        ("extracted", synstand.Model.default().with_synergies(out / "synergies.toml")),
        ("nominal", synstand.Model.default()),
    ):
        syn = model.synergies()
        onsets = [s["trapezoid"][0] for s in syn]
        r = row(out, "order")
        assert floats(r[key])[: len(onsets)] == pytest.approx([round(x, 3) for x in onsets], abs=1e-9)
        assert r[f"{key}_holds"] == ("yes" if onsets == sorted(onsets) and len(set(onsets)) == 4 else "no")
        w = np.stack([np.asarray(s["weights"]) for s in syn], axis=1)
        w = w / w.max(axis=0)
        names = list(synstand.MUSCLE_NAMES)
        if w.shape[1] < len(metrics.PAPER_ROLES):  # fewer synergies than the paper's roles
            assert row(out, "roles")[f"{key}_holds"] == "no"
            assert f"only {w.shape[1]} synergies" in row(out, "roles")[key]
            continue
        ok = all(w[names.index(m), j - 1] >= 0.5 for j, ms in metrics.PAPER_ROLES.items() for m in ms)
        assert row(out, "roles")[f"{key}_holds"] == ("yes" if ok else "no")
        assert f"RA {w[names.index('RA'), 0]:.2f}" in row(out, "roles")[key]


def test_simulation_rows_equal_a_fresh_simulation(out):
    models = {
        "extracted": synstand.Model.default().with_synergies(out / "synergies.toml"),
        "nominal": synstand.Model.default(),
    }
    for key, m in models.items():
        res = {d: synstand.simulate(m, onset_shifts_s={3: d}, duration_s=3.0) for d in D3}
        o = res[0.0].outcome
        share = row(out, "torque_share")
        assert share[key].startswith(
            f"feedback {o.metrics['feedback_torque_share']:.1%} (postural "
            f"{o.metrics['postural_torque_share']:.1%}, "
            f"impedance {o.metrics['impedance_torque_share']:.1%})"
        )
        assert share[f"{key}_holds"] == ("yes" if o.metrics["feedback_torque_share"] < 0.5 else "no")
        # Fig. 8 rows: labels and strategies per δ3.
        others = row(out, "others")[key]
        for d in D3[1:]:
            assert f"{int(round(d * 1000)):+d}: {res[d].outcome.label}" in others
        assert row(out, "others")[f"{key}_holds"] == (
            "yes" if all(res[d].outcome.label == "stood_up" for d in D3[1:]) else "no"
        )
        assert row(out, "m100_fails")[f"{key}_holds"] == (
            "yes" if res[-0.1].outcome.label != "stood_up" else "no"
        )
        assert row(out, "m100_fails")[key].startswith(res[-0.1].outcome.label)
        m50, p50 = res[-0.05].outcome, res[0.05].outcome
        assert f"strategy {m50.strategy}" in row(out, "m50")[key]
        assert row(out, "m50")[f"{key}_holds"] == (
            "yes" if (m50.label, m50.strategy) == ("stood_up", "momentum") else "no"
        )
        assert row(out, "p50")[f"{key}_holds"] == (
            "yes" if (p50.label, p50.strategy) == ("stood_up", "stabilisation") else "no"
        )
        xs = [res[d].outcome.metrics["com_x_at_lift_off_m"] for d in D3]
        assert floats(row(out, "liftoff_x")[key].split("lift-off", 1)[1])[:5] == pytest.approx(
            [round(x, 3) for x in xs], abs=1e-9
        )


def test_angle_and_force_rows_equal_the_saved_trajectories(out):
    tr = np.load(out / "trials_aligned.npz")
    bw = sum(s.mass_kg for s in synstand.Model.default().segments) * 9.81
    for key in ("extracted", "nominal"):
        z = np.load(out / "runs" / f"{key}_d3_0ms.npz")
        d = z["q"] - z["reference_q"]
        rms = np.degrees(np.sqrt((d**2).mean(axis=0)))
        r = row(out, "angles")
        assert floats(r[key])[:4] == pytest.approx([round(x, 2) for x in rms], abs=1e-9)
        assert r[f"{key}_holds"] == ("yes" if rms.max() <= metrics.ANGLE_RMS_MAX_DEG else "no")
        # Hip (chair) and foot (floor) vertical force vs the trials' mean plates, on the plates' grid.
        t, ts = z["t"], tr["t_sim"]
        sel = (ts >= t[0]) & (ts <= t[-1])
        up_chair = np.sqrt(
            np.mean((np.interp(ts[sel], t, z["force_chair"][:, 1]) - tr["seat_mean"][sel, 1]) ** 2)
        )
        up_floor = np.sqrt(
            np.mean((np.interp(ts[sel], t, z["force_floor"][:, 1]) - tr["feet_mean"][sel, 1]) ** 2)
        )
        f = row(out, "forces")[key]
        assert f"hip (chair) up {up_chair:.0f} N" in f and f"foot (floor) up {up_floor:.0f} N" in f
        if max(up_chair, up_floor) > metrics.FORCE_RMS_MAX_BW * bw * 1.01:
            assert row(out, "forces")[f"{key}_holds"] == "no"


def test_claims_are_computed_from_the_summary_not_written_in(out):
    s = json.loads((out / "results.json").read_text())
    base = {r["key"]: r for r in claims.claims(s)}
    assert base == {r["key"]: r for r in json.loads((out / "claims.json").read_text())}
    t = copy.deepcopy(s)
    t["extraction"]["r2_mean"]["4"] = 0.90
    t["extraction"]["n_chosen"] = 4 if s["extraction"]["n_chosen"] != 4 else 5
    run = t["sets"]["nominal"]["runs"]["d3_-50ms"]
    flipped = "momentum" if run["strategy"] != "momentum" else "stabilisation"
    run.update(label="stood_up", strategy=flipped)
    t["sets"]["nominal"]["runs"]["d3_-100ms"]["metrics"]["max_com_height_m"] = 0.5
    changed = {r["key"]: r for r in claims.claims(t)}
    assert (
        changed["r2_four"]["extracted"]["holds"] == "no"
        and "90.00%" in changed["r2_four"]["extracted"]["text"]
    )
    assert changed["n_chosen"]["extracted"]["holds"] != base["n_chosen"]["extracted"]["holds"]
    assert changed["m50"]["nominal"]["holds"] == ("yes" if flipped == "momentum" else "no")
    assert (
        changed["m100_eta"]["nominal"]["holds"] == "yes"
        and "0.500 m" in changed["m100_eta"]["nominal"]["text"]
    )


def test_figures_exist_and_are_not_trivial(out):
    import matplotlib.image as mpimg

    text = (out / "report.md").read_text()
    names = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert len(names) == 9  # Fig. 4, 5, 6–8 for both sets, and the δ3 bands (boundaries)
    assert "ensemble_bands.png" in names and "## Fig. 8 as a prediction" in text
    for n in names:
        p = out / n
        assert p.is_file() and p.stat().st_size > 20_000, n
        img = mpimg.imread(p)[..., :3]
        assert img.shape[0] >= 400 and img.shape[1] >= 500, n
        assert img.std() > 0.05, n  # not one colour
        assert len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50, n


def test_recordings_written(out):
    s = json.loads((out / "results.json").read_text())
    try:
        import synstand.viz.record  # noqa: F401
    except Exception:
        assert "recording_error" in s
        return
    for name in ("paper_fig8.rrd", "paper_fig8_extracted.rrd"):
        assert (out / name).stat().st_size > 10_000
    assert s["recordings"] == {"nominal": "paper_fig8.rrd", "extracted": "paper_fig8_extracted.rrd"}


def test_given_trials_folder(out, tmp_path):
    rep = reproduce.run(
        tmp_path / "own", trials_dir=out / "trials", quick=True, record=False, motor_noise_draws=6
    )
    assert rep.summary["trials_source"].startswith("5 C3D trials from")
    # motor noise, asked for with --quick: both sets, three modes, every draw counted once
    noise = rep.summary["motor_noise"]
    assert set(noise) == {"nominal", "extracted"}
    for rows in noise.values():
        assert [r["mode"] for r in rows] == ["amplitude and onset", "amplitude only", "onset only"]
        assert all(sum(r["counts"].values()) == 6 for r in rows)
    assert "## Motor noise" in (tmp_path / "own" / "report.md").read_text()
    assert json.loads((out / "results.json").read_text())["motor_noise"] == {}  # off by default with --quick
    assert rep.summary["synthetic"]  # the reference subject's files say so in their metadata
    assert (tmp_path / "own" / "report.md").is_file() and not (tmp_path / "own" / "trials").exists()
    # Same trials, same seed: the same extraction as the run that generated them.
    a, b = json.loads((out / "results.json").read_text()), rep.summary
    assert a["extraction"]["r2_mean"] == b["extraction"]["r2_mean"]


def test_empty_trials_folder_is_a_clear_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no C3D trials"):
        reproduce.run(tmp_path / "o", trials_dir=tmp_path / "empty", quick=True)


def test_sweep_engine_cross_check_and_trapezoid_diagnostic(out):
    s = json.loads((out / "results.json").read_text())
    sc = s["sweep_check"]
    if sc["ran"]:
        assert sc["points"] == len(D3) and sc["agrees"], sc
        assert (out / sc["dir"] / "sweep.json").is_file()
    sw = s["swap_diagnostic"]
    assert sorted(sw) == [f"S{j + 1}" for j in range(s["sets"]["extracted"]["n_synergies"])]
    text = (out / "report.md").read_text()
    assert "Which trapezoid matters" in text
    last = f"S{s['sets']['extracted']['n_synergies']}"
    m = synstand.Model.default().with_synergies(out / "diagnostic" / f"extracted_{last}_sampled.toml")
    # The diagnostic's own horizon (a label decided after it, e.g. an exit at 3.06 s, differs).
    again = synstand.simulate(m, onset_shifts_s={3: 0.0}, duration_s=metrics.DURATION_S, record=False)
    assert sw[last]["d3_0ms"] == again.outcome.label


def test_model_variant(out, tmp_path):
    variant = synstand.model.MODELS_DIR / "reference_impedance.toml"
    m = synstand.Model.from_toml(variant)
    rep = reproduce.run(
        tmp_path / "v", trials_dir=out / "trials", quick=True, record=False, model_path=variant
    )
    assert rep.summary["model"] == m.name and rep.summary["impedance_form"] == "reference"
    assert rep.summary["sets"]["nominal"]["onsets_s"] == pytest.approx(metrics.synergy_onsets_s(m))
    label = synstand.simulate(m, onset_shifts_s={3: 0.0}, record=False).outcome.label
    assert rep.summary["sets"]["nominal"]["runs"]["d3_0ms"]["label"] == label
    assert f"from `{variant}`" in (tmp_path / "v" / "report.md").read_text()
