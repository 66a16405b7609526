"""NMPC: the receding-horizon swing-up catches and balances, reports its solve times, refuses a horizon < 2."""

import json

import numpy as np
import pytest

pytest.importorskip("crocoddyl")

from furuta_pin.controllers.nmpc import NMPCSwingUp  # noqa: E402
from furuta_pin.errors import ControllerError  # noqa: E402
from furuta_pin.model.dynamics import load_model  # noqa: E402
from furuta_pin.sim.__main__ import main  # noqa: E402


def test_sim_nmpc_catches_balances_and_reports_solve_times(tmp_path, capsys):
    """`sim --controller nmpc --horizon 80` catches and balances on the default rig and prints median/max solve times."""
    argv = ["--controller", "nmpc", "--horizon", "80", "--duration", "4", "--json", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["caught"] and out["balanced"] and out["max_abs_torque"] <= 0.092 + 1e-12
    rep = out["controller_report"]
    assert rep["horizon"] == 80 and rep["solves"] == round(out["t_catch"] / 0.01)
    assert 0 < rep["solve_median_s"] <= rep["solve_max_s"]
    assert rep["fits_in_period"] == (rep["solve_max_s"] <= 0.01)
    assert rep["median_fits_in_period"] == (rep["solve_median_s"] <= 0.01)


def test_lq_knots_are_the_nonlinear_knots_linearisation():
    """The real-time iteration's C++ LQ problem gives the same Box-FDDP direction as the nonlinear knots at one candidate."""
    import crocoddyl

    from furuta_pin.controllers import optimal_kernels as kernels

    m = load_model("hernandez_guzman")
    mpc = NMPCSwingUp(m, 30, max_iter=0, first_iter=20)
    x0 = np.array([0.1, 2.9, 0.5, -0.3])
    mpc(0.0, x0)  # the cold solve
    mpc(0.01, x0)  # zero LQ iterations: the LQ knots are set up at the shifted candidate
    running, terminal, shooting, solver = mpc._lq_problem()
    X = np.array(mpc._xs)
    us = [np.array([float(u[0])]) for u in mpc._us]
    # the nonlinear knots at the same (multiple-shooting) candidate
    ref = crocoddyl.SolverBoxFDDP(mpc.problem.shooting(x0, 30))
    for s in (solver, ref):
        s.preg = s.dreg = 1e-9  # the same regularisation (a solve leaves its own)
        s.setCandidate(list(X), us, False)
        s.computeDirection(True)
    K1, K2 = (np.array([np.asarray(v).reshape(4) for v in s.K]) for s in (solver, ref))
    k1, k2 = (np.array([float(np.asarray(v).reshape(-1)[0]) for v in s.k]) for s in (solver, ref))
    np.testing.assert_allclose(K1, K2, rtol=0, atol=1e-9 * np.abs(K2).max())
    np.testing.assert_allclose(k1, k2, rtol=0, atol=1e-9 * max(1.0, np.abs(k2).max()))
    # and the knots' next states are the compiled RK4 of each knot
    Xn, _ = kernels.knots(mpc.problem.kernel.params, X, np.array([u[0] for u in us]), 0.01)
    np.testing.assert_allclose(Xn[3], mpc.problem.step(X[3], us[3][0], 0.01), atol=1e-15)


def test_warm_start_shifts_the_previous_solution():
    """The second solve starts from the first solution shifted by one knot (its inputs u_1.. u_N-1, u_N-1)."""
    m = load_model("hernandez_guzman")
    mpc = NMPCSwingUp(m, 20, max_iter=0, first_iter=30)
    x0 = np.array([0.0, 3.0, 0.0, 0.0])
    u0 = mpc(0.0, x0)
    first = [float(u[0]) for u in mpc._us]
    assert u0 == first[0]
    mpc(0.01, x0)  # zero iterations: the warm start is returned as is
    np.testing.assert_array_equal([float(u[0]) for u in mpc._us], first[1:] + [first[-1]])


def test_called_back_after_a_gap_it_solves_cold():
    """Called again after a gap of samples (a fallback from the stabiliser), NMPC solves cold: the same input as a fresh NMPC."""
    m = load_model("hernandez_guzman")
    kw = {"max_iter": 0, "first_iter": 15}
    mpc = NMPCSwingUp(m, 20, **kw)
    mpc(0.0, np.array([0.0, 3.0, 0.0, 0.0]))
    mpc(0.01, np.array([0.0, 3.0, 0.1, 0.0]))
    x = np.array([0.2, 0.4, -1.0, 2.0])
    u_gap = mpc(0.5, x)
    u_fresh = NMPCSwingUp(m, 20, **kw)(0.5, x)
    assert u_gap == pytest.approx(u_fresh, abs=1e-12)
    shifted = NMPCSwingUp(m, 20, **kw)
    shifted(0.0, np.array([0.0, 3.0, 0.0, 0.0]))
    assert shifted(0.01, x) != pytest.approx(u_fresh, abs=1e-6)  # without the gap: the warm start


@pytest.mark.parametrize("h", ["1", "0", "-3"])
def test_horizon_below_two_samples_exits_2(h, tmp_path, capsys):
    """A horizon below 2 samples is bad input: exit 2, one error line naming the horizon."""
    assert main(["--controller", "nmpc", "--horizon", h, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "error: the NMPC horizon must be a whole number of samples >= 2"
    )


def test_horizon_on_a_controller_without_one_exits_2(tmp_path, capsys):
    """--horizon with a controller that takes none is refused, naming the ones that do."""
    assert main(["--controller", "lqr", "--horizon", "10", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: a horizon applies to the controllers optimal, nmpc")


def test_library_error_is_a_controller_error():
    """The library refuses a 1-sample horizon with the package's ControllerError."""
    with pytest.raises(ControllerError, match=">= 2"):
        NMPCSwingUp(load_model("hernandez_guzman"), 1)


def test_bench_prints_solve_time_against_the_period(tmp_path):
    """bench/nmpc.py prints, per horizon, the median and max solve time and their ratio to the 10 ms period."""
    import subprocess
    import sys
    from pathlib import Path

    bench = Path(__file__).resolve().parent.parent / "bench" / "nmpc.py"
    proc = subprocess.run(
        [
            sys.executable,
            str(bench),
            "--horizons",
            "20",
            "--duration",
            "0.1",
            "--json",
            str(tmp_path / "n.json"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((tmp_path / "n.json").read_text())["rows"]
    r = rows[0]
    assert r["horizon"] == 20 and r["period_ms"] == pytest.approx(10.0) and r["solves"] == 11
    assert r["max_over_period"] == pytest.approx(r["max_ms"] / 10.0) and r["fits"] == (r["max_ms"] <= 10.0)
    assert r["median_fits"] == (r["median_ms"] <= 10.0)
    assert "median_over_period" in proc.stdout
    bad = subprocess.run(
        [sys.executable, str(bench), "--horizons", "1"], capture_output=True, text=True, timeout=120
    )
    assert (
        bad.returncode == 2 and bad.stderr.startswith("error: --horizons") and "Traceback" not in bad.stderr
    )
