"""Sweep engine: determinism (threads, chunking), resume after interruption, rows equal
single simulations, trajectories, random designs. Small grids and short runs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import polars as pl
import pytest

import synstand
from synstand import sweep
from synstand.sweep import store

SPEC = """
[sweep]
name = "det"
duration_s = 1.2
[axes]
"synergy.3.onset_shift_s" = [-0.10, 0.0, 0.10]
"synergy.2.amplitude_scale" = { start = 0.8, stop = 1.2, num = 5 }
[trajectories]
points = [0, 7, 14]
stride = 25
"""


def write_spec(tmp: Path, text: str = SPEC, name: str = "spec.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def bits(df: pl.DataFrame) -> dict[str, list]:
    """Every column, floats as their raw 64-bit patterns (NaN-safe, bitwise)."""
    out = {}
    for c in df.columns:
        s = df[c]
        if s.dtype == pl.Float64:
            out[c] = s.to_numpy().view(np.uint64).tolist()
        else:
            out[c] = s.cast(pl.String).to_list()
    return out


def without_chunk(df: pl.DataFrame) -> pl.DataFrame:
    return df.drop("chunk")


def test_thread_count_and_chunk_size_do_not_change_results(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    runs = {}
    for threads, chunk in [(1, 15), (2, 4), (2, 1), (1, 7)]:
        out = tmp_path / f"t{threads}_c{chunk}"
        r = sweep.run(spec, out, threads=threads, chunk_size=chunk)
        assert r.points_run == 15 and r.n_chunks == -(-15 // chunk)
        runs[(threads, chunk)] = sweep.load(out)
    ref = bits(without_chunk(runs[(1, 15)]))
    assert runs[(1, 15)]["point_index"].to_list() == list(range(15))
    for key, df in runs.items():
        assert bits(without_chunk(df)) == ref, key
    # The grid is the cartesian product, last axis fastest.
    df = runs[(1, 15)]
    assert df["synergy.3.onset_shift_s"].to_list() == [-0.1] * 5 + [0.0] * 5 + [0.1] * 5
    assert df["synergy.2.amplitude_scale"].to_list()[:5] == [0.8, 0.9, 1.0, 1.1, 1.2]
    # Trajectories too.
    t1 = sweep.load_trajectories(tmp_path / "t1_c15")
    t2 = sweep.load_trajectories(tmp_path / "t2_c1")
    assert bits(t1) == bits(t2)


def test_rows_equal_individual_simulate_calls(tmp_path: Path) -> None:
    out = tmp_path / "o"
    sweep.run(write_spec(tmp_path), out, threads=2, chunk_size=4)
    df = sweep.load(out)
    base = synstand.Model.default()
    for row in df.iter_rows(named=True):
        m = base.replace(
            {
                "synergy.3.onset_shift_s": row["synergy.3.onset_shift_s"],
                "synergy.2.amplitude_scale": row["synergy.2.amplitude_scale"],
            }
        )
        r = synstand.simulate(m, duration_s=1.2, record=False)
        o = r.outcome
        assert (row["label"], row["strategy"], row["stays_up"], row["fall_direction"]) == (
            o.label,
            o.strategy,
            o.stays_up,
            o.fall_direction,
        )
        for name in synstand.METRIC_NAMES:
            assert np.float64(row[name]).view(np.uint64) == np.float64(o.metrics[name]).view(np.uint64), name
    # The stored point models reproduce the rows too.
    m7 = sweep.point_model(out, 7)
    o7 = synstand.simulate(m7, duration_s=1.2, record=False).outcome
    row7 = df.filter(pl.col("point_index") == 7).row(0, named=True)
    assert m7.get("synergy.3.onset_shift_s") == row7["synergy.3.onset_shift_s"]
    assert np.float64(o7.metrics["max_com_height_m"]).view(np.uint64) == np.float64(
        row7["max_com_height_m"]
    ).view(np.uint64)
    assert sweep.base_model(out).get("synergy.3.onset_shift_s") == 0.0
    # Same parameters, same run id; different parameters, different ids.
    assert df["run_id"].n_unique() == df.height
    assert all(len(x) == 64 for x in df["run_id"])


def test_run_ids_are_stable_across_sweeps(tmp_path: Path) -> None:
    a = tmp_path / "a"
    sweep.run(write_spec(tmp_path), a, threads=1)
    other = (
        SPEC.split("[trajectories]")[0]
        .replace('"synergy.3.onset_shift_s" = [-0.10, 0.0, 0.10]', '"synergy.3.onset_shift_s" = [0.0]')
        .replace('name = "det"', 'name = "other"')
    )
    b = tmp_path / "b"
    sweep.run(write_spec(tmp_path, other, "other.toml"), b, threads=1)
    da, db = sweep.load(a), sweep.load(b)
    sub = da.filter(pl.col("synergy.3.onset_shift_s") == 0.0).sort("synergy.2.amplitude_scale")
    assert sub["run_id"].to_list() == db.sort("synergy.2.amplitude_scale")["run_id"].to_list()


def test_trajectories_match_the_summary(tmp_path: Path) -> None:
    out = tmp_path / "o"
    sweep.run(write_spec(tmp_path), out, threads=2, chunk_size=4)
    tr = sweep.load_trajectories(out)
    df = sweep.load(out)
    assert sorted(tr["point_index"].unique().to_list()) == [0, 7, 14]
    for p in (0, 7, 14):
        t = tr.filter(pl.col("point_index") == p)
        row = df.filter(pl.col("point_index") == p).row(0, named=True)
        assert t["t_s"][0] == 0.0
        assert t["t_s"][-1] == pytest.approx(row["end_time_s"])
        # Every 25th 1 ms row (and the last).
        assert np.allclose(np.diff(t["t_s"].to_numpy())[:-1], 0.025)
        assert t["com_x_m"][-1] == row["final_com_x_m"]


def test_stopped_then_resumed_equals_uninterrupted(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    full = tmp_path / "full"
    sweep.run(spec, full, threads=2, chunk_size=2)
    part = tmp_path / "part"
    r1 = sweep.run(spec, part, threads=1, chunk_size=2, max_chunks=3)
    assert r1.chunks_run == 3
    assert not sweep.info(part)["complete"]
    assert sweep.load(part).height == 6
    # A crash mid-write leaves a hidden temp file: never visible, removed on resume.
    leftover = part / "parts" / ".part-000004.parquet.99999.tmp"
    leftover.write_bytes(b"PAR1 half a file")
    assert sweep.load(part).height == 6
    r2 = sweep.run(spec, part, threads=2)  # chunk size taken from the directory
    assert r2.chunks_done_before == 3 and r2.chunks_run == 5
    assert not leftover.exists()
    assert bits(sweep.load(part)) == bits(sweep.load(full))
    # A third run has nothing to do.
    assert sweep.run(spec, part).chunks_run == 0


def _cli(*args: str, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "synstand", *args], capture_output=True, text=True, env=env, **kw
    )


def test_kill_9_mid_write_leaves_no_partial_part_and_resumes_exactly(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    full = tmp_path / "full"
    sweep.run(spec, full, threads=1, chunk_size=3)
    out = tmp_path / "killed"
    env = dict(os.environ, _SYNSTAND_CRASH_BEFORE_RENAME="part-000002.parquet")
    p = _cli("sweep", str(spec), "--out", str(out), "--threads", "2", "--chunk-size", "3", env=env)
    assert p.returncode == -signal.SIGKILL
    parts = sorted(f.name for f in (out / "parts").iterdir())
    # Chunks 0 and 1 complete, chunk 2's temp file written but never renamed.
    assert [f for f in parts if not f.startswith(".")] == ["part-000000.parquet", "part-000001.parquet"]
    assert any(f.startswith(".part-000002.parquet.") for f in parts)
    assert sweep.load(out).height == 6
    p = _cli("sweep", str(spec), "--out", str(out), "--threads", "1")
    assert p.returncode == 0, p.stderr
    assert bits(sweep.load(out)) == bits(sweep.load(full))
    assert not any(f.name.startswith(".") for f in (out / "parts").iterdir())


def test_ctrl_c_stops_between_chunks_and_resumes(tmp_path: Path) -> None:
    # Large enough that SIGINT arrives long before the end.
    text = """
[sweep]
name = "long"
duration_s = 3.0
[axes]
"synergy.3.onset_shift_s" = { start = -0.2, stop = 0.2, num = 41 }
"synergy.2.amplitude_scale" = { start = 0.8, stop = 1.2, num = 41 }
"""
    spec = write_spec(tmp_path, text)
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "synstand",
            "sweep",
            str(spec),
            "--out",
            str(out),
            "--threads",
            "1",
            "--chunk-size",
            "4",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    first = out / "parts" / "part-000000.parquet"
    while not first.exists() and proc.poll() is None:
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    info = sweep.info(out)
    assert 1 <= info["chunks_done"] < info["n_chunks"]
    assert not any(f.name.startswith(".") for f in (out / "parts").iterdir())
    # Every visible part is complete.
    df = sweep.load(out)
    assert df.height == 4 * info["chunks_done"]
    assert df["point_index"].to_list() == sorted(df["point_index"].to_list())


def test_random_designs_are_seeded_and_stratified(tmp_path: Path) -> None:
    text = """
[sweep]
name = "lhs"
duration_s = 0.2
seed = 7
[axes]
"synergy.1.onset_shift_s" = { min = -0.1, max = 0.1 }
"chair.height_m" = { min = 0.45, max = 0.60 }
"synergy.3.onset_shift_s" = [0.0, 0.05]
[design]
kind = "lhs"
n = 16
"""
    a = sweep.parse_spec(text)
    b = sweep.parse_spec(text)
    assert a.n_points == 32
    (pa, va), (_, vb) = a.blocks[-1], b.blocks[-1]
    assert pa == ["synergy.1.onset_shift_s", "chair.height_m"]
    assert np.array_equal(va, vb)
    # Latin hypercube: one point in each of the n strata of every axis.
    for j, (lo, hi) in enumerate([(-0.1, 0.1), (0.45, 0.60)]):
        strata = np.floor((va[:, j] - lo) / (hi - lo) * 16).astype(int)
        assert sorted(strata) == list(range(16))
    c = sweep.parse_spec(text.replace("seed = 7", "seed = 8"))
    assert not np.array_equal(va, c.blocks[-1][1])
    sob = sweep.parse_spec(text.replace('kind = "lhs"', 'kind = "sobol"'))
    assert sob.blocks[-1][1].shape == (16, 2)
    # The design block varies fastest; rows run through the engine like a grid.
    out = tmp_path / "o"
    sweep.run(a, out, threads=2, chunk_size=5)
    df = sweep.load(out)
    assert df.height == 32
    assert np.array_equal(df["chair.height_m"].to_numpy()[:16], va[:, 1])


def test_load_lazy_and_info(tmp_path: Path) -> None:
    out = tmp_path / "o"
    sweep.run(write_spec(tmp_path), out, threads=1, chunk_size=8)
    lf = sweep.load(out, lazy=True)
    assert isinstance(lf, pl.LazyFrame)
    assert lf.collect().equals(sweep.load(out))
    i = sweep.info(out)
    assert i["complete"] and i["n_points"] == 15 and i["n_chunks"] == 2
    for f in ("spec.toml", "plan.json", "model.json", "versions.json", "sweep.json"):
        assert (out / f).is_file()
    assert (out / "spec.toml").read_text() == SPEC
    df = sweep.load(out)
    assert df.schema["label"] == sweep.LABEL_DTYPE and df.schema["strategy"] == sweep.STRATEGY_DTYPE
    assert set(synstand.METRIC_NAMES) <= set(df.columns)


def test_bundled_specs_parse(repo_root: Path) -> None:
    root = repo_root / "sweeps"
    counts = {p.stem: sweep.load_spec(p).n_points for p in sorted(root.glob("*.toml"))}
    assert counts["paper_fig8"] == 5
    assert 40_000 <= counts["onset_amplitude_s2_s3"] <= 60_000
    fig8 = sweep.load_spec(root / "paper_fig8.toml")
    assert fig8.name == "paper_fig8" and fig8.duration_s == 10.0  # 10 s: who stays up (issue 7)
    assert fig8.blocks[0][0] == ["synergy.3.onset_shift_s"]
    assert fig8.blocks[0][1][:, 0].tolist() == [-0.10, -0.05, 0.0, 0.05, 0.10]
    el = sweep.load_spec(root / "elderly.toml")
    assert set(el.axis_paths) == {
        "muscle_law.strength_scale",
        "synergy.3.onset_shift_s",
        "chair.height_m",
        "postural.delay_s",
    }


def test_linspace_axes_hold_the_decimals_written() -> None:
    s = sweep.parse_spec(
        '[sweep]\nname = "l"\n[axes]\n"synergy.3.onset_shift_s" = { start = -0.175, stop = '
        "0.175, num = 15 }\n"
        '"synergy.2.amplitude_scale" = { start = 0.9, stop = 0.9, num = 1 }\n'
    )
    d3 = s.blocks[0][1][:, 0].tolist()
    assert d3[7] == 0.0 and d3[3] == -0.1 and d3[5] == -0.05 and d3[-1] == 0.175
    assert s.blocks[1][1][:, 0].tolist() == [0.9]


def test_a_set_up_killed_before_sweep_json_is_started_afresh(tmp_path: Path) -> None:
    out = tmp_path / "o"
    env = dict(os.environ, _SYNSTAND_CRASH_BEFORE_RENAME="sweep.json")
    p = _cli("sweep", str(write_spec(tmp_path)), "--out", str(out), env=env)
    assert p.returncode == -signal.SIGKILL
    assert (out / "plan.json").exists() and not (out / "sweep.json").exists()
    p = _cli("sweep", str(write_spec(tmp_path)), "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert sweep.info(out)["complete"]


def test_resume_refuses_when_stored_results_do_not_reproduce(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    out = tmp_path / "o"
    sweep.run(spec, out, threads=1, chunk_size=4, max_chunks=1)
    # Change the stored row of point 0, as a changed engine would have produced it (and written
    # it with its manifest entry: the part is intact, the engine differs).
    f = sweep.part_path(out, 0)
    df = pl.read_parquet(f)
    df = df.with_columns(
        pl.when(pl.col("point_index") == 0)
        .then(pl.col("max_com_height_m") + 1e-12)
        .otherwise(pl.col("max_com_height_m"))
        .alias("max_com_height_m")
    )
    tf = pl.read_parquet(sweep.traj_path(out, 0))
    store.write_chunk(out, 0, sweep.info(out)["sweep_id"], (0, 4), df, tf)
    with pytest.raises(sweep.SynstandError, match="re-simulated now differs"):
        sweep.run(spec, out, threads=1)
