"""Convert the real rigs' logs and run ``python -m furuta_pin.identify`` on each (docs/identification_real.md).

Usage::

    python scripts/identify_real_logs.py ../shared/data --out /tmp/real_ident [--groups 3] [--only NAME ...]

Every run goes through the two command lines exactly as a user would type them
(``python -m furuta_pin.io convert ...`` then ``python -m furuta_pin.identify ...``);
their printed output, the canonical CSVs, the JSON reports and a summary table
(``summary.md``, ``summary.json``) are written under ``--out``, never into the
repository. The BLDC rig has no preset: its URDF is written to ``--out`` from the
authors' ``pendulum_parameters.yaml`` (read from the data directory at run time).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Run", "main", "runs_for"]


@dataclass(frozen=True)
class Run:
    """One log: its file, the importer's arguments and the model identify is given."""

    name: str
    path: str  # relative to the data directory
    fmt: str
    convert_args: tuple[str, ...] = ()
    model: str = "--rig=qube_servo2"  # or "bldc_urdf"
    purpose: str = ""


def _tdms_runs(groups: int) -> list[Run]:
    runs = [
        Run(
            f"qube_openloop_traj_{g:03d}",
            "qube2_lab_tdms/openloop_random.tdms",
            "qube_tdms",
            ("--group", f"traj_{g:03d}", "--rig", "qube_servo2"),
            purpose="open loop, random +-7 V",
        )
        for g in range(groups)
    ]
    runs.append(
        Run(
            "qube_14june_traj_000",
            "qube2_lab_tdms/14june.tdms",
            "qube_tdms",
            ("--group", "traj_000", "--rig", "qube_servo2"),
            purpose="closed loop",
        )
    )
    return runs


_NTNU = [
    ("log103", "1 V pulse, then free motion", ()),
    ("log122", "4 V pulse, then free motion", ()),
    ("log328", "3 V pulse, 10 s", ()),
    ("log378", "3 V pulse, 10 s", ()),
    ("log201", "+-0.5 V varying input", ()),
    ("log211", "+-0.5 V varying input", ()),
    ("log12", "long free swing, no input (168 s)", ("--dt", "0.005")),
    ("log352", "closed-loop learned policy, +-6 V", ()),
    ("log383", "closed-loop learned policy, +-6 V, 20 s", ()),
    ("log369", "closed-loop policy spinning the pendulum", ()),
]

_BLDC = [
    ("hardware_signal_response", "+-0.3 multi-level signal", ()),
    ("hardware_step_response_01", "voltage steps", ()),
    ("hardware_step_response_0575", "voltage steps", ()),
    ("hardware_step_response_2V", "2 V step", ()),
    ("hardware_step_response_5V", "5 V step", ()),
    ("hardware_sin_response_1V_1s", "1 V sine, 1 s period", ()),
    ("hardware_sin_response_2V_1s", "2 V sine, 1 s period", ()),
    ("hardware_sin_response_4V_1s", "4 V sine, 1 s period", ()),
    ("oscillations", "free swings, no command topic", ("--zero-input",)),
    ("hardware_pure_joint1_oscillations", "pendulum swings with the arm fixed", ("--zero-input",)),
]


def _bldc_params(data: Path) -> dict[str, float]:
    """The ``key: value`` numbers of the BLDC rig's ROS parameter file (comments skipped)."""
    out: dict[str, float] = {}
    for line in (data / "bldc_furuta_csv" / "pendulum_parameters.yaml").read_text().splitlines():
        key, sep, value = line.split("#", 1)[0].partition(":")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            continue
    return out


def _bldc_runs(data: Path) -> list[Run]:
    try:
        p = _bldc_params(data)
        motor = ("--km", repr(p["Kt"]), "--rm", repr(p["R"]), "--kb", repr(p["Kemf"]))
    except (OSError, KeyError):
        motor = ()
    # The pendulum encoder counts opposite to the package on every driven BLDC log whose direction
    # test is conclusive; --flip-pend applies that to the driven logs where it is not. The two logs
    # without input were recorded with another zero (hanging reads pi in one): they keep the test.
    return [
        Run(
            f"bldc_{n}",
            f"bldc_furuta_csv/{n}.csv",
            "plotjuggler_ros2",
            (*motor, *a) if "--zero-input" in a else (*motor, "--flip-pend", *a),
            "bldc_urdf",
            why,
        )
        for n, why, a in _BLDC
    ]


def runs_for(data: Path, groups: int) -> list[Run]:
    """All runs, in the order of the write-up."""
    ntnu = [
        Run(
            f"ntnu_{n}",
            f"qube2_ntnu_csv/{n}.csv",
            "ntnu_csv",
            ("--rig", "qube_servo2", "--drop-glitches", *a),
            purpose=why,
        )
        for n, why, a in _NTNU
    ]
    return [*_tdms_runs(groups), *ntnu, *_bldc_runs(data)]


def write_bldc_urdf(data: Path, out: Path) -> Path:
    """The BLDC rig's URDF from the authors' Cazzolato-Prime parameters.

    ``J1``, ``J2`` are taken as the links' inertias about their centres of mass (Cazzolato
    and Prime 2011, eq. 1), so the arm's inertia about the motor axis is ``J1 + m1 l1^2``;
    the pendulum is slender (``(J2, J2, 0)``).
    """
    from furuta_pin.description.rig import Rig
    from furuta_pin.description.urdf import write_urdf

    p = _bldc_params(data)
    rig = Rig(
        name="bldc_macstepien",
        arm_inertia=p["J1"] + p["m1"] * p["l1"] ** 2,
        arm_length=p["L1"],
        arm_mass=p["m1"],
        arm_com=p["l1"],
        pend_mass=p["m2"],
        pend_com=p["l2"],
        pend_length=p["L2"],
        pend_inertia=(p["J2"], p["J2"], 0.0),
        ts=0.002,
        encoder_ppr=(2048, 2048),
        quadrature=4,
        motor_km=p["Kt"],
        motor_r=p["R"],
    )
    path = out / "bldc_macstepien.urdf"
    path.write_text(write_urdf(rig))
    return path


def _call(fn, argv: list[str]) -> tuple[int, str, str]:  # noqa: ANN001 - a CLI main
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        rc = fn(argv)
    return rc, so.getvalue(), se.getvalue()


def _identify(argv: list[str], text: Path, report: Path, row: dict[str, object]) -> dict | None:
    """Run identify; its printed output to ``text``; the report, or None (``row`` says why)."""
    from furuta_pin.identify.__main__ import main as identify_main

    start = time.perf_counter()
    rc, so, se = _call(identify_main, argv)
    row["identify_seconds"] = round(time.perf_counter() - start, 1)
    text.write_text(so + se)
    row["summary"] = so
    if rc != 0:
        row["status"] = "identify rejected"
        row["error"] = se.strip().splitlines()[-1] if se.strip() else f"exit {rc}"
        return None
    return json.loads(report.read_text())


def run_one(run: Run, data: Path, out: Path, urdf: Path | None, holdout: float) -> dict[str, object]:
    """Convert and identify one log; returns the summary row."""
    from furuta_pin.io.__main__ import main as io_main

    src = data / run.path
    row: dict[str, object] = {"name": run.name, "source": run.path, "purpose": run.purpose}
    if not src.is_file():
        row["status"] = f"skipped: {src} absent"
        return row
    csv_path = out / f"{run.name}.csv"
    argv = ["convert", str(src), "--format", run.fmt, "--out", str(csv_path), *run.convert_args]
    rc, so, se = _call(io_main, argv)
    (out / f"{run.name}.convert.txt").write_text(so + se)
    row["convert_cmd"] = "python -m furuta_pin.io " + " ".join(argv)
    row["notes"] = [line.strip()[6:] for line in so.splitlines() if line.strip().startswith("note:")]
    if rc != 0:
        row["status"] = "convert rejected"
        row["error"] = se.strip().splitlines()[-1] if se.strip() else f"exit {rc}"
        return row
    model = ["--urdf", str(urdf)] if run.model == "bldc_urdf" and urdf else [run.model]
    report = out / f"{run.name}.json"
    plots = out / f"{run.name}_plots"
    argv = [str(csv_path), *model, "--report", str(report), "--plots", str(plots), "--holdout", str(holdout)]
    row["identify_cmd"] = "python -m furuta_pin.identify " + " ".join(argv)
    rep = _identify(argv, out / f"{run.name}.identify.txt", report, row)
    if rep is None:
        return row
    row["status"] = "ok"
    for key in (
        "samples",
        "ts",
        "effects",
        "error_before",
        "error_refit",
        "error_after",
        "inertia_refit",
        "residual",
        "fitted_params",
        "identifiability",
    ):
        row[key] = rep.get(key)
    return row


def run_pooled(name: str, tdms: str, groups: int, data: Path, out: Path, holdout: float) -> dict[str, object]:
    """Convert ``groups`` TDMS groups and identify them pooled as segments in one run."""
    from furuta_pin.io.__main__ import main as io_main

    src = data / tdms
    row: dict[str, object] = {
        "name": name,
        "source": f"{tdms} traj_000..{groups - 1:03d}",
        "purpose": "pooled",
    }
    if not src.is_file():
        row["status"] = f"skipped: {src} absent"
        return row
    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    csvs = []
    for g in range(groups):
        path = folder / f"traj_{g:03d}.csv"
        argv = ["convert", str(src), "--format", "qube_tdms", "--group", f"traj_{g:03d}", "--out", str(path)]
        if not path.exists():
            rc, so, se = _call(io_main, [*argv, "--rig", "qube_servo2"])
            if rc != 0:
                row["status"] = "convert rejected"
                row["error"] = se.strip().splitlines()[-1] if se.strip() else f"exit {rc}"
                return row
        csvs.append(str(path))
    report = out / f"{name}.json"
    argv = [*csvs, "--rig", "qube_servo2", "--report", str(report), "--holdout", str(holdout)]
    row["identify_cmd"] = (
        f"python -m furuta_pin.identify {folder}/traj_*.csv --rig qube_servo2 --report {report}"
    )
    rep = _identify(argv, out / f"{name}.identify.txt", report, row)
    if rep is None:
        return row
    row["status"] = "ok"
    for key in ("samples", "ts", "segments", "effects", "error_before", "error_refit", "error_after"):
        row[key] = rep.get(key)
    for key in ("inertia_refit", "residual", "fitted_params", "identifiability"):
        row[key] = rep.get(key)
    return row


def _effect_text(e: dict[str, object]) -> str:
    """``name (k=v +- se unit, ...)``."""
    se = e.get("stderr") or {}
    parts = []
    for k, v in e["params"].items():  # type: ignore[union-attr]
        err = se.get(k) if isinstance(se, dict) else None
        parts.append(f"{k}={_fmt(v)}" + (f" +- {_fmt(err)}" if err is not None else ""))
    return f"{e['name']} ({', '.join(parts)})"


def _fmt(x: object) -> str:
    return f"{x:.3g}" if isinstance(x, (int, float)) else "-"


def _diverged(e: dict[str, object]) -> str:
    """``k/W`` diverged windows of one error dict."""
    return f"{e.get('sim_diverged_windows', '-')}/{e.get('sim_windows', '-')}"


def _refit(r: dict[str, object]) -> str:
    """The inertia refit's verdict and scale."""
    ref = r.get("inertia_refit") or {}
    if not isinstance(ref, dict):
        return "-"
    bound = f", wanted {_fmt(ref.get('scale_wanted'))}" if ref.get("scale_held") else ""
    verdict = "accepted" if ref.get("accepted") else "rejected"
    return f"{verdict} (scale {_fmt(ref.get('scale'))}{bound}; final {_fmt(r['fitted_params']['scale'])})"  # type: ignore[index]


def _unexplained(r: dict[str, object]) -> str:
    """``False``, or ``True`` with the best traced expression."""
    res = r.get("residual") or {}
    if not res.get("unexplained"):  # type: ignore[union-attr]
        return "False"
    traced = res.get("traced") or []  # type: ignore[union-attr]
    if not traced:
        return "True"
    t = traced[0]
    return f"True; {t['joint']}: {_fmt(t['coefficients'][0])} {t['expression']} ({t['family']}, {t['share']:.0%})"


def summary_table(rows: list[dict[str, object]]) -> str:
    """A markdown table of the runs."""
    head = (
        "| log | status | samples | effects found (params) | torque rmse arm before -> after [N m] | "
        "pend before -> after [N m] | sim arm before -> after [rad] | diverged windows before -> after | "
        "inertia refit | unexplained |\n|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        if not str(r.get("status", "")).startswith("ok"):
            lines.append(f"| {r['name']} | {r.get('status')}: {r.get('error', '')} | | | | | | | | |")
            continue
        b, a = r["error_before"], r["error_after"]  # type: ignore[index]
        eff = "; ".join(_effect_text(e) for e in r["effects"])  # type: ignore[union-attr, arg-type]
        lines.append(
            f"| {r['name']} | {r['status']} | {r['samples']} | {eff or 'none'} | {_fmt(b['torque_rmse_arm'])} -> {_fmt(a['torque_rmse_arm'])} | "  # type: ignore[index]
            f"{_fmt(b['torque_rmse_pend'])} -> {_fmt(a['torque_rmse_pend'])} | "  # type: ignore[index]
            f"{_fmt(b['sim_rmse_arm'])} -> {_fmt(a['sim_rmse_arm'])} | {_diverged(b)} -> {_diverged(a)} | "  # type: ignore[index, arg-type]
            f"{_refit(r)} | {_unexplained(r)} |"
        )
    return head + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data", help="the shared data directory (../shared/data)")
    p.add_argument("--out", required=True, help="output directory (outside the repository)")
    p.add_argument("--groups", type=int, default=3, help="openloop_random TDMS groups to run (default 3)")
    p.add_argument("--holdout", type=float, default=0.3, help="identify's hold-out fraction (default 0.3)")
    p.add_argument("--only", nargs="*", help="run only these names")
    p.add_argument(
        "--pool", type=int, default=40, help="openloop_random TDMS groups pooled in one run (default 40)"
    )
    args = p.parse_args(argv)
    data, out = Path(args.data), Path(args.out)
    if not data.is_dir():
        print(f"error: {data}: no such data directory", file=sys.stderr)
        return 2
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"error: {out}: cannot create the output directory ({exc.strerror})", file=sys.stderr)
        return 2
    logging.basicConfig(handlers=[logging.NullHandler()])  # the CLIs' own logging stays quiet here
    urdf = (
        write_bldc_urdf(data, out)
        if (data / "bldc_furuta_csv" / "pendulum_parameters.yaml").is_file()
        else None
    )
    rows = []
    for run in runs_for(data, args.groups):
        if args.only and run.name not in args.only:
            continue
        row = run_one(run, data, out, urdf, args.holdout)
        rows.append(row)
        print(f"{run.name}: {row.get('status')} {row.get('error', '')}", flush=True)
    for name, tdms, n in (
        ("qube_openloop_pooled", "qube2_lab_tdms/openloop_random.tdms", args.pool),
        ("qube_14june_pooled", "qube2_lab_tdms/14june.tdms", 25),
    ):
        if args.only and name not in args.only:
            continue
        row = run_pooled(name, tdms, n, data, out, args.holdout)
        rows.append(row)
        print(f"{name}: {row.get('status')} {row.get('error', '')}", flush=True)
    (out / "summary.json").write_text(json.dumps(rows, indent=1, default=str))
    (out / "summary.md").write_text(summary_table(rows))
    print(f"wrote {out / 'summary.md'} and {out / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
