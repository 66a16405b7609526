"""Angles below one encoder count (furuta_pin.identify.dequantise) against the exact angle they quantise.

The reference is an analytic arm motion (sines of the synthetic excitation's reference and
dither frequencies, 1.2 to 1.5 counts per sample median at 1600 counts and 200 Hz) and its
floor-quantised, centred readings: the reconstruction's error is measured against the exact
angle. docs/identification.md, "The clean floor, step by step", has the floors it gives.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from furuta_pin.identify.dequantise import count_step, dequantise

TS = 0.005  # [s]
DELTA = 2 * np.pi / 1600  # [rad] the arm encoder's count
SNAP = 3.6e4  # [rad/s^4] RegressionConfig().snap of the arm
_F = np.array([0.07, 0.19, 0.43, 0.9, 1.7, 3.9, 7.1])  # [Hz]
_A = np.array([1.25, 0.75, 0.44, 0.25, 0.02, 0.005, 0.002])  # [rad]


def _motion(seed: int, n: int = 2400) -> tuple[np.ndarray, np.ndarray]:
    """The exact angle and its centred 1600-count readings [rad]."""
    t = np.arange(n) * TS
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, _F.size)
    x = np.sum(_A[:, None] * np.sin(2 * np.pi * _F[:, None] * t + phase[:, None]), axis=0)
    return x, DELTA * np.floor(x / DELTA) + DELTA / 2


def _dwells(r: np.ndarray, run: int = 3) -> np.ndarray:
    """Samples inside runs of at least ``run`` equal readings."""
    change = np.flatnonzero(np.diff(r) != 0) + 1
    starts, ends = np.concatenate(([0], change)), np.concatenate((change, [r.size]))
    out = np.zeros(r.size, dtype=bool)
    for a, b in zip(starts, ends):
        if b - a >= run:
            out[a:b] = True
    return out


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e**2)))


def test_count_step_found_only_on_a_lattice() -> None:
    """The step of 1600-count readings is found to 1e-12; off-lattice angles give None."""
    x, r = _motion(0)
    step = count_step(r)
    assert step is not None and abs(step - DELTA) < 1e-12 * DELTA
    assert count_step(r + 1.3) is not None  # an offset keeps the lattice
    assert count_step(x) is None  # a continuous angle
    noisy = r + np.random.default_rng(1).normal(0, 0.01 * DELTA, r.size)  # noise after the count
    assert count_step(noisy) is None
    assert count_step(np.repeat(r[:5], 10)) is None  # too few levels to call it a lattice
    assert np.array_equal(dequantise(x, TS, SNAP), x)  # nothing to reconstruct: unchanged


@pytest.mark.parametrize("seed", range(6))
def test_reconstruction_beats_the_readings(seed: int) -> None:
    """Inside every cell; error below the readings' by measured factors, overall, in the dwells and below 2.5 Hz.

    Measured over these six motions: RMS error 0.29 count -> 0.063 to 0.078 (ratio <= 0.27);
    inside runs of >= 3 equal readings 0.29 to 0.31 -> 0.052 to 0.103 count (<= 0.34); the
    error low-passed at 2.5 Hz (the residual filter's corner), 0.63 to 0.70 of the readings'.
    """
    x, r = _motion(seed)
    z = dequantise(r, TS, SNAP)
    assert np.max(np.abs(z - r)) <= DELTA / 2 * (1 + 1e-9)
    er, ez = r - x, z - x
    assert 0.27 * DELTA < _rms(er) < 0.31 * DELTA  # the readings' error is the uniform one
    assert _rms(ez) < 0.35 * _rms(er)
    dwell = _dwells(r)
    assert dwell.sum() > 100
    assert _rms(ez[dwell]) < 0.5 * _rms(er[dwell])
    sos = signal.butter(4, 2.5, fs=1 / TS, output="sos")
    low = slice(100, -100)  # away from the filter's own ends
    lr, lz = signal.sosfiltfilt(sos, er)[low], signal.sosfiltfilt(sos, ez)[low]
    assert _rms(lz) < 0.8 * _rms(lr)


def test_recordings_reconstructed_alone() -> None:
    """Two recordings of one encoder: each is reconstructed as if alone (no prior across the jump).

    Equal to 1e-3 count: expectation propagation settles to about 1e-4 count (a few sites keep
    moving by that much from round to round; a perturbation of 1e-15 moves the result by 3e-4).
    One prior across the jump moves the angles near it by up to 0.9 count.
    """
    _, r1 = _motion(2, 600)
    _, r2 = _motion(3, 600)
    r2 = r2 + 200 * DELTA  # the second recording starts 200 counts away
    joined = np.concatenate((r1, r2))
    both = dequantise(joined, TS, SNAP, [(0, 600), (600, 1200)])
    assert np.max(np.abs(dequantise(joined, TS, SNAP) - both)) > 0.5 * DELTA  # the jump would matter
    np.testing.assert_allclose(both[:600], dequantise(r1, TS, SNAP), rtol=0, atol=1e-3 * DELTA)
    np.testing.assert_allclose(both[600:], dequantise(r2, TS, SNAP), rtol=0, atol=1e-3 * DELTA)
