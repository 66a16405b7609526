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


def fma_peak(seconds: float = 0.3) -> float:
    """The core's measured peak [flop/s]: a compiled loop of independent fused multiply-adds.

    1024 independent chains (in L1) of ``x = x * a + b`` four times per load and store, compiled
    with fast-math so that LLVM emits vector FMAs; an FMA counts 2 flops. One thread: the figure
    is per core, measured as flops per CPU-second (best of three).
    """
    import numba
    import numpy as np

    @numba.njit(fastmath=True, cache=False)
    def loop(x: np.ndarray, a: float, b: float, reps: int) -> float:  # pragma: no cover - compiled
        for _ in range(reps):
            for j in range(x.size):
                x[j] = (((x[j] * a + b) * a + b) * a + b) * a + b
        return x.sum()

    x = np.ones(1024)
    loop(x, 0.999999, 1e-6, 10)
    reps, cpu = 1_000, 0.0
    while cpu < 0.05:  # size the run
        reps *= 4
        c0 = time.process_time()
        loop(x, 0.999999, 1e-6, reps)
        cpu = time.process_time() - c0
    reps = max(1, int(reps * seconds / cpu))
    best = 0.0
    for _ in range(3):
        c0 = time.process_time()
        loop(x, 0.999999, 1e-6, reps)
        best = max(best, 8.0 * x.size * reps / (time.process_time() - c0))
    return best


def count_flops(fn: Callable[..., object], *args: float, module: Any = None) -> dict[str, int]:
    """Arithmetic operations of one call of a kernel's Python source, on a counting number type.

    ``fn`` is the plain Python function (``.py_func`` of a numba dispatcher); the globals it calls
    (``module``'s compiled helpers) are swapped for their Python sources during the count.
    Counts ``+ - *`` (flops), ``/`` and ``sqrt`` (div), ``floor`` and comparisons (other).
    """
    import math as _math

    counts = {"flops": 0, "div": 0, "other": 0}

    class C(float):
        def _op(self, other: float, f: Callable[[float, float], float], kind: str = "flops") -> C:
            counts[kind] += 1
            return C(f(float(self), float(other)))

        __add__ = lambda s, o: s._op(o, lambda a, b: a + b)  # noqa: E731
        __radd__ = lambda s, o: s._op(o, lambda a, b: b + a)  # noqa: E731
        __sub__ = lambda s, o: s._op(o, lambda a, b: a - b)  # noqa: E731
        __rsub__ = lambda s, o: s._op(o, lambda a, b: b - a)  # noqa: E731
        __mul__ = lambda s, o: s._op(o, lambda a, b: a * b)  # noqa: E731
        __rmul__ = lambda s, o: s._op(o, lambda a, b: b * a)  # noqa: E731
        __truediv__ = lambda s, o: s._op(o, lambda a, b: a / b, "div")  # noqa: E731
        __rtruediv__ = lambda s, o: s._op(o, lambda a, b: b / a, "div")  # noqa: E731
        __neg__ = lambda s: C(-float(s))  # noqa: E731
        __mod__ = lambda s, o: s._op(o, lambda a, b: a % b, "other")  # noqa: E731
        __rmod__ = lambda s, o: s._op(o, lambda a, b: b % a, "other")  # noqa: E731

        def __eq__(self, o: object) -> bool:  # type: ignore[override]
            counts["other"] += 1
            return float(self) == o

        __hash__ = float.__hash__

    class M:
        pi = _math.pi

        @staticmethod
        def floor(x: float) -> C:
            counts["other"] += 1
            return C(_math.floor(x))

        @staticmethod
        def isfinite(x: float) -> bool:
            return _math.isfinite(x)

    saved = {}
    g = fn.__globals__
    for name, value in list(g.items()):
        py = getattr(value, "py_func", None)
        if py is not None:
            saved[name] = value
            g[name] = py
    saved_math = g.get("math")
    g["math"] = M
    try:
        fn(*(C(a) if isinstance(a, float) else a for a in args))
    finally:
        g.update(saved)
        g["math"] = saved_math
    return counts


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
