"""NTNU QUBE-Servo 2 logs: CSV in degrees with host timestamps (an Arduino streaming SPI reads).

Header ``time,motor_angle,motor_target,pendulum_angle,pendulum_target,rpm,rpm_target,voltage,current``:
``time`` [s] from the host clock (irregular, 1 ms resolution, repeated stamps),
angles in degrees (the pendulum reads 0 at power-up, hanging), ``voltage`` the
commanded voltage [V], ``current`` ``|I|`` in mA (the data README says "probably";
the conversion compares it with the motor model and reports the ratio). The targets
and the integer ``rpm`` are not imported.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.io.options import ConvertOptions
from furuta_pin.io.raw import RawLog
from furuta_pin.io.table import read_table

__all__ = ["read_ntnu"]

_MAP = {
    "motor_angle": "theta_arm",
    "pendulum_angle": "theta_pend",
    "voltage": "voltage",
    "current": "current",
}
_REQUIRED = ["time", "motor_angle", "pendulum_angle", "voltage"]
MA_TO_A = 1e-3  # [A/mA]


def read_ntnu(path: Path, options: ConvertOptions) -> RawLog:
    """Read an NTNU log (degrees, host time).

    Raises:
        DataError: unreadable file, a missing column, an empty or non-numeric cell (with its row).
    """
    cols = read_table(path, ["time", *_MAP], _REQUIRED, max_bytes=options.max_bytes, lift=options.lift_bytes)
    if cols["time"].size < 2:
        raise DataError(f"{path}: {cols['time'].size} data row(s); expected at least 2 samples")
    for name, col in cols.items():
        bad = np.flatnonzero(np.isnan(col))
        if bad.size:
            raise DataError(f"{path}: column '{name}' row {bad[0] + 1}: empty; expected a number")
    scale = options.current_scale if options.current_scale is not None else MA_TO_A
    channels = {_MAP[k]: v for k, v in cols.items() if k in _MAP}
    notes = ["angles read in degrees", "targets and rpm not imported"]
    if "current" in channels:
        channels["current"] = channels["current"] * scale
        notes.append(
            f"current scaled by {scale:g} to A" + (" (mA assumed)" if options.current_scale is None else "")
        )
    return RawLog(
        t=cols["time"],
        channels=channels,
        rows=np.arange(1, cols["time"].size + 1),
        angle_unit="deg",
        hanging_reading=0.0,
        notes=tuple(notes),
        source=str(path),
    )
