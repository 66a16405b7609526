"""Every registry controller on every preset, with the run's default flags.

Each cell is ``python -m furuta_pin.sim --rig R --controller C`` (the rig's own period, torque
limit, encoders, friction and compensation) from the law's natural start: hanging
(:data:`furuta_pin.sim.scenario.DEFAULT_X0`) for a swing-up, ``theta_pend = 0.05`` rad at rest for
a stabiliser alone. It prints one row per controller and rig: caught (and when), balanced
(``|theta_pend| < 0.05`` rad over the last 2 s), the final ``|theta_pend|``, the peak torque,
or the one line with which the run was refused or stopped. Run::

    python bench/controllers_everyrig.py
    python bench/controllers_everyrig.py --controllers smooth,io_linearising --rigs kasahara --duration 6

The planners (``optimal``, ``nmpc``) are left out unless named (``--controllers optimal``): each
solves an optimal-control problem per rig and takes minutes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

#: Controllers that balance alone (no swing-up, no supervisor): started near the upright.
STABILISERS = ("lqr", "dlqr", "table_15_3a", "io_linearising")

#: A stabiliser's start [rad]: the pendulum 0.05 rad from the upright, everything at rest.
STABILISER_TILT = 0.05

#: Controllers that plan (crocoddyl) and take minutes per rig: only when named.
PLANNERS = ("optimal", "nmpc")


def natural_start(controller: str) -> tuple[float, float, float, float]:
    """The start state of a controller's natural run: near the upright for a stabiliser, else hanging."""
    from furuta_pin.sim.scenario import DEFAULT_X0

    return (0.0, STABILISER_TILT, 0.0, 0.0) if controller in STABILISERS else DEFAULT_X0


def run_cell(rig: str, controller: str, duration: float = 15.0) -> dict[str, Any]:
    """One run of the table: ``{"rig", "controller", "outcome", ...}``.

    ``outcome`` is ``"ok"`` (caught, for a supervised law, and balanced), ``"failed"`` (ran to the
    end without), ``"refused"`` (refused before the run) or ``"stopped"`` (the run left the
    floating-point range or the law's domain).
    """
    from furuta_pin.errors import ControllerError, FurutaError, SimulationError
    from furuta_pin.sim.scenario import Scenario, run_scenario, supervisor_of

    sc = Scenario(rig=rig, controller=controller, x0=natural_start(controller), duration=duration)
    row: dict[str, Any] = {"rig": rig, "controller": controller}
    t0 = time.perf_counter()
    try:
        res = run_scenario(sc)
    except (SimulationError, ControllerError) as exc:
        stage = "stopped" if isinstance(exc, SimulationError) or "during" in str(exc) else "refused"
        row.update(outcome=stage, message=str(exc).splitlines()[0], wall=time.perf_counter() - t0)
        return row
    except FurutaError as exc:
        row.update(outcome="refused", message=str(exc).splitlines()[0], wall=time.perf_counter() - t0)
        return row
    supervised = supervisor_of(res.controller) is not None
    e = (res.log.x[:, 1] + math.pi) % (2.0 * math.pi) - math.pi
    ok = res.balanced and (res.caught or not supervised)
    row.update(
        outcome="ok" if ok else "failed",
        caught=res.caught if supervised else None,
        t_catch=res.t_catch,
        balanced=res.balanced,
        final_abs_pend=float(abs(e[-1])),
        max_abs_torque=res.max_abs_torque,
        torque_limit=None if res.decisions is None else res.decisions.torque_limit,
        wall=time.perf_counter() - t0,
    )
    return row


def _cell_text(row: dict[str, Any]) -> list[str]:
    if row["outcome"] in ("refused", "stopped"):
        return [row["outcome"], "", "", "", "", row["message"][:110]]
    caught = "-" if row["caught"] is None else ("yes" if row["caught"] else "no")
    t = "" if row["t_catch"] is None else f"{row['t_catch']:.2f}"
    return [
        row["outcome"],
        caught,
        t,
        "yes" if row["balanced"] else "no",
        f"{row['final_abs_pend']:.3g}",
        f"{row['max_abs_torque']:.3g}",
    ]


def main(argv: list[str] | None = None) -> int:
    """Run the table and print it; 0 always (a measurement, not a test)."""
    from _common import table

    from furuta_pin.controllers.registry import controller_names
    from furuta_pin.description.rig import PRESETS

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--controllers", default=None, help="comma-separated names (default: all but the planners)"
    )
    p.add_argument("--rigs", default=None, help="comma-separated presets (default: all)")
    p.add_argument("--duration", type=float, default=15.0, help="simulated time [s] (default 15)")
    p.add_argument("--json", type=Path, default=None, help="also write the rows to this JSON file")
    args = p.parse_args(argv)
    names = (
        args.controllers.split(",")
        if args.controllers
        else [n for n in controller_names() if n not in PLANNERS]
    )
    rigs = args.rigs.split(",") if args.rigs else list(PRESETS)
    rows = []
    for name in names:
        for rig in rigs:
            row = run_cell(rig, name, args.duration)
            rows.append(row)
            print(f"  {name:20s} {rig:17s} {' | '.join(_cell_text(row))}  ({row['wall']:.1f} s)", flush=True)
    print()
    headers = ["controller", "rig", "outcome", "caught", "t_catch [s]", "balanced", "|pend| end", "peak tau"]
    print(table(headers, [[r["controller"], r["rig"], *_cell_text(r)[:6]] for r in rows]))
    good = sum(r["outcome"] == "ok" for r in rows)
    refused = sum(r["outcome"] == "refused" for r in rows)
    print(
        f"\n{good} of {len(rows)} ok, {refused} refused before the run, {len(rows) - good - refused} failed"
    )
    if args.json is not None:
        args.json.write_text(json.dumps({"rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
