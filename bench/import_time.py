"""Benchmark: what ``import furuta_pin`` costs a fresh process, and what numba would add to it.

numba is imported on the first compiled call (:mod:`furuta_pin.jit`), not by ``import furuta_pin``
nor by the identification. Each round starts fresh interpreters, interleaved (A, B, A, B, ...):

* ``furuta_pin``: ``import furuta_pin`` (this checkout first on the path, or ``--root``'s);
* ``furuta_pin.identify``: ``import furuta_pin.identify``;
* ``furuta_pin + numba``: ``import furuta_pin`` then ``import numba``: the import as it was when a
  module of the package imported numba at import time (the baseline of the ratio).

Each child times its own import statements (wall and CPU, interpreter start-up excluded) and says
whether ``numba`` is in ``sys.modules`` after them; the minimum over the rounds is reported. Prints a
table and writes JSON to ``bench/results/import_time.json`` (``--json PATH``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from _common import RESULTS, table, write_json

ROOT = Path(__file__).resolve().parent.parent

CASES = {
    "furuta_pin": "import furuta_pin",
    "furuta_pin.identify": "import furuta_pin.identify",
    "furuta_pin + numba": "import furuta_pin\nimport numba",
}

_CHILD = """
import json, sys, time
w, c = time.perf_counter(), time.process_time()
{code}
w, c = time.perf_counter() - w, time.process_time() - c
print(json.dumps({{"wall_s": w, "cpu_s": c, "numba": "numba" in sys.modules}}))
"""


def _child(code: str, root: Path) -> dict[str, object]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run(
        [sys.executable, "-c", _CHILD.format(code=code)], env=env, capture_output=True, text=True, check=True
    )
    rec: dict[str, object] = json.loads(done.stdout.strip().splitlines()[-1])
    return rec


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; see the module docstring."""
    parser = argparse.ArgumentParser(prog="bench/import_time.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=7, help="rounds of fresh processes (default 7)")
    parser.add_argument("--json", type=Path, default=RESULTS / "import_time.json", help="where to write JSON")
    parser.add_argument(
        "--root", type=Path, default=ROOT, help="the checkout imported (default this one; another to compare)"
    )
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f"--repeat must be >= 1, got {args.repeat}")
    runs: dict[str, list[dict[str, object]]] = {name: [] for name in CASES}
    for _ in range(args.repeat):
        for name, code in CASES.items():
            runs[name].append(_child(code, args.root))
    best = {
        name: {
            "wall_s": min(float(r["wall_s"]) for r in recs),  # type: ignore[arg-type]
            "cpu_s": min(float(r["cpu_s"]) for r in recs),  # type: ignore[arg-type]
            "numba_imported": any(bool(r["numba"]) for r in recs),
        }
        for name, recs in runs.items()
    }
    base = best["furuta_pin + numba"]
    rows = [
        [name, b["wall_s"], b["cpu_s"], b["cpu_s"] / base["cpu_s"], "yes" if b["numba_imported"] else "no"]  # type: ignore[operator]
        for name, b in best.items()
    ]
    print(table(["import", "wall [s]", "CPU [s]", "CPU / (furuta_pin + numba)", "numba imported"], rows))
    path = write_json(
        args.json,
        {
            "benchmark": "import_time",
            "root": str(args.root),
            "repeat": args.repeat,
            "results": best,
            "runs": runs,
        },
    )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
