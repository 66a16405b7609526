"""Serial glitches: samples no physical rig can produce.

Two tests, both on the source samples before resampling:

* **rate test** (angles): a sample is a glitch when it lies farther from the running
  median of its ``2 h + 1`` neighbours than the fastest physical motion allows over
  the time to the farthest of them, ``max_rate * span + margin`` (a Hampel filter with
  a physical rather than a statistical threshold). Isolated spikes and bursts of up
  to ``h`` bad samples are caught; real motion, however fast, is not, as long as it
  stays below ``max_rate``.
* **range test** (commands, current): a magnitude above a stated limit.

The caller either drops the flagged samples (and says which rows) or refuses with
the first row number; glitches are never removed silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from furuta_pin.errors import DataError
from furuta_pin.validate import require_number

__all__ = [
    "GlitchConfig",
    "check_or_drop",
    "describe_rows",
    "find_glitches",
    "range_glitches",
    "rate_glitches",
]


@dataclass(frozen=True)
class GlitchConfig:
    """Thresholds of the glitch tests.

    Attributes:
        max_rate: fastest physical joint rate [rad/s].
        margin: allowance for quantisation and a slow clock [rad].
        half_window: ``h``, the neighbours on each side of the running median.
        max_voltage: largest physical command voltage magnitude [V] (``inf``: no test).
        max_current: largest physical current magnitude [A] (``inf``: no test).
    """

    max_rate: float = 100.0  # [rad/s]
    margin: float = 0.05  # [rad]
    half_window: int = 5  # [-]
    max_voltage: float = math.inf  # [V]
    max_current: float = math.inf  # [A]

    def __post_init__(self) -> None:
        for name in ("max_rate", "margin", "max_voltage", "max_current"):
            require_number(
                f"GlitchConfig field '{name}'", getattr(self, name), error=DataError, allow_inf=True
            )
        if int(self.half_window) != self.half_window or self.half_window < 1:
            raise DataError(
                f"GlitchConfig field 'half_window' must be an integer >= 1, got {self.half_window!r}"
            )


def rate_glitches(t: np.ndarray, x: np.ndarray, max_rate: float, margin: float, h: int) -> np.ndarray:
    """Boolean mask of the samples of the angle ``x`` [rad] at times ``t`` failing the rate test."""
    n = x.size
    if n < 2 * h + 1:
        return np.zeros(n, dtype=bool)
    pad_x = np.pad(x, h, mode="reflect")
    med = np.median(sliding_window_view(pad_x, 2 * h + 1), axis=1)
    left = t - t[np.clip(np.arange(n) - h, 0, n - 1)]
    right = t[np.clip(np.arange(n) + h, 0, n - 1)] - t
    span = np.maximum(np.maximum(left, right), 0.0)
    out: np.ndarray = np.abs(x - med) > max_rate * span + margin
    return out


def range_glitches(x: np.ndarray, limit: float) -> np.ndarray:
    """Boolean mask of the samples with ``|x| > limit`` or not finite."""
    out: np.ndarray = ~np.isfinite(x) | (np.abs(x) > limit)
    return out


def find_glitches(
    t: np.ndarray, channels: dict[str, np.ndarray], config: GlitchConfig
) -> dict[str, np.ndarray]:
    """The glitch mask of every tested channel (angles in rad, voltage in V, current in A)."""
    out: dict[str, np.ndarray] = {}
    for name in ("theta_arm", "theta_pend"):
        if name in channels:
            x = channels[name]
            bad = ~np.isfinite(x)
            clean = np.where(bad, np.nanmedian(x) if np.any(~bad) else 0.0, x)
            out[name] = bad | rate_glitches(t, clean, config.max_rate, config.margin, int(config.half_window))
    for name, limit in (("voltage", config.max_voltage), ("current", config.max_current)):
        if name in channels:
            out[name] = range_glitches(channels[name], limit)
    return out


def describe_rows(rows: np.ndarray, limit: int = 12) -> str:
    """``"3, 4, 17 (and 5 more)"`` for a list of row numbers."""
    head = ", ".join(str(int(r)) for r in rows[:limit])
    return head + (f" (and {rows.size - limit} more)" if rows.size > limit else "")


def check_or_drop(
    masks: dict[str, np.ndarray], rows: np.ndarray, values: dict[str, np.ndarray], drop: bool, source: str
) -> tuple[np.ndarray, str | None]:
    """Apply the glitch policy: the keep-mask and a note, or raise naming the first glitch row.

    Raises:
        DataError: glitches were found and ``drop`` is false.
    """
    any_bad = np.zeros(rows.size, dtype=bool)
    per: list[str] = []
    for name, mask in masks.items():
        if mask.any():
            any_bad |= mask
            per.append(f"{name} rows {describe_rows(rows[mask])}")
    if not any_bad.any():
        return ~any_bad, None
    if not drop:
        name, mask = next((k, m) for k, m in masks.items() if m.any())
        k = int(np.flatnonzero(mask)[0])
        raise DataError(
            f"{source}: column '{name}' row {int(rows[k])}: glitch (value {values[name][k]:.6g}, a non-physical "
            f"jump or magnitude; {int(any_bad.sum())} glitch row(s) in all); expected a physical signal "
            "(pass --drop-glitches to drop them)"
        )
    return ~any_bad, f"dropped {int(any_bad.sum())} glitch row(s): " + "; ".join(per)
