"""Run from a source checkout: map the design card's sibling folders into the package.

``pyproject.toml`` maps ``controllers/``, ``viz/`` and ``urdf/`` at the repository
root to ``furuta_pin.controllers``, ``furuta_pin.viz`` and ``furuta_pin.urdf``; an
installed package has them inside already. When ``furuta_pin`` is imported from a
checkout (``python -m pytest`` at the root puts it first on ``sys.path``), this finder
resolves exactly those three names to the root folders, and nothing else: the
root's ``tests``, ``bench`` and ``scripts`` stay outside the package.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

__all__ = ["MAPPED", "install_checkout_finder"]

MAPPED = ("controllers", "viz", "urdf")


class _CheckoutFinder:
    """A meta-path finder for ``furuta_pin.<name>`` with ``name`` in :data:`MAPPED`."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def find_spec(
        self, fullname: str, path: Sequence[str] | None = None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        """Return the spec of a mapped folder's package, or ``None`` for any other name."""
        prefix, _, name = fullname.partition(".")
        if prefix != "furuta_pin" or name not in MAPPED:
            return None
        init = self.root / name / "__init__.py"
        return importlib.util.spec_from_file_location(
            fullname, init, submodule_search_locations=[str(init.parent)]
        )


def install_checkout_finder(package_dir: Path) -> bool:
    """Install the finder when ``package_dir`` sits in a checkout; returns whether it did."""
    root = package_dir.resolve().parent
    if not ((root / "pyproject.toml").is_file() and (root / "controllers" / "__init__.py").is_file()):
        return False
    if (package_dir / "controllers").exists():  # an installed tree has the folders inside
        return False
    if not any(isinstance(f, _CheckoutFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _CheckoutFinder(root))  # before an editable install of another checkout
    return True
