"""The benchmark scripts refuse bad input with one ``error:`` line and exit status 2, no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"


@pytest.mark.parametrize(
    ("script", "args", "field"),
    [
        ("dynamics.py", ["--number", "0"], "--number"),
        ("dynamics.py", ["--rig", "nope", "--quick"], "--rig"),
        ("single.py", ["--x0", "1,2"], "--x0"),
        ("single.py", ["--substep", "0.01", "--ts", "0.001"], "--substep"),
        ("batch.py", ["--states", "0"], "--states"),
        ("batch.py", ["--duration", "nan"], "--duration"),
    ],
)
def test_bench_script_bad_input_exits_2_with_one_error_line(script, args, field, tmp_path):
    """A bad option gives exit status 2 and an 'error:' message naming the option, without a traceback."""
    proc = subprocess.run(
        [sys.executable, str(BENCH / script), *args, "--json", str(tmp_path / "out.json")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "error:" in proc.stderr and field in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out.json").exists()
