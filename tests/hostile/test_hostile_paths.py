"""Confined, quiet paths (issue 16, item 5): the files a model file names (`reference.file`,
`synergies.file`, `extends`) resolve inside its folder — the folder of the file it resolves to,
so the repository's models/ (a link to crates/synstand-core/assets) works — or inside a data
folder allowed by `data_path=` or SYNSTAND_DATA_PATH. `..`, absolute paths and symbolic links
leaving them are a one-line ModelFileError naming the field and the name as written (not what
it points to); a hash mismatch never shows the hash of the file it read."""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import pytest

import synstand
from synstand import _core
from synstand.errors import HashMismatchError, ModelFileError, ModelFileNotFoundError
from tests.cli_runner import run_cli

MODELS = Path(__file__).resolve().parents[2] / "models"
DATA = ("default.toml", "nominal_synergies.toml", "reference_motion.csv")
SECRET = "SECRET-4242 root:x:0:0:root:/root:/bin/bash\n"

pytestmark = pytest.mark.skipif(os.name != "posix", reason="symbolic links")


def model_folder(d: Path) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    for f in DATA:
        shutil.copy(MODELS / f, d / f)
    return d


def naming(field: str, name: str) -> str:
    """The default model text with `reference.file` or `synergies.file` set to `name`."""
    text = (MODELS / "default.toml").read_text()
    old = {
        "reference.file": 'file = "reference_motion.csv"',
        "synergies.file": 'file = "nominal_synergies.toml"',
    }
    assert old[field] in text
    return text.replace(old[field], f'file = "{name}"')


def refused(path: Path, field: str, name: str, **kw) -> str:
    with pytest.raises(ModelFileError) as e:
        synstand.Model.from_toml(path, **kw)
    msg = str(e.value)
    assert f'{field} = "{name}"' in msg and "\n" not in msg, msg
    assert "SECRET" not in msg and "root:x" not in msg, msg
    return msg


def test_the_repositorys_model_files_load_through_the_linked_folder():
    assert MODELS.is_symlink() or MODELS.resolve() != MODELS  # models/ → crates/synstand-core/assets
    assert synstand.Model.from_toml(MODELS / "default.toml").params() == synstand.Model.default().params()
    for name in _core.VARIANTS:
        m = synstand.Model.from_toml(MODELS / f"{name}.toml")
        assert m.params() == synstand.Model.variant(name).params()


@pytest.mark.parametrize("field", ["reference.file", "synergies.file"])
def test_names_leaving_the_folder_are_refused(tmp_path, field):
    d = model_folder(tmp_path / "m")
    (tmp_path / "secret.txt").write_text(SECRET)
    (d / "link.txt").symlink_to(tmp_path / "secret.txt")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "secret.txt").write_text(SECRET)
    (d / "linkdir").symlink_to(tmp_path / "elsewhere")
    names = ["../secret.txt", str(tmp_path / "secret.txt"), "link.txt", "linkdir/secret.txt", "/etc/passwd"]
    names.append("sub/../../secret.txt")
    for name in names:
        (d / "v.toml").write_text(naming(field, name))
        msg = refused(d / "v.toml", field, name)
        assert "outside" in msg or "leading out of" in msg, msg
        if name.startswith("link"):  # the link's target is not shown
            assert "elsewhere" not in msg and str(tmp_path / "secret.txt") not in msg, msg


def test_extends_leaving_the_folder_is_refused(tmp_path):
    d = model_folder(tmp_path / "m")
    model_folder(tmp_path / "other")
    (d / "out.toml").symlink_to(tmp_path / "other" / "default.toml")
    for name in [
        "../other/default.toml",
        str(tmp_path / "other" / "default.toml"),
        "out.toml",
        "/etc/passwd",
    ]:
        (d / "v.toml").write_text(f'extends = "{name}"\n')
        refused(d / "v.toml", "extends", name)
    # A variant's own [synergies] file likewise.
    (d / "v.toml").write_text(
        'extends = "default.toml"\n[synergies]\nfile = "../other/nominal_synergies.toml"\nsha256 = "00"\n'
    )
    refused(d / "v.toml", "synergies.file", "../other/nominal_synergies.toml")


def test_names_inside_the_folder_keep_working(tmp_path):
    real = model_folder(tmp_path / "real")
    (real / "sub").mkdir()
    (tmp_path / "linked").symlink_to(real)  # as models/ → assets/
    (real / "inner.csv").symlink_to(real / "reference_motion.csv")
    nominal = synstand.Model.default()
    for name in [
        "./reference_motion.csv",
        "sub/../reference_motion.csv",
        "inner.csv",
        str(real / "reference_motion.csv"),
        "../real/reference_motion.csv",
    ]:
        (real / "v.toml").write_text(naming("reference.file", name))
        assert synstand.Model.from_toml(tmp_path / "linked" / "v.toml").params() == nominal.params(), name
    # A linked model file: its folder is the one it resolves to.
    (tmp_path / "d.toml").symlink_to(real / "default.toml")
    assert synstand.Model.from_toml(tmp_path / "d.toml").params() == nominal.params()


def test_a_data_folder_by_argument_or_environment(tmp_path, monkeypatch):
    d = model_folder(tmp_path / "m")
    data = tmp_path / "data"
    data.mkdir()
    (d / "reference_motion.csv").rename(data / "reference_motion.csv")
    monkeypatch.delenv("SYNSTAND_DATA_PATH", raising=False)
    with pytest.raises(ModelFileNotFoundError, match="reference.file"):
        synstand.Model.from_toml(d / "default.toml")
    nominal = synstand.Model.default().params()
    assert synstand.Model.from_toml(d / "default.toml", data_path=[data]).params() == nominal
    monkeypatch.setenv("SYNSTAND_DATA_PATH", os.pathsep.join([str(tmp_path / "empty"), str(data)]))
    (tmp_path / "empty").mkdir()
    assert synstand.Model.from_toml(d / "default.toml").params() == nominal
    # Names leaving every allowed folder stay refused; `..` into an allowed one is fine.
    (d / "v.toml").write_text(naming("reference.file", "../data/reference_motion.csv"))
    assert synstand.Model.from_toml(d / "v.toml").params() == nominal
    (d / "v.toml").write_text(naming("reference.file", "/etc/passwd"))
    refused(d / "v.toml", "reference.file", "/etc/passwd")
    # A data folder that does not exist is named.
    monkeypatch.setenv("SYNSTAND_DATA_PATH", str(tmp_path / "nowhere"))
    with pytest.raises(synstand.SynstandError, match="data folder.*nowhere"):
        synstand.Model.from_toml(d / "default.toml")


def test_a_hash_mismatch_shows_neither_content_nor_the_files_hash(tmp_path):
    d = model_folder(tmp_path / "m")
    (d / "notes.txt").write_text(SECRET)
    (d / "v.toml").write_text(naming("reference.file", "notes.txt"))
    with pytest.raises(HashMismatchError) as e:
        synstand.Model.from_toml(d / "v.toml")
    msg = str(e.value)
    expected = hashlib.sha256((MODELS / "reference_motion.csv").read_bytes()).hexdigest()
    assert "notes.txt: content hash mismatch" in msg and "reference.sha256" in msg and expected in msg
    assert hashlib.sha256(SECRET.encode()).hexdigest() not in msg and "SECRET" not in msg


def test_the_cli_refuses_in_one_line(tmp_path, capsys, monkeypatch):
    d = model_folder(tmp_path / "m")
    (d / "v.toml").write_text(naming("reference.file", "../../../../../../etc/passwd"))
    code, out, err = run_cli(
        ["simulate", "--model", str(d / "v.toml"), "--duration", "0.1"], capsys, monkeypatch
    )
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: "), err
    assert 'reference.file = "../../../../../../etc/passwd" is outside' in err and "root:x" not in err
