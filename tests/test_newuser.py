"""What a new user's first hour broke: each test is one failure found by trying the commands cold.

Every test drives the real entry point (or the reader under it) with the input a user
brought, and checks the property the documentation promises: one ``error:`` line and exit 2
for bad input, no file written on refusal, the file reported is the file written, and the
message lists what it expects once.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from furuta_pin.errors import DataError, URDFError
from furuta_pin.identify.__main__ import EFFECT_PARAMS, _effects
from furuta_pin.identify.__main__ import main as identify_main
from furuta_pin.identify.data import REQUIRED, read_log
from furuta_pin.identify.effects import LIBRARY
from furuta_pin.identify.synthetic import SyntheticSpec, generate
from furuta_pin.sim.log import SimLog, write_csv
from furuta_pin.viz.cli import main as viz_main

ROOT = Path(__file__).resolve().parents[1]


def _one_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


# ------------------------------------------------------------------ the empty log
def test_empty_log_names_its_columns_once(tmp_path: Path) -> None:
    """An empty log is refused with the required columns listed once, not twice."""
    path = tmp_path / "empty.csv"
    path.write_text("")
    with pytest.raises(DataError) as info:
        read_log(path)
    message = str(info.value)
    assert message.count(", ".join(REQUIRED)) == 1, message
    assert message.startswith(f"{path}: empty file"), message


# ------------------------------------------------------------------ identify synth --effect
# A mid-range value of every parameter an effect of synth takes [SI units of each].
_VALUES = {
    "b": 1e-4, "tau_pos": 1e-3, "tau_neg": 8e-4, "sigma0": 50.0, "sigma1": 0.5, "tau_c": 1e-3,
    "tau_s": 1.5e-3, "v_s": 0.1, "gain": 1.1, "samples": 0.5, "k": 1e-3, "theta_rest": 0.2,
    "offset": 0.01, "tilt_x": 0.02, "tilt_y": -0.01, "km": 0.04, "r": 8.0, "l": 1e-3,
    "amplitude": 1e-3, "periods": 12.0,
}  # fmt: skip


def test_effect_table_is_the_library() -> None:
    """The effects synth accepts are exactly the identification library's, plus the cogging ripple."""
    assert set(EFFECT_PARAMS) == set(LIBRARY) | {"cogging"}


@pytest.mark.parametrize("name", sorted(set(EFFECT_PARAMS) - {"cogging"}))
def test_required_parameters_suffice_and_optional_ones_are_read(name: str) -> None:
    """Each effect's required parameters are all the generator needs; each optional one changes the log."""
    required, optional = EFFECT_PARAMS[name]
    base = {k: _VALUES[k] for k in required}
    spec = SyntheticSpec(rig="hernandez_guzman", duration=0.25, effects={name: base})
    log = generate(spec)  # a missing parameter would raise KeyError here
    assert log.n == 51
    for k in optional:
        other = generate(
            SyntheticSpec(rig="hernandez_guzman", duration=0.25, effects={name: {**base, k: _VALUES[k]}})
        )
        moved = np.abs(np.c_[other.theta_arm, other.theta_pend] - np.c_[log.theta_arm, log.theta_pend]).max()
        assert moved > 0.0, f"{name}:{k} was not read"


def test_help_example_parses() -> None:
    """The --effect forms of the help text give the generator's parameter records."""
    got = _effects(
        ["coulomb_arm:tau_pos=2e-3", "coulomb_arm:tau_neg=1.5e-3", "cogging=2e-3", "cogging:periods=36"]
    )
    assert got == {
        "coulomb_arm": {"tau_pos": 2e-3, "tau_neg": 1.5e-3},
        "cogging": {"amplitude": 2e-3, "periods": 36.0},
    }


@pytest.mark.parametrize(
    ("effects", "words"),
    [
        (
            ["coulomb_arm:tau_pos=2e-3"],
            "--effect coulomb_arm: missing tau_neg; expected coulomb_arm:tau_pos=VALUE",
        ),
        (["lugre_arm:sigma0=1"], "missing sigma1, tau_c, tau_s, v_s"),
        (["viscous_arm:c=1"], "--effect viscous_arm: unknown parameter(s) c; expected viscous_arm:b=VALUE"),
        (["viscous_arm=-1"], "--effect viscous_arm:b must be a finite number >= 0, got -1.0"),
        (["input_delay=-1"], "--effect input_delay:samples must be a finite number >= 0"),
        (["cogging=1e-3", "cogging:periods=2.5"], "--effect cogging:periods must be a whole number"),
        (["foo:x=1"], "--effect foo: unknown effect; expected one of viscous_arm"),
    ],
)
def test_synth_bad_effect_is_one_error_line(
    effects: list[str], words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A bad --effect (missing, unknown or out-of-range parameter) is one error line, exit 2, no file."""
    out = tmp_path / "s.csv"
    argv = ["synth", "--duration", "6", "--out", str(out)]
    for e in effects:
        argv += ["--effect", e]
    assert identify_main(argv) == 2
    assert words in _one_error(capsys.readouterr().err)
    assert not out.exists()


# ------------------------------------------------------------------ viz plot --out
@pytest.fixture()
def sim_csv(tmp_path: Path) -> Path:
    t = np.linspace(0.0, 1.0, 101)
    x = np.c_[0.1 * t, np.pi - t, 0.1 + 0 * t, -1.0 + 0 * t]
    log = SimLog(t=t, x=x, tau=0.01 * t, tau_cmd=0.01 * t, energy=0 * t, mode=["swing_up"] * t.size, meta={})
    return write_csv(log, tmp_path / "run.csv")


def test_plot_writes_the_file_it_reports(
    sim_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """viz plot --out fig.svg writes fig.svg itself (an SVG document) and reports that path."""
    out = tmp_path / "fig.svg"
    assert viz_main(["plot", str(sim_csv), "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    assert b"<svg" in out.read_bytes()[:2000]


@pytest.mark.parametrize(("name", "words"), [("fig.csv", "suffix '.csv'"), ("fig", "no suffix")])
def test_plot_refuses_a_name_that_is_no_figure_format(
    name: str, words: str, sim_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """viz plot --out with no image suffix: one error line naming the flag and the formats, no file at all."""
    out = tmp_path / name
    assert viz_main(["plot", str(sim_csv), "--out", str(out)]) == 2
    line = _one_error(capsys.readouterr().err)
    assert f"--out {out}: {words}" in line and ".png" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


# ------------------------------------------------------------------ io convert output
def test_convert_prints_each_note_once(tmp_path: Path) -> None:
    """io convert prints its notes once, on stdout; stderr stays empty (no second copy as log lines)."""
    src = tmp_path / "ntnu.csv"
    t = np.arange(0.0, 6.0, 1e-3)
    volt = np.where((t % 2.0) < 1.0, 2.0, -2.0)
    arm = 20.0 * np.sin(t)  # [deg]
    pend = 3.0 * np.sin(5.0 * t)  # [deg], 0 hanging
    rows = [f"{a:.4f},{b:.4f},0,{c:.4f},0,0,0,{v:.2f},50" for a, b, c, v in zip(t, arm, pend, volt)]
    header = "time,motor_angle,motor_target,pendulum_angle,pendulum_target,rpm,rpm_target,voltage,current"
    src.write_text(header + "\n" + "\n".join(rows) + "\n")
    out = tmp_path / "log.csv"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = ["convert", str(src), "--format", "ntnu_csv", "--rig", "qube_servo2", "--out", str(out)]
    proc = subprocess.run(
        [sys.executable, "-m", "furuta_pin.io", *argv], capture_output=True, text=True, env=env, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    notes = [line for line in proc.stdout.splitlines() if line.startswith("  note: ")]
    assert "  note: angles read in degrees" in notes
    assert len(notes) == len(set(notes))
    assert out.is_file()


# ------------------------------------------------------------------ a xacro file given as URDF
def test_xacro_file_is_named_as_such(tmp_path: Path) -> None:
    """A URDF holding xacro expressions is refused with the one fix: expand it with xacro first."""
    from furuta_pin.description.urdf import load_description

    text = (
        (ROOT / "urdf" / "qube_servo2.urdf")
        .read_text()
        .replace('<mass value="0.024"/>', '<mass value="${m_p}"/>')
    )
    path = tmp_path / "qube.urdf"
    path.write_text(text)
    with pytest.raises(URDFError) as info:
        load_description(path)
    message = str(info.value)
    assert "link 'pendulum' <mass value> must be 1 number, got '${m_p}'" in message
    assert "xacro FILE.urdf.xacro > FILE.urdf" in message
