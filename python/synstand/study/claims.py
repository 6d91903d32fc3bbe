"""The claim table of `synstand reproduce`: one row per claim of docs/model.md §9, a cell per synergy
set, every cell computed from the run's results (`results.json`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from synstand._core import JOINT_NAMES
from synstand.study.metrics import (
    ANGLE_RMS_MAX_DEG,
    D3_S,
    FEEDBACK_SHARE_MAX,
    FORCE_RMS_MAX_BW,
    PAPER_ROLES,
    ROLE_WEIGHT_MIN,
    SETS,
    TRUNK_WINDOW_S,
    run_name,
)


def _f(x: Any, fmt: str = ".3f") -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _yn(ok: bool | None) -> str:
    return "n/a" if ok is None else ("yes" if ok else "no")


def _cell(text: str, ok: bool | None) -> dict[str, Any]:
    return {"text": text, "holds": _yn(ok)}


def _na(reason: str) -> dict[str, Any]:
    return {"text": reason, "holds": "n/a"}


def _run(s: Mapping[str, Any], d3: float) -> Any:
    return s["runs"].get(run_name(d3))


def _order_cell(s: Mapping[str, Any]) -> dict[str, Any]:
    on = s["onsets_s"]
    order = sorted(range(len(on)), key=lambda j: on[j])
    txt = (
        "onsets "
        + ", ".join(f"S{j + 1} {on[j]:.3f} s" for j in range(len(on)))
        + " → order "
        + "→".join(str(j + 1) for j in order)
    )
    return _cell(txt, order == list(range(len(on))) and len(on) == 4)


def _roles_cell(s: Mapping[str, Any]) -> dict[str, Any]:
    if s["n_synergies"] < 4:
        return _cell(f"only {s['n_synergies']} synergies", False)
    parts, ok = [], True
    for j, muscles in PAPER_ROLES.items():
        w = s["weights"][f"S{j}"]
        dom = ", ".join(m for m, _ in s["dominant"][f"S{j}"])
        good = all(w[m] >= ROLE_WEIGHT_MIN for m in muscles)
        ok &= good
        parts.append(
            f"S{j}: "
            + ", ".join(f"{m} {w[m]:.2f}" for m in muscles)
            + f" (dominant: {dom})"
            + ("" if good else " ✗")
        )
    return _cell("; ".join(parts), ok)


def _share_cell(s: Mapping[str, Any]) -> dict[str, Any]:
    r = _run(s, 0.0)
    mt = r["metrics"]
    fb, po, im = (
        mt.get("feedback_torque_share"),
        mt.get("postural_torque_share"),
        mt.get("impedance_torque_share"),
    )
    txt = (
        f"feedback {_f(fb, '.1%')} (postural {_f(po, '.1%')}, impedance {_f(im, '.1%')}); "
        f"synergies {_f(None if fb is None else 1 - fb, '.1%')}"
    )
    return _cell(txt, None if fb is None else fb < FEEDBACK_SHARE_MAX)


def _angles_cell(s: Mapping[str, Any]) -> dict[str, Any]:
    r = _run(s, 0.0)["angle_rms_deg"]
    txt = ", ".join(f"{j} {r[j]:.2f}°" for j in JOINT_NAMES) + f" (label {_run(s, 0.0)['label']})"
    return _cell(txt, max(r.values()) <= ANGLE_RMS_MAX_DEG)


def _forces_cell(s: Mapping[str, Any], bw: float) -> dict[str, Any]:
    r = _run(s, 0.0)
    if "force_chair_rms_n" not in r or "force_floor_rms_n" not in r:
        return _na("no seat and feet plates in the trials")
    vals = [
        r["force_chair_rms_n"]["up"],
        r["force_chair_rms_n"]["forward"],
        r["force_floor_rms_n"]["up"],
        r["force_floor_rms_n"]["forward"],
    ]
    txt = (
        f"hip (chair) up {vals[0]:.0f} N, fwd {vals[1]:.0f} N; foot (floor) up {vals[2]:.0f} N, "
        f"fwd {vals[3]:.0f} N "
        f"(max {max(vals) / bw:.1%} BW)"
    )
    return _cell(txt, max(vals) <= FORCE_RMS_MAX_BW * bw)


def _fig8_cells(s: Mapping[str, Any], eta: float) -> dict[str, dict[str, Any]]:
    if s["shifted_synergy"] is None:
        na = _na(f"the set has {s['n_synergies']} synergies: no synergy 3 to shift")
        return {
            k: na for k in ("m100_fails", "m100_eta", "others", "rise", "liftoff_x", "m50", "p50", "trunk")
        }
    r = {d: _run(s, d) for d in D3_S}
    lab = lambda d: r[d]["label"]  # noqa: E731
    mt = lambda d, k: r[d]["metrics"].get(k)  # noqa: E731
    c: dict[str, dict[str, Any]] = {}
    c["m100_fails"] = _cell(
        f"{lab(-0.1)} (max CoM height {_f(mt(-0.1, 'max_com_height_m'))} m)", lab(-0.1) != "stood_up"
    )
    c["m100_eta"] = _cell(
        f"{lab(-0.1)}; max CoM height {_f(mt(-0.1, 'max_com_height_m'))} m vs η = {eta:g} m",
        (mt(-0.1, "max_com_height_m") or 0.0) < eta,
    )
    others = [d for d in D3_S if d != -0.1]
    c["others"] = _cell(
        ", ".join(
            f"{int(round(d * 1000)):+d}: {lab(d)}"
            + ("" if r[d]["stays_up"] or lab(d) != "stood_up" else " (falls later)")
            for d in others
        ),
        all(lab(d) == "stood_up" for d in others),
    )
    rise = [r[d]["rise_time_s"] for d in D3_S]
    ok = all(x is not None for x in rise) and all(a < b for a, b in zip(rise, rise[1:]))
    eta_t = [mt(d, "time_com_reaches_eta_s") for d in D3_S]
    c["rise"] = _cell(
        "CoM halfway to η at "
        + ", ".join(f"{int(round(d * 1000)):+d}: {_f(x)} s" for d, x in zip(D3_S, rise))
        + " (reaches η at "
        + ", ".join(_f(x) for x in eta_t)
        + " s)",
        ok,
    )
    xs = [mt(d, "com_x_at_lift_off_m") for d in D3_S]
    ok = all(x is not None for x in xs) and all(a < b for a, b in zip(xs, xs[1:]))
    c["liftoff_x"] = _cell(
        "x_CoM at lift-off " + ", ".join(f"{int(round(d * 1000)):+d}: {_f(x)} m" for d, x in zip(D3_S, xs)),
        ok,
    )
    c["m50"] = _cell(
        f"{lab(-0.05)}, strategy {r[-0.05]['strategy']}, x_CoM at lift-off "
        f"{_f(mt(-0.05, 'com_x_at_lift_off_m'))} m",
        lab(-0.05) == "stood_up" and r[-0.05]["strategy"] == "momentum",
    )
    c["p50"] = _cell(
        f"{lab(0.05)}, strategy {r[0.05]['strategy']}, x_CoM at lift-off "
        f"{_f(mt(0.05, 'com_x_at_lift_off_m'))} m",
        lab(0.05) == "stood_up" and r[0.05]["strategy"] == "stabilisation",
    )
    t50, t0 = r[0.05]["trunk_inclination_deg"], r[0.0]["trunk_inclination_deg"]
    c["trunk"] = _cell(
        f"mean HAT inclination {TRUNK_WINDOW_S[0]:g}–{TRUNK_WINDOW_S[1]:g} s: +50 "
        f"{_f(t50, '.1f')}°, 0 {_f(t0, '.1f')}°",
        None if t50 is None or t0 is None else t50 > t0,
    )
    return c


def claims(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The claim table: a row per claim of docs/model.md §9, a cell per synergy set, all from `summary`."""
    e = summary["extraction"]
    eta = summary["height_threshold_m"]
    bw = summary["body_weight_n"]
    ns = sorted(int(k) for k in e["r2_mean"])
    r2 = [e["r2_mean"][str(n)] for n in ns]
    na = _na("extraction only")
    rows: list[dict[str, Any]] = []

    def row(key: str, claim: str, paper: str, extracted: dict, nominal: dict, criterion: str = "") -> None:
        rows.append(
            {
                "key": key,
                "claim": claim,
                "paper": paper,
                "criterion": criterion,
                "extracted": extracted,
                "nominal": nominal,
            }
        )

    up_to = [n for n in ns if n <= 4]
    rising = (
        all(e["r2_mean"][str(a)] < e["r2_mean"][str(b)] for a, b in zip(up_to, up_to[1:])) and len(up_to) == 4
    )
    step45 = (e["r2_mean"]["5"] - e["r2_mean"]["4"]) if "5" in e["r2_mean"] and "4" in e["r2_mean"] else None
    row(
        "r2_rises",
        "R² rises with N up to four synergies",
        "rises to N = 4, then levels off",
        _cell(
            "mean R² "
            + ", ".join(f"N={n}: {v:.4f}" for n, v in zip(ns, r2))
            + f"; ΔR² 4→5 = {_f(step45, '+.4f')}",
            rising and step45 is not None and step45 < 0.01,
        ),
        na,
        "rises 1→4 and ΔR²(4→5) < 0.01",
    )
    r4 = e["r2_mean"].get("4")
    row(
        "r2_four",
        "Four synergies explain > 95 % of the activations",
        "R²(4) > 95 %",
        _cell(
            f"R²(4) = {_f(r4, '.2%')} (trials: {_f(e['r2_min'].get('4'), '.2%')} … "
            f"{_f(e['r2_max'].get('4'), '.2%')})",
            None if r4 is None else r4 > 0.95,
        ),
        na,
    )
    row(
        "n_chosen",
        "N chosen by R² > 95 % + ANOVA/post-hoc is four",
        "N = 4",
        _cell(
            f"N = {e['n_chosen']}"
            + ("" if e["rule_met"] else " (rule not met: largest N)")
            + f"; VAF ≥ 90 % rule: N = {e['n_vaf90']}",
            e["n_chosen"] == 4,
        ),
        na,
    )
    S = summary["sets"]
    row(
        "order",
        "Synergies activate in order 1 → 4",
        "S1 → S2 → S3 → S4",
        _order_cell(S["extracted"]),
        _order_cell(S["nominal"]),
        "trapezoid onsets strictly increasing (the extraction numbers synergies by the peak time of C)",
    )
    row(
        "roles",
        "Synergy roles: S1 RA, S2 TA, S3 VAS + ES, S4 SOL",
        "S1 RA; S2 TA; S3 VAS, ES; S4 SOL",
        _roles_cell(S["extracted"]),
        _roles_cell(S["nominal"]),
        f"each role muscle's weight ≥ {ROLE_WEIGHT_MIN:g} × the synergy's largest",
    )
    row(
        "torque_share",
        "Joint torques come mainly from the synergies, not postural control (Fig. 6)",
        "mainly synergies",
        _share_cell(S["extracted"]),
        _share_cell(S["nominal"]),
        f"δ3 = 0; feedback (postural + impedance) share < {FEEDBACK_SHARE_MAX:.0%} of Σ|τ|",
    )
    row(
        "angles",
        "Simulated joint angles follow the measured ones (Fig. 7)",
        "follow",
        _angles_cell(S["extracted"]),
        _angles_cell(S["nominal"]),
        f"δ3 = 0; RMS(θ − θ_ref) over 0–{summary['duration_s']:g} s ≤ {ANGLE_RMS_MAX_DEG:g}° at every joint",
    )
    row(
        "forces",
        "Simulated hip/foot reaction forces follow the force plates (Fig. 7)",
        "follow",
        _forces_cell(S["extracted"], bw),
        _forces_cell(S["nominal"], bw),
        f"δ3 = 0; RMS vs the trials' mean plate force ≤ {FORCE_RMS_MAX_BW:.0%} of body weight ({bw:.0f} N)",
    )
    f8 = {k: _fig8_cells(S[k], eta) for k in SETS}
    for key, claim, paper, crit in (
        ("m100_fails", "Fig. 8: δ3 = −100 ms fails", "fails", "label ≠ stood_up"),
        (
            "m100_eta",
            "Fig. 8: … because the CoM never reaches η",
            "CoM never reaches η (unable to lift)",
            "max CoM height < η",
        ),
        (
            "others",
            "Fig. 8: δ3 = −50, 0, +50, +100 ms stand up",
            "all four stand up",
            "label = stood_up (the paper's criterion)",
        ),
        (
            "rise",
            "Fig. 8: earlier S3 → the CoM rises earlier",
            "earlier onset, earlier rise",
            "time the CoM is halfway from its start to η strictly increases with δ3",
        ),
        (
            "liftoff_x",
            "Fig. 8: earlier S3 → lifts with the CoM further back",
            "−50 lifts behind the feet, +50 over them",
            "x_CoM at lift-off strictly increases with δ3",
        ),
        (
            "m50",
            "Fig. 8: δ3 = −50 ms: momentum strategy",
            "lifts with the CoM behind the feet (momentum)",
            f"stood_up and x_CoM at lift-off < {summary['strategy_threshold_x_m']:g} m",
        ),
        (
            "p50",
            "Fig. 8: δ3 = +50 ms: stabilisation strategy",
            "lifts once the CoM is over the feet (stabilisation)",
            f"stood_up and x_CoM at lift-off ≥ {summary['strategy_threshold_x_m']:g} m",
        ),
        (
            "trunk",
            "Fig. 8: δ3 = +50 ms: more trunk inclination around 1.0–1.2 s",
            "more than the nominal",
            "mean HAT inclination over 1.0–1.2 s (simulation time) at +50 > at 0",
        ),
    ):
        row(key, claim, paper, f8["extracted"][key], f8["nominal"][key], crit)
    return rows
