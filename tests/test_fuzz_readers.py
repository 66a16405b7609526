"""Property-based fuzzing of every log reader: whatever the bytes, only the package's errors escape.

Each reader gets at least 1,000 generated files (hypothesis, derandomised so that the
suite is reproducible): mutations of a valid file of its format (a cell replaced by
a hostile token such as ``nan``, ``1_0``, an unbalanced quote or a 131073-character
cell; rows dropped, duplicated, cut or inserted; the header changed; bytes that are
not UTF-8), random CSV-like text and random bytes. The property: the reader returns,
or raises a :class:`~furuta_pin.errors.FurutaError` (one line naming the file); any
other exception (``IndexError``, ``_csv.Error``, ``UnicodeDecodeError``...) fails.
A reader that returns must return finite numbers only.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from furuta_pin.errors import FurutaError

EXAMPLES = 1000
SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)

TOKENS = [
    "0", "1.5", "-2e-3", "1e308", "1e400", "-1e400", "nan", "NaN", "inf", "-Infinity", "", " ", "abc",
    "1_0", "0x10", "1,5", '"', '""', '"2"', '"a,b"', "#", "# k=v", "\t", "\u221e", "\u00e9", "1e", "--1",
    "9" * 131073, "3" * 70,
]  # fmt: skip


def _table(header: list[str], rows: np.ndarray, comments: str = "") -> list[str]:
    return [*comments.splitlines(), ",".join(header)] + [",".join(f"{v:.8g}" for v in r) for r in rows]


def _seeds() -> dict[str, list[str]]:
    t = 0.01 * np.arange(520)
    measured = np.column_stack([t, 0.3 * np.sin(t), math.pi + 0.05 * np.sin(3 * t), 0.01 * np.sin(2 * t)])
    ts = 0.01 * np.arange(12)
    sim = [
        *["# rig=hernandez_guzman"],
        "t,theta_arm,theta_pend,dtheta_arm,dtheta_pend,tau,tau_cmd,energy,mode",
        *[f"{x:.6f},0,3.1,0,0.1,0.01,0.01,-0.01,swing_up" for x in ts],
    ]
    ta = 0.001 * np.arange(30)
    arm = np.column_stack([ta, 0.5 * ta**2, np.sign(np.sin(40 * ta))])
    tn = 0.001 * np.arange(30)
    ntnu_header = ["time", "motor_angle", "motor_target", "pendulum_angle", "pendulum_target", "rpm", "rpm_target", "voltage", "current"]  # fmt: skip
    ntnu = np.column_stack([tn, 10 * np.sin(tn), 0 * tn, 5 * tn, 0 * tn, 0 * tn, 0 * tn, np.sin(tn), 0 * tn])
    pj_header = [
        "__time", "/effort_control/data.0", "/joint_states/header/stamp",
        "/joint_states/joint0/position", "/joint_states/joint1/position",
        "/joint_states/joint0/velocity", "/joint_states/joint1/velocity",
    ]  # fmt: skip
    pj = []
    for k in range(30):
        if k % 3 == 0:
            pj.append(f"{0.01 * k:.3f},{0.5 * (k % 2)},,,,,")
        else:
            pj.append(f"{0.01 * k:.3f},,{0.01 * k:.3f},{0.1 * k:.3f},{0.02 * k:.3f},0.1,0.2")
    return {
        "measured": _table(["t", "theta_arm", "theta_pend", "tau"], measured),
        "sim": sim,
        "arm": _table(["t", "theta_arm", "tau"], arm, "# experiment=square"),
        "ntnu": _table(ntnu_header, ntnu),
        "plotjuggler": [",".join(pj_header), *pj],
    }


SEEDS = _seeds()


@st.composite
def mutated(draw: st.DrawFn, seed: list[str]) -> bytes:
    """A seed file with a few hostile edits."""
    lines = [line.split(",") for line in seed]
    for _ in range(draw(st.integers(0, 4))):
        op = draw(
            st.sampled_from(["cell", "cell", "cell", "drop", "dup", "insert", "cut", "header", "blank"])
        )
        if not lines:
            lines = [[""]]
        i = draw(st.integers(0, len(lines) - 1))
        if op == "cell":
            row = lines[i] or [""]
            row[draw(st.integers(0, len(row) - 1))] = draw(st.sampled_from(TOKENS))
            lines[i] = row
        elif op == "drop":
            del lines[i]
        elif op == "dup":
            lines.insert(i, list(lines[i]))
        elif op == "insert":
            lines.insert(i, draw(st.lists(st.sampled_from(TOKENS), max_size=10)))
        elif op == "cut":
            lines[i] = lines[i][: draw(st.integers(0, len(lines[i])))]
        elif op == "header":
            lines[0] = draw(st.lists(st.sampled_from([*lines[0], "x", "", "t", "tau"]), max_size=12))
        else:
            lines.insert(i, [])
    raw = "\n".join(",".join(r) for r in lines).encode("utf-8")
    if draw(st.integers(0, 19)) == 0:  # now and then, bytes that are not UTF-8
        k = draw(st.integers(0, len(raw)))
        raw = raw[:k] + b"\xff\xfe\x80" + raw[k:]
    return raw


def inputs_for(seed: list[str]) -> st.SearchStrategy[bytes]:
    """Mutated seeds (mostly), CSV-like text and random bytes."""
    csv_like = st.text(alphabet=st.sampled_from(list(',\n\r0123456789.e-+#" tnaif_x\u00e9')), max_size=400)
    return st.one_of(
        mutated(seed),
        mutated(seed),
        mutated(seed),
        csv_like.map(lambda s: s.encode("utf-8")),
        st.binary(max_size=300),
    )


def _finite_numbers(result: object) -> None:
    """Every float array a reader returns is finite (NaN may only mark a sparse export's empty cell)."""
    values = result.values() if isinstance(result, dict) else vars(result).values()
    for v in values:
        if isinstance(v, np.ndarray) and v.dtype.kind == "f":
            assert np.all(np.isfinite(v)), v


def _fuzz(reader: Callable[[Path], object], folder: Path, seed: list[str], sparse: bool = False) -> int:
    """Run ``reader`` on EXAMPLES generated files; returns how many ran."""
    path = folder / "fuzz.csv"
    count = 0

    @SETTINGS
    @given(inputs_for(seed))
    def run(raw: bytes) -> None:
        nonlocal count
        count += 1
        path.write_bytes(raw)
        try:
            result = reader(path)
        except FurutaError as exc:
            assert "\n" not in str(exc) and str(exc), repr(exc)
            return
        if not sparse:
            _finite_numbers(result)

    run()
    return count


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A scratch folder for the generated files: in memory (``/dev/shm``) when there is one.

    Each example writes and reads a file; on a disk-backed temporary folder the ``open``
    calls dominate the run (milliseconds each on a busy machine), in memory they do not.
    """
    shm = Path("/dev/shm")
    if shm.is_dir() and os.access(shm, os.W_OK):
        path = Path(tempfile.mkdtemp(prefix="furuta_fuzz_", dir=shm))
        yield path
        shutil.rmtree(path, ignore_errors=True)
    else:
        yield tmp_path_factory.mktemp("fuzz")


def test_fuzz_sim_log_reader(folder):
    """``sim.log.read_csv``: >= 1000 generated files, only FurutaError escapes, returned values finite."""
    from furuta_pin.sim.log import read_csv

    def reader(p: Path) -> object:
        log = read_csv(p)
        return {"t": log.t, "x": log.x, "tau": log.tau, "energy": log.energy}

    assert _fuzz(reader, folder, SEEDS["sim"]) >= EXAMPLES


def test_fuzz_measured_log_reader(folder):
    """``identify.data.read_log``: >= 1000 generated files, only FurutaError escapes, returned values finite."""
    from furuta_pin.identify.data import read_log

    assert _fuzz(lambda p: read_log(p).columns(), folder, SEEDS["measured"]) >= EXAMPLES


def test_fuzz_friction_log_reader(folder):
    """``friction`` CLI's ``read_log``: >= 1000 generated files, only FurutaError escapes, values finite."""
    from furuta_pin.friction.__main__ import read_log

    assert _fuzz(read_log, folder, SEEDS["arm"]) >= EXAMPLES


def test_fuzz_ntnu_reader(folder):
    """``io.ntnu.read_ntnu`` (through ``io.table.read_table``): >= 1000 files, only FurutaError escapes."""
    from furuta_pin.io.ntnu import read_ntnu
    from furuta_pin.io.options import ConvertOptions

    def reader(p: Path) -> object:
        raw = read_ntnu(p, ConvertOptions())
        return {"t": raw.t, **raw.channels}

    assert _fuzz(reader, folder, SEEDS["ntnu"]) >= EXAMPLES


def test_fuzz_plotjuggler_reader(folder):
    """``io.plotjuggler.read_plotjuggler``: >= 1000 files, only FurutaError escapes, states finite."""
    from furuta_pin.io.options import ConvertOptions
    from furuta_pin.io.plotjuggler import read_plotjuggler

    def reader(p: Path) -> object:
        raw = read_plotjuggler(p, ConvertOptions(zero_input=True))
        return {"t": raw.t, "theta_arm": raw.channels["theta_arm"], "theta_pend": raw.channels["theta_pend"]}

    assert _fuzz(reader, folder, SEEDS["plotjuggler"]) >= EXAMPLES


@pytest.fixture(scope="module")
def tdms_seed(folder: Path) -> bytes:
    """A valid one-group QUBE TDMS file's bytes."""
    from nptdms import ChannelObject, TdmsWriter

    path = folder / "seed.tdms"
    n = 40
    with TdmsWriter(str(path)) as w:
        w.write_segment(
            [
                ChannelObject("traj_000", k, np.sin(np.arange(n) * (i + 1) * 0.1))
                for i, k in enumerate(("q1", "q2", "u"))
            ]
        )
    return path.read_bytes()


def test_fuzz_tdms_reader(folder, tdms_seed):
    """``io.tdms.read_tdms`` on >= 1000 byte-level mutations of a TDMS file: only FurutaError escapes."""
    from furuta_pin.io.options import ConvertOptions
    from furuta_pin.io.tdms import read_tdms

    path = folder / "fuzz.tdms"
    count = 0

    @st.composite
    def flipped(draw: st.DrawFn) -> bytes:
        raw = bytearray(tdms_seed)
        for _ in range(draw(st.integers(1, 6))):
            op = draw(st.sampled_from(["flip", "cut", "insert"]))
            k = draw(st.integers(0, len(raw) - 1))
            if op == "flip":
                raw[k] = draw(st.integers(0, 255))
            elif op == "cut":
                del raw[k:]
                if not raw:
                    break
            else:
                raw[k:k] = draw(st.binary(min_size=1, max_size=8))
        return bytes(raw)

    @SETTINGS
    @given(st.one_of(flipped(), flipped(), flipped(), st.binary(max_size=200)))
    def run(raw: bytes) -> None:
        nonlocal count
        count += 1
        path.write_bytes(raw)
        try:
            out = read_tdms(path, ConvertOptions())
        except FurutaError as exc:
            assert "\n" not in str(exc) and str(exc), repr(exc)
            return
        _finite_numbers({"t": out.t, **out.channels})

    run()
    assert count >= EXAMPLES
