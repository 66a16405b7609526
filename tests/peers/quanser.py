"""Quanser's own printed equations of motion (1.1)-(1.3), ported by hand.

Source: quanser/Quanser_Academic_Resources, commit d1e5b292fd0ae71a3968dc7afee96d3ed240add3,
path "4_concept_reviews/Modeling & IO/007_pendulum_state_space_model.pdf", section 1:

    (Jr + Jp sin^2 a) thdd + mp l r cos a add + 2 Jp sin a cos a thd ad - mp l r sin a ad^2 = tau - br thd   (1.1)
    Jp add + mp l r cos a thdd - Jp sin a cos a thd^2 + mp g l sin a = -bp ad                              (1.2)
    tau = km / Rm (vm - km thd)                                                                            (1.3)

with ``Jr = mr r^2 / 3`` about the arm's axis and ``Jp = mp Lp^2 / 3`` about the pivot,
``a = 0`` hanging and positive counter-clockwise. The parameters are Quanser's
``qube3_rotpen_param.m`` of the same commit (path
6_teaching/1_Controls/Qube_Servo_3/sp6_pendulum_control/1b_lqr_control/digital_twin/matlab/
qube3_rotpen_param.m): the QUBE-Servo 3 motor (Rm = 7.5, km = 0.0422).

(1.1) has ``Jr`` where the Lagrangian gives ``Jr + mp r^2``; ``mp_r2`` switches that term
on (0 as printed). ``j_rotor`` is an added term, zero as printed.
"""

from __future__ import annotations

import math

import numpy as np

from .common import AngleMap, Params, solve2

SOURCE = (
    "quanser/Quanser_Academic_Resources@d1e5b292fd0ae71a3968dc7afee96d3ed240add3:"
    "4_concept_reviews/Modeling & IO/007_pendulum_state_space_model.pdf, eqs (1.1)-(1.3)"
)

PARAMS: Params = {
    "Rm": 7.5,
    "km": 0.0422,
    "mr": 0.095,
    "r": 0.085,
    "Jr": 0.095 * 0.085**2 / 3.0,
    "br": 1e-3,
    "mp": 0.024,
    "Lp": 0.129,
    "l": 0.129 / 2.0,
    "Jp": 0.024 * 0.129**2 / 3.0,
    "bp": 5e-5,
    "g": 9.81,
    "mp_r2": 0.0,  # (1.1) as printed
    "j_rotor": 0.0,  # not in Quanser's model
}

# theta_arm = th, theta_pend = pi - a: a = 0 is stable (hanging), and the coupling
# mp l r cos(a) maps to +mp l r at the upright.
MAP = AngleMap(arm_sign=1.0, pend_sign=-1.0, pend_offset=math.pi)


def mass_matrix(q: np.ndarray, p: Params) -> np.ndarray:
    """The inertia matrix of (1.1)-(1.2) at ``q = (th, a)`` [kg m^2]."""
    s, c = math.sin(q[1]), math.cos(q[1])
    m11 = p["Jr"] + p["j_rotor"] + p["mp_r2"] * p["mp"] * p["r"] ** 2 + p["Jp"] * s * s
    m12 = p["mp"] * p["l"] * p["r"] * c
    return np.array(((m11, m12), (m12, p["Jp"])))


def qdd(x: np.ndarray, u: float, p: Params) -> np.ndarray:
    """Accelerations ``(thdd, add)`` at state ``x = (th, a, thd, ad)`` under voltage ``u = vm``."""
    _, a, thd, ad = x
    s, c = math.sin(a), math.cos(a)
    coupling = p["mp"] * p["l"] * p["r"]
    tau = p["km"] / p["Rm"] * (u - p["km"] * thd)
    M = mass_matrix(x[:2], p)
    r1 = tau - p["br"] * thd - 2.0 * p["Jp"] * s * c * thd * ad + coupling * s * ad * ad
    r2 = -p["bp"] * ad + p["Jp"] * s * c * thd * thd - p["mp"] * p["g"] * p["l"] * s
    return solve2(M[0, 0], M[0, 1], M[1, 1], r1, r2)


def energy(x: np.ndarray, p: Params) -> float:
    """Kinetic plus potential energy of (1.1)-(1.2)'s inertia matrix, zero upright at rest [J]."""
    v = np.asarray(x[2:], float)
    return 0.5 * float(v @ mass_matrix(x[:2], p) @ v) - p["mp"] * p["g"] * p["l"] * (math.cos(x[1]) + 1.0)
