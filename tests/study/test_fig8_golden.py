"""The headline result, pinned: the default model's Fig. 8 (label, strategy, stays up to 10 s per
δ3). A golden test: update it on purpose, with the Fig. 8 table of docs/results.md, when the model changes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import synstand
from synstand.study import fig8

#: δ3 (s) → (label, strategy, stays_up): engine 0.14 (the one chain with no hand edit: truth by the
#: calibration rule → reference subject → extraction → the rule, docs/calibration.md H33: a
#: prediction, measured after its set was adopted; two of the paper's five labels, −50 and 0 ms,
#: the window where the body stands lying ≈ 100 ms earlier than the paper's). Engine 0.13's is the
#: role_edit variant's, engine 0.12's the srs_blind variant's, engine 0.11's the soft_face
#: variant's, engine 0.10's the hard_switch variant's, engine 0.6's the pinned_feet variant's,
#: engine 0.5's the per_joint_pd variant's, engine 0.4's the linear_stance variant's, engine
#: 0.3's the yield_brake variant's.
GOLDEN = {
    -0.10: ("stood_up", "momentum", False),
    -0.05: ("stood_up", "momentum", True),
    0.0: ("stood_up", "momentum", True),
    0.05: ("fell_forward", "none", False),
    0.10: ("fell_forward", "none", False),
}


@pytest.mark.parametrize("shift_s", sorted(GOLDEN))
def test_default_model_fig8(model: synstand.Model, shift_s: float) -> None:
    assert model.get("simulation.duration_s") == 10.0
    r = synstand.simulate(model, onset_shifts_s={3: shift_s}, duration_s=10.0, record=False)
    assert (r.outcome.label, r.outcome.strategy, r.outcome.stays_up) == GOLDEN[shift_s]


def test_minus_100_ms_reaches_eta_where_the_paper_never_does(model: synstand.Model) -> None:
    """The paper's −100 ms never reaches η. The default's (engine 0.14) reaches it by momentum and
    falls after its success, as the pinned_feet variant's (engine 0.6) does (a missed claim,
    pinned); engine 0.13's (the role_edit variant) falls forward before it, as engine 0.11's
    (soft_face) did."""
    eta = model.get("outcome.height_threshold_m")
    for m in (model, synstand.Model.variant("pinned_feet")):
        r = synstand.simulate(m, onset_shifts_s={3: -0.10}, duration_s=10.0, record=False)
        assert r.outcome.metrics["max_com_height_m"] >= eta
        assert r.outcome.label == "stood_up" and not r.outcome.stays_up
        assert np.isfinite(r.outcome.metrics["fall_time_s"])
    role_edit = synstand.Model.variant("role_edit")
    r = synstand.simulate(role_edit, onset_shifts_s={3: -0.10}, duration_s=10.0, record=False)
    assert r.outcome.label != "stood_up"
    assert r.outcome.metrics["max_com_height_m"] < eta
    assert not np.isfinite(r.outcome.metrics["time_com_reaches_eta_s"])


def test_the_results_page_holds_the_table_of_these_runs(model: synstand.Model, repo_root: Path) -> None:
    """docs/results.md's Fig. 8 table is the one `python -m tools.results_table` computes now."""
    page = (repo_root / "docs" / "results.md").read_text()
    assert fig8.table_markdown(model) in page, "regenerate it: python -m tools.results_table"


#: The earlier defaults, kept as variants, and the rejected static_seat model (docs/results.md, their
#: sections): variant → (a parameter that tells it from the default and its value, δ3 (s) → (label,
#: strategy, stays_up)).
GOLDEN_VARIANTS = {
    # engine 0.13: the same model, its nominal set calibrated from the role-edited reference subject
    "role_edit": (
        ("synergy.4.amplitude", 0.23403224100100817),
        {
            -0.10: ("fell_forward", "none", False),
            -0.05: ("fell_forward", "none", False),
            0.0: ("stood_up", "stabilisation", True),
            0.05: ("stood_up", "stabilisation", True),
            0.10: ("stood_up", "stabilisation", True),
        },
    ),
    # engine 0.12: the stance stage's internal model without the short-range stiffness (H32's set)
    "srs_blind": (
        ("stance.srs_in_model", 0.0),
        {
            -0.10: ("unable_to_lift", "none", False),
            -0.05: ("fell_backward", "none", False),
            0.0: ("stood_up", "stabilisation", True),
            0.05: ("stood_up", "stabilisation", True),
            0.10: ("stood_up", "stabilisation", False),
        },
    ),
    # engine 0.11: the chair's soft front face, the two-stage rule's set with the face priced in stage 1
    "soft_face": (
        ("chair.face_stiffness_npm", 10000.0),
        {
            -0.10: ("fell_forward", "none", False),
            -0.05: ("fell_forward", "none", False),
            0.0: ("stood_up", "momentum", True),
            0.05: ("fell_forward", "none", False),
            0.10: ("fell_forward", "none", False),
        },
    ),
    # engine 0.10: the hard switch to the stance controller, the rule's set with bounds as prices
    "hard_switch": (
        ("stance.feedback_ramp_time_constant_s", 0.0),
        {
            -0.10: ("unable_to_lift", "none", False),
            -0.05: ("stood_up", "momentum", True),
            0.0: ("stood_up", "stabilisation", True),
            0.05: ("stood_up", "stabilisation", True),
            0.10: ("stood_up", "stabilisation", True),
        },
    ),
    # engine 0.6: the paper's feet pinned to the floor
    "pinned_feet": (
        ("foot.cop_limit", 0.0),
        {
            -0.10: ("stood_up", "stabilisation", False),
            -0.05: ("stood_up", "stabilisation", True),
            0.0: ("stood_up", "stabilisation", True),
            0.05: ("stood_up", "stabilisation", True),
            0.10: ("stood_up", "stabilisation", True),
        },
    ),
    # docs/calibration.md H47 (not adopted): the chair's frame behind the face's padding, and the
    # rule's step 10 on that body (seed 0; its best search was seed 1's)
    "chair_frame": (
        ("synergy.4.amplitude", 0.04919208547846084),
        {
            -0.10: ("stood_up", "momentum", True),
            -0.05: ("stood_up", "momentum", True),
            0.0: ("stood_up", "momentum", True),
            0.05: ("fell_forward", "none", False),
            0.10: ("fell_forward", "none", False),
        },
    ),
    # docs/calibration.md H14 (not adopted): static friction on the seat; the strategy changes
    # along δ3 (momentum below −56.4 ms), and every one of the five stands and stays up
    "static_seat": (
        ("chair.static_friction", 1.0),
        {
            -0.10: ("stood_up", "momentum", True),
            -0.05: ("stood_up", "stabilisation", True),
            0.0: ("stood_up", "stabilisation", True),
            0.05: ("stood_up", "stabilisation", True),
            0.10: ("stood_up", "stabilisation", True),
        },
    ),
    # engine 0.3: the short-range stiffness without history
    "yield_brake": (
        ("intrinsic.bond_recovery_time_constant_s", 0.0),
        {
            -0.10: ("fell_backward", "none", False),
            -0.05: ("fell_backward", "none", False),
            0.0: ("stood_up", "stabilisation", True),
            0.05: ("stood_up", "stabilisation", True),
            0.10: ("stood_up", "stabilisation", True),
        },
    ),
    # engine 0.5: the rise's postural PD with per-joint gains
    "per_joint_pd": (
        ("postural.inertia_gains", 0.0),
        {
            -0.10: ("fell_backward", "none", False),
            -0.05: ("fell_backward", "none", False),
            0.0: ("stood_up", "stabilisation", True),
            0.05: ("fell_forward", "none", False),
            0.10: ("fell_forward", "none", False),
        },
    ),
    # engine 0.4: the stance stage's linear prediction only
    "linear_stance": (
        ("stance.nonlinear_every_steps", 0.0),
        {
            -0.10: ("fell_forward", "none", False),
            -0.05: ("stood_up", "stabilisation", False),
            0.0: ("stood_up", "stabilisation", True),
            0.05: ("stood_up", "stabilisation", False),
            0.10: ("fell_backward", "none", False),
        },
    ),
}


@pytest.mark.parametrize(
    ("variant", "shift_s"), [(v, d) for v, (_, golden) in GOLDEN_VARIANTS.items() for d in sorted(golden)]
)
def test_variant_keeps_its_fig8(variant: str, shift_s: float) -> None:
    (path, value), golden = GOLDEN_VARIANTS[variant]
    v = synstand.Model.variant(variant)
    assert v.get(path) == value
    r = synstand.simulate(v, onset_shifts_s={3: shift_s}, duration_s=10.0, record=False)
    assert (r.outcome.label, r.outcome.strategy, r.outcome.stays_up) == golden[shift_s]
