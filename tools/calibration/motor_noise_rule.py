"""docs/calibration.md H40, its first (diagnostic) step: the calibration rule with motor-noise
members in its ensemble, from the chain's extracted set (step 10 of `make nominal` only; the
reference subject's truth is left as it is), then the result's motor noise (`study/motor_noise.py`).

The members: the nominal body with every synergy's amplitude scaled by an antithetic pair of draws
of σ 8 % (the reference subject's amplitude variability), z from `default_rng(40)`; amplitudes
only, because the rule reads no onset shift (issue 12). Scored as the rule's other bodies.

`python -m tools.calibration.motor_noise_rule --out DIR [--start SET]` from the repository root; writes
DIR/nominal_h40.toml and DIR/noise.json; the search is checkpointed in DIR/nominal.ckpt (an
interrupted run resumes). Not part of `make nominal`: a hypothesis under test."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from synstand.data.subject import Variability
from synstand.model import Model
from synstand.study import calibrate as rule
from synstand.study import motor_noise

#: The reference subject's amplitude variability.
AMPLITUDE_SD = Variability().amplitude_sd
DRAW_SEED = 40


def noise_members(n_synergies: int, pairs: int = 2) -> tuple[tuple[tuple[str, float], ...], ...]:
    """`pairs` antithetic pairs of amplitude draws: (1 + σz, 1 − σz) for each z."""
    z = np.random.default_rng(DRAW_SEED).standard_normal((pairs, n_synergies))
    draws = [1.0 + s * AMPLITUDE_SD * zi for zi in z for s in (1.0, -1.0)]
    return tuple(
        tuple((f"synergy.{k + 1}.amplitude_scale", float(a[k])) for k in range(n_synergies)) for a in draws
    )


def settings(n_synergies: int) -> rule.Settings:
    """The rule's default settings with the motor-noise members after its bodies."""
    base = rule.Settings()
    return dataclasses.replace(base, ensemble=base.ensemble + noise_members(n_synergies))


def main(argv: list[str] | None = None) -> None:
    """The command line (see the module doc)."""
    ap = argparse.ArgumentParser(
        prog="python -m tools.calibration.motor_noise_rule", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--out", type=Path, required=True, help="output and checkpoint folder")
    ap.add_argument("--models", type=Path, default=Path("models"), help="folder of default.toml")
    ap.add_argument(
        "--start",
        type=Path,
        default=None,
        help="start set of the search (default: MODELS/extracted_synergies.toml, the chain's "
        "extraction; H40b starts from H42's closed-loop extraction)",
    )
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    model = Model.from_toml(args.models / "default.toml")
    start_file = args.start or args.models / "extracted_synergies.toml"
    start = model.with_synergies(start_file)
    s = settings(start.n_synergies)
    res = rule.calibrate(start, s, threads=args.threads, checkpoint=args.out / "nominal.ckpt")
    path = rule.write(args.out / "nominal_h40.toml", start, res, s, str(start_file))
    print(f"wrote {path} (cost {res.cost:.2f}, search seed {res.seed}, generation {res.generation})")
    rows = [r.row() for r in motor_noise.run(model.with_synergies(path), threads=args.threads)]
    (args.out / "noise.json").write_text(json.dumps(rows, indent=1) + "\n")
    for r in rows:
        print(f"{r['mode']}: {r['stand_and_stay_up']} of {r['n_draws']} stand and stay up")


if __name__ == "__main__":
    main()
