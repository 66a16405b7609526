"""``lugre_arm``: LuGre friction on the arm (Acosta (2.28)-(2.30)), the plant's LuGre law.

The model (viscous ``sigma2`` is the separate :mod:`.viscous_arm`)::

    dz/dt = v - sigma0 |v| z / g(v),  g(v) = tau_c (1 + (r - 1) exp(-(v / v_s)^2)),  e_arm = -(sigma0 z + sigma1 dz/dt).

With the presliding displacement ``delta = tau_c / sigma0`` and ``zb = sigma0 z / tau_c``,
``dzb/dt = (v - |v| zb / gt(v)) / delta`` (``gt = g / tau_c``) and
``e_arm = -(tau_c zb + sigma1 (v - |v| zb / gt))``: for fixed ``(delta, r, v_s)`` the
torque is linear in ``(tau_c, sigma1)``. The law is the plant's: ``zb`` is the bristle
state of :class:`furuta_pin.model.friction.LuGreParams` with ``tau_c = 1`` (:func:`normalised_law`),
integrated along the measured velocity by its own exact update
(:meth:`~furuta_pin.model.friction.LuGreParams.z_series`, ``z_step`` in turn) and
differentiated by its (2.28) (``z_dot``). In simulation the parameters are the
``LuGreParams`` of the arm's one :class:`~furuta_pin.plant.friction.ArmFriction`, with
:mod:`.viscous_arm`'s ``sigma2`` (:func:`.base.compose_components`). The nonlinear settings are
searched on a grid and refined by Nelder-Mead on their logarithms.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, reaction_set
from furuta_pin.model.friction import LuGreParams

__all__ = ["EFFECT", "LuGreArm", "bristle", "normalised_law"]


def normalised_law(delta: float, ratio: float, v_s: float) -> LuGreParams:
    """The plant's LuGre law with ``tau_c = 1``: ``sigma0 = 1 / delta``, ``tau_s = ratio``, no damping."""
    return LuGreParams(sigma0=1.0 / delta, sigma1=0.0, sigma2=0.0, tau_c=1.0, tau_s=ratio, v_s=v_s)


def bristle(
    v: np.ndarray, ts: float, delta: float, ratio: float, v_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """The normalised bristle state ``zb = sigma0 z / tau_c`` and ``gt(v) = g(v) / tau_c`` at the samples of ``v``.

    From ``zb = 0``; each interval holds its mean velocity. The update is the plant's own,
    :meth:`furuta_pin.model.friction.LuGreParams.z_series` of :func:`normalised_law`.
    """
    v = np.asarray(v, dtype=float)
    law = normalised_law(delta, ratio, v_s)
    vm = 0.5 * (v[1:] + v[:-1])
    z = law.z_series(vm, ts) * law.sigma0
    return z, np.asarray(law.g(v))


SIMPLEX_STEP = 0.5  # first step of the refinement on each log-setting (a factor e^0.5 = 1.65)


class LuGreArm(Effect):
    """LuGre arm friction; parameters ``sigma0``, ``sigma1``, ``tau_c``, ``tau_s``, ``v_s``."""

    name = "lugre_arm"
    summary = "LuGre (Acosta (2.28)-(2.30)) on the arm, without the viscous term"
    arm_level = True
    n_nonlinear = 3

    def candidates(self, ctx: EffectContext) -> list[dict[str, float]]:
        """A grid over ``delta`` (1e-4..1e-2 rad), ``ratio`` (1..3) and ``v_s`` (0.05, 0.2 rad/s)."""
        return [
            {"delta": d, "ratio": r, "v_s": s}
            for d in (1e-4, 1e-3, 1e-2)
            for r in (1.0, 2.0, 3.0)
            for s in (0.05, 0.15, 0.4)
        ]

    def refine(self, ctx: EffectContext, settings: dict[str, float], cost: object) -> dict[str, float]:
        """Nelder-Mead on ``(log delta, log(ratio), log v_s)`` with ``ratio >= 1``."""

        def unpack(x: np.ndarray) -> dict[str, float]:
            return {"delta": math.exp(x[0]), "ratio": 1.0 + math.exp(x[1]), "v_s": math.exp(x[2])}

        x0 = np.array(
            [
                math.log(settings["delta"]),
                math.log(max(settings["ratio"] - 1.0, 0.02)),
                math.log(settings["v_s"]),
            ]
        )
        # an explicit first simplex: SciPy's default steps are 5 % of each coordinate and 2.5e-4
        # for a zero one, and log(ratio - 1) is exactly 0 at the grid's ratio 2, which froze it there
        simplex = np.vstack([x0, x0 + np.diag(np.full(3, SIMPLEX_STEP))])
        res = minimize(
            lambda x: float(cost(unpack(x))),  # type: ignore[operator]  # cost is the caller's callable
            x0,
            method="Nelder-Mead",
            options={"maxfev": 60, "xatol": 0.02, "fatol": 1e-12, "initial_simplex": simplex},
        )
        best = unpack(res.x)
        return best if float(cost(best)) <= float(cost(settings)) else settings  # type: ignore[operator]  # cost is the caller's callable

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """Columns for ``tau_c`` and ``sigma1``."""
        v = ctx.prepared.v_slow[:, 0]
        law = normalised_law(settings["delta"], settings["ratio"], settings["v_s"])
        z, _ = bristle(v, ctx.prepared.ts, settings["delta"], settings["ratio"], settings["v_s"])
        zdot = np.asarray(law.z_dot(z / law.sigma0, v))  # (2.28) of the normalised law
        m = ctx.prepared.interval_mean
        return Design.linear([ctx.arm(-m(z)), ctx.arm(-m(zdot))], ("tau_c", "sigma1"), lower=[0.0, 0.0])

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """The LuGre parameters."""
        tau_c = float(coeffs[0])
        return {
            "sigma0": tau_c / settings["delta"],
            "sigma1": float(coeffs[1]),
            "tau_c": tau_c,
            "tau_s": tau_c * settings["ratio"],
            "v_s": settings["v_s"],
        }

    def reaction_intervals(self, ctx: EffectContext) -> np.ndarray:
        """Where the arm sticks or crawls (see :mod:`.coulomb_arm`)."""
        return reaction_set(ctx, self.name)

    def arm_friction(self, params: dict[str, float]) -> dict[str, object] | None:
        """The LuGre fields of the arm's one friction law (:func:`.base.compose_components`)."""
        if params["tau_c"] <= 0.0:
            return None
        return {
            "lugre": {
                "sigma0": params["sigma0"],
                "sigma1": params["sigma1"],
                "tau_c": params["tau_c"],
                "tau_s": max(params["tau_s"], params["tau_c"]),
                "v_s": params["v_s"],
            }
        }


EFFECT = LuGreArm()
