"""Work budgets: a run's size is checked before anything is allocated or integrated.

A command computes the figure its inputs imply (integration steps = samples x
substeps, frames of a view, rows after resampling) and calls :func:`require_within`
before any work, so that ``--duration 1e9`` or ``--substep 1e-12`` is refused in
microseconds with the figure and the way to raise the limit, instead of running for
days or asking for terabytes.
"""

from __future__ import annotations

import math

from furuta_pin.errors import FurutaError

__all__ = ["MAX_FRAMES", "MAX_ROWS", "MAX_STEPS", "BudgetError", "require_within"]

MAX_STEPS = 50_000_000  # [-] integration steps of one run (about 10 min of the Python path)
MAX_FRAMES = 100_000  # [-] frames of a view (an hour at 30 fps)
MAX_ROWS = 20_000_000  # [-] rows of one log (about 1.6 GB of float columns)


class BudgetError(FurutaError, ValueError):
    """A requested run is larger than its work budget."""


def require_within(what: str, figure: float, limit: float, lift: str) -> int:
    """Return ``figure`` as an int, or raise :class:`BudgetError` if it is above ``limit``.

    Args:
        what: what is counted, with how it follows from the inputs, e.g.
            ``"1e9 s / 0.01 s = 1e11 samples x 10 substeps"``'s ``"integration steps"``.
        figure: the count the run needs (may be ``inf`` or NaN: refused).
        limit: the largest count allowed.
        lift: how to raise the limit (a command line's flag, a library's argument).

    Raises:
        BudgetError: ``figure`` is not finite or exceeds ``limit``.
    """
    if not math.isfinite(figure) or figure > limit:
        shown = f"{figure:.4g}" if math.isfinite(figure) else str(figure)
        raise BudgetError(
            f"the run needs {shown} {what}, over the limit of {limit:.4g}; raise it with {lift}"
        )
    return int(figure)
