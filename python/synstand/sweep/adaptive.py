"""Adaptive maps (issue 15): a grid sweep that runs a coarse lattice first and refines only where
neighbouring points differ in outcome class (label, strategy, stays_up), down to the grid's own
resolution, on any number of axes.

The fine grid is the spec's cartesian product (the last axis fastest, as a grid sweep's point
indices). Level L's lattice takes, on axis a, every 2^min(L, L_a)-th index and the last one
(L_a: the axis's coarsest level). A *cell* of level L is the box between neighbouring lattice
nodes; its 2^d corners are nodes. The refinement (rule 2; rule 3 adds to its last step, below),
a pure function of the classes known so far:

1. every node of the top level is run;
2. a cell of level L whose corners are all known is *mixed* if the known points of the closed
   cell (corners, and any point of its faces or interior run for a neighbour's refinement) are
   not all of one class; its children at level L − 1 (with `margin` ≥ 1, those of its
   neighbours within `margin` cells too) become *active*, and their corners are run;
3. repeat down to level 0; a cell never refined is *uniform*: `fill` gives each of its
   unrun points the class of its corners (the smallest such cell decides).

Why all the known points, not only the corners (rule 1 looked at the corners alone): a feature
thinner than the coarse spacing can cross a cell's edge between two corners of one class. A
neighbour's refinement may then run a point on that shared edge and see the other class, but
the corners alone would still call the cell uniform and never look inside; rule 2 refines it.
The schedule repeats `refine` until nothing is needed, so a point found late reopens every
coarser cell it belongs to.

At the last step (children of mixed level-1 cells, level 0) with `margin = 0`, a new point is
run only if the smallest face of the level-1 lattice holding it (an edge, a square, …, the cell)
has vertices of more than one class; otherwise it takes their class (`face_class`), as a uniform
cell's points do. Every such point is one fine cell from those vertices, so a wrong class there
lies on a boundary by construction; and it skips about half of the level-0 runs (a boundary
crossing a cell leaves half its edges with agreeing ends). With `margin` ≥ 1 every point of an
active level-0 cell is run (rule 1's behaviour at that level).

Rule 3 (margin 0) adds two things at the last step. *In-face agreement*: a point on a face of
dimension k ≥ 2 whose vertices differ waits for the points of that face's (k − 1)-faces and is
filled, not run, when its 2k neighbours inside the face (± 1 on each axis it lies off the level-1
lattice on), run or filled, are all of one class and one of them ran (`last_level_class`): if its
class is wrong it has a run neighbour of another class, so it lies on a boundary. *Trace*: when
the refinement needs nothing more, a point not run whose fill a run neighbour p (± 1 on one axis
a) contradicts is run, unless a straight interface explains it: on some other axis b, p ± e_b
are of p's class and the point's own ± e_b neighbours of its fill (`trace`). Repeated to the
fixed point (each traced point may reopen the coarser cells holding it), this follows a feature
one fine cell wide that leaves a region through cells the lattice calls uniform (no node of
level ≥ 1 lies on it), which rule 2 fills over; at a staircase or a tip the trace also runs
ordinary boundary points, which is its cost.

Screening (`screen_dt_s`): the nodes first needed at level ≥ 1 run at that larger step; every
screened node that is a corner of a mixed cell (a point near a boundary) is run again at the
model's step, and the refinement is recomputed with that class, until nothing changes. Level 0
always runs at the model's step.

The schedule is computed again from the stored rows on resume: a chunk's points depend only on
the classes before it, so a resumed map is the same map, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import polars as pl
from scipy import ndimage

#: The class of a point not run (yet).
UNKNOWN = -1

#: The refinement rule's version, stored in the design (`spec.ADAPTIVE_DEFAULTS`): a map
#: started under another rule schedules other points, so it is a different sweep to resume.
#: 1: mixed = corners differ; 2: mixed = the closed cell's known points differ, and at margin 0
#: the last level runs only points on faces whose vertices differ; 3 (margin 0 only; margin ≥ 1
#: schedules as rule 2): a point on a face of dimension ≥ 2 whose neighbours in the face agree is
#: filled, not run, and a fill that a run neighbour contradicts (no straight interface explaining
#: it) is run (`trace`).
RULE = 3


def class_codes(df: pl.DataFrame) -> np.ndarray:
    """The outcome class of each row as one int: (label, strategy, stays_up) combined (a null
    stays_up, a map run with `stays_up = false`, counts as false: then no point has one)."""
    lab = df["label"].to_physical().to_numpy().astype(np.int64)
    strat = df["strategy"].to_physical().to_numpy().astype(np.int64)
    up = df["stays_up"].fill_null(False).to_numpy().astype(np.int64)
    return (lab * 4 + strat) * 2 + up


@dataclass(frozen=True)
class Lattice:
    """The nested lattices of a fine grid of `shape`, `top` + 1 levels."""

    shape: tuple[int, ...]
    axis_top: tuple[int, ...]

    @staticmethod
    def for_grid(shape: Sequence[int], coarse_step: int) -> Lattice:
        """Each axis's coarsest stride: at most `coarse_step`, and ≥ 5 nodes (if it has them)."""
        tops = []
        for n in shape:
            k = 0
            while (1 << (k + 1)) <= coarse_step and (n - 1) >= 4 * (1 << (k + 1)):
                k += 1
            tops.append(k)
        return Lattice(tuple(int(n) for n in shape), tuple(tops))

    @property
    def top(self) -> int:
        """The coarsest level."""
        return max(self.axis_top, default=0)

    def nodes(self, level: int) -> list[np.ndarray]:
        """Per axis, the fine indices of level `level`'s nodes (ascending, both ends included)."""
        out = []
        for n, t in zip(self.shape, self.axis_top):
            s = 1 << min(level, t)
            idx = np.arange(0, n, s)
            if idx[-1] != n - 1:
                idx = np.append(idx, n - 1)
            out.append(idx)
        return out

    def parent(self, level: int) -> list[np.ndarray]:
        """Per axis, for each cell of `level`, the index of the level + 1 cell holding it."""
        fine, coarse = self.nodes(level), self.nodes(level + 1)
        return [np.searchsorted(c, f[:-1], side="right") - 1 for f, c in zip(fine, coarse)]


def _corners(a: np.ndarray) -> list[np.ndarray]:
    """The 2^d corner views of a node array: corner k of every cell (shape: nodes − 1 per axis)."""
    d = a.ndim
    out = []
    for k in range(1 << d):
        sl = tuple(slice(1, None) if (k >> i) & 1 else slice(None, -1) for i in range(d))
        out.append(a[sl])
    return out


def _spread(cls: np.ndarray, nodes: list[np.ndarray]) -> np.ndarray:
    """Per cell of the lattice `nodes`: whether the known points of the closed cell (corners,
    faces, interior) are not all of one class."""
    hi = cls
    lo = np.where(cls == UNKNOWN, np.iinfo(np.int64).max, cls)
    for a, nd in enumerate(nodes):
        if len(nd) < 2:  # one node: no cell on this axis
            return np.zeros(tuple(max(len(n) - 1, 0) for n in nodes), dtype=bool)
        # Cell i spans nodes nd[i] … nd[i + 1], both included.
        hi = np.maximum(np.maximum.reduceat(hi, nd[:-1], axis=a), np.take(hi, nd[1:], axis=a))
        lo = np.minimum(np.minimum.reduceat(lo, nd[:-1], axis=a), np.take(lo, nd[1:], axis=a))
    return (hi != UNKNOWN) & (lo != hi)


def face_class(lat: Lattice, cls: np.ndarray, level: int) -> np.ndarray:
    """Per fine point, the class of the vertices of the smallest face of level `level`'s lattice
    holding it (the node itself, an edge, …, a whole cell) if they are all known and of one
    class, else UNKNOWN."""
    lo, hi = [], []
    for nd, n in zip(lat.nodes(level), lat.shape):
        i = np.arange(n)
        lo.append(nd[np.searchsorted(nd, i, side="right") - 1])
        hi.append(nd[np.searchsorted(nd, i, side="left")])
    out = cls[np.ix_(*lo)].copy()
    for k in range(1, 1 << len(lat.shape)):
        v = cls[np.ix_(*[up if (k >> a) & 1 else down for a, (down, up) in enumerate(zip(lo, hi))])]
        out[v != out] = UNKNOWN
    return out


def _shift(a: np.ndarray, axis: int, s: int, outside: int | bool) -> np.ndarray:
    """out[q] = a[q + s·e_axis] (s = ±1), `outside` where that leaves the grid."""
    out = np.full(a.shape, outside, dtype=a.dtype)
    n = a.shape[axis]
    src: list[slice] = [slice(None)] * a.ndim
    dst: list[slice] = [slice(None)] * a.ndim
    src[axis], dst[axis] = (slice(1, None), slice(0, n - 1)) if s > 0 else (slice(0, n - 1), slice(1, None))
    out[tuple(dst)] = a[tuple(src)]
    return out


def _off_lattice(lat: Lattice, level: int = 1) -> list[np.ndarray]:
    """Per axis, whether a fine point lies off the lattice of `level` on that axis (an array
    broadcastable to the grid: the axis's length there, 1 elsewhere)."""
    out = []
    for a, (nd, n) in enumerate(zip(lat.nodes(level), lat.shape)):
        sh = [1] * len(lat.shape)
        sh[a] = n
        out.append(~np.isin(np.arange(n), nd).reshape(sh))
    return out


def last_level_class(lat: Lattice, cls: np.ndarray) -> np.ndarray:
    """Per fine point: its class if run; else the class of the vertices of the smallest face of
    the level-1 lattice holding it if they agree (`face_class`); else, for a point on a face of
    dimension k ≥ 2 (k = 2 … d in turn), the class of its 2k neighbours inside that face (± 1 on
    each axis it lies off the lattice on) if they are all known (run or decided so) and of one
    class and at least one of them ran (rule 3); else UNKNOWN."""
    out = cls.copy()
    if lat.top < 1:
        return out
    take = out == UNKNOWN
    out[take] = face_class(lat, cls, 1)[take]
    off = _off_lattice(lat)
    k = sum(np.broadcast_to(o, lat.shape).astype(np.int64) for o in off)
    for dim in range(2, len(lat.shape) + 1):
        cand = (out == UNKNOWN) & (k == dim)
        if not cand.any():
            continue
        val = np.full(lat.shape, UNKNOWN, dtype=np.int64)
        agree = np.ones(lat.shape, dtype=bool)
        ran = np.zeros(lat.shape, dtype=bool)
        for a, o in enumerate(off):
            for s in (-1, 1):
                v = _shift(out, a, s, UNKNOWN)
                val = np.where(o & (val == UNKNOWN), v, val)
                agree &= ~o | ((v != UNKNOWN) & (v == val))
                ran |= o & (_shift(cls, a, s, UNKNOWN) != UNKNOWN)
        take = cand & agree & ran
        out[take] = val[take]
    return out


def _in_face_neighbours_known(lat: Lattice, dec: np.ndarray) -> np.ndarray:
    """Per fine point: whether its neighbours inside its level-1 face (± 1 on each axis it lies off
    the lattice on) are all decided (run, or filled by `last_level_class`)."""
    ok = np.ones(lat.shape, dtype=bool)
    for a, o in enumerate(_off_lattice(lat)):
        for s in (-1, 1):
            ok &= ~o | (_shift(dec, a, s, UNKNOWN) != UNKNOWN)
    return ok


def _cell_to_nodes(cells: np.ndarray) -> np.ndarray:
    """Nodes that are a corner of a marked cell (the node array's shape: cells + 1 per axis)."""
    nodes = np.zeros(tuple(n + 1 for n in cells.shape), dtype=bool)
    d = cells.ndim
    for k in range(1 << d):
        sl = tuple(slice(1, None) if (k >> i) & 1 else slice(None, -1) for i in range(d))
        nodes[sl] |= cells
    return nodes


@dataclass
class Refinement:
    """What the refinement needs given the classes known so far."""

    #: Fine points to run, with the level that first needs them (−1: not needed now).
    need_level: np.ndarray
    #: Fine points that are a corner of a mixed cell (near a boundary).
    near: np.ndarray
    #: Per level, the mixed cells (for the report).
    mixed_cells: list[int]


def refine(lat: Lattice, cls: np.ndarray, margin: int) -> Refinement:
    """The nodes still needed, from the top level down, given the known classes `cls`
    (UNKNOWN where not run)."""
    need = np.full(lat.shape, -1, dtype=np.int16)
    near = np.zeros(lat.shape, dtype=bool)
    mixed_count = []
    level = lat.top
    active = None  # all cells of the top level
    while True:
        ix = np.ix_(*lat.nodes(level))
        c = cls[ix]
        cells_shape = tuple(max(n - 1, 0) for n in c.shape)
        if active is None:
            active = np.ones(cells_shape, dtype=bool)
        corners = _corners(c)
        known = np.ones(cells_shape, dtype=bool)
        for k in corners:
            known &= k != UNKNOWN
        # Corners of active cells not yet known are needed at this level (at the last level with
        # margin 0, only those whose level-1 face has vertices of more than one class).
        want = _cell_to_nodes(active & ~known) & (c == UNKNOWN)
        if level == 0 and margin == 0:
            if lat.top >= 1:  # rule 3: a point of a k-face (k ≥ 2) after that face's (k − 1)-faces
                dec = last_level_class(lat, cls)
                want &= (dec == UNKNOWN) & _in_face_neighbours_known(lat, dec)
        sub = need[ix]
        sub[want & (sub < 0)] = level
        need[ix] = sub
        mixed = active & known & _spread(cls, lat.nodes(level))
        mixed_count.append(int(mixed.sum()))
        near[ix] |= _cell_to_nodes(mixed)
        if level == 0 or not mixed.any():
            break
        if margin > 0:
            mixed = ndimage.binary_dilation(
                mixed, structure=np.ones((3,) * mixed.ndim, bool), iterations=margin
            )
        parents = lat.parent(level - 1)
        active = mixed[np.ix_(*parents)]
        level -= 1
    return Refinement(need, near, mixed_count)


def fill(lat: Lattice, cls: np.ndarray, rule: int = RULE) -> np.ndarray:
    """Every fine point's class: its own if run, else that of the vertices of the smallest face of
    the level-1 lattice holding it if they agree (`face_class`; from rule 3 on, also the in-face
    neighbours of `last_level_class`), else that of the smallest cell of level ≥ 2 holding it
    whose corners are all known and of one class (UNKNOWN if none). `rule`: the map's rule (a
    rule-2 map ran every point that in-face agreement would fill, so both give its fill)."""
    out = cls.copy()
    if lat.top >= 1:
        take = out == UNKNOWN
        last = last_level_class(lat, cls) if rule >= 3 else face_class(lat, cls, 1)
        out[take] = last[take]
    for level in range(2, lat.top + 1):
        if not (out == UNKNOWN).any():
            break
        nodes = lat.nodes(level)
        c = cls[np.ix_(*nodes)]
        corners = _corners(c)
        uniform = corners[0] != UNKNOWN
        for k in corners[1:]:
            uniform &= k == corners[0]
        where = [
            np.clip(np.searchsorted(nd, np.arange(n), side="right") - 1, 0, len(nd) - 2)
            for nd, n in zip(nodes, lat.shape)
        ]
        ix = np.ix_(*where)
        take = (out == UNKNOWN) & uniform[ix]
        out[take] = corners[0][ix][take]
    return out


def trace(lat: Lattice, cls: np.ndarray) -> np.ndarray:
    """Rule 3: the points not run whose fill a run neighbour p = q ± e_a contradicts (p's class
    differs from the fill of q), unless a straight interface explains it: on some other axis b,
    p ± e_b are both of p's class and q ± e_b both of q's fill (all four in the grid)."""
    full = fill(lat, cls)
    out = np.zeros(lat.shape, dtype=bool)
    unrun = (cls == UNKNOWN) & (full != UNKNOWN)
    for a in range(cls.ndim):
        for s in (-1, 1):
            p = _shift(cls, a, s, UNKNOWN)
            hit = unrun & (p != UNKNOWN) & (p != full)
            if not hit.any():
                continue
            fp = _shift(full, a, s, UNKNOWN)
            explained = np.zeros(lat.shape, dtype=bool)
            for b in range(cls.ndim):
                if b != a:
                    explained |= (
                        (_shift(fp, b, -1, UNKNOWN) == p)
                        & (_shift(fp, b, 1, UNKNOWN) == p)
                        & (_shift(full, b, -1, UNKNOWN) == full)
                        & (_shift(full, b, 1, UNKNOWN) == full)
                    )
            out |= hit & ~explained
    return out


@dataclass(frozen=True)
class Batch:
    """Points to run together: their fine indices (ascending), and whether at the screening step."""

    points: np.ndarray
    screened: bool


def schedule(lat: Lattice, margin: int, screening: bool, run: Callable[[Batch], np.ndarray]) -> np.ndarray:
    """Drive the refinement to its fixed point; `run(batch)` returns the batch's class codes.
    Returns the classes of the points run (UNKNOWN elsewhere)."""
    cls = np.full(lat.shape, UNKNOWN, dtype=np.int64)
    screened = np.zeros(lat.shape, dtype=bool)  # known only from a screened run
    while True:
        r = refine(lat, cls, margin)
        new = r.need_level >= 0
        if screening:
            coarse = new & (r.need_level >= 1)
            batches = [Batch(_flat(coarse), True), Batch(_flat((new & ~coarse) | (r.near & screened)), False)]
        else:
            batches = [Batch(_flat(new), False)]
        batches = [b for b in batches if len(b.points)]
        if not batches and margin == 0:  # rule 3: the refinement is done; trace its fills
            batches = [b for b in [Batch(_flat(trace(lat, cls)), False)] if len(b.points)]
        if not batches:
            return cls
        for b in batches:
            cls.reshape(-1)[b.points] = run(b)
            screened.reshape(-1)[b.points] = b.screened


def _flat(mask: np.ndarray) -> np.ndarray:
    return np.flatnonzero(mask.ravel()).astype(np.uint64)


def levels_of(lat: Lattice, points: np.ndarray) -> np.ndarray:
    """The coarsest level whose lattice holds each fine point (its level in the map)."""
    idx = np.unravel_index(points.astype(np.int64), lat.shape)
    out = np.zeros(len(points), dtype=np.uint8)
    for level in range(1, lat.top + 1):
        on = np.ones(len(points), dtype=bool)
        for a, nd in enumerate(lat.nodes(level)):
            on &= np.isin(idx[a], nd)
        out[on] = level
    return out


def grid_shape(blocks: Sequence[tuple[list[str], np.ndarray]]) -> tuple[int, ...]:
    """The fine grid's shape (one single-column block per axis)."""
    return tuple(v.shape[0] for _, v in blocks)
