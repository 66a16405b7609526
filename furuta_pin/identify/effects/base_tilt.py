"""``base_tilt``: the base is not level; gravity has horizontal components in the base frame.

The generalised gravity torque is linear in the gravity vector, so a unit gravity
direction ``(tilt_x, tilt_y, -sqrt(1 - tilt_x^2 - tilt_y^2))`` adds, to first order,

    e = -(tilt_x G_x(q) + tilt_y G_y(q)),

with ``G_x``, ``G_y`` Pinocchio's ``computeGeneralizedGravity`` of the nominal model
under gravity ``(g, 0, 0)`` and ``(0, g, 0)``; the arm then has a gravity torque
periodic in its angle. ``tilt_x`` and ``tilt_y`` are close to the tilt angles in rad.

Two static moments carry the tilt, and the URDF may have either wrong: the
pendulum's about its joint (``m1 l1``, the part of ``G`` that vanishes with the
pendulum's centre of mass moved to its joint) and the rest (the arm's and the
pendulum's mass at the arm's tip, ``m0 c0 + m1 L0``). A level base identifies only
products of masses and lengths, not those two separately, so each part of ``G`` gets
its own coefficient per axis: four linear columns. With one coefficient per axis the
nominal masses' error (10 % on the synthetic rig) is left in the residual, twice the
floor. ``tilt_x``, ``tilt_y`` are the pendulum part's coefficients (the tilt relative
to the URDF's ``m1 l1``, the moment the inertia refit fixes); ``tilt_x_arm``,
``tilt_y_arm`` the tilt seen through the URDF's other static moment.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from furuta_pin.identify.effects.base import Design, Effect, EffectContext

__all__ = ["EFFECT", "BaseTilt", "gravity_columns"]


def _gravity(model: object, pm: pin.Model, q: np.ndarray, g: float) -> list[np.ndarray]:
    data = pm.createData()
    out = []
    for vec in (np.array([g, 0.0, 0.0]), np.array([0.0, g, 0.0])):
        pm.gravity = pin.Motion(vec, np.zeros(3))
        out.append(np.array([pin.computeGeneralizedGravity(pm, data, model.to_pin_q(x)) for x in q]))  # type: ignore[attr-defined]
    return out


def gravity_columns(ctx: EffectContext) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(G_x, G_y)`` split in the pendulum's static-moment part and the rest, each (N, 2) [N m] (cached).

    Returns:
        ``(Gx_pend, Gy_pend, Gx_rest, Gy_rest)``; ``G_x = Gx_pend + Gx_rest``.
    """
    if "base_tilt" in ctx.cache:
        return ctx.cache["base_tilt"]  # type: ignore[return-value]
    model = ctx.model
    g = float(np.linalg.norm(model.pin_model.gravity.linear))
    full = _gravity(model, pin.Model(model.pin_model), ctx.prepared.q, g)
    pm = pin.Model(model.pin_model)
    j = model.pend_joint_id
    inertia = pm.inertias[j]
    pm.inertias[j] = pin.Inertia(inertia.mass, np.zeros(3), inertia.inertia)  # the mass at the joint
    rest = _gravity(model, pm, ctx.prepared.q, g)
    out = (full[0] - rest[0], full[1] - rest[1], rest[0], rest[1])
    ctx.cache["base_tilt"] = out
    return out


class BaseTilt(Effect):
    """Base tilt; parameters ``tilt_x``, ``tilt_y`` [-] (horizontal components of the unit gravity direction)."""

    name = "base_tilt"
    summary = "gravity direction (tilt_x, tilt_y, -1) in the base frame"

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """Columns ``-G_x``, ``-G_y`` of the pendulum's static moment, then of the rest (interval means)."""
        m = ctx.prepared.interval_mean
        cols = [-m(c) for c in gravity_columns(ctx)]
        return Design.linear(cols, ("tilt_x", "tilt_y", "tilt_x_arm", "tilt_y_arm"))

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"tilt_x", "tilt_y", "tilt", "tilt_x_arm", "tilt_y_arm"}`` (``tilt`` the total angle [rad])."""
        tx, ty = float(coeffs[0]), float(coeffs[1])
        return {
            "tilt_x": tx,
            "tilt_y": ty,
            "tilt": float(np.arcsin(min(1.0, np.hypot(tx, ty)))),
            "tilt_x_arm": float(coeffs[2]),
            "tilt_y_arm": float(coeffs[3]),
        }

    def implausible(self, params: dict[str, float]) -> str | None:
        """A tilt above 0.3 rad is not a levelling error."""
        return None if params["tilt"] <= 0.3 else f"tilt {params['tilt']:.3g} rad above 0.3"

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """The arm angle."""
        return ctx.prepared.interval_mean(ctx.prepared.q[:, 0])

    def gravity_tilt(self, params: dict[str, float]) -> tuple[float, float]:
        """``(tilt_x, tilt_y)``."""
        return params["tilt_x"], params["tilt_y"]


EFFECT = BaseTilt()
