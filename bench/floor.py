"""Where the clean floor comes from: the tool's held-out error on a clean log, one ingredient at a time.

For each excitation seed, the clean synthetic log of ``tests/test_identify_effects.py`` (12 s,
1600 / 4000 counts, 200 Hz, the standard URDF errors) is identified with no effect (the
inertias refitted, as ``identify`` does on a clean log), and beside each fit the *truth* is
put through the same filtered equation: the true rig's inertias, which the synthetic plant
knows, expressed in the URDF's base parameters (exactly: the true rig differs by masses,
inertias and the arm length, a shift of the pendulum along its own joint axis). If the
fit is worse than the truth, the fit is biased; what the truth itself leaves is the floor
of the equation (the metric), which no fit can go below.

Rows (held-out ``R = hypot(rms_arm, rms_pend)`` of the filtered residual [N m]):

* the tool (the readings dequantised below one count, ``RegressionConfig.dequantise``, the default); the
  readings as recorded (``dequantise=False``, the tool before); the tool without the
  recording-end mask (``RegressionConfig(settle=False)``);
* the same log with the simulator's exact angles (no quantisation) and with the exact
  angles *and* rates (only the trapezoid balance's discretisation left);
* the held torque shifted by half a sample (the reference's step 4), with exact and quantised angles;
* white uniform reading errors of one count in place of the quantisation (the expected
  value over ``--draws`` draws), each encoder quantised alone;
* the filter on each interval series instead of its running sum; 0.6 s and 1.5 s edges;
  the angle smoother at 80 Hz and 10 Hz;
* angles made consistent with the encoder's cells (smoothed and clipped back into each
  reading's count, alternately: information below one count, not adopted);
* the white-quantisation estimate ``Q`` of ``bench/identify.py`` and the reference method
  (``bench/idref.py``) on the same log.

Also: the training error of the truth (where the recording-end transient shows), the
reaction intervals a Coulomb candidate flags on the clean log and the directions its
projection removes, and the fitted base parameters' z-scores against the truth.

Run ``python bench/floor.py --seeds 0,3`` (JSON to ``bench/results/floor.json``).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from _common import RESULTS, table, write_json


def _capture_generate(spec: Any) -> tuple[Any, Any]:
    """The synthetic log of ``spec`` and the simulator's own log (true states) of the same run."""
    from furuta_pin.identify.synthetic import generate
    from furuta_pin.sim import simulator

    captured: dict[str, Any] = {}
    run = simulator.Simulator.run

    def keep(self: Any, x0: Any, meta: Any = None) -> Any:
        captured["sim"] = run(self, x0, meta)
        return captured["sim"]

    simulator.Simulator.run = keep  # type: ignore[method-assign]
    try:
        log = generate(spec)
    finally:
        simulator.Simulator.run = run  # type: ignore[method-assign]
    return log, captured["sim"]


def _R(res: np.ndarray) -> float:
    r = res.reshape(-1, 2)
    return float(np.hypot(*np.sqrt(np.mean(r**2, axis=0))))


class _Case:
    """One log through the tool's regression: the truth's and the fit's residuals."""

    def __init__(
        self,
        log: Any,
        model: Any,
        rig: Any,
        reg: Any,
        bp: Any,
        beta_t: np.ndarray,
        cfg: Any,
        phi: Any = None,
        tau: Any = None,
    ) -> None:
        from furuta_pin.identify.effects import EffectContext
        from furuta_pin.identify.fit import Fitter
        from furuta_pin.identify.regression import prepare

        self.prep = prepare(log, reg, cfg)
        if phi is not None:  # the interval regressor of other states (the exact rates)
            self.prep.phi = phi
        if tau is not None:  # another torque per interval (a half-sample shift)
            self.prep.tau = tau
        self.ctx = EffectContext(self.prep, bp, reg, model, rig, self.prep.phi[:, :, bp.index])
        self.fitter = Fitter(self.ctx)
        self.truth = {}
        for seg in ("train", "holdout"):
            Ab, _, y = self.fitter._rows([], None, None, seg)
            self.truth[seg] = y - Ab @ (beta_t - bp.nominal)
        self.fit = self.fitter.fit([])


def _consistent(
    q: np.ndarray, ts: float, delta: np.ndarray, cutoff: float = 15.0, rounds: int = 50
) -> np.ndarray:
    """Angles smoothed at ``cutoff`` and clipped back into each reading's cell, alternately (``rounds`` times)."""
    from scipy import signal

    sos = signal.butter(4, cutoff, fs=1.0 / ts, output="sos")
    lo, hi = q - delta / 2, q + delta / 2
    z = q.copy()
    for _ in range(rounds):
        z = np.clip(signal.sosfiltfilt(sos, z, axis=0), lo, hi)
    return z


def _log_with(log: Any, theta: np.ndarray, label: str) -> Any:
    from furuta_pin.identify.data import MeasuredLog

    return MeasuredLog(t=log.t, theta_arm=theta[:, 0], theta_pend=theta[:, 1], tau=log.tau, source=label)


def floor_steps(seed: int, draws: int) -> dict[str, Any]:
    """The step table of one seed (see the module docstring)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from identify import quantisation_floor
    from idref import RefConfig, reference_fit

    from furuta_pin import get_rig, load_model
    from furuta_pin.identify.base_params import base_parameters, represent
    from furuta_pin.identify.effects import registry
    from furuta_pin.identify.momentum import MomentumRegressor, interval_balance
    from furuta_pin.identify.regression import RegressionConfig
    from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec, true_rig

    rig = get_rig("hernandez_guzman")
    model = load_model(rig)
    spec = SyntheticSpec(duration=12.0, param_errors=STANDARD_PARAM_ERRORS, seed=seed)
    log, sim = _capture_generate(spec)
    truth_model = load_model(true_rig(spec))
    reg = MomentumRegressor(model)
    bp = base_parameters(model, reg)
    beta_t, misfit = represent(bp, model, truth_model)
    tau_rms = float(np.sqrt(np.mean(log.tau**2)))
    base = RegressionConfig()  # the tool: the readings dequantised (step 6)
    exact = np.asarray(sim.x[:, :2])
    quant = np.column_stack((log.theta_arm, log.theta_pend))
    delta = 2.0 * np.pi / np.asarray(rig.counts_per_rev, dtype=float)
    rows: dict[str, dict[str, float]] = {}

    def add(label: str, case: _Case) -> _Case:
        rows[label] = {
            "truth_train": _R(case.truth["train"]),
            "truth_holdout": _R(case.truth["holdout"]),
            "fit_holdout": case.fit.combined_holdout(),
        }
        return case

    def run(theta: np.ndarray, cfg: Any = base, phi: Any = None, tau: Any = None) -> _Case:
        return _Case(_log_with(log, theta, "variant"), model, rig, reg, bp, beta_t, cfg, phi, tau)

    tool = add("tool", run(quant))
    add("readings as recorded, not dequantised (before)", run(quant, replace(base, dequantise=False)))
    add(
        "arm encoder quantised only, not dequantised",
        run(np.column_stack((quant[:, 0], exact[:, 1])), replace(base, dequantise=False)),
    )
    add("tool, recording ends not masked (before)", run(quant, replace(base, settle=False)))
    add("exact angles", run(exact))
    add("exact angles, ends not masked", run(exact, replace(base, settle=False)))
    # exact angles and exact rates: only the trapezoid balance's discretisation is left
    v = np.asarray(sim.x[:, 2:])
    phi_exact = interval_balance(reg.momentum(exact, v), reg.lagrangian_force(exact, v), log.ts)
    add("exact angles and rates", run(exact, phi=phi_exact))
    # the held torque shifted by half a sample (the mean of the holds before and after t_k): the
    # reference's step 4, which the interval balance does not need
    shifted = 0.5 * (log.tau[:-1] + np.concatenate(([log.tau[0]], log.tau[:-2])))
    add("exact angles and rates, torque shifted by half a sample", run(exact, phi=phi_exact, tau=shifted))
    add("torque shifted by half a sample", run(quant, tau=shifted))
    rng = np.random.default_rng(7)
    white = []
    for _ in range(draws):
        c = run(exact + rng.uniform(-0.5, 0.5, exact.shape) * delta)
        white.append([_R(c.truth["train"]), _R(c.truth["holdout"]), c.fit.combined_holdout()])
    wm = np.sqrt(np.mean(np.square(white), axis=0))
    rows[f"white reading errors of one count (rms over {draws} draws)"] = dict(
        zip(("truth_train", "truth_holdout", "fit_holdout"), map(float, wm))
    )
    add("arm encoder quantised only", run(np.column_stack((quant[:, 0], exact[:, 1]))))
    add("pendulum encoder quantised only", run(np.column_stack((exact[:, 0], quant[:, 1]))))
    for label, cfg in (
        ("F on each interval series, not its running sum", replace(base, integrated=False)),
        ("0.6 s edges", replace(base, edge=0.6)),
        ("1.5 s edges", replace(base, edge=1.5)),
        ("angle smoother at 80 Hz", replace(base, smooth_cutoff=80.0)),
        ("angle smoother at 10 Hz", replace(base, smooth_cutoff=10.0)),
    ):
        add(label, run(quant, cfg))
    # not adopted: angles made consistent with the encoder's cells (alternating projections)
    add(
        "cells-consistent angles (15 Hz, 50 projections; not adopted)", run(_consistent(quant, log.ts, delta))
    )
    ref = {
        "reference, 0.6 s edges": reference_fit(log, model, {}, RefConfig()).r_after,
        "reference, 1.5 s edges": reference_fit(log, model, {}, RefConfig(edge=1.5)).r_after,
    }
    # the rest projection on a clean log: what a Coulomb candidate flags, and what it removes
    coulomb = registry()["coulomb_arm"]
    react = coulomb.reaction_intervals(tool.ctx)
    removed = {}
    if react is not None and react.size:
        for seg in ("train", "holdout"):
            removed[seg] = int(tool.fitter._reaction_basis(react, react.tobytes(), seg).shape[1])
    fit = tool.fit
    se = np.asarray(fit.beta_se)
    ident = se > 1e-9 * se.max()  # a combination held by a constraint has no error of its own
    z = (fit.beta - beta_t)[ident] / se[ident]
    return {
        "seed": seed,
        "tau_rms": tau_rms,
        "truth_misfit": misfit,
        "quantisation_floor": quantisation_floor(log, model, rig.counts_per_rev),
        "steps": rows,
        "reference": ref,
        "coulomb_reaction_intervals": 0 if react is None else int(react.size),
        "coulomb_directions_removed": removed,
        "beta_z": z.tolist(),
    }


def main(argv: list[str] | None = None) -> int:
    """Print the step table for each seed and write the JSON; returns the exit status."""
    parser = argparse.ArgumentParser(prog="bench/floor.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", default="0,3", help="excitation seeds, comma-separated (default 0,3)")
    parser.add_argument("--draws", type=int, default=12, help="white-noise draws (default 12)")
    parser.add_argument("--json", type=Path, default=None, help="output JSON path")
    args = parser.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        print(f"error: --seeds must be comma-separated integers, got {args.seeds!r}", file=sys.stderr)
        return 2
    if args.draws < 1:
        print(f"error: --draws must be >= 1, got {args.draws}", file=sys.stderr)
        return 2
    out = {}
    for seed in seeds:
        res = floor_steps(seed, args.draws)
        out[str(seed)] = res
        tr = res["tau_rms"]
        print(
            f"seed {seed}: tau_rms {tr:.4g} N m (0.1 % = {1e-3 * tr:.3g} N m); white-quantisation estimate "
            f"Q = {res['quantisation_floor']:.3g} N m; truth in base parameters misfit {res['truth_misfit']:.1e}"
        )
        rows = [
            [
                k,
                v["truth_train"],
                v["truth_holdout"],
                v["fit_holdout"],
                f"{100 * v['fit_holdout'] / tr:.3g} %",
            ]
            for k, v in res["steps"].items()
        ]
        rows += [[k, "-", "-", v, f"{100 * v / tr:.3g} %"] for k, v in res["reference"].items()]
        print(table(["step", "truth train", "truth held-out", "fit held-out", "fit / tau_rms"], rows))
        print(
            f"  a Coulomb candidate flags {res['coulomb_reaction_intervals']} reaction intervals on this clean log; "
            f"its projection removes {res['coulomb_directions_removed'] or 'none'} directions"
        )
        z = np.asarray(res["beta_z"])
        print(
            f"  fitted base parameters against the truth: z = {np.array2string(z, precision=2)} (max |z| {np.abs(z).max():.2f})"
        )
    print(f"wrote {write_json(args.json or RESULTS / 'floor.json', out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
