"""Command line: design a linear stabiliser for a rig and print its linear analysis.

``python -m furuta_pin.design --rig NAME|URDF --method lqr|dlqr|lqrd|lqi|flat|place``
linearises the rig about the upright, designs the gain and prints ``A``, ``B``,
the open-loop poles, the gain ``K``, the closed-loop poles and, with a sample
period, the margins of the sampled loop and the Table 15.4 bound.

Conventions: the state is the package's ``(theta_arm, theta_pend, dtheta_arm,
dtheta_pend)`` (``--Q`` weighs it in that order; for ``lqi`` a fifth entry weighs
the arm-angle integral); ``u = -K x`` is the arm torque [N m]. Closed-loop poles
are continuous (1/s); for a discrete design they are the equivalents
``log(z) / ts`` of the sampled loop's eigenvalues ``z`` (also printed). In
``--json`` every pole is an ``[re, im]`` pair.

``--method trajopt`` is not a linear design: it optimises the swing-up of
:mod:`furuta_pin.controllers.optimal` from ``--x0`` (default hanging, 0.1 rad off) over
``--horizon`` samples (default the minimum time) and prints its JSON record ``t``, ``x``,
``u``, ``K`` (docs/optimal_control.md); a horizon that cannot reach exits 2.

Values may start with a minus sign: ``--poles -12.2+11.87j,-12.2-11.87j,-2.73,-1.82``
(``--poles=...`` works too).
"""

from __future__ import annotations

import json
import logging
import os
import sys
from typing import Any

import numpy as np

from furuta_pin.cli import EXIT_USAGE, Parser, UsageError, attach_values, floats, given_flags, guard_paths
from furuta_pin.description.rig import DEFAULT_RIG
from furuta_pin.design.methods import METHODS, design
from furuta_pin.errors import FurutaError
from furuta_pin.model.dynamics import load_model

__all__ = ["main"]

logger = logging.getLogger(__name__)

_VALUED = ("--ts", "--Q", "--R", "--poles", "--flat", "--x0")
_WEIGHTED = ("lqr", "dlqr", "lqrd", "lqi")
# The methods that read each design option; given to another method it would be ignored.
_READ_BY = {
    "--Q": _WEIGHTED,
    "--R": _WEIGHTED,
    "--poles": ("place",),
    "--flat": ("flat",),
    "--x0": ("trajopt",),
    "--horizon": ("trajopt",),
}


def _refuse_unread(method: str, given: set[str]) -> None:
    """Refuse a design option the chosen method does not read, naming both."""
    if method not in METHODS:
        return  # design() names the valid methods
    for flag, readers in _READ_BY.items():
        if flag in given and method not in readers:
            raise UsageError(f"--method {method} conflicts with {flag}: only {', '.join(readers)} read it")


#: The trajectory-optimisation path (not a linear design): ``--method trajopt`` writes t, x, u, K.
TRAJOPT = "trajopt"


def _trajopt(model: Any, ts: float | None, x0_text: str | None, horizon: int | None) -> dict[str, Any]:
    """The optimal swing-up's trajectory record (controllers/optimal.py) of ``model``."""
    from furuta_pin.controllers.optimal import minimum_horizon, plan
    from furuta_pin.sim.scenario import DEFAULT_X0

    x0 = np.array(DEFAULT_X0 if x0_text is None else floats(x0_text, "--x0"), dtype=float)
    if x0.shape != (4,):
        raise UsageError(f"--x0 must be 4 comma-separated numbers a,b,c,d, got {x0_text!r}")
    if horizon is None:
        traj = minimum_horizon(model, x0, ts=ts)
    else:
        if horizon < 1:
            raise UsageError(f"--horizon must be a whole number of samples >= 1, got {horizon}")
        traj = plan(model, x0, horizon, ts=ts)
        if not traj.reached:
            from furuta_pin.controllers.optimal import horizon_error

            raise horizon_error(model, x0, horizon, traj.dt / traj.hold, {"ts": ts})
    rec: dict[str, Any] = {"rig": model.rig.name if model.rig is not None else str(model.description.source)}
    rec.update(
        {
            "method": TRAJOPT,
            "x0": x0.tolist(),
            "state": ["theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend"],
        }
    )
    rec.update(traj.as_dict())
    return rec


def _poles(text: str) -> list[complex]:
    try:
        values = [complex(t.replace("i", "j")) for t in text.replace(" ", "").split(",") if t != ""]
    except ValueError:
        raise UsageError(
            f"--poles must be comma-separated numbers such as -3,-4,-5+2j,-5-2j, got {text!r}"
        ) from None
    return values


def _fmt_poles(pairs: list[list[float]]) -> str:
    return ", ".join(f"{re:.6g}{im:+.6g}j" if im != 0.0 else f"{re:.6g}" for re, im in pairs)


def _num(value: float | None, missing: str = "n/a") -> str:
    return missing if value is None else format(value, ".4g")


def _print_text(r: dict[str, Any]) -> None:
    with np.printoptions(precision=6, linewidth=110):
        _print_text_body(r)


def _print_text_body(r: dict[str, Any]) -> None:
    print(f"rig: {r['rig']} ({r['inertia_model']} inertia), method: {r['method']}, ts: {r['ts']}")
    print(f"state: ({', '.join(r['state'])}), u = -K x [N m]")
    print("A =")
    print(np.array(r["A"]))
    print("B =", np.array(r["B"]))
    print("open-loop poles:", _fmt_poles(r["open_loop_poles"]))
    if "flat" in r:
        f = r["flat"]
        print(
            f"flat output y = theta_arm + h theta_pend: h = {f['h']:.6g}, d(a+bh) = {f['d(a+bh)']:.6g}, b = {f['b']:.6g}"
        )
    print("K =", np.array(r["K"]))
    print("closed-loop poles [1/s]:", _fmt_poles(r["closed_loop_poles"]), "" if r["stable"] else "(UNSTABLE)")
    if "closed_loop_poles_z" in r:
        print(
            "closed-loop poles z:",
            _fmt_poles(r["closed_loop_poles_z"]),
            "" if r["stable_sampled"] else "(UNSTABLE when sampled)",
        )
    for key, label in (("margins", "continuous loop"), ("margins_discrete", "discrete loop")):
        if key in r:
            m = r[key]
            print(
                f"margins ({label}, at the plant input): gain x{_num(m['gain_margin_lower'])} .. "
                f"x{_num(m['gain_margin'], 'inf')}, phase {_num(m['phase_margin_deg'])} deg at "
                f"{_num(m['gain_crossover'])} rad/s, delay margin {_num(m['delay_margin'])} s, "
                f"stability margin {_num(m['stability_margin'])}"
            )
    if "sampling_limit" in r:
        s = r["sampling_limit"]
        print(
            f"sampling limit (15.27)-(15.31): omega_s {s['omega_s']:.6g} rad/s, Omega_a {s['omega_a']:.6g} rad/s, "
            f"S_min {s['s_min']:.5g}, r {s['r']:.4g}, K_f {s['phase_margin_deg']:.6g} deg"
        )


def main(argv: list[str] | None = None) -> int:
    """Command line entry point; see the module docstring. Returns the exit status."""
    parser = Parser(
        prog="python -m furuta_pin.design",
        description="Design a linear stabiliser about the upright and print its analysis.",
        epilog="Poles are comma-separated complex numbers: --poles -3,-4,-5+2j,-5-2j",
    )
    parser.add_argument("--rig", default=DEFAULT_RIG, help="preset name or URDF path (default: %(default)s)")
    parser.add_argument("--inertia", choices=("physical", "planar"), default=None, help="inertia assumption")
    parser.add_argument(
        "--ts", type=str, default=None, help="sample period [s] (default for discrete methods: the rig's)"
    )
    parser.add_argument(
        "--method", default="lqr", help=f"one of {', '.join(METHODS)}, or {TRAJOPT} (default: lqr)"
    )
    parser.add_argument(
        "--x0", default=None, help="trajopt: start state a,b,c,d (default hanging, 0.1 rad off)"
    )
    parser.add_argument(
        "--horizon", type=int, default=None, help="trajopt: horizon [samples] (default minimum time)"
    )
    parser.add_argument("--Q", default=None, help="diagonal of Q, package state order (lqi: 5 entries)")
    parser.add_argument("--R", default=None, help="input weight R (default 1)")
    parser.add_argument(
        "--poles", default=None, help="closed-loop poles [1/s] for place, e.g. -3,-4,-5+2j,-5-2j"
    )
    parser.add_argument("--flat", default=None, help="kv,beta,kd,kp for the flatness design (Table 15.2)")
    parser.add_argument(
        "--model", default=None, help="an identified model (identify --save-model DIR): its URDF and period"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    try:
        argv = attach_values(list(sys.argv[1:] if argv is None else argv), _VALUED)
        args = parser.parse_args(argv)
        _refuse_unread(args.method, given_flags(argv))
        if os.path.lexists(args.rig):
            guard_paths(inputs=[args.rig])  # a URDF file: regular and size-capped (a missing one: the loader)
        ts: float | None = None
        if args.ts is not None:
            periods = floats(args.ts, "--ts")
            if len(periods) != 1 or periods[0] <= 0.0:
                raise UsageError(f"--ts must be one sample period > 0 [s], got {args.ts!r}")
            ts = periods[0]
        saved = None
        if args.model is not None:
            from furuta_pin.identify.saved_model import load_saved_model

            saved = load_saved_model(args.model)
            model = saved.simulation_model()
            if ts is None and args.method in ("dlqr", "lqrd"):
                ts = saved.ts
        else:
            model = load_model(args.rig, inertia_model=args.inertia)
        if args.method == TRAJOPT:
            print(json.dumps(_trajopt(model, ts, args.x0, args.horizon)))
            return 0
        result = design(
            model,
            args.method,
            ts=ts,
            Q=None if args.Q is None else floats(args.Q, "--Q"),
            R=None if args.R is None else floats(args.R, "--R"),
            poles=None if args.poles is None else _poles(args.poles),
            flat=None if args.flat is None else floats(args.flat, "--flat"),
        )
    except (FurutaError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if saved is not None:
        # the linearisation is of the rigid bodies; the effects are listed, not linearised
        result["model"] = str(saved.folder)
        result["effects_not_in_design"] = [e.effect.name for e in saved.effects]
    if args.json:
        print(json.dumps(result))
    else:
        _print_text(result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
