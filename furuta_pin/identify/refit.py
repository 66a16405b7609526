"""Accepting the inertia refit on held-out data, like an effect.

Step 4 of the identification method (docs/identification.md) refits the base parameters because a parameter error
is not a missing effect. But a refit has ``nb`` free directions, fitted on the
training segment: on a log that barely excites the inertias (a short pulse, then
free motion) they absorb unmodelled effects and get *worse* on held-out data. So the
refit is tested on held-out data like the effects of :mod:`.select`: against the same
effects with the URDF's inertias, it is accepted only if the held-out RMS of
*neither* joint rises. The least squares weigh the joints by their torque, so a
refit can buy a large arm fall with a pendulum rise; the pendulum row carries the
gravity moment that fixes the inertia scale. Otherwise the URDF's inertias are kept
and the effects are selected again without the refit
(:func:`furuta_pin.identify.pipeline.identify`).

Why no significance test as for an effect: a parameter error is the default
explanation the method must try (step 4), not an addition, and with structure left
in the residual the F-test with ``k = nb`` directions is weak: on the synthetic
ripple log the refit lowers both joints' held-out residual (RSS -38 %) at p = 0.26,
and refusing it let a one-parameter ``torque_gain`` (p = 2.5e-4) stand in for the
same scale error. The F-test's p-value and the RSS fall are reported.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from furuta_pin.identify.fit import FitResult, Fitter, scale_was_held
from furuta_pin.identify.select import significance

__all__ = ["RefitCheck", "check_refit"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class RefitCheck:
    """The held-out test of the inertia refit.

    Attributes:
        accepted: the refit is kept.
        reason: why, in one sentence.
        rmse_with: held-out torque RMS (arm, pendulum) with the refit [N m].
        rmse_without: the same effects with the URDF's inertias [N m].
        p_value: the F-test's p-value [-].
        gain: relative fall of the held-out RSS [-].
        k: identified directions of the refit [-].
        scale_wanted: the inertia scale the refit wanted before its range was imposed [-].
        scale: the scale it was given [-].
    """

    accepted: bool
    reason: str
    rmse_with: tuple[float, float]  # [N m]
    rmse_without: tuple[float, float]  # [N m]
    p_value: float  # [-]
    gain: float  # [-]
    k: int  # [-]
    scale_wanted: float  # [-]
    scale: float  # [-]

    @property
    def scale_held(self) -> bool:
        """The refit wanted an inertia scale outside its range."""
        return scale_was_held(self.scale_wanted, self.scale)


def check_refit(refitted: Fitter, fixed: Fitter, fit: FitResult) -> RefitCheck:
    """Test ``fit`` (base parameters refitted) against its effects with the URDF's inertias."""
    base = fixed.fit(fit.active)
    k = max(len(fit.beta) - len(fit.unidentified), 1)
    f, p, gain = significance(refitted, base, fit, k)
    with_, without = fit.rmse_holdout(), base.rmse_holdout()
    worse = [name for name, a, b in zip(("arm", "pendulum"), with_, without) if a > b]
    change = ", ".join(f"{n} {b:.3g} -> {a:.3g} N m" for a, b, n in zip(with_, without, ("arm", "pendulum")))
    stats_ = f"held-out RSS {-gain:+.1%}, F-test p = {p:.2g} with k = {k}"
    if worse:
        reason = (
            f"the refit raises the held-out torque residual of the {' and '.join(worse)} ({change}; {stats_}): "
            "the URDF's inertias are kept"
        )
    else:
        reason = f"the refit lowers the held-out torque residual of both joints ({change}; {stats_})"
    accepted = not worse
    logger.info("inertia refit %s: %s", "accepted" if accepted else "rejected", reason)
    return RefitCheck(accepted, reason, with_, without, p, gain, k, fit.scale_wanted, fit.scale)
