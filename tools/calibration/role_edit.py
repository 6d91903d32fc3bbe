"""Step 6b of `tools.calibration.nominal`: the torque-aware refit edited into the paper's synergy roles.

The torque-aware refit (step 6, `models/torque_refit_synergies.toml`) drives the reference motion
well but is not the paper's structure: it carries the lumbar extensors (ES 0.33, LD 0.92) in S2,
whose pattern is the reference motion's lumbar-extension need, and leaves S3 as VAS + GMA + RA
(ES 0.11 of VAS). A subject generated from it cannot show S3 = VAS + ES, whatever the extraction
does: eq. (15) makes every trial's activations torque-consistent, so ES follows the lumbar need
and NMF groups it with whatever synergy has that time course (issue 3 note).

`edit` turns the refit into the reference subject's ground truth (`models/provisional_synergies.toml`)
with the paper's roles (docs/model.md §9: S1 RA, S2 TA, S3 VAS + ES, S4 SOL, in order 1 → 4):

1. the lumbar extensors of S2 move to S3, with the same activation (scaled by S2's over S3's
   amplitude), and S3's LD becomes ES of the same lumbar torque (F_max · r ratio);
2. S1's ankle co-contraction (TA with SOL/GAS, which the extraction would put into S4 as a
   secondary burst before seat-off) is set to `s1_weights`; S3's RA to `s3_ra`; S2's ES to `s2_es`;
3. the trapezoids of S2 (earlier and shorter: TA pulls the shank forward before seat-off, as in the
   paper), S3 (its fall) and S4 (later and stronger: SOL decelerates the CoM after seat-off) are
   moved and scaled;
4. each column is renormalised to unit max, the amplitude absorbing the scale.

The numbers of `PAPER_ROLES` were chosen by a search over 13 parameters of this edit (a
random-walk search, `scripts/search_role_edit.py`) whose score needed, at once: the
edited set passes the paper's Fig. 8 check in the model; and `synstand subject generate` +
`synstand extract` on it choose N = 4 by the paper's rule, find S3 = VAS + ES and S4 after S3,
and the extracted set passes Fig. 8 too. The ground truth is therefore a design, tuned so the
synthetic subject has the paper's structure; recovering it shows that the pipeline recovers what
was put in, not the paper's physiology.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from synstand import _core

MUSCLES = list(_core.MUSCLE_NAMES)
TIMES = ("onset_s", "rise_end_s", "plateau_end_s", "offset_s")


@dataclass(frozen=True)
class RoleEdit:
    """The parameters of the role edit (step 6b); see the module doc."""

    s1_weights: Mapping[str, float] = field(default_factory=lambda: {"TA": 0.5, "SOL": 0.08, "GAS": 0.06})
    s2_es: float = 0.0  # ES weight left in S2
    s2_shift_s: float = 0.0  # S2's four times move by this …
    s2_duration_scale: float = 1.0  # … and its rise, plateau and fall durations scale by this
    s2_amplitude_scale: float = 1.0
    s3_ra: float | None = None  # S3's RA weight (None: as in the refit)
    s3_amplitude_scale: float = 1.0
    s3_plateau_end_shift_s: float = 0.0  # S3's plateau end and offset move by this …
    s3_fall_change_s: float = 0.0  # … and its offset by this more
    s4_shift_s: float = 0.0
    s4_rise_plateau_scale: float = 1.0  # S4's rise and plateau durations (its long fall keeps its end)
    s4_amplitude_scale: float = 1.0

    def as_provenance(self) -> dict[str, Any]:
        """The edit as a provenance table (rounded)."""
        d = asdict(self)
        d["s1_weights"] = dict(self.s1_weights)
        return {k: v for k, v in d.items() if v is not None}


def lumbar_torque_per_activation(model: Any, muscle: str) -> float:
    """|F_max · r_trunk| (N·m at full activation, moment arm constant)."""
    return abs(model.get(f"muscles.{muscle}.f_max_n") * model.get(f"muscles.{muscle}.moment_arm_m.trunk"))


def edit(
    model: Any, w: Any, patterns: Sequence[Mapping[str, float]], e: RoleEdit
) -> tuple[np.ndarray, list[dict[str, float]]]:
    """The edited (W (12, 4), trapezoids); `w`, `patterns`: the torque-aware refit, paper-numbered."""
    w = np.array(w, dtype=float)
    p = [dict(x) for x in patterns]
    if w.shape != (12, 4) or len(p) != 4 or not all(all(k in x for k in TIMES + ("amplitude",)) for x in p):
        raise ValueError(
            f"role edit: needs four trapezoid synergies over the 12 muscles, got W {w.shape} "
            f"and {len(p)} patterns"
        )
    ix = {m: i for i, m in enumerate(MUSCLES)}
    a2, a3 = p[1]["amplitude"], p[2]["amplitude"]
    for m in ("ES", "LD"):  # 1. S2's lumbar extensors → S3, same activation
        w[ix[m], 2] += w[ix[m], 1] * a2 / a3
        w[ix[m], 1] = 0.0
    ratio = lumbar_torque_per_activation(model, "LD") / lumbar_torque_per_activation(model, "ES")
    w[ix["ES"], 2] += w[ix["LD"], 2] * ratio  # … and S3's LD as ES of the same lumbar torque
    w[ix["LD"], 2] = 0.0
    for m, v in e.s1_weights.items():  # 2.
        w[ix[m], 0] = v
    w[ix["ES"], 1] = e.s2_es
    if e.s3_ra is not None:
        w[ix["RA"], 2] = e.s3_ra
    on2 = p[1]["onset_s"]  # 3.
    for k in TIMES:
        p[1][k] = on2 + e.s2_shift_s + (patterns[1][k] - on2) * e.s2_duration_scale
    p[1]["amplitude"] *= e.s2_amplitude_scale
    p[2]["plateau_end_s"] += e.s3_plateau_end_shift_s
    p[2]["offset_s"] += e.s3_plateau_end_shift_s + e.s3_fall_change_s
    p[2]["amplitude"] *= e.s3_amplitude_scale
    on4 = p[3]["onset_s"]
    for k in ("rise_end_s", "plateau_end_s"):
        p[3][k] = on4 + (patterns[3][k] - on4) * e.s4_rise_plateau_scale
    for k in TIMES:
        p[3][k] += e.s4_shift_s
    p[3]["amplitude"] *= e.s4_amplitude_scale
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError("role edit: the edited weights must be finite and ≥ 0")
    scale = w.max(axis=0)  # 4.
    scale = np.where(scale > 0, scale, 1.0)
    for j in range(4):
        p[j]["amplitude"] *= float(scale[j])
        if not p[j]["onset_s"] < p[j]["rise_end_s"] <= p[j]["plateau_end_s"] < p[j]["offset_s"]:
            raise ValueError(
                f"role edit: S{j + 1}'s trapezoid times are out of order: "
                f"{[round(p[j][k], 4) for k in TIMES]}"
            )
    return w / scale, p


#: The edit that gives the reference subject's ground truth (see the module doc; rounded to 3 decimals).
PAPER_ROLES = RoleEdit(
    s1_weights={"TA": 0.381, "SOL": 0.051, "GAS": 0.038},
    s2_es=0.05,
    s2_shift_s=-0.209,
    s2_duration_scale=0.921,
    s2_amplitude_scale=0.723,
    s3_ra=0.979,
    s3_amplitude_scale=1.178,
    s3_plateau_end_shift_s=0.031,
    s3_fall_change_s=-0.295,
    s4_shift_s=0.307,
    s4_rise_plateau_scale=1.201,
    s4_amplitude_scale=2.175,
)
