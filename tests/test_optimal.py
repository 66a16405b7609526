"""The optimal swing-up: its knot dynamics and derivatives, the TVLQR recursion, the box, the CLI."""

import json
import math

import numpy as np
import pytest

pytest.importorskip("crocoddyl")

from furuta_pin.controllers.optimal import (  # noqa: E402
    TARGET,
    HorizonError,
    SwingUpProblem,
    _tracking_weights,
    plan,
    tvlqr_gains,
    upright_gain,
)
from furuta_pin.model.dynamics import load_model  # noqa: E402
from furuta_pin.model.linear import dlqr_gain, linearise, zoh  # noqa: E402
from furuta_pin.sim.simulator import Plant  # noqa: E402

X0 = np.array([0.0, math.pi - 0.1, 0.0, 0.0])


@pytest.fixture(scope="module")
def model():
    return load_model("hernandez_guzman")


@pytest.mark.parametrize("rig", ["hernandez_guzman", "acosta"])
def test_knot_jacobians_match_central_differences(rig):
    """The RK4 knot's chain-rule Jacobians (Pinocchio's analytic ABA derivatives, smoothed friction) equal central differences."""
    m = load_model(rig)
    pr = SwingUpProblem(m, 0.01, 1.0)
    rng = np.random.default_rng(4)
    for _ in range(3):
        x = rng.uniform(-2.0, 2.0, 4)
        u = float(rng.uniform(-0.05, 0.05))
        Fx, Fu = pr.step_jacobians(x, u, 0.01)
        eps = 1e-6
        Fd = np.column_stack(
            [(pr.step(x + eps * e, u, 0.01) - pr.step(x - eps * e, u, 0.01)) / (2 * eps) for e in np.eye(4)]
        )
        Fud = (pr.step(x, u + eps, 0.01) - pr.step(x, u - eps, 0.01)) / (2 * eps)
        np.testing.assert_allclose(Fx, Fd, atol=1e-6 * (1 + np.abs(Fd).max()))
        np.testing.assert_allclose(Fu, Fud, atol=1e-6 * (1 + np.abs(Fud).max()))


def test_knot_is_the_simulators_rk4_step(model):
    """One knot of the optimiser equals one RK4 step of the simulator's plant (same model, same held torque)."""
    pr = SwingUpProblem(model, 0.01, 0.092)
    plant = Plant(model)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.uniform(-3.0, 3.0, 4)
        u = float(rng.uniform(-0.09, 0.09))
        np.testing.assert_allclose(pr.step(x, u, 0.001), plant.advance(x, u, 0.001, 1), rtol=0, atol=1e-9)


def test_tvlqr_on_a_constant_system_converges_to_the_dlqr_gain(model):
    """On a time-invariant linearisation the backward recursion's first gain is the discrete LQR gain (DARE)."""
    A, B = linearise(model)
    Ad, Bd = zoh(A, B, 0.01)
    Q, R = np.diag([1.0, 10.0, 0.1, 0.1]), np.array([[0.5]])
    K_inf, _ = dlqr_gain(Ad, Bd, Q, R)
    n = 600
    K = tvlqr_gains(np.repeat(Ad[None], n, 0), np.repeat(Bd.reshape(1, 4), n, 0), Q, R, np.zeros((4, 4)))
    np.testing.assert_allclose(K[0], K_inf.reshape(-1), rtol=1e-8)
    K_f, P = upright_gain(model, 0.01)
    Qt, Rt = _tracking_weights(model, 0.01)
    K2 = tvlqr_gains(np.repeat(Ad[None], 3, 0), np.repeat(Bd.reshape(1, 4), 3, 0), Qt, Rt, P)
    np.testing.assert_allclose(K2[0], K_f, rtol=1e-6)  # P is the fixed point of the recursion


def test_plan_reaches_the_upright_inside_the_box(model):
    """A 0.8 s plan from hanging ends within TARGET of the upright, holds |u| <= the box, and its knots roll out exactly."""
    tr = plan(model, X0, 80, max_iter=100)
    assert tr.reached
    e = (tr.x[-1, 1] + math.pi) % (2 * math.pi) - math.pi
    assert abs(e) < TARGET.angle and abs(tr.x[-1, 3]) < TARGET.rate and abs(tr.x[-1, 2]) < TARGET.arm_rate
    assert np.max(np.abs(tr.u)) <= tr.box * (1 + 1e-9) and tr.box == pytest.approx(0.9 * 0.092)
    pr = SwingUpProblem(model, tr.dt, tr.limit)
    for k in (0, 40, 79):
        np.testing.assert_allclose(pr.step(tr.x[k], tr.u[k], tr.dt), tr.x[k + 1], atol=1e-12)
    rec = tr.as_dict()
    assert len(rec["t"]) == 81 and np.array(rec["K"]).shape == (80, 4)


def test_sim_optimal_catches_before_the_energy_law(tmp_path, capsys):
    """`sim --controller optimal --json` (encoders, ZOH, torque limit) catches within 1.4 s, balances, holds the limit."""
    from furuta_pin.sim.__main__ import main

    assert main(["--controller", "optimal", "--json", "--duration", "4", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["caught"] and out["t_catch"] < 1.4 and out["balanced"]
    assert out["max_abs_torque"] <= 0.092 + 1e-12 and out["quantise"] is True
    rep = out["controller_report"]
    assert rep["reached"] and rep["horizon_s"] < 1.4


def test_design_trajopt_too_short_horizon_is_bad_input(capsys):
    """`design --method trajopt --horizon 5` exits 2 with one line naming the shortest horizon that reaches."""
    from furuta_pin.design.__main__ import main

    assert main(["--method", "trajopt", "--horizon", "5", "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: horizon 5 samples")
    assert "the shortest that can is" in err[0]
    shortest = int(err[0].split("the shortest that can is ")[1].split()[0])
    assert 10 < shortest < 140


def test_unreachable_under_a_tiny_limit_says_none():
    """With a torque box far below what any swing needs within the search, the error says none under this limit."""
    from furuta_pin.controllers.optimal import minimum_horizon

    m = load_model("hernandez_guzman")
    with pytest.raises(HorizonError, match="none under this limit") as exc:
        minimum_horizon(m, X0, torque_limit=1e-4, max_time=0.4, max_iter=5)
    assert exc.value.shortest is None


def test_sim_optimal_with_an_input_delay(tmp_path, capsys):
    """With a one-sample input delay and a 0.8 s horizon (encoders, limit on) the tracked swing catches and balances."""
    from furuta_pin.sim.__main__ import main

    argv = ["--controller", "optimal", "--horizon", "80", "--delay", "1", "--json", "--duration", "4"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["caught"] and out["t_catch"] < 1.4 and out["balanced"]


def test_design_trajopt_writes_the_trajectory(capsys):
    """`design --method trajopt --horizon 80 --json` writes t, x (from x0), u within the box, K, and the reached flag."""
    from furuta_pin.design.__main__ import main

    assert main(["--method", "trajopt", "--rig", "hernandez_guzman", "--horizon", "80", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    t, x, u, K = (np.array(rec[k]) for k in ("t", "x", "u", "K"))
    assert t.shape == (81,) and x.shape == (81, 4) and u.shape == (80,) and K.shape == (80, 4)
    np.testing.assert_allclose(t[1] - t[0], 0.01)
    np.testing.assert_allclose(x[0], X0)
    assert rec["reached"] and np.max(np.abs(u)) <= rec["box"] * (1 + 1e-9) <= 0.092


def test_compare_script_runs_on_a_small_grid(tmp_path):
    """scripts/compare_swingups.py prints a Markdown row with the energy law's catch time on a 1-point grid."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "scripts" / "compare_swingups.py"
    proc = subprocess.run(
        [
            sys.executable,
            str(script),
            "--rigs",
            "hernandez_guzman",
            "--controllers",
            "textbook_window",
            "--grid",
            "1",
            "--duration",
            "3",
            "--out",
            str(tmp_path / "c.json"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((tmp_path / "c.json").read_text())
    assert rows[0]["t_catch"] == pytest.approx(1.70) and rows[0]["peak_torque"] <= 0.092 + 1e-12
    assert "| hernandez_guzman | textbook_window | 1.700 |" in proc.stdout
