"""Every repository path named in README.md and docs/ exists, so that the docs cannot drift from the tree."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
TOP = ("furuta_pin/", "controllers/", "viz/", "tests/", "bench/", "scripts/", "urdf/", "docs/", ".ci/")
# Written by a run, not kept in the tree: the outputs of the commands the docs show.
GENERATED = ("bench/results/", "furuta_out/")
TICKED = re.compile(r"`([A-Za-z0-9_.\-/]+)`")
LINKED = re.compile(r"\]\(([^)#\s]+)\)")


def named_paths(text: str) -> set[str]:
    """Repository paths in backticks or markdown links (URLs and bare file names excluded)."""
    # a folder ends with "/", a file has an extension: "furuta_pin/Furuta-v0" is an environment id
    found = {
        m
        for m in TICKED.findall(text)
        if m.startswith(TOP) and (m.endswith("/") or "." in m.rsplit("/", 1)[-1])
    }
    found |= {m for m in LINKED.findall(text) if "://" not in m}
    return found


def test_the_extractor_finds_paths_and_ignores_urls():
    """The path extractor sees ticked and linked paths, and skips URLs and module names."""
    got = named_paths("see `furuta_pin/sim/` and [m](docs/models.md), [w](https://x.org/a), `furuta_pin.sim`")
    assert got == {"furuta_pin/sim/", "docs/models.md"}


def test_every_path_in_the_docs_exists():
    """Each path a document names resolves in the tree (relative to the repository, or to the document)."""
    missing = []
    count = 0
    for doc in DOCS:
        for path in sorted(named_paths(doc.read_text(encoding="utf-8"))):
            if path.startswith(GENERATED):
                continue
            count += 1
            if not ((ROOT / path).exists() or (doc.parent / path).exists()):
                missing.append(f"{doc.relative_to(ROOT)}: {path}")
    assert count >= 40
    assert not missing, "paths named in the docs that do not exist: " + "; ".join(missing)
