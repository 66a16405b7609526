"""Linearisation, structure (section 15.4), sampled cost, margins and the linear controllers."""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import quad_vec

from furuta_pin import PRESETS, ControllerError, DesignError, get_rig, load_model
from furuta_pin.controllers.flatness import TABLE_15_2, FlatnessController
from furuta_pin.controllers.lqi import LQI, augmented_continuous, augmented_discrete, lqi_gain
from furuta_pin.controllers.lqr import DLQR, LQR, LQRD
from furuta_pin.controllers.pole_placement import PolePlacement, check_poles
from furuta_pin.model.closed_form import hernandez_guzman as hg
from furuta_pin.model.linear import (
    HANGING,
    UPRIGHT,
    check_controllable,
    check_weights,
    controllability_matrix,
    discretise_cost,
    flat_closed_loop_tf,
    flat_constants,
    flat_coordinates,
    flat_loop_tf,
    flat_output,
    flat_output_system,
    flat_plant_tf,
    from_textbook_order,
    is_controllable,
    linearise,
    loop_margins,
    lqr_gain,
    lqrd,
    sampling_limit,
    to_textbook_order,
    zoh,
)

ROOT = Path(__file__).resolve().parent.parent
NAMES = sorted(PRESETS)


@pytest.fixture(scope="module")
def models() -> dict:
    out = {}
    for name in NAMES:
        out[(name, "planar")] = load_model(name, inertia_model="planar")
        out[(name, "physical")] = load_model(name)
    return out


@pytest.fixture(scope="module")
def tangential_urdf(tmp_path_factory) -> Path:
    """A QUBE URDF whose pendulum pivot axis is tangential instead of radial: no linear coupling."""
    text = (ROOT / "urdf" / "qube_servo2.urdf").read_text()
    assert '<axis xyz="1 0 0"/>' in text
    path = tmp_path_factory.mktemp("urdf") / "tangential.urdf"
    path.write_text(text.replace('<axis xyz="1 0 0"/>', '<axis xyz="0 1 0"/>'))
    return path


def _fd_jacobians(model, x0: np.ndarray, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    A = np.zeros((4, 4))
    for j in range(4):
        dx = np.zeros(4)
        dx[j] = eps
        A[:, j] = (model.dynamics(x0 + dx, 0.0) - model.dynamics(x0 - dx, 0.0)) / (2 * eps)
    B = ((model.dynamics(x0, eps) - model.dynamics(x0, -eps)) / (2 * eps)).reshape(4, 1)
    return A, B


# ------------------------------------------------------------------ linearise
@pytest.mark.parametrize("name", NAMES)
def test_linearise_equals_15_18_for_every_preset_planar(models, name):
    """Pinocchio's ABA-derivative linearisation equals the closed form (15.18) (planar inertia)."""
    A, B = linearise(models[(name, "planar")])
    At, Bt = hg.linear_model(hg.TextbookParams.from_rig(PRESETS[name]))
    np.testing.assert_allclose(to_textbook_order(A), At, rtol=1e-12, atol=1e-12 * np.abs(At).max())
    np.testing.assert_allclose(to_textbook_order(B), Bt, rtol=1e-12, atol=1e-12 * np.abs(Bt).max())


def test_physical_inertia_adds_jzz_to_i0_at_the_upright():
    """Physical inertia with Jzz != 0 linearises as (15.18) with I0 replaced by I0 + Jzz (M11 gains Jzz cos^2 0)."""
    rig = get_rig().replace(pend_inertia=(0.0001845, 0.0001845, 0.5 * 0.0001845))
    A, B = linearise(load_model(rig))
    p = hg.TextbookParams.from_rig(rig)
    At, Bt = hg.linear_model(
        hg.TextbookParams(I0=p.I0 + 0.5 * 0.0001845, L0=p.L0, m1=p.m1, l1=p.l1, J1=p.J1, g=p.g)
    )
    np.testing.assert_allclose(to_textbook_order(A), At, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(to_textbook_order(B), Bt, rtol=1e-12)
    A0, _ = linearise(load_model(rig.planar()))
    assert abs(A[3, 1] - A0[3, 1]) > 1e-3 * abs(A0[3, 1])  # the difference is real, not hidden


@pytest.mark.parametrize("name", NAMES)
def test_hanging_linearisation_flips_b_and_d(models, name):
    """At theta_pend = pi, cos = -1 flips the coupling and gravity: A[3,1] = -b, B[3] = -d, a and c unchanged."""
    A, B = linearise(models[(name, "planar")], HANGING)
    a, b, c, d = hg.abcd(hg.TextbookParams.from_rig(PRESETS[name]))
    np.testing.assert_allclose([A[2, 1], A[3, 1], B[2, 0], B[3, 0]], [a, -b, c, -d], rtol=1e-12)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize(
    "x0", [UPRIGHT, HANGING, np.array([0.3, 0.4, -1.0, 2.0])], ids=["up", "down", "moving"]
)
def test_linearise_equals_central_differences(models, name, x0):
    """A and B from the analytic ABA derivatives equal central differences of the dynamics (physical model)."""
    model = models[(name, "physical")]
    A, B = linearise(model, x0)
    Af, Bf = _fd_jacobians(model, x0)
    scale = np.abs(A).max()
    np.testing.assert_allclose(A, Af, atol=1e-6 * scale)
    np.testing.assert_allclose(B, Bf, rtol=1e-6)


def test_urdf_rig_linearises_like_its_preset():
    """A rig loaded from urdf/qube_servo2.urdf linearises exactly like the qube_servo2 preset (same inertias)."""
    A, B = linearise(load_model(str(ROOT / "urdf" / "qube_servo2.urdf")))
    Ap, Bp = linearise(load_model("qube_servo2"))
    np.testing.assert_allclose(A, Ap, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(B, Bp, rtol=1e-9)
    Af, Bf = _fd_jacobians(load_model(str(ROOT / "urdf" / "qube_servo2.urdf")), UPRIGHT)
    np.testing.assert_allclose(A, Af, atol=1e-6 * np.abs(A).max())


def test_textbook_permutation_is_an_involution_and_maps_k():
    """to_textbook_order maps package (k1, k3, k2, k4) to textbook (k1, k2, k3, k4) and is its own inverse."""
    K_pkg = np.array([1.0, 3.0, 2.0, 4.0])
    np.testing.assert_array_equal(to_textbook_order(K_pkg), [1.0, 2.0, 3.0, 4.0])
    M = np.arange(16.0).reshape(4, 4)
    np.testing.assert_array_equal(from_textbook_order(to_textbook_order(M)), M)


# ------------------------------------------------------------- section 15.4
def test_controllability_matrix_and_determinant_section_15_4(models):
    """C_o = [[0,c,0,ad],[c,0,ad,0],[0,d,0,bd],[d,0,bd,0]] and det C_o = m1^4 l1^4 L0^2 g^2 / D^4 (textbook order)."""
    A, B = linearise(models[("hernandez_guzman", "planar")])
    At, Bt = to_textbook_order(A), to_textbook_order(B)
    p = hg.TextbookParams.table_15_1()
    a, b, c, d = hg.abcd(p)
    Co = controllability_matrix(At, Bt)
    expected = np.array([[0, c, 0, a * d], [c, 0, a * d, 0], [0, d, 0, b * d], [d, 0, b * d, 0]])
    np.testing.assert_allclose(Co, expected, rtol=1e-12, atol=1e-9)
    det = p.m1**4 * p.l1**4 * p.L0**2 * p.g**2 / p.det0**4
    assert np.linalg.det(Co) == pytest.approx(det, rel=1e-9)


def test_pbh_detects_an_uncontrollable_rig(models, tangential_urdf):
    """Every preset is controllable at the upright; a tangential pivot axis (no coupling) is not, and is named."""
    for name in NAMES:
        assert is_controllable(*linearise(models[(name, "physical")]))
    A, B = linearise(load_model(str(tangential_urdf)))
    assert abs(B[3, 0]) < 1e-9 * abs(B[2, 0])
    assert not is_controllable(A, B)
    with pytest.raises(DesignError, match="not controllable"):
        check_controllable(A, B)


@pytest.mark.parametrize("name", NAMES)
def test_flat_output_is_z1_plus_h_z3(models, name):
    """The flat output from the last row of C_o^-1 is y = z1 + h z3 with h = (J1 + m1 l1^2)/(m1 l1 L0)."""
    A, B = linearise(models[(name, "planar")])
    p = hg.TextbookParams.from_rig(PRESETS[name])
    gain, h = hg.flatness_gain(p)
    np.testing.assert_allclose(flat_output(A, B), [1.0, h, 0.0, 0.0], rtol=1e-10, atol=1e-12)
    fc = flat_constants(A, B)
    assert fc.h == pytest.approx(h, rel=1e-12)
    assert fc.gain == pytest.approx(gain, rel=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_flat_derivative_chain_15_19(models, name):
    """(15.19): y' = z2 + h z4, y'' = (a+bh) z3, y''' = (a+bh) z4, y'''' = b y'' + d(a+bh) tau."""
    A, B = linearise(models[(name, "planar")])
    fc = flat_constants(A, B)
    ab = fc.a + fc.b * fc.h
    T = flat_coordinates(A, B)
    expected = np.array([[1, fc.h, 0, 0], [0, 0, 1, fc.h], [0, ab, 0, 0], [0, 0, 0, ab]])
    np.testing.assert_allclose(T, expected, rtol=1e-10, atol=1e-9 * abs(ab))
    # the fourth derivative: T A T^-1 is the companion form, T B = (0, 0, 0, D)
    last = (T[3] @ A) @ np.linalg.inv(T)
    np.testing.assert_allclose(last, [0.0, 0.0, fc.b, 0.0], atol=1e-9 * abs(fc.b))
    np.testing.assert_allclose(T @ B[:, 0], [0, 0, 0, fc.gain], atol=1e-9 * abs(fc.gain))
    p = hg.TextbookParams.from_rig(PRESETS[name])
    closed = p.g * (p.J1 * p.I0 + p.I0 * p.m1 * p.l1**2 + p.J1 * p.m1 * p.L0**2) / (p.L0 * p.det0) * fc.d
    assert fc.gain == pytest.approx(closed, rel=1e-12)


def test_transfer_function_15_20_has_no_zeros(models):
    """The state-space model from torque to y equals (15.20) D / (s^2 (s^2 - b)): same response, no zeros."""
    A, B = linearise(models[("hernandez_guzman", "planar")])
    fc = flat_constants(A, B)
    ss = flat_output_system(A, B)
    tf = flat_plant_tf(fc)
    s = np.array([0.3j, 2.0 + 1.0j, 15.0j, -4.0 + 40.0j])
    np.testing.assert_allclose(ss(s), tf(s), rtol=1e-9)
    num = control.ss2tf(ss).num[0][0]
    assert np.abs(num[:-1]).max() < 1e-9 * abs(num[-1])
    assert num[-1] == pytest.approx(fc.gain, rel=1e-9)
    assert isinstance(tf, control.TransferFunction)


def test_flat_constants_reject_a_damped_linearisation(models):
    """A linearisation with velocity terms (friction) is refused by the flatness design."""
    A, B = linearise(models[("hernandez_guzman", "planar")])
    A = A.copy()
    A[2, 2] = -0.5
    with pytest.raises(DesignError, match="structure of \\(15.18\\)"):
        flat_constants(A, B)


def test_loop_g_closes_as_15_22_and_equals_the_input_loop(models):
    """1 + G(s) has the roots of (15.22), and G equals K (sI - A)^-1 B with K from (15.25)."""
    model = models[("hernandez_guzman", "planar")]
    A, B = linearise(model)
    fc = flat_constants(A, B)
    g = TABLE_15_2["a"]
    G = flat_loop_tf(fc, g.kv, g.beta, g.kd, g.kp)
    char = np.polyadd(G.den[0][0], G.num[0][0])
    cl = flat_closed_loop_tf(fc, g.kv, g.beta, g.kd, g.kp)
    np.testing.assert_allclose(char, cl.den[0][0], rtol=1e-12)
    K = FlatnessController.from_model(model, g.kv, g.beta, g.kd, g.kp).K
    s = np.array([1.0j, 10.0j, 29.0j, 3.0 + 70.0j])
    L = np.array([K @ np.linalg.solve(z * np.eye(4) - A, B[:, 0]) for z in s])
    np.testing.assert_allclose(L, G(s), rtol=1e-9)


def test_margins_match_python_control_on_the_continuous_loop(models):
    """The grid-and-refine margins equal python-control's for the continuous G(s) of Table 15.2 a)."""
    model = models[("hernandez_guzman", "planar")]
    A, B = linearise(model)
    g = TABLE_15_2["a"]
    K = FlatnessController.from_model(model, g.kv, g.beta, g.kd, g.kp).K
    m = loop_margins(A, B, K)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(
        flat_loop_tf(flat_constants(A, B), g.kv, g.beta, g.kd, g.kp)
    )
    assert m.phase_margin_deg == pytest.approx(pm, abs=1e-6)
    assert m.gain_crossover == pytest.approx(wgc, rel=1e-8)
    assert m.gain_margin_lower == pytest.approx(gm, rel=1e-6)
    assert m.delay_margin == pytest.approx(math.radians(pm) / wgc, rel=1e-6)


def test_sampled_loop_margin_sits_between_continuous_and_full_delay(models):
    """The ZOH loop of Table 15.3 a) at Ts = 10 ms loses about wc Ts/2 of phase (a half-sample delay)."""
    model = models[("hernandez_guzman", "planar")]
    A, B = linearise(model)
    g = TABLE_15_2["a"]
    K = FlatnessController.from_model(model, g.kv, g.beta, g.kd, g.kp).K
    mc = loop_margins(A, B, K)
    md = loop_margins(A, B, K, ts=0.01)
    half = mc.phase_margin_deg - math.degrees(mc.gain_crossover * 0.005)
    full = mc.phase_margin_deg - math.degrees(mc.gain_crossover * 0.01)
    assert full < md.phase_margin_deg < mc.phase_margin_deg
    assert md.phase_margin_deg == pytest.approx(half, abs=0.5)  # e^{-sT/2} is the ZOH to first order in wT


# --------------------------------------------------------- weights and LQR
def test_check_weights_rejects_bad_weights():
    """Q not PSD, R not PD, the wrong size or asymmetry raise DesignError naming the weight."""
    with pytest.raises(DesignError, match="Q must be positive semi-definite"):
        check_weights(np.diag([1.0, -1.0, 1.0, 1.0]), 1.0, 4)
    with pytest.raises(DesignError, match="R must be positive definite"):
        check_weights(np.eye(4), 0.0, 4)
    with pytest.raises(DesignError, match="Q must be 4 x 4"):
        check_weights(np.eye(3), 1.0, 4)
    with pytest.raises(DesignError, match="Q must be symmetric"):
        check_weights(np.eye(4) + np.triu(np.ones((4, 4)), 1), 1.0, 4)
    Q, R = check_weights([1.0, 2.0, 3.0, 0.0], 2.0, 4)
    np.testing.assert_array_equal(Q, np.diag([1.0, 2.0, 3.0, 0.0]))
    assert R.shape == (1, 1) and R[0, 0] == 2.0


def test_discretise_cost_equals_quadrature(models):
    """Van Loan's Qd, Nd, Rd equal the integral of e^{M't} blkdiag(Q, R) e^{Mt} over one period."""
    A, B = linearise(models[("kasahara", "planar")])
    Q, R, ts = np.diag([50.0, 10.0, 10.0, 50.0]), np.array([[1.0]]), 0.005
    cost = discretise_cost(A, B, Q, R, ts)
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4:] = A, B
    W = sla.block_diag(Q, R)
    S, _ = quad_vec(lambda t: sla.expm(M.T * t) @ W @ sla.expm(M * t), 0.0, ts, epsabs=1e-14, epsrel=1e-12)
    np.testing.assert_allclose(cost.Qd, S[:4, :4], rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(cost.Nd, S[:4, 4:], rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(cost.Rd, S[4:, 4:], rtol=1e-9)
    Ad, Bd = zoh(A, B, ts)
    np.testing.assert_allclose(cost.Ad, Ad, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(cost.Bd, Bd, rtol=1e-12, atol=1e-14)


def test_lqrd_tends_to_the_continuous_lqr(models):
    """As ts -> 0 the lqrd gain tends to the continuous LQR gain, with an error O(ts)."""
    A, B = linearise(models[("hernandez_guzman", "planar")])
    # R = 1e4 keeps the fastest closed-loop pole near -33 rad/s, so ts = 1e-4 is "small"
    Q, R = np.diag([10.0, 10.0, 1.0, 1.0]), 1.0e4
    Kc, X = lqr_gain(A, B, Q, R)
    np.testing.assert_allclose(A.T @ X + X @ A - X @ B @ B.T @ X / R + Q, 0.0, atol=1e-8 * np.abs(Q).max())
    errs = [np.abs(lqrd(A, B, Q, R, ts)[0] - Kc).max() / np.abs(Kc).max() for ts in (1e-3, 1e-4)]
    assert errs[1] < 3e-3
    assert errs[0] / errs[1] == pytest.approx(10.0, rel=0.1)  # first order in ts


def test_non_positive_ts_is_refused(models):
    """A sample period <= 0 raises DesignError (lqrd, zoh, sampling_limit) or ControllerError (LQI)."""
    A, B = linearise(models[("hernandez_guzman", "planar")])
    for bad in (0.0, -0.01):
        with pytest.raises(DesignError, match="ts must be"):
            lqrd(A, B, np.eye(4), 1.0, bad)
        with pytest.raises(DesignError, match="ts must be"):
            sampling_limit(9.7, bad)
        with pytest.raises(ControllerError, match="ts must be"):
            LQI(np.ones(4), 1.0, bad)


# ------------------------------------------------------------- controllers
@pytest.mark.parametrize("name", NAMES)
def test_every_controller_stabilises_every_preset(models, name):
    """LQR, DLQR, LQRD, LQI, pole placement and the flatness design all give stable loops on each rig."""
    model = models[(name, "physical")]
    A, B = linearise(model)
    ts = PRESETS[name].ts
    Q = np.diag([10.0, 10.0, 1.0, 1.0])
    Ad, Bd = zoh(A, B, ts)
    assert np.linalg.eigvals(A - B @ LQR.from_model(model, Q, 1.0).K[None, :]).real.max() < 0.0
    for ctrl in (DLQR.from_model(model, Q, 1.0, ts), LQRD.from_model(model, Q, 1.0, ts)):
        assert np.abs(np.linalg.eigvals(Ad - Bd @ ctrl.K[None, :])).max() < 1.0
    lqi = LQI.from_model(model, np.diag([10.0, 10.0, 1.0, 1.0, 5.0]), 1.0, ts)
    Aa, Ba = augmented_discrete(A, B, ts)
    assert np.abs(np.linalg.eigvals(Aa - Ba @ lqi.gain[None, :])).max() < 1.0
    poles = [-6.0 + 4.0j, -6.0 - 4.0j, -5.0, -8.0]
    pp = PolePlacement.from_model(model, poles)
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(A - B @ pp.K[None, :])), np.sort_complex(poles), rtol=1e-8
    )
    ppd = PolePlacement.from_model(model, poles, ts=ts)
    z = np.sort_complex(np.linalg.eigvals(Ad - Bd @ ppd.K[None, :]))
    np.testing.assert_allclose(z, np.sort_complex(np.exp(np.array(poles) * ts)), rtol=1e-8)
    # the flatness design on this rig's own constants places the roots of this rig's (15.22)
    g = TABLE_15_2["a"]
    fl = FlatnessController.from_model(model, g.kv, g.beta, g.kd, g.kp)
    roots = np.roots(flat_closed_loop_tf(fl.constants, g.kv, g.beta, g.kd, g.kp).den[0][0])
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(A - B @ fl.K[None, :])), np.sort_complex(roots), rtol=1e-8
    )


def test_state_feedback_sign_convention(models):
    """Controllers return u = -K (x - x_ref) in N m, with the pendulum error wrapped."""
    model = models[("hernandez_guzman", "planar")]
    ctrl = LQR.from_model(model, np.eye(4), 1.0)
    x = np.array([0.1, -0.05, 0.2, 0.3])
    assert ctrl(0.0, x) == pytest.approx(-ctrl.K @ x, rel=1e-14)
    assert ctrl(0.0, x + np.array([0, 2 * math.pi, 0, 0])) == pytest.approx(-ctrl.K @ x, rel=1e-12)


def test_lqi_rejects_a_constant_torque_disturbance(models):
    """With a constant input disturbance the LQI drives the arm error to 0; LQRD keeps the predicted offset."""
    model = models[("hernandez_guzman", "planar")]
    A, B = linearise(model)
    ts, w = 0.01, 2e-3
    Ad, Bd = zoh(A, B, ts)
    lqi = LQI.from_model(model, np.diag([50.0, 10.0, 10.0, 50.0, 20.0]), 1.0, ts)
    lqrd_ctrl = LQRD.from_model(model, np.diag([50.0, 10.0, 10.0, 50.0]), 1.0, ts)
    finals = []
    for ctrl in (lqi, lqrd_ctrl):
        ctrl.reset()
        x = np.zeros(4)
        for k in range(3000):
            x = Ad @ x + Bd[:, 0] * (ctrl(k * ts, x) + w)
        finals.append(x)
    assert abs(finals[0][0]) < 1e-6 * abs(finals[1][0])
    K = lqrd_ctrl.K[None, :]
    x_ss = np.linalg.solve(np.eye(4) - Ad + Bd @ K, Bd[:, 0] * w)
    np.testing.assert_allclose(finals[1], x_ss, rtol=1e-6, atol=1e-12)
    assert lqi.xi != 0.0
    lqi.reset()
    assert lqi.xi == 0.0


def test_lqi_tends_to_the_continuous_lqi(models):
    """For small ts the LQI gain tends to lqr on the augmented continuous plant, with an error O(ts)."""
    A, B = linearise(models[("hernandez_guzman", "planar")])
    Q, R = np.diag([50.0, 10.0, 10.0, 50.0, 20.0]), 1.0e4
    Kc, _ = lqr_gain(*augmented_continuous(A, B), Q, R)
    errs = [np.abs(lqi_gain(A, B, Q, R, ts)[0] - Kc[0]).max() / np.abs(Kc).max() for ts in (1e-3, 1e-4)]
    assert errs[1] < 1e-2
    assert errs[0] / errs[1] == pytest.approx(10.0, rel=0.1)


def test_poles_must_come_in_conjugate_pairs():
    """An unpaired complex pole, a wrong count or a non-finite pole raises DesignError."""
    with pytest.raises(DesignError, match="complex-conjugate pairs"):
        check_poles([-1 + 1j, -1 + 1j, -2, -3])
    with pytest.raises(DesignError, match="expected 4 poles"):
        check_poles([-1, -2, -3])
    with pytest.raises(DesignError, match="finite"):
        check_poles([-1, -2, -3, np.inf])
    np.testing.assert_array_equal(check_poles([-1 + 1j, -1 - 1j, -2, -3]), [-1 + 1j, -1 - 1j, -2, -3])


def test_shared_equilibria_are_read_only():
    """UPRIGHT and HANGING, used as default arguments everywhere, cannot be changed in place."""
    for x in (UPRIGHT, HANGING):
        with pytest.raises(ValueError, match="read-only"):
            x[0] = 1.0
    assert UPRIGHT.tolist() == [0.0, 0.0, 0.0, 0.0] and HANGING[1] == np.pi
