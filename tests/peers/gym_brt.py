"""gym_brt's QUBE-Servo 2 simulator, ported by hand.

Source: BlueRiverTech/quanser-openai-driver, commit 2695c3c4ae1804ad17d4565a62e9b450bd8ac6d6,
path gym_brt/quanser/qube_simulator.py: parameters in lines 10-27, the voltage-to-torque law
in line 33, the closed-form accelerations ("From Rotary Pendulum Workbook") in lines 37-38.

Read off those closed forms, the model is ``M(al) a = r`` with

    M11 = Jr + Lr^2 mp + mp (Lp/2)^2 sin^2 al
    M12 = -mp Lr (Lp/2) cos al
    M22 = Jp + mp (Lp/2)^2

(the common denominator is ``-16 det M``), its own angles ``th`` (arm) and ``al``
(pendulum, 0 upright: the gravity term ``+mp g (Lp/2) sin al`` destabilises ``al = 0``),
and the torque ``tau = -km (Vm - km thd) / Rm``.

Two terms are added here, both zero in the published model, so that the differences to the
package can be removed one at a time: ``j_rotor`` (rotor + hub, added to the arm inertia)
and ``jyy`` (the pendulum's own transverse inertia in ``M11``, the package's physical
assumption; gym_brt's model is the planar one). ``emf_sign`` is +1 for a back-emf that
damps; the published law has -1.
"""

from __future__ import annotations

import math

import numpy as np

from .common import AngleMap, Params, solve2

SOURCE = (
    "BlueRiverTech/quanser-openai-driver@2695c3c4ae1804ad17d4565a62e9b450bd8ac6d6:"
    "gym_brt/quanser/qube_simulator.py"
)

PARAMS: Params = {
    "Rm": 8.4,  # line 11
    "km": 0.042,  # line 13
    "mr": 0.095,  # line 16
    "Lr": 0.085,  # line 17
    "Jr": 0.095 * 0.085**2 / 12.0,  # line 18: mr Lr^2 / 12, commented "about pivot"
    "Dr": 0.00027,  # line 19
    "mp": 0.024,  # line 22
    "Lp": 0.129,  # line 23
    "Jp": 0.024 * 0.129**2 / 12.0,  # line 24: mp Lp^2 / 12, used as the COM inertia
    "Dp": 0.00005,  # line 25
    "g": 9.81,  # line 27
    "input_sign": -1.0,  # line 33: tau = -km (Vm - km thd) / Rm
    "emf_sign": -1.0,  # line 33: the back-emf term enters with the sign of a negative damping
    "j_rotor": 0.0,  # not in gym_brt
    "jyy": 0.0,  # not in gym_brt (planar pendulum inertia)
}

# theta_arm = th, theta_pend = -al, u_package = -Vm: al = 0 is gym_brt's unstable (upright)
# equilibrium, and M12 = -mp Lr l cos(al) turns positive under al -> -al.
MAP = AngleMap(arm_sign=1.0, pend_sign=-1.0, pend_offset=0.0, input_sign=-1.0)


def torque(thd: float, u: float, p: Params) -> float:
    """Arm torque of the published voltage law, with the back-emf sign as a parameter [N m]."""
    km, rm = p["km"], p["Rm"]
    return p["input_sign"] * km / rm * u - p["emf_sign"] * km * km / rm * thd


def mass_matrix(q: np.ndarray, p: Params) -> np.ndarray:
    """gym_brt's inertia matrix at ``q = (th, al)`` [kg m^2]."""
    l = p["Lp"] / 2.0
    s, c = math.sin(q[1]), math.cos(q[1])
    j = p["mp"] * l * l + p["jyy"]
    m11 = p["Jr"] + p["j_rotor"] + p["mp"] * p["Lr"] ** 2 + j * s * s
    m12 = -p["mp"] * p["Lr"] * l * c
    m22 = p["Jp"] + p["mp"] * l * l
    return np.array(((m11, m12), (m12, m22)))


def qdd(x: np.ndarray, u: float, p: Params) -> np.ndarray:
    """Accelerations ``(thdd, aldd)`` at gym_brt state ``x = (th, al, thd, ald)`` under ``Vm = u``."""
    _, al, thd, ald = x
    l = p["Lp"] / 2.0
    s, c = math.sin(al), math.cos(al)
    j = p["mp"] * l * l + p["jyy"]
    M = mass_matrix(x[:2], p)
    coupling = p["mp"] * p["Lr"] * l
    r1 = torque(thd, u, p) - p["Dr"] * thd - 2.0 * j * s * c * thd * ald - coupling * s * ald * ald
    r2 = -p["Dp"] * ald + j * s * c * thd * thd + p["mp"] * p["g"] * l * s
    return solve2(M[0, 0], M[0, 1], M[1, 1], r1, r2)


def energy(x: np.ndarray, p: Params) -> float:
    """Kinetic plus potential energy of gym_brt's own model, zero upright at rest [J]."""
    v = np.asarray(x[2:], float)
    l = p["Lp"] / 2.0
    return 0.5 * float(v @ mass_matrix(x[:2], p) @ v) + p["mp"] * p["g"] * l * (math.cos(x[1]) - 1.0)
