"""Benchmark: a region-of-attraction sweep, 10,000 initial states x 5 s of closed loop.

The sweep: LQR about the upright (the package's :class:`~furuta_pin.controllers.lqr.LQR`),
control at 1 kHz, RK4 at 1 ms, the rig's torque limit, from a 100 x 100 grid of
pendulum angle x pendulum rate around the upright. Figures are state-steps per
second (one state advanced by one 1 ms sample), all measured in this process:

* ``fast [numba]`` / ``fast [numpy]``: :func:`furuta_pin.sim.compiled.rollout`, the batched path
  (structure-of-arrays blocks of :data:`~furuta_pin.sim.compiled.BLOCK` states, vectorised);
* ``simulator loop``: :class:`furuta_pin.sim.simulator.Simulator` run state after state
  (on ``--loop-states`` states, per state-step), with its default compiled engine and with the
  per-sample engine ``step`` (the law called from Python each sample);
* ``mujoco loop``: MuJoCo ``mj_step`` with the same LQR called from Python each
  sample (on ``--loop-states`` states);
* ``fast [numba], supervisor``: the same grid shifted to the hanging state, under the
  default controller of the registry (swing-up (15.10), catch window, Table 15.3a) through its
  compiled kernel (a success map);
* ``mujoco.rollout`` cannot run a state-feedback controller: it replays open-loop
  controls, and an actuator's force depends only on its own joint, while
  ``u = -K x`` feeds the pendulum back to the arm. So the batched comparison uses
  a stated fixed policy, zero torque (the free motion), on both sides:
  ``fast, zero torque`` against ``mujoco.rollout, zero torque`` (2 threads,
  chunks of ``--chunk`` states so the returned trajectories fit in memory, on
  ``--mj-states`` of the states: its rate per state-step does not depend on N).

The runs are timed one after the other (minimum over ``--repeat``), not
interleaved: a run takes seconds. On a loaded machine compare the figures of one
run of the script only.

Target: >= 1.5e7 state-steps per busy CPU-second for the batched LQR (process CPU time, so
that the load of other work does not count), and ahead of MuJoCo's batch. The roofline
estimate: the flops of one state-step (one RK4 step plus the law, counted by running the
kernels' Python source on a counting number type, :func:`_common.count_flops`) times the rate,
over the core's peak measured in the same run by an FMA loop (:func:`_common.fma_peak`).

Run ``python bench/batch.py`` (needs ``pip install '.[bench]'`` for numba and mujoco);
JSON goes to ``bench/results/batch.json``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
from _common import RESULTS, count_flops, fma_peak, once_cpu, table, write_json

TARGET_RATE = 1.5e7  # state-steps per busy CPU-second, batched LQR


def grid(n: int) -> np.ndarray:
    """``n`` initial states: a square grid of pendulum angle [-0.6, 0.6] rad x rate [-3, 3] rad/s."""
    side = max(1, int(round(math.sqrt(n))))
    p, dp = np.meshgrid(np.linspace(-0.6, 0.6, side), np.linspace(-3.0, 3.0, side))
    X = np.zeros((side * side, 4))
    X[:, 1], X[:, 3] = p.ravel(), dp.ravel()
    return X


def mujoco_rollout(mj: Any, X0: np.ndarray, nstep: int, chunk: int, threads: int) -> np.ndarray:
    """Final states of ``mujoco.rollout`` under zero control, in chunks; returns (N, 4)."""
    import mujoco
    from mujoco import rollout

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(mj)
    size = mujoco.mj_stateSize(mj, spec)
    init = np.empty((X0.shape[0], size))
    for i, x in enumerate(X0):
        data.qpos[:], data.qvel[:], data.time = x[:2], x[2:], 0.0
        mujoco.mj_getState(mj, data, init[i], spec)
    datas = [mujoco.MjData(mj) for _ in range(threads)]
    control = np.zeros((1, 1, mj.nu))
    buf = np.empty((min(chunk, X0.shape[0]), nstep, size))
    out = np.empty((X0.shape[0], 4))
    with rollout.Rollout(nthread=threads) as ro:
        for start in range(0, X0.shape[0], chunk):
            stop = min(start + chunk, X0.shape[0])
            state = buf[: stop - start]
            ro.rollout(mj, datas, init[start:stop], control, nstep=nstep, state=state)
            out[start:stop, :2] = state[:, -1, 1:3]
            out[start:stop, 2:] = state[:, -1, 3:5]
    return out


def mujoco_loop(mj: Any, ctl: Any, X0: np.ndarray, ts: float, n: int, lim: float) -> np.ndarray:
    import mujoco

    data = mujoco.MjData(mj)
    out = np.empty((X0.shape[0], 4))
    m = max(1, int(round(ts / mj.opt.timestep)))
    for i, x0 in enumerate(X0):
        mujoco.mj_resetData(mj, data)
        data.qpos[:], data.qvel[:] = x0[:2], x0[2:]
        ctl.reset()
        for k in range(n):
            u = float(ctl(k * ts, np.concatenate((data.qpos, data.qvel))))
            data.ctrl[0] = min(max(u, -lim), lim)
            for _ in range(m):
                mujoco.mj_step(mj, data)
        out[i] = np.concatenate((data.qpos, data.qvel))
    return out


def roofline(fast: Any, kernel: Any, rate_cpu: float) -> dict[str, float]:
    """Flops per state-step of the batched LQR (one RK4 step + the law) and the fraction of the core's peak."""
    import furuta_pin.sim.compiled as compiled_mod

    c = [float(v) for v in fast._c]
    rk4 = count_flops(compiled_mod._rk4.py_func, c, bool(fast._level), 0.1, 0.2, 0.5, -1.0, 0.01, 1e-3)
    law = count_flops(
        kernel.law.py_func, [float(v) for v in kernel.params], np.zeros(3), 0.0, 0.1, 0.2, 0.5, -1.0
    )
    flops = rk4["flops"] + law["flops"]
    peak = fma_peak()
    return {
        "rk4_flops": rk4["flops"],
        "law_flops": law["flops"],
        "flops_per_state_step": flops,
        "divisions_per_state_step": rk4["div"] + law["div"],
        "achieved_flops": flops * rate_cpu,
        "peak_flops": peak,
        "fraction": flops * rate_cpu / peak,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the table, write the JSON; returns the exit status."""
    parser = argparse.ArgumentParser(prog="bench/batch.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--rig", default="hernandez_guzman", help="preset rig (default: hernandez_guzman)")
    parser.add_argument("--states", type=int, default=10000, help="initial states (default 10000)")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time [s] (default 5)")
    parser.add_argument(
        "--loop-states", type=int, default=20, help="states of the per-state loops (default 20)"
    )
    parser.add_argument("--chunk", type=int, default=250, help="mujoco.rollout chunk size (default 250)")
    parser.add_argument(
        "--mj-states",
        type=int,
        default=1000,
        help="states of mujoco.rollout (default 1000; its rate is per state-step)",
    )
    parser.add_argument(
        "--threads", type=int, default=2, help="threads (numba and mujoco.rollout, default 2)"
    )
    parser.add_argument("--repeat", type=int, default=2, help="rounds, minimum taken (default 2)")
    parser.add_argument("--json", type=Path, default=RESULTS / "batch.json", help="output JSON path")
    args = parser.parse_args(argv)
    if min(args.states, args.loop_states, args.chunk, args.threads, args.repeat, args.mj_states) < 1 or not (
        args.duration > 0
    ):
        print(
            "error: --states, --loop-states, --mj-states, --chunk, --threads, --repeat must be >= 1, --duration > 0",
            file=sys.stderr,
        )
        return 2
    from furuta_pin import PRESETS, load_model
    from furuta_pin.controllers.kernel import ZERO
    from furuta_pin.controllers.lqr import LQR
    from furuta_pin.sim.compiled import FastDynamics, has_numba, policy_from_controller, rollout
    from furuta_pin.sim.simulator import SimConfig, Simulator

    if args.rig not in PRESETS:
        print(f"error: --rig must be one of {', '.join(sorted(PRESETS))}, got {args.rig!r}", file=sys.stderr)
        return 2
    try:
        import mujoco

        from furuta_pin.description.mjcf import load_mujoco, mujoco_rig

        rig = mujoco_rig(PRESETS[args.rig])
        mj = load_mujoco(rig, timestep=1e-3)
    except ImportError:
        mujoco, mj, rig = None, None, PRESETS[args.rig]
    if has_numba():
        import numba

        numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    ts, dur = 1e-3, args.duration
    n = int(round(dur / ts))
    lim = float(rig.torque_limit)
    model = load_model(rig)
    ctl = LQR.from_model(model, np.diag([1.0, 10.0, 0.1, 0.1]), 10.0)
    policy = policy_from_controller(ctl)
    X0 = grid(args.states)
    N = X0.shape[0]
    sub = X0[np.linspace(0, N - 1, min(args.loop_states, N)).astype(int)]
    rows, res = [], {}

    def record(name: str, timing: tuple[float, float], states: int, note: str = "") -> None:
        wall, cpu = timing
        res[name] = {
            "wall_s": wall,
            "cpu_s": cpu,
            "states": states,
            "state_steps_per_s": states * n / wall,
            "state_steps_per_cpu_s": states * n / cpu,
            "cores_used": cpu / wall,
            "note": note,
        }

    backends = ["numba", "numpy"] if has_numba() else ["numpy"]
    finals: dict[str, np.ndarray] = {}
    for b in backends:
        fast = FastDynamics(model, backend=b)
        rollout(fast, policy, X0[:4], ts=ts, duration=0.01, saturation=lim)  # compile / warm up
        k = N if b == "numba" else min(N, 2000)
        holder: list[Any] = []
        wall = once_cpu(
            lambda fast=fast, k=k, h=holder: h.append(
                rollout(fast, policy, X0[:k], ts=ts, duration=dur, saturation=lim)
            ),
            args.repeat,
        )  # noqa: E501
        finals[b] = holder[-1].final
        record(f"fast [{b}], LQR", wall, k, "batched path" + ("" if k == N else f" ({k} states)"))
    cfg = SimConfig(ts=ts, duration=dur, substep=ts, saturation=lim)
    sim = Simulator(model, ctl, cfg)
    sim_final = np.empty((len(sub), 4))
    sim.run(sub[0])  # compile the single-state loop

    def sim_loop() -> None:
        for i, x0 in enumerate(sub):
            sim_final[i] = sim.run(x0).x[-1]

    record(
        "simulator loop, LQR",
        once_cpu(sim_loop, 1),
        len(sub),
        f"{len(sub)} states, Simulator.run each (compiled)",
    )
    from dataclasses import replace

    step_sim = Simulator(model, ctl, replace(cfg, engine="step"))
    step_final = np.empty((len(sub), 4))

    def step_loop() -> None:
        for i, x0 in enumerate(sub):
            step_final[i] = step_sim.run(x0).x[-1]

    record(
        "simulator per-sample loop, LQR",
        once_cpu(step_loop, 1),
        len(sub),
        f"{len(sub)} states, engine 'step' (law from Python)",
    )
    idx = np.linspace(0, N - 1, min(args.loop_states, N)).astype(int)
    agree = {
        "fast_vs_simulator_max_final_diff": float(np.abs(finals[backends[0]][idx] - sim_final).max()),
        "fast_vs_per_sample_max_final_diff": float(np.abs(finals[backends[0]][idx] - step_final).max()),
    }
    if mj is not None:
        mj_final = np.empty((len(sub), 4))

        def mj_loop() -> None:
            mj_final[:] = mujoco_loop(mj, ctl, sub, ts, n, lim)

        record("mujoco loop, LQR", once_cpu(mj_loop, 1), len(sub), f"{len(sub)} states, mj_step + Python LQR")
        agree["mujoco_loop_vs_simulator_max_final_diff"] = float(np.abs(mj_final - sim_final).max())
    # The success map of the default supervisor (15.10 + catch + Table 15.3a) from around the hanging state.
    from furuta_pin.controllers.registry import make_controller

    DEFAULT_CONTROLLER = (
        "textbook_window"  # the compiled supervisor (the registry default "auto" has no kernel)
    )

    sup = make_controller(DEFAULT_CONTROLLER, model)
    sup_policy = policy_from_controller(sup)
    rollout(FastDynamics(model), sup_policy, X0[:4], ts=ts, duration=0.01, saturation=lim)  # compile
    H0 = X0.copy()
    H0[:, 1] += math.pi
    fast = FastDynamics(model)
    holder = []
    wall = once_cpu(
        lambda: holder.append(rollout(fast, sup_policy, H0, ts=ts, duration=dur, saturation=lim)), args.repeat
    )
    record(
        f"fast [{fast.backend}], supervisor",
        wall,
        N,
        f"default controller {DEFAULT_CONTROLLER!r} from hanging",
    )
    caught_sup = float(np.mean(holder[-1].mode == 1))
    # The fixed-policy comparison: zero torque on both sides.
    fast = FastDynamics(model)
    holder = []
    rollout(fast, ZERO, X0[:4], ts=ts, duration=0.01)  # compile
    wall = once_cpu(lambda: holder.append(rollout(fast, ZERO, X0, ts=ts, duration=dur)), args.repeat)
    record(f"fast [{fast.backend}], zero torque", wall, N, "batched path, fixed policy")
    if mj is not None:
        mj_hold: list[np.ndarray] = []
        mujoco_rollout(mj, X0[:2], 2, args.chunk, args.threads)  # warm up the pool
        mj_idx = np.linspace(0, N - 1, min(args.mj_states, N)).astype(int)
        wall = once_cpu(
            lambda: mj_hold.append(mujoco_rollout(mj, X0[mj_idx], n, args.chunk, args.threads)), args.repeat
        )
        record(
            "mujoco.rollout, zero torque",
            wall,
            len(mj_idx),
            f"{len(mj_idx)} states, {args.threads} threads, chunks of {args.chunk}",
        )
        agree["fast_vs_mujoco_rollout_zero_torque_max_final_diff"] = float(
            np.abs(holder[-1].final[mj_idx] - mj_hold[-1]).max()
        )
    base = res.get("mujoco.rollout, zero torque", {}).get("state_steps_per_s")
    for name, r in res.items():
        r["over_mujoco_rollout"] = None if base is None else r["state_steps_per_s"] / base
        rows.append(
            [
                name,
                r["wall_s"],
                r["states"],
                r["state_steps_per_s"],
                r["state_steps_per_cpu_s"],
                r["cores_used"],
                "n/a" if base is None else r["state_steps_per_s"] / base,
                r["note"],
            ]
        )
    top = res[f"fast [{backends[0]}], LQR"]["state_steps_per_s"]
    final = finals[backends[0]]
    caught = float(
        np.mean(
            (np.abs((final[:, 1] + math.pi) % (2 * math.pi) - math.pi) < 0.05) & (np.abs(final[:, 3]) < 0.1)
        )
    )
    print(
        f"Region-of-attraction sweep: rig {args.rig}, {N} states x {dur:g} s, 1 kHz, RK4 1 ms, "
        f"torque limit {lim:.4g} N m; {100 * caught:.1f} % of the grid balanced at the end"
    )
    print(
        f"success map of the default supervisor from around hanging: {100 * caught_sup:.1f} % caught in {dur:g} s"
    )
    print(
        table(
            ["run", "wall [s]", "states", "state-steps/s", "per CPU-s", "cores", "vs mujoco.rollout", "note"],
            rows,
        )
    )
    top_cpu = res[f"fast [{backends[0]}], LQR"]["state_steps_per_cpu_s"]
    met_rate = top_cpu >= TARGET_RATE
    met_mj = base is None or top >= base
    print(
        f"\nbatched LQR: {top_cpu:.3g} state-steps per busy CPU-second (target >= {TARGET_RATE:.2g}: "
        f"{'met' if met_rate else 'MISSED'}); {top:.3g}/s wall; ahead of mujoco.rollout: "
        f"{'n/a' if base is None else ('met' if met_mj else 'MISSED')}"
    )
    print(
        f"i.e. {args.threads * top_cpu:.3g}/s on {args.threads} free cores "
        f"(load average now {', '.join(f'{v:.2f}' for v in os.getloadavg())})"
    )
    roof = roofline(fast, policy, top_cpu) if has_numba() else None
    if roof is not None:
        print(
            f"roofline: {roof['flops_per_state_step']:.0f} flops + {roof['divisions_per_state_step']} divisions per "
            f"state-step (RK4 {roof['rk4_flops']} + law {roof['law_flops']}) x {top_cpu:.3g}/CPU-s = "
            f"{roof['achieved_flops'] / 1e9:.2f} GFlop/s of a measured peak of {roof['peak_flops'] / 1e9:.1f} GFlop/s per "
            f"core (FMA loop): {100 * roof['fraction']:.0f} % of the roof"
        )
    print("agreement of final states:", ", ".join(f"{k} = {v:.3g}" for k, v in agree.items()))
    path = write_json(
        args.json,
        {
            "benchmark": "batch",
            "rig": args.rig,
            "states": N,
            "duration": dur,
            "ts": ts,
            "threads": args.threads,
            "mujoco_version": None if mujoco is None else mujoco.__version__,
            "fraction_balanced": caught,
            "supervisor_fraction_caught": caught_sup,
            "target_state_steps_per_s": TARGET_RATE,
            "target_rate_met": met_rate,
            "rate_per_cpu_s": top_cpu,
            "roofline": roof,
            "rate_on_free_cores": args.threads * top_cpu,
            "target_ahead_of_mujoco_met": met_mj,
            "runs": res,
            "agreement": agree,
        },
    )
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
