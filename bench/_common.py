"""Shared helpers of the benchmarks: timing, the machine record, tables and JSON.

Every figure a benchmark reports is a ratio against a baseline timed in the same
process, interleaved with it (A, B, A, B, ...), and each time is the minimum over
the repeats: the minimum is the least disturbed by other processes, and
interleaving makes both sides see the same machine state.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"


def per_call(fn: Callable[[], object], number: int) -> float:
    """Wall time of one call [s], from ``number`` back-to-back calls."""
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


def interleaved(fns: Sequence[Callable[[], object]], number: int, repeat: int) -> list[float]:
    """Per-call times [s] of several functions, interleaved, minimum over ``repeat`` rounds."""
    best = [math.inf] * len(fns)
    for fn in fns:  # warm-up (JIT compilation, caches)
        fn()
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            best[i] = min(best[i], per_call(fn, number))
    return best


def once(fn: Callable[[], object], repeat: int = 1) -> float:
    """Wall time [s] of one call of a long function (minimum over ``repeat``)."""
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def once_cpu(fn: Callable[[], object], repeat: int = 1) -> tuple[float, float]:
    """``(wall, cpu)`` [s] of the fastest of ``repeat`` calls; ``cpu`` is the process time of all its threads.

    On a loaded machine ``cpu`` still measures the work: ``work / cpu`` is the rate per busy core.
    """
    best = (math.inf, math.inf)
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if wall < best[0]:
            best = (wall, cpu)
    return best


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def machine() -> dict[str, Any]:
    """A record of the machine and the software the figures were measured with."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        affinity = os.cpu_count()
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {
        "cpu": cpu,
        "cores": affinity,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "load_average_1_5_15": list(load) if load else None,
        "versions": {d: _version(d) for d in ("numpy", "scipy", "pin", "mujoco", "numba", "furuta_pin")},
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A plain-text table (numbers formatted with 4 significant digits)."""

    def fmt(v: object) -> str:
        if isinstance(v, float):
            if v == 0.0 or not math.isfinite(v):
                return str(v)
            return f"{v:.4g}" if 1e-3 <= abs(v) < 1e6 else f"{v:.3e}"
        return str(v)

    cells = [[fmt(v) for v in row] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(headers)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(headers, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in cells]
    return "\n".join(lines)


def write_json(path: Path, payload: dict[str, Any]) -> Path:
    """Write the results (with the machine record) as indented JSON; returns the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"machine": machine(), **payload}
    path.write_text(json.dumps(payload, indent=2, default=float) + "\n", encoding="utf-8")
    return path
