"""``coulomb_arm``: asymmetric Coulomb friction on the arm, the sliding branch of the plant's law.

The law is the plant's set-valued Coulomb friction
(:class:`furuta_pin.model.friction.CoulombViscous`, composed by
:class:`furuta_pin.plant.friction.ArmFriction`): while the arm slides its torque is
``-tau_c sgn(v)`` with ``tau_c = tau_pos`` for ``v > 0`` and ``tau_neg`` for ``v < 0`` (the (+)
and (-) levels of Acosta Table 2); while it sticks, the torque is whatever holds it, up to
the breakaway level. In simulation the effect *is* that component, merged with
:mod:`.viscous_arm`'s ``sigma2`` into one ``CoulombViscous`` (:func:`.base.compose_components`).

Regression column. The two columns are that law's sliding branch,
``CoulombViscous(tau_c=(1, 0)).torque(v, eps)`` and ``CoulombViscous(tau_c=(0, 1)).torque(v, eps)``
(negated), evaluated with the regularised sign of
:func:`furuta_pin.model.friction.sliding_sign`, ``tanh(v / eps)`` with :data:`EPS` = 0.02 rad/s,
on the rate of the dequantised, smoothed angles (``Prepared.v``, the rate the rigid-body
columns use): its zero lies closer to the true reversal than that of the readings' rate
smoothed at ``friction_cutoff`` (median 1.6 to 2.2 ms against 2.2 to 4.6 ms, seeds 0, 2, 5).
The regularisation is for the fit's numerics only: the velocity is measured from
quantised angles and is uncertain to a few hundredths of a rad/s near a reversal, where
``sgn`` of the measurement would flip the column on noise. Outside ``|v| < 2 eps`` the
column and the exact sign differ by less than ``2 exp(-4) = 4 %`` of the level, and the
fitted levels are the plant's ``tau_c`` (the round-trip test identifies a log simulated with
the set-valued law and finds them back).

Sticking. While the arm sticks, the friction is set-valued: its torque is the reaction of
``dtheta_arm = 0``, not a function of the measured velocity. In those intervals the arm's
torque is the reaction, on the training and the held-out segment alike
(:meth:`furuta_pin.identify.fit.Fitter._rows`); the reaction is not a parameter of the
effect. The intervals (:func:`.base.reaction_set`) are the reading's rests
(:func:`.base.stuck_intervals`) and the stops the fitted levels themselves predict at the
reversals (:func:`.base.law_stops`, the band ``[-tau_neg, tau_pos]``), found by the
selection's fixed point (:func:`furuta_pin.identify.select.fit_effect`), and the interval of
each reversal (:func:`.base.reversal_intervals`): the sign flips somewhere inside it, at an
instant the measurement fixes only to a few ms, so its mean friction is set-valued too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from furuta_pin.identify.effects.base import (
    Design,
    Effect,
    EffectContext,
    Tie,
    reaction_set,
    reversal_intervals,
)
from furuta_pin.model.friction import CoulombViscous

__all__ = ["EFFECT", "EPS", "CoulombArm"]

EPS = 0.02  # [rad/s] regularisation velocity of the sliding sign in the regression column

_UNIT_POS = CoulombViscous(tau_c=(1.0, 0.0))
_UNIT_NEG = CoulombViscous(tau_c=(0.0, 1.0))


class CoulombArm(Effect):
    """Asymmetric Coulomb friction; parameters ``tau_pos``, ``tau_neg`` [N m] >= 0."""

    name = "coulomb_arm"
    summary = "e_arm = -tau_c sgn(v) while sliding (tau_pos for v > 0, tau_neg for v < 0), set-valued at rest"
    arm_level = True

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """Two columns: the law's sliding torque per unit (+) and (-) level, sign regularised by :data:`EPS`."""
        v = ctx.prepared.v[:, 0]
        m = ctx.prepared.interval_mean
        pos = ctx.arm(-m(np.asarray(_UNIT_POS.torque(v, EPS))))
        neg = ctx.arm(-m(np.asarray(_UNIT_NEG.torque(v, EPS))))
        return Design.linear([pos, neg], ("tau_pos", "tau_neg"), lower=[0.0, 0.0])

    def tie(self, others: Sequence[Effect]) -> Tie | None:
        """Equal levels beside a constant arm torque (:attr:`Effect.constant_arm`, the spring's ``k theta_rest``).

        The asymmetric law is the symmetric one at the mean level ``(tau_pos + tau_neg) / 2``
        plus the constant torque ``-(tau_pos - tau_neg) / 2``, in every regime: while sliding
        by its two levels, and at rest because the static band ``[-tau_neg, tau_pos]`` of the
        drive is the symmetric band shifted by the same constant. No log can tell the
        asymmetry from the constant (the plant's step of both laws:
        ``tests/test_identify_roundtrip.py::test_coulomb_asymmetry_is_a_constant_torque``), so
        the levels are fitted equal and the constant is the other effect's.
        """
        holder = next((o for o in others if o.constant_arm), None)
        if holder is None:
            return None
        return Tie(
            share=(0, 0),
            combination=f"coulomb_arm (tau_pos - tau_neg) / 2 x {holder.name}'s constant arm torque",
            resolution="one constant arm torque in every regime; the Coulomb levels are fitted equal and "
            f"the constant is {holder.name}'s",
        )

    def reaction_intervals(self, ctx: EffectContext) -> np.ndarray:
        """Where the arm sticks or crawls, and the interval of each reversal."""
        return np.union1d(reaction_set(ctx, self.name), reversal_intervals(ctx.prepared))

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"tau_pos", "tau_neg"}`` [N m]."""
        return {"tau_pos": float(coeffs[0]), "tau_neg": float(coeffs[1])}

    def arm_friction(self, params: dict[str, float]) -> dict[str, object] | None:
        """The Coulomb levels of the arm's one friction law."""
        tau = (max(params["tau_pos"], 0.0), max(params["tau_neg"], 0.0))
        return {"tau_c": tau} if tau != (0.0, 0.0) else None


EFFECT = CoulombArm()
