"""The simulation log, one row per control sample, and its CSV file ``sim.csv``.

Columns (SI units, package state convention, ``theta_pend = 0`` upright):

``t, theta_arm, theta_pend, dtheta_arm, dtheta_pend, tau, tau_cmd, energy, mode``

* ``tau``: the torque applied to the arm during the sample that starts at ``t``
  (after saturation and input delay) [N m];
* ``tau_cmd``: what the controller commanded at ``t`` [N m];
* ``energy``: the plant's total energy (zero upright at rest) [J];
* ``mode``: the controller's mode (the supervisor's ``swing_up`` / ``balance``).

Lines starting with ``#`` before the header hold ``key=value`` metadata (rig,
controller, ts...). :func:`read_csv` validates the file and raises
:class:`~furuta_pin.errors.DataError` naming the file, the field and the
expected form.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.files import DEFAULT_MAX_BYTES
from furuta_pin.table import read_table, write_table

__all__ = ["COLUMNS", "SimLog", "read_csv", "write_csv"]

logger = logging.getLogger(__name__)

COLUMNS: tuple[str, ...] = (
    "t",
    "theta_arm",
    "theta_pend",
    "dtheta_arm",
    "dtheta_pend",
    "tau",
    "tau_cmd",
    "energy",
    "mode",
)
_REQUIRED = ("t", "theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend", "tau", "energy", "mode")


@dataclass
class SimLog:
    """A run sampled at every control sample.

    Attributes:
        t: sample times, shape (N,) [s].
        x: true plant states at ``t``, shape (N, 4) [rad, rad/s].
        tau: applied arm torque from ``t`` on, shape (N,) [N m].
        tau_cmd: commanded arm torque at ``t``, shape (N,) [N m].
        energy: total energy, shape (N,) [J].
        mode: controller mode per sample, shape (N,) (strings).
        x_meas: what the controller saw, shape (N, 4), or ``None`` (not written to CSV).
        meta: free ``key -> value`` strings (rig, controller, ts...).
    """

    t: np.ndarray
    x: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    energy: np.ndarray
    mode: np.ndarray
    x_meas: np.ndarray | None = None
    meta: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        n = self.t.shape[0]
        self.x = np.asarray(self.x, dtype=float).reshape(n, 4)
        self.tau = np.asarray(self.tau, dtype=float).reshape(n)
        self.tau_cmd = np.asarray(self.tau_cmd, dtype=float).reshape(n)
        self.energy = np.asarray(self.energy, dtype=float).reshape(n)
        self.mode = np.asarray(self.mode, dtype=str).reshape(n)
        if self.x_meas is not None:
            self.x_meas = np.asarray(self.x_meas, dtype=float).reshape(n, 4)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def theta_arm(self) -> np.ndarray:
        """Arm angle [rad]."""
        return self.x[:, 0]

    @property
    def theta_pend(self) -> np.ndarray:
        """Pendulum angle, 0 upright [rad]."""
        return self.x[:, 1]

    def first_time_in_mode(self, mode: str) -> float | None:
        """The first sample time at which the controller reported ``mode`` [s], or ``None``."""
        idx = np.flatnonzero(self.mode == mode)
        return float(self.t[idx[0]]) if idx.size else None


def write_csv(log: SimLog, path: str | Path) -> Path:
    """Write ``log`` to ``path`` (the ``sim.csv`` format above) with :func:`furuta_pin.table.write_table`."""
    columns: dict[str, np.ndarray] = {"t": log.t}
    columns.update({name: log.x[:, j] for j, name in enumerate(COLUMNS[1:5])})
    columns.update(tau=log.tau, tau_cmd=log.tau_cmd, energy=log.energy, mode=log.mode)
    path = write_table(path, columns, formats={"t": ".6f"}, comments=log.meta.items())
    logger.info("wrote %d samples to %s", len(log), path)
    return path


def read_csv(path: str | Path, *, max_bytes: int = DEFAULT_MAX_BYTES, lift: str = "max_bytes") -> SimLog:
    """Read and validate a ``sim.csv`` with :func:`furuta_pin.table.read_table`.

    ``tau_cmd`` may be absent (then it equals ``tau``); other columns are required.

    Args:
        path: the file (only read; a regular file of at most ``max_bytes`` bytes).
        max_bytes: the size cap [bytes].
        lift: how the caller raises the cap (named in the message).

    Raises:
        DataError: unreadable file, missing column, a non-finite or non-numeric value,
            or times that do not increase; the message names the file, the field
            (and row) and the expected form.
    """
    table = read_table(
        path,
        max_bytes=max_bytes,
        lift=lift,
        required=_REQUIRED,
        numeric=[c for c in COLUMNS if c != "mode"],
        texts=("mode",),
        expected=f"a simulation log with the columns {', '.join(COLUMNS)}",
        label="field",
    )
    cols = table.numbers
    t = cols["t"]
    if t.size > 1 and not np.all(np.diff(t) > 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 2
        raise DataError(f"{path}: field 't' row {k}: expected strictly increasing times")
    x = np.column_stack([cols[c] for c in ("theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend")])
    tau = cols["tau"]
    tau_cmd = cols["tau_cmd"] if "tau_cmd" in cols else tau.copy()
    return SimLog(
        t=t, x=x, tau=tau, tau_cmd=tau_cmd, energy=cols["energy"], mode=table.texts["mode"], meta=table.meta
    )
