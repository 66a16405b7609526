"""``sweep montecarlo --model DIR``: rigs drawn from a saved model's standard errors, and the catch probability.

The saved model is made in the test by ``identify --save-model`` on a synthetic log (viscous arm
friction), then copied with hand-written ``effects.json`` changes (a wide standard error that the
truncation must cut, base-parameter standard errors) following saved_model.py's schema.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import shutil
from pathlib import Path
from statistics import NormalDist

import numpy as np
import pytest

from furuta_pin.sweep.__main__ import main

N_DRAWS = 400  # [-] draws for the distribution checks (no simulation: fast)


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model folder written by ``identify --save-model`` from a synthetic log with viscous arm friction."""
    from furuta_pin.identify.__main__ import main as identify
    from furuta_pin.identify.data import write_log
    from furuta_pin.identify.synthetic import SyntheticSpec, generate

    root = tmp_path_factory.mktemp("saved")
    log = generate(SyntheticSpec(duration=8.0, effects={"viscous_arm": {"b": 3e-4}}, seed=3))
    write_log(log, root / "log.csv")
    assert identify([str(root / "log.csv"), "--save-model", str(root / "model"), "--no-sim"]) == 0
    return root / "model"


def _variant(saved: Path, tmp: Path, edit) -> Path:
    """A copy of the saved folder with effects.json edited by ``edit(doc)``."""
    out = tmp / "variant"
    shutil.copytree(saved, out)
    doc = json.loads((out / "effects.json").read_text(encoding="utf-8"))
    edit(doc)
    (out / "effects.json").write_text(json.dumps(doc), encoding="utf-8")
    return out


def _viscous(doc: dict) -> dict:
    return next(e for e in doc["effects"] if e["name"] == "viscous_arm")


def test_effect_draws_follow_the_saved_standard_error(saved):
    """The drawn viscous coefficient has the saved value as mean and the saved standard error as spread."""
    from furuta_pin.sweep.model_draws import draw_models

    doc = json.loads((saved / "effects.json").read_text(encoding="utf-8"))
    b, se = _viscous(doc)["params"]["b"], _viscous(doc)["stderr"]["b"]
    assert 0 < se < 0.2 * b  # the identification resolved it
    draws = draw_models(saved, N_DRAWS, seed=1)
    assert draws.names == ("viscous_arm.b",)
    v = draws.values[:, 0]
    assert abs(v.mean() - b) <= 4 * se / math.sqrt(N_DRAWS)
    assert abs(v.std(ddof=1) / se - 1) <= 4 / math.sqrt(2 * N_DRAWS)
    assert "held at the refitted inertias" in draws.inertia
    assert draw_models(saved, 5, seed=1).values.tolist() == draws.values[:5].tolist()  # seeded


def test_a_wide_error_is_truncated_at_zero_with_the_truncated_normal_mean(saved, tmp_path):
    """With stderr = 1.5 b, draws stay >= 0 and their mean is the truncated normal's, mu + s phi(a) / (1 - Phi(a))."""
    from furuta_pin.sweep.model_draws import draw_models

    def widen(doc):
        e = _viscous(doc)
        e["stderr"]["b"] = 1.5 * e["params"]["b"]

    folder = _variant(saved, tmp_path, widen)
    e = _viscous(json.loads((folder / "effects.json").read_text(encoding="utf-8")))
    mu, s = e["params"]["b"], e["stderr"]["b"]
    draws = draw_models(folder, N_DRAWS, seed=2)
    v = draws.values[:, 0]
    assert v.min() >= 0.0 and draws.redrawn > 0
    alpha = -mu / s
    nd = NormalDist()
    mean = mu + s * nd.pdf(alpha) / (1 - nd.cdf(alpha))
    assert abs(v.mean() - mean) <= 4 * s / math.sqrt(N_DRAWS)


def test_base_parameter_draws_keep_the_drawn_beta_and_physical_inertias(saved, tmp_path):
    """With base_parameters_stderr, each rig has G pi = the drawn beta and positive semi-definite pseudo-inertias."""
    from furuta_pin.identify.base_params import base_parameters
    from furuta_pin.identify.momentum import MomentumRegressor
    from furuta_pin.identify.saved_model import load_saved_model, pseudo_inertia
    from furuta_pin.sweep.model_draws import build_plant, draw_models

    def add_se(doc):
        doc["base_parameters_stderr"] = {k: 0.01 * abs(v) for k, v in doc["base_parameters"].items()}

    folder = _variant(saved, tmp_path, add_se)
    model = load_saved_model(folder).model
    bp = base_parameters(model, MomentumRegressor(model))
    draws = draw_models(folder, 12, seed=3)
    assert "drawn" in draws.inertia
    cols = [i for i, n in enumerate(draws.names) if n.startswith("beta[")]
    nonzero = [i for i, c in enumerate(bp.combos) if bp.nominal[i] != 0.0]
    assert len(cols) == len(nonzero) > 0
    for d, row in zip(draws.draws, draws.values):
        pi = np.asarray(d.pi)
        beta = bp.G @ pi
        drawn = row[cols]
        assert np.abs(beta[nonzero] - drawn).max() <= 1e-6 * np.abs(drawn).max()
        for k in (0, 1):
            assert np.linalg.eigvalsh(pseudo_inertia(pi[10 * k : 10 * k + 10]))[0] >= -1e-12
        plant = build_plant(draws.folder, d)
        np.testing.assert_allclose(plant.model.inertial_parameters(), pi, rtol=1e-12, atol=1e-15)
    spread = np.std(draws.values[:, cols], axis=0) / np.abs(bp.nominal[nonzero])
    assert np.all((spread > 0.002) & (spread < 0.03))  # about the 1 % drawn


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_cli_reports_the_wilson_interval_of_its_csv(saved, tmp_path, capsys):
    """The command's probability and interval are the Wilson interval of the CSV's caught column; inputs unchanged."""
    from furuta_pin.sim.sweeps import wilson_interval

    before = _digest(saved)
    argv = ["montecarlo", "--model", str(saved), "--samples", "6", "--controller", "lqr", "--duration", "4"]
    argv += ["--backend", "serial", "--no-progress", "--json"]
    for x0, expect in (("0,0.1,0,0", 1.0), ("0,1.4,0,0", 0.0)):  # inside / far outside the LQR's region
        out = tmp_path / f"out_{expect:g}"  # a new folder per run: an existing output is refused
        assert main([*argv, "--out", str(out), "--x0", x0]) == 0
        summary = json.loads(capsys.readouterr().out)
        rows = (out / "montecarlo.csv").read_text(encoding="utf-8").splitlines()
        assert rows[0].startswith("sample,value_viscous_arm.b,caught")
        k = sum(int(r.split(",")[2]) for r in rows[1:])
        assert len(rows) - 1 == summary["samples"] == 6
        assert summary["probability"] == k / 6 == expect
        assert summary["interval"] == list(wilson_interval(k, 6))
        assert summary["drawn"] == ["viscous_arm.b"]
        assert (out / "montecarlo.png").stat().st_size > 0
    assert _digest(saved) == before


@pytest.mark.parametrize(
    ("case", "pattern"),
    [
        ("no_effects_file", r"needs a saved model folder .*effects\.json"),
        ("rel_std", r"--rel-std draws around a preset"),
        ("negative_stderr", r"effects\.json: field 'effects\[0\]\.stderr\.b' must be a number >= 0"),
        ("nothing_to_draw", r"nothing to draw"),
        ("bad_beta_keys", r"field 'base_parameters_stderr' must have the keys"),
    ],
)
def test_bad_saved_models_are_one_error_line_and_exit_2(saved, tmp_path, capsys, case, pattern):
    """A folder that is not a saved model, or a malformed effects.json, is one error line naming the field; exit 2."""
    extra: list[str] = []
    if case == "no_effects_file":
        folder = tmp_path / "urdf_only"
        folder.mkdir()
        shutil.copy(saved / "model.urdf", folder / "model.urdf")
    elif case == "rel_std":
        folder, extra = saved, ["--rel-std", "pend_mass=0.1"]
    else:

        def edit(doc):
            if case == "negative_stderr":
                _viscous(doc)["stderr"]["b"] = -1.0
            elif case == "nothing_to_draw":
                _viscous(doc)["stderr"]["b"] = None
            else:
                doc["base_parameters_stderr"] = {"nope": 1.0}

        folder = _variant(saved, tmp_path, edit)
    before = _digest(folder)
    code = main(["montecarlo", "--model", str(folder), *extra, "--no-progress", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("error:") and re.search(pattern, err[0]), err
    assert _digest(folder) == before


@pytest.fixture(scope="module")
def refitted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """``identify --save-model --report`` on a log whose true inertias are the standard +-10 % off the URDF.

    The refit is accepted there, so the base parameters carry standard errors > 0. The pendulum is
    a solid bob (equal principal inertias at its centre of mass), not the presets' line-mass rod,
    whose pseudo-inertia is on the boundary of the physical set (a draw across it must be cut):
    the bob's is inside it by far more than the standard errors, so the drawn spread is the
    untruncated normal's.
    """
    import dataclasses

    from furuta_pin.description.rig import get_rig
    from furuta_pin.description.urdf import write_urdf
    from furuta_pin.identify.__main__ import main as identify
    from furuta_pin.identify.data import write_log
    from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec, generate

    root = tmp_path_factory.mktemp("refitted")
    base = get_rig("hernandez_guzman")
    jt = max(base.pend_inertia)
    rig = dataclasses.replace(base, name="solid_pendulum", pend_inertia=(jt, jt, jt))
    (root / "rig.urdf").write_text(write_urdf(rig), encoding="utf-8")
    spec = SyntheticSpec(
        rig=rig,
        duration=8.0,
        effects={"viscous_arm": {"b": 3e-4}},
        seed=3,
        param_errors=STANDARD_PARAM_ERRORS,
    )
    write_log(generate(spec), root / "log.csv")
    argv = [str(root / "log.csv"), "--urdf", str(root / "rig.urdf"), "--no-sim"]
    assert identify([*argv, "--save-model", str(root / "model"), "--report", str(root / "r.json")]) == 0
    return root / "model", json.loads((root / "r.json").read_text(encoding="utf-8"))


def test_saved_base_parameter_errors_are_the_fits(refitted):
    """effects.json's base_parameters_stderr is the report's fitted_params.base_stderr, with units, > 0 where refitted."""
    folder, report = refitted
    doc = json.loads((folder / "effects.json").read_text(encoding="utf-8"))
    assert report["inertia_refit"]["accepted"]
    se, want = doc["base_parameters_stderr"], report["fitted_params"]["base_stderr"]
    assert list(se) == list(doc["base_parameters"]) == list(report["fitted_params"]["base"])
    assert se == want  # the same floats, through JSON
    beta = doc["base_parameters"]
    resolved = [c for c in se if se[c] > 1e-9 * max(map(abs, beta.values()))]  # saved_model.HELD_SE
    assert len(resolved) == 7 and "pend.mcy" not in resolved  # the lateral first moment is held at the URDF's
    assert all(se[c] < 0.05 * max(map(abs, beta.values())) for c in se)
    units = doc["base_parameters_units"]
    assert units["pend.mcz"] == "kg m" and units["pend.Ixx"] == "kg m^2" and set(units) == set(se)


N_INERTIA_DRAWS = 400  # [-] each draw projects its inertias (fast when already consistent)


def test_inertia_draws_spread_as_the_saved_base_parameter_errors(refitted):
    """Drawn base parameters: mean the saved beta, spread the saved standard error (chi-square bounds), none redrawn."""
    from furuta_pin.sweep.model_draws import draw_models

    folder, _ = refitted
    doc = json.loads((folder / "effects.json").read_text(encoding="utf-8"))
    draws = draw_models(folder, N_INERTIA_DRAWS, seed=4)
    assert "drawn" in draws.inertia and draws.redrawn == 0
    n = N_INERTIA_DRAWS
    checked = 0
    for j, name in enumerate(draws.names):
        if not name.startswith("beta["):
            continue
        combo = name[len("beta[") : -1]
        mu, s = doc["base_parameters"][combo], doc["base_parameters_stderr"][combo]
        v = draws.values[:, j]
        assert abs(v.mean() - mu) <= 4 * s / math.sqrt(n), combo
        assert abs(v.std(ddof=1) / s - 1) <= 4 / math.sqrt(2 * n), combo
        checked += 1
    assert checked == sum(1 for v in doc["base_parameters_stderr"].values() if v > 0) >= 6


@pytest.mark.parametrize(
    ("value", "pattern"),
    [
        (-1e-6, r"field 'base_parameters_stderr\.pend\.mcz' must be a finite number >= 0, got -1e-06"),
        ("0.1", r"field 'base_parameters_stderr\.pend\.mcz' must be a finite number >= 0, got '0\.1'"),
        (None, r"field 'base_parameters_stderr' must have the keys of 'base_parameters'"),
    ],
)
def test_a_bad_base_parameter_error_is_one_line_in_sim_and_montecarlo(
    refitted, tmp_path, capsys, value, pattern
):
    """A negative, non-numeric or missing base_parameters_stderr entry: one line naming effects.json and the field, exit 2."""
    from furuta_pin.sim.__main__ import main as sim

    def edit(doc):
        if value is None:
            del doc["base_parameters_stderr"]["pend.mcz"]
        else:
            doc["base_parameters_stderr"]["pend.mcz"] = value

    folder = _variant(refitted[0], tmp_path, edit)
    runs = (
        lambda: sim(["--model", str(folder), "--duration", "0.1", "--out", str(tmp_path / "s")]),
        lambda: main(["montecarlo", "--model", str(folder), "--no-progress", "--out", str(tmp_path / "o")]),
    )
    for run in runs:
        code = run()
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2
        assert len(err) == 1 and str(folder / "effects.json") in err[0] and re.search(pattern, err[0]), err
