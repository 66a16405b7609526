"""Round trip: simulate a log with the effects of a model, identify it, save it, and get the model back.

The log is simulated by the simulator's own plant components, composed exactly as
``sim --model`` composes a saved model's effects
(:func:`furuta_pin.identify.effects.base.compose_components`); the identification fits the
same effects, whose regression columns are those components' laws. Every parameter must
come back within its Bonferroni interval, :func:`z_family` standard errors of the truth
(2.84 for the 11 parameters of one log, 2.64 for 6): the parameters of one log share a
95 % family-wise level, so that one of them outside its own 95 % interval by chance (a
probability of about 40 % for 11) does not fail the test.

Two logs cover every effect kind that identify can save. The armature lag and the input
delay are not both in one log, nor the back-EMF and the viscous arm: at a 5 ms sample a
12.5 ms lag is a delay of 2.5 samples to first order, and the lagged back-EMF ``-b lag(w)``
is the viscous column ``-b w`` to first order, so in one log those pairs trade off against
each other (their standard errors are then larger than the truth; the test would show
nothing). The true rig differs from the URDF the fit is given by the standard +-10 % errors.
LuGre replaces Coulomb on the arm in a model, so it has its own log.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from furuta_pin.description.rig import get_rig
from furuta_pin.identify.base_params import base_parameters, represent
from furuta_pin.identify.effects import EffectContext, SimContext, registry
from furuta_pin.identify.effects.base import compose_components
from furuta_pin.identify.fit import Active, Fitter
from furuta_pin.identify.momentum import MomentumRegressor
from furuta_pin.identify.pipeline import IdentifyConfig
from furuta_pin.identify.saved_model import load_saved_model, write_saved_model
from furuta_pin.identify.segments import prepare_segments
from furuta_pin.identify.select import fit_effect
from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec, generate, true_rig
from furuta_pin.identify.uncertainty import standard_errors
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.friction import CoulombViscous

#: The family-wise level: every parameter of a log inside its interval with 95 % probability together.
FAMILY_LEVEL = 0.95


def z_family(n: int) -> float:
    """Bonferroni half-width in standard errors for ``n`` parameters at :data:`FAMILY_LEVEL`, two-sided."""
    return float(stats.norm.isf((1.0 - FAMILY_LEVEL) / (2.0 * n)))


MECHANICAL = {
    "viscous_arm": {"b": 3e-4},
    "coulomb_arm": {"tau_pos": 0.004, "tau_neg": 0.006},
    "viscous_pendulum": {"b": 2e-5},
    "torque_gain": {"gain": 1.2},
    "input_delay": {"samples": 1.5},
    "arm_spring": {"k": 0.01, "theta_rest": 0.3},
    "pendulum_offset": {"offset": 0.02},
    "base_tilt": {"tilt_x": 0.02, "tilt_y": -0.01},
}


def _identify(truth: dict[str, dict[str, float]], seconds: float, seed: int):  # noqa: ANN202 - a test helper
    rig = get_rig("hernandez_guzman")
    log = generate(
        SyntheticSpec(
            duration=seconds, effects=truth, seed=seed, substep=0.0025, param_errors=STANDARD_PARAM_ERRORS
        )
    )
    model = FurutaModel.from_rig(rig)
    regressor = MomentumRegressor(model)
    bp = base_parameters(model, regressor)
    prep = prepare_segments(log, regressor, IdentifyConfig().regression, bp.nb)
    ctx = EffectContext(prep, bp, regressor, model, rig, prep.phi[:, :, bp.index])
    fitter = Fitter(ctx)
    reg = registry()
    linear = [Active(reg[n], {}) for n in truth if not reg[n].n_nonlinear]
    settings = {n: reg[n].candidates(ctx)[0] for n in truth if reg[n].n_nonlinear}
    for (
        name
    ) in settings:  # the nonlinear settings searched as the selection does, the rest of the model known
        others = linear + [Active(reg[m], settings[m]) for m in settings if m != name]
        settings[name] = fit_effect(fitter, others, reg[name]).active[-1].settings
    final = fitter.fit(linear + [Active(reg[m], s) for m, s in settings.items()])
    se = standard_errors(fitter, final)
    return model, bp, ctx, final, se


#: The parameters that are torques (or torques per unit): what a torque gain's anchored inertia scale divides.
TORQUE_PARAMS = {
    ("viscous_arm", "b"),
    ("coulomb_arm", "tau_pos"),
    ("coulomb_arm", "tau_neg"),
    ("viscous_pendulum", "b"),
    ("torque_gain", "gain"),
    ("arm_spring", "k"),
}


def _inertia_scale(seed: int) -> float:
    """The true rig's common inertia scale against the URDF's: the gravity row of its base parameters [-]."""
    model = FurutaModel.from_rig(get_rig("hernandez_guzman"))
    bp = base_parameters(model, MomentumRegressor(model))
    spec = SyntheticSpec(duration=1.0, effects={}, param_errors=STANDARD_PARAM_ERRORS, seed=seed)
    beta, misfit = represent(bp, model, FurutaModel.from_rig(true_rig(spec)))
    assert misfit < 1e-12
    return bp.scale(beta)


def _reportable(truth: dict[str, dict[str, float]], seed: int) -> dict[str, dict[str, float]]:
    """The truth as the fit can report it: its two structural combinations resolved as the fit resolves them.

    * With a torque gain the fit holds the inertias' common scale at the URDF's (the report's
      "torque_gain x common scale of all inertias"): every torque parameter comes back divided
      by the true rig's scale (:func:`_inertia_scale`, 1.012 for the standard errors).
    * With an asymmetric Coulomb law beside the spring, the asymmetry ``a = (tau_pos - tau_neg) / 2``
      is the constant torque ``-a`` (``test_coulomb_asymmetry_is_a_constant_torque``): the levels
      come back equal at their mean, the spring's rest angle shifted by ``-a / k``.
    """
    out = {n: dict(p) for n, p in truth.items()}
    if "coulomb_arm" in out and "arm_spring" in out:
        c, spring = out["coulomb_arm"], out["arm_spring"]
        a = (c["tau_pos"] - c["tau_neg"]) / 2.0
        c["tau_pos"] = c["tau_neg"] = (c["tau_pos"] + c["tau_neg"]) / 2.0
        spring["theta_rest"] -= a / spring["k"]
    if "torque_gain" in out:
        s = _inertia_scale(seed)
        for name, key in TORQUE_PARAMS:
            if name in out and key in out[name]:
                out[name][key] /= s
    return out


def _check_back(truth: dict[str, dict[str, float]], final, se) -> int:  # noqa: ANN001 - a test helper
    z = z_family(sum(len(p) for p in truth.values()))
    checked = 0
    for a, p, s in zip(final.active, final.params, se):
        for key, value in truth[a.effect.name].items():
            err = s.get(key)
            assert err is not None and math.isfinite(err), (a.effect.name, key)
            assert abs(p[key] - value) <= z * err, (a.effect.name, key, p[key], value, err, z)
            checked += 1
    return checked


def test_mechanical_effects_come_back_and_save(tmp_path: Path) -> None:
    """Eight effects simulated by the plant's components are identified back within their Bonferroni intervals.

    The well-determined parameters (the viscous coefficients, gain, spring stiffness, delay,
    encoder offset) have standard errors well below their size, so the test can fail; the
    saved model composes into the same components as the truth. The reference is the truth as the
    fit can report it (:func:`_reportable`): the torques in the URDF's inertia scale, which the
    gain holds, and the Coulomb asymmetry in the spring's rest angle, tied by the fit.
    """
    model, bp, ctx, final, se = _identify(MECHANICAL, 8.0, seed=2)
    assert {a.effect.name for a in final.active} == set(MECHANICAL)
    assert _check_back(_reportable(MECHANICAL, 2), final, se) == 11
    # the structural tie beside the spring: one free level, named for the report
    assert [t.combination for t in final.ties] == [
        "coulomb_arm (tau_pos - tau_neg) / 2 x arm_spring's constant arm torque"
    ]
    coulomb = final.params_of("coulomb_arm")
    assert coulomb is not None and coulomb["tau_pos"] == coulomb["tau_neg"]
    sharp = {("viscous_arm", "b"), ("torque_gain", "gain"), ("arm_spring", "k"), ("input_delay", "samples")}
    for a, p, s in zip(final.active, final.params, se):
        for key in p:
            if (a.effect.name, key) in sharp:
                assert s[key] < 0.25 * abs(MECHANICAL[a.effect.name][key]), (a.effect.name, key, s[key])
    # save, load, and compose: the saved model's simulator is the truth's, with the fitted numbers
    entries = [(a, c, p, s) for a, c, p, s in zip(final.active, final.coeffs, final.params, se)]
    write_saved_model(
        tmp_path / "m", model, bp, final.beta, entries, ctx.prepared.ts, "roundtrip", beta_se=final.beta_se
    )
    saved = load_saved_model(tmp_path / "m")
    comps, skipped = saved.components(saved.simulation_model(), ctx.prepared.ts)
    assert skipped == []
    truth_comps = compose_components(
        [(registry()[n], p) for n, p in MECHANICAL.items()],
        SimContext(model=model, tau=np.zeros(1), ts=ctx.prepared.ts, logged=False),
    )
    assert sorted(type(c).__name__ for c in comps) == sorted(type(c).__name__ for c in truth_comps)
    arm = next(c for c in comps if type(c).__name__ == "ArmFriction")
    assert isinstance(arm.friction, CoulombViscous)
    fitted = dict(zip((a.effect.name for a in final.active), final.params))
    assert arm.friction.sigma2[0] == pytest.approx(fitted["viscous_arm"]["b"], rel=1e-12)
    assert arm.friction.tau_c == pytest.approx(
        (fitted["coulomb_arm"]["tau_pos"], fitted["coulomb_arm"]["tau_neg"]), rel=1e-12
    )


ELECTRICAL = {
    "motor_electrical": {"km": 0.0368, "r": 2.4, "l": 0.03},  # te = L / R = 12.5 ms, b_emf = km^2 / R
    "coulomb_arm": {"tau_pos": 0.004, "tau_neg": 0.006},
    "viscous_pendulum": {"b": 2e-5},
    "arm_spring": {"k": 0.01, "theta_rest": 0.3},
}


def test_armature_comes_back() -> None:
    """The voltage-driven armature (and three effects beside it) is identified back.

    ``b_emf`` within its Bonferroni interval about ``km^2 / R``; ``te``, a nonlinear setting without a
    regression standard error, inside its 95 % profile interval: the training RSS at the
    true ``L / R`` exceeds the minimum by less than the F(1, dof) quantile allows, with
    ``dof`` the training residual's independent samples less the parameters. The log is 12 s: on 8 s
    the filtered-noise standard error of ``b_emf`` is 28 % of it (21.8 % on 12 s, 13.7 % on 16 s).
    """
    _, _, ctx, final, se = _identify(ELECTRICAL, 12.0, seed=2)
    motor = ELECTRICAL["motor_electrical"]
    truth = _reportable({n: p for n, p in ELECTRICAL.items() if n != "motor_electrical"}, 2)
    truth["motor_electrical"] = {"b_emf": motor["km"] ** 2 / motor["r"]}
    assert _check_back(truth, final, se) == 6
    i = [a.effect.name for a in final.active].index("motor_electrical")
    b_se = se[i]["b_emf"]
    assert b_se is not None and b_se < 0.25 * truth["motor_electrical"]["b_emf"]
    fitter = Fitter(ctx)
    te_true = motor["l"] / motor["r"]
    at_truth = fitter.fit(
        [*final.active[:i], Active(final.active[i].effect, {"te": te_true}), *final.active[i + 1 :]]
    )
    prep = ctx.prepared
    m_train = fitter._phi["train"].shape[
        0
    ]  # training intervals, as select.n_effective counts the held-out ones
    n_par = len(final.beta) + sum(a.effect.n_params(c) for a, c in zip(final.active, final.coeffs))
    dof = 2.0 * 2.0 * 0.83 * prep.config.cutoff * m_train * prep.ts - n_par
    f = (at_truth.rss_train - final.rss_train) / (final.rss_train / dof)
    assert final.rss_train <= at_truth.rss_train
    assert f <= stats.f.ppf(0.95, 1, dof), (final.params[i], f, dof)


LUGRE = {
    "lugre_arm": {"sigma0": 40.0, "sigma1": 0.002, "tau_c": 0.004, "tau_s": 0.010, "v_s": 0.3},
    "viscous_arm": {"b": 3e-4},
    "viscous_pendulum": {"b": 2e-5},
    "arm_spring": {"k": 0.01, "theta_rest": 0.3},
}


def test_lugre_level_comes_back() -> None:
    """A LuGre arm (with viscous friction, pendulum damping and a spring) gives back its Coulomb level.

    ``tau_c`` and the four other effects' parameters within their Bonferroni intervals. The
    presliding parameters are not asked: the true presliding displacement ``tau_c / sigma0 =
    1e-4 rad`` is below the encoder's count (1.5e-3 rad), so ``sigma0`` and ``sigma1`` are not
    identifiable from this log (docs/identification_loop.md gives the numbers).
    """
    _, _, _, final, se = _identify(LUGRE, 8.0, seed=2)
    truth = {n: dict(p) for n, p in LUGRE.items()}
    truth["lugre_arm"] = {"tau_c": LUGRE["lugre_arm"]["tau_c"]}
    assert _check_back(truth, final, se) == 5
    i = [a.effect.name for a in final.active].index("lugre_arm")
    assert se[i]["tau_c"] < 0.1 * truth["lugre_arm"]["tau_c"]


def test_coulomb_asymmetry_is_a_constant_torque() -> None:
    """The plant's set-valued step of an asymmetric Coulomb law is the symmetric one's plus a constant torque.

    Levels ``(m + a, m - a)`` and a constant arm torque ``c`` against levels ``(m, m)`` and ``c - a``:
    for every start (at rest, sliding on, reversing) the substep's end speed is the same and the
    friction differs by ``a`` exactly, to rounding (:func:`furuta_pin.model.friction.static_map_step`,
    the backward-Euler step the plant uses). So no log can tell the asymmetry from the spring's
    ``k theta_rest``, which is why the fit ties the levels beside a spring (``CoulombArm.tie``).
    """
    from furuta_pin.model.friction import static_map_step

    rng = np.random.default_rng(7)
    m, a = 0.005, -0.001
    asym, sym = (m + a, m - a), (m, m)  # (+, -) columns of tau_c and of tau_s = tau_c: Coulomb
    zero = (0.0, 0.0)
    regimes = {"rest": 0, "slide": 0, "reverse": 0, "stick": 0}
    for _ in range(4000):
        w, h = rng.uniform(50.0, 500.0), rng.choice([1.25e-3, 2.5e-3])
        v0 = rng.choice([0.0, 1.0, -1.0]) * rng.uniform(0.0, 0.05)
        v_free = v0 + rng.uniform(-2.0, 2.0) * max(
            abs(v0), h * w * m
        )  # near the band: stops, slips, reversals
        f1, v1 = static_map_step(zero, asym, asym, (1.0, 1.0), v0, v_free, w, h)
        f2, v2 = static_map_step(zero, sym, sym, (1.0, 1.0), v0, v_free - h * w * a, w, h)
        assert v1 == pytest.approx(v2, abs=1e-15)
        assert f1 == pytest.approx(f2 + a, abs=1e-15)
        regimes["rest" if v0 == 0.0 else ("reverse" if v0 * v_free < 0 else "slide")] += 1
        regimes["stick"] += v1 == 0.0
    assert min(regimes.values()) > 200  # every regime is exercised
