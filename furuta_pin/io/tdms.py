"""Quanser QUBE-Servo LabVIEW TDMS logs: one trajectory per group (read with ``nptdms``).

Channels per group: ``q1`` arm [rad], ``q2`` pendulum [rad] (0 = hanging, the
author's convention; the zero detection checks it), ``q3``, ``q4`` their rates
[rad/s] (finite differences), ``u`` the motor voltage [V]; ``ref`` and ``v`` are
ignored. There is no time channel: samples are ``ts`` apart (8 ms for these logs).
The first :data:`DROP_FIRST` samples of each group are a LabVIEW artefact (the arrays
re-initialised, all channels 0) and are dropped. LabVIEW pads group names with
spaces; names are matched without them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.files import DEFAULT_MAX_BYTES, check_input
from furuta_pin.io.options import ConvertOptions
from furuta_pin.io.raw import RawLog

__all__ = ["DEFAULT_TS", "DROP_FIRST", "group_names", "read_tdms"]

DEFAULT_TS = 0.008  # [s]
DROP_FIRST = 2  # [-]
_MAP = {"q1": "theta_arm", "q2": "theta_pend", "u": "voltage", "q3": "dtheta_arm", "q4": "dtheta_pend"}
_REQUIRED = ("q1", "q2", "u")


def _open(
    path: Path, max_bytes: int = DEFAULT_MAX_BYTES, lift: str = "max_bytes"
) -> Any:  # nptdms is untyped: its TdmsFile is Any
    from nptdms import TdmsFile

    check_input(path, max_bytes=max_bytes, lift=lift)  # a FIFO or a device would block or never end
    try:
        return TdmsFile.read(str(path))
    except Exception as exc:  # nptdms raises ValueError, KeyError, struct errors...
        raise DataError(
            f"{path}: cannot read as TDMS ({exc.__class__.__name__}: {exc}); expected a LabVIEW .tdms file"
        ) from None


def group_names(path: str | Path) -> list[str]:
    """The groups (trajectories) of a TDMS file, without LabVIEW's padding."""
    return [g.name.strip() for g in _open(Path(path)).groups()]


def _listing(names: list[str]) -> str:
    return (
        ", ".join(names)
        if len(names) <= 8
        else f"{', '.join(names[:6])}, ... {names[-1]} ({len(names)} groups)"
    )


def read_tdms(path: Path, options: ConvertOptions) -> RawLog:
    """Read one group of a QUBE-Servo TDMS log.

    Raises:
        DataError: unreadable file, no or unknown ``--group`` (the groups are listed), a missing channel.
    """
    f = _open(path, options.max_bytes, options.lift_bytes)
    groups = {g.name.strip(): g for g in f.groups()}
    names = list(groups)
    if not names:
        raise DataError(f"{path}: no groups in the TDMS file; expected one group per trajectory")
    if options.group is None:
        if len(names) > 1:
            raise DataError(
                f"{path}: {len(names)} trajectories; expected --group NAME, one of {_listing(names)}"
            )
        name = names[0]
    else:
        name = options.group.strip()
        if name not in groups:
            raise DataError(f"{path}: no group {options.group!r}; expected one of {_listing(names)}")
    group = groups[name]
    present = {c.name.strip(): c for c in group.channels()}
    missing = [c for c in _REQUIRED if c not in present]
    if missing:
        raise DataError(
            f"{path}: group '{name}' lacks channel(s) {', '.join(missing)}; expected q1 (arm), q2 (pendulum), u (voltage)"
        )
    ts = options.ts or DEFAULT_TS
    n = min(len(present[c]) for c in _MAP if c in present)
    channels: dict[str, np.ndarray] = {}
    for c in (c for c in _MAP if c in present):
        try:
            channels[_MAP[c]] = np.asarray(present[c][:n], dtype=float)[DROP_FIRST:]
        except (TypeError, ValueError):
            kind = getattr(present[c], "dtype", "?")
            raise DataError(
                f"{path}: group '{name}' channel '{c}' holds {kind} values; expected numbers"
            ) from None
        bad = np.flatnonzero(~np.isfinite(channels[_MAP[c]]))
        if bad.size:
            raise DataError(
                f"{path}: group '{name}' channel '{c}' sample {bad[0] + DROP_FIRST}: expected a finite number, "
                f"got {channels[_MAP[c]][bad[0]]}"
            )
    m = n - DROP_FIRST
    if m < 2:
        raise DataError(f"{path}: group '{name}' has {n} samples; expected more than {DROP_FIRST}")
    ignored = sorted(set(present) - set(_MAP))
    notes = [
        f"TDMS group '{name}' of {len(names)}; dropped the first {DROP_FIRST} samples (LabVIEW array re-initialisation artefact)",
        f"no time channel: t = k * {ts:g} s" + (" (--ts)" if options.ts else " (the format's 8 ms)"),
    ]
    if ignored:
        notes.append(f"ignored channel(s) {', '.join(ignored)}")
    return RawLog(
        t=ts * np.arange(m, dtype=float),
        channels=channels,
        rows=np.arange(DROP_FIRST, n) + 1,
        angle_unit="rad",
        hanging_reading=0.0,
        notes=tuple(notes),
        source=str(path),
    )
