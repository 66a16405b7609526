"""Friction compensation (Acosta Fig. 4): a LuGre observer on the measured arm velocity."""

import math

import numpy as np
import pytest

from furuta_pin import load_model
from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.friction_compensation import FrictionCompensated
from furuta_pin.errors import ControllerError
from furuta_pin.plant.friction import ArmFriction, PendulumDamping, acosta_table2_lugre
from furuta_pin.scenario import Scenario, run_scenario
from furuta_pin.simulator import Plant, SimConfig, simulate


class _Zero(Controller):
    name = "zero"

    def __call__(self, t, x):
        return 0.0


def _p2_drift(controller):
    m = load_model("acosta")
    fr = acosta_table2_lugre()
    plant = Plant(m, [ArmFriction(m, fr), PendulumDamping()])
    log = simulate(plant, controller, [0, math.pi - 2.5, 0, 0], SimConfig(0.001, 3.0))
    p2 = np.array([m.arm_momentum(x[:2], x[2:]) for x in log.x])
    return float(np.max(np.abs(p2))), float(log.energy[-1] - log.energy[0])


def test_observer_matches_steady_friction():
    """At constant measured speed the observer's estimate converges to g(v) sgn v + sigma2 v."""
    fr = acosta_table2_lugre()
    c = FrictionCompensated(_Zero(), fr, 0.001)
    for _ in range(200):
        u = c(0.0, np.array([0.0, 0.0, 3.0, 0.0]))
    assert u == pytest.approx(float(fr.steady_state_torque(3.0)), rel=1e-9)


def test_compensation_restores_arm_momentum():
    """Under zero control the compensated arm keeps p2 (Acosta's conserved quantity) 4x closer to 0."""
    uncomp, _ = _p2_drift(_Zero())
    comp, _ = _p2_drift(FrictionCompensated(_Zero(), acosta_table2_lugre(), 0.001))
    assert comp < 0.25 * uncomp


def test_wrapper_rejects_bad_arguments():
    """A non-controller or a non-positive sample period raises ControllerError."""
    with pytest.raises(ControllerError, match="Controller"):
        FrictionCompensated(object(), acosta_table2_lugre(), 0.001)  # type: ignore[arg-type]
    with pytest.raises(ControllerError, match="ts"):
        FrictionCompensated(_Zero(), acosta_table2_lugre(), 0.0)


def _acosta_swing(controller: str, compensation: bool):
    sc = Scenario(
        rig="acosta", controller=controller, quantise=False, compensation=compensation, duration=8.0
    )
    return run_scenario(sc)


@pytest.mark.parametrize(("controller", "t_max"), [("speed_gradient", 6.0), ("textbook", 4.0)])
def test_compensated_swing_up_catches_on_acosta_uncompensated_sticks(controller, t_max):
    """Acosta Remark 3.1: with Table 2 friction compensated the law catches; without, the arm sticks.

    Uncompensated, the law's torque never reaches the breakaway torque tau_s (2.80 N m), so the
    arm never breaks away and the pendulum only swings freely.
    """
    comp = _acosta_swing(controller, True)
    unc = _acosta_swing(controller, False)
    assert comp.summary()["friction"] == unc.summary()["friction"] != []
    assert comp.caught and comp.t_catch < t_max and comp.balanced
    assert not unc.caught and not unc.balanced
    tau_s = min(acosta_table2_lugre().tau_s)  # type: ignore[arg-type]
    assert unc.max_abs_torque < 0.1 * tau_s
    assert np.max(np.abs(unc.log.x[:, 0])) < 0.05  # [rad], the arm never breaks away
