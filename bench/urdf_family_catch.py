"""The default run (``sim --rig FILE``, no other flag) on the generated URDF family.

For each seed of :func:`tests.urdf_family.furuta_urdf` it runs the default scenario (on the
file's own gravity where the world is not Z-up) and prints one line per rig, then the count
that catch and balance within 15 s, the worst catch time, the refused rigs and every failure
with its pendulum-to-arm inertia ratio ``M22 / (M11 - M12^2/M22)`` and torque limit in
natural torques, and why: the catch region's half-widths (pendulum angle [rad], arm and pendulum
rates [w0]) and energy band [m1 g l1], the swing-up's energy target and final energy, and how
close the swing-up came to the region (the least ``V / level`` before any catch). Run::

    python bench/urdf_family_catch.py --seeds 60
    python bench/urdf_family_catch.py --only 69,130,132
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))


def main(argv: list[str] | None = None) -> int:
    """Run the family and print the summary; 0 always (a measurement, not a test)."""
    from urdf_family import furuta_urdf

    from furuta_pin.controllers.scales import RigScales
    from furuta_pin.errors import FurutaError
    from furuta_pin.model.dynamics import load_model
    from furuta_pin.sim.scenario import Scenario, run_scenario, supervisor_of

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=60, help="seeds 0..N-1 (default 60)")
    p.add_argument(
        "--only",
        type=lambda text: [int(n) for n in text.split(",")],
        default=None,
        help="run only these comma-separated seeds (overrides --seeds)",
    )
    p.add_argument("--json", type=Path, default=None, help="also write the results to this JSON file")
    args = p.parse_args(argv)
    caught, refused, failed = [], [], []
    why: dict[int, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.only if args.only is not None else range(args.seeds):
            xml, truth = furuta_urdf(seed)
            path = Path(tmp) / f"family_{seed}.urdf"
            path.write_text(xml)
            model = load_model(path, gravity=truth["gravity"] if truth["gravity_declared"] else None)
            t0 = time.perf_counter()
            try:
                res = run_scenario(Scenario(rig=str(path)), model=model)
            except FurutaError as exc:
                refused.append(seed)
                print(f"{seed:3d} refused: {str(exc).split(': ', 1)[-1]}")
                continue
            s = RigScales.of(model)
            ratio = s.m22 / s.arm_inertia_down
            limit = res.decisions.torque_limit / s.natural_torque if res.decisions else math.inf
            ok = res.caught and res.balanced and res.t_catch is not None and res.t_catch < 15.0
            (caught if ok else failed).append((seed, res.t_catch, ratio, limit))
            if not ok:
                why[seed] = _why(res, s, supervisor_of(res.controller))
            print(
                f"{seed:3d} {'ok  ' if ok else 'FAIL'} t_catch={res.t_catch} balanced={res.balanced} "
                f"M22/J_arm={ratio:.3g} limit={limit:.3g} N  ({time.perf_counter() - t0:.1f} s wall)",
                flush=True,
            )
    ran = len(caught) + len(failed)
    worst = max(t for _, t, _, _ in caught) if caught else math.nan
    print(f"\n{len(caught)} of {ran} runs catch and balance within 15 s; {len(refused)} refused {refused}")
    print(f"worst catch time {worst:.3f} s")
    for seed, t, ratio, limit in failed:
        print(f"  failure seed {seed}: t_catch={t} M22/J_arm={ratio:.3g} limit={limit:.3g} natural torques")
        print(f"    {why[seed]}")
    if args.json is not None:

        def rows(runs: list[tuple[int, float | None, float, float]]) -> list[dict[str, object]]:
            return [
                {
                    "seed": n,
                    "t_catch": t,
                    "inertia_ratio": r,
                    "limit_natural": None if math.isinf(lim) else lim,
                }
                for n, t, r, lim in runs
            ]

        record = {
            "seeds": args.only if args.only is not None else args.seeds,
            "refused": refused,
            "caught": rows(caught),
            "failed": rows(failed),
            "worst_catch": None if math.isnan(worst) else worst,
        }
        args.json.write_text(json.dumps(record, indent=1))
    return 0


def _why(res: object, s: object, sup: object) -> str:
    """The failure's numbers: region size and energy band, energy target and end, the swing-up's closest V."""
    import numpy as np

    region, swing = sup.catch, sup.swing_up  # type: ignore[attr-defined]
    x = res.log.x  # type: ignore[attr-defined]
    e = (x[:, 1] + math.pi) % (2 * math.pi) - math.pi
    z = np.stack((e, x[:, 2], x[:, 3]), axis=1)
    v = np.einsum("ij,jk,ik->i", z, region.P, z) / region.level
    before = np.array([m != "balance" for m in res.log.mode])  # type: ignore[attr-defined]
    hw = region.half_widths()
    lo, hi = region.energy_band(s.mgl, s.m22)  # type: ignore[attr-defined]
    w0, mgl = s.w0, s.mgl  # type: ignore[attr-defined]
    return (
        f"region |e|<{hw[0]:.3g} rad |da|<{hw[1] / w0:.3g} w0 |de|<{hw[2] / w0:.3g} w0, "
        f"band [{lo / mgl:.3g}, {hi / mgl:.3g}] mgl; target {swing.e_margin:.3g} mgl, "
        f"final energy {swing.pendulum_energy(x[-1]) / mgl:.3g} mgl; "
        f"least V/level in swing-up {v[before].min() if before.any() else math.nan:.3g}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
