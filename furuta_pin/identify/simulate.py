"""``sim_rmse``: open-loop simulations over 1 s windows of the held-out segment.

Each window starts from the measured state (smoothed angles and their rates, the
model's measurement offset removed), is driven by the logged command (ZOH), and is
integrated with the simulator's plant (:class:`furuta_pin.simulator.Plant`, its
components and :func:`~furuta_pin.simulator.rk4_step`, four substeps per sample).
The error is the simulated angle (plus the measurement offset) minus the logged
angle, RMS over all samples of all windows, per joint [rad].

The fitted rig is a Pinocchio model whose standard inertial parameters are the
URDF's with the smallest change that gives the fitted base parameters
(:func:`~furuta_pin.identify.base_params.standard_from_base`); a tilted base sets the
model's gravity vector.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pinocchio as pin

from ..errors import SimulationError
from ..model import FurutaModel
from ..simulator import Plant, PlantComponent, rk4_step
from .base_params import BaseParameters, standard_from_base
from .effects.base import Effect, SimContext
from .regression import Prepared

__all__ = ["fitted_model", "sim_rmse", "simulate_windows"]

logger = logging.getLogger(__name__)

WINDOW = 1.0  # [s]
SUBSTEPS = 4  # [-] RK4 substeps per sample


def fitted_model(
    nominal: FurutaModel, bp: BaseParameters, beta: np.ndarray, tilt: tuple[float, float] | None = None
) -> FurutaModel:
    """A separate model with base parameters ``beta`` and an optional gravity tilt."""
    model = FurutaModel(nominal.description, inertia_model=nominal.inertia_model, rig=nominal.rig)
    pi = standard_from_base(bp, beta, nominal.inertial_parameters())
    for k, jid in enumerate((model.arm_joint_id, model.pend_joint_id)):
        model.pin_model.inertias[jid] = pin.Inertia.FromDynamicParameters(pi[10 * k : 10 * (k + 1)])
    if tilt is not None:
        g = float(np.linalg.norm(nominal.pin_model.gravity.linear))
        tx, ty = tilt
        gz = -g * math.sqrt(max(0.0, 1.0 - tx * tx - ty * ty))
        model.pin_model.gravity = pin.Motion(np.array([g * tx, g * ty, gz]), np.zeros(3))
    model.data = model.pin_model.createData()
    return model


def simulate_windows(
    prep: Prepared,
    model: FurutaModel,
    effects: list[tuple[Effect, dict[str, float]]],
    start: int,
    stop: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Simulated and logged angles over consecutive 1 s windows of samples ``[start, stop)``.

    Returns:
        ``(simulated, logged)``, each (M, 2) [rad], the windows concatenated.
    """
    ts = prep.ts
    length = max(2, int(round(WINDOW / ts)))
    offset = np.zeros(2)
    for eff, params in effects:
        offset = offset + eff.measurement_offset(params)
    tau = prep.log.tau
    logged = prep.log.q
    sims, refs = [], []
    h = ts / SUBSTEPS
    for w0 in range(start, stop - length + 1, length):
        sim = SimContext(model=model, tau=tau, ts=ts, start=w0)
        comps: list[PlantComponent] = []
        for eff, params in effects:
            c = eff.component(params, sim)
            if c is not None:
                comps.append(c)
        plant = Plant(model, comps)
        x0 = np.concatenate((prep.q[w0] - offset, prep.v[w0]))
        s = plant.initial_state(x0)
        out = np.empty((length, 2))
        for k in range(length):
            out[k] = s[:2]
            u = float(tau[w0 + k])

            def f(y: np.ndarray, u: float = u, plant: Plant = plant) -> np.ndarray:
                return plant.derivative(y, u)

            for _ in range(SUBSTEPS):
                s_new = rk4_step(f, s, h)
                if plant._implicit:
                    plant.after_substep(s, s_new, u, h)
                s = s_new
            if not np.all(np.isfinite(s)):
                raise SimulationError(f"open-loop simulation diverged in the window starting at sample {w0}")
        sims.append(out + offset)
        refs.append(logged[w0 : w0 + length])
    if not sims:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return np.vstack(sims), np.vstack(refs)


def sim_rmse(
    prep: Prepared,
    model: FurutaModel,
    effects: list[tuple[Effect, dict[str, float]]],
) -> tuple[float, float]:
    """RMS angle error (arm, pendulum) [rad] of the 1 s open-loop windows on the held-out segment."""
    sim, ref = simulate_windows(prep, model, effects, prep.split, prep.log.n)
    if sim.shape[0] == 0:
        return math.nan, math.nan
    err = sim - ref
    return float(np.sqrt(np.mean(err[:, 0] ** 2))), float(np.sqrt(np.mean(err[:, 1] ** 2)))
