"""Tracing a position-periodic torque: its phase, the folded printing, and the harmonic candidate's pair fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_pin import get_rig
from furuta_pin.identify.candidate import (
    PHASE_DECIMALS,
    CandidateEffect,
    Expression,
    fold_linear,
    harmonic_form,
)
from furuta_pin.identify.effects.base import SimContext
from furuta_pin.identify.pipeline import IdentifyConfig, identify
from furuta_pin.identify.synthetic import SyntheticSpec, generate
from furuta_pin.identify.trace import Traced, _joined, _share_p_value, _Term
from furuta_pin.model.dynamics import FurutaModel

LOG_SECONDS = 8.0  # [s]
SEED = 3
AMPLITUDE, PERIODS, PHASE = 1.5e-3, 12, 0.4  # [N m], [-], [rad]: the planted ripple
PLANTED = f"arm: {AMPLITUDE}*sin({PERIODS}*theta_arm + {PHASE})"
Z = 3.0  # [-] standard errors allowed between a traced value and the planted one


@pytest.mark.parametrize(
    ("k", "phase", "text"),
    [
        (1, -3.097, "theta_arm - 3.097"),
        (1, 0.4, "theta_arm + 0.4"),
        (12, 0.4, "12*theta_arm + 0.4"),
        (-1, 0.25, "-theta_arm + 0.25"),
        (6, 0.0, "6*theta_arm"),
        (2.5, -1e-9, "2.5*theta_arm"),
    ],
)
def test_fold_linear(k: float, phase: float, text: str) -> None:
    """``k*x + phase`` is printed folded: no ``1*``, a negative phase as ``- |phase|``, no ``+ 0``.

    Printed to :data:`PHASE_DECIMALS`; with every digit (the simulated form) it evaluates to ``k x + phase``
    exactly.
    """
    assert fold_linear(k, "theta_arm", phase, PHASE_DECIMALS) == text
    x = np.array([-2.0, 0.3, 5.0])
    exact = Expression(fold_linear(k, "theta_arm", phase))(theta_arm=x)
    np.testing.assert_array_equal(exact, k * x + phase)


def test_joined_expression_folds_negative_ratios() -> None:
    """A second term with a negative coefficient ratio is written ``- r*(...)``, never ``+ -r*(...)``."""
    terms = [_Term("sin(theta_arm - 3.097)", 2e-3, 1e-5, -3.097, 0.01), _Term("dtheta_arm", -1e-3, 1e-5)]
    text = _joined(terms)
    assert text == "sin(theta_arm - 3.097) - 0.5*(dtheta_arm)"
    assert "+ -" not in text and "1*" not in text
    # the folded expression evaluates to the unfolded one (the ratio -0.5 of the coefficients)
    x = np.linspace(-3.0, 3.0, 7)
    w = np.linspace(-1.0, 2.0, 7)
    want = np.sin(x - 3.097) - 0.5 * w
    np.testing.assert_allclose(Expression(text)(theta_arm=x, dtheta_arm=w), want, rtol=0, atol=1e-15)
    traced = Traced("arm", "cross", text, (2e-3, -1e-3), ("a", "b"), 0.9, f"arm: {text}")
    assert traced.text() == "arm: 0.002 sin(theta_arm - 3.097) - 0.5*(dtheta_arm) N m explains 90 %"


@pytest.mark.parametrize(
    ("text", "function", "k", "symbol", "phase"),
    [
        ("sin(12*theta_arm + 0.4)", "sin", 12.0, "theta_arm", 0.4),
        ("1.5e-3*sin(12*theta_arm + 0.4)", "sin", 12.0, "theta_arm", 0.4),
        ("cos(theta_pend - 1)", "cos", 1.0, "theta_pend", -1.0),
        ("sin(1*theta_arm + -3.097)", "sin", 1.0, "theta_arm", -3.097),
        ("cos(0.5 + 3*theta_arm)*2", "cos", 3.0, "theta_arm", 0.5),
        ("sin(theta_arm*24)", "sin", 24.0, "theta_arm", 0.0),
    ],
)
def test_harmonic_form_recognised(text: str, function: str, k: float, symbol: str, phase: float) -> None:
    """A scaled ``sin|cos(k*x + phi)`` in any order of its terms is recognised with its k, symbol and phase."""
    h = harmonic_form(Expression(text))
    assert h is not None
    assert (h.function, h.k, h.symbol) == (function, k, symbol)
    assert h.phase == pytest.approx(phase, abs=1e-15)


@pytest.mark.parametrize(
    "text", ["sin(theta_arm) + 1", "sin(dtheta_arm**2)", "dtheta_arm*abs(dtheta_arm)", "sin(theta_arm*t)"]
)
def test_non_harmonic_keeps_one_coefficient(text: str) -> None:
    """An expression that is not a single harmonic of one symbol keeps its one coefficient ``c``."""
    assert harmonic_form(Expression(text)) is None
    assert CandidateEffect(text).params(np.array([0.3]), {}) == {"c": 0.3}


@pytest.mark.parametrize("function", ["sin", "cos"])
def test_pair_parameters_reproduce_the_pair(function: str) -> None:
    """The amplitude and phase from ``(a, b)`` give ``c f(k x + phase) = a sin(k x) + b cos(k x)`` (to 1e-15).

    The simulation component of the fitted candidate is checked against the pair at random arm angles, so the
    saved and simulated torque is the one fitted.
    """
    rng = np.random.default_rng(0)
    effect = CandidateEffect(f"arm: {function}(7*theta_arm + 2.9)")
    model = FurutaModel.from_rig(get_rig("hernandez_guzman"))
    for a, b in rng.normal(scale=1e-3, size=(5, 2)):
        params = effect.params(np.array([a, b]), {})
        assert params["c"] == pytest.approx(math.hypot(a, b), rel=1e-15)
        assert -math.pi < params["phase"] <= math.pi
        comp = effect.component(params, SimContext(model=model, tau=np.zeros(1), ts=0.005))
        for x in rng.uniform(-10.0, 10.0, size=5):
            want = a * math.sin(7 * x) + b * math.cos(7 * x)
            got = comp.forces(np.array([x, 0.1, 0.0, 0.0]), np.zeros(0), 0.0)
            assert got[0] == pytest.approx(want, abs=1e-15) and got[1] == 0.0


@pytest.fixture(scope="module")
def planted() -> tuple[object, object, float]:
    """The 8 s log of seed 3 with the planted ripple, its identification, and its clean twin's held-out arm floor."""
    rig = get_rig("hernandez_guzman")
    cfg = IdentifyConfig(simulate=False)
    clean = generate(SyntheticSpec(duration=LOG_SECONDS, seed=SEED))
    floor = identify(clean, FurutaModel.from_rig(rig), rig, cfg).final.rmse_holdout()[0]
    log = generate(SyntheticSpec(duration=LOG_SECONDS, seed=SEED, outside=(PLANTED,)))
    return log, identify(log, FurutaModel.from_rig(rig), rig, cfg), floor


def test_planted_ripple_traced_with_its_phase(planted: tuple[object, object, float]) -> None:
    """``1.5e-3 sin(12 theta_arm + 0.4)`` is traced as a 12-period arm-angle term, phase and amplitude within 3 se.

    The standard errors are the tracer's own (the filtered-noise covariance of its least squares, through
    the gradients of amplitude and phase); they must also be small enough to mean something
    (phase se below 0.05 rad, amplitude se below 5 % of the amplitude).
    """
    _, ident, _ = planted
    assert ident.unexplained
    best = ident.traced[0]
    assert (best.joint, best.family) == ("arm", "arm_angle")
    assert best.expression.startswith(f"sin({PERIODS}*theta_arm ")
    assert "+ -" not in best.expression
    se_phase, se_amp = best.phase_stderr[0], best.stderr[0]
    assert 0 < se_phase < 0.05 and 0 < se_amp < 0.05 * AMPLITUDE
    assert abs(best.phases[0] - PHASE) <= Z * se_phase
    assert abs(best.coefficients[0] - AMPLITUDE) <= Z * se_amp
    assert best.share >= 0.9


def test_traced_candidate_reaches_the_floor(planted: tuple[object, object, float]) -> None:
    """The traced expression as ``--candidate`` is fitted as its sine-cosine pair: held-out arm error <= 2x floor.

    The pair makes the fitted phase independent of the phase the text carries: it is the planted 0.4
    within 3 of its standard errors (the fit's sandwich), and the residual is no longer flagged.
    """
    log, ident, floor = planted
    rig = get_rig("hernandez_guzman")
    cand = ident.traced[0].candidate
    again = identify(log, FurutaModel.from_rig(rig), rig, IdentifyConfig(simulate=False, candidates=(cand,)))
    assert [a.effect.name for a in again.final.active] == [f"candidate[{cand}]"]
    params, se = again.final.params[0], again.final.params_se[0]
    assert abs(params["phase"] - PHASE) <= Z * se["phase"]
    assert abs(params["c"] - AMPLITUDE) <= Z * se["c"]
    assert not again.unexplained
    assert again.final.rmse_holdout()[0] <= 2.0 * floor


@pytest.mark.parametrize(("share", "n"), [(0.35, 13.5), (0.6, 8.0), (0.05, 40.0), (0.93, 13.5)])
def test_share_p_value_is_the_correlation_t_test(share: float, n: float) -> None:
    """With one coefficient the share's F-test equals the two-sided t-test of a correlation ``r^2 = share``.

    ``t = r sqrt(n - 1) / sqrt(1 - r^2)`` on ``n - 1`` degrees of freedom (scipy's t distribution, not its F).
    """
    from scipy import stats

    t = math.sqrt(share) * math.sqrt(n - 1) / math.sqrt(1 - share)
    assert _share_p_value(share, 1, n) == pytest.approx(2 * stats.t.sf(t, n - 1), rel=1e-9)
    assert _share_p_value(0.0, 1, n) == 1.0 and _share_p_value(1.0, 1, n) == 0.0


def test_a_further_term_must_lower_the_held_out_residual() -> None:
    """A traced term that fits only the training segment is dropped: the drag is traced as its law alone.

    Reference: the planted torque ``-2e-3 w |w|`` (w the arm's rate) on the table's seed-2 excitation,
    the URDF off by the standard errors, readings dequantised. Before the held-out check the greedy second
    term, a Stribeck bump ``tanh(w/0.02) exp(-(w/0.05)^2)`` that passed the training F-test, was
    appended with a fixed ratio, and the traced ``--candidate`` left 38.8 times the clean floor. The traced
    coefficient must be the planted one within :data:`Z` standard errors and 10 %.
    """
    from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS

    rig = get_rig("hernandez_guzman")
    spec = SyntheticSpec(
        duration=12.0,
        seed=2,
        param_errors=STANDARD_PARAM_ERRORS,
        outside=("arm: -2e-3*dtheta_arm*abs(dtheta_arm)",),
    )
    ident = identify(generate(spec), FurutaModel.from_rig(rig), rig, IdentifyConfig(simulate=False))
    best = ident.traced[0]
    assert (best.joint, best.family) == ("arm", "rate")
    assert best.terms == ("dtheta_arm*abs(dtheta_arm)",)
    assert abs(best.coefficients[0] + 2e-3) <= Z * best.stderr[0]
    assert best.coefficients[0] == pytest.approx(-2e-3, rel=0.1)
