"""The defects of the hostile-input report, one test each: each failed on the code before the guards.

Inputs destroyed, a documented command that never worked, hangs, memory bombs,
tracebacks, silent substitutions, small things and the live view. The processes that
must be real (a FIFO that would block, ``/dev/zero``, warnings printed at start-up,
log lines before an error) run as subprocesses, started together so that the
interpreter start-ups overlap; everything else calls ``main(argv)`` in-process.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hostile_inputs import LONG_CELL, inputs_with_scratch

from furuta_pin.errors import DataError

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The hostile-input files and a scratch output folder."""
    return inputs_with_scratch(tmp_path_factory.mktemp("defects"))


def _run(capsys: pytest.CaptureFixture[str], module: str, argv: list[object]) -> tuple[int, str, str]:
    import importlib

    rc = importlib.import_module(module).main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _one_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ---------------------------------------------------------------- inputs destroyed
def test_identify_report_onto_the_log_is_refused(inputs, capsys):
    """``identify LOG --report LOG`` (and through a hard link) exits 2 and leaves the log's bytes unchanged."""
    log = inputs["log"]
    before = _sha(log)
    hard = inputs["out"] / "hard_log.csv"
    os.link(log, hard)
    for report in (log, hard):
        rc, _, err = _run(capsys, "furuta_pin.identify.__main__", [log, "--report", report, "--no-sim"])
        assert rc == 2 and "is the input file" in _one_error(err)
    assert _sha(log) == before


def test_io_convert_out_onto_the_source_is_refused(inputs, capsys):
    """``io convert SRC --out SRC`` exits 2 and the TDMS source keeps its bytes."""
    before = _sha(inputs["tdms"])
    argv = [
        "convert",
        inputs["tdms"],
        "--format",
        "qube_tdms",
        "--rig",
        "qube_servo2",
        "--out",
        inputs["tdms"],
    ]
    rc, _, err = _run(capsys, "furuta_pin.io.__main__", argv)
    assert rc == 2 and "is the input file" in _one_error(err)
    assert _sha(inputs["tdms"]) == before


def test_viz_replay_html_onto_the_run_is_refused(inputs, capsys):
    """``viz replay run.csv --html run.csv`` (and via a symlink) exits 2 and the run keeps its bytes."""
    before = _sha(inputs["sim"])
    for html in (inputs["sim"], inputs["sim_symlink"]):
        rc, _, err = _run(capsys, "furuta_pin.viz.cli", ["replay", inputs["sim"], "--html", html])
        assert rc == 2 and "is the input file" in _one_error(err)
    assert _sha(inputs["sim"]) == before


# ---------------------------------------------------------------- the documented command that never worked
def test_viz_plot_draws_the_simulators_figure(inputs, capsys, tmp_path):
    """``viz plot sim.csv --out fig.png`` writes the same figure as ``figures.plot_run`` (equal pixels)."""
    import matplotlib.image as mpimg

    from furuta_pin.description.rig import PRESETS
    from furuta_pin.model.closed_form.hernandez_guzman import TextbookParams
    from furuta_pin.sim.log import read_csv
    from furuta_pin.viz.figures import plot_run

    out = tmp_path / "fig.png"
    rc, stdout, _ = _run(capsys, "furuta_pin.viz.cli", ["plot", inputs["sim"], "--out", out])
    assert rc == 0 and f"wrote {out}" in stdout
    ref = plot_run(
        read_csv(inputs["sim"]),
        tmp_path / "ref.png",
        params=TextbookParams.from_rig(PRESETS["hernandez_guzman"]),
        title="hernandez_guzman / textbook_window",
    )
    a, b = mpimg.imread(out), mpimg.imread(ref)
    assert a.shape == b.shape and a.shape[0] > 100
    assert np.array_equal(a, b)


# ---------------------------------------------------------------- hangs and memory bombs (figures in the message)
@pytest.mark.parametrize(
    ("argv", "figure"),
    [
        (["--ts", "1e9", "--duration", "1"], "1e+12 integration steps (1 samples x 1e+12 substeps)"),
        (["--substep", "1e-12"], "1.5e+13 integration steps (1500 samples x 1e+10 substeps)"),
        (["--duration", "1e9"], "1e+12 integration steps (1e+11 samples x 10 substeps)"),
        (["--fps", "1e9", "--html", "{out}/v.html"], "1.5e+10 frames (15 s x 1e+09 fps)"),
    ],
)
def test_sim_refuses_runs_over_budget_with_the_figure(inputs, capsys, argv, figure):
    """The figure printed is the run's samples x substeps (or frames), computed before any allocation."""
    argv = [a.format(out=inputs["out"]) for a in argv] + ["--out", str(inputs["out"])]
    rc, _, err = _run(capsys, "furuta_pin.sim.__main__", argv)
    line = _one_error(err)
    assert rc == 2 and figure in line and ("--max-steps" in line or "--max-frames" in line)


def test_sim_refuses_a_delay_longer_than_the_run(inputs, capsys):
    """``--delay 1000000000`` (an 8 GB buffer) is refused against the run's 1500 samples."""
    rc, _, err = _run(capsys, "furuta_pin.sim.__main__", ["--delay", "1000000000", "--out", inputs["out"]])
    assert rc == 2 and "longer than the run's 1500 samples" in _one_error(err)


def test_io_and_friction_refuse_oversized_outputs(inputs, capsys):
    """``io convert --dt 1e-9`` and ``friction simulate --duration 1e9`` are refused with their row/step counts."""
    argv = ["convert", inputs["tdms"], "--format", "qube_tdms", "--rig", "qube_servo2", "--dt", "1e-9"]
    rc, _, err = _run(capsys, "furuta_pin.io.__main__", [*argv, "--out", inputs["out"] / "c.csv"])
    span = 0.008 * (400 - 2 - 1)  # TDMS rows after the two dropped, at 8 ms
    assert rc == 2 and f"{math.floor(span / 1e-9 + 1e-9) + 1:.4g} rows" in _one_error(err)
    rc, _, err = _run(
        capsys,
        "furuta_pin.friction.__main__",
        ["simulate", "square", "--out", inputs["out"] / "o.csv", "--duration", "1e9"],
    )
    assert rc == 2 and "1e+13 integration steps (1e+09 s / 0.0001 s)" in _one_error(err)


# ---------------------------------------------------------------- tracebacks on ordinary mistakes
def test_friction_simulate_bad_out_is_one_error_line(inputs, capsys):
    """``friction simulate --out /nonexistent/o.csv`` or ``--out DIR``: exit 2, one line, nothing written."""
    for out, words in (("/nonexistent/o.csv", "does not exist"), (inputs["dir"], "is a directory")):
        rc, _, err = _run(capsys, "furuta_pin.friction.__main__", ["simulate", "square", "--out", out])
        assert rc == 2 and words in _one_error(err)
    assert list(inputs["dir"].iterdir()) == []


def test_description_write_presets_missing_or_read_only(inputs, capsys, monkeypatch, tmp_path):
    """``--write-presets`` onto a missing or a read-only folder: exit 2 with one stderr line, stdout empty."""
    rc, out, err = _run(capsys, "furuta_pin.description.__main__", ["--write-presets", tmp_path / "missing"])
    assert rc == 2 and out == "" and "not an existing directory" in _one_error(err)
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == tmp_path else real_access(p, mode))
    rc, out, err = _run(capsys, "furuta_pin.description.__main__", ["--write-presets", tmp_path])
    assert rc == 2 and out == "" and "not writable" in _one_error(err)
    assert list(tmp_path.iterdir()) == []  # nothing written, the missing folder not created


def test_sim_negative_seed_is_refused(inputs, capsys):
    """``sim --seed -1`` (numpy's ValueError before) is one error line, exit 2."""
    rc, _, err = _run(capsys, "furuta_pin.sim.__main__", ["--seed", "-1", "--out", inputs["out"]])
    assert rc == 2 and "--seed must be a whole number >= 0, got -1" in _one_error(err)


def test_long_cell_in_every_reader_is_a_data_error(inputs):
    """A cell of 131073 characters is a DataError naming the file and 131072 in all five CSV readers."""
    from furuta_pin.friction.__main__ import read_log as read_arm
    from furuta_pin.identify.data import read_log
    from furuta_pin.io.ntnu import read_ntnu
    from furuta_pin.io.options import ConvertOptions
    from furuta_pin.io.plotjuggler import read_plotjuggler
    from furuta_pin.sim.log import read_csv

    path = inputs["long_cell"]
    readers = [
        read_csv,
        read_log,
        read_arm,
        lambda p: read_ntnu(p, ConvertOptions()),
        lambda p: read_plotjuggler(p, ConvertOptions()),
    ]
    for reader in readers:
        with pytest.raises(DataError) as info:
            reader(path)
        assert str(path) in str(info.value) and "longer than 131072 characters" in str(info.value)
    assert len(LONG_CELL) == 131073


def test_ntnu_header_only_and_tdms_text_channels(inputs):
    """An NTNU file with only a header, and a TDMS text channel, are DataErrors naming the file."""
    from furuta_pin.io.ntnu import read_ntnu
    from furuta_pin.io.options import ConvertOptions
    from furuta_pin.io.tdms import read_tdms

    with pytest.raises(DataError, match="0 data row"):
        read_ntnu(inputs["ntnu_header_only"], ConvertOptions())
    with pytest.raises(DataError, match=r"channel 'q1' holds .* values; expected numbers"):
        read_tdms(inputs["tdms_text"], ConvertOptions())


def test_io_dt_1e9_and_friction_duration_inf(inputs, capsys):
    """``io convert --dt 1e9`` leaves one row (refused, not IndexError); ``--duration inf`` is refused."""
    argv = ["convert", inputs["tdms"], "--format", "qube_tdms", "--rig", "qube_servo2", "--dt", "1e9"]
    rc, _, err = _run(capsys, "furuta_pin.io.__main__", [*argv, "--out", inputs["out"] / "c.csv"])
    assert rc == 2 and "leaves 1 row" in _one_error(err)
    argv = ["simulate", "square", "--out", inputs["out"] / "o.csv", "--duration", "inf"]
    rc, _, err = _run(capsys, "furuta_pin.friction.__main__", argv)
    assert rc == 2 and "--duration must be a finite number > 0, got inf" in _one_error(err)


def test_overflow_in_the_friction_law_stops_the_run_with_a_message(inputs, capsys):
    """``sim --rig acosta --x0 0,0,1e6,1e6``: the LuGre law's OverflowError becomes one error line, exit 1."""
    argv = ["--rig", "acosta", "--x0", "0,0,1e6,1e6", "--duration", "0.05", "--out", inputs["out"]]
    rc, _, err = _run(capsys, "furuta_pin.sim.__main__", argv)
    assert rc == 1 and "left the floating-point range" in _one_error(err)


def test_simulator_reports_overflow_as_simulation_error():
    """The simulator turns an overflow in a plant component into SimulationError at the first sample."""
    from furuta_pin.errors import SimulationError
    from furuta_pin.model.dynamics import load_model
    from furuta_pin.sim.simulator import SimConfig, Simulator

    class Zero:
        name, mode = "zero", "zero"

        def reset(self) -> None:
            pass

        def __call__(self, t: float, x: np.ndarray) -> float:
            return 0.0

    sim = Simulator(load_model("hernandez_guzman"), Zero(), SimConfig(ts=0.01, duration=0.1))  # type: ignore[arg-type]

    def overflow(*args: object) -> None:
        raise OverflowError(34, "Numerical result out of range")

    sim._advance = overflow  # type: ignore[method-assign]
    with pytest.raises(SimulationError, match=r"floating-point range .* after t = 0.0000 s"):
        sim.run([0.0, 0.1, 0.0, 0.0])


# ---------------------------------------------------------------- silent substitutions
def test_silent_substitutions_are_refused(inputs, capsys):
    """--inertia 0, a time-reversed log, --v-min -1, tau = 1e300 and --x0 1e300 are refused, each naming the value."""
    cases = [
        ("furuta_pin.friction.__main__", ["simulate", "square", "--out", inputs["out"] / "o.csv", "--inertia", "0"], "--inertia must be a finite number > 0, got 0.0"),
        ("furuta_pin.friction.__main__", ["identify", inputs["arm_reversed"], "--step", "2"], "row 2: time does not increase (0.198 s after 0.199 s)"),
        ("furuta_pin.friction.__main__", ["identify", inputs["arm"], "--step", "1", "--v-min", "-1"], "--v-min must be a finite number > 0, got -1.0"),
        ("furuta_pin.identify.__main__", [inputs["log_1e300"]], "column 'tau' row 8: 1e+300 is beyond 1e+100"),
        ("furuta_pin.friction.__main__", ["identify", inputs["arm_1e300"], "--step", "1"], "column 'tau' row 6: 1e+300 is beyond 1e+100"),
        ("furuta_pin.sim.__main__", ["--x0", "1e300,0,0,0", "--out", inputs["out"]], "--x0 angles must be within +-1e+06 rad, got 1e+300"),
    ]  # fmt: skip
    for module, argv, words in cases:
        rc, _, err = _run(capsys, module, argv)
        assert rc == 2 and words in _one_error(err), (argv, err)


@pytest.mark.parametrize(
    ("module", "argv", "words"),
    [
        ("furuta_pin.sim.__main__", ["--rig", "acosta", "--compensate", "--no-friction"], "--compensate conflicts with --no-friction"),
        ("furuta_pin.sim.__main__", ["--json", "--list"], "--json conflicts with --list"),
        ("furuta_pin.design.__main__", ["--method", "lqr", "--poles", "-1,-2,-3,-4"], "--method lqr conflicts with --poles"),
    ],
)  # fmt: skip
def test_conflicting_options_are_refused(capsys, module, argv, words):
    """Each of the three ignored conflicts of the report is one line naming both options."""
    rc, _, err = _run(capsys, module, argv)
    assert rc == 2 and words in _one_error(err)


# ---------------------------------------------------------------- small things
def test_identify_checks_report_and_plots_before_the_pipeline(inputs, capsys, monkeypatch):
    """A bad --report or --plots is refused before read_log and the pipeline run (both would fail the test)."""
    import furuta_pin.identify.data as data
    import furuta_pin.identify.pipeline as pipeline

    def boom(*args: object, **kwargs: object) -> None:
        raise AssertionError("the pipeline ran before the outputs were checked")

    monkeypatch.setattr(pipeline, "identify", boom)
    monkeypatch.setattr(data, "read_log", boom)
    for extra in (["--report", "/nonexistent/r.json"], ["--plots", str(inputs["log"])]):
        rc, _, err = _run(capsys, "furuta_pin.identify.__main__", [inputs["log"], *extra])
        assert rc == 2 and _one_error(err)


def test_description_errors_go_to_stderr(capsys):
    """An unknown rig prints nothing on stdout and one error line on stderr."""
    rc, out, err = _run(capsys, "furuta_pin.description.__main__", ["--rig", "nope"])
    assert rc == 2 and out == "" and "unknown rig 'nope'" in _one_error(err)


# ---------------------------------------------------------------- real processes, started together
@pytest.fixture(scope="module")
def processes(inputs):
    """Start every subprocess case at once; returns name -> (returncode, stdout, stderr)."""
    py = [sys.executable]
    cases = {
        "identify_fifo": [*py, "-m", "furuta_pin.identify", str(inputs["fifo"])],
        "friction_fifo": [*py, "-m", "furuta_pin.friction", "identify", str(inputs["fifo"]), "--step", "1"],
        "identify_dev_zero": [*py, "-m", "furuta_pin.identify", "/dev/zero"],
        "friction_dev_zero": [*py, "-m", "furuta_pin.friction", "identify", "/dev/zero", "--step", "1"],
        "description": [*py, "-W", "always", "-m", "furuta_pin.description", "--rig", "acosta"],
        "io_out_error": [
            *py, "-m", "furuta_pin.io", "convert", str(inputs["ntnu"]), "--format", "ntnu_csv",
            "--rig", "qube_servo2", "--out", "/nonexistent/c.csv",
        ],
    }  # fmt: skip
    import furuta_pin

    checkout = Path(furuta_pin.__file__).resolve().parent.parent  # the code under test, also in the child
    env = dict(os.environ, PYTHONPATH=str(checkout), MPLBACKEND="Agg")
    procs = {
        # cwd outside any checkout: ``python -m`` puts the cwd first on sys.path
        k: subprocess.Popen(
            v, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=inputs["out"], env=env
        )
        for k, v in cases.items()
    }
    out = {}
    for k, p in procs.items():
        try:
            stdout, stderr = p.communicate(timeout=180)
        except subprocess.TimeoutExpired:  # a hang: report it as such
            p.kill()
            stdout, stderr = p.communicate()
            out[k] = (None, stdout, stderr)
            continue
        out[k] = (p.returncode, stdout, stderr)
    return out


@pytest.mark.parametrize(
    ("name", "words"),
    [
        ("identify_fifo", "is a FIFO"),
        ("friction_fifo", "is a FIFO"),
        ("identify_dev_zero", "is a device"),
        ("friction_dev_zero", "is a device"),
        ("io_out_error", "folder /nonexistent does not exist"),
    ],
)
def test_processes_refuse_fifos_devices_and_bad_outputs_at_once(processes, name, words):
    """No hang on a FIFO or /dev/zero, and no INFO line before an --out error: exit 2, stderr one line."""
    rc, _, err = processes[name]
    assert rc == 2, err
    assert words in _one_error(err) and "Traceback" not in err


def test_description_prints_no_runtime_warning(processes):
    """``python -W always -m furuta_pin.description`` prints the URDF and nothing on stderr (no sys.modules warning)."""
    rc, out, err = processes["description"]
    assert rc == 0 and out.startswith("<?xml") and err == ""


# ---------------------------------------------------------------- the live view stays up
class _View:
    def __init__(self) -> None:
        self.server = None


class _Stdin:
    """A terminal-like stdin backed by a pipe (``select`` works on it)."""

    def __init__(self) -> None:
        self.r, self.w = os.pipe()
        self.file = os.fdopen(self.r)

    def isatty(self) -> bool:
        return True

    def fileno(self) -> int:
        return self.r

    def readline(self) -> str:
        return self.file.readline()


def test_hold_replays_on_enter_and_ends_at_the_timeout():
    """Two lines on stdin replay the run twice; end of input stops reading; the hold ends at its timeout."""
    from furuta_pin.viz.live import hold

    stdin = _Stdin()
    os.write(stdin.w, b"\n\n")
    os.close(stdin.w)
    replays = []
    try:
        why = hold(_View(), lambda: replays.append(1), timeout=0.5, stdin=stdin, poll=0.05)  # type: ignore[arg-type]
    finally:
        stdin.file.close()  # the pipe's read end, so that no file is left for the collector
    assert why == "timeout" and len(replays) == 2


def test_sim_meshcat_stays_up_until_the_timeout(inputs, capsys):
    """``sim --meshcat --meshcat-timeout 1`` says it stays up, holds, closes at the timeout, and stops its server."""
    pytest.importorskip("meshcat")
    argv = [
        "--duration",
        "0.2",
        "--meshcat",
        "--speed",
        "10",
        "--meshcat-timeout",
        "1",
        "--out",
        inputs["out"],
    ]
    rc, out, err = _run(capsys, "furuta_pin.sim.__main__", argv)
    assert rc == 0, err
    assert "meshcat: the view stays up after the run until Ctrl-C or 1 s" in out
    assert "meshcat: run shown; Enter replays it" in out and "meshcat: view closed (timeout)" in out
    port = int(re.search(r"http://127\.0\.0\.1:(\d+)/", out).group(1))  # type: ignore[union-attr]
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0
