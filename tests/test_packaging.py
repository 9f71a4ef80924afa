"""What an installed wheel carries: the shipped configurations, the example data, py.typed, the
licence; and the configuration names and old ``configs/`` paths still resolve."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from softgrasp.errors import InvalidConfigError
from softgrasp.experiments.run import resolve_config, shipped_configs

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "softgrasp"
CONFIG_FILES = sorted((PACKAGE / "configs").glob("*.toml"))


@pytest.fixture(scope="module")
def wheel_names(tmp_path_factory) -> set[str]:
    """The file names inside a wheel built offline from a copy of the source tree."""
    tree = tmp_path_factory.mktemp("tree")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, tree / name)
    shutil.copytree(ROOT / "src", tree / "src",
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    out = tmp_path_factory.mktemp("wheel")
    # --no-build-isolation: the build backend comes from the dev extra, so no network is needed.
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                           "--no-build-isolation", "--wheel-dir", str(out), str(tree)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    wheels = list(out.glob("softgrasp-*.whl"))
    assert len(wheels) == 1, wheels
    with zipfile.ZipFile(wheels[0]) as archive:
        return set(archive.namelist())


def test_there_are_shipped_configs():
    names = {path.stem for path in CONFIG_FILES}
    assert {"ci_small", "monotonicity", "force_sweep", "timing"} <= names
    assert shipped_configs() == sorted(names)
    assert not (ROOT / "configs").exists(), "configs/ moved into src/softgrasp/configs/"


def test_wheel_carries_configs_data_and_marker(wheel_names):
    for path in CONFIG_FILES:
        assert f"softgrasp/configs/{path.name}" in wheel_names
    assert "softgrasp/py.typed" in wheel_names
    assert "softgrasp/data/example_trajectory.npz" in wheel_names
    assert any(name.endswith("licenses/LICENSE") for name in wheel_names), sorted(
        n for n in wheel_names if "dist-info" in n)


def test_licence_matches_pyproject():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


@pytest.mark.parametrize("path", CONFIG_FILES, ids=lambda p: p.stem)
def test_every_shipped_config_resolves_by_name_from_anywhere(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no configs/ here: the package's copy is used
    config, text = resolve_config(path.stem)
    assert text == path.read_text()
    same, _ = resolve_config(f"configs/{path.name}")  # the pre-move spelling
    assert same == config
    by_path, _ = resolve_config(path)
    assert by_path == config


def test_local_configs_folder_overrides_and_missing_paths_fail(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "ci_small.toml").write_text(
        'name = "monotonicity"\ngrasps_per_object = 7\n')
    config, _ = resolve_config("ci_small")
    assert config.grasps_per_object == 7
    with pytest.raises(InvalidConfigError, match="nosuch.toml"):
        resolve_config("configs/nosuch.toml")
    with pytest.raises(InvalidConfigError, match="shipped configuration"):
        resolve_config("nosuch")
