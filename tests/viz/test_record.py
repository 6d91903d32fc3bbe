"""Rerun recordings, read back with Rerun's own reader (rerun-sdk 0.41: rerun.chunk.RrdReader)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

import synstand  # noqa: E402
from synstand.simulate import trajectory_frame  # noqa: E402
from synstand.viz import record, style  # noqa: E402

RERUN_CLI = Path(sys.executable).parent / "rerun"

WORLD = [
    "world/body",
    "world/joints",
    "world/com",
    "world/com_path",
    "world/floor",
    "world/chair",
    "world/support_area",
    "world/forces/chair",
    "world/forces/floor",
]
JOINTS = ["ankle", "knee", "hip", "trunk"]
MUSCLES = ["TA", "SOL", "GAS", "RF", "VAS", "BFL", "BFS", "GMA", "IL", "RA", "ES", "LD"]
TEMPORAL_WORLD = ["world/body", "world/joints", "world/com", "world/forces/chair", "world/forces/floor"]


def expected_paths(n_synergies: int, prefix: str = "") -> list[str]:
    paths = list(WORLD)
    for kind in ("angle", "reference", "torque/muscle", "torque/postural", "torque/impedance"):
        paths += [f"joints/{kind}/{j}" for j in JOINTS]
    paths += [f"muscles/activation/{m}" for m in MUSCLES]
    paths += [f"synergies/{j}" for j in range(1, n_synergies + 1)]
    paths += ["com/x", "com/y", "outcome"]
    return [f"/{prefix}{p}" for p in paths]


def read(path: Path) -> dict[str, dict]:
    """{entity: {"static": {component: value}, "time_ns": array, component: list per row}}."""
    out: dict[str, dict] = {}
    for ch in RrdReader(path).stream():
        e = out.setdefault(ch.entity_path, {"static": {}, "rows": []})
        rb = ch.to_record_batch()
        cols = {
            f.name: (rb.column(i).cast(pa.int64()) if f.name == "sim_time" else rb.column(i)).to_pylist()
            for i, f in enumerate(rb.schema)
            if f.metadata and f.metadata.get(b"rerun:kind") != b"control"
        }
        if ch.is_static:
            e["static"].update({k: v[-1] for k, v in cols.items()})
        else:
            t = cols.pop("sim_time")
            for i, ti in enumerate(t):
                e["rows"].append((ti, {k: v[i] for k, v in cols.items()}))
    for e in out.values():
        e["rows"].sort(key=lambda r: r[0])
        e["time_ns"] = np.array([r[0] for r in e["rows"]], dtype=np.int64)
    return out


def column(entity: dict, component: str) -> list:
    return [r[1][component] for r in entity["rows"]]


@pytest.fixture(scope="module")
def run(model):
    return synstand.simulate(model, duration_s=3.0)


@pytest.fixture(scope="module")
def single(tmp_path_factory, model, run):
    p = tmp_path_factory.mktemp("rec") / "run.rrd"
    record.write_run(p, model, run, name="default")
    return p, read(p)


def test_single_run_entity_paths(single, model):
    _, data = single
    missing = [p for p in expected_paths(model.n_synergies) if p not in data]
    assert not missing, missing
    assert f"/synergies/{model.n_synergies + 1}" not in data


def test_frame_count_matches_trajectory(single, run, model):
    _, data = single
    n = len(run.trajectory.t)
    assert n == 3001
    temporal = TEMPORAL_WORLD + [
        p.lstrip("/")
        for p in expected_paths(model.n_synergies)
        if p.startswith(("/joints", "/muscles", "/synergies", "/com"))
    ]
    for p in temporal:
        assert len(data["/" + p]["rows"]) == n, p
    # one timeline, sim_time, equal to the trajectory's t
    t_ns = data["/com/y"]["time_ns"]
    assert np.array_equal(t_ns, np.round(run.trajectory.t * 1e9).astype(np.int64))
    # the stick figure: 4 segments of 2 points per frame; 5 joint points per frame
    body = column(data["/world/body"], "LineStrips2D:strips")
    assert all(len(strips) == 4 and all(len(s) == 2 for s in strips) for strips in body[::500])
    assert all(len(p) == 5 for p in column(data["/world/joints"], "Points2D:positions")[::500])
    # segment colours: four different ones
    assert len(set(data["/world/body"]["static"]["LineStrips2D:colors"])) == 4


def test_values_round_trip(single, run, model):
    _, data = single
    tr = run.trajectory
    com_y = np.array([v[0] for v in column(data["/com/y"], "Scalars:scalars")])
    assert com_y[-1] == tr.com[-1, 1]  # f64 scalars: exact
    assert np.array_equal(com_y, tr.com[:, 1])
    pos = column(data["/world/com"], "Points2D:positions")
    assert pos[-1][0][1] == pytest.approx(tr.com[-1, 1], abs=1e-6)  # positions are f32
    knee = np.array([v[0] for v in column(data["/joints/angle/knee"], "Scalars:scalars")])
    assert np.array_equal(knee, tr.q[:, 1])
    vas = np.array([v[0] for v in column(data["/muscles/activation/VAS"], "Scalars:scalars")])
    assert np.array_equal(vas, tr.activation[:, 4])
    s3 = np.array([v[0] for v in column(data["/synergies/3"], "Scalars:scalars")])
    assert np.array_equal(s3, tr.synergy_activation[:, 2])
    # the body's last pose is the model's kinematics of the last state
    pts = model.joint_positions(tr.q[-1])
    last = np.array(column(data["/world/body"], "LineStrips2D:strips")[-1])  # (4, 2, 2)
    assert np.allclose(last[:, 0, :], pts[:-1], atol=1e-6) and np.allclose(last[:, 1, :], pts[1:], atol=1e-6)
    # forces: scaled arrows at the hip (chair) and the ankle (floor)
    fc = column(data["/world/forces/chair"], "Arrows2D:vectors")
    assert np.allclose(np.array(fc[0][0]), tr.force_chair[0] * record.FORCE_SCALE_M_PER_N, atol=1e-6)
    org = column(data["/world/forces/chair"], "Arrows2D:origins")
    assert np.allclose(np.array(org[0][0]), model.joint_positions(tr.q[0])[2], atol=1e-6)
    # the CoM trail: updated every 10 ms (301 updates over 3 s), growing by one point each,
    # through the CoM at its update times, ending at the last CoM
    path = data["/world/com_path"]
    trail = column(path, "LineStrips2D:strips")
    assert len(trail) == 301
    assert [len(s[0]) for s in trail] == list(range(1, 302))
    assert np.array_equal(path["time_ns"], np.round(tr.t[::10] * 1e9).astype(np.int64))
    assert np.allclose(np.array(trail[-1][0]), tr.com[::10], atol=1e-6)
    # static scene: the seat at the chair height
    seat = data["/world/chair"]["static"]["LineStrips2D:strips"][0]
    assert seat[0][1] == pytest.approx(model.get("chair.height_m"))


def test_outcome_document(single, run):
    _, data = single
    text = data["/outcome"]["static"]["TextDocument:text"][0]
    o = run.outcome
    assert f"`{o.label}`" in text and f"`{o.strategy}`" in text
    assert "max_com_height_m" in text and "seat_off_time_s" in text


def test_blueprint_is_stored(single):
    p, _ = single
    r = RrdReader(p)
    assert len(r.recordings()) == 1 and len(r.blueprints()) == 1


@pytest.mark.parametrize("stride", [10, 7])
def test_stride_keeps_last_frame_everywhere(tmp_path, model, run, stride):
    p = record.write_run(tmp_path / "s.rrd", model, run, stride=stride)
    data = read(p)
    n = len(run.trajectory.t)
    expected = len(range(0, n, stride)) + (0 if (n - 1) % stride == 0 else 1)
    for e in TEMPORAL_WORLD + ["com/y", "joints/angle/hip", "synergies/1"]:
        assert len(data["/" + e]["rows"]) == expected, e
    assert column(data["/com/y"], "Scalars:scalars")[-1][0] == run.trajectory.com[-1, 1]
    trail = column(data["/world/com_path"], "LineStrips2D:strips")
    assert np.allclose(trail[-1][0][-1], run.trajectory.com[-1], atol=1e-6)  # ends at the last frame


def test_bad_stride_and_missing_trajectory(tmp_path, model, run):
    with pytest.raises(ValueError, match="stride"):
        record.write_run(tmp_path / "x.rrd", model, run, stride=0)
    no_traj = synstand.simulate(model, duration_s=0.5, record=False)
    with pytest.raises(synstand.SynstandError, match="trajectory"):
        record.write_run(tmp_path / "y.rrd", model, no_traj)
    assert not (tmp_path / "y.rrd").exists()
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.fixture(scope="module")
def three_runs(model):
    runs = []
    for name, h in (("chair_0.45", 0.45), ("chair_0.50", 0.50), ("d3_-50ms", 0.555)):
        m = model.replace(  # full 1 s runs: a fall must not end one early at a body contact
            {
                "chair.height_m": h,
                "synergy.3.onset_shift_s": -0.05 if name.startswith("d3") else 0.0,
                "outcome.stop_at_body_contact": False,
            }
        )
        runs.append((name, m, synstand.simulate(m, duration_s=1.0)))
    return runs


def test_several_runs_hold_every_run(tmp_path, three_runs):
    p = record.write_runs(tmp_path / "multi.rrd", three_runs)
    data = read(p)
    colours = set()
    for name, m, res in three_runs:
        missing = [e for e in expected_paths(m.n_synergies, f"runs/{name}/") if e not in data]
        assert not missing, (name, missing)
        com_y = column(data[f"/runs/{name}/com/y"], "Scalars:scalars")
        assert len(com_y) == len(res.trajectory.t) == 1001
        assert com_y[-1][0] == res.trajectory.com[-1, 1]
        seat = data[f"/runs/{name}/world/chair"]["static"]["LineStrips2D:strips"][0]
        assert seat[0][1] == pytest.approx(m.get("chair.height_m"))
        colours.add(data[f"/runs/{name}/world/com"]["static"]["Points2D:colors"][0])
    assert len(colours) == 3  # each run its own colour
    summary = data["/outcome"]["static"]["TextDocument:text"][0]
    assert all(f"`{name}`" in summary for name, _, _ in three_runs)
    assert "/world/body" not in data  # nothing outside runs/<name>/


def test_write_runs_rejects_bad_names(tmp_path, three_runs):
    name, m, res = three_runs[0]
    for bad in ("bad/name", "", "tab\there"):
        with pytest.raises(ValueError, match="run name"):
            record.write_runs(tmp_path / "a.rrd", [(bad, m, res)])
    with pytest.raises(ValueError, match="duplicate"):
        record.write_runs(tmp_path / "b.rrd", [(name, m, res), (name, m, res)])
    with pytest.raises(ValueError, match="no runs"):
        record.write_runs(tmp_path / "c.rrd", [])


def test_rerun_rrd_verify_accepts_the_files(tmp_path, single, three_runs):
    assert RERUN_CLI.is_file(), "the rerun CLI ships with rerun-sdk"
    multi = record.write_runs(tmp_path / "multi.rrd", three_runs, stride=5)
    r = subprocess.run(
        [str(RERUN_CLI), "rrd", "verify", str(single[0]), str(multi)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(single[0].read_bytes()[:5000])
    r = subprocess.run([str(RERUN_CLI), "rrd", "verify", str(bad)], capture_output=True, text=True)
    assert r.returncode != 0  # the check itself can fail


def test_trajectory_frame(run):
    df = trajectory_frame(run)
    assert df.height == len(run.trajectory.t)
    assert df["com_y"][-1] == run.trajectory.com[-1, 1]
    assert {"q_knee", "activation_VAS", "synergy_3", "torque_impedance_hip", "force_floor_y"} <= set(
        df.columns
    )


def test_run_names_with_other_characters_are_escaped(tmp_path, three_runs):
    _, m, res = three_runs[2]
    p = record.write_runs(tmp_path / "esc.rrd", [("d3_+50ms", m, res), ("d3 0 ms", m, res)])
    data = read(p)
    assert "/runs/d3_\\+50ms/world/body" in data and "/runs/d3\\ 0\\ ms/com/y" in data
    assert "`d3_+50ms`" in data["/outcome"]["static"]["TextDocument:text"][0]


def test_run_colours_stay_distinct_beyond_the_palette():
    for n in (1, 5, 10, 11, 50):
        c = style.run_colours(n)
        assert len(c) == n and len(set(c)) == n


def test_read_scalars_gives_back_the_trajectory(single, run):
    path, _ = single
    df = record.read_scalars(path, "/joints/angle/")
    assert sorted(df["entity"].unique().to_list()) == sorted(f"/joints/angle/{j}" for j in JOINTS)
    knee = df.filter(df["entity"] == "/joints/angle/knee")
    np.testing.assert_array_equal(knee["value"].to_numpy(), run.trajectory.q[:, 1])
    np.testing.assert_allclose(knee["sim_time_s"].to_numpy(), run.trajectory.t, atol=1e-9)
    assert record.read_scalars(path, "/nothing/").height == 0


def test_read_scalars_refuses_a_foreign_file(tmp_path):
    bad = tmp_path / "x.rrd"
    bad.write_bytes(b"not a recording")
    with pytest.raises(ValueError, match="not a readable Rerun recording"):
        record.read_scalars(bad)


def message_ends(data: bytes) -> list[int]:
    """Byte offsets at which the messages of an RRD stream end: a 12-byte stream header, then
    messages framed as (kind: u64, length: u64, payload) (rerun-sdk 0.41's RRF2 encoding)."""
    assert data[:4] == b"RRF2", data[:4]
    ends, off = [], 12
    while off + 16 <= len(data):
        off += 16 + int.from_bytes(data[off + 8 : off + 16], "little")
        ends.append(off)
    return ends


def test_a_file_cut_at_a_message_boundary_is_caught(single, tmp_path):
    """A recording cut short exactly between two messages still streams in Rerun's reader; only
    its missing footer tells it is truncated, and `check_rrd` refuses it (a cut one third in
    landed on such a boundary in ≈ 0.4 % of the files, which made the truncation test flaky).
    The cut is the last message end below a third of the file, found from the stream's framing
    (a byte-by-byte search found none within 50 kB once a chunk grew to 63 kB, engine 0.8)."""
    data = single[0].read_bytes()
    record.check_rrd(single[0])  # the whole file, with its footer, passes
    cut = max(e for e in message_ends(data) if e <= len(data) // 3)
    cut_file = tmp_path / "cut.rrd"
    cut_file.write_bytes(data[:cut])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert sum(1 for _ in RrdReader(cut_file).stream()) > 0  # a clean cut: it streams
    with pytest.raises(ValueError, match="no footer"):
        record.check_rrd(cut_file)
