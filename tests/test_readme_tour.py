"""The README's identification tour runs as written: every command exits 0 and does what the text says."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA_CANDIDATES = (ROOT.parent / "shared" / "data", ROOT.parent.parent / "shared" / "data")
SHARED = "../shared/data"


def _commands() -> list[list[str]]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("<!-- tour-commands -->", 1)[1].split("<!-- /tour-commands -->", 1)[0]
    lines = [ln.strip() for ln in block.splitlines() if ln.strip().startswith("python -m ")]
    return [shlex.split(ln) for ln in lines]


def _main(module: str):  # noqa: ANN202 - a CLI main
    if module == "furuta_pin.identify":
        from furuta_pin.identify.__main__ import main
    elif module == "furuta_pin.sim":
        from furuta_pin.sim.__main__ import main
    elif module == "furuta_pin.io":
        from furuta_pin.io.__main__ import main
    else:
        raise AssertionError(f"the tour runs an unexpected module {module}")
    return main


def test_tour_runs_as_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each tour command exits 0 in a fresh folder; the saved model is simulated; the pooled QUBE run identifies.

    The QUBE commands read ``../shared/data``; without it they are skipped (the rest still runs).
    """
    data = next((d for d in DATA_CANDIDATES if d.is_dir()), None)
    monkeypatch.chdir(tmp_path)
    ran = []
    for argv in _commands():
        assert argv[:2] == ["python", "-m"]
        args = argv[3:]
        if any(SHARED in a for a in args):
            if data is None:
                continue
            args = [a.replace(SHARED, os.fspath(data)) for a in args]
        if (
            args[0] != "convert"
            and any(a.startswith("traj_") for a in args)
            and not Path("traj_000.csv").exists()
        ):
            continue
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            rc = _main(argv[2])(args)
        assert rc == 0, (argv, out.getvalue())
        ran.append((argv, out.getvalue()))
    assert len(ran) >= 4
    assert Path("synth_model/model.urdf").is_file() and Path("synth_model/effects.json").is_file()
    report = json.loads(Path("synth.json").read_text())
    assert report["residual"]["unexplained"] and report["residual"]["traced"][0]["family"] == "arm_angle"
    assert "wrote report: synth.json" in ran[1][1]
    candidate = ran[2][1]
    assert "candidate candidate[arm: sin(24*theta_arm + 0.3)]: selected" in candidate
    if data is not None:
        assert "pooled 3 segments" in ran[-1][1]
