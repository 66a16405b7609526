"""The held-out sample counts of the selection's tests (furuta_pin.identify.select, Fitter.projected_samples)."""

from __future__ import annotations

import numpy as np
from scipy import signal

from furuta_pin import get_rig, load_model
from furuta_pin.identify.fit import Active, Fitter
from furuta_pin.identify.pipeline import effect_context
from furuta_pin.identify.select import _Reactions
from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec, generate


def _fitter() -> Fitter:
    rig = get_rig("hernandez_guzman")
    log = generate(SyntheticSpec(duration=8.0, effects={}, param_errors=STANDARD_PARAM_ERRORS, seed=1))
    return Fitter(effect_context(log, load_model(rig), rig))


def test_projected_samples_without_reactions_is_the_kernels_count() -> None:
    """Without reactions the noise-share count is near the white-quantisation kernel's, ``2 T (int |H|^4)^2 / int |H|^8``.

    Reference: that closed form from the residual filter's frequency response, per joint. The
    count uses the density mix read from the residual, not pure quantisation: on this clean log
    it is 4.7 % below the closed form (measured 2026-12-17); asserted within 10 %.
    """
    fitter = _fitter()
    fit = fitter.fit([])
    prep = fitter.ctx.prepared
    f, h = signal.sosfreqz(prep.sos, worN=1 << 15, fs=1.0 / prep.ts)
    h2 = np.abs(h) ** 2
    m = fit.residual_holdout.shape[0]
    per_joint = 2.0 * m * prep.ts * np.trapezoid(h2**2, f) ** 2 / np.trapezoid(h2**4, f)
    assert abs(fitter.projected_samples(fit) / (2.0 * per_joint) - 1.0) < 0.10


def test_a_long_rest_removes_its_bandwidth_and_an_isolated_interval_little() -> None:
    """A free rest of 1 s takes about ``2 B`` samples per second; an isolated reaction interval far less than one.

    Reference: a band-limited noise of bandwidth ``B`` holds ``2 B T`` independent samples in ``T``
    seconds (measured: 1.11 times it; asserted within 25 %). A single filtered impulse carries a small
    share of the filtered noise (measured: 0.05 sample each for four intervals 0.4 s apart), which is
    why the selection's first test, counting at least one sample per reaction run
    (``Fitter.reaction_dof``), is conservative, and why the law-against-reactions test counts the share.
    """
    fitter = _fitter()
    prep = fitter.ctx.prepared
    kept = prep.kept("holdout")
    base = fitter.projected_samples(fitter.fit([]))
    run = kept[100:300]  # one rest of 1 s
    long = base - fitter.projected_samples(fitter.fit([Active(_Reactions(run), {})]))
    per_bandwidth = 2.0 * prep.noise_bandwidth * run.size * prep.ts
    assert 0.75 * per_bandwidth < long < 1.25 * per_bandwidth, (long, per_bandwidth)
    spaced = kept[40:-40:80]  # intervals 0.4 s apart, beyond the filter's reach of each other
    isolated = base - fitter.projected_samples(fitter.fit([Active(_Reactions(spaced), {})]))
    assert 0.0 < isolated < 0.25 * spaced.size, (isolated, spaced.size)
