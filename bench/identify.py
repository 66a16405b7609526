"""Benchmark: ``furuta_pin.identify`` on synthetic logs of two lengths, and the synthetic-case table.

Logs: :func:`furuta_pin.identify.synthetic.generate` on the textbook rig (1600 and
4000 counts/rev, 200 Hz), the true rig off the URDF by the tests' parameter errors,
with asymmetric Coulomb arm friction and pendulum damping undeclared. Each length
(default 30 s and 300 s) is identified through the CLI's code path (read the CSV,
identify with the open-loop simulations, build the report):

* wall and CPU time (minimum over ``--repeat``), and the time per sample;
* peak traced memory (``tracemalloc``, a separate run) and the growth of the
  process's peak resident set (``ru_maxrss``) over the run;
* the growth ratios of time and memory between the longest and the shortest log,
  against the ratio of their lengths (linear scaling gives the same ratio).

Target (docs/identification.md, Benchmark): a 30 s log finishes in under 20 s on 2 cores.

``--table`` instead runs every synthetic case of ``tests/test_identify_effects.py``
(12 s logs) and prints, per case, the effects found, the parameters true and
recovered, ``R_before``, ``R_after``, the floor ``F`` (the clean twin's ``R_after``),
and ``sim_rmse`` before and after; JSON to ``bench/results/identify_cases.json``.

Run ``python bench/identify.py`` (JSON to ``bench/results/identify.json``).
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

from _common import RESULTS, once_cpu, table, write_json

TARGET_30S = 20.0  # [s] wall time of a 30 s log
BENCH_EFFECTS = {"coulomb_arm": {"tau_pos": 0.004, "tau_neg": 0.006}, "viscous_pendulum": {"b": 2e-5}}


def _identify_file(path: Path, simulate: bool) -> dict[str, Any]:
    """The CLI's work on one CSV: read, identify, report (no printing, no plots)."""
    from furuta_pin import get_rig, load_model
    from furuta_pin.identify.data import read_log
    from furuta_pin.identify.pipeline import IdentifyConfig, identify
    from furuta_pin.identify.report import to_dict

    rig = get_rig("hernandez_guzman")
    log = read_log(path)
    return to_dict(identify(log, load_model(rig), rig, IdentifyConfig(simulate=simulate)))


def _peak_traced(fn: Any) -> float:
    """Peak memory traced by ``tracemalloc`` during ``fn()`` [MiB]."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def _maxrss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def bench_lengths(durations: list[float], repeat: int, workdir: Path) -> dict[str, Any]:
    """Time and memory of the identification for each log length."""
    from furuta_pin.identify.data import write_log
    from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS as ERRORS
    from furuta_pin.identify.synthetic import SyntheticSpec, generate

    rows = []
    for duration in durations:
        t0 = time.perf_counter()
        log = generate(SyntheticSpec(duration=duration, effects=BENCH_EFFECTS, param_errors=ERRORS, seed=5))
        t_gen = time.perf_counter() - t0
        path = write_log(log, workdir / f"log_{duration:g}s.csv")
        rss0 = _maxrss_mib()
        report: dict[str, Any] = {}

        def run(path: Path = path, report: dict[str, Any] = report) -> None:
            report.update(_identify_file(path, simulate=True))

        wall, cpu = once_cpu(run, repeat)
        rss_growth = _maxrss_mib() - rss0
        wall_nosim, _ = once_cpu(lambda path=path: _identify_file(path, simulate=False), 1)
        traced = _peak_traced(lambda path=path: _identify_file(path, simulate=True))
        rows.append(
            {
                "duration_s": duration,
                "samples": log.n,
                "generate_s": t_gen,
                "wall_s": wall,
                "cpu_s": cpu,
                "wall_no_sim_s": wall_nosim,
                "us_per_sample": 1e6 * wall / log.n,
                "peak_traced_mib": traced,
                "maxrss_growth_mib": rss_growth,
                "effects_found": [e["name"] for e in report["effects"]],
            }
        )
    lo, hi = rows[0], rows[-1]
    length_ratio = hi["samples"] / lo["samples"]
    out: dict[str, Any] = {
        "runs": rows,
        "length_ratio": length_ratio,
        "time_ratio": hi["wall_s"] / lo["wall_s"],
        "time_per_sample_ratio": hi["us_per_sample"] / lo["us_per_sample"],
        "cpu_per_sample_ratio": (hi["cpu_s"] / hi["samples"]) / (lo["cpu_s"] / lo["samples"]),
        "memory_ratio": hi["peak_traced_mib"] / lo["peak_traced_mib"],
    }
    first30 = next((r for r in rows if math.isclose(r["duration_s"], 30.0)), None)
    if first30 is not None:
        out["target_30s_wall_s"] = TARGET_30S
        out["meets_30s_target"] = first30["wall_s"] < TARGET_30S
    return out


def case_table() -> dict[str, Any]:
    """Every synthetic case of the tests: effects, parameters true and recovered, errors before and after."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_effects as cases

    out: dict[str, Any] = {}
    for name in [*cases.CASES, "ripple"]:
        report = cases._run(name)
        ripple = {"torque_ripple (outside the library)": dict(zip(("amplitude", "harmonic"), cases.RIPPLE))}
        out[name] = {
            "true": ripple if name == "ripple" else cases.CASES[name],
            "found": {e["name"]: e["params"] for e in report["effects"]},
            "R_before": cases._R(report["error_before"]),
            "R_after": cases._R(report["error_after"]),
            "sim_before": [report["error_before"]["sim_rmse_arm"], report["error_before"]["sim_rmse_pend"]],
            "sim_after": [report["error_after"]["sim_rmse_arm"], report["error_after"]["sim_rmse_pend"]],
            "unexplained": report["residual"]["unexplained"],
            "tau_rms": report["tau_rms"],
            "scale": report["fitted_params"]["scale"],
        }
    floor = out["clean"]["R_after"]
    for row in out.values():
        row["F"] = floor
        gap = row["R_before"] - floor
        row["explained_fraction"] = (row["R_before"] - row["R_after"]) / gap if gap > 0 else None
    return out


def naive_floor(cutoffs: tuple[float, ...] = (4.0, 8.0, 15.0, 25.0)) -> dict[str, dict[str, float]]:
    """The floor of the textbook approach on the clean log: smooth, differentiate twice, RNEA.

    The angles and the torque are smoothed by the same zero-phase 4th-order Butterworth
    at each cutoff, the angles differentiated twice (central differences), and the
    needed torque is RNEA of the *true* rig (the best case: no parameter error).
    Returns, per cutoff, ``R / tau_rms`` on the held-out 30 % of the samples as is
    (``*_unfiltered``) and after the residual filter ``F`` of the regression (3 Hz,
    ``*_filtered``; 0.5 s dropped at the ends), with the torque as logged (``held``,
    ``tau[k]`` held over the interval after ``t_k``) or centred on the samples
    (``centred``, the mean of the two holds around ``t_k``) [-].
    """
    import numpy as np
    from scipy import signal

    from furuta_pin import load_model
    from furuta_pin.identify.regression import RegressionConfig
    from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS as ERRORS
    from furuta_pin.identify.synthetic import SyntheticSpec, generate, true_rig

    spec = SyntheticSpec(duration=12.0, param_errors=ERRORS)
    log = generate(spec)
    model = load_model(true_rig(spec))
    ts, fs = log.ts, 1.0 / log.ts
    split = int(round(0.7 * log.n))
    tau_rms = float(np.sqrt(np.mean(log.tau**2)))
    cfg = RegressionConfig()
    out_filter = signal.butter(cfg.filter_order, cfg.cutoff, fs=fs, output="sos")
    edge = int(round(cfg.edge_seconds() / ts))

    def rel(r: np.ndarray) -> float:
        return float(np.hypot(*np.sqrt(np.mean(r**2, axis=0)))) / tau_rms

    out = {}
    for fc in cutoffs:
        sos = signal.butter(4, fc, fs=fs, output="sos")
        q = signal.sosfiltfilt(sos, log.q, axis=0)
        v = np.gradient(q, ts, axis=0)
        a = np.gradient(v, ts, axis=0)
        need = np.array([model.rnea(q[k], v[k], a[k]) for k in range(split, log.n)])
        # the held command as logged, and centred on the samples (mean of the two holds around t_k)
        centred = np.concatenate(([log.tau[0]], 0.5 * (log.tau[1:] + log.tau[:-1])))
        row = {}
        for label, tau_raw in (("held", log.tau), ("centred", centred)):
            tau = signal.sosfiltfilt(sos, tau_raw)[split:]
            r = np.column_stack((tau - need[:, 0], -need[:, 1]))
            rf = signal.sosfiltfilt(out_filter, r, axis=0)[edge:-edge]
            row[f"{label}_unfiltered"] = rel(r)
            row[f"{label}_filtered"] = rel(rf)
        out[f"{fc:g} Hz"] = row
    return out


def friction_seeds(seeds: list[int]) -> dict[str, Any]:
    """The friction cases of the tests (and their clean twin) with other excitation seeds.

    Returns, per seed and case, the effects found, their parameters, ``R_before``,
    ``R_after`` and the explained fraction ``(R_before - R_after) / (R_before - F)``.
    """
    from furuta_pin import get_rig, load_model
    from furuta_pin.identify.pipeline import IdentifyConfig, identify
    from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS as ERRORS
    from furuta_pin.identify.synthetic import SyntheticSpec, generate

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_effects as cases

    rig = get_rig("hernandez_guzman")
    out: dict[str, Any] = {}
    for seed in seeds:
        row: dict[str, Any] = {}
        for name in ("clean", "coulomb_arm", "lugre_arm"):
            spec = SyntheticSpec(duration=12.0, effects=cases.CASES[name], param_errors=ERRORS, seed=seed)
            ident = identify(generate(spec), load_model(rig), rig, IdentifyConfig(simulate=False))
            row[name] = {
                "found": {a.effect.name: p for a, p in zip(ident.final.active, ident.final.params)},
                "R_before": ident.nominal.combined_holdout(),
                "R_after": ident.final.combined_holdout(),
            }
        floor = row["clean"]["R_after"]
        for r in row.values():
            r["explained_fraction"] = (r["R_before"] - r["R_after"]) / (r["R_before"] - floor)
        out[str(seed)] = row
    return out


OUTSIDE = ("ripple", "quadratic_drag")  # the cases outside the library
DRAG = 2e-3  # [N m s^2/rad^2] the quadratic drag of the arm, -c |v| v (outside the library)


class _QuadraticDrag:
    """The arm's quadratic (aerodynamic) drag ``-c |v| v`` as a plant component (outside the library)."""

    def __new__(cls, c: float):  # type: ignore[no-untyped-def]
        import numpy as np

        from furuta_pin.plant.base import PlantComponent

        class QuadraticDrag(PlantComponent):
            name = "quadratic_drag"

            def forces(self, x, z, u):  # type: ignore[no-untyped-def]
                return np.array([-c * abs(x[2]) * x[2], 0.0])

        return QuadraticDrag()


def _generate(name: str, seed: int, duration: float = 12.0, start: tuple[float, float] = (0.0, 0.0)) -> Any:
    """The synthetic log of a case of the tests, or of an outside case, with an excitation seed.

    ``start``: the initial angles' offsets [rad] (``SyntheticSpec.start``, another quantisation draw).
    """
    from furuta_pin.identify import synthetic
    from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS as ERRORS
    from furuta_pin.identify.synthetic import SyntheticSpec, generate

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_effects as cases

    effects = {} if name in OUTSIDE else cases.CASES[name]
    ripple = cases.RIPPLE if name == "ripple" else None
    spec = SyntheticSpec(
        duration=duration, effects=effects, param_errors=ERRORS, ripple=ripple, seed=seed, start=start
    )
    if name != "quadratic_drag":
        return generate(spec)
    # the generator composes its own plant: add the drag to it for this one call
    plant = synthetic.Plant
    synthetic.Plant = lambda model, comps: plant(model, [*comps, _QuadraticDrag(DRAG)])  # type: ignore[misc]
    try:
        return generate(spec)
    finally:
        synthetic.Plant = plant  # type: ignore[misc]


def quantisation_floor(log: Any, model: Any, counts: tuple[int, int]) -> float:
    """The floor white encoder quantisation alone leaves, ``Q = hypot(Q_arm, Q_pend)`` [N m].

    Each joint's reading error is taken as white and uniform over one count ``Delta_j = 2 pi / counts_j``
    (one-sided density ``Delta_j^2 / 12 * 2 Ts``); a row ``i`` of the balance sees it as the torque
    ``sum_j M_ij d^2 e_j / dt^2``, and the residual filter passes
    ``int_0^{fs/2} |H(f)|^4 (2 pi f)^4 df`` of it (``H`` the tool's filter, forward and backward). ``M_ij^2``
    is averaged over the log. An estimate, not a bound: where the arm moves by less than a count per
    sample the reading error is correlated from sample to sample (more power at low frequency), and a
    held-out RMS over ~13 independent samples scatters by about 20 %.
    """
    import numpy as np
    from scipy import signal

    from furuta_pin.identify.regression import RegressionConfig, filter_sos

    ts = log.ts
    f, h = signal.sosfreqz(filter_sos(RegressionConfig(), ts), worN=8192, fs=1.0 / ts)
    gain = float(np.trapezoid(np.abs(h) ** 4 * (2 * np.pi * f) ** 4, f))
    q = np.column_stack((log.theta_arm, log.theta_pend))[:: max(1, log.n // 400)]
    m2 = np.mean([model.mass_matrix(qk) ** 2 for qk in q], axis=0)
    noise = np.array([(2 * np.pi / c) ** 2 / 12.0 * 2.0 * ts for c in counts])
    rows = m2 @ noise * gain
    return float(np.sqrt(rows.sum()))


def _oracle_cases() -> list[str]:
    """The cases :func:`oracle_floor` evaluates: every case of the tests but the arm-friction ones, and the outside ones.

    A friction effect's stuck intervals (those whose effect declares rest reactions,
    :meth:`Effect.reaction_intervals`) have no planted reaction to evaluate.
    """
    from furuta_pin.identify.effects import Effect, registry

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_effects as cases

    def reacts(name: str) -> bool:
        return type(registry()[name]).reaction_intervals is not Effect.reaction_intervals

    return [c for c, effects in cases.CASES.items() if not any(map(reacts, effects))] + list(OUTSIDE)


def _planted_coefficients(name: str, p: dict[str, float]) -> tuple[dict[str, float], list[float]]:
    """One planted library effect as the fit's ``(settings, coefficients)`` on the true rig's inertias.

    The inverse of each effect's ``params``: ``torque_gain`` fits ``gain - 1``, ``input_delay`` the
    fraction of ``samples`` beyond its whole part ``n``, ``arm_spring`` the pair ``(k, k theta_rest)``,
    ``motor_electrical`` ``b_emf = km^2 / R`` at ``te = L / R`` (as :func:`synthetic.generate` plants it).
    """
    if name in ("viscous_arm", "viscous_pendulum"):
        return {}, [p["b"]]
    if name == "torque_gain":
        return {}, [p["gain"] - 1.0]
    if name == "input_delay":
        n = math.floor(p["samples"])
        return {"n": float(n)}, [p["samples"] - n]
    if name == "arm_spring":
        return {}, [p["k"], p["k"] * p.get("theta_rest", 0.0)]
    if name == "motor_electrical":
        return {"te": p["l"] / p["r"]}, [p["km"] ** 2 / p["r"]]
    raise ValueError(f"no planted coefficients for {name}")


def oracle_floor(name: str, seed: int, start: tuple[float, float] = (0.0, 0.0)) -> dict[str, float]:
    """A log's own floor: the held-out ``R`` of the *true* model through the tool's regression, nothing fitted.

    The true rig's inertias (``synthetic.true_rig``) and the planted effects at their planted values (the
    library laws by :func:`_planted_coefficients`, the ripple as its sine-cosine pair, the drag as
    ``c dtheta_arm*abs(dtheta_arm)``) are evaluated on the log's held-out segment by the fit's own code
    (``Fitter.evaluate``, the inertias not refitted). Two effects are planted exactly instead of as
    their first-order columns: a pendulum offset is subtracted from the logged angle (the reading of the
    clean twin's quantiser), a base tilt's vertical gravity ``g cos`` is the regressor's and its
    horizontal part the effect's columns at ``tilt / cos`` (the columns scale with the model's ``g``). What
    remains is the log's quantisation and differencing noise through the filter, and the regression's
    own approximations of each law (its smoothed rates): no fit of these laws can go below it on that
    log. ``start``: the initial angles' offsets [rad] (another draw of the quantisation, :func:`_generate`).
    Returns ``R`` and its two joints [N m].
    """
    import dataclasses

    import numpy as np

    from furuta_pin import load_model
    from furuta_pin.identify.candidate import CandidateEffect
    from furuta_pin.identify.effects import registry
    from furuta_pin.identify.fit import Active, Fitter
    from furuta_pin.identify.pipeline import effect_context
    from furuta_pin.identify.simulate import tilt_gravity
    from furuta_pin.identify.synthetic import RIPPLE_PHASE, SyntheticSpec, true_rig
    from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS as ERRORS

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_effects as cases

    log = _generate(name, seed, start=start)
    planted = {} if name in OUTSIDE else dict(cases.CASES[name])
    model = load_model(true_rig(SyntheticSpec(param_errors=ERRORS)))
    tilt = planted.pop("base_tilt", None)
    if tilt is not None:
        # the regressor needs the arm axis along gravity: keep the vertical part (g cos) in the model,
        # and the horizontal part exactly as the effect's columns, which scale with the model's g
        cos = math.sqrt(1.0 - tilt["tilt_x"] ** 2 - tilt["tilt_y"] ** 2)
        tilt_gravity(model, cos * float(np.linalg.norm(model.pin_model.gravity.linear)), 0.0, 0.0)
        model.data = model.pin_model.createData()
    if "pendulum_offset" in planted:
        log = dataclasses.replace(log, theta_pend=log.theta_pend - planted.pop("pendulum_offset")["offset"])
    ctx = effect_context(log, model)
    active: list[Any] = []
    coeffs: list[Any] = []
    if name == "ripple":
        amp, k = cases.RIPPLE
        active = [Active(CandidateEffect(f"sin({k}*theta_arm)"), {})]
        coeffs = [np.array([amp * np.cos(RIPPLE_PHASE), amp * np.sin(RIPPLE_PHASE)])]
    elif name == "quadratic_drag":
        active = [Active(CandidateEffect("dtheta_arm*abs(dtheta_arm)"), {})]
        coeffs = [np.array([-DRAG])]
    if tilt is not None:
        t = [tilt["tilt_x"] / cos, tilt["tilt_y"] / cos]
        active.append(Active(registry()["base_tilt"], {}))
        coeffs.append(np.array([*t, *t]))
    for effect, p in planted.items():
        settings, c = _planted_coefficients(effect, p)
        active.append(Active(registry()[effect], settings))
        coeffs.append(np.array(c))
    fit = Fitter(ctx, refit_inertia=False).evaluate(active, coeffs)
    arm, pend = fit.rmse_holdout()
    return {"R": float(fit.combined_holdout()), "arm": float(arm), "pend": float(pend)}


def oracle_draws(cases_: list[str], seed: int, draws: int) -> dict[str, Any]:
    """The oracle floor of each case over ``draws`` quantisation draws on the excitation of ``seed``.

    Draw 0 is the table's log; draw ``d > 0`` starts the plant with the arm and the pendulum offset by
    uniform fractions of one count of their encoders (``numpy.random.default_rng(seed)``), the same
    excitation read through another phase of the quantisation. Per case: ``R`` of each draw [N m], and
    ``R / R_clean`` of the same draw (the table's yardstick: a case against its own clean twin).
    """
    import numpy as np

    from furuta_pin import get_rig

    rng = np.random.default_rng(seed)
    counts = get_rig("hernandez_guzman").counts_per_rev
    starts = [(0.0, 0.0)] + [
        (float(rng.uniform(0, 2 * math.pi / counts[0])), float(rng.uniform(0, 2 * math.pi / counts[1])))
        for _ in range(draws - 1)
    ]
    r = {c: [oracle_floor(c, seed, st)["R"] for st in starts] for c in cases_}
    return {
        "start": starts,
        "R": r,
        "ratio": {c: [v / cl for v, cl in zip(r[c], r["clean"])] for c in cases_ if c != "clean"},
    }


def seed_table(seeds: list[int], simulate: bool, only: tuple[str, ...] = ()) -> dict[str, Any]:
    """Every case of the tests plus the outside ones, per excitation seed: found, errors, floor ratios.

    Per seed: the floor ``F`` (the clean log's held-out ``R_after``) relative to the RMS
    command; per case the effects found against the planted ones, ``R_after / F``, the
    explained fraction ``(R_before - R_after) / (R_before - F)`` and the structure flag.
    ``only``: run these cases (and the clean twin, which gives the floor); empty for all.
    """
    from furuta_pin import get_rig, load_model
    from furuta_pin.identify.pipeline import IdentifyConfig, identify

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_effects as cases

    rig = get_rig("hernandez_guzman")
    model = load_model(rig)
    out: dict[str, Any] = {}
    for seed in seeds:
        rows: dict[str, Any] = {}
        for name in [*cases.CASES, *OUTSIDE]:
            if only and name != "clean" and name not in only:
                continue
            log = _generate(name, seed)
            ident = identify(log, model, rig, IdentifyConfig(simulate=simulate))
            found = {a.effect.name: p for a, p in zip(ident.final.active, ident.final.params)}
            se = {a.effect.name: e for a, e in zip(ident.final.active, ident.final.params_se)}
            rows[name] = {
                "found": found,
                "se": se,
                "expected": sorted(cases.EXPECTED.get(name, set())),
                "R_before": ident.nominal.combined_holdout(),
                "R_after": ident.final.combined_holdout(),
                "sim_after": [ident.sim_after.arm, ident.sim_after.pend] if simulate else None,
                "unexplained": bool(ident.unexplained),
                "tau_rms": float(math.sqrt(float((log.tau**2).mean()))),
            }
            if name in OUTSIDE and ident.traced and ident.traced[0].candidate:
                # the loop a user runs next: the traced expression as --candidate
                cand = ident.traced[0].candidate
                again = identify(log, model, rig, IdentifyConfig(simulate=False, candidates=(cand,)))
                rows[name]["traced"] = cand
                rows[name]["R_candidate"] = again.final.combined_holdout()
                rows[name]["found_candidate"] = {
                    a.effect.name: p for a, p in zip(again.final.active, again.final.params)
                }
        floor = rows["clean"]["R_after"]
        for r in rows.values():
            r["ratio"] = r["R_after"] / floor
            if "R_candidate" in r:
                r["ratio_candidate"] = r["R_candidate"] / floor
            gap = r["R_before"] - floor
            r["explained_fraction"] = (r["R_before"] - r["R_after"]) / gap if gap > 0 else None
            r["found_ok"] = sorted(r["found"]) == r["expected"]
        quant = quantisation_floor(_generate("clean", seed), model, rig.counts_per_rev)
        out[str(seed)] = {
            "floor": floor,
            "floor_relative": floor / rows["clean"]["tau_rms"],
            "quantisation_floor": quant,
            "cases": rows,
        }
    return out


def _case_names() -> list[str]:
    """The case names of ``tests/test_identify_effects.py``."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_effects as cases

    return list(cases.CASES)


def _print_seed_table(result: dict[str, Any]) -> None:
    for seed, res in result.items():
        rows = []
        for name, r in res["cases"].items():
            ok = "outside" if name in OUTSIDE else ("ok" if r["found_ok"] else "WRONG")
            frac = r["explained_fraction"]
            rows.append(
                [
                    name,
                    _fmt_params(r["found"]),
                    ok,
                    r["R_before"],
                    r["R_after"],
                    r["ratio"],
                    "-" if frac is None else f"{frac:.3f}",
                    "FLAGGED" if r["unexplained"] else "white",
                ]
            )
        print(
            f"seed {seed}: floor F = {res['floor']:.3g} N m = {100 * res['floor_relative']:.3g} % of RMS torque;"
            f" white quantisation alone Q = {res['quantisation_floor']:.3g} N m (F / Q = "
            f"{res['floor'] / res['quantisation_floor']:.3g})"
        )
        print(
            table(
                ["case", "found", "effects", "R_before", "R_after", "R_after/F", "explained", "residual"],
                rows,
            )
        )
        traced = [
            [name, r.get("traced", "-"), r.get("ratio_candidate", float("nan"))]
            for name, r in res["cases"].items()
            if name in OUTSIDE
        ]
        if traced:
            print(table(["outside case", "traced --candidate", "R_after/F with it"], traced))
    print("summary per seed (targets: floor <= 0.1 %, in-library R_after/F <= 2, explained >= 0.95):")
    rows = []
    for seed, res in result.items():
        inside = {k: v for k, v in res["cases"].items() if k not in OUTSIDE}
        worst = max(inside.items(), key=lambda kv: kv[1]["ratio"])
        fracs = [
            (v["explained_fraction"], k) for k, v in inside.items() if v["explained_fraction"] is not None
        ]
        low = min(fracs)
        rows.append(
            [
                seed,
                f"{100 * res['floor_relative']:.3g} %",
                f"{worst[1]['ratio']:.3g} ({worst[0]})",
                f"{low[0]:.3f} ({low[1]})",
                sum(not v["found_ok"] for v in inside.values()),
                ", ".join(k for k in OUTSIDE if k in res["cases"] and res["cases"][k]["unexplained"]) or "-",
                max(
                    (
                        res["cases"][k].get("ratio_candidate", float("nan"))
                        for k in OUTSIDE
                        if k in res["cases"]
                    ),
                    default=float("nan"),
                ),
            ]
        )
    print(
        table(
            [
                "seed",
                "floor/tau_rms",
                "worst R_after/F",
                "lowest explained",
                "wrong sets",
                "outside flagged",
                "outside R/F with candidate",
            ],
            rows,
        )
    )


def steps_table(seeds: list[int]) -> dict[str, Any]:
    """The step-by-step measurement: the reference method and the tool's regression, one change at a time.

    Per seed, the held-out ``R_after`` [N m] of the clean log (the floor) and of the
    Coulomb and LuGre logs, each fitted with its true effect given (no selection), for:
    the reference method (``bench/idref.py``) with 0.6 s and 1.5 s edges and without the
    half-sample shift; the tool as it was (2nd order at 3 Hz filtering the interval
    series, 0.5 s edges), then with the reference's 4th order at 2.5 Hz, then filtering
    the running sum, then 0.3 s edges (the tool now).
    """
    from furuta_pin import get_rig, load_model
    from furuta_pin.identify.pipeline import IdentifyConfig, identify
    from furuta_pin.identify.regression import RegressionConfig

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_effects as cases
    from idref import RefConfig, reference_fit

    rig = get_rig("hernandez_guzman")
    model = load_model(rig)
    tool = {
        "tool before: 3 Hz 2nd order, series, 0.5 s": RegressionConfig(
            cutoff=3.0, filter_order=2, integrated=False, edge=0.5
        ),
        "+ 2.5 Hz 4th order (0.6 s)": RegressionConfig(integrated=False, edge=0.6),
        "+ filter the running sum": RegressionConfig(edge=0.6),
        "+ 0.3 s edges (tool now)": RegressionConfig(),
    }
    ref = {
        "reference, 0.6 s edges": RefConfig(),
        "reference, 1.5 s edges": RefConfig(edge=1.5),
        "reference, no half-sample shift, 1.5 s": RefConfig(edge=1.5, half_sample=False),
    }
    out: dict[str, Any] = {}
    for seed in seeds:
        row: dict[str, Any] = {}
        for name in ("clean", "coulomb_arm", "lugre_arm"):
            log = _generate(name, seed)
            effects = cases.CASES[name]
            for label, rc in ref.items():
                row.setdefault(label, {})[name] = reference_fit(log, model, effects, rc).r_after
            for label, cfg in tool.items():
                ident = identify(
                    log, model, rig, IdentifyConfig(regression=cfg, effects=tuple(effects), simulate=False)
                )
                row.setdefault(label, {})[name] = ident.final.combined_holdout()
        out[str(seed)] = row
    return out


def coverage(n: int, duration: float) -> dict[str, Any]:
    """Calibration of the standard errors: ``z = (estimate - true) / se`` over ``n`` seeded logs.

    The cheap case of ``tests/test_identify_uncertainty.py`` (viscous arm and pendulum
    friction given, 6 s logs by default), seeds 1000 on (disjoint from the test's).
    """
    import numpy as np
    from scipy import stats

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_identify_uncertainty as unc

    z = unc._z_scores(n, seed0=1000, duration=duration)
    inside = np.abs(z) < stats.norm.ppf(0.975)
    return {
        "logs": n,
        "intervals": int(z.size),
        "coverage": float(inside.mean()),
        "coverage_arm": float(inside[0::2].mean()),
        "coverage_pend": float(inside[1::2].mean()),
        "z_mean": float(z.mean()),
        "z_std": float(z.std()),
    }


def _print_naive(naive: dict[str, dict[str, float]]) -> None:
    print("smoothed + twice differentiated + RNEA of the true rig, R / tau_rms [%]:")
    rows = [
        [
            k,
            *(
                100 * v[c]
                for c in ("held_unfiltered", "held_filtered", "centred_unfiltered", "centred_filtered")
            ),
        ]
        for k, v in naive.items()
    ]
    print(table(["smoother", "held", "held, 3 Hz", "centred", "centred, 3 Hz"], rows))


def _fmt_params(params: dict[str, Any]) -> str:
    parts = []
    for eff, p in params.items():
        inner = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in p.items())
        parts.append(f"{eff}({inner})")
    return "; ".join(parts) or "-"


def _written(path: Path, payload: dict[str, Any]) -> int:
    """Write the JSON, say where, and return the exit status 0."""
    print(f"wrote {write_json(path, payload)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (or the case table), print it, write the JSON; returns the exit status."""
    parser = argparse.ArgumentParser(prog="bench/identify.py", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--durations", default="30,300", help="log lengths [s], comma-separated (default 30,300)"
    )
    parser.add_argument(
        "--repeat", type=int, default=1, help="timed runs per length, minimum taken (default 1)"
    )
    parser.add_argument("--table", action="store_true", help="run the synthetic test cases instead")
    parser.add_argument(
        "--naive", action="store_true", help="only the floor of smoothing + double differentiation"
    )
    parser.add_argument(
        "--seeds", default=None, help="the friction cases with these excitation seeds, e.g. 0,1,2,3"
    )
    parser.add_argument("--json", type=Path, default=None, help="output JSON path")
    parser.add_argument(
        "--case",
        action="append",
        default=[],
        help="with --table --seeds or --oracle: only these cases (repeatable or comma-separated; the clean twin always runs)",
    )
    parser.add_argument("--no-sim", action="store_true", help="with --table --seeds: skip the simulations")
    parser.add_argument(
        "--steps", default=None, help="the step-by-step measurement against the reference, for these seeds"
    )
    parser.add_argument(
        "--coverage", type=int, default=None, help="calibrate the standard errors on this many seeded logs"
    )
    parser.add_argument(
        "--oracle",
        default=None,
        help="each log's own floor (the true model, nothing fitted) for these seeds, e.g. 0,1",
    )
    parser.add_argument(
        "--draws",
        type=int,
        default=None,
        help="with --oracle: this many quantisation draws per seed (the initial angles moved by a fraction of a count)",
    )
    args = parser.parse_args(argv)
    try:
        durations = [float(v) for v in args.durations.split(",")]
    except ValueError:
        durations = []
    if len(durations) < 2 or not all(math.isfinite(d) and d >= 8.0 for d in durations):
        print(
            f"error: --durations must be two or more lengths >= 8 s, got {args.durations!r}", file=sys.stderr
        )
        return 2
    if args.repeat < 1:
        print(f"error: --repeat must be >= 1, got {args.repeat}", file=sys.stderr)
        return 2
    seeds: list[int] = []
    for flag, text in (("--seeds", args.seeds), ("--steps", args.steps), ("--oracle", args.oracle)):
        if text is not None:
            try:
                seeds = [int(v) for v in text.split(",")]
            except ValueError:
                print(f"error: {flag} must be comma-separated integers, got {text!r}", file=sys.stderr)
                return 2
    if args.coverage is not None:
        if args.coverage < 2:
            print(f"error: --coverage must be >= 2 logs, got {args.coverage}", file=sys.stderr)
            return 2
        cov = coverage(args.coverage, 6.0)
        print(table(list(cov), [list(cov.values())]))
        return _written(args.json or RESULTS / "identify_coverage.json", cov)
    if args.draws is not None and (args.oracle is None or args.draws < 2):
        print(f"error: --draws needs --oracle and at least 2 draws, got {args.draws}", file=sys.stderr)
        return 2
    picked = {c.strip() for given in args.case for c in given.split(",")}
    oracle_cases = _oracle_cases() if args.oracle is not None else []
    if args.oracle is not None and picked - set(oracle_cases):
        bad = ", ".join(sorted(picked - set(oracle_cases)))
        print(f"error: --oracle has no case(s) {bad}; it has {', '.join(oracle_cases)}", file=sys.stderr)
        return 2
    cases_ = [c for c in oracle_cases if not picked or c == "clean" or c in picked]
    if args.oracle is not None and args.draws is not None:
        import numpy as np

        res = {str(sd): oracle_draws(cases_, sd, args.draws) for sd in seeds}
        rows = []
        for sd, d in res.items():
            for c, v in d["R"].items():
                a = np.asarray(v)
                q = np.asarray(d["ratio"].get(c, [1.0] * a.size))
                rows.append(
                    [
                        sd,
                        c,
                        a[0],
                        a.mean(),
                        a.std(ddof=1) / a.mean(),
                        a.min(),
                        a.max(),
                        q[0],
                        q.mean(),
                        q.max(),
                        float((q > 2.0).mean()),
                    ]
                )
        print(
            table(
                [
                    "seed",
                    "case",
                    "R draw 0",
                    "mean",
                    "CV",
                    "min",
                    "max",
                    "R/clean draw 0",
                    "mean",
                    "max",
                    "P(>2)",
                ],
                rows,
            )
        )
        return _written(args.json or RESULTS / "identify_oracle_draws.json", res)
    if args.oracle is not None:
        oracle = {str(sd): {c: oracle_floor(c, sd) for c in cases_} for sd in seeds}
        rows = [
            [sd, c, v["R"], v["arm"], v["pend"], v["R"] / r["clean"]["R"]]
            for sd, r in oracle.items()
            for c, v in r.items()
        ]
        print(table(["seed", "case", "R oracle [N m]", "arm", "pendulum", "R / clean's"], rows))
        return _written(args.json or RESULTS / "identify_oracle.json", oracle)
    if args.steps is not None:
        steps = steps_table(seeds)
        rows = [
            [seed, label, *(v[c] for c in ("clean", "coulomb_arm", "lugre_arm"))]
            for seed, row in steps.items()
            for label, v in row.items()
        ]
        print(table(["seed", "method", "floor (clean)", "coulomb_arm", "lugre_arm"], rows))
        return _written(args.json or RESULTS / "identify_steps.json", steps)
    only = tuple(c.strip() for given in args.case for c in given.split(","))
    if only:
        known = [*_case_names(), *OUTSIDE]
        unknown = sorted(set(only) - set(known))
        if unknown or not (args.table and args.seeds is not None):
            expected = ", ".join(known)
            what = f"unknown case(s) {', '.join(unknown)}" if unknown else "it needs --table --seeds"
            print(f"error: --case: {what}; expected comma-separated names among {expected}", file=sys.stderr)
            return 2
    if args.seeds is not None and args.table:
        result = seed_table(seeds, simulate=not args.no_sim, only=only)
        _print_seed_table(result)
        return _written(args.json or RESULTS / "identify_seed_table.json", result)
    if args.seeds is not None:
        result = friction_seeds(seeds)
        rows = [
            [seed, name, _fmt_params(r["found"]), r["R_before"], r["R_after"], r["explained_fraction"]]
            for seed, row in result.items()
            for name, r in row.items()
        ]
        print(table(["seed", "case", "found", "R_before", "R_after", "explained"], rows))
        path = write_json(args.json or RESULTS / "identify_seeds.json", {"seeds": result})
        print(f"wrote {path}")
        return 0
    if args.naive:
        _print_naive(naive_floor())
        return 0
    if args.table:
        result = case_table()
        rows = [
            [
                name,
                _fmt_params(r["found"]),
                r["R_before"],
                r["R_after"],
                r["F"],
                r["sim_before"][0],
                r["sim_after"][0],
                r["sim_before"][1],
                r["sim_after"][1],
                r["unexplained"],
            ]
            for name, r in result.items()
        ]
        print(
            table(
                [
                    "case",
                    "found",
                    "R_before",
                    "R_after",
                    "F",
                    "sim_arm_b",
                    "sim_arm_a",
                    "sim_pend_b",
                    "sim_pend_a",
                    "unexplained",
                ],
                rows,
            )
        )
        naive = naive_floor()
        floor = result["clean"]["F"] / result["clean"]["tau_rms"]
        print(f"floor F / tau_rms of the momentum regression: {100 * floor:.3g} %")
        _print_naive(naive)
        path = write_json(
            args.json or RESULTS / "identify_cases.json",
            {"cases": result, "floor_relative": floor, "naive_floor_relative": naive},
        )
        print(f"wrote {path}")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        result = bench_lengths(sorted(durations), args.repeat, Path(tmp))
    rows = [
        [
            r["duration_s"],
            r["samples"],
            r["wall_s"],
            r["cpu_s"],
            r["wall_no_sim_s"],
            r["us_per_sample"],
            r["peak_traced_mib"],
            r["maxrss_growth_mib"],
            ",".join(r["effects_found"]),
        ]
        for r in result["runs"]
    ]
    print(
        table(
            [
                "log [s]",
                "samples",
                "wall [s]",
                "cpu [s]",
                "no-sim [s]",
                "us/sample",
                "traced [MiB]",
                "rss growth [MiB]",
                "found",
            ],
            rows,
        )
    )
    print(
        f"length ratio {result['length_ratio']:.3g}: time ratio {result['time_ratio']:.3g} "
        f"(per sample {result['time_per_sample_ratio']:.3g}; CPU time per sample "
        f"{result['cpu_per_sample_ratio']:.3g}), traced-memory ratio {result['memory_ratio']:.3g}"
    )
    if "meets_30s_target" in result:
        print(f"30 s log under {TARGET_30S:g} s: {result['meets_30s_target']}")
    path = write_json(args.json or RESULTS / "identify.json", result)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
