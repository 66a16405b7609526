"""Bad command lines, table-driven: every command exits 2 with one ``error:`` line and leaves its inputs intact.

Each row is a command line a user could type by mistake (a FIFO or a device as the
input, an output onto the input, a number out of range, two options that contradict
each other, a run larger than its budget...). Each is run in-process through the
command's ``main(argv)``; the test checks the exit status 2, exactly one line on
stderr starting with ``error:`` and containing the expected words, no traceback, and
that the SHA-256 of every input file is unchanged.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
from hostile_inputs import hashes, inputs_with_scratch

MAINS = {
    "sim": "furuta_pin.sim.__main__",
    "design": "furuta_pin.design.__main__",
    "identify": "furuta_pin.identify.__main__",
    "io": "furuta_pin.io.__main__",
    "friction": "furuta_pin.friction.__main__",
    "viz": "furuta_pin.viz.cli",
    "description": "furuta_pin.description.__main__",
}

# (command, argv with {name} placeholders of hostile_inputs.build_inputs, words of the error line)
CASES: list[tuple[str, str, str]] = [
    # sim
    ("sim", "--seed -1 --out {out}", "--seed must be"),
    ("sim", "--ts 1e9 --duration 1 --out {out}", "--max-steps"),
    ("sim", "--substep 1e-12 --out {out}", "1e+10 substeps"),
    ("sim", "--duration 1e9 --out {out}", "--max-steps"),
    ("sim", "--delay 100000000 --out {out}", "longer than the run"),
    ("sim", "--fps 1e9 --html {out}/v.html --out {out}", "--max-frames"),
    ("sim", "--json --list", "--json conflicts with --list"),
    (
        "sim",
        "--rig acosta --compensate --no-friction --out {out}",
        "--compensate conflicts with --no-friction",
    ),
    ("sim", "--x0 1e300,0,0,0 --out {out}", "--x0 angles must be within"),
    ("sim", "--x0 1,2,3 --out {out}", "4 comma-separated"),
    ("sim", "--rig {fifo} --ts 0.01 --out {out}", "FIFO"),
    ("sim", "--rig /dev/zero --ts 0.01 --out {out}", "device"),
    ("sim", "--rig {urdf} --ts 0.01 --html {urdf} --out {out}", "is the input file"),
    ("sim", "--out {urdf}", "not a directory"),
    ("sim", "--duration nan --out {out}", "--duration must be"),
    ("sim", "--saturation -1 --out {out}", "--saturation must be"),
    ("sim", "--max-bytes 0 --out {out}", "--max-bytes must be"),
    ("sim", "--rig {urdf} --ts 0.01 --max-bytes 10 --out {out}", "--max-bytes"),
    # design
    ("design", "--method lqr --poles -1,-2,-3,-4", "--method lqr conflicts with --poles"),
    ("design", "--method place --Q 1,1,1,1 --poles -1,-2,-3,-4", "--method place conflicts with --Q"),
    ("design", "--method lqr --flat 1,2,3,4", "--method lqr conflicts with --flat"),
    ("design", "--method flat --R 1 --flat 1,2,3,4", "--method flat conflicts with --R"),
    ("design", "--rig {fifo}", "FIFO"),
    ("design", "--rig /dev/zero", "device"),
    ("design", "--rig {dir}", "directory"),
    ("design", "--method lqrd --ts nan", "--ts must be"),
    ("design", "--method lqrd --ts inf", "--ts must be"),
    ("design", "--Q nan,1,1,1", "--Q must be"),
    ("design", "--method nope", "method must be one of"),
    ("design", "--bogus", "unrecognized arguments"),
    # identify
    ("identify", "{log} --report {log}", "is the input file"),
    ("identify", "{log} --report {log_symlink}", "is the input file"),
    ("identify", "{log_symlink} --report {log}", "is the input file"),
    ("identify", "{fifo}", "FIFO"),
    ("identify", "/dev/zero", "device"),
    ("identify", "{dir}", "directory"),
    ("identify", "{log} --plots {log}", "not a directory"),
    ("identify", "{log} --report /nonexistent/r.json", "does not exist"),
    ("identify", "{log} --report {dir}", "is a directory"),
    ("identify", "{log} --holdout 2", "--holdout"),
    ("identify", "{log} --cutoff -1", "--cutoff"),
    ("identify", "{log} --max-bytes 10", "--max-bytes"),
    ("identify", "{log} --urdf {fifo}", "FIFO"),
    ("identify", "{log} --urdf {urdf} --rig acosta", "not allowed with"),
    ("identify", "{log_1e300}", "beyond 1e+100"),
    ("identify", "{long_cell}", "longer than 131072"),
    ("identify", "{not_utf8}", "not UTF-8"),
    # io
    ("io", "convert {tdms} --format qube_tdms --rig qube_servo2 --out {tdms}", "is the input file"),
    ("io", "convert {tdms} --format qube_tdms --rig qube_servo2 --out {tdms_symlink}", "is the input file"),
    ("io", "convert {tdms} --format qube_tdms --rig qube_servo2 --dt 1e-9 --out {out}/c.csv", "--max-rows"),
    ("io", "convert {tdms} --format qube_tdms --rig qube_servo2 --dt 1e9 --out {out}/c.csv", "smaller step"),
    ("io", "convert {tdms} --format qube_tdms --rig qube_servo2 --dt nan --out {out}/c.csv", "--dt"),
    ("io", "convert {fifo} --format ntnu_csv --rig qube_servo2 --out {out}/c.csv", "FIFO"),
    ("io", "convert /dev/zero --format ntnu_csv --rig qube_servo2 --out {out}/c.csv", "device"),
    (
        "io",
        "convert {tdms} --format qube_tdms --keep-signs --flip-arm --out {out}/c.csv",
        "--keep-signs conflicts",
    ),
    ("io", "convert {ntnu} --format ntnu_csv --group g --out {out}/c.csv", "--group conflicts with --format"),
    ("io", "convert {ntnu} --format ntnu_csv --rig qube_servo2 --out /nonexistent/c.csv", "does not exist"),
    ("io", "convert {ntnu} --format ntnu_csv --rig qube_servo2 --out {dir}", "is a directory"),
    ("io", "convert {ntnu_header_only} --format ntnu_csv --rig qube_servo2 --out {out}/c.csv", "at least 2"),
    ("io", "convert {long_cell} --format ntnu_csv --rig qube_servo2 --out {out}/c.csv", "longer than 131072"),
    (
        "io",
        "convert {ntnu} --format ntnu_csv --rig qube_servo2 --max-bytes 10 --out {out}/c.csv",
        "--max-bytes",
    ),
    ("io", "convert {tdms_text} --format qube_tdms --rig qube_servo2 --out {out}/c.csv", "expected numbers"),
    ("io", "convert {not_utf8} --format ntnu_csv --rig qube_servo2 --out {out}/c.csv", "not UTF-8"),
    ("io", "convert {ntnu} --format nope --out {out}/c.csv", "unknown format"),
    # friction
    ("friction", "simulate square --out /nonexistent/o.csv", "does not exist"),
    ("friction", "simulate square --out {dir}", "is a directory"),
    ("friction", "simulate square --out {out}/o.csv --inertia 0", "--inertia must be"),
    ("friction", "simulate square --out {out}/o.csv --duration 1e9", "--max-steps"),
    ("friction", "simulate square --out {out}/o.csv --duration inf", "--duration must be"),
    ("friction", "simulate square --out {arm}.d/o.csv", "does not exist"),
    ("friction", "identify {fifo} --step 1", "FIFO"),
    ("friction", "identify /dev/zero --step 1", "device"),
    ("friction", "identify {arm_reversed} --step 2", "time does not increase"),
    ("friction", "identify {arm} --step 1 --v-min -1", "--v-min must be"),
    ("friction", "identify {arm_1e300} --step 1", "beyond 1e+100"),
    ("friction", "identify {arm} --step 1 --zeta 0.3", "--zeta conflicts with --step 1"),
    (
        "friction",
        "identify {arm} --step 4 --tau-s 1 --inertia 1 --zeta 0.3 --step-log {arm}",
        "--zeta conflicts",
    ),
    ("friction", "identify {long_cell} --step 1", "longer than 131072"),
    ("friction", "identify {arm} --step 1 --max-bytes 10", "--max-bytes"),
    ("friction", "identify {arm} --step 5", "invalid choice"),
    # viz
    ("viz", "replay {sim} --html {sim}", "is the input file"),
    ("viz", "replay {sim} --html {sim_hardlink}", "is the input file"),
    ("viz", "replay {sim_symlink} --html {sim}", "is the input file"),
    ("viz", "plot {sim} --out {sim}", "is the input file"),
    ("viz", "plot {fifo}", "FIFO"),
    ("viz", "replay /dev/zero --html {out}/o.html", "device"),
    ("viz", "replay {sim} --fps 1e9 --html {out}/o.html", "--max-frames"),
    ("viz", "replay {sim}", "give --html"),
    ("viz", "replay {sim} --html /nonexistent/o.html", "does not exist"),
    ("viz", "replay {sim} --html {dir}", "is a directory"),
    ("viz", "plot {sim} --max-bytes 10", "--max-bytes"),
    ("viz", "replay {sim} --html {out}/o.html --speed -1", "--speed"),
    ("viz", "plot {long_cell}", "longer than 131072"),
    ("viz", "plot {dir}", "directory"),
    # description
    ("description", "--rig nope", "unknown rig"),
    ("description", "--write-presets /nonexistent", "not an existing directory"),
    ("description", "--write-presets {urdf}", "not an existing directory"),
    ("description", "--rig acosta --write-presets {out}", "--rig conflicts with --write-presets"),
    ("description", "--bogus", "unrecognized arguments"),
    ("description", "--write-presets {clash}", "is a directory"),
    ("description", "--write-presets {fifo_dir}", "not a regular file"),
    ("description", "--rig", "expected one argument"),
    ("description", "extra", "unrecognized arguments"),
    ("description", "--rig ''", "unknown rig"),
]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The input files, a scratch output folder, and two folders whose preset names are taken."""
    root = tmp_path_factory.mktemp("hostile")
    paths = inputs_with_scratch(root)
    clash = root / "clash"
    (clash / "acosta.urdf").mkdir(parents=True)
    paths["clash"] = clash
    fifo_dir = root / "fifo_dir"
    fifo_dir.mkdir()
    import os

    os.mkfifo(fifo_dir / "kasahara.urdf")
    paths["fifo_dir"] = fifo_dir
    return paths


def _argv(template: str, paths: dict[str, Path]) -> list[str]:
    import shlex

    return [tok.format(**{k: str(v) for k, v in paths.items()}) for tok in shlex.split(template)]


def test_each_command_has_ten_bad_lines():
    """The table holds at least 10 bad command lines for each of the seven commands."""
    counts = {cmd: sum(1 for c, _, _ in CASES if c == cmd) for cmd in MAINS}
    assert min(counts.values()) >= 10, counts


@pytest.mark.parametrize(("command", "template", "words"), CASES, ids=[f"{c}: {t}" for c, t, _ in CASES])
def test_bad_command_line(inputs, capsys, command, template, words):
    """Exit 2, one stderr line ``error: ...`` with the expected words, no traceback, inputs unchanged."""
    before = hashes(inputs["urdf"].parent)
    main = importlib.import_module(MAINS[command]).main
    rc = main(_argv(template, inputs))
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert rc == 2, captured.err
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    assert words in lines[0], lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert hashes(inputs["urdf"].parent) == before
