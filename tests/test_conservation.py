"""Conservation laws of the unforced, frictionless Pinocchio model over 20 s.

The right-hand side is :meth:`FurutaModel.dynamics` (Pinocchio's ABA), integrated with
``solve_ivp(method="DOP853", rtol=atol=1e-12)``. Conserved along exact solutions:

* the total energy E (Acosta (2.21), textbook (15.10)); the relative error is taken
  against ``m1 g l1``, the energy scale of the pendulum (``E`` ranges over ``[-2 m1 g l1, ...]``);
* the arm momentum ``p2 = (M v)_arm`` (Acosta: ``q2`` is cyclic, (2.26) with ``u = 0``); its
  error is taken relative to ``max|M| max|v|`` at the initial state (the size of either momentum).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from furuta_pin import load_model, preset_names
from furuta_pin.model.closed_form import acosta as ac

T_END = 20.0
X0 = np.array([0.3, 2.0, 3.0, -4.0])  # both joints moving, pendulum below the horizontal


def _run(model, x0: np.ndarray) -> np.ndarray:
    sol = solve_ivp(
        lambda t, x: model.dynamics(x, 0.0),
        (0.0, T_END),
        x0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=np.linspace(0.0, T_END, 401),
    )
    assert sol.status == 0, sol.message
    return sol.y.T


@pytest.mark.parametrize("inertia_model", ["physical", "planar"])
@pytest.mark.parametrize("name", preset_names())
def test_energy_and_arm_momentum_conserved(name: str, inertia_model: str) -> None:
    """Unforced ABA keeps E to 1e-9 of m1 g l1 and p2 to 1e-9 of its scale over 20 s."""
    model = load_model(name, inertia_model=inertia_model)
    rig = model.rig
    X = _run(model, X0)
    E = np.array([model.energy(x[:2], x[2:]) for x in X])
    p2 = np.array([model.arm_momentum(x[:2], x[2:]) for x in X])
    mgl = rig.pend_mass * rig.g * rig.pend_com
    p_scale = np.abs(model.mass_matrix(X0[:2])).max() * np.abs(X0[2:]).max()
    assert np.abs(E - E[0]).max() < 1e-9 * mgl
    assert np.abs(p2 - p2[0]).max() < 1e-9 * p_scale
    # the motion is not trivial: the pendulum swings through a range of energies
    kin = np.array([model.kinetic_energy(x[:2], x[2:]) for x in X])
    assert kin.max() - kin.min() > 0.1 * mgl
    assert np.ptp(X[:, 1]) > 1.0 and np.ptp(X[:, 0]) > 1.0


def test_arm_momentum_is_acostas_p2_and_drifts_under_torque() -> None:
    """model.arm_momentum equals Acosta's p2 of (2.20), and a constant torque tau changes it at rate tau ((2.26))."""
    model = load_model("acosta")
    p = ac.AcostaParams.from_rig(model.rig)
    tau = 0.01
    sol = solve_ivp(
        lambda t, x: model.dynamics(x, tau), (0.0, 2.0), X0, method="DOP853", rtol=1e-12, atol=1e-12
    )
    x1 = sol.y[:, -1]
    p2_0 = model.arm_momentum(X0[:2], X0[2:])
    p2_1 = model.arm_momentum(x1[:2], x1[2:])
    assert abs(p2_0 - ac.momentum(p, X0[1::-1], X0[:1:-1])[1]) < 1e-15
    scale = np.abs(model.mass_matrix(X0[:2])).max() * np.abs(X0[2:]).max()
    assert abs((p2_1 - p2_0) - tau * 2.0) < 1e-9 * scale
