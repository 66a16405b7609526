"""The identification's data layer: the CSV round trip, the RNEA balance against the regressor, the voltage log."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from furuta_pin import get_rig, load_model
from furuta_pin.identify.data import MeasuredLog, read_log, write_log
from furuta_pin.identify.effects import EffectContext, get_effect
from furuta_pin.identify.momentum import MomentumRegressor
from furuta_pin.identify.regression import RegressionConfig, prepare
from furuta_pin.identify.residual import rnea_balance
from furuta_pin.identify.synthetic import SyntheticSpec, generate

MOTOR = {"km": 0.0368, "r": 2.4, "l": 0.03}  # the textbook motor's constant [N m/A], R [ohm], L [H]


@pytest.fixture(scope="module")
def motor_log() -> MeasuredLog:
    """A 6 s log of a voltage-driven motor (the motor_electrical case)."""
    return generate(SyntheticSpec(duration=6.0, effects={"motor_electrical": MOTOR}, seed=1))


def test_csv_round_trip(tmp_path: Path, motor_log: MeasuredLog) -> None:
    """write_log then read_log returns the same columns to the 10 significant digits written."""
    back = read_log(write_log(motor_log, tmp_path / "m.csv", comments={"rig": "hernandez_guzman"}))
    assert back.ignored_columns == ()
    for name, value in motor_log.columns().items():
        np.testing.assert_allclose(getattr(back, name), value, rtol=1e-9, atol=1e-12)


def test_rnea_balance_equals_regressor(motor_log: MeasuredLog) -> None:
    """The nominal interval balance by Pinocchio's RNEA equals the momentum regressor times the URDF's parameters."""
    model = load_model(get_rig("hernandez_guzman"))
    reg = MomentumRegressor(model)
    prep = prepare(motor_log, reg, RegressionConfig())
    by_regressor = np.einsum("nij,j->ni", prep.phi, model.inertial_parameters())
    by_rnea = rnea_balance(model, prep.q, prep.v, prep.ts)
    scale = float(np.max(np.abs(by_rnea)))
    assert scale > 1e-3
    np.testing.assert_allclose(by_regressor, by_rnea, rtol=0, atol=1e-9 * scale)


def test_motor_log_carries_voltage(motor_log: MeasuredLog) -> None:
    """The motor_electrical log has a voltage column with tau = km V / R, and the effect needs it."""
    assert motor_log.voltage is not None
    np.testing.assert_allclose(motor_log.tau, MOTOR["km"] / MOTOR["r"] * motor_log.voltage, rtol=1e-12)
    assert float(np.max(np.abs(motor_log.voltage))) > 0.1
    model = load_model(get_rig("hernandez_guzman"))
    reg = MomentumRegressor(model)
    effect = get_effect("motor_electrical")
    for log, expected in (
        (motor_log, True),
        (
            MeasuredLog(
                t=motor_log.t,
                theta_arm=motor_log.theta_arm,
                theta_pend=motor_log.theta_pend,
                tau=motor_log.tau,
            ),
            False,
        ),
    ):
        prep = prepare(log, reg, RegressionConfig())
        ctx = EffectContext(prep, None, reg, model, None, prep.phi)  # type: ignore[arg-type]
        assert effect.available(ctx) is expected


def test_scale_not_fixed_without_command_is_held_at_urdf(motor_log: MeasuredLog) -> None:
    """With the command zeroed the equations are homogeneous in the inertias: the scale is held at 1, not a bound."""
    from furuta_pin.identify.base_params import base_parameters
    from furuta_pin.identify.fit import UNFIXED_SCALE, Fitter

    rig = get_rig("hernandez_guzman")
    model = load_model(rig)
    reg = MomentumRegressor(model)
    bp = base_parameters(model, reg)
    zero = MeasuredLog(
        t=motor_log.t, theta_arm=motor_log.theta_arm, theta_pend=motor_log.theta_pend, tau=0 * motor_log.t
    )
    prep = prepare(zero, reg, RegressionConfig())
    fit = Fitter(EffectContext(prep, bp, reg, model, rig, prep.phi[:, :, bp.index])).fit([])
    # least squares shrink the identified inertias towards the trivial solution 0 of tau = 0
    assert fit.scale_wanted <= UNFIXED_SCALE
    assert fit.scale == 1.0 and fit.scale_held
    assert bp.scale(fit.beta) == pytest.approx(1.0, abs=1e-9)
