"""``sim_rmse``: open-loop simulations over 1 s windows of the held-out segment.

Each window starts from the measured state (smoothed angles and their rates, the
model's measurement offset removed), is driven by the logged command (ZOH), and is
integrated with the simulator's plant (:class:`furuta_pin.sim.simulator.Plant`, its
components and :func:`~furuta_pin.sim.simulator.rk4_step`, four substeps per sample).
The error is the simulated angle (plus the measurement offset) minus the logged
angle, RMS over all samples of the windows that stay physical, per joint [rad].

Diverged windows. A window *diverges* when its state becomes non-finite or a joint
rate leaves the physical bound ``max(RATE_FACTOR * max|measured rate|, RATE_FLOOR)``
(ten times the fastest the rig moved anywhere in the log, at least 20 rad/s). Such a
window is stopped there, counted (:attr:`SimRMSE.diverged`) and left out of the RMS:
an open-loop model that runs away in one window should not decide, through one
unbounded number, what the other windows say, nor abort the report. The count is
reported beside the RMS (``sim_windows``, ``sim_diverged_windows``), and a model
with every window diverged has no ``sim_rmse`` (NaN, ``null`` in the JSON).

The fitted rig is a Pinocchio model whose standard inertial parameters are the
URDF's with the smallest change that gives the fitted base parameters
(:func:`~furuta_pin.identify.base_params.standard_from_base`); a tilted base sets the
model's gravity vector.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from furuta_pin.identify.base_params import BaseParameters, standard_from_base
from furuta_pin.identify.effects.base import Effect, SimContext
from furuta_pin.identify.fit import FitResult
from furuta_pin.identify.regression import Prepared
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.sim.simulator import Plant, PlantComponent

__all__ = [
    "SimRMSE",
    "WindowSims",
    "fit_model",
    "fitted_model",
    "rate_bound",
    "sim_rmse",
    "simulate_windows",
    "tilt_gravity",
]

logger = logging.getLogger(__name__)

WINDOW = 1.0  # [s]
SUBSTEPS = 4  # [-] RK4 substeps per sample
RATE_FACTOR = 10.0  # [-] a simulated rate this many times the log's fastest is not the rig's
RATE_FLOOR = 20.0  # [rad/s] the rate bound of a log that barely moves


def fitted_model(
    nominal: FurutaModel, bp: BaseParameters, beta: np.ndarray, tilt: tuple[float, float] | None = None
) -> FurutaModel:
    """A separate model with base parameters ``beta`` and an optional gravity tilt."""
    model = FurutaModel(nominal.description, inertia_model=nominal.inertia_model, rig=nominal.rig)
    pi = standard_from_base(bp, beta, nominal.inertial_parameters())
    for k, jid in enumerate((model.arm_joint_id, model.pend_joint_id)):
        model.pin_model.inertias[jid] = pin.Inertia.FromDynamicParameters(pi[10 * k : 10 * (k + 1)])
    if tilt is not None:
        tilt_gravity(model, float(np.linalg.norm(nominal.pin_model.gravity.linear)), *tilt)
    model.data = model.pin_model.createData()
    return model


def tilt_gravity(model: FurutaModel, g: float, tilt_x: float, tilt_y: float) -> None:
    """Set ``model``'s gravity, of magnitude ``g``, to the base-frame direction ``(tilt_x, tilt_y, -...)``.

    The caller recreates ``model.data`` once the model is complete.
    """
    gz = -g * math.sqrt(max(0.0, 1.0 - tilt_x * tilt_x - tilt_y * tilt_y))
    model.pin_model.gravity = pin.Motion(np.array([g * tilt_x, g * tilt_y, gz]), np.zeros(3))


def fit_model(
    nominal: FurutaModel, bp: BaseParameters, fit: FitResult
) -> tuple[FurutaModel, list[tuple[Effect, dict[str, float]]]]:
    """The model of a fit (its base parameters and any gravity tilt) and its effects with parameters."""
    effects = [(a.effect, p) for a, p in zip(fit.active, fit.params)]
    tilt = None
    for eff, p in effects:
        t = eff.gravity_tilt(p)
        if t is not None:
            tilt = t
    return fitted_model(nominal, bp, fit.beta, tilt), effects


@dataclass(frozen=True)
class WindowSims:
    """The open-loop windows of one model.

    Attributes:
        simulated: simulated angles, the windows concatenated, (M, 2) [rad]; NaN from
            where a window diverged to its end.
        logged: the logged angles of the same samples, (M, 2) [rad].
        starts: first sample of each window, (W,).
        diverged: whether each window diverged, (W,).
        bound: the rate bound used [rad/s].
    """

    simulated: np.ndarray
    logged: np.ndarray
    starts: np.ndarray
    diverged: np.ndarray
    bound: float


@dataclass(frozen=True)
class SimRMSE:
    """``sim_rmse`` of one model: RMS over the windows that stayed physical.

    Attributes:
        arm: RMS arm-angle error [rad] (NaN when no window stayed physical).
        pend: RMS pendulum-angle error [rad].
        windows: windows simulated [-].
        diverged: windows that diverged and are left out [-].
        sims: the simulated windows behind the figures (None when not simulated).
    """

    arm: float  # [rad]
    pend: float  # [rad]
    windows: int = 0  # [-]
    diverged: int = 0  # [-]
    sims: WindowSims | None = field(default=None, repr=False, compare=False)


def rate_bound(prep: Prepared) -> float:
    """The physical rate bound of the simulations of a log [rad/s] (see the module docstring)."""
    fastest = float(np.max(np.abs(prep.v))) if prep.v.size else 0.0
    return max(RATE_FACTOR * fastest, RATE_FLOOR)


def _window(
    prep: Prepared,
    model: FurutaModel,
    effects: list[tuple[Effect, dict[str, float]]],
    w0: int,
    length: int,
    offset: np.ndarray,
    bound: float,
) -> tuple[np.ndarray, bool]:
    """One window's simulated angles (NaN after a divergence) and whether it diverged."""
    ts = prep.ts
    tau = prep.log.tau
    h = ts / SUBSTEPS
    sim = SimContext(model=model, tau=tau, ts=ts, start=w0)
    comps: list[PlantComponent] = []
    for eff, params in effects:
        c = eff.component(params, sim)
        if c is not None:
            comps.append(c)
    plant = Plant(model, comps)
    s = plant.initial_state(np.concatenate((prep.q[w0] - offset, prep.v[w0])))
    out = np.full((length, 2), np.nan)
    with np.errstate(all="ignore"):
        for k in range(length):
            if not (np.all(np.isfinite(s)) and np.max(np.abs(s[2:4])) <= bound):
                return out, True
            out[k] = s[:2]
            s = plant.advance(s, float(tau[w0 + k]), h, SUBSTEPS)
    return out, False


def simulate_windows(
    prep: Prepared,
    model: FurutaModel,
    effects: list[tuple[Effect, dict[str, float]]],
    start: int,
    stop: int,
) -> WindowSims:
    """Simulated and logged angles over consecutive 1 s windows of samples ``[start, stop)``.

    A window that diverges (non-finite state, or a rate above :func:`rate_bound`) is
    marked and holds NaN from there on; it never raises.
    """
    length = max(2, int(round(WINDOW / prep.ts)))
    offset = np.zeros(2)
    for eff, params in effects:
        offset = offset + eff.measurement_offset(params)
    bound = rate_bound(prep)
    by_segment = getattr(prep, "window_starts", None)  # a pooled log: no window spans a boundary
    if by_segment is not None and start == prep.split and stop == prep.log.n:
        starts = by_segment(length)
    else:
        starts = np.arange(start, stop - length + 1, length, dtype=int)
    sims, refs, diverged = [], [], []
    for w0 in starts:
        out, bad = _window(prep, model, effects, int(w0), length, offset, bound)
        if bad:
            logger.info("open-loop simulation diverged in the window starting at sample %d", w0)
        sims.append(out + offset)
        refs.append(prep.log.q[w0 : w0 + length])
        diverged.append(bad)
    if not sims:
        empty = np.zeros((0, 2))
        return WindowSims(empty, empty, starts, np.zeros(0, dtype=bool), bound)
    return WindowSims(np.vstack(sims), np.vstack(refs), starts, np.array(diverged, dtype=bool), bound)


def sim_rmse(
    prep: Prepared,
    model: FurutaModel,
    effects: list[tuple[Effect, dict[str, float]]],
) -> SimRMSE:
    """RMS angle error (arm, pendulum) [rad] of the physical 1 s windows on the held-out segment."""
    w = simulate_windows(prep, model, effects, prep.split, prep.log.n)
    n_win, n_bad = int(w.starts.size), int(np.sum(w.diverged))
    if n_win == n_bad:
        return SimRMSE(math.nan, math.nan, n_win, n_bad, sims=w)
    length = w.simulated.shape[0] // n_win
    keep = np.repeat(~w.diverged, length)
    err = w.simulated[keep] - w.logged[keep]
    return SimRMSE(
        float(np.sqrt(np.mean(err[:, 0] ** 2))), float(np.sqrt(np.mean(err[:, 1] ** 2))), n_win, n_bad, sims=w
    )
