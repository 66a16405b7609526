"""The closed forms against their own printed numbers, and the typos found in them.

Printed numbers are checked against their printed rounding: a value printed with n
significant digits is "reproduced" when the recomputation lies within half a unit of
its last digit, and "not reproduced" when it lies outside that.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from furuta_pin import RigError, get_rig, load_model
from furuta_pin.model.closed_form import acosta as ac
from furuta_pin.model.closed_form import hernandez_guzman as hg
from furuta_pin.model.closed_form import kasahara as ka


def half_unit(printed: float, digits: int) -> float:
    """Half a unit of the last of ``digits`` significant digits of ``printed``."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(printed))) - digits + 1)


def rng_states(n: int = 500, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded states over all angles and velocities up to 30 rad/s."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (n, 2)), rng.uniform(-30, 30, (n, 2)), rng.uniform(-1, 1, n)


# ============================================================================ Hernandez-Guzman
def test_section_15_5_pendulum_inertia_is_not_the_printed_one() -> None:
    """J1 = I_C + I_1 of section 15.5 is 1.2330e-4, not the printed 1.845e-4 (which is m1 l1^2 / 2)."""
    s = hg.section_15_5()
    assert abs(s.J1 - 1.2330e-4) < half_unit(1.2330e-4, 5)
    assert abs(s.J1 - 1.845e-4) > 1000 * half_unit(1.845e-4, 4)
    # the printed value is reproduced by m1 l1^2 / 2 instead
    assert abs(0.5 * 0.02218 * 0.129**2 - 1.845e-4) < half_unit(1.845e-4, 4)


def test_section_15_5_arm_inertia_is_not_the_printed_one() -> None:
    """I0 = I_r + I_s of section 15.5 is 2.4005e-4, not the printed 2.3849e-4."""
    s = hg.section_15_5()
    assert abs(s.I_r - 2.3828e-5) < half_unit(2.3828e-5, 5)
    assert abs(s.I_s - 2.16225e-4) < 1e-12
    assert abs(s.I0 - 2.4005e-4) < half_unit(2.4005e-4, 5)
    assert abs(s.I0 - 2.3849e-4) > 100 * half_unit(2.3849e-4, 5)


def test_section_15_6_numbers_follow_from_table_15_1() -> None:
    """b = 93.9951 and d(a + bh) = -1.2186e5 printed in section 15.6 follow from Table 15.1 via (15.18), (15.19)."""
    p = hg.TextbookParams.table_15_1()
    _, b, _, _ = hg.abcd(p)
    gain, _ = hg.flatness_gain(p)
    assert abs(b - 93.9951) < half_unit(93.9951, 6)
    assert abs(gain - (-1.2186e5)) < half_unit(1.2186e5, 5)
    assert gain < 0  # the negative gain of (15.20)


def test_abcd_are_the_entries_of_linear_model() -> None:
    """(15.18)'s A[1, 2], A[3, 2], B[1], B[3] are a, b, c, d of section 15.4, and det C_o matches its closed form."""
    p = hg.TextbookParams.from_rig(get_rig())
    A, B = hg.linear_model(p)
    a, b, c, d = hg.abcd(p)
    assert (A[1, 2], A[3, 2], B[1, 0], B[3, 0]) == (a, b, c, d)
    Co = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(4)])
    det_cf = p.m1**4 * p.l1**4 * p.L0**2 * p.g**2 / p.det0**4
    assert abs(np.linalg.det(Co) - det_cf) < 1e-9 * det_cf


def test_homoclinic_velocity_lies_on_e_zero_and_printed_15_11_does_not() -> None:
    """sqrt(2 m1 g l1 (1 - cos) / J) gives E = 0; (15.11) as printed gives E = m1 g l1 ((1-cos)^2 - (1-cos))."""
    p = hg.TextbookParams.from_rig(get_rig())
    th1 = np.linspace(-2 * np.pi, 2 * np.pi, 101)
    zeros = np.zeros_like(th1)
    q = np.stack((zeros, th1), axis=-1)
    mgl = p.m1 * p.g * p.l1
    for sign in (1.0, -1.0):
        dq = np.stack((zeros, sign * hg.homoclinic_velocity(p, th1)), axis=-1)
        assert np.abs(hg.energy(p, q, dq)).max() < 1e-12 * mgl
    dq_pr = np.stack((zeros, hg.homoclinic_velocity_printed(p, th1)), axis=-1)
    one_c = 1.0 - np.cos(th1)
    assert np.abs(hg.energy(p, q, dq_pr) - mgl * (one_c**2 - one_c)).max() < 1e-12 * mgl
    assert hg.energy(
        p, np.array([0.0, np.pi]), np.array([0.0, hg.homoclinic_velocity_printed(p, np.pi)])
    ) == (pytest.approx(2 * mgl, rel=1e-12))


def test_swing_up_F_is_det_M_times_free_arm_acceleration() -> None:
    """F of (15.10) satisfies det M ddth0 = F + (J1 + m1 l1^2) tau, so (15.10)'s det(dM/dt) must be det M."""
    p = hg.TextbookParams.from_rig(get_rig())
    Q, V, U = rng_states()
    qdd = hg.forward_dynamics(p, Q, V, U)
    detM = np.linalg.det(hg.mass_matrix(p, Q))
    lhs = detM * qdd[:, 0]
    rhs = hg.energy_control_F(p, Q, V) + (p.J1 + p.m1 * p.l1**2) * U
    scale = np.abs(hg.energy_control_F(p, Q, V)).max() + (p.J1 + p.m1 * p.l1**2)
    assert np.abs(lhs - rhs).max() < 1e-12 * scale
    # det(dM/dt) (Pinocchio's planar dM/dt) = -(m1 l1 L0 dth1 sin th1)^2 <= 0, zero at rest: not a denominator
    model = load_model(get_rig().planar())
    k = p.m1 * p.l1 * p.L0
    for q, v in zip(Q[:50], V[:50]):
        det_md = np.linalg.det(model.mass_matrix_dot(q, v))
        assert abs(det_md + (k * v[1] * np.sin(q[1])) ** 2) < 1e-12 * (k * np.abs(v).max()) ** 2
        assert np.linalg.det(model.mass_matrix_dot(q, np.zeros(2))) == 0.0


def test_textbook_vectorised_matches_single_states() -> None:
    """Batched forward_dynamics equals per-state evaluation bit for bit, energy to rounding."""
    p = hg.TextbookParams.from_rig(get_rig())
    Q, V, U = rng_states(20)
    batch = hg.forward_dynamics(p, Q, V, U)
    single = np.array([hg.forward_dynamics(p, q, v, u) for q, v, u in zip(Q, V, U)])
    assert np.array_equal(batch, single)
    E1 = np.array([hg.energy(p, q, v) for q, v in zip(Q, V)])
    assert np.abs(hg.energy(p, Q, V) - E1).max() < 4 * np.finfo(float).eps * np.abs(E1).max()


def test_textbook_params_reject_bad_input() -> None:
    """TextbookParams refuses non-positive or non-finite values with a RigError naming the field."""
    with pytest.raises(RigError, match="'m1'.*> 0"):
        hg.TextbookParams(I0=1e-4, L0=0.1, m1=-0.02, l1=0.1, J1=1e-4)
    with pytest.raises(RigError, match="'J1'.*>= 0"):
        hg.TextbookParams(I0=1e-4, L0=0.1, m1=0.02, l1=0.1, J1=float("nan"))
    with pytest.raises(ValueError, match="length 2"):
        hg.mass_matrix(hg.TextbookParams.table_15_1(), np.zeros(3))
    with pytest.raises(ValueError, match="length 4"):
        hg.to_textbook_state(np.zeros(3))


def test_textbook_from_rig_reads_the_rig() -> None:
    """TextbookParams.from_rig of the default preset equals Table 15.1 (the preset's source)."""
    assert hg.TextbookParams.from_rig(get_rig("hernandez_guzman")) == hg.TextbookParams.table_15_1()


# ============================================================================ Kasahara
def _rounding_box_range(P: ka.KasaharaParams, g: float) -> np.ndarray:
    """(min, max) of (A[1,2], A[3,2], B[1], B[3], d) over the rounding box of the printed P1..P5.

    Every entry is monotone in each P on the box (signs of the partial derivatives are
    fixed), so the extremes are at the corners.
    """
    halves = [half_unit(v, 4) for v in (P.P1, P.P2, P.P3, P.P4, P.P5)]
    vals = []
    for signs in itertools.product((-1.0, 1.0), repeat=5):
        Pc = ka.KasaharaParams(
            *[v + s * h for v, s, h in zip((P.P1, P.P2, P.P3, P.P4, P.P5), signs, halves)], g=g
        )
        A, B = ka.linear_model(Pc)
        vals.append((A[1, 2], A[3, 2], B[1, 0], B[3, 0], float(ka.determinant(Pc, np.pi))))
    vals = np.array(vals)
    return np.stack((vals.min(axis=0), vals.max(axis=0)))


def test_kasahara_22_from_printed_P() -> None:
    """(22) from the printed P1..P5 (g = 9.81): 78.868, 93.280, 45.251, 20.947 and d = 0.00146559."""
    A, B = ka.linear_model(ka.KasaharaParams.printed())
    got = (A[1, 2], A[3, 2], B[1, 0], B[3, 0], float(ka.determinant(ka.KasaharaParams.printed(), np.pi)))
    d = 0.03631 * 0.03065 + 0.03631 * 0.03567 - 0.03070**2  # (19) at phi = pi, by hand
    by_hand = (
        0.03070 * 0.3838 * 9.81 / d,
        0.03631 * 0.3838 * 9.81 / d,
        (0.03065 + 0.03567) / d,
        0.03070 / d,
        d,
    )
    for x, e in zip(got, by_hand):
        assert abs(x - e) < 1e-13 * e
    for x, reported in zip(got, (78.86787, 93.27988, 45.25143, 20.94721, 0.001465589)):
        assert abs(x - reported) < half_unit(reported, 7)
    assert A[0, 1] == A[2, 3] == 1.0 and np.count_nonzero(A) == 4


def test_kasahara_22_printed_digits_versus_rounding_of_P() -> None:
    """With g = 9.81 the printed 93.20 lies outside the range allowed by the P's rounding; the others lie inside."""
    lo, hi = _rounding_box_range(ka.KasaharaParams.printed(), 9.81)
    printed = (*ka.PRINTED_A, *ka.PRINTED_B, ka.PRINTED_D)
    digits = (4, 4, 4, 7, 4)
    inside = [
        lo[i] - half_unit(v, n) <= v <= hi[i] + half_unit(v, n)
        for i, (v, n) in enumerate(zip(printed, digits))
    ]
    assert inside == [True, False, True, True, True]
    assert lo[1] - 93.20 > 0.015  # 93.20 misses the interval [93.217, 93.343] by more than its own rounding


def test_kasahara_22_is_consistent_with_g_9_80() -> None:
    """With g = 9.80 all printed entries of (22) lie inside the range allowed by the P's rounding."""
    lo, hi = _rounding_box_range(ka.KasaharaParams.printed(), 9.80)
    printed = (*ka.PRINTED_A, *ka.PRINTED_B, ka.PRINTED_D)
    digits = (4, 4, 4, 7, 4)
    for i, (v, n) in enumerate(zip(printed, digits)):
        assert lo[i] - half_unit(v, n) <= v <= hi[i] + half_unit(v, n)
    # the g range that admits both A entries: [9.7944, 9.8087] (excludes 9.81)
    lo1, hi1 = _rounding_box_range(ka.KasaharaParams.printed(), 1.0)
    g_lo = max((78.82 - 0.005) / hi1[0], (93.20 - 0.005) / hi1[1])
    g_hi = min((78.82 + 0.005) / lo1[0], (93.20 + 0.005) / lo1[1])
    assert 9.794 < g_lo < 9.795 and 9.808 < g_hi < 9.809


def test_kasahara_printed_P_are_not_those_of_section_4() -> None:
    """P1..P5 from the section-4 masses and lengths are 1.6268e-4, 2.37e-4, 1.896e-4, 2.37e-3, 1.76e-4, not the printed."""
    computed = ka.section4_parts().P_from_section4
    printed = ka.KasaharaParams.printed()
    expect = (1.6268e-4, 2.37e-4, 1.896e-4, 2.37e-3, 1.76e-4)
    for name, e in zip(("P1", "P2", "P3", "P4", "P5"), expect):
        c, pr = getattr(computed, name), getattr(printed, name)
        assert abs(c - e) < 1e-12
        assert pr / c > 100  # every printed P is over a hundred times the recomputed one
    # P4 = m_p l_p = 0.3838 needs l_p = 16.2 m; P2 = m_p l_p^2 = 0.03065 needs l_p = 1.14 m
    assert abs(printed.P4 / 2.37e-2 - 16.19) < 0.01
    assert abs(math.sqrt(printed.P2 / 2.37e-2) - 1.137) < 0.001
    # yet P3 / P4 = L_a holds: the printed P's are mutually consistent with L_a = 0.08 only
    assert abs(printed.P3 / printed.P4 - 8.0e-2) < half_unit(8.0e-2, 2)


def test_kasahara_section_4_arithmetic() -> None:
    """Section 4: I_hub, I_opt, l_a reproduce; I_enc, I_pla are truncated; m_a and I_a do not reproduce."""
    s = ka.section4_parts()
    assert abs(s.I_hub - 9.10e-8) < half_unit(9.10e-8, 3)
    assert abs(s.I_opt - 1.82e-6) < half_unit(1.82e-6, 3)
    assert abs(s.l_a - 3.10e-2) < half_unit(3.10e-2, 3)
    # I_enc = 2.016e-8 rounds to 2.02e-8 and I_pla = 4.606e-6 to 4.61e-6: printed truncated
    assert abs(s.I_enc - 2.016125e-8) < 1e-15 and abs(s.I_enc - 2.01e-8) > half_unit(2.01e-8, 3)
    assert abs(s.I_pla - 4.6061e-6) < 1e-10 and abs(s.I_pla - 4.60e-6) > half_unit(4.60e-6, 3)
    # m_a = m_hub + m_opt + m_pla + m_mot = 4.31e-2 (4.71e-2 with m_enc), printed 4.32e-2
    assert abs(s.m_a - 4.31e-2) < 1e-15 and abs(s.m_a - 4.32e-2) > half_unit(4.32e-2, 3)
    # I_a by the printed sum with l1 = l_a: 2.738e-5, printed 1.10e-5
    assert abs(s.I_a - 2.7384e-5) < half_unit(2.7384e-5, 5)
    assert s.I_a / 1.10e-5 > 2.4


def test_kasahara_I_a_sum_cannot_reach_printed_value_for_any_l1() -> None:
    """The printed I_a sum is a quadratic in l1 whose minimum, 2.4523e-5 at l1 = 0.0404, exceeds the printed 1.10e-5."""
    m_hub, m_opt, m_pla = 6.50e-3, 16.2e-3, 9.50e-3
    s = ka.section4_parts()
    const = s.I_hub + s.I_opt + s.I_pla
    l1 = (m_opt * 0.061 + m_pla * 0.033) / (m_hub + m_opt + m_pla)
    i_min = const + m_hub * l1**2 + m_opt * (0.061 - l1) ** 2 + m_pla * (l1 - 0.033) ** 2
    assert abs(l1 - 0.040425) < 1e-6
    assert abs(i_min - 2.4523e-5) < half_unit(2.4523e-5, 5)
    assert i_min > 2 * 1.10e-5


def test_kasahara_from_physical_and_from_rig() -> None:
    """from_rig(kasahara preset) equals (13) of its fields: P1 = I_a + m_p L_a^2 ... P5 = I_p."""
    rig = get_rig("kasahara")
    p = ka.KasaharaParams.from_rig(rig)
    l_p = rig.pend_com
    assert p.P1 == pytest.approx(rig.arm_inertia + rig.pend_mass * rig.arm_length**2, rel=1e-15)
    assert p.P2 == pytest.approx(rig.pend_mass * l_p**2, rel=1e-15)
    assert p.P3 == pytest.approx(rig.pend_mass * rig.arm_length * l_p, rel=1e-15)
    assert p.P4 == pytest.approx(rig.pend_mass * l_p, rel=1e-15)
    assert p.P5 == rig.pend_inertia[0] == 1.76e-4
    d = ka.determinant(p, np.linspace(0, 2 * np.pi, 50))
    D = ka.mass_matrix(p, np.stack((np.zeros(50), np.linspace(0, 2 * np.pi, 50)), axis=-1))
    assert np.abs(d - np.linalg.det(D)).max() < 1e-12 * np.abs(d).max()


def test_kasahara_params_reject_bad_input() -> None:
    """KasaharaParams and from_physical refuse bad values with a RigError naming the field."""
    with pytest.raises(RigError, match="'P4'"):
        ka.KasaharaParams(P1=1.0, P2=1.0, P3=1.0, P4=0.0, P5=1.0)
    with pytest.raises(RigError, match="'L_a'"):
        ka.KasaharaParams.from_physical(I_a=1e-5, m_p=0.02, L_a=float("inf"), l_p=0.1, I_p=1e-4)


# ============================================================================ Acosta
def _acosta_states(n: int = 500) -> tuple[ac.AcostaParams, np.ndarray, np.ndarray, np.ndarray]:
    p = ac.AcostaParams.from_rig(get_rig("acosta"), K=7.4)
    Q, V, U = rng_states(n)
    return p, Q, V, U


def test_acosta_2_13_as_printed_is_off_by_alpha_cos_q1_times_dq1_minus_ddq1() -> None:
    """At ABA's accelerations the corrected (2.12)-(2.13) vanish; printed (2.13) leaves alpha cos q1 (dq1 - ddq1)."""
    rig = get_rig("acosta")
    model = load_model(rig)
    p, Q, V, U = _acosta_states(200)
    qdd = np.array([model.aba(q, v, np.array([p.K * u, 0.0])) for q, v, u in zip(Q, V, U)])
    qa, va, aa = Q[:, ::-1], V[:, ::-1], qdd[:, ::-1]
    scale = np.abs(aa).max(axis=1) * (1 + p.beta) + np.abs(va).max(axis=1) ** 2 * (1 + p.alpha) + p.omega0**2
    res = ac.residual_2_12_2_13(p, qa, va, aa, U)
    assert (np.abs(res).max(axis=1) / scale).max() < 1e-12
    printed = ac.residual_2_13_printed(p, qa, va, aa, U)
    term = p.alpha * np.cos(qa[:, 0]) * (va[:, 0] - aa[:, 0])
    assert (np.abs(printed - term) / scale).max() < 1e-12
    assert (np.abs(printed) / scale).max() > 1e-2


def test_acosta_2_15_2_16_need_the_normalised_delta() -> None:
    """(2.15)-(2.16) with Delta = J(...) as printed are the ABA accelerations divided by J (dimensionally wrong)."""
    rig = get_rig("acosta")
    model = load_model(rig)
    p, Q, V, U = _acosta_states(200)
    qdd = np.array([model.aba(q, v, np.array([p.K * u, 0.0])) for q, v, u in zip(Q, V, U)])[:, ::-1]
    qa, va = Q[:, ::-1], V[:, ::-1]
    printed = ac.accelerations_printed(p, qa, va, U)
    assert np.abs(printed * p.J - qdd).max() < 1e-12 * np.abs(qdd).max()
    # scaling every inertia by lam leaves alpha, beta, omega0 and the motion unchanged, the printed form not
    lam = 3.0
    p3 = ac.AcostaParams(alpha=p.alpha, beta=p.beta, gamma=p.gamma, omega0=p.omega0, J=lam * p.J)
    assert np.array_equal(ac.accelerations(p3, qa, va, U), ac.accelerations(p, qa, va, U))
    assert (
        np.abs(ac.accelerations_printed(p3, qa, va, U) * lam - printed).max() < 1e-12 * np.abs(printed).max()
    )


def test_acosta_2_25_equals_minus_dH_dq1_by_finite_differences() -> None:
    """(2.25) as printed (with (1 + alpha^2) sin 2q1) equals -dH/dq1 from central differences of (2.21)."""
    p, Q, V, _ = _acosta_states(200)
    qa, va = Q[:, ::-1], V[:, ::-1]
    mom = ac.momentum(p, qa, va)
    _, dp = ac.hamilton_rhs(p, qa, mom, 0.0)
    h = 1e-6
    e1 = np.array([h, 0.0])
    fd = -(ac.hamiltonian(p, qa + e1, mom) - ac.hamiltonian(p, qa - e1, mom)) / (2 * h)
    scale = np.abs(ac.hamiltonian(p, qa, mom)) + p.mgl
    assert (np.abs(dp[:, 0] - fd) / scale).max() < 1e-8
    # dH/dq2 = 0 (q2 cyclic): (2.26) at u = 0
    e2 = np.array([0.0, h])
    fd2 = -(ac.hamiltonian(p, qa + e2, mom) - ac.hamiltonian(p, qa - e2, mom)) / (2 * h)
    assert (np.abs(fd2) / scale).max() < 1e-8 and np.all(dp[:, 1] == 0.0)
    # the (1 + alpha^2) sin 2q1 factor is dDelta/dq1 / J
    q1 = qa[:, 0]
    dD = (ac.delta(p, q1 + h) - ac.delta(p, q1 - h)) / (2 * h)
    assert np.abs(dD - p.J * (1 + p.alpha**2) * np.sin(2 * q1)).max() < 1e-8 * p.J


def test_acosta_partial_linearisation_2_17_2_18() -> None:
    """ABA under tau = K u(ubar) of (2.17) gives ddq2 = ubar and ddq1 of (2.18); u -> ubar -> u is the identity."""
    model = load_model(get_rig("acosta"))
    p, Q, V, U = _acosta_states(200)
    qa, va = Q[:, ::-1], V[:, ::-1]
    ubar = 50.0 * U
    u = ac.u_from_ubar(p, qa, va, ubar)
    qdd = np.array([model.aba(q, v, np.array([p.K * ui, 0.0])) for q, v, ui in zip(Q, V, u)])[:, ::-1]
    red = ac.reduced_dynamics(p, qa, va, ubar)
    scale = np.abs(qdd).max(axis=1) + np.abs(va).max(axis=1) ** 2 + p.omega0**2
    assert (np.abs(qdd - red).max(axis=1) / scale).max() < 1e-12
    assert np.abs(ac.ubar_from_u(p, qa, va, u) - ubar).max() < 1e-12 * np.abs(scale).max()


def test_acosta_routh_energy_2_19_is_conserved_by_2_18_only() -> None:
    """(2.19) stays constant along (2.18) with ubar = 0 (1e-10 of omega0^2), but not along the unforced pendulum."""
    p = ac.AcostaParams.from_rig(get_rig("acosta"))
    x0 = np.array([2.5, 0.0, 1.0, 3.0])  # (q1, q2, dq1, dq2)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate((x[2:], ac.reduced_dynamics(p, x[:2], x[2:], 0.0)))

    sol = solve_ivp(
        rhs, (0.0, 10.0), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=np.linspace(0, 10, 201)
    )
    Y = sol.y.T
    calE = ac.routh_energy(p, Y[:, :2], Y[:, 2:])
    assert np.abs(calE - calE[0]).max() < 1e-10 * p.omega0**2
    assert np.ptp(Y[:, 0]) > 1.0 and np.abs(Y[:, 3] - 3.0).max() < 1e-12
    # analytic: d calE/dt = ubar (dq2 (1 + cos 2q1 / 2) - alpha cos q1 dq1), non-zero for ubar != 0
    _, Q, V, _ = _acosta_states(100)
    qa, va = Q[:, ::-1], V[:, ::-1]
    for ubar in (0.0, 1.0):
        acc = ac.reduced_dynamics(p, qa, va, ubar)
        q1, dq1, dq2 = qa[:, 0], va[:, 0], va[:, 1]
        dE = (
            (-0.5 * np.sin(2 * q1) * dq2**2 - p.omega0**2 * np.sin(q1)) * dq1
            + dq1 * acc[:, 0]
            + dq2 * (1 + 0.5 * np.cos(2 * q1)) * acc[:, 1]
        )
        expect = ubar * (dq2 * (1 + 0.5 * np.cos(2 * q1)) - p.alpha * np.cos(q1) * dq1)
        assert np.abs(dE - expect).max() < 1e-12 * (np.abs(va).max() ** 3 + p.omega0**2 * np.abs(va).max())
    # along the true unforced dynamics (u = 0, so ubar != 0) calE is not conserved
    model = load_model(get_rig("acosta"))
    xp = ac.to_package_state(x0)
    sol = solve_ivp(
        lambda t, x: model.dynamics(x, 0.0), (0.0, 2.0), xp, method="DOP853", rtol=1e-12, atol=1e-12
    )
    end = ac.from_package_state(sol.y[:, -1])
    assert abs(ac.routh_energy(p, end[:2], end[2:]) - ac.routh_energy(p, x0[:2], x0[2:])) > 1e-3 * p.omega0**2


def test_acosta_from_physical_and_rig() -> None:
    """(2.6) from the acosta preset: alpha = m r l / J etc., with J = J_com + m l^2 = m (2l)^2 / 3 for the rod."""
    rig = get_rig("acosta")
    p = ac.AcostaParams.from_rig(rig, K=7.4)
    m, l1, r = rig.pend_mass, rig.pend_com, rig.arm_length
    J = m * (2 * l1) ** 2 / 3.0
    assert p.J == pytest.approx(J, rel=1e-14)
    assert p.alpha == pytest.approx(m * r * l1 / J, rel=1e-14)
    assert p.beta == pytest.approx((rig.arm_inertia + m * r**2) / J, rel=1e-14)
    assert p.gamma == pytest.approx(7.4 / (m * rig.g * l1), rel=1e-14)
    assert p.omega0 == pytest.approx(math.sqrt(m * rig.g * l1 / J), rel=1e-14)
    assert p.K == pytest.approx(7.4, rel=1e-14) and p.mgl == pytest.approx(m * rig.g * l1, rel=1e-14)


def test_acosta_params_reject_bad_input() -> None:
    """AcostaParams refuse bad values and an indefinite M (beta <= alpha^2) with a RigError naming the field."""
    with pytest.raises(RigError, match="'K'"):
        ac.AcostaParams.from_physical(m=0.07, l=0.07, r=0.2, J=4e-4, J_a=1e-3, K=0.0)
    with pytest.raises(RigError, match="beta > alpha"):
        ac.AcostaParams(alpha=2.0, beta=3.0, gamma=1.0, omega0=10.0, J=1e-3)
    with pytest.raises(ValueError, match="length 4"):
        ac.to_package_state(np.zeros(5))
