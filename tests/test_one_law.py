"""One effect, one implementation: every identify effect's law is a plant component's, used by both sides.

Checked three ways: no plant component is defined in the identification package but the
user-expression one (the candidate's, whose law is the user's expression); every library
effect composes into components of :mod:`furuta_pin.plant`; and the regression columns are
the plant laws' own numbers: equal to rounding to the closed forms the columns had
before the laws moved, and to the components' torques averaged over a sample.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from furuta_pin.controllers.base import Controller
from furuta_pin.description.rig import get_rig
from furuta_pin.identify.effects import LIBRARY, SimContext, registry
from furuta_pin.identify.effects.base import compose_components
from furuta_pin.identify.effects.coulomb_arm import EPS
from furuta_pin.identify.effects.lugre_arm import bristle
from furuta_pin.identify.effects.motor_electrical import lag_interval_mean
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.friction import CoulombViscous, LuGreParams, sliding_sign
from furuta_pin.plant.delay import InputDelay, delayed_mean
from furuta_pin.plant.drive import TorqueArmature
from furuta_pin.plant.friction import ArmFriction
from furuta_pin.sim.simulator import Plant, SimConfig, Simulator

ROOT = Path(__file__).resolve().parents[1] / "furuta_pin"
PARAMS = {
    "motor_electrical": {"te": 0.0125, "b_emf": 5.6e-4},
    "lugre_arm": {"sigma0": 40.0, "sigma1": 0.01, "tau_c": 0.004, "tau_s": 0.006, "v_s": 0.1},
    "coulomb_arm": {"tau_pos": 0.004, "tau_neg": 0.006},
    "viscous_arm": {"b": 3e-4},
    "base_tilt": {"tilt_x": 0.01, "tilt_y": 0.02},
    "arm_spring": {"k": 0.002, "theta_rest": -0.1},
    "torque_gain": {"gain": 0.8},
    "input_delay": {"samples": 2.25},
    "viscous_pendulum": {"b": 1e-5},
    "pendulum_offset": {"offset": -0.01},
}


def _component_classes(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        node.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ClassDef)
        and any(getattr(b, "id", getattr(b, "attr", "")) == "PlantComponent" for b in node.bases)
    ]


def test_no_plant_component_is_defined_in_identify() -> None:
    """The identification package defines no plant component but the candidate expression's."""
    found = {
        str(p.relative_to(ROOT)): _component_classes(p)
        for p in (ROOT / "identify").rglob("*.py")
        if _component_classes(p)
    }
    assert found == {"identify/candidate.py": ["CandidateComponent"]}


def test_every_effect_composes_into_plant_components() -> None:
    """Each library effect alone becomes components of furuta_pin.plant (or none: an offset, a tilt)."""
    model = FurutaModel.from_rig(get_rig("hernandez_guzman"))
    sim = SimContext(model=model, tau=np.zeros(1), ts=0.005, logged=False)
    reg = registry()
    assert set(PARAMS) == set(LIBRARY)
    kinds = {}
    for name in LIBRARY:
        comps = compose_components([(reg[name], PARAMS[name])], sim)
        assert all(type(c).__module__.startswith("furuta_pin.plant.") for c in comps), name
        kinds[name] = [type(c).__name__ for c in comps]
    assert kinds["coulomb_arm"] == ["ArmFriction"] and kinds["lugre_arm"] == ["ArmFriction"]
    assert kinds["pendulum_offset"] == [] and kinds["base_tilt"] == []
    both = compose_components(
        [(reg["viscous_arm"], PARAMS["viscous_arm"]), (reg["coulomb_arm"], PARAMS["coulomb_arm"])], sim
    )
    (arm,) = both
    assert isinstance(arm, ArmFriction) and arm.friction == CoulombViscous(tau_c=(0.004, 0.006), sigma2=3e-4)


def test_sliding_sign_is_the_columns_old_smooth_sign_and_the_plants_sign() -> None:
    """``sliding_sign(v, 0.02)`` is ``tanh(v / 0.02)`` bit for bit; ``eps = 0`` is ``sgn``; the gap is below 2 e^(-2|v|/eps)."""
    v = np.linspace(-1.0, 1.0, 2001)
    assert np.array_equal(sliding_sign(v, EPS), np.tanh(v / EPS))
    assert np.array_equal(sliding_sign(v, 0.0), np.sign(v))
    gap = np.abs(np.asarray(sliding_sign(v, EPS)) - np.sign(v))
    assert np.all(gap[v != 0] <= 2.0 * np.exp(-2.0 * np.abs(v[v != 0]) / EPS) + 1e-15)
    law = CoulombViscous(tau_c=(1.0, 0.0))
    assert np.array_equal(law.torque(v, EPS), np.maximum(np.tanh(v / EPS), 0.0))


def test_lugre_bristle_is_the_plants_z_step() -> None:
    """The regression's normalised bristle state is sigma0 / tau_c times the plant's z_step, step by step."""
    rng = np.random.default_rng(0)
    v = np.cumsum(rng.normal(0.0, 0.05, 400))
    ts, delta, ratio, v_s = 0.005, 1e-3, 2.0, 0.15
    zb, gt = bristle(v, ts, delta, ratio, v_s)
    law = LuGreParams(sigma0=0.004 / delta, sigma1=0.0, sigma2=0.0, tau_c=0.004, tau_s=0.004 * ratio, v_s=v_s)
    z = 0.0
    for k in range(v.size - 1):
        z = law.z_step(z, 0.5 * (v[k] + v[k + 1]), ts)
        assert zb[k + 1] == pytest.approx(law.sigma0 * z / 0.004, rel=1e-12, abs=1e-15)
    assert np.allclose(gt, np.asarray(law.g(v)) / 0.004, rtol=1e-14)


def _sample_means(comp, u: np.ndarray, m: int, ts: float) -> np.ndarray:  # noqa: ANN001 - a component
    """Per-sample mean of ``u + forces_arm`` of an implicit component driven alone (arm at rest)."""
    x = np.zeros(4)
    z = comp.initial_state(x)
    h = ts / m
    out = np.empty(u.size)
    for k, uk in enumerate(u):
        acc = 0.0
        for _ in range(m):
            f = comp.forces(x, z, float(uk))[0]
            acc += f if comp.is_actuator else float(uk) + f
            z = comp.substep_update(x, x, z, float(uk), h)
        out[k] = acc / m
    return out


def test_delay_queue_means_are_the_regression_law() -> None:
    """The plant's delay queue, averaged over each sample, is delayed_mean, the input_delay column's law."""
    rng = np.random.default_rng(1)
    u = rng.normal(0.0, 1.0, 60)
    for samples, m in ((1.5, 4), (0.3, 3), (2.0, 4), (3.7, 5)):
        comp = InputDelay(samples, 0.005, history=[u[0]] * 8)
        assert np.allclose(_sample_means(comp, u, m, 0.005), delayed_mean(u, samples), rtol=0, atol=1e-12)


def test_armature_means_are_the_regression_lag() -> None:
    """The torque-commanded armature, averaged over each sample, is the motor_electrical column's lag."""
    rng = np.random.default_rng(2)
    u = np.concatenate(([0.3], rng.normal(0.0, 1.0, 80)))
    te, ts = 0.0125, 0.005
    comp = TorqueArmature(te, tau0=float(u[0]))
    assert np.allclose(_sample_means(comp, u, 4, ts), lag_interval_mean(u, ts, te), rtol=0, atol=1e-12)
    a = math.exp(-ts / te)  # the closed form of the column before the law moved to the plant
    y, ref = u[0], np.empty_like(u)
    for k, uk in enumerate(u):
        ref[k] = uk + (y - uk) * (te / ts) * (1.0 - a)
        y = uk + (y - uk) * a
    assert np.allclose(lag_interval_mean(u, ts, te), ref, rtol=0, atol=1e-14)


class _Chirp(Controller):
    name = "chirp"

    def __call__(self, t: float, x: np.ndarray) -> float:
        return 0.02 * math.sin(7.0 * t + 2.0 * t * t) - 0.05 * x[2]


def test_whole_sample_delay_is_the_simulators_latency_queue() -> None:
    """A whole-sample InputDelay gives the same run as the simulator's own delay queue (SimConfig.delay)."""
    model = FurutaModel.from_rig(get_rig("hernandez_guzman"))
    x0 = np.array([0.0, math.pi - 0.2, 0.0, 0.0])
    cfg = {"ts": 0.005, "duration": 0.6, "substep": 0.00125}
    queued = Simulator(Plant(model, []), _Chirp(), SimConfig(**cfg, delay=2)).run(x0)
    component = Simulator(Plant(model, [InputDelay(2, 0.005)]), _Chirp(), SimConfig(**cfg)).run(x0)
    assert np.allclose(queued.x, component.x, rtol=0, atol=1e-12)


def test_sim_model_runs_the_delay_and_the_armature(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``sim --model`` composes a saved input delay and armature lag into the closed loop instead of leaving them out.

    With them the run composes the plant's delay queue and torque-commanded armature, the pendulum stays up and the run differs from the one without.
    """
    import json

    from furuta_pin.description.urdf import write_urdf
    from furuta_pin.identify.saved_model import EFFECTS_FILE, FORMAT, MODEL_FILE
    from furuta_pin.sim.__main__ import main as sim_main

    rig = get_rig("hernandez_guzman")
    runs = {}
    for label, effects in (
        ("bare", []),
        (
            "full",
            [
                {
                    "name": "input_delay",
                    "params": {"samples": 1.5},
                    "coefficients": [0.5],
                    "settings": {"n": 1.0},
                },
                {
                    "name": "motor_electrical",
                    "params": {"te": 0.002, "b_emf": 2e-4},
                    "coefficients": [2e-4],
                    "settings": {"te": 0.002},
                },
            ],
        ),
    ):
        folder = tmp_path / label
        folder.mkdir()
        (folder / MODEL_FILE).write_text(write_urdf(rig), encoding="utf-8")
        doc = {"format": FORMAT, "version": 1, "ts": 0.005, "pendulum_zero": "upright", "effects": effects}
        (folder / EFFECTS_FILE).write_text(json.dumps(doc), encoding="utf-8")
        argv = ["--model", str(folder), "--controller", "lqr", "--x0", "0,0.05,0,0", "--duration", "1"]
        assert sim_main([*argv, "--out", str(tmp_path / f"{label}_out"), "--json"]) == 0
        runs[label] = json.loads(capsys.readouterr().out)
    assert runs["bare"]["balanced"]
    assert runs["full"]["friction"] == ["input_delay", "torque_armature"]
    assert (
        abs(runs["full"]["final_state"][1]) < 0.01
    )  # still upright, the loop slowed by 9.5 ms of lag and delay
    assert runs["full"]["final_state"] != runs["bare"]["final_state"]
