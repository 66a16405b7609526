"""The four-step LuGre identification (Acosta section 2.3, Appendix B) and its command line."""

import math

import numpy as np
import pytest

from furuta_pin.errors import DataError
from furuta_pin.friction import identify as idf
from furuta_pin.friction.__main__ import main, write_log
from furuta_pin.friction.experiments import (
    ArmPlant,
    limit_cycle_experiment,
    ramp_experiment,
    simulate_arm,
    square_wave_experiment,
)
from furuta_pin.friction.recovery import DEFAULT_INERTIA, DEFAULT_TRUE, recover
from furuta_pin.plant.friction import StribeckStatic

TRUE = DEFAULT_TRUE
J = DEFAULT_INERTIA


@pytest.fixture(scope="module")
def plant():
    return ArmPlant(J, TRUE, ppr=1024, ts=1e-3, h=2e-4)


@pytest.fixture(scope="module")
def square(plant):
    return square_wave_experiment(plant, 4.0, 1.0, 4.0)


@pytest.mark.parametrize("direction, col", [(1, 0), (-1, 1)])
def test_step1_recovers_j_tauc_sigma2(square, direction, col):
    """Step 1 on the quantised square-wave response recovers J_a, tau_c and sigma2 within 10%."""
    r = idf.coulomb_viscous_fit(square.theta_arm, square.tau, square.t, direction=direction, v_min=10.0)
    assert r.inertia == pytest.approx(J, rel=0.10)
    assert r.tau_c == pytest.approx(TRUE.tau_c[col], rel=0.10)
    assert r.sigma2 == pytest.approx(TRUE.sigma2[col], rel=0.10)


def test_step2_recovers_tau_s(plant):
    """Step 2's extreme controls of the PI stick-slip cycle are tau_s+ and tau_s- within 10%."""
    log = limit_cycle_experiment(plant, 5.0, 20.0, 0.1, 20.0)
    tp, tn = idf.breakaway_torque(log.tau, log.t, 1.0)
    assert tp == pytest.approx(TRUE.tau_s[0], rel=0.10)
    assert tn == pytest.approx(TRUE.tau_s[1], rel=0.10)


def test_step3_exact_on_static_map():
    """Step 3 recovers v_s exactly when (2.33)-(2.34) hold (quasi-static bristles, exact rates)."""
    fr = StribeckStatic(tau_c=1.656, tau_s=2.93, v_s=0.93)
    t = np.arange(0, 0.5, 1e-4)
    v = 0.05 + 2.0 * t  # any smooth positive speed profile
    a = np.full_like(t, 2.0)
    u = J * a + fr.torque(v)
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * 1e-4)])  # so that diff(x)/T = v
    v_s = idf.stribeck_velocity(1.656, 2.93, J, x, u, t, tau_filter=0.0)
    # diff(x)/T and diff(v)/T are exact here except B.3's padding of the last two samples
    assert v_s == pytest.approx(0.93, rel=1e-4)


def test_step4_formula_and_points():
    """Step 4: sigma0 = du/dx at encoder transitions and sigma1 = 2 zeta sqrt(sigma0 J) - sigma2 (2.38)."""
    s0, s1 = idf.bristle_stiffness((0.0, 0.01), (0.0, 0.3), J, 0.0163, 1.2)
    assert s0 == pytest.approx(30.0)
    assert s1 == pytest.approx(2 * 1.2 * math.sqrt(30 * J) - 0.0163)


def test_step4_on_simulated_ramp(plant):
    """B.4's chord of the slow ramp lies within 25% of sigma0 (soft bristles, 16 counts)."""
    log = ramp_experiment(plant, 0.8 * 2.93, 8.0)
    (x1, x2), (u1, u2) = idf.presliding_points(log.theta_arm, log.tau, 2.93)
    s0, _ = idf.bristle_stiffness((x1, x2), (u1, u2), J, 0.0163, 1.0)
    assert s0 == pytest.approx(30.0, rel=0.25)


def test_presliding_stiffness_closed_form():
    """On the quasi-static rising branch of (2.28), -tau_s ln(tau_s - u) = sigma0 x + c, the fit returns sigma0."""
    tau_s, sigma0, res = 2.93, 30.0, 2 * math.pi / 1024
    u = np.linspace(-2.0, 2.0, 40001)  # a slow rising ramp
    x_true = -(tau_s / sigma0) * np.log((tau_s - u) / (tau_s - u[0]))
    x = res * np.floor(x_true / res)
    assert idf.presliding_stiffness(x, u, tau_s, fraction=0.7) == pytest.approx(sigma0, rel=1e-3)
    # B.4's straight chord over the same window is low, by the curvature (1 - u / tau_s)
    (x1, x2), (u1, u2) = idf.presliding_points(x, u, tau_s, fraction=0.7)
    assert (u2 - u1) / (x2 - x1) < 0.9 * sigma0


def test_step3_plateaus_exact_on_static_map():
    """(2.35)-(2.36) at steady speeds of the static map (2.33) + viscous give v_s exactly."""
    fr = StribeckStatic(tau_c=1.656, tau_s=2.93, v_s=0.93, sigma2=0.0163)
    v = np.array([0.3, 0.5, 0.7, 0.9, 1.1])
    pl = idf.SpeedPlateaus(speed=v, torque=np.asarray(fr.torque(v)), residual=np.full(5, 0.29))
    assert idf.stribeck_velocity_plateaus(1.656, 2.93, 0.0163, pl) == pytest.approx(0.93, rel=1e-12)
    pl_neg = idf.SpeedPlateaus(speed=-v, torque=-np.asarray(fr.torque(v)), residual=np.full(5, 0.29))
    assert idf.stribeck_velocity_plateaus(1.656, 2.93, 0.0163, pl_neg, direction=-1) == pytest.approx(
        0.93, rel=1e-12
    )


def test_fit_sigma1_exact_angles():
    """With exact angles and the true other parameters the step fit returns the true sigma1 (0.5%)."""
    p = ArmPlant(J, TRUE, ppr=0, ts=1e-3, h=1e-4)
    step = simulate_arm(p, lambda t, _: 0.3 * 2.93, 0.3)
    x = 2e-3 * np.floor(step.theta_arm / 2e-3)  # a floor quantiser: transitions carry the level
    s1, zeta = idf.fit_sigma1(x, step.t, 0.3 * 2.93, J, TRUE)
    assert s1 == pytest.approx(TRUE.sigma1, rel=5e-3)
    assert zeta == pytest.approx((TRUE.sigma1 + 0.0163) / (2 * math.sqrt(30 * J)), rel=5e-3)


@pytest.fixture(scope="module")
def recovery():
    return recover()


@pytest.mark.parametrize("i", range(12))
def test_four_step_recovery(recovery, i):
    """The four steps on the simulated arm (1024 counts/rev) recover each true parameter within its band."""
    row = recovery.rows[i]
    assert abs(row.error) < row.band, f"{row.name}: true {row.true}, recovered {row.recovered}"


def test_recovery_covers_all_parameters(recovery):
    """The recovery table has the seven parameters, each direction of the per-direction ones."""
    names = {r.name.split()[0] for r in recovery.rows}
    assert names == {"J_a", "tau_c", "tau_s", "sigma2", "v_s", "sigma0", "sigma1"}
    assert recovery.estimate.sigma0 == pytest.approx(TRUE.sigma0, rel=0.25)


def test_steps_reject_bad_logs():
    """Too few samples, NaN and too slow motion raise DataError naming the problem."""
    t = np.arange(5) * 1e-3
    with pytest.raises(DataError, match="at least 10"):
        idf.coulomb_viscous_fit(t, t, t)
    t = np.arange(100) * 1e-3
    x = np.zeros(100)
    with pytest.raises(DataError, match="v_min"):
        idf.coulomb_viscous_fit(x, x, t)
    x[3] = np.nan
    with pytest.raises(DataError, match="NaN"):
        idf.coulomb_viscous_fit(x, x, t)
    with pytest.raises(DataError, match="limit cycle"):
        idf.breakaway_torque(np.ones(10))
    with pytest.raises(ValueError, match="tau_s > tau_c"):
        idf.stribeck_velocity(2.0, 1.0, J, x, x, t)
    stuck = idf.SpeedPlateaus(np.array([0.1, 0.2]), np.array([2.5, 2.4]), np.array([1.0, 1.2]))
    with pytest.raises(DataError, match="steady plateaus"):
        idf.stribeck_velocity_plateaus(1.656, 2.93, 0.0163, stuck)
    with pytest.raises(DataError, match="settle < dwell"):
        idf.speed_plateaus(np.zeros(100), np.zeros(100), t, dwell=0.01, settle=0.02)
    with pytest.raises(DataError, match="need three"):
        idf.fit_sigma1(np.zeros(100), t, 0.5, J, TRUE)


def test_cli_identify_step1(tmp_path, square, capsys):
    """The CLI prints step 1's estimates for a CSV log."""
    path = tmp_path / "sq.csv"
    write_log(path, square.to_columns(), {"experiment": "square"})
    assert main(["identify", str(path), "--step", "1", "--v-min", "10"]) == 0
    out = capsys.readouterr().out
    j = float(out.split("J_a = ")[1].split()[0])
    assert j == pytest.approx(J, rel=0.10)


@pytest.mark.parametrize(
    "content, text",
    [
        ("t,theta_arm\n0,0\n", "missing column(s) tau"),
        ("t,theta_arm,tau\n" + "".join(f"{i * 1e-3},0,0\n" for i in range(5)), "at least 10"),
        ("t,theta_arm,tau\n" + "".join(f"{i * 1e-3},nan,0\n" for i in range(20)), "NaN"),
        ("t,theta_arm,tau\n" + "".join(f"{i * 1e-3},0,0\n" for i in range(50)), "v_min"),
    ],
)
def test_cli_rejects_bad_logs(tmp_path, capsys, content, text):
    """Bad logs exit 2 with one error line naming the problem and no traceback."""
    path = tmp_path / "bad.csv"
    path.write_text(content)
    assert main(["identify", str(path), "--step", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and text in err and "Traceback" not in err


def test_cli_steps_3_and_4_on_plateau_and_step_logs(tmp_path, plant, capsys):
    """The CLI's plateau step 3 and its step 4 with a step log recover v_s, sigma0, sigma1 within 25%."""
    from furuta_pin.friction.experiments import speed_plateau_experiment, step_response_experiment
    from furuta_pin.friction.recovery import PLATEAU_SPEEDS

    pl = speed_plateau_experiment(plant, 0.93 * np.array(PLATEAU_SPEEDS), 1.5)
    write_log(tmp_path / "pl.csv", pl.to_columns(), {"experiment": "plateaus"})
    common = ["--tau-c", "1.656", "--tau-s", "2.93", "--sigma2", "0.0163"]
    assert main(["identify", str(tmp_path / "pl.csv"), "--step", "3", "--dwell", "1.5", *common]) == 0
    v_s = float(capsys.readouterr().out.split("v_s = ")[1].split()[0])
    assert v_s == pytest.approx(0.93, rel=0.25)
    ramp = ramp_experiment(plant, 0.8 * 2.93, 8.0)
    step = step_response_experiment(plant, 0.3 * 2.93, 0.3)
    write_log(tmp_path / "ramp.csv", ramp.to_columns(), {})
    write_log(tmp_path / "step.csv", step.to_columns(), {})
    args = ["identify", str(tmp_path / "ramp.csv"), "--step", "4", "--inertia", str(J), "--v-s", "0.93"]
    args += ["--step-log", str(tmp_path / "step.csv"), "--step-torque", str(0.3 * 2.93), *common]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert float(out.split("sigma0 = ")[1].split()[0]) == pytest.approx(TRUE.sigma0, rel=0.25)
    assert float(out.split("sigma1 = ")[1].split()[0]) == pytest.approx(TRUE.sigma1, rel=0.25)


def test_cli_recover_prints_the_table(capsys):
    """`recover` prints one table row per parameter and direction, each error inside its band."""
    assert main(["recover"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "%" in line]
    assert len(rows) == 12
    for line in rows:
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert abs(float(cells[3].rstrip(" %"))) < float(cells[4].rstrip(" %"))
