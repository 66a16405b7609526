"""The speed-gradient law's rate-lag compensation (controllers/swingup_speed_gradient.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_pin.controllers.kernel import N_MEM
from furuta_pin.controllers.lumped import pinocchio_terms
from furuta_pin.controllers.swingup_speed_gradient import SpeedGradientSwingUp, advanced_rates
from furuta_pin.model.dynamics import load_model
from furuta_pin.model.integrate import rk4_step
from furuta_pin.sim.scenario import Scenario, run_scenario


def _rate_errors(model: object, ts: float, tau: float) -> tuple[float, float]:
    """Largest error of the backward-difference rate, raw and advanced by ts/2, against the exact rate."""

    def f(s: np.ndarray) -> np.ndarray:
        acc = model.aba(s[:2], s[2:], np.array((tau, 0.0)))  # type: ignore[attr-defined]
        return np.concatenate((s[2:], acc))

    s = np.array((0.0, 2.0, 1.5, -3.0))
    sub = 20
    prev = s.copy()
    raw, adv = 0.0, 0.0
    for _ in range(round(0.2 / ts)):  # the same 0.2 s at every ts
        for _ in range(sub):
            s = rk4_step(f, s, ts / sub)
        v = (s[:2] - prev[:2]) / ts
        m11, m12, m22, h1, h2 = pinocchio_terms(model, np.concatenate((s[:2], v)))[:5]  # type: ignore[arg-type]
        mem = np.zeros(N_MEM + 2)
        mem[N_MEM], mem[N_MEM + 1] = tau, 0.0
        va, vp = advanced_rates(mem, ts, ts / 2.0, m11, m12, m22, h1, h2, float(v[0]), float(v[1]))
        raw = max(raw, float(np.abs(v - s[2:]).max()))
        adv = max(adv, float(np.abs(np.array((va, vp)) - s[2:]).max()))
        prev = s.copy()
    return raw, adv


def test_advanced_rate_is_second_order():
    """A backward difference advanced by ts/2 along the model is the exact rate to O(ts^2).

    On kasahara under a constant torque, against an RK4 trajectory (20 substeps): the raw
    backward difference errs by O(ts) (halving ts halves it, ratio 2 within 15 %), the advanced
    one by O(ts^2) (ratio 4 within 25 %) and is at least 10 times smaller at 5 ms.
    """
    model = load_model("kasahara")
    raw5, adv5 = _rate_errors(model, 0.005, 0.01)
    raw25, adv25 = _rate_errors(model, 0.0025, 0.01)
    assert raw5 / raw25 == pytest.approx(2.0, rel=0.15)
    assert adv5 / adv25 == pytest.approx(4.0, rel=0.25)
    assert adv5 < raw5 / 10.0


def test_no_lag_is_acosta_law():
    """With rate_lag = 0 the torque is (3.1) on the measured state, also after a first sample."""
    model = load_model("kasahara")
    law = SpeedGradientSwingUp.scaled(model, k=3.0, momentum_weight=0.4, u_max=0.05)
    x = np.array((0.3, 2.5, 1.0, -4.0))
    law(0.0, x)
    E, p2 = pinocchio_terms(model, x)[5:7]
    s = law.gamma1**2 * (E - law.e_target) * x[2] + law.gamma2**2 * p2
    assert law(0.005, x) == pytest.approx(max(-0.05, min(0.05, -law.k * s)), rel=1e-12)


def test_kasahara_speed_gradient_catches():
    """`sim --rig kasahara --controller speed_gradient` (encoders, 5 ms backward rates) catches and balances.

    Uncompensated, the law's energy stalls near -0.67 m1 g l1 and it is never caught in 15 s;
    the compiled kernel and the per-sample law agree on the catch time to 1e-9 s.
    """
    runs = [
        run_scenario(Scenario(rig="kasahara", controller="speed_gradient", engine=e))
        for e in ("compiled", "step")
    ]
    for res in runs:
        assert res.caught and res.balanced
        assert res.t_catch is not None and res.t_catch < 15.0
    assert runs[0].t_catch == pytest.approx(runs[1].t_catch, abs=1e-9)
    assert math.isfinite(runs[0].log.x[-1, 1])
