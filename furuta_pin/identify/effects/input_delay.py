"""``input_delay``: the command acts ``d = (n + f) Ts`` late (whole and fractional samples).

The law is the plant's :class:`furuta_pin.plant.delay.InputDelay`: with a zero-order hold
the delayed input's mean over the interval ``[t_k, t_k+1]`` is exactly
``(1 - f) tau_{k-n} + f tau_{k-n-1}`` (:func:`furuta_pin.plant.delay.delayed_mean`), so for each
whole ``n`` the effect ``e_arm = (tau_{k-n} - tau_k) + f (tau_{k-n-1} - tau_{k-n})`` is affine
in ``f``: its fixed part and column are that function at ``n`` and ``n + 1`` samples. The
whole part ``n`` is searched over 0..8 samples. In simulation (closed loop, or the replay
of a log starting from its first command) the effect is the plant's ``InputDelay``.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.delay import InputDelay as InputDelayComponent
from furuta_pin.plant.delay import delayed_mean

__all__ = ["EFFECT", "MAX_SAMPLES", "InputDelay"]

MAX_SAMPLES = 8  # [samples] largest whole delay searched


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
        a = delayed_mean(tau, n)
        b = delayed_mean(tau, n + 1)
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
        """The plant's delay queue, holding the logged commands before the window (none in a closed loop)."""
        samples = max(params["samples"], 0.0)
        tau = sim.tau
        back = range(1, int(samples) + 2)
        history = [float(tau[max(sim.start - j, 0)]) for j in back] if sim.logged else []
        return InputDelayComponent(samples, sim.ts, history)


EFFECT = InputDelay()
