"""The package's QUBE-Servo 2 against Quanser's printed model and four public simulators.

docs/peers.md explains every number asserted here. The ports live in tests/peers/; each
cites the repository, commit and path it was ported from.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from peers import armandpl, common, gym_brt, quanser, quanser_interface_jl

from furuta_pin import FurutaModel, Rig, get_rig, load_model

MR, LR, MP, LP, G = 0.095, 0.085, 0.024, 0.129, 9.81  # QUBE-Servo 2 user manual, Quanser's files
L_COM = LP / 2.0
J_COM = MP * LP**2 / 12.0  # the rod's inertia about its COM
COUPLING = MP * LR * L_COM  # |M12| at the upright
ENERGY_SCALE = MP * G * LP  # [J] mp g Lp, the unit of the energy drifts

# Quanser, Qube-Servo 3 "LQR Balance Control" lab procedure, step 2: the A and B that
# setup_qube3_lqr prints (quanser/Quanser_Academic_Resources@d1e5b292fd0ae71a3968dc7afee96d3ed240add3,
# 6_teaching/1_Controls/Qube_Servo_3/sp6_pendulum_control/1b_lqr_control/digital_twin/matlab/
# lab_procedure_lqr_control.pdf, page 2; the hardware/matlab copy prints the same numbers).
QUANSER_A = np.array(
    [
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 55.1525, -4.5471, -0.1816],
        [0.0, 168.5810, -4.4942, -0.5551],
    ]
)
QUANSER_B = np.array([0.0, 0.0, 20.6755, 20.4351])
PRINT_HALF_UNIT = 0.5e-4  # every printed entry has four decimals
QUANSER_KM, QUANSER_RM = 0.0422, 7.5  # qube3_rotpen_param.m (the QUBE-Servo 3 motor)

# Quanser's state (theta, alpha) has alpha = 0 upright and M12 < 0 there: alpha = -theta_pend.
TO_QUANSER = np.diag([1.0, -1.0, 1.0, -1.0])

PORTS = {
    "gym_brt": gym_brt,
    "quanser_interface_jl": quanser_interface_jl,
    "armandpl": armandpl,
    "quanser_1_1": quanser,
}

# Each port's differences to the package, removed one at a time (cumulative), with the
# largest relative acceleration difference on the 200 seeded samples after each change.
# The first row is the port as published. docs/peers.md prints this table.
CHAINS: dict[str, list[tuple[str, dict[str, float], float]]] = {
    "gym_brt": [
        ("as published", {}, 1.423),
        ("Jr = mr Lr^2/3 (was /12)", {"Jr": MR * LR**2 / 3.0}, 0.2280),
        ("rotor + hub Jm + Jh", {"j_rotor": common.ROTOR_HUB}, 0.2183),
        ("pendulum Jyy in M11 (physical)", {"jyy": J_COM}, 0.2086),
        ("back-emf damps (sign)", {"emf_sign": 1.0}, 0.1324),
        ("Dr = 1e-3 (was 2.7e-4)", {"Dr": common.QUANSER_DR}, 0.0),
    ],
    "quanser_interface_jl": [
        ("as published", {}, 0.7270),
        ("Jp = mp Lp^2/12 in H22 (was counted twice)", {"Jp": J_COM}, 0.5142),
        ("Coriolis sin*cos terms' sign", {"coriolis_sign": 1.0}, 0.1856),
        ("pendulum Jyy in H11 (physical)", {"jyy": J_COM}, 0.1757),
        ("rotor + hub Jm + Jh", {"j_rotor": common.ROTOR_HUB}, 0.1669),
        ("br = 1e-3 (was 5e-5)", {"br": common.QUANSER_DR}, 0.02092),
        ("bp = 5e-5 (was 2.5e-6)", {"bp": common.QUANSER_DP}, 0.0),
    ],
    "armandpl": [
        ("as published", {}, 1.467),
        ("Jr = Mr Lr^2/3 (was /12)", {"Jr": MR * LR**2 / 3.0}, 0.1938),
        ("rotor + hub Jm + Jh", {"j_rotor": common.ROTOR_HUB}, 0.1847),
        ("pendulum Jyy in M11 (physical)", {"jyy": J_COM}, 0.1749),
        ("Dr = 1e-3 (was 5e-6)", {"Dr": common.QUANSER_DR}, 0.02158),
        ("Dp = 5e-5 (was 1e-6)", {"Dp": common.QUANSER_DP}, 0.0),
    ],
    "quanser_1_1": [
        ("as printed", {}, 2.081),
        ("mp r^2 in M11", {"mp_r2": 1.0}, 0.1300),
        ("rotor + hub Jm + Jh", {"j_rotor": common.ROTOR_HUB}, 0.1115),
        ("Rm = 8.4 (QUBE-Servo 2; was 7.5)", {"Rm": 8.4}, 0.004328),
        ("km = 0.042 (QUBE-Servo 2; was 0.0422)", {"km": 0.042}, 0.0),
    ],
}
EXACT = 1e-14  # "the package reproduced": relative difference after the last change


@pytest.fixture(scope="module")
def reference() -> common.Reference:
    return common.reference()


@pytest.fixture(scope="module")
def samples(reference: common.Reference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    X, U = common.samples()
    return X, U, common.reference_qdd_batch(reference, X, U)


def _quanser_rig() -> Rig:
    """Quanser's parameter set as a Rig: uniform arm rod (no rotor or hub), rod pendulum."""
    return Rig(
        name="quanser_qube3_rotpen",
        arm_inertia=MR * LR**2 / 3.0,  # Jr = mr r^2 / 3
        arm_length=LR,
        arm_mass=MR,
        arm_com=LR / 2.0,
        pend_mass=MP,
        pend_com=L_COM,  # l = Lp / 2
        pend_length=LP,
        pend_inertia=(J_COM, J_COM, 0.0),  # Jp = mp Lp^2 / 3 about the pivot
        g=G,
        motor_km=QUANSER_KM,
        motor_r=QUANSER_RM,
    )


def _upright_ab(
    model: FurutaModel, km: float, rm: float, dr: float, dp: float
) -> tuple[np.ndarray, np.ndarray]:
    """Voltage-input (A, B) at the upright in the package's state order and signs."""
    dq, dv, minv = model.aba_derivatives(np.zeros(2), np.zeros(2), np.zeros(2))
    damping = np.diag([dr + km * km / rm, dp])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [dq, dv - minv @ damping]])
    B = np.concatenate((np.zeros(2), minv[:, 0] * km / rm))
    return A, B


def _lqr(A: np.ndarray, B: np.ndarray, q: list[float], r: float = 1.0) -> np.ndarray:
    """MATLAB's ``lqr(A, B, diag(q), r)`` gain, for ``u = -K x``."""
    P = sla.solve_continuous_are(A, B[:, None], np.diag(q), np.array([[r]]))
    return (B[None, :] @ P).ravel() / r


def _quanser_ab() -> tuple[np.ndarray, np.ndarray]:
    """The package's (A, B) of Quanser's rig and damping, in Quanser's state convention."""
    model = load_model(_quanser_rig())
    A, B = _upright_ab(model, QUANSER_KM, QUANSER_RM, common.QUANSER_DR, common.QUANSER_DP)
    return TO_QUANSER @ A @ TO_QUANSER, TO_QUANSER @ B


# ------------------------------------------------------------------ Quanser's printed model
def test_package_reproduces_quanser_printed_a_b() -> None:
    """The package's linearisation of Quanser's parameter set matches the printed A and B to the last digit."""
    A, B = _quanser_ab()
    assert np.max(np.abs(A - QUANSER_A)) < PRINT_HALF_UNIT
    assert np.max(np.abs(B - QUANSER_B)) < PRINT_HALF_UNIT


def test_aba_derivatives_agree_with_finite_differences() -> None:
    """The analytic ABA derivatives behind the A matrix agree with central differences of aba to 1e-8."""
    model = load_model(_quanser_rig())
    dq, _, minv = model.aba_derivatives(np.zeros(2), np.zeros(2), np.zeros(2))
    h = 1e-6
    fd = np.column_stack(
        [
            (model.aba(h * e, np.zeros(2), np.zeros(2)) - model.aba(-h * e, np.zeros(2), np.zeros(2)))
            / (2 * h)
            for e in np.eye(2)
        ]
    )
    assert np.max(np.abs(fd - dq)) / np.max(np.abs(dq)) < 1e-8
    assert np.allclose(minv, np.linalg.inv(model.mass_matrix(np.zeros(2))), rtol=1e-13, atol=0.0)


def test_rotor_and_hub_are_the_only_rigid_body_difference_from_the_preset() -> None:
    """Quanser's rig differs from the shipped preset's rigid body only by Jm + Jh = 4.6e-6 kg m^2 in M11."""
    preset, rig = get_rig("qube_servo2"), _quanser_rig()
    for name in ("arm_length", "arm_mass", "arm_com", "pend_mass", "pend_com", "pend_length", "g"):
        assert getattr(rig, name) == pytest.approx(getattr(preset, name), rel=1e-15), name
    assert np.allclose(rig.pend_inertia, preset.pend_inertia, rtol=1e-15, atol=0.0)
    assert rig.inertia_model == preset.inertia_model
    assert preset.arm_inertia - rig.arm_inertia == pytest.approx(common.ROTOR_HUB, rel=1e-10)
    m_pre, m_q = load_model(preset), load_model(rig)
    X, _ = common.samples()
    for x in X:
        dM = m_pre.mass_matrix(x[:2]) - m_q.mass_matrix(x[:2])
        assert np.max(np.abs(dM - np.diag([common.ROTOR_HUB, 0.0]))) < 1e-18
        assert np.max(np.abs(m_pre.gravity(x[:2]) - m_q.gravity(x[:2]))) < 1e-17


def test_shipped_preset_is_within_1_7_percent_of_quanser_print() -> None:
    """With Quanser's motor and damping the shipped preset's A and B are 1.67 % off the print, all from Jm + Jh."""
    A, B = _upright_ab(
        load_model(get_rig("qube_servo2")), QUANSER_KM, QUANSER_RM, common.QUANSER_DR, common.QUANSER_DP
    )
    A, B = TO_QUANSER @ A @ TO_QUANSER, TO_QUANSER @ B
    rel_a = np.max(np.abs(A - QUANSER_A)[2:, 1:] / np.abs(QUANSER_A[2:, 1:]))
    rel_b = np.max(np.abs(B - QUANSER_B)[2:] / np.abs(QUANSER_B[2:]))
    assert rel_a == pytest.approx(0.01667, abs=1e-4)
    assert rel_b == pytest.approx(0.01662, abs=1e-4)
    # With the preset's own QUBE-Servo 2 motor the input column moves by 12.6 %: the motor, not the body.
    _, B_qs2 = _upright_ab(
        load_model(get_rig("qube_servo2")), 0.042, 8.4, common.QUANSER_DR, common.QUANSER_DP
    )
    assert np.max(np.abs(TO_QUANSER @ B_qs2 - QUANSER_B)[2:] / QUANSER_B[2:]) == pytest.approx(
        0.1261, abs=1e-4
    )
    # Removing Jm + Jh from the preset's arm brings it back onto the print.
    rig = get_rig("qube_servo2")
    rig = rig.replace(arm_inertia=rig.arm_inertia - common.ROTOR_HUB)
    A2, B2 = _upright_ab(load_model(rig), QUANSER_KM, QUANSER_RM, common.QUANSER_DR, common.QUANSER_DP)
    assert np.max(np.abs(TO_QUANSER @ A2 @ TO_QUANSER - QUANSER_A)) < PRINT_HALF_UNIT
    assert np.max(np.abs(TO_QUANSER @ B2 - QUANSER_B)) < PRINT_HALF_UNIT


def test_lqr_gain_of_quanser_lab_weights() -> None:
    """Q = diag(5, 1, 1, 1), R = 1 on the package's model gives the gain of the printed A and B to 1e-5."""
    A, B = _quanser_ab()
    K = _lqr(A, B, [5.0, 1.0, 1.0, 1.0])
    K_print = _lqr(QUANSER_A, QUANSER_B, [5.0, 1.0, 1.0, 1.0])
    assert np.max(np.abs(K - K_print) / np.abs(K_print)) < 5e-6
    assert K == pytest.approx([-2.23607, 45.8309, -1.80252, 4.08066], rel=1e-5)
    # The arm angle is a pure integrator of the open loop, so K1 = -sqrt(q11 / R) exactly.
    assert K[0] == pytest.approx(-math.sqrt(5.0), rel=1e-10)
    assert np.max(np.linalg.eigvals(A - np.outer(B, K)).real) < -0.5


def test_swingup_setup_balance_gain_is_not_the_documented_weights() -> None:
    """setup_swingup.m's hard-coded K is 0.4 % to 1.9 % off the gain of setup_qube3_lqr.m's Q = diag(1, 0, 0, 0)."""
    # quanser/Quanser_Academic_Resources@d1e5b292fd0ae71a3968dc7afee96d3ed240add3:
    # 6_teaching/1_Controls/Qube_Servo_3/sp6_pendulum_control/2_swingup_control/digital_twin/matlab/setup_swingup.m
    hard_coded = np.array([-1.000, 26.72, -0.8269, 2.214])
    A, B = _quanser_ab()
    K = _lqr(A, B, [1.0, 0.0, 0.0, 0.0])
    assert K == pytest.approx([-1.0, 26.5042, -0.823835, 2.17340], rel=1e-5)
    rel = np.abs(hard_coded - K) / np.abs(K)
    assert rel[1:] == pytest.approx([0.00815, 0.00373, 0.0187], abs=5e-5)


def test_samples_are_the_documented_ones(samples: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    """The seeded samples give the package's largest accelerations docs/peers.md quotes (198 and 237 rad/s^2)."""
    _, _, ref = samples
    assert np.max(np.abs(ref), axis=0) == pytest.approx([198.067, 236.734], rel=1e-5)


def test_gym_brt_quoted_workbook_numbers_need_the_com_arm_inertia() -> None:
    """The A, B gym_brt quotes as Quanser's workbook come from I0 = mr Lr^2/12 and km/Rm applied twice to the back-emf."""
    # BlueRiverTech/quanser-openai-driver@2695c3c4ae1804ad17d4565a62e9b450bd8ac6d6:tests/lqr.py, lines 71-73.
    quoted_a32, quoted_a42, quoted_b = 149.2751, 261.6091, (49.7275, 49.1493)
    quoted_a33, quoted_a43 = -0.0104, -0.0103
    rig = _quanser_rig().replace(arm_inertia=MR * LR**2 / 12.0, arm_com=0.0, motor_km=0.042, motor_r=8.4)
    dq, _, minv = load_model(rig).aba_derivatives(np.zeros(2), np.zeros(2), np.zeros(2))
    km, rm = 0.042, 8.4
    b = np.array([minv[0, 0], -minv[1, 0]]) * km / rm  # Quanser's signs (alpha = -theta_pend)
    assert abs(dq[0, 1] * -1.0 - quoted_a32) < PRINT_HALF_UNIT
    assert abs(dq[1, 1] - quoted_a42) < PRINT_HALF_UNIT
    assert np.max(np.abs(b - quoted_b)) < PRINT_HALF_UNIT
    a33, a43 = -km * km / rm * b  # km^2/Rm times the already voltage-scaled B
    assert abs(a33 - quoted_a33) < PRINT_HALF_UNIT and abs(a43 - quoted_a43) < PRINT_HALF_UNIT
    # The single scaling gives -2.09, two hundred times the quoted entry.
    assert -km * km / rm * minv[0, 0] == pytest.approx(-2.0886, rel=1e-4)


def test_quanser_printed_numbers_need_mp_r2_that_eq_1_1_omits() -> None:
    """Linearising (1.1)-(1.2) as printed misses Quanser's A32 by 176 %; with mp r^2 in M11 it hits the print."""

    def port_ab(p: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
        x0 = np.array([0.0, math.pi, 0.0, 0.0])  # Quanser's inverted pendulum: alpha_up = a - pi
        h = 1e-6
        A = np.zeros((4, 4))
        A[0, 2] = A[1, 3] = 1.0
        for j in range(4):
            e = np.zeros(4)
            e[j] = h
            A[2:, j] = (quanser.qdd(x0 + e, 0.0, p) - quanser.qdd(x0 - e, 0.0, p)) / (2 * h)
        B = np.concatenate((np.zeros(2), (quanser.qdd(x0, 1.0, p) - quanser.qdd(x0, -1.0, p)) / 2.0))
        return A, B

    A, _ = port_ab(quanser.PARAMS)
    assert A[2, 1] / QUANSER_A[2, 1] - 1.0 == pytest.approx(1.756, abs=1e-3)
    A, B = port_ab({**quanser.PARAMS, "mp_r2": 1.0})
    assert np.max(np.abs(A - QUANSER_A)) < PRINT_HALF_UNIT
    assert np.max(np.abs(B - QUANSER_B)) < PRINT_HALF_UNIT


# -------------------------------------------------------------------------------- angle maps
@pytest.mark.parametrize("name", PORTS)
def test_angle_map_makes_m12_positive_at_the_upright(name: str) -> None:
    """Each port's inertia matrix, mapped to the package's angles, has M12 = +mp Lr l at the upright."""
    port = PORTS[name]
    amap = port.MAP
    xp, _ = amap.to_peer(np.zeros(4), 0.0)
    J = np.diag([amap.arm_sign, amap.pend_sign])
    M = J @ port.mass_matrix(xp[:2], port.PARAMS) @ J
    assert M[0, 1] == pytest.approx(COUPLING, rel=1e-14)


@pytest.mark.parametrize("name", PORTS)
def test_angle_map_sends_the_stable_equilibrium_to_hanging(name: str) -> None:
    """The port's restoring equilibrium is the package's hanging state, and its upright is unstable."""
    port = PORTS[name]
    eps = 1e-4
    for theta_pend, stiffness_sign in ((math.pi, -1.0), (0.0, 1.0)):
        x = np.array([0.0, theta_pend + eps, 0.0, 0.0])
        xp, up = port.MAP.to_peer(x, 0.0)
        a = port.MAP.acc_to_package(port.qdd(xp, up, port.PARAMS))
        # pendulum acceleration per radian of displacement, in the package's angles
        assert stiffness_sign * a[1] / eps > 50.0, (theta_pend, a)


@pytest.mark.parametrize("name", PORTS)
def test_positive_package_voltage_accelerates_the_arm_forward(name: str) -> None:
    """Under each map +1 V at the upright at rest gives the same sign of arm acceleration as the package."""
    port = PORTS[name]
    xp, up = port.MAP.to_peer(np.zeros(4), 1.0)
    a = port.MAP.acc_to_package(port.qdd(xp, up, port.PARAMS))
    a_ref = common.reference().qdd(np.zeros(4), 1.0)
    assert a[0] > 0.0 and a_ref[0] > 0.0
    assert np.sign(a[1]) == np.sign(a_ref[1])


# ------------------------------------------------------------------ the differences, one by one
@pytest.mark.parametrize("name", CHAINS)
def test_each_change_moves_the_port_onto_the_package(
    name: str, samples: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> None:
    """Each stated change gives the documented difference; after the last the port is the package to 1e-14."""
    X, U, ref = samples
    port = PORTS[name]
    params = dict(port.PARAMS)
    for label, change, expected in CHAINS[name]:
        params.update(change)
        diff = common.relative_difference(common.peer_qdd_batch(port.qdd, params, port.MAP, X, U), ref)
        if expected == 0.0:
            assert diff <= EXACT, (label, diff)
        else:
            assert diff == pytest.approx(expected, rel=2e-3), (label, diff)


def test_gym_brt_and_armandpl_arm_inertia_is_43_percent_low() -> None:
    """I0 = mr Lr^2/12 makes gym_brt's and Armandpl's M11 at the upright 43.3 % below the package's."""
    m_ref = load_model(get_rig("qube_servo2")).mass_matrix(np.zeros(2))[0, 0]
    for port in (gym_brt, armandpl):
        xp, _ = port.MAP.to_peer(np.zeros(4), 0.0)
        m11 = port.mass_matrix(xp[:2], port.PARAMS)[0, 0]
        assert 1.0 - m11 / m_ref == pytest.approx(0.4332, abs=1e-4)


def test_gym_brt_back_emf_leaves_6e_5_of_arm_damping() -> None:
    """gym_brt's arm damping net of its back-emf is Dr - km^2/Rm = 6e-5, not Dr + km^2/Rm = 4.8e-4 N m s/rad."""

    def net_damping(p: dict[str, float]) -> float:
        x0, x1 = np.zeros(4), np.array([0.0, 0.0, 1.0, 0.0])  # 1 rad/s of arm rate, pendulum upright
        dqdd = gym_brt.qdd(x1, 0.0, p) - gym_brt.qdd(x0, 0.0, p)
        return float(-(gym_brt.mass_matrix(x0[:2], p) @ dqdd)[0])

    emf = 0.042**2 / 8.4
    assert net_damping(gym_brt.PARAMS) == pytest.approx(0.00027 - emf, rel=1e-9)
    assert net_damping(gym_brt.PARAMS) == pytest.approx(6e-5, rel=1e-9)
    assert net_damping({**gym_brt.PARAMS, "emf_sign": 1.0}) == pytest.approx(4.8e-4, rel=1e-9)


def test_quanser_interface_counts_the_pendulum_inertia_twice() -> None:
    """QuanserInterface.jl's H22 = mp Lp^2/3 + mp Lp^2/4 is 75 % above the pivot inertia mp Lp^2/3."""
    p = quanser_interface_jl.PARAMS
    h22 = quanser_interface_jl.mass_matrix(np.zeros(2), p)[1, 1]
    m22 = load_model(get_rig("qube_servo2")).mass_matrix(np.zeros(2))[1, 1]
    assert h22 / m22 - 1.0 == pytest.approx(0.75, rel=1e-12)


# ----------------------------------------------------------------------------------- energy
CONSERVATIVE = {  # the parameters that switch damping and back-emf off
    "gym_brt": {"Dr": 0.0, "Dp": 0.0, "km": 0.0},
    "quanser_interface_jl": {"br": 0.0, "bp": 0.0, "km": 0.0},
    "armandpl": {"Dr": 0.0, "Dp": 0.0, "km": 0.0},
    "quanser_1_1": {"br": 0.0, "bp": 0.0, "km": 0.0},
}
X0_ENERGY = np.array([0.0, 2.0, 3.0, 0.0])  # package convention: 2 rad off upright, arm at 3 rad/s


@pytest.mark.parametrize("name", ["gym_brt", "armandpl", "quanser_1_1"])
def test_right_ports_conserve_their_energy(name: str) -> None:
    """Unforced and undamped, the port keeps its own energy to 1e-9 mp g Lp over 5 s (RK4 truncation only)."""
    port = PORTS[name]
    params = {**port.PARAMS, **CONSERVATIVE[name]}
    x0, _ = port.MAP.to_peer(X0_ENERGY, 0.0)
    drift = common.rk4_energy_drift(port.qdd, port.energy, params, x0, t_end=5.0, dt=5e-4)
    assert drift / ENERGY_SCALE < 1e-9


@pytest.mark.parametrize(
    ("x0_package", "expected"),
    [
        ((0.0, 2.0, 3.0, 0.0), 0.0484),
        ((0.0, 1.0, 5.0, 2.0), 0.156),
        ((0.0, math.pi - 0.5, 0.0, 0.0), 6.4e-4),
    ],
)
def test_quanser_interface_energy_drifts_until_the_coriolis_sign_is_fixed(
    x0_package: tuple[float, float, float, float], expected: float
) -> None:
    """QuanserInterface.jl's undamped energy moves by the documented share of mp g Lp in 5 s; fixed signs keep it."""
    port = quanser_interface_jl
    params = {**port.PARAMS, **CONSERVATIVE["quanser_interface_jl"]}
    x0, _ = port.MAP.to_peer(np.array(x0_package), 0.0)
    drift = common.rk4_energy_drift(port.qdd, port.energy, params, x0, t_end=5.0, dt=5e-4)
    assert drift / ENERGY_SCALE == pytest.approx(expected, rel=2e-2)
    fixed = {**params, "coriolis_sign": 1.0}
    assert common.rk4_energy_drift(port.qdd, port.energy, fixed, x0, t_end=5.0, dt=5e-4) / ENERGY_SCALE < 1e-9


def test_package_reference_conserves_energy_without_damping() -> None:
    """The package itself, undamped and unforced, keeps its energy to 1e-9 mp g Lp over 5 s from the same state."""
    model = load_model(get_rig("qube_servo2"))

    def qdd(x: np.ndarray, u: float, p: dict[str, float]) -> np.ndarray:
        return model.aba(x[:2], x[2:], np.zeros(2))

    def energy(x: np.ndarray, p: dict[str, float]) -> float:
        return model.energy(x[:2], x[2:])

    drift = common.rk4_energy_drift(qdd, energy, {}, X0_ENERGY, t_end=5.0, dt=5e-4)
    assert drift / ENERGY_SCALE < 1e-9
