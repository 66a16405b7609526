"""Write the hostile inputs of the new-user pass: hand-written URDFs and hand-edited logs.

Usage::

    python scripts/newuser_inputs.py OUT_DIR [--log LOG.csv]

``OUT_DIR`` (a new folder) receives URDFs unlike the test family (``tests/urdf_family.py``):
a QUBE-like rig with ``package://`` meshes that do not exist, ``<gazebo>`` and
``<transmission>`` tags, UTF-8 joint names, an arm joint ``revolute`` with wide or +-pi
limits, a pendulum made of several fixed links, a tilted mount (10 deg and 1 deg), a 2 g and
a 1.5 m pendulum. With ``--log`` (a canonical log, e.g. from ``identify synth``, only read)
it also writes edited copies of it: extra columns, a units header, degrees, NaN rows,
another column order, a time gap, time in ms, a pendulum zero at hanging, 1 kHz. Run each
through ``python -m furuta_pin.sim --rig FILE`` or ``python -m furuta_pin.identify FILE``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

__all__ = ["main", "urdfs"]

_MESH = '<visual><geometry><mesh filename="package://qube_description/meshes/{}.stl"/></geometry></visual>'
_GAZEBO = """<gazebo reference="arm"><material>Gazebo/Blue</material></gazebo>
  <transmission name="arm_tran"><type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>"""


def _inertial(m: float, xyz: str, ixx: float, iyy: float, izz: float) -> str:
    return (
        f'<inertial><origin xyz="{xyz}" rpy="0 0 0"/><mass value="{m}"/>'
        f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
    )


def _rod(m: float, length: float, r: float, along: str) -> str:
    """A uniform rod [kg, m, m] from its joint along ``z`` (pendulum) or ``x`` (arm)."""
    i, a = m * length**2 / 12 + m * r * r / 4, m * r * r / 2
    if along == "z":
        return _inertial(m, f"0 0 {length / 2}", i, i, a)
    return _inertial(m, f"{length / 2} 0 0", a, i, i)


def _qube(
    arm: str = 'type="continuous"',
    names: tuple[str, str] = ("arm_joint", "pendulum_joint"),
    mesh: bool = False,
    pend: str | None = None,
    mount: str = "",
    extra: str = "",
    mass: float = 0.024,
    length: float = 0.129,
) -> str:
    vis = _MESH.format if mesh else (lambda _: "")
    pend = pend or f'<link name="pendulum">{_rod(mass, length, 0.003, "z")}{vis("pendulum")}</link>'
    return f"""<?xml version="1.0" encoding="utf-8"?>
<robot name="qube_hostile">
  {mount}
  <link name="base">{_inertial(1.2, "0 0 0.05", 0.01, 0.01, 0.01)}{vis("base")}</link>
  <joint name="{names[0]}" {arm}><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.179" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="arm">{_rod(0.095, 0.085, 0.004, "x")}{vis("arm")}</link>
  <joint name="{names[1]}" type="continuous"><parent link="arm"/><child link="pendulum"/>
    <origin xyz="0.085 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/></joint>
  {pend}
  {extra}
</robot>
"""


def urdfs() -> dict[str, str]:
    """Name -> URDF text of every hand-written rig."""
    tilt = '<link name="world"/><joint name="mount" type="fixed"><parent link="world"/><child link="base"/>'
    small = _inertial(0.01, "0 0 0", 1e-7, 1e-7, 1e-7)
    several = (
        f'<link name="pendulum">{_inertial(0.005, "0 0 0.005", 1e-7, 1e-7, 1e-7)}</link>'
        '<joint name="rod_fix" type="fixed"><parent link="pendulum"/><child link="rod"/>'
        f'<origin xyz="0 0 0.01"/></joint><link name="rod">{_rod(0.015, 0.12, 0.003, "z")}</link>'
        '<joint name="tip_fix" type="fixed"><parent link="rod"/><child link="tip"/>'
        f'<origin xyz="0 0 0.12"/></joint><link name="tip">{small}</link>'
    )
    return {
        "qube_mesh": _qube(mesh=True),
        "qube_gazebo": _qube(mesh=True, extra=_GAZEBO),
        "arm_revolute_wide": _qube(
            arm='type="revolute"><limit lower="-100" upper="100" effort="0.3" velocity="50"/'
        ),
        "arm_revolute_pi": _qube(
            arm='type="revolute"><limit lower="-3.14159" upper="3.14159" effort="0.3" velocity="50"/'
        ),
        "utf8_names": _qube(names=("Schultergelenk_ärm_関節", "Pendel_振り子_ñ")),
        "multi_fixed_pend": _qube(pend=several),
        "tilted_mount": _qube(mount=tilt + '<origin xyz="0 0 0" rpy="0.15 0.1 0"/></joint>'),
        "tilted_mount_small": _qube(mount=tilt + '<origin xyz="0 0 0" rpy="0.02 0 0"/></joint>'),
        "light_2g": _qube(mass=0.002),
        "long_1p5m": _qube(mass=0.3, length=1.5),
    }


def _write(path: Path, header: list[str], data: np.ndarray) -> None:
    rows = [",".join(f"{v:.10g}" for v in row) for row in data]
    path.write_text(",".join(header) + "\n" + "\n".join(rows) + "\n")


def logs(src: Path, out: Path) -> list[Path]:
    """Edited copies of the canonical log ``src`` (t, theta_arm, theta_pend, tau; only read)."""
    header = ["t", "theta_arm", "theta_pend", "tau"]
    from furuta_pin.identify.data import read_log

    log = read_log(src)
    data = np.c_[log.t, log.theta_arm, log.theta_pend, log.tau]
    copies: dict[str, tuple[list[str], np.ndarray]] = {
        "extra_cols": ([*header, "counter", "current_mA"], np.c_[data, np.arange(len(data)), 2 * data[:, 3]]),
        "units_header": (["t", "theta_arm[deg]", "theta_pend[deg]", "tau[Nm]"], data),
        "degrees": (header, np.c_[data[:, 0], np.degrees(data[:, 1:3]), data[:, 3]]),
        "reordered": (["tau", "theta_pend", "t", "theta_arm"], data[:, [3, 2, 0, 1]]),
        "gap": (header, np.delete(data, range(len(data) // 3, len(data) // 3 + 100), axis=0)),
        "time_ms": (header, np.c_[1000 * data[:, 0], data[:, 1:]]),
        "hanging_zero": (header, np.c_[data[:, :2], data[:, 2] - np.pi, data[:, 3]]),
    }
    nan = data.copy()
    nan[len(data) // 4, 1] = np.nan
    copies["nan_rows"] = (header, nan)
    t1 = np.arange(0.0, data[-1, 0], 1e-3)
    held = data[np.searchsorted(data[:, 0], t1, side="right") - 1, 3]
    copies["khz"] = (
        header,
        np.c_[t1, np.interp(t1, data[:, 0], data[:, 1]), np.interp(t1, data[:, 0], data[:, 2]), held],
    )
    written = []
    for name, (cols, values) in copies.items():
        _write(out / f"{name}.csv", cols, values)
        written.append(out / f"{name}.csv")
    return written


def main(argv: list[str] | None = None) -> int:
    """Write the inputs; returns the exit status (2 when OUT_DIR exists or the log is unreadable)."""
    p = argparse.ArgumentParser(prog="python scripts/newuser_inputs.py", description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path, help="a new folder for the inputs")
    p.add_argument("--log", type=Path, help="a canonical log to edit (only read)")
    args = p.parse_args(argv)
    if args.out.exists():
        print(f"error: {args.out}: exists; expected a new folder", file=sys.stderr)
        return 2
    if args.log is not None and not args.log.is_file():
        print(f"error: --log {args.log}: no such file; expected a canonical CSV log", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True)
    for name, text in urdfs().items():
        (args.out / f"{name}.urdf").write_text(text, encoding="utf-8")
    written = logs(args.log, args.out) if args.log is not None else []
    print(f"wrote {len(urdfs())} URDFs and {len(written)} logs to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
