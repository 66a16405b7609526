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
    square_wave_experiment,
)
from furuta_pin.plant.friction import LuGreParams, StribeckStatic

TRUE = LuGreParams(30.0, 0.2389, (0.0163, 0.0148), (1.656, 1.708), (2.930, 2.804), (0.93, 0.97))
J = 0.0065


@pytest.fixture(scope="module")
def plant():
    return ArmPlant(J, TRUE, ppr=1024, ts=1e-3, h=2e-4)


@pytest.fixture(scope="module")
def square(plant):
    return square_wave_experiment(plant, 4.0, 1.0, 4.0)


@pytest.mark.parametrize("direction, col", [(1, 0), (-1, 1)])
def test_step1_recovers_j_tauc_sigma2(square, direction, col):
    """Step 1 on the quantised square-wave response recovers J_a, tau_c and sigma2 within 10%."""
    r = idf.step1(square.theta_arm, square.tau, square.t, direction=direction, v_min=10.0)
    assert r.inertia == pytest.approx(J, rel=0.10)
    assert r.tau_c == pytest.approx(TRUE.tau_c[col], rel=0.10)
    assert r.sigma2 == pytest.approx(TRUE.sigma2[col], rel=0.10)


def test_step2_recovers_tau_s(plant):
    """Step 2's extreme controls of the PI stick-slip cycle are tau_s+ and tau_s- within 10%."""
    log = limit_cycle_experiment(plant, 5.0, 20.0, 0.1, 20.0)
    tp, tn = idf.step2(log.tau, log.t, 1.0)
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
    v_s = idf.step3(1.656, 2.93, J, x, u, t, tau_filter=0.0)
    # diff(x)/T and diff(v)/T are exact here except B.3's padding of the last two samples
    assert v_s == pytest.approx(0.93, rel=1e-4)


def test_step4_formula_and_points():
    """Step 4: sigma0 = du/dx at encoder transitions and sigma1 = 2 zeta sqrt(sigma0 J) - sigma2 (2.38)."""
    s0, s1 = idf.step4((0.0, 0.01), (0.0, 0.3), J, 0.0163, 1.2)
    assert s0 == pytest.approx(30.0)
    assert s1 == pytest.approx(2 * 1.2 * math.sqrt(30 * J) - 0.0163)


def test_step4_on_simulated_ramp(plant):
    """The presliding slope of the slow ramp lies within 25% of sigma0 (soft bristles, 16 counts)."""
    log = ramp_experiment(plant, 0.8 * 2.93, 8.0)
    (x1, x2), (u1, u2) = idf.presliding_points(log.theta_arm, log.tau, 2.93)
    s0, _ = idf.step4((x1, x2), (u1, u2), J, 0.0163, 1.0)
    assert s0 == pytest.approx(30.0, rel=0.25)


def test_steps_reject_bad_logs():
    """Too few samples, NaN and too slow motion raise DataError naming the problem."""
    t = np.arange(5) * 1e-3
    with pytest.raises(DataError, match="at least 10"):
        idf.step1(t, t, t)
    t = np.arange(100) * 1e-3
    x = np.zeros(100)
    with pytest.raises(DataError, match="v_min"):
        idf.step1(x, x, t)
    x[3] = np.nan
    with pytest.raises(DataError, match="NaN"):
        idf.step1(x, x, t)
    with pytest.raises(DataError, match="limit cycle"):
        idf.step2(np.ones(10))
    with pytest.raises(ValueError, match="tau_s > tau_c"):
        idf.step3(2.0, 1.0, J, x, x, t)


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
