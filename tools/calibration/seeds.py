"""Issue 8's subject-seed check: the reference subject re-drawn at other seeds (17 trials each),
each extracted as `make nominal` does (steps 7–9), each calibrated by the rule (step 10), and the
paper's Fig. 8 pattern and δ3 boundaries of each result (`synstand.study.ensemble`).

`python -m tools.calibration.seeds --out DIR [--seeds 1 2 3 4 5]` from the repository root
(`make seeds`); writes DIR/seed_<k>_extracted.toml, DIR/seed_<k>_nominal.toml, DIR/seeds.json and
DIR/seeds.md. Each calibration is checkpointed in DIR, so an interrupted run resumes."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from synstand.model import Model
from synstand.study import ensemble
from tools.calibration.nominal import calibrated, extract_nominal


def run_seed(models_dir: Path, out: Path, seed: int, threads: int = 2) -> ensemble.MemberResult:
    """One seed: extract → calibrate → pattern and boundaries on the default model."""
    default = Model.from_toml(models_dir / "default.toml")
    extracted = out / f"seed_{seed}_extracted.toml"
    if not extracted.exists():  # steps 7–9 of `make nominal`, on the default model, at this seed
        extract_nominal(default.with_synergies(models_dir / "provisional_synergies.toml"), extracted, seed)
    nominal = calibrated(  # step 10
        default.with_synergies(extracted),
        out / f"seed_{seed}_nominal.toml",
        extracted.name,
        seed,
        out / f"seed_{seed}.ckpt",
        threads,
    )
    return ensemble.evaluate(
        default.with_synergies(nominal), name=f"subject seed {seed}", synergies="re-derived"
    )


def main(argv: list[str] | None = None) -> None:
    """The command line (see the module doc)."""
    ap = argparse.ArgumentParser(
        prog="python -m tools.calibration.seeds", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--models", type=Path, default=Path("models"), help="folder of default.toml")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    for seed in args.seeds:
        results.append(run_seed(args.models, args.out, seed, args.threads))
        print(f"seed {seed}: pattern {'holds' if results[-1].pattern.holds else 'no'}", flush=True)
    (args.out / "seeds.json").write_text(json.dumps([r.row() for r in results], indent=1) + "\n")
    (args.out / "seeds.md").write_text(ensemble.markdown(results))
    n = sum(r.pattern.holds for r in results)
    print(f"the paper's pattern holds for {n} of {len(results)} subject seeds; {args.out / 'seeds.md'}")


if __name__ == "__main__":
    main()
