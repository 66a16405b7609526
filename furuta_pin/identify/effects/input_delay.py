"""``input_delay``: the command acts ``d = (n + f) Ts`` late (whole and fractional samples).

With a zero-order hold the delayed input over the interval ``[t_k, t_k+1]`` is
``tau_{k-n-1}`` for the first ``f Ts`` and ``tau_{k-n}`` after, so its interval mean is
exactly ``(1 - f) tau_{k-n} + f tau_{k-n-1}``: for each whole ``n`` the effect
``e_arm = (tau_{k-n} - tau_k) + f (tau_{k-n-1} - tau_{k-n})`` is affine in ``f``.
The whole part ``n`` is searched over 0..8 samples.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext
from furuta_pin.plant.base import PlantComponent

__all__ = ["EFFECT", "MAX_SAMPLES", "DelayedInputComponent", "InputDelay"]

MAX_SAMPLES = 8  # [samples] largest whole delay searched


def _shift(x: np.ndarray, n: int) -> np.ndarray:
    """``x[k - n]`` (the first value repeated before the start)."""
    out: np.ndarray = x.copy() if n <= 0 else np.concatenate((np.full(n, x[0]), x[:-n]))
    return out


class DelayedInputComponent(PlantComponent):
    """Replaces the held command by the logged command ``delay`` seconds earlier.

    An implicit component whose state is the time since the window started; the
    delayed command is looked up in the logged series (ZOH) at each substep.

    Args:
        tau: the logged command per sample [N m].
        ts: sample period [s].
        delay: the delay [s].
        start: the sample index of the window start.
    """

    name = "input_delay"
    n_states = 1
    implicit = True

    def __init__(self, tau: np.ndarray, ts: float, delay: float, start: int) -> None:
        self.tau = np.asarray(tau, dtype=float)
        self.ts = float(ts)
        self.delay = float(delay)
        self.start = int(start)

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """``(u_delayed - u, 0)`` [N m]."""
        t = self.start * self.ts + float(z[0]) - self.delay
        k = min(max(int(math.floor(t / self.ts + 1e-9)), 0), self.tau.size - 1)
        return np.array([self.tau[k] - u, 0.0])

    def substep_update(
        self, x_old: np.ndarray, x_new: np.ndarray, z: np.ndarray, u: float, h: float
    ) -> np.ndarray:
        """Advance the clock."""
        return z + h


class InputDelay(Effect):
    """Input delay; parameters ``samples`` (whole + fraction) and ``seconds``."""

    name = "input_delay"
    summary = "applied torque = tau(t - d), d = (n + f) Ts"
    n_nonlinear = 1

    def candidates(self, ctx: EffectContext) -> list[dict[str, float]]:
        """Whole delays 0..8 samples."""
        return [{"n": float(n)} for n in range(MAX_SAMPLES + 1)]

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """Fixed part ``tau_{k-n} - tau_k``, column ``tau_{k-n-1} - tau_{k-n}``, ``f`` in [0, 1]."""
        n = int(settings["n"])
        tau = ctx.prepared.tau
        a = _shift(tau, n)
        b = _shift(tau, n + 1)
        return Design(
            columns=ctx.arm(b - a)[:, :, None],
            offset=ctx.arm(a - tau),
            names=("fraction",),
            lower=np.array([0.0]),
            upper=np.array([1.0]),
        )

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"samples"}`` (:meth:`derived_params` adds ``seconds``)."""
        return {"samples": float(settings["n"]) + float(coeffs[0])}

    def derived_params(self, params: dict[str, float], ctx: EffectContext) -> dict[str, float]:
        """``seconds``: the delay in the log's sample period [s]."""
        return {"seconds": params["samples"] * ctx.prepared.ts}

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """The command's rate of change per sample [N m/s]."""
        out: np.ndarray = np.gradient(ctx.prepared.tau, ctx.prepared.ts)
        return out

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent:
        """The delayed command."""
        return DelayedInputComponent(sim.tau, sim.ts, params["samples"] * sim.ts, sim.start)


EFFECT = InputDelay()
