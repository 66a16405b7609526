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

Values may start with a minus sign: ``--poles -12.2+11.87j,-12.2-11.87j,-2.73,-1.82``
(``--poles=...`` works too).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from typing import Any

import numpy as np

from .errors import DesignError, FurutaError
from .linear import (
    Margins,
    check_controllable,
    check_weights,
    discrete_loop_margins,
    dlqr_gain,
    flat_constants,
    linearise,
    loop_margins,
    lqr_gain,
    lqrd,
    sampling_limit,
    unstable_pole,
    zoh,
)
from .model import FurutaModel, load_model
from .rig import DEFAULT_RIG

__all__ = ["METHODS", "design", "main"]

logger = logging.getLogger(__name__)

METHODS = ("lqr", "dlqr", "lqrd", "lqi", "flat", "place")
_DISCRETE = ("dlqr", "lqrd", "lqi")


class _UsageError(FurutaError, ValueError):
    """A command-line value could not be parsed."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one ``error: ...`` line (raised, then printed by :func:`main`)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Raise instead of printing the usage and exiting."""
        raise _UsageError(message)


_VALUED = ("--ts", "--Q", "--R", "--poles", "--flat")


def _attach_values(argv: list[str]) -> list[str]:
    """Join ``--Q -1,1,1,1`` into ``--Q=-1,1,1,1`` so that values may start with a minus sign."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if (
            tok in _VALUED
            and nxt is not None
            and len(nxt) > 1
            and nxt[0] == "-"
            and (nxt[1].isdigit() or nxt[1] == ".")
        ):
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def _floats(text: str, option: str) -> list[float]:
    try:
        values = [float(t) for t in text.replace(" ", "").split(",") if t != ""]
    except ValueError:
        raise _UsageError(f"{option} must be comma-separated numbers, got {text!r}") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise _UsageError(f"{option} must be comma-separated finite numbers, got {text!r}")
    return values


def _poles(text: str) -> list[complex]:
    try:
        values = [complex(t.replace("i", "j")) for t in text.replace(" ", "").split(",") if t != ""]
    except ValueError:
        raise _UsageError(
            f"--poles must be comma-separated numbers such as -3,-4,-5+2j,-5-2j, got {text!r}"
        ) from None
    return values


def _pairs(values: np.ndarray) -> list[list[float]]:
    return [
        [float(np.real(z)), float(np.imag(z))] for z in np.sort_complex(np.asarray(values, dtype=complex))
    ]


def _finite(value: float | None) -> float | None:
    """JSON has no inf or nan: those become ``null``."""
    return None if value is None or not math.isfinite(value) else float(value)


def _margins_dict(m: Margins) -> dict[str, float | None]:
    return {
        "gain_margin": _finite(m.gain_margin),
        "gain_margin_lower": _finite(m.gain_margin_lower),
        "phase_margin_deg": _finite(m.phase_margin_deg),
        "gain_crossover": _finite(m.gain_crossover),
        "stability_margin": _finite(m.stability_margin),
        "delay_margin": _finite(m.delay_margin),
        "ts": m.ts,
    }


def design(
    model: FurutaModel,
    method: str,
    *,
    ts: float | None = None,
    Q: list[float] | None = None,
    R: list[float] | None = None,
    poles: list[complex] | None = None,
    flat: list[float] | None = None,
) -> dict[str, Any]:
    """Design a gain for ``model`` about the upright and analyse it; returns a JSON-ready dict.

    Keys: ``rig``, ``inertia_model``, ``method``, ``ts``, ``state``, ``A``, ``B``,
    ``open_loop_poles``, ``K``, ``closed_loop_poles``, and with ``ts``
    ``closed_loop_poles_z``, ``margins_discrete`` and ``sampling_limit``; ``margins``
    (continuous loop) for the continuous methods; ``flat`` for ``flat``.

    Raises:
        DesignError: bad weights, poles or ``ts``; a rig that is not controllable.
    """
    from .controllers.flatness import FlatnessController
    from .controllers.lqi import augmented_discrete, lqi_gain
    from .controllers.pole_placement import check_poles, place_gain

    if method not in METHODS:
        raise DesignError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    if ts is not None and not (math.isfinite(ts) and ts > 0.0):
        raise DesignError(f"--ts must be a sample period > 0 [s], got {ts!r}")
    if ts is None and method in _DISCRETE:
        if model.rig is None:
            raise DesignError(f"--ts is required for --method {method} on a rig loaded from a URDF")
        ts = float(model.rig.ts)
    A, B = linearise(model)
    check_controllable(A, B, f"the upright linearisation of {_rig_name(model)}")
    n = 5 if method == "lqi" else 4
    Qv = [1.0] * n if Q is None else Q
    Rv = [1.0] if R is None else R
    if method in ("lqr", "dlqr", "lqrd", "lqi"):
        if len(Qv) not in (n, n * n):
            raise DesignError(
                f"--Q must hold {n} diagonal entries (or {n * n} for the full matrix), got {len(Qv)}"
            )
        if len(Rv) != 1:
            raise DesignError(f"--R must be one number (single input), got {len(Rv)}")
        Qm = np.diag(Qv) if len(Qv) == n else np.array(Qv).reshape(n, n)
        Qm, Rm = check_weights(Qm, np.array([[Rv[0]]]), n, 1)
    out: dict[str, Any] = {
        "rig": _rig_name(model),
        "inertia_model": model.inertia_model,
        "method": method,
        "ts": ts,
        "state": ["theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend"]
        + (["int_theta_arm"] if n == 5 else []),
        "A": A.tolist(),
        "B": B.reshape(-1).tolist(),
        "open_loop_poles": _pairs(np.linalg.eigvals(A)),
    }
    if method == "lqr":
        K, _ = lqr_gain(A, B, Qm, Rm)
    elif method == "dlqr":
        Ad, Bd = zoh(A, B, ts)
        K, _ = dlqr_gain(Ad, Bd, Qm, Rm)
    elif method == "lqrd":
        K, _ = lqrd(A, B, Qm, Rm, ts)
    elif method == "lqi":
        K5, _ = lqi_gain(A, B, Qm, Rm, ts)
        K = K5[None, :]
    elif method == "place":
        if poles is None:
            raise DesignError("--method place needs --poles=p1,p2,p3,p4")
        p = check_poles(poles, 4)
        K = place_gain(A, B, p) if ts is None else place_gain(*zoh(A, B, ts), np.exp(p * ts))
        if ts is not None:
            out["designed_as"] = "discrete (z = exp(s ts) on the zero-order-hold model)"
    else:  # flat
        if flat is None or len(flat) != 4:
            raise DesignError("--method flat needs --flat kv,beta,kd,kp (four numbers)")
        fc = flat_constants(A, B)
        ctrl = FlatnessController.from_gains(fc, *flat)
        K = ctrl.K[None, :]
        out["flat"] = {"a": fc.a, "b": fc.b, "c": fc.c, "d": fc.d, "h": fc.h, "d(a+bh)": fc.gain}
    K = np.asarray(K, dtype=float).reshape(1, -1)
    out["K"] = K.reshape(-1).tolist()
    if method == "lqi":
        Ad5, Bd5 = augmented_discrete(A, B, ts)
        z = np.linalg.eigvals(Ad5 - Bd5 @ K)
        out["closed_loop_poles"] = _pairs(np.log(z.astype(complex)) / ts)
        out["closed_loop_poles_z"] = _pairs(z)
        out["margins_discrete"] = _margins_dict(discrete_loop_margins(Ad5, Bd5, K, ts))
    else:
        if method in _DISCRETE or (method == "place" and ts is not None):
            Ad, Bd = zoh(A, B, ts)
            z = np.linalg.eigvals(Ad - Bd @ K)
            out["closed_loop_poles"] = _pairs(np.log(z.astype(complex)) / ts)
        else:
            out["closed_loop_poles"] = _pairs(np.linalg.eigvals(A - B @ K))
            out["margins"] = _margins_dict(loop_margins(A, B, K))
        if ts is not None:
            Ad, Bd = zoh(A, B, ts)
            out["closed_loop_poles_z"] = _pairs(np.linalg.eigvals(Ad - Bd @ K))
            out["margins_discrete"] = _margins_dict(loop_margins(A, B, K, ts))
    if ts is not None:
        lim = sampling_limit(unstable_pole(A), ts)
        out["sampling_limit"] = {
            "omega_s": lim.omega_s,
            "omega_a": lim.omega_a,
            "s_min": lim.s_min,
            "r": lim.r,
            "phase_margin_deg": lim.phase_margin_deg,
        }
    stable = max(pr[0] for pr in out["closed_loop_poles"]) < 0.0
    out["stable"] = bool(stable)
    if "closed_loop_poles_z" in out:
        out["stable_sampled"] = bool(max(math.hypot(*pr) for pr in out["closed_loop_poles_z"]) < 1.0)
        stable = stable and out["stable_sampled"]
    logger.debug("design %s on %s: stable %s", method, out["rig"], stable)
    return out


def _rig_name(model: FurutaModel) -> str:
    return model.rig.name if model.rig is not None else str(model.description.source)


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
    parser = _Parser(
        prog="python -m furuta_pin.design",
        description="Design a linear stabiliser about the upright and print its analysis.",
        epilog="Poles are comma-separated complex numbers: --poles -3,-4,-5+2j,-5-2j",
    )
    parser.add_argument("--rig", default=DEFAULT_RIG, help="preset name or URDF path (default: %(default)s)")
    parser.add_argument("--inertia", choices=("physical", "planar"), default=None, help="inertia assumption")
    parser.add_argument(
        "--ts", type=str, default=None, help="sample period [s] (default for discrete methods: the rig's)"
    )
    parser.add_argument("--method", default="lqr", help=f"one of {', '.join(METHODS)} (default: lqr)")
    parser.add_argument("--Q", default=None, help="diagonal of Q, package state order (lqi: 5 entries)")
    parser.add_argument("--R", default=None, help="input weight R (default 1)")
    parser.add_argument(
        "--poles", default=None, help="closed-loop poles [1/s] for place, e.g. -3,-4,-5+2j,-5-2j"
    )
    parser.add_argument("--flat", default=None, help="kv,beta,kd,kp for the flatness design (Table 15.2)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    try:
        args = parser.parse_args(_attach_values(list(sys.argv[1:] if argv is None else argv)))
        ts = None
        if args.ts is not None:
            ts = _floats(args.ts, "--ts")
            if len(ts) != 1 or ts[0] <= 0.0:
                raise _UsageError(f"--ts must be one sample period > 0 [s], got {args.ts!r}")
            ts = ts[0]
        model = load_model(args.rig, inertia_model=args.inertia)
        result = design(
            model,
            args.method,
            ts=ts,
            Q=None if args.Q is None else _floats(args.Q, "--Q"),
            R=None if args.R is None else _floats(args.R, "--R"),
            poles=None if args.poles is None else _poles(args.poles),
            flat=None if args.flat is None else _floats(args.flat, "--flat"),
        )
    except (FurutaError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
    else:
        _print_text(result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
