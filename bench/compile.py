"""Benchmark: what numba compilation costs a fresh process, with an empty cache (cold) and a filled one (warm).

Each scenario runs twice in a new Python process with ``NUMBA_CACHE_DIR`` set to a new empty
folder: the first run compiles every kernel it uses and writes the cache, the second loads it.
A numba event listener sums the CPU time spent inside outermost compilations (nested ones,
a kernel compiling its callees, are counted once), so a loaded machine does not inflate it as
it does wall time. Scenarios:

* ``default``: ``python -m furuta_pin.sim`` as a user types it (the default rig and controller);
* ``compiled``: ``python -m furuta_pin.sim --controller textbook_window`` (a controller with a
  kernel under the rig's encoders: the whole run is one compiled call);
* ``acosta``: ``python -m furuta_pin.sim --rig acosta`` (LuGre friction, compensated through the
  rate observer: the observer's update and the composed laws around it compiled into the run);
* ``batched``: one batched LQR rollout of 128 states (the parallel block loop of the sweeps).

Prints a table (compile CPU seconds, process CPU seconds, wall seconds, cold and warm) and writes
JSON to ``bench/results/compile.json`` (``--json PATH``).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import RESULTS, table, write_json

SCENARIOS = ("default", "compiled", "acosta", "batched")


def _measure(scenario: str, duration: float | None) -> dict[str, object]:
    """Run one scenario in this process and return its compile and process CPU times."""
    import numpy as np
    from numba.core import event

    total = [0.0]
    state = {"depth": 0, "start": 0.0}

    class Listener(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            if state["depth"] == 0:
                state["start"] = time.process_time()
            state["depth"] += 1

        def on_end(self, ev: event.Event) -> None:
            state["depth"] -= 1
            if state["depth"] == 0:
                total[0] += time.process_time() - state["start"]

    event.register("numba:compile", Listener())
    cpu0, wall0 = time.process_time(), time.perf_counter()
    if scenario == "batched":
        from furuta_pin import load_model
        from furuta_pin.controllers.registry import make_controller
        from furuta_pin.sim.compiled import FastDynamics, rollout

        model = load_model("hernandez_guzman")
        X0 = np.tile([0.0, 0.1, 0.0, 0.0], (128, 1))
        rollout(FastDynamics(model), make_controller("lqr", model), X0, ts=0.001, duration=duration or 0.1)
        engine = "batched"
    else:
        from furuta_pin.sim.__main__ import main as sim

        with tempfile.TemporaryDirectory() as out:
            extra = {
                "default": [],
                "compiled": ["--controller", "textbook_window"],
                "acosta": ["--rig", "acosta"],
            }
            argv = ["--json", "--out", out] + extra[scenario]
            if duration is not None:
                argv += ["--duration", str(duration)]
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                sim(argv)
        engine = json.loads(buf.getvalue())["engine"]
    return {
        "engine": engine,
        "compile_cpu_s": total[0],
        "process_cpu_s": time.process_time() - cpu0,
        "wall_s": time.perf_counter() - wall0,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; see the module docstring."""
    parser = argparse.ArgumentParser(prog="bench/compile.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated subset")
    parser.add_argument(
        "--duration", type=float, default=None, help="simulated time [s] (default: each's own)"
    )
    parser.add_argument("--json", type=Path, default=RESULTS / "compile.json", help="where to write JSON")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child is not None:  # one measurement, in the fresh process the parent started
        print(json.dumps(_measure(args.child, args.duration)))
        return 0
    names = [s for s in args.scenarios.split(",") if s]
    bad = [s for s in names if s not in SCENARIOS]
    if bad or not names:
        parser.error(f"--scenarios must be a subset of {','.join(SCENARIOS)}, got {args.scenarios!r}")
    results: dict[str, dict[str, object]] = {}
    rows = []
    for name in names:
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            for phase in ("cold", "warm"):
                cmd = [sys.executable, __file__, "--child", name]
                if args.duration is not None:
                    cmd += ["--duration", str(args.duration)]
                done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
                rec = json.loads(done.stdout.strip().splitlines()[-1])
                results[f"{name}/{phase}"] = rec
                rows.append(
                    [name, phase, rec["engine"], rec["compile_cpu_s"], rec["process_cpu_s"], rec["wall_s"]]
                )
    print(table(["scenario", "cache", "engine", "compile CPU [s]", "process CPU [s]", "wall [s]"], rows))
    path = write_json(args.json, {"benchmark": "compile", "results": results})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
