"""Rigs drawn from an identified model's uncertainty: the Monte Carlo of ``sweep montecarlo --model DIR``.

A saved model (:mod:`furuta_pin.identify.saved_model`) carries, in ``DIR/effects.json``, each
effect's parameters with their standard errors (``effects[i].stderr``, from the regression
covariance, :mod:`furuta_pin.identify.uncertainty`), and the refitted base parameters
``base_parameters`` of the inertias. The distribution drawn here:

* **Effects.** Every parameter with a standard error ``s > 0`` is drawn as ``N(value, s^2)``;
  parameters without one (searched settings such as a delay's whole samples, or derived ones) stay
  at their saved values. Only the marginal standard errors are saved, not their covariance, so
  the draws are independent: correlated parameters (a LuGre law's levels, a spring's stiffness
  and rest angle) are drawn as if uncorrelated, which widens the spread of their combinations.
  The draws are truncated to the physical set: a friction, damping, stiffness or time constant
  keeps the sign of its saved value (every library parameter except :data:`SIGNED`), and the
  effect must accept the draw (``implausible`` is ``None``, its component builds); a rejected
  draw is drawn again (at most :data:`MAX_REDRAWS` times, then :class:`DataError`).
* **Inertias.** The fit determines the base parameters ``beta = G pi`` only. When effects.json
  has ``base_parameters_stderr`` (an object with the keys of ``base_parameters``), each base
  parameter is drawn as ``N(beta, s^2)`` (independent, as above), mapped to standard parameters
  as identify does (:func:`~furuta_pin.identify.base_params.standard_from_base`: the saved
  inertias plus the smallest change that gives the drawn ``beta``) and projected to physically
  consistent ones (:func:`~furuta_pin.identify.saved_model.project_consistent`: along the null
  space of ``G``, so the drawn ``beta`` and every torque are kept); a draw with no consistent
  inertias is drawn again. ``identify --save-model`` writes the field (the fit's
  ``FitResult.beta_se``, 0 for a combination held at the URDF's). Without it, or with every
  standard error 0 (the inertia refit was rejected), the inertias stay at the refitted ones, and
  :attr:`ModelDraws.inertia` says so.

A drawn rig is rebuilt from its draw in the worker that runs it (:func:`build_plant`, a picklable
function of the folder and the draw), so a sweep sends numbers, not models.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import cast

import numpy as np
import pinocchio as pin

from furuta_pin.errors import DataError
from furuta_pin.identify.saved_model import SavedEffect, SavedModel, load_saved_model, project_consistent
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.sim.simulator import Plant

__all__ = ["MAX_REDRAWS", "SIGNED", "Draw", "ModelDraws", "build_plant", "draw_models"]

logger = logging.getLogger(__name__)

#: Parameters that may change sign in a draw (angles and offsets); every other library
#: parameter keeps the sign of its saved value (friction, damping, stiffness, time constants).
SIGNED = frozenset(
    {"arm_spring.theta_rest", "pendulum_offset.offset", "base_tilt.tilt_x", "base_tilt.tilt_y"}
)
MAX_REDRAWS = 100  # [-] draws of one sample before the distribution is declared unusable


@dataclass(frozen=True)
class Draw:
    """One drawn rig.

    Attributes:
        pi: the 20 standard inertial parameters (arm, pendulum; :meth:`FurutaModel.inertial_parameters`),
            or ``None`` for the saved inertias.
        params: per saved effect, in order, its parameters for this draw.
    """

    pi: tuple[float, ...] | None
    params: tuple[tuple[tuple[str, float], ...], ...]


@dataclass(frozen=True)
class ModelDraws:
    """The drawn rigs of a saved model.

    Attributes:
        folder: the saved model's folder.
        names: the drawn quantities (``effect.parameter`` and ``beta[combination]``).
        values: their drawn values, (n, len(names)).
        draws: one :class:`Draw` per sample.
        inertia: how the inertias were drawn (one sentence).
        redrawn: draws rejected by the truncation and drawn again.
    """

    folder: str
    names: tuple[str, ...]
    values: np.ndarray
    draws: tuple[Draw, ...]
    inertia: str
    redrawn: int


def _effect_key(e: SavedEffect) -> str:
    name = str(getattr(e.effect, "name", "candidate"))
    return "candidate" if name.startswith("candidate") or not name else name


def _accepts(e: SavedEffect, params: dict[str, float], model: FurutaModel, ts: float) -> bool:
    """The effect takes these parameters: plausible, and its component builds."""
    from furuta_pin.identify.effects import SimContext

    try:
        if e.effect.implausible(params) is not None:
            return False
        e.effect.component(params, SimContext(model=model, tau=np.zeros(1), ts=ts, start=0))
    except (ValueError, ArithmeticError):
        return False
    return True


def _saved_beta(saved: SavedModel) -> tuple[object, np.ndarray, np.ndarray] | None:
    """``(bp, beta, stderr)`` of the saved inertias, or ``None`` when no base parameter has a standard error > 0.

    The loader has checked the fields' form (:func:`~furuta_pin.identify.saved_model.load_saved_model`);
    here their keys must be the URDF's base parameters.
    """
    from furuta_pin.identify.base_params import base_parameters
    from furuta_pin.identify.momentum import MomentumRegressor

    path = saved.folder / "effects.json"
    raw_se = saved.base_stderr
    if raw_se is None or not any(v > 0 for v in raw_se.values()):
        return None
    raw_beta = cast(dict[str, float], saved.meta["base_parameters"])  # checked by the loader with the stderr
    bp = base_parameters(saved.model, MomentumRegressor(saved.model))
    combos = list(bp.combos)
    if sorted(raw_se) != sorted(combos):
        raise DataError(
            f"{path}: field 'base_parameters_stderr' must have the keys of the URDF's base parameters "
            f"({', '.join(combos)}), got {', '.join(map(str, raw_se))}"
        )
    beta = np.array([float(raw_beta[c]) for c in combos])
    se = np.array([raw_se[c] for c in combos])
    return bp, beta, se


def draw_models(folder: str | Path, n: int, seed: int = 0) -> ModelDraws:
    """``n`` rigs drawn from the saved model's uncertainty (see the module docstring).

    Raises:
        DataError: the folder is not a saved model, it has nothing with a standard error to
            draw, a field is malformed, or a sample was rejected :data:`MAX_REDRAWS` times.
    """
    if n < 1:
        raise DataError(f"Monte Carlo needs at least 1 sample, got {n}")
    saved = load_saved_model(folder)
    path = saved.folder / "effects.json"
    rng = np.random.default_rng(seed)
    spread: list[tuple[int, str, float, float, bool]] = []  # (effect, parameter, value, stderr, signed)
    for k, e in enumerate(saved.effects):
        raw = _stderr_of(saved, k)
        key = _effect_key(e)
        for name, value in e.params.items():
            se = raw.get(name)
            if se is None:
                continue
            if not (
                isinstance(se, (int, float)) and not isinstance(se, bool) and math.isfinite(se) and se >= 0
            ):
                raise DataError(f"{path}: field 'effects[{k}].stderr.{name}' must be a number >= 0 or null")
            if se > 0:
                signed = key == "candidate" or f"{key}.{name}" in SIGNED
                spread.append((k, name, float(value), float(se), signed))
    inertial = _saved_beta(saved)
    pi_saved = saved.model.inertial_parameters()
    names = [f"{_effect_key(saved.effects[k])}.{p}" for k, p, *_ in spread]
    if inertial is not None:
        bp, beta0, se_beta = inertial
        names += [f"beta[{c}]" for c, s in zip(bp.combos, se_beta) if s > 0]  # type: ignore[attr-defined]
        inertia = "base parameters drawn N(beta, stderr^2), mapped and projected to consistent inertias"
    else:
        inertia = (
            "held at the refitted inertias: effects.json has no 'base_parameters_stderr' > 0 "
            "(the identification kept the URDF's inertias, or the file predates the field)"
        )
    if not names:
        raise DataError(
            f"{path}: nothing to draw: no effect parameter has a standard error > 0 and there is no "
            "'base_parameters_stderr'"
        )
    draws: list[Draw] = []
    values = np.empty((n, len(names)))
    redrawn = 0
    for i in range(n):
        params = [dict(e.params) for e in saved.effects]
        row: list[float] = []
        for k, name, value, se, signed in spread:
            for _ in range(MAX_REDRAWS + 1):
                v = value + se * float(rng.standard_normal())
                trial = {**params[k], name: v}
                if (signed or v * value >= 0.0) and _accepts(saved.effects[k], trial, saved.model, saved.ts):
                    break
                redrawn += 1
            else:
                raise DataError(
                    f"{path}: field 'effects[{k}].params.{name}': {MAX_REDRAWS} draws from N({value:.6g}, "
                    f"{se:.3g}^2) were outside its physical set; the standard error is too large to draw from"
                )
            params[k][name] = v
            row.append(v)
        pi: tuple[float, ...] | None = None
        if inertial is not None:
            bp, beta0, se_beta = inertial
            pi_arr, beta, tries = _draw_inertia(bp, beta0, se_beta, pi_saved, rng, path)
            redrawn += tries
            pi = tuple(float(v) for v in pi_arr)
            row += [float(b) for b, s in zip(beta, se_beta) if s > 0]
        values[i] = row
        draws.append(Draw(pi, tuple(tuple(p.items()) for p in params)))
    return ModelDraws(str(saved.folder.resolve()), tuple(names), values, tuple(draws), inertia, redrawn)


def _stderr_of(saved: SavedModel, k: int) -> dict[str, object]:
    """The ``stderr`` object of effect ``k`` as written in effects.json (the loader keeps only the parameters)."""
    import json

    path = saved.folder / "effects.json"
    doc = json.loads(path.read_text(encoding="utf-8"))
    raw = doc["effects"][k].get("stderr", {})
    if not isinstance(raw, dict):
        raise DataError(
            f"{path}: field 'effects[{k}].stderr' must be an object {{parameter: number or null}}"
        )
    return raw


def _draw_inertia(
    bp: object, beta0: np.ndarray, se: np.ndarray, pi_saved: np.ndarray, rng: np.random.Generator, path: Path
) -> tuple[np.ndarray, np.ndarray, int]:
    """Standard parameters of one base-parameter draw projected to consistent inertias, the draw, the redraws."""
    from furuta_pin.identify.base_params import standard_from_base

    for tries in range(MAX_REDRAWS + 1):
        beta = beta0 + se * rng.standard_normal(beta0.size)
        try:
            pi, _ = project_consistent(bp, standard_from_base(bp, beta, pi_saved), pi_saved)  # type: ignore[arg-type]
        except DataError:
            continue
        return pi, beta, tries
    raise DataError(
        f"{path}: field 'base_parameters_stderr': {MAX_REDRAWS} draws had no physically consistent inertias"
    )


@functools.lru_cache(maxsize=4)
def _saved(folder: str) -> SavedModel:
    return load_saved_model(folder)


def build_plant(folder: str, draw: Draw) -> Plant:
    """The plant of one drawn rig: the saved model with the drawn inertias, tilt and effect components."""
    saved = _saved(folder)
    model = saved.model
    if draw.pi is not None:
        model = FurutaModel(saved.model.description, inertia_model=saved.model.inertia_model)
        model.pin_model.gravity = saved.model.pin_model.gravity
        pi = np.asarray(draw.pi)
        for k, jid in enumerate((model.arm_joint_id, model.pend_joint_id)):
            model.pin_model.inertias[jid] = pin.Inertia.FromDynamicParameters(pi[10 * k : 10 * k + 10])
        model.data = model.pin_model.createData()
    effects = tuple(replace(e, params=dict(p)) for e, p in zip(saved.effects, draw.params))
    drawn = replace(saved, model=model, effects=effects)
    sim_model = drawn.simulation_model()
    components, skipped = drawn.components(sim_model, saved.ts)
    if skipped:
        logger.info("effects %s are not closed-loop components; left out", ", ".join(skipped))
    return Plant(sim_model, components)
