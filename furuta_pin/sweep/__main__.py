"""``python -m furuta_pin.sweep roa|success|montecarlo``: sweeps on a local pool or a cluster.

* ``success``: swing-up success over a grid of initial pendulum angles x rates
  (``--theta A:B:N``, ``--rate A:B:N``) from ``(0, theta, 0, rate)``;
* ``roa``: the largest initial pendulum angle ``theta*`` a stabiliser recovers from
  ``(0, theta*, 0, 0)`` (coarse scan then bisection);
* ``montecarlo``: ``--samples N`` rigs drawn around ``--rig`` with ``--rel-std
  field=value,...`` (lognormal, mean 1), or from an identified model's uncertainty with
  ``--model DIR`` (a folder of ``identify --save-model``: each effect parameter with a standard
  error drawn normal and independent, truncated to its physical set; the inertias from
  ``base_parameters_stderr`` when saved; :mod:`furuta_pin.sweep.model_draws`), the controller
  designed on the nominal rig; prints the catch probability and its 95 % Wilson interval.

``--backend loky|dask|ray`` chooses where the runs go (``--workers`` local processes, or
the scheduler at ``--address``, reached within a few seconds or refused as bad input); ``serial``
runs in this process. Writes ``<kind>.csv`` and ``<kind>.png`` into ``--out`` (in a folder the user
names, an existing one is refused without ``--overwrite``; an output is never an input). Exit
status: 0 done, 1 done but some runs raised (they are listed in the CSV with their states and not
counted as controller failures), 2 bad input.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np

from furuta_pin.cli import (
    EXIT_OK,
    EXIT_RUN,
    EXIT_USAGE,
    Parser,
    UsageError,
    add_overwrite,
    attach_values,
    floats,
    given_flags,
    guard_paths,
    writable_folder,
)
from furuta_pin.errors import FurutaError

__all__ = ["main"]

KINDS = ("success", "roa", "montecarlo")


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m furuta_pin.sweep", description=__doc__.splitlines()[0])
    p.add_argument("kind", choices=KINDS, help="success | roa | montecarlo")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--rig", default=None, help="preset rig (default hernandez_guzman)")
    src.add_argument(
        "--model",
        default=None,
        help="a URDF file or a folder holding one (success, roa); montecarlo: a saved model folder",
    )
    p.add_argument(
        "--controller", default=None, help="registry controller (default: textbook_window; roa: lqr)"
    )
    p.add_argument(
        "--theta", default=None, help="success: pendulum angles A:B:N [rad] (default pi-0.5:pi+0.5:11)"
    )
    p.add_argument("--rate", default=None, help="success: pendulum rates A:B:N [rad/s] (default -2:2:11)")
    p.add_argument(
        "--coarse", type=float, default=0.05, help="roa: coarse step of theta* [rad] (default 0.05)"
    )
    p.add_argument("--upper", type=float, default=math.pi - 0.05, help="roa: largest theta* scanned [rad]")
    p.add_argument("--tol", type=float, default=2e-3, help="roa: bisection tolerance [rad] (default 0.002)")
    p.add_argument("--samples", type=int, default=100, help="montecarlo: drawn rigs (default 100)")
    p.add_argument("--rel-std", default=None, help="montecarlo: field=relative std,... e.g. pend_mass=0.05")
    p.add_argument("--x0", default=None, help="montecarlo: initial state a,b,c,d (default 0,pi-0.1,0,0)")
    p.add_argument("--seed", type=int, default=0, help="montecarlo: seed of the draws (default 0)")
    p.add_argument(
        "--duration", type=float, default=None, help="simulated time per run [s] (default 10; roa 3)"
    )
    p.add_argument("--ts", type=float, default=None, help="control period [s] (default: the rig's)")
    p.add_argument("--substep", type=float, default=1e-3, help="largest RK4 step [s] (default 0.001)")
    p.add_argument(
        "--saturation", type=float, default=None, help="torque limit [N m] (default: the rig's; a URDF: none)"
    )
    p.add_argument(
        "--sensors",
        default="exact",
        choices=("exact", "rig"),
        help="exact (compiled, default) or the rig's encoders",
    )
    p.add_argument(
        "--backend", default="loky", choices=("serial", "loky", "dask", "ray"), help="where runs go"
    )
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument(
        "--address", default=None, help="dask or ray scheduler address (default: start a local one)"
    )
    p.add_argument(
        "--out",
        default="furuta_sweep",
        help="output folder (default ./furuta_sweep/, replaced; a named folder's files need --overwrite)",
    )
    add_overwrite(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def _range(text: str, option: str) -> np.ndarray:
    parts = text.split(":")
    if len(parts) != 3:
        raise UsageError(f"{option} must be A:B:N (start, stop, count), got {text!r}")
    a, b = (_pi(v, option) if "pi" in v else floats(v, option)[0] for v in parts[:2])
    try:
        n = int(parts[2])
    except ValueError:
        raise UsageError(f"{option} count N must be a whole number >= 1, got {parts[2]!r}") from None
    if n < 1:
        raise UsageError(f"{option} count N must be a whole number >= 1, got {n}")
    return np.linspace(a, b, n)


def _pi(text: str, option: str) -> float:
    """A number that may use ``pi``: ``pi``, ``pi-0.5``, ``2*pi``, ``-pi+0.1``."""
    import re

    m = re.fullmatch(r"\s*([+-]?\d*\.?\d*)\s*\*?\s*pi\s*([+-]\s*\d*\.?\d+(?:e[+-]?\d+)?)?\s*", text)
    if not m:
        raise UsageError(f"{option}: cannot read {text!r} (a number, or k*pi+c)")
    k = m.group(1)
    coef = -1.0 if k == "-" else 1.0 if k in ("", "+") else float(k)
    return coef * math.pi + (float(m.group(2).replace(" ", "")) if m.group(2) else 0.0)


def _rel_std(text: str | None) -> dict[str, float]:
    if not text:
        raise UsageError("montecarlo needs --rel-std field=value,... (e.g. pend_mass=0.05,arm_inertia=0.1)")
    out: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        if not sep:
            raise UsageError(f"--rel-std items must be field=value, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise UsageError(f"--rel-std value of {name.strip()!r} must be a number, got {value!r}") from None
    return out


def _saved_model_draws(args: argparse.Namespace) -> tuple[tuple[Any, float], Any]:
    """``((draws, ts), nominal model)`` of ``montecarlo --model DIR`` (a saved model folder)."""
    from furuta_pin.identify.saved_model import EFFECTS_FILE, load_saved_model
    from furuta_pin.sweep.model_draws import draw_models

    if args.rel_std is not None:
        raise UsageError(
            "--rel-std draws around a preset (--rig); --model DIR draws from the saved model's standard errors"
        )
    folder = Path(args.model)
    if not (folder / EFFECTS_FILE).is_file():
        raise UsageError(
            f"--model {args.model!r}: montecarlo needs a saved model folder (model.urdf and {EFFECTS_FILE}, "
            "written by identify --save-model)"
        )
    draws = draw_models(folder, args.samples, args.seed)
    saved = load_saved_model(folder)
    return (draws, saved.ts), saved.simulation_model()


def _model_path(text: str) -> str:
    path = Path(text)
    if path.is_dir():
        urdfs = sorted(path.glob("*.urdf"))
        if len(urdfs) != 1:
            raise UsageError(f"--model {text!r}: a folder must hold exactly one .urdf, found {len(urdfs)}")
        return str(urdfs[0])
    if not path.is_file():
        raise UsageError(f"--model {text!r}: no such file or folder")
    return text


def _positive(args: argparse.Namespace) -> None:
    for name in ("duration", "ts", "substep", "coarse", "upper", "tol"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise UsageError(f"--{name} must be a finite number > 0, got {value!r}")
    for name in ("samples", "workers"):
        if getattr(args, name) < 1:
            raise UsageError(f"--{name} must be a whole number >= 1, got {getattr(args, name)}")


def _inputs(args: argparse.Namespace) -> list[Path]:
    """The files the sweep reads: the ``--model`` URDF, or every file of a ``--model`` folder."""
    if args.model is None:
        return []
    path = Path(args.model)
    if path.is_dir():
        return sorted(p for p in path.iterdir() if p.is_file())
    return [path] if path.is_file() else []


def _guard_outputs(args: argparse.Namespace, argv: list[str]) -> None:
    """The outputs follow the rule of every command (:mod:`furuta_pin.files`), checked before any work.

    The default scratch folder ``./furuta_sweep/``, named by no one, holds the latest sweep and is
    replaced; in a folder the user names an existing ``<kind>.csv`` or ``<kind>.png`` is refused
    without ``--overwrite``, and an output is never an input.
    """
    named = "--out" in given_flags(argv)
    guard_paths(
        inputs=_inputs(args),
        output_dirs={"--out": (args.out, (f"{args.kind}.csv", f"{args.kind}.png"))},
        overwrite=args.overwrite or not named,
    )


def _figure(kind: str, path: Path, data: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    if kind == "success":
        th, rt, ok, st = data["theta"], data["rate"], data["success"], data["status"]
        img = np.where(st == 0, ok.astype(float), np.nan)
        ax.pcolormesh(th, rt, img, shading="nearest", cmap="RdYlGn", vmin=0, vmax=1)
        bad = np.argwhere(st != 0)
        if len(bad):
            ax.plot(th[bad[:, 1]], rt[bad[:, 0]], "kx", label="raised (not counted)")
            ax.legend(loc="upper right")
        ax.set_xlabel("initial pendulum angle [rad]")
        ax.set_ylabel("initial pendulum rate [rad/s]")
        ax.set_title(f"{data['controller']} on {data['rig']}: {100 * data['fraction']:.1f} % balanced")
    elif kind == "roa":
        ax.plot(data["scanned"], data["outcomes"].astype(float), "o-", label="coarse scan")
        ax.axvline(data["theta_star"], color="g", label=f"theta* = {data['theta_star']:.4f} rad")
        ax.set_xlabel("initial pendulum angle theta* [rad]")
        ax.set_ylabel("recovered")
        ax.legend()
        ax.set_title(f"{data['controller']} on {data['rig']}: region of attraction")
    else:
        f, caught, st = data["factors"], data["caught"], data["status"]
        x = f[:, 0]
        y = f[:, 1] if f.shape[1] > 1 else np.zeros(len(x))
        for mask, style, label in (
            (caught & (st == 0), "go", "caught"),
            (~caught & (st == 0), "rx", "not caught"),
        ):
            ax.plot(x[mask], y[mask], style, ms=4, label=label)
        if np.any(st):
            ax.plot(x[st != 0], y[st != 0], "ks", ms=4, label="raised (not counted)")
        what = "factor on" if data.get("quantity", "factor") == "factor" else "drawn"
        ax.set_xlabel(f"{what} {data['names'][0]}")
        ax.set_ylabel(f"{what} {data['names'][1]}" if f.shape[1] > 1 else "")
        lo, hi = data["interval"]
        ax.set_title(f"catch probability {data['probability']:.3f} (95 % Wilson {lo:.3f}-{hi:.3f})")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _write_csv(path: Path, header: list[str], rows: list[list[object]]) -> None:
    """The sweep's table through the one CSV writer (:func:`furuta_pin.table.write_table`)."""
    from furuta_pin.table import write_table

    columns = {name: [row[i] for row in rows] for i, name in enumerate(header)}
    write_table(path, columns)


def main(argv: list[str] | None = None) -> int:
    """Run one sweep; see the module docstring. Returns the exit status."""
    from furuta_pin.sim import sweeps

    argv = attach_values(
        list(sys.argv[1:] if argv is None else argv), ["--theta", "--rate", "--x0", "--upper"]
    )
    try:
        args = _parser().parse_args(argv)
        _positive(args)
        _guard_outputs(args, argv)
        if args.address is not None and args.backend not in ("dask", "ray"):
            raise UsageError(f"--address needs --backend dask or ray, got --backend {args.backend}")
        sweeps.check_scheduler(args.backend, args.address)  # an unreachable scheduler fails before any work
        from furuta_pin.controllers.registry import REGISTRY, make_controller
        from furuta_pin.model.dynamics import load_model
        from furuta_pin.plant.sensors import SensorConfig
        from furuta_pin.sim.simulator import SimConfig

        saved_draws = None
        if args.model is not None and args.kind == "montecarlo":
            saved_draws, model = _saved_model_draws(args)
            spec = args.model
        else:
            spec = _model_path(args.model) if args.model is not None else (args.rig or "hernandez_guzman")
            model = load_model(spec)
        rig = model.rig
        name = args.controller or ("lqr" if args.kind == "roa" else "textbook_window")
        if name not in REGISTRY:
            raise UsageError(f"--controller must be one of {', '.join(REGISTRY)}, got {name!r}")
        factory = functools.partial(make_controller, name)
        factory(model)  # a controller that cannot be built for this rig is bad input, said once here
        ts = args.ts if args.ts is not None else (rig.ts if rig is not None else None)
        if ts is None and saved_draws is not None:
            ts = saved_draws[1]  # the identified log's sample period
        if ts is None:
            raise UsageError("a URDF model has no sample period: pass --ts")
        duration = args.duration if args.duration is not None else (3.0 if args.kind == "roa" else 10.0)
        sat = rig.torque_limit if rig is not None else math.inf
        if args.saturation is not None:
            sat = args.saturation
        config = SimConfig(ts=ts, duration=duration, substep=min(args.substep, ts), saturation=sat)
        backend: sweeps.Backend
        if args.sensors == "rig":
            if rig is None:
                raise UsageError("--sensors rig needs a preset rig (a URDF has no encoders)")
            sensors, backend = SensorConfig(counts_per_rev=rig.counts_per_rev), "simulator"
        else:
            sensors = SensorConfig.exact()
            backend = "batched" if sweeps.kernel_ok(factory, model) else "simulator"
        out = Path(args.out)
        writable_folder(str(out))
        kw = {
            "n_jobs": args.workers,
            "progress": not args.no_progress,
            "scheduler": args.backend,
            "address": args.address,
        }
        run: Callable[[], sweeps.SuccessMap | sweeps.RoAResult | sweeps.MonteCarloResult]
        if args.kind == "success":
            theta = _range(args.theta or f"{math.pi - 0.5}:{math.pi + 0.5}:11", "--theta")
            rate = _range(args.rate or "-2:2:11", "--rate")
            run = lambda: sweeps.success_map(model, factory, theta, rate, config, sensors, backend, **kw)  # noqa: E731
        elif args.kind == "roa":
            if not args.coarse < args.upper:
                raise UsageError(f"--coarse ({args.coarse}) must be below --upper ({args.upper})")
            run = lambda: sweeps.largest_recovered(  # noqa: E731
                model, factory, config, sensors, backend, args.coarse, args.upper, args.tol, **kw
            )
        else:
            x0 = floats(args.x0, "--x0") if args.x0 is not None else [0.0, math.pi - 0.1, 0.0, 0.0]
            if len(x0) != 4:
                raise UsageError(f"--x0 must be 4 comma-separated numbers, got {len(x0)}")
            if saved_draws is not None:
                draws = saved_draws[0]
                from furuta_pin.sweep.model_draws import build_plant

                builders = [functools.partial(build_plant, draws.folder, d) for d in draws.draws]
                run = lambda: sweeps.monte_carlo_plants(  # noqa: E731
                    model, factory, builders, draws.names, draws.values, x0, config, sensors, **kw
                )
            else:
                rel = _rel_std(args.rel_std)
                if rig is None:
                    raise UsageError(
                        "montecarlo draws rigs around a preset (--rig with --rel-std) or from a saved model "
                        "(--model DIR)"
                    )
                sweeps.draw_rigs(rig, rel, 1)  # validate the fields before any work
                run = lambda: sweeps.monte_carlo(  # noqa: E731
                    rig, factory, rel, args.samples, x0, config, sensors, args.seed, **kw
                )
    except sweeps.SchedulerUnreachableError as exc:
        print(f"error: --address: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (UsageError, FurutaError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:
        result = run()
    except sweeps.SchedulerUnreachableError as exc:  # the --address given: bad input, not a failed sweep
        print(f"error: --address: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except FurutaError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_RUN
    rig_name = rig.name if rig is not None else str(spec)
    summary: dict[str, Any] = {
        "kind": args.kind,
        "rig": rig_name,
        "controller": name,
        "backend": args.backend,
    }
    csv_path, png_path = out / f"{args.kind}.csv", out / f"{args.kind}.png"
    errors = result.errors
    if args.kind == "success":
        result = cast(sweeps.SuccessMap, result)
        assert result.status is not None  # a sweep records it
        TT, RR = np.meshgrid(result.theta, result.rate)
        rows = [
            [f"{t:.10g}", f"{r:.10g}", int(ok), int(st), msg]
            for t, r, ok, st, msg in zip(
                TT.ravel(),
                RR.ravel(),
                result.success.ravel(),
                result.status.ravel(),
                _messages(result, TT.size),
            )
        ]
        _write_csv(csv_path, ["theta0_rad", "rate0_rad_s", "balanced", "raised", "error"], rows)
        summary.update(fraction=result.fraction, runs=int(TT.size), errors=len(errors), method=backend)
        _figure("success", png_path, {**summary, "theta": result.theta, "rate": result.rate,
                                      "success": result.success, "status": result.status})  # fmt: skip
        text = f"success map: {100 * result.fraction:.1f} % of {TT.size - len(errors)} finished runs balanced"
    elif args.kind == "roa":
        result = cast(sweeps.RoAResult, result)
        rows = [[f"{t:.10g}", int(o)] for t, o in zip(result.scanned, result.outcomes)]
        _write_csv(csv_path, ["theta_star_rad", "recovered"], rows)
        summary.update(theta_star=result.theta_star, first_failure=result.first_failure, method=backend)
        _figure("roa", png_path, {**summary, "scanned": result.scanned, "outcomes": result.outcomes})
        text = f"region of attraction: theta* = {result.theta_star:.4f} rad (first failure {result.first_failure})"
    else:
        result = cast(sweeps.MonteCarloResult, result)
        msgs = _messages(result, len(result.caught))
        rows = [
            [i, *[f"{v:.8g}" for v in f], int(c), int(s), m]
            for i, (f, c, s, m) in enumerate(zip(result.factors, result.caught, result.status, msgs))
        ]
        prefix = "factor" if result.quantity == "factor" else "value"
        _write_csv(
            csv_path, ["sample", *[f"{prefix}_{n}" for n in result.names], "caught", "raised", "error"], rows
        )
        lo, hi = result.interval
        summary.update(
            probability=result.probability, interval=[lo, hi], samples=len(result.caught), errors=len(errors)
        )
        if saved_draws is not None:
            summary.update(
                drawn=list(result.names),
                distribution="independent normal per standard error, truncated to the physical set",
                inertia=saved_draws[0].inertia,
                redrawn=saved_draws[0].redrawn,
            )
        _figure("montecarlo", png_path, {**summary, "names": result.names, "factors": result.factors,
                                         "caught": result.caught, "status": result.status,
                                         "quantity": result.quantity})  # fmt: skip
        text = f"catch probability {result.probability:.3f}, 95 % Wilson interval [{lo:.3f}, {hi:.3f}]"
    summary["files"] = {"csv": str(csv_path), "figure": str(png_path)}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{text}; rig {rig_name}, controller {name}, backend {args.backend}")
        print(f"wrote {csv_path} and {png_path}")
    for e in errors[:5]:
        print(
            f"error: run {e.index} from x0 = {list(e.state)} raised (not counted): {e.message}",
            file=sys.stderr,
        )
    return EXIT_RUN if errors else EXIT_OK


def _messages(result: Any, n: int) -> list[str]:
    msgs = [""] * n
    for e in result.errors:
        msgs[e.index] = e.message
    return msgs


if __name__ == "__main__":
    sys.exit(main())
