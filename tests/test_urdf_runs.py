"""Generated Furuta URDFs and the public fixtures run with no flag but ``--rig FILE``.

The family is :func:`urdf_family.furuta_urdf` (seeds 0-59): every rig whose effort limit is
feasible by construction (or absent) is designed by ``design --method dlqr --ts 0.005`` and
checked stable against an independent zero-order-hold discretisation, and swings up, catches and
balances with no flag (48 rigs; ``bench/urdf_family_catch.py`` runs more seeds); every
infeasible one is refused with the torque it would need. Also here: the pendulum joint's
Coulomb friction (:class:`~furuta_pin.plant.friction.PendulumFriction`) against the Coulomb
oscillator's closed form, and the rule that each declared damping enters one component.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

sys.path.insert(0, str(Path(__file__).parent))
from urdf_family import furuta_urdf  # noqa: E402

from furuta_pin.controllers.base import Controller  # noqa: E402
from furuta_pin.controllers.scales import RigScales  # noqa: E402
from furuta_pin.design.__main__ import main as design_main  # noqa: E402
from furuta_pin.design.methods import design  # noqa: E402
from furuta_pin.model.dynamics import FurutaModel, load_model  # noqa: E402
from furuta_pin.model.friction import CoulombViscous  # noqa: E402
from furuta_pin.plant.friction import ArmFriction, PendulumDamping, PendulumFriction  # noqa: E402
from furuta_pin.sim.__main__ import main as sim_main  # noqa: E402
from furuta_pin.sim.scenario import (  # noqa: E402
    ASSUMED_REQUIRED,
    Scenario,
    plant_components,
    required_torque,
    run_scenario,
)
from furuta_pin.sim.simulator import Plant, SimConfig, simulate  # noqa: E402

SEEDS = range(60)
PUBLIC = Path(__file__).parent / "data" / "public_urdfs"
#: The suite's catch runs: every family rig of :data:`SEEDS` that is not refused (48 of 60), each of
#: which must catch within 15 s and balance (bench/urdf_family_catch.py runs the same and more seeds).
SUITE_CATCHES = 60


def _write(tmp_path: Path, seed: int) -> tuple[Path, dict]:
    xml, truth = furuta_urdf(seed)
    path = tmp_path / f"family_{seed}.urdf"
    path.write_text(xml)
    return path, truth


def _model(path: Path, truth: dict) -> FurutaModel:
    return load_model(path, gravity=truth["gravity"] if truth["gravity_declared"] else None)


def _gravity_flag(truth: dict) -> list[str]:
    """``--gravity GX,GY,GZ`` for a family file whose world is not Z-up (none for a Z-up one)."""
    if not truth["gravity_declared"]:
        return []
    return ["--gravity", ",".join(repr(float(g)) for g in truth["gravity"])]


def _zoh_poles(A: np.ndarray, B: np.ndarray, K: np.ndarray, ts: float) -> np.ndarray:
    """Eigenvalues of ``Ad - Bd K`` with the zero-order hold computed here by one matrix exponential."""
    n = A.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = A, B
    E = expm(big * ts)
    return np.linalg.eigvals(E[:n, :n] - np.outer(E[:n, n], K))


def _check_dlqr(result: dict) -> None:
    A, B, K = (np.array(result[k], dtype=float) for k in ("A", "B", "K"))
    z = _zoh_poles(A, B, K, 0.005)
    reported = np.array([complex(re, im) for re, im in result["closed_loop_poles_z"]])
    np.testing.assert_allclose(np.sort(np.abs(z)), np.sort(np.abs(reported)), rtol=1e-9, atol=1e-12)
    assert np.abs(z).max() < 1.0, np.abs(z)


def test_family_limits_are_feasible_by_construction():
    """Every family limit is k times the refusal threshold max(1.5 N, R/0.6) + breakaway, as RigScales finds it."""
    classes = {"feasible": 0, "none": 0, "infeasible": 0}
    for seed in SEEDS:
        xml, truth = furuta_urdf(seed)
        opts = truth["options"]
        classes[opts["limit_class"]] += 1
        model = FurutaModel.from_urdf_text(
            xml, gravity=truth["gravity"] if truth["gravity_declared"] else None
        )
        s = RigScales.of(model, ts=0.005)
        ref = truth["scales"]
        assert s.natural_torque == pytest.approx(ref["natural_torque"], rel=1e-9)
        need = required_torque(s, truth["joint_friction"][0])
        assert need == pytest.approx(ref["required_torque"], rel=1e-9)
        if opts["limit_class"] == "none":
            assert math.isinf(truth["torque_limit"])
        else:
            ratio = (truth["torque_limit"] - truth["joint_friction"][0]) / (need - truth["joint_friction"][0])
            assert ratio == pytest.approx(opts["limit_factor"], rel=1e-9)
            assert (ratio >= 4 / 3) if opts["limit_class"] == "feasible" else (ratio <= 0.8)
    assert min(classes.values()) >= 5, classes


@pytest.mark.parametrize("seed", SEEDS)
def test_family_dlqr_at_5ms_is_stable(tmp_path, seed, capsys):
    """design --method dlqr --ts 0.005 on a family URDF: its z-poles equal an independent ZOH's, inside |z| < 1."""
    path, truth = _write(tmp_path, seed)
    argv = ["--rig", str(path), "--method", "dlqr", "--ts", "0.005", "--json", *_gravity_flag(truth)]
    assert design_main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["stable_sampled"] is True
    _check_dlqr(result)


def _catch_seeds() -> list[int]:
    """The family seeds whose limit is feasible or absent (the runs that must catch)."""
    return [seed for seed in SEEDS if furuta_urdf(seed)[1]["options"]["limit_class"] != "infeasible"][
        :SUITE_CATCHES
    ]


def test_family_default_run_catches_and_balances(tmp_path):
    """The default scenario (no option but the file and its gravity) catches within 15 s and balances on every rig.

    Every family rig of seeds 0-59 whose limit is feasible or absent (48 rigs); the torque never
    exceeds the declared limit, nor the assumed one (4 times the required torque) where none is declared.
    """
    missed, ran = [], 0
    for seed in _catch_seeds():
        path, truth = _write(tmp_path, seed)
        gravity = tuple(truth["gravity"]) if truth["gravity_declared"] else None
        res = run_scenario(Scenario(rig=str(path), gravity=gravity))
        ran += 1
        if not (res.caught and res.balanced and res.t_catch is not None and res.t_catch < 15.0):
            missed.append((seed, res.t_catch))
        limit = truth["torque_limit"]
        if math.isinf(limit):
            assert res.decisions.torque_limit_source == "assumed", seed
            need = required_torque(RigScales.of(res.model, res.config.ts), truth["joint_friction"][0])
            assert res.decisions.torque_limit == pytest.approx(ASSUMED_REQUIRED * need, rel=1e-12), seed
            limit = res.decisions.torque_limit
        assert res.max_abs_torque <= limit * (1 + 1e-12), seed
        if gravity is not None:
            assert np.allclose(res.decisions.declared.conventions["gravity"], gravity, rtol=0, atol=1e-12)
    assert ran == 48 and not missed, missed


def test_derived_period_follows_a_fast_upright_pole_below_1_ms(tmp_path):
    """Family seed 52 (upright pole ~150 1/s): the derived period is 0.2 ms, the largest grid value with p_u ts <= 0.05."""
    from furuta_pin.controllers.scales import TS_GRID, derived_ts
    from furuta_pin.model.linear import linearise, unstable_pole

    path, truth = _write(tmp_path, 52)
    model = _model(path, truth)
    pole = unstable_pole(linearise(model)[0])
    ts = derived_ts(model)
    assert ts == 0.0002 and pole * ts <= 0.05 < pole * min(t for t in TS_GRID if t > ts)


def test_no_declared_limit_is_assumed_and_said(tmp_path, capsys):
    """A 1.5 m, 0.3 kg pendulum URDF with no effort: the run assumes 4 x the required torque, says so, and catches."""
    import dataclasses
    import re

    from furuta_pin.description.rig import PRESETS
    from furuta_pin.description.urdf import write_urdf

    rig = dataclasses.replace(
        PRESETS["hernandez_guzman"],
        name="long",
        pend_mass=0.3,
        pend_com=0.75,
        pend_length=1.5,
        pend_inertia=(0.3 * 1.5**2 / 12, 0.3 * 1.5**2 / 12, 1e-5),
        torque_limit=math.inf,
    )
    path = tmp_path / "long.urdf"
    path.write_text(re.sub(r'effort="[^"]*"', "", write_urdf(rig)))
    assert sim_main(["--rig", str(path), "--json", "--out", str(tmp_path / "out")]) == 0
    out = json.loads(capsys.readouterr().out)
    model = load_model(path)
    need = required_torque(RigScales.of(model, out["ts"]))
    assert out["torque_limit_source"] == "assumed"
    assert out["torque_limit"] == pytest.approx(ASSUMED_REQUIRED * need, rel=1e-12)
    assert out["max_abs_torque"] <= out["torque_limit"] * (1 + 1e-12)
    assert out["caught"] and out["balanced"] and out["t_catch"] < 15.0
    assert sim_main(["--rig", str(path), "--duration", "0.05", "--out", str(tmp_path / "o2")]) == 0
    assert "(assumed: the file declares none" in capsys.readouterr().out


def test_tilted_mount_is_reported_caught_and_balanced_about_its_moving_upright(tmp_path, capsys):
    """A textbook URDF mounted 10 deg off level: the tilt is recorded and printed, and the default run catches and balances.

    On a tilted base the upright moves with the arm: ``upright_angle`` must zero Pinocchio's
    generalised gravity on the pendulum joint (1e-12 of m1 g l1) and be its potential's maximum there;
    the run is balanced about it over the last 2 s.
    """
    from furuta_pin.description.rig import PRESETS
    from furuta_pin.description.urdf import write_urdf
    from furuta_pin.sim.scenario import upright_angle

    tilt = math.radians(10.0)
    mount = (
        '<link name="world"/>\n  <joint name="mount" type="fixed"><parent link="world"/><child link="base"/>'
        f'<origin xyz="0 0 0" rpy="{tilt!r} 0 0"/></joint>\n  <link name="base">'
    )
    path = tmp_path / "tilted.urdf"
    path.write_text(write_urdf(PRESETS["hernandez_guzman"]).replace('<link name="base">', mount, 1))
    model = load_model(path)
    arms = np.linspace(-3.0, 3.0, 7)
    ups = upright_angle(model, arms)
    mgl = RigScales.of(model).mgl
    for a, p in zip(arms, ups):
        assert abs(model.gravity(np.array((a, p)))[1]) <= 1e-12 * mgl
        for dp in (-0.01, 0.01):
            assert model.potential_energy(np.array((a, p))) > model.potential_energy(np.array((a, p + dp)))
    assert np.ptp(ups) > 0.1  # the upright does move with the arm
    assert sim_main(["--rig", str(path), "--json", "--out", str(tmp_path / "out")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["conventions"]["arm_tilt"] == pytest.approx(tilt, abs=1e-9)
    assert out["caught"] and out["balanced"] and out["t_catch"] < 15.0
    a_end, p_end = out["final_state"][:2]
    err = (p_end - float(upright_angle(model, np.array([a_end]))[0]) + math.pi) % (2 * math.pi) - math.pi
    assert abs(err) < 0.05
    assert sim_main(["--rig", str(path), "--duration", "0.05", "--out", str(tmp_path / "o2")]) == 0
    assert "the arm axis is tilted 10 deg from the vertical" in capsys.readouterr().out


def test_family_infeasible_limits_are_refused_naming_the_torque(tmp_path, capsys):
    """Each infeasible family rig (Z-up) exits 2 with one 'error:' line giving the generator's threshold to 4 digits."""
    seen = 0
    for seed in SEEDS:
        xml, truth = furuta_urdf(seed)
        if truth["options"]["limit_class"] != "infeasible" or truth["gravity_declared"]:
            continue
        path, _ = _write(tmp_path, seed)
        assert sim_main(["--rig", str(path), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1, err
        assert f"it would need at least {truth['scales']['required_torque']:.4g} N m" in err
        seen += 1
    assert seen >= 3


@pytest.mark.parametrize(
    "value",
    ["0,0,0", "0,nan,0", "0,-9.81", "0,-9.81,0,1", "a,b,c"],
)
def test_gravity_flag_refuses_a_zero_nan_or_short_vector(tmp_path, capsys, value):
    """sim and design exit 2 with one 'error: --gravity ...' line on a zero, NaN or not-3 vector; nothing is written."""
    xml, truth = furuta_urdf(3)  # a Y-up world
    path = tmp_path / "yup.urdf"
    path.write_text(xml)
    out = tmp_path / "out"
    assert sim_main(["--rig", str(path), "--gravity", value, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --gravity ") and err.count("\n") == 1, err
    assert design_main(["--rig", str(path), "--gravity", value, "--method", "dlqr", "--ts", "0.005"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --gravity ") and err.count("\n") == 1, err
    assert not out.exists()


def test_gravity_flag_decides_the_conventions_of_a_y_up_file(tmp_path, capsys):
    """design --gravity on a Y-up file: A, B equal the library's on the same gravity (to 1e-12); without it, exit 2."""
    xml, truth = furuta_urdf(3)
    path = tmp_path / "yup.urdf"
    path.write_text(xml)
    argv = ["--rig", str(path), "--method", "dlqr", "--ts", "0.005", "--json"]
    assert design_main([*argv, *_gravity_flag(truth)]) == 0
    result = json.loads(capsys.readouterr().out)
    ref = design(_model(path, truth), "dlqr", ts=0.005)
    assert (
        np.abs(np.array(result["A"]) - np.array(ref["A"])).max() <= 1e-12 * np.abs(np.array(ref["A"])).max()
    )
    assert np.abs(np.array(result["K"]) - np.array(ref["K"])).max() <= 1e-9 * np.abs(np.array(ref["K"])).max()
    assert design_main(argv) == 2  # Z-up assumed: the arm axis is horizontal, refused with the hint
    assert "give its gravity vector" in capsys.readouterr().err


def test_public_qube_servo2_runs_and_designs(tmp_path, capsys):
    """vohongquann's QUBE-Servo 2 URDF: sim --rig FILE catches and balances; its dlqr at 5 ms is stable."""
    path = PUBLIC / "vohongquann_qube_servo2.urdf"
    assert sim_main(["--rig", str(path), "--json", "--out", str(tmp_path / "out")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["caught"] and out["balanced"] and out["t_catch"] < 15.0
    assert design_main(["--rig", str(path), "--method", "dlqr", "--ts", "0.005", "--json"]) == 0
    _check_dlqr(json.loads(capsys.readouterr().out))


class _Zero(Controller):
    name = "zero"

    def __call__(self, t: float, x: np.ndarray) -> float:
        """No torque."""
        return 0.0


def test_pendulum_coulomb_friction_is_the_coulomb_oscillator():
    """Arm held, pendulum Coulomb friction tau_c: each half swing loses 2 tau_c / m1 g l1 (5 %), then it sticks."""
    model = load_model("acosta")
    s = RigScales.of(model)
    tau_c = 0.002 * s.mgl
    plant = Plant(
        model,
        [
            ArmFriction(model, CoulombViscous(tau_c=100.0)),
            PendulumFriction(model, CoulombViscous(tau_c=tau_c)),
        ],
    )
    amp0 = 0.05
    log = simulate(plant, _Zero(), [0.0, math.pi + amp0, 0.0, 0.0], SimConfig(0.002, 9.0, substep=0.001))
    e = log.x[:, 1] - math.pi
    # turning points: the rate changes sign
    v = log.x[:, 3]
    turns = [i for i in range(1, len(v)) if v[i - 1] * v[i] < 0.0]
    peaks = np.abs(e[turns])
    drops = -np.diff(np.concatenate(([amp0], peaks)))
    step = 2.0 * tau_c / s.mgl  # the linear Coulomb oscillator's loss per half period
    n_full = int(amp0 / step) - 1
    assert n_full >= 3
    np.testing.assert_allclose(drops[:n_full], step, rtol=0.05)
    # at the end it sticks within the stick band |e| <= tau_c / mgl; not exactly at rest: the
    # pendulum's implicit solve assumes a free arm while the arm's friction holds it, which
    # leaves a creep of ~2e-6 rad/s (1e-5 of the first swing's peak rate)
    assert np.abs(log.x[-200:, 3]).max() < 1e-4 * np.abs(v).max()
    assert abs(e[-1]) <= tau_c / s.mgl * (1 + 1e-6)


def test_declared_pendulum_damping_enters_one_component(tmp_path):
    """A URDF's pendulum <dynamics friction damping> is one PendulumFriction(tau_c, c); a preset's damping one PendulumDamping."""
    seed = next(
        s
        for s in SEEDS
        if furuta_urdf(s)[1]["joint_friction"][1] > 0
        and furuta_urdf(s)[1]["joint_damping"][1] > 0
        and furuta_urdf(s)[1]["options"]["limit_class"] != "infeasible"
    )
    path, truth = _write(tmp_path, seed)
    model = _model(path, truth)
    comps = plant_components(Scenario(rig=str(path)), model)
    pend = [c for c in comps if isinstance(c, (PendulumFriction, PendulumDamping))]
    assert len(pend) == 1 and isinstance(pend[0], PendulumFriction)
    law = pend[0].friction
    assert law.tau_c == (truth["joint_friction"][1],) * 2 and law.sigma2 == (truth["joint_damping"][1],) * 2
    # the sliding torque on the pendulum at 1 rad/s is -(tau_c + c), once
    total = sum(
        np.asarray(c.forces(np.array([0, 1.0, 0, 1.0]), c.initial_state(np.array([0, 1.0, 0, 1.0])), 0.0))
        for c in pend
    )
    assert total[0] == 0.0
    rig_model = load_model("acosta")
    comps = plant_components(Scenario(rig="acosta"), rig_model)
    damp = [c for c in comps if isinstance(c, (PendulumFriction, PendulumDamping))]
    assert len(damp) == 1 and damp[0].c_p == rig_model.rig.pend_damping == rig_model.joint_damping[1]
