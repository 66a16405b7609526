"""python -m furuta_pin.identify: bad input (exit 2, one line), the report's fields, the plots, the input kept."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from furuta_pin import get_rig, load_model
from furuta_pin.errors import DataError
from furuta_pin.identify.__main__ import main
from furuta_pin.identify.data import read_log, write_log
from furuta_pin.identify.momentum import MomentumRegressor
from furuta_pin.identify.regression import RegressionConfig, prepare
from furuta_pin.identify.simulate import simulate_windows
from furuta_pin.identify.synthetic import SyntheticSpec, generate

LOG_SECONDS = 8.0  # [s] long enough for the 30 % hold-out after the filter's edges
VISCOUS_B = 3e-4  # [N m s/rad] the undeclared effect of the valid log


@pytest.fixture(scope="module")
def good_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A valid synthetic log with viscous arm friction, written once."""
    log = generate(SyntheticSpec(duration=LOG_SECONDS, effects={"viscous_arm": {"b": VISCOUS_B}}, seed=3))
    return write_log(log, tmp_path_factory.mktemp("logs") / "good.csv")


def _table(path: Path) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(path.read_text(encoding="utf-8").splitlines()))
    return rows[0], rows[1:]


def _write(path: Path, header: list[str], rows: list[list[str]]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def _column(header: list[str], rows: list[list[str]], name: str) -> np.ndarray:
    j = header.index(name)
    return np.array([float(r[j]) for r in rows])


def _set_column(header: list[str], rows: list[list[str]], name: str, values: np.ndarray) -> list[list[str]]:
    j = header.index(name)
    out = [list(r) for r in rows]
    for r, v in zip(out, values):
        r[j] = f"{v:.10g}"
    return out


def _error_line(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    """Run the CLI, check exit 2 and a single 'error: ' line without traceback; return that line."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ") and "Traceback" not in err
    return lines[0]


def test_missing_column(tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A log without 'tau' is refused naming the file, the column and the expected header."""
    header, rows = _table(good_csv)
    j = header.index("tau")
    bad = _write(tmp_path / "no_tau.csv", header[:j] + header[j + 1 :], [r[:j] + r[j + 1 :] for r in rows])
    line = _error_line(capsys, [str(bad)])
    assert "no_tau.csv" in line and "tau" in line and "t, theta_arm, theta_pend, tau" in line


@pytest.mark.parametrize(("cell", "row"), [("abc", 17), ("nan", 233), ("", 401)])
def test_non_numeric_or_nan_value(
    tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str], cell: str, row: int
) -> None:
    """A non-numeric, NaN or empty cell is refused with its column and data row number."""
    header, rows = _table(good_csv)
    rows = [list(r) for r in rows]
    rows[row - 1][header.index("theta_pend")] = cell
    bad = _write(tmp_path / "bad_value.csv", header, rows)
    line = _error_line(capsys, [str(bad)])
    assert "bad_value.csv" in line and "'theta_pend'" in line and f"row {row}:" in line
    assert "expected a finite number" in line


def test_non_monotonic_time(tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Two swapped time stamps are refused at the row where time goes back."""
    header, rows = _table(good_csv)
    t = _column(header, rows, "t")
    t[[300, 301]] = t[[301, 300]]
    bad = _write(tmp_path / "back.csv", header, _set_column(header, rows, "t", t))
    line = _error_line(capsys, [str(bad)])
    assert "back.csv" in line and "'t' row 302" in line and "does not increase" in line


def test_irregular_time(tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A sample 2 % late (beyond the 1 % tolerance) is refused with its row; 0.5 % is accepted by validation."""
    header, rows = _table(good_csv)
    t = _column(header, rows, "t")
    ts = float(np.median(np.diff(t)))
    late = t.copy()
    late[500] += 0.02 * ts
    bad = _write(tmp_path / "jitter.csv", header, _set_column(header, rows, "t", late))
    line = _error_line(capsys, [str(bad)])
    assert "jitter.csv" in line and "'t' row 501" in line and "within 1 %" in line
    from furuta_pin.identify.data import read_log

    ok = t.copy()
    ok[500] += 0.005 * ts
    assert read_log(_write(tmp_path / "ok.csv", header, _set_column(header, rows, "t", ok))).n == len(rows)


def _rule_seconds() -> tuple[float, float, int]:
    """The length rule's needs at 5 ms, from the closed form: training and held-out seconds, edge samples.

    ``B = (2n - 1) / (2n) * (pi / 2n) / sin(pi / 2n) * f_c`` = 0.898 f_c for the forward-backward
    4th-order Butterworth at 2.5 Hz; ``2 B T`` independent samples per joint in ``T`` s; 2 samples
    per base parameter (8 of them) for training, 4 held out; 0.3 s filter edges.
    """
    order, f_c = 4, 2.5
    bandwidth = (
        (2 * order - 1) / (2 * order) * (math.pi / (2 * order)) / math.sin(math.pi / (2 * order)) * f_c
    )
    per_second = 2 * 2 * bandwidth
    return 2 * 8 / per_second, 4 / per_second, 60


def test_short_log_says_what_is_missing(
    tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A 3.4 s log is refused by the length rule: the message gives the usable seconds and what is missing in total.

    680 samples at 5 ms, 0.3 s filter edges at both ends of both parts: (679 - 4 * 60) * 5 ms = 2.195 s
    usable, against 1.782 s of training plus 0.446 s held out (:func:`_rule_seconds`), whatever the
    hold-out fraction.
    """
    need_tr, need_ho, e = _rule_seconds()
    header, rows = _table(good_csv)
    bad = _write(tmp_path / "short.csv", header, rows[:680])
    line = _error_line(capsys, [str(bad)])
    usable = (679 - 4 * e) * 0.005
    assert "short.csv" in line and f"{usable:.3g} s of usable data" in line
    missing = re.search(r"\(([0-9.]+) s missing at a 2\.5 Hz filter, whatever the hold-out fraction\)", line)
    assert missing is not None
    # the library integrates the digital filter's |H|^4, 6e-5 above the analog closed form: 1.3e-4 s here
    assert abs(float(missing.group(1)) - (need_tr + need_ho - usable)) <= 3e-4


def test_short_log_moves_the_split_when_that_suffices(
    tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A log whose 30 % hold-out is too short, but whose usable time covers both parts, is split where both fit.

    690 samples at 5 ms: at 30 % the split is at interval 482 of 689, (689 - 482 - 2 * 60) * 5 ms = 0.435 s
    held out < 0.446 s; the usable (689 - 4 * 60) * 5 ms = 2.245 s covers 1.782 + 0.446 s, so the split
    moves and both parts meet the rule.
    """
    from furuta_pin.identify.regression import RegressionConfig
    from furuta_pin.identify.segments import single_split

    need_tr, need_ho, e = _rule_seconds()
    assert (689 - 482 - 2 * e) * 0.005 < need_ho <= (689 - 4 * e) * 0.005 - need_tr
    cfg = RegressionConfig()
    adapted, split = single_split("x", cfg, 0.005, 689, 8)
    assert (split - 2 * e) * 0.005 >= need_tr - 0.0025
    assert (689 - split - 2 * e) * 0.005 >= need_ho - 0.0025
    assert adapted.holdout > cfg.holdout
    header, rows = _table(good_csv)
    assert main([str(_write(tmp_path / "ok.csv", header, rows[:690])), "--no-sim"]) == 0


def test_pooled_logs_never_filter_across_a_boundary(tmp_path: Path, good_csv: Path) -> None:
    """Two logs pooled: the filter acts on each segment's intervals alone and no kept interval spans the boundary.

    Reference: scipy's sosfiltfilt on the running sum of each segment's intervals separately, differenced,
    edges dropped (the filter of :meth:`~furuta_pin.identify.regression.Prepared.filter_piece`), each
    segment's first and last ``settle_intervals`` intervals weighted out (``Prepared.settled``).
    """
    from scipy import signal

    from furuta_pin.identify.segments import SegmentedPrepared, pool_logs, prepare_segments

    header, rows = _table(good_csv)
    a = read_log(_write(tmp_path / "a.csv", header, rows[:800]))
    b = read_log(_write(tmp_path / "b.csv", header, rows[800:1600]))
    pooled = pool_logs([a, b, a])
    model = load_model("hernandez_guzman")
    reg = MomentumRegressor(model)
    prep = prepare_segments(pooled, reg, RegressionConfig(), 8)
    assert isinstance(prep, SegmentedPrepared) and prep.holdout_pieces == 1
    boundaries = {799, 1599}  # the intervals from the last sample of a segment to the first of the next
    assert not boundaries & set(prep.kept("train").tolist()) and not boundaries & set(
        prep.kept("holdout").tolist()
    )
    x = np.random.default_rng(0).normal(size=(pooled.n - 1, 2))
    e = int(round(RegressionConfig().edge_seconds() / pooled.ts))

    from furuta_pin.identify.regression import settle_intervals

    s_end = settle_intervals(RegressionConfig(), pooled.ts)

    def piece(seg: np.ndarray) -> np.ndarray:
        seg = seg.copy()
        seg[:s_end] = seg[-s_end:] = 0.0  # each recording's unsettled ends
        total = np.vstack((np.zeros((1, 2)), np.cumsum(seg, axis=0)))
        return np.diff(signal.sosfiltfilt(prep.sos, total, axis=0), axis=0)[e:-e]

    ref = np.concatenate([piece(x[s:t]) for s, t in ((0, 799), (800, 1599))])
    np.testing.assert_allclose(prep.filtered(x, "train"), ref, rtol=1e-12, atol=1e-12)


def test_segment_column_is_pooling(
    tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A 'segment' column pools exactly as separate files; a segment shorter than the settling is listed, left out.

    The listing is in the report's ``segments.left_out`` and in the summary.
    """
    header, rows = _table(good_csv)
    pieces = [rows[:700], rows[700:1400], rows[1400:1480], rows[:700]]
    files = [_write(tmp_path / f"p{i}.csv", header, p) for i, p in enumerate(pieces)]
    seg_rows = [[*r, str(i)] for i, p in enumerate(pieces) for r in p]
    one = _write(tmp_path / "seg.csv", [*header, "segment"], seg_rows)
    ra, rb = tmp_path / "a.json", tmp_path / "b.json"
    assert main([*map(str, files), "--no-sim", "--report", str(ra)]) == 0
    text = capsys.readouterr().out
    assert main([str(one), "--no-sim", "--report", str(rb)]) == 0
    ja, jb = json.loads(ra.read_text()), json.loads(rb.read_text())
    assert ja["error_after"] == jb["error_after"] and ja["segments"] == jb["segments"]
    (lo,) = ja["segments"]["left_out"]
    assert lo["segment"] == 2 and lo["samples"] == 80
    assert "left out segment 2: 0.4 s" in text


def test_diverged_windows_counted_not_fatal(tmp_path: Path, good_csv: Path) -> None:
    """A command 1e4 times too large in the last 2 of 4 held-out windows: they are counted; the rest are scored."""
    header, rows = _table(good_csv)
    tau = _column(header, rows, "tau")
    n, split, length = len(rows), int(round(len(rows) * 0.5)), 200  # 0.5 hold-out, 1 s windows at 5 ms
    windows = (n - split) // length
    tau[split + 2 * length :] *= 1e4
    wrong = _write(tmp_path / "wrong.csv", header, _set_column(header, rows, "tau", tau))
    out = tmp_path / "w.json"
    argv = [str(wrong), "--rig", "hernandez_guzman", "--holdout", "0.5", "--report", str(out)]
    argv += ["--plots", str(tmp_path / "plots")]
    assert main(argv) == 0
    report = json.loads(out.read_text(encoding="utf-8"))
    for key in ("error_before", "error_refit", "error_after"):
        assert report[key]["sim_windows"] == windows == 4
        assert report[key]["sim_diverged_windows"] == windows - 2
    # the scored windows are the first two, whose command is the log's own: the same RMS as simulating them alone
    rig = get_rig("hernandez_guzman")
    model = load_model(rig)
    prep = prepare(read_log(wrong), MomentumRegressor(model), RegressionConfig(holdout=0.5))
    w = simulate_windows(prep, model, [], split, split + 2 * length)
    assert not w.diverged.any()
    ref = np.sqrt(np.mean((w.simulated - w.logged) ** 2, axis=0))
    assert report["error_before"]["sim_rmse_arm"] == pytest.approx(ref[0], rel=1e-9)
    assert report["error_before"]["sim_rmse_pend"] == pytest.approx(ref[1], rel=1e-9)
    assert (tmp_path / "plots" / "simulation.png").is_file()


def test_degrees_by_jump(tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A hanging pendulum logged in degrees wrapped to [-180, 180) jumps by about 360 at a wrap; the row is named."""
    header, rows = _table(good_csv)
    qp = _column(header, rows, "theta_pend")
    deg = (np.degrees(qp) + 180.0) % 360.0 - 180.0
    k = int(np.flatnonzero(np.abs(np.diff(deg)) > math.pi)[0]) + 2
    assert np.ptp(deg) < 360.0 and abs(deg[k - 1] - deg[k - 2]) > 300.0
    bad = _write(tmp_path / "deg.csv", header, _set_column(header, rows, "theta_pend", deg))
    line = _error_line(capsys, [str(bad)])
    assert "deg.csv" in line and f"'theta_pend' row {k}:" in line and "degrees" in line


def test_degrees_by_range(tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A slow ramp spanning 150 (no jump above pi) is refused because the range exceeds 100."""
    header, rows = _table(good_csv)
    ramp = np.linspace(0.0, 150.0, len(rows))
    bad = _write(tmp_path / "range.csv", header, _set_column(header, rows, "theta_pend", ramp))
    line = _error_line(capsys, [str(bad)])
    assert "range.csv" in line and "'theta_pend' spans 150" in line and "degrees" in line


def test_multi_turn_accepts_a_spinning_arm(tmp_path: Path, good_csv: Path) -> None:
    """An arm that really turns 25 revolutions is refused as degrees, and read as radians with multi_turn."""
    header, rows = _table(good_csv)
    qa = _column(header, rows, "theta_arm") + np.linspace(0.0, 50.0 * math.pi, len(rows))
    assert np.max(np.abs(np.diff(qa))) < math.pi and np.ptp(qa) > 100.0  # unwrapped radians, no jump
    spin = _write(tmp_path / "spin.csv", header, _set_column(header, rows, "theta_arm", qa))
    with pytest.raises(DataError, match=r"'theta_arm' spans 1\d\d\.?\d*; expected radians .*--multi-turn"):
        read_log(spin)
    log = read_log(spin, multi_turn=True)
    assert np.ptp(log.theta_arm) == pytest.approx(np.ptp(qa), rel=1e-9)  # the turns are kept, not wrapped


def test_urdf_not_furuta(tmp_path: Path, good_csv: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A one-joint URDF is refused as not a two-joint Furuta rig, naming the file."""
    urdf = tmp_path / "single.urdf"
    urdf.write_text(
        """<?xml version="1.0"?>
<robot name="single">
  <link name="base"/>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="10"/>
  </joint>
  <link name="arm">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
</robot>
""",
        encoding="utf-8",
    )
    line = _error_line(capsys, [str(good_csv), "--urdf", str(urdf)])
    assert "single.urdf" in line and "joint" in line


def test_unknown_rig(good_csv: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown --rig is refused with the list of valid names."""
    line = _error_line(capsys, [str(good_csv), "--rig", "nonesuch"])
    assert "'nonesuch'" in line and "hernandez_guzman" in line


@pytest.mark.parametrize("value", ["0.9", "abc", "0", "nan"])
def test_bad_holdout(good_csv: Path, capsys: pytest.CaptureFixture[str], value: str) -> None:
    """--holdout outside [0.05, 0.6] or not a number is refused in one line naming the option."""
    line = _error_line(capsys, [str(good_csv), "--holdout", value])
    assert "--holdout" in line and "[0.05, 0.6]" in line and value in line


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A log that does not exist is refused naming the path."""
    line = _error_line(capsys, [str(tmp_path / "absent.csv")])
    assert "absent.csv" in line


@pytest.fixture(scope="module")
def full_run(good_csv: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """One complete CLI run on a copy of the good log with two extra columns, with --report and --plots."""
    out = tmp_path_factory.mktemp("run")
    header, rows = _table(good_csv)
    extra = _write(
        out / "extra.csv",
        [*header, "temperature", "note"],
        [[*r, "21.5", f"s{k}"] for k, r in enumerate(rows)],
    )
    digest = hashlib.sha256(extra.read_bytes()).hexdigest()
    mtime = extra.stat().st_mtime_ns
    status = main(
        [
            str(extra),
            "--rig",
            "hernandez_guzman",
            "--report",
            str(out / "r.json"),
            "--plots",
            str(out / "plots"),
        ]
    )
    return {
        "status": status,
        "dir": out,
        "report": json.loads((out / "r.json").read_text(encoding="utf-8")),
        "unchanged": hashlib.sha256(extra.read_bytes()).hexdigest() == digest
        and extra.stat().st_mtime_ns == mtime,
    }


def test_input_never_modified(full_run: dict[str, object]) -> None:
    """The log's bytes (SHA-256) and modification time are the same after a full run."""
    assert full_run["status"] == 0
    assert full_run["unchanged"] is True


def test_extra_columns_ignored_and_listed(full_run: dict[str, object]) -> None:
    """Extra columns, one of them non-numeric, are ignored and listed in ignored_columns."""
    assert full_run["report"]["ignored_columns"] == ["temperature", "note"]  # type: ignore[index]


def test_report_has_every_documented_field(full_run: dict[str, object]) -> None:
    """The JSON report holds every field of docs/identification.md's report section, with the log's sample count, period and the effect found."""
    report = full_run["report"]
    assert isinstance(report, dict)
    for key in (
        "rig",
        "samples",
        "ts",
        "holdout",
        "nominal_params",
        "fitted_params",
        "effects",
        "error_before",
        "error_after",
        "residual",
        "identifiability",
        "ignored_columns",
    ):
        assert key in report
    assert report["rig"] == "hernandez_guzman"
    assert report["samples"] == int(round(LOG_SECONDS / 0.005)) + 1
    assert report["ts"] == pytest.approx(0.005, rel=1e-9) and report["holdout"] == 0.3
    keys = {"torque_rmse_arm", "torque_rmse_pend", "sim_rmse_arm", "sim_rmse_pend"}
    keys |= {"sim_windows", "sim_diverged_windows"}
    assert set(report["error_before"]) == keys and set(report["error_after"]) == keys
    assert set(report["residual"]) >= {"whiteness_before", "whiteness_after", "unexplained"}
    assert [e["name"] for e in report["effects"]] == ["viscous_arm"]
    effect = report["effects"][0]
    assert set(effect) >= {"name", "params", "improvement"}
    assert effect["params"]["b"] == pytest.approx(VISCOUS_B, rel=0.05)
    assert effect["improvement"] > 0
    # the improvement is the fall of R = hypot(torque_rmse_arm, torque_rmse_pend) from the rigid model the
    # selection started from: the refitted one, or the URDF's when the refit is rejected (this log's URDF is exact)
    start = "error_refit" if report["inertia_refit"]["accepted"] else "error_before"
    r_start = math.hypot(report[start]["torque_rmse_arm"], report[start]["torque_rmse_pend"])
    r_after = math.hypot(report["error_after"]["torque_rmse_arm"], report["error_after"]["torque_rmse_pend"])
    assert effect["improvement"] == pytest.approx(r_start - r_after, rel=0.05)
    assert all({"combination", "resolution"} <= set(i) for i in report["identifiability"])


def test_plots_written(full_run: dict[str, object]) -> None:
    """--plots writes the four figures (residual vs time, vs arm velocity, vs features, simulated angles) as PNG."""
    plots = Path(full_run["dir"]) / "plots"  # type: ignore[arg-type]
    names = ("residual_time.png", "residual_velocity.png", "residual_features.png", "simulation.png")
    digests = set()
    for name in names:
        data = (plots / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
        digests.add(hashlib.sha256(data).hexdigest())
    assert len(digests) == 4


def test_summary_printed(good_csv: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The printed summary names the effect found with its parameter and says whether anything remains."""
    assert main([str(good_csv), "--no-sim"]) == 0
    out = capsys.readouterr().out
    assert "viscous_arm: b = " in out and "nothing detectable remains unexplained" in out
