"""Reproductions of docs/simulation.md: Fig. 15.8, the section 15.7 experiment, Acosta's RoA, a success map.

Run from the repository root::

    python scripts/reproduce_simulation.py [--quick]

It prints the measured numbers and writes the figures into docs/img/.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from furuta_pin import get_rig, load_model
from furuta_pin.controllers.base import Controller, StateFeedback, Wrapper
from furuta_pin.controllers.friction_compensation import FrictionCompensated
from furuta_pin.controllers.io_linearising import IOLinearising
from furuta_pin.controllers.registry import DEFAULT_TEXTBOOK_GAINS, TABLE_15_3A, default_lqr
from furuta_pin.controllers.supervisor import Supervisor
from furuta_pin.controllers.swingup_textbook import TextbookGains, TextbookSwingUp
from furuta_pin.controllers.velocity_observer import Observed, ObserverConfig, StateObserver
from furuta_pin.model.closed_form.hernandez_guzman import TextbookParams
from furuta_pin.plant.sensors import SensorConfig
from furuta_pin.sim.scenario import Scenario, balanced, build, plant_components, run_scenario, supervisor_of
from furuta_pin.sim.simulator import Plant, SimConfig, Simulator, simulate
from furuta_pin.sim.sweeps import largest_recovered, success_map
from furuta_pin.viz.figures import plot_run

IMG = Path("docs/img")


def _supervisor(model, gains, catch="simulation", fallback=None):
    sw = TextbookSwingUp.from_model(model, gains)
    return Supervisor(sw, StateFeedback(TABLE_15_3A, name="table_15_3a"), catch=catch, fallback=fallback)


def fig_15_8(duration: float) -> dict:
    """Fig. 15.8: planar (15.9) model, continuous-like loop (Ts = 1 ms, exact sensors), no saturation."""
    model = load_model(get_rig("hernandez_guzman").planar())
    p = TextbookParams.from_rig(model.rig)
    out = {}
    for label, gains, sat in (
        ("printed", TextbookGains.fig_15_8(), math.inf),
        ("default", DEFAULT_TEXTBOOK_GAINS, model.rig.torque_limit),
    ):
        sup = _supervisor(model, gains, fallback=None if label == "printed" else 0.6)
        cfg = SimConfig(ts=0.001, duration=duration, saturation=sat)
        log = simulate(model, sup, [0.0, 2.9, 0.0, 0.0], cfg, SensorConfig.exact())
        i10 = np.searchsorted(log.t, 10.0)
        out[label] = {
            "t_catch": sup.t_catch,
            "balanced": balanced(log),
            "E_at_10s": float(log.energy[i10]),
            "max_abs_torque": float(np.max(np.abs(log.tau))),
        }
        if label == "printed":  # the figure over the first 60 s, as long as the catch takes otherwise
            log60 = simulate(
                model, _supervisor(model, gains), [0.0, 2.9, 0.0, 0.0], SimConfig(ts=0.001, duration=60.0)
            )
            plot_run(log60, IMG / "fig15_8_printed.png", p, gains, title="Fig. 15.8 gains, first 60 s")
        else:
            plot_run(log, IMG / "fig15_8_default.png", p, gains, title="default gains from theta1(0) = 2.9")
    return out


def experiment_15_7(duration: float) -> dict:
    """Section 15.7: K_E = 480, k_th = 17, x5.8, Ts = 10 ms, quantisation, saturation, C++ catch test."""
    model = load_model("hernandez_guzman")
    rig = model.rig
    p = TextbookParams.from_rig(rig)
    out = {}
    for off in (-0.05, 0.05, -0.1, 0.1):
        sup = _supervisor(model, TextbookGains.experiment_15_7(), catch="experiment")
        cfg = SimConfig(ts=rig.ts, duration=duration, saturation=rig.torque_limit)
        log = simulate(
            model, sup, [0.0, math.pi + off, 0.0, 0.0], cfg, SensorConfig(counts_per_rev=rig.counts_per_rev)
        )
        out[f"{off:+.2f}"] = {
            "t_catch": sup.t_catch,
            "theta1d_turns": None if sup.theta1d is None else sup.theta1d / (2 * math.pi),
            "balanced": balanced(log),
            "saturated_fraction": float(np.mean(np.abs(log.tau_cmd) > rig.torque_limit)),
        }
        if off == -0.1:
            plot_run(
                log,
                IMG / "experiment_15_7.png",
                p,
                TextbookGains.experiment_15_7(),
                title="Section 15.7 gains",
            )
    return out


def _maps(names: tuple[str, ...], n: int) -> dict:
    """Success maps of registry controllers on the textbook rig, exact and quantised sensors.

    Maps with exact sensors of a controller that :func:`furuta_pin.sim.compiled.policy_from_controller`
    vectorises (the textbook supervisors, any catch test) run on the batched backend (equal to the
    simulator's to 1e-9, ``tests/test_fast.py``); the others on the simulator backend.
    """
    from furuta_pin.controllers.registry import make_controller
    from furuta_pin.errors import ControllerError
    from furuta_pin.sim.compiled import policy_from_controller

    def vectorises(name: str) -> bool:
        try:
            policy_from_controller(make_controller(name, model))
        except ControllerError:
            return False
        return True

    model = load_model("hernandez_guzman")
    rig = model.rig
    theta, rate = math.pi + np.linspace(-0.5, 0.5, n), np.linspace(-2.0, 2.0, n)
    cfg = SimConfig(ts=rig.ts, duration=15.0, saturation=rig.torque_limit)
    maps = {}
    for name in names:
        for label, sensors in (
            ("exact", SensorConfig.exact()),
            ("quantised", SensorConfig(counts_per_rev=rig.counts_per_rev)),
        ):
            backend = "batched" if label == "exact" and vectorises(name) else "simulator"
            maps[name, label] = success_map(
                model,
                lambda m, name=name: make_controller(name, m),
                theta,
                rate,
                cfg,
                sensors,
                backend=backend,
            )
    return maps


def _fractions(maps: dict) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for (name, label), sm in maps.items():
        out.setdefault(name, {})[label] = sm.fraction
    return out


def default_map(n: int) -> dict:
    """Success of the default controller (the catch window) and of the same law with the Fig. 15.8 test.

    Writes ``docs/img/success_map.png`` (rows: ``textbook``, ``textbook_window``; columns: sensors).
    """
    maps = _maps(("textbook", "textbook_window"), n)
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 8), layout="constrained")
    for ax, ((name, label), sm) in zip(axes.ravel(), maps.items()):
        ax.pcolormesh(
            sm.theta - math.pi,
            sm.rate,
            sm.success.astype(float),
            cmap="RdYlGn",
            vmin=0,
            vmax=1,
            shading="nearest",
        )
        ax.set_title(f"{name}, {label}: {100 * sm.fraction:.0f} % balanced at 15 s")
        ax.set_xlabel(r"$\theta_{pend}(0) - \pi$ [rad]")
        ax.set_ylabel(r"$\dot\theta_{pend}(0)$ [rad/s]")
    fig.savefig(IMG / "success_map.png", dpi=110)
    plt.close(fig)
    return _fractions(maps)


def registry_maps(n: int) -> dict:
    """Success fractions of the astrom and speed-gradient entries over the same grid."""
    return _fractions(_maps(("astrom", "speed_gradient"), n))


def acosta_roa(tol: float) -> dict:
    """Acosta Fig. 6: largest theta* recovered from (theta*, 0, 0, 0) under the rig's saturation."""
    model = load_model("acosta")
    rig = model.rig
    cfg = SimConfig(ts=rig.ts, duration=5.0, saturation=rig.torque_limit)
    sensors = SensorConfig(counts_per_rev=rig.counts_per_rev)
    out = {}
    for label, factory in (("lqr", default_lqr), ("io_linearising", lambda m: IOLinearising.from_model(m))):
        r = largest_recovered(model, factory, cfg, sensors, backend="simulator", tol=tol)
        out[label] = {"theta_star": r.theta_star, "first_failure": r.first_failure}
    io = IOLinearising.from_model(model)
    out["io_linearising"]["singular_angle"] = io.singular_angle
    out["io_linearising"]["gains"] = {"k1": io.k1, "k2": io.k2, "ky": io.ky, "b": io.b}
    out["lqr"]["K"] = default_lqr(model).K.tolist()
    return out


def _swing_row(sc: Scenario) -> dict:
    res = run_scenario(sc)
    m, log = res.model, res.log
    p2 = np.array([m.arm_momentum(x[:2], x[2:]) for x in log.x])
    return {
        "rig": sc.rig,
        "controller": sc.controller,
        "quantise": sc.quantise,
        "friction": ",".join(res.summary()["friction"]) or "none",  # type: ignore[arg-type]
        "compensation": sc.compensation,
        "caught": res.caught,
        "t_catch": res.t_catch,
        "balanced": res.balanced,
        "max_abs_torque": res.max_abs_torque,
        "E_end": float(log.energy[-1]),
        "max_abs_p2": float(np.max(np.abs(p2))),
    }


def swing_ups() -> list[dict]:
    """Each swing-up under the supervisor (and the smooth law) from the default start, 15 s.

    The textbook rig with its sensors; the acosta rig without friction, with Table 2 friction, and
    with it compensated (Acosta Fig. 4), with the rig's encoders and with exact angles.
    """
    from joblib import Parallel, delayed

    names = ("textbook", "astrom", "speed_gradient", "smooth")
    scenarios = [Scenario(controller=n) for n in ("textbook_window", *names)]
    for quantise in (True, False):
        for n in names:
            scenarios += [
                Scenario(rig="acosta", controller=n, quantise=quantise, friction=False),
                Scenario(rig="acosta", controller=n, quantise=quantise),
                Scenario(rig="acosta", controller=n, quantise=quantise, compensation=True),
            ]
    return list(Parallel(n_jobs=2)(delayed(_swing_row)(sc) for sc in scenarios))


class _Zero(Controller):
    name = "zero"

    def __call__(self, t: float, x: np.ndarray) -> float:
        return 0.0


def zero_input_drift(duration: float = 3.0) -> dict:
    """E and p2 under zero inner control on acosta (pendulum released 2.5 rad from hanging), 1 ms, exact."""
    model = load_model("acosta")
    rig = model.rig
    out = {}
    for label, fr, comp in (
        ("no friction", False, False),
        ("uncompensated", True, False),
        ("compensated", True, True),
    ):
        sc = Scenario(rig="acosta", friction=fr)
        plant = Plant(model, plant_components(sc, model))
        c: Controller = FrictionCompensated(_Zero(), rig.arm_friction, rig.ts) if comp else _Zero()
        log = simulate(plant, c, [0.0, math.pi - 2.5, 0.0, 0.0], SimConfig(rig.ts, duration))
        p2 = np.array([model.arm_momentum(x[:2], x[2:]) for x in log.x])
        out[label] = {
            "max_abs_p2": float(np.max(np.abs(p2))),
            "p2_end": float(p2[-1]),
            "dE": float(log.energy[-1] - log.energy[0]),
            "max_abs_dE": float(np.max(np.abs(log.energy - log.energy[0]))),
        }
    return out


class _RateRecorder(Wrapper):
    """Passes through a controller and records the arm rate it used (the EKF's, else the measured)."""

    def __init__(self, inner: Controller) -> None:
        self.inner = inner
        self.name = inner.name
        self.rates: list[float] = []

    def reset(self) -> None:
        super().reset()
        self.rates = []

    def __call__(self, t: float, x: np.ndarray) -> float:
        u = self.inner(t, x)
        obs = getattr(self.inner, "observer", None)
        self.rates.append(float(x[2]) if obs is None else float(obs.s_hat[2]))  # type: ignore[index]
        return u


def _encoder_row(controller: str, estimator: str, friction: bool, offset: float, duration: float) -> dict:
    """One acosta run with the rig's encoders: the rates from the difference or from the EKF."""
    sc = Scenario(
        rig="acosta",
        controller=controller,
        friction=friction,
        compensation=friction,
        x0=(0.0, math.pi - offset, 0.0, 0.0),
        duration=duration,
    )
    model, ctrl, config, sensors = build(sc)  # with encoders, compensation runs on the EKF
    if friction and estimator == "backward":
        ctrl = FrictionCompensated(ctrl.inner, ctrl.friction, config.ts)  # on the backward difference
    elif estimator == "ekf" and not friction:
        ctrl = Observed(ctrl, StateObserver(model, config.ts, ObserverConfig.for_rig(model)))
    rec = _RateRecorder(ctrl)
    log = Simulator(Plant(model, plant_components(sc, model)), rec, config, sensors).run(np.array(sc.x0))
    sup = supervisor_of(ctrl)
    err = np.array(rec.rates) - log.x[:, 2]
    return {
        "controller": controller,
        "friction": friction,
        "estimator": estimator,
        "offset": offset,
        "t_catch": sup.t_catch if sup is not None else None,
        "balanced": balanced(log),
        "max_abs_torque": float(np.max(np.abs(log.tau))),
        "rms_arm_rate_error": float(np.sqrt(np.mean(err**2))),
    }


def encoder_swing_ups(duration: float = 15.0) -> dict:
    """Compensated swing-ups on acosta with the rig's encoders: backward difference against the EKF.

    From the default start (15 s), and the EKF from seven start offsets; plus the frictionless
    speed-gradient law on the difference and on the EKF.
    """
    from joblib import Parallel, delayed

    names = ("speed_gradient", "textbook", "astrom")
    jobs = [(n, e, True, 0.1) for n in names for e in ("backward", "ekf")]
    jobs += [("speed_gradient", e, False, 0.1) for e in ("backward", "ekf")]
    offsets = (0.05, 0.08, 0.12, 0.15, 0.2, 0.3, 0.5)
    sweep = [(n, "ekf", True, d) for n in names for d in offsets]
    rows = list(Parallel(n_jobs=2)(delayed(_encoder_row)(*j, duration) for j in jobs + sweep))
    default, swept = rows[: len(jobs)], rows[len(jobs) :]
    return {
        "default_start": default,
        "offsets": {
            n: {
                "caught_and_balanced": sum(
                    1 for r in swept if r["controller"] == n and r["t_catch"] is not None and r["balanced"]
                ),
                "of": len(offsets),
                "t_catch": [r["t_catch"] for r in swept if r["controller"] == n],
            }
            for n in names
        },
    }


def main(argv: list[str] | None = None) -> int:
    """Run all reproductions and print the numbers as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarser grids, shorter runs")
    ap.add_argument(
        "--only", choices=("swing_ups", "compensation", "success_map"), help="run one section only"
    )
    args = ap.parse_args(argv)
    IMG.mkdir(parents=True, exist_ok=True)
    if args.only is not None:
        section = {
            "swing_ups": swing_ups,
            "compensation": lambda: {
                "zero_input_drift": zero_input_drift(),
                "encoder_swing_ups": encoder_swing_ups(),
            },
            "success_map": lambda: {
                "default": default_map(5 if args.quick else 11),
                "registry": registry_maps(5 if args.quick else 11),
            },
        }[args.only]
        print(json.dumps({args.only: section()}, indent=2))
        return 0
    results = {
        "swing_ups": swing_ups(),
        "zero_input_drift": zero_input_drift(),
        "encoder_swing_ups": encoder_swing_ups(),
        "fig_15_8": fig_15_8(60.0 if args.quick else 200.0),
        "experiment_15_7": experiment_15_7(30.0),
        "acosta_roa": acosta_roa(0.02 if args.quick else 2e-3),
        "success_map": default_map(5 if args.quick else 11),
        "registry_maps": registry_maps(5 if args.quick else 11),
    }
    print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
