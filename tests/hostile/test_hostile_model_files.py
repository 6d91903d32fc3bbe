"""Hostile model files through `synstand.Model.from_toml` (issue 16): `extends` cycles (a file
extending itself, or through others) and chains deeper than `MAX_EXTENDS_DEPTH` give one clear
error naming the chain — run in a child interpreter, so that a regression (they used to overflow
the stack and kill the interpreter) fails the test instead of the test run; non-model `extends`
targets are never quoted; devices and folders are refused unread."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import synstand
from synstand import _core
from synstand.errors import SynstandError

MODELS = Path(__file__).resolve().parents[2] / "models"


def load_in_child(path: Path) -> str:
    """Load `path` in a fresh interpreter; the SynstandError's message (the child must not crash)."""
    code = textwrap.dedent(
        f"""
        import synstand
        try:
            synstand.Model.from_toml({str(path)!r})
        except synstand.SynstandError as e:
            print("ERROR", e)
        else:
            print("LOADED")
        """
    )
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"the interpreter died ({r.returncode}): {r.stderr[-2000:]}"
    assert time.perf_counter() - t0 < 30
    return r.stdout.strip()


def test_a_file_extending_itself(tmp_path):
    (tmp_path / "self.toml").write_text('extends = "self.toml"\n')
    out = load_in_child(tmp_path / "self.toml")
    assert out.startswith("ERROR extends: cycle") and "self.toml → self.toml" in out, out


def test_a_cycle_through_other_files(tmp_path):
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "c.toml"\n[set]\n"chair.height_m" = 0.5\n')
    (tmp_path / "c.toml").write_text('extends = "./a.toml"\n')
    out = load_in_child(tmp_path / "a.toml")
    assert "cycle" in out and "a.toml → b.toml → c.toml → ./a.toml" in out, out


def _chain(folder: Path, n: int) -> Path:
    """n files in all: v0 → v1 → … → default.toml (a copy of the repository's, with its data)."""
    for f in ("default.toml", "nominal_synergies.toml", "reference_motion.csv"):
        (folder / f).write_bytes((MODELS / f).read_bytes())
    for i in range(n - 1):
        nxt = "default.toml" if i + 2 == n else f"v{i + 1}.toml"
        (folder / f"v{i}.toml").write_text(f'extends = "{nxt}"\n[set]\n"chair.height_m" = 0.4{i % 10}\n')
    return folder / "v0.toml"


def test_extends_depth_limit(tmp_path):
    assert _core.MAX_EXTENDS_DEPTH == 16
    (tmp_path / "ok").mkdir()
    m = synstand.Model.from_toml(_chain(tmp_path / "ok", 16))
    assert m.get("chair.height_m") == 0.40
    (tmp_path / "deep").mkdir()
    out = load_in_child(_chain(tmp_path / "deep", 17))
    assert "deeper than the limit of 16 files" in out and "v0.toml → v1.toml" in out, out


def test_a_chain_of_1200_files(tmp_path):
    out = load_in_child(_chain(tmp_path, 1200))
    assert out.startswith("ERROR extends: chain") and "deeper than the limit" in out, out


def test_non_model_targets_are_not_quoted(tmp_path):
    secret = "SECRET-4242 root:x:0:0:root:/root:/bin/bash"
    (tmp_path / "notes.txt").write_text(f"{secret}\n")
    (tmp_path / "v.toml").write_text('extends = "notes.txt"\n')
    with pytest.raises(SynstandError) as e:
        synstand.Model.from_toml(tmp_path / "v.toml")
    msg = str(e.value)
    assert "notes.txt" in msg and "line 1" in msg and "SECRET" not in msg and "root" not in msg
    if Path("/etc/passwd").is_file():
        (tmp_path / "p.toml").write_text('extends = "/etc/passwd"\n')
        with pytest.raises(SynstandError) as e:
            synstand.Model.from_toml(tmp_path / "p.toml")
        assert "/etc/passwd" in str(e.value) and "root:" not in str(e.value) and ":0:0:" not in str(e.value)
        assert "\n" not in str(e.value)


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_devices_and_folders_are_refused_unread(tmp_path):
    (tmp_path / "z.toml").write_text('extends = "/dev/zero"\n')
    t0 = time.perf_counter()
    with pytest.raises(SynstandError, match='extends = "/dev/zero" is outside the model file'):
        synstand.Model.from_toml(tmp_path / "z.toml")
    with pytest.raises(SynstandError, match="/dev/zero: not a regular file"):
        synstand.Model.from_toml(tmp_path / "z.toml", data_path=["/dev"])
    with pytest.raises(SynstandError, match="not a regular file"):
        synstand.Model.from_toml("/dev/zero")
    with pytest.raises(SynstandError, match="not a regular file"):
        synstand.Model.from_toml(tmp_path)
    assert time.perf_counter() - t0 < 2.0


def test_booleans_are_not_numbers_in_a_variant(tmp_path):
    for f in ("default.toml", "nominal_synergies.toml", "reference_motion.csv"):
        (tmp_path / f).write_bytes((MODELS / f).read_bytes())
    (tmp_path / "v.toml").write_text('extends = "default.toml"\n[set]\n"segments.hat.mass_kg" = true\n')
    with pytest.raises(SynstandError, match=r"segments\.hat\.mass_kg: true is a boolean, not a number"):
        synstand.Model.from_toml(tmp_path / "v.toml")
    (tmp_path / "w.toml").write_text('extends = "default.toml"\n[set]\n"chair.enabled" = false\n')
    assert synstand.Model.from_toml(tmp_path / "w.toml").get("chair.enabled") == 0.0
    for v in ("nan", "inf", "-inf"):
        (tmp_path / "n.toml").write_text(f'extends = "default.toml"\n[set]\n"chair.height_m" = {v}\n')
        with pytest.raises(SynstandError, match=r"chair\.height_m = .* is not a finite number"):
            synstand.Model.from_toml(tmp_path / "n.toml")


def test_the_shipped_variants_still_load():
    for name in _core.VARIANTS:
        assert synstand.Model.from_toml(MODELS / f"{name}.toml").name == synstand.Model.variant(name).name


def test_with_synergies_refuses_devices_folders_and_binary(model, tmp_path):
    if Path("/dev/zero").exists():
        with pytest.raises(SynstandError, match="/dev/zero: not a regular file"):
            model.with_synergies("/dev/zero")
    with pytest.raises(SynstandError, match="not a regular file"):
        model.with_synergies(tmp_path)
    (tmp_path / "b.toml").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(SynstandError, match="not UTF-8 text"):
        model.with_synergies(tmp_path / "b.toml")
    with pytest.raises(SynstandError, match="expected a mapping"):
        model.replace([("chair.height_m", 0.5)])  # type: ignore[arg-type]


def test_unknown_keys_in_a_variant_file(tmp_path):
    for f in ("default.toml", "nominal_synergies.toml", "reference_motion.csv"):
        (tmp_path / f).write_bytes((MODELS / f).read_bytes())
    (tmp_path / "v.toml").write_text('extends = "default.toml"\n[model]\nnam = "typo"\n')
    with pytest.raises(SynstandError, match=r"model\.nam: unknown key"):
        synstand.Model.from_toml(tmp_path / "v.toml")
