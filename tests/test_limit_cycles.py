"""Limit cycles of Hernandez-Guzman section 15.7 on the default rig, and their describing functions."""

import cmath
import math

import numpy as np
import pytest

from furuta_pin import load_model
from furuta_pin.controllers.flatness import TABLE_15_2, FlatnessController
from furuta_pin.errors import DataError
from furuta_pin.model.linear import flat_constants, flat_loop_tf, linearise
from furuta_pin.plant.friction import DeadZone
from furuta_pin.plant.motor import CurrentLoopParams, DCMotorParams, ServoMotor, current_loop_response
from furuta_pin.plant.sensors import SensorConfig
from furuta_pin.sim.limit_cycles import (
    FAST_SUBSTEP,
    STATIC_FRICTION,
    LimitCycleCase,
    dominant_mode,
    fundamental_amplitude,
    measure_oscillation,
    phase_lag,
    predict_coulomb,
    predict_dead_zone,
    sampled_loop_matrix,
    simulate_case,
)
from furuta_pin.sim.simulator import Plant, SimConfig, simulate

#: Section 15.7's measured periods of the slow arm oscillation [s] (Figs. 15.12, 15.16).
PAPER_PERIOD = {"a": 8.5, "b": 5.0}
PAPER_FAST = 2 * math.pi / 0.15  # [rad/s] measured, Figs. 15.23-15.25
PAPER_FAST_PREDICTED = 48.0  # [rad/s] section 8.3.4, as quoted in section 15.7
SLOW = {"a": 30.0, "b": 24.0, "c": 20.0}  # simulated seconds per case (>= 3 cycles after 8 s)
T_SETTLE = 8.0  # [s]


@pytest.fixture(scope="module")
def model():
    return load_model("hernandez_guzman")


@pytest.fixture(scope="module")
def slow(model):
    out = {}
    for k, dur in SLOW.items():
        r = simulate_case(model, LimitCycleCase(k, duration=dur))
        out[k] = (measure_oscillation(r.log.t, r.log.x[:, 0], T_SETTLE), r)
    return out


@pytest.fixture(scope="module")
def fast(model):
    cases = {kpi: LimitCycleCase("d", kpi=kpi, duration=5.0, substep=FAST_SUBSTEP) for kpi in (0.03, 0.8)}
    return {kpi: simulate_case(model, c) for kpi, c in cases.items()}


def test_measure_oscillation_on_known_signal():
    """Period, amplitude and offset of a quantised offset sine are recovered (to a count and 0.1 %)."""
    t = np.arange(0, 40, 0.01)
    res = 2 * math.pi / 1600
    y = res * np.floor((-0.8 + 0.3 * np.sin(2 * math.pi * t / 8.5)) / res)
    o = measure_oscillation(t, y, 2.0)
    assert o.period == pytest.approx(8.5, rel=1e-3)
    assert o.amplitude == pytest.approx(0.3, abs=res)
    assert o.offset == pytest.approx(-0.8, abs=res)
    assert o.n_cycles == 3  # upward crossings at 8.5, 17, 25.5, 34 s


def test_measure_oscillation_without_oscillation():
    """A decaying step has no mean crossing pair: no cycles, period nan; too short a log raises."""
    t = np.arange(0, 5, 0.01)
    o = measure_oscillation(t, np.exp(-t), 0.0)
    assert o.n_cycles == 0 and math.isnan(o.period)
    with pytest.raises(DataError, match="need 4"):
        measure_oscillation(t[:3], t[:3])


def test_phase_lag_of_known_sines():
    """The lag of sin(w t - 37 deg) behind sin(w t) is 37 deg."""
    t = np.arange(0, 2, 0.01)
    w = 40.0
    lag = phase_lag(t, np.sin(w * t), np.sin(w * t - math.radians(37.0)), w)
    assert lag == pytest.approx(37.0, abs=0.5)


def test_dead_zone_df_closed_form(model):
    """The DF cycle sits where G crosses the negative axis, w = sqrt(beta kd / kv), with N(A) = -1/G."""
    g = TABLE_15_2["a"]
    p = predict_dead_zone(model, g, STATIC_FRICTION)
    assert p.omega == pytest.approx(math.sqrt(g.beta * g.kd / g.kv), rel=1e-3)
    fc = flat_constants(*linearise(model))
    sigma = complex(flat_loop_tf(fc, g.kv, g.beta, g.kd, g.kp)(1j * p.omega)).real
    assert DeadZone(STATIC_FRICTION).describing_function(p.amplitude) == pytest.approx(-1 / sigma, rel=1e-3)


def test_df_point_sigma_moves_left_and_faster(model):
    """Section 15.6: from a) to d) the crossing sigma moves left and omega_sigma grows (Figs. 8.9-8.10)."""
    preds = [predict_dead_zone(model, TABLE_15_2[k], STATIC_FRICTION) for k in "abcd"]
    sig = [p.loop_gain.real for p in preds]
    om = [p.omega for p in preds]
    assert all(s1 < s0 < -1.0 for s0, s1 in zip(sig, sig[1:]))
    assert all(w1 > w0 for w0, w1 in zip(om, om[1:]))
    # and the predicted arm amplitude shrinks
    amps = [p.arm_amplitude for p in preds]
    assert all(a1 < a0 for a0, a1 in zip(amps, amps[1:]))


@pytest.mark.parametrize("k", ["a", "b"])
def test_slow_cycle_period_near_paper(slow, k):
    """With static friction the arm cycles with the paper's period (8.5 s for a, 5 s for b) within 25 %."""
    o, _ = slow[k]
    assert o.n_cycles >= 2
    assert o.period == pytest.approx(PAPER_PERIOD[k], rel=0.25)


def test_slow_cycle_shrinks_and_speeds_up(slow):
    """From gains a) to b) to c) the arm oscillation's amplitude and period both decrease (section 15.7)."""
    amp = [slow[k][0].amplitude for k in "abc"]
    per = [slow[k][0].period for k in "abc"]
    assert amp[0] > amp[1] > amp[2] > 0.0
    assert per[0] > per[1] > per[2]


def test_slow_cycle_pendulum_stays_upright(slow):
    """The pendulum stays within 0.1 rad of upright while the arm cycles (as in Figs. 15.11 and 15.15)."""
    for k in "abc":
        _, r = slow[k]
        sel = r.log.t >= T_SETTLE
        assert np.max(np.abs(r.log.x[sel, 1])) < 0.1


def test_dead_zone_df_against_simulation(model):
    """Dead zone of 9 mN m, gains a): DF frequency and fundamental amplitudes within 30 % of the simulation."""
    p = predict_dead_zone(model, TABLE_15_2["a"], STATIC_FRICTION)
    r = simulate_case(model, LimitCycleCase("a", friction="dead_zone", kpi=None, duration=12.0))
    sel = r.log.t >= 4.0
    t = r.log.t[sel]
    arm = measure_oscillation(t, r.log.x[sel, 0])
    w = arm.frequency
    assert w == pytest.approx(p.omega, rel=0.30)
    assert w < p.omega  # the DF over-estimates the frequency (see docs/limit_cycles.md)
    assert fundamental_amplitude(t, r.log.tau[sel], w) == pytest.approx(p.amplitude, rel=0.30)
    assert fundamental_amplitude(t, r.log.x[sel, 0], w) == pytest.approx(p.arm_amplitude, rel=0.30)
    assert fundamental_amplitude(t, r.log.x[sel, 1], w) == pytest.approx(p.pend_amplitude, rel=0.30)


def test_fundamental_amplitude_of_known_signal():
    """The fundamental of 0.2 sin(w t) + 0.05 sin(3 w t) + 1 is 0.2."""
    t = np.arange(0, 5, 0.01)
    y = 1.0 + 0.2 * np.sin(6.0 * t) + 0.05 * np.sin(18.0 * t)
    assert fundamental_amplitude(t, y, 6.0) == pytest.approx(0.2, rel=1e-3)


def test_coulomb_df_predicts_a_slow_cycle(model, slow):
    """The relay DF of Coulomb friction in the same loop predicts a slow cycle, within a factor 2.5 of the simulation."""
    p = predict_coulomb(model, TABLE_15_2["a"], STATIC_FRICTION)
    o, _ = slow["a"]
    assert o.period / 2.5 < p.period < o.period
    assert p.arm_amplitude == pytest.approx(o.amplitude, rel=0.5)


def test_fast_oscillation_with_kpi_003(fast):
    """Gains d), kpi = 0.03: a sustained oscillation within 10 % below the measured 2 pi / 0.15 and under the predicted 48 rad/s."""
    r = fast[0.03]
    o = measure_oscillation(r.log.t, r.log.x[:, 1], 2.0)
    assert o.n_cycles >= 10
    # 40.5 rad/s: 3.4 % below the measured 41.9, outside the 42-48 band predicted for the fast cycle (docs/limit_cycles.md)
    assert 0.9 * PAPER_FAST < o.frequency < PAPER_FAST_PREDICTED
    assert o.amplitude > 0.05


def test_fast_oscillation_current_lag(fast):
    """The current lags i_d at the oscillation by the linear current loop's phase (within 8 deg)."""
    r = fast[0.03]
    o = measure_oscillation(r.log.t, r.log.x[:, 1], 2.0)
    s = r.motor_samples[r.motor_samples[:, 0] >= 2.0]
    lag = phase_lag(s[:, 0], s[:, 1], s[:, 4], o.frequency)
    ref = -math.degrees(
        cmath.phase(current_loop_response(DCMotorParams(), CurrentLoopParams(kpi=0.03), o.frequency))
    )
    assert lag == pytest.approx(ref, abs=8.0)
    assert 30.0 < lag < 90.0


def test_no_fast_oscillation_with_kpi_08(fast):
    """Gains d), kpi = 0.8: the pendulum settles within 0.02 rad, a tenth of the kpi = 0.03 amplitude."""
    amp = {}
    for kpi, r in fast.items():
        sel = r.log.t >= 2.0
        amp[kpi] = 0.5 * np.ptp(r.log.x[sel, 1])
    assert amp[0.8] < 0.02
    assert amp[0.8] < 0.1 * amp[0.03]


def test_sampled_loop_growth_matches_simulation(model):
    """Gains d), kpi = 0.03, no limits: a small oscillation grows at the rate and frequency of the linear sampled loop."""
    z, w = dominant_mode(sampled_loop_matrix(model, TABLE_15_2["d"], 0.03))
    fc = flat_constants(*linearise(model))
    g = TABLE_15_2["d"]
    ctrl = FlatnessController.from_gains(fc, g.kv, g.beta, g.kd, g.kp)
    motor = ServoMotor(DCMotorParams(), CurrentLoopParams(kpi=0.03, pwm_levels=0, adc_bits=0))
    log = simulate(Plant(model, [motor]), ctrl, [0.0, 1e-9, 0.0, 0.0], SimConfig(0.01, 1.6), SensorConfig())
    t, y = log.t, log.x[:, 1]
    assert np.max(np.abs(y)) < 0.05  # still the linear regime
    sel = t >= 0.4
    t, y = t[sel], y[sel]
    up = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    t_up = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    assert 2 * math.pi / np.mean(np.diff(t_up)) == pytest.approx(w, rel=0.05)
    early, late = (np.max(np.abs(y[(t >= a) & (t < a + 0.3)])) for a in (0.4, 1.2))
    assert math.log(late / early) / 0.8 == pytest.approx(math.log(z) / 0.01, rel=0.10)


def test_sampled_loop_kpi_08_marginal_and_exact_rates_stable(model):
    """Gains d): kpi = 0.8 is unstable only through the backward differences; exact rates make it stable."""
    assert dominant_mode(sampled_loop_matrix(model, TABLE_15_2["d"], 0.8))[0] > 1.0
    assert dominant_mode(sampled_loop_matrix(model, TABLE_15_2["d"], 0.8, velocity="exact"))[0] < 1.0
    assert dominant_mode(sampled_loop_matrix(model, TABLE_15_2["d"], 0.03, velocity="exact"))[0] > 1.0
