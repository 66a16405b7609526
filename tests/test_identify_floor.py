"""The clean floor of the identification: the truth through the tool's own filtered equation.

A synthetic plant knows its true inertias; expressed in the URDF's base parameters
(:func:`furuta_pin.identify.base_params.represent`) they give the residual that no fit can go
below. docs/identification.md, "The clean floor, step by step", has the measurements
(``python bench/floor.py --seeds 0,1,2,3,4,5``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from furuta_pin import get_rig, load_model
from furuta_pin.errors import DataError
from furuta_pin.identify.base_params import base_parameters, represent
from furuta_pin.identify.data import MeasuredLog
from furuta_pin.identify.effects import EffectContext
from furuta_pin.identify.fit import Fitter
from furuta_pin.identify.momentum import MomentumRegressor
from furuta_pin.identify.regression import RegressionConfig, prepare, settle_intervals
from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec, generate, true_rig

RIG = get_rig("hernandez_guzman")
EXACT = (2**40, 2**40)  # [counts/rev] an encoder of 6e-12 rad: the angles as simulated


def _floor(spec: SyntheticSpec, config: RegressionConfig) -> tuple[float, float, float]:
    """The truth's training and held-out ``R``, and the fit's held-out ``R`` on the log of ``spec`` [N m]."""
    model = load_model(RIG)
    reg = MomentumRegressor(model)
    bp = base_parameters(model, reg)
    beta_t, misfit = represent(bp, model, load_model(true_rig(spec)))
    assert misfit < 1e-12
    prep = prepare(generate(spec), reg, config)
    fitter = Fitter(EffectContext(prep, bp, reg, model, RIG, prep.phi[:, :, bp.index]))
    out = []
    for seg in ("train", "holdout"):
        Ab, _, y = fitter._rows([], None, None, seg)
        r = (y - Ab @ (beta_t - bp.nominal)).reshape(-1, 2)
        out.append(float(np.hypot(*np.sqrt(np.mean(r**2, axis=0)))))
    return out[0], out[1], fitter.fit([]).combined_holdout()


@pytest.fixture(scope="module")
def seed3() -> SyntheticSpec:
    """The clean log of seed 3 (its first command is the torque limit, from rest)."""
    return SyntheticSpec(duration=12.0, param_errors=STANDARD_PARAM_ERRORS, seed=3)


def test_recording_start_leaves_no_transient(seed3: SyntheticSpec) -> None:
    """With exact angles the truth's training residual is the balance's own discretisation (< 3e-6 N m).

    Without the recording-end mask the smoother's padding at the log's start (a step of the
    torque limit from rest) leaves an impulse of up to 0.06 N m in the first intervals, which
    ``F`` carries past the 0.3 s edge: the truth's training ``R`` is then > 1e-5 N m.
    """
    spec = replace(seed3, counts_per_rev=EXACT)
    masked = _floor(spec, RegressionConfig())
    unmasked = _floor(spec, RegressionConfig(settle=False))
    assert masked[0] < 3e-6, masked
    assert unmasked[0] > 1e-5, unmasked  # the transient the mask removes is really there
    assert masked[2] < 3e-6, masked  # and the fit on exact angles reaches the same level


def test_fit_on_clean_log_close_to_truth(seed3: SyntheticSpec) -> None:
    """On the quantised clean log the fit's held-out ``R`` is within 25 % of the truth's (1.52x before the mask).

    The truth's held-out ``R`` is the floor of the equation itself, set by the arm encoder's
    quantisation through ``F``. On the readings as recorded it is 2.2e-5 N m here, within [1, 2]
    times the white-quantisation estimate ``Q`` of one count through the filter (1.72e-5 N m
    on this log). The reconstruction below one count (``RegressionConfig.dequantise``) takes
    it to 1.41e-5 N m, 0.64 of the readings' floor and below ``Q``: the readings' error is no
    longer the angles' error.
    """
    _, raw, raw_fit = _floor(seed3, RegressionConfig(dequantise=False))
    q = 1.72e-5  # [N m] bench/identify.py quantisation_floor on this log
    assert q <= raw <= 2 * q, raw
    assert raw_fit <= 1.25 * raw, (raw_fit, raw)
    _, hold, fit = _floor(seed3, RegressionConfig(dequantise=True))
    assert fit <= 1.25 * hold, (fit, hold)
    assert hold <= 0.75 * raw, (hold, raw)


def test_settled_mask_covers_each_recording_end() -> None:
    """The mask zeroes ``settle_intervals`` intervals at both ends of every recording, and nothing else."""
    spec = SyntheticSpec(duration=6.0, seed=1)
    log = generate(spec)
    n = log.n
    seg = np.zeros(n, dtype=int)
    seg[n // 2 :] = 1
    two = MeasuredLog(t=log.t, theta_arm=log.theta_arm, theta_pend=log.theta_pend, tau=log.tau, segment=seg)
    cfg = RegressionConfig(holdout=0.5)
    prep = prepare(two, MomentumRegressor(load_model(RIG)), cfg)
    s = settle_intervals(cfg, log.ts)
    assert s == 10  # one period of the 25 Hz smoother at 200 Hz (8 intervals) and the stencil's 2
    zero = set(np.flatnonzero(prep.settled == 0).tolist())
    a, b = n // 2, n  # second recording: samples [a, b), intervals a .. b - 2
    expected = (
        set(range(s)) | set(range(a - 1 - s, a - 1)) | set(range(a, a + s)) | set(range(b - 1 - s, b - 1))
    )
    assert zero == expected


def test_start_offset_is_another_quantisation_draw() -> None:
    """``SyntheticSpec.start`` shifts the encoders' cells against one excitation's path (bench ``--draws``).

    The encoders are incremental, zeroed at the start pose (``plant.sensors``): the first readings
    are the start angles plus the centring half count. The arm's PD pulls the arm back to its
    reference, so with exact angles the moved arm's path is the unshifted one within 0.05 counts
    after 2 s, while its cells stay shifted by the start's 0.7 count.
    """
    da, dp = 2 * np.pi / RIG.counts_per_rev[0], 2 * np.pi / RIG.counts_per_rev[1]  # [rad] one count
    log = generate(SyntheticSpec(duration=1.0, start=(0.7 * da, 0.4 * dp)))
    assert log.theta_arm[0] == pytest.approx(1.2 * da, abs=1e-12)
    assert log.theta_pend[0] == pytest.approx(np.pi + 0.9 * dp, abs=1e-12)
    base = generate(SyntheticSpec(duration=4.0, counts_per_rev=EXACT))
    moved = generate(SyntheticSpec(duration=4.0, counts_per_rev=EXACT, start=(0.7 * da, 0.4 * dp)))
    assert moved.theta_arm[0] - base.theta_arm[0] == pytest.approx(0.7 * da, abs=1e-9)
    late = base.t >= 2.0
    assert np.abs(moved.theta_arm[late] - base.theta_arm[late]).max() < 0.05 * da
    with pytest.raises(DataError, match="'start'"):
        SyntheticSpec(start=(0.0, float("nan")))
