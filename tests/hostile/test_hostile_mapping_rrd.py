"""One-line failures (issue 16, items 6-7): wrong types in a C3D mapping file name the file and
the field; a recording (`--rrd`) that cannot be written — a parent that is a file, a device or
FIFO in its place, Rerun's writer failing (disk full) — is one line naming it, and no temporary
file is left."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from synstand.data import c3d
from synstand.errors import TrialError
from synstand.viz import record
from tests.cli_runner import run_cli

ENOSPC_FROM_RERUN = "Failed to encode LogMsg: Failed to write: No space left on device (os error 28)"


@pytest.mark.parametrize(
    "text,field",
    [
        ("[emg]\nTA = 5\n", "[emg] TA = 5: a number, expected a C3D label"),
        ('[emg]\nTA = ["EMG_TA"]\n', "[emg] TA = ['EMG_TA']: a list"),
        ('[markers]\nankle = 1\nknee = "K"\nhip = "H"\nlumbar = "L"\nhead = "X"\n', "[markers] ankle = 1"),
        ("[rates]\nmarkers_hz = -200.0\n", "[rates] markers_hz = -200.0: allowed > 0 Hz"),
        ('[rates]\nanalog_hz = "fast"\n', "[rates] analog_hz = 'fast': text, expected a number"),
        ("[rates]\nframes = 3\n", "[rates] unknown key 'frames'"),
        ("[mvc]\nTA = true\n", "[mvc] TA = True: a boolean, expected a number"),
        ("[mvc]\nTA = inf\n", "[mvc] TA = inf: allowed > 0"),
        ("[gaps]\nmax_fill_s = nan\n", "[gaps] max_fill_s = nan: allowed ≥ 0 s"),
        ("[axes]\nforward = 1\n", "[axes] forward = 1: a number, expected one of"),
        ("emg = 5\n", "emg = 5: a number, expected a table [emg]"),
        ("[extra]\nx = 1\n", "unknown table [extra]"),
        ("[plates]\nseat = 5\n", "plates.seat = 5: a number, expected a table"),
        (
            '[plates.seat]\nforward = { label = "A", scale = "big" }\nup = { label = "B" }\n',
            "[plates.seat] forward.scale = 'big': text, expected a number",
        ),
        (
            '[plates.seat]\nforward = { label = "A", offset = 1 }\nup = { label = "B" }\n',
            "[plates.seat] forward.offset: unknown key",
        ),
        ('[plates.seat]\nforward = { label = 3 }\nup = { label = "B" }\n', "[plates.seat] forward.label = 3"),
    ],
)
def test_wrong_types_in_a_mapping_file_name_the_field(tmp_path, text, field):
    p = tmp_path / "m.toml"
    p.write_text(text)
    with pytest.raises(TrialError) as e:
        c3d.load_mapping(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: ") and field in msg and "\n" not in msg, msg


def test_a_mapping_given_as_a_dict_is_checked_too(tmp_path):
    m = c3d.load_mapping(None)
    m["emg"] = {**m["emg"], "TA": 5}
    with pytest.raises(TrialError, match=r"mapping: \[emg\] TA = 5"):
        c3d.read_trial(tmp_path / "none.c3d", m)


def _no_temp_left(folder: Path) -> None:
    assert not [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


def _simulate_rrd(path: Path, capsys, monkeypatch) -> tuple[int, str]:
    code, _, err = run_cli(["simulate", "--duration", "0.2", "--rrd", str(path)], capsys, monkeypatch)
    return code, err


def test_rrd_under_a_regular_file_is_one_line(tmp_path, capsys, monkeypatch):
    (tmp_path / "afile").write_text("x")
    code, err = _simulate_rrd(tmp_path / "afile" / "x.rrd", capsys, monkeypatch)
    assert code == 2 and err.count("\n") == 1, err
    want = f"error: [Errno 20] cannot write the recording {tmp_path / 'afile' / 'x.rrd'}: "
    assert err == want + f"{tmp_path / 'afile'} is not a folder\n", err
    _no_temp_left(tmp_path)


def test_rrd_over_a_fifo_is_refused_and_the_fifo_kept(tmp_path, capsys, monkeypatch):
    fifo = tmp_path / "pipe.rrd"
    os.mkfifo(fifo)
    code, err = _simulate_rrd(fifo, capsys, monkeypatch)
    assert code == 2 and "not a regular file" in err and err.count("\n") == 1, err
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    _no_temp_left(tmp_path)


@pytest.mark.parametrize("where", ["log", "flush", "save"])
def test_a_failing_writer_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch, where):
    """Rerun reports a full disk as a RuntimeError from the logging call, the flush or save()."""

    def fail(*a, **k):
        raise RuntimeError(ENOSPC_FROM_RERUN)

    if where == "log":
        monkeypatch.setattr(record, "log_run", fail)
    elif where == "flush":
        monkeypatch.setattr(record.rr.RecordingStream, "flush", fail)
    else:
        monkeypatch.setattr(record.rr.RecordingStream, "save", fail)
    code, err = _simulate_rrd(tmp_path / "x.rrd", capsys, monkeypatch)
    assert code == 1 and err.count("\n") == 1, err  # ENOSPC: a failed run
    assert f"cannot write the recording {tmp_path / 'x.rrd'}: Failed to encode" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_write_runs_a_failing_writer_keeps_an_older_recording(tmp_path, monkeypatch):
    """fig8 and reproduce write through `write_runs`: the same guarantee, and a recording already
    in place stays as it was."""
    import synstand

    model = synstand.Model.default()
    res = synstand.simulate(model, duration_s=0.2, record=True)
    path = record.write_runs(tmp_path / "f.rrd", [("a", model, res)])
    before = path.read_bytes()
    monkeypatch.setattr(
        record, "log_run", lambda *a, **k: (_ for _ in ()).throw(PermissionError(13, "denied"))
    )
    with pytest.raises(PermissionError):
        record.write_runs(path, [("a", model, res)])
    monkeypatch.setattr(
        record, "log_run", lambda *a, **k: (_ for _ in ()).throw(RuntimeError(ENOSPC_FROM_RERUN))
    )
    with pytest.raises(OSError, match="cannot write the recording .*f.rrd: Failed to encode") as e:
        record.write_runs(path, [("a", model, res)])
    assert e.value.errno == 28
    assert path.read_bytes() == before
    _no_temp_left(tmp_path)
