"""The interface of an effect: its torque model, parameters, regressor and simulation component.

An effect adds generalised torques ``e(t) = (e_arm, e_pend)`` [N m] to the rigid-body
balance, or changes what is measured (an encoder offset) or the gravity direction
(a tilted base). For the regression (:mod:`furuta_pin.identify.regression`) it
provides, for given *nonlinear* settings (a delay, a time constant, a Stribeck
velocity...), a :class:`Design`: the interval means of its torque per unit of each
*linear* coefficient, plus a fixed part,

    e_k = offset_k + columns_k @ coeffs,

so that the joint fit stays a linear least-squares problem; the nonlinear settings
are searched over :meth:`Effect.candidates` and refined by :meth:`Effect.refine`.
For the simulations it names the plant component it becomes (:meth:`Effect.component`,
or :meth:`Effect.arm_friction` for the arm's one friction law), and its columns are that
component's law evaluated per unit coefficient: one law, one implementation, in
:mod:`furuta_pin.plant` (docs/identification_loop.md). :func:`compose_components` is the
one composition used by the replays, the synthetic logs and ``sim --model``.

Adding an effect is one file in this package that defines a subclass of
:class:`Effect` and an instance ``EFFECT``; :mod:`furuta_pin.identify.effects`
finds it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.model.friction import CoulombViscous, LuGreParams

if TYPE_CHECKING:
    from furuta_pin.description.rig import Rig
    from furuta_pin.identify.base_params import BaseParameters
    from furuta_pin.identify.momentum import MomentumRegressor
    from furuta_pin.identify.regression import Prepared
    from furuta_pin.model.dynamics import FurutaModel
    from furuta_pin.sim.simulator import PlantComponent

__all__ = ["Design", "Effect", "EffectContext", "SimContext", "Tie", "arm_friction_law", "compose_components"]

Settings = dict[str, float]


@dataclass
class EffectContext:
    """What an effect may look at to build its regressor.

    Attributes:
        prepared: the smoothed states and interval data of the log.
        bp: the base parameters.
        regressor: the momentum regressors.
        model: the nominal model.
        rig: the nominal rig, if known (motor constants).
        phi_b: interval regressor of the base parameters, (n, 2, nb).
        cache: scratch space shared by effects (e.g. tilted-gravity columns).
    """

    prepared: Prepared
    bp: BaseParameters
    regressor: MomentumRegressor
    model: FurutaModel
    rig: Rig | None
    phi_b: np.ndarray
    cache: dict[str, object] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of hold intervals."""
        return self.prepared.n

    def arm(self, x: np.ndarray) -> np.ndarray:
        """An arm-only interval torque column (n,) -> (n, 2)."""
        out = np.zeros((x.shape[0], 2))
        out[:, 0] = x
        return out


@dataclass
class SimContext:
    """What a simulation component may need.

    Attributes:
        model: the model being simulated (fitted parameters).
        tau: the logged command per sample, (N,) [N m].
        ts: sample period [s].
        start: the sample index where the current window starts.
        logged: ``tau`` is a logged command the run replays; False in a closed loop (no
            command before the run, ``tau`` unused).
    """

    model: FurutaModel
    tau: np.ndarray
    ts: float
    start: int = 0
    logged: bool = True


@dataclass
class Design:
    """An effect's regressor for fixed nonlinear settings.

    Attributes:
        columns: interval torque per unit coefficient, (n, 2, k) [N m per unit].
        offset: the fixed part of the interval torque, (n, 2) [N m], or None.
        names: the coefficient names, length k.
        lower: lower bounds of the coefficients, (k,).
        upper: upper bounds, (k,).
    """

    columns: np.ndarray
    offset: np.ndarray | None
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def linear(
        cls, columns: list[np.ndarray], names: tuple[str, ...], lower: Iterable[float] | None = None
    ) -> Design:
        """A design without fixed part; default bounds unbounded."""
        cols = np.stack(columns, axis=2) if columns else np.zeros((0, 2, 0))
        k = len(names)
        lo = np.full(k, -np.inf) if lower is None else np.asarray(list(lower), dtype=float)
        return cls(columns=cols, offset=None, names=names, lower=lo, upper=np.full(k, np.inf))


@dataclass(frozen=True)
class Tie:
    """Coefficients of an effect that a model must share: ``c = c_free[share]``.

    Attributes:
        share: for each of the effect's ``k`` coefficients, the index of the free coefficient
            it equals, (k,) of ``0..k' - 1``, each index used.
        combination: the structurally unidentifiable combination, for the report.
        resolution: how the fit resolves it, for the report.
    """

    share: tuple[int, ...]
    combination: str
    resolution: str

    def __post_init__(self) -> None:
        used = set(self.share)
        if not self.share or used != set(range(len(used))):
            raise ValueError(f"Tie field 'share' must use each of 0..k'-1, got {self.share!r}")

    def matrix(self) -> np.ndarray:
        """The (k, k') 0/1 matrix ``T`` with ``c = T c_free``."""
        out = np.zeros((len(self.share), max(self.share) + 1))
        out[np.arange(len(self.share)), self.share] = 1.0
        return out


class Effect(ABC):
    """A physical effect the rigid-body model may lack.

    Class attributes:
        name: the machine name used in reports.
        summary: one line: the torque or measurement model.
        requires: log columns the effect needs (e.g. ``("voltage",)``).
        anchors_scale: the effect is a torque gain; the fit then holds the inertia scale.
        n_nonlinear: number of nonlinear settings (counted as parameters in the F-test).
        arm_level: the effect gives the arm friction's Coulomb or static level; the arm has one
            friction law (:func:`arm_friction_law`), so a model holds at most one such effect.
        constant_arm: one of the effect's columns is a constant arm torque (the spring's
            ``k theta_rest``); see :meth:`tie`.
    """

    name: ClassVar[str] = "effect"
    summary: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ()
    anchors_scale: ClassVar[bool] = False
    n_nonlinear: ClassVar[int] = 0
    arm_level: ClassVar[bool] = False  # the arm friction's static level: at most one such effect
    # one of its columns is a constant arm torque (a spring's k theta_rest)
    constant_arm: ClassVar[bool] = False

    def available(self, ctx: EffectContext) -> bool:
        """Whether the log has what the effect needs."""
        return all(getattr(ctx.prepared.log, col) is not None for col in self.requires)

    def candidates(self, ctx: EffectContext) -> list[Settings]:
        """Nonlinear settings to try; ``[{}]`` for a linear effect."""
        return [{}]

    def refine(self, ctx: EffectContext, settings: Settings, cost: object) -> Settings:
        """Locally improve the nonlinear settings; ``cost(settings) -> training RSS``."""
        return settings

    @abstractmethod
    def design(self, ctx: EffectContext, settings: Settings) -> Design:
        """The regressor for the nonlinear ``settings``."""

    @abstractmethod
    def params(self, coeffs: np.ndarray, settings: Settings) -> dict[str, float]:
        """Physical parameters from the fitted coefficients and settings."""

    def derived_params(self, params: dict[str, float], ctx: EffectContext) -> dict[str, float]:
        """Parameters of the report that follow from ``params`` and the log or rig (none by default)."""
        return {}

    def n_params(self, coeffs: np.ndarray) -> int:
        """Parameters counted by the F-test: the linear coefficients and the nonlinear settings."""
        return int(coeffs.size) + int(self.n_nonlinear)

    def tie(self, others: Sequence[Effect]) -> Tie | None:
        """The coefficients this effect shares in a model with ``others``, or None (all free).

        Where the model cannot tell a direction of this effect's coefficients from another
        effect's (a structural identifiability, not the log's), the fit ties them by the
        returned :class:`Tie`, and the report names it (:attr:`Tie.combination`).
        """
        return None

    def reaction_intervals(self, ctx: EffectContext) -> np.ndarray | None:
        """Intervals where this effect's arm torque is a reaction (static friction), or None.

        There the arm's torque is the one that holds the arm still, and the arm balance
        carries no information about the effect (:meth:`furuta_pin.identify.fit.Fitter._rows`).
        """
        return None

    def static_band(self, params: dict[str, float]) -> tuple[float, float] | None:
        """The breakaway levels ``(pushed +, pushed -)`` [N m] of this effect's arm law at rest, or None.

        An arm whose rate reaches zero sticks while the torque that would move it lies inside
        this band (:func:`law_stops`). From the effect's own :meth:`arm_friction` fields: the
        Coulomb levels, or LuGre's ``tau_s``; None for a law without a static level.
        """
        fields = self.arm_friction(params)
        if fields is None:
            return None
        law = arm_friction_law([fields])
        if isinstance(law, LuGreParams):
            ts = law.tau_s
            return (float(ts[0]), float(ts[1])) if isinstance(ts, tuple) else (float(ts), float(ts))
        if law is None or law.breakaway(1.0) == law.breakaway(-1.0) == 0.0:
            return None
        return law.breakaway(1.0), law.breakaway(-1.0)

    def implausible(self, params: dict[str, float]) -> str | None:
        """A reason why the parameters are not physical, or None."""
        return None

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """A signature for plots, per interval (n,): what the residual is plotted against."""
        return ctx.prepared.interval_mean(ctx.prepared.v[:, 0])

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent | None:
        """The plant component that adds this effect in simulation (None if it is not a torque).

        An arm-friction effect returns None here and gives :meth:`arm_friction` instead.
        """
        return None

    def arm_friction(self, params: dict[str, float]) -> dict[str, object] | None:
        """This effect's fields of the arm's one friction law, or None (see :func:`compose_components`).

        Keys: ``tau_c`` ((+, -) Coulomb levels), ``sigma2`` (viscous), ``lugre`` (the LuGre
        parameters but ``sigma2``).
        """
        return None

    def measurement_offset(self, params: dict[str, float]) -> np.ndarray:
        """What is added to the true angles by the measurement, (2,) [rad]."""
        return np.zeros(2)

    def gravity_tilt(self, params: dict[str, float]) -> tuple[float, float] | None:
        """Base-frame ``(x, y)`` components of the unit gravity direction, or None."""
        return None


STICK_RUN = 8  # [samples] a run of at least this many identical raw arm readings may hold a rest (< 1 count / 8 samples)
STICK_MARGIN = 2  # [samples] run ends excluded from the rest: the arm may still creep within the count there
STICK_DILATION = 3  # [intervals] the stop and breakaway transitions around a rest
STOP_WINDOW = 2  # [intervals] how far the smoothed rate's zero may lie from the true one (law_stops)


def _run_position(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each sample: its distance to the nearer end of its run of identical values, and the run's length."""
    n = x.size
    change = np.flatnonzero(x[1:] != x[:-1]) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [n]))  # exclusive
    length = ends - starts
    run = np.repeat(np.arange(starts.size), length)
    k = np.arange(n)
    dist = np.minimum(k - starts[run], ends[run] - 1 - k)
    return dist, length[run]


def rest_samples(prep: Prepared) -> np.ndarray:
    """Samples where the arm is taken to be at rest.

    A sample inside a run of at least :data:`STICK_RUN` identical raw arm readings and at
    least :data:`STICK_MARGIN` samples from the run's ends: a creeping or reversing arm
    also leaves short runs, and it moves within the count near their ends.
    """
    dist, length = _run_position(np.asarray(prep.log.theta_arm))
    return np.flatnonzero((length >= STICK_RUN) & (dist >= STICK_MARGIN))


def _dilate(intervals: np.ndarray, n: int) -> np.ndarray:
    """The intervals of ``intervals`` widened by :data:`STICK_DILATION` on each side, (k,) of ``0..n-1``."""
    touch = np.zeros(n, dtype=bool)
    touch[intervals] = True
    if STICK_DILATION:
        width = 2 * STICK_DILATION + 1
        touch = np.convolve(touch.astype(float), np.ones(width), mode="same") > 0.5
    return np.flatnonzero(touch)


def stuck_intervals(prep: Prepared) -> np.ndarray:
    """Intervals where the arm's friction is the reaction (static friction is set-valued).

    Those touching a rest sample (:func:`rest_samples`), widened by :data:`STICK_DILATION`
    intervals on each side to cover the stop and the breakaway, where the rate from
    quantised angles is least sure.
    """
    n = prep.n
    rest = np.zeros(n + 1, dtype=bool)
    rest[rest_samples(prep)] = True
    return _dilate(np.flatnonzero(rest[1:] | rest[:-1]), n)


def holding_drive(ctx: EffectContext, beta: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Per interval, the arm torque that would set the arm moving if its friction held it at rest, (n,) [N m].

    With the arm held (``dtheta_arm = ddtheta_arm = 0``) the pendulum still moves freely:
    its row of ``M(q) a + C(q, v) v + g(q) = tau + e`` (Acosta (2.20), the base parameters
    ``beta``) gives ``ddtheta_pend = (e_pend - bias_pend) / M22``, and the arm's row the
    torque ``h = M12 ddtheta_pend + bias_arm`` that holding it takes. The drive is
    ``tau + e_arm - h``: the friction must supply ``-drive`` to hold the arm. ``other``: the
    interval torques ``e`` (n, 2) of every effect but the arm's friction; the angles and
    the pendulum's rate are the interval means of the smoothed ones.
    """
    prep = ctx.prepared
    q = prep.interval_mean(prep.q)
    v = prep.interval_mean(prep.v)
    v[:, 0] = 0.0
    idx = ctx.bp.index
    M = ctx.regressor.mass(q)[..., idx] @ beta  # (n, 2, 2)
    h = ctx.regressor.bias(q, v)[..., idx] @ beta  # (n, 2)
    a_pend = (other[:, 1] - h[:, 1]) / M[:, 1, 1]
    out: np.ndarray = prep.tau + other[:, 0] - (M[:, 0, 1] * a_pend + h[:, 0])
    return out


def law_stops(prep: Prepared, drive: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """Intervals where a set-valued arm friction with breakaway levels ``band`` holds the arm: an event rule.

    The arm's rate reaches zero where the smoothed rate (``v_slow``) changes sign; there the
    law sticks iff the drive (:func:`holding_drive`) lies inside ``[-band[1], band[0]]``, and
    stays stuck until the drive leaves it or the arm's reading changes: a held arm keeps its
    count, so a stop the reading contradicts ends there (without this, a candidate whose band
    exceeds the drive everywhere would "stop" the whole log and its free reactions would absorb
    every arm row). A reversal whose drive is outside the band turns without stopping. Inside the reading's rests (:func:`stuck_intervals`) the arm is held by
    assumption and the torque there is the free reaction, so a stop runs through them whatever
    the drive: the stops depend on the command only outside the rests, and any torque inside
    them leaves the whole reaction set, and so the fit, unchanged
    (``tests/test_identify_effects.py::test_rest_reaction_is_free``). Returns the stuck
    intervals widened by :data:`STICK_DILATION`.
    """
    v = prep.interval_mean(prep.v_slow[:, 0])
    n = v.size
    held = np.zeros(n, dtype=bool)
    held[stuck_intervals(prep)] = True
    reading = np.asarray(prep.log.theta_arm)
    still = reading[1 : n + 1] == reading[:n]
    inside = ((drive <= band[0]) & (drive >= -band[1]) & still) | held
    stuck = np.zeros(n, dtype=bool)
    s = np.sign(v)
    for k in np.flatnonzero(s[1:] * s[:-1] < 0) + 1:
        lo, hi = max(int(k) - STOP_WINDOW, 0), min(int(k) + STOP_WINDOW + 1, n)
        first = np.flatnonzero(inside[lo:hi])
        if first.size == 0:
            continue
        j = lo + int(first[0])
        while j < n and inside[j] and not stuck[j]:
            stuck[j] = True
            j += 1
    return _dilate(np.flatnonzero(stuck), n)


def reversal_intervals(prep: Prepared) -> np.ndarray:
    """The intervals in which the arm's smoothed rate changes sign: where a Coulomb law flips, (k,) of ``0..n-1``.

    Inside such an interval the sliding torque ``-tau_c sgn(v)`` changes sign at an instant
    the measurement does not fix: the zero of the rate of the dequantised, smoothed angles
    (``prep.v``) lies 1.6 to 2.2 ms from the plant's true reversal in the median on the
    Coulomb logs of seeds 0, 2 and 5 (late by 1.9 to 2.5 ms on average: the smoother is
    symmetric and the turn is not, friction changes the acceleration there), a large share
    of the 5 ms interval. The interval's mean friction is therefore any value in the band,
    a reaction like a stop's (docs/identification.md, "The interval of each reversal").
    Not widened: the zero's error is below one interval.
    """
    v = prep.v[:, 0]
    flips: np.ndarray = np.flatnonzero(v[1:] * v[:-1] < 0.0)  # interval k holds samples k and k + 1
    return flips


LAW_STOPS = "law_stops:"  # key prefix in EffectContext.cache: the stops an arm law predicts, per effect name


def reaction_set(ctx: EffectContext, name: str) -> np.ndarray:
    """The reaction intervals of arm-friction effect ``name``: the reading's rests and its law's stops.

    :func:`stuck_intervals` united with the stops its fitted law predicts
    (:func:`law_stops`, stored in ``ctx.cache`` by the selection's fixed point,
    :func:`furuta_pin.identify.select.fit_effect`).
    """
    rests = stuck_intervals(ctx.prepared)
    stops = ctx.cache.get(LAW_STOPS + name)
    if stops is None:
        return rests
    return np.union1d(rests, np.asarray(stops))


def arm_friction_law(fields: list[dict[str, object]]) -> CoulombViscous | LuGreParams | None:
    """The arm's one friction law from the effects' :meth:`Effect.arm_friction` fields.

    Viscous and Coulomb fields make one :class:`~furuta_pin.model.friction.CoulombViscous`
    ``tau_c sgn(v) + sigma2 v`` (set-valued at rest); LuGre fields one
    :class:`~furuta_pin.model.friction.LuGreParams` with the viscous ``sigma2``.

    Raises:
        DataError: both Coulomb and LuGre levels are given (two models of one level).
    """
    merged: dict[str, object] = {}
    for f in fields:
        for key, value in f.items():
            if key in merged:
                raise DataError(f"two effects give the arm friction's {key!r}; a model has one")
            merged[key] = value
    if not merged:
        return None
    sigma2 = float(merged.get("sigma2", 0.0))  # type: ignore[arg-type]  # a float from the effect
    if "lugre" in merged:
        if "tau_c" in merged:
            raise DataError("coulomb_arm and lugre_arm both give the arm's Coulomb level; a model has one")
        return LuGreParams(sigma2=sigma2, **merged["lugre"])  # type: ignore[arg-type]  # the effect's fields
    return CoulombViscous(tau_c=merged.get("tau_c", 0.0), sigma2=sigma2)  # type: ignore[arg-type]  # a Pair


def compose_components(
    effects: list[tuple[Effect, dict[str, float]]], sim: SimContext
) -> list[PlantComponent]:
    """The plant components of a model's effects: one per torque effect, one arm friction for all.

    The arm-friction effects (viscous, Coulomb, LuGre) become one
    :class:`~furuta_pin.plant.friction.ArmFriction` of :func:`arm_friction_law` (the
    simulator's set-valued friction, an implicit component), or, for a viscous arm alone,
    the explicit :class:`~furuta_pin.plant.viscous.ArmViscous` of the same law; every other
    effect gives its :meth:`Effect.component`. This is the one composition that the
    identification's replays, the synthetic logs and ``sim --model`` use.
    """
    from furuta_pin.plant.friction import ArmFriction
    from furuta_pin.plant.viscous import ArmViscous

    comps: list[PlantComponent] = []
    fields = []
    command_is_torque = True
    for eff, params in effects:
        f = eff.arm_friction(params)
        if f is not None:
            fields.append(f)
            continue
        c = eff.component(params, sim)
        if c is not None:
            comps.append(c)
            command_is_torque = command_is_torque and not c.is_actuator
    law = arm_friction_law(fields)
    if isinstance(law, CoulombViscous) and law.tau_c == (0.0, 0.0):
        comps.append(ArmViscous(law))
    elif law is not None:
        # with an actuator the command is not the arm torque: no feed-through of a command jump
        comps.append(ArmFriction(sim.model, law, command_is_torque=command_is_torque))
    return comps
