"""`synstand simulate`, `synstand record`, `synstand view`: one run, a sweep's selection, the viewer.

Errors are `click.ClickException`, `ValueError`, `OSError` or `SynstandError`: `synstand.cli.run`
prints them as one line and exits non-zero.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import click

from synstand._util.atomic import atomic_write
from synstand.cli._common import FINITE_FLOAT, FORCE_OPTION, check_output, load_model
from synstand.model import Model
from synstand.simulate import simulate, trajectory_frame
from synstand.viz import record
from synstand.viz.blueprints import TIMELINE
from synstand.viz.record import check_rrd
from synstand.viz.record_sweep import record_sweep


def _split_pair(text: str, option: str, what: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip() or not value.strip():
        raise click.BadParameter(f"{text!r}: expected {what}", param_hint=option)
    return key.strip(), value.strip()


def parse_set(items: tuple[str, ...], model: Model) -> dict[str, Any]:
    """--set KEY=VALUE: a number for numeric parameters, the text for choices, true/false for flags."""
    choices = {name for name, _ in model.choices()}
    numeric = {p[0] for p in model.params()}
    out: dict[str, Any] = {}
    for item in items:
        key, value = _split_pair(item, "--set", "KEY=VALUE, e.g. chair.height_m=0.5")
        if key in choices:
            out[key] = value
        elif value.lower() in ("true", "false"):
            out[key] = value.lower() == "true"
        else:
            try:
                out[key] = float(value)
            except ValueError:
                if key in numeric:
                    raise click.BadParameter(
                        f"{item!r}: {key} takes a number, got {value!r}", param_hint="--set"
                    ) from None
                out[key] = value  # unknown key or a text value: the model names the problem
    return out


def parse_per_synergy(items: tuple[str, ...], option: str, unit: str) -> dict[int, float] | None:
    """--shift 3=-0.05 / --scale S3=1.2: {synergy number: value}."""
    if not items:
        return None
    out: dict[int, float] = {}
    for item in items:
        key, value = _split_pair(item, option, f"SYNERGY={unit}, e.g. 3=0.05")
        k = key[1:] if key[:1] in "sS" else key
        try:
            j = int(k)
        except ValueError:
            raise click.BadParameter(
                f"{item!r}: {key!r} is not a synergy number (1, 2, …)", param_hint=option
            ) from None
        if j < 1:
            raise click.BadParameter(
                f"{item!r}: synergy {j} does not exist (synergies are numbered from 1)", param_hint=option
            )
        try:
            x = float(value)
        except ValueError:
            raise click.BadParameter(f"{item!r}: {value!r} is not a number", param_hint=option) from None
        if not math.isfinite(x):
            raise click.BadParameter(
                f"{item!r}: {value!r} is not a finite number (expected SYNERGY={unit}); leave "
                f"synergy {j} out to keep its nominal value",
                param_hint=option,
            )
        out[j] = x
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "–" if v != v else f"{v:.4g}"
    return str(v)


STRIDE_OPTION = click.option(
    "--stride",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Record every k-th frame (and the last).",
)


@click.command("simulate")
@click.option(
    "--model",
    "model_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Model TOML (default: the bundled default model).",
)
@click.option(
    "--set",
    "sets",
    multiple=True,
    metavar="KEY=VALUE",
    help="Change a parameter by dotted path, e.g. --set chair.height_m=0.5 (repeatable).",
)
@click.option(
    "--shift",
    "shifts",
    multiple=True,
    metavar="J=SECONDS",
    help="Onset shift δ_j of synergy J, e.g. --shift 3=-0.05 (repeatable).",
)
@click.option(
    "--scale",
    "scales",
    multiple=True,
    metavar="J=FACTOR",
    help="Amplitude scale α_j of synergy J, e.g. --scale 3=1.2 (repeatable).",
)
@click.option(
    "--duration",
    "duration_s",
    type=FINITE_FLOAT,
    default=None,
    help="Simulated time, s (default: the model's).",
)
@click.option(
    "--rrd",
    "rrd_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write a Rerun recording of the run here.",
)
@click.option(
    "--out",
    "out_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the trajectory here as parquet (one row per 1 ms step).",
)
@click.option("--name", default=None, help="Name of the run in the recording.")
@STRIDE_OPTION
@FORCE_OPTION
def simulate_cmd(
    model_path, sets, shifts, scales, duration_s, rrd_path, out_path, name, stride, force
) -> None:
    """Run one simulation; print its outcome; optionally record it (.rrd) or save it (parquet)."""
    if out_path:
        check_output(out_path, [model_path, rrd_path], force=force)
    if rrd_path:
        check_output(rrd_path, [model_path], force=force, option="--rrd")
    model = load_model(model_path)
    changes = parse_set(sets, model)
    if changes:
        model = model.replace(changes)
    sh = parse_per_synergy(shifts, "--shift", "SECONDS")
    sc = parse_per_synergy(scales, "--scale", "FACTOR")
    dur = duration_s if duration_s is not None else model.get("simulation.duration_s")
    res = simulate(
        model, onset_shifts_s=sh, amplitude_scales=sc, duration_s=dur, record=bool(rrd_path or out_path)
    )
    o = res.outcome
    click.echo(f"label     {o.label}")
    click.echo(f"strategy  {o.strategy}")
    click.echo(
        f"stays_up  {str(o.stays_up).lower()}"
        + (f"  (later fall: {o.fall_direction})" if o.fall_direction else "")
    )
    # Why and when the run ended (`_core.STOP_REASONS`): a fall that ends the run early says so.
    click.echo(f"ended     {o.stop_reason} at {o.metrics['end_time_s']:.3f} s")
    for k in (
        "seat_off_time_s",
        "com_x_at_seat_off_m",
        "com_x_at_lift_off_m",
        "time_com_reaches_eta_s",
        "max_com_height_m",
        "feedback_torque_share",
    ):
        if k in o.metrics:
            click.echo(f"{k:<24}{_fmt(o.metrics[k])}")
    params: dict[str, Any] = dict(changes)
    params.update({f"synergy.{j}.onset_shift_s (--shift)": v for j, v in (sh or {}).items()})
    params.update({f"synergy.{j}.amplitude_scale (--scale)": v for j, v in (sc or {}).items()})
    if out_path:
        p = Path(out_path)
        p.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(p, trajectory_frame(res).write_parquet)  # no truncated file on a full disk
        click.echo(f"trajectory → {p}")
    if rrd_path:
        p = record.write_run(rrd_path, model, res, name=name or "simulate", stride=stride, params=params)
        click.echo(f"recording  → {p}  (open: synstand view {p})")


@click.command("record")
@click.argument("sweep_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "--where",
    "where",
    default=None,
    metavar="SQL",
    help="Polars SQL condition on the sweep's columns; double-quote dotted names, single-quote "
    'text. In a shell: --where "\\"synergy.3.onset_shift_s\\" < 0 AND label = \'stood_up\'" '
    "(default: every row).",
)
@click.option(
    "--out",
    "out_path",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="The .rrd to write.",
)
@click.option(
    "--limit",
    type=click.IntRange(min=1),
    default=50,
    show_default=True,
    help="Re-simulate at most this many matching rows (in sweep order).",
)
@STRIDE_OPTION
@FORCE_OPTION
def record_cmd(sweep_dir, where, out_path, limit, stride, force) -> None:
    """Re-simulate a sweep's rows matching --where into one recording, with its strategy map."""
    check_output(out_path, [sweep_dir], force=force, sweep=sweep_dir)
    r = record_sweep(sweep_dir, where, out_path, limit=limit, stride=stride)
    if r.n_matched > r.n_recorded:
        click.echo(
            f"{r.n_matched} rows match; recorded the first {r.n_recorded} (--limit {limit}; "
            "raise it to record more)",
            err=True,
        )
    click.echo(f"recorded {r.n_recorded} run(s) → {r.path}  (open: synstand view {r.path})")


def _viewer_executable() -> str:
    """The `rerun` executable installed with rerun-sdk (next to this Python first)."""
    here = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if here.is_file():
        return str(here)
    found = shutil.which("rerun")
    if found:
        return found
    raise click.ClickException("the Rerun viewer (`rerun`, installed with rerun-sdk) was not found")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: What to install when the headless viewer finds no graphics driver (one line, Debian/Ubuntu).
NO_GPU_HINT = (
    "the Rerun viewer found no usable GPU/Vulkan driver: install one, e.g. "
    "`apt-get install mesa-vulkan-drivers` (Mesa's software renderer, no GPU or display needed)"
)
#: Viewer log lines that mean "no graphics adapter / render context".
_NO_GPU_MARKERS = ("render context", "graphics adapter", "no adapter", "vulkan", "wgpu")


@contextlib.contextmanager
def _child_output_to(log: Path) -> Iterator[None]:
    """Point this process's stdout and stderr (file descriptors 1, 2) at `log` while a child is
    spawned, so the child writes its log lines, warnings (e.g. XDG_RUNTIME_DIR) and any Rust
    backtrace there instead of the terminal; restored afterwards."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(log, "ab") as f:
        os.dup2(f.fileno(), 1)
        os.dup2(f.fileno(), 2)
    try:
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


def _viewer_failure(log: Path, e: BaseException) -> click.ClickException:
    """One line for a failed headless viewer: what to install if it found no graphics driver,
    else the first line of the error; the viewer's own log is named, not printed."""
    text = log.read_text(errors="replace").lower() if log.is_file() else ""
    if any(m in text for m in _NO_GPU_MARKERS) and "panicked" in text:
        return click.ClickException(f"cannot take a screenshot: {NO_GPU_HINT} (viewer log: {log})")
    first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return click.ClickException(f"cannot take a screenshot: {first} (viewer log: {log})")


def screenshot(rrd: Path, png: Path, time_s: float | None, settle_s: float = 2.0) -> None:
    """Open `rrd` in a headless viewer (needs a Vulkan adapter, e.g. Mesa lavapipe), set the time
    cursor to `time_s` on `sim_time`, paused, and save the whole viewer as PNG. The viewer's output
    goes to a log file; a failure is one line (`NO_GPU_HINT` when there is no graphics driver)."""
    from rerun.experimental import ViewerClient  # the viewer API: only where a screenshot is taken

    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    log = Path(tempfile.mkdtemp(prefix="synstand-viewer-")) / "viewer.log"
    try:
        with _child_output_to(log):
            client = ViewerClient.spawn(
                headless=True,
                port=_free_port(),
                hide_welcome_screen=True,
                executable_path=_viewer_executable(),
            )
    except click.ClickException:
        raise
    except Exception as e:  # no graphics adapter, missing binary, …
        raise _viewer_failure(log, e) from None
    try:
        client.open(str(Path(rrd).resolve()))
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            st = client.get_state()
            if st.recordings and not st.loading:
                break
            time.sleep(0.2)
        if time_s is not None:
            client.set_time(TIMELINE, duration=float(time_s), play_state="paused")
        else:
            client.set_time(play_state="paused")
        time.sleep(settle_s)
        png.write_bytes(client.take_screenshot())
    except Exception as e:  # the viewer died (e.g. no render context) or the connection broke
        raise _viewer_failure(log, e) from None
    finally:
        with contextlib.suppress(Exception):
            client.quit()


@click.command("view")
@click.argument("rrd", type=click.Path(path_type=Path))
@click.option(
    "--check", is_flag=True, help="Only validate the file and list what it holds; do not open the viewer."
)
@click.option(
    "--screenshot",
    "png",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Save a PNG of the viewer (headless; no window) instead of opening it.",
)
@click.option(
    "--time", "time_s", type=FINITE_FLOAT, default=None, help="With --screenshot: time cursor on sim_time, s."
)
@click.option(
    "--web", is_flag=True, help="Serve Rerun's web viewer (open the printed http://… address in a browser)."
)
def view_cmd(rrd, check, png, time_s, web) -> None:
    """Open a .rrd in the Rerun viewer bundled with rerun-sdk (the file is validated first)."""
    info = check_rrd(rrd)
    if check:
        click.echo(
            f"{rrd}: {info['recordings']} recording(s), {info['chunks']} chunks, "
            f"{len(info['entities'])} entities; content hash: {info['hash']}"
        )
        for e in info["entities"]:
            click.echo(f"  {e}")
        return
    if png is not None:
        screenshot(rrd, png, time_s)
        click.echo(f"screenshot → {png}")
        return
    if web:
        code = subprocess.call([_viewer_executable(), "--web-viewer", str(rrd)])
        if code not in (0, 130, -2):  # Ctrl-C ends the server
            raise click.ClickException(f"the Rerun web viewer exited with code {code}")
        return
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise click.ClickException(
            "no display (DISPLAY and WAYLAND_DISPLAY are unset): use --web for the browser viewer, "
            "--screenshot PNG for a picture, or open the file on a machine with a screen"
        )
    code = subprocess.call([_viewer_executable(), str(rrd)])
    if code != 0:
        raise click.ClickException(f"the Rerun viewer exited with code {code}")


def register(group: click.Group) -> None:
    """Add `simulate`, `record` and `view` to the `synstand` group."""
    group.add_command(simulate_cmd)
    group.add_command(record_cmd)
    group.add_command(view_cmd)
