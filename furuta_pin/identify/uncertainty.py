"""Standard errors of the fitted effect parameters, as the report and ``effects.json`` give them.

The covariance itself is computed once, by the joint fit (:class:`.fit.FitResult`,
``coeff_cov`` and ``params_se``): the least-squares solution's covariance for the
residual filter's own correlation of an error whose density (white plus ``f^4``
quantisation) is read from the filtered training residual (docs/identification.md,
"Uncertainty"). A parameter that is a nonlinear function
of the coefficients gets the first-order (delta-method) error. Nonlinear settings (a
delay's whole samples, LuGre's Stribeck velocity) are searched, not regressed, and
have no standard error (``None``). A coefficient fitted at its bound (friction
``>= 0``) keeps the unconstrained error: its interval tells whether zero is plausible.
"""

from __future__ import annotations

import math

from furuta_pin.identify.fit import FitResult, Fitter

__all__ = ["standard_errors"]


def standard_errors(fitter: Fitter, fit: FitResult) -> list[dict[str, float | None]]:
    """Per active effect: each parameter's standard error (None for a searched setting).

    Args:
        fitter: the fitter that produced ``fit`` (kept for the callers' signature; the
            covariance is the fit's own).
        fit: the fitted model.
    """
    del fitter
    return [
        {name: (None if not math.isfinite(v) else float(v)) for name, v in se.items()} for se in fit.params_se
    ]
