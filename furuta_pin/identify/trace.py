"""Trace what the library lacks: sparse regression of the final residual on candidate families.

When the residual keeps structure (:mod:`.residual`), the user needs to know what it
looks like. Each joint's filtered training residual is regressed, family by family,
on a dictionary of candidate torque terms, and each family's best sparse
expression is scored on the *held-out* residual (fitted on the training segment,
never on the held-out one):

* ``arm_angle``: ``sin/cos(k theta_arm)``, ``k = 1..36`` (cogging has 12 to 36
  periods per turn; a sine and cosine pair is one term, reported as an amplitude and
  a phase), and ``theta_arm``;
* ``pend_angle``: ``sin/cos(k theta_pend)``, ``k = 1..6``;
* ``rate``: of each rate ``w``: ``w``, ``w |w|``, ``w^3``, ``sqrt|w| sign w``,
  ``tanh(w / 0.02)`` (a sign), Stribeck-like decays ``tanh(w / 0.02) exp(-(w / v_s)^2)``
  for ``v_s`` in 0.05..1 rad/s, and ``|w|``;
* ``time``: ``t``, ``t^2`` (a slow drift);
* ``command``: ``tau``, ``tau |tau|``, ``tau^3``, the dead zone's saturation
  ``|tau + d| - |tau - d|`` for ``d`` a fraction of the largest command, and the
  command delayed by one to three samples (not an expression of the present state:
  use the library's ``input_delay``);
* ``cross``: products of the three best varying single terms of every two other families
  (ranked below the single families unless it explains :data:`CROSS_MARGIN` more).

The sparse regression is orthogonal matching pursuit over *groups* (a sine and
cosine pair is one group), at most :data:`MAX_TERMS` groups per family, stopping
when a group lowers the training RSS by less than :data:`MIN_STEP`, fails its F-test, or
does not lower the held-out RSS (fitted on the training rows: the greedy step is chosen on
the training segment, and a term that only fits it is dropped, as the reference method of
issue 18 selects forward on held-out data). Why a
hand-written OMP and not pysindy or sysidentpy: the columns must pass through the
regression's own interval mean and zero-phase filter (:meth:`.regression.Prepared.filtered`),
on the training segment, and be scored on the held-out one; both packages build
their own libraries on the raw signals and would need this wrapping around them
anyway, for a 40-line greedy loop whose result is checked by tests that plant a
known term.

A trace is *significant* when its held-out share passes an F-test against chance:
``F = (share / k) / ((1 - share) / (n - k))`` with ``k`` its coefficients and ``n`` the
held-out segment's independent samples of one joint (``2 B T``, :meth:`.regression.Prepared.n_independent`),
at :data:`TRACE_ALPHA` divided by the number of (joint, family) traces made. The best of
twelve traces explains a third of a floor-level residual by chance on a 12 s log (about 13
independent held-out samples per joint): on seed 5 of ``bench/identify.py --table`` five
in-library logs at 1.0-1.2 times the floor were flagged by a pendulum term explaining
32-35 % (docs/identification.md). Significant traces rank first.

Every expression is written in the grammar of ``--candidate``
(:mod:`.candidate`), so the traced expression is the next thing to try.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

from furuta_pin.identify.candidate import PHASE_DECIMALS, Expression, fold_linear, interval_values
from furuta_pin.identify.fit import one_joint_cov
from furuta_pin.identify.regression import Prepared

__all__ = ["FAMILIES", "MAX_TERMS", "Traced", "trace"]

logger = logging.getLogger(__name__)

FAMILIES: tuple[str, ...] = ("arm_angle", "pend_angle", "rate", "time", "command", "cross")
MAX_TERMS = 2  # [-] groups per family's sparse expression
MIN_STEP = 0.05  # [-] a further group must lower the training RSS by this fraction
TERM_ALPHA = 0.05  # [-] level of a further group's F-test, divided by the number of groups searched
ARM_HARMONICS = 36  # [-] periods per turn of the arm-angle family
PEND_HARMONICS = 6  # [-]
STRIBECK_VS = (0.05, 0.1, 0.2, 0.5, 1.0)  # [rad/s]
DEAD_ZONE_FRACTIONS = (0.05, 0.1, 0.2, 0.4)  # [-] of the largest |command|
DELAYS = (1, 2, 3)  # [samples]
CROSS_TOP = 3  # [-] single terms per family that enter the products
CONSTANT_FACTOR = 0.2  # [-] a factor whose spread is below this fraction of its RMS is near-constant
CROSS_MARGIN = 0.05  # [-] held-out share a product must add over the best single family
TRACE_ALPHA = 0.05  # [-] level of a trace's held-out F-test, divided by the number of traces made
SIGN_EPS = 0.02  # [rad/s] smooth sign of a rate
JOINTS = ("arm", "pendulum")


@dataclass(frozen=True)
class Traced:
    """One family's best sparse expression on one joint.

    Attributes:
        joint: ``"arm"`` or ``"pendulum"``.
        family: one of :data:`FAMILIES`.
        expression: the expression with the first coefficient factored out (``--candidate``
            grammar), or the delayed-command text (not a candidate expression).
        coefficients: the fitted coefficient of each term, in order [N m per unit].
        terms: the terms (a pair is written as its amplitude-phase sine).
        share: fraction of the joint's held-out residual power it explains [-].
        candidate: the text to pass to ``--candidate``, or None.
        stderr: the standard error of each coefficient (of a pair: its amplitude's) [N m per unit].
        phases: each term's phase [rad], NaN for a term that is not a sine-cosine pair.
        phase_stderr: the standard error of each phase [rad], NaN where there is none.
        p_value: the held-out F-test's p-value of the share against chance [-].
        significant: ``p_value`` below :data:`TRACE_ALPHA` divided by the number of traces made.
    """

    joint: str
    family: str
    expression: str
    coefficients: tuple[float, ...]
    terms: tuple[str, ...]
    share: float
    candidate: str | None
    stderr: tuple[float, ...] = ()
    phases: tuple[float, ...] = ()
    phase_stderr: tuple[float, ...] = ()
    p_value: float = math.nan
    significant: bool = True

    def as_dict(self) -> dict[str, object]:
        """The JSON form of ``residual.traced``."""
        return {
            "joint": self.joint,
            "family": self.family,
            "expression": self.expression,
            "coefficients": list(self.coefficients),
            "terms": list(self.terms),
            "share": self.share,
            "candidate": self.candidate,
            "stderr": list(self.stderr),
            "phases": [None if math.isnan(p) else p for p in self.phases],
            "phase_stderr": [None if math.isnan(p) else p for p in self.phase_stderr],
            "p_value": None if math.isnan(self.p_value) else self.p_value,
            "significant": self.significant,
        }

    def text(self) -> str:
        """``arm: 1.5e-3 sin(12*theta_arm + 0.4) N m explains 96 %``."""
        return f"{self.joint}: {self.coefficients[0]:.3g} {self.expression} N m explains {100 * self.share:.0f} %"


@dataclass
class _Group:
    """Candidate columns that enter together (a sine-cosine pair, or one term)."""

    family: str
    texts: tuple[str, ...]
    values: np.ndarray  # (n, g) interval means
    harmonic: tuple[str, int] | None = None  # (variable, k) of a sine-cosine pair
    delay: int = 0


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _groups(prep: Prepared) -> list[_Group]:
    """The dictionary, every group's interval-mean columns (without the cross products)."""

    def ev(text: str) -> np.ndarray:
        return interval_values(prep, Expression(text))

    out: list[_Group] = []
    for var, fam, kmax in (
        ("theta_arm", "arm_angle", ARM_HARMONICS),
        ("theta_pend", "pend_angle", PEND_HARMONICS),
    ):
        for k in range(1, kmax + 1):
            texts = (f"sin({k}*{var})", f"cos({k}*{var})")
            out.append(_Group(fam, texts, np.column_stack([ev(t) for t in texts]), harmonic=(var, k)))
    out.append(_Group("arm_angle", ("theta_arm",), ev("theta_arm")[:, None]))
    for w in ("dtheta_arm", "dtheta_pend"):
        sign = f"tanh({w}/{SIGN_EPS:g})"
        rate_terms = [w, f"{w}*abs({w})", f"{w}**3", f"sqrt(abs({w}))*sign({w})", sign, f"abs({w})"]
        rate_terms += [f"{sign}*exp(-({w}/{vs:g})**2)" for vs in STRIBECK_VS]
        out += [_Group("rate", (t,), ev(t)[:, None]) for t in rate_terms]
    duration = float(prep.log.t[-1] - prep.log.t[0]) or 1.0
    for t in (f"t/{duration:.6g}", f"(t/{duration:.6g})**2"):
        out.append(_Group("time", (t,), ev(t)[:, None]))
    tmax = float(np.max(np.abs(prep.tau))) if prep.tau.size else 0.0
    command_terms = ["tau", "tau*abs(tau)", "tau**3"]
    if tmax > 0:
        command_terms += [
            f"abs(tau + {_fmt(f * tmax)}) - abs(tau - {_fmt(f * tmax)})" for f in DEAD_ZONE_FRACTIONS
        ]
    out += [_Group("command", (t,), ev(t)[:, None]) for t in command_terms]
    for s in DELAYS:
        shifted = np.concatenate((np.full(s, prep.tau[0]), prep.tau[:-s])) - prep.tau
        out.append(_Group("command", (f"tau[k-{s}] - tau[k]",), shifted[:, None], delay=s))
    return out


def _filtered(prep: Prepared, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return prep.filtered(values, "train"), prep.filtered(values, "holdout")


def _lstsq(A: np.ndarray, y: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(A, axis=0)
    norms[norms == 0] = 1.0
    out: np.ndarray = np.linalg.lstsq(A / norms, y, rcond=None)[0] / norms
    return out


def _omp(
    groups: list[tuple[_Group, np.ndarray, np.ndarray]],
    y: np.ndarray,
    free: np.ndarray | None = None,
    n_eff: float | None = None,
) -> tuple[list[int], np.ndarray, float]:
    """Greedy group selection on the training residual ``y``: indices, coefficients, training RSS.

    ``free`` (m, k): columns refitted jointly with the groups and not reported (the final
    model's effect columns: a viscous fit that absorbed part of a quadratic drag gives
    its share back, so that the drag's own shape is traced). The coefficients returned
    are the groups' (the free columns' are dropped). A further group is added only when
    it lowers the training RSS by :data:`MIN_STEP` and, with ``n_eff`` independent
    training samples, passes the F-test at :data:`TERM_ALPHA` divided by the number of
    groups searched (the best of many noise columns always lowers the RSS a little).
    """
    chosen: list[int] = []
    coef = np.zeros(0)
    nf = 0 if free is None else free.shape[1]
    base = [] if free is None else [free]
    rss = float(y @ y)
    if free is not None and nf:
        rss = float(np.sum((y - free @ _lstsq(free, y)) ** 2))
    n_groups = max(sum(1 for _, tr, _ in groups if np.any(tr)), 1)
    for _ in range(MAX_TERMS):
        best = None
        for i, (_, tr, _) in enumerate(groups):
            if i in chosen or not np.any(tr):
                continue
            A = np.hstack([groups[j][1] for j in [*chosen, i]] + base)
            c = _lstsq(A, y)
            r = float(np.sum((y - A @ c) ** 2))
            if best is None or r < best[0]:
                best = (r, i, c)
        if best is None:
            break
        if chosen:
            if best[0] > (1.0 - MIN_STEP) * rss:
                break
            if n_eff is not None:
                k = groups[best[1]][1].shape[1]
                p = best[2].size
                dof = max(n_eff - p, 1.0)
                f = ((rss - best[0]) / k) / (best[0] / dof) if best[0] > 0 else np.inf
                if not (f == np.inf or stats.f.sf(f, k, dof) < TERM_ALPHA / n_groups):
                    break
        rss, i, coef = best
        chosen.append(i)
    return chosen, coef[: coef.size - nf] if nf else coef, rss


def _joint_fit(
    pool: list[tuple[_Group, np.ndarray, np.ndarray]], idx: list[int], y: np.ndarray, ft: np.ndarray | None
) -> np.ndarray:
    """Coefficients of the groups ``idx`` and then the free columns, fitted jointly on the training rows."""
    return _lstsq(np.hstack([pool[i][1] for i in idx] + ([] if ft is None else [ft])), y)


def _holdout_rss(
    pool: list[tuple[_Group, np.ndarray, np.ndarray]],
    idx: list[int],
    y: np.ndarray,
    yh: np.ndarray,
    ft: np.ndarray | None,
    fh: np.ndarray | None,
) -> float:
    """Held-out RSS of the groups ``idx`` (and the free columns) fitted jointly on the training rows."""
    Ah = np.hstack([pool[i][2] for i in idx] + ([] if fh is None else [fh]))
    r = yh - Ah @ _joint_fit(pool, idx, y, ft)
    return float(r @ r)


@dataclass(frozen=True)
class _Term:
    """One described term: its text, coefficient (amplitude), phase and their standard errors."""

    text: str
    coef: float
    se: float
    phase: float = math.nan
    phase_se: float = math.nan


def _describe(groups: list[_Group], coef: np.ndarray, cov: np.ndarray) -> list[_Term]:
    """Terms and their coefficients; a sine-cosine pair ``a sin + b cos`` becomes ``A sin(k x + phase)``.

    ``cov``: the coefficients' covariance; the amplitude's and the phase's standard errors are
    its projections on their gradients, ``(a, b) / A`` and ``(-b, a) / A^2`` (first order).
    """
    out = []
    i = 0
    for g in groups:
        m = len(g.texts)
        c, C = coef[i : i + m], cov[i : i + m, i : i + m]
        i += m
        if g.harmonic is not None:
            var, k = g.harmonic
            amp, phase = float(math.hypot(c[0], c[1])), float(math.atan2(c[1], c[0]))
            ga = np.array([c[0], c[1]]) / amp if amp > 0 else np.zeros(2)
            gp = np.array([-c[1], c[0]]) / amp**2 if amp > 0 else np.zeros(2)
            se_a, se_p = (float(np.sqrt(max(float(v @ C @ v), 0.0))) for v in (ga, gp))
            out.append(_Term(f"sin({fold_linear(k, var, phase, PHASE_DECIMALS)})", amp, se_a, phase, se_p))
        else:
            out.append(_Term(g.texts[0], float(c[0]), float(np.sqrt(max(float(C[0, 0]), 0.0)))))
    return out


def _joined(terms: list[_Term]) -> str:
    """The expression with the first coefficient factored out, folded: ``a + 0.5*(b) - 0.2*(c)``."""
    head, c0 = terms[0].text, terms[0].coef
    if c0 == 0:
        return head
    tail = []
    for t in terms[1:]:
        r = float(_fmt(t.coef / c0))
        tail.append(f" {'-' if r < 0 else '+'} {_fmt(abs(r))}*({t.text})")
    return head + "".join(tail)


def trace(
    prep: Prepared,
    residual_train: np.ndarray,
    residual_holdout: np.ndarray,
    top: int = 6,
    free: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[Traced]:
    """Each joint's and family's best sparse expression, best held-out share first (see the module docstring).

    Args:
        prep: the prepared log.
        residual_train: filtered training residual, (m_train, 2) [N m].
        residual_holdout: filtered held-out residual, (m_holdout, 2) [N m].
        top: most entries returned.
        free: the final model's filtered effect columns on the training and held-out rows,
            ``(2 m_train, k)`` and ``(2 m_holdout, k)`` (arm and pendulum rows interleaved),
            refitted per joint with each traced expression; None for none.
    """
    base = _groups(prep)
    filt = [(g, *_filtered(prep, g.values)) for g in base]
    out: list[Traced] = []
    for j, joint in enumerate(JOINTS):
        # the torque the model lacks is minus the residual (measured minus needed)
        y, yh = -residual_train[:, j], -residual_holdout[:, j]
        ft = fh = None
        if free is not None and free[0].shape[1]:
            keep = np.any(free[0][j::2], axis=0)
            ft, fh = free[0][j::2][:, keep], free[1][j::2][:, keep]
        n_eff = prep.n_independent(y.size)
        p0 = float(yh @ yh)
        if p0 <= 0 or not np.any(y):
            continue
        # the cross family: products of each family's best single terms
        best_single: dict[str, list[tuple[float, _Group]]] = {}
        for g, tr, _ in filt:
            if g.delay:
                continue
            c = _lstsq(tr, y)
            score = float(y @ y - np.sum((y - tr @ c) ** 2))
            best_single.setdefault(g.family, []).append((score, g))
        tops = {
            f: [g for _, g in sorted(v, key=lambda s: -s[0]) if _varies(g)][:CROSS_TOP]
            for f, v in best_single.items()
        }
        cross: list[_Group] = []
        fams = sorted(tops)
        for a in range(len(fams)):
            for b in range(a + 1, len(fams)):
                for ga in tops[fams[a]]:
                    for gb in tops[fams[b]]:
                        ta, tb = _single_texts(ga), _single_texts(gb)
                        for x in ta:
                            for z in tb:
                                text = f"({x})*({z})"
                                vals = interval_values(prep, Expression(text))[:, None]
                                cross.append(_Group("cross", (text,), vals))
        cfilt = [(g, *_filtered(prep, g.values)) for g in cross]
        # the single terms compete with their products: a product is traced only if it beats them
        singles = {id(g) for v in tops.values() for g in v}
        cfilt += [t for t in filt if id(t[0]) in singles]
        for family in FAMILIES:
            pool = cfilt if family == "cross" else [t for t in filt if t[0].family == family]
            if not pool:
                continue
            chosen, coef, _ = _omp(pool, y, ft, n_eff)
            if not chosen or (family == "cross" and pool[chosen[0]][0].family != "cross"):
                continue
            rss_h = _holdout_rss(pool, chosen, y, yh, ft, fh)
            while len(chosen) > 1:  # a further group must also lower the held-out residual
                fewer = _holdout_rss(pool, chosen[:-1], y, yh, ft, fh)
                if rss_h < fewer:
                    break
                chosen, rss_h = chosen[:-1], fewer
                coef = _joint_fit(pool, chosen, y, ft)[: sum(pool[i][1].shape[1] for i in chosen)]
            Ah = np.hstack([pool[i][2] for i in chosen])
            At = np.hstack([pool[i][1] for i in chosen])
            rh = yh - Ah @ coef
            Afull, cfull = At, coef
            if ft is not None:
                # the free columns' held-out part, refitted on the training rows with the terms
                cf = _lstsq(ft, y - At @ coef)
                rh = rh - fh @ cf
                Afull, cfull = np.hstack([At, ft]), np.concatenate([coef, cf])
            share = 1.0 - float(np.sum(rh**2)) / p0
            p_value = _share_p_value(share, coef.size, prep.n_independent(yh.size))
            cov = one_joint_cov(prep, Afull, y - Afull @ cfull)
            gs = [pool[i][0] for i in chosen]
            terms = _describe(gs, coef, cov)
            if any(g.delay for g in gs):
                expression, candidate = " + ".join(t.text for t in terms), None
            else:
                expression = _joined(terms)
                candidate = f"{joint}: {expression}"
            out.append(
                Traced(
                    joint,
                    family,
                    expression,
                    tuple(t.coef for t in terms),
                    tuple(t.text for t in terms),
                    share,
                    candidate,
                    tuple(t.se for t in terms),
                    tuple(t.phase for t in terms),
                    tuple(t.phase_se for t in terms),
                    p_value,
                )
            )
    level = TRACE_ALPHA / max(len(out), 1)
    out = [replace(r, significant=bool(r.p_value < level)) for r in out]
    out = _ranked([r for r in out if r.share > 0.0])
    for r in out[:top]:
        logger.info("traced %s", r.text())
    return out[:top]


def _share_p_value(share: float, k: int, n: float) -> float:
    """The p-value of a held-out share against chance: ``F = (share / k) / ((1 - share) / (n - k))`` [-]."""
    if share <= 0:
        return 1.0
    if share >= 1:
        return 0.0
    dof = max(n - k, 1.0)
    return float(stats.f.sf((share / k) / ((1.0 - share) / dof), k, dof))


def _ranked(found: list[Traced]) -> list[Traced]:
    """Significant traces first, then best share; a product below the single families unless it explains more.

    A product needs :data:`CROSS_MARGIN` more share than the best single family to rank by its share.

    A product with a near-constant factor (``cos(2 theta_pend)`` of a hanging pendulum)
    explains what its other factor explains: the simpler expression is the trace.
    """

    def key(r: Traced) -> float:
        if r.family != "cross":
            return r.share
        single = max((s.share for s in found if s.joint == r.joint and s.family != "cross"), default=0.0)
        return r.share if r.share >= single + CROSS_MARGIN else r.share - 1.0

    return sorted(found, key=lambda r: (not r.significant, -key(r)))


def _varies(g: _Group) -> bool:
    """Whether a group varies on the log (a product with a near-constant factor repeats the other factor)."""
    v = g.values
    rms = float(np.sqrt(np.mean(v**2))) if v.size else 0.0
    return rms > 0 and float(np.max(np.std(v, axis=0))) >= CONSTANT_FACTOR * rms


def _single_texts(g: _Group) -> list[str]:
    """The expressions of a group's columns (a pair gives its sine and cosine)."""
    return list(g.texts)
