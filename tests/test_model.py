"""Tests of the Pinocchio wrapper FurutaModel on angles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_pin import PRESETS, load_model
from furuta_pin.model.linear import HANGING, UPRIGHT, linearise

RNG = np.random.default_rng(20261213)


def _states(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = RNG.uniform(-math.pi, math.pi, (n, 2))
    v = RNG.uniform(-30, 30, (n, 2))
    u = RNG.uniform(-1, 1, (n, 2))
    return q, v, u


@pytest.fixture(params=sorted(PRESETS), scope="module")
def model(request):
    return load_model(request.param)


def test_angles_round_trip_through_pinocchio_encoding(model):
    """to_pin_q and from_pin_q are inverse on wrapped angles."""
    for q, _, _ in zip(*_states(50)):
        np.testing.assert_allclose(model.from_pin_q(model.to_pin_q(q)), q, atol=1e-15)


def test_aba_derivatives_match_central_differences(model):
    """computeABADerivatives agrees with central finite differences of aba on angles."""
    h = 1e-6
    for q, v, u in zip(*_states(20)):
        dq, dv, minv = model.aba_derivatives(q, v, u)
        fd_q = np.column_stack(
            [(model.aba(q + h * e, v, u) - model.aba(q - h * e, v, u)) / (2 * h) for e in np.eye(2)]
        )
        fd_v = np.column_stack(
            [(model.aba(q, v + h * e, u) - model.aba(q, v - h * e, u)) / (2 * h) for e in np.eye(2)]
        )
        scale_q, scale_v = np.abs(fd_q).max() + 1.0, np.abs(fd_v).max() + 1.0
        assert np.abs(dq - fd_q).max() / scale_q < 1e-6
        assert np.abs(dv - fd_v).max() / scale_v < 1e-6
        np.testing.assert_allclose(minv, np.linalg.inv(model.mass_matrix(q)), rtol=1e-12)


def test_regressor_times_parameters_is_rnea(model):
    """The joint-torque regressor reproduces RNEA: Y(q, v, a) pi = tau."""
    for q, v, a in zip(*_states(50)):
        tau = model.rnea(q, v, a)
        y = model.regressor(q, v, a) @ model.inertial_parameters()
        assert np.abs(y - tau).max() <= 1e-12 * (np.abs(tau).max() + 1e-12)


def test_dynamics_equation_holds(model):
    """M qdd + C v + g = tau for the accelerations from ABA."""
    for q, v, u in zip(*_states(50)):
        qdd = model.aba(q, v, u)
        lhs = model.mass_matrix(q) @ qdd + model.coriolis_matrix(q, v) @ v + model.gravity(q)
        assert np.abs(lhs - u).max() <= 1e-12 * (np.abs(u).max() + np.abs(model.rnea(q, v, qdd)).max())


def test_batched_equals_single(model):
    """aba_batch and dynamics_batch equal the per-state calls."""
    q, v, u = _states(30)
    X = np.hstack((q, v))
    acc = model.aba_batch(X, u[:, 0])
    for i in range(30):
        np.testing.assert_array_equal(acc[i], model.aba(q[i], v[i], np.array([u[i, 0], 0.0])))
    np.testing.assert_array_equal(model.dynamics_batch(X, u[:, 0])[:, 2:], acc)
    np.testing.assert_allclose(
        model.energy_batch(X), [model.energy(a, b) for a, b in zip(q, v)], rtol=0, atol=0
    )


def test_energy_zero_upright_and_minimum_hanging(model):
    """E = 0 upright at rest and -2 m1 g l1 hanging at rest; E = T + V with T = v^T M v / 2."""
    rig = model.rig
    assert model.energy(np.zeros(2), np.zeros(2)) == 0.0
    assert model.energy(HANGING[:2], np.zeros(2)) == pytest.approx(
        -2 * rig.pend_mass * rig.g * rig.pend_com, rel=1e-13
    )
    for q, v, _ in zip(*_states(20)):
        t = 0.5 * v @ model.mass_matrix(q) @ v
        assert model.kinetic_energy(q, v) == pytest.approx(t, rel=1e-13)
        assert model.potential_energy(q) == pytest.approx(
            rig.pend_mass * rig.g * rig.pend_com * (math.cos(q[1]) - 1.0), rel=1e-12, abs=1e-15
        )


def test_arm_momentum_is_first_row_of_m_v(model):
    """p2 = (M v)[0], the conjugate momentum of the cyclic arm angle."""
    for q, v, _ in zip(*_states(10)):
        assert model.arm_momentum(q, v) == pytest.approx((model.mass_matrix(q) @ v)[0], rel=1e-14)


def test_planar_projection_keeps_only_pivot_axis_inertia():
    """The planar model's M11 lacks exactly Jzz cos^2 p + Jyy sin^2 p of the physical one."""
    rig = PRESETS["hernandez_guzman"].replace(pend_inertia=(1.845e-4, 1.9e-4, 7e-6))
    phys, plan = load_model(rig), load_model(rig.planar())
    for q, _, _ in zip(*_states(50)):
        d = phys.mass_matrix(q) - plan.mass_matrix(q)
        term = 7e-6 * math.cos(q[1]) ** 2 + 1.9e-4 * math.sin(q[1]) ** 2
        assert d[0, 0] == pytest.approx(term, rel=1e-10)
        assert abs(d[0, 1]) < 1e-18 and abs(d[1, 1]) < 1e-18


def test_linearise_upright_and_hanging_are_equilibria(model):
    """At both equilibria f(x_eq, 0) = 0, and A matches central differences of f."""
    h = 1e-6
    for x_eq in (UPRIGHT, HANGING):
        assert np.abs(model.dynamics(x_eq, 0.0)).max() < 1e-12
        A, B = linearise(model, x_eq)
        fd = np.column_stack(
            [
                (model.dynamics(x_eq + h * e, 0.0) - model.dynamics(x_eq - h * e, 0.0)) / (2 * h)
                for e in np.eye(4)
            ]
        )
        np.testing.assert_allclose(A, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
        fd_b = (model.dynamics(x_eq, h) - model.dynamics(x_eq, -h)) / (2 * h)
        np.testing.assert_allclose(B[:, 0], fd_b, rtol=1e-6, atol=1e-9)


def test_rig_gravity_is_the_models():
    """A rig's g sets the model's gravity: g2 = -m1 g l1 sin p and E(hanging) = -2 m1 g l1."""
    rig = PRESETS["hernandez_guzman"].replace(g=1.62)
    model = load_model(rig)
    p = 0.4
    assert model.gravity(np.array([0.0, p]))[1] == pytest.approx(
        -rig.pend_mass * 1.62 * rig.pend_com * math.sin(p), rel=1e-13
    )
    assert model.energy(HANGING[:2], np.zeros(2)) == pytest.approx(
        -2 * rig.pend_mass * 1.62 * rig.pend_com, rel=1e-13
    )


def test_model_is_on_angles_with_one_dof_joints(model):
    """The Pinocchio model takes the angles themselves: nq = nv = 2, and q_pin = (theta_arm, theta_pend)."""
    assert (model.pin_model.nq, model.pin_model.nv) == (2, 2)
    assert [model.pin_model.joints[j].nq for j in (1, 2)] == [1, 1]
    q = np.array([0.7, -2.1])
    np.testing.assert_array_equal(model.to_pin_q(q), q)
    # the file's model (continuous joints, (cos, sin)) agrees through the declared maps
    import pinocchio as pin

    raw, data = model.file_model, model.file_model.createData()
    for q, v, u in zip(*_states(10)):
        np.testing.assert_allclose(
            pin.aba(raw, data, model.to_file_q(q), v, u), model.aba(q, v, u), rtol=1e-13, atol=1e-13
        )


def test_threads_each_get_their_own_work_buffers(model):
    """Four threads calling the model at once give the serial results exactly, each on its own pin.Data.

    aba_derivatives copies views of pin.Data after the call, so a shared buffer would be overwritten
    between threads; the switch interval is shortened to make such interleaving likely.
    """
    import sys
    import threading

    q, v, u = _states(200)

    def work() -> list[np.ndarray]:
        out = []
        for a, b, c in zip(q, v, u):
            dq, dv, minv = model.aba_derivatives(a, b, c)
            out.append(
                np.concatenate(
                    (
                        dq.ravel(),
                        dv.ravel(),
                        minv.ravel(),
                        model.aba(a, b, c),
                        model.mass_matrix_dot(a, b).ravel(),
                    )
                )
            )
        return out

    serial = work()
    results: dict[int, list[np.ndarray]] = {}
    datas: dict[int, object] = {}  # the buffers themselves, kept alive so that no address is reused
    barrier = threading.Barrier(4)

    def run(k: int) -> None:
        barrier.wait()  # all four threads run at once
        datas[k] = model.data
        results[k] = work()

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=run, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old)
    assert len({id(d) for d in datas.values()}) == 4 and all(d is not model.data for d in datas.values())
    for k in range(4):
        for a, b in zip(results[k], serial):
            np.testing.assert_array_equal(a, b)


def test_copy_and_pickle_keep_the_dynamics_and_separate_the_buffers(model):
    """copy.copy and pickle give a model with the same ABA and its own pin.Data."""
    import copy
    import pickle

    twin, thawed = copy.copy(model), pickle.loads(pickle.dumps(model))
    assert twin.data is not model.data and thawed.data is not model.data
    for q, v, u in zip(*_states(5)):
        np.testing.assert_array_equal(twin.aba(q, v, u), model.aba(q, v, u))
        np.testing.assert_array_equal(thawed.aba(q, v, u), model.aba(q, v, u))
