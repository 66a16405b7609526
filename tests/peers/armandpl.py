"""Armandpl/furuta's QUBE model (``QubeDynamics``), ported by hand.

Source: Armandpl/furuta, commit c360dc5b2bad0cea04ef70733956f5b52a243c07, path
furuta/robot.py, class ``QubeDynamics``: default parameters of ``__init__``, the constants
of ``_init_const`` (``Jr = Mr Lr^2 / 12``, ``Jp = Mp Lp^2 / 12``, both "about COM") and
``__call__``. The same model is in the older furuta-gym/furuta_gym/envs/furuta_sim.py
(commit 789e8b0575fbee492950d592661e237ade6f4c86) without the torque clip.

Its state is ``(th, al, thd, ald)``, ``al = 0`` hanging (the gravity term
``+mp g l sin al`` on the left makes it stable), the action in [-1, 1] scales the nominal
``V = 12`` volt; this port takes the voltage ``u = action * V`` directly. The model is

    M11 = Jr + Mp Lr^2 + Mp (Lp/2)^2 sin^2 al,  M12 = Mp (Lp/2) Lr cos al,  M22 = Jp + Mp (Lp/2)^2
    tau = clip(km (V - km thd) / Rm, +-stall_torque)

with the Christoffel terms of that ``M`` (checked term by term). ``j_rotor`` and ``jyy`` are
added terms, zero in the published model.
"""

from __future__ import annotations

import math

import numpy as np

from .common import AngleMap, Params, solve2

SOURCE = "Armandpl/furuta@c360dc5b2bad0cea04ef70733956f5b52a243c07:furuta/robot.py (QubeDynamics)"

PARAMS: Params = {
    "g": 9.81,
    "Rm": 8.4,
    "km": 0.042,
    "stall_torque": 0.16,
    "Mr": 0.095,
    "Lr": 0.085,
    "Jr": 0.095 * 0.085**2 / 12.0,  # _init_const: Mr Lr^2 / 12 "about COM", used as about the axis
    "Dr": 5e-6,
    "Mp": 0.024,
    "Lp": 0.129,
    "Jp": 0.024 * 0.129**2 / 12.0,
    "Dp": 1e-6,
    "j_rotor": 0.0,  # not in QubeDynamics
    "jyy": 0.0,  # not in QubeDynamics (planar pendulum inertia)
}

# theta_arm = th, theta_pend = pi - al: al = 0 is stable (hanging), and M12 = Mp l Lr cos(al)
# maps to +Mp l Lr at the upright.
MAP = AngleMap(arm_sign=1.0, pend_sign=-1.0, pend_offset=math.pi)


def mass_matrix(q: np.ndarray, p: Params) -> np.ndarray:
    """QubeDynamics' inertia matrix at ``q = (th, al)`` [kg m^2]."""
    l = p["Lp"] / 2.0
    s, c = math.sin(q[1]), math.cos(q[1])
    j = p["Mp"] * l * l + p["jyy"]
    m11 = p["Jr"] + p["j_rotor"] + p["Mp"] * p["Lr"] ** 2 + j * s * s
    m12 = p["Mp"] * l * p["Lr"] * c
    m22 = p["Jp"] + p["Mp"] * l * l
    return np.array(((m11, m12), (m12, m22)))


def qdd(x: np.ndarray, u: float, p: Params) -> np.ndarray:
    """Accelerations ``(thdd, aldd)`` at state ``x = (th, al, thd, ald)`` under voltage ``u``."""
    _, al, thd, ald = x
    l = p["Lp"] / 2.0
    s, c = math.sin(al), math.cos(al)
    j = p["Mp"] * l * l + p["jyy"]
    tau = p["km"] * (u - p["km"] * thd) / p["Rm"]
    tau = min(max(tau, -p["stall_torque"]), p["stall_torque"])
    M = mass_matrix(x[:2], p)
    coupling = p["Mp"] * l * p["Lr"]
    r1 = tau - p["Dr"] * thd - (2.0 * j * s * c * thd * ald - coupling * s * ald * ald)
    r2 = -p["Dp"] * ald - (-j * s * c * thd * thd + p["Mp"] * p["g"] * l * s)
    return solve2(M[0, 0], M[0, 1], M[1, 1], r1, r2)


def energy(x: np.ndarray, p: Params) -> float:
    """Kinetic plus potential energy of QubeDynamics' ``M``, zero upright at rest [J]."""
    v = np.asarray(x[2:], float)
    l = p["Lp"] / 2.0
    return 0.5 * float(v @ mass_matrix(x[:2], p) @ v) - p["Mp"] * p["g"] * l * (math.cos(x[1]) + 1.0)
