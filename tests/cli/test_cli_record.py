"""`synstand simulate / record / view`: recordings from the command line, sweep selections, and
the viewer's error cases (one line, non-zero exit, no traceback)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun")
pl = pytest.importorskip("polars")
from rerun.chunk import RrdReader  # noqa: E402

import synstand  # noqa: E402
from synstand.viz import record  # noqa: E402
from tests.cli_runner import run_cli  # noqa: E402


def entities(path: Path) -> dict[str, list]:
    """{entity path: [record batches]} read with Rerun's reader."""
    out: dict[str, list] = {}
    for ch in RrdReader(path).stream():
        out.setdefault(ch.entity_path, []).append(ch)
    return out


def last_scalar(chunks) -> float:
    vals = []
    for ch in chunks:
        if ch.is_static:
            continue
        rb = ch.to_record_batch()
        t = rb.column("sim_time").cast("int64").to_pylist()
        v = rb.column("Scalars:scalars").to_pylist()
        vals += list(zip(t, v))
    return max(vals)[1][0]


def static_value(chunks, component: str):
    for ch in chunks:
        if ch.is_static:
            rb = ch.to_record_batch()
            if component in rb.schema.names:
                return rb.column(component).to_pylist()[-1]
    raise KeyError(component)


# ---- view: validation before the viewer ---------------------------------------------------


@pytest.fixture(scope="module")
def good_rrd(tmp_path_factory):
    m = synstand.Model.default()
    p = tmp_path_factory.mktemp("view") / "good.rrd"
    return record.write_run(p, m, synstand.simulate(m, duration_s=0.5))


def test_view_check_lists_a_good_file(good_rrd, capsys, monkeypatch):
    code, out, err = run_cli(["view", str(good_rrd), "--check"], capsys, monkeypatch)
    assert code == 0, err
    assert "/world/body" in out and "/outcome" in out


@pytest.mark.parametrize("case", ["missing", "empty", "garbage", "truncated", "directory"])
def test_view_bad_files_give_one_line_errors(case, good_rrd, tmp_path, capsys, monkeypatch):
    p = tmp_path / f"{case}.rrd"
    if case == "empty":
        p.write_bytes(b"")
    elif case == "garbage":
        p.write_bytes(np.random.default_rng(0).bytes(4096))
    elif case == "truncated":
        p.write_bytes(good_rrd.read_bytes()[: good_rrd.stat().st_size // 3])
    elif case == "directory":
        p.mkdir()
    # without --check: the file must be rejected before any viewer is started
    code, out, err = run_cli(["view", str(p)], capsys, monkeypatch)
    assert code != 0
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and str(p) in lines[0], err
    assert "Traceback" not in err


def test_view_error_end_to_end_has_no_traceback(tmp_path):
    p = tmp_path / "empty.rrd"
    p.write_bytes(b"")
    r = subprocess.run(
        [sys.executable, "-m", "synstand", "view", str(p)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode != 0
    assert r.stderr.strip() == f"error: {p}: empty file, not a Rerun recording"


# ---- simulate ------------------------------------------------------------------------------


def test_simulate_writes_recording_and_parquet(tmp_path, capsys, monkeypatch):
    rrd, pq = tmp_path / "run.rrd", tmp_path / "traj.parquet"
    code, out, err = run_cli(
        [
            "simulate",
            "--set",
            "chair.height_m=0.5",
            "--shift",
            "3=-0.05",
            "--scale",
            "S2=1.1",
            "--duration",
            "1.0",
            "--rrd",
            str(rrd),
            "--out",
            str(pq),
        ],
        capsys,
        monkeypatch,
    )
    assert code == 0, err
    m = synstand.Model.default().replace({"chair.height_m": 0.5})
    res = synstand.simulate(m, onset_shifts_s={3: -0.05}, amplitude_scales={2: 1.1}, duration_s=1.0)
    assert f"label     {res.outcome.label}" in out and f"strategy  {res.outcome.strategy}" in out
    df = pl.read_parquet(pq)
    assert df.height == 1001 and df["com_y"][-1] == res.trajectory.com[-1, 1]
    e = entities(rrd)
    assert last_scalar(e["/com/y"]) == res.trajectory.com[-1, 1]
    assert static_value(e["/world/chair"], "LineStrips2D:strips")[0][0][1] == pytest.approx(0.5)


def test_simulate_says_why_and_when_the_run_ended(capsys, monkeypatch):
    """A run that ends early says so: δ3 = +13 ms stands, falls, and ends where its knee lands
    against the chair (engine 0.16); the one at the horizon says horizon."""
    code, out, err = run_cli(["simulate", "--shift", "3=0.013"], capsys, monkeypatch)
    assert code == 0, err
    o = synstand.simulate(synstand.Model.default(), onset_shifts_s={3: 0.013}, record=False).outcome
    assert o.stop_reason == "fallen_onto_chair"
    assert f"ended     fallen_onto_chair at {o.metrics['end_time_s']:.3f} s" in out
    code, out, err = run_cli(["simulate", "--duration", "1.0"], capsys, monkeypatch)
    assert code == 0 and "ended     horizon at 1.000 s" in out, (out, err)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "chair.height_m=abc"], "takes a number"),
        (["--set", "no.such.parameter=1"], "no.such.parameter"),
        (["--set", "chair.height_m"], "KEY=VALUE"),
        (["--shift", "9=0.1"], "synergy 9"),
        (["--shift", "x=0.1"], "synergy number"),
        (["--scale", "2=big"], "not a number"),
    ],
)
def test_simulate_bad_options(args, message, capsys, monkeypatch):
    code, out, err = run_cli(["simulate", "--duration", "0.1", *args], capsys, monkeypatch)
    assert code != 0 and message in err and "Traceback" not in err


# ---- record DIR --where: a sweep's selection -------------------------------------------------

SHIFTS = (-0.10, 0.0, 0.10)
HEIGHTS = (0.50, 0.555)


@pytest.fixture(scope="module")
def handmade_sweep(tmp_path_factory):
    """A sweep directory as the sweep engine lays it out, written here with polars."""
    d = tmp_path_factory.mktemp("sweep")
    base = synstand.Model.default()
    rows = []
    for i, (s, h) in enumerate((s, h) for s in SHIFTS for h in HEIGHTS):
        m = base.replace({"synergy.3.onset_shift_s": s, "chair.height_m": h})
        o = synstand.simulate(m, duration_s=1.0, record=False).outcome
        rows.append(
            {
                "point_index": i,
                "synergy.3.onset_shift_s": s,
                "chair.height_m": h,
                "label": o.label,
                "strategy": o.strategy,
                "stays_up": o.stays_up,
                **o.metrics,
                "run_id": f"id{i}",
            }
        )
    (d / "parts").mkdir()
    pl.DataFrame(rows).write_parquet(d / "parts" / "part-000000.parquet")
    (d / "parts" / ".part-000001.parquet.tmp").write_bytes(b"partial")  # an in-flight part: ignored
    (d / "spec.toml").write_text(
        '[sweep]\nname = "handmade"\nduration_s = 1.0\n[axes]\n'
        '"synergy.3.onset_shift_s" = [-0.10, 0.0, 0.10]\n"chair.height_m" = [0.50, 0.555]\n'
    )
    return d, pl.DataFrame(rows)


def test_record_where_resimulates_the_selected_rows(handmade_sweep, tmp_path, capsys, monkeypatch):
    d, df = handmade_sweep
    out = tmp_path / "sel.rrd"
    code, so, err = run_cli(
        ["record", str(d), "--where", '"chair.height_m" > 0.52', "--out", str(out)], capsys, monkeypatch
    )
    assert code == 0, err
    assert "recorded 3 run(s)" in so
    e = entities(out)
    runs = sorted({p.split("/")[2] for p in e if p.startswith("/runs/")})
    assert [r[:6] for r in runs] == ["p0001_", "p0003_", "p0005_"]
    sel = df.filter(pl.col("chair.height_m") > 0.52).sort("point_index")
    for r, row in zip(runs, sel.iter_rows(named=True)):
        assert f"/runs/{r}/world/body" in e and f"/runs/{r}/synergies/3" in e
        # re-simulated from the row's parameters: the stored final CoM height comes back
        assert last_scalar(e[f"/runs/{r}/com/y"]) == pytest.approx(row["final_com_y_m"], abs=1e-12)
        assert static_value(e[f"/runs/{r}/world/chair"], "LineStrips2D:strips")[0][0][1] == pytest.approx(
            0.555
        )
    # the strategy map: every sweep point, the selected ones ringed
    assert len(static_value(e["/sweep/strategy_map/points"], "Points2D:positions")) == 6
    assert len(static_value(e["/sweep/strategy_map/selected"], "Points2D:positions")) == 3
    labels = static_value(e["/sweep/strategy_map/points"], "Points2D:labels")
    assert all("synergy.3.onset_shift_s=" in t and "chair.height_m=" in t for t in labels)


def test_record_limit_caps_with_a_message(handmade_sweep, tmp_path, capsys, monkeypatch):
    d, _ = handmade_sweep
    out = tmp_path / "cap.rrd"
    code, so, err = run_cli(
        ["record", str(d), "--where", '"synergy.3.onset_shift_s" >= 0', "--out", str(out), "--limit", "2"],
        capsys,
        monkeypatch,
    )
    assert code == 0, err
    assert "4 rows match; recorded the first 2" in err
    assert len({p.split("/")[2] for p in entities(out) if p.startswith("/runs/")}) == 2


@pytest.mark.parametrize(
    "where, message",
    [
        ('"no_such_column" > 1', "no_such_column"),
        ('"chair.height_m" >', "--where"),
        ('"chair.height_m" > 9', "no sweep row matches"),
        ("__import__('os').system('true')", "--where"),
    ],
)
def test_record_bad_where(handmade_sweep, tmp_path, where, message, capsys, monkeypatch):
    d, _ = handmade_sweep
    code, so, err = run_cli(
        ["record", str(d), "--where", where, "--out", str(tmp_path / "x.rrd")], capsys, monkeypatch
    )
    assert code != 0 and message in err and "Traceback" not in err
    assert not (tmp_path / "x.rrd").exists()


def test_record_not_a_sweep(tmp_path, capsys, monkeypatch):
    code, _, err = run_cli(
        ["record", str(tmp_path), "--where", "1 = 1", "--out", str(tmp_path / "x.rrd")], capsys, monkeypatch
    )
    assert code != 0 and "no sweep results" in err


def test_record_real_sweep_directory(tmp_path, capsys, monkeypatch):
    sweep = pytest.importorskip("synstand.sweep")
    spec = tmp_path / "tiny.toml"
    spec.write_text(
        '[sweep]\nname = "tiny"\nduration_s = 1.0\n[axes]\n"synergy.3.onset_shift_s" = [-0.05, 0.05]\n'
    )
    d = tmp_path / "out"
    sweep.run(spec, d, threads=1)
    stored = sweep.load(d).sort("point_index")
    out = tmp_path / "tiny.rrd"
    code, so, err = run_cli(
        ["record", str(d), "--where", '"synergy.3.onset_shift_s" > 0', "--out", str(out)], capsys, monkeypatch
    )
    assert code == 0, err
    e = entities(out)
    runs = sorted({p.split("/")[2] for p in e if p.startswith("/runs/")})
    assert len(runs) == 1 and runs[0].startswith("p0001_")
    assert last_scalar(e[f"/runs/{runs[0]}/com/y"]) == pytest.approx(stored["final_com_y_m"][1], abs=1e-12)
    r = subprocess.run(
        [str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    # the stored label is an Enum column: text comparison works in the condition
    lab = stored["label"][1]
    cond = f"label = '{lab}' AND \"synergy.3.onset_shift_s\" > 0"
    code, so, err = run_cli(
        ["record", str(d), "--where", cond, "--out", str(tmp_path / "lab.rrd")], capsys, monkeypatch
    )
    assert code == 0 and "recorded 1 run(s)" in so, err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the display check is for Linux")
def test_view_without_a_display_says_what_to_do(good_rrd, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    code, _, err = run_cli(["view", str(good_rrd)], capsys, monkeypatch)
    assert code != 0 and "no display" in err and "--web" in err
