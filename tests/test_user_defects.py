"""Defects a new user found, each checked against an independent reference.

Unit and convention errors in logs, a saved model's rig, step 1's fit, a candidate's joint
prefix, a controller undefined at the start state, and the overwrite rule.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from furuta_pin.description.rig import get_rig
from furuta_pin.errors import DataError
from furuta_pin.identify.data import MeasuredLog, check_against_model, natural_period
from furuta_pin.model.dynamics import FurutaModel

PRESETS = ("hernandez_guzman", "acosta", "kasahara", "qube_servo2")


@cache
def _log(rig: str) -> MeasuredLog:
    from furuta_pin.identify.synthetic import SyntheticSpec, generate

    return generate(SyntheticSpec(rig=rig, duration=4.0, seed=1))


def _edited(log: MeasuredLog, **columns: np.ndarray) -> MeasuredLog:
    base = {"t": log.t, "theta_arm": log.theta_arm, "theta_pend": log.theta_pend, "tau": log.tau}
    return MeasuredLog(**{**base, **columns}, source="edited.csv")


@pytest.mark.parametrize("rig", PRESETS)
def test_natural_period_is_the_compound_pendulums(rig: str) -> None:
    """natural_period equals the compound pendulum's 2 pi sqrt((Jxx + m l^2) / (m g l)) to 1e-8."""
    r = get_rig(rig)
    m, lc, g = r.pend_mass, r.pend_com, r.g
    closed = 2 * math.pi * math.sqrt((r.pend_inertia[0] + m * lc**2) / (m * g * lc))
    assert natural_period(FurutaModel.from_rig(r)) == pytest.approx(closed, rel=1e-8)


@pytest.mark.parametrize("rig", PRESETS)
def test_log_in_the_package_convention_passes_and_its_edits_are_refused(rig: str) -> None:
    """A synthetic log passes; its copies in ms or measured from hanging are refused.

    The ms copy names 't' and the unit; the copy with theta_pend - pi names 'theta_pend' and the
    convention; theta_pend + 2 pi (the same convention) passes.
    """
    log = _log(rig)
    model = FurutaModel.from_rig(get_rig(rig))
    check_against_model(log, model)
    with pytest.raises(DataError, match=r"edited\.csv: column 't'.*milliseconds.*\(0\.005 s\)"):
        check_against_model(_edited(log, t=1000 * log.t), model)
    with pytest.raises(DataError, match=r"edited\.csv: column 'theta_pend'.*0 upright, pi hanging"):
        check_against_model(_edited(log, theta_pend=log.theta_pend - math.pi), model)
    # a whole turn is the same convention: pi + 2 pi still hangs
    check_against_model(_edited(log, theta_pend=log.theta_pend + 2 * math.pi), model)


def test_sample_period_rule_is_a_quarter_of_the_natural_period() -> None:
    """A period just below 1/4 of the natural period passes the time test, just above is refused."""
    model = FurutaModel.from_rig(get_rig("hernandez_guzman"))
    limit = 0.25 * natural_period(model)
    n = 40
    for ts, ok in ((0.95 * limit, True), (1.05 * limit, False)):
        t = ts * np.arange(n)
        log = MeasuredLog(t=t, theta_arm=np.zeros(n), theta_pend=np.full(n, math.pi), tau=np.zeros(n))
        if ok:
            check_against_model(log, model)
        else:
            with pytest.raises(DataError, match="column 't'"):
                check_against_model(log, model)


def test_identify_cli_refuses_ms_time(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """identify on a log with t in ms exits 2 with one error line naming the file and 't'."""
    from furuta_pin.identify.__main__ import main
    from furuta_pin.identify.data import write_log

    src = tmp_path / "time_ms.csv"
    write_log(_edited(_log("hernandez_guzman"), t=1000 * _log("hernandez_guzman").t), src)
    assert main([str(src), "--rig", "hernandez_guzman", "--no-sim"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {src}: column 't'")


def _square_wave_log(tau_amp: float = 0.05, b: float = 2e-3, tc: float = 4e-3, ja: float = 2e-3) -> tuple:
    """The arm alone under a square-wave torque, J v' = u - b v - tc sgn(v) (exact steps of 1 ms)."""
    ts, n = 1e-3, 4000
    t = ts * np.arange(n)
    u = np.where((t // 0.5) % 2 == 0, tau_amp, -tau_amp)
    x, pos, v, h = np.zeros(n), 0.0, 0.0, ts / 10
    for k in range(1, n):
        for _ in range(10):  # semi-implicit Euler substeps under the held torque
            v += (u[k - 1] - b * v - tc * np.sign(v)) / ja * h
            pos += v * h
        x[k] = pos
    return x, u, t


def test_step1_recovers_a_dissipative_law_and_refuses_a_negative_one() -> None:
    """Step 1 recovers sigma2 of a square-wave run within 5 % and refuses a law that feeds energy in.

    The same motion logged with the torque u - 2 b v makes the fit see sigma2 = -b: refused as not
    the step's experiment.
    """
    from furuta_pin.friction.identify import coulomb_viscous_fit

    x, u, t = _square_wave_log()
    r = coulomb_viscous_fit(x, u, t, v_min=1.0)
    assert r.sigma2 == pytest.approx(2e-3, rel=0.05)
    v = np.gradient(x, t)
    with pytest.raises(DataError, match="does not look like step 1's experiment"):
        coulomb_viscous_fit(x, u - 4e-3 * v, t, v_min=1.0)


def test_candidate_with_an_unknown_joint_names_it() -> None:
    """'wrist: theta_arm' is refused naming the expected prefixes and the one given; 'pendulum:' parses."""
    from furuta_pin.identify.candidate import parse_candidate

    with pytest.raises(DataError, match=r"expected 'arm:' or 'pendulum:' before the expression, got 'wrist'"):
        parse_candidate("wrist: theta_arm")
    joint, expr = parse_candidate("pendulum: 2*theta_arm")
    assert joint == "pendulum" and float(expr(theta_arm=np.array(1.5))) == 3.0


def test_textbook_swingup_refused_before_the_run_on_acosta(capsys: pytest.CaptureFixture[str]) -> None:
    """sim --rig acosta --controller textbook_fig15_8 exits 2 before the run with one plain line.

    The line names the rig and the (15.10) denominator, prints plain numbers (no numpy reprs), and
    the denominator it prints is negative.
    """
    from furuta_pin.sim.__main__ import main

    assert main(["--rig", "acosta", "--controller", "textbook_fig15_8", "--duration", "0.1", "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: rig 'acosta': controller 'textbook_fig15_8'")
    assert "np.float64" not in err[0]
    den = float(err[0].split("det M = ")[1].split()[0])
    assert den < 0


@pytest.mark.parametrize(("ts", "digits"), [(0.005, 3), (0.002, 3), (0.0005, 4), (0.008, 3), (1e-3, 3)])
def test_sample_period_rounds_the_median_to_the_stamps_resolution(
    tmp_path: Path, ts: float, digits: int
) -> None:
    """Stamps k*ts written with 9 digits and read back give exactly ts and the resolution 10^-digits."""
    from furuta_pin.identify.data import sample_period

    t = ts * np.arange(3001)
    back = np.array([float(f"{v:.9g}") for v in t])
    got, res = sample_period(back)
    assert got == ts
    assert res == pytest.approx(10.0**-digits, rel=1e-12)


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model saved by identify --rig hernandez_guzman --save-model from a 6 s synthetic log."""
    from furuta_pin.identify.__main__ import main
    from furuta_pin.identify.data import write_log
    from furuta_pin.identify.synthetic import SyntheticSpec, generate

    folder = tmp_path_factory.mktemp("saved")
    log = folder / "log.csv"
    write_log(generate(SyntheticSpec(rig="hernandez_guzman", duration=6.0, seed=2)), log)
    assert main([str(log), "--rig", "hernandez_guzman", "--no-sim", "--save-model", str(folder / "m1")]) == 0
    return folder / "m1"


def test_saved_model_carries_the_rig(saved: Path) -> None:
    """A model saved from --rig hernandez_guzman holds the preset's rig and an exact period.

    The preset's torque limit (also as <limit effort>), encoders and control period, and the
    log's period as exactly 0.005 s with its rule stated.
    """
    import json

    from furuta_pin.identify.saved_model import load_saved_model
    from furuta_pin.model.declared import declared
    from furuta_pin.model.dynamics import load_model

    folder = saved
    rig = get_rig("hernandez_guzman")
    doc = json.loads((folder / "effects.json").read_text())
    assert doc["ts"] == 0.005 and "time resolution 0.001 s" in doc["ts_rule"]
    assert doc["rig"] == {
        "name": "hernandez_guzman",
        "torque_limit": rig.torque_limit,
        "counts_per_rev": list(rig.counts_per_rev),
        "control_ts": rig.ts,
    }
    assert load_model(str(folder / "model.urdf")).torque_limit == rig.torque_limit  # type: ignore[attr-defined]
    facts = declared(load_saved_model(folder).model)
    assert facts.torque_limit == rig.torque_limit and facts.counts_per_rev == rig.counts_per_rev


def test_sim_on_a_saved_model_uses_its_rig(
    saved: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """sim --model runs at the saved 0.005 s ('saved model'), under the rig's limit, with its encoders.

    A 0.2 s run reports 0.2 s to 1e-12 (40 periods of exactly 0.005 s).
    """
    import json

    from furuta_pin.sim.__main__ import main

    folder = saved
    rig = get_rig("hernandez_guzman")
    capsys.readouterr()
    argv = ["--model", str(folder), "--json", "--duration", "0.2", "--out", str(tmp_path / "o")]
    assert main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["ts"] == 0.005 and s["ts_source"] == "saved model"
    assert s["torque_limit"] == rig.torque_limit
    assert s["sensors"] == "encoders" and s["counts_per_rev"] == list(rig.counts_per_rev)
    assert abs(s["duration"] - 0.2) < 1e-12


def test_every_writer_refuses_an_existing_output_unless_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A second run onto an existing output exits 2 unless --overwrite; an input is never an output.

    friction simulate, identify synth and identify --report: the refusal is one line naming the
    file and --overwrite and leaves it byte-identical; --overwrite replaces it; an output equal
    to an input stays refused even with --overwrite.
    """
    from furuta_pin.friction.__main__ import main as friction
    from furuta_pin.identify.__main__ import main as identify

    sq, log, rep = tmp_path / "sq.csv", tmp_path / "log.csv", tmp_path / "r.json"
    runs = [
        (friction, ["simulate", "square", "--out", str(sq), "--duration", "1"], sq),
        (identify, ["synth", "--duration", "6", "--out", str(log)], log),
        (identify, [str(log), "--no-sim", "--report", str(rep)], rep),
    ]
    for main, argv, out in runs:
        assert main(argv) == 0
        before = out.read_bytes()
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(out) in err[0] and "exists" in err[0] and "--overwrite" in err[0]
        assert out.read_bytes() == before
        out.write_bytes(b"stale\n")
        assert main([*argv, "--overwrite"]) == 0
        assert out.read_bytes() != b"stale\n"
    capsys.readouterr()
    assert identify([str(log), "--no-sim", "--report", str(log), "--overwrite"]) == 2
    assert "is the input file" in capsys.readouterr().err


def test_library_output_check_names_its_argument(tmp_path: Path) -> None:
    """check_output_file refuses an existing file naming overwrite=True, and accepts it with overwrite."""
    from furuta_pin.files import PathError, check_output_file

    p = tmp_path / "x.csv"
    p.write_text("1\n")
    with pytest.raises(PathError, match=r"exists; expected a new file \(overwrite=True replaces it\)"):
        check_output_file(p)
    assert check_output_file(p, overwrite=True) == p
