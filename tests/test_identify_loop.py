"""The identification loop: save a model, simulate and validate it, trace effects outside the library, candidates."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from furuta_pin import get_rig
from furuta_pin.errors import DataError
from furuta_pin.identify.__main__ import main
from furuta_pin.identify.base_params import base_parameters
from furuta_pin.identify.candidate import CandidateEffect, Expression, parse_candidate
from furuta_pin.identify.data import MeasuredLog, read_log, write_log
from furuta_pin.identify.effects import Effect, registry
from furuta_pin.identify.fit import Active, Fitter
from furuta_pin.identify.momentum import MomentumRegressor
from furuta_pin.identify.pipeline import IdentifyConfig, effect_context, identify
from furuta_pin.identify.saved_model import load_saved_model, pseudo_inertia
from furuta_pin.identify.synthetic import SyntheticSpec, generate
from furuta_pin.model.dynamics import FurutaModel

LOG_SECONDS = 8.0  # [s]
VISCOUS_B = 3e-4  # [N m s/rad]


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Two logs of the same plant (viscous arm friction), different excitation seeds."""
    d = tmp_path_factory.mktemp("loop")
    spec = {"duration": LOG_SECONDS, "effects": {"viscous_arm": {"b": VISCOUS_B}}}
    a = write_log(generate(SyntheticSpec(seed=3, **spec)), d / "a.csv")  # type: ignore[arg-type]
    b = write_log(generate(SyntheticSpec(seed=4, **spec)), d / "b.csv")  # type: ignore[arg-type]
    return a, b


@pytest.fixture(scope="module")
def saved(logs: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """``identify a.csv --save-model M --report R``: the model folder and the report."""
    d = tmp_path_factory.mktemp("model")
    folder, report = d / "m", d / "r.json"
    assert main([str(logs[0]), "--save-model", str(folder), "--report", str(report)]) == 0
    return folder, json.loads(report.read_text())


def _truth_holdout(log: MeasuredLog, planted: list[tuple[Effect, np.ndarray]]) -> float:
    """The log's own floor: the held-out arm residual of the *true* model, nothing fitted [N m].

    The logs of this file are of the URDF's own rig (no parameter errors), so the truth is the URDF with the
    planted torques at their planted coefficients, evaluated through the tool's regression
    (``Fitter.evaluate``, the same code as ``--validate``). What remains is the log's quantisation noise
    through the filter: no model can be expected below it on that log.
    """
    ctx = effect_context(log, FurutaModel.from_rig(get_rig("hernandez_guzman")))
    fit = Fitter(ctx, refit_inertia=False).evaluate(
        [Active(e, {}) for e, _ in planted], [c for _, c in planted]
    )
    return float(fit.rmse_holdout()[0])


def _error_line(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def test_expression_matches_numpy() -> None:
    """The safe parser evaluates an expression exactly as numpy does, and never evaluates Python."""
    rng = np.random.default_rng(0)
    x = {k: rng.normal(size=50) for k in ("theta_arm", "theta_pend", "dtheta_arm", "dtheta_pend", "tau", "t")}
    e = Expression(
        "sin(2*theta_arm + 0.3) - tau**2 / 4 + exp(-abs(dtheta_arm)) * sign(dtheta_pend) + sqrt(t*t)"
    )
    ref = (
        np.sin(2 * x["theta_arm"] + 0.3)
        - x["tau"] ** 2 / 4
        + np.exp(-np.abs(x["dtheta_arm"])) * np.sign(x["dtheta_pend"])
        + np.abs(x["t"])
    )
    np.testing.assert_allclose(e(**x), ref, rtol=1e-15, atol=0)
    assert parse_candidate("pendulum: cos(theta_pend)")[0] == "pendulum"
    for bad, symbol in (
        ("__import__('os')", "__import__"),
        ("theta_arm.real", "theta_arm.real"),
        ("foo + 1", "foo"),
    ):
        with pytest.raises(DataError, match=symbol.replace(".", r"\.").replace("(", r"\(")):
            Expression(bad)


def test_saved_model_is_the_fitted_one(saved: tuple[Path, dict]) -> None:
    """The saved model is the fitted one.

    model.urdf carries the fitted base parameters (G pi = beta) with positive semi-definite
    pseudo-inertias; effects.json carries the viscous coefficient with a standard error that covers the truth.
    """
    folder, report = saved
    sm = load_saved_model(folder)
    bp = base_parameters(sm.model, MomentumRegressor(sm.model))
    beta = np.array(list(report["fitted_params"]["base"].values()))
    np.testing.assert_allclose(bp.nominal, beta, rtol=1e-9, atol=1e-12 * np.max(np.abs(beta)))
    pi = sm.model.inertial_parameters()
    for k in (0, 1):
        J = pseudo_inertia(pi[10 * k : 10 * k + 10])
        assert np.linalg.eigvalsh(J)[0] >= -1e-12 * np.linalg.eigvalsh(J)[-1]
    doc = json.loads((folder / "effects.json").read_text())
    (eff,) = doc["effects"]
    assert eff["name"] == "viscous_arm" and eff["units"]["b"] == "N m s/rad"
    assert abs(eff["params"]["b"] - VISCOUS_B) <= 3.0 * eff["stderr"]["b"] + 0.02 * VISCOUS_B


def test_sim_runs_the_saved_model(
    saved: tuple[Path, dict], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``sim --model DIR`` composes the saved effect as a plant component and balances with an LQR."""
    from furuta_pin.sim.__main__ import main as sim_main

    out = tmp_path / "sim"
    argv = ["--model", str(saved[0]), "--controller", "lqr", "--x0", "0,0.05,0,0", "--duration", "2"]
    assert sim_main([*argv, "--out", str(out), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["friction"] == ["viscous_arm"] and run["balanced"]
    assert run["ts"] == pytest.approx(load_saved_model(saved[0]).ts, rel=1e-12)
    from furuta_pin.design.__main__ import main as design_main

    assert design_main(["--model", str(saved[0]), "--method", "lqrd", "--json"]) == 0


def test_validate_on_second_log(
    saved: tuple[Path, dict], logs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--validate`` fits nothing; on a second log its arm error is within 10 % of that log's own floor.

    The reference is the second log's floor, the true model's held-out error on it (:func:`_truth_holdout`),
    not the first log's: at these lengths the held-out floor itself differs from log to log (1.18e-5 to
    2.54e-5 N m over seeds 3-7 for the same 8 s plant, about 10 independent held-out samples), so no model
    could be within 10 % of another log's floor. Nor is it the second log's fresh fit: a fit may select a
    friction effect whose rest projection removes held-out directions and goes below the floor (with the
    readings dequantised, seed 4's fit is LuGre at 0.89 times the truth). The saved model must also be no
    worse than the URDF as given.
    """
    report = tmp_path / "v.json"
    assert (
        main([str(logs[1]), "--model", str(saved[0]), "--validate", "--report", str(report), "--no-sim"]) == 0
    )
    out = capsys.readouterr().out
    assert "nothing fitted" in out and out.strip().splitlines()[-1] == f"wrote report: {report}"
    v = json.loads(report.read_text())
    assert v["mode"] == "validate"
    fresh_report = tmp_path / "fresh.json"
    assert main([str(logs[1]), "--report", str(fresh_report), "--no-sim"]) == 0
    capsys.readouterr()
    fresh = json.loads(fresh_report.read_text())
    floor = _truth_holdout(read_log(logs[1]), [(registry()["viscous_arm"], np.array([VISCOUS_B]))])
    assert abs(v["error_before"]["torque_rmse_arm"] - floor) <= 0.1 * floor
    assert v["error_before"]["torque_rmse_arm"] < fresh["error_before"]["torque_rmse_arm"]


def test_bad_model_inputs(
    saved: tuple[Path, dict], logs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bad --save-model, --candidate and --model inputs exit 2 with one line naming the problem.

    Onto a file or the log; a candidate that does not parse or names an unknown symbol; a model folder
    missing a file or naming an unknown effect. The log is never touched.
    """
    log = logs[0]
    before = log.read_bytes()
    existing = tmp_path / "x.txt"
    existing.write_text("keep")
    assert "exists" in _error_line(capsys, [str(log), "--save-model", str(existing)])
    assert "overwrite the log" in _error_line(capsys, [str(log), "--save-model", str(log)])
    assert "'foo'" in _error_line(capsys, [str(log), "--candidate", "foo(theta_arm)"])
    assert "'omega'" in _error_line(capsys, [str(log), "--candidate", "omega*2"])
    assert "does not parse" in _error_line(capsys, [str(log), "--candidate", "sin(theta_arm"])
    assert log.read_bytes() == before and existing.read_text() == "keep"
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "model.urdf").write_text((saved[0] / "model.urdf").read_text())
    assert "missing effects.json" in _error_line(capsys, [str(log), "--model", str(broken), "--validate"])
    doc = json.loads((saved[0] / "effects.json").read_text())
    doc["effects"][0]["name"] = "magic_friction"
    (broken / "effects.json").write_text(json.dumps(doc))
    line = _error_line(capsys, [str(log), "--model", str(broken), "--validate"])
    assert "magic_friction" in line and "effects.json" in line


OUTSIDE = (
    ("arm: 2e-3*sin(24*theta_arm + 0.3)", "arm_angle", "24*theta_arm"),
    ("arm: -2e-3*dtheta_arm*abs(dtheta_arm)", "rate", "dtheta_arm*abs(dtheta_arm)"),
    ("arm: 3e-3*t/8", "time", "t/8"),
)


def _planted(text: str) -> tuple[Effect, np.ndarray]:
    """An ``OUTSIDE`` torque ``"arm: C*EXPR"`` as the candidate effect of ``EXPR`` at its planted coefficients.

    A harmonic ``C*sin(k theta + phi)`` is the candidate's sine-cosine pair ``C (cos phi, sin phi)``.
    """
    joint, body = text.split(":")
    coef, expr = body.strip().split("*", 1)
    effect = CandidateEffect(f"{joint}: {expr}")
    c = float(coef)
    if effect.harmonic is None:
        return effect, np.array([c])
    phase = float(expr.split("+")[1].rstrip(")"))
    return effect, c * np.array([math.cos(phase), math.sin(phase)])


@pytest.mark.parametrize(("planted", "family", "term"), OUTSIDE)
def test_outside_effect_traced_and_explained(planted: str, family: str, term: str) -> None:
    """A torque outside the library is flagged, traced to its family, and explained by its --candidate.

    Cogging with 24 periods/turn, a quadratic drag and a slow drift: the traced coefficient is the planted
    one within 10 %, and the traced expression as --candidate takes the held-out arm residual to within 2x
    the log's own floor, the true model's (the URDF with the planted torque, :func:`_truth_holdout`).
    The floor is this log's, not the clean twin's: the torque moves the arm through other quantisation
    cells, and the truth itself leaves 0.47 to 4.3 times the clean twin's floor on the drag log over 8
    excitation seeds and 6 quantisation draws each (2.31 on this one, with the readings dequantised).
    """
    rig = get_rig("hernandez_guzman")
    cfg = IdentifyConfig(simulate=False)
    log = generate(SyntheticSpec(duration=LOG_SECONDS, seed=3, outside=(planted,)))
    ident = identify(log, FurutaModel.from_rig(rig), rig, cfg)
    assert ident.unexplained
    best = ident.traced[0]
    assert best.joint == "arm" and best.family == family and term in best.expression
    coef = float(planted.split(":")[1].split("*")[0])
    assert best.coefficients[0] == pytest.approx(abs(coef) if family == "arm_angle" else coef, rel=0.1)
    assert best.share >= 0.9
    again = identify(
        log, FurutaModel.from_rig(rig), rig, IdentifyConfig(simulate=False, candidates=(best.candidate,))
    )
    assert [a.effect.name for a in again.final.active] == [f"candidate[{best.candidate}]"]
    assert not again.unexplained
    assert again.final.rmse_holdout()[0] <= 2.0 * _truth_holdout(log, [_planted(planted)])


def test_clean_log_traces_nothing() -> None:
    """On a clean log no traced family explains 30 % of a joint's held-out residual (no false flag)."""
    rig = get_rig("hernandez_guzman")
    ident = identify(
        generate(SyntheticSpec(duration=LOG_SECONDS, seed=5)),
        FurutaModel.from_rig(rig),
        rig,
        IdentifyConfig(simulate=False),
    )
    assert not ident.unexplained
    assert all(t.share < 0.3 for t in ident.traced)


def test_synth_cli_writes_new_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``identify synth`` writes a log whose identification finds the planted viscous friction; never overwrites."""
    out = tmp_path / "s.csv"
    argv = ["synth", "--rig", "hernandez_guzman", "--effect", f"viscous_arm={VISCOUS_B}", "--duration", "8"]
    assert main([*argv, "--seed", "3", "--out", str(out)]) == 0
    capsys.readouterr()
    report = tmp_path / "r.json"
    assert main([str(out), "--no-sim", "--report", str(report)]) == 0
    effects = json.loads(report.read_text())["effects"]
    assert [e["name"] for e in effects] == ["viscous_arm"]
    assert effects[0]["params"]["b"] == pytest.approx(VISCOUS_B, rel=0.05)
    assert "exists" in _error_line(capsys, [*argv, "--out", str(out)])
    assert "NAME=VALUE" in _error_line(
        capsys, ["synth", "--effect", "viscous_arm", "--out", str(tmp_path / "n.csv")]
    )
    assert math.isfinite(effects[0]["stderr"]["b"])


def test_projection_keeps_base_parameters() -> None:
    """Inertias moved off the physical set along the null space of G are projected back.

    The projected parameters have positive semi-definite pseudo-inertias (both links) and the same base
    parameters G pi to 1e-9 of the largest; the unprojected ones had eigenvalues below -1 % of the largest.
    """
    from furuta_pin.identify.saved_model import project_consistent

    model = FurutaModel.from_rig(get_rig("hernandez_guzman"))
    bp = base_parameters(model, MomentumRegressor(model))
    pi0 = model.inertial_parameters()
    _, s, vt = np.linalg.svd(bp.G)
    null = vt[int(np.sum(s > 1e-12 * s[0])) :].T
    pi = pi0 + null @ np.random.default_rng(0).normal(size=null.shape[1]) * 0.002
    eig = [np.linalg.eigvalsh(pseudo_inertia(pi[10 * k : 10 * k + 10])) for k in (0, 1)]
    assert min(e[0] / e[-1] for e in eig) < -0.01
    out, moved = project_consistent(bp, pi, pi0)
    assert moved
    for k in (0, 1):
        e = np.linalg.eigvalsh(pseudo_inertia(out[10 * k : 10 * k + 10]))
        assert e[0] >= -1e-12 * e[-1]
    beta = bp.G @ pi
    assert np.max(np.abs(bp.G @ out - beta)) <= 1e-9 * np.max(np.abs(beta))


def test_every_plot_is_labelled(
    logs: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each figure identify writes has x and y labels with a unit on every axes, and a legend."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from furuta_pin.identify.data import read_log
    from furuta_pin.identify.plots import write_plots

    seen: list[Figure] = []
    original = Figure.savefig

    def keep(self: Figure, *args: object, **kwargs: object) -> None:
        seen.append(self)
        original(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Figure, "savefig", keep)
    rig = get_rig("hernandez_guzman")
    ident = identify(read_log(logs[0]), FurutaModel.from_rig(rig), rig, IdentifyConfig())
    paths = write_plots(ident, tmp_path)
    assert len(seen) == len(paths) == 4
    for fig in seen:
        assert any(ax.get_legend() is not None for ax in fig.axes)
        for ax in fig.axes:
            labels = [ax.get_xlabel(), ax.get_ylabel()]
            assert all(lab and "[" in lab and "]" in lab for lab in labels if lab) and ax.get_ylabel(), labels
        assert all(ax.get_xlabel() for ax in fig.axes if ax.get_subplotspec().is_last_row())


def test_saved_model_replaces_declared_joint_friction(tmp_path: Path) -> None:
    """A saved model does not count a URDF's declared joint friction a second time.

    The URDF given declares arm damping 2e-3 N m s/rad and Coulomb friction 1e-2 N m (the loader reads
    them); the identification fits all friction itself, so the saved URDF carries none (0.0 on both joints
    when loaded back), ``effects.json`` records the removed values exactly, and the inertias are unchanged.
    """
    from furuta_pin.description.urdf import write_urdf
    from furuta_pin.identify.saved_model import write_saved_model

    text = write_urdf(get_rig("hernandez_guzman"))
    head, sep, tail = text.partition('<joint name="arm_joint" type="continuous">')
    assert sep
    given = tmp_path / "given.urdf"
    given.write_text(head + sep + '\n    <dynamics damping="0.002" friction="0.01"/>' + tail)
    model = FurutaModel.from_urdf(given)
    assert model.joint_damping == (0.002, 0.0) and model.joint_friction == (0.01, 0.0)
    bp = base_parameters(model, MomentumRegressor(model))
    beta = bp.G @ model.inertial_parameters()
    paths = write_saved_model(tmp_path / "m", model, bp, beta, [], 0.005, "test", inputs=[given])
    back = load_saved_model(tmp_path / "m").model
    assert back.joint_damping == (0.0, 0.0) and back.joint_friction == (0.0, 0.0)
    doc = json.loads(paths["effects"].read_text())
    assert doc["declared_dynamics_replaced"] == {"arm": {"damping": 0.002, "friction": 0.01}}
    np.testing.assert_allclose(
        bp.G @ back.inertial_parameters(), beta, rtol=0, atol=1e-12 * np.max(np.abs(beta))
    )


def test_infeasible_base_parameters_move_within_their_confidence_region() -> None:
    """Base parameters just outside the physical set move to it by the fewest standard errors, or are refused.

    The textbook pendulum is a line mass (``Ixx = Iyy - Izz``, semi-definite pseudo-inertia); fitted
    base parameters with ``Ixx`` 2e-7 below that admit no consistent inertias. With standard errors
    of 1e-7 on every free combination the nearest consistent ones are sqrt(2) standard errors away
    (the closed form: ``(Ixx - (Iyy - Izz)) / 2 >= 0`` moves ``Ixx`` up and ``Iyy - Izz`` down by
    1e-7 each), inside the 95 % region, and the projected inertias are PSD;
    with standard errors 100 times smaller the same move is 141 of them and saving is refused.
    """
    from furuta_pin.identify.saved_model import project_consistent

    model = FurutaModel.from_rig(get_rig("hernandez_guzman"))
    bp = base_parameters(model, MomentumRegressor(model))
    pi0 = model.inertial_parameters()
    beta = bp.G @ pi0
    ixx = bp.combos.index("pend.Ixx")
    beta[ixx] -= 2e-7
    pi = np.linalg.lstsq(bp.G, beta - bp.G @ pi0, rcond=None)[0] + pi0
    se = np.full(beta.size, 1e-7)
    with pytest.raises(DataError, match="no physically consistent"):
        project_consistent(bp, pi, pi0)
    out, moved = project_consistent(bp, pi, pi0, se)
    assert moved
    for k in (0, 1):
        e = np.linalg.eigvalsh(pseudo_inertia(out[10 * k : 10 * k + 10]))
        assert e[0] >= -1e-12 * e[-1]
    z = (bp.G @ out - beta) / se
    assert float(np.sqrt(z @ z)) == pytest.approx(math.sqrt(2.0), rel=1e-3)
    with pytest.raises(DataError, match="141 standard errors"):
        project_consistent(bp, pi, pi0, se / 100.0)
