"""Issue 11 item 4 at the chair: no point of the body inside it (docs/calibration.md H20, H23).

`max_knee_face_depth_m` is how far the knee gets behind the chair's front face, the whole run
(its exactness against the recorded θ: crates/synstand-core/tests/engine/outcome_labels.rs).
"""

from __future__ import annotations

import numpy as np
import pytest

import synstand
from synstand import _core
from synstand.sweep.store import METRICS, STOP_REASONS

#: The shifts whose knee swings back against the face (engine 0.10: 8–11 cm deep at 10 kN/m; engine
#: 0.12: 1.25–1.33 cm at 300 kN/m; engine 0.13: 0.93–1.11 cm at -150 … -75 ms, +150 ms stands).
SHIFTS_S = (-0.15, -0.125, -0.10, -0.075, 0.15)


def _depths(model: synstand.Model, shifts_s: tuple[float, ...] = SHIFTS_S) -> dict[float, float]:
    out = {}
    for d3 in shifts_s:
        o = synstand.simulate(model, onset_shifts_s={3: d3}, record=False).outcome
        out[d3] = o.metrics["max_knee_face_depth_m"]
    return out


def test_a_stiff_face_keeps_the_knee_out_of_the_chair() -> None:
    """The face's law (chair.rs) at 1 MN/m and 3,000 N·s/m (H23): every knee that reaches it
    stays within the floor's 1 cm, and some reach it (the test checks something)."""
    face = {"chair.face_stiffness_npm": 1e6, "chair.face_damping_nspm": 3000.0}
    stiff = synstand.Model.default().replace(face)
    depths = _depths(stiff)
    assert max(depths.values()) <= 0.01, depths
    assert any(v > 0.0 for v in depths.values()), depths


def test_the_default_keeps_the_knee_out_of_the_chair_along_d3() -> None:
    """Issue 11 item 4 on the default model, the whole δ3 line (−200 … +200 ms by 1 ms, 10 s): no
    knee more than 1 cm inside the chair (engine 0.15: 1.11 cm at +13 ms, a later fall whose knee
    hit the face with 4.2 kN; engine 0.16 ends a decided fall where it lands against the chair,
    `outcome.stop_at_fallen_onto_chair`), and some knees reach it (the test checks something)."""
    model = synstand.Model.default()
    shifts = np.round(np.arange(-0.2, 0.2005, 0.001), 3)
    line = [(["synergy.3.onset_shift_s"], shifts[:, None])]
    r = _core.SweepEngine(model.core, line, 10.0, 2).run(0, len(shifts))
    depth = r["metrics"][:, METRICS.index("max_knee_chair_depth_m")]
    assert depth.max() <= 0.01, (shifts[depth.argmax()], depth.max())
    assert (depth > 0.005).sum() > 10, depth.max()
    landed = r["stop_reason"] == STOP_REASONS.index("fallen_onto_chair")
    assert 0.013 in shifts[landed]


@pytest.mark.xfail(
    strict=True,
    reason=(
        "known gap (issue 11 item 4, docs/results.md): in the bundled grids' failed rises the "
        "300 kN/m face holds knees that push back on it with 3-4.4 kN 1-2.5 cm deep before any "
        "fall is decided (engine 0.16: 2,454 runs > 1 cm, none of which stays up); onset_d1_d3's "
        "point 6024 (δ1 +170 ms, δ3 -50 ms) rises off its shins behind the heels and falls back "
        "over the chair, 1.36 cm deep"
    ),
)
def test_a_rise_off_the_shins_keeps_the_knee_out_of_the_chair() -> None:
    """Issue 11 item 4 where the knee pushes on the face before any fall is decided."""
    model = synstand.Model.default()
    o = synstand.simulate(model, onset_shifts_s={1: 0.17, 3: -0.05}, duration_s=3.0, record=False).outcome
    assert o.metrics["max_knee_chair_depth_m"] <= 0.01, o.metrics["max_knee_chair_depth_m"]


def test_the_chair_frame_holds_the_rise_off_the_shins() -> None:
    """The frame behind the face's padding (`chair.face_frame_stiffness_npm`, the `chair_frame`
    variant's 3 MN/m; docs/results.md "A chair face with a frame") holds the knee of the gap above
    within 1 cm, where the face alone lets it 1.36 cm deep; the knee does get past the padding
    (the frame is what holds it)."""
    shifts = {1: 0.17, 3: -0.05}
    default = synstand.Model.default()
    framed = default.replace({"chair.face_frame_stiffness_npm": 3e6})
    padding = framed.get("chair.face_padding_m")
    depth = {
        name: synstand.simulate(m, onset_shifts_s=shifts, duration_s=3.0, record=False).outcome.metrics[
            "max_knee_chair_depth_m"
        ]
        for name, m in (("face", default), ("frame", framed))
    }
    assert depth["face"] > 0.01, depth
    assert padding < depth["frame"] <= 0.01, depth
