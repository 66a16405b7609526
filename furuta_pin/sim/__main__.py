"""``python -m furuta_pin.sim``: swing a rig up and balance it, as on the bench.

With no arguments: the textbook rig from hanging at rest (small offset) under the ``auto``
controller built for it, at the rig's sample period with its torque limit, encoders and
friction (``--rig NAME|URDF`` for another; the run decides the period, sensors, drive and
compensation for the rig and says so); prints a short summary and writes ``sim.csv`` and
``sim.png`` into ``--out`` (default ``./furuta_out/``). ``--json`` prints one JSON object
instead; ``--list`` the rigs and controllers.

Exit status: 0 on success, 2 on bad input (one ``error: ...`` line on stderr),
1 when the simulation itself fails (a non-finite torque or state).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from furuta_pin.budget import MAX_STEPS, require_within
from furuta_pin.cli import (
    EXIT_RUN,
    EXIT_USAGE,
    Parser,
    UsageError,
    add_max_bytes,
    add_overwrite,
    attach_values,
    given_flags,
    gravity_vector,
    guard_paths,
    refuse_conflicts,
    writable_folder,
)
from furuta_pin.errors import FurutaError, SimulationError
from furuta_pin.validate import Bound, require_number

if TYPE_CHECKING:
    from furuta_pin.sim.scenario import RunResult
    from furuta_pin.sim.simulator import SimConfig

__all__ = ["main", "write_outputs"]

logger = logging.getLogger(__name__)


def _parser() -> argparse.ArgumentParser:
    from furuta_pin.viz.cli import add_viz_arguments

    p = Parser(prog="python -m furuta_pin.sim", description=__doc__.splitlines()[0])
    p.add_argument("--rig", default=None, help="preset name or URDF path (default hernandez_guzman)")
    p.add_argument(
        "--gravity",
        default=None,
        help="GX,GY,GZ [m/s^2]: the gravity of a URDF whose up is not +z (default 0,0,-9.81)",
    )
    p.add_argument("--controller", default=None, help="controller name (see --list; default auto)")
    p.add_argument("--x0", default=None, help="initial state a,b,c,d [rad, rad, rad/s, rad/s]")
    p.add_argument("--duration", type=float, default=15.0, help="simulated time [s] (default 15)")
    p.add_argument(
        "--ts",
        type=float,
        default=None,
        help="control period [s]; the stabiliser is designed at it (default: the rig's, else derived)",
    )
    p.add_argument("--substep", type=float, default=1e-3, help="largest RK4 step [s] (default 0.001)")
    p.add_argument("--saturation", default="rig", help="torque limit: N m, 'rig' (default) or 'none'")
    q = p.add_mutually_exclusive_group()
    q.add_argument(
        "--quantise", dest="quantise", action="store_true", default=True, help="model encoders (default)"
    )
    q.add_argument("--no-quantise", dest="quantise", action="store_false", help="exact angles")
    fr = p.add_mutually_exclusive_group()
    fr.add_argument(
        "--friction",
        dest="friction",
        action="store_true",
        default=True,
        help="compose the friction the rig declares (default; the acosta rig has Table 2 LuGre)",
    )
    fr.add_argument("--no-friction", dest="friction", action="store_false", help="rigid bodies only")
    cp = p.add_mutually_exclusive_group()
    cp.add_argument(
        "--compensate",
        dest="compensate",
        action="store_true",
        default=None,
        help="add a LuGre observer's friction estimate to the torque (Acosta Fig. 4; default: on where "
        "the rig declares LuGre arm friction)",
    )
    cp.add_argument("--no-compensate", dest="compensate", action="store_false", help="no compensation")
    p.add_argument(
        "--drive",
        default="rig",
        choices=("rig", "torque"),
        help="'rig': a voltage-driven rig through its motor model (default); 'torque': the torque directly",
    )
    p.add_argument(
        "--velocity", default="backward", choices=("backward", "filter", "exact"), help="rate estimator"
    )
    p.add_argument("--noise", type=float, default=0.0, help="angle noise std [rad] (default 0)")
    p.add_argument("--delay", type=int, default=0, help="input delay [samples] (default 0)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument(
        "--engine",
        default="compiled",
        choices=("compiled", "step", "pinocchio"),
        help="simulator engine (default compiled; pinocchio: the reference)",
    )
    p.add_argument(
        "--horizon", type=int, default=None, help="horizon [samples] of optimal or nmpc (see --list)"
    )
    p.add_argument("--out", default="furuta_out", help="output folder (default ./furuta_out/)")
    p.add_argument(
        "--model",
        default=None,
        metavar="DIR",
        help="an identified model (identify --save-model DIR) as the rig",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--list", action="store_true", help="list the rigs and controllers")
    p.add_argument(
        "--max-steps",
        type=int,
        default=MAX_STEPS,
        metavar="N",
        help=f"most integration steps (samples x substeps) of the run (default {MAX_STEPS})",
    )
    add_max_bytes(p)
    add_overwrite(p)
    add_viz_arguments(p)
    return p


MAX_ANGLE = 1e6  # [rad] beyond this an initial angle has lost its digits (float spacing > 1e-10 rad)
_CONFLICTS = (("--json", "--list"), ("--compensate", "--no-friction"))
_WHY = {
    ("--json", "--list"): "--list prints text and runs nothing",
    ("--compensate", "--no-friction"): "compensation needs the friction law that --no-friction removes",
}


def _check_run(args: argparse.Namespace, argv: list[str]) -> None:
    """Validate what the parser cannot before any work: conflicts, seed, x0, paths."""
    refuse_conflicts(given_flags(argv), _CONFLICTS, _WHY)
    if args.seed < 0:
        raise UsageError(f"--seed must be a whole number >= 0, got {args.seed}")
    if args.max_steps <= 0:
        raise UsageError(f"--max-steps must be a whole number > 0, got {args.max_steps}")
    from furuta_pin.description.rig import PRESETS

    rig = args.rig
    rig_file = rig if rig is not None and rig not in PRESETS and os.path.lexists(rig) else None
    # the default scratch folder ./furuta_out/, named by no one, holds the latest run and is replaced;
    # a folder the user names follows the rule of every output (never replaced without --overwrite)
    named = "--out" in given_flags(argv)
    guard_paths(
        inputs=[rig_file],
        outputs={"--html": args.html},
        output_dirs={"--out": (args.out, ("sim.csv", "sim.png"))},
        max_bytes=args.max_bytes,
        overwrite=args.overwrite or not named,
    )
    if args.html is not None and not args.overwrite:
        guard_paths(outputs={"--html": args.html})


def _timing(args: argparse.Namespace) -> SimConfig | None:
    """The run's timing from the flags and the preset's period, before anything is built (None: a URDF)."""
    from furuta_pin.description.rig import DEFAULT_RIG, PRESETS
    from furuta_pin.sim.simulator import SimConfig

    rig = PRESETS.get(args.rig if args.rig is not None else DEFAULT_RIG)
    ts = args.ts if args.ts is not None else (rig.ts if rig is not None else None)
    return None if ts is None else SimConfig(ts=ts, duration=args.duration, substep=args.substep)


def _check_budget(args: argparse.Namespace, config: SimConfig | None) -> None:
    """Refuse a run whose steps or delay exceed the budget, before anything is allocated."""
    if config is None:
        return
    n, m = config.n_samples, config.n_substeps
    require_within(
        f"integration steps ({n:.4g} samples x {m:.4g} substeps)", float(n) * m, args.max_steps, "--max-steps"
    )
    if args.delay > n:
        raise UsageError(f"--delay {args.delay} samples is longer than the run's {n} samples")


def _x0(text: str) -> tuple[float, float, float, float]:
    parts = [s.strip() for s in text.split(",")]
    if len(parts) != 4:
        raise UsageError(
            f"--x0 must be 4 comma-separated numbers a,b,c,d, got {len(parts)} value(s) in {text!r}"
        )
    try:
        values = tuple(float(s) for s in parts)
    except ValueError:
        raise UsageError(f"--x0 must be 4 comma-separated numbers a,b,c,d, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"--x0 values must be finite, got {text!r}")
    a, b, c, d = values
    return a, b, c, d


def _saturation(text: str) -> float | str:
    low = text.strip().lower()
    if low == "rig":
        return "rig"
    if low == "none":
        return math.inf
    try:
        value = float(low)
    except ValueError:
        raise UsageError(
            f"--saturation must be a torque in N m (> 0), 'rig' or 'none', got {text!r}"
        ) from None
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"--saturation must be a torque in N m (> 0), 'rig' or 'none', got {text!r}")
    return value


def _check_out(path: Path) -> None:
    writable_folder(str(path))


def _list() -> str:
    from furuta_pin.controllers.registry import REGISTRY, controller_names
    from furuta_pin.description.rig import PRESETS, preset_names

    def limit(n: str) -> str:
        rig = PRESETS[n]
        text = "no torque limit" if math.isinf(rig.torque_limit) else f"|tau| <= {rig.torque_limit:.3g} N m"
        return text + (f", voltage drive +-{rig.voltage_limit:g} V" if rig.drive == "voltage" else "")

    lines = ["rigs:"]
    lines += [f"  {n:<22} Ts = {PRESETS[n].ts * 1e3:g} ms, {limit(n)}" for n in preset_names()]
    lines.append("  <path>.urdf            any two-joint Furuta URDF (Ts derived from its dynamics)")
    lines.append("controllers:")
    lines += [f"  {n:<22} {REGISTRY[n].description}" for n in controller_names()]
    return "\n".join(lines)


def _number(value: object, unit: str, fmt: str = ".4g") -> str:
    return "none" if value is None else f"{value:{fmt}} {unit}"


def _summary_text(summary: dict[str, Any]) -> str:
    fs = ", ".join(f"{v:+.4f}" for v in summary["final_state"])
    tc = summary["t_catch"]
    source = {
        "given": "given by --ts",
        "rig": "the rig's",
        "derived": "derived from the dynamics",
        "saved model": "the saved model's: its log's period",
    }
    sensors = (
        "encoders {}/{} counts/rev, rates by {}".format(*summary["counts_per_rev"], summary["velocity"])
        if summary.get("counts_per_rev")
        else f"exact angles, rates {'exact' if summary['velocity'] == 'exact' else 'by ' + str(summary['velocity'])}"
    )
    drive = summary.get("drive", "torque")
    actuator = f"torque limit {_number(summary.get('torque_limit'), 'N m')}"
    if summary.get("torque_limit_source") == "assumed":
        actuator += " (assumed: the file declares none; 4 times the torque the run requires)"
    if drive == "voltage":
        actuator += f" (stall), voltage drive, limit {_number(summary['saturation'], 'V', 'g')}"
    conv = summary.get("conventions") or {}
    if "arm_sign" in conv:
        identity = conv["arm_sign"] == 1 and conv["pendulum_sign"] == 1 and conv["pendulum_offset"] == 0.0
        conv_text = (
            f"arm sign {conv['arm_sign']:+d}, pendulum sign {conv['pendulum_sign']:+d}, upright at "
            f"{conv['pendulum_offset']:.6g} rad of the file's pendulum angle"
            + (" (the file's angles are the package's)" if identity else " (converted)")
        )
        if math.degrees(float(conv.get("arm_tilt", 0.0))) >= 0.05:  # a mount not level: say it
            conv_text += (
                f"; the arm axis is tilted {math.degrees(float(conv['arm_tilt'])):.3g} deg from the vertical "
                "(gravity acts on the arm angle)"
            )
    else:
        conv_text = "; ".join(f"{k} = {v}" for k, v in conv.items()) or "none recorded"
    lines = [
        f"rig {summary['rig']}, controller {summary['controller']}, {summary['duration']:g} s",
        f"sample period: {float(summary['ts']) * 1e3:g} ms ({source.get(str(summary.get('ts_source')), 'given')})",
        f"sensors: {sensors}",
        f"actuator: {actuator}",
        f"friction: {', '.join(summary['friction']) or 'none'}"
        + (", compensated (LuGre observer)" if summary.get("compensation") else ""),
        f"conventions: {conv_text}",
        f"catch: {f'at t = {tc:.2f} s' if tc is not None else 'none'}",
        f"final state (theta_arm, theta_pend, dtheta_arm, dtheta_pend): ({fs})",
        f"peak torque: {summary['max_abs_torque']:.4g} N m",
    ]
    if drive == "voltage":
        lines.append(
            f"peak voltage: {summary['max_abs_voltage']:.4g} V, peak current: {summary['max_abs_current']:.4g} A"
        )
    report = summary.get("controller_report") or {}
    if "solve_median_s" in report:
        r = report
        lines.append(
            f"solve time per sample: median {r['solve_median_s'] * 1e3:.3g} ms, max {r['solve_max_s'] * 1e3:.3g} ms "
            f"against the period {r['period_s'] * 1e3:g} ms: {'fits' if r['fits_in_period'] else 'does not fit'}"
        )
    lines.append(f"balanced at the end: {'yes' if summary['balanced'] else 'no'}")
    files = summary.get("files") or {}
    if files:
        lines.append("wrote: " + ", ".join(files.values()))
    return "\n".join(lines)


def write_outputs(result: RunResult, out: Path) -> dict[str, str]:
    """Write ``sim.csv`` and ``sim.png`` into ``out``; returns and records their paths."""
    from furuta_pin.model.closed_form.hernandez_guzman import TextbookParams
    from furuta_pin.sim.log import write_csv
    from furuta_pin.sim.scenario import swing_gains
    from furuta_pin.viz.figures import plot_run

    out.mkdir(parents=True, exist_ok=True)
    csv_path = write_csv(result.log, out / "sim.csv")
    params = TextbookParams.from_rig(result.model.rig) if result.model.rig is not None else None
    gains = swing_gains(result.controller)
    title = f"{result.summary()['rig']} / {result.scenario.controller}"
    png = plot_run(result.log, out / "sim.png", params=params, gains=gains, title=title)  # type: ignore[arg-type]  # fields is the parsed Scenario keywords, checked by Scenario
    result.files = {"csv": str(csv_path), "figure": str(png)}
    return result.files


def _saved_model(args: argparse.Namespace, fields: dict[str, object]) -> tuple[tuple[object, ...], object]:
    """Point the scenario at a saved model's URDF and period; its effects as plant components.

    Returns the components and the model to run: the URDF's (whose ``<limit effort>`` is the
    rig's torque limit) carrying the rig's encoders from ``effects.json``.
    """
    from furuta_pin.identify.saved_model import MODEL_FILE, load_saved_model
    from furuta_pin.model.dynamics import load_model

    if args.rig is not None:
        raise UsageError("--model DIR replaces --rig; give one of them")
    saved = load_saved_model(args.model)
    fields["rig"] = str(saved.folder / MODEL_FILE)
    if fields["ts"] is None:
        fields["ts"] = saved.ts
    comps, skipped = saved.components(saved.simulation_model(), float(fields["ts"]))  # type: ignore[arg-type]  # fields is the parsed Scenario keywords, checked by Scenario
    if skipped:
        logger.warning("the closed loop leaves out %s", ", ".join(skipped))
    model = load_model(str(fields["rig"]))
    if saved.counts_per_rev is not None:
        model.counts_per_rev = saved.counts_per_rev  # type: ignore[attr-defined]  # read by model.declared
    return tuple(comps), model


def _check_start(scenario: Any, controller: Any) -> None:
    """Refuse, before the run, a controller whose law is undefined at the start state.

    The controller of :func:`~furuta_pin.sim.scenario.build` is a throw-away copy (the run
    builds its own), so evaluating it once at ``x0`` changes nothing the run sees.
    """
    import numpy as np

    from furuta_pin.errors import ControllerError

    x0 = np.array(scenario.x0, dtype=float)
    try:
        controller(0.0, x0)
    except ControllerError as exc:
        state = ", ".join(f"{v:.4g}" for v in x0)
        raise UsageError(
            f"rig {scenario.rig!r}: controller {scenario.controller!r} cannot run from the start state "
            f"x0 = [{state}]: {exc}"
        ) from None


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    from furuta_pin.sim.scenario import Scenario, build, run_scenario
    from furuta_pin.viz.cli import check_frames, handle_viz_arguments

    argv = attach_values(
        list(sys.argv[1:] if argv is None else argv), ("--x0", "--gravity")
    )  # -0.0 is a value
    try:
        args = _parser().parse_args(argv)
        _check_run(args, argv)
        if args.list:
            print(_list())
            return 0
        for name in ("duration", "ts", "substep", "noise"):
            value = getattr(args, name)
            if value is None:
                continue
            bound: Bound = "non_negative" if name == "noise" else "positive"
            require_number(f"--{name}", value, bound=bound, error=UsageError)
        if args.ts is not None and args.ts < args.substep * (1 - 1e-9):
            raise UsageError(f"--ts {args.ts:g} s is shorter than the integration substep {args.substep:g} s")
        if args.delay < 0:
            raise UsageError(f"--delay must be a whole number of samples >= 0, got {args.delay}")
        fields: dict[str, object] = {
            "duration": args.duration,
            "ts": args.ts,
            "substep": args.substep,
            "saturation": _saturation(args.saturation),
            "quantise": args.quantise,
            "friction": args.friction,
            "compensation": args.compensate,
            "drive": args.drive,
            "noise": args.noise,
            "seed": args.seed,
            "velocity": args.velocity,
            "delay": args.delay,
            "engine": args.engine,
        }
        extra: tuple[object, ...] = ()
        run_model = None
        if args.model is not None:
            extra, run_model = _saved_model(args, fields)
        if args.rig is not None:
            fields["rig"] = args.rig
        if args.gravity is not None:
            if args.model is not None:
                raise UsageError("--gravity applies to a URDF given by --rig; a saved --model keeps its own")
            fields["gravity"] = gravity_vector(args.gravity)
        if args.controller is not None:
            fields["controller"] = args.controller
        if args.x0 is not None:
            fields["x0"] = _x0(args.x0)
            big = [v for v in fields["x0"][:2] if abs(v) > MAX_ANGLE]  # type: ignore[index]  # x0 is the 4-tuple of _x0
            if big:
                raise UsageError(f"--x0 angles must be within +-{MAX_ANGLE:g} rad, got {big[0]:g}")
        if args.horizon is not None:
            fields["horizon"] = args.horizon
        scenario = Scenario(**fields)  # type: ignore[arg-type]  # fields is the parsed Scenario keywords, checked by Scenario
        _check_budget(args, _timing(args))  # before build(): a design at ts = 1e9 s would not converge
        check_frames(args, scenario.duration)
        _, probe, config, _ = build(scenario)  # validate names and settings before any work
        _check_start(scenario, probe)
        _check_budget(args, config)
        out = Path(args.out)
        _check_out(out)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except FurutaError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:
        result = run_scenario(scenario, model=run_model, extra=extra)  # type: ignore[arg-type]  # fields is the parsed Scenario keywords, checked by Scenario
    except SimulationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_RUN
    except FurutaError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_RUN
    try:
        write_outputs(result, out)
    except OSError as exc:
        print(f"error: --out {str(out)!r}: cannot write the outputs ({exc})", file=sys.stderr)
        return EXIT_USAGE
    summary = result.summary()
    if args.model is not None and args.ts is None:
        summary["ts_source"] = "saved model"
    print(json.dumps(summary) if args.json else _summary_text(summary))
    # Views come after the summary; with --json their messages go to stderr so that
    # stdout stays one JSON object.
    return handle_viz_arguments(
        args, result.model, result.log, out=sys.stderr if args.json else None, keep_open=True
    )


if __name__ == "__main__":
    sys.exit(main())
