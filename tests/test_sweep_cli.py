"""``python -m furuta_pin.sweep``: the README command on a real dask LocalCluster, outputs and bad input."""

from __future__ import annotations

import csv
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from furuta_pin import load_model
from furuta_pin.controllers.registry import make_controller
from furuta_pin.sim.simulator import SimConfig
from furuta_pin.sim.sweeps import success_map
from furuta_pin.sweep.__main__ import main

ROOT = Path(__file__).resolve().parent.parent


def _readme_command() -> list[str]:
    """The sweep command documented in the README (the one line starting ``python -m furuta_pin.sweep success``)."""
    lines = [ln.strip() for ln in (ROOT / "README.md").read_text().splitlines()]
    cmds = [ln for ln in lines if ln.startswith("python -m furuta_pin.sweep")]
    assert len(cmds) == 1, cmds
    return shlex.split(cmds[0])[3:]


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _pyrange(text: str) -> np.ndarray:
    a, b, n = text.split(":")
    return np.linspace(float(a), float(b), int(n))


def test_readme_dask_command_equals_the_serial_map(tmp_path, monkeypatch):
    """The README's dask command (a LocalCluster of 2 worker processes) writes the serial map exactly."""
    argv = _readme_command()
    assert argv[:3] == ["success", "--backend", "dask"]
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--no-progress"]) == 0
    opts = dict(zip(argv[3::2], argv[4::2]))
    out = tmp_path / opts.get("--out", "furuta_sweep")
    rows = _rows(out / "success.csv")
    assert (out / "success.png").stat().st_size > 1000
    model = load_model("hernandez_guzman")
    rig = model.rig
    cfg = SimConfig(ts=rig.ts, duration=float(opts["--duration"]), substep=1e-3, saturation=rig.torque_limit)
    theta, rate = _pyrange(opts["--theta"]), _pyrange(opts["--rate"])
    ref = success_map(
        model, lambda m: make_controller("textbook_window", m), theta, rate, cfg, n_jobs=1, progress=False
    )
    assert [int(r["balanced"]) for r in rows] == ref.success.astype(int).ravel().tolist()
    assert [float(r["theta0_rad"]) for r in rows] == pytest.approx(
        np.meshgrid(theta, rate)[0].ravel().tolist()
    )
    assert all(r["raised"] == "0" for r in rows)
    assert 0 < ref.fraction < 1  # the grid straddles the boundary: the comparison is not trivial


def test_montecarlo_and_roa_write_their_tables(tmp_path, capsys):
    """montecarlo prints p and its Wilson interval from the CSV's counts; roa brackets theta* in its scan."""
    from furuta_pin.sim.sweeps import wilson_interval

    args = ["--backend", "serial", "--no-progress", "--out", str(tmp_path)]
    code = main(["montecarlo", "--samples", "4", "--rel-std", "pend_mass=0.05", "--duration", "6", *args])
    assert code == 0
    rows = _rows(tmp_path / "montecarlo.csv")
    k = sum(int(r["caught"]) for r in rows)
    lo, hi = wilson_interval(k, 4)
    assert f"[{lo:.3f}, {hi:.3f}]" in capsys.readouterr().out
    assert main(["roa", "--coarse", "0.2", "--upper", "1.0", "--tol", "0.05", "--duration", "2", *args]) == 0
    roa = _rows(tmp_path / "roa.csv")
    ok = [int(r["recovered"]) for r in roa]
    assert ok[0] == 1 and 0 in ok  # the LQR recovers 0.2 rad and not every angle up to 1 rad


@pytest.mark.parametrize(
    ("argv", "pattern"),
    [
        (["success", "--controller", "nope"], r"--controller must be one of"),
        (["success", "--theta", "1:2"], r"--theta must be A:B:N"),
        (["success", "--rate", "0:1:0"], r"count N must be a whole number >= 1"),
        (["montecarlo"], r"needs --rel-std"),
        (["montecarlo", "--rel-std", "colour=0.1"], r"perturbable"),
        (
            ["success", "--address", "tcp://x:1", "--backend", "loky"],
            r"--address needs --backend dask or ray",
        ),
        (["success", "--workers", "0"], r"--workers must be"),
        (["success", "--model", "/nonexistent/dir"], r"no such file"),
        (
            ["success", "--backend", "dask", "--address", "tcp://127.0.0.1:1"],
            r"^error: --address: dask scheduler address 'tcp://127\.0\.0\.1:1': no scheduler reached within 3 s "
            r"\(.*\); expected tcp://HOST:PORT of a running dask scheduler",
        ),
        (
            ["success", "--backend", "dask", "--address", "no port here"],
            r"^error: --address: dask scheduler address 'no port here'.*expected tcp://HOST:PORT",
        ),
        (["bogus"], r"invalid choice"),
    ],
)
def test_bad_input_is_one_error_line_and_exit_2(tmp_path, capsys, argv, pattern):
    """Bad input: exit 2 and one ``error:`` line naming the option, no traceback."""
    code = main([*argv, "--out", str(tmp_path), "--no-progress", "--duration", "0.1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("error:") and re.search(pattern, err[0]), err


def test_outputs_follow_the_overwrite_rule(tmp_path, capsys):
    """A named --out refuses an existing table without --overwrite (one line, file untouched); an input is never an output.

    The default scratch folder ``./furuta_sweep/`` is replaced (named by no one); ``--overwrite`` replaces
    the table with the same one (the sweep is deterministic).
    """
    out = tmp_path / "named"
    argv = ["success", "--backend", "serial", "--no-progress", "--theta", "3.0:3.3:2", "--rate", "0:0:1"]
    argv += ["--duration", "0.3"]
    assert main([*argv, "--out", str(out)]) == 0
    capsys.readouterr()
    first = (out / "success.csv").read_bytes()
    (out / "success.csv").write_bytes(b"mine\n")  # a file the user cares about
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --out") and "success.csv exists" in err[0]
    assert "--overwrite" in err[0]
    assert (out / "success.csv").read_bytes() == b"mine\n"
    assert main([*argv, "--out", str(out), "--overwrite"]) == 0
    assert (out / "success.csv").read_bytes() == first
    # an input named like an output, in the output folder: refused even with --overwrite
    model = tmp_path / "m"
    model.mkdir()
    from furuta_pin.description.urdf import preset_urdf_path

    urdf = model / "success.csv"
    urdf.write_bytes(preset_urdf_path("hernandez_guzman").read_bytes())
    before = urdf.read_bytes()
    code = main([*argv, "--model", str(urdf), "--ts", "0.01", "--out", str(model), "--overwrite"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "would overwrite the input file" in err[0], err
    assert urdf.read_bytes() == before


def test_default_scratch_folder_is_replaced(tmp_path, monkeypatch, capsys):
    """Without --out the sweep writes ./furuta_sweep/ and replaces it on the next run (the latest sweep)."""
    monkeypatch.chdir(tmp_path)
    argv = [
        "roa",
        "--backend",
        "serial",
        "--no-progress",
        "--coarse",
        "0.4",
        "--upper",
        "0.5",
        "--tol",
        "0.2",
    ]
    argv += ["--duration", "0.5"]
    assert main(argv) == 0 and main(argv) == 0
    rows = _rows(tmp_path / "furuta_sweep" / "roa.csv")
    assert [float(r["theta_star_rad"]) for r in rows][0] == pytest.approx(0.4)
