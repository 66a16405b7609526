"""Resampling of irregular host timestamps onto the uniform grid identify requires.

Equal timestamps (a host clock with 1 ms resolution stamping several serial lines) are
merged first: the continuous channels by their mean, the held channels (the command)
by the last value received. Continuous channels (angles, rates, current) are then
interpolated linearly; held channels are sampled-and-held (the value in force at
each grid instant), which keeps the command a zero-order hold. Linear interpolation
of a smooth angle ``x`` has error at most ``dt_src^2 max|x''| / 8``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from furuta_pin.budget import MAX_ROWS, require_within
from furuta_pin.errors import DataError

__all__ = ["HELD", "ResampleInfo", "default_step", "is_uniform", "resample"]

logger = logging.getLogger(__name__)

#: Channels that are commands held between samples.
HELD: frozenset[str] = frozenset({"voltage", "tau"})
#: A source is taken as already uniform when its intervals deviate from the median by less than this.
UNIFORM_SOURCE_TOL = 1e-3  # [-]
GAP_FACTOR = 5.0  # [-] an interval above this many grid steps is reported as a gap


@dataclass(frozen=True)
class ResampleInfo:
    """What resampling did.

    Attributes:
        mean_dt: mean interval of the source's distinct timestamps [s].
        max_dt: largest source interval [s].
        new_dt: the grid step [s].
        merged: samples merged because they shared a timestamp.
        gaps: number of source intervals longer than ``GAP_FACTOR`` grid steps.
    """

    mean_dt: float  # [s]
    max_dt: float  # [s]
    new_dt: float  # [s]
    merged: int  # [-]
    gaps: int  # [-]

    def note(self) -> str:
        """A one-line statement of the resampling."""
        text = (
            f"resampled irregular time (mean dt {1e3 * self.mean_dt:.4g} ms, max dt {1e3 * self.max_dt:.4g} ms) "
            f"onto a uniform grid dt = {1e3 * self.new_dt:.4g} ms by linear interpolation, commands held"
        )
        if self.merged:
            text += f"; {self.merged} samples with repeated timestamps merged"
        if self.gaps:
            text += f"; {self.gaps} gap(s) longer than {GAP_FACTOR:g} dt bridged by interpolation"
        return text


def is_uniform(t: np.ndarray, tol: float = UNIFORM_SOURCE_TOL) -> bool:
    """True when ``t`` increases with intervals within ``tol`` of their median."""
    dt = np.diff(t)
    if dt.size == 0 or np.any(dt <= 0):
        return False
    med = float(np.median(dt))
    return bool(np.max(np.abs(dt - med)) <= tol * med)


STEP_SLACK = 0.05  # [-] a 1-2-5 step this much below the mean interval is still taken


def default_step(t: np.ndarray) -> float:
    """The smallest 1-2-5 step not below ``(1 - STEP_SLACK)`` times the mean interval of the distinct times [s].

    The slack keeps a 2.0004 ms stream on a 2 ms grid rather than a 5 ms one.
    """
    ut = np.unique(t)
    if ut.size < 2:
        raise DataError("fewer than two distinct timestamps; cannot resample")
    mean = float(ut[-1] - ut[0]) / (ut.size - 1)
    decade = 10.0 ** math.floor(math.log10(mean))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * decade >= mean * (1 - STEP_SLACK):
            return m * decade
    return 10.0 * decade  # pragma: no cover - the loop always returns


def _merge(t: np.ndarray, channels: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    ut, start, counts = np.unique(t, return_index=True, return_counts=True)
    out: dict[str, np.ndarray] = {}
    for name, x in channels.items():
        if name in HELD:
            out[name] = x[start + counts - 1]
        else:
            out[name] = np.add.reduceat(x, start) / counts
    return ut, out


def resample(
    t: np.ndarray,
    channels: dict[str, np.ndarray],
    dt: float | None = None,
    *,
    max_rows: int = MAX_ROWS,
    lift: str = "max_rows",
) -> tuple[np.ndarray, dict[str, np.ndarray], ResampleInfo]:
    """Put ``channels`` sampled at the non-decreasing ``t`` on a uniform grid.

    Args:
        t: source times [s], non-decreasing.
        channels: name -> values at ``t``; names in :data:`HELD` are held, others interpolated.
        dt: the grid step [s]; :func:`default_step` when None.
        max_rows: the most grid rows allowed (checked before the grid is allocated).
        lift: how the caller raises ``max_rows`` (named in the message).

    Returns:
        The grid, the resampled channels and a :class:`ResampleInfo`.

    Raises:
        DataError: time decreases, ``dt`` is not positive, or leaves fewer than 2 rows.
        BudgetError: the grid would have more than ``max_rows`` rows.
    """
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        raise DataError(
            f"row {back[0] + 2}: time goes backwards ({t[back[0] + 1]:g} s after {t[back[0]]:g} s)"
        )
    step = default_step(t) if dt is None else float(dt)
    if not (math.isfinite(step) and step > 0):
        raise DataError(f"--dt must be a positive number of seconds, got {dt!r}")
    span = float(t[-1] - t[0])
    rows = math.floor(span / step + 1e-9) + 1
    require_within(f"rows ({span:.6g} s / {step:g} s step)", rows, max_rows, lift)
    if rows < 2:
        raise DataError(
            f"a grid step of {step:g} s leaves {rows} row over the log's {span:.6g} s; expected a smaller step"
        )
    ut, merged = _merge(t, channels)
    n = int(math.floor((ut[-1] - ut[0]) / step + 1e-9)) + 1
    grid = ut[0] + step * np.arange(n)  # callers pass times starting near 0 (exact steps)
    out: dict[str, np.ndarray] = {}
    idx = np.clip(np.searchsorted(ut, grid, side="right") - 1, 0, ut.size - 1)
    for name, x in merged.items():
        out[name] = x[idx] if name in HELD else np.interp(grid, ut, x)
    dts = np.diff(ut)
    info = ResampleInfo(
        mean_dt=float(dts.mean()),
        max_dt=float(dts.max()),
        new_dt=step,
        merged=int(t.size - ut.size),
        gaps=int(np.sum(dts > GAP_FACTOR * step)),
    )
    logger.info("%s", info.note())
    return grid, out, info
