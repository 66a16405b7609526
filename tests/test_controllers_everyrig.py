"""Registry controllers on the presets they were not tuned on: carried in rig units, or refused before the run.

The runs go through :func:`furuta_pin.sim.scenario.run_scenario` with the rig's own period, torque
limit, encoders and friction (``python -m furuta_pin.sim --rig R --controller C``); the bounds on
the balanced pendulum are in encoder counts of that rig. The refusals are one line each, and the
torque or period they name is recomputed here from the model's mass matrix and potential energy.
bench/controllers_everyrig.py prints the whole table.
"""

from __future__ import annotations

import importlib.util
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from furuta_pin import get_rig, load_model
from furuta_pin.controllers.friction_compensation import MAX_HELD_KICK, held_kick
from furuta_pin.controllers.io_linearising import IOLinearising
from furuta_pin.controllers.kernel import kernel_of
from furuta_pin.controllers.registry import (
    HANDOVER_RECOVERED,
    handover,
    make_controller,
    reference_headroom,
    swing_limit,
)
from furuta_pin.controllers.scales import RigScales
from furuta_pin.errors import ControllerError
from furuta_pin.model.declared import declared
from furuta_pin.sim.__main__ import main
from furuta_pin.sim.compiled import BLOCK, FastDynamics, rollout
from furuta_pin.sim.scenario import Scenario, run_scenario
from furuta_pin.sim.simulator import SimConfig, Simulator

BENCH = Path(__file__).resolve().parent.parent / "bench" / "controllers_everyrig.py"


def _counts(rig: str) -> float:
    """One count of the rig's pendulum encoder [rad]."""
    return 2.0 * math.pi / get_rig(rig).counts_per_rev[1]


def _tail(res, seconds: float = 2.0) -> float:
    """The largest ``|theta_pend|`` (wrapped) over the last ``seconds`` of a run [rad]."""
    e = (res.log.x[:, 1] + math.pi) % (2.0 * math.pi) - math.pi
    return float(np.max(np.abs(e[-round(seconds / res.config.ts) :])))


def _natural_torque(model) -> float:
    """``(M11 - M12^2/M22) m1 g l1 / M12`` hanging, from the mass matrix and the potential energy [N m]."""
    M = model.mass_matrix(np.array([0.0, math.pi]))
    Mu = model.mass_matrix(np.zeros(2))
    mgl = -model.potential_energy(np.array([0.0, math.pi])) / 2.0
    return (M[0, 0] - Mu[0, 1] ** 2 / Mu[1, 1]) * mgl / Mu[0, 1]


@pytest.mark.parametrize(
    ("rig", "controller", "t_max"),
    [("kasahara", "textbook_window", 2.0), ("kasahara", "textbook", 2.0), ("kasahara", "astrom", 4.0)],
)
def test_carried_swingup_catches_and_balances_within_encoder_counts(rig, controller, t_max):
    """From hanging the carried swing-up is caught before t_max and |theta_pend| stays within 4 counts after.

    Measured: kasahara textbook / textbook_window caught at 1.195 s, 0.82 counts over the last
    2 s of 6 s; astrom at 2.79 s, 1.66 counts. The swing-up's torque stays inside the swing limit
    the rig gets for its missing declared limit: the textbook rig's 3.49 natural torques.
    """
    res = run_scenario(Scenario(rig=rig, controller=controller, duration=6.0))
    assert res.caught and 0.0 < res.t_catch < t_max
    assert _tail(res) < 4.0 * _counts(rig)
    limit = reference_headroom() * _natural_torque(res.model)
    swing = np.array([m == "swing_up" for m in res.log.mode])
    assert swing.sum() > 100 and np.max(np.abs(res.log.tau[swing])) <= limit * (1.0 + 1e-12)


@pytest.mark.parametrize(("rig", "counts"), [("qube_servo2", 3.0), ("acosta", 10.0)])
def test_io_linearising_balances_from_005_rad_within_encoder_counts(rig, counts):
    """From 0.05 rad the registry's IO law holds the pendulum within a few encoder counts over the last 2 s of 8 s.

    QUBE-Servo 2 (voltage drive, joint damping): without the damping compensated it fell (2.37 rad
    at 15 s); measured 0.74 counts. acosta (LuGre arm, compensated through the observer): with
    the fixed k2 = 5 (zero dynamics damped at 0.21) it oscillated at 0.088 rad = 14 counts of its
    2000; measured with zeta = 1: under 0.017 rad, 5.4 counts, inside the 0.05 rad of a balance.
    """
    res = run_scenario(Scenario(rig=rig, controller="io_linearising", x0=(0, 0.05, 0, 0), duration=8.0))
    assert _tail(res) < counts * _counts(rig)
    assert _tail(res) < 0.05


@pytest.mark.parametrize("rig", ["hernandez_guzman", "acosta", "kasahara", "qube_servo2"])
def test_scaled_io_law_closed_loop_poles(rig):
    """The Jacobian of Pinocchio's closed loop under IOLinearising.scaled has -ky, 0 and a double pole at -w_z.

    ``w_z = sqrt(a0 / (k1 b - 1))`` with ``a0`` and ``b`` recomputed from the pendulum row of the
    mass matrix and the gravity torque at the upright; zeta = 1 makes the zero-dynamics pair a
    double real pole (finite differences split it by ~1e-5 w_z).
    """
    m = load_model(rig)
    c = IOLinearising.scaled(m)
    M = m.mass_matrix(np.zeros(2))
    b = M[0, 1] / M[1, 1]
    h = 1e-6
    g = m.nonlinear_effects(np.array([0.0, h]), np.zeros(2))[1]
    a0 = -g / h / M[1, 1]  # pendulum row at zero arm acceleration: ddq1 = -h2 / M22 = a0 q1
    w_z = math.sqrt(a0 / (c.k1 * b - 1.0))

    def f(x: np.ndarray) -> np.ndarray:
        return np.concatenate((x[2:], m.aba(x[:2], x[2:], np.array([c(0.0, x), 0.0]))))

    J = np.column_stack([(f(d) - f(-d)) / (2 * 1e-6) for d in np.eye(4) * 1e-6])
    lam = np.sort(np.linalg.eigvals(J).real)
    assert lam[0] == pytest.approx(-c.ky, rel=1e-6) and c.ky == pytest.approx(math.sqrt(a0), rel=1e-5)
    assert lam[1] == pytest.approx(-w_z, rel=1e-4) and lam[2] == pytest.approx(-w_z, rel=1e-4)
    assert abs(lam[3]) < 1e-6 * c.ky


def test_io_output_decays_exponentially_with_declared_damping():
    """With joint damping in the plant, the compensated IO law still gives y(t) = y(0) exp(-ky t) (Acosta (3.3)).

    The plant is Pinocchio's ABA with the viscous torques ``-b dq`` on both joints (an adaptive
    integration, 1e-11); the law without the damping terms misses the exponential by more than 1e-3.
    """
    m = load_model("qube_servo2")
    b = (2e-3, 1e-4)  # [N m s/rad]

    def closed_loop(c: IOLinearising) -> tuple[np.ndarray, np.ndarray]:
        def f(_t: float, s: np.ndarray) -> np.ndarray:
            tau = np.array([c(0.0, s) - b[0] * s[2], -b[1] * s[3]])
            return np.concatenate((s[2:], m.aba(s[:2], s[2:], tau)))

        t = np.linspace(0.0, 0.5, 51)
        sol = solve_ivp(f, (0.0, 0.5), [0.0, 0.2, 0.5, -0.3], t_eval=t, rtol=1e-11, atol=1e-13)
        return t, np.array([c.output(x) for x in sol.y.T])

    with_damping = IOLinearising.from_model(m, margin=3.0, k2=2.0, ky=5.0, damping=b)
    t, y = closed_loop(with_damping)
    np.testing.assert_allclose(y, y[0] * np.exp(-5.0 * t), rtol=1e-6, atol=1e-9)
    t, y_plain = closed_loop(IOLinearising.from_model(m, margin=3.0, k2=2.0, ky=5.0))
    assert np.max(np.abs(y_plain - y_plain[0] * np.exp(-5.0 * t))) > 1e-3


def test_handover_window_recovers_in_the_simulator():
    """Each edge of kasahara's handover window recovers under the DLQR in the Simulator to HANDOVER_RECOVERED.

    An independent engine (the package Simulator, substep 1 ms, the rig's own limit: none)
    from the four edges the window was verified on and their mirror images; the window is the
    rig-unit start (0.3 rad, 0.56 w0) shrunk by 0.8 until they recover.
    """
    model = load_model("kasahara")
    scales = RigScales.of(model)
    stabiliser, window = handover(model, scales)
    assert window.angle <= 0.3 + 1e-12 and window.rate <= 0.5618 * scales.w0
    cfg = SimConfig(ts=scales.ts, duration=4.0 * scales.period, substep=1e-3, saturation=scales.torque_limit)
    for e, de in ((window.angle, window.rate), (window.angle, -window.rate), (0.0, window.rate)):
        for sign in (1.0, -1.0):
            log = Simulator(model, stabiliser, cfg).run(np.array([0.0, sign * e, 0.0, sign * de]))
            assert abs(log.x[-1, 1]) < HANDOVER_RECOVERED


def test_carried_textbook_kernel_equals_the_python_law_on_kasahara():
    """The carried (15.10) with its swing clip: the batched compiled rollout equals the per-sample loop to 1e-10."""
    model = load_model("kasahara")
    ctl = make_controller("textbook", model)
    assert kernel_of(ctl) is not None
    cfg = SimConfig(ts=0.005, duration=2.0, substep=1e-3)
    starts = np.array([[0.0, math.pi - 0.1, 0.0, 0.0], [0.3, math.pi + 0.4, 0.0, 1.0]])
    res = rollout(
        FastDynamics(model),
        ctl,
        np.repeat(starts, BLOCK, axis=0),
        ts=cfg.ts,
        duration=cfg.duration,
        substep=cfg.substep,
        saturation=math.inf,
        record_every=1,
    )
    clip = swing_limit(RigScales.of(model))
    for j, x0 in enumerate(starts):
        log = Simulator(model, ctl, replace(cfg, engine="step")).run(x0)
        i = j * BLOCK + BLOCK - 1
        assert np.abs(res.x[i] - log.x).max() <= 1e-10
        assert np.abs(res.u[i] - log.tau).max() <= 1e-10
        swing = np.array([m == "swing_up" for m in log.mode])
        assert swing.sum() > 50 and np.max(np.abs(log.tau[swing])) <= clip * (1.0 + 1e-12)


@pytest.mark.parametrize("controller", ["textbook", "textbook_window", "astrom", "speed_gradient"])
def test_carried_swingups_refused_below_the_headroom_they_were_tuned_at(controller):
    """On the QUBE-Servo 2 (0.05 N m, 1.57 natural torques) a run refuses the carried laws, naming the torque.

    The law is built (a finite torque near hanging); the run's start-state check refuses it. The
    torque needed is the textbook rig's limit in its natural torques (0.092 N m / 0.02633 N m)
    times the QUBE's natural torque, both recomputed here from the mass matrices and energies.
    """
    model = load_model("qube_servo2")
    ref = load_model("hernandez_guzman")
    need = get_rig("hernandez_guzman").torque_limit / _natural_torque(ref) * _natural_torque(model)
    ctl = make_controller(controller, model)
    x0 = np.array([0.0, math.pi - 0.1, 0.0, 0.0])
    assert math.isfinite(ctl(0.0, x0))
    ctl.reset()
    with pytest.raises(ControllerError, match=r"needs a torque limit of 3\.49 natural torques") as err:
        ctl.prepare(x0)
    assert f"{need:.4g} N m on rig 'qube_servo2'" in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("argv", "start"),
    [
        (
            ["--controller", "smooth"],
            "error: controller 'smooth' needs a torque limit of 15.7 natural torques",
        ),
        (
            ["--rig", "kasahara", "--controller", "smooth"],
            "error: controller 'smooth' needs a torque limit of 15.7 natural torques",
        ),
        (
            ["--rig", "kasahara", "--controller", "textbook_fig15_8"],
            "error: controller 'textbook_fig15_8' has the gains printed in chapter 15",
        ),
        (
            ["--rig", "qube_servo2", "--controller", "textbook_experiment"],
            "error: controller 'textbook_experiment' has the gains printed in chapter 15",
        ),
        (["--rig", "acosta", "--ts", "0.02"], "error: LuGre compensation at ts = 0.02 s"),
    ],
    ids=["smooth_hg", "smooth_kasahara", "fig15_8_kasahara", "experiment_qube", "acosta_ts_0.02"],
)
def test_sim_refuses_before_the_run_with_one_line(argv, start, tmp_path, capsys):
    """The sim exits 2 before the first sample with one line on stderr, and writes no output."""
    assert main([*argv, "--json", "--out", str(tmp_path / "out")]) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(start) and "Traceback" not in cap.err
    assert cap.out == "" and not (tmp_path / "out").exists()


def test_smooth_refusal_names_the_torque_from_the_model():
    """On the textbook rig the smooth law is built (its kernel stays), and its run refusal names 15.7 natural torques."""
    model = load_model("hernandez_guzman")
    ctl = make_controller("smooth", model)
    assert kernel_of(ctl) is not None
    with pytest.raises(ControllerError) as err:
        ctl.prepare(np.array([0.0, math.pi - 0.1, 0.0, 0.0]))
    assert f"{15.7 * _natural_torque(model):.4g} N m on rig 'hernandez_guzman'" in str(err.value)


def test_held_kick_of_acosta_from_the_mass_matrix():
    """held_kick = tau_c ts / (M11 - M12^2/M22) / w0 at the upright; acosta passes at 5 ms and is refused at 20 ms."""
    model = load_model("acosta")
    law = declared(model).arm_friction
    M = model.mass_matrix(np.zeros(2))
    mgl = -model.potential_energy(np.array([0.0, math.pi])) / 2.0
    w0 = math.sqrt(mgl / M[1, 1])
    tau_c = max(law.tau_c)
    for ts in (0.005, 0.02):
        assert held_kick(model, law, ts) == pytest.approx(
            tau_c * ts / (M[0, 0] - M[0, 1] ** 2 / M[1, 1]) / w0, rel=1e-12
        )
    assert held_kick(model, law, 0.005) < MAX_HELD_KICK < held_kick(model, law, 0.02)


def test_bench_table_cell_reports_a_refusal_and_a_catch():
    """bench/controllers_everyrig.py: one refused cell (smooth on the textbook rig) and one caught cell (kasahara)."""
    spec = importlib.util.spec_from_file_location("controllers_everyrig", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    refused = bench.run_cell("hernandez_guzman", "smooth", 1.0)
    assert refused["outcome"] == "refused" and "15.7 natural torques" in refused["message"]
    caught = bench.run_cell("kasahara", "textbook", 4.0)
    assert caught["outcome"] == "ok" and 1.0 < caught["t_catch"] < 2.0
    assert caught["final_abs_pend"] < 4.0 * _counts("kasahara")
