"""Identification on simulated logs with effects the tool is not told about (docs/identification.md).

Every log: the textbook rig's encoders (1600 and 4000 counts/rev), 200 Hz, 12 s,
a PD + multisine excitation about the hanging pendulum, and the true rig off the
URDF by +10 % pendulum mass, -8 % pendulum COM, +10 % pendulum inertia, -10 % arm
inertia and +5 % arm length. The clean twin has the same rig, excitation and
quantisation and no effect; its held-out residual is the floor F.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_pin import get_rig, load_model
from furuta_pin.identify.pipeline import IdentifyConfig, identify
from furuta_pin.identify.report import summary, to_dict
from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec, generate, true_rig

ERRORS = STANDARD_PARAM_ERRORS
LUGRE = {"sigma0": 40.0, "sigma1": 0.002, "tau_c": 0.004, "tau_s": 0.010, "v_s": 0.3}
CASES: dict[str, dict[str, dict[str, float]]] = {
    "clean": {},
    "viscous_arm": {"viscous_arm": {"b": 3e-4}},
    "coulomb_arm": {"coulomb_arm": {"tau_pos": 0.004, "tau_neg": 0.006}},
    "lugre_arm": {"lugre_arm": LUGRE},
    "viscous_pendulum": {"viscous_pendulum": {"b": 2e-5}},
    "torque_gain": {"torque_gain": {"gain": 0.7}},
    "input_delay": {"input_delay": {"samples": 1.5}},
    "arm_spring": {"arm_spring": {"k": 0.01, "theta_rest": 0.3}},
    "pendulum_offset": {"pendulum_offset": {"offset": 0.03}},
    "base_tilt": {"base_tilt": {"tilt_x": 0.02, "tilt_y": -0.01}},
    "motor_electrical": {"motor_electrical": {"km": 0.0368, "r": 2.4, "l": 0.03}},
    "spring+pendulum": {"arm_spring": {"k": 0.01, "theta_rest": 0.3}, "viscous_pendulum": {"b": 2e-5}},
    "tilt+offset+gain": {
        "base_tilt": {"tilt_x": 0.02, "tilt_y": -0.01},
        "pendulum_offset": {"offset": 0.03},
        "torque_gain": {"gain": 1.4},
    },
    "viscous+offset+pendulum": {
        "viscous_arm": {"b": 3e-4},
        "pendulum_offset": {"offset": 0.03},
        "viscous_pendulum": {"b": 2e-5},
    },
}
# The effects the tool must report for each log (motor_electrical's back-emf is its b_emf).
EXPECTED = {name: set(effects) for name, effects in CASES.items()}
RIPPLE = (0.004, 6)  # [N m], periods per revolution: outside the library

_CACHE: dict[tuple[str, int, bool], dict[str, object]] = {}


def _run(name: str, seed: int = 0, simulate: bool = True) -> dict[str, object]:
    """The report of a case on the excitation of ``seed``.

    ``ripple`` adds the out-of-library ripple, ``exact_urdf`` is the clean log of the URDF's rig;
    ``simulate=False`` skips the open-loop simulations.
    """
    key = (name, seed, simulate)
    if key not in _CACHE:
        rig = get_rig("hernandez_guzman")
        ripple = RIPPLE if name == "ripple" else None
        effects = {} if name in ("ripple", "exact_urdf") else CASES[name]
        errors = {} if name == "exact_urdf" else ERRORS
        spec = SyntheticSpec(duration=12.0, effects=effects, param_errors=errors, ripple=ripple, seed=seed)
        _CACHE[key] = to_dict(
            identify(generate(spec), load_model(rig), rig, IdentifyConfig(simulate=simulate))
        )
    return _CACHE[key]


def _R(err: dict[str, float]) -> float:
    return math.hypot(err["torque_rmse_arm"], err["torque_rmse_pend"])


def _params(report: dict[str, object], name: str) -> dict[str, float]:
    for e in report["effects"]:  # type: ignore[union-attr]
        if e["name"] == name:
            return e["params"]
    raise AssertionError(f"{name} not found; found {[e['name'] for e in report['effects']]}")  # type: ignore[union-attr]


def _scale_ratio() -> float:
    """m1 l1 of the URDF over the true rig's: the scale a torque gain is reported against."""
    nominal = get_rig("hernandez_guzman")
    true = true_rig(SyntheticSpec(param_errors=ERRORS))
    return (nominal.pend_mass * nominal.pend_com) / (true.pend_mass * true.pend_com)


@pytest.mark.parametrize("name", list(CASES))
def test_true_effects_found_and_nothing_spurious(name: str) -> None:
    """The effects in the log, and only those, are reported (none on the clean log)."""
    found = {e["name"] for e in _run(name)["effects"]}  # type: ignore[union-attr]
    assert found == EXPECTED[name]


@pytest.mark.parametrize("name", [n for n in CASES if n != "clean"])
def test_effect_explained(name: str) -> None:
    """(R_before - R_after) >= 0.95 (R_before - F), with F the clean twin's held-out residual."""
    report = _run(name)
    floor = _R(_run("clean")["error_after"])  # type: ignore[arg-type]
    before, after = _R(report["error_before"]), _R(report["error_after"])  # type: ignore[arg-type]
    assert before - after >= 0.95 * (before - floor)


@pytest.mark.parametrize("name", list(CASES))
def test_sim_rmse_falls(name: str) -> None:
    """The open-loop 1 s simulations track the log better after the fit, on both joints."""
    report = _run(name)
    for joint in ("sim_rmse_arm", "sim_rmse_pend"):
        assert report["error_after"][joint] < report["error_before"][joint]  # type: ignore[index]


@pytest.mark.parametrize("name", list(CASES))
def test_nothing_unexplained_after_fit(name: str) -> None:
    """After the fit the probe basis predicts less than 30 % of the held-out residual."""
    assert _run(name)["residual"]["explained_by_probes_after"] < 0.3  # type: ignore[index, operator]


def test_floor_below_one_percent() -> None:
    """The clean log's held-out residual is at most 1 % of the RMS commanded torque (1600/4000 counts, 200 Hz)."""
    assert get_rig("hernandez_guzman").counts_per_rev == (1600, 4000)  # 400 and 1000 ppr, x4
    report = _run("clean")
    assert report["ts"] == pytest.approx(0.005)
    assert _R(report["error_after"]) <= 0.01 * report["tau_rms"]  # type: ignore[arg-type, operator]


def test_inertial_refit_recovers_parameter_errors() -> None:
    """The refitted coefficients of the clean log match the true rig's M22 and m1 g l1 within 2 %."""
    from furuta_pin.identify.base_params import base_parameters, coefficients
    from furuta_pin.identify.momentum import MomentumRegressor

    true = load_model(true_rig(SyntheticSpec(param_errors=ERRORS)))
    reg = MomentumRegressor(true)
    ref = coefficients(base_parameters(true, reg), reg, base_parameters(true, reg).nominal)
    fitted = _run("clean")["fitted_params"]["coefficients"]  # type: ignore[index]
    for key in ("M22[1]", "g_pend[sin p]", "M12[cos p]"):
        assert fitted[key] == pytest.approx(ref[key], rel=0.02)


def test_parameters_recovered() -> None:
    """Each single effect's parameters are recovered within the stated tolerances."""
    assert _params(_run("viscous_arm"), "viscous_arm")["b"] == pytest.approx(3e-4, rel=0.03)
    c = _params(_run("coulomb_arm"), "coulomb_arm")
    assert (c["tau_pos"], c["tau_neg"]) == pytest.approx((0.004, 0.006), rel=0.05)
    lg = _params(_run("lugre_arm"), "lugre_arm")
    assert lg["tau_c"] == pytest.approx(LUGRE["tau_c"], rel=0.05)
    # tau_s and v_s are not asserted: this excitation does not identify the Stribeck hump (over
    # seeds 0-5 tau_s comes out 0.0041-0.022 against 0.010; docs/identification.md). An earlier
    # check of its area passed only because the refinement's first simplex froze tau_s / tau_c at 2.
    assert _params(_run("viscous_pendulum"), "viscous_pendulum")["b"] == pytest.approx(2e-5, rel=0.05)
    # the gain is relative to the URDF's inertia scale (identifiability), i.e. 0.7 m1l1_urdf / m1l1_true
    assert _params(_run("torque_gain"), "torque_gain")["gain"] == pytest.approx(
        0.7 * _scale_ratio(), rel=0.02
    )
    assert _params(_run("input_delay"), "input_delay")["samples"] == pytest.approx(1.5, abs=0.05)
    s = _params(_run("arm_spring"), "arm_spring")
    assert s["k"] == pytest.approx(0.01, rel=0.02)
    assert s["theta_rest"] == pytest.approx(0.3, abs=0.01)
    assert _params(_run("pendulum_offset"), "pendulum_offset")["offset"] == pytest.approx(0.03, abs=1e-3)
    # the tilt columns use the URDF's masses: the tilt is off by the static-moment error (here ~10 %)
    t = _params(_run("base_tilt"), "base_tilt")
    assert (t["tilt_x"], t["tilt_y"]) == pytest.approx((0.02, -0.01), rel=0.15)
    me = _params(_run("motor_electrical"), "motor_electrical")
    assert me["te"] == pytest.approx(0.03 / 2.4, rel=0.1)
    assert me["b_emf"] == pytest.approx(0.0368**2 / 2.4, rel=0.05)


def test_combinations_recovered() -> None:
    """Parameters of the combined logs match the single-effect tolerances."""
    sp = _run("spring+pendulum")
    assert _params(sp, "arm_spring")["k"] == pytest.approx(0.01, rel=0.02)
    assert _params(sp, "viscous_pendulum")["b"] == pytest.approx(2e-5, rel=0.05)
    tog = _run("tilt+offset+gain")
    assert _params(tog, "torque_gain")["gain"] == pytest.approx(1.4 * _scale_ratio(), rel=0.02)
    assert _params(tog, "pendulum_offset")["offset"] == pytest.approx(0.03, abs=1.5e-3)
    assert _params(tog, "base_tilt")["tilt_x"] == pytest.approx(0.02, rel=0.15)
    vop = _run("viscous+offset+pendulum")
    assert _params(vop, "viscous_arm")["b"] == pytest.approx(3e-4, rel=0.03)
    assert _params(vop, "pendulum_offset")["offset"] == pytest.approx(0.03, abs=1e-3)
    assert _params(vop, "viscous_pendulum")["b"] == pytest.approx(2e-5, rel=0.05)


def test_refit_accepted_only_where_it_helps_held_out() -> None:
    """The inertia refit is kept on the wrong URDF (both joints fall) and refused on the exact one (scale 1)."""
    wrong = _run("clean")["inertia_refit"]  # type: ignore[index]
    assert wrong["accepted"] is True  # type: ignore[index]
    for a, b in zip(wrong["torque_rmse_with_refit"], wrong["torque_rmse_urdf_inertias"]):  # type: ignore[index]
        assert a < 0.5 * b
    exact = _run("exact_urdf")
    assert exact["inertia_refit"]["accepted"] is False  # type: ignore[index]
    assert exact["fitted_params"]["scale"] == pytest.approx(1.0, abs=1e-12)  # type: ignore[index]
    # the URDF is the plant: the final model is the URDF's, error for error
    for key in ("torque_rmse_arm", "torque_rmse_pend", "sim_rmse_arm", "sim_rmse_pend"):
        assert exact["error_after"][key] == pytest.approx(exact["error_before"][key], rel=1e-12)  # type: ignore[index]
    assert exact["effects"] == []


@pytest.mark.parametrize("seed", [0, 3])
def test_ripple_outside_library_is_unexplained(seed: int) -> None:
    """A torque ripple periodic in the arm angle leaves structure: unexplained, and the summary says so.

    No library effect takes it: on seed 3 LuGre did (tau_c 0.15 mN m, held-out gain 0.86), by the
    free reactions of its rests alone, until a friction law had to beat its own reactions
    (``select._beyond_reactions``: there F 0.66, p 0.66).
    """
    report = _run("ripple", seed, simulate=seed == 0)
    assert report["effects"] == []
    assert report["residual"]["unexplained"] is True  # type: ignore[index]
    assert report["residual"]["whiteness_after"] < 0.7  # type: ignore[index]
    assert "UNEXPLAINED" in summary(report)


def test_identifiability_listed() -> None:
    """The two structural ambiguities are listed; with a gain the scale is held at the URDF's."""
    items = _run("torque_gain")["identifiability"]
    combos = [i["combination"] for i in items]  # type: ignore[union-attr]
    assert any("torque_gain" in c for c in combos) and any("pendulum_offset" in c for c in combos)
    assert _run("torque_gain")["fitted_params"]["scale"] == pytest.approx(1.0, abs=1e-9)  # type: ignore[index]


def test_report_fields() -> None:
    """The report has the documented fields (docs/identification.md), with the sample count and period of the log."""
    # the full field list: test_identify_cli::test_report_has_every_documented_field
    report = _run("viscous_arm")
    assert report["samples"] == 2401 and report["holdout"] == 0.3
    assert set(report["error_before"]) == {
        "torque_rmse_arm",
        "torque_rmse_pend",
        "sim_rmse_arm",
        "sim_rmse_pend",
        "sim_windows",
        "sim_diverged_windows",
    }
    # the held-out 30 % of 2401 samples at 200 Hz holds three whole 1 s windows, none diverged
    assert report["error_before"]["sim_windows"] == (2401 - round(0.7 * 2401)) // 200 == 3  # type: ignore[index]
    assert report["error_before"]["sim_diverged_windows"] == 0  # type: ignore[index]
    assert set(report["inertia_refit"]) >= {"accepted", "reason", "scale_wanted", "scale"}  # type: ignore[arg-type]
    assert np.isfinite(report["effects"][0]["improvement"]) and report["effects"][0]["improvement"] > 0  # type: ignore[index]


def test_rest_reaction_is_free() -> None:
    """Static friction is set-valued: any arm torque inside the rest intervals leaves the Coulomb fit unchanged.

    Reference: the fit of the unaltered log. The logged torque is replaced by arbitrary values
    (+-0.05 N m, seeded) in every interval the Coulomb effect declares a rest reaction; the rest detector
    reads only the angles, so the reaction set is the same, and the projection that eliminates the free
    reactions must give the same coefficients and held-out residual to rounding.
    """
    import dataclasses

    from furuta_pin.identify.effects.base import stuck_intervals

    rig = get_rig("hernandez_guzman")
    log = generate(SyntheticSpec(duration=8.0, effects=CASES["coulomb_arm"], param_errors=ERRORS))
    cfg = IdentifyConfig(effects=("coulomb_arm",), simulate=False)
    first = identify(log, load_model(rig), rig, cfg)
    react = stuck_intervals(first.prepared)
    assert react.size > 20  # the log does rest
    tau = log.tau.copy()
    tau[react] = np.random.default_rng(1).uniform(-0.05, 0.05, react.size)
    second = identify(dataclasses.replace(log, tau=tau), load_model(rig), rig, cfg)
    a, b = first.final, second.final
    np.testing.assert_allclose(b.coeffs[0], a.coeffs[0], rtol=1e-8, atol=1e-12)
    assert b.combined_holdout() == pytest.approx(a.combined_holdout(), rel=1e-6)
    assert first.nominal.combined_holdout() != pytest.approx(second.nominal.combined_holdout(), rel=1e-3)


def _context(log: object, model: object) -> object:
    """The effect context of ``log`` for ``model``, as :func:`identify` builds it."""
    from furuta_pin.identify.pipeline import effect_context

    return effect_context(log, model)  # type: ignore[arg-type]


def test_holding_drive_matches_pinocchio_rnea() -> None:
    """The drive on a held arm against Pinocchio's RNEA, solved for the free pendulum's acceleration.

    Reference: at each interval's mean state with the arm's rate zero, ``rnea(q, (0, v_p), (0, a))`` is
    affine in ``a``; its pendulum row equal to the pendulum's other torque fixes ``a``, and its arm row is
    the torque holding the arm takes. The drive is the command plus the arm's other torque minus that.
    """
    from furuta_pin.identify.effects.base import holding_drive

    rig = get_rig("hernandez_guzman")
    model = load_model(rig)
    log = generate(SyntheticSpec(duration=4.0, effects=CASES["coulomb_arm"], param_errors=ERRORS))
    ctx = _context(log, model)
    prep = ctx.prepared  # type: ignore[attr-defined]
    other = np.random.default_rng(3).normal(scale=0.01, size=(prep.n, 2))
    drive = holding_drive(ctx, ctx.bp.nominal, other)  # type: ignore[arg-type,attr-defined]
    q, v = prep.interval_mean(prep.q), prep.interval_mean(prep.v)
    ref = np.empty(prep.n)
    for k in range(0, prep.n):
        vk = np.array([0.0, v[k, 1]])
        r0 = model.rnea(q[k], vk, np.zeros(2))
        r1 = model.rnea(q[k], vk, np.array([0.0, 1.0])) - r0
        a = (other[k, 1] - r0[1]) / r1[1]
        ref[k] = prep.tau[k] + other[k, 0] - (r0[0] + r1[0] * a)
    np.testing.assert_allclose(drive, ref, rtol=0, atol=1e-10 * np.abs(ref).max())


def test_law_stops_find_the_short_stops_the_reading_misses() -> None:
    """The Coulomb effect's reaction set covers most of the plant's stops that the run-length detector misses.

    Reference: the simulator's own arm rate (the intervals whose both ends move below 5e-3 rad/s, as
    ``bench/roundtrip_causes.py`` records them) on the 12 s Coulomb logs of excitation seeds 0 to 9,
    where the arm stops for one or two samples. With the true rig and the planted levels in the drive,
    the reading's rests (:func:`stuck_intervals`) miss 23 true rest intervals over the ten logs; united
    with the law's stops (:func:`law_stops`) and the reversal intervals (:func:`reversal_intervals`),
    the effect's reaction set, 4 (measured 2026-12-17). Those four are stops without a sign change of
    the smoothed rate (seed 1: the arm stops and goes on the same way) or shorter than the smoother
    resolves (seed 3: two intervals read at -0.08 rad/s). Asserted: fewer than a fifth left, and at
    least 15 missed by the reading alone (the logs do hold such stops).
    """
    from furuta_pin.identify import synthetic
    from furuta_pin.identify.effects.base import holding_drive, law_stops, reversal_intervals, stuck_intervals

    recorded: dict[str, np.ndarray] = {}
    run = synthetic.Simulator.run

    def recording(self: object, x0: np.ndarray) -> object:
        out = run(self, x0)  # type: ignore[arg-type]
        recorded["x"] = np.asarray(out.x)
        return out

    level = CASES["coulomb_arm"]["coulomb_arm"]
    band = (level["tau_pos"], level["tau_neg"])
    true_model = load_model(true_rig(SyntheticSpec(param_errors=ERRORS)))
    missed_by_rests = missed_by_set = 0
    for seed in range(10):
        synthetic.Simulator.run = recording  # type: ignore[method-assign,assignment]
        try:
            spec = SyntheticSpec(duration=12.0, effects=CASES["coulomb_arm"], param_errors=ERRORS, seed=seed)
            log = generate(spec)
        finally:
            synthetic.Simulator.run = run  # type: ignore[method-assign]
        slow = np.abs(recorded["x"][:, 2]) < 5e-3
        true = np.flatnonzero(slow[1:] & slow[:-1])
        ctx = _context(log, true_model)
        prep = ctx.prepared  # type: ignore[attr-defined]
        drive = holding_drive(ctx, ctx.bp.nominal, np.zeros((prep.n, 2)))  # type: ignore[arg-type,attr-defined]
        rests = stuck_intervals(prep)
        reactions = np.union1d(np.union1d(rests, law_stops(prep, drive, band)), reversal_intervals(prep))
        missed_by_rests += np.setdiff1d(true, rests).size
        missed_by_set += np.setdiff1d(true, reactions).size
    assert missed_by_rests >= 15
    assert missed_by_set < 0.2 * missed_by_rests, (missed_by_set, missed_by_rests)


HARD_SEEDS = (2, 5)  # the excitations with the fastest arm, where the reading's rests miss the most stops


@pytest.mark.parametrize(
    ("name", "seed"),
    [*((n, s) for n in ("coulomb_arm", "lugre_arm") for s in HARD_SEEDS), ("viscous_arm", 1)],
)
def test_friction_law_on_hard_excitations(name: str, seed: int) -> None:
    """On the fastest excitations the arm's law is the planted one, and explains >= 95 % of its excess.

    Reference: the planted effect and the clean twin's floor F on the same excitation. Before the
    stops predicted by the law (docs/identification.md, "Seeds 2 and 5"), seed 5's LuGre log came
    back as Coulomb (explained 0.913); LuGre is now kept only where it beats the viscous term by the
    held-out F-test and Coulomb by 5 % of the held-out RSS (select._simplest_law), so a Coulomb log
    must not come back as LuGre either; nor a viscous one (seed 1's viscous log came back as a LuGre
    law with ``tau_s`` = 120 N m before the rule).
    """
    report = _run(name, seed, simulate=False)
    assert {e["name"] for e in report["effects"]} == EXPECTED[name]  # type: ignore[union-attr]
    floor = _R(_run("clean", seed, simulate=False)["error_after"])  # type: ignore[arg-type]
    before, after = _R(report["error_before"]), _R(report["error_after"])  # type: ignore[arg-type]
    assert before - after >= 0.95 * (before - floor)
