"""Benchmark: one closed-loop run of the default scenario, package against MuJoCo and SciPy.

The scenario: the default scenario of :mod:`furuta_pin.sim.scenario` (the textbook rig
from ``x0 = (0, pi - 0.1, 0, 0)`` under the registry's default controller: the
supervisor ``textbook_window``: the textbook swing-up (15.10), the catch window
``|e| < 0.3 rad``, ``|de| < 4 rad/s`` and the Table 15.3a stabiliser), but for 10 s, with control at 1 kHz, RK4 at 1 ms, exact
measurement (no encoders, so that all three runs see the same state) and the
rig's torque limit. The same model and the same
controller object run these ways:

* ``package``: :class:`furuta_pin.sim.simulator.Simulator` as a user calls it (its default
  engine ``"compiled"``: the controller's compiled kernel and the compiled dynamics in one loop);
* ``package per-sample``: the Simulator with ``engine="step"``: the control law called from
  Python at every sample (as in the MuJoCo loop), each sample's RK4 substeps one compiled call;
* ``package pinocchio``: the Simulator with ``engine="pinocchio"``, the reference (Pinocchio's
  ABA in every RK4 stage);
* ``package fast loop``: the same minimal loop as the MuJoCo one, with the
  package's compiled sample step :meth:`furuta_pin.sim.compiled.FastDynamics.step` as the physics;
* ``mujoco``: the rig's MJCF (:mod:`furuta_pin.description.mjcf`), ``opt.integrator = RK4``,
  ``timestep = 1 ms``, the torque through ``data.ctrl``, one ``mj_step`` per substep, the
  control law called from Python at every sample (MuJoCo has no compiled controller);
* ``scipy``: ``solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12) per sample on the
  closed-form physical model written in plain Python.

Both sides use :func:`furuta_pin.description.mjcf.mujoco_rig` (the pendulum's zero axial moment
floored at 2e-15 kg m^2, which MuJoCo needs), so the model is one model.

Figures: wall time of each run (minimum over ``--repeat`` interleaved rounds),
the ratios ``package / mujoco`` (target <= 0.5) and ``package / scipy``, and the
real-time factor (simulated / wall time). Agreement: the largest state difference
over the first second and the final-state difference after 10 s; since the swing-up is
chaotic, the largest finite-time Lyapunov exponent is estimated from two package
runs 1e-9 apart, and the expected amplification of a 1e-15 difference is reported.

Run ``python bench/single.py`` (needs ``pip install '.[bench]'``); JSON goes to
``bench/results/single.json``.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _common import RESULTS, once, table, write_json

TARGET_RATIO = 0.5
AGREE_TOL = 1e-6  # final-state agreement required of package vs MuJoCo


#: The controller timed by default: the textbook supervisor (15.10) + catch window + Table 15.3a,
#: which has a compiled kernel. (The registry's default, ``auto``, has none yet: with it the
#: package runs per sample, engine ``step``, which the table then says.)
BENCH_CONTROLLER = "textbook_window"
ENGINES_USED: dict[str, str] = {}


def make(name: str | None, model: Any) -> Any:
    """The registry's controller ``name`` (default :data:`BENCH_CONTROLLER`)."""
    from furuta_pin.controllers.registry import make_controller

    return make_controller(BENCH_CONTROLLER if name is None else name, model)


def run_package(
    model: Any,
    ctl: Any,
    x0: np.ndarray,
    ts: float,
    duration: float,
    h: float,
    lim: float,
    engine: str = "compiled",
) -> np.ndarray:
    from furuta_pin.sim.simulator import SimConfig, Simulator

    cfg = SimConfig(ts=ts, duration=duration, substep=h, saturation=lim, engine=engine)  # type: ignore[arg-type]
    log = Simulator(model, ctl, cfg).run(x0)
    ENGINES_USED[engine] = log.meta["engine"]  # the engine that ran (a fallback says so)
    return log.x


def run_mujoco(mj: Any, ctl: Any, x0: np.ndarray, ts: float, duration: float, lim: float) -> np.ndarray:
    import mujoco

    data = mujoco.MjData(mj)
    data.qpos[:] = x0[:2]
    data.qvel[:] = x0[2:]
    n = max(1, int(round(duration / ts)))
    m = max(1, int(round(ts / mj.opt.timestep)))
    out = np.empty((n + 1, 4))
    ctl.reset()
    step, qpos, qvel, ctrl = mujoco.mj_step, data.qpos, data.qvel, data.ctrl
    for k in range(n + 1):
        x = np.concatenate((qpos, qvel))
        out[k] = x
        if k == n:
            break
        u = float(ctl(k * ts, x))
        ctrl[0] = min(max(u, -lim), lim)
        for _ in range(m):
            step(mj, data)
    return out


def run_fast_loop(
    fast: Any, ctl: Any, x0: np.ndarray, ts: float, duration: float, h: float, lim: float
) -> np.ndarray:
    """The MuJoCo loop above with the package's compiled sample step (furuta_pin.sim.compiled) as the physics."""
    n = max(1, int(round(duration / ts)))
    m = max(1, int(round(ts / h)))
    out = np.empty((n + 1, 4))
    x = np.array(x0, dtype=float)
    ctl.reset()
    step = fast.step
    for k in range(n + 1):
        out[k] = x
        if k == n:
            break
        u = float(ctl(k * ts, x))
        x = step(x, min(max(u, -lim), lim), h, m)
    return out


def closed_form_rhs(rig: Any) -> Callable[[float, np.ndarray, float], list[float]]:
    """``xdot`` of the physical model in closed form (15.9 plus the pendulum's Jyy, Jzz), scalar math."""
    I0, L0, m1, l1, g = rig.arm_inertia, rig.arm_length, rig.pend_mass, rig.pend_com, rig.g
    jxx, jyy, jzz = rig.pend_inertia
    base, beta, k12 = I0 + m1 * L0**2 + jzz, m1 * l1**2 + jyy - jzz, m1 * l1 * L0
    m22, mgl = jxx + m1 * l1**2, m1 * g * l1
    sin, cos = math.sin, math.cos

    def f(t: float, x: np.ndarray, u: float) -> list[float]:
        _, p, va, vp = x
        s, c = sin(p), cos(p)
        m11 = base + beta * s * s
        m12 = k12 * c
        dm11 = 2.0 * beta * s * c
        r1 = u - dm11 * va * vp + k12 * s * vp * vp
        r2 = 0.5 * dm11 * va * va + mgl * s
        det = m11 * m22 - m12 * m12
        return [va, vp, (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det]

    return f


def run_scipy(rig: Any, ctl: Any, x0: np.ndarray, ts: float, duration: float, lim: float) -> np.ndarray:
    from scipy.integrate import solve_ivp

    f = closed_form_rhs(rig)
    n = max(1, int(round(duration / ts)))
    out = np.empty((n + 1, 4))
    x = np.array(x0, dtype=float)
    ctl.reset()
    for k in range(n + 1):
        out[k] = x
        if k == n:
            break
        u = min(max(float(ctl(k * ts, x)), -lim), lim)
        sol = solve_ivp(f, (k * ts, (k + 1) * ts), x, method="DOP853", rtol=1e-10, atol=1e-12, args=(u,))
        x = sol.y[:, -1].copy()
    return out


def lyapunov(
    model: Any, ctl: Any, x0: np.ndarray, ts: float, duration: float, h: float, lim: float
) -> dict[str, Any]:
    """Finite-time divergence of two package runs started 1e-9 rad apart."""
    d0 = 1e-9
    a = run_package(model, ctl, x0, ts, duration, h, lim)
    b = run_package(model, ctl, x0 + np.array([0.0, d0, 0.0, 0.0]), ts, duration, h, lim)
    d = np.abs(a - b).max(axis=1)
    t = ts * np.arange(len(d))
    # Growth rate up to the largest separation (capped at 1e-2, where it stops being linear).
    grow = np.minimum(d, 1e-2)
    end = max(int(np.argmax(grow)), 3)
    lam = float(np.polyfit(t[1 : end + 1], np.log(np.maximum(d[1 : end + 1], 1e-300) / d0), 1)[0])
    return {
        "perturbation": d0,
        "separation_at_1s": float(d[min(len(d) - 1, int(round(1.0 / ts)))]),
        "separation_max": float(d.max()),
        "t_separation_max": float(t[int(np.argmax(d))]),
        "separation_final": float(d[-1]),
        "exponent_per_s": lam,
        "fit_window_s": float(t[end]),
        "gain_max": float(d.max() / d0),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the table, write the JSON; returns the exit status."""
    parser = argparse.ArgumentParser(prog="bench/single.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--rig", default="hernandez_guzman", help="preset rig (default: hernandez_guzman)")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s] (default 10)")
    parser.add_argument("--ts", type=float, default=1e-3, help="control period [s] (default 1e-3)")
    parser.add_argument("--substep", type=float, default=1e-3, help="RK4 step [s] (default 1e-3)")
    parser.add_argument(
        "--x0", default=None, help="initial state a,p,da,dp (default: the default scenario's, 0,pi-0.1,0,0)"
    )
    parser.add_argument(
        "--controller", default=None, help="registry controller name (default: the default one)"
    )
    parser.add_argument("--repeat", type=int, default=3, help="interleaved rounds, minimum taken (default 3)")
    parser.add_argument("--no-scipy", action="store_true", help="skip the (slow) SciPy baseline")
    parser.add_argument("--json", type=Path, default=RESULTS / "single.json", help="output JSON path")
    args = parser.parse_args(argv)
    from furuta_pin.sim.scenario import DEFAULT_X0

    try:
        x0 = np.array(DEFAULT_X0 if args.x0 is None else [float(v) for v in args.x0.split(",")])
        if x0.shape != (4,) or not np.all(np.isfinite(x0)):
            raise ValueError
    except ValueError:
        print(f"error: --x0 must be 4 comma-separated finite numbers, got {args.x0!r}", file=sys.stderr)
        return 2
    if not (args.duration > 0 and args.ts > 0 and 0 < args.substep <= args.ts and args.repeat >= 1):
        print(
            "error: need --duration > 0, --ts > 0, 0 < --substep <= --ts and --repeat >= 1", file=sys.stderr
        )
        return 2
    try:
        import mujoco
    except ImportError:
        print("error: mujoco is not installed: pip install '.[bench]'", file=sys.stderr)
        return 2
    from furuta_pin import PRESETS, load_model
    from furuta_pin.description.mjcf import load_mujoco, mujoco_rig
    from furuta_pin.sim.compiled import FastDynamics

    if args.rig not in PRESETS:
        print(f"error: --rig must be one of {', '.join(sorted(PRESETS))}, got {args.rig!r}", file=sys.stderr)
        return 2
    rig = mujoco_rig(PRESETS[args.rig])
    model = load_model(rig)
    mj = load_mujoco(rig, timestep=args.substep, integrator="RK4")
    lim = float(rig.torque_limit)
    ts, dur, h = args.ts, args.duration, args.substep
    from furuta_pin.controllers.registry import REGISTRY

    if args.controller is not None and args.controller not in REGISTRY:
        print(
            f"error: --controller must be one of {', '.join(REGISTRY)}, got {args.controller!r}",
            file=sys.stderr,
        )
        return 2
    ctl = make(args.controller, model)
    fast = FastDynamics(model)
    fast.step(x0, 0.0, h, 1)  # load or compile the kernel before timing
    run_package(model, ctl, x0, ts, 10 * ts, h, lim)  # load or compile the compiled loop
    runs: dict[str, Callable[[], np.ndarray]] = {
        "package": lambda: run_package(model, ctl, x0, ts, dur, h, lim),
        "package per-sample": lambda: run_package(model, ctl, x0, ts, dur, h, lim, "step"),
        "package pinocchio": lambda: run_package(model, ctl, x0, ts, dur, h, lim, "pinocchio"),
        "package fast loop": lambda: run_fast_loop(fast, ctl, x0, ts, dur, h, lim),
        "mujoco": lambda: run_mujoco(mj, ctl, x0, ts, dur, lim),
    }
    if not args.no_scipy:
        runs["scipy"] = lambda: run_scipy(rig, ctl, x0, ts, dur, lim)
    best = {k: math.inf for k in runs}
    traj: dict[str, np.ndarray] = {}
    for _ in range(args.repeat):
        for k, fn in runs.items():
            holder: list[np.ndarray] = []
            best[k] = min(best[k], once(lambda fn=fn, holder=holder: holder.append(fn())))
            traj[k] = holder[0]
    mode = getattr(ctl, "mode", "?")
    t_catch = getattr(ctl, "t_catch", None)
    n1 = min(len(traj["package"]) - 1, int(round(1.0 / ts)))
    rows, results = [], {}
    for k in runs:
        diff = np.abs(traj[k] - traj["package"])
        results[k] = {
            "wall_s": best[k],
            "ratio_package_over_this": best["package"] / best[k],
            "real_time_factor": dur / best[k],
            "max_diff_first_1s_vs_package": float(diff[: n1 + 1].max()),
            "final_diff_vs_package": float(diff[-1].max()),
            "final_state": traj[k][-1].tolist(),
        }
        r = results[k]
        rows.append(
            [
                k,
                r["wall_s"],
                r["ratio_package_over_this"],
                r["real_time_factor"],
                r["max_diff_first_1s_vs_package"],
                r["final_diff_vs_package"],
            ]
        )
    lyap = lyapunov(model, ctl, x0, ts, dur, h, lim)
    ratio = results["mujoco"]["ratio_package_over_this"]
    ratio_fast = best["package fast loop"] / best["mujoco"]
    ratio_step = best["package per-sample"] / best["mujoco"]
    final_mj = results["mujoco"]["final_diff_vs_package"]
    agree_ok = final_mj <= AGREE_TOL
    print(
        f"One closed-loop run: rig {args.rig}, {dur:g} s, control {1 / ts:g} Hz, RK4 {h * 1e3:g} ms, "
        f"x0 = {x0.tolist()}, controller {getattr(ctl, 'name', ctl)!r} (final mode {mode!r}, "
        f"caught at {t_catch} s), "
        f"MuJoCo {mujoco.__version__}"
    )
    print(table(["run", "wall [s]", "package/this", "real-time x", "max |dx| first 1 s", "|dx| final"], rows))
    print(
        f"\npackage/mujoco = {ratio:.3f} (target <= {TARGET_RATIO}: {'met' if ratio <= TARGET_RATIO else 'MISSED'}; "
        f"the package ran on engine {ENGINES_USED.get('compiled')!r})"
    )
    print(f"package per-sample/mujoco = {ratio_step:.3f} (both call the law from Python each sample)")
    print(f"package fast loop/mujoco = {ratio_fast:.3f} (same minimal loop, physics only differs)")
    print(
        f"final state, package vs MuJoCo: {final_mj:.3g} (target <= {AGREE_TOL:g}: {'met' if agree_ok else 'MISSED'})"
    )
    print(
        f"divergence: two package runs 1e-9 apart: {lyap['separation_at_1s']:.3g} at 1 s, at most "
        f"{lyap['separation_max']:.3g} (t = {lyap['t_separation_max']:.3g} s, gain {lyap['gain_max']:.3g}), "
        f"{lyap['separation_final']:.3g} at {dur:g} s; growth exponent ~ {lyap['exponent_per_s']:.3g} /s "
        f"over the first {lyap['fit_window_s']:.3g} s. A 1e-15 difference grows by the same gain."
    )
    path = write_json(
        args.json,
        {
            "benchmark": "single",
            "rig": args.rig,
            "scenario": {
                "duration": dur,
                "ts": ts,
                "substep": h,
                "x0": x0.tolist(),
                "torque_limit": lim,
                "controller": getattr(ctl, "name", str(ctl)),
                "final_mode": mode,
                "t_catch": t_catch,
            },
            "mujoco_version": mujoco.__version__,
            "target_package_over_mujoco": TARGET_RATIO,
            "target_met": ratio <= TARGET_RATIO,
            "fast_loop_over_mujoco": ratio_fast,
            "per_sample_over_mujoco": ratio_step,
            "engines": dict(ENGINES_USED),
            "final_state_agreement_tol": AGREE_TOL,
            "final_state_agreement_met": agree_ok,
            "runs": results,
            "lyapunov": lyap,
        },
    )
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
