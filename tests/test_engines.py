"""The simulator's engines give one trajectory: compiled, per-sample with the compiled step, Pinocchio.

Every registry controller that has a compiled kernel runs (1) in the per-sample loop, called from
Python at each sample, and (2) inside the batched compiled rollout with enough states for the
parallel, vectorised block loop; and the simulator's default compiled run is checked against the
Pinocchio reference engine.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace

import numpy as np
import pytest

from furuta_pin import load_model
from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import kernel_of
from furuta_pin.controllers.registry import REGISTRY, make_controller
from furuta_pin.errors import ControllerError, SimulationError
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.friction import PendulumDamping
from furuta_pin.plant.sensors import SensorConfig
from furuta_pin.sim.compiled import BLOCK, FastDynamics, rollout
from furuta_pin.sim.simulator import Plant, SimConfig, Simulator

#: The registry entries that must have a kernel (a regression that loses one fails here).
COMPILED = {
    "auto",
    "astrom",
    "textbook_window",
    "textbook",
    "textbook_fig15_8",
    "textbook_experiment",
    "lqr",
    "table_15_3a",
    "speed_gradient",
    "smooth",
    "io_linearising",
}
RIGS = ("hernandez_guzman", "acosta")


def _x0(name: str) -> np.ndarray:
    """Starts that exercise each law: from near hanging for swing-ups, near upright for stabilisers."""
    if name in ("lqr", "table_15_3a", "io_linearising"):
        return np.array([[0.2, 0.15, 0.0, -0.3], [0.0, 2 * math.pi - 0.1, 0.5, 0.0]])
    return np.array([[0.0, math.pi - 0.1, 0.0, 0.0], [0.3, math.pi + 0.4, 0.0, 1.0]])


class _NoKernel(PlantComponent):
    """A component written in Python only: a linear arm damper."""

    name = "no_kernel"

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        return np.array([-1e-4 * x[2], 0.0])


class _PythonLaw(Controller):
    """A law written in Python only (no kernel): zero torque."""

    name = "python_law"

    def __call__(self, t: float, x: np.ndarray) -> float:
        return 0.0


def test_the_expected_registry_controllers_have_kernels():
    """The state-feedback and textbook entries of the registry compile; the set is not empty."""
    model = load_model("hernandez_guzman")
    have = {n for n in REGISTRY if kernel_of(make_controller(n, model)) is not None}
    assert COMPILED <= have


@pytest.mark.parametrize("rig", RIGS)
@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_per_sample_loop_equals_the_batched_rollout(name, rig):
    """Simulator per sample (controller from Python) equals the batched compiled rollout to 1e-10.

    A controller without a kernel (:data:`PER_SAMPLE`) is checked engine against engine instead: the
    ``step`` engine equals Pinocchio (:func:`_step_equals_pinocchio`). No registry entry is skipped.
    """
    model = load_model(rig)
    ctl = make_controller(name, model)
    if kernel_of(ctl) is None:
        assert name in PER_SAMPLE  # a controller that loses its kernel fails here
        _step_equals_pinocchio(name, rig)
        return
    cfg = SimConfig(ts=model.rig.ts, duration=2.0, substep=1e-3, saturation=model.rig.torque_limit)
    starts = _x0(name)
    X0 = np.repeat(starts, BLOCK, axis=0)  # 2 blocks: the parallel, vectorised path
    res = rollout(
        FastDynamics(model),
        ctl,
        X0,
        ts=cfg.ts,
        duration=cfg.duration,
        substep=cfg.substep,
        saturation=cfg.saturation,
        record_every=1,
        on_error="report",
    )
    for j, x0 in enumerate(starts):
        i = j * BLOCK + BLOCK - 1
        if res.status[i]:
            # the law is singular on this rig from this start ((15.10) with K_E too large for k_w):
            # the per-sample loop stops on the same state with the same verdict
            assert res.status[i] == 1
            with pytest.raises(ControllerError, match="denominator"):
                Simulator(model, ctl, replace(cfg, engine="step")).run(x0)
            continue
        log = Simulator(model, ctl, replace(cfg, engine="step")).run(x0)
        assert log.meta["engine"] == "step"
        np.testing.assert_array_equal(res.t, log.t)
        assert np.abs(res.x[i] - log.x).max() <= 1e-10
        assert np.abs(res.u[i] - log.tau).max() <= 1e-10
        kernel_modes = np.where(res.mode_log[i] == 1.0, *kernel_of(ctl).modes[::-1])
        assert kernel_modes.tolist() == log.mode.tolist()


#: The registry entries without a kernel (a Crocoddyl solve per sample cannot run inside numba): the
#: ``step`` engine (the compiled plant step, the controller called from Python) against Pinocchio.
PER_SAMPLE = {"optimal", "nmpc"}

#: How long the ``step`` and Pinocchio engines are compared per rig [s] (acosta: see PRESET_WINDOWS); the
#: NMPC on acosta plans an 800-knot horizon (1 ms samples): its first, cold solve takes about 7 s per engine
#: here and each later sample 17 ms, so 0.1 s.
PER_SAMPLE_WINDOWS = {"hernandez_guzman": 2.0, "acosta": 0.9}
SHORT_WINDOWS = {("nmpc", "acosta"): 0.1}

#: Where the law itself amplifies rounding beyond 1e-10, the window of the 1e-10 comparison [s]; after it
#: the engines must stay within the loop's own spread under a one-ulp change of the start. The NMPC's
#: real-time iteration (one Box-FDDP Gauss-Newton step per sample, warm-started from the last plan) turns
#: a 1e-15 state difference into 2e-12 N m within three samples on the default rig (measured: the engines
#: differ by 5.3e-11 at 0.05 s, 2.6e-10 at 0.1 s, 2.9e-9 from 0.3 s on; the Pinocchio engine alone from the
#: start moved by one ulp, by 1.2e-10, 6.7e-10 and 7.8e-9; torques within 3e-11 N m throughout).
AMPLIFIED = {("nmpc", "hernandez_guzman"): 0.05}


def _step_equals_pinocchio(name: str, rig: str) -> None:
    """The ``step`` engine equals the Pinocchio engine for a per-sample controller (see :data:`PER_SAMPLE`).

    States to 1e-10 of their scale (acosta's optimal plan, made for its friction, spins the frictionless
    arm to 1e3 rad), torques to 1e-10 N m, the same modes; both runs leave the start.
    """
    model = load_model(rig)
    window = SHORT_WINDOWS.get((name, rig), PER_SAMPLE_WINDOWS[rig])
    cfg = SimConfig(ts=model.rig.ts, duration=window, substep=1e-3, saturation=model.rig.torque_limit)
    x0 = np.array([0.0, math.pi - 0.1, 0.0, 0.0])
    logs = {}
    for engine in ("step", "pinocchio"):
        log = Simulator(model, make_controller(name, model), replace(cfg, engine=engine)).run(x0)
        assert log.meta["engine"] == engine and "engine_reason" not in log.meta
        logs[engine] = log
    a, b = logs["step"], logs["pinocchio"]
    np.testing.assert_array_equal(a.t, b.t)
    assert a.mode.tolist() == b.mode.tolist()
    dx = np.abs(a.x - b.x).max(axis=1)
    scale = max(1.0, float(np.abs(b.x).max()))
    early = a.t <= AMPLIFIED.get((name, rig), window) + 1e-12
    assert dx[early].max() <= 1e-10 * scale
    assert np.abs(a.x[-1] - x0).max() > 1e-2  # the loop moved the state
    if (name, rig) not in AMPLIFIED:
        assert dx.max() <= 1e-10 * scale
        assert np.abs(a.tau - b.tau).max() <= 1e-10
        return
    assert np.abs(a.tau - b.tau).max() <= 1e-10
    x1 = x0.copy()
    x1[1] = np.nextafter(x1[1], 4.0)  # the start one ulp away, on the reference engine
    c = Simulator(model, make_controller(name, model), replace(cfg, engine="pinocchio")).run(x1)
    spread = np.maximum.accumulate(np.abs(c.x - b.x).max(axis=1))
    assert np.all(dx[~early] <= spread[~early])


@pytest.mark.parametrize("name", sorted(COMPILED))
def test_compiled_run_equals_the_pinocchio_reference(name):
    """The default (compiled) Simulator run equals the Pinocchio engine to 1e-10, with the same catch."""
    model = load_model("hernandez_guzman")
    cfg = SimConfig(ts=0.01, duration=2.0, substep=1e-3, saturation=model.rig.torque_limit)
    x0 = _x0(name)[0]
    runs = {}
    for engine in ("compiled", "pinocchio"):
        ctl = make_controller(name, model)
        log = Simulator(model, ctl, replace(cfg, engine=engine)).run(x0)
        runs[engine] = (log, getattr(ctl, "t_catch", None), getattr(ctl, "theta1d", None))
        assert log.meta["engine"] == engine
    (a, ta, pa), (b, tb, pb) = runs["compiled"], runs["pinocchio"]
    assert np.abs(a.x - b.x).max() <= 1e-10
    assert np.abs(a.tau - b.tau).max() <= 1e-10
    assert np.abs(a.energy - b.energy).max() <= 1e-10
    assert a.mode.tolist() == b.mode.tolist()
    assert (ta, pa) == (tb, pb)
    assert np.abs(a.x[-1] - x0).max() > 1e-3  # the loop moved the state


def test_fallbacks_are_per_run_and_say_why(caplog):
    """A component without a kernel runs on Pinocchio (named), noise or a Python law per sample; the rest compiles."""
    model = load_model("hernandez_guzman")
    cfg = SimConfig(ts=0.01, duration=0.2, substep=1e-3)
    lqr = make_controller("lqr", model)
    x0 = [0.0, 0.1, 0.0, 0.0]
    cases = [
        (Simulator(Plant(model, [_NoKernel()]), lqr, cfg), "pinocchio", "'no_kernel' has no compiled kernel"),
        (Simulator(Plant(model, [PendulumDamping()]), lqr, cfg), "compiled", None),
        (Simulator(model, lqr, cfg, SensorConfig(counts_per_rev=(1024, 1024))), "compiled", None),
        (Simulator(model, lqr, replace(cfg, delay=1)), "compiled", None),
        (Simulator(model, lqr, cfg, SensorConfig(noise_std=1e-4)), "step", "noise"),
        (Simulator(model, _PythonLaw(), cfg), "step", "has no compiled kernel"),
        (Simulator(model, lqr, replace(cfg, integrator="adaptive")), "pinocchio", "adaptive"),
        (Simulator(model, lqr, cfg), "compiled", None),
    ]
    for sim, engine, why in cases:
        caplog.clear()
        with caplog.at_level(logging.INFO, logger="furuta_pin.sim.simulator"):
            log = sim.run(x0)
        assert log.meta["engine"] == engine
        if why is None:
            assert "engine" not in caplog.text and "engine_reason" not in log.meta
        else:
            assert why in caplog.text and f"engine {engine}" in caplog.text
            assert why in log.meta["engine_reason"]


def test_engine_field_is_validated():
    """An unknown engine names the field and the valid values."""
    with pytest.raises(SimulationError, match="'engine' must be one of compiled, step, pinocchio"):
        SimConfig(ts=0.01, duration=1.0, engine="gpu")  # type: ignore[arg-type]


def test_compiled_run_reports_a_singular_law_like_the_per_sample_loop():
    """A (15.10) denominator <= 0 stops both engines with a ControllerError (the compiled one names the time)."""
    from furuta_pin.controllers.swingup_textbook import TextbookGains, TextbookSwingUp

    model = load_model("hernandez_guzman")
    sw = TextbookSwingUp.from_model(model, TextbookGains(kE=1e6, kw=1e-6, kd=1.0, kth=1.0))
    cfg = SimConfig(ts=0.01, duration=0.5)
    with pytest.raises(ControllerError, match=r"non-finite torque at t = 0.0000 s"):
        Simulator(model, sw, cfg).run([0.0, math.pi - 0.1, 0.0, 0.0])
    with pytest.raises(ControllerError, match="denominator"):
        Simulator(model, sw, replace(cfg, engine="step")).run([0.0, math.pi - 0.1, 0.0, 0.0])


def test_sim_cli_engine_option_and_summary_key(tmp_path, capsys):
    """``--engine pinocchio`` runs the reference; the summary's ``engine`` says which ran (the default: compiled)."""
    import json

    from furuta_pin.sim.__main__ import main

    finals = {}
    for engine, expected in (("pinocchio", "pinocchio"), ("compiled", "compiled")):
        argv = ["--engine", engine, "--duration", "0.5", "--json", "--out", str(tmp_path / engine)]
        assert main(argv) == 0
        summary = json.loads(capsys.readouterr().out)
        assert summary["engine"] == expected
        finals[engine] = np.array(summary["final_state"])
    assert np.abs(finals["pinocchio"] - finals["compiled"]).max() <= 1e-10
    assert main(["--engine", "gpu", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("error:")


#: Each preset's default run (its encoders, saturation, friction, drive) and how long the two engines
#: are compared. On acosta (stiff LuGre bristles on a 1 ms loop) the plant itself amplifies the engines'
#: rounding difference while both apply the very same torques and read the very same counts (measured with
#: the swing-up that regulates the arm-frame energy: 4e-15 at 0.1 s, 5.4e-12 at 0.9 s, 7.7e-10 at 1.0 s as
#: the arm sticks; a 1e-14 change of the start moves the same run by 9e-10 at 0.1 s), so its window is 0.9 s.
PRESET_WINDOWS = {"hernandez_guzman": 1.5, "acosta": 0.9, "kasahara": 1.5, "qube_servo2": 1.5}

#: The engine each preset's default run takes: one compiled call, acosta's friction compensation through
#: the LuGre observer (an extended Kalman filter, controllers/velocity_observer.py) included.
PRESET_ENGINES = {
    "hernandez_guzman": "compiled",
    "acosta": "compiled",
    "kasahara": "compiled",
    "qube_servo2": "compiled",
}


@pytest.mark.parametrize("rig", sorted(PRESET_WINDOWS))
def test_preset_default_run_runs_compiled_and_equals_pinocchio(rig):
    """The default run of each preset takes the compiled path (no Pinocchio) and equals the Pinocchio engine to 1e-10."""
    from furuta_pin.sim.scenario import Scenario, run_scenario

    runs = {e: run_scenario(Scenario(rig=rig, duration=PRESET_WINDOWS[rig], engine=e)) for e in ENGINES}
    fast, ref = runs["compiled"], runs["pinocchio"]
    assert fast.log.meta["engine"] == PRESET_ENGINES[rig] and ref.log.meta["engine"] == "pinocchio"
    assert np.abs(fast.log.x - ref.log.x).max() <= 1e-10
    assert np.abs(fast.log.tau - ref.log.tau).max() <= 1e-10
    assert np.abs(fast.log.x_meas - ref.log.x_meas).max() <= 1e-10  # the same encoder counts
    assert fast.log.mode.tolist() == ref.log.mode.tolist()
    peaks = [[getattr(c, "peak_current", 0.0) for c in r.components] for r in (fast, ref)]
    np.testing.assert_allclose(peaks[0], peaks[1], rtol=1e-10, atol=0.0)  # the voltage motor's peak current
    assert np.abs(fast.log.x[-1] - fast.log.x[0]).max() > 1e-2  # the loop moved the state


ENGINES = ("compiled", "pinocchio")


class _Constant(Controller):
    """A constant arm torque (Python only)."""

    name = "constant"

    def __init__(self, u: float) -> None:
        self.u = u

    def __call__(self, t: float, x: np.ndarray) -> float:
        return self.u


@pytest.mark.parametrize("ratio", [0.995, 1.005])
def test_set_valued_friction_sticks_or_slips_alike_in_both_engines(ratio):
    """Just below the Coulomb level the arm stays stuck in both engines, just above it slides in both, equal to 1e-10."""
    from furuta_pin.model.friction import CoulombViscous
    from furuta_pin.plant.friction import ArmFriction

    model = load_model("hernandez_guzman")
    tau_c = 0.02
    cfg = SimConfig(ts=0.01, duration=1.0, substep=1e-3)
    logs = {}
    for engine in ENGINES:
        plant = Plant(model, [ArmFriction(model, CoulombViscous(tau_c, 1e-4)), PendulumDamping()])
        logs[engine] = Simulator(plant, _Constant(ratio * tau_c), replace(cfg, engine=engine)).run(
            [0, math.pi, 0, 0]
        )
    a, b = logs["compiled"], logs["pinocchio"]
    assert a.meta["engine"] == "step"
    assert np.abs(a.x - b.x).max() <= 1e-10
    moved = np.abs(a.x[:, 2]).max()
    assert (moved <= 1e-12) if ratio < 1 else (moved > 1e-2)


@pytest.mark.parametrize("rig", ["hernandez_guzman", "acosta", "kasahara"])
def test_whole_run_compiles_with_encoders_delay_and_friction(rig):
    """A kernel law with the rig's encoders, a sample of delay and friction is one compiled call.

    It equals the per-sample loop (Python sensors, delay line, controller call) bit for bit, and the
    Pinocchio engine to 1e-10 over the first 0.5 s: the encoders' counts are the same in every engine,
    so between count changes the torque is the same and the upright's open-loop instability (about
    e^(9 t) on these rigs) grows the integrators' rounding difference, 1e-9 after 1.5 s.
    """
    from furuta_pin.sim.scenario import Scenario, run_scenario

    sc = dict(rig=rig, controller="lqr", x0=(0.0, 0.1, 0.0, 0.0), duration=1.5, delay=1, compensation=False)
    runs = {e: run_scenario(Scenario(engine=e, **sc)) for e in ("compiled", "step", "pinocchio")}
    fast, step, ref = (runs[e].log for e in ("compiled", "step", "pinocchio"))
    assert (fast.meta["engine"], step.meta["engine"]) == ("compiled", "step")
    for name in ("x", "x_meas", "tau", "tau_cmd"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(step, name))
    early = fast.t <= 0.5
    assert np.abs(fast.x[early] - ref.x[early]).max() <= 1e-10
    np.testing.assert_array_equal(fast.x_meas[:, :2], ref.x_meas[:, :2])  # the same encoder counts throughout
    assert fast.tau[0] == 0.0 and np.any(fast.tau[1:] != 0.0)  # the delay line starts empty
    res = 2 * math.pi / np.array(runs["compiled"].model.rig.counts_per_rev)
    counts = (fast.x_meas[:, :2] - fast.x_meas[0, :2]) / res
    assert np.abs(counts - np.round(counts)).max() <= 1e-6  # whole encoder counts
    assert np.abs(fast.x[-1] - fast.x[0]).max() > 1e-3  # the loop moved the state


def test_lqi_kernel_keeps_its_integrator_like_the_per_sample_law():
    """LQI compiled (its integrator in the kernel memory) equals Pinocchio per sample to 1e-10, final xi included."""
    from furuta_pin.controllers.lqi import LQI

    model = load_model("kasahara")
    ts = model.rig.ts
    cfg = SimConfig(ts=ts, duration=1.5, substep=1e-3, saturation=model.rig.torque_limit or math.inf)
    x0 = [0.3, 0.1, 0.0, 0.0]  # an arm offset the integrator must remove
    out = {}
    for engine in ENGINES:
        ctl = LQI.from_model(model, np.diag([10.0, 10.0, 0.1, 0.1, 20.0]), 1.0, ts)
        log = Simulator(model, ctl, replace(cfg, engine=engine)).run(x0)
        out[engine] = (log, ctl.xi)
    (a, xa), (b, xb) = out["compiled"], out["pinocchio"]
    assert a.meta["engine"] == "compiled"
    assert np.abs(a.x - b.x).max() <= 1e-10 and abs(xa - xb) <= 1e-10
    # the integrator is the sum of ts * arm error over the samples the law saw (the last one included)
    assert xb == pytest.approx(ts * float(np.sum(b.x[:, 0])), rel=1e-12)
    assert abs(xa) > 1e-3


def _side_by_side(
    ctl_py: Controller, ctl_k: Controller, samples: list[tuple[float, np.ndarray]]
) -> np.ndarray:
    """The per-sample controller and the kernel law of a twin stepped on the same samples; the two torques."""
    kern = kernel_of(ctl_k)
    assert kern is not None
    mem = kern.initial()
    out = []
    for t, x in samples:
        u_k = kern.law(kern.params, mem, t, float(x[0]), float(x[1]), float(x[2]), float(x[3]))
        out.append((ctl_py(t, x), u_k))
    assert kern.restore is not None
    kern.restore(mem)
    return np.array(out)


def _auto_samples(model, duration: float) -> list[tuple[float, np.ndarray]]:
    """A recorded default run (swing-up, catch, balance), then a fall 1.2 rad from the caught upright.

    The fallen pendulum turns back towards the upright with about the energy of the upright at rest
    (the arm at rest), so the swing-up's energy integral runs again after its reset.
    """
    ts = model.rig.ts
    cfg = SimConfig(
        ts=ts, duration=duration, substep=1e-3, saturation=model.rig.torque_limit, engine="pinocchio"
    )
    log = Simulator(model, make_controller("auto", model), cfg).run([0.0, math.pi - 0.1, 0.0, 0.0])
    rows = [(float(t), x.copy()) for t, x in zip(log.t, log.x)]
    t_end, up = rows[-1][0], 2 * math.pi * round(rows[-1][1][1] / (2 * math.pi))
    m22 = float(model.mass_matrix(np.zeros(2))[1, 1])
    mgl = float(-model.potential_energy(np.array([0.0, math.pi])) / 2.0)
    fall = []
    for i in range(50):
        e = 1.2 - 0.004 * i  # the pendulum error, back towards the upright
        rate = -math.sqrt(2.0 * mgl * (1.0 - math.cos(e)) / m22) * (1.0 + 0.002 * i)
        fall.append((t_end + ts * (i + 1), np.array([0.4, up + e, 0.0, rate])))
    return rows + fall


def test_auto_kernel_equals_the_per_sample_supervisor_through_a_catch_and_a_fall():
    """auto's kernel equals the per-sample Supervisor to 1e-12 N m through swing-up, catch, balance and a fall.

    After the fall both reset the swing-up's energy integral and pump again: the integral, the catch
    time and the caught upright the kernel leaves behind equal the per-sample ones.
    """
    model = load_model("hernandez_guzman")
    samples = _auto_samples(model, 3.5)
    ctl_py, ctl_k = make_controller("auto", model), make_controller("auto", model)
    u = _side_by_side(ctl_py, ctl_k, samples)
    assert np.abs(u[:, 0] - u[:, 1]).max() <= 1e-12
    assert (
        ctl_py.t_catch is not None and 1.0 < ctl_py.t_catch < 3.0
    )  # caught in the recorded run (exact angles), then fell
    assert not ctl_py.balancing and not ctl_k.balancing
    assert (ctl_k.t_catch, ctl_k.theta1d) == (ctl_py.t_catch, ctl_py.theta1d)
    assert ctl_k.swing_up.integral == pytest.approx(ctl_py.swing_up.integral, abs=1e-14)
    assert ctl_py.swing_up.integral != 0.0  # the integral ran again after the reset at the fall


def test_voltage_command_kernel_equals_the_per_sample_wrapper():
    """The QUBE's voltage command around auto: the kernel's voltages and last torque equal the per-sample wrapper's."""
    from furuta_pin.controllers.voltage_drive import VoltageCommand
    from furuta_pin.model.declared import declared

    model = load_model("qube_servo2")
    motor = declared(model).motor
    assert motor is not None
    samples = _auto_samples(model, 1.0)
    py = VoltageCommand(make_controller("auto", model), motor)
    kd = VoltageCommand(make_controller("auto", model), motor)
    u = _side_by_side(py, kd, samples)
    assert np.abs(u[:, 0] - u[:, 1]).max() <= 1e-10
    assert kd.torque == pytest.approx(py.torque, abs=1e-14) and py.torque != 0.0
    # the voltage is (R / km) tau + km w of the last torque at the last arm rate
    assert u[-1, 0] == pytest.approx(motor.r / motor.km * py.torque + motor.km * samples[-1][1][2], rel=1e-14)


def test_friction_compensation_kernel_equals_the_per_sample_wrapper():
    """auto with LuGre compensation on the measured rate (acosta): kernel torques, ``z`` and estimate equal the wrapper's.

    The bristle state follows the exact update of (2.28), checked against the model's law as well.
    """
    from furuta_pin.controllers.friction_compensation import FrictionCompensated
    from furuta_pin.model.friction import acosta_table2_lugre

    model = load_model("acosta")
    law = acosta_table2_lugre()
    samples = _auto_samples(model, 1.5)
    py = FrictionCompensated(make_controller("auto", model), law, model.rig.ts)
    kd = FrictionCompensated(make_controller("auto", model), law, model.rig.ts)
    u = _side_by_side(py, kd, samples)
    assert np.abs(u[:, 0] - u[:, 1]).max() <= 1e-10
    assert (kd.z, kd.estimate) == pytest.approx((py.z, py.estimate), abs=1e-14) and py.estimate != 0.0
    ts = model.rig.ts
    z1 = law.z_step(0.0, 0.7, ts)  # a fresh wrapper's first sample at 0.7 rad/s, by the model's law
    fresh = FrictionCompensated(make_controller("auto", model), law, ts)
    expected = law.sigma0 * z1 + law.sigma1 * z1 / ts + law.sigma2[0] * 0.7
    assert fresh.observe(0.7) == pytest.approx(expected, rel=1e-12) and fresh.z == z1
    # through the observer: a kernel around a kernel law, none around a Python law
    assert (
        kernel_of(FrictionCompensated.with_observer(make_controller("auto", model), model, law, ts))
        is not None
    )
    assert kernel_of(FrictionCompensated.with_observer(_PythonLaw(), model, law, ts)) is None


def _sine_log(model, friction: bool, duration: float = 2.0):
    """An open-loop run on acosta with its encoders: 4 sin(4 t) N m from 2.5 rad off hanging (Table 2 friction)."""
    from furuta_pin.model.friction import acosta_table2_lugre
    from furuta_pin.plant.friction import ArmFriction
    from furuta_pin.sim.simulator import simulate

    class Sine(Controller):
        name = "sine"

        def __call__(self, t: float, x: np.ndarray) -> float:
            return 4.0 * math.sin(4.0 * t)

    comps = [ArmFriction(model, acosta_table2_lugre()), PendulumDamping()] if friction else []
    sensors = SensorConfig(counts_per_rev=model.rig.counts_per_rev)
    return simulate(
        Plant(model, comps), Sine(), [0, math.pi - 2.5, 0, 0], SimConfig(0.001, duration), sensors
    )


@pytest.mark.parametrize("friction", [True, False])
def test_compiled_observer_equals_the_pinocchio_reference(friction):
    """The compiled EKF update (lumped knot, its analytic Jacobian) equals the Pinocchio one to 1e-10 of each scale.

    2 s of encoder angles and applied torques of an open-loop run on acosta; with the LuGre law (5 states),
    the bristle row and the friction's central differences included. Measured: 7e-12 of the rates' scale,
    8e-11 of z's, 3e-11 of P's.
    """
    from furuta_pin.controllers.velocity_observer import ObserverConfig, StateObserver
    from furuta_pin.model.friction import acosta_table2_lugre

    model = load_model("acosta")
    log = _sine_log(model, friction)
    law = acosta_table2_lugre() if friction else None
    pair = [
        StateObserver(model, 0.001, ObserverConfig.for_rig(model), law, compiled=c) for c in (True, False)
    ]
    assert [o.compiled for o in pair] == [True, False]
    n = 5 if friction else 4
    est = np.empty((2, len(log.t), n))
    u = 0.0
    for k in range(len(log.t)):
        for j, obs in enumerate(pair):
            x_hat = obs.update(log.x_meas[k, :2], u)
            assert obs.s_hat is not None
            np.testing.assert_array_equal(x_hat, obs.s_hat[:4])
            est[j, k] = obs.s_hat
        u = float(log.tau[k])
    scale = np.abs(est[1]).max(axis=0)
    assert np.all(np.abs(est[0] - est[1]).max(axis=0) <= 1e-10 * scale)
    assert np.abs(pair[0].P - pair[1].P).max() <= 1e-10 * np.abs(pair[1].P).max()
    rms = np.sqrt(np.mean((est[0][:, 2:4] - log.x[:, 2:]) ** 2, axis=0))
    step = 2.0 * math.pi / 1024 / 0.001  # one arm count per sample [rad/s]
    if friction:  # it observes: the rates are far better than a count per sample
        assert np.all(rms < 0.1 * step)


def test_observer_wrappers_run_their_kernel_and_equal_the_pinocchio_path():
    """Observed and the compensation through the observer, around auto: each class runs its kernel.

    It equals the Python path (Pinocchio observer, the inner law per sample) on the same recorded samples
    to 1e-10 of the torque, plus what (2.30) makes of the two observers' bristle states' difference.

    After the samples, the wrapper's ``z``, estimate and observer state are those the kernel left.
    """
    from furuta_pin.controllers.friction_compensation import FrictionCompensated
    from furuta_pin.controllers.velocity_observer import Observed, ObserverConfig, StateObserver
    from furuta_pin.model.friction import acosta_table2_lugre

    model = load_model("acosta")
    law = acosta_table2_lugre()
    log = _sine_log(model, True, 1.0)
    ts = model.rig.ts

    def observer(compiled: bool, lugre: bool) -> StateObserver:
        return StateObserver(
            model, ts, ObserverConfig.for_rig(model), law if lugre else None, compiled=compiled
        )

    pairs = {
        "observed": [Observed(make_controller("auto", model), observer(c, False)) for c in (True, False)],
        "compensated": [
            FrictionCompensated(make_controller("auto", model), law, ts, observer=observer(c, True))
            for c in (True, False)
        ],
    }
    for name, (fast, ref) in pairs.items():
        assert kernel_of(fast) is not None and kernel_of(ref) is None, name
        fast.reset()
        ref.reset()
        u, dz = [], []
        for t, x in zip(log.t, log.x_meas):
            u.append((fast(t, x), ref(t, x)))
            z = [c.observer.s_hat[4] if c.observer.n == 5 else 0.0 for c in (fast, ref)]  # type: ignore[index]
            dz.append(abs(z[0] - z[1]))
        u = np.array(u)
        # the estimate (2.30) weighs the bristle state's change over a sample by sigma1 / ts (1768 N m on
        # acosta): its rounding, 1e-12 rad, is 2e-9 N m of torque (measured: 5.0e-9 N m, 1e-9 of the torque)
        gain = law.sigma0 + 2.0 * law.sigma1 / ts if name == "compensated" else 0.0
        bound = 1e-10 * np.abs(u[:, 1]).max() + gain * max(dz)
        assert np.abs(u[:, 0] - u[:, 1]).max() <= bound, name
        assert np.abs(u[:, 0]).max() > 0.1  # the law acts
        assert fast.observer.s_hat is not None and ref.observer.s_hat is not None
        np.testing.assert_allclose(fast.observer.s_hat, ref.observer.s_hat, rtol=1e-10, atol=1e-12)
        assert fast.mode == ref.mode
    comp, comp_ref = pairs["compensated"]
    assert (comp.z, comp.estimate) == pytest.approx((comp_ref.z, comp_ref.estimate), rel=1e-9)
    assert comp.z == comp.observer.s_hat[4] and comp.estimate != 0.0


def test_subclass_overriding_call_runs_its_own_law_not_the_inherited_kernel():
    """A subclass overriding ``__call__`` but inheriting ``kernel`` runs its own law, per sample.

    Here zero torque: the free motion conserves energy; the inherited LQR kernel would not.
    """
    model = load_model("hernandez_guzman")
    lqr = make_controller("lqr", model)

    class Free(type(lqr)):  # type: ignore[misc]
        def __call__(self, t: float, x: np.ndarray) -> float:
            return 0.0

    free = Free.__new__(Free)
    free.__dict__.update(lqr.__dict__)
    assert kernel_of(lqr) is not None and kernel_of(free) is None
    log = Simulator(model, free, SimConfig(ts=0.01, duration=1.0)).run([0.0, math.pi - 0.5, 0.0, 0.0])
    assert log.meta["engine"] == "step"
    assert np.abs(log.tau).max() == 0.0
    assert np.abs(log.energy - log.energy[0]).max() <= 1e-6 * np.abs(log.energy).max()
