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
    assert "median_over_period" in proc.stdout
    bad = subprocess.run(
        [sys.executable, str(bench), "--horizons", "1"], capture_output=True, text=True, timeout=120
    )
    assert (
        bad.returncode == 2 and bad.stderr.startswith("error: --horizons") and "Traceback" not in bad.stderr
    )
