"""Encoder quantisation, noise and velocity estimation (furuta_pin.plant.sensors)."""

import math

import numpy as np
import pytest

from furuta_pin import get_rig
from furuta_pin.errors import SimulationError
from furuta_pin.plant.sensors import BackwardDifference, Encoder, FilteredDifference, Sensor, SensorConfig


def test_textbook_counts_match_cpp_scale():
    """The textbook rig's x4 counts give the C++ listing's escb = pi/(2*400) and escp = pi/(2*1000)."""
    rig = get_rig("hernandez_guzman")
    arm, pend = (Encoder(c) for c in rig.counts_per_rev)
    assert arm.resolution == pytest.approx(math.pi / (2.0 * 400.0), rel=1e-15)
    assert pend.resolution == pytest.approx(math.pi / (2.0 * 1000.0), rel=1e-15)


def test_acosta_counts_are_pulses_per_rev():
    """Acosta's rig counts 1024 (arm) and 2000 (pendulum) per revolution (Appendix A)."""
    assert get_rig("acosta").counts_per_rev == (1024, 2000)


def test_encoder_floor_and_error_bound():
    """A reading is the floor of the angle on the count grid from the origin: error in [0, res)."""
    enc = Encoder(4000, origin=math.pi)
    rng = np.random.default_rng(1)
    theta = math.pi + rng.uniform(-20.0, 20.0, 500)
    err = theta - np.array([enc.read(t) for t in theta])
    assert np.all(err >= -1e-12) and np.all(err < enc.resolution + 1e-12)
    assert enc.read(math.pi + 2.5 * enc.resolution) == pytest.approx(
        math.pi + 2.0 * enc.resolution, abs=1e-15
    )


def test_backward_difference_is_exact_on_a_ramp():
    """The backward difference returns 0 first (C++ theta0p = 0), then the slope of a linear angle."""
    ts, slope = 0.01, np.array([1.5, -3.0])
    bd = BackwardDifference(ts)
    rates = [bd(slope * k * ts) for k in range(5)]
    np.testing.assert_array_equal(rates[0], [0.0, 0.0])
    for r in rates[1:]:
        np.testing.assert_allclose(r, slope, rtol=1e-12)


def test_filtered_difference_step_response():
    """The filter's rate on a ramp follows slope * (1 - a^k), a = exp(-Ts/tau)."""
    ts, tau, slope = 0.01, 0.05, 2.0
    f = FilteredDifference(ts, tau)
    a = math.exp(-ts / tau)
    out = [f(np.array([slope * k * ts, 0.0]))[0] for k in range(20)]
    expected = [0.0] + [slope * (1.0 - a**k) for k in range(1, 20)]
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-14)


def test_noise_is_seeded_and_has_the_requested_spread():
    """Same seed, same noise; the sample standard deviation matches noise_std within 5 %."""
    cfg = SensorConfig(counts_per_rev=None, noise_std=0.01, velocity="exact", seed=7)
    reads = []
    for _ in range(2):
        s = Sensor(cfg, 0.01)
        s.reset(np.zeros(4))
        reads.append(np.array([s.measure(np.zeros(4))[:2] for _ in range(2000)]))
    np.testing.assert_array_equal(reads[0], reads[1])
    assert np.std(reads[0]) == pytest.approx(0.01, rel=0.05)


def test_sensor_counts_from_the_start_pose():
    """The encoders count from x0: the first reading is x0's angles exactly, rates start at 0."""
    rig = get_rig("hernandez_guzman")
    s = Sensor(SensorConfig(counts_per_rev=rig.counts_per_rev), rig.ts)
    x0 = np.array([0.123, math.pi - 0.1, 0.0, 0.0])
    s.reset(x0)
    np.testing.assert_allclose(s.measure(x0), [0.123, math.pi - 0.1, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"noise_std": -1.0}, "noise_std"),
        ({"velocity": "magic"}, "velocity"),
        ({"counts_per_rev": (0, 10)}, "counts_per_rev"),
    ],
)
def test_bad_sensor_config(kwargs, field):
    """Invalid sensor settings raise SimulationError naming the field."""
    with pytest.raises(SimulationError, match=field):
        SensorConfig(**kwargs)
