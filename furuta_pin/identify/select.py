"""Greedy effect selection on held-out data, with an F-test and a practical threshold.

Step 5 of the identification method (docs/identification.md). Starting from the refitted base parameters, every
candidate effect the log supports is fitted jointly with the model so far (its
nonlinear settings searched on the training segment), and the one with the
smallest *held-out* residual is added if

* the F-test on the held-out residual sums of squares rejects "no improvement" at
  ``alpha``: ``F = ((RSS0 - RSS1) / k) / (RSS1 / (n_eff - k))`` with ``k`` the effect's
  parameters (linear and nonlinear) and ``n_eff`` the number of independent samples
  of the filtered residual, ``n_eff = 2 B T`` per joint with ``B`` the
  noise-equivalent bandwidth of the zero-phase filter (:attr:`.regression.Prepared.noise_bandwidth`) and
  ``T`` the held-out duration; and
* the held-out RSS falls by at least ``min_gain`` (relative): a statistically
  detectable but negligible effect is not reported; and
* its parameters are physical (:meth:`Effect.implausible`); and
* the 95 % confidence region of its linear coefficients (the regression covariance
  of :class:`.fit.FitResult`, with the filtered residual's independent-sample count)
  excludes zero.

When no single candidate qualifies, the best pair among the round's three largest
held-out F statistics is tried under the same rules (:func:`_pair`). The loop repeats until
no candidate or pair qualifies; then the nonlinear settings of the chosen effects are
refined once more jointly (coordinate descent).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from furuta_pin.identify.effects.base import LAW_STOPS, Design, Effect, EffectContext
from furuta_pin.identify.fit import Active, FitResult, Fitter

__all__ = ["SelectionConfig", "Step", "fit_effect", "select", "significance"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SelectionConfig:
    """Significance criterion of the selection.

    Attributes:
        alpha: F-test level.
        min_gain: smallest relative fall of the held-out RSS.
        max_effects: most effects added.
    """

    alpha: float = 1e-3
    min_gain: float = 0.05
    max_effects: int = 6


@dataclass
class Step:
    """One candidate evaluation of a selection round.

    Attributes:
        name: the effect.
        fit: its joint fit.
        f_stat: the F statistic.
        p_value: the F-test's p-value.
        gain: relative fall of the held-out RSS.
        rejected: why it was not eligible, or None.
    """

    name: str
    fit: FitResult
    f_stat: float
    p_value: float
    gain: float
    rejected: str | None = None


@dataclass
class Selection:
    """The outcome: the chosen fit and the rounds of candidate evaluations."""

    fit: FitResult
    rounds: list[list[Step]] = field(default_factory=list)
    improvements: list[float] = field(default_factory=list)


def n_effective(fitter: Fitter, segment: str = "holdout") -> float:
    """Independent samples of the filtered residual of one segment, both joints: ``2 B T`` per joint [-]."""
    prep = fitter.ctx.prepared
    m = fitter._phi[segment].shape[0]
    return 2.0 * prep.n_independent(m)


LAW_ROUNDS = 3  # [-] most refits of an arm-friction effect with the stops its own fitted law predicts


def _search(fitter: Fitter, base: list[Active], effect: Effect, start: dict[str, float] | None) -> FitResult:
    """Best training RSS over the effect's settings (or from ``start`` alone), then refined."""
    best: FitResult | None = None
    best_settings: dict[str, float] = {}
    for settings in effect.candidates(fitter.ctx) if start is None else [start]:
        r = fitter.fit([*base, Active(effect, settings)])
        if best is None or r.rss_train < best.rss_train:
            best, best_settings = r, settings
    assert best is not None

    def cost(settings: dict[str, float]) -> float:
        return fitter.fit([*base, Active(effect, settings)]).rss_train

    refined = effect.refine(fitter.ctx, best_settings, cost)
    if refined != best_settings:
        best = fitter.fit([*base, Active(effect, refined)])
    return best


def fit_effect(fitter: Fitter, base: list[Active], effect: Effect) -> FitResult:
    """Fit ``effect`` on top of ``base``: best training RSS over its settings, then refined.

    An arm-friction effect with a static band (:meth:`Effect.static_band`) is refitted
    to a fixed point of its own law's stops: from the reading's rests alone, the fitted
    law predicts where the arm sticks (:meth:`.fit.Fitter.law_stops`), those stops join
    its reaction intervals (:func:`.effects.base.reaction_set`), and the fit is repeated
    from the last settings, until the stops repeat or :data:`LAW_ROUNDS` refits.
    """
    key = LAW_STOPS + effect.name
    fitter.ctx.cache.pop(key, None)
    best = _search(fitter, base, effect, None)
    for _ in range(LAW_ROUNDS):
        stops = fitter.law_stops(best, len(best.active) - 1)
        if stops is None:
            break
        old = fitter.ctx.cache.get(key)
        if old is not None and np.array_equal(np.asarray(old), stops):
            break
        fitter.ctx.cache[key] = stops
        best = _search(fitter, base, effect, best.active[-1].settings)
    logger.debug("%s: %d law stops", effect.name, np.asarray(fitter.ctx.cache.get(key, [])).size)
    return best


class _Reactions(Effect):
    """The free reactions of an arm-friction candidate without its law: the null its law must beat.

    No columns; its reaction intervals are the candidate's (rests, the law's stops, reversals).
    """

    name = "reactions"
    summary = "the arm's torque free in the given intervals"

    def __init__(self, intervals: np.ndarray) -> None:
        self.intervals = intervals

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """No columns."""
        return Design(np.zeros((ctx.n, 2, 0)), None, (), np.zeros(0), np.zeros(0))

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """None."""
        return {}

    def reaction_intervals(self, ctx: EffectContext) -> np.ndarray:
        """The candidate's reaction intervals."""
        return self.intervals


def _beyond_reactions(fitter: Fitter, fit: FitResult, i: int, cfg: SelectionConfig) -> str | None:
    """Why the friction law of ``fit.active[i]`` is not supported beyond its free reactions, or None.

    A friction candidate's reactions (its rests, stops and reversals) are free torques, and
    they lower the held-out RSS by themselves wherever the model misses anything at those
    intervals: on a log with a cogging ripple and no friction, LuGre's rests took 86 % of the
    held-out RSS (seed 3 of ``bench/identify.py --table``, docs/identification.md, "The
    interval of each reversal"). The law is kept only if it passes the held-out F-test
    against the same model with its reactions and without its law. Both share one
    projection, so the test's degrees of freedom are the held-out samples the projected
    residual keeps (:meth:`.fit.Fitter.projected_samples`) less the law's parameters; the
    base parameters are fitted on the training segment. Call right after
    :func:`fit_effect`, while ``fitter.ctx.cache`` holds the candidate's stops.
    """
    effect = fit.active[i].effect
    react = effect.reaction_intervals(fitter.ctx)
    if react is None:
        return None
    others = [a for j, a in enumerate(fit.active) if j != i % len(fit.active)]
    null = fitter.fit([*others, Active(_Reactions(np.asarray(react)), {})])
    k = effect.n_params(fit.coeffs[i])
    f, p = _f_test(null.rss_holdout, fit.rss_holdout, k, max(fitter.projected_samples(fit) - k, 1.0))
    if p < cfg.alpha:
        return None
    return f"{effect.name}'s law adds nothing beyond its free reactions (F {f:.3g}, p {p:.2g})"


def _k(effect: Effect, fit: FitResult) -> int:
    return effect.n_params(fit.coeffs[-1])


def significance(fitter: Fitter, fit0: FitResult, fit1: FitResult, k: float) -> tuple[float, float, float]:
    """The held-out F-test of ``fit1`` against ``fit0`` with ``k`` added parameters.

    The independent samples that ``fit1``'s free rest reactions remove
    (:meth:`.fit.Fitter.reaction_dof`) beyond ``fit0``'s count as added parameters.

    Returns:
        ``(F, p_value, gain)``, ``gain`` the relative fall of the held-out RSS.
    """
    rss0, rss1 = fit0.rss_holdout, fit1.rss_holdout
    gain = (rss0 - rss1) / rss0 if rss0 > 0 else 0.0
    # free reactions of a friction effect's rest intervals are parameters of the held-out fit too
    nuisance0, nuisance1 = fitter.reaction_dof(fit0.active), fitter.reaction_dof(fit1.active)
    k = k + max(nuisance1 - nuisance0, 0.0)
    n_par = len(fit1.beta) + sum(a.effect.n_params(c) for a, c in zip(fit1.active, fit1.coeffs)) + nuisance1
    f, p = _f_test(rss0, rss1, k, max(n_effective(fitter) - n_par, 1.0))
    return f, p, float(gain)


def _f_test(rss0: float, rss1: float, k: float, dof: float) -> tuple[float, float]:
    """``(F, p_value)`` of the fall from ``rss0`` to ``rss1`` for ``k`` added parameters and ``dof`` left."""
    f = ((rss0 - rss1) / k) / (rss1 / dof) if rss1 > 0 else np.inf
    p = float(stats.f.sf(f, k, dof)) if np.isfinite(f) and f > 0 else (0.0 if f == np.inf else 1.0)
    return float(f), p


CONFIDENCE = 0.95  # [-] level of the coefficients' confidence region an effect must exclude zero from


def _includes_zero(fit: FitResult) -> str | None:
    """Why the last effect of ``fit`` is not supported: its coefficients' 95 % region contains zero, or None.

    For one coefficient that is ``|c| < 1.96 se``; for ``k`` coefficients the Wald
    statistic ``c^T Cov^-1 c`` below ``chi2_k(0.95)``.
    """
    k = fit.coeffs[-1].size
    if k == 0:
        return None
    w = fit.wald(len(fit.active) - 1)
    limit = float(stats.chi2.ppf(CONFIDENCE, k))
    if w < limit:
        return f"its {CONFIDENCE:.0%} confidence region includes zero (Wald {w:.3g} < {limit:.3g})"
    return None


PAIR_CANDIDATES = 3  # [-] the candidates of a round with the largest held-out F statistic tried in pairs


def _pair(
    fitter: Fitter, current: FitResult, steps: list[Step], pool: list[Effect], cfg: SelectionConfig
) -> tuple[Step, Step] | None:
    """Two effects that qualify together when no single one does, or None.

    Effects that act on the same rows can each look insignificant alone (a torque gain
    fitted without the encoder offset and the tilt that share its rows comes out biased
    and worse on held-out data) and be clearly significant together. Among the
    :data:`PAIR_CANDIDATES` plausible candidates of the round with the largest held-out
    F statistic, every pair is fitted jointly, and the largest with every other plausible
    one; the best pair by held-out RSS is returned if it passes the same F-test with both effects' parameters counted, the same gain
    threshold, and both effects' confidence regions exclude zero.
    """
    by_name = {e.name: e for e in pool}
    # ranked by the F statistic, not the raw gain: a friction effect's free rest reactions lower the
    # held-out RSS by themselves, and the F-test counts them (significance)
    top = sorted(
        (s for s in steps if s.rejected is None or "confidence" in s.rejected),
        key=lambda s: -s.f_stat if np.isfinite(s.f_stat) else -np.inf,
    )
    names = [s.name for s in top[:PAIR_CANDIDATES]]
    # the strongest also pairs with every other plausible candidate: a partner it needs can be weak alone
    rest = [s.name for s in top[PAIR_CANDIDATES:]]
    alone = {s.name: s.fit for s in steps}  # each effect fitted alone on the current model this round
    best: tuple[Step, Step] | None = None
    for i, a in enumerate(names):
        for b in names[i + 1 :] + (rest if i == 0 else []):
            ea, eb = by_name[a], by_name[b]
            if ea.arm_level and eb.arm_level:  # one friction law on the arm (_remaining)
                continue
            one = alone[a]
            two = fit_effect(fitter, one.active, eb)
            k = _k(ea, one) + _k(eb, two)
            f, p, gain = significance(fitter, current, two, k)
            why = ea.implausible(two.params[-2]) or eb.implausible(two.params[-1]) or _includes_zero(two)
            if why is None:
                sub = FitResult(**{**two.__dict__})
                sub.active, sub.coeffs, sub.coeff_cov = two.active[:-1], two.coeffs[:-1], two.coeff_cov[:-1]
                why = _includes_zero(sub)
            if why is None and p < cfg.alpha and gain >= cfg.min_gain:
                why = _beyond_reactions(fitter, two, -1, cfg) or _beyond_reactions(fitter, two, -2, cfg)
            logger.info("  pair %s + %s: gain %6.3f  F %8.3g  p %.2g %s", a, b, gain, f, p, why or "")
            if why is None and p < cfg.alpha and gain >= cfg.min_gain:
                if best is None or two.rss_holdout < best[1].fit.rss_holdout:
                    first = Step(a, one, float("nan"), float("nan"), float("nan"))
                    best = (first, Step(b, two, f, p, gain))
    return best


def _simplest_law(
    fitter: Fitter, best: Step, eligible: list[Step], pool: list[Effect], cfg: SelectionConfig
) -> Step:
    """The round's winner, or a simpler arm friction law that explains the held-out data as well.

    The arm has one friction law (:attr:`Effect.arm_level`): when the best eligible
    candidate is such a law and an eligible rival part of the arm's friction law
    (:meth:`Effect.arm_friction`) has fewer parameters (the viscous term's one and Coulomb's
    two levels against LuGre's levels and settings), the richer law is kept only if it is
    significantly better than the simpler one on the held-out data. Against the viscous
    term: the F-test of :func:`significance` of the richer fit against the simpler one,
    with the extra parameters and the extra free rest reactions counted. Against Coulomb,
    whose stops are free reactions too: the held-out RSS must fall by ``min_gain``. There
    the F-test cannot decide: the reactions of both laws leave it a few degrees of
    freedom (LuGre logs of seeds 3 and 4 of ``bench/identify.py --table``: held-out RSS
    74 % and 67 % below Coulomb's, p 0.0057 and 0.2). Otherwise the simpler law is taken
    (issue 12: no LuGre where Coulomb plus viscous explains the data as well).
    """
    by_name = {e.name: e for e in pool}
    effect = by_name[best.name]
    if not effect.arm_level:
        return best
    n_best = _k(effect, best.fit)

    def law(s: Step) -> bool:  # the candidate is (a part of) the arm's friction law
        return by_name[s.name].arm_friction(s.fit.params[-1]) is not None

    rivals = [s for s in eligible if s is not best and law(s) and _k(by_name[s.name], s.fit) < n_best]
    for simpler in sorted(rivals, key=lambda s: (_k(by_name[s.name], s.fit), s.fit.rss_holdout)):
        k = n_best - _k(by_name[simpler.name], simpler.fit)
        f, p, gain = significance(fitter, simpler.fit, best.fit, k)
        logger.info(
            "  %s against the simpler %s: gain %6.3f  F %8.3g  p %.2g", best.name, simpler.name, gain, f, p
        )
        if by_name[simpler.name].arm_level:
            # both laws have free reactions at their stops, which take nearly every independent
            # held-out sample (the F-test's dof fall to a few): the practical threshold decides
            if gain < cfg.min_gain:
                return simpler
        elif not p < cfg.alpha:
            return simpler
    return best


def _remaining(pool: list[Effect], current: FitResult) -> list[Effect]:
    """The candidates left once ``current``'s effects are in the model.

    Its own effects leave the pool, and so does every other effect of the arm friction's
    level (:attr:`Effect.arm_level`) once one is in: the arm has one friction law
    (:func:`.effects.base.arm_friction_law` refuses Coulomb and LuGre levels together).
    """
    names = {a.effect.name for a in current.active}
    level = any(a.effect.arm_level for a in current.active)
    return [e for e in pool if e.name not in names and not (level and e.arm_level)]


def select(fitter: Fitter, effects: list[Effect], config: SelectionConfig | None = None) -> Selection:
    """Greedy forward selection (see the module docstring)."""
    cfg = config or SelectionConfig()
    current = fitter.fit([])
    out = Selection(fit=current)
    pool = [e for e in effects if e.available(fitter.ctx)]
    while pool and len(current.active) < cfg.max_effects:
        steps: list[Step] = []
        for effect in pool:
            r = fit_effect(fitter, current.active, effect)
            f, p, gain = significance(fitter, current, r, _k(effect, r))
            why = effect.implausible(r.params[-1]) or _includes_zero(r)
            if why is None and p < cfg.alpha and gain >= cfg.min_gain:
                why = _beyond_reactions(fitter, r, -1, cfg)
            steps.append(Step(effect.name, r, f, p, gain, why))
        out.rounds.append(steps)
        eligible = [
            s for s in steps if s.rejected is None and s.p_value < cfg.alpha and s.gain >= cfg.min_gain
        ]
        for s in steps:
            logger.info(
                "  %-17s gain %6.3f  F %8.3g  p %.2g %s",
                s.name,
                s.gain,
                s.f_stat,
                s.p_value,
                s.rejected or "",
            )
        if not eligible:
            pair = _pair(fitter, current, steps, pool, cfg)
            if pair is None:
                break
            first, second = pair
            out.rounds.append([second])
            out.improvements.append(current.combined_holdout() - first.fit.combined_holdout())
            out.improvements.append(first.fit.combined_holdout() - second.fit.combined_holdout())
            current = second.fit
            pool = _remaining(pool, current)
            logger.info("added the pair %s + %s", first.name, second.name)
            continue
        best = _simplest_law(fitter, min(eligible, key=lambda s: s.fit.rss_holdout), eligible, pool, cfg)
        out.improvements.append(current.combined_holdout() - best.fit.combined_holdout())
        current = best.fit
        pool = _remaining(pool, current)
        logger.info("added %s: %s", best.name, best.fit.params[-1])
    # one round of joint refinement of the nonlinear settings
    for i, a in enumerate(list(current.active)):
        if len(a.effect.candidates(fitter.ctx)) > 1:
            others = [b for j, b in enumerate(current.active) if j != i]
            key = LAW_STOPS + a.effect.name
            kept = fitter.ctx.cache.get(key)
            r = fit_effect(fitter, others, a.effect)
            if r.rss_train < current.rss_train:
                order = [*others[:i], r.active[-1], *others[i:]]
                current = fitter.fit(order)
            elif kept is None:  # the current fit's reaction intervals
                fitter.ctx.cache.pop(key, None)
            else:
                fitter.ctx.cache[key] = kept
    out.fit = current
    return out
