"""The canonical measured log: its CSV file, loading and validation.

The log is CSV with a header row. Required columns:

* ``t`` [s]: strictly increasing, uniformly sampled within 1 %;
* ``theta_arm``, ``theta_pend`` [rad]: the URDF's joint positions, ``theta_pend = 0`` upright;
* ``tau`` [N m]: the commanded arm torque; ``tau[k]`` is commanded at ``t[k]`` and held
  until ``t[k+1]`` (zero-order hold).

Optional columns: ``voltage`` [V], ``current`` [A], ``dtheta_arm`` and ``dtheta_pend``
[rad/s] (measured velocities), ``segment`` [-] (a label per row: each run of equal labels
is a separate recording, and time need only increase within it; see
:mod:`.segments`). Any other column is ignored and listed in the report.
Lines starting with ``#`` before the header are comments.

:func:`read_log` never modifies the file. Every rejection raises
:class:`~furuta_pin.errors.DataError` with a one-line message naming the file, the
column and the data row (row 1 is the first line after the header).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.files import DEFAULT_MAX_BYTES
from furuta_pin.table import read_table, write_table

__all__ = [
    "MIN_SAMPLES",
    "OPTIONAL",
    "REQUIRED",
    "MeasuredLog",
    "covered_duration",
    "read_log",
    "write_columns",
    "write_log",
]

logger = logging.getLogger(__name__)

REQUIRED: tuple[str, ...] = ("t", "theta_arm", "theta_pend", "tau")
OPTIONAL: tuple[str, ...] = ("voltage", "current", "dtheta_arm", "dtheta_pend", "segment")
MIN_SAMPLES = 5  # [-] the rates' 5-point difference (how long a log must be: .segments)
UNIFORM_TOL = 0.01  # [-] largest relative deviation of a sample interval from the median
DEGREE_RANGE = 100.0  # [rad] an angle range above this looks like degrees
MAX_MAGNITUDE = 1e100  # [SI] beyond this a value is no measurement: its square overflows the fits


@dataclass(frozen=True)
class MeasuredLog:
    """A validated measured log (arrays of equal length N).

    Attributes:
        t: sample times [s].
        theta_arm: arm angle [rad].
        theta_pend: pendulum angle, 0 upright [rad].
        tau: commanded arm torque, held from ``t[k]`` to ``t[k+1]`` [N m].
        voltage: commanded motor voltage [V], or None.
        current: motor current [A], or None.
        dtheta_arm: measured arm rate [rad/s], or None.
        dtheta_pend: measured pendulum rate [rad/s], or None.
        segment: a recording label per sample (each run of equal labels is one recording), or None.
        ignored_columns: columns of the file that were not used.
        source: where the log came from (a path or a label).
        multi_turn: the angles are radians of a rig that turned more than 100 rad, so the
            range test for degrees is skipped (the jump test still runs).

    Raises:
        DataError: see :func:`validate`.
    """

    t: np.ndarray  # [s]
    theta_arm: np.ndarray  # [rad]
    theta_pend: np.ndarray  # [rad]
    tau: np.ndarray  # [N m]
    voltage: np.ndarray | None = None  # [V]
    current: np.ndarray | None = None  # [A]
    dtheta_arm: np.ndarray | None = None  # [rad/s]
    dtheta_pend: np.ndarray | None = None  # [rad/s]
    segment: np.ndarray | None = None  # [-]
    ignored_columns: tuple[str, ...] = field(default=())
    source: str = "<memory>"
    multi_turn: bool = False

    def __post_init__(self) -> None:
        for name in ("t", "theta_arm", "theta_pend", "tau", *OPTIONAL):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, np.asarray(value, dtype=float).reshape(-1))
        validate(self)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def ts(self) -> float:
        """The sample period, the median interval [s]."""
        return float(np.median(np.diff(self.t)))

    @property
    def duration(self) -> float:
        """The time the log covers, ``N * ts`` [s] (see :func:`covered_duration`)."""
        return covered_duration(self.t)

    @property
    def q(self) -> np.ndarray:
        """The angles ``(theta_arm, theta_pend)``, shape (N, 2) [rad]."""
        return np.column_stack((self.theta_arm, self.theta_pend))

    def columns(self) -> dict[str, np.ndarray]:
        """The present columns, canonical order."""
        out = {name: getattr(self, name) for name in REQUIRED}
        for name in OPTIONAL:
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        return out


def covered_duration(t: np.ndarray) -> float:
    """The time ``N`` samples cover under the zero-order hold, ``N * ts`` [s].

    Sample ``k`` holds its command from ``t[k]`` to ``t[k+1]``, the last one for one
    more period: ``N`` samples at the median period ``ts`` cover ``N * ts``, which is
    ``t[-1] - t[0] + ts`` (5000 samples at 1 ms cover 5 s, not 4.999 s).
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return 0.0
    return float(t.size * np.median(np.diff(t)))


def validate(log: MeasuredLog) -> None:
    """Check a log; raise :class:`DataError` naming the column and row of the first problem.

    Checks: equal lengths, finite values of magnitude at most :data:`MAX_MAGNITUDE`, at least
    :data:`MIN_SAMPLES` samples, strictly increasing time (within each segment) uniform within
    1 %, and angles in radians (no jump above pi between samples, range at most 100 unless
    ``multi_turn``). How long a log must be depends on the filter and the parameters:
    :func:`.segments.check_length`.
    """
    src = log.source
    n = log.t.size
    for name, value in log.columns().items():
        if value.size != n:
            raise DataError(f"{src}: column '{name}' has {value.size} values; expected {n} (as 't')")
        bad = np.flatnonzero(~np.isfinite(value))
        if bad.size:
            raise DataError(
                f"{src}: column '{name}' row {bad[0] + 1}: expected a finite number, got {value[bad[0]]}"
            )
        big = np.flatnonzero(np.abs(value) > MAX_MAGNITUDE)
        if big.size:
            raise DataError(
                f"{src}: column '{name}' row {big[0] + 1}: {value[big[0]]:g} is beyond {MAX_MAGNITUDE:g}; "
                "expected a measured value in SI units"
            )
    if n < MIN_SAMPLES:
        raise DataError(f"{src}: {n} samples; expected at least {MIN_SAMPLES}")
    dt = np.diff(log.t)
    if log.segment is not None:
        # time restarts at a segment boundary; the length rule is the identification's (.segments)
        dt = np.where(
            np.diff(log.segment) != 0, np.median(dt[np.diff(log.segment) == 0]) if n > 2 else 1.0, dt
        )
    nonpos = np.flatnonzero(dt <= 0)
    if nonpos.size:
        k = int(nonpos[0]) + 2
        raise DataError(
            f"{src}: column 't' row {k}: time does not increase (t = {log.t[k - 1]:g} s after {log.t[k - 2]:g} s)"
        )
    med = float(np.median(dt))
    dev = np.abs(dt - med) / med
    irregular = np.flatnonzero(dev > UNIFORM_TOL)
    if irregular.size:
        k = int(irregular[0]) + 2
        raise DataError(
            f"{src}: column 't' row {k}: interval {dt[k - 2]:.6g} s differs from the median {med:.6g} s by "
            f"{100 * dev[k - 2]:.3g} %; expected uniform sampling within 1 % (resample with python -m furuta_pin.io)"
        )
    for name in ("theta_arm", "theta_pend"):
        value = getattr(log, name)
        step = np.abs(np.diff(value))
        if log.segment is not None:
            step[np.diff(log.segment) != 0] = 0.0  # a new recording may start anywhere
        jumps = np.flatnonzero(step > math.pi)
        if jumps.size:
            k = int(jumps[0]) + 2
            raise DataError(
                f"{src}: column '{name}' row {k}: jump of {abs(value[k - 1] - value[k - 2]):.4g} between samples "
                "(above pi); expected unwrapped radians, not degrees"
            )
        span = float(np.max(value) - np.min(value))
        if span > DEGREE_RANGE and not log.multi_turn:
            raise DataError(
                f"{src}: column '{name}' spans {span:.4g}; expected radians (a range above {DEGREE_RANGE:g} "
                "looks like degrees; --multi-turn if the rig really turned that far)"
            )


def read_log(
    path: str | Path, multi_turn: bool = False, *, max_bytes: int = DEFAULT_MAX_BYTES, lift: str = "max_bytes"
) -> MeasuredLog:
    """Read and validate the canonical CSV log with :func:`furuta_pin.table.read_table` (the file is only read).

    Args:
        path: the CSV file (a regular file of at most ``max_bytes`` bytes).
        multi_turn: skip the range test for degrees (see :class:`MeasuredLog`).
        max_bytes: the size cap [bytes].
        lift: how the caller raises the cap (named in the message).

    Raises:
        DataError: unreadable file, missing column, a non-numeric or NaN value, or any
            check of :func:`validate`; the message names the file, column and row.
    """
    table = read_table(
        path,
        max_bytes=max_bytes,
        lift=lift,
        required=REQUIRED,
        numeric=(*REQUIRED, *OPTIONAL),
        expected=f"a measured log with the columns {', '.join(REQUIRED)}",
    )
    ignored = tuple(h for h in table.header if h not in table.numbers)
    if ignored:
        logger.info("%s: ignoring column(s) %s", path, ", ".join(ignored))
    return MeasuredLog(**table.numbers, ignored_columns=ignored, source=str(path), multi_turn=multi_turn)


def write_columns(
    path: str | Path, columns: dict[str, np.ndarray], comments: Iterable[tuple[str, str]] = ()
) -> Path:
    """Write canonical columns as the CSV :func:`read_log` reads; returns the path.

    Args:
        path: the output file.
        columns: column name -> values, written in the canonical order (``t`` first, to 9
            significant digits; the others to 10).
        comments: ``(key, value)`` pairs written as ``# key=value`` lines before the header
            (a key may repeat).

    Raises:
        OSError: the file cannot be written.
    """
    names = [c for c in (*REQUIRED, *OPTIONAL) if c in columns]
    ordered = {n: np.asarray(columns[n], dtype=float) for n in names}
    return write_table(path, ordered, formats={"t": ".9g"}, comments=comments)


def write_log(log: MeasuredLog, path: str | Path, comments: dict[str, str] | None = None) -> Path:
    """Write ``log`` as the canonical CSV (present columns only); returns the path."""
    path = write_columns(path, log.columns(), (comments or {}).items())
    logger.info("wrote %d samples to %s", log.n, path)
    return path
