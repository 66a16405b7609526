"""Sweeps: the balanced test and the region-of-attraction bisection contract."""

import math

import numpy as np
import pytest

from furuta_pin import load_model
from furuta_pin.controllers.base import StateFeedback
from furuta_pin.controllers.registry import TABLE_15_3A
from furuta_pin.errors import SimulationError
from furuta_pin.sim.simulator import SimConfig
from furuta_pin.sim.sweeps import is_balanced, largest_recovered, recovers, success_map


def test_is_balanced_wraps_multiples_of_two_pi():
    """A pendulum at 6 pi + 0.01 over the window is balanced; 0.06 rad off is not."""
    t = np.linspace(0, 3, 31)
    x = np.zeros((31, 4))
    x[:, 1] = 6 * math.pi + 0.01
    assert is_balanced(t, x, window=2.0)
    x[-1, 1] = 0.06
    assert not is_balanced(t, x, window=2.0)


def _factory(model):
    return StateFeedback(TABLE_15_3A)


def test_largest_recovered_brackets_the_boundary():
    """The bisection returns a recovered theta* and a failing one within tol of each other."""
    model = load_model("hernandez_guzman")
    cfg = SimConfig(ts=0.01, duration=3.0, saturation=0.092)
    r = largest_recovered(model, _factory, cfg, coarse=0.1, upper=1.0, tol=0.02, n_jobs=1, progress=False)
    assert r.first_failure is not None and 0 < r.first_failure - r.theta_star <= 0.02 + 1e-12
    ok = recovers(model, _factory, [r.theta_star, r.first_failure], cfg, n_jobs=1, progress=False)
    assert ok.tolist() == [True, False]


def _window(model):
    from furuta_pin.controllers.registry import make_controller

    return make_controller("textbook_window", model)


@pytest.mark.parametrize(
    ("factory", "theta", "duration"),
    [
        (_factory, [0.1, 0.4, 0.8], 2.5),
        # the default controller (swing-up caught in the window) from near hanging
        (_window, [math.pi - 0.3, math.pi - 0.02, math.pi + 0.3], 4.0),
    ],
    ids=["state_feedback", "textbook_window"],
)
def test_batched_and_simulator_maps_agree(factory, theta, duration):
    """The batched rollout and the per-state simulator give the same outcomes (state feedback, the default)."""
    model = load_model("hernandez_guzman")
    cfg = SimConfig(ts=0.01, duration=duration, saturation=0.092)
    rate = [-1.0, 0.0]
    a = success_map(model, factory, theta, rate, cfg, backend="batched", n_jobs=1, progress=False, window=1.0)
    b = success_map(
        model, factory, theta, rate, cfg, backend="simulator", n_jobs=1, progress=False, window=1.0
    )
    np.testing.assert_array_equal(a.success, b.success)
    assert 0 < a.fraction < 1


def test_catch_window_widens_the_default_swing_ups_success():
    """Near hanging the default (the law caught in the window) balances from every start; the Fig. 15.8 test fails some.

    The window |e| < 0.3, |de| < 4 contains the Fig. 15.8 set sqrt(3 e^2 + 0.1 de^2) < 0.2.
    """
    from furuta_pin.controllers.registry import make_controller
    from furuta_pin.plant.sensors import SensorConfig

    model = load_model("hernandez_guzman")
    rig = model.rig
    cfg = SimConfig(ts=rig.ts, duration=15.0, saturation=rig.torque_limit)
    sensors = SensorConfig(counts_per_rev=rig.counts_per_rev)
    theta, rate = math.pi + np.array([-0.05, 0.05, 0.3]), np.array([0.0, 1.0])
    maps = {
        name: success_map(
            model,
            lambda m, n=name: make_controller(n, m),
            theta,
            rate,
            cfg,
            sensors,
            "simulator",
            1,
            progress=False,
        )
        for name in ("textbook", "textbook_window")
    }
    assert maps["textbook_window"].fraction == 1.0
    assert maps["textbook"].fraction < maps["textbook_window"].fraction


# ------------------------------------------------------------------ execution, errors, Monte Carlo
def test_chunks_are_sized_from_workers_and_work():
    """~4 tasks per worker, none below the minimum chunk, covering every item once in order."""
    from furuta_pin.sim.sweeps import TASKS_PER_WORKER, plan_chunks

    for n, w, mn in [(10000, 2, 128), (1000, 2, 128), (100, 2, 128), (7, 3, 1), (1, 8, 1), (50, 16, 1)]:
        chunks = plan_chunks(n, w, mn)
        sizes = [c.stop - c.start for c in chunks]
        assert sum(sizes) == n and chunks[0].start == 0 and chunks[-1].stop == n
        assert all(a.stop == b.start for a, b in zip(chunks, chunks[1:]))
        assert len(chunks) <= TASKS_PER_WORKER * w
        assert len(chunks) == 1 or min(sizes) >= mn
    assert len(plan_chunks(10000, 2, 128)) == 8  # n_jobs=-1 on 2 cores: 8 tasks, not 4
    assert plan_chunks(0, 2) == []


def _broken(model):
    raise RuntimeError("factory broke")


@pytest.mark.parametrize("backend", ["batched", "simulator"])
def test_a_task_error_is_reported_with_its_state_not_counted(backend):
    """A factory that raises gives errors naming each state; the map counts no controller failure."""
    model = load_model("hernandez_guzman")
    cfg = SimConfig(ts=0.01, duration=0.5, saturation=0.092)
    m = success_map(model, _broken, [0.1, 0.2], [0.0], cfg, backend=backend, n_jobs=1, progress=False)
    assert m.status.tolist() == [[1, 1]] and math.isnan(m.fraction)
    assert [e.state for e in m.errors] == [(0.0, 0.1, 0.0, 0.0), (0.0, 0.2, 0.0, 0.0)]
    assert all("factory broke" in e.message for e in m.errors)


def _singular(model):
    from furuta_pin.controllers.swingup_textbook import TextbookGains, TextbookSwingUp

    return TextbookSwingUp.from_model(model, TextbookGains(kE=1e6, kw=1e-6, kd=1.0, kth=1.0))


def test_a_singular_law_is_an_error_of_that_state_only():
    """(15.10) undefined near hanging (den <= 0) is reported for those starts; the upright start finishes."""
    model = load_model("hernandez_guzman")
    cfg = SimConfig(ts=0.01, duration=0.3, saturation=0.092)
    m = success_map(model, _singular, [math.pi - 0.1, 0.0], [3.0], cfg, n_jobs=1, progress=False, window=0.1)
    assert m.status.tolist() == [[1, 0]]
    assert m.errors[0].state == (0.0, math.pi - 0.1, 0.0, 3.0)
    assert "non-finite torque at t = 0.0000 s" in m.errors[0].message


def test_wilson_interval_matches_the_closed_form_values():
    """Wilson 95 %: 5/10 -> [0.2366, 0.7634], 0/10 -> [0, z^2/(n + z^2)] = [0, 0.2775], 10/10 mirrored."""
    from furuta_pin.sim.sweeps import wilson_interval

    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.236593, abs=1e-6) and hi == pytest.approx(0.763407, abs=1e-6)
    z2 = 1.959963984540054**2
    assert wilson_interval(0, 10) == pytest.approx((0.0, z2 / (10 + z2)), abs=1e-12)
    assert wilson_interval(10, 10) == pytest.approx((10 / (10 + z2), 1.0), abs=1e-12)
    with pytest.raises(SimulationError, match="n >= 1"):
        wilson_interval(1, 0)


def test_drawn_rigs_have_mean_one_and_the_relative_std():
    """Lognormal factors: mean 1 and std rel_std (20,000 draws, 4-sigma bounds); fields scaled, tuples together."""
    from furuta_pin import PRESETS
    from furuta_pin.sim.sweeps import draw_rigs

    rig = PRESETS["hernandez_guzman"]
    rigs, f = draw_rigs(rig, {"pend_mass": 0.1, "pend_inertia": 0.3}, 20000, seed=3)
    n = f.shape[0]
    for j, rel in enumerate((0.1, 0.3)):
        assert abs(f[:, j].mean() - 1.0) < 4 * rel / math.sqrt(n)
        assert abs(f[:, j].std() - rel) < 4 * rel * math.sqrt(2.0 / n) * 1.5
    assert np.all(f > 0)
    assert rigs[7].pend_mass == pytest.approx(rig.pend_mass * f[7, 0], rel=1e-15)
    np.testing.assert_allclose(rigs[7].pend_inertia, np.array(rig.pend_inertia) * f[7, 1], rtol=1e-15)
    with pytest.raises(SimulationError, match="perturbable"):
        draw_rigs(rig, {"colour": 0.1}, 3)


def test_monte_carlo_without_spread_repeats_the_nominal_run():
    """rel_std 0: every drawn rig is the nominal one, so all samples share the single run's outcome."""
    from furuta_pin.controllers.registry import make_controller
    from furuta_pin.sim.simulator import Simulator
    from furuta_pin.sim.sweeps import monte_carlo, wilson_interval

    model = load_model("hernandez_guzman")
    cfg = SimConfig(ts=0.01, duration=6.0, saturation=model.rig.torque_limit)
    x0 = [0.0, math.pi - 0.1, 0.0, 0.0]
    res = monte_carlo(model.rig, _window, {"pend_mass": 0.0}, 3, x0, cfg, n_jobs=1, progress=False)
    log = Simulator(model, make_controller("textbook_window", model), cfg).run(x0)
    assert res.caught.tolist() == [is_balanced(log.t, log.x)] * 3
    assert res.probability == float(res.caught[0])
    assert res.interval == wilson_interval(int(res.caught.sum()), 3)


def test_declared_joblib_floor_has_the_dask_generator():
    """pyproject's joblib floor is >= 1.4.0, the first whose dask backend takes return_as='generator'."""
    import re
    from importlib.metadata import version
    from pathlib import Path

    import tomllib

    from furuta_pin.sim.sweeps import JOBLIB_FLOOR

    deps = tomllib.loads((Path(__file__).parent.parent / "pyproject.toml").read_text())["project"][
        "dependencies"
    ]
    spec = next(d for d in deps if d.startswith("joblib"))
    floor = tuple(int(v) for v in re.fullmatch(r"joblib>=([\d.]+)", spec).group(1).split("."))
    assert floor + (0,) * (3 - len(floor)) >= JOBLIB_FLOOR == (1, 4, 0)
    installed = tuple(int(v) for v in re.findall(r"\d+", version("joblib"))[:3])
    assert installed >= JOBLIB_FLOOR


def test_ray_scheduler_is_optional():
    """Without ray installed, the 'ray' scheduler says which extra to install."""
    from furuta_pin.sim.sweeps import executor

    try:
        import ray  # noqa: F401
    except ImportError:
        with pytest.raises(SimulationError, match=r"furuta_pin\[ray\]"):
            with executor("ray"):
                pass
    else:  # pragma: no cover - ray is not installed here
        pytest.skip("ray is installed: the Ray path is exercised by test_dask_map_equals_serial's sibling")


@pytest.mark.parametrize("backend", ["batched", "simulator"])
def test_a_diverged_loop_is_a_failure_not_an_error(backend):
    """The unsaturated default LQR from 1.5 rad on the QUBE diverges (non-finite state): not balanced, not an error."""
    from furuta_pin import PRESETS
    from furuta_pin.controllers.registry import default_lqr as lqr
    from furuta_pin.sim.compiled import STATUS_STATE, FastDynamics, rollout

    model = load_model(PRESETS["qube_servo2"].replace(torque_limit=math.inf))
    cfg = SimConfig(ts=0.002, duration=2.0)

    X0 = np.array([[0.0, 1.5, 0.0, 0.0], [0.0, 0.05, 0.0, 0.0]])
    pre = rollout(FastDynamics(model), lqr(model), X0, ts=cfg.ts, duration=cfg.duration, on_error="report")
    assert pre.status.tolist() == [STATUS_STATE, 0]  # the premise: the first start really diverges
    m = success_map(
        model, lqr, [1.5, 0.05], [0.0], cfg, backend=backend, n_jobs=1, progress=False, window=0.5
    )
    assert m.status.tolist() == [[0, 0]] and m.errors == ()
    assert m.success.tolist() == [[False, True]] and m.fraction == 0.5
