"""Adaptive maps (issue 15): the refinement on synthetic class maps (any number of axes), and
on the engine: resumable, bitwise deterministic, every row's level, the map filled."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
import pytest

from synstand import sweep
from synstand.errors import SweepDirError, SynstandError
from synstand.sweep import adaptive
from synstand.sweep.adaptive import UNKNOWN, Lattice


def write_spec(tmp: Path, text: str, name: str = "spec.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def bits(df: pl.DataFrame) -> dict[str, list]:
    """Every column, floats as their raw 64-bit patterns (NaN-safe, bitwise)."""
    return {
        c: df[c].to_numpy().view(np.uint64).tolist()
        if df[c].dtype == pl.Float64
        else df[c].cast(pl.String).to_list()
        for c in df.columns
    }


def _map(truth: np.ndarray, coarse_step: int, margin: int, screen_flip: np.ndarray | None = None):
    """Schedule + fill against a known class map; `screen_flip`: where a screened run errs."""
    lat = Lattice.for_grid(truth.shape, coarse_step)
    runs: list[tuple[np.ndarray, bool]] = []

    def run(b: adaptive.Batch) -> np.ndarray:
        runs.append((b.points, b.screened))
        c = truth.reshape(-1)[b.points.astype(np.int64)].copy()
        if b.screened and screen_flip is not None:
            c[screen_flip.reshape(-1)[b.points.astype(np.int64)]] += 100
        return c

    cls = adaptive.schedule(lat, margin, screen_flip is not None, run)
    return lat, adaptive.fill(lat, cls), runs


def _on_boundary(truth: np.ndarray) -> np.ndarray:
    """Points with a neighbour (any of the 3^d − 1) of another class (as tools/adaptive_vs_grid.py)."""
    pad = np.pad(truth, 1, mode="edge")
    out = np.zeros(truth.shape, dtype=bool)
    for off in np.ndindex(*(3,) * truth.ndim):
        out |= pad[tuple(slice(o, o + n) for o, n in zip(off, truth.shape))] != truth
    return out


def _disc_and_plane(shape: tuple[int, ...]) -> np.ndarray:
    g = np.indices(shape).astype(float)
    c = np.array(shape)[:, None] / 2.0
    r2 = ((g.reshape(len(shape), -1) - c * 0.8) ** 2).sum(0).reshape(shape)
    return (r2 < (0.3 * min(shape)) ** 2).astype(np.int64) + 2 * (g.sum(0) > 1.2 * sum(shape) / 2)


@pytest.mark.parametrize(
    ("shape", "margin", "at_most"),
    [((81,), 1, 0.45), ((81, 81), 0, 0.2), ((81, 81), 1, 0.4), ((33, 17, 9), 1, 0.7), ((17,) * 4, 0, 0.5)],
)
def test_smooth_maps_are_reproduced_at_a_fraction_of_the_points(
    shape: tuple[int, ...], margin: int, at_most: float
) -> None:
    truth = _disc_and_plane(shape)
    lat, full, runs = _map(truth, 16, margin)
    if margin:
        np.testing.assert_array_equal(full, truth)
    else:  # the last level fills faces whose vertices agree: wrong only on a boundary
        assert not (full != truth)[~_on_boundary(truth)].any()
        assert (full == truth).mean() >= 0.995
    ran = np.concatenate([p for p, _ in runs])
    assert len(np.unique(ran)) == len(ran), "no point runs twice without screening"
    assert len(ran) <= at_most * truth.size


def test_a_tongue_crossing_a_coarse_edge_between_corners_of_one_class_is_refined() -> None:
    """A band of class 1, 5 fine cells high (rows 21..25), reaching from a half-plane of class 1
    (columns ≥ 41) left to column 10, across the coarse edges at columns 32 and 16 between coarse
    nodes (rows 16 and 32) of class 0. The coarse cell rows 16..32 × columns 32..48 has corners
    of both classes, and its refinement runs (24, 32) on its left edge, of class 1, while the
    corners of the cell to its left (columns 16..32) are all 0. Rule 1 (corners only) filled
    that cell and the next one with 0, the band's middle rows well off any boundary; rule 2
    (all known points of the closed cell) refines them and finds the band."""
    truth = np.zeros((65, 65), dtype=np.int64)
    truth[:, 41:] = 1
    truth[21:26, 10:41] = 1
    lat, full, runs = _map(truth, 16, 0)
    assert not (full != truth)[~_on_boundary(truth)].any()
    assert (full[21:26, 10:41] == 1).mean() >= 0.95
    ran = np.concatenate([p for p, _ in runs])
    assert len(ran) <= 0.35 * truth.size


def test_the_last_level_runs_only_points_on_faces_with_differing_vertices() -> None:
    """A straight boundary: a level-1 cell it crosses has edges with agreeing ends. At margin 0
    their midpoints are filled, not run (rule 1 ran every point of the cell), and the map is
    still exact: a straight boundary has no feature between two fine cells. Rule 3's trace runs
    none of them either: on this boundary no run point contradicts a fill."""
    truth = (np.indices((65, 65)).sum(0) > 64).astype(np.int64)
    lat, full, runs = _map(truth, 16, 0)
    np.testing.assert_array_equal(full, truth)
    cls = np.full(truth.shape, UNKNOWN)
    ran = np.concatenate([p for p, _ in runs]).astype(np.int64)
    cls.reshape(-1)[ran] = truth.reshape(-1)[ran]
    on1 = np.zeros(truth.shape, dtype=bool)
    on1[np.ix_(*lat.nodes(1))] = True
    # The points of the mixed level-1 cells off the level-1 lattice: what rule 1 ran at level 0.
    c = cls[np.ix_(*lat.nodes(1))]
    mixed = (c[:-1, :-1] != c[1:, 1:]) | (c[:-1, 1:] != c[1:, :-1]) | (c[:-1, :-1] != c[1:, :-1])
    rule1 = np.zeros(truth.shape, dtype=bool)
    for i, j in np.argwhere(mixed):
        rule1[2 * i : 2 * i + 3, 2 * j : 2 * j + 3] = True
    rule1 &= ~on1
    level0 = (cls != UNKNOWN) & ~on1
    assert not (level0 & ~rule1).any()
    assert (adaptive.face_class(lat, cls, 1)[level0] == UNKNOWN).all()  # each one's vertices differ
    assert level0.sum() <= 0.75 * rule1.sum()


def _fixed_point_without_trace(lat: Lattice, truth: np.ndarray) -> np.ndarray:
    """The classes known when `refine` needs nothing more (where rule 3's trace starts)."""
    cls = np.full(truth.shape, UNKNOWN, dtype=np.int64)
    while True:
        new = adaptive.refine(lat, cls, 0).need_level >= 0
        if not new.any():
            return cls
        cls[new] = truth[new]


def test_a_filament_one_cell_wide_is_traced_from_its_tip() -> None:
    """A feature one fine cell wide on an odd row (no node of level ≥ 1 lies on it) that leaves
    a tongue (rows 21..25, columns 41..48, of a half-plane from column 49) leftwards to column 5,
    through coarse cells whose every known point is of the other class. The refinement alone
    fills it over (onset_d1_d3's 26-cell miss on engine 0.10 is of this kind); rule 3's trace
    starts at the tongue's corner (25, 41), whose row does not continue its class, and follows
    the filament cell by cell to its end."""
    truth = np.zeros((65, 65), dtype=np.int64)
    truth[:, 49:] = 1
    truth[21:26, 41:49] = 1
    truth[25, 5:41] = 1
    lat = Lattice.for_grid(truth.shape, 16)
    before = adaptive.fill(lat, _fixed_point_without_trace(lat, truth))
    assert (before[25, 5:41] != 1).sum() >= 30, "the refinement alone would see the filament"
    _, full, runs = _map(truth, 16, 0)
    np.testing.assert_array_equal(full, truth)
    ran = np.concatenate([p for p, _ in runs])
    assert len(np.unique(ran)) == len(ran)
    assert len(ran) <= 0.15 * truth.size


def test_a_straight_interface_explains_a_contradicted_fill() -> None:
    """The trace's exception: a filled point next to a run point of another class is not run when
    the boundary between them is straight on the other axis (both rows continue their classes);
    at the ends of a run of the other class (a tip) it is."""
    lat = Lattice.for_grid((9, 9), 4)  # levels 0..1: the level-1 nodes are the even indices
    cls = np.full((9, 9), UNKNOWN, dtype=np.int64)
    cls[np.ix_([0, 2, 4, 6, 8], [0, 2, 4, 6, 8])] = 0
    cls[5, 2:7] = 1  # run, class 1, on the odd row 5; (4, 3), (4, 5), (6, 3), (6, 5) are filled 0
    full = adaptive.fill(lat, cls)
    assert (full[[4, 4, 6, 6], [3, 5, 3, 5]] == 0).all() and full[5, 1] == 0 and full[5, 7] == 0
    t = adaptive.trace(lat, cls)
    assert sorted(map(tuple, np.argwhere(t).tolist())) == [(5, 1), (5, 7)]


def test_in_face_agreement_fills_a_centre_only_next_to_a_run_point() -> None:
    """Rule 3: a cell centre (a point on a 2-face of the level-1 lattice) whose cell's corners
    differ is filled when its four in-face neighbours agree and one of them ran; rule 2 (a map
    begun under it) leaves it to its run, so its fill does not use the rule."""
    lat = Lattice.for_grid((9, 9), 2)  # levels 0..1: the level-1 nodes are the even indices
    assert lat.top == 1
    cls = np.full((9, 9), UNKNOWN, dtype=np.int64)
    cls[np.ix_([0, 2, 4, 6, 8], [0, 2, 4, 6, 8])] = 0
    cls[2, 2] = 1  # the cell (0..2) × (0..2) has corners 0, 0, 0, 1
    # (0, 1) and (1, 0) lie on edges whose ends are 0: face-filled with 0. (1, 2), (2, 1) not run yet:
    assert adaptive.last_level_class(lat, cls)[1, 1] == UNKNOWN
    cls[1, 2] = cls[2, 1] = 0
    assert adaptive.last_level_class(lat, cls)[1, 1] == 0
    assert adaptive.fill(lat, cls)[1, 1] == 0
    assert adaptive.fill(lat, cls, rule=2)[1, 1] == UNKNOWN
    cls[2, 1] = 1  # the in-face neighbours disagree: the centre must run
    assert adaptive.last_level_class(lat, cls)[1, 1] == UNKNOWN
    assert adaptive.refine(lat, cls, 0).need_level[1, 1] == 0


def test_every_unrun_centre_has_agreeing_in_face_neighbours() -> None:
    """On a curved map: the points on 2-faces that the last level did not run although their
    cell's corners differ have four in-face neighbours of one class, one of them run (checked
    here point by point), and the rule saves some runs."""
    truth = _disc_and_plane((65, 65))
    lat, full, runs = _map(truth, 16, 0)
    cls = np.full(truth.shape, UNKNOWN, dtype=np.int64)
    ran = np.concatenate([p for p, _ in runs]).astype(np.int64)
    cls.reshape(-1)[ran] = truth.reshape(-1)[ran]
    saved = 0
    for i, j in np.argwhere((np.indices(truth.shape) % 2 == 1).all(0) & (cls == UNKNOWN)):
        corners = {int(cls[i + a, j + b]) for a in (-1, 1) for b in (-1, 1)}
        if len(corners) < 2 or UNKNOWN in corners:
            continue
        nb = [(i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)]
        assert len({int(full[p]) for p in nb}) == 1, (i, j)
        assert any(cls[p] != UNKNOWN for p in nb), (i, j)
        assert full[i, j] == full[nb[0]]
        saved += 1
    assert saved > 0


def test_lattices_are_nested_and_hold_both_ends() -> None:
    lat = Lattice.for_grid((81, 10, 2), 16)
    assert lat.axis_top == (4, 1, 0)  # each axis keeps ≥ 5 nodes
    for level in range(lat.top):
        for n, fine, coarse in zip(lat.shape, lat.nodes(level), lat.nodes(level + 1)):
            assert set(coarse) <= set(fine)
            assert fine[0] == 0 and fine[-1] == n - 1 and coarse[-1] == n - 1
    np.testing.assert_array_equal(lat.nodes(4)[0], [0, 16, 32, 48, 64, 80])
    np.testing.assert_array_equal(lat.nodes(4)[1], [0, 2, 4, 6, 8, 9])
    assert Lattice.for_grid((100,), 64).nodes(4)[0][-1] == 99


def test_fill_takes_the_smallest_uniform_cell() -> None:
    lat = Lattice.for_grid((9,), 4)  # levels 0..1: nodes 0, 2, 4, 6, 8 at level 1
    cls = np.full(9, UNKNOWN)
    cls[[0, 2, 4, 6, 8]] = [1, 1, 2, 2, 2]
    cls[3] = 5
    out = adaptive.fill(lat, cls)
    np.testing.assert_array_equal(out, [1, 1, 1, 5, 2, 2, 2, 2, 2])


@pytest.mark.parametrize("margin", [0, 1])
def test_screening_re_runs_every_point_near_a_boundary(margin: int) -> None:
    truth = _disc_and_plane((65, 65))
    # The screening step errs everywhere off the top lattice: the map must still be exact
    # wherever a re-run at the model's step decides, and no screened class may survive next
    # to a different class.
    flip = np.zeros(truth.shape, dtype=bool)
    flip[5:60:7, 3:62:5] = True
    lat, full, runs = _map(truth, 16, margin, flip)
    _, unscreened, _ = _map(truth, 16, margin)
    np.testing.assert_array_equal(full, unscreened)
    assert not (full != truth)[~_on_boundary(truth)].any()
    assert any(s for _, s in runs) and any(not s for _, s in runs)


SPEC = """
[sweep]
name = "adaptive"
duration_s = 3.0
chunk_size = 8
early_stop = true
[axes]
"synergy.1.onset_shift_s" = { start = -0.2, stop = 0.2, num = 9 }
"synergy.3.onset_shift_s" = { start = -0.2, stop = 0.2, num = 9 }
[design]
kind = "adaptive"
coarse_step = 2
margin = 0
"""


@pytest.mark.slow
def test_adaptive_map_resumes_bitwise_and_matches_its_grid(tmp_path: Path) -> None:
    spec = write_spec(tmp_path, SPEC)
    a = tmp_path / "a"
    r = sweep.run(spec, a, threads=2)
    assert r.n_chunks > 1
    rows = sweep.load(a)
    assert set(rows["level"].to_list()) == {0, 1}
    assert rows["point_index"].is_unique().all()
    # Interrupted after its first chunks: the rest resumes into the same files, bit for bit.
    b = tmp_path / "b"
    sweep.run(spec, b, threads=1)
    parts = sorted((b / "parts").glob("part-*.parquet"))
    for p in parts[2:]:
        p.unlink()
    (b / "adaptive.json").unlink()
    assert not sweep.info(b)["complete"]
    r2 = sweep.run(spec, b, threads=2)
    assert r2.chunks_done_before == 2
    for p in sorted((a / "parts").glob("part-*.parquet")):
        assert bits(pl.read_parquet(p)) == bits(pl.read_parquet(b / "parts" / p.name)), p.name
    # A damaged part (one byte changed) is named by the readers and run again at resume.
    victim = b / "parts" / "part-000001.parquet"
    raw = bytearray(victim.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    victim.write_bytes(bytes(raw))
    with pytest.raises(SweepDirError, match="part-000001"):
        sweep.load(b)
    sweep.run(spec, b, threads=2)
    assert (b / "parts" / "part-000001.parquet.refused").is_file()
    assert bits(sweep.load(b)) == bits(sweep.load(a))
    # Every run point's row equals the grid sweep's row of the same point (levels aside).
    grid_spec = write_spec(tmp_path, SPEC.split("[design]")[0].replace("chunk_size = 8", ""), "grid.toml")
    g = tmp_path / "g"
    sweep.run(grid_spec, g, threads=2)
    grid = sweep.load(g).filter(pl.col("point_index").is_in(rows["point_index"].implode()))
    assert bits(grid.drop("chunk", "run_id")) == bits(rows.drop("chunk", "run_id", "level", "step_s"))
    filled = sweep.load_filled(a)
    assert filled.height == 81 and filled["filled"].sum() == 81 - rows.height
    assert sweep.info(a)["complete"]


def test_adaptive_spec_errors(tmp_path: Path) -> None:
    base = SPEC.split("[design]")[0]
    for design, needle in [
        ('kind = "adaptive"\ncoarse_step = 3', "power of 2"),
        ('kind = "adaptive"\nmargin = -1', "margin"),
        ('kind = "adaptive"\nscreen_dt_s = 0.0005', "screen_dt_s"),
        ('kind = "adaptive"\nlevels = 3', "unknown key"),
    ]:
        with pytest.raises(SynstandError, match=needle):
            sweep.load_spec(write_spec(tmp_path, base + "[design]\n" + design))
    with pytest.raises(SynstandError, match="trajectories"):
        sweep.load_spec(write_spec(tmp_path, SPEC + "[trajectories]\npoints = [0]\n"))
    rnd = base.replace("{ start = -0.2, stop = 0.2, num = 9 }", "{ min = -0.2, max = 0.2 }")
    with pytest.raises(SynstandError, match="random axes"):
        sweep.load_spec(write_spec(tmp_path, rnd + '[design]\nkind = "adaptive"\n'))
