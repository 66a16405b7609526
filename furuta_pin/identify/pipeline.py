"""The identification, end to end: validate, regress, refit, select, test the refit, simulate.

:func:`identify` runs the method of docs/identification.md on a :class:`~.data.MeasuredLog` and a
model, and returns an :class:`Identification` holding every stage, from which
:mod:`.report` and :mod:`.plots` are made.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from furuta_pin.description.rig import Rig
from furuta_pin.identify.base_params import BaseParameters, base_parameters
from furuta_pin.identify.candidate import CandidateEffect
from furuta_pin.identify.data import MeasuredLog, check_against_model
from furuta_pin.identify.effects import Effect, EffectContext, registry
from furuta_pin.identify.fit import UNFIXED_SCALE, FitResult, Fitter
from furuta_pin.identify.momentum import MomentumRegressor
from furuta_pin.identify.refit import RefitCheck, check_refit
from furuta_pin.identify.regression import Prepared, RegressionConfig
from furuta_pin.identify.residual import STRUCTURE_THRESHOLD, Structure, probe_columns, structure
from furuta_pin.identify.saved_model import SavedModel
from furuta_pin.identify.segments import prepare_segments
from furuta_pin.identify.select import Selection, SelectionConfig, Step, select
from furuta_pin.identify.simulate import SimRMSE, fit_model, sim_rmse
from furuta_pin.identify.trace import Traced, trace
from furuta_pin.identify.uncertainty import standard_errors
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["IdentifyConfig", "Identification", "Validation", "effect_context", "identify", "validate"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class IdentifyConfig:
    """Settings of :func:`identify`.

    Attributes:
        regression: the regression's filters and hold-out fraction.
        selection: the significance criterion.
        scale_tolerance: relative inertia-scale error allowed before a torque gain is reported.
        effects: names of the candidate effects (None: the whole library).
        simulate: compute ``sim_rmse`` (the slowest stage).
        candidates: the user's candidate expressions (:mod:`.candidate`), selected like effects.
    """

    regression: RegressionConfig = field(default_factory=RegressionConfig)
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    scale_tolerance: float = 0.25
    effects: tuple[str, ...] | None = None
    simulate: bool = True
    candidates: tuple[str, ...] = ()


@dataclass
class Identification:
    """Every stage of one identification (see :mod:`.report` for the fields' meaning)."""

    log: MeasuredLog
    model: FurutaModel
    rig: Rig | None
    config: IdentifyConfig
    base: BaseParameters  # the base parameters of the model's regressor
    prepared: Prepared  # the filtered, split log
    context: EffectContext  # what every effect reads
    fitter: Fitter
    nominal: FitResult
    refit: FitResult
    selection: Selection
    final: FitResult
    refit_check: RefitCheck
    sim_before: SimRMSE
    sim_refit: SimRMSE
    sim_after: SimRMSE
    structure_before: Structure
    structure_after: Structure
    identifiability: list[dict[str, str]]
    traced: list[Traced] = field(default_factory=list)
    stderr: list[dict[str, float | None]] = field(default_factory=list)
    candidates: list[CandidateEffect] = field(default_factory=list)

    @property
    def unexplained(self) -> bool:
        """Structure remains: the probe basis, or a traced family, predicts the held-out residual.

        A traced family counts when it explains at least :data:`STRUCTURE_THRESHOLD` of one
        joint's held-out residual power and is significant against chance (:mod:`.trace`).
        """
        best = self.traced[0] if self.traced else None
        traced = best is not None and best.significant and best.share >= STRUCTURE_THRESHOLD
        return bool(self.structure_after.unexplained or traced)

    def effect_params(self) -> list[tuple[Effect, dict[str, float]]]:
        """The final model's effects with their parameters."""
        return [(a.effect, p) for a, p in zip(self.final.active, self.final.params)]


def _sim(
    ident_prep: Prepared, nominal: FurutaModel, bp: BaseParameters, fit: FitResult, enabled: bool
) -> SimRMSE:
    if not enabled:
        return SimRMSE(float("nan"), float("nan"))
    return sim_rmse(ident_prep, *fit_model(nominal, bp, fit))


def _structure(fitter: Fitter, probes: tuple[np.ndarray, np.ndarray], fit: FitResult) -> Structure:
    return structure(fitter.ctx.prepared, probes[0], probes[1], fit.residual_train, fit.residual_holdout)


def _gain_step(selection: Selection) -> Step | None:
    """The last evaluation of ``torque_gain`` in the selection, if it was a candidate."""
    for steps in reversed(selection.rounds):
        for st in steps:
            if st.name == "torque_gain":
                return st
    return None


def _held_reason(wanted: float, scale: float, selection: Selection, tol: float) -> str:
    """Why a wanted inertia scale outside the factor ``1 + tol`` is not taken, plainly."""
    text = f"the fit wanted an inertia scale of {wanted:.3g}, outside the factor {1 + tol:g} of the URDF's; "
    if wanted <= UNFIXED_SCALE:
        return text + (
            f"at or below {UNFIXED_SCALE:g} that means the log's command does not fix the scale (with little "
            "torque the equations are homogeneous in the inertias and least squares shrink them towards 0), so "
            "the scale is held at the URDF's, 1"
        )
    st = _gain_step(selection)
    text += f"it is held at the bound {scale:.3f}; a larger change is a torque gain of {1 / wanted:.3g}, and "
    if st is None:
        return text + "torque_gain was not a candidate"
    why = f", {st.rejected}" if st.rejected else ""
    return text + (
        f"torque_gain (the same motion) was tried on held-out data and not accepted (gain "
        f"{st.fit.params[-1]['gain']:.3g}, held-out RSS {-st.gain:+.1%}, p = {st.p_value:.2g}{why}): the data "
        "do not support a larger scale change"
    )


def _scale_resolution(
    final: FitResult, check: RefitCheck, selection: Selection, anchored: bool, tol: float
) -> str:
    """How the torque gain x inertia scale ambiguity was resolved on this log, plainly."""
    if anchored:
        return (
            "torque_gain is in the model, so the inertia scale (pendulum gravity moment m1 g l1) is held at the "
            "URDF's; the gain is relative to the URDF's inertias"
        )
    held = check.scale_held
    if not check.accepted:
        extra = f" ({_held_reason(check.scale_wanted, check.scale, selection, tol)})" if held else ""
        return (
            f"REFIT REJECTED: it raised a held-out error (the report's inertia_refit){extra}; the inertia "
            "scale is the URDF's (1) and no torque_gain was accepted"
        )
    if not final.scale_held:
        return (
            f"no torque_gain in the model: the inertia scale {final.scale:.3f} was fitted within a factor "
            f"{1 + tol:g} of the URDF's"
        )
    label = "SCALE HELD AT 1" if final.scale_wanted <= UNFIXED_SCALE else "SCALE AT ITS BOUND"
    return f"{label}: {_held_reason(final.scale_wanted, final.scale, selection, tol)}"


def _identifiability(
    bp: BaseParameters, final: FitResult, check: RefitCheck, selection: Selection, anchored: bool, tol: float
) -> list[dict[str, str]]:
    out = [
        {
            "combination": "torque_gain x common scale of all inertias",
            "kind": "structural",
            "resolution": _scale_resolution(final, check, selection, anchored, tol),
        },
        {
            "combination": "pendulum_offset x pendulum centre of mass off the rod's axis",
            "kind": "structural",
            "resolution": "the URDF's lateral centre of mass is kept; an offset is reported as pendulum_offset",
        },
    ]
    out += [
        {"combination": t.combination, "kind": "structural", "resolution": t.resolution} for t in final.ties
    ]
    for w in final.unidentified:
        terms = [f"{w[i]:+.3f} [{bp.combos[i]}]" for i in np.argsort(-np.abs(w)) if abs(w[i]) > 0.05]
        out.append(
            {
                "combination": " ".join(terms),
                "kind": "data",
                "resolution": "not excited by this log; kept at the URDF's value",
            }
        )
    return out


def effect_context(
    log: MeasuredLog, model: FurutaModel, rig: Rig | None = None, regression: RegressionConfig | None = None
) -> EffectContext:
    """The effect context of ``log`` for ``model``: its base parameters and prepared segments.

    What :func:`identify` and :func:`validate` fit in (docs/identification.md, steps 1-3);
    ``regression`` defaults to :class:`.regression.RegressionConfig`'s defaults.
    """
    regressor = MomentumRegressor(model)
    bp = base_parameters(model, regressor)
    prep = prepare_segments(log, regressor, regression or RegressionConfig(), bp.nb)
    return EffectContext(prep, bp, regressor, model, rig, prep.phi[:, :, bp.index])


def identify(
    log: MeasuredLog, model: FurutaModel, rig: Rig | None = None, config: IdentifyConfig | None = None
) -> Identification:
    """Run the identification (see the module docstring and docs/identification.md).

    Raises:
        DataError: the log is too short for the filter and hold-out split.
        URDFError: the model is not supported (arm axis not along gravity).
    """
    cfg = config or IdentifyConfig()
    check_against_model(log, model)
    ctx = effect_context(log, model, rig, cfg.regression)
    bp, prep = ctx.bp, ctx.prepared
    fitter = Fitter(ctx, scale_tolerance=cfg.scale_tolerance)
    fixed = Fitter(ctx, refit_inertia=False)
    nominal = fixed.fit([])
    reg = registry()
    names = list(reg) if cfg.effects is None else list(cfg.effects)
    candidates = [CandidateEffect(text) for text in cfg.candidates]
    effects: list[Effect] = [reg[n] for n in names] + list(candidates)
    logger.info("selecting among %s", ", ".join(e.name for e in effects if e.available(ctx)))
    selection = select(fitter, effects, cfg.selection)
    refit = fitter.fit([])
    check = check_refit(fitter, fixed, selection.fit)
    if not check.accepted:
        logger.info("selecting again with the URDF's inertias")
        selection = select(fixed, effects, cfg.selection)
    final = selection.fit
    for a, p in zip(final.active, final.params):
        p.update(a.effect.derived_params(p, ctx))
    probes = probe_columns(prep)
    pf = (prep.filtered(probes, "train"), prep.filtered(probes, "holdout"))
    anchored = any(a.effect.anchors_scale for a in final.active)
    used = fitter if check.accepted else fixed
    return Identification(
        log=log,
        model=model,
        rig=rig,
        config=cfg,
        base=bp,
        prepared=prep,
        context=ctx,
        fitter=used,
        nominal=nominal,
        refit=refit,
        selection=selection,
        final=final,
        refit_check=check,
        sim_before=_sim(prep, model, bp, nominal, cfg.simulate),
        sim_refit=_sim(prep, model, bp, refit, cfg.simulate),
        sim_after=_sim(prep, model, bp, final, cfg.simulate),
        structure_before=_structure(fitter, pf, nominal),
        structure_after=_structure(fitter, pf, final),
        identifiability=_identifiability(bp, final, check, selection, anchored, cfg.scale_tolerance),
        traced=trace(prep, final.residual_train, final.residual_holdout, free=used.effect_columns(final)),
        stderr=standard_errors(used, final),
        candidates=candidates,
    )


@dataclass
class Validation:
    """A saved model checked on another log: nothing is fitted (``--validate``).

    Attributes:
        log: the log.
        saved: the saved model.
        config: the settings (filters and hold-out split, as for :func:`identify`).
        prepared: the prepared log.
        fit: the saved model's residuals on the log (its coefficients, its inertias).
        sim: its open-loop simulation error on the held-out segment.
        traced: what the residual still looks like (:mod:`.trace`).
        structure: the structure test of the residual.
    """

    log: MeasuredLog
    saved: SavedModel
    config: IdentifyConfig
    prepared: Prepared
    fit: FitResult
    sim: SimRMSE
    traced: list[Traced]
    structure: Structure


def validate(log: MeasuredLog, saved: SavedModel, config: IdentifyConfig | None = None) -> Validation:
    """Evaluate a saved model on ``log`` with the same filters and hold-out split as :func:`identify`.

    Raises:
        DataError: the log is too short for the filter and hold-out split.
    """
    cfg = config or IdentifyConfig()
    model = saved.model
    check_against_model(log, model)
    ctx = effect_context(log, model, None, cfg.regression)
    bp, prep = ctx.bp, ctx.prepared
    fixed = Fitter(ctx, refit_inertia=False)
    active = [e.active() for e in saved.effects]
    fit = fixed.evaluate(active, [e.coeffs for e in saved.effects])
    fit.params = [dict(e.params) for e in saved.effects]
    sim = _sim(prep, model, bp, fit, cfg.simulate)
    probes = probe_columns(prep)
    pf = (prep.filtered(probes, "train"), prep.filtered(probes, "holdout"))
    return Validation(
        log=log,
        saved=saved,
        config=cfg,
        prepared=prep,
        fit=fit,
        sim=sim,
        traced=trace(prep, fit.residual_train, fit.residual_holdout),
        structure=_structure(fixed, pf, fit),
    )
