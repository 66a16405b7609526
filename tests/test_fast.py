"""Tests of the fast batched path: the lumped closed form against Pinocchio, and the batched rollout."""

from __future__ import annotations

import logging
import math

import numpy as np
import pinocchio as pin
import pytest

from furuta_pin import PRESETS, SimulationError, load_model
from furuta_pin.controllers.base import StateFeedback
from furuta_pin.controllers.kernel import ZERO
from furuta_pin.controllers.lqr import LQR
from furuta_pin.controllers.registry import make_controller
from furuta_pin.controllers.supervisor import DEFAULT_REGION, CatchRegion, Supervisor, catch_kernel
from furuta_pin.controllers.swingup_textbook import TextbookGains, TextbookSwingUp
from furuta_pin.description.urdf import load_description, write_urdf
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.sim.compiled import (
    ANGLE_LIMIT,
    BLOCK,
    EXACT_TOL,
    FastDynamics,
    has_numba,
    policy_from_controller,
    rollout,
    sincos,
)
from furuta_pin.sim.simulator import SimConfig, Simulator

BACKENDS = ["numpy"] + (["numba"] if has_numba() else [])
CASES = [(name, im) for name in sorted(PRESETS) for im in ("physical", "planar")]


def _random_states(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = np.column_stack((rng.uniform(-math.pi, math.pi, (n, 2)), rng.uniform(-20.0, 20.0, (n, 2))))
    return X, rng.uniform(-0.5, 0.5, n)


def _pin_aba(model: FurutaModel, X: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Bare pinocchio.aba at each state (the reference)."""
    out = np.empty((X.shape[0], 2))
    for i, (x, u) in enumerate(zip(X, tau)):
        out[i] = pin.aba(model.pin_model, model.data, model.to_pin_q(x[:2]), x[2:].copy(), np.array([u, 0.0]))
    return out


def _rel_error(a: np.ndarray, ref: np.ndarray) -> float:
    """Largest per-state relative error, max-norm over the two accelerations."""
    return float(np.max(np.abs(a - ref).max(axis=1) / np.abs(ref).max(axis=1)))


@pytest.fixture(scope="module", params=CASES, ids=[f"{n}-{im}" for n, im in CASES])
def case(request):
    name, im = request.param
    model = load_model(name, inertia_model=im)
    return model, {b: FastDynamics(model, backend=b) for b in BACKENDS}


@pytest.mark.parametrize("backend", BACKENDS)
def test_fast_aba_matches_pinocchio_at_random_states(case, backend):
    """The lumped closed form equals Pinocchio's ABA to 1e-10 relative at 500 seeded random states."""
    model, fast = case
    X, tau = _random_states(20260101, 500)
    f = fast[backend]
    assert f.exact and f.backend == backend
    assert _rel_error(f.aba_batch(X, tau), _pin_aba(model, X, tau)) < 1e-10


def test_fast_mass_matrix_and_gravity_match_pinocchio(case):
    """M(q) and g(q) of the closed form equal CRBA and the generalised gravity to 1e-12 relative."""
    model, fast = case
    f = fast["numpy"]
    X, _ = _random_states(7, 100)
    M = f.mass_matrix_batch(X[:, :2])
    G = f.gravity_batch(X[:, :2])
    for i, x in enumerate(X):
        Mp = model.mass_matrix(x[:2])
        gp = model.gravity(x[:2])
        assert np.abs(M[i] - Mp).max() <= 1e-12 * np.abs(Mp).max()
        assert np.abs(G[i] - gp).max() <= 1e-12 * (model.rig.pend_mass * model.rig.g * model.rig.pend_com)


def test_coefficients_are_the_textbook_model_for_the_planar_rig():
    """Planar Table 15.1 rig: M11 = I0 + m1 L0^2 + m1 l1^2 (1 - cos 2p)/2, M12 = m1 l1 L0 cos p, as (15.9)."""
    rig = PRESETS["hernandez_guzman"]
    c = FastDynamics(load_model(rig.planar()), backend="numpy").coefficients
    I0, L0, m1, l1, J1, g = rig.arm_inertia, rig.arm_length, rig.pend_mass, rig.pend_com, rig.J1, rig.g
    np.testing.assert_allclose(
        c.m11, [I0 + m1 * L0**2 + 0.5 * m1 * l1**2, 0, 0, -0.5 * m1 * l1**2, 0], rtol=1e-13, atol=1e-18
    )
    np.testing.assert_allclose(c.m12, [0, m1 * l1 * L0, 0], rtol=1e-13, atol=1e-18)
    assert c.m22 == pytest.approx(J1 + m1 * l1**2, rel=1e-13)
    # V = m1 g l1 cos p (15.8), up to a constant.
    np.testing.assert_allclose(c.pot, [m1 * g * l1, 0, 0, 0, 0, 0, 0, 0], rtol=1e-13, atol=1e-16)
    assert c.level


def test_physical_rig_adds_the_pendulum_axial_inertia():
    """Physical rig: a0 and a3 gain Jzz + (Jyy - Jzz)/2 and -(Jyy - Jzz)/2 over the planar ones."""
    rig = PRESETS["acosta"]
    cp = FastDynamics(load_model(rig.physical()), backend="numpy").coefficients
    cl = FastDynamics(load_model(rig.planar()), backend="numpy").coefficients
    _, jyy, jzz = rig.pend_inertia
    assert cp.m11[0] - cl.m11[0] == pytest.approx(jzz + 0.5 * (jyy - jzz), rel=1e-12)
    assert cp.m11[3] - cl.m11[3] == pytest.approx(-0.5 * (jyy - jzz), rel=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_tilted_base_gets_arm_angle_gravity_and_stays_exact(backend):
    """A base tilted by 0.2 rad gives arm-angle gravity terms; the closed form still matches ABA to 1e-10."""
    xml = write_urdf(PRESETS["hernandez_guzman"]).replace(
        '<origin xyz="0 0 0.308" rpy="0 0 0"/>', '<origin xyz="0 0 0.308" rpy="0.2 0.1 0"/>'
    )
    assert 'rpy="0.2 0.1 0"' in xml
    model = FurutaModel(load_description(xml=xml, pendulum_zero="upright"))
    f = FastDynamics(model, backend=backend)
    assert not f.coefficients.level
    assert f.exact
    X, tau = _random_states(99, 300)
    assert _rel_error(f.aba_batch(X, tau), _pin_aba(model, X, tau)) < 1e-10
    # The tilt really acts on the arm: gravity torque on the arm is not zero at rest.
    assert np.abs(f.gravity_batch(X[:, :2])[:, 0]).max() > 1e-3


def test_wrong_structure_falls_back_to_pinocchio(monkeypatch, caplog):
    """When the closed form does not reproduce Pinocchio the batched calls use Pinocchio and log a warning."""
    import furuta_pin.sim.compiled as fast_mod

    model = load_model("kasahara")
    real_fit = fast_mod._fit

    def bad_fit(m):
        c = real_fit(m)
        return fast_mod.LumpedCoefficients(
            c.m11, (c.m12[0], c.m12[1] * 1.001, c.m12[2]), c.m22, c.pot, c.level
        )

    monkeypatch.setattr(fast_mod, "_fit", bad_fit)
    with caplog.at_level(logging.WARNING, logger="furuta_pin.sim.compiled"):
        f = FastDynamics(model)
    assert not f.exact and f.max_rel_error > EXACT_TOL
    assert f.backend == "pinocchio"
    assert "not exact" in caplog.text
    X, tau = _random_states(3, 20)
    np.testing.assert_array_equal(f.aba_batch(X, tau), _pin_aba(model, X, tau))


def test_rk4_step_is_the_classical_scheme():
    """One batched RK4 step equals the four-stage formula on Pinocchio's dynamics to 1e-13."""
    model = load_model("qube_servo2")
    f = FastDynamics(model, backend="numpy")
    X, tau = _random_states(5, 10)
    h = 1e-3
    for x, u, got in zip(X, tau, f.rk4_step(X, tau, h)):
        k1 = model.dynamics(x, u)
        k2 = model.dynamics(x + 0.5 * h * k1, u)
        k3 = model.dynamics(x + 0.5 * h * k2, u)
        k4 = model.dynamics(x + h * k3, u)
        ref = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()


@pytest.mark.parametrize("backend", BACKENDS)
def test_lqr_rollout_matches_the_simulator(backend):
    """Batched LQR closed loop (Ts = 5 ms, 5 RK4 substeps, saturation) equals Simulator runs to 1e-10 rad."""
    model = load_model("hernandez_guzman")
    ctl = LQR.from_model(model, np.diag([1.0, 10.0, 0.1, 0.1]), 10.0)
    X0 = np.array([[0.3, 0.2, 0.0, 0.0], [-1.0, -0.15, 0.5, 1.0], [0.0, 2 * math.pi + 0.1, 0.0, -0.5]])
    cfg = SimConfig(ts=0.005, duration=1.0, substep=0.001, saturation=0.05)
    res = rollout(
        FastDynamics(model, backend=backend),
        policy_from_controller(ctl),
        X0,
        ts=cfg.ts,
        duration=cfg.duration,
        substep=cfg.substep,
        saturation=cfg.saturation,
        record_every=1,
    )
    assert res.backend == backend
    for i, x0 in enumerate(X0):
        log = _step_run(model, ctl, cfg, x0)
        np.testing.assert_array_equal(res.t, log.t)
        assert np.abs(res.x[i] - log.x).max() < 1e-10
        assert np.abs(res.u[i] - log.tau).max() < 1e-10
    # Saturation was active: the test exercises the clipping.
    assert np.abs(res.u).max() == pytest.approx(0.05)


def _step_run(model, ctl, cfg, x0):
    """The per-sample Simulator loop (controller called from Python each sample)."""
    from dataclasses import replace

    return Simulator(model, ctl, replace(cfg, engine="step")).run(x0)


def _supervised_rollout_against_simulator(model, sup, X0, cfg, backend) -> list[tuple[int, str]]:
    """Check the batched rollout of ``sup`` against Simulator.run (exact sensors), start by start.

    States and torques to 1e-9, the final mode, the upright target and the catch time;
    returns (batched final mode, first simulator mode) per start.
    """
    policy = policy_from_controller(sup)
    res = rollout(
        FastDynamics(model, backend=backend),
        policy,
        X0,
        ts=cfg.ts,
        duration=cfg.duration,
        substep=cfg.substep,
        saturation=cfg.saturation,
        record_every=1,
    )
    assert res.backend == backend
    modes = []
    for i, x0 in enumerate(X0):
        log = _step_run(model, sup, cfg, x0)
        np.testing.assert_array_equal(res.t, log.t)
        assert np.abs(res.x[i] - log.x).max() < 1e-9
        assert np.abs(res.u[i] - log.tau).max() < 1e-9
        assert res.mode[i] == (1 if log.mode[-1] == "balance" else 0)
        if sup.t_catch is None:
            assert math.isnan(res.t_catch[i])
        else:
            assert res.t_catch[i] == sup.t_catch
            assert res.t_catch[i] == pytest.approx(log.first_time_in_mode("balance"), abs=1e-12)
        if res.mode[i]:
            assert res.target[i] == sup.theta1d
        modes.append((int(res.mode[i]), log.mode[0]))
    return modes


@pytest.mark.parametrize("backend", BACKENDS)
def test_supervised_swing_up_rollout_matches_the_simulator(backend):
    """Batched swing-up (15.10) + catch + LQR equals the Simulator's Supervisor to 1e-9 over 3 s."""
    model = load_model("hernandez_guzman")
    sup = Supervisor(
        TextbookSwingUp.from_model(model, TextbookGains.experiment_15_7()),
        LQR.from_model(model, np.diag([1.0, 10.0, 0.1, 0.1]), 10.0),
        catch="simulation",
    )
    # The first state swings for 168 samples and is then caught; the second keeps swinging.
    X0 = np.array([[0.0, 0.3, 0.0, -1.0], [0.0, 2.9, 0.0, 0.0]])
    cfg = SimConfig(ts=0.001, duration=3.0, substep=0.001, saturation=1.0)
    modes = _supervised_rollout_against_simulator(model, sup, X0, cfg, backend)
    # Both branches were exercised: one run was caught after starting in swing-up, one was not.
    assert modes == [(1, "swing_up"), (0, "swing_up")]


#: Starts of the window tests: the default scenario's, one caught at the upright 2 pi, one that
#: does not reach the window in 3 s, one inside the window at t = 0.
WINDOW_X0 = np.array(
    [
        [0.0, math.pi - 0.1, 0.0, 0.0],
        [0.0, math.pi + 0.05, 0.0, 0.0],
        [0.0, math.pi - 0.02, 0.0, 0.0],
        [0.0, 0.2, 0.0, 0.5],
    ]
)


def _default_loop(model) -> SimConfig:
    """The default scenario's loop with exact sensors: the rig's Ts and torque limit, 1 ms substeps, 3 s."""
    return SimConfig(ts=model.rig.ts, duration=3.0, substep=1e-3, saturation=model.rig.torque_limit)


@pytest.mark.parametrize("backend", BACKENDS)
def test_window_supervisor_rollout_matches_the_simulator(backend):
    """The registry's textbook_window (CatchRegion 0.3 rad, 4 rad/s) batched equals Simulator.run to 1e-9 over 3 s."""
    model = load_model("hernandez_guzman")
    sup = make_controller("textbook_window", model)
    assert sup.catch == DEFAULT_REGION and sup.fallback is not None
    modes = _supervised_rollout_against_simulator(model, sup, WINDOW_X0, _default_loop(model), backend)
    assert modes == [(1, "swing_up"), (1, "swing_up"), (0, "swing_up"), (1, "balance")]


@pytest.mark.parametrize("backend", BACKENDS)
def test_window_arm_rate_bound_matches_the_simulator_and_delays_the_catch(backend):
    """CatchRegion(0.3, 4, arm_rate=1) batched equals Simulator.run to 1e-9; the bound postpones the catch."""
    model = load_model("hernandez_guzman")
    window = make_controller("textbook_window", model)
    sup = Supervisor(window.swing_up, window.stabiliser, catch=CatchRegion(0.3, 4.0, 1.0), fallback=0.6)
    cfg = _default_loop(model)
    X0 = WINDOW_X0[:2]
    _supervised_rollout_against_simulator(model, sup, X0, cfg, backend)
    fast = FastDynamics(model, backend=backend)
    kw = {"ts": cfg.ts, "duration": cfg.duration, "substep": cfg.substep, "saturation": cfg.saturation}
    bounded = rollout(fast, policy_from_controller(sup), X0, **kw).t_catch
    free = rollout(fast, policy_from_controller(window), X0, **kw).t_catch
    # The bounded window is a subset: never an earlier catch; from the default start (arm faster
    # than 1 rad/s when the pendulum first enters the window) at least one sample later.
    assert np.all(np.isfinite(bounded)) and np.all(bounded >= free)
    assert bounded[0] >= free[0] + cfg.ts - 1e-12


def test_numba_and_numpy_rollouts_agree():
    """The compiled and the numpy rollouts of the free motion agree to 1e-12 over 1 s."""
    if not has_numba():
        pytest.skip("numba is not installed (optional, the [bench] extra)")
    model = load_model("acosta")
    X0, _ = _random_states(11, 50)
    X0[:, 2:] *= 0.1
    runs = [
        rollout(FastDynamics(model, backend=b), ZERO, X0, ts=0.002, duration=1.0).final
        for b in ("numpy", "numba")
    ]
    assert np.abs(runs[0] - runs[1]).max() < 1e-12
    # Free motion conserves energy: the rollout really integrated the dynamics.
    e0, e1 = model.energy_batch(X0), model.energy_batch(runs[1])
    assert np.abs(e1 - e0).max() < 1e-6 * np.abs(e0).max()


def test_bad_inputs_raise_with_the_field_named():
    """Unknown backend, bad state shapes and bad rollout arguments raise naming the argument."""
    model = load_model("kasahara")
    with pytest.raises(SimulationError, match="backend"):
        FastDynamics(model, backend="gpu")  # type: ignore[arg-type]
    f = FastDynamics(model, backend="numpy")
    with pytest.raises(SimulationError, match=r"\(N, 4\)"):
        f.aba_batch(np.zeros((3, 3)), 0.0)
    X0 = np.zeros((2, 4))
    with pytest.raises(SimulationError, match="'ts'"):
        rollout(f, ZERO, X0, ts=0.0, duration=1.0)
    with pytest.raises(SimulationError, match="'substep'"):
        rollout(f, ZERO, X0, ts=0.01, duration=1.0, substep=0.02)
    with pytest.raises(SimulationError, match="'saturation'"):
        rollout(f, ZERO, X0, ts=0.01, duration=1.0, saturation=-1.0)
    with pytest.raises(SimulationError, match="X0"):
        rollout(f, ZERO, np.full((2, 4), np.nan), ts=0.01, duration=1.0)
    with pytest.raises(ControllerError, match="gain K"):
        StateFeedback(np.ones(3))
    with pytest.raises(ControllerError, match="no compiled kernel"):
        policy_from_controller(TextbookSwingUp.from_model(model, form="model"))
    with pytest.raises(SimulationError, match="'on_error'"):
        rollout(f, ZERO, X0, ts=0.01, duration=1.0, on_error="ignore")  # type: ignore[arg-type]


def test_region_name_is_the_default_window():
    """catch="region" compiles to the window test of DEFAULT_REGION (0.3 rad, 4 rad/s, no arm bound)."""
    model = load_model("hernandez_guzman")
    sup = Supervisor(TextbookSwingUp.from_model(model), StateFeedback(np.ones(4)), catch="region")
    prm = sup.kernel().params
    assert prm[:4].tolist() == [2.0, DEFAULT_REGION.angle, DEFAULT_REGION.rate, math.inf]
    cases = [(0.29, 3.9, 0.0), (0.31, 0.0, 0.0), (0.0, 4.1, 0.0), (0.0, 0.0, 50.0)]
    got = [bool(catch_kernel(prm, *v)) for v in cases]
    assert got == [DEFAULT_REGION(*v) for v in cases] == [True, False, False, True]


def test_state_feedback_kernel_keeps_gain_and_reference():
    """The kernel of StateFeedback computes -K (x - x_ref), pendulum error wrapped, as the matrix form (1e-15)."""
    K, x_ref = np.array([0.1, -2.0, 0.05, -0.2]), np.array([0.5, 0.0, 0.0, 0.0])
    kern = policy_from_controller(StateFeedback(K, x_ref=x_ref))
    X, _ = _random_states(1, 20)
    X[:, 1] += 4 * math.pi  # several turns: the wrap is exercised
    mem = np.zeros(3)
    got = [kern.law(kern.params, mem, 0.0, *x) for x in X]
    E = X - x_ref
    E[:, 1] = (E[:, 1] + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(got, -(E @ K), rtol=1e-14, atol=1e-15)


def _fill_sincos(x, s, c):
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])


if has_numba():
    import numba

    _fill_sincos = numba.njit(_fill_sincos)


def test_compiled_sine_and_cosine_agree_with_libm():
    """sincos equals numpy's sin and cos to 4.5e-16 absolute over |x| < 1e5 rad (1e6 points, quadrant edges)."""
    x = np.concatenate(
        (np.linspace(-ANGLE_LIMIT, ANGLE_LIMIT, 1_000_001), np.arange(-64, 65) * math.pi / 4 + 1e-13)
    )
    s, c = np.empty_like(x), np.empty_like(x)
    _fill_sincos(x, s, c)
    assert np.abs(s - np.sin(x)).max() <= 4.5e-16
    assert np.abs(c - np.cos(x)).max() <= 4.5e-16


@pytest.mark.parametrize("backend", BACKENDS)
def test_single_state_sample_step_is_n_rk4_steps_of_pinocchio(backend):
    """FastDynamics.step(x, u, h, 5) equals 5 classical RK4 steps on Pinocchio's dynamics to 1e-12."""
    model = load_model("hernandez_guzman")
    f = FastDynamics(model, backend=backend)
    x, u, h = np.array([0.4, 2.0, -1.5, 4.0]), 0.03, 2e-4
    ref = x.copy()
    for _ in range(5):
        k1 = model.dynamics(ref, u)
        k2 = model.dynamics(ref + 0.5 * h * k1, u)
        k3 = model.dynamics(ref + 0.5 * h * k2, u)
        k4 = model.dynamics(ref + h * k3, u)
        ref = ref + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.abs(f.step(x, u, h, 5) - ref).max() <= 1e-12 * np.abs(ref).max()


def test_energy_batch_matches_the_model_energy(case):
    """The closed-form energy equals FurutaModel.energy (zero upright at rest) to 1e-12 J relative."""
    model, fast = case
    X, _ = _random_states(21, 50)
    ref = np.array([model.energy(x[:2], x[2:]) for x in X])
    assert np.abs(fast["numpy"].energy_batch(X) - ref).max() <= 1e-12 * np.abs(ref).max()
    hanging = fast["numpy"].energy_batch(np.array([[0.0, math.pi, 0.0, 0.0]]))[0]
    rig = model.rig
    assert hanging == pytest.approx(-2 * rig.pend_mass * rig.g * rig.pend_com, rel=1e-12)


def test_recording_keeps_every_kth_sample_and_the_last():
    """record_every=3 over 10 samples records samples 0, 3, 6, 9 and 10; the last row is the final state."""
    model = load_model("qube_servo2")
    X0 = np.array([[0.0, 0.3, 0.0, 0.0]])
    for backend in BACKENDS:
        f = FastDynamics(model, backend=backend)
        res = rollout(f, ZERO, X0, ts=0.002, duration=0.02, record_every=3)
        np.testing.assert_allclose(res.t, 0.002 * np.array([0, 3, 6, 9, 10]), rtol=0, atol=1e-15)
        full = rollout(f, ZERO, X0, ts=0.002, duration=0.02, record_every=1)
        np.testing.assert_array_equal(res.x[0], full.x[0, [0, 3, 6, 9, 10]])


def test_block_path_equals_the_single_state_path():
    """3 blocks of states (the parallel vectorised loop) give bit-for-bit the single-state (serial) result."""
    model = load_model("acosta")
    sup = make_controller("textbook_window", model)
    X0 = np.zeros((3 * BLOCK + 5, 4))
    X0[:, 1] = math.pi + np.linspace(-0.4, 0.4, X0.shape[0])
    fast = FastDynamics(model)
    kw = {"ts": 0.005, "duration": 0.5, "substep": 0.001, "saturation": model.rig.torque_limit}
    batch = rollout(fast, sup, X0, **kw, record_every=1)
    for i in (0, BLOCK, X0.shape[0] - 1):
        one = rollout(fast, sup, X0[i : i + 1], **kw, record_every=1)
        np.testing.assert_array_equal(batch.x[i], one.x[0])
    # the runs moved: 0.5 s of swing-up from near hanging
    assert np.abs(batch.final[:, 2]).max() > 0.1


def test_singular_swing_up_is_reported_with_its_state():
    """Where the (15.10) denominator is <= 0 the rollout reports that state and time; the others run on."""
    model = load_model("hernandez_guzman")
    sup = TextbookSwingUp.from_model(model, TextbookGains(kE=1e6, kw=1e-6, kd=1.0, kth=1.0))
    # E < 0 (near hanging at rest) with k_w / k_E tiny: den = k_E E + k_w m22 / det < 0 at once
    X0 = np.array([[0.0, math.pi - 0.1, 0.0, 0.0], [0.0, 0.0, 0.0, 3.0]])
    given = X0.copy()
    res = rollout(FastDynamics(model), sup, X0, ts=0.01, duration=0.1, on_error="report")
    np.testing.assert_array_equal(X0, given)  # the input is never written
    assert res.status.tolist() == [1, 0]
    assert res.t_error[0] == 0.0 and res.x_error[0].tolist() == X0[0].tolist()
    assert "non-finite torque" in res.error_message(0, X0)
    with pytest.raises(ControllerError, match=r"X0\[0\]"):
        rollout(FastDynamics(model), sup, X0, ts=0.01, duration=0.1)
    # the class raises on the same state, from the same kernel
    with pytest.raises(ControllerError, match="denominator"):
        sup(0.0, X0[0])
