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
from furuta_pin.controllers.kernel import kernel_of
from furuta_pin.controllers.registry import REGISTRY, make_controller
from furuta_pin.errors import ControllerError, SimulationError
from furuta_pin.plant.friction import PendulumDamping
from furuta_pin.plant.sensors import SensorConfig
from furuta_pin.sim.compiled import BLOCK, FastDynamics, rollout
from furuta_pin.sim.simulator import Plant, SimConfig, Simulator

#: The registry entries that must have a kernel (a regression that loses one fails here).
COMPILED = {"textbook_window", "textbook", "textbook_fig15_8", "textbook_experiment", "lqr", "table_15_3a"}
RIGS = ("hernandez_guzman", "acosta")


def _x0(name: str) -> np.ndarray:
    """Starts that exercise each law: from near hanging for swing-ups, near upright for stabilisers."""
    if name in ("lqr", "table_15_3a"):
        return np.array([[0.2, 0.15, 0.0, -0.3], [0.0, 2 * math.pi - 0.1, 0.5, 0.0]])
    return np.array([[0.0, math.pi - 0.1, 0.0, 0.0], [0.3, math.pi + 0.4, 0.0, 1.0]])


def test_the_expected_registry_controllers_have_kernels():
    """The state-feedback and textbook entries of the registry compile; the set is not empty."""
    model = load_model("hernandez_guzman")
    have = {n for n in REGISTRY if kernel_of(make_controller(n, model)) is not None}
    assert COMPILED <= have


@pytest.mark.parametrize("rig", RIGS)
@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_per_sample_loop_equals_the_batched_rollout(name, rig):
    """Simulator per sample (controller from Python) equals the batched compiled rollout to 1e-10."""
    model = load_model(rig)
    ctl = make_controller(name, model)
    if kernel_of(ctl) is None:
        pytest.skip(f"{name} has no compiled kernel (runs per sample only)")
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
    """A component without a kernel runs on Pinocchio; sensors, delay or a controller without a kernel per sample."""
    model = load_model("hernandez_guzman")
    cfg = SimConfig(ts=0.01, duration=0.2, substep=1e-3)
    lqr = make_controller("lqr", model)
    x0 = [0.0, 0.1, 0.0, 0.0]
    cases = [
        (Simulator(Plant(model, [PendulumDamping()]), lqr, cfg), "pinocchio", "no compiled kernel"),
        (Simulator(model, lqr, cfg, SensorConfig(counts_per_rev=(1024, 1024))), "step", "sensors"),
        (Simulator(model, lqr, replace(cfg, delay=1)), "step", "delay"),
        (Simulator(model, make_controller("smooth", model), cfg), "step", "has no compiled kernel"),
        (Simulator(model, lqr, replace(cfg, integrator="adaptive")), "pinocchio", "adaptive"),
        (Simulator(model, lqr, cfg), "compiled", None),
    ]
    for sim, engine, why in cases:
        caplog.clear()
        with caplog.at_level(logging.INFO, logger="furuta_pin.sim.simulator"):
            log = sim.run(x0)
        assert log.meta["engine"] == engine
        if why is None:
            assert "engine" not in caplog.text
        else:
            assert why in caplog.text and f"engine {engine}" in caplog.text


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
    """``--engine pinocchio`` runs the reference; the summary's ``engine`` says which ran (encoders: per sample)."""
    import json

    from furuta_pin.sim.__main__ import main

    finals = {}
    for engine, expected in (("pinocchio", "pinocchio"), ("compiled", "step")):
        argv = ["--engine", engine, "--duration", "0.5", "--json", "--out", str(tmp_path / engine)]
        assert main(argv) == 0
        summary = json.loads(capsys.readouterr().out)
        assert summary["engine"] == expected
        finals[engine] = np.array(summary["final_state"])
    assert np.abs(finals["pinocchio"] - finals["compiled"]).max() <= 1e-10
    assert main(["--engine", "gpu", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("error:")
