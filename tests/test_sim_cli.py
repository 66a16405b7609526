"""python -m furuta_pin.sim: the default scenario, --json, --list and the bad-input errors."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from furuta_pin.sim.__main__ import main
from furuta_pin.sim.log import read_csv


@pytest.mark.parametrize(
    ("argv", "controller"), [([], "auto"), (["--controller", "textbook_window"], "textbook_window")]
)
def test_default_scenario_catches_and_balances(argv, controller, tmp_path, capsys):
    """The default run (and the textbook reproduction) catches before 15 s, balances, and its files agree with --json."""
    assert main([*argv, "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rig"] == "hernandez_guzman" and out["controller"] == controller
    assert out["caught"] is True and 0 < out["t_catch"] < 15.0 and out["balanced"] is True
    assert out["duration"] == pytest.approx(15.0)
    assert out["max_abs_torque"] <= 0.0368 * 2.5 + 1e-12
    log = read_csv(out["files"]["csv"])
    np.testing.assert_allclose(log.x[-1], out["final_state"], rtol=1e-8, atol=1e-10)
    last = log.t >= log.t[-1] - 2.0
    assert np.all(np.abs((log.x[last, 1] + math.pi) % (2 * math.pi) - math.pi) < 0.05)
    assert log.first_time_in_mode("balance") == pytest.approx(out["t_catch"])
    assert (tmp_path / "sim.png").stat().st_size > 10_000


def test_human_summary(tmp_path, capsys):
    """The default output names the period, sensors, limit, friction, catch time, final state and verdict."""
    assert main(["--duration", "6", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    for word in (
        "sample period: 10 ms (the rig's)",
        "sensors: encoders 1600/4000 counts/rev, rates by backward",
        "actuator: torque limit 0.092 N m",
        "friction: none",
        "conventions: ",
        "catch: at t =",
        "final state",
        "peak torque",
        "balanced at the end",
    ):
        assert word in text


def test_list(capsys):
    """--list names every preset rig and every registered controller."""
    from furuta_pin.controllers.registry import REGISTRY
    from furuta_pin.description.rig import PRESETS

    assert main(["--list"]) == 0
    text = capsys.readouterr().out
    assert all(name in text for name in list(PRESETS) + list(REGISTRY))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--rig", "nope"], "unknown rig 'nope'; valid names: hernandez_guzman"),
        (
            ["--controller", "nope"],
            "unknown controller 'nope'; valid names: auto, textbook_window, textbook,",
        ),
        (["--x0", "1,2,3"], "--x0 must be 4 comma-separated numbers"),
        (["--x0", "1,2,3,nan"], "--x0 values must be finite"),
        (["--x0", "1,2,a,4"], "--x0 must be 4 comma-separated numbers"),
        (["--duration", "0"], "--duration must be a finite number > 0"),
        (["--duration", "-3"], "--duration must be a finite number > 0"),
        (["--ts", "0"], "--ts must be a finite number > 0"),
        (["--ts", "0.0005"], "shorter than the integration substep"),
        (["--saturation", "-1"], "--saturation must be a torque in N m"),
        (["--noise", "-0.1"], "--noise must be a finite number >= 0"),
    ],
)
def test_bad_input_exit_2(argv, message, capsys, tmp_path):
    """Bad input prints one 'error:' line naming the field and exits with status 2."""
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1


def test_unwritable_out(tmp_path, capsys):
    """An --out that is a file (not a writable folder) exits 2 naming --out."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["--out", str(blocker / "sub")]) == 2
    assert "--out" in capsys.readouterr().err


def test_subprocess_error_has_no_traceback(tmp_path):
    """Run as a module, an unknown rig exits 2 with one error line and no traceback."""
    proc = subprocess.run(
        [sys.executable, "-m", "furuta_pin.sim", "--rig", "nope", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.startswith("error: unknown rig 'nope'")


def _acosta_run(tmp_path, capsys, *flags):
    out = tmp_path / "_".join(f.strip("-") for f in flags or ("default",))
    argv = [
        "--rig",
        "acosta",
        "--controller",
        "lqr",
        "--x0",
        "0,0.3,0,0",
        "--duration",
        "1",
        "--no-compensate",
    ]
    assert main([*argv, *flags, "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    return summary, read_csv(summary["files"]["csv"])


def test_friction_flag_composes_the_rigs_declared_friction(tmp_path, capsys):
    """On acosta the JSON lists the rig's LuGre arm law and (2.27) damping; --no-friction lists none."""
    from furuta_pin import get_rig, load_model
    from furuta_pin.plant.friction import ArmFriction, PendulumDamping

    rig = get_rig("acosta")
    expected = [
        ArmFriction(load_model("acosta"), rig.arm_friction).name,
        PendulumDamping(rig.pend_damping).name,
    ]
    on, _ = _acosta_run(tmp_path, capsys)
    explicit, _ = _acosta_run(tmp_path, capsys, "--friction")
    off, _ = _acosta_run(tmp_path, capsys, "--no-friction")
    assert on["friction"] == expected and explicit["friction"] == expected
    assert off["friction"] == []
    assert main(["--json", "--duration", "0.1", "--out", str(tmp_path / "hg")]) == 0
    assert json.loads(capsys.readouterr().out)["friction"] == []  # the textbook rig declares none


def test_friction_changes_the_trajectory(tmp_path, capsys):
    """Table 2 friction (tau_s = 2.93 N m) changes the LQR's arm path by many encoder counts in 1 s."""
    _, with_fr = _acosta_run(tmp_path, capsys, "--friction")
    _, without = _acosta_run(tmp_path, capsys, "--no-friction")
    count = 2 * math.pi / 1024  # one arm encoder count of the acosta rig [rad]
    gap = np.max(np.abs(with_fr.x[:, 0] - without.x[:, 0]))
    assert gap > 10 * count
    np.testing.assert_array_equal(with_fr.t, without.t)


def test_compensation_needs_a_declared_friction_law(tmp_path, capsys):
    """--compensate on a rig without an arm friction law exits 2 naming the missing law."""
    assert main(["--compensate", "--out", str(tmp_path)]) == 2
    assert "compensation needs the rig's arm friction law" in capsys.readouterr().err


def test_compensate_with_encoders_catches_on_acosta(tmp_path, capsys):
    """On acosta (Table 2 friction, 1024/2000-count encoders) the compensated default catches and balances; --no-compensate does not."""
    args = ["--rig", "acosta", "--duration", "8", "--json"]
    assert main([*args, "--compensate", "--out", str(tmp_path / "on")]) == 0
    on = json.loads(capsys.readouterr().out)
    assert main([*args, "--no-compensate", "--out", str(tmp_path / "off")]) == 0
    off = json.loads(capsys.readouterr().out)
    tau_s = _breakaway()
    assert on["caught"] and on["balanced"] and on["t_catch"] < 4.0 and on["compensation"] is True
    assert on["max_abs_torque"] < 1.5 * tau_s  # compensation, not chattering at the 15 N m limit
    assert not off["caught"] and not off["balanced"]  # below the breakaway torque the arm sticks


def _breakaway() -> float:
    from furuta_pin import get_rig

    return float(min(get_rig("acosta").arm_friction.tau_s))  # the smaller of Table 2's (+, -) x K


def test_negative_values_are_values_not_flags(tmp_path, capsys):
    """``--gravity -0.0,0,-9.81`` and ``--x0 -0.02,...`` (a leading minus) are read as values.

    The run records exactly the gravity and start given, and the pendulum starts at 0.05 rad.
    """
    out = tmp_path / "o"
    urdf = str(Path(__file__).resolve().parents[1] / "urdf" / "qube_servo2.urdf")
    argv = ["--rig", urdf, "--gravity", "-0.0,0,-9.81", "--x0", "-0.02,0.05,0,0"]
    assert main([*argv, "--duration", "0.1", "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["conventions"]["gravity"] == [-0.0, 0.0, -9.81]
    assert summary["x0"] == [-0.02, 0.05, 0.0, 0.0]
