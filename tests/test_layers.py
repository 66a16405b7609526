"""The one-way layers of the package: every import, lazy ones included, goes down or sideways.

Layers, lowest first (docs/architecture.md):

0. ``errors``, ``validate`` (and the checkout finder);
1. ``description`` and ``model``: the rig as data and file, the physics on angles;
2. ``plant``: components the simulator composes;
3. ``controllers`` and ``design``: control laws and linear designs;
4. ``sim``: the simulator of the digital loop, scenarios, sweeps;
5. ``identify``, ``io``, ``friction``: identification and importers;
6. command lines: ``cli``, ``viz`` and every ``__main__`` module.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = {"furuta_pin": "furuta_pin", "controllers": "furuta_pin.controllers", "viz": "furuta_pin.viz"}
LAYERS: dict[str, int] = {
    "furuta_pin.errors": 0,
    "furuta_pin.validate": 0,
    "furuta_pin._checkout": 0,
    "furuta_pin.files": 0,
    "furuta_pin.table": 0,
    "furuta_pin.budget": 0,
    "furuta_pin.description": 1,
    "furuta_pin.model": 1,
    "furuta_pin.plant": 2,
    "furuta_pin.controllers": 3,
    "furuta_pin.design": 3,
    "furuta_pin.sim": 4,
    "furuta_pin.identify": 5,
    "furuta_pin.io": 5,
    "furuta_pin.friction": 5,
    "furuta_pin.envs": 5,
    "furuta_pin.cli": 6,
    "furuta_pin.sweep": 6,
    "furuta_pin.viz": 6,
    "furuta_pin.urdf": 0,
}


def layer_of(module: str) -> int | None:
    """The layer of a package module; ``None`` for the package root (it only re-exports)."""
    if module == "furuta_pin":
        return None
    if module.endswith(".__main__"):
        return 6
    best = max((k for k in LAYERS if module == k or module.startswith(k + ".")), key=len, default=None)
    if best is None:
        raise AssertionError(f"module {module} has no layer; add it to LAYERS and to docs/architecture.md")
    return LAYERS[best]


def package_modules() -> dict[str, Path]:
    """Every module of the package, by dotted name, from the source folders."""
    out: dict[str, Path] = {}
    for folder, pkg in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("").parts
            parts = [p for p in rel if p != "__init__"]
            out[".".join([pkg, *parts])] = path
    return out


def imports_of(module: str, path: Path) -> list[tuple[int, str]]:
    """Every ``furuta_pin`` module imported anywhere in ``path`` (line, absolute name)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("furuta_pin")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base[: len(base) - node.level + 1]
                name = ".".join(anchor + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.startswith("furuta_pin"):
                # ``from furuta_pin.x import y`` may import the submodule y
                subs = [f"{name}.{a.name}" for a in node.names]
                known = package_modules()
                found += [(node.lineno, s) for s in subs if s in known] or [(node.lineno, name)]
    return found


MODULES = package_modules()


def test_every_module_has_a_layer_and_a_docstring():
    """Each module belongs to exactly one layer and its first docstring line says what it holds."""
    assert len(MODULES) >= 90
    for name, path in MODULES.items():
        layer_of(name)
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
        assert doc and len(doc.splitlines()[0]) > 10, f"{path}: no first docstring line"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_go_down_only(module):
    """No module imports one of a higher layer (lazy imports inside functions included)."""
    own = layer_of(module)
    if own is None:
        return
    bad = []
    for line, target in imports_of(module, MODULES[module]):
        there = layer_of(target)
        if there is not None and there > own:
            bad.append(f"{MODULES[module].relative_to(ROOT)}:{line} imports {target} (layer {there} > {own})")
    assert not bad, "; ".join(bad)


def test_the_layer_check_catches_an_upward_import(tmp_path):
    """The checker itself flags an upward import (so that a pass is not vacuous)."""
    f = tmp_path / "x.py"
    f.write_text(
        '"""A plant module that imports the simulator."""\nfrom furuta_pin.sim.simulator import Plant\n'
    )
    found = imports_of("furuta_pin.plant.x", f)
    assert found == [(2, "furuta_pin.sim.simulator")]
    assert layer_of(found[0][1]) == 4 > layer_of("furuta_pin.plant.x") == 2
