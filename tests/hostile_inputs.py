"""Small input files for the hostile-input tests: one valid file of each format, and hostile ones.

Each builder writes into a folder and returns the paths by name; nothing here runs a
simulation or an identification, so that the folder is built in well under a second.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path

import numpy as np

LONG_CELL = "1" * 131073  # one character over the csv module's field limit


def _csv(path: Path, header: list[str], rows: np.ndarray | list[list[object]], comments: str = "") -> Path:
    lines = [",".join(header)] + [
        ",".join(f"{v:.10g}" if isinstance(v, float) else str(v) for v in r) for r in rows
    ]
    path.write_text(comments + "\n".join(lines) + "\n", encoding="utf-8")
    return path


def measured_columns(n: int = 600, ts: float = 0.01) -> dict[str, np.ndarray]:
    """A valid canonical log: ``n`` samples at ``ts`` (6 s at 10 ms), smooth angles in radians."""
    t = ts * np.arange(n)
    return {
        "t": t,
        "theta_arm": 0.3 * np.sin(1.3 * t),
        "theta_pend": math.pi + 0.05 * np.sin(5.0 * t),
        "tau": 0.01 * np.sin(2.0 * t),
    }


def build_inputs(folder: Path) -> dict[str, Path]:
    """Write every input file of the hostile tests into ``folder``; returns name -> path."""
    from furuta_pin.description.rig import PRESETS
    from furuta_pin.description.urdf import write_urdf

    folder.mkdir(parents=True, exist_ok=True)
    p: dict[str, Path] = {}
    p["urdf"] = folder / "rig.urdf"
    p["urdf"].write_text(write_urdf(PRESETS["hernandez_guzman"]), encoding="utf-8")
    # the simulator's log (20 samples at 10 ms)
    t = 0.01 * np.arange(20)
    sim_rows = [
        [f"{ti:.6f}", 0.0, math.pi - 0.1 + 0.01 * k, 0.0, 0.1, 0.01, 0.01, -0.01, "swing_up"]
        for k, ti in enumerate(t)
    ]
    p["sim"] = _csv(
        folder / "sim.csv",
        ["t", "theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend", "tau", "tau_cmd", "energy", "mode"],
        sim_rows,
        "# rig=hernandez_guzman\n# controller=textbook_window\n",
    )
    cols = measured_columns()
    p["log"] = _csv(folder / "log.csv", list(cols), np.column_stack(list(cols.values())))
    big = dict(cols, tau=cols["tau"].copy())
    big["tau"][7] = 1e300
    p["log_1e300"] = _csv(folder / "log_1e300.csv", list(big), np.column_stack(list(big.values())))
    # arm-only friction logs (t, theta_arm, tau)
    ta = 0.001 * np.arange(200)
    arm = np.column_stack([ta, 0.5 * ta**2, np.where(np.sin(20 * ta) > 0, 1.0, -1.0)])
    p["arm"] = _csv(folder / "arm.csv", ["t", "theta_arm", "tau"], arm)
    p["arm_reversed"] = _csv(folder / "arm_reversed.csv", ["t", "theta_arm", "tau"], arm[::-1])
    arm_big = arm.copy()
    arm_big[5, 2] = 1e300
    p["arm_1e300"] = _csv(folder / "arm_1e300.csv", ["t", "theta_arm", "tau"], arm_big)
    p["long_cell"] = folder / "long_cell.csv"
    p["long_cell"].write_text(
        "t,theta_arm,theta_pend,dtheta_arm,dtheta_pend,tau,tau_cmd,energy,mode,time,motor_angle,"
        "pendulum_angle,voltage\n" + ",".join(["0"] * 8 + [LONG_CELL] + ["0"] * 4) + "\n",
        encoding="utf-8",
    )
    # NTNU: degrees and host time; one with a header only
    ntnu_header = [
        "time",
        "motor_angle",
        "motor_target",
        "pendulum_angle",
        "pendulum_target",
        "rpm",
        "rpm_target",
        "voltage",
        "current",
    ]
    tn = 0.001 * np.arange(300)
    ntnu = np.column_stack(
        [tn, 10 * np.sin(tn), 0 * tn, 5 * np.sin(3 * tn), 0 * tn, 0 * tn, 0 * tn, np.sin(tn), 0 * tn]
    )
    p["ntnu"] = _csv(folder / "ntnu.csv", ntnu_header, ntnu)
    p["ntnu_header_only"] = _csv(folder / "ntnu_header_only.csv", ntnu_header, [])
    p["not_utf8"] = folder / "not_utf8.csv"
    p["not_utf8"].write_bytes(b"time,motor_angle\n\xff\xfe0,1\n")
    # a QUBE TDMS log with one group
    from nptdms import ChannelObject, TdmsWriter

    p["tdms"] = folder / "src.tdms"
    n = 400
    with TdmsWriter(str(p["tdms"])) as w:
        chans = {
            "q1": 0.2 * np.sin(np.arange(n) * 0.02),
            "q2": 0.05 * np.sin(np.arange(n) * 0.1),
            "u": np.sin(np.arange(n) * 0.03),
        }
        w.write_segment([ChannelObject("traj_000", k, v) for k, v in chans.items()])
    p["tdms_text"] = folder / "text.tdms"
    with TdmsWriter(str(p["tdms_text"])) as w:
        w.write_segment(
            [
                ChannelObject("traj_000", "q1", np.array(["a", "b", "c", "d"])),
                ChannelObject("traj_000", "q2", np.zeros(4)),
                ChannelObject("traj_000", "u", np.zeros(4)),
            ]
        )
    # links to inputs, a folder, a FIFO
    p["sim_symlink"] = folder / "sim_link.csv"
    os.symlink(p["sim"], p["sim_symlink"])
    p["sim_hardlink"] = folder / "sim_hard.csv"
    os.link(p["sim"], p["sim_hardlink"])
    p["log_symlink"] = folder / "log_link.csv"
    os.symlink(p["log"], p["log_symlink"])
    p["tdms_symlink"] = folder / "src_link.tdms"
    os.symlink(p["tdms"], p["tdms_symlink"])
    p["dir"] = folder / "a_folder"
    p["dir"].mkdir()
    p["fifo"] = folder / "fifo.csv"
    os.mkfifo(p["fifo"])
    return p


def hashes(folder: Path) -> dict[str, str]:
    """SHA-256 of every regular file under ``folder`` (FIFOs and links skipped: reading a FIFO blocks)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file() and not path.is_symlink():
            out[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def inputs_with_scratch(root: Path) -> dict[str, Path]:
    """:func:`build_inputs` under ``root / "in"``, plus an empty scratch folder ``root / "out"`` as ``"out"``."""
    paths = build_inputs(root / "in")
    paths["out"] = root / "out"
    paths["out"].mkdir()
    return paths
