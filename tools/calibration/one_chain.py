"""Issue 8's "one chain, no hand edit", as an experiment: the reference subject's ground truth
derived by the calibration rule instead of the role edit, then the subject → extraction → the
rule again, all on the default model. Writes into its own folder; `models/` is not touched.

`python -m tools.calibration.one_chain --out DIR` from the repository root:

1. truth = the rule (`synstand.study.calibrate`, default settings) from the torque-aware refit
   (`models/torque_refit_synergies.toml`, steps 1–6 of tools/calibration/nominal.py) on the
   default model → DIR/truth.toml;
2. the reference subject (17 trials, seed 0) generated from that truth and extracted on the
   default model (steps 7–9 of nominal.py) → DIR/extracted.toml;
3. the rule from the extracted set → DIR/nominal.toml;
4. the paper's pattern and the δ3 boundaries of each set (`synstand.study.ensemble`) and the
   nominal run's physiology → DIR/one_chain.md.

Each search is checkpointed in DIR (an interrupted run resumes). ≈ 15 min on 2 cores.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import synstand
from synstand.study import calibrate as rule
from synstand.study import ensemble
from tools.calibration.nominal import extract_nominal

PHYSIOLOGY = (
    "com_x_at_seat_off_m",
    "seat_off_time_s",
    "peak_activation",
    "peak_torque_muscle_ankle_nm",
    "peak_torque_muscle_knee_nm",
    "peak_torque_muscle_hip_nm",
    "rise_feedback_share_ankle",
    "rise_feedback_share_knee",
    "rise_feedback_share_hip",
    "rise_feedback_share_trunk",
    "rise_element_dissipation_j",
    "rise_muscle_positive_work_j",
    "tracking_rms_rad",
)


def _calibrated(start: synstand.Model, out: Path, name: str, start_name: str) -> Path:
    path = out / f"{name}.toml"
    if not path.exists():
        settings = rule.Settings()
        res = rule.calibrate(start, settings, threads=2, checkpoint=out / f"{name}.ckpt")
        rule.write(path, start, res, settings, start_name)
    return path


def main(argv: list[str] | None = None) -> None:
    """The command line (see the module doc)."""
    ap = argparse.ArgumentParser(
        prog="python -m tools.calibration.one_chain", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--models", type=Path, default=Path("models"))
    args = ap.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    default = synstand.Model.from_toml(args.models / "default.toml")
    refit = args.models / "torque_refit_synergies.toml"
    truth = _calibrated(default.with_synergies(refit), out, "truth", "models/torque_refit_synergies.toml")
    extracted = out / "extracted.toml"
    if not extracted.exists():
        extract_nominal(default.with_synergies(truth), extracted, seed=0)
    nominal = _calibrated(default.with_synergies(extracted), out, "nominal", "extracted.toml")
    results = [
        ensemble.evaluate(default.with_synergies(p), name, "re-derived")
        for name, p in (("truth", truth), ("extracted", extracted), ("nominal", nominal))
    ]
    m = synstand.simulate(default.with_synergies(nominal)).outcome.metrics
    body_kg = rule.body_mass_kg(default)
    lines = [ensemble.markdown(results), "", "Nominal run (δ3 = 0) of the chain's nominal set:", ""]
    lines += [f"- {k}: {m[k]:.4g}" for k in PHYSIOLOGY]
    lines.append(f"- body mass {body_kg:.1f} kg (per-leg torque = joint torque / 2 / mass)")
    (out / "one_chain.md").write_text("\n".join(lines) + "\n")
    print((out / "one_chain.md").read_text())


if __name__ == "__main__":
    main()
