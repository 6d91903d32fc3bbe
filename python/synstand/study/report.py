"""report.md of `synstand reproduce`: the claim table, the figures and every number of the run,
in Markdown."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from synstand.data.subject import Variability
from synstand.study import ensemble
from synstand.study.claims import _f, _fig8_cells
from synstand.study.metrics import D3_S, DIAGNOSTIC_SET, SETS, SYNTHETIC_NOTE, run_name

QUICK_NOTE = "Quick mode (fewer trials and NMF restarts: for tests, not for conclusions). "


def _md_escape(s: str) -> str:
    return str(s).replace("|", "\\|")


def claims_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The claim table as Markdown."""
    head = (
        "| claim (docs/model.md §9) | paper | synstand: extracted synergies | holds | synstand: "
        "nominal synergies | holds | our criterion |\n"
        "|---|---|---|---|---|---|---|\n"
    )
    body = "".join(
        f"| {_md_escape(r['claim'])} | {_md_escape(r['paper'])} | {_md_escape(r['extracted']['text'])} | "
        f"**{r['extracted']['holds']}** | {_md_escape(r['nominal']['text'])} | **{r['nominal']['holds']}** | "
        f"{_md_escape(r['criterion'])} |\n"
        for r in rows
    )
    return head + body


def _runs_markdown(summary: Mapping[str, Any], key: str) -> str:
    s = summary["sets"][key]
    head = (
        "| δ3 | label | strategy | stays up | seat-off (s) | x_CoM at lift-off (m) | CoM "
        "reaches η (s) | max CoM height (m) | "
        "feedback share | postural | impedance | postural clipped | angle RMS max (°) "
        "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    out = []
    for name, r in s["runs"].items():
        mt = r["metrics"]
        stays = (
            "yes" if r["stays_up"] else (f"no ({r['fall_direction']})" if r["label"] == "stood_up" else "—")
        )
        out.append(
            f"| {int(round(r['d3_s'] * 1000)):+d} ms | {r['label']} | {r['strategy']} | {stays} "
            f"| {_f(mt.get('seat_off_time_s'))} | "
            f"{_f(mt.get('com_x_at_lift_off_m'))} | {_f(mt.get('time_com_reaches_eta_s'))} | "
            f"{_f(mt.get('max_com_height_m'))} | "
            f"{_f(mt.get('feedback_torque_share'), '.1%')} | {_f(mt.get('postural_torque_share'), '.1%')} | "
            f"{_f(mt.get('impedance_torque_share'), '.1%')} | "
            f"{_f(mt.get('postural_saturation_share'), '.0%')} | "
            f"{max(r['angle_rms_deg'].values()):.2f} |\n"
        )
    return head + "".join(out)


def _synergies_markdown(summary: Mapping[str, Any]) -> str:
    e = summary["extraction"]
    off = e["t_seat_off_model_s"]
    floor = e.get("trapezoid_floor", "none")
    head = (
        "| synergy | dominant muscles (weight ≥ 0.5 of max) | onset | rise end | plateau end | "
        "offset (s, from seat-off) | amplitude | fit R² "
        "| floor b | main-burst onset | secondary burst peak "
        "|\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = []
    for j, tr in enumerate(e["trapezoids_rel_seat_off"]):
        dom = ", ".join(f"{m} {w:.2f}" for m, w in summary["sets"]["extracted"]["dominant"][f"S{j + 1}"])
        mb = tr.get("main_burst_onset_s")
        sp = tr.get("secondary_peak_s")
        rows.append(
            f"| S{j + 1} | {dom} | {tr['onset_s']:+.3f} | {tr['rise_end_s']:+.3f} | "
            f"{tr['plateau_end_s']:+.3f} | "
            f"{tr['offset_s']:+.3f} | {tr['amplitude']:.3f} | {tr['r2']:.3f} | "
            f"{_f(tr.get('floor'), '.3f')} | "
            f"{'—' if mb is None else f'{mb:+.3f}'} | {'—' if sp is None else f'{sp:+.3f}'} |\n"
        )
    return (
        head
        + "".join(rows)
        + (
            f"\nTimes relative to seat-off; in simulation time add {off:.3f} s (the reference "
            "motion's seat-off). The drive is the trapezoid "
            "fitted to the whole mean pattern"
            + (
                " above its floor b (fit c ≈ b + trapezoid; b, the EMG baseline noise, is not in the drive)"
                if floor == "subtract"
                else "; floor b (fit c ≈ b + trapezoid) is a diagnostic, not in the drive"
            )
            + "; the main-burst onset (secondary bursts beyond a valley below 30 % of the peak "
            "clipped) is a diagnostic. A secondary burst before the main one means the synergy is "
            "also active earlier: the trapezoid onset then lies before it, and it is the onset "
            "the order claim uses.\n"
        )
    )


def _r2_markdown(summary: Mapping[str, Any]) -> str:
    e = summary["extraction"]
    head = "| N | mean R² | min | max | Holm p, N vs N+1 |\n|---|---|---|---|---|\n"
    rows = []
    for k in sorted(e["r2_mean"], key=int):
        p = e["step_p_holm"].get(k)
        rows.append(
            f"| {k}{' ←' if int(k) == e['n_chosen'] else ''} | {e['r2_mean'][k]:.4f} | "
            f"{e['r2_min'][k]:.4f} | {e['r2_max'][k]:.4f} | "
            f"{'' if p is None else f'{p:.2g}'} |\n"
        )
    return head + "".join(rows)


def _boundaries_markdown(summary: Mapping[str, Any], figs: Mapping[str, Path]) -> list[str]:
    """Fig. 8 as a prediction: the δ3 boundaries of each set and their spread over the ensemble."""
    bounds = summary.get("boundaries") or {}
    if not bounds:
        return []
    lines = [
        "## Fig. 8 as a prediction: the δ3 boundaries and the ensemble",
        "",
        "Where along δ3 the outcome class (label, strategy, stays up to the horizon) changes, "
        "found on a 5 ms grid of the sweep engine and bisected to 0.5 ms over −200 … +200 ms "
        "(`synstand fig8 --boundaries`, `synstand ensemble`).",
        "",
        "| set | boundaries (ms): class below → above | paper's pattern | distance of the paper's points "
        "to the nearest boundary (ms) |",
        "|---|---|---|---|",
    ]
    for key, b in bounds.items():
        txt = "; ".join(
            f"{x['at_ms']:+.1f} ({x['below'].replace('stood_up-', '')}→{x['above'].replace('stood_up-', '')})"
            for x in b["boundaries"]
        )
        failed = [
            k.removeprefix("criterion: ") for k, v in b.items() if k.startswith("criterion: ") and not v
        ]
        verdict = "holds" if b["pattern_holds"] else "no: " + ", ".join(failed)
        near = ", ".join(f"{p}: {'—' if m is None else f'{m:.1f}'}" for p, m in b["margins_ms"].items())
        lines.append(f"| {key} | {txt or 'none'} | {verdict} | {near} |")
    ens = summary.get("ensemble") or {}
    members = ens.get("members") or []
    if members:
        n = sum(m["pattern_holds"] for m in members)
        lines += [
            "",
            f"Over the ensemble of {len(members)} members (body mass and f_max ±5 %, delay 90/110 ms, "
            "chair ±2 cm with the seated start re-derived, dt 0.5 ms, short-range stiffness ±20 %, "
            "postural gains ±20 %, η ±2 cm; the nominal synergies as they are), the paper's pattern "
            f"holds in **{n} of {len(members)}**; the boundaries' spread:",
            "",
            *ensemble.spread_table(ens["spread"]),
        ]
        lines += ["", "Every member's row: `ensemble.md`."]
    if "ensemble" in figs:
        lines += ["", f"![Fig. 8 over the ensemble]({figs['ensemble'].name})"]
    lines.append("")
    return lines


def _motor_noise_markdown(summary: Mapping[str, Any]) -> list[str]:
    """Both sets under the subject's own trial variability (`study/motor_noise.py`)."""
    noise = summary.get("motor_noise") or {}
    if not noise:
        return []
    var = Variability()  # the draws `reproduce` runs (`motor_noise.run`'s defaults)
    lines = [
        "## Motor noise: the rise under the subject's own trial variability",
        "",
        "Each set run with the reference subject's per-trial draws (each synergy's amplitude ×(1 + "
        f"N(0, {var.amplitude_sd:g})), its onset + N(0, {1000 * var.onset_sd_s:g} ms); seed 0), in "
        "three modes (`synstand motor-noise`): how many runs stand up and stay up to the horizon.",
        "",
        "| set | mode | stand and stay up | outcome classes (runs) |",
        "|---|---|---|---|",
    ]
    for key, rows in noise.items():
        for r in rows:
            share = 100 * r["stand_and_stay_up"] / r["n_draws"]
            classes = "; ".join(f"{k} {v}" for k, v in r["counts"].items())
            runs = f"{r['stand_and_stay_up']} / {r['n_draws']} ({share:.0f} %)"
            lines.append(f"| {key} | {r['mode']} | {runs} | {classes} |")
    lines.append("")
    return lines


def write_report(
    path: Path, summary: Mapping[str, Any], rows: Sequence[Mapping[str, Any]], figs: Mapping[str, Path]
) -> Path:
    """Write report.md: the claims, the figures and every number of the run."""
    e = summary["extraction"]
    fig = lambda k, alt: f"![{alt}]({figs[k].name})\n" if k in figs else f"*(figure {k} not drawn)*\n"  # noqa: E731
    model_file = f" from `{summary['model_path']}`" if summary.get("model_path") else " (the default model)"
    n_hold = {k: sum(r[k]["holds"] == "yes" for r in rows) for k in SETS}
    n_rows = {k: sum(r[k]["holds"] != "n/a" for r in rows) for k in SETS}
    lines = [
        "# synstand reproduce: the paper's claims, recomputed",
        "",
        f"Trials: {summary['trials_source']}. Model `{summary['model']}`{model_file}, engine "
        f"{summary['engine_version']}, postural delay "
        f"{summary['postural_delay_s'] * 1000:.0f} ms, impedance form "
        f"`{summary['impedance_form']}`, {summary['duration_s']:g} s runs at 1 ms (RK4). "
        + (QUICK_NOTE if summary["quick"] else "")
        + f"Whole run {summary['wall_time_s']:.1f} s.",
        "",
    ]
    if summary["synthetic"]:
        lines += [f"> **Synthetic trials.** {SYNTHETIC_NOTE}", ""]
    lines += [
        "Two synergy sets drive the same default model: the set **extracted** here from the "
        "trials (the paper's chain: EMG → inverse "
        "dynamics → eq. (15) → NMF → trapezoids) and the model's own **nominal** set (for the "
        "default model: models/nominal_synergies.toml, the calibration rule's set from the "
        "reference subject's extraction, `make nominal`). Every number below is "
        "computed by this run (results.json); the criterion column "
        "says how a qualitative claim was judged.",
        "",
        "## Claims",
        "",
        claims_markdown(rows),
        f"Claims holding: extracted set {n_hold['extracted']}/{n_rows['extracted']}, nominal "
        f"set {n_hold['nominal']}/{n_rows['nominal']} "
        "(n/a rows excluded).",
        "",
        "## Fig. 4 — R² versus the number of synergies",
        "",
        fig("fig4", "Fig. 4"),
        _r2_markdown(summary),
        f"One-way ANOVA across N: F = {_f(e['anova_f'], '.4g')}, p = {_f(e['anova_p'], '.3g')}. "
        f"Chosen N = **{e['n_chosen']}** "
        f"({e['rule']}); the VAF ≥ 90 % rule gives N = {e['n_vaf90']}. NMF per trial, "
        f"{e['restarts']} restarts; pooled R² of the shared W "
        f"{e['pooled_r2']:.4f}. Eq. (15): {e['infeasible_frames']} of {e['frames']} frames "
        "infeasible (least violation).",
        "",
    ]
    if "recovery" in e:
        rc = e["recovery"]
        lines += [
            "Recovery of the generator's synergies (synthetic trials; cosine of W): "
            + ", ".join(
                f"T{j + 1}→{'—' if m is None else f'S{m}'} {c:.3f}"
                for j, (m, c) in enumerate(zip(rc["matched"], rc["cosine"]))
            )
            + ".",
            "",
        ]
    lines += [
        "## Fig. 5 — spatial patterns W and temporal patterns C with their trapezoids",
        "",
        fig("fig5", "Fig. 5"),
        _synergies_markdown(summary),
        "",
    ]
    for key in SETS:
        s = summary["sets"][key]
        lines += [f"## Simulations with the {s['title']}", ""]
        if s["shifted_synergy"] is None:
            lines += [
                f"The set has {s['n_synergies']} synergies: no synergy 3, so no Fig. 8 sweep; "
                "the nominal run only.",
                "",
            ]
        lines += [
            _runs_markdown(summary, key),
            "",
            "Feedback share = (postural + impedance) share of Σ|τ| over the run; *stays up* is "
            "reported beside the paper's label, never inside it.",
            "",
            f"### Fig. 6 — joint torques, synergies vs feedback ({key}, δ3 = 0)",
            "",
            fig(f"fig6_{key}", f"Fig. 6 {key}"),
            f"### Fig. 7 — joint angles and reaction forces vs the trials ({key}, δ3 = 0)",
            "",
            fig(f"fig7_{key}", f"Fig. 7 {key}"),
        ]
        if summary["synthetic"]:
            lines += [
                "*On the synthetic subject this is a consistency check, not a validation: the "
                "trials were built from this model.*",
                "",
            ]
        lines += [
            f"### Fig. 8 — the onset sweep of synergy 3 ({key})",
            "",
            fig(f"fig8_{key}", f"Fig. 8 {key}"),
        ]
    lines += _boundaries_markdown(summary, figs)
    lines += _motor_noise_markdown(summary)
    if DIAGNOSTIC_SET in summary["sets"]:
        d = summary["sets"][DIAGNOSTIC_SET]
        cells = _fig8_cells(d, summary["height_threshold_m"])
        lines += [
            "## Diagnostic: the extracted set without its trapezoids",
            "",
            "The extracted W driven by its sampled mean temporal patterns C instead of their "
            "trapezoids (`synergies_sampled.toml`), "
            "to separate the trapezoid fits from the rest of the extraction. Not part of the claim table.",
            "",
            _runs_markdown(summary, DIAGNOSTIC_SET),
            "",
            "Fig. 8 claims with this set: "
            + "; ".join(
                f"{k} **{c['holds']}**"
                for k, c in (
                    ("−100 fails", cells["m100_fails"]),
                    ("the others stand", cells["others"]),
                    ("−50 momentum", cells["m50"]),
                    ("+50 stabilisation", cells["p50"]),
                )
            )
            + ".",
            "",
        ]
    sw = summary.get("swap_diagnostic") or {}
    if sw:
        names = [run_name(d) for d in D3_S]
        lines += [
            "Which trapezoid matters: the extracted set with **one** synergy's trapezoid "
            "replaced by its sampled pattern "
            "(files in `diagnostic/`), label per δ3:",
            "",
            "| sampled instead of its trapezoid | "
            + " | ".join(f"{int(round(d * 1000)):+d} ms" for d in D3_S)
            + " |",
            "|---|" + "---|" * len(D3_S),
        ]
        base_row = {n: summary["sets"]["extracted"]["runs"][n]["label"] for n in names}
        lines.append("| none (the extracted set) | " + " | ".join(base_row[n] for n in names) + " |")
        lines += [f"| {j} | " + " | ".join(v[n] for n in names) + " |" for j, v in sw.items()]
        lines.append("")
    sc = summary.get("sweep_check") or {}
    if sc:
        if sc.get("ran"):
            lines += [
                "## Cross-check with the sweep engine",
                "",
                f"The nominal set's {sc['points']} Fig. 8 points run through `synstand.sweep` "
                f"(`{sc['spec']}` → `{sc['dir']}/`, "
                f"ready for `synstand map {sc['dir']} --x synergy.3.onset_shift_s`): "
                + (
                    "label, strategy, seat-off time and max CoM height identical to the direct simulations."
                    if sc["agrees"]
                    else "**differences**: " + "; ".join(sc["differences"])
                ),
                "",
            ]
        else:
            lines += ["## Cross-check with the sweep engine", "", f"Not run: {sc.get('error')}", ""]
    lines += ["## Recordings", ""]
    if summary.get("recordings"):
        lines += [
            f"- `{p}`: the {k} set's five Fig. 8 runs overlaid (open with `synstand view {p}`)"
            for k, p in summary["recordings"].items()
        ]
    else:
        lines += [f"- none written: {summary.get('recording_error', 'recording switched off')}"]
    lines += [
        "",
        "## Files",
        "",
        "`results.json` (every number above), `claims.json` (the table), `synergies.toml` (the "
        "extracted set, with provenance), "
        "`extraction.npz` (eq. (15) activations, W, C, per-trial R²), `trials_aligned.npz` (the "
        "trials' angles and plates on the "
        "aligned grid), `runs/*.npz` (trajectories), `fig*.png`.",
        "",
    ]
    path.write_text("\n".join(lines))
    return path
