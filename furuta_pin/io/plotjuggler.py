"""ROS 2 ``joint_states`` exported by PlotJuggler: a sparse wide CSV, one message per row.

Joint-state rows fill ``/joint_states/header/stamp`` [s] and
``/joint_states/joint{0,1}/{position,velocity}`` (arm ``joint0``, pendulum ``joint1``,
rad and rad/s, multi-turn); command rows fill only ``__time`` and the command column
(``/effort_control/data.0``: volts in gimbal mode), published only when it changes.
The command is forward-filled over the joint-state rows in arrival order (the value in
force when each state arrived: a zero-order hold); before its first message it is 0,
and the conversion says so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.io.options import ConvertOptions
from furuta_pin.io.raw import RawLog
from furuta_pin.io.table import read_table

__all__ = ["read_plotjuggler"]

STAMP = "/joint_states/header/stamp"
_JOINTS = {
    "/joint_states/joint0/position": "theta_arm",
    "/joint_states/joint1/position": "theta_pend",
    "/joint_states/joint0/velocity": "dtheta_arm",
    "/joint_states/joint1/velocity": "dtheta_pend",
}


def _forward_fill(x: np.ndarray) -> tuple[np.ndarray, int]:
    """Forward-fill NaNs; leading NaNs become 0. Returns the values and the count of leading NaNs."""
    have = ~np.isnan(x)
    idx = np.where(have, np.arange(x.size), 0)
    np.maximum.accumulate(idx, out=idx)
    out = x[idx]
    lead = int(np.argmax(have)) if have.any() else x.size
    out[:lead] = 0.0
    return out, lead


def read_plotjuggler(path: Path, options: ConvertOptions) -> RawLog:
    """Read a PlotJuggler export of ``/joint_states`` and the command topic.

    Raises:
        DataError: unreadable file, a missing joint column, no command column without
            ``--zero-input``, no joint-state rows.
    """
    required = [STAMP, "/joint_states/joint0/position", "/joint_states/joint1/position"]
    cmd_name = options.command_column
    cols = read_table(
        path,
        ["__time", cmd_name, *required, *list(_JOINTS)[2:]],
        required,
        max_bytes=options.max_bytes,
        lift=options.lift_bytes,
    )
    if cmd_name not in cols and not options.zero_input:
        raise DataError(
            f"{path}: missing column '{cmd_name}'; expected the command topic (or --zero-input for a log without input)"
        )
    state_rows = ~np.isnan(cols["/joint_states/joint0/position"])
    if int(state_rows.sum()) < 2:
        raise DataError(
            f"{path}: {int(state_rows.sum())} joint_states row(s); expected at least 2 rows with {required[1]}"
        )
    notes = [f"{int(state_rows.sum())} joint_states rows of {state_rows.size}; time from {STAMP}"]
    channels: dict[str, np.ndarray] = {}
    for src, name in _JOINTS.items():
        if src in cols:
            v = cols[src][state_rows]
            bad = np.flatnonzero(np.isnan(v))
            if bad.size and name.startswith("theta"):
                row = int(np.flatnonzero(state_rows)[bad[0]]) + 1
                raise DataError(
                    f"{path}: column '{src}' row {row}: empty in a joint_states row; expected a number"
                )
            if not bad.size:
                channels[name] = v
    if cmd_name in cols:
        filled, lead = _forward_fill(cols[cmd_name])
        n_msgs = int(np.sum(~np.isnan(cols[cmd_name])))
        channels[options.command_kind if options.command_kind == "voltage" else "tau"] = filled[state_rows]
        first = np.flatnonzero(state_rows)
        lead_states = int(np.sum(first < lead))
        notes.append(
            f"command '{cmd_name}' ({options.command_kind}): {n_msgs} message(s) forward-filled as a zero-order hold"
            + (f"; 0 before its first message ({lead_states} state rows)" if lead_states else "")
        )
    else:
        channels["tau"] = np.zeros(int(state_rows.sum()))
        notes.append("no command column: tau = 0 (--zero-input)")
    t = cols[STAMP][state_rows]
    if np.any(np.isnan(t)):
        row = int(np.flatnonzero(state_rows)[np.flatnonzero(np.isnan(t))[0]]) + 1
        raise DataError(
            f"{path}: column '{STAMP}' row {row}: empty in a joint_states row; expected a time stamp"
        )
    return RawLog(
        t=t,
        channels=channels,
        rows=np.flatnonzero(state_rows) + 1,
        angle_unit="rad",
        hanging_reading=0.0,
        notes=tuple(notes),
        source=str(path),
    )
