"""Benchmark: the NMPC's solve time per sample against the control period, for several horizons.

For each horizon ``H`` (samples) the NMPC swing-up (:mod:`furuta_pin.controllers.nmpc`) runs the
default scenario (textbook rig, encoders, the 0.092 N m limit, Ts = 10 ms) until the catch or
``--duration``; every warm-started solve is timed. Printed per horizon: the median and maximum solve
time [ms], their ratio to the period (target <= 1: the solve fits in the sample), and the
catch time. The baseline is the period itself, so the ratio is independent of the machine's load
only as far as the solve times are; the machine record is in the JSON.

Run ``python bench/nmpc.py`` (``--horizons 40,80`` to choose); JSON goes to ``bench/results/nmpc.json``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from _common import RESULTS, table, write_json


def _horizons(text: str) -> list[int]:
    try:
        values = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        values = []
    if not values or min(values) < 2:
        raise ValueError(f"--horizons must be comma-separated whole numbers >= 2, got {text!r}")
    return values


def run(horizons: list[int], duration: float) -> dict[str, Any]:
    from furuta_pin.controllers.nmpc import NMPC
    from furuta_pin.controllers.registry import DEFAULT_FALLBACK, default_lqr
    from furuta_pin.sim.scenario import Scenario, balanced, build
    from furuta_pin.sim.simulator import Simulator

    sc = Scenario(controller="lqr", duration=duration)
    model, _, cfg, sensors = build(sc)
    rows = []
    for h in horizons:
        ctrl = NMPC(model, default_lqr(model), horizon=h, fallback=DEFAULT_FALLBACK)
        log = Simulator(model, ctrl, cfg, sensors).run(np.array(sc.x0))
        rep = ctrl.report()
        rows.append(
            {
                "horizon": h,
                "solves": rep["solves"],
                "median_ms": 1e3 * rep.get("solve_median_s", math.nan),
                "max_ms": 1e3 * rep.get("solve_max_s", math.nan),
                "period_ms": 1e3 * cfg.ts,
                "median_over_period": rep.get("solve_median_s", math.nan) / cfg.ts,
                "max_over_period": rep.get("solve_max_s", math.nan) / cfg.ts,
                "fits": rep.get("fits_in_period", False),
                "t_catch": ctrl.t_catch,
                "balanced": balanced(log),
            }
        )
    return {"rows": rows}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--horizons", default="40,80", help="horizons [samples], comma-separated (default 40,80)")
    p.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s] (default 3)")
    p.add_argument("--json", default=str(RESULTS / "nmpc.json"), help="where to write the JSON record")
    args = p.parse_args(argv)
    try:
        horizons = _horizons(args.horizons)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not (math.isfinite(args.duration) and args.duration > 0):
        print(f"error: --duration must be a finite number > 0 [s], got {args.duration!r}", file=sys.stderr)
        return 2
    out = run(horizons, args.duration)
    cols = [
        "horizon",
        "solves",
        "median_ms",
        "max_ms",
        "period_ms",
        "median_over_period",
        "max_over_period",
        "fits",
        "t_catch",
    ]
    print(table(cols, [[r[c] for c in cols] for r in out["rows"]]))
    write_json(Path(args.json), out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
