"""Swing-up laws: (15.10) against the model, V (15.12) non-increasing, speed-gradient Q, IO output decay."""

import math

import numpy as np
import pytest

from furuta_pin import get_rig, load_model
from furuta_pin.controllers.io_linearising import IOLinearising
from furuta_pin.controllers.pfl import torque_for_arm_acceleration
from furuta_pin.controllers.swingup_astrom import AstromFurutaSwingUp
from furuta_pin.controllers.swingup_speed_gradient import SpeedGradientSwingUp
from furuta_pin.controllers.swingup_textbook import TextbookGains, TextbookSwingUp, lyapunov_V
from furuta_pin.errors import ControllerError
from furuta_pin.model.closed_form.hernandez_guzman import TextbookParams
from furuta_pin.sim.simulator import integrate_closed_loop


@pytest.fixture(scope="module")
def planar():
    return load_model(get_rig("hernandez_guzman").planar())


def _states(n=20, seed=3):
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(-2, 2, n), rng.uniform(-4, 4, n), rng.uniform(-5, 5, n), rng.uniform(-9, 9, n)]
    )


def test_printed_F_is_det_M_times_free_arm_acceleration(planar):
    """The printed F of (15.10) equals det(M) * ddtheta_0 at zero torque on the planar Pinocchio model."""
    law = TextbookSwingUp.from_model(planar)
    for x in _states():
        E, F, det, m22 = law.terms(x)
        acc = planar.aba(x[:2], x[2:], np.zeros(2))
        assert det == pytest.approx(np.linalg.det(planar.mass_matrix(x[:2])), rel=1e-12)
        assert F == pytest.approx(det * acc[0], rel=1e-9, abs=1e-16)
        assert E == pytest.approx(planar.energy(x[:2], x[2:]), rel=1e-12, abs=1e-15)


def test_cpp_listing_energy_halves_the_cross_term():
    """The C++ listing's E differs from dq'M dq/2 + P by exactly -M12 dth0 dth1 / 2 (a typo in the listing)."""
    p = TextbookParams.table_15_1()
    th0p, th1, th1p = 1.3, 2.2, -4.0
    st1, ct1 = math.sin(th1), math.cos(th1)
    l1c, L0c = p.l1**2, p.L0**2
    au3 = p.m1 * l1c * th1p**2 + p.m1 * l1c * st1 * st1 * th0p**2 + p.m1 * p.L0 * p.l1 * ct1 * th0p * th1p
    e_cpp = 0.5 * (p.I0 * th0p**2 + p.J1 * th1p**2 + p.m1 * L0c * th0p**2 + au3) + p.m1 * p.g * p.l1 * (
        ct1 - 1.0
    )
    law = TextbookSwingUp(p)
    E = law.terms(np.array([0.0, th1, th0p, th1p]))[0]
    m12 = p.m1 * p.l1 * p.L0 * ct1
    assert e_cpp - E == pytest.approx(-0.5 * m12 * th0p * th1p, rel=1e-12)


def test_cpp_det_d_is_det_M():
    """The C++ det_d is det M(q) (so (15.10)'s det(dM/dt) is a typo for det M)."""
    p = TextbookParams.table_15_1()
    for th1 in (0.3, 1.2, 2.9):
        st1 = math.sin(th1)
        det_d = (p.I0 + p.m1 * p.l1**2 * st1**2) * (p.J1 + p.m1 * p.l1**2) + p.J1 * p.m1 * p.L0**2
        det_d += p.m1**2 * p.l1**2 * p.L0**2 * st1**2
        assert det_d == pytest.approx(TextbookSwingUp(p).terms(np.array([0.0, th1, 0.0, 0.0]))[2], rel=1e-13)


def test_V_non_increasing_and_equals_minus_kd_integral(planar):
    """Continuous-time (15.10) on the planar model: V (15.12) never increases; V(T)-V(0) = -kd int dth0^2."""
    g = TextbookGains.fig_15_8()
    law = TextbookSwingUp.from_model(planar, g)
    t = np.linspace(0.0, 20.0, 4001)
    X = integrate_closed_loop(
        planar, lambda _t, x: law.law(x), [0.0, 2.9, 0.0, 0.0], t, rtol=1e-11, atol=1e-13
    )
    E = np.array([planar.energy(x[:2], x[2:]) for x in X])
    V = lyapunov_V(g, E, X)
    assert np.max(np.diff(V)) < 1e-9
    from scipy.integrate import simpson

    dissipated = g.kd * simpson(X[:, 2] ** 2, x=t)
    assert V[0] - V[-1] == pytest.approx(dissipated, rel=1e-4)
    assert V[0] - V[-1] > 0.05  # it did decrease measurably


def test_model_form_equals_printed_form_on_the_planar_model(planar):
    """form='model' (Pinocchio E, F, det M) gives the printed closed form's torque on the planar model.

    A state where the printed law refuses (ControllerError) is skipped, but at least 6 of the 8 must
    be compared, so that a law refusing everywhere cannot pass.
    """
    a = TextbookSwingUp.from_model(planar, form="printed")
    b = TextbookSwingUp.from_model(planar, form="model")
    compared = 0
    for x in _states(8):
        try:
            ua = a.law(x)
        except ControllerError:
            continue
        assert b.law(x) == pytest.approx(ua, rel=1e-9)
        compared += 1
    assert compared >= 6, f"only {compared} of 8 states compared"


def test_output_factor_scales_the_torque(planar):
    """The experiment's 5.8 output factor multiplies (15.10)'s torque."""
    x = np.array([0.1, 2.5, 0.3, 1.0])
    base = TextbookSwingUp.from_model(planar, TextbookGains(480, 1, 3, 17, 1.0)).law(x)
    assert TextbookSwingUp.from_model(planar, TextbookGains.experiment_15_7()).law(x) == pytest.approx(
        5.8 * base
    )


def test_bad_gains():
    """Non-positive gains raise ControllerError naming the field."""
    with pytest.raises(ControllerError, match="kE"):
        TextbookGains(kE=0.0)


def test_speed_gradient_Q_non_increasing():
    """Acosta (3.1) in continuous time on the physical model: Q never increases and the energy rises."""
    m = load_model("hernandez_guzman")
    c = SpeedGradientSwingUp.scaled(m, k=2.0, momentum_weight=0.5, u_max=0.092)
    t = np.linspace(0.0, 10.0, 2001)
    X = integrate_closed_loop(m, c, [0.0, math.pi - 0.1, 0.0, 0.0], t, rtol=1e-10, atol=1e-12)
    Q = np.array([c.objective(x) for x in X])
    assert np.max(np.diff(Q)) < 1e-12
    assert Q[-1] < 0.1 * Q[0]


def test_speed_gradient_with_energy_target_drives_E_to_the_target():
    """With E_0 = 0.2 m1 g l1 in Q, (3.1) keeps dQ/dt <= 0 and the total energy ends within 10% of E_0."""
    m = load_model("hernandez_guzman")
    c = SpeedGradientSwingUp.scaled(m, k=4.0, momentum_weight=0.5, u_max=0.092, e_margin=0.2)
    mgl = -m.potential_energy(np.array([0.0, math.pi])) / 2.0
    assert c.e_target == pytest.approx(0.2 * mgl, rel=1e-12)
    t = np.linspace(0.0, 10.0, 2001)
    X = integrate_closed_loop(m, c, [0.0, math.pi - 0.1, 0.0, 0.0], t, rtol=1e-10, atol=1e-12)
    Q = np.array([c.objective(x) for x in X])
    assert np.max(np.diff(Q)) < 1e-12
    E_end = m.energy(X[-1, :2], X[-1, 2:])
    assert abs(E_end - c.e_target) < 0.1 * c.e_target


def test_astrom_law_drives_pendulum_energy_towards_the_target():
    """The commanded arm acceleration a changes E_p by -M12 dtheta_pend a, of the sign of E_0 - E_p.

    Astrom-Furuta's design: dE_p/dt = -m1 l1 L0 cos(theta) dtheta a + (the centripetal work the
    reduced model neglects, independent of a). Checked on the full model with the PFL torque.
    """
    m = load_model("hernandez_guzman")
    c = AstromFurutaSwingUp(m, k=60.0, a_max=30.0, e_margin=0.1)
    mgl = -m.potential_energy(np.array([0.0, math.pi])) / 2.0
    m22 = m.mass_matrix(np.zeros(2))[1, 1]

    def e_rate(x, tau):
        qdd = m.aba(x[:2], x[2:], np.array([tau, 0.0]))
        return m22 * x[3] * qdd[1] - mgl * math.sin(x[1]) * x[3]

    checked = 0
    for x in _states(200, seed=5):
        a = c.arm_acceleration(x)
        err = c.pendulum_energy(x) - c.target_energy
        part = e_rate(x, c(0.0, x)) - e_rate(x, float(torque_for_arm_acceleration(m, x, 0.0)))
        m12 = m.mass_matrix(x[:2])[0, 1]
        assert part == pytest.approx(-m12 * x[3] * a, rel=1e-7, abs=1e-12)
        if abs(part) > 1e-9:
            assert part * err < 0.0
            checked += 1
    assert checked > 150


def test_io_output_decays_exponentially():
    """The IO-linearising law gives y(t) = y(0) exp(-ky t) along the continuous closed loop (Acosta (3.3))."""
    m = load_model("acosta")
    c = IOLinearising.from_model(m, margin=1.5, k2=2.0, ky=5.0)
    t = np.linspace(0.0, 0.6, 61)
    X = integrate_closed_loop(m, c, [0.0, 0.3, 0.2, -0.5], t, rtol=1e-11, atol=1e-13)
    y = np.array([c.output(x) for x in X])
    np.testing.assert_allclose(y, y[0] * np.exp(-5.0 * t), rtol=1e-6, atol=1e-9)


def test_io_requires_minimum_phase_gain():
    """k1 b <= 1 (non-minimum-phase zero dynamics) is refused with the bound in the message."""
    m = load_model("acosta")
    with pytest.raises(ControllerError, match="k1 b > 1"):
        IOLinearising(m, k1=0.1, k2=1.0)
