"""The swing-up comparison per preset rig: energy laws, the optimal swing-up and NMPC, with encoders on.

For each rig and controller: the catch time and peak torque of the default start
``x0 = (0, pi - 0.1, 0, 0)``, and the share of the standard grid of starts
``(0, pi + a, 0, r)``, ``a`` in ``linspace(-0.5, 0.5, n)``, ``r`` in ``linspace(-2, 2, n)``
(docs/simulation.md), that ends balanced (``|theta_pend| < 0.05 rad`` over the last 2 s). Every run
is the simulator's loop with the rig's encoders, backward-difference rates, torque limit and declared
friction, at the rig's sample period.

Run ``python scripts/compare_swingups.py`` (``--grid 3 --duration 8`` by default; ``--rigs`` and
``--controllers`` to choose); prints a Markdown table and writes JSON next to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from furuta_pin.description.rig import preset_names
from furuta_pin.sim.scenario import DEFAULT_X0, Scenario, balanced, build, plant_components, supervisor_of
from furuta_pin.sim.simulator import Plant, Simulator

ENERGY_LAWS = ("textbook_window", "astrom", "speed_gradient")
DEFAULT_CONTROLLERS = (*ENERGY_LAWS, "optimal", "nmpc")


def run_one(rig: str, controller: str, x0: tuple[float, ...], duration: float) -> dict[str, object]:
    """One run: catch time, peak torque, balanced."""
    sc = Scenario(rig=rig, controller=controller, x0=x0, duration=duration)  # type: ignore[arg-type]
    model, ctrl, cfg, sensors = build(sc)
    log = Simulator(Plant(model, plant_components(sc, model)), ctrl, cfg, sensors).run(np.array(x0))
    sup = supervisor_of(ctrl)
    return {
        "t_catch": None if sup is None else sup.t_catch,
        "peak_torque": float(np.max(np.abs(log.tau))),
        "balanced": balanced(log),
    }


def row(rig: str, controller: str, n: int, duration: float) -> dict[str, object]:
    """The table row of one rig and controller."""
    t0 = time.perf_counter()
    nominal = run_one(rig, controller, DEFAULT_X0, duration)
    ok = []
    for a in np.linspace(-0.5, 0.5, n):
        for r in np.linspace(-2.0, 2.0, n):
            ok.append(bool(run_one(rig, controller, (0.0, math.pi + a, 0.0, r), duration)["balanced"]))
    return {
        "rig": rig,
        "controller": controller,
        **nominal,
        "grid_success": float(np.mean(ok)),
        "grid": n,
        "wall_s": time.perf_counter() - t0,
    }


def markdown(rows: list[dict[str, object]]) -> str:
    """The comparison as a Markdown table."""
    lines = [
        "| rig | swing-up | catch [s] | balanced | peak torque [N m] | grid success |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        tc = "none" if r["t_catch"] is None else f"{r['t_catch']:.3f}"
        lines.append(
            f"| {r['rig']} | {r['controller']} | {tc} | {'yes' if r['balanced'] else 'no'} | "
            f"{r['peak_torque']:.4g} | {100 * float(r['grid_success']):.0f} % of {r['grid']}x{r['grid']} |"  # type: ignore[arg-type]
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line; returns the exit status."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rigs", default=",".join(preset_names()), help="comma-separated presets (default all)")
    p.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS), help="comma-separated names")
    p.add_argument("--grid", type=int, default=3, help="grid points per axis (default 3)")
    p.add_argument("--duration", type=float, default=8.0, help="simulated time per run [s] (default 8)")
    p.add_argument("--out", default="furuta_out/compare_swingups.json", help="JSON output path")
    args = p.parse_args(argv)
    rigs = [r for r in args.rigs.split(",") if r]
    names = [c for c in args.controllers.split(",") if c]
    bad = [r for r in rigs if r not in preset_names()]
    if bad or args.grid < 1 or not (math.isfinite(args.duration) and args.duration > 2.0):
        print(
            f"error: --rigs must name presets ({', '.join(preset_names())}), --grid >= 1 and --duration > 2 s; "
            f"got rigs {bad or rigs}, grid {args.grid}, duration {args.duration}",
            file=sys.stderr,
        )
        return 2
    rows = []
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for rig in rigs:
        for name in names:
            rows.append(row(rig, name, args.grid, args.duration))
            print(markdown(rows[-1:]).splitlines()[-1], flush=True)
            out.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
