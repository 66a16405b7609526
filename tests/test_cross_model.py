"""Pinocchio against the closed forms of the three sources, at 1000 seeded random states.

Inertia assumptions that make the models equal:

* textbook (15.9) and Kasahara (14) = the package's PLANAR model (``rig.planar()``);
* Acosta (2.4) = the package's PHYSICAL model of a slender rod (``Jyy = Jxx``, ``Jzz = 0``),
  which every preset is.

Where the assumptions differ, the difference is proved to be exactly the named term.
Relative errors are taken against a per-state scale of the reference quantity (stated in
each helper); the tolerance is 1e-12 everywhere except the finite-difference check.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest

from furuta_pin import get_rig, load_model, preset_names
from furuta_pin.description.rig import Rig
from furuta_pin.model.closed_form import acosta as ac
from furuta_pin.model.closed_form import hernandez_guzman as hg
from furuta_pin.model.closed_form import kasahara as ka
from furuta_pin.model.linear import UPRIGHT, linearise

N = 1000
TOL = 1e-12
PRESETS = preset_names()
SWAP = np.array([[0.0, 1.0], [1.0, 0.0]])  # package (arm, pend) <-> Acosta (pend, arm)
TK = np.diag([1.0, -1.0])  # d q_kasahara / d q_package


def thick_rig() -> Rig:
    """The default rig with a thick pendulum: ``Jzz = J1 / 2`` (not a slender rod), ``Jyy = Jxx``."""
    rig = get_rig("hernandez_guzman")
    j1 = rig.J1
    return dataclasses.replace(rig, name="thick", pend_inertia=(j1, j1, 0.5 * j1))


def rig_of(name: str) -> Rig:
    """A preset or the thick test rig."""
    return thick_rig() if name == "thick" else get_rig(name)


@cache
def states(seed: int = 20240501) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded angles over several turns, velocities up to 30 rad/s, unit-scale torques."""
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-3 * np.pi, 3 * np.pi, (N, 2))
    V = rng.uniform(-30.0, 30.0, (N, 2))
    U = rng.uniform(-1.0, 1.0, N)
    return Q, V, U


@dataclasses.dataclass(frozen=True)
class PinBatch:
    """Pinocchio's quantities at the batch of states (package coordinates)."""

    M: np.ndarray
    C: np.ndarray
    g: np.ndarray
    nle: np.ndarray
    qdd: np.ndarray  # aba under tau = (scale * U, 0)
    E: np.ndarray
    tau_scale: float


@cache
def pin_batch(name: str, inertia_model: str) -> PinBatch:
    """Evaluate Pinocchio once per (rig, inertia model)."""
    rig = rig_of(name).replace(inertia_model=inertia_model)
    model = load_model(rig)
    Q, V, U = states()
    tau_scale = rig.pend_mass * rig.g * rig.pend_com  # torques of the gravity's size
    M = np.array([model.mass_matrix(q) for q in Q])
    C = np.array([model.coriolis_matrix(q, v) for q, v in zip(Q, V)])
    g = np.array([model.gravity(q) for q in Q])
    nle = np.array([model.nonlinear_effects(q, v) for q, v in zip(Q, V)])
    qdd = np.array([model.aba(q, v, np.array([tau_scale * u, 0.0])) for q, v, u in zip(Q, V, U)])
    E = np.array([model.energy(q, v) for q, v in zip(Q, V)])
    return PinBatch(M, C, g, nle, qdd, E, tau_scale)


def rel_mat(A: np.ndarray, R: np.ndarray) -> float:
    """max over states of max|A - R| / max|R| (per-state max-abs of the reference matrix)."""
    scale = np.abs(R).reshape(len(R), -1).max(axis=1)
    return float((np.abs(A - R).reshape(len(R), -1).max(axis=1) / scale).max())


def rel_vec(a: np.ndarray, r: np.ndarray, scale: np.ndarray | float) -> float:
    """max over states of max|a - r| / scale."""
    return float((np.abs(a - r).reshape(len(a), -1).max(axis=1) / scale).max())


def c_scale(b: PinBatch, V: np.ndarray) -> np.ndarray:
    """Scale of a velocity-term matrix: max|M| max|v| (C is dM/dq contracted with v, and M is trigonometric)."""
    return np.abs(b.M).reshape(len(V), -1).max(axis=1) * np.abs(V).max(axis=1)


def acc_scale(b: PinBatch, U: np.ndarray) -> np.ndarray:
    """Size of the terms that make an acceleration: max|M^-1| (max|C v + g| + |tau|)."""
    minv = np.abs(np.linalg.inv(b.M)).reshape(N, -1).max(axis=1)
    return minv * (np.abs(b.nle).max(axis=1) + b.tau_scale * np.abs(U))


# ----------------------------------------------------------------------------- textbook (15.9)
@pytest.mark.parametrize("name", PRESETS)
def test_textbook_equals_pinocchio_planar(name: str) -> None:
    """(15.9) M, C, C v, g, ABA and E of (15.10) equal Pinocchio's planar model to 1e-12 relative."""
    b = pin_batch(name, "planar")
    rig = rig_of(name)
    p = hg.TextbookParams.from_rig(rig)
    Q, V, U = states()
    C = hg.coriolis_matrix(p, Q, V)
    Cv = np.einsum("nij,nj->ni", C, V)
    mgl = p.m1 * p.g * p.l1
    assert rel_mat(hg.mass_matrix(p, Q), b.M) < TOL
    assert rel_vec(C, b.C, c_scale(b, V)) < TOL
    assert rel_vec(Cv + hg.gravity(p, Q), b.nle, c_scale(b, V) * np.abs(V).max(axis=1) + mgl) < TOL
    assert rel_vec(hg.gravity(p, Q), b.g, mgl) < TOL
    qdd = hg.forward_dynamics(p, Q, V, b.tau_scale * U)
    assert rel_vec(qdd, b.qdd, acc_scale(b, U)) < TOL
    kin = 0.5 * np.einsum("ni,nij,nj->n", V, b.M, V)
    assert rel_vec(hg.energy(p, Q, V), b.E, kin + 2 * mgl) < TOL


@pytest.mark.parametrize("name", PRESETS)
def test_textbook_linear_model_equals_pinocchio_jacobian(name: str) -> None:
    """(15.18) equals the Jacobian of Pinocchio's planar ABA at the upright, after the (15.13) reordering."""
    rig = rig_of(name)
    A, B = linearise(load_model(rig.planar()), UPRIGHT)
    At, Bt = hg.linear_model(hg.TextbookParams.from_rig(rig))
    P = np.eye(4)[[0, 2, 1, 3]]  # package -> textbook
    assert np.abs(P @ A @ P.T - At).max() < TOL * np.abs(At).max()
    assert np.abs(P @ B - Bt).max() < TOL * np.abs(Bt).max()
    x = np.arange(4.0) + 1.0
    assert np.array_equal(hg.from_textbook_state(hg.to_textbook_state(x)), x)
    assert np.array_equal(hg.to_textbook_state(x), P @ x)


# ----------------------------------------------------------------------------- Kasahara (14)-(16)
@pytest.mark.parametrize("name", PRESETS)
def test_kasahara_equals_pinocchio_planar_in_package_coordinates(name: str) -> None:
    """T^T D T, T^T C T, T^T g of (14)-(16) equal Pinocchio's planar M, C, g to 1e-12 relative."""
    b = pin_batch(name, "planar")
    rig = rig_of(name)
    p = ka.KasaharaParams.from_rig(rig)
    Q, V, _ = states()
    assert rel_mat(ka.package_mass_matrix(p, Q), b.M) < TOL
    assert rel_vec(ka.package_coriolis(p, Q, V), b.C, c_scale(b, V)) < TOL
    assert rel_vec(ka.package_gravity(p, Q), b.g, p.P4 * p.g) < TOL


@pytest.mark.parametrize("name", PRESETS)
def test_kasahara_equals_pinocchio_planar_in_kasahara_coordinates(name: str) -> None:
    """(14)-(18) at (theta, pi - theta_pend) equal T M T, T C T, T g and T qdd of Pinocchio to 1e-12."""
    b = pin_batch(name, "planar")
    rig = rig_of(name)
    p = ka.KasaharaParams.from_rig(rig)
    Q, V, U = states()
    Xk = ka.from_package_state(np.hstack((Q, V)))
    qk, vk = Xk[:, :2], Xk[:, 2:]
    assert np.allclose(qk[:, 1], np.pi - Q[:, 1], rtol=0, atol=1e-15 * np.pi * 4)
    assert rel_mat(ka.mass_matrix(p, qk), TK @ b.M @ TK) < TOL
    assert rel_vec(ka.coriolis_matrix(p, qk, vk), TK @ b.C @ TK, c_scale(b, V)) < TOL
    assert rel_vec(ka.gravity(p, qk), b.g @ TK, p.P4 * p.g) < TOL
    qdd_k = ka.forward_dynamics(p, qk, vk, b.tau_scale * U)
    assert rel_vec(qdd_k, b.qdd @ TK, acc_scale(b, U)) < TOL
    kin = 0.5 * np.einsum("ni,nij,nj->n", V, b.M, V)
    assert rel_vec(ka.energy(p, qk, vk) - p.P4 * p.g, b.E, kin + 2 * p.P4 * p.g) < TOL
    back = ka.to_package_state(Xk)
    assert np.abs(back - np.hstack((Q, V))).max() < 1e-15 * 4 * np.pi


@pytest.mark.parametrize("name", PRESETS)
def test_kasahara_linear_model_equals_pinocchio_jacobian(name: str) -> None:
    """(21) equals Pinocchio's planar Jacobian at the upright mapped to (theta, dtheta, phi - pi, dphi)."""
    rig = rig_of(name)
    A, B = linearise(load_model(rig.planar()), UPRIGHT)
    Ak, Bk = ka.linear_model(ka.KasaharaParams.from_rig(rig))
    S = np.diag([1.0, 1.0, -1.0, -1.0]) @ np.eye(4)[[0, 2, 1, 3]]  # package -> Kasahara (19) order
    assert np.abs(S @ A @ np.linalg.inv(S) - Ak).max() < TOL * np.abs(Ak).max()
    assert np.abs(S @ B - Bk).max() < TOL * np.abs(Bk).max()


# ----------------------------------------------------------------------------- Acosta (2.4)-(2.26)
@pytest.mark.parametrize("name", PRESETS)
def test_acosta_equals_pinocchio_physical_slender_rod(name: str) -> None:
    """(2.8), (2.11), dV/dq, (2.15)-(2.16) (corrected Delta) and the energy equal Pinocchio's physical model."""
    rig = rig_of(name)
    jxx, jyy, jzz = rig.pend_inertia
    assert jyy == jxx and jzz == 0.0  # the slender-rod assumption under which they are equal
    b = pin_batch(name, "physical")
    K = 7.4
    p = ac.AcostaParams.from_rig(rig, K=K)
    Q, V, U = states()
    qa, va = Q[:, ::-1], V[:, ::-1]
    assert rel_mat(ac.mass_matrix(p, qa), SWAP @ b.M @ SWAP) < TOL
    assert rel_vec(ac.coriolis_matrix(p, qa, va), SWAP @ b.C @ SWAP, c_scale(b, V)) < TOL
    assert rel_vec(ac.potential_gradient(p, qa), b.g[:, ::-1], p.mgl) < TOL
    u = b.tau_scale * U / K  # tau = K u
    assert rel_vec(ac.accelerations(p, qa, va, u), b.qdd[:, ::-1], acc_scale(b, U)) < TOL
    kin = 0.5 * np.einsum("ni,nij,nj->n", V, b.M, V)
    assert rel_vec(ac.energy(p, qa, va), b.E, kin + 2 * p.mgl) < TOL
    X = np.hstack((Q, V))
    assert np.array_equal(ac.to_package_state(ac.from_package_state(X)), X)
    assert np.array_equal(ac.from_package_state(X)[:, :2], qa)


@pytest.mark.parametrize("name", PRESETS)
def test_hamilton_equations_agree_with_aba(name: str) -> None:
    """(2.23)-(2.26) at p = M v give dq = v and dp = dM/dt v + M qdd (Pinocchio) to 1e-12 relative."""
    rig = rig_of(name)
    model = load_model(rig)
    K = 2.0
    p = ac.AcostaParams.from_rig(rig, K=K)
    Q, V, U = states()
    n = 200  # mass_matrix_dot costs three RNEA derivative passes
    qa, va = Q[:n, ::-1], V[:n, ::-1]
    mom = ac.momentum(p, qa, va)
    dq, dp = ac.hamilton_rhs(p, qa, mom, U[:n] / K)
    qdd = np.array([model.aba(q, v, np.array([u, 0.0])) for q, v, u in zip(Q[:n], V[:n], U[:n])])
    Md = np.array([model.mass_matrix_dot(q, v) for q, v in zip(Q[:n], V[:n])])
    M = np.array([model.mass_matrix(q) for q in Q[:n]])
    dp_ref = (np.einsum("nij,nj->ni", Md, V[:n]) + np.einsum("nij,nj->ni", M, qdd))[:, ::-1]
    assert rel_vec(dq, va, np.abs(va).max(axis=1)) < TOL
    scale = np.abs(Md).reshape(n, -1).max(axis=1) * np.abs(V[:n]).max(axis=1) + p.mgl + np.abs(U[:n])
    assert rel_vec(dp, dp_ref, scale) < TOL
    H = ac.hamiltonian(p, qa, mom)
    E = np.array([model.energy(q, v) for q, v in zip(Q[:n], V[:n])])
    assert rel_vec(H, E, np.abs(H) + p.mgl) < TOL


# ----------------------------------------------------------------------------- the differing terms
def rotary_terms(rig: Rig, Q: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dM = [[h(p), 0], [0, 0]] with h = Jzz cos^2 p + Jyy sin^2 p, and its Christoffel dC.

    With ``h' = (Jyy - Jzz) sin 2p``: dC = [[h' dp / 2, h' da / 2], [-h' da / 2, 0]].
    """
    _, jyy, jzz = rig.pend_inertia
    pend = Q[:, 1]
    h = jzz * np.cos(pend) ** 2 + jyy * np.sin(pend) ** 2
    hp = 0.5 * (jyy - jzz) * np.sin(2 * pend)
    dM = np.zeros((len(Q), 2, 2))
    dM[:, 0, 0] = h
    dC = np.zeros((len(Q), 2, 2))
    dC[:, 0, 0] = hp * V[:, 1]
    dC[:, 0, 1] = hp * V[:, 0]
    dC[:, 1, 0] = -hp * V[:, 0]
    return dM, dC


@pytest.mark.parametrize("name", PRESETS + ["thick"])
def test_physical_minus_planar_is_the_rotary_term(name: str) -> None:
    """M_phys - M_planar = [[Jzz cos^2 p + Jyy sin^2 p, 0], [0, 0]] and C differs by its Christoffel term, to 1e-12."""
    ph, pl = pin_batch(name, "physical"), pin_batch(name, "planar")
    rig = rig_of(name)
    Q, V, _ = states()
    dM, dC = rotary_terms(rig, Q, V)
    m_scale = np.abs(ph.M).reshape(N, -1).max(axis=1)
    assert rel_vec(ph.M - pl.M, dM, m_scale) < TOL
    assert rel_vec(ph.C - pl.C, dC, c_scale(ph, V)) < TOL
    # the term is far above the tolerance, so equating the two models would fail
    assert (np.abs(dM[:, 0, 0]) / m_scale).max() > 1e6 * TOL
    assert rel_mat(pl.M, ph.M) > 1e6 * TOL


@pytest.mark.parametrize("name", PRESETS + ["thick"])
def test_physical_minus_planar_aba_is_consistent(name: str) -> None:
    """M_phys (qdd_phys - qdd_planar) = -(dM qdd_planar + dC v): the ABA difference is exactly the rotary term."""
    ph, pl = pin_batch(name, "physical"), pin_batch(name, "planar")
    Q, V, U = states()
    dM, dC = rotary_terms(rig_of(name), Q, V)
    left = np.einsum("nij,nj->ni", ph.M, ph.qdd - pl.qdd)
    right = -(np.einsum("nij,nj->ni", dM, pl.qdd) + np.einsum("nij,nj->ni", dC, V))
    scale = np.abs(ph.nle).max(axis=1) + ph.tau_scale * np.abs(U)
    assert rel_vec(left, right, scale) < TOL
    assert (np.abs(ph.qdd - pl.qdd).max(axis=1) / acc_scale(ph, U)).max() > 1e6 * TOL


def test_acosta_against_a_thick_pendulum_differs_by_jzz_cos2() -> None:
    """With Jzz != 0 (Jyy = Jxx) Pinocchio's physical M11 exceeds Acosta's M22 by exactly Jzz cos^2 p."""
    rig = thick_rig()
    b = pin_batch("thick", "physical")
    p = ac.AcostaParams.from_rig(rig)
    Q, V, U = states()
    qa, va = Q[:, ::-1], V[:, ::-1]
    jzz = rig.pend_inertia[2]
    dM = SWAP @ b.M @ SWAP - ac.mass_matrix(p, qa)
    expect = np.zeros_like(dM)
    expect[:, 1, 1] = jzz * np.cos(Q[:, 1]) ** 2
    scale = np.abs(b.M).reshape(N, -1).max(axis=1)
    assert rel_vec(dM, expect, scale) < TOL
    # its Christoffel term: h = Jzz cos^2 p, h' = -Jzz sin 2p, in Acosta's order (pend, arm)
    hp = -0.5 * jzz * np.sin(2 * Q[:, 1])
    dC_expect = np.zeros_like(dM)
    dC_expect[:, 1, 1] = hp * V[:, 1]  # h'/2 dq1 (dq1 = pendulum rate)
    dC_expect[:, 1, 0] = hp * V[:, 0]  # h'/2 dq2 (dq2 = arm rate)
    dC_expect[:, 0, 1] = -hp * V[:, 0]
    dC = SWAP @ b.C @ SWAP - ac.coriolis_matrix(p, qa, va)
    assert rel_vec(dC, dC_expect, c_scale(b, V)) < TOL
    assert (jzz * np.cos(Q[:, 1]) ** 2 / scale).max() > 1e6 * TOL


# ----------------------------------------------------------------------------- structure
@pytest.mark.parametrize("inertia_model", ["physical", "planar"])
@pytest.mark.parametrize("name", PRESETS)
def test_mass_matrix_symmetric_positive_definite(name: str, inertia_model: str) -> None:
    """Pinocchio's M is exactly symmetric and its smallest eigenvalue is positive (above 1e-9 of the largest)."""
    M = pin_batch(name, inertia_model).M
    assert np.array_equal(M, np.swapaxes(M, 1, 2))
    w = np.linalg.eigvalsh(M)
    assert (w[:, 0] / w[:, 1]).min() > 1e-9
    assert w[:, 0].min() > 0.0


@pytest.mark.parametrize("inertia_model", ["physical", "planar"])
@pytest.mark.parametrize("name", ["hernandez_guzman", "thick"])
def test_mdot_minus_2c_is_skew_and_mdot_matches_finite_differences(name: str, inertia_model: str) -> None:
    """mass_matrix_dot equals the closed form and central differences of M along v; dM/dt - 2C is skew."""
    rig = rig_of(name).replace(inertia_model=inertia_model)
    model = load_model(rig)
    Q, V, _ = states()
    n = 200
    p = hg.TextbookParams.from_rig(rig)
    jyy, jzz = (rig.pend_inertia[1], rig.pend_inertia[2]) if inertia_model == "physical" else (0.0, 0.0)
    for q, v in zip(Q[:n], V[:n]):
        Md = model.mass_matrix_dot(q, v)
        C = model.coriolis_matrix(q, v)
        S = Md - 2 * C
        scale = np.abs(model.mass_matrix(q)).max() * np.abs(v).max()  # the size of dM/dt and C terms
        assert np.abs(S + S.T).max() < TOL * scale
        # closed form of dM/dt: d/dt of (15.9) plus the rotary term's (Jyy - Jzz) sin 2p dp
        s2, sp = np.sin(2 * q[1]), np.sin(q[1])
        Md_cf = np.array(
            [
                [(p.m1 * p.l1**2 + jyy - jzz) * s2 * v[1], -p.m1 * p.l1 * p.L0 * sp * v[1]],
                [-p.m1 * p.l1 * p.L0 * sp * v[1], 0.0],
            ]
        )
        assert np.abs(Md - Md_cf).max() < TOL * scale
        # central differences with step h along v: truncation ~ (h |v|)^2 |M| / 6 < 1e-9 |M|
        h = 1e-5 / max(np.abs(v).max(), 1.0)
        fd = (model.mass_matrix(q + h * v) - model.mass_matrix(q - h * v)) / (2 * h)
        assert np.abs(Md - fd).max() < 1e-8 * scale


@pytest.mark.parametrize("inertia_model", ["physical", "planar"])
@pytest.mark.parametrize("name", PRESETS)
def test_aba_inverts_rnea(name: str, inertia_model: str) -> None:
    """aba(q, v, rnea(q, v, a)) returns a to 1e-12 relative, and rnea(q, v, aba(q, v, tau)) returns tau."""
    b = pin_batch(name, inertia_model)
    model = load_model(rig_of(name).replace(inertia_model=inertia_model))
    Q, V, U = states()
    rng = np.random.default_rng(7)
    A = rng.uniform(-100.0, 100.0, (N, 2))
    tau_a = np.array([model.rnea(q, v, a) for q, v, a in zip(Q, V, A)])
    out = np.array([model.aba(q, v, t) for q, v, t in zip(Q, V, tau_a)])
    # an error of one rounding in tau moves a by |M^-1| |tau|: the scale of the round trip
    minv = np.abs(np.linalg.inv(b.M)).reshape(N, -1).max(axis=1)
    assert rel_vec(out, A, minv * (np.abs(tau_a).max(axis=1) + np.abs(b.nle).max(axis=1))) < TOL
    tau = np.array([model.rnea(q, v, a) for q, v, a in zip(Q, V, b.qdd)])
    expect = np.stack((b.tau_scale * U, np.zeros(N)), axis=1)
    assert rel_vec(tau, expect, np.abs(b.nle).max(axis=1) + b.tau_scale) < TOL
