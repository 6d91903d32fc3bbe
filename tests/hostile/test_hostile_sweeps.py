"""Bounds before work for sweeps (issue 16): point counts beyond `MAX_SWEEP_POINTS` need
allow_large (--allow-large) and then run chunk by chunk, never materialised; axes beyond
`MAX_AXIS_VALUES`, counts beyond 2⁶⁴ and designs of 10⁹ points are refused before anything is
allocated; --dry-run obeys the same bounds; devices and oversized files are refused unread;
`record --where` is bounded. Each refusal names the limit and how to go beyond it. (The
elapsed-time asserts are hang guards with wide margins, not speed measurements.)"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import polars as pl
import pytest

from synstand import sweep
from synstand.errors import SynstandError
from synstand.viz.record_sweep import MAX_WHERE_OPERATORS, record_sweep
from tests.cli_runner import run_cli

#: 10⁴ × 10⁴ × 10⁴ = 10¹² points: each axis small, the product huge.
HUGE = """
[sweep]
name = "huge"
duration_s = 0.3
chunk_size = 2
[axes]
"synergy.1.onset_shift_s" = { start = -0.1, stop = 0.1, num = 10000 }
"synergy.2.onset_shift_s" = { start = -0.1, stop = 0.1, num = 10000 }
"synergy.3.onset_shift_s" = { start = -0.1, stop = 0.1, num = 10000 }
"""


def spec_file(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_sweep_over_the_point_limit_needs_allow_large(tmp_path, capsys, monkeypatch):
    spec = spec_file(tmp_path, HUGE)
    t0 = time.perf_counter()
    with pytest.raises(SynstandError, match=r"1000000000000 points .*limit of 1000000 .*allow-large"):
        sweep.run(spec, tmp_path / "out")
    with pytest.raises(SynstandError, match="allow-large"):
        sweep.estimate(spec)
    for args in (["--dry-run"], ["--out", str(tmp_path / "cli")]):
        code, out, err = run_cli(["sweep", str(spec), *args], capsys, monkeypatch)
        assert code == 2 and "exceed the limit of 1000000 points" in err and "Traceback" not in err
        assert len(err.strip().splitlines()) == 1
    assert time.perf_counter() - t0 < 20
    assert not (tmp_path / "out").exists() and not (tmp_path / "cli").exists()  # nothing written


def test_an_allowed_large_sweep_runs_chunk_by_chunk(tmp_path, capsys, monkeypatch):
    spec = spec_file(tmp_path, HUGE)
    out = tmp_path / "out"
    t0 = time.perf_counter()
    code, text, err = run_cli(["sweep", str(spec), "--dry-run", "--allow-large"], capsys, monkeypatch)
    assert code == 0 and "1000000000000 points" in text and "500000000000 chunks" in text, err
    r = sweep.run(spec, out, threads=1, max_chunks=2, allow_large=True)
    assert (r.n_points, r.chunks_run, r.points_run) == (10**12, 2, 4)
    i = sweep.info(out)
    assert i["chunks_done"] == 2 and i["n_missing_chunks"] == 5 * 10**11 - 2
    assert i["missing_chunks"][:2] == [2, 3] and len(i["missing_chunks"]) == sweep.store.MAX_LISTED_CHUNKS
    # Resuming continues after what is stored, and the stored rows are the points' own.
    r = sweep.run(spec, out, threads=1, max_chunks=1, allow_large=True)
    assert r.chunks_done_before == 2 and r.chunks_run == 1
    assert sweep.load(out)["point_index"].to_list() == list(range(6))
    assert time.perf_counter() - t0 < 60


@pytest.mark.parametrize(
    "axis, match",
    [
        (
            "{ start = 0.5, stop = 1.5, num = 1000000000 }",
            r"num: 1000000000 values exceed the limit of 1048576",
        ),
        (
            "{ start = 0.5, stop = 1.5, num = 18446744073709551617 }",
            r"num: 18446744073709551617 values exceed the limit",
        ),
        ("{ start = 0.5, stop = 1.5, num = 1e9 }", r"num: 1000000000.0: expected an integer"),
        ("[0.5, 1e400]", r"\[1\]: inf is not a finite number"),
        ("[0.5, 100000000000000000000000000000000000000000000000]", r"\[1\]: .*out of range"),
    ],
)
def test_huge_counts_are_refused_before_allocation(tmp_path, axis, match):
    text = f'[sweep]\nname = "x"\n[axes]\n"synergy.2.amplitude_scale" = {axis}\n'
    t0 = time.perf_counter()
    with pytest.raises(SynstandError, match=match):
        sweep.parse_spec(text)
    assert time.perf_counter() - t0 < 5


@pytest.mark.parametrize("kind, n", [("lhs", 10**9), ("sobol", 1 << 30), ("lhs", 1 << 70)])
def test_a_huge_random_design_is_refused_before_sampling(kind, n):
    text = (
        '[sweep]\nname = "x"\n[axes]\n"chair.height_m" = { min = 0.4, max = 0.6 }\n'
        f'[design]\nkind = "{kind}"\nn = {n}\nseed = 1\n'
    )
    t0 = time.perf_counter()
    with pytest.raises(SynstandError, match=rf"design.n: {n} values exceed the limit of 1048576"):
        sweep.parse_spec(text)
    assert time.perf_counter() - t0 < 5


def test_more_points_than_2_to_53_are_refused_even_when_allowed(tmp_path):
    axes = "\n".join(
        f'"synergy.{k}.onset_shift_s" = {{ start = -0.1, stop = 0.1, num = 1000000 }}' for k in (1, 2, 3)
    )
    spec = sweep.parse_spec(f'[sweep]\nname = "x"\n[axes]\n{axes}\n')
    assert spec.n_points == 10**18
    with pytest.raises(SynstandError, match=r"limit of 2\^53 points of any sweep"):
        sweep.run(spec, tmp_path / "out", allow_large=True)
    assert not (tmp_path / "out").exists()


def test_a_long_value_list_is_checked_without_one_model_per_value():
    # 2^20 values: a model per value took minutes; the ends are checked, the engine checks all.
    vals = ", ".join(str(x) for x in np.linspace(0.5, 1.5, sweep.MAX_AXIS_VALUES))
    t0 = time.perf_counter()
    spec = sweep.parse_spec(f'[sweep]\nname = "x"\n[axes]\n"synergy.2.amplitude_scale" = [{vals}]\n')
    assert spec.n_points == sweep.MAX_AXIS_VALUES
    assert time.perf_counter() - t0 < 30
    # One value out of range, wherever it is, is still named (by the engine's check of all values).
    bad = sweep.parse_spec('[sweep]\nname = "x"\n[axes]\n"synergy.2.amplitude_scale" = [0.5, 1.0, 1.5]\n')
    assert bad.n_points == 3
    with pytest.raises(SynstandError, match=r"\[2\]: .*out of range"):
        sweep.parse_spec('[sweep]\nname = "x"\n[axes]\n"synergy.2.amplitude_scale" = [0.5, 1.0, 99.0, 1.2]\n')


def test_devices_and_oversized_specs_are_refused_unread(tmp_path, capsys, monkeypatch):
    for dev in ("/dev/zero", "/dev/urandom"):
        with pytest.raises(SynstandError, match=rf"cannot read sweep spec {dev}: not a regular file"):
            sweep.load_spec(dev)
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(sweep.spec.MAX_SPEC_BYTES + 1)
    with pytest.raises(SynstandError, match="larger than the limit of 4 MiB"):
        sweep.load_spec(big)
    code, _, err = run_cli(["sweep", "/dev/zero", "--dry-run"], capsys, monkeypatch)
    assert code == 2 and "not a regular file" in err


def test_devices_are_refused_as_synergy_and_mapping_files(model):
    from synstand.data.c3d import load_mapping
    from synstand.data.synergy_file import read_synergy_toml
    from synstand.errors import TrialError

    with pytest.raises(SynstandError, match="not a regular file"):
        model.with_synergies("/dev/zero")
    with pytest.raises(SynstandError, match="synergy file /dev/zero: not a regular file"):
        read_synergy_toml("/dev/zero")
    with pytest.raises(TrialError, match="mapping file /dev/zero: not a regular file"):
        load_mapping("/dev/zero")


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sw")
    spec = spec_file(
        d,
        '[sweep]\nname = "s"\nduration_s = 0.3\n[axes]\n"synergy.3.onset_shift_s" = [-0.05, 0.0, 0.05]\n',
    )
    sweep.run(spec, d / "out", threads=1)
    return d / "out"


def test_record_where_with_a_long_or_list_is_refused_fast(small_sweep, tmp_path):
    ors = " OR ".join(f"point_index = {i}" for i in range(1000))  # took 77 s in the SQL planner
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=rf"999 AND/OR operators exceed the limit of {MAX_WHERE_OPERATORS}"):
        record_sweep(small_sweep, ors, tmp_path / "r.rrd")
    assert time.perf_counter() - t0 < 5
    with pytest.raises(ValueError, match="characters exceed the limit"):
        record_sweep(small_sweep, "point_index IN (" + "1, " * 40000 + "1)", tmp_path / "r.rrd")
    # The IN form of a list is fine; operators inside quoted text are not counted.
    r = record_sweep(small_sweep, "point_index IN (0, 2)", tmp_path / "r.rrd", limit=2)
    assert r.n_matched == 2
    quoted = " OR ".join(["label = 'x'"] * 2) + " OR label = '" + " or " * 100 + "'"
    with pytest.raises(ValueError, match="no sweep row matches"):
        record_sweep(small_sweep, quoted, tmp_path / "r.rrd")
    assert pl.read_parquet(sweep.part_path(small_sweep, 0)).height == 3
