"""Why the eight-effect round trip misses the viscous arm: the rest projection's rank and the standard errors.

Runs ``tests/test_identify_roundtrip.py``'s identification of its ``MECHANICAL`` log for
seeds 1 to 6 under four variants and prints, per seed, the viscous arm, spring and
torque-gain estimates with their ``z = (estimate - truth) / se`` and the worst ``|z|``
of the 11 checked parameters:

* ``rcond=1e-6``: the fit as it is (every direction of the filtered rest impulses down
  to a relative singular value of 1e-6 projected out);
* ``rcond=0.1``: only the directions above a tenth of the largest;
* ``noproj``: no rest reactions at all;
* ``n_ind``: the standard errors ``RSS / (n_ind - p) (A^T A)^-1`` in place of the
  Newey-West sandwich (``n_ind = 2 B T`` independent samples per joint).

Run: ``PYTHONPATH=. python bench/roundtrip_causes.py`` (about a minute on one core).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import test_identify_roundtrip as rt  # noqa: E402

import furuta_pin.identify.fit as fit_module  # noqa: E402
from furuta_pin.identify.effects.base import stuck_intervals  # noqa: E402

SHOWN = (("viscous_arm", "b"), ("arm_spring", "k"), ("torque_gain", "gain"))


def _independent_cov(A: np.ndarray, r: np.ndarray, ginv: np.ndarray, prep: object) -> np.ndarray:
    p = A.shape[1]
    if p == 0:
        return np.zeros((0, 0))
    n_ind = 2.0 * prep.n_independent(A.shape[0] // 2)  # type: ignore[attr-defined]
    out: np.ndarray = ginv * float(r @ r) / max(n_ind - p, 1.0)
    return out


def _row(label: str, seed: int) -> str:
    _, _, ctx, final, se = rt._identify(rt.MECHANICAL, 8.0, seed=seed)
    worst, shown = 0.0, []
    for a, p, s in zip(final.active, final.params, se):
        for key, truth in rt.MECHANICAL[a.effect.name].items():
            z = (p[key] - truth) / s[key]
            worst = max(worst, abs(z))
            if (a.effect.name, key) in SHOWN:
                shown.append(f"{a.effect.name}.{key}={p[key]:.4g}+-{s[key]:.2g} (z {z:+.2f})")
    react = stuck_intervals(ctx.prepared)
    return f"{label:10s} seed {seed}  flagged {react.size:3d}  worst|z| {worst:5.2f}  " + "  ".join(shown)


def main(argv: list[str] | None = None) -> int:
    """Print the table; returns 0."""
    del argv
    sandwich, reaction = fit_module._sandwich, fit_module.Fitter._reaction
    for label in ("rcond=1e-6", "rcond=0.1", "noproj", "n_ind"):
        fit_module.REACTION_RCOND = 0.1 if label == "rcond=0.1" else 1e-6
        fit_module._sandwich = _independent_cov if label == "n_ind" else sandwich
        fit_module.Fitter._reaction = (lambda self, active: None) if label == "noproj" else reaction  # type: ignore[method-assign]
        for seed in range(1, 7):
            print(_row(label, seed), flush=True)
    fit_module._sandwich, fit_module.Fitter._reaction = sandwich, reaction  # type: ignore[method-assign]
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
