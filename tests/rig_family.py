"""A seeded family of random, physically valid Furuta rigs for the every-rig tests.

Pendulum masses 5 g to 10 kg and lengths 3 cm to 2 m (log-uniform), arms 3 cm to 2 m with
their own mass and inertia, half of the rigs with a torque limit (2 to 6 times the rig's
natural torque, :attr:`furuta_pin.controllers.scales.RigScales.natural_torque`) and half
without, encoders of 500 to 2500 lines with x4 decoding, and the sample period chosen for the
rig (:func:`furuta_pin.controllers.scales.derived_ts`).
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.controllers.scales import RigScales, derived_ts
from furuta_pin.description.rig import Rig
from furuta_pin.model.dynamics import load_model

__all__ = ["random_rig", "rig_family"]

LINES = (500, 1000, 1024, 2048, 2500)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def random_rig(seed: int) -> Rig:
    """One random rig (seeded): see the module docstring."""
    rng = np.random.default_rng(seed)
    m = _log_uniform(rng, 0.005, 10.0)
    length = _log_uniform(rng, 0.03, 2.0)
    com = length * rng.uniform(0.35, 0.5)
    j = m * length**2 / 12.0 * rng.uniform(0.5, 1.5)
    arm_length = min(2.0, max(0.03, length * _log_uniform(rng, 0.3, 2.0)))
    arm_mass = m * _log_uniform(rng, 0.3, 5.0)
    arm_com = arm_length * rng.uniform(0.3, 0.6)
    arm_inertia = arm_mass * arm_com**2 + arm_mass * arm_length**2 / 12.0 * rng.uniform(0.2, 2.0)
    lines = int(rng.choice(LINES))
    rig = Rig(
        name=f"family_{seed}",
        arm_inertia=arm_inertia,
        arm_length=arm_length,
        arm_mass=arm_mass,
        arm_com=arm_com,
        pend_mass=m,
        pend_com=com,
        pend_length=length,
        pend_inertia=(j, j, 0.0),
        encoder_ppr=(lines, lines),
        quadrature=4,
    )
    model = load_model(rig)
    ts = derived_ts(model)
    limited = bool(rng.random() < 0.5)
    natural = RigScales.of(model, ts=ts).natural_torque
    limit = natural * _log_uniform(rng, 2.0, 6.0) if limited else math.inf
    return rig.replace(ts=ts, torque_limit=limit)


def rig_family(n: int, first_seed: int = 0) -> list[Rig]:
    """``n`` random rigs with seeds ``first_seed, first_seed + 1, ...``."""
    return [random_rig(first_seed + i) for i in range(n)]
