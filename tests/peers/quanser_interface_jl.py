"""QuanserInterface.jl's QUBE-Servo 2 pendulum simulator, ported by hand.

Source: JuliaComputing/QuanserInterface.jl, commit 26da005233ae871be78243883c97878f760bcbe5,
path src/qube_servo.jl: the default parameters of ``pendulum_parameters`` (lines 10-42) and
the dynamics ``furuta(x, u, p, t)`` (lines 243-288).

The file's state is ``x = (th, a0, thd, a0d)`` with ``a0 = 0`` hanging (``home_pend!``
zeroes the pendulum encoder hanging; gravity ``-mp g l sin a0`` makes ``a0 = 0`` stable).
It evaluates its matrices at ``al = pi - a0`` but keeps ``a0d`` as the rate. Written in the
state's own angle, its model is

    H11 = Jr + mp r^2 + mp l^2 sin^2 a0,   H12 = -mp r l cos a0,   H22 = Jp + mp l^2

with ``Jp = mp Lp^2 / 3`` already about the pivot, and the right-hand sides

    r1 = tau - br thd + 2 mp l^2 sin cos thd a0d - mp r l sin a0d^2
    r2 = -bp a0d - mp l^2 sin cos thd^2 - mp g l sin a0

The two ``sin cos`` velocity terms have the opposite sign of the Christoffel terms of
``H`` (``coriolis_sign = -1`` below): the substitution ``al = pi - a0`` flips ``cos``
but not the rate. ``j_rotor`` and ``jyy`` are added terms, zero in the published model.
"""

from __future__ import annotations

import math

import numpy as np

from .common import AngleMap, Params, solve2

SOURCE = "JuliaComputing/QuanserInterface.jl@26da005233ae871be78243883c97878f760bcbe5:src/qube_servo.jl"

PARAMS: Params = {
    "Rm": 8.4,  # line 13
    "km": 0.042,  # line 17 (kt = 0.042 on line 15 is unused by furuta)
    "mr": 0.095,  # line 21
    "r": 0.085,  # line 23
    "Jr": 0.095 * 0.085**2 / 3.0,  # line 25: mr r^2 / 3
    "br": 0.05 * 1e-3,  # line 27
    "mp": 0.024,  # line 31
    "Lp": 0.129,  # line 33
    "l": 0.129 / 2.0,  # line 35
    "Jp": 0.024 * 0.129**2 / 3.0,  # line 37: mp Lp^2 / 3, "about pivot", then H22 = Jp + mp Lp^2 / 4
    "bp": 0.05 * 5e-5,  # line 39
    "g": 9.81,  # line 41
    "coriolis_sign": -1.0,  # lines 269-277 as evaluated on the state angle a0
    "j_rotor": 0.0,  # not in QuanserInterface.jl
    "jyy": 0.0,  # not in QuanserInterface.jl (planar pendulum inertia in H11)
}

# theta_arm = th, theta_pend = a0 + pi: a0 = 0 is the file's stable (hanging) equilibrium,
# and H12 = -mp r l cos(a0) is +mp r l at the upright a0 = pi.
MAP = AngleMap(arm_sign=1.0, pend_sign=1.0, pend_offset=math.pi)


def mass_matrix(q: np.ndarray, p: Params) -> np.ndarray:
    """The file's inertia matrix ``H`` at ``q = (th, a0)`` [kg m^2]."""
    s, c = math.sin(q[1]), math.cos(q[1])
    j = p["mp"] * p["l"] ** 2 + p["jyy"]
    m11 = p["Jr"] + p["j_rotor"] + p["mp"] * p["r"] ** 2 + j * s * s
    m12 = -p["mp"] * p["r"] * p["l"] * c
    m22 = p["Jp"] + p["mp"] * p["l"] ** 2
    return np.array(((m11, m12), (m12, m22)))


def qdd(x: np.ndarray, u: float, p: Params) -> np.ndarray:
    """Accelerations ``(thdd, a0dd)`` at the file's state ``x = (th, a0, thd, a0d)`` under voltage ``u``."""
    _, a0, thd, a0d = x
    s, c = math.sin(a0), math.cos(a0)
    j = p["mp"] * p["l"] ** 2 + p["jyy"]
    cs = p["coriolis_sign"]
    coupling = p["mp"] * p["r"] * p["l"]
    tau = p["km"] * (u - p["km"] * thd) / p["Rm"]
    M = mass_matrix(x[:2], p)
    r1 = tau - p["br"] * thd - cs * 2.0 * j * s * c * thd * a0d - coupling * s * a0d * a0d
    r2 = -p["bp"] * a0d + cs * j * s * c * thd * thd - p["mp"] * p["g"] * p["l"] * s
    return solve2(M[0, 0], M[0, 1], M[1, 1], r1, r2)


def energy(x: np.ndarray, p: Params) -> float:
    """Kinetic plus potential energy of the file's own ``H``, zero upright at rest [J]."""
    v = np.asarray(x[2:], float)
    return 0.5 * float(v @ mass_matrix(x[:2], p) @ v) - p["mp"] * p["g"] * p["l"] * (math.cos(x[1]) + 1.0)
