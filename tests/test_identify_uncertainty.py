"""Standard errors of the identified parameters: calibrated, and used by the selection.

The logs: the textbook rig (1600 and 4000 counts/rev, 200 Hz), 6 s, the URDF off by
the standard parameter errors, viscous arm friction ``b = 3e-4`` and pendulum damping
``2e-5`` N m s/rad, a new excitation seed per log. The fit is the joint least squares
of :class:`furuta_pin.identify.fit.Fitter` with both effects given, so that only the
covariance is under test (``bench/identify.py --coverage`` runs the long version).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from furuta_pin import get_rig, load_model
from furuta_pin.identify.base_params import base_parameters
from furuta_pin.identify.effects import EffectContext, get_effect
from furuta_pin.identify.fit import Active, Fitter
from furuta_pin.identify.momentum import MomentumRegressor
from furuta_pin.identify.pipeline import IdentifyConfig, identify
from furuta_pin.identify.regression import RegressionConfig, prepare
from furuta_pin.identify.select import CONFIDENCE
from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec, generate

TRUE = {"viscous_arm": {"b": 3e-4}, "viscous_pendulum": {"b": 2e-5}}
LOGS = 24  # [-] seeded logs of the calibration test
SEED0 = 100  # first excitation seed (the effect tests use 0..5)


def _z_scores(n: int, seed0: int = SEED0, duration: float = 6.0) -> np.ndarray:
    """``(estimate - true) / standard error`` of both coefficients on ``n`` seeded logs."""
    rig = get_rig("hernandez_guzman")
    model = load_model(rig)
    reg = MomentumRegressor(model)
    bp = base_parameters(model, reg)
    z = []
    for seed in range(seed0, seed0 + n):
        spec = SyntheticSpec(duration=duration, effects=TRUE, param_errors=STANDARD_PARAM_ERRORS, seed=seed)
        prep = prepare(generate(spec), reg, RegressionConfig())
        ctx = EffectContext(prep, bp, reg, model, rig, prep.phi[:, :, bp.index])
        fit = Fitter(ctx).fit([Active(get_effect(name)) for name in TRUE])
        for a, p, se in zip(fit.active, fit.params, fit.params_se):
            z.append((p["b"] - TRUE[a.effect.name]["b"]) / se["b"])
    return np.asarray(z)


def test_standard_errors_calibrated() -> None:
    """Over 24 seeded logs the true value lies in the 95 % interval 85-100 % of the time, z's spread ~1.

    48 intervals at a true rate of 0.95 fall below 41 hits with probability 1 %; the
    spread of ``z`` within [0.7, 1.4] rules out intervals too wide by the factor 3 of
    the plain ``sigma^2 (A^T A)^-1`` (which covers 100 %).
    """
    z = _z_scores(LOGS)
    coverage = float(np.mean(np.abs(z) < stats.norm.ppf(0.975)))
    assert 0.85 <= coverage <= 1.0
    assert 0.7 <= float(np.std(z)) <= 1.4
    assert abs(float(np.mean(z))) < 0.5  # no bias beyond the standard errors


@pytest.fixture(scope="module")
def viscous_identification():  # type: ignore[no-untyped-def]
    """The identification of a 12 s log with viscous arm friction only (seed 0)."""
    rig = get_rig("hernandez_guzman")
    spec = SyntheticSpec(
        duration=12.0, effects={"viscous_arm": {"b": 3e-4}}, param_errors=STANDARD_PARAM_ERRORS
    )
    return identify(generate(spec), load_model(rig), rig, IdentifyConfig(simulate=False))


def test_selected_effects_exclude_zero(viscous_identification) -> None:  # type: ignore[no-untyped-def]
    """Every selected effect's coefficients have a 95 % region without zero; every candidate with zero in it is rejected."""
    ident = viscous_identification
    final = ident.final
    assert [a.effect.name for a in final.active] == ["viscous_arm"]
    for i, c in enumerate(final.coeffs):
        assert final.wald(i) >= stats.chi2.ppf(CONFIDENCE, c.size)
    se = final.params_se[0]["b"]
    assert final.params[0]["b"] == pytest.approx(3e-4, abs=3 * se)
    assert 0 < se < 0.05 * 3e-4
    rejected_for_zero = 0
    for steps in ident.selection.rounds:
        for st in steps:
            k = st.fit.coeffs[-1].size
            if k and st.fit.wald(len(st.fit.active) - 1) < stats.chi2.ppf(CONFIDENCE, k):
                assert st.rejected is not None and "confidence region includes zero" in st.rejected
                rejected_for_zero += 1
    assert rejected_for_zero >= 1  # the clean candidates (e.g. viscous_pendulum) are refused this way


def test_base_parameter_errors_exposed(viscous_identification) -> None:  # type: ignore[no-untyped-def]
    """Every base parameter carries a finite standard error >= 0, positive for all but the held combinations."""
    final = viscous_identification.final
    assert final.beta_se.shape == final.beta.shape
    assert np.all(np.isfinite(final.beta_se)) and np.all(final.beta_se >= 0)
    assert np.count_nonzero(final.beta_se > 0) >= final.beta.size - len(final.unidentified) - 1


def test_bench_coverage_command_runs(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``python bench/identify.py --coverage N`` (docs/identification.md) writes the coverage of N logs' intervals."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    bench = Path(__file__).resolve().parent.parent / "bench" / "identify.py"
    out = tmp_path / "cov.json"
    proc = subprocess.run(
        [sys.executable, str(bench), "--coverage", "2", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert result["logs"] == 2 and result["intervals"] == 4
    assert 0.0 <= result["coverage"] <= 1.0
    bad = subprocess.run(
        [sys.executable, str(bench), "--steps", "0,x"], capture_output=True, text=True, timeout=120
    )
    assert bad.returncode == 2 and "error:" in bad.stderr and "--steps" in bad.stderr
    assert "Traceback" not in bad.stderr
