"""Self-contained artefacts (issue 13, item 1): the core crate packages every file it embeds, and
the bundled sweep specs are package data that work from any folder."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

import synstand
from synstand import sweep
from synstand.sweep import spec as spec_mod

CORE = Path(__file__).resolve().parents[1] / "crates" / "synstand-core"
_INCLUDE = re.compile(r'include_(?:str|bytes)!\(\s*"([^"]+)"\s*\)')


def _included_files() -> set[Path]:
    """Every file an `include_str!`/`include_bytes!` of the core's sources names (resolved)."""
    found = set()
    for rs in (CORE / "src").rglob("*.rs"):
        for rel in _INCLUDE.findall(rs.read_text()):
            found.add((rs.parent / rel).resolve())
    return found


def test_the_core_embeds_files_inside_its_crate_only() -> None:
    included = _included_files()
    assert len(included) >= 9  # the default model, its variants, data files, the subject's truth
    for f in included:
        assert f.is_file(), f
        assert f.is_relative_to(CORE.resolve()), f"{f} is outside the crate: `cargo package` drops it"


@pytest.mark.skipif(shutil.which("cargo") is None, reason="needs cargo")
def test_cargo_package_lists_every_embedded_file() -> None:
    p = subprocess.run(
        ["cargo", "package", "-p", "synstand-core", "--list", "--allow-dirty", "--offline"],
        cwd=CORE,
        capture_output=True,
        text=True,
        check=True,
    )
    listed = {line.strip() for line in p.stdout.splitlines() if line.strip()}
    missing = [f for f in _included_files() if str(f.relative_to(CORE.resolve())) not in listed]
    assert not missing, f"not in `cargo package --list`: {missing}"


def test_embedded_files_equal_the_model_files_byte_for_byte() -> None:
    # The core's embedded copies are the files of assets/ (the synergy files are hashed).
    assets = CORE / "assets"
    names = ("default.toml", "nominal_synergies.toml", "provisional_synergies.toml", "reference_motion.csv")
    for name in names:
        assert synstand._core.embedded_file(name) == (assets / name).read_text(), name


def test_the_repository_folders_link_to_the_packaged_files(repo_root: Path) -> None:
    assert (repo_root / "models").resolve() == (CORE / "assets").resolve()
    assert (repo_root / "sweeps").resolve() == spec_mod.bundled_dir().resolve()


def test_bundled_specs_load_from_any_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # no sweeps/ here
    names = spec_mod.bundled_specs()
    assert {"paper_fig8", "elderly", "onset_d1_d3"} <= set(names)
    for typed in ("sweeps/paper_fig8.toml", "paper_fig8.toml", "paper_fig8"):
        s = sweep.load_spec(typed)
        assert s.name == "paper_fig8" and s.n_points == 5, typed


def test_a_local_file_wins_over_the_bundled_spec(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sweeps").mkdir()
    (tmp_path / "sweeps" / "paper_fig8.toml").write_text(
        '[sweep]\nname = "mine"\n[axes]\n"synergy.3.onset_shift_s" = [0.0]\n'
    )
    assert sweep.load_spec("sweeps/paper_fig8.toml").name == "mine"


def test_a_missing_spec_names_the_bundled_ones(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(synstand.SynstandError, match=r"no_such\.toml.*bundled specs: .*paper_fig8"):
        sweep.load_spec("sweeps/no_such.toml")


def test_the_version_has_one_place(repo_root: Path) -> None:
    import tomllib
    from importlib.metadata import version

    project = tomllib.loads((repo_root / "pyproject.toml").read_text())["project"]
    assert "version" not in project and "version" in project["dynamic"]
    cargo = tomllib.loads((repo_root / "Cargo.toml").read_text())["workspace"]["package"]["version"]
    assert synstand.__version__ == synstand.ENGINE_VERSION == version("synstand") == cargo


def test_dependencies_are_ranges_except_the_documented_pins(repo_root: Path) -> None:
    import tomllib

    project = tomllib.loads((repo_root / "pyproject.toml").read_text())["project"]
    deps = project["dependencies"] + [d for ds in project["optional-dependencies"].values() for d in ds]
    pinned = {d.split("==")[0] for d in deps if "==" in d}
    assert pinned == {"rerun-sdk"}  # the .rrd format: the reason is in pyproject.toml
    assert {"rerun", "dask", "c3d", "plots"} <= set(project["optional-dependencies"])


def test_a_missing_extra_is_one_line_naming_it(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import sys

    from synstand.data import c3d

    monkeypatch.setitem(sys.modules, "ezc3d", None)  # `import ezc3d` now fails as if not installed
    trial = tmp_path / "t.c3d"
    trial.write_bytes(b"\0" * 512)
    with pytest.raises(
        synstand.MissingDependencyError, match=r"needs ezc3d.*pip install 'synstand\[c3d\]'"
    ) as e:
        c3d.read_trial(trial)
    assert isinstance(e.value, ImportError)
