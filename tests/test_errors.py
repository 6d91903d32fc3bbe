"""The exception hierarchy (issue 13, item 4): each error variant of the core arrives as its
subclass of `synstand.SynstandError`; every class is a ValueError (old `except ValueError` code
keeps working), and a missing file is an OSError as well."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

import synstand
from synstand import _core, sweep
from synstand.data import c3d

CLASSES = [getattr(synstand, n) for n in synstand.errors.__all__]
NOT_FOUND = [synstand.ModelFileNotFoundError, synstand.SweepSpecNotFoundError, synstand.TrialNotFoundError]


def test_every_class_is_a_synstand_error_shown_as_synstand() -> None:
    assert _core.SynstandError is synstand.SynstandError  # the extension raises the same classes
    for cls in CLASSES:
        assert cls.__module__ == "synstand", cls
        assert issubclass(cls, synstand.SynstandError) and issubclass(cls, ValueError), cls
        assert issubclass(cls, OSError) == (cls in NOT_FOUND), cls
    for cls in NOT_FOUND:
        assert issubclass(cls, FileNotFoundError)


def test_parameter_errors_of_the_core(model: synstand.Model) -> None:
    with pytest.raises(
        synstand.ParameterError, match=r"postural.delay_s = 150 is out of range: allowed \[0, 1\] s"
    ):
        model.replace({"postural.delay_s": 150})
    with pytest.raises(synstand.ParameterError, match="not a finite number"):
        model.replace({"chair.height_m": math.nan})
    with pytest.raises(synstand.ParameterError, match="unknown parameter 'chair.heigth_m'"):
        model.replace({"chair.heigth_m": 0.5})
    with pytest.raises(synstand.ParameterError, match="not a model variant"):
        synstand.Model.variant("no_such_variant")


def test_every_range_message_names_the_unit(model: synstand.Model) -> None:
    checked = 0
    for path, _, unit, lo, hi in model.params():
        for x in [v for v in (hi + 1.0 + abs(hi), lo - 1.0 - abs(lo)) if math.isfinite(v)]:
            try:
                model.replace({path: x})
            except synstand.ParameterError as e:
                if "out of range" in str(e) and unit not in ("", "1"):
                    assert str(e).endswith(f" {unit}") or f" {unit} " in str(e), (path, unit, str(e))
                    checked += 1
    assert checked > 100


def test_model_file_errors(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.toml"
    with pytest.raises(synstand.ModelFileNotFoundError, match="nowhere.toml") as e:
        synstand.Model.from_toml(missing)
    assert isinstance(e.value, OSError) and isinstance(e.value, FileNotFoundError)
    with pytest.raises(FileNotFoundError):
        synstand.Model.default().with_synergies(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = = not toml")
    with pytest.raises(synstand.ModelFileError, match="cannot parse") as e2:
        synstand.Model.from_toml(bad)
    assert not isinstance(e2.value, OSError)
    with pytest.raises(synstand.ModelFileError, match="not a regular file") as e3:
        synstand.Model.from_toml(tmp_path)  # a folder
    assert not isinstance(e3.value, OSError)


def test_hash_mismatch_error(tmp_path: Path) -> None:
    models = tmp_path / "models"
    shutil.copytree(synstand.model.MODELS_DIR, models)
    csv = models / "reference_motion.csv"
    csv.write_text(csv.read_text() + "\n")
    with pytest.raises(synstand.HashMismatchError, match="reference_motion.csv: content hash mismatch"):
        synstand.Model.from_toml(models / "default.toml")


def test_a_panic_is_an_internal_error() -> None:
    with pytest.raises(synstand.InternalError, match="internal error"):
        _core._guard_selftest()


def test_a_bad_argument_of_the_core_is_the_base_class(model: synstand.Model) -> None:
    with pytest.raises(synstand.SynstandError, match=r"expected shape \(4,\) or \(T, 4\)") as e:
        model.inverse_dynamics([0.0, 0.0], [0.0] * 4, [0.0] * 4)
    assert type(e.value) is synstand.SynstandError


def test_sweep_errors(tmp_path: Path) -> None:
    allowed = r"sweep.bogus: unknown key: allowed \['chunk_size', 'description'"
    with pytest.raises(synstand.SweepSpecError, match=allowed):
        sweep.parse_spec('[sweep]\nname = "x"\nbogus = 1\n[axes]\n"chair.height_m" = [0.5]\n')
    with pytest.raises(
        synstand.SweepSpecError, match=r"chair.height_m = 9 is out of range: allowed \[0.1, 1.5\] m"
    ):
        sweep.parse_spec('[sweep]\nname = "x"\n[axes]\n"chair.height_m" = [9.0]\n')
    with pytest.raises(synstand.SweepSpecNotFoundError) as e:
        sweep.load_spec(tmp_path / "none.toml")
    assert isinstance(e.value, FileNotFoundError)
    with pytest.raises(synstand.SweepDirError, match="not a synstand sweep directory"):
        sweep.info(tmp_path)


def test_spec_axis_errors_name_the_allowed_keys_and_types() -> None:
    head = '[sweep]\nname = "x"\n'
    with pytest.raises(synstand.SweepSpecError, match=r"unknown key\(s\) \['step'\].*\{start, stop, num\}"):
        sweep.parse_spec(
            head + '[axes]\n"synergy.3.onset_shift_s" = {start = 0.0, stop = 0.1, step = 0.05}\n'
        )
    with pytest.raises(synstand.SweepSpecError, match=r"'3 s' \(str\): expected a number of seconds") as e:
        sweep.parse_spec('[sweep]\nname = "x"\nduration_s = "3 s"\n[axes]\n"chair.height_m" = [0.5]\n')
    assert "out of range" not in str(e.value)


def test_trial_errors(tmp_path: Path) -> None:
    with pytest.raises(synstand.TrialNotFoundError, match="no such file") as e:
        c3d.read_trial(tmp_path / "none.c3d")
    assert isinstance(e.value, FileNotFoundError)
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"not a c3d")
    with pytest.raises(synstand.TrialError, match="not a readable C3D file") as e2:
        c3d.read_trial(bad)
    assert not isinstance(e2.value, OSError)


def test_except_value_error_still_catches_them(model: synstand.Model) -> None:
    with pytest.raises(ValueError):
        model.replace({"postural.delay_s": 150})
