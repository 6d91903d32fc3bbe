"""One colour scheme for every view (`style.PALETTE`), CoM visible on the dark viewer, complete
legends, axes named with their units, and `synstand view --screenshot` without a graphics driver."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import polars as pl
import pytest
from matplotlib.colors import to_hex

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

import synstand  # noqa: E402
from synstand.cli import record as cli_record  # noqa: E402
from synstand.sweep import maps  # noqa: E402
from synstand.viz import blueprints, figures, record, record_sweep, style  # noqa: E402
from synstand.viz.style import PALETTE  # noqa: E402


def static_components(path: Path) -> dict[str, dict[str, object]]:
    """{entity: {component: last static value}} of a recording."""
    out: dict[str, dict[str, object]] = {}
    for ch in RrdReader(path).stream():
        if not ch.is_static:
            continue
        rb = ch.to_record_batch()
        e = out.setdefault(ch.entity_path, {})
        for i, f in enumerate(rb.schema):
            e[f.name] = rb.column(i).to_pylist()[-1]
    return out


def rgb(packed: int | list[int]) -> tuple[int, int, int]:
    """Rerun's packed 0xRRGGBBAA colour (or a one-colour batch of it) as RGB."""
    if isinstance(packed, list):
        assert len(packed) == 1, packed
        packed = packed[0]
    return ((packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255)


# ---- one palette ---------------------------------------------------------------------------


def cells_frame() -> pl.DataFrame:
    """A 3 × 2 slice with every kind of cell: each outcome class, a success that falls later."""
    rows = [
        (-0.1, 0.0, "unable_to_lift", "none", 0.0),
        (0.0, 0.0, "stood_up", "momentum", 1.0),
        (0.1, 0.0, "stood_up", "stabilisation", 0.0),
        (-0.1, 0.05, "fell_backward", "none", 0.0),
        (0.0, 0.05, "fell_forward", "none", 0.0),
        (0.1, 0.05, "stood_up", "stabilisation", 1.0),
    ]
    return pl.DataFrame(
        {
            "x": [r[0] for r in rows],
            "y": [r[1] for r in rows],
            "n": [1] * len(rows),
            "share_stood_up": [1.0 if r[2] == "stood_up" else 0.0 for r in rows],
            "share_stays_up": [r[4] for r in rows],
            "label": [r[2] for r in rows],
            "strategy": [r[3] for r in rows],
            "share_momentum": [1.0 if r[3] == "momentum" else 0.0 for r in rows],
        }
    )


def a_slice() -> maps.Slice:
    return maps.Slice(
        x="synergy.3.onset_shift_s", y="chair.height_m", facet=None, cells=cells_frame(), n_points=6
    )


def legend(ax: plt.Axes) -> dict[str, str]:
    leg = ax.get_legend()
    return {t.get_text(): to_hex(h.get_facecolor()) for t, h in zip(leg.get_texts(), leg.legend_handles)}


def test_map_png_legends_are_complete_and_in_the_palette() -> None:
    fig = figures.strategy_map_figure(a_slice(), units={"chair.height_m": "m"})
    outcome_ax, stays_ax = fig.axes[:2]
    drawn = {
        PALETTE.outcome_class(lab, st) for lab, st in zip(cells_frame()["label"], cells_frame()["strategy"])
    }
    assert legend(outcome_ax) == {k: style.hex_colour(PALETTE.outcome(*k.split("/", 1))) for k in drawn}
    assert len(legend(outcome_ax)) == 5  # every class drawn is named
    assert legend(stays_ax) == {k: style.hex_colour(c) for k, c in PALETTE.stays_up.items()}
    plt.close(fig)


def test_map_png_cells_are_coloured_by_the_palette() -> None:
    fig = figures.strategy_map_figure(a_slice())
    mesh = fig.axes[0].collections[0]
    colours = {to_hex(c) for c in mesh.to_rgba(mesh.get_array().compressed())}
    expected = {
        style.hex_colour(PALETTE.outcome(lab, st))
        for lab, st in zip(cells_frame()["label"], cells_frame()["strategy"])
    }
    assert colours == expected
    plt.close(fig)


def test_rerun_map_uses_the_same_colours_and_legend(tmp_path: Path) -> None:
    df = cells_frame()
    smap = record_sweep.StrategyMap(
        axes=["synergy.3.onset_shift_s", "chair.height_m"],
        values={"synergy.3.onset_shift_s": df["x"].to_list(), "chair.height_m": df["y"].to_list()},
        labels=df["label"].to_list(),
        strategies=df["strategy"].to_list(),
        selected={},
        stays_up=[bool(v) for v in df["share_stays_up"]],
        units={"chair.height_m": "m", "synergy.3.onset_shift_s": "s"},
    )
    rec = rr.RecordingStream("test")
    path = tmp_path / "map.rrd"
    rec.save(path)
    smap.log(rec, {})
    rec.flush()
    rec.disconnect()
    comps = static_components(path)
    points = comps["/sweep/strategy_map/points"]
    got = [rgb(c) for c in points["Points2D:colors"]]
    assert got == [PALETTE.outcome(lab, st) for lab, st in zip(df["label"], df["strategy"])]
    # hover text says whether a success stays up
    labels = points["Points2D:labels"]
    assert "stays up: true" in labels[1] and "stays up: false" in labels[2] and "stays up" not in labels[0]
    # the map's legend names every class drawn, with the PNG's colours
    text = comps["/sweep/legend"]["TextDocument:text"][0]
    for k, c in smap.legend_entries().items():
        assert f"| {style.hex_colour(c)} | `{k}` |" in text
    assert len(smap.legend_entries()) == 5
    ticks = comps["/sweep/strategy_map/ticks"]["Points2D:labels"]
    assert "δ3, onset shift of synergy 3 (ms)" in ticks and "chair height (m)" in ticks
    assert {"-100", "0", "100"} <= set(ticks) and "-0.1" not in ticks  # onset ticks in ms, like the title
    assert {"0", "0.05"} <= set(ticks)  # the chair height in m


def test_runs_have_the_same_colours_in_the_recording_and_the_figure(tmp_path: Path, model) -> None:
    shifts = (-0.05, 0.0, 0.05)
    results = {
        d: synstand.simulate(model.replace({"synergy.3.onset_shift_s": d}), duration_s=1.5) for d in shifts
    }
    # the figure: PALETTE's run colours in order of the shift
    hexes = figures.run_hex_colours(dict(reversed(list(results.items()))))
    assert [hexes[d] for d in shifts] == [style.hex_colour(c) for c in PALETTE.run_colours(3)]
    # the recording: the same colours for the same runs (the series of each run are its colour)
    path = record.write_runs(tmp_path / "r.rrd", [(f"d{i}", model, results[d]) for i, d in enumerate(shifts)])
    comps = static_components(path)
    for i, d in enumerate(shifts):
        c = rgb(comps[f"/runs/d{i}/com/x"]["SeriesLines:colors"])
        assert style.hex_colour(c) == hexes[d]


# ---- visible on the dark viewer ------------------------------------------------------------


def test_body_view_drawings_stand_out_from_the_viewer_background(tmp_path: Path, model) -> None:
    r = synstand.simulate(model, duration_s=1.0)
    single = static_components(record.write_run(tmp_path / "one.rrd", model, r))
    multi = static_components(
        record.write_runs(tmp_path / "many.rrd", [(f"r{i}", model, r) for i in range(10)])
    )
    prefixes = [("", single)] + [(f"/runs/r{i}", multi) for i in range(10)]
    for prefix, comps in prefixes:
        for entity, comp in (
            ("/world/com", "Points2D:colors"),
            ("/world/com_path", "LineStrips2D:colors"),
            ("/world/joints", "Points2D:colors"),
            ("/world/body", "LineStrips2D:colors"),
        ):
            value = comps[f"{prefix}{entity}"][comp]
            for packed in value if isinstance(value, list) else [value]:
                ratio = style.contrast_ratio(rgb(packed), style.VIEW_BACKGROUND)
                assert ratio >= style.MIN_CONTRAST, (prefix, entity, rgb(packed), ratio)


def test_on_dark_lightens_only_what_is_too_dark() -> None:
    assert style.on_dark((255, 221, 51)) == (255, 221, 51)
    dark = style.on_dark((20, 20, 60))
    assert style.contrast_ratio(dark, style.VIEW_BACKGROUND) >= style.MIN_CONTRAST
    assert style.contrast_ratio((20, 20, 60), style.VIEW_BACKGROUND) < style.MIN_CONTRAST
    # WCAG's extremes
    assert style.contrast_ratio((0, 0, 0), (255, 255, 255)) == pytest.approx(21.0)


# ---- complete legends ----------------------------------------------------------------------


def test_every_recorded_series_is_in_exactly_one_legend_that_fits(tmp_path: Path, model) -> None:
    r = synstand.simulate(model, duration_s=0.5)
    path = record.write_run(tmp_path / "one.rrd", model, r)
    series = {
        ch.entity_path
        for ch in RrdReader(path).stream()
        if ch.is_static and "SeriesLines:names" in ch.to_record_batch().schema.names
    }
    panels = [p for row in blueprints.single_run_panels(model.n_synergies).values() for p in row]
    shown = [e for _, paths in panels for e in paths]
    assert sorted(shown) == sorted(series)  # each series once, none missing
    assert all(len(paths) <= blueprints.MAX_LEGEND_ENTRIES for _, paths in panels)
    acts = blueprints.single_run_panels(model.n_synergies)["activations"]
    assert sum(len(p) for _, p in acts) == 12


def test_many_synergies_split_into_panels_that_fit() -> None:
    syn = blueprints.single_run_panels(8)["synergies"]
    assert [len(p) for _, p in syn] == [4, 4]


def test_fig8_figure_legend_names_every_run(tmp_path: Path, model, monkeypatch) -> None:
    class SetRuns:
        shifted = 3

    sr = SetRuns()
    sr.model = model  # type: ignore[attr-defined]
    sr.runs = {  # type: ignore[attr-defined]
        d: synstand.simulate(model.replace({"synergy.3.onset_shift_s": d}), duration_s=3.0)
        for d in (-0.1, -0.05, 0.05)
    }
    summary = {"support_x_m": (-0.1, 0.2), "height_threshold_m": 1.0}
    saved: list[plt.Figure] = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: saved.append(fig) or path)
    figures.fig8(tmp_path / "f.png", "nominal", sr, summary)
    paths_ax = saved[0].axes[0]
    entries = [t.get_text() for t in paths_ax.get_legend().get_texts()]
    assert entries[:2] == ["feet support area", "η = 1 m"]
    assert [e.split(":")[0] for e in entries[2:]] == ["δ3 = -100 ms", "δ3 = -50 ms", "δ3 = +50 ms"]
    # each run's curve in its palette colour, in order of the shift
    lines = [ln for ln in paths_ax.get_lines() if ln.get_label().startswith("δ3")]
    assert [to_hex(ln.get_color()) for ln in lines] == [style.hex_colour(c) for c in PALETTE.run_colours(3)]
    plt.close(saved[0])


# ---- axes with units -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("path", "unit", "label"),
    [
        ("synergy.3.onset_shift_s", "s", "δ3, onset shift of synergy 3 (ms)"),
        ("synergy.2.amplitude_scale", "1", "α2, amplitude scale of synergy 2"),
        ("chair.height_m", "m", "chair height (m)"),
        ("postural.kp_nm_per_rad.ankle", "N*m/rad", "postural kp ankle (N·m/rad)"),
        ("stance.enabled", None, "stance enabled"),
    ],
)
def test_axis_labels(path: str, unit: str | None, label: str) -> None:
    assert style.axis_label(path, unit) == label


def test_axis_units_come_from_the_registry(model) -> None:
    units = style.parameter_units(model)
    assert units["chair.height_m"] == "m" and units["synergy.3.onset_shift_s"] == "s"


def test_map_axes_are_named_and_onset_ticks_in_ms() -> None:
    fig = figures.strategy_map_figure(a_slice(), units={"chair.height_m": "m"})
    ax = fig.axes[0]
    assert ax.get_xlabel() == "δ3, onset shift of synergy 3 (ms)"
    assert ax.get_ylabel() == "chair height (m)"
    fig.canvas.draw()
    ticks = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert "100" in ticks and "0.1" not in ticks  # seconds shown as ms
    plt.close(fig)


def test_map_summary_is_short_and_counts_classes() -> None:
    lines = maps.summary_lines(a_slice())
    assert len(lines) == 4
    assert lines[0] == "6 cells from 6 points"
    assert "stood_up/stabilisation 2" in lines[1] and "unable_to_lift 1" in lines[1]
    assert lines[2] == "stays up: 2 of 3 stood_up cells"


# ---- screenshot without a graphics driver --------------------------------------------------


def test_no_gpu_failure_is_one_line_naming_what_to_install(tmp_path: Path) -> None:
    log = tmp_path / "viewer.log"
    log.write_text(
        "INFO re_grpc_server: Listening\nWARN egui_wgpu: Software rasterizer detected\n"
        "thread 'main' panicked at 'Failed to get render context'\nstack backtrace:\n   6: core::panicking\n"
    )
    msg = cli_record._viewer_failure(log, RuntimeError("transport error")).message
    assert "\n" not in msg and "mesa-vulkan-drivers" in msg and "backtrace" not in msg
    other = tmp_path / "other.log"
    other.write_text("INFO fine\n")
    msg = cli_record._viewer_failure(other, RuntimeError("connection refused\nmore")).message
    assert msg.startswith("cannot take a screenshot: connection refused") and "\n" not in msg


def test_screenshot_end_to_end_prints_no_viewer_noise(tmp_path: Path, model) -> None:
    rrd = record.write_run(tmp_path / "one.rrd", model, synstand.simulate(model, duration_s=0.3))
    png = tmp_path / "shot.png"
    p = subprocess.run(
        [sys.executable, "-m", "synstand", "view", str(rrd), "--screenshot", str(png), "--time", "0.2"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = p.stdout + p.stderr
    for noise in ("XDG_RUNTIME_DIR", "panicked", "stack backtrace", "Traceback", " INFO ", " WARN "):
        assert noise not in out, out
    if p.returncode == 0:  # a graphics driver is present: the picture is written
        assert png.read_bytes()[:4] == b"\x89PNG"
    else:
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1, p.stderr
        assert "screenshot" in lines[0]


def test_fig8_recording_runs_are_in_shift_order(tmp_path: Path, model) -> None:
    from synstand.study import fig8 as study_fig8

    res = study_fig8.Fig8("synergy.3.onset_shift_s", model, tmp_path)
    for d in (0.05, -0.05):
        m = model.replace({"synergy.3.onset_shift_s": d})
        res.rows.append({"synergy.3.onset_shift_s": d})
        res.runs.append(
            (study_fig8.run_name("synergy.3.onset_shift_s", d), m, synstand.simulate(m, duration_s=0.2))
        )
    path = study_fig8.write_recording(res)
    comps = static_components(path)
    first = study_fig8.run_name("synergy.3.onset_shift_s", -0.05)
    part = record.check_run_name(first)
    assert rgb(comps[f"/runs/{part}/com/x"]["SeriesLines:colors"]) == PALETTE.runs[0]


def test_pooled_map_summary_gives_shares() -> None:
    sl = a_slice()
    sl.aggregated = ["synergy.1.onset_shift_s"]
    lines = maps.summary_lines(sl)
    assert lines[0].endswith("(pooled: majority per cell)")
    assert lines[2] == "share stood_up 0.50, share staying up 0.33 (mean over cells)"
