"""The round trip's rest detector and standard errors, measured against the synthetic plant's own truth.

Two tables:

1. The rest detector (:func:`furuta_pin.identify.effects.base.stuck_intervals`) against
   the intervals where the simulated arm truly rests (true ``|dtheta_arm| < 5e-3`` rad/s
   at both ends; the plant's set-valued friction holds it to 1e-5..1e-3 rad/s), on the
   Coulomb and LuGre logs of ``bench/identify.py --table`` (12 s, seed 0) and the
   eight-effect logs of ``tests/test_identify_roundtrip.py`` (8 s, seeds 1 to 6):
   true rest intervals, flagged, true and false positives, missed, and the median true
   ``|dtheta_arm|`` of the false positives.
2. The round trip's ``z = (estimate - truth) / se`` per seed for the viscous arm, the spring
   and the torque gain, the worst ``|z|`` of the 11 checked parameters, the rest intervals
   flagged, the directions projected out, the arm's independent training samples they take as
   the standard errors count them (the share of ``tr K`` that ``tr(P K P)`` loses, of ``2 B T``)
   and as the F-test does (:meth:`furuta_pin.identify.fit.Fitter.reaction_dof`), under three rest sets: the
   detector's (the fit as it is), the plant's true rests (an oracle), and none.
   ``worst|z|s`` compares the torque-unit parameters with the truth divided by the true
   rig's pendulum gravity moment relative to the URDF's (``1.10 * 0.92 = 1.012`` for the
   standard errors): a torque gain fixes the inertia scale at the URDF's, so every torque
   comes back on that scale.

Run: ``PYTHONPATH=. python bench/roundtrip_causes.py`` (a few minutes on one core).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import test_identify_effects as cases  # noqa: E402
import test_identify_roundtrip as rt  # noqa: E402

import furuta_pin.identify.effects.base as base_module  # noqa: E402
from furuta_pin.identify import synthetic  # noqa: E402
from furuta_pin.identify.effects.base import stuck_intervals  # noqa: E402
from furuta_pin.identify.fit import Active, Fitter, kernel_trace  # noqa: E402
from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec  # noqa: E402

SHOWN = (("viscous_arm", "b"), ("arm_spring", "k"), ("torque_gain", "gain"))
TORQUE_UNITS = {"b", "tau_pos", "tau_neg", "gain", "k"}  # parameters that scale with the inertias
REST_RATE = 5e-3  # [rad/s] the true arm rate below which an interval's end is at rest
_TRUE: dict[str, np.ndarray] = {}


def _recording_run(run: Any) -> Any:
    def wrapped(self: Any, x0: np.ndarray) -> Any:
        log = run(self, x0)
        _TRUE["x"] = np.asarray(log.x)
        return log

    return wrapped


def true_rests() -> np.ndarray:
    """Intervals of the last generated log where the simulated arm rests (both ends below :data:`REST_RATE`)."""
    slow = np.abs(_TRUE["x"][:, 2]) < REST_RATE
    return np.flatnonzero(slow[1:] & slow[:-1])


def gravity_ratio() -> float:
    """True pendulum gravity moment over the URDF's under the standard parameter errors [-]."""
    e = STANDARD_PARAM_ERRORS
    return (1.0 + e["pend_mass"]) * (1.0 + e["pend_com"])


class _Prep:
    def __init__(self, log: Any) -> None:
        self.log = log
        self.n = log.t.size - 1


def detector_row(name: str, log: Any) -> str:
    """One line of table 1 for the last generated log."""
    n = log.t.size - 1
    truth = np.zeros(n, bool)
    truth[true_rests()] = True
    flag = np.zeros(n, bool)
    flag[stuck_intervals(_Prep(log))] = True  # type: ignore[arg-type]  # reads the log only
    fp = flag & ~truth
    v = np.abs(_TRUE["x"][:-1, 2])
    med = float(np.median(v[fp])) if fp.any() else 0.0
    return (
        f"{name:10s} true {truth.sum():4d}  flagged {flag.sum():4d}  TP {np.sum(flag & truth):4d}  "
        f"FP {fp.sum():4d}  FN {np.sum(~flag & truth):3d}  median FP |v| {med:.3f} rad/s"
    )


def fit_row(label: str, seed: int) -> str:
    """One line of table 2: the round trip of ``seed`` with the rest set of ``label``."""
    log_holder: dict[str, Any] = {}
    generate = rt.generate

    def recording(spec: SyntheticSpec) -> Any:
        log_holder["log"] = generate(spec)
        log_holder["rests"] = true_rests()
        return log_holder["log"]

    rt.generate = recording  # type: ignore[assignment]
    detector = base_module.stuck_intervals
    reaction = Fitter._reaction
    if label == "oracle":
        base_module.stuck_intervals = lambda prep: log_holder["rests"]  # type: ignore[assignment]
    if label == "none":
        Fitter._reaction = lambda self, active: None  # type: ignore[method-assign,assignment]
    try:
        _, _, ctx, final, se = rt._identify(rt.MECHANICAL, 8.0, seed=seed)
        fitter = Fitter(ctx)
        react = fitter._reaction([Active(a.effect, a.settings) for a in final.active])
        directions = 0 if react is None else fitter._reaction_basis(react, react.tobytes(), "train").shape[1]
        m = fitter._phi["train"].shape[0]
        kept = (
            1.0
            if react is None
            else fitter._rest_kernel(react, react.tobytes(), "train") / kernel_trace(fitter.kernel(), m)
        )
        counted = (1.0 - kept) * ctx.prepared.n_independent(m)
        f_counted = fitter.reaction_dof(final.active, "train")
    finally:
        rt.generate = generate  # type: ignore[assignment]
        base_module.stuck_intervals = detector  # type: ignore[assignment]
        Fitter._reaction = reaction  # type: ignore[method-assign]
    worst, worst_s, shown = 0.0, 0.0, []
    s_ratio = gravity_ratio()
    for a, p, s in zip(final.active, final.params, se):
        for key, truth in rt.MECHANICAL[a.effect.name].items():
            z = (p[key] - truth) / s[key]
            scaled = truth / s_ratio if key in TORQUE_UNITS else truth
            worst, worst_s = max(worst, abs(z)), max(worst_s, abs((p[key] - scaled) / s[key]))
            if (a.effect.name, key) in SHOWN:
                shown.append(f"{a.effect.name}.{key}={p[key]:.4g}+-{s[key]:.2g} (z {z:+.2f})")
    flagged = 0 if react is None else react.size
    return (
        f"{label:9s} seed {seed}  flagged {flagged:3d}  projected {directions:3d}  counted {counted:5.2f} "
        f"(F-test {f_counted:5.2f})  "
        f"worst|z| {worst:5.2f}  worst|z|s {worst_s:5.2f}  " + "  ".join(shown)
    )


def main(argv: list[str] | None = None) -> int:
    """Print both tables; returns 0."""
    del argv
    run = synthetic.Simulator.run
    synthetic.Simulator.run = _recording_run(run)  # type: ignore[method-assign]
    try:
        print("rest detector against the plant's true rests:")
        for name in ("coulomb_arm", "lugre_arm"):
            spec = SyntheticSpec(duration=12.0, effects=cases.CASES[name], param_errors=STANDARD_PARAM_ERRORS)
            print(detector_row(name, synthetic.generate(spec)), flush=True)
        for seed in range(1, 7):
            spec = SyntheticSpec(
                duration=8.0,
                effects=rt.MECHANICAL,
                seed=seed,
                substep=0.0025,
                param_errors=STANDARD_PARAM_ERRORS,
            )
            print(detector_row(f"round {seed}", synthetic.generate(spec)), flush=True)
        print("round trip (11 parameters; Bonferroni half-width 2.84):")
        for label in ("detector", "oracle", "none"):
            for seed in range(1, 7):
                print(fit_row(label, seed), flush=True)
    finally:
        synthetic.Simulator.run = run  # type: ignore[method-assign]
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
