"""Issue 11 item 4 at the chair: no point of the body inside it (docs/calibration.md H20, H23).

`max_knee_face_depth_m` is how far the knee gets behind the chair's front face, the whole run
(its exactness against the recorded θ: crates/synstand-core/tests/engine/outcome_labels.rs).
"""

from __future__ import annotations

import pytest

import synstand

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


@pytest.mark.xfail(
    strict=True,
    reason=(
        "known gap (issue 11 item 4, docs/calibration.md H23, H31, H32, H38): the 300 kN/m face "
        "holds the knee within 1.11 cm on engines 0.14-0.15 (δ3 = +13 ms, the deepest of a 1 ms scan "
        "over ±200 ms; engine 0.13: 1.11 cm at -118 ms, impacts of up to 3.9 kN; engine 0.12: "
        "1.33 cm, 4.7 kN); engine 0.11's 10 kN/m face let it sink 10.3 cm; over the bundled sweeps "
        "(engine 0.15) up to 3.36 cm, in runs that fail or fall"
    ),
)
def test_the_default_keeps_the_knee_out_of_the_chair() -> None:
    """Issue 11 item 4 on the default model: no knee more than 1 cm inside the chair (at the
    shifts above and at the deepest of a 1 ms δ3 scan, +13 ms)."""
    depths = _depths(synstand.Model.default(), (*SHIFTS_S, 0.013))
    assert max(depths.values()) <= 0.01, depths
