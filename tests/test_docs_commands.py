"""Every command written in README.md and docs/*.md is run by the suite, so none can break unseen.

The commands are extracted from the documents themselves: each line of a fenced block
that starts with ``python``, ``$ python`` or ``pip``, and each inline code span that
starts with ``python -m furuta_pin``, ``python bench/``, ``python scripts/`` or
``pip``. Each one is then

* **run** in-process through its module's ``main(argv)``, in a fresh folder holding
  small inputs the test provides (a 6 s synthetic log for ``LOG.csv``, a TDMS file for
  ``SRC``, a URDF...; :data:`PLACEHOLDERS`), with short runs: the simulator gets
  ``--duration 0.3`` unless the command sets one, and a live view a 0.5 s
  ``--meshcat-timeout``; it must exit 0, or, for a ``$ command`` example whose next line
  shows an ``error: ...``, exit 2 with exactly that line on stderr;
* or, for a synopsis (``[...]``, ``{a,b}``, ``a | b``), **checked**: the command and
  subcommand exist, and each ``--flag`` and each listed choice appears in its ``--help``;
* or run with the smaller arguments of :data:`SMALLER` (the benchmarks);
* or, inside a ``<!-- name -->`` block that another test runs as a sequence, found in that
  test (:data:`COVERED_ELSEWHERE`);
* or left out for the reason written in :data:`NOT_RUN` (installing, the suite itself,
  scripts that read the shared real data or take minutes).

A command found in the documents that none of these covers fails the test that
lists them, so a new command must come with a way to run it here.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import io
import re
import shlex
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

MODULES = {
    "furuta_pin.sim": "furuta_pin.sim.__main__",
    "furuta_pin.design": "furuta_pin.design.__main__",
    "furuta_pin.identify": "furuta_pin.identify.__main__",
    "furuta_pin.io": "furuta_pin.io.__main__",
    "furuta_pin.friction": "furuta_pin.friction.__main__",
    "furuta_pin.viz": "furuta_pin.viz.cli",
    "furuta_pin.description": "furuta_pin.description.__main__",
    "furuta_pin.sweep": "furuta_pin.sweep.__main__",
}
# A bare module name in prose ("the importer, python -m furuta_pin.io") names the command;
# the ones that need arguments are run with --help.
NEEDS_ARGUMENTS = {
    ("furuta_pin.identify",),
    ("furuta_pin.io",),
    ("furuta_pin.io", "convert"),
    ("furuta_pin.friction",),
    ("furuta_pin.viz",),
}

# Placeholders of the documents -> the test's input (per command module when they differ).
PLACEHOLDERS = {
    "LOG.csv": {
        "furuta_pin.identify": "measured.csv",
        "furuta_pin.friction": "arm.csv",
        "furuta_pin.io": "LOG.csv",
    },
    "SRC": {"*": "src.tdms"},
    "NAME": {"*": "hernandez_guzman"},
    "N": {"*": "1"},
    "ntnu_log369.csv": {"*": "measured.csv"},
    "bldc_hardware_step_response_0575.csv": {"*": "measured.csv"},
    "bldc_macstepien.urdf": {"*": "rig.urdf"},
    "DIR": {"*": "model"},  # a model folder saved by identify --save-model (made by the fixture)
    "LOG2": {"*": "measured.csv"},
    "R.json": {"*": "report.json"},
}
# Blocks that another test runs as a sequence (each command reads what the one before wrote).
COVERED_ELSEWHERE = {"tour-commands": "tests/test_readme_tour.py"}

NOT_RUN = {
    "python bench/nmpc.py": "solves an optimal-control problem at every sample of 1.5 s runs (minutes); the"
    " controller it times runs in tests/test_nmpc.py",
    "python scripts/compare_swingups.py": "the swing-up comparison over the presets and grids of starts (minutes)",
    "pip install": "installs the package; CI's first step (.ci/run) runs exactly this",
    "python -m pytest": "the suite itself",
    "python scripts/identify_real_logs.py": "reads ../shared/data (absent in CI, never committed) and takes minutes",
    "python scripts/reproduce_simulation.py": "reproduces the simulation chapter's sweeps and figures (minutes)",
    "python bench/identify.py --table": "every synthetic identification case of the tests, timed (minutes)",
    "python bench/identify.py --seeds": "the friction cases over several excitation seeds (minutes)",
    "python bench/identify.py": "two timed identifications; 88 s even at its smallest lengths (8 s, 9 s) on 2 busy"
    " cores; the pipeline it times runs here through python -m furuta_pin.identify LOG.csv",
    "python scripts/reproduce_friction.py": "the limit-cycle simulations; 88 s even at its shortest --duration (21 s)",
    "python bench/compile.py": "compiles every kernel into an empty numba cache, in fresh processes (about a minute"
    " per scenario on 2 busy cores); the kernels it compiles run in tests/test_engines.py",
}
# The benchmarks, with the same code path on tiny sizes (their figures are not checked here).
SMALLER = {
    "python bench/dynamics.py": ["--quick", "--number", "20", "--repeat", "1", "--batch", "10"],
    "python bench/single.py": ["--duration", "0.05", "--repeat", "1", "--no-scipy"],
    "python bench/batch.py": ["--states", "4", "--duration", "0.05", "--repeat", "1"],
    "python bench/urdf_family_catch.py": ["--seeds", "2"],
    "python bench/controllers_everyrig.py": [
        "--controllers",
        "smooth,lqr",
        "--rigs",
        "kasahara",
        "--duration",
        "1",
    ],
    "python bench/floor.py": ["--seeds", "0", "--draws", "1"],
    "python bench/import_time.py": ["--repeat", "1"],
}
SIM_DURATION = "0.3"  # [s]


@dataclass(frozen=True)
class Command:
    """A command as written in a document, and the ``<!-- name -->`` block it stands in (if any)."""

    text: str
    where: str
    block: str | None = None
    error: str | None = None  # the refusal a ``$ command`` example shows on its next line


def _clean(text: str) -> str:
    text = re.sub(r"\s+#\s.*$", "", text.strip())  # a trailing comment
    return " ".join(text.removeprefix("$ ").split())


def extract() -> list[Command]:
    """Every command of README.md and docs/*.md, in document order, without repeats."""
    found: dict[str, Command] = {}
    for doc in DOCS:
        lines = doc.read_text(encoding="utf-8").splitlines()
        fenced = False
        last: str | None = None
        block: str | None = None
        for i, line in enumerate(lines, start=1):
            marker = re.match(r"^<!-- (/?)([\w-]+) -->$", line.strip())
            if marker:
                block = None if marker.group(1) else marker.group(2)
                continue
            if line.lstrip().startswith("```"):
                fenced, last = not fenced, None
                continue
            if not fenced:
                continue
            stripped = line.strip()
            if re.match(r"^(\$ )?(python|pip) ", stripped):
                last = _clean(stripped)
                shown = lines[i].strip() if i < len(lines) and stripped.startswith("$ ") else ""
                error = shown if shown.startswith("error:") else None
                found.setdefault(last, Command(last, f"{doc.name}:{i}", block, error))
            elif last is not None and line[:1].isspace() and stripped.startswith("["):
                merged = f"{last} {_clean(stripped)}"  # a synopsis continued on the next line
                cmd = found.pop(last)
                found[merged] = Command(merged, cmd.where, cmd.block)
                last = merged
            else:
                last = None
        text = doc.read_text(encoding="utf-8")
        for m in re.finditer(r"`((?:python -m furuta_pin|python bench/|python scripts/|pip )[^`]*)`", text):
            cmd = _clean(m.group(1))
            line_no = text.count("\n", 0, m.start()) + 1
            found.setdefault(cmd, Command(cmd, f"{doc.name}:{line_no}"))
    return list(found.values())


def _block_of(text: str) -> str | None:
    for c in COMMANDS_RAW:
        if c.text == text:
            return c.block
    return None


COMMANDS_RAW = COMMANDS = extract()


def _kind(cmd: str) -> str:
    if _block_of(cmd) in COVERED_ELSEWHERE:
        return "covered"
    if any(cmd.startswith(p) for p in NOT_RUN):
        return "not run"
    if any(cmd.split(" ")[:2] == p.split(" ") for p in SMALLER):
        return "smaller"
    if any(ch in cmd for ch in "[{|") or "..." in cmd:
        return "synopsis"
    if cmd.startswith("python -m furuta_pin."):
        return "run"
    return "unknown"


@pytest.fixture(scope="module")
def sources(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The inputs the documented commands read: a synthetic measured log, an arm log, a TDMS, a URDF, a run."""
    from hostile_inputs import build_inputs

    from furuta_pin.friction.__main__ import main as friction
    from furuta_pin.identify.data import write_log
    from furuta_pin.identify.synthetic import SyntheticSpec, generate
    from furuta_pin.sim.__main__ import main as sim

    folder = tmp_path_factory.mktemp("doc_sources")
    made = build_inputs(folder / "hostile")
    shutil.copy(made["tdms"], folder / "src.tdms")
    shutil.copy(made["urdf"], folder / "rig.urdf")
    write_log(generate(SyntheticSpec(duration=6.0, seed=1)), folder / "measured.csv")
    with contextlib.redirect_stdout(io.StringIO()):
        assert friction(["simulate", "square", "--out", str(folder / "arm.csv"), "--duration", "4"]) == 0
        assert sim(["--duration", SIM_DURATION, "--out", str(folder / "furuta_out")]) == 0
        identify = importlib.import_module(MODULES["furuta_pin.identify"]).main
        if "--save-model" in _help("furuta_pin.identify", None):  # the model folder of DIR
            assert (
                identify([str(folder / "measured.csv"), "--save-model", str(folder / "model"), "--no-sim"])
                == 0
            )
    shutil.rmtree(folder / "hostile")
    shutil.copytree(ROOT / "urdf", folder / "urdf")
    return folder


def _argv(cmd: str) -> tuple[str, list[str]]:
    """The module and arguments of a ``python -m furuta_pin.X ...`` command, placeholders substituted."""
    tokens = shlex.split(cmd)
    module = tokens[2]
    args = [
        PLACEHOLDERS[t].get(module, PLACEHOLDERS[t].get("*", t)) if t in PLACEHOLDERS else t
        for t in tokens[3:]
    ]
    if (module, *args) in NEEDS_ARGUMENTS:
        args = [*args, "--help"]
    if module == "furuta_pin.sim" and "--list" not in args:
        if "--duration" not in args:
            args += ["--duration", SIM_DURATION]
        if "--meshcat" in args:
            args += ["--meshcat-timeout", "0.5", "--speed", "20"]
    return module, args


def test_every_documented_command_is_covered():
    """Each documented command is run, checked as a synopsis, run smaller, run by another test, or left out."""
    assert len(COMMANDS) >= 20  # the extraction finds the documents' commands
    unknown = [f"{c.where}: {c.text}" for c in COMMANDS if _kind(c.text) == "unknown"]
    assert not unknown, "documented commands this test cannot run: " + "; ".join(unknown)


def _ids(kind: str) -> list[Command]:
    return [c for c in COMMANDS if _kind(c.text) == kind]


@pytest.mark.parametrize("command", _ids("run"), ids=lambda c: c.text)
def test_documented_command_runs(command, sources, tmp_path, monkeypatch, capsys):
    """The command exits 0 on the test's small inputs (run in-process in a fresh folder)."""
    work = tmp_path / "work"
    shutil.copytree(sources, work)
    monkeypatch.chdir(work)
    module, args = _argv(command.text)
    main = importlib.import_module(MODULES[module]).main
    rc = main(args)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    if command.error is not None:  # an example of a refusal: exit 2 with the very line the document shows
        assert rc == 2 and cap.err.strip() == command.error, f"{command.where}: {cap.err}"
        return
    assert rc == 0, f"{command.where}: {command.text} -> {args}: exit {rc}\n{cap.err[-2000:]}"


def _help(module: str, sub: str | None) -> str:
    main = importlib.import_module(MODULES[module]).main
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        try:
            rc = main([sub, "--help"] if sub else ["--help"])
        except SystemExit as exc:  # a main that lets argparse's --help exit
            rc = int(exc.code or 0)
    assert rc == 0
    return buf.getvalue()


@pytest.mark.parametrize("command", _ids("synopsis"), ids=lambda c: c.text)
def test_documented_synopsis_matches_the_parser(command):
    """Every --flag of a synopsis, and every choice it lists in braces, appears in the command's --help."""
    tokens = command.text.split()
    module = tokens[2]
    sub = tokens[3] if len(tokens) > 3 and tokens[3].isidentifier() and tokens[3].islower() else None
    if module in ("furuta_pin.sim", "furuta_pin.design", "furuta_pin.identify", "furuta_pin.description"):
        sub = None
    text = _help(module, sub)
    flags = set(re.findall(r"--[a-z][a-z0-9-]*", command.text))
    missing = [f for f in flags if f not in text]
    assert not missing, f"{command.where}: {missing} not in the --help of {module} {sub or ''}"
    for group in re.findall(r"\{([^}]*)\}", command.text):
        for choice in (c.strip() for c in group.split(",")):
            if choice and choice != "...":
                assert choice in text, f"{command.where}: choice {choice!r} not in the --help"


def _script_main(relpath: str):  # noqa: ANN202 - the script's main
    path = ROOT / relpath
    spec = importlib.util.spec_from_file_location(f"_doc_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(path.parent))
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(path.parent))
    return mod.main


@pytest.mark.parametrize("command", _ids("smaller"), ids=lambda c: c.text)
def test_documented_benchmark_runs_smaller(command, tmp_path, capsys):
    """A benchmark or script command runs (exit 0) on the tiny sizes of SMALLER; a benchmark writes its JSON."""
    key = " ".join(command.text.split(" ")[:2])
    main = _script_main(key.split(" ")[1])
    out = tmp_path / "bench.json"
    json_flag = key.startswith("python bench/")
    rc = main([*SMALLER[key], *(["--json", str(out)] if json_flag else [])])
    assert rc == 0, capsys.readouterr().err[-2000:]
    assert not json_flag or (out.is_file() and out.stat().st_size > 0)


@pytest.mark.parametrize("block", sorted({c.block for c in _ids("covered")} - {None}))
def test_covered_blocks_are_run_by_their_test(block):
    """A block left to another test is named in that test, which exists (so the block is run there)."""
    test = ROOT / COVERED_ELSEWHERE[block]
    assert test.is_file() and block in test.read_text(encoding="utf-8")


def test_not_run_commands_have_reasons():
    """Each command left out is listed with a reason, and each reason names a command the documents hold."""
    left = _ids("not run")
    assert all(any(c.text.startswith(p) for p in NOT_RUN) for c in left)
    assert all(NOT_RUN[p] for p in NOT_RUN)
    assert {p for p in NOT_RUN if any(p in c.text for c in COMMANDS)} == set(NOT_RUN)
