"""Tests of the packaging: every source folder is shipped, under its mapped name."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    tomllib = pytest.importorskip("tomli")


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_every_subpackage_is_listed():
    """Each folder with an __init__.py under furuta_pin/ (and the mapped folders) is a listed package."""
    cfg = _pyproject()["tool"]["setuptools"]
    listed = set(cfg["packages"])
    mapped = {name: ROOT / folder for name, folder in cfg["package-dir"].items()}
    found = set()
    for name, folder in mapped.items():
        for init in folder.rglob("__init__.py"):
            rel = init.parent.relative_to(folder).parts
            found.add(".".join((name, *rel)))
    assert found == listed, f"unlisted: {sorted(found - listed)}, missing: {sorted(listed - found)}"


def test_no_generic_top_level_names():
    """Only furuta_pin is installed at the top level; controllers and viz live under it."""
    cfg = _pyproject()["tool"]["setuptools"]
    assert {p.split(".")[0] for p in cfg["packages"]} == {"furuta_pin"}
    assert cfg["package-dir"]["furuta_pin.controllers"] == "controllers"
    assert cfg["package-dir"]["furuta_pin.viz"] == "viz"
    assert "*.urdf" in cfg["package-data"]["furuta_pin.urdf"]


def test_mapped_folders_imported_only_by_their_package_name():
    """No file imports ``controllers`` or ``viz`` by the folder name: installed, only ``furuta_pin.<name>`` exists.

    With the checkout on ``sys.path`` the folder name would load a second copy of each module
    (a patch of one is not seen by the other, ``isinstance`` across them fails).
    """
    import re

    pattern = re.compile(r"^\s*(from|import)\s+(controllers|viz)(\.|\s|$)", re.MULTILINE)
    found = [
        f"{path.relative_to(ROOT)}"
        for folder in ("furuta_pin", "controllers", "viz", "tests", "bench", "scripts")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if pattern.search(path.read_text(encoding="utf-8"))
    ]
    assert found == []
