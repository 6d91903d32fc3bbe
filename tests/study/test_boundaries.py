"""Fig. 8's boundaries (synstand.study.boundaries): bracketed to the tolerance, each a real
change of class, deterministic, and agreeing with a plain 1 ms scan."""

from __future__ import annotations

import numpy as np
import pytest

import synstand
from synstand import _core
from synstand.study import boundaries as B


def test_boundaries_bracket_real_changes_and_match_a_scan(model: synstand.Model) -> None:
    """On a coarse grid as fine as the scan's the bisection finds every change the scan sees. (The
    default 5 ms grid misses a class narrower than its cell, as `find` says: on engine 0.10 the
    default stands by momentum in a 0.85 ms window at δ3 ≈ −86 ms that only a finer grid sees.)"""
    found = B.find(model, lo_s=-0.15, hi_s=0.15, coarse_step_s=0.001)
    assert found == B.find(model, lo_s=-0.15, hi_s=0.15, coarse_step_s=0.001), "not deterministic"
    assert found, "the default model has boundaries along δ3"
    for b in found:
        assert 0 < b.above_s - b.below_s <= 0.0005 + 1e-12
        assert b.class_below != b.class_above
    # A 1 ms scan sees the same changes between the same brackets.
    grid = np.round(np.arange(-0.150, 0.1505, 0.001), 6)
    eng = _core.SweepEngine(model.core, [(["synergy.3.onset_shift_s"], grid[:, None])], None, 2)
    r = eng.run(0, len(grid))
    cls = list(zip(r["label"].tolist(), r["strategy"].tolist(), r["stays_up"].tolist(), strict=True))
    changes = [(grid[i], grid[i + 1]) for i in range(len(grid) - 1) if cls[i] != cls[i + 1]]
    assert len(changes) == len(found)
    # Each bisection bracket overlaps the 1 ms scan interval where the class changes (the exact
    # statement; the midpoints of the two may lie up to 0.75 ms apart).
    for (lo, hi), b in zip(changes, found, strict=True):
        assert b.below_s <= hi + 1e-12 and b.above_s >= lo - 1e-12, (lo, hi, b)
    m = B.margins(found)
    assert set(m) == set(B.PAPER_POINTS_S) and all(v >= 0 for v in m.values())
    # The default coarse grid finds a subset of these boundaries, each within the same bracket.
    coarse = B.find(model, lo_s=-0.15, hi_s=0.15)
    assert coarse and all(any(abs(c.at_s - f.at_s) <= 0.0005 for f in found) for c in coarse)


def test_early_stop_leaves_every_boundary_where_it_is(model: synstand.Model) -> None:
    """`find` runs with the sweep's early stop (the default): the same boundaries, to the bit, as
    with every run to its horizon."""
    assert B.find(model) == B.find(model, early_stop=False)


def test_bad_ranges_are_refused(model: synstand.Model) -> None:
    with pytest.raises(synstand.SynstandError, match="lo < hi"):
        B.find(model, lo_s=0.1, hi_s=-0.1)
