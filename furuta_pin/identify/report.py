"""The report: a JSON document and a printed summary.

Fields (all errors on the held-out final ``holdout`` fraction, never fitted on):

* ``torque_rmse_arm``, ``torque_rmse_pend`` [N m]: RMS of the filtered torque residual
  of :mod:`.regression`;
* ``sim_rmse_arm``, ``sim_rmse_pend`` [rad]: RMS angle error of the 1 s open-loop
  windows of :mod:`.simulate` that stayed physical; ``sim_windows`` and
  ``sim_diverged_windows`` count the windows and those that diverged (left out);
* ``error_before``: the URDF's model, no effect; ``error_refit``: base parameters
  refitted, no effect; ``error_after``: the final model;
* ``inertia_refit``: whether the refit of the base parameters was accepted on
  held-out data (:mod:`.refit`), why, and the inertia scale it wanted and got;
* ``residual``: the whiteness (``1 -`` the held-out fraction the probe basis of
  :mod:`.residual` predicts) before and after, and ``unexplained``;
* ``floor``: the residual an ideal model leaves on this log is not known; the
  report gives the quantisation-limited floor measured on clean simulated logs in
  docs/identification.md, and ``R_after / tau_rms`` for comparison.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from furuta_pin.identify.base_params import coefficients
from furuta_pin.identify.candidate import CandidateEffect
from furuta_pin.identify.pipeline import Identification, Validation
from furuta_pin.identify.residual import STRUCTURE_THRESHOLD
from furuta_pin.identify.saved_model import UNITS
from furuta_pin.identify.simulate import SimRMSE

__all__ = ["summary", "to_dict", "validation_dict", "validation_summary", "write_json"]


def _errors(fit_rmse: tuple[float, float], sim: SimRMSE) -> dict[str, float]:
    return {
        "torque_rmse_arm": fit_rmse[0],
        "torque_rmse_pend": fit_rmse[1],
        "sim_rmse_arm": sim.arm,
        "sim_rmse_pend": sim.pend,
        "sim_windows": sim.windows,
        "sim_diverged_windows": sim.diverged,
    }


def _params(ident: Identification, beta: np.ndarray) -> dict[str, object]:
    bp = ident.base
    return {
        "base": {combo: float(b) for combo, b in zip(bp.combos, beta)},
        "coefficients": coefficients(bp, ident.context.regressor, beta),
        "scale": bp.scale(beta),
    }


def _clean(x: object) -> object:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return _clean(float(x))
    return x


def to_dict(ident: Identification) -> dict[str, object]:
    """The report as a JSON-ready dictionary."""
    final = ident.final
    effects = []
    stderr = ident.stderr or [{} for _ in final.active]
    for a, p, imp, se in zip(final.active, final.params, ident.selection.improvements, stderr):
        units = UNITS.get(a.effect.name, {})
        effects.append(
            {
                "name": a.effect.name,
                "params": p,
                "stderr": {k: se.get(k) for k in p},
                "units": {k: units.get(k, "N m per unit of the expression") for k in p},
                "improvement": imp,
                "model": a.effect.summary,
            }
        )
    tau_rms = float(np.sqrt(np.mean(ident.log.tau**2)))
    st_b, st_a = ident.structure_before, ident.structure_after
    rig_name = ident.rig.name if ident.rig is not None else ident.model.description.source
    out = {
        "rig": rig_name,
        "source": ident.log.source,
        "samples": ident.log.n,
        "segments": _segments(ident.prepared),
        "ts": ident.log.ts,
        "holdout": ident.config.regression.holdout,
        "filter_cutoff_hz": ident.config.regression.cutoff,
        "nominal_params": _params(ident, ident.base.nominal),
        "fitted_params": {
            **_params(ident, final.beta),
            # FitResult.beta_se: 0 for a combination held at the URDF's (all of them when the refit is rejected)
            "base_stderr": {combo: float(se) for combo, se in zip(ident.base.combos, final.beta_se)},
        },
        "effects": effects,
        "error_before": _errors(ident.nominal.rmse_holdout(), ident.sim_before),
        "error_refit": _errors(ident.refit.rmse_holdout(), ident.sim_refit),
        "error_after": _errors(final.rmse_holdout(), ident.sim_after),
        "worsened": _worsened(
            _errors(ident.nominal.rmse_holdout(), ident.sim_before),
            _errors(final.rmse_holdout(), ident.sim_after),
        ),
        "inertia_refit": {
            "accepted": ident.refit_check.accepted,
            "reason": ident.refit_check.reason,
            "torque_rmse_with_refit": list(ident.refit_check.rmse_with),
            "torque_rmse_urdf_inertias": list(ident.refit_check.rmse_without),
            "p_value": ident.refit_check.p_value,
            "scale_wanted": ident.refit_check.scale_wanted,
            "scale": ident.refit_check.scale,
            "scale_held": ident.refit_check.scale_held,
        },
        "residual": {
            "whiteness_before": st_b.whiteness,
            "whiteness_after": st_a.whiteness,
            "explained_by_probes_after": st_a.explained,
            "unexplained": ident.unexplained,
            "test": "probe basis fitted on the training residual predicts >= 30% of the held-out residual power, "
            "or a traced family explains >= 30% of one joint's held-out residual power",
            "traced": [t.as_dict() for t in ident.traced],
        },
        "candidates": [_candidate(c.name, ident) for c in ident.candidates],
        "tau_rms": tau_rms,
        "relative_residual_after": final.combined_holdout() / tau_rms if tau_rms > 0 else None,
        "identifiability": ident.identifiability,
        "ignored_columns": list(ident.log.ignored_columns),
        "candidates_last_round": [
            {"name": s.name, "gain": s.gain, "p_value": s.p_value, "rejected": s.rejected}
            for s in (ident.selection.rounds[-1] if ident.selection.rounds else [])
        ],
    }
    return _clean(out)  # type: ignore[return-value]  # _clean keeps the dict a dict


REFIT_ROWS = ("effects, URDF inertias", "effects, refitted")  # the refit test's two models (.refit)
ERROR_KEYS: tuple[tuple[str, str], ...] = (
    ("torque_rmse_arm", "torque arm"),
    ("torque_rmse_pend", "torque pendulum"),
    ("sim_rmse_arm", "sim arm"),
    ("sim_rmse_pend", "sim pendulum"),
)


def _segments(prep: object) -> dict[str, object]:
    """How many recordings were pooled, how many held out, and which were left out (too short)."""
    pieces = getattr(prep, "pieces", None)
    left = getattr(prep, "left_out", [])
    return {
        "kept": len(pieces) if pieces else 1,
        "held_out": getattr(prep, "holdout_pieces", 0),
        "left_out": [lo.as_dict() for lo in left],
    }


def _worsened(before: dict[str, float], after: dict[str, float]) -> list[str]:
    """The held-out errors the final model makes worse than the URDF as given."""
    out = []
    for key, label in ERROR_KEYS:
        b, a = before.get(key), after.get(key)
        if b is not None and a is not None and math.isfinite(b) and math.isfinite(a) and a > b:
            out.append(label)
    return out


def _candidate(name: str, ident: Identification) -> dict[str, object]:
    """A user's candidate: selected or not, its parameters and the held-out errors without and with it."""
    final = ident.final
    chosen = name in [a.effect.name for a in final.active]
    step = None
    for steps in ident.selection.rounds:
        for st in steps:
            if st.name == name:
                step = st
    out: dict[str, object] = {"name": name, "selected": chosen}
    if step is not None:
        out.update(
            {
                "params": step.fit.params[-1],
                "p_value": step.p_value,
                "gain": step.gain,
                "rejected": step.rejected,
                "torque_rmse_with": list(step.fit.rmse_holdout()),
            }
        )
        effect = step.fit.active[-1].effect
        if isinstance(effect, CandidateEffect) and "phase" in step.fit.params[-1]:
            p = step.fit.params[-1]
            out["fitted"] = f"{p['c']:.4g} {effect.fitted_text(p)}"
    return out


def validation_dict(v: Validation) -> dict[str, object]:
    """The report of ``--validate``: the saved model's held-out errors on another log; nothing fitted."""
    tau_rms = float(np.sqrt(np.mean(v.log.tau**2)))
    out = {
        "mode": "validate",
        "model": str(v.saved.folder),
        "source": v.log.source,
        "samples": v.log.n,
        "segments": _segments(v.prepared),
        "ts": v.log.ts,
        "holdout": v.config.regression.holdout,
        "filter_cutoff_hz": v.config.regression.cutoff,
        "effects": [{"name": e.effect.name, "params": dict(e.params)} for e in v.saved.effects],
        "error_before": _errors(v.fit.rmse_holdout(), v.sim),
        "tau_rms": tau_rms,
        "residual": {
            "whiteness": v.structure.whiteness,
            "unexplained": bool(
                v.structure.unexplained or (v.traced and v.traced[0].share >= STRUCTURE_THRESHOLD)
            ),
            "traced": [t.as_dict() for t in v.traced],
        },
    }
    return _clean(out)  # type: ignore[return-value]  # _clean keeps the dict a dict


def validation_summary(report: dict[str, Any]) -> str:
    """The printed summary of ``--validate``."""
    e = report["error_before"]
    lines = [
        f"model {report['model']} on {report['source']}: {report['samples']} samples, nothing fitted",
        *_segment_lines(report),
        "held-out error           torque arm [N m]  torque pend [N m]  sim arm [rad]  sim pend [rad]",
    ]
    vals = [e[k] for k, _ in ERROR_KEYS]
    txt = ["     n/a" if x is None else f"{x:9.3g}" for x in vals]
    lines.append(f"  {'saved model':<22} {txt[0]:>16} {txt[1]:>18} {txt[2]:>14} {txt[3]:>15}")
    lines += _traced_lines(report["residual"])
    lines += _files_lines(report)
    return "\n".join(lines)


def _segment_lines(report: dict[str, Any]) -> list[str]:
    seg = report.get("segments") or {}
    out = []
    if seg.get("kept", 1) > 1:
        out.append(f"pooled {seg['kept']} segments, the last {seg['held_out']} held out")
    for lo in seg.get("left_out", []):
        out.append(
            f"left out segment {lo['segment']}: {lo['seconds']:.3g} s, shorter than the filter's settling "
            f"({lo['needed']:.3g} s)"
        )
    return out


def _traced_lines(res: dict[str, Any]) -> list[str]:
    traced = res.get("traced") or []
    if not res.get("unexplained") or not traced:
        return []
    best = traced[0]
    coef = best["coefficients"][0]
    se = (best.get("stderr") or [None])[0]
    phase_se = (best.get("phase_stderr") or [None])[0]
    spread = f" +- {se:.2g}" if se is not None else ""
    spread += f" (phase +- {phase_se:.2g} rad)" if phase_se is not None else ""
    lines = [
        f"traced ({best['family']}): {best['joint']}: {coef:.3g}{spread} {best['expression']} N m "
        f"explains {100 * best['share']:.0f} % of the held-out residual"
    ]
    if best.get("candidate"):
        lines.append(f'next thing to try: --candidate "{best["candidate"]}"')
    else:
        lines.append("next thing to try: the library's input_delay (a delayed command is not an expression)")
    return lines


def _files_lines(report: dict[str, Any]) -> list[str]:
    files = report.get("files") or {}
    return [f"wrote {label}: {path}" for label, path in files.items()]


def write_json(report: dict[str, Any], path: str | Path) -> Path:
    """Write the report; returns the path."""
    path = Path(path)
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return path


def summary(report: dict[str, Any]) -> str:
    """The printed summary: how wrong the model was, what was added, what remains."""
    eb, er, ea = report["error_before"], report["error_refit"], report["error_after"]
    lines = [
        f"rig {report['rig']}: {report['samples']} samples at {report['ts']:.4g} s, "
        f"hold-out {report['holdout']:.0%}",
        *_segment_lines(report),
        "held-out error           torque arm [N m]  torque pend [N m]  sim arm [rad]  sim pend [rad]",
    ]
    refit = report["inertia_refit"]
    with_, without = refit["torque_rmse_with_refit"], refit["torque_rmse_urdf_inertias"]
    rows = (
        ("URDF as given", eb),
        ("inertias refitted", er),
        (REFIT_ROWS[0], {"torque_rmse_arm": without[0], "torque_rmse_pend": without[1]}),
        (REFIT_ROWS[1], {"torque_rmse_arm": with_[0], "torque_rmse_pend": with_[1]}),
        ("final model", ea),
    )
    for label, e in rows:
        vals = [e.get(k) for k in ("torque_rmse_arm", "torque_rmse_pend", "sim_rmse_arm", "sim_rmse_pend")]
        txt = ["     n/a" if v is None else f"{v:9.3g}" for v in vals]
        bad = e.get("sim_diverged_windows", 0)
        note = f"  ({bad} of {e.get('sim_windows')} windows diverged, left out)" if bad else ""
        lines.append(f"  {label:<22} {txt[0]:>16} {txt[1]:>18} {txt[2]:>14} {txt[3]:>15}{note}")
    scale = report["fitted_params"]["scale"]
    worse = [
        j for j, a, b in zip(("arm", "pendulum"), with_, without) if a is not None and b is not None and a > b
    ]
    if refit["accepted"]:
        lines.append(f"inertia refit accepted: the row '{REFIT_ROWS[1]}' is no worse than '{REFIT_ROWS[0]}'")
    else:
        lines.append(
            f"inertia refit REJECTED: it raises the held-out torque of the {' and '.join(worse) or 'model'} "
            f"(row '{REFIT_ROWS[1]}' against '{REFIT_ROWS[0]}'); the URDF's inertias are kept"
        )
    lines.append(f"inertia scale relative to the URDF: {scale:.3f}")
    effects = report["effects"]
    if effects:
        lines.append("effects the model lacked, in the order found:")
        for e in effects:
            se = e.get("stderr", {})
            ps = ", ".join(
                f"{k} = {v:.4g}" + (f" +- {se[k]:.2g}" if se.get(k) is not None else "") + _unit(e, k)
                for k, v in e["params"].items()
            )
            lines.append(f"  {e['name']}: {ps}  (held-out residual -{e['improvement']:.3g} N m)")
    else:
        lines.append("no missing effect found")
    res = report["residual"]
    if res["unexplained"]:
        lines.append(
            f"UNEXPLAINED: structure remains in the residual that no library effect explains "
            f"(probes predict {res['explained_by_probes_after']:.0%} of the held-out residual)"
        )
    else:
        lines.append(
            "nothing detectable remains unexplained (whiteness "
            f"{res['whiteness_before']:.2f} -> {res['whiteness_after']:.2f})"
        )
    lines += _traced_lines(res)
    if report.get("worsened"):
        lines.append(
            "REJECTED: the final model worsens the held-out "
            f"{', '.join(report['worsened'])} error against the URDF as given"
        )
    for c in report.get("candidates", []):
        why = f" ({c['rejected']})" if c.get("rejected") else ""
        verdict = "selected" if c["selected"] else f"not selected{why}"
        if c.get("fitted"):
            verdict += f", fitted as {c['fitted']}"
        lines.append(f"candidate {c['name']}: {verdict}")
    for item in report["identifiability"]:
        lines.append(f"cannot separate: {item['combination']} ({item['resolution']})")
    if report["ignored_columns"]:
        lines.append(f"ignored columns: {', '.join(report['ignored_columns'])}")
    lines += _files_lines(report)
    return "\n".join(lines)


def _unit(effect: dict[str, Any], key: str) -> str:
    unit = effect.get("units", {}).get(key)
    return f" {unit}" if unit and unit != "-" else ""
