"""The supervisor's upright target, catch tests and latch (Hernández-Guzmán sections 15.7, 15.10)."""

import math

import numpy as np
import pytest

from furuta_pin.controllers.base import Controller, StateFeedback
from furuta_pin.controllers.supervisor import (
    DEFAULT_REGION,
    CatchRegion,
    Supervisor,
    catch_test,
    nearest_upright,
)
from furuta_pin.errors import ControllerError

K = np.array([-0.0118, -0.2742, -0.0118, -0.0298])


class Probe(Controller):
    """Returns a constant and records what it saw."""

    name = "probe"

    def __init__(self, value):
        self.value = value
        self.seen = None

    def __call__(self, t, x):  # noqa: D102
        self.seen = np.array(x)
        return self.value


@pytest.mark.parametrize(
    ("theta", "target"),
    [
        (4 * math.pi + 0.1, 4 * math.pi),
        (4 * math.pi - 0.1, 4 * math.pi),
        (-6 * math.pi + 3.0, -6 * math.pi),
        (-6 * math.pi - 3.0, -6 * math.pi),
        (0.05, 0.0),
        (2 * math.pi - 0.2, 2 * math.pi),
        (math.pi - 1e-9, 0.0),
    ],
)
def test_nearest_upright(theta, target):
    """theta1d is the multiple of 2 pi nearest the unwrapped pendulum angle, after any number of turns."""
    assert nearest_upright(theta) == pytest.approx(target, abs=1e-12)


def test_catch_after_several_turns_feeds_the_stabiliser_the_error():
    """At theta_pend = 4 pi + 0.01 the supervisor catches at 4 pi and the stabiliser sees 0.01 rad."""
    sw = Probe(1.0)
    sup = Supervisor(sw, StateFeedback(K), catch="simulation")
    x = np.array([0.2, 4 * math.pi + 0.01, 0.0, 0.1])
    u = sup(1.5, x)
    assert sup.mode == "balance" and sup.theta1d == pytest.approx(4 * math.pi) and sup.t_catch == 1.5
    assert u == pytest.approx(-K @ np.array([0.2, 0.01, 0.0, 0.1]), rel=1e-12)


def test_swing_up_until_the_test_holds():
    """Away from the upright the swing-up law acts on the raw state."""
    sw = Probe(0.7)
    sup = Supervisor(sw, StateFeedback(K))
    x = np.array([0.0, 3.0, 0.0, 0.0])
    assert sup(0.0, x) == 0.7 and sup.mode == "swing_up"
    np.testing.assert_array_equal(sw.seen, x)


@pytest.mark.parametrize(
    ("name", "e", "de", "expected"),
    [
        ("simulation", 0.11, 0.0, True),  # sqrt(3 * 0.0121) = 0.1905 < 0.2
        ("simulation", 0.12, 0.0, False),  # 0.2078
        ("simulation", 0.0, 0.63, True),  # sqrt(0.1 * 0.3969) = 0.1992
        ("simulation", 0.0, 0.64, False),  # 0.2024
        ("experiment", 0.12, 0.0, True),  # 0.0432 < 0.05
        ("experiment", 0.13, 0.0, False),  # 0.0507
        ("experiment", 0.0, 0.22, True),  # 0.0484
        ("experiment", 0.0, 0.23, False),  # 0.0529
    ],
)
def test_catch_thresholds(name, e, de, expected):
    """The catch tests are sqrt(3e^2 + 0.1 de^2) < 0.2 (Fig. 15.8) and 3e^2 + de^2 < 0.05 (C++)."""
    assert catch_test(name, e, de) is expected


def test_latch_and_fallback():
    """Without fallback the balance mode latches; with fallback a fall beyond it returns to swing-up."""
    for fallback, mode in ((None, "balance"), (0.5, "swing_up")):
        sup = Supervisor(Probe(0.3), StateFeedback(K), fallback=fallback)
        sup(0.0, np.array([0.0, 2 * math.pi + 0.01, 0.0, 0.0]))
        sup(0.01, np.array([0.0, 2 * math.pi + 1.0, 0.0, 3.0]))
        assert sup.mode == mode


def test_bad_catch_name():
    """An unknown catch test raises ControllerError listing the valid ones."""
    with pytest.raises(ControllerError, match="simulation, experiment"):
        Supervisor(Probe(0.0), Probe(0.0), catch="fast")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("e", "de", "arm", "expected"),
    [
        (0.29, 3.9, 0.0, True),
        (0.31, 0.0, 0.0, False),  # beyond the 0.3 rad window
        (0.0, 4.01, 0.0, False),  # beyond the 4 rad/s window
        (-0.29, -3.9, 2.9, True),
        (0.0, 0.0, 3.1, False),  # the arm is too fast (arm_rate = 3 rad/s)
    ],
)
def test_catch_region_window(e, de, arm, expected):
    """CatchRegion(0.3, 4, 3) catches iff |e| < 0.3 rad, |de| < 4 rad/s and |dtheta_arm| < 3 rad/s."""
    region = CatchRegion(0.3, 4.0, arm_rate=3.0)
    sup = Supervisor(Probe(0.0), StateFeedback(K), catch=region)
    sup(0.25, np.array([0.0, 2 * math.pi + e, arm, de]))
    assert (sup.mode == "balance") is expected
    assert region(e, de, arm) is expected
    assert catch_test("region", e, de) is (abs(e) < 0.3 and abs(de) < 4.0)  # DEFAULT_REGION: no arm term


def test_catch_region_rejects_bad_values():
    """A non-positive or non-finite window raises ControllerError naming the field."""
    for kwargs, field in (
        ({"angle": 0.0}, "angle"),
        ({"rate": math.nan}, "rate"),
        ({"arm_rate": -1.0}, "arm_rate"),
    ):
        with pytest.raises(ControllerError, match=field):
            CatchRegion(**kwargs)
    assert DEFAULT_REGION == CatchRegion(0.3, 4.0)


def test_energy_band_is_the_extreme_pendulum_energy_on_the_region_slice():
    """LyapunovRegion.energy_band equals the min and max of (M22 de^2 - mgl e^2)/2 over its (e, de) slice.

    The reference samples the boundary ellipse of the slice densely (the quadratic form's
    extremes over an ellipse centred at 0 lie on the boundary when they have opposite signs).
    """
    from furuta_pin import load_model
    from furuta_pin.controllers.lqr import rig_dlqr
    from furuta_pin.controllers.registry import auto_region
    from furuta_pin.controllers.scales import RigScales

    model = load_model("hernandez_guzman")
    s = RigScales.of(model)
    region = auto_region(model, s, rig_dlqr(model, s))
    lo, hi = region.energy_band(s.mgl, s.m22)
    P2 = region.P[np.ix_([0, 2], [0, 2])]
    L = np.linalg.cholesky(P2)
    phi = np.linspace(0.0, 2 * np.pi, 200001)
    Z = math.sqrt(region.level) * np.linalg.solve(L.T, np.vstack((np.cos(phi), np.sin(phi))))
    E = 0.5 * (s.m22 * Z[1] ** 2 - s.mgl * Z[0] ** 2)
    assert lo < 0.0 < hi
    assert lo == pytest.approx(E.min(), rel=1e-8)
    assert hi == pytest.approx(E.max(), rel=1e-8)


def test_grown_region_settles_on_pinocchio_from_its_surface():
    """The auto region's grown level: seeded states on its 4-D surface settle into the one-sample level.

    The growth (:func:`lyapunov_region` step 4) runs on the compiled lumped closed form; here the
    check is repeated on an independent engine: Pinocchio's forward dynamics with the package's RK4,
    the stabiliser's per-sample Python law, the torque clipped to the rig's limit, a held sample of
    ``ts`` in substeps of at most 1 ms, for the same horizon (3 natural periods).
    """
    import scipy.linalg as sla

    from furuta_pin.controllers.acceleration_lqr import acceleration_linearisation
    from furuta_pin.controllers.registry import AUTO_SETTLE_PERIODS, auto_region, auto_stabiliser
    from furuta_pin.controllers.scales import RigScales
    from furuta_pin.controllers.supervisor import _sample_ellipsoid
    from furuta_pin.model.dynamics import load_model
    from furuta_pin.model.integrate import rk4_step
    from furuta_pin.model.linear import zoh

    model = load_model("hernandez_guzman")
    scales = RigScales.of(model)
    stab = auto_stabiliser(model, scales)
    region = auto_region(model, scales, stab)
    assert region.one_sample is not None and region.verified > region.one_sample  # it grew
    Ad, Bd = zoh(*acceleration_linearisation(model), scales.ts)
    from furuta_pin.controllers.registry import acceleration_weights

    Q, R = acceleration_weights(scales)
    Acl = Ad - Bd @ stab.K.reshape(1, 4)
    P = sla.solve_discrete_lyapunov(Acl.T, Q + R * np.outer(stab.K, stab.K))
    P = 0.5 * (P + P.T)
    np.testing.assert_allclose(P[1:, 1:], region.P, rtol=1e-12)  # the region's slice of the same P
    X = _sample_ellipsoid(P, region.verified, 24, np.random.default_rng(7))[:12]  # surface states
    m = max(1, math.ceil(scales.ts / 1e-3 - 1e-9))
    h = scales.ts / m
    steps = math.ceil(AUTO_SETTLE_PERIODS * scales.period / scales.ts)
    for x0 in X:
        assert float(x0 @ P @ x0) == pytest.approx(region.verified, rel=1e-9)
        s = x0.copy()
        for _ in range(steps):
            u = min(max(stab(0.0, s), -scales.torque_limit), scales.torque_limit)
            for _ in range(m):
                s = rk4_step(lambda z, u=u: model.dynamics(z, u), s, h)
            if float(s @ P @ s) < region.one_sample:
                break
        assert float(s @ P @ s) < region.one_sample, x0
