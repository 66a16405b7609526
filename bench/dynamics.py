"""Benchmark: the cost of one call of M, C, g, RNEA, ABA and the regressor, and of each controller.

Four ways of computing the same quantity at one state are timed, interleaved, in
this process:

* ``api``: the package's :class:`furuta_pin.model.dynamics.FurutaModel` on angles;
* ``pin``: the bare Pinocchio call on the package's model on angles (``model.pin_model``,
  two 1-DoF joints) with the configuration prepared beforehand: the baseline of the target;
* ``file``: the bare call on Pinocchio's model of the URDF as written (``model.file_model``,
  continuous joints, ``(cos, sin)`` pairs) with its configuration prepared beforehand;
* ``file+q``: the same with the angle-to-configuration conversion written inline, as a user
  of the file's model would (``np.array((cos a, sin a, cos p, sin p))``);
* ``closed``: the closed-form numpy of (15.9) (:mod:`furuta_pin.model.closed_form.hernandez_guzman`,
  the planar model; no closed form of the regressor).

Target: ``api / pin <= 1.5`` for M, C, g, RNEA and ABA. Then the batched ABA per state
(the fast path of :mod:`furuta_pin.sim.compiled` against the loop over Pinocchio), and each
controller's compute time per sample as a share of a 1 ms sample.

Run ``python bench/dynamics.py`` (``--quick`` for a short run); JSON goes to
``bench/results/dynamics.json``.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from _common import RESULTS, interleaved, table, write_json

TARGET_OVERHEAD = 1.5
_TARGET_OPS = ("M (crba)", "C (coriolis)", "g (gravity)", "RNEA", "ABA")


def _ops(model: Any) -> list[tuple[str, Any, Any, Any, Any, Any]]:
    import pinocchio as pin

    from furuta_pin.model.closed_form import hernandez_guzman as hg

    pm, pd = model.pin_model, model.pin_model.createData()
    fm, fd = model.file_model, model.file_model.createData()
    P = hg.TextbookParams.from_rig(model.rig)
    q = np.array([0.3, 0.2])
    v = np.array([0.5, -1.0])
    a = np.array([0.1, 0.2])
    tau = np.array([0.01, 0.0])
    x = np.concatenate((q, v))
    qp = model.to_pin_q(q)
    qf = model.to_file_q(q)
    if fm.nq != 4:
        raise SystemExit("error: the file-model columns assume two continuous joints")
    c = model.conventions
    sa, sp, off = float(c.arm_sign), float(c.pendulum_sign), c.pendulum_offset
    cos, sin = math.cos, math.sin

    def uq(angles: np.ndarray) -> np.ndarray:
        a0, a1 = angles.tolist()
        a0 *= sa
        a1 = sp * a1 + off
        return np.array((cos(a0), sin(a0), cos(a1), sin(a1)))

    def closed_rnea() -> np.ndarray:
        return hg.mass_matrix(P, q) @ a + hg.coriolis_matrix(P, q, v) @ v + hg.gravity(P, q)

    return [
        (
            "M (crba)",
            lambda: model.mass_matrix(q),
            lambda: pin.crba(pm, pd, qp),
            lambda: pin.crba(fm, fd, qf),
            lambda: pin.crba(fm, fd, uq(q)),
            lambda: hg.mass_matrix(P, q),
        ),
        (
            "C (coriolis)",
            lambda: model.coriolis_matrix(q, v),
            lambda: pin.computeCoriolisMatrix(pm, pd, qp, v),
            lambda: pin.computeCoriolisMatrix(fm, fd, qf, v),
            lambda: pin.computeCoriolisMatrix(fm, fd, uq(q), v),
            lambda: hg.coriolis_matrix(P, q, v),
        ),
        (
            "g (gravity)",
            lambda: model.gravity(q),
            lambda: pin.computeGeneralizedGravity(pm, pd, qp),
            lambda: pin.computeGeneralizedGravity(fm, fd, qf),
            lambda: pin.computeGeneralizedGravity(fm, fd, uq(q)),
            lambda: hg.gravity(P, q),
        ),
        (
            "RNEA",
            lambda: model.rnea(q, v, a),
            lambda: pin.rnea(pm, pd, qp, v, a),
            lambda: pin.rnea(fm, fd, qf, v, a),
            lambda: pin.rnea(fm, fd, uq(q), v, a),
            closed_rnea,
        ),
        (
            "ABA",
            lambda: model.aba(q, v, tau),
            lambda: pin.aba(pm, pd, qp, v, tau),
            lambda: pin.aba(fm, fd, qf, v, tau),
            lambda: pin.aba(fm, fd, uq(q), v, tau),
            lambda: hg.forward_dynamics(P, q, v, 0.01),
        ),
        (
            "regressor",
            lambda: model.regressor(q, v, a),
            lambda: pin.computeJointTorqueRegressor(pm, pd, qp, v, a),
            lambda: pin.computeJointTorqueRegressor(fm, fd, qf, v, a),
            lambda: pin.computeJointTorqueRegressor(fm, fd, uq(q), v, a),
            None,
        ),
        (
            "dynamics(x, u)",
            lambda: model.dynamics(x, 0.01),
            lambda: pin.aba(pm, pd, qp, v, tau),
            lambda: pin.aba(fm, fd, qf, v, tau),
            lambda: pin.aba(fm, fd, uq(q), v, tau),
            lambda: hg.forward_dynamics(P, q, v, 0.01),
        ),
    ]


def bench_calls(model: Any, number: int, repeat: int) -> list[dict[str, Any]]:
    rows = []
    for name, api, bare, file, file_q, closed in _ops(model):
        fns = [api, bare, file, file_q] + ([closed] if closed is not None else [])
        times = interleaved(fns, number, repeat)
        t_api, t_pin, t_file, t_fileq = times[:4]
        t_closed = times[4] if closed is not None else None
        gated = name in _TARGET_OPS
        rows.append(
            {
                "op": name,
                "api_us": t_api * 1e6,
                "pin_us": t_pin * 1e6,
                "file_us": t_file * 1e6,
                "file_with_q_us": t_fileq * 1e6,
                "closed_us": None if t_closed is None else t_closed * 1e6,
                "api_over_pin": t_api / t_pin,
                "api_over_file": t_api / t_file,
                "api_over_file_with_q": t_api / t_fileq,
                "closed_over_pin": None if t_closed is None else t_closed / t_pin,
                "target_met": (t_api / t_pin <= TARGET_OVERHEAD) if gated else None,
            }
        )
    return rows


def bench_batched(model: Any, n: int, repeat: int) -> list[dict[str, Any]]:
    from furuta_pin.sim.compiled import FastDynamics, has_numba

    rng = np.random.default_rng(1)
    X = np.column_stack((rng.uniform(-math.pi, math.pi, (n, 2)), rng.normal(0.0, 5.0, (n, 2))))
    tau = rng.normal(0.0, 0.05, n)
    small = X[: max(1, n // 10)], tau[: max(1, n // 10)]
    backends = ["numpy"] + (["numba"] if has_numba() else [])
    fasts = {b: FastDynamics(model, backend=b) for b in backends}
    # Bare pin over a tenth of the states (it is ~100x slower), then per state.
    fns = [lambda: model.aba_batch(*small)] + [lambda f=f: f.aba_batch(X, tau) for f in fasts.values()]
    times = interleaved(fns, 1, repeat)
    t_pin = times[0] / len(small[0])
    rows = [
        {"path": "FurutaModel.aba_batch (loop over pin.aba)", "ns_per_state": t_pin * 1e9, "speedup": 1.0}
    ]
    for b, t in zip(backends, times[1:]):
        rows.append(
            {"path": f"FastDynamics.aba_batch [{b}]", "ns_per_state": t / n * 1e9, "speedup": t_pin / (t / n)}
        )
    return rows


def _controllers(model: Any) -> list[tuple[str, Any, np.ndarray]]:
    """The package's controllers (the designs and every registry entry) at a state where they work.

    Stabilisers are timed near the upright, swing-ups and supervisors at a swinging state.
    """
    from furuta_pin.controllers.flatness import FlatnessController
    from furuta_pin.controllers.lqi import LQI
    from furuta_pin.controllers.lqr import DLQR, LQR, LQRD
    from furuta_pin.controllers.pole_placement import PolePlacement
    from furuta_pin.controllers.supervisor import Supervisor
    from furuta_pin.controllers.swingup_textbook import TextbookSwingUp

    near = np.array([0.05, 0.05, 0.1, -0.1])
    hanging = np.array([0.1, 2.9, 0.2, 0.5])
    Q, R, ts = np.diag([1.0, 10.0, 0.1, 0.1]), 10.0, 1e-3
    table_15_2a = [-12.1989 + 11.8679j, -12.1989 - 11.8679j, -2.7284, -1.8206]
    out: list[tuple[str, Any, np.ndarray]] = []
    builders = [
        ("LQR", lambda: LQR.from_model(model, Q, R), near),
        ("DLQR", lambda: DLQR.from_model(model, Q, R, ts), near),
        ("LQRD", lambda: LQRD.from_model(model, Q, R, ts), near),
        ("LQI", lambda: LQI.from_model(model, np.diag([1.0, 10.0, 0.1, 0.1, 1.0]), R, ts), near),
        ("pole placement", lambda: PolePlacement.from_model(model, table_15_2a), near),
        (
            "flatness (Table 15.2a)",
            lambda: FlatnessController.from_model(model, 2.3755e-4, 0.0041, 2.88, 2.88),
            near,
        ),
        ("swing-up (15.10) printed", lambda: TextbookSwingUp.from_model(model), hanging),
        ("swing-up (15.10) model", lambda: TextbookSwingUp.from_model(model, form="model"), hanging),
        (
            "supervisor, swinging",
            lambda: Supervisor(TextbookSwingUp.from_model(model), LQR.from_model(model, Q, R)),
            hanging,
        ),
        (
            "supervisor, balancing",
            lambda: Supervisor(TextbookSwingUp.from_model(model), LQR.from_model(model, Q, R)),
            near,
        ),
    ]
    from furuta_pin.controllers.registry import REGISTRY, make_controller

    stabilisers = {"lqr", "table_15_3a", "io_linearising"}
    for reg_name in REGISTRY:
        start = near if reg_name in stabilisers else hanging
        builders.append((f"registry '{reg_name}'", lambda n=reg_name: make_controller(n, model), start))
    for name, build, x in builders:
        try:
            out.append((name, build(), x))
        except Exception as exc:  # noqa: BLE001 - a missing controller is reported, not fatal
            logging.getLogger(__name__).warning("controller %s skipped: %s", name, exc)
    return out


def bench_controllers(model: Any, number: int, repeat: int) -> list[dict[str, Any]]:
    rows = []
    ctls = _controllers(model)
    fns = [lambda c=c, x=x: c(0.0, x) for _, c, x in ctls]
    for (name, _, _), t in zip(ctls, interleaved(fns, number, repeat)):
        rows.append({"controller": name, "us_per_sample": t * 1e6, "share_of_1ms": t / 1e-3})
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the tables, write the JSON; returns the exit status."""
    parser = argparse.ArgumentParser(prog="bench/dynamics.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--rig", default="hernandez_guzman", help="preset rig (default: hernandez_guzman)")
    parser.add_argument("--number", type=int, default=2000, help="calls per timing (default 2000)")
    parser.add_argument(
        "--repeat", type=int, default=30, help="interleaved rounds, minimum taken (default 30)"
    )
    parser.add_argument("--batch", type=int, default=10000, help="states of the batched ABA (default 10000)")
    parser.add_argument("--quick", action="store_true", help="a short run (number 500, repeat 3)")
    parser.add_argument("--json", type=Path, default=RESULTS / "dynamics.json", help="output JSON path")
    args = parser.parse_args(argv)
    if args.number < 1 or args.repeat < 1 or args.batch < 10:
        print("error: --number and --repeat must be >= 1 and --batch >= 10", file=sys.stderr)
        return 2
    from furuta_pin import PRESETS, load_model

    if args.rig not in PRESETS:
        print(f"error: --rig must be one of {', '.join(sorted(PRESETS))}, got {args.rig!r}", file=sys.stderr)
        return 2
    number, repeat = (500, 3) if args.quick else (args.number, args.repeat)
    model = load_model(args.rig)
    calls = bench_calls(model, number, repeat)
    print(f"One call at one state, rig {args.rig} (min of {repeat} interleaved rounds of {number} calls)")
    print(
        table(
            [
                "op",
                "api [us]",
                "pin [us]",
                "file [us]",
                "file+q [us]",
                "closed [us]",
                "api/pin",
                "api/file",
                "api/(file+q)",
                "target <=1.5",
            ],
            [
                [
                    r["op"],
                    r["api_us"],
                    r["pin_us"],
                    r["file_us"],
                    r["file_with_q_us"],
                    "n/a" if r["closed_us"] is None else r["closed_us"],
                    r["api_over_pin"],
                    r["api_over_file"],
                    r["api_over_file_with_q"],
                    "-" if r["target_met"] is None else ("met" if r["target_met"] else "MISSED"),
                ]
                for r in calls
            ],
        )
    )
    batched = bench_batched(model, args.batch, repeat)
    print(f"\nBatched ABA, {args.batch} states")
    print(
        table(
            ["path", "ns/state", "speedup"], [[r["path"], r["ns_per_state"], r["speedup"]] for r in batched]
        )
    )
    ctl = bench_controllers(model, max(1, number // 5), repeat)
    print("\nController compute time per sample")
    print(
        table(
            ["controller", "us/sample", "share of 1 ms"],
            [[r["controller"], r["us_per_sample"], f"{100 * r['share_of_1ms']:.2f} %"] for r in ctl],
        )
    )
    path = write_json(
        args.json,
        {
            "benchmark": "dynamics",
            "rig": args.rig,
            "number": number,
            "repeat": repeat,
            "target_api_over_pin": TARGET_OVERHEAD,
            "calls": calls,
            "batched_aba": batched,
            "controllers": ctl,
        },
    )
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
