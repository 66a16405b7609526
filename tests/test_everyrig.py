"""Every rig, one command: the presets, the textbook rig at other periods and a generated family.

The default run (``python -m furuta_pin.sim --rig NAME``, through its library function) must
catch and balance within 15 s with the rig's own torque limit, encoders and friction; the
pieces it is built from are checked against independent references (the (15.9) closed form,
the Riccati solution, the motor's first-order response, a sampled Lyapunov decrease).
"""

from __future__ import annotations

import json
import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from rig_family import rig_family

from furuta_pin import PRESETS, get_rig, load_model
from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.lqr import bryson_weights
from furuta_pin.controllers.registry import auto_region, make_controller
from furuta_pin.controllers.scales import TS_GRID, RigScales, derived_ts
from furuta_pin.controllers.voltage_drive import VoltageCommand
from furuta_pin.model.declared import declared
from furuta_pin.model.linear import dlqr_gain, linearise, unstable_pole, zoh
from furuta_pin.plant.drive import VoltageMotor
from furuta_pin.sim.__main__ import main
from furuta_pin.sim.scenario import (
    ASSUMED_REQUIRED,
    REQUIRED_NATURAL,
    Scenario,
    required_torque,
    run_scenario,
)
from furuta_pin.sim.simulator import Plant, SimConfig, Simulator

JSON_KEYS = {"ts", "saturation", "quantise", "friction", "conventions", "sensors", "torque_limit"}


def _cli(tmp_path, capsys, *argv: str) -> dict:
    assert main([*argv, "--json", "--out", str(tmp_path)]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(
    ("argv", "ts"),
    [
        (("--rig", "hernandez_guzman"), 0.01),
        (("--rig", "acosta"), 0.001),
        (("--rig", "kasahara"), 0.005),
        (("--rig", "qube_servo2"), 0.002),
        (("--ts", "0.002"), 0.002),
        (("--ts", "0.005"), 0.005),
        (("--ts", "0.02"), 0.02),
    ],
    ids=[
        "hernandez_guzman",
        "acosta",
        "kasahara",
        "qube_servo2",
        "default_ts_0.002",
        "default_ts_0.005",
        "default_ts_0.02",
    ],
)
def test_default_run_catches_and_balances_on_every_preset(argv, ts, tmp_path, capsys):
    """With no other flag each preset (and the default rig at --ts 0.002, 0.005, 0.02) catches within 15 s and balances.

    The run uses the rig's own torque limit, encoders and declared friction: the JSON states
    them, and the peak torque (or voltage) stays inside the declared limit.
    """
    out = _cli(tmp_path, capsys, *argv)
    rig = get_rig(out["rig"])
    facts = declared(load_model(out["rig"]))
    assert JSON_KEYS <= set(out)
    assert out["ts"] == ts and out["controller"] == "auto"
    assert out["caught"] is True and 0.0 < out["t_catch"] < 15.0 and out["balanced"] is True
    assert out["sensors"] == "encoders" and out["counts_per_rev"] == list(rig.counts_per_rev)
    if math.isinf(rig.torque_limit) and rig.drive == "torque":  # none declared: 4 x the required torque, said
        model = load_model(out["rig"])
        need = required_torque(RigScales.of(model, ts), 0.0)
        assert out["torque_limit_source"] == "assumed"
        assert out["torque_limit"] == pytest.approx(ASSUMED_REQUIRED * need, rel=1e-12)
        assert out["max_abs_torque"] <= out["torque_limit"] * (1 + 1e-12)
    else:
        assert out["torque_limit"] == rig.torque_limit and out["torque_limit_source"] == "rig"
    expected_friction = (facts.arm_friction is not None or facts.joint_damping[0] > 0) + (
        facts.joint_damping[1] > 0
    )
    assert len(out["friction"]) == expected_friction
    assert out["compensation"] is (out["rig"] == "acosta")  # the one preset with a LuGre arm law
    conv = out["conventions"]  # a preset's URDF is written in the package convention
    assert (conv["arm_sign"], conv["pendulum_sign"], conv["pendulum_offset"]) == (1, 1, 0.0)
    if rig.drive == "voltage":
        assert out["drive"] == "voltage" and out["saturation"] == rig.voltage_limit
        assert out["max_abs_voltage"] <= rig.voltage_limit + 1e-12
        # the current never exceeds (V_max + km |w|) / R for the arm rates of the run
        assert 0.0 < out["max_abs_current"] < (rig.voltage_limit + rig.motor_km * 30.0) / rig.motor_r
    elif math.isfinite(rig.torque_limit):
        assert out["max_abs_torque"] <= rig.torque_limit + 1e-12


def test_generated_family_catches_and_balances():
    """The default run catches within 15 s and balances on at least 30 of 32 random physical rigs.

    Masses 5 g to 10 kg, lengths 3 cm to 2 m, varied arms, half torque-limited (2 to 6
    natural torques), each at the sample period derived from its own dynamics.
    """
    results = []
    for rig in rig_family(32):
        res = run_scenario(Scenario(rig=rig.name), model=load_model(rig))
        assert res.config.ts == rig.ts
        if math.isfinite(rig.torque_limit):
            assert res.max_abs_torque <= rig.torque_limit + 1e-12
        results.append((res.caught and res.balanced, res.t_catch))
    passed = [t for ok, t in results if ok]
    assert len(passed) >= 30, results
    assert max(passed) < 15.0


def test_refused_torque_limit_names_the_torque_it_would_need(tmp_path, capsys):
    """A limit below 1.5 natural torques exits 2 with one line giving that torque (from Table 15.1 in closed form)."""
    m1, l1, L0, J1, I0, g = 0.02218, 0.129, 0.1550, 0.0001845, 0.00023849, 9.81
    m22 = J1 + m1 * l1**2
    natural = (I0 + m1 * L0**2 - (m1 * l1 * L0) ** 2 / m22) * g / L0  # (15.9) at the bottom
    need = REQUIRED_NATURAL * natural
    assert main(["--saturation", f"{0.9 * need:.6g}", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert f"it would need at least {need:.4g} N m" in err


def test_scales_equal_the_closed_form_of_table_15_1():
    """RigScales of the planar textbook rig are (15.9)'s m1 g l1, J1 + m1 l1^2, m1 l1 L0, I0 + m1 L0^2 to 1e-12."""
    m1, l1, L0, J1, I0, g = 0.02218, 0.129, 0.1550, 0.0001845, 0.00023849, 9.81
    s = RigScales.of(load_model("hernandez_guzman", inertia_model="planar"))
    np.testing.assert_allclose(
        [s.mgl, s.m22, s.m12, s.m11_down, s.m11_up, s.arm_length, s.g],
        [m1 * g * l1, J1 + m1 * l1**2, m1 * l1 * L0, I0 + m1 * L0**2, I0 + m1 * L0**2, L0, g],
        rtol=1e-12,
    )
    assert s.ts == 0.01 and s.torque_limit == pytest.approx(0.0368 * 2.5, rel=1e-15)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_derived_period_is_the_largest_grid_value_with_pole_product_below_0_05(name):
    """derived_ts picks the largest of its 0.1 ms to 20 ms grid with p_u ts <= 0.05 (p_u the upright's unstable pole)."""
    model = load_model(name)
    pole = unstable_pole(linearise(model)[0])
    ts = derived_ts(model)
    assert pole * ts <= 0.05
    larger = [t for t in TS_GRID if t > ts]
    assert not larger or pole * min(larger) > 0.05


def _pfl_linearisation(model, h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the PFL loop ``x' = f(x, tau(x, a))`` at the upright, by central differences on Pinocchio."""
    from furuta_pin.controllers.pfl import torque_for_arm_acceleration

    def f(x, a):
        return model.dynamics(x, torque_for_arm_acceleration(model, x, a))

    A = np.column_stack([(f(h * e, 0.0) - f(-h * e, 0.0)) / (2 * h) for e in np.eye(4)])
    B = ((f(np.zeros(4), h) - f(np.zeros(4), -h)) / (2 * h)).reshape(4, 1)
    return A, B


def test_acceleration_linearisation_equals_finite_differences_of_the_pfl_loop():
    """The acceleration-input (A, B) equals central differences of Pinocchio's ABA under the PFL torque (1e-7)."""
    from furuta_pin.controllers.acceleration_lqr import acceleration_linearisation

    for rig in ("hernandez_guzman", "kasahara"):
        model = load_model(rig)
        A, B = acceleration_linearisation(model)
        Af, Bf = _pfl_linearisation(model)
        assert np.abs(A - Af).max() <= 1e-7 * np.abs(A).max()
        assert np.abs(B - Bf).max() <= 1e-7 * np.abs(B).max()
        assert B[2, 0] == 1.0  # the arm row is the double integrator


@pytest.mark.parametrize("ts", [0.002, 0.005, 0.02])
def test_stabiliser_is_designed_at_the_runs_period(ts):
    """make_controller('auto', ts=...) holds the DLQR of the zero-order hold at that ts of the PFL loop."""
    from furuta_pin.controllers.registry import acceleration_weights

    model = load_model("hernandez_guzman")
    sup = make_controller("auto", model, ts=ts)
    scales = RigScales.of(model, ts=ts)
    Q, R = acceleration_weights(scales)
    K, _ = dlqr_gain(*zoh(*_pfl_linearisation(model), ts), Q, R)
    assert sup.stabiliser.ts == ts
    np.testing.assert_allclose(sup.stabiliser.K, K.reshape(-1), rtol=1e-6)


def test_catch_region_is_the_riccati_level_set_and_v_decreases_from_its_edge():
    """The region's P is the DARE solution's slice; from 12 states on its edge the sampled loop's V falls to 1e-3.

    The nonlinear plant (Pinocchio, RK4), the saturated acceleration DLQR through its PFL torque at
    the rig's 10 ms, exact sensors: V = x' P x at the end of 3 s is below 1e-3 of the catch level
    from every start.
    """
    from furuta_pin.controllers.registry import acceleration_weights

    model = load_model("hernandez_guzman")
    scales = RigScales.of(model)
    sup = make_controller("auto", model)
    Q, R = acceleration_weights(scales)
    _, X = dlqr_gain(*zoh(*_pfl_linearisation(model), scales.ts), Q, R)
    region = sup.catch
    np.testing.assert_allclose(region.P, X[1:, 1:], rtol=1e-6)
    rng = np.random.default_rng(3)
    cfg = SimConfig(ts=scales.ts, duration=3.0, saturation=scales.torque_limit)
    for _ in range(12):
        d = rng.normal(size=3)
        z = d * math.sqrt(region.level / float(d @ region.P @ d))  # on the catch level's surface
        x0 = np.array([0.0, z[0], z[1], z[2]])
        log = Simulator(model, sup.stabiliser, cfg).run(x0)
        v = np.einsum("ij,jk,ik->i", log.x, X, log.x)
        assert v[0] == pytest.approx(region.level, rel=1e-5)
        assert v[-1] < 1e-3 * region.level


def test_catch_region_shrinks_with_the_torque_limit():
    """A tighter torque limit gives a smaller verified level: 0.092 N m vs none on the textbook rig."""
    model = load_model("hernandez_guzman")
    limited = RigScales.of(model)
    free = RigScales.of(model, torque_limit=math.inf)
    stab = make_controller("auto", model).stabiliser
    assert auto_region(model, limited, stab).verified < auto_region(model, free, stab).verified


def test_voltage_drive_back_emf_dissipates_km2_over_r_times_the_arm_rate_squared():
    """Zero voltage on the QUBE's motor: the energy lost equals int (km^2 / R) w^2 dt (the back-EMF damping).

    The arm starts at 5 rad/s with the pendulum hanging; the power balance of the rigid bodies
    gives ``dE/dt = km i w`` with ``i -> -km w / R`` once the 0.14 ms electrical transient is
    over. Tolerance 1e-3: the transient and the inductance lag L/R on a 2 s decay (~1e-4),
    and the trapezoid rule at 0.1 ms.
    """

    class Zero(VoltageCommand):
        def __call__(self, t: float, x: np.ndarray) -> float:
            return 0.0

    model = load_model("qube_servo2")
    motor = declared(model).motor
    plant = Plant(model, [VoltageMotor(motor)])
    ctrl = Zero(make_controller("lqr", model), motor)
    log = Simulator(plant, ctrl, SimConfig(ts=1e-4, duration=0.5, substep=1e-4)).run([0.0, math.pi, 5.0, 0.0])
    w2 = log.x[:, 2] ** 2
    dissipated = motor.km**2 / motor.r * float(np.sum(0.5 * (w2[1:] + w2[:-1]) * np.diff(log.t)))
    assert log.energy[0] - log.energy[-1] == pytest.approx(dissipated, rel=1e-3)
    assert log.x[-1, 2] < 0.8 * 5.0  # the damping is real: over 20 % of the rate is gone in 0.5 s


class _Torque(Controller):
    """A constant torque [N m]."""

    def __init__(self, tau: float) -> None:
        self.tau = tau

    def __call__(self, t: float, x: np.ndarray) -> float:
        return self.tau


def test_voltage_command_gives_the_asked_torque_at_steady_current():
    """V = (R/km) tau + km w makes the steady armature current tau / km: the motor statics, at three speeds."""
    motor = declared(load_model("qube_servo2")).motor
    for tau, w in ((0.01, 0.0), (-0.02, 7.0), (0.03, -12.0)):
        v = VoltageCommand(_Torque(tau), motor)(0.0, np.array([0.0, 0.0, w, 0.0]))
        assert motor.km * (v - motor.km * w) / motor.r == pytest.approx(tau, rel=1e-12)


ROOT = Path(__file__).resolve().parent.parent


def _documented_commands() -> list[tuple[list[str], list[str]]]:
    """The ``$ python -m furuta_pin.sim ...`` blocks of docs/simulation.md up to its "Controllers" section."""
    text = (ROOT / "docs" / "simulation.md").read_text(encoding="utf-8")
    text = text[: text.index("\n## The loop")]
    out = []
    for block in re.findall(r"```\n(.*?)```", text, flags=re.S):
        lines = block.strip("\n").split("\n")
        if lines[0].startswith("$ python -m furuta_pin.sim"):
            out.append((shlex.split(lines[0])[4:], lines[1:]))
    return out


@pytest.mark.parametrize(("argv", "shown"), _documented_commands())
def test_documented_commands_print_what_the_docs_show(argv, shown, tmp_path, capsys, monkeypatch):
    """Each sim command of docs/simulation.md's introduction and "Your own rig" prints the lines shown there.

    A command shown with an ``error:`` line exits 2 with that line on stderr; the others exit 0
    and print every documented line verbatim (the "wrote:" line is not documented).
    """
    monkeypatch.chdir(ROOT)
    status = main([*argv, "--out", str(tmp_path)])
    captured = capsys.readouterr()
    if shown and shown[0].startswith("error:"):
        assert status == 2 and captured.err.strip() == shown[0]
        return
    assert status == 0
    printed = captured.out.splitlines()
    for line in shown:
        assert line in printed, f"{line!r} not in the output of {argv}"


def test_documented_command_list_is_complete():
    """The docs show the default, a URDF, --ts, the QUBE and a refused limit: five commands, all run above."""
    cmds = [" ".join(a) for a, _ in _documented_commands()]
    assert cmds == ["", "--rig urdf/qube_servo2.urdf", "--saturation 0.03", "--ts 0.005", "--rig qube_servo2"]


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_design_default_weights_are_brysons_with_sane_poles_and_delay_margins(name, capsys):
    """`python -m furuta_pin.design --rig NAME --method dlqr --json`: Bryson weights, poles 1-200 1/s, delay margin > 10 ms.

    The weights equal bryson_weights of the rig's scales; identity weights gave poles of
    -4,600 to -19,000 1/s and 0.1-0.3 ms margins.
    """
    from furuta_pin.design.__main__ import main as design_main

    assert design_main(["--rig", name, "--method", "dlqr", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    Q, R = bryson_weights(RigScales.of(load_model(name)))
    assert out["weights"]["rule"] == "bryson"
    np.testing.assert_allclose(out["weights"]["Q"], np.diag(Q), rtol=1e-12)
    assert out["weights"]["R"] == [pytest.approx(R, rel=1e-12)]
    re = np.array([p[0] for p in out["closed_loop_poles"]])
    assert out["stable"] and out["stable_sampled"] and np.all((-200.0 < re) & (re < -1.0))
    assert out["margins_discrete"]["delay_margin"] > 0.010


def test_every_registered_controller_builds_from_a_urdf_without_a_rig():
    """Each registry name builds from a URDF-only model and gives a finite torque at seeded states near hanging."""
    from furuta_pin.controllers.registry import REGISTRY

    model = load_model(str(ROOT / "urdf" / "qube_servo2.urdf"))
    assert model.rig is None
    rng = np.random.default_rng(5)
    X = np.array([0.0, math.pi, 0.0, 0.0]) + rng.normal(scale=(0.1, 0.2, 0.5, 0.5), size=(5, 4))
    for name in REGISTRY:
        ctrl = make_controller(name, model, ts=0.002, torque_limit=0.05)
        assert all(math.isfinite(ctrl(0.0, x)) for x in X), name


def test_auto_controller_from_the_urdf_equals_the_one_from_the_preset():
    """Built from the model alone, `auto` on the QUBE's URDF equals `auto` on the preset (same ts, limit) to 1e-9."""
    urdf = make_controller(
        "auto", load_model(str(ROOT / "urdf" / "qube_servo2.urdf")), ts=0.002, torque_limit=0.05
    )
    preset = make_controller("auto", load_model("qube_servo2"), ts=0.002, torque_limit=0.05)
    np.testing.assert_allclose(urdf.stabiliser.K, preset.stabiliser.K, rtol=1e-9)
    assert urdf.catch.level == pytest.approx(preset.catch.level, rel=1e-9)
    for attr in ("k", "a_max", "e_margin", "kp_arm", "kd_arm", "ki"):
        assert getattr(urdf.swing_up, attr) == pytest.approx(getattr(preset.swing_up, attr), rel=1e-9), attr


def test_at_20_ms_the_textbook_design_fails_and_the_redesigned_one_catches():
    """At Ts = 20 ms the 10 ms textbook entry (window, Table 15.3a) never catches; auto, designed at 20 ms, does."""
    fixed = run_scenario(Scenario(controller="textbook_window", ts=0.02))
    auto = run_scenario(Scenario(ts=0.02))
    assert not fixed.caught and not fixed.balanced
    assert auto.caught and auto.balanced and auto.t_catch < 15.0
    assert auto.controller.stabiliser.ts == 0.02


def test_scaled_textbook_gains_make_the_law_self_similar_on_a_scaled_rig():
    """(15.10) with gains carried to a rig 2.5x longer and 3x heavier gives the same torque in torque units.

    Dimensional analysis: at the same angles, with rates in units of w0, E in m1 g l1 and
    F/det M in w0^2, the scaled law's torque over the rig's torque unit equals the textbook
    rig's at every state (to rounding). On the textbook rig the gains are unchanged.
    """
    from furuta_pin.controllers.registry import TEXTBOOK_SETTINGS, _textbook_reference

    base = get_rig()
    lam, mu = 2.5, 3.0
    big = base.replace(
        name="big",
        arm_inertia=base.arm_inertia * mu * lam**2,
        arm_length=base.arm_length * lam,
        arm_mass=base.arm_mass * mu,
        arm_com=base.arm_com * lam,
        pend_mass=base.pend_mass * mu,
        pend_com=base.pend_com * lam,
        pend_length=base.pend_length * lam,
        pend_inertia=tuple(j * mu * lam**2 for j in base.pend_inertia),
        torque_limit=base.torque_limit * mu * lam,  # the same multiple of the natural torque
    )
    ref = _textbook_reference()
    gains = TEXTBOOK_SETTINGS["hernandez_guzman"][0]
    assert gains.scaled(ref, ref) == gains
    small_law = make_controller("textbook_window", load_model(base)).swing_up
    big_model = load_model(big)
    big_law = make_controller("textbook_window", big_model).swing_up
    big_scales = RigScales.of(big_model)
    rw = big_scales.w0 / ref.w0
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = rng.normal(size=4) * (0.5, 2.0, 3.0, 3.0)
        xb = x * (1.0, 1.0, rw, rw)
        assert big_law(0.0, xb) / big_scales.torque == pytest.approx(small_law(0.0, x) / ref.torque, rel=1e-9)
