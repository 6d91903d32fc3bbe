# Over 400 lines: three commands and the result tables they print.
"""`synstand subject generate` and `synstand extract`: the data side (issue 3)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import click
import numpy as np
from rich.console import Console
from rich.table import Table

from synstand._core import MUSCLE_NAMES
from synstand.cli._common import (
    FINITE_FLOAT,
    FORCE_OPTION,
    MODEL_OPTION,
    check_output,
    load_model,
    progress_bar,
    stage_progress,
)
from synstand.data import extract, subject
from synstand.data.extract import TrialsExtraction
from synstand.data.synergy_file import read_synergy_toml

SYNTHETIC_WARNING = (
    "These trials are synthetic (the reference subject, built from known synergies): the result "
    "shows that the "
    "pipeline recovers what was put in, not the paper's physiology."
)


SYNERGY_OUT_OPTION = click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="synergy model file to write (TOML)",
)


@click.group("subject")
def subject_group() -> None:
    """The reference subject: synthetic sit-to-stand trials (C3D) with known synergies."""


@subject_group.command("generate")
@click.option(
    "--trials",
    "n_trials",
    type=click.IntRange(1, 1000),
    default=17,
    show_default=True,
    help="number of trials",
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True, help="output folder")
@MODEL_OPTION
@click.option(
    "--synergies",
    "syn_path",
    type=click.Path(exists=True, dir_okay=False),
    default=None,
    help="ground-truth synergy file (default: models/provisional_synergies.toml for the default "
    "model, else the model's synergies)",
)
@click.option(
    "--no-torque-consistency",
    is_flag=True,
    help="EMG from the synergy drive itself, not its projection onto the motion's torques",
)
@click.option(
    "--motion",
    type=click.Choice(subject.MOTIONS),
    default="reference",
    show_default=True,
    help="the trials' motion: the model's reference motion re-timed and bent, or the model's own "
    "closed-loop runs with the trial variability (draws that do not stand are redrawn)",
)
@FORCE_OPTION
def generate_cmd(
    n_trials: int,
    seed: int,
    out: Path,
    model_path: str | None,
    syn_path: str | None,
    no_torque_consistency: bool,
    motion: str,
    force: bool,
) -> None:
    """Write TRIALS synthetic trials (C3D: markers 200 Hz, seat and feet plates, EMG 1 kHz) + ground truth."""
    check_output(out, [model_path, syn_path], force=force)
    model = load_model(model_path)
    if syn_path:
        model = model.with_synergies(syn_path)
    elif (
        model_path is None
    ):  # the default model's nominal set is extracted from this subject: its truth is the provisional set
        model = subject.provisional_model(model)
    with progress_bar() as prog:
        task = prog.add_task("generating trials", total=n_trials)
        s = subject.generate(
            out,
            n_trials=n_trials,
            seed=seed,
            model=model,
            torque_consistent=not no_torque_consistency,
            motion=motion,
            progress=lambda d, t: prog.update(task, completed=d),
        )
    con = Console()
    so = [x for x in s["seat_off_s"]]
    con.print(
        f"wrote {n_trials} trials to {out}/ (trial_01.c3d …), mapping.toml, ground_truth.npz, "
        "ground_truth_synergies.toml"
    )
    con.print(
        f"seat-off {min(so):.3f} … {max(so):.3f} s (trial time); ground truth: "
        f"{s['W'].shape[1]} synergies of model '{model.name}'"
    )
    if motion == "simulated":
        con.print(
            f"closed-loop trials: {sum(s['attempts'])} runs drawn for {n_trials} that stood and stayed up"
        )
    if motion == "reference":
        t = Table(
            title="the model's reference motion (all trials are built on it) vs docs/model.md's "
            "literature ranges"
        )
        for c in ("quantity", "value", "range", ""):
            t.add_column(c)
        for k, v in subject.shape_report(model).items():
            lo, hi = subject.SHAPE_RANGES[k]
            t.add_row(
                k, f"{v:.3g}", f"{lo:g} … {hi:g}", "ok" if lo <= v <= hi else "[yellow]outside[/yellow]"
            )
        con.print(t)
    con.print(f"[yellow]{SYNTHETIC_WARNING}[/yellow]", soft_wrap=True)


@subject_group.command("synergies")
@SYNERGY_OUT_OPTION
@click.option("--trials", "n_trials", type=click.IntRange(1, 1000), default=17, show_default=True)
@click.option(
    "--seed", type=int, default=0, show_default=True, help="seed of the trials and of the NMF restarts"
)
@click.option("--restarts", type=click.IntRange(1, 1000), default=10, show_default=True)
@click.option(
    "--keep",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="keep the generated trials in this folder",
)
@MODEL_OPTION
@FORCE_OPTION
def synergies_cmd(
    out: Path, n_trials: int, seed: int, restarts: int, keep: Path | None, model_path: str | None, force: bool
) -> None:
    """Regenerate a synergy model from the reference subject: generate → extract, one seed.

    Same seed, same model → the same file, byte for byte. The trials are synthetic: the synergies
    are the pipeline's recovery of the model's own, not the paper's physiology."""
    check_output(out, [model_path], force=force)
    if keep is not None:
        check_output(keep, [model_path, out], force=force, option="--keep")
    model = load_model(model_path)
    truth = model if model_path is not None else subject.provisional_model(model)
    with tempfile.TemporaryDirectory() as tmp:
        folder = keep if keep is not None else Path(tmp)
        with progress_bar() as prog:
            task = prog.add_task("generating trials", total=n_trials)
            s = subject.generate(
                folder,
                n_trials=n_trials,
                seed=seed,
                model=truth,
                progress=lambda d, t: prog.update(task, completed=d),
            )
            labels = {"read": "reading C3D", "kinematics": "kinematics + EMG", "nmf": "NMF N = 1 … 8"}
            cb = stage_progress(prog, labels)

            ex = extract.from_trials(s["trials"], model=model, restarts=restarts, seed=seed, progress=cb)
        path = extract.write_extraction(
            out,
            ex,
            extra_provenance={
                "command": f"synstand subject synergies --trials {n_trials} --seed {seed} "
                f"--restarts {restarts}"
            },
        )
        _summary(ex, path)


def _recovery(con: Console, ex: TrialsExtraction, truth: Path) -> None:
    """Recovery of the generator's ground truth (synthetic trials only)."""
    d = read_synergy_toml(truth)
    gt = d["W"]
    # the synergy files may differ (the subject's truth is the provisional set); the motion must not
    strip = lambda src: {k: v for k, v in src.items() if "synergies" not in k}  # noqa: E731
    gen_sources = strip(d["provenance"].get("model_sources", {}))
    if gen_sources and gen_sources != strip(ex.model_info.get("sources", {})):
        con.print(
            "[yellow]note: the trials were generated with a different model version (data "
            "hashes differ) than the one used "
            "for this extraction[/yellow]",
            soft_wrap=True,
        )
    rows = ex.prepared.measured if ex.source == "emg" else np.ones(12, bool)
    idx, cos = extract.match(gt[rows], ex.W12[rows])
    t = Table(
        title=f"recovery of the ground truth ({truth.name}; cosine similarity of "
        f"W{'' if ex.source == 'activations' else ' on the recorded muscles'})"
    )
    for c in ("true synergy", "dominant muscles", "matched", "cosine"):
        t.add_column(c)
    for j in range(gt.shape[1]):
        order = np.argsort(-gt[:, j])
        dom = ", ".join(
            f"{MUSCLE_NAMES[i]} {gt[i, j]:.2f}" for i in order[:4] if gt[i, j] >= 0.25 * gt[:, j].max()
        )
        t.add_row(
            f"T{j + 1}", dom, "—" if idx[j] < 0 else f"S{idx[j] + 1}", "—" if idx[j] < 0 else f"{cos[j]:.3f}"
        )
    con.print(t)
    con.print(f"true N = {gt.shape[1]}, chosen N = {ex.analysis.n}")


def _summary(ex: TrialsExtraction, out: Path) -> None:
    a, p = ex.analysis, ex.prepared
    con = Console()
    muscles = (
        list(MUSCLE_NAMES)
        if ex.source == "activations"
        else [m for m, k in zip(MUSCLE_NAMES, p.measured) if k]
    )
    t = Table(
        title=f"R² (uncentred VAF) by N — {len(p.names)} trials, NMF per trial, "
        f"{a.settings['restarts']} restarts"
    )
    for c in ("N", "mean R²", "min", "max", "ΔR² to N+1", "p (Holm) N vs N+1"):
        t.add_column(c, justify="right")
    for k in sorted(a.r2):
        v = a.r2[k]
        d = a.choice.step_delta.get(k)
        pv = a.choice.step_p_holm.get(k)
        mark = " ←" if k == a.n else ""
        t.add_row(
            f"{k}{mark}",
            f"{v.mean():.4f}",
            f"{v.min():.4f}",
            f"{v.max():.4f}",
            "" if d is None else f"{d:+.4f}",
            "" if pv is None else f"{pv:.2g}",
        )
    con.print(t)
    con.print(f"one-way ANOVA across N: F = {a.choice.anova_f:.4g}, p = {a.choice.anova_p:.3g}")
    con.print(
        f"chosen N = [bold]{a.n}[/bold] (rule: "
        f"{a.choice.rule}{'' if a.choice.met else '; NOT met: largest N tried'}); "
        f"the common VAF ≥ 90 % rule gives N = {a.n_vaf90}",
        soft_wrap=True,
    )
    s = Table(title=f"synergies ({ex.source}; activation order; times relative to seat-off)")
    for c in (
        "synergy",
        "dominant muscles (weight)",
        "onset",
        "rise end",
        "plateau end",
        "offset",
        "amplitude",
        "fit R²",
    ):
        s.add_column(c)
    for j in range(a.n):
        order = np.argsort(-a.W[:, j])
        dom = ", ".join(f"{muscles[i]} {a.W[i, j]:.2f}" for i in order[:4] if a.W[i, j] >= 0.25)
        tr = a.trapezoids[j]
        s.add_row(
            f"S{j + 1}",
            dom,
            f"{tr['onset_s']:+.3f}",
            f"{tr['rise_end_s']:+.3f}",
            f"{tr['plateau_end_s']:+.3f}",
            f"{tr['offset_s']:+.3f}",
            f"{tr['amplitude']:.3f}",
            f"{tr['r2']:.3f}",
        )
    con.print(s)
    sol = p.solution
    con.print(
        f"eq. (15): {len(sol.feasible)} frames, {sol.n_infeasible} infeasible (least violation, "
        "max |residual| "
        f"{np.abs(sol.residual[~sol.feasible]).max() if sol.n_infeasible else 0.0:.3g} N·m); "
        "feasible frames max |residual| "
        f"{sol.max_residual_feasible_nm:.2g} N·m"
    )
    pt = Table(title="per trial: seat-off, force plates vs the model's reactions (RMS residual, N), eq. (15)")
    for c in (
        "trial",
        "seat-off (s)",
        "hip marker − plate (ms)",
        "seat fwd",
        "seat up",
        "feet fwd",
        "feet up",
        "infeasible frames",
    ):
        pt.add_column(c, justify="right")
    s_, n_ = len(p.names), len(p.t_rel)
    infe = (~sol.feasible).reshape(s_, n_).sum(axis=1)
    seat = p.plate_residual_rms_n.get("seat", np.full((s_, 2), np.nan))
    feet = p.plate_residual_rms_n.get("feet", np.full((s_, 2), np.nan))
    for k, name in enumerate(p.names):
        pt.add_row(
            name,
            f"{p.seat_off_s[k]:.3f}",
            f"{(p.seat_off_marker_s[k] - p.seat_off_s[k]) * 1e3:+.0f}",
            f"{seat[k, 0]:.1f}",
            f"{seat[k, 1]:.1f}",
            f"{feet[k, 0]:.1f}",
            f"{feet[k, 1]:.1f}",
            f"{infe[k]}/{n_}",
        )
    con.print(pt)
    for plate, r in p.plate_residual_rms_n.items():
        con.print(
            f"{plate} plate vs model reaction: RMS residual forward {r[:, 0].mean():.1f} N, up "
            f"{r[:, 1].mean():.1f} N (mean over trials)"
        )
    con.print(
        "seat-off: plate vs hip marker differ by "
        f"{np.nanmean(np.abs(p.seat_off_marker_s - p.seat_off_s)) * 1e3:.1f} ms on average; "
        f"EMG normalised to {p.normalisation}; pooled R² of the shared W: {a.pooled_r2:.4f}"
    )
    con.print(
        f"wrote {out} (times mapped to simulation time: seat-off ↦ {ex.t_seat_off_model_s:.3f} "
        "s, the model reference's)"
    )
    a0, a1 = ex.reference_movement_s
    con.print(
        f"the model's reference motion moves from {a0:+.2f} to {a1:+.2f} s around its seat-off; "
        "analysis window "
        f"{ex.window_s[0]:+.2f} … {ex.window_s[1]:+.2f} s"
        + (
            " [yellow](the window cuts the movement: widen it with --window)[/yellow]"
            if ex.window_cuts_movement
            else " (covers it)"
        ),
        soft_wrap=True,
    )
    truth = Path(ex.paths[0]).parent / "ground_truth_synergies.toml"
    if ex.synthetic and truth.is_file():
        _recovery(con, ex, truth)
    if ex.synthetic:
        con.print(f"[yellow]{SYNTHETIC_WARNING}[/yellow]", soft_wrap=True)


@click.command("extract")
@click.argument("trials", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False))
@SYNERGY_OUT_OPTION
@click.option(
    "--mapping",
    type=click.Path(exists=True, dir_okay=False),
    default=None,
    help="label-mapping TOML (default: mapping.toml beside the first trial, else the reference "
    "subject's labels)",
)
@MODEL_OPTION
@click.option(
    "--restarts", type=click.IntRange(1, 1000), default=10, show_default=True, help="NMF restarts per fit"
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "--n-max", type=click.IntRange(1, 12), default=8, show_default=True, help="NMF for N = 1 … n-max"
)
@click.option(
    "--n", "n_forced", type=click.IntRange(1, 12), default=None, help="force N instead of the paper's rule"
)
@click.option(
    "--window",
    nargs=2,
    type=FINITE_FLOAT,
    default=None,
    help="analysis window around seat-off, s (default -1.0 1.5)",
)
@click.option(
    "--source",
    type=click.Choice(["activations", "emg"]),
    default="activations",
    show_default=True,
    help="analyse eq. (15) activations (paper) or the normalised EMG envelopes",
)
@click.option(
    "--patterns", type=click.Choice(["trapezoid", "sampled"]), default="trapezoid", show_default=True
)
@click.option(
    "--open-loop",
    is_flag=True,
    help="muscles supply the whole needed torque (do not subtract the closed loop's along the motion)",
)
@click.option(
    "--muscle-scale",
    type=click.Choice(["peak", "none"]),
    default="peak",
    show_default=True,
    help="NMF of each muscle scaled to its session peak (then mapped back to activation units), "
    "or of the raw activations",
)
@click.option(
    "--trapezoid-floor",
    "floor",
    type=click.Choice(["subtract", "none"]),
    default="subtract",
    show_default=True,  # = extract.TRIALS_FLOOR
    help="fit each temporal pattern as a constant floor (EMG baseline noise) + trapezoid and "
    "drive with the trapezoid, or fit the trapezoid alone",
)
@click.option(
    "--postural-replay",
    is_flag=True,
    help="also subtract the model's delayed PID torque replayed along each trial (until its stance "
    "stage would engage; docs/calibration.md H41)",
)
@FORCE_OPTION
def extract_cmd(
    trials,
    out: Path,
    mapping,
    model_path,
    restarts,
    seed,
    n_max,
    n_forced,
    window,
    source,
    patterns,
    open_loop,
    muscle_scale,
    floor,
    postural_replay,
    force,
) -> None:
    """Extract a synergy model from TRIALS (C3D) and write it as OUT."""
    check_output(out, [*trials, mapping, model_path], force=force)
    model = load_model(model_path)
    win = extract.DEFAULT_WINDOW_S if window is None else (float(window[0]), float(window[1]))
    if not win[0] < 0 < win[1]:
        raise click.BadParameter(
            f"window {win}: must contain seat-off (start < 0 < end)", param_hint="--window"
        )
    with progress_bar() as prog:
        cb = stage_progress(
            prog, {"read": "reading C3D", "kinematics": "kinematics + EMG", "nmf": "NMF N = 1 … max"}
        )

        ex = extract.from_trials(
            list(trials),
            mapping=mapping,
            model=model,
            window_s=win,
            n_range=range(1, n_max + 1),
            restarts=restarts,
            seed=seed,
            n=n_forced,
            source=source,
            closed_loop=not open_loop,
            muscle_scale=muscle_scale,
            floor=floor,
            progress=cb,
            postural_replay=postural_replay,
        )
    path = extract.write_extraction(out, ex, kind=patterns)
    _summary(ex, path)


def register(group: click.Group) -> None:
    """Add `subject` and `extract` to the `synstand` group."""
    group.add_command(subject_group)
    group.add_command(extract_cmd)
