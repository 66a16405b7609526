"""Controllers by name, for ``python -m furuta_pin.sim --controller NAME`` and ``--list``.

Each entry is a factory ``(model, scales) -> Controller`` and a one-line description.
Every factory builds from any :class:`~furuta_pin.model.dynamics.FurutaModel`, a URDF with
no rig included: the gains that depend on the rig come from the model (its mass matrix and
potential energy at known angles, :class:`~furuta_pin.controllers.scales.RigScales`, and its
linearisation) and from the run (its sample period and torque limit), never from a preset's
fields. The textbook's printed gains stay available by name (``textbook_fig15_8``,
``textbook_experiment``, ``textbook_window``, ``table_15_3a``) where they reproduce chapter 15.

The default, ``auto``, is the one the run builds for every rig (docs/simulation.md, "What the
run decides"): the Astrom-Furuta energy swing-up in the rig's units, a DLQR designed at the
run's sample period with Bryson's weights, and the catch region of that DLQR's sampled closed
loop (:func:`~furuta_pin.controllers.supervisor.lyapunov_region`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TypeVar

import numpy as np

from furuta_pin.controllers.acceleration_lqr import AccelerationDLQR, acceleration_linearisation
from furuta_pin.controllers.base import Controller, StateFeedback
from furuta_pin.controllers.io_linearising import IOLinearising
from furuta_pin.controllers.lqr import LQR, bryson_weights, rig_dlqr
from furuta_pin.controllers.scales import RigScales
from furuta_pin.controllers.smooth import SmoothController
from furuta_pin.controllers.supervisor import (
    DEFAULT_REGION,
    CatchRegion,
    LyapunovRegion,
    Supervisor,
    lyapunov_region,
)
from furuta_pin.controllers.swingup_astrom import AstromFurutaSwingUp
from furuta_pin.controllers.swingup_speed_gradient import SpeedGradientSwingUp
from furuta_pin.controllers.swingup_textbook import TextbookGains, TextbookSwingUp
from furuta_pin.description.rig import DEFAULT_RIG
from furuta_pin.errors import ControllerError
from furuta_pin.model.declared import declared
from furuta_pin.model.dynamics import FurutaModel

__all__ = [
    "ASTROM_GAINS",
    "AUTO_FALLBACK",
    "DEFAULT_CONTROLLER",
    "DEFAULT_TEXTBOOK_GAINS",
    "REGISTRY",
    "SMOOTH_FACTORS",
    "SPEED_GRADIENT_GAINS",
    "TABLE_15_3A",
    "TEXTBOOK_SETTINGS",
    "ControllerEntry",
    "auto_controller",
    "auto_region",
    "controller_names",
    "default_lqr",
    "make_controller",
    "table_15_3a",
]

#: The default run's controller, built for the rig (docs/simulation.md, "What the run decides").
DEFAULT_CONTROLLER = "auto"

T = TypeVar("T")

#: Table 15.3a in the package order (k1, k3, k2, k4) of the textbook's (k1, k2, k3, k4); tau = -K z.
TABLE_15_3A = np.array([-0.0118, -0.2742, -0.0118, -0.0298])

#: (15.10) gains of the default scenario: K_E = 480, k_w = 1, k_d = 1.5, k_th = 2, output factor 4
#: (the Fig. 15.8 gains swing up too slowly at Ts = 10 ms; see docs/simulation.md).
DEFAULT_TEXTBOOK_GAINS = TextbookGains(kE=480.0, kw=1.0, kd=1.5, kth=2.0, output_factor=4.0)

#: Fall back to swing-up when the pendulum is this far from the caught upright [rad].
DEFAULT_FALLBACK = 0.6


@dataclass(frozen=True)
class ControllerEntry:
    """A named controller factory."""

    factory: Callable[[FurutaModel, RigScales], Controller]
    description: str


def _weight_moment(model: FurutaModel) -> float:
    """``m1 g l1`` [N m], half the potential-energy drop from upright to hanging."""
    return float(-model.potential_energy(np.array([0.0, math.pi])) / 2.0)


def default_lqr(model: FurutaModel) -> LQR:
    """LQR on the model's linearisation, ``Q = diag(1, 10, 0.1, 0.1)``, ``R = 1 / (m1 g l1)^2``."""
    return LQR.from_model(model, np.diag([1.0, 10.0, 0.1, 0.1]), 1.0 / _weight_moment(model) ** 2)


def table_15_3a(model: FurutaModel) -> Controller:
    """The textbook's Table 15.3a gains on its own rig; the default LQR on any other rig."""
    if model.rig is not None and model.rig.name == "hernandez_guzman":
        return StateFeedback(TABLE_15_3A, name="table_15_3a")
    return default_lqr(model)


def _textbook_law(model: FurutaModel, gains: TextbookGains, u_max: float = math.inf) -> TextbookSwingUp:
    """(15.10) as printed on a rig's (15.9) parameters, or from Pinocchio's E, F, det M on a URDF."""
    if model.rig is None:
        return TextbookSwingUp.from_model(model, gains, form="model", u_max=u_max)
    return TextbookSwingUp.from_model(model, gains, form="printed", u_max=u_max)


def _textbook(
    gains: TextbookGains, catch: str | CatchRegion, fallback: float | None, name: str
) -> Callable[[FurutaModel, RigScales], Controller]:
    def make(model: FurutaModel, scales: RigScales) -> Controller:
        sw = _textbook_law(model, gains)
        return Supervisor(sw, table_15_3a(model), catch=catch, fallback=fallback, name=name)  # type: ignore[arg-type]

    return make


def _supervised(
    swing: Callable[[FurutaModel, RigScales], Controller], name: str
) -> Callable[[FurutaModel, RigScales], Controller]:
    def make(model: FurutaModel, scales: RigScales) -> Controller:
        return Supervisor(
            swing(model, scales),
            default_lqr(model),
            catch=DEFAULT_REGION,
            fallback=DEFAULT_FALLBACK,
            name=name,
        )

    return make


#: Fall back to swing-up when the pendulum is this many catch-region half-widths (in angle)
#: from the caught upright (at least :data:`DEFAULT_FALLBACK`).
AUTO_FALLBACK = 3.0


#: The swing-up's pass over the upright at this fraction of the catch region's largest rate there.
AUTO_RATE_FRACTION = 0.7

#: The swing-up's energy target at most this fraction of the region's largest energy (arm at rest).
AUTO_PASS_FRACTION = 0.5

#: The range of the swing-up's energy target E_0 [m1 g l1].
AUTO_MARGIN_RANGE: tuple[float, float] = (0.0, 0.2)


def auto_region(model: FurutaModel, scales: RigScales, stabiliser: LQR | AccelerationDLQR) -> LyapunovRegion:
    """The catch region of the stabiliser's sampled closed loop at ``scales.ts`` under the torque limit."""
    if isinstance(stabiliser, AccelerationDLQR):
        Q, R = acceleration_weights(scales)
        W = Q + R * np.outer(stabiliser.K, stabiliser.K)
        return lyapunov_region(
            model,
            stabiliser.K,
            scales.ts,
            scales.torque_limit,
            weight=W,
            linear=acceleration_linearisation(model),
            law=lambda x: stabiliser(0.0, x),
            settle=_settle(stabiliser, scales),
        )
    Q, R = bryson_weights(scales)
    W = Q + R * np.outer(stabiliser.K, stabiliser.K)
    return lyapunov_region(model, stabiliser.K, scales.ts, scales.torque_limit, weight=W)


#: The horizon of the catch region's sampled region-of-attraction estimate [natural periods].
AUTO_SETTLE_PERIODS = 3.0


def _settle(stabiliser: AccelerationDLQR, scales: RigScales) -> tuple[np.ndarray, float]:
    """The stabiliser's gain and the horizon of the region's growth [s]."""
    return stabiliser.K, AUTO_SETTLE_PERIODS * scales.period


def acceleration_weights(scales: RigScales) -> tuple[np.ndarray, float]:
    """Bryson's weights on the arm acceleration: the excursions of :func:`bryson_weights`, ``a_max = g / L0``.

    ``g / L0`` is the arm acceleration that accelerates the pendulum's pivot at ``g``, the
    acceleration counterpart of the natural torque.
    """
    Q, _ = bryson_weights(scales)
    return Q, (scales.arm_length / scales.g) ** 2


def auto_stabiliser(model: FurutaModel, scales: RigScales) -> AccelerationDLQR:
    """The default run's stabiliser: :class:`AccelerationDLQR` at ``scales.ts`` with :func:`acceleration_weights`."""
    Q, R = acceleration_weights(scales)
    return AccelerationDLQR.design(model, Q, R, scales.ts, name="acc_dlqr")


def auto_controller(model: FurutaModel, scales: RigScales) -> Supervisor:
    """The default run's controller for any rig (see the module docstring).

    The swing-up's energy target ``E_0`` is the smaller of a fraction :data:`AUTO_PASS_FRACTION` of
    the largest pendulum energy inside the catch region (arm at rest;
    :meth:`LyapunovRegion.energy_band`), so that the pendulum's orbit at ``E_0`` runs through the
    region near the upright, and the energy of a pass over the upright at
    :data:`AUTO_RATE_FRACTION` of the region's largest rate there, ``M22 (0.7 de_max)^2 / 2``; at
    most 0.2 ``m1 g l1``. The first decides on a rig whose pendulum outweighs its arm: its region
    is a thin slab along the pendulum's stable manifold, ``~1e-3 m1 g l1`` wide in energy.
    """
    stabiliser = auto_stabiliser(model, scales)
    region = auto_region(model, scales, stabiliser)
    _, e_high = region.energy_band(scales.mgl, scales.m22)
    e_pass = 0.5 * scales.m22 * (AUTO_RATE_FRACTION * region.rate_at_upright()) ** 2
    e_target = min(AUTO_PASS_FRACTION * e_high, e_pass) / scales.mgl
    e_margin = min(AUTO_MARGIN_RANGE[1], max(AUTO_MARGIN_RANGE[0], e_target))
    swing = AstromFurutaSwingUp.scaled(model, scales, e_margin=e_margin)
    fallback = max(DEFAULT_FALLBACK, AUTO_FALLBACK * region.half_widths()[0])
    return Supervisor(swing, stabiliser, catch=region, fallback=fallback, name="auto", arm_reference="catch")


#: Astrom-Furuta gains of the ``astrom`` entry: k = 60 rad/s^2, a_max = 30 rad/s^2, the energy
#: target E_0 = 0.1 m1 g l1 and the arm PD (3 1/s^2, 3 1/s); without the two extensions it does not
#: catch (docs/simulation.md).
ASTROM_GAINS: Mapping[str, float] = MappingProxyType(
    {"k": 60.0, "a_max": 30.0, "e_margin": 0.1, "kp_arm": 3.0, "kd_arm": 3.0}
)


#: The rigs the ``astrom`` entry's :data:`ASTROM_GAINS` were measured on (docs/simulation.md).
ASTROM_RIGS: tuple[str, ...] = ("hernandez_guzman", "acosta")


def _astrom(model: FurutaModel, scales: RigScales) -> AstromFurutaSwingUp:
    """The ``astrom`` entry's swing-up: the classical law with :data:`ASTROM_GAINS`."""
    g = ASTROM_GAINS
    return AstromFurutaSwingUp(
        model, k=g["k"], a_max=g["a_max"], e_margin=g["e_margin"], kp_arm=g["kp_arm"], kd_arm=g["kd_arm"]
    )


def pass_margin(scales: RigScales, window: CatchRegion) -> float:
    """The energy [m1 g l1] of a pass over the upright at :data:`AUTO_RATE_FRACTION` of the window's rate."""
    return 0.5 * (AUTO_RATE_FRACTION * window.rate / scales.w0) ** 2


def _astrom_carried(model: FurutaModel, scales: RigScales, window: CatchRegion) -> AstromFurutaSwingUp:
    """The classical law with :data:`ASTROM_GAINS` carried from the textbook rig in this rig's units.

    ``a_max`` in units of ``g / L0`` (the pivot's acceleration), at most 80 % of what
    :func:`swing_limit` gives the arm's effective inertia (hanging) and clipped state by state to
    that limit; ``k`` in ``a_max``; the arm PD in ``w0^2`` and ``w0``; the same ``E_0`` in ``m1 g l1``,
    at most :func:`pass_margin` of the handover window (else the pass is too fast to be caught).
    """
    g, ref = ASTROM_GAINS, _textbook_reference()
    limit = swing_limit(scales)
    a_max = g["a_max"] * ref.arm_length / ref.g * scales.g / scales.arm_length
    a_max = min(a_max, 0.8 * limit / scales.arm_inertia_down)
    rw = scales.w0 / ref.w0
    return AstromFurutaSwingUp(
        model,
        k=g["k"] / g["a_max"] * a_max,
        a_max=a_max,
        e_margin=min(g["e_margin"], pass_margin(scales, window)),
        kp_arm=g["kp_arm"] * rw**2,
        kd_arm=g["kd_arm"] * rw,
        torque_limit=limit,
    )


def _carried(
    swing: Callable[[FurutaModel, RigScales, CatchRegion], Controller], name: str
) -> Callable[[FurutaModel, RigScales], Controller]:
    """A swing-up carried to a rig in its units, handed over to :func:`handover`.

    Below the headroom the gains were tuned under (:func:`reference_headroom`) the law is built
    and its run refused (:class:`RefusedSupervisor`).
    """

    def make(model: FurutaModel, scales: RigScales) -> Controller:
        stabiliser, window = handover(model, scales)
        parts = (swing(model, scales, window), stabiliser)
        settings = dict(catch=window, fallback=max(DEFAULT_FALLBACK, 2.0 * window.angle), name=name)
        refusal = headroom_refusal(name, model, scales, reference_headroom(), TUNED_HEADROOM)
        if refusal is None:
            return Supervisor(*parts, **settings, arm_reference="catch")  # type: ignore[arg-type]
        return RefusedSupervisor(*parts, **settings, arm_reference="catch", refusal=refusal)

    return make


def _astrom_entry(model: FurutaModel, scales: RigScales) -> Controller:
    if model.rig is not None and model.rig.name in ASTROM_RIGS:
        return _supervised(_astrom, "astrom")(model, scales)
    return _carried(_astrom_carried, "astrom")(model, scales)


def _speed_gradient_law(
    model: FurutaModel, scales: RigScales, window: CatchRegion | None = None
) -> SpeedGradientSwingUp:
    """(3.1) with the rig's :data:`SPEED_GRADIENT_GAINS`; else the textbook rig's under :func:`swing_limit`.

    Carried, its ``E_0`` is at most :func:`pass_margin` of the handover ``window``.
    """
    gains = dict(_for_rig(SPEED_GRADIENT_GAINS, model), rate_lag=scales.ts / 2.0)  # backward-difference rates
    if window is None:
        return SpeedGradientSwingUp.scaled(model, **gains)
    gains["e_margin"] = min(gains["e_margin"], pass_margin(scales, window))
    return SpeedGradientSwingUp.scaled(model, **gains, u_max=swing_limit(scales))


def _speed_gradient_entry(model: FurutaModel, scales: RigScales) -> Controller:
    if _tuned(model, SPEED_GRADIENT_GAINS):
        return _supervised(_speed_gradient_law, "speed_gradient")(model, scales)
    return _carried(_speed_gradient_law, "speed_gradient")(model, scales)


#: Speed-gradient gains of the ``speed_gradient`` entry per rig (:meth:`SpeedGradientSwingUp.scaled`:
#: k, momentum weight, energy target E_0 in units of m1 g l1); other rigs use the textbook rig's.
#: Tuned as k = 4, w = 0.5 (textbook rig) and k = 30, w = 3 (acosta) when the rate unit was
#: sqrt(g / l1); restated exactly for the unit sqrt(m1 g l1 / M22), which is sqrt(3/4) of it on
#: acosta's uniform rod and sqrt(m1 l1^2 / (J1 + m1 l1^2)) = 0.81653 of it on the textbook rig.
#: With E_0 = 0 neither catches under the rig's sensors (docs/simulation.md). On acosta E_0 was
#: 0.05 m1 g l1, an edge: with friction compensated through the EKF of the encoders, a 1-ulp change
#: of k (restating the unit) stopped the catch; 0.06, 0.065 and 0.07 catch at 2.52 +- 0.03 s, also
#: with k perturbed by 1e-7, so the entry takes 0.065.
_HG_RATE = math.sqrt(0.02218 * 0.129**2 / (0.0001845 + 0.02218 * 0.129**2))  # Table 15.1
_ROD_RATE = math.sqrt(3.0) / 2.0  # a uniform rod pivoted at its end: M22 = m (2 l)^2 / 3
SPEED_GRADIENT_GAINS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        "hernandez_guzman": MappingProxyType(
            {"k": 4.0 * _HG_RATE, "momentum_weight": 0.5 * _HG_RATE, "e_margin": 0.1}
        ),
        "acosta": MappingProxyType(
            {"k": 30.0 * _ROD_RATE, "momentum_weight": 3.0 * _ROD_RATE, "e_margin": 0.065}
        ),
    }
)

#: (15.10) gains and catch test of the ``textbook`` entry per rig; other rigs use the textbook rig's,
#: carried to the rig's units (:meth:`TextbookGains.scaled`).
#: On acosta: K_E = 1000, k_w = 1, k_d = 0.5, k_th = 2, x4, and the catch window. The
#: ``textbook_window`` entry (the default) takes the gains and always the catch window.
TEXTBOOK_SETTINGS: Mapping[str, tuple[TextbookGains, str | CatchRegion]] = MappingProxyType(
    {
        "hernandez_guzman": (DEFAULT_TEXTBOOK_GAINS, "simulation"),
        "acosta": (TextbookGains(kE=1000.0, kw=1.0, kd=0.5, kth=2.0, output_factor=4.0), DEFAULT_REGION),
    }
)

#: The smooth law's gains in units of the rig's (2.18) constants: k1 = c1 a0 / b, k2 = c2 w0 / b,
#: k3 = c3 w0 (w0 = sqrt(a0)); found by a random search on the acosta rig (docs/simulation.md).
SMOOTH_FACTORS: tuple[float, float, float] = (8.42, 12.76, 0.54)


def _for_rig(table: Mapping[str, T], model: FurutaModel) -> T:
    """The entry of ``table`` for the model's rig, else the textbook rig's."""
    name = model.rig.name if model.rig is not None else DEFAULT_RIG
    return table.get(name, table[DEFAULT_RIG])


@functools.lru_cache(maxsize=1)
def _textbook_reference() -> RigScales:
    """The units of the rig the (15.10) gains were tuned on (the textbook build at its 10 ms)."""
    from furuta_pin.model.dynamics import load_model

    return RigScales.of(load_model(DEFAULT_RIG))


def _textbook_settings(model: FurutaModel, scales: RigScales) -> tuple[TextbookGains, str | CatchRegion]:
    """The (15.10) gains and catch test of the rig's table entry; other rigs: the textbook rig's, scaled."""
    name = model.rig.name if model.rig is not None else None
    if name in TEXTBOOK_SETTINGS:
        return TEXTBOOK_SETTINGS[name]  # type: ignore[index]
    gains, catch = TEXTBOOK_SETTINGS[DEFAULT_RIG]
    return gains.scaled(_textbook_reference(), scales), catch


def _tuned(model: FurutaModel, table: Mapping[str, object]) -> bool:
    """Whether ``table`` has an entry measured on the model's own rig."""
    return model.rig is not None and model.rig.name in table


def _label(model: FurutaModel) -> str:
    """The rig's name for a message (the model's own text for a URDF)."""
    return f"rig {model.rig.name!r}" if model.rig is not None else repr(model)


def reference_headroom() -> float:
    """The textbook rig's torque limit in its natural torques (0.092 / 0.0263 = 3.50) [-].

    The energy swing-ups carried from that rig in rig units (:meth:`TextbookGains.scaled`, the
    ``speed_gradient`` and ``astrom`` gains) were tuned under this headroom.
    """
    ref = _textbook_reference()
    return ref.torque_limit / ref.natural_torque


def swing_limit(scales: RigScales) -> float:
    """The torque limit [N m] a carried swing-up works under: :func:`reference_headroom` natural torques.

    The law is carried in the rig's units with its saturation: the textbook rig's limit in natural
    torques, or the rig's own limit where that is lower (the run refuses a limit below the headroom,
    :func:`headroom_refusal`). Unclipped, the carried (15.10) gains drive kasahara to 20 m1 g l1 and
    8 N m (561 natural torques) and spin it. The carried law's catch depends on this clip chaotically
    (kasahara's ``textbook`` clipped at 0.0862 N m, the run's assumed limit, is not caught in 15 s; at
    the headroom's 0.0501 N m or at 0.0905 N m it is), so the clip is the law's, not the run's.
    """
    carried = reference_headroom() * scales.natural_torque
    return min(scales.torque_limit, carried) if scales.limited else carried


#: Where the carried laws' headroom comes from (the refusal's wording).
TUNED_HEADROOM = "the textbook rig's, where its gains were tuned"


def headroom_refusal(
    name: str, model: FurutaModel, scales: RigScales, need: float, source: str
) -> str | None:
    """Why a law whose gains need ``need`` natural torques cannot run under the rig's limit (``None``: it can).

    One line with the torque needed, the rig's limit and its natural torque.
    """
    if not (scales.limited and scales.torque_limit < need * scales.natural_torque * (1.0 - 1e-9)):
        return None
    return (
        f"controller {name!r} needs a torque limit of {need:.3g} natural torques ({source}), "
        f"{need * scales.natural_torque:.4g} N m on {_label(model)}; its limit {scales.torque_limit:.4g} N m is "
        f"{scales.torque_limit / scales.natural_torque:.3g} natural torques of "
        f"{scales.natural_torque:.4g} N m (use 'auto')"
    )


#: The handover window of a carried swing-up in rig units: ``|e| < 0.3`` rad and
#: ``|de| < 0.56 w0`` (the textbook rig's 4 rad/s), shrunk until the stabiliser recovers from its edges.
HANDOVER_WINDOW: tuple[float, float] = (0.3, 4.0 / 7.12)  # [rad], [w0]

#: The handover window is kept when the sampled closed loop from each edge ends this close to the upright [rad].
HANDOVER_RECOVERED = 0.02

#: The window shrinks by this factor until every edge recovers (at most :data:`HANDOVER_SHRINKS` times).
HANDOVER_SHRINK = 0.8
HANDOVER_SHRINKS = 8


def recovers(
    model: FurutaModel, K: np.ndarray, ts: float, limit: float, x0: np.ndarray, periods: float = 4.0
) -> float:
    """``|theta_pend|`` after the sampled closed loop ``u = -K x`` from ``x0``, saturated at ``limit``.

    Zero-order hold at ``ts``, RK4 on Pinocchio's ABA with steps of at most 1 ms, for ``periods``
    natural periods of the pendulum; ``inf`` if the state leaves 1.5 rad or the finite range.
    """
    from furuta_pin.model.integrate import rk4_step

    scales = RigScales.of(model, ts)
    steps = max(1, math.ceil(ts / 1e-3))
    h = ts / steps
    x = np.array(x0, dtype=float)
    tau = np.zeros(2)
    for _ in range(math.ceil(periods * scales.period / ts)):
        tau[0] = max(-limit, min(limit, -float(K @ x)))

        def f(s: np.ndarray) -> np.ndarray:
            return np.concatenate((s[2:], model.aba(s[:2], s[2:], tau)))

        for _ in range(steps):
            x = rk4_step(f, x, h)
        if not (np.all(np.isfinite(x)) and abs(x[1]) < 1.5):
            return math.inf
    return float(abs(x[1]))


def handover(model: FurutaModel, scales: RigScales) -> tuple[LQR, CatchRegion]:
    """The stabiliser a carried swing-up hands over to, and the window it is caught in.

    The stabiliser is :func:`rig_dlqr` at the run's period under the run's limit. The window
    starts at :data:`HANDOVER_WINDOW` in the rig's units and shrinks by :data:`HANDOVER_SHRINK`
    until the sampled, saturated nonlinear closed loop recovers (to :data:`HANDOVER_RECOVERED`)
    from its edges with the arm at rest: ``(e, de)`` = ``(a, r)``, ``(a, -r)``, ``(a, 0)``,
    ``(0, r)``; the Furuta dynamics and the linear law are odd, so the other four follow. This is
    a sampled region-of-attraction estimate; the Lyapunov level set of ``auto`` is smaller than
    the energy these laws reach the upright with (measured on kasahara: no catch).

    Raises:
        ControllerError: no window down to ``0.8^8`` of the start recovers.
    """
    limit = scales.torque_limit
    stabiliser = rig_dlqr(model, scales)
    angle, rate = HANDOVER_WINDOW[0], HANDOVER_WINDOW[1] * scales.w0
    for _ in range(HANDOVER_SHRINKS + 1):
        edges = ((angle, rate), (angle, -rate), (angle, 0.0), (0.0, rate))
        if all(
            recovers(model, stabiliser.K, scales.ts, limit, np.array([0.0, e, 0.0, de])) < HANDOVER_RECOVERED
            for e, de in edges
        ):
            return stabiliser, CatchRegion(angle, rate)
        angle, rate = angle * HANDOVER_SHRINK, rate * HANDOVER_SHRINK
    raise ControllerError(
        f"{_label(model)}: the DLQR at ts = {scales.ts:g} s under {limit:.4g} N m recovers from no window "
        f"|e| < {angle / HANDOVER_SHRINK:.3g} rad around the upright"
    )


def _textbook_carried_law(model: FurutaModel, scales: RigScales, window: CatchRegion) -> Controller:
    """(15.10) with the textbook rig's gains in this rig's units, under :func:`swing_limit` (no energy target)."""
    gains, _ = TEXTBOOK_SETTINGS[DEFAULT_RIG]
    return _textbook_law(model, gains.scaled(_textbook_reference(), scales), swing_limit(scales))


def _carried_textbook(model: FurutaModel, scales: RigScales, name: str) -> Controller:
    """(15.10) with the textbook rig's gains in this rig's units, handed over to :func:`handover`."""
    return _carried(_textbook_carried_law, name)(model, scales)


def _textbook_per_rig(model: FurutaModel, scales: RigScales) -> Controller:
    if not _tuned(model, TEXTBOOK_SETTINGS):
        return _carried_textbook(model, scales, "textbook")
    gains, catch = _textbook_settings(model, scales)
    return _textbook(gains, catch, DEFAULT_FALLBACK, "textbook")(model, scales)


def _textbook_window(model: FurutaModel, scales: RigScales) -> Controller:
    if not _tuned(model, TEXTBOOK_SETTINGS):
        return _carried_textbook(model, scales, "textbook_window")
    gains, _ = _textbook_settings(model, scales)
    return _textbook(gains, DEFAULT_REGION, DEFAULT_FALLBACK, "textbook_window")(model, scales)


class RefusedSupervisor(Supervisor):
    """A supervisor that a run refuses before its first sample, with one line saying why.

    The law is built (its kernel and its pieces stay available to study); :meth:`prepare`, the
    run's check of the start state, raises :attr:`refusal`.

    Args:
        *args: :class:`Supervisor`'s.
        refusal: the reason.
        **kwargs: :class:`Supervisor`'s.
    """

    def __init__(self, *args: object, refusal: str, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.refusal = refusal

    def prepare(self, x0: np.ndarray) -> None:
        """Raise the refusal.

        Raises:
            ControllerError: always.
        """
        raise ControllerError(self.refusal)


def _printed(gains: TextbookGains, catch: str, name: str) -> Callable[[FurutaModel, RigScales], Controller]:
    """(15.10) with gains printed in chapter 15: a run on another rig than the textbook's is refused.

    A law singular at the hanging rest is left to the run's start-state check, which names the
    denominator.
    """

    def printed(model: FurutaModel, scales: RigScales) -> Controller:
        sw = _textbook_law(model, gains)
        parts = (sw, table_15_3a(model))
        if model.rig is not None and model.rig.name == DEFAULT_RIG:
            return Supervisor(*parts, catch=catch, fallback=None, name=name)  # type: ignore[arg-type]
        try:
            sw.law(np.array([0.0, math.pi, 0.0, 0.0]))
        except ControllerError:
            return Supervisor(*parts, catch=catch, fallback=None, name=name)  # type: ignore[arg-type]
        refusal = (
            f"controller {name!r} has the gains printed in chapter 15 for the textbook rig "
            f"({DEFAULT_RIG}); on {_label(model)} use 'textbook' (the gains in the rig's units) or 'auto'"
        )
        return RefusedSupervisor(*parts, catch=catch, fallback=None, name=name, refusal=refusal)

    return printed


#: The smooth law's peak torque in natural torques where its gains were found (acosta, 1 ms:
#: 4.86 N m of 0.3097 N m, ``bench/controllers_everyrig.py``); it needs a limit at least this.
SMOOTH_HEADROOM = 15.7


def _smooth(model: FurutaModel, scales: RigScales) -> Controller:
    """The smooth law with :data:`SMOOTH_FACTORS`; a run refuses it below :data:`SMOOTH_HEADROOM`.

    The law is built on every rig (its kernel and its Routh conditions hold anywhere); the
    refusal is the run's, before its first sample (:meth:`SmoothController.prepare`).
    """
    refusal = None
    if not scales.limited:
        refusal = (
            f"controller 'smooth' needs a torque limit of {SMOOTH_HEADROOM:g} natural torques "
            f"({SMOOTH_HEADROOM * scales.natural_torque:.4g} N m on {_label(model)}), the peak of its swing-up "
            "on acosta, where its gains were found; the rig declares none, and unclipped the law leaves the "
            "floating-point range (use 'auto')"
        )
    else:
        refusal = headroom_refusal(
            "smooth", model, scales, SMOOTH_HEADROOM, "its peak on acosta, where its gains were found"
        )
    a0, b = SmoothController.acosta_constants(model)
    w0 = math.sqrt(a0)
    c1, c2, c3 = SMOOTH_FACTORS
    return SmoothController(model, k1=c1 * a0 / b, k2=c2 * w0 / b, k3=c3 * w0, refusal=refusal)


def _planning(kind: str, model: FurutaModel, scales: RigScales, horizon: int | None = None) -> Controller:
    """An optimal-control swing-up (``"optimal"``) or NMPC (``"nmpc"``) at the run's period and limit."""
    from furuta_pin.controllers.nmpc import NMPC
    from furuta_pin.controllers.optimal import OptimalSwingUp

    planner: type[OptimalSwingUp] | type[NMPC] = OptimalSwingUp if kind == "optimal" else NMPC
    return planner(
        model,
        default_lqr(model),
        ts=scales.ts,
        horizon=horizon,
        torque_limit=scales.torque_limit if math.isfinite(scales.torque_limit) else None,
        fallback=DEFAULT_FALLBACK,
    )


_optimal = functools.partial(_planning, "optimal")
_nmpc = functools.partial(_planning, "nmpc")


REGISTRY: dict[str, ControllerEntry] = {
    "auto": ControllerEntry(
        auto_controller,
        "built for the rig: Astrom-Furuta swing-up in the rig's units, DLQR at the run's Ts (Bryson), "
        "caught in its sampled closed loop's Lyapunov region (default)",
    ),
    "textbook_window": ControllerEntry(
        _textbook_window,
        "(15.10) swing-up, K_E=480 k_w=1 k_d=1.5 k_th=2 x4, + Table 15.3a; catch window |e| < 0.3 rad, "
        "|de| < 4 rad/s (the textbook reproduction)",
    ),
    "textbook": ControllerEntry(
        _textbook_per_rig,
        "the default's (15.10) gains and Table 15.3a, caught by the Fig. 15.8 test (on acosta: the window)",
    ),
    "textbook_fig15_8": ControllerEntry(
        _printed(TextbookGains.fig_15_8(), "simulation", "textbook_fig15_8"),
        "(15.10) with the Fig. 15.8 gains K_E=1900 k_w=1 k_d=3 k_th=3, + Table 15.3a, latched",
    ),
    "textbook_experiment": ControllerEntry(
        _printed(TextbookGains.experiment_15_7(), "experiment", "textbook_experiment"),
        "(15.10) with the section 15.7 gains K_E=480 k_th=17 x5.8, + Table 15.3a, the C++ catch test",
    ),
    "astrom": ControllerEntry(
        _astrom_entry,
        "Astrom-Furuta energy swing-up on the arm acceleration, E_0 = 0.1 m g l, arm PD, + LQR; catch window",
    ),
    "speed_gradient": ControllerEntry(
        _speed_gradient_entry,
        "Acosta-Gordillo speed-gradient swing-up (3.1) on energy and arm momentum, E_0 > 0, + LQR; window",
    ),
    "smooth": ControllerEntry(
        _smooth,
        "Acosta section 3.3: u = k1 sin 2q1 + k2 cos q1 dq1 + k3 dq2, no switch (swings up on acosta)",
    ),
    "lqr": ControllerEntry(lambda m, s: default_lqr(m), "LQR stabiliser alone (start near the upright)"),
    "dlqr": ControllerEntry(
        rig_dlqr, "DLQR alone at the run's Ts, Bryson's weights in the rig's units (start near the upright)"
    ),
    "table_15_3a": ControllerEntry(
        lambda m, s: table_15_3a(m), "Table 15.3a state feedback alone (start near the upright)"
    ),
    "io_linearising": ControllerEntry(
        lambda m, s: IOLinearising.scaled(m, damping=declared(m).joint_damping),
        "Acosta (3.3) input-output linearising stabiliser alone: k1 b = 10, zero dynamics damped at 1, "
        "ky = w0, the declared joint damping compensated",
    ),
    "optimal": ControllerEntry(
        _optimal,
        "Box-FDDP minimum-time swing-up under the torque box (crocoddyl), TVLQR tracking, + LQR; catch window",
    ),
    "nmpc": ControllerEntry(
        _nmpc, "NMPC swing-up: Box-FDDP over a 0.8 s receding horizon, warm-started, + LQR; catch window"
    ),
}


def controller_names() -> list[str]:
    """The registered names, default first."""
    return [DEFAULT_CONTROLLER] + [n for n in REGISTRY if n != DEFAULT_CONTROLLER]


def make_controller(
    name: str, model: FurutaModel, *, ts: float | None = None, torque_limit: float | None = None
) -> Controller:
    """Build the named controller for ``model``, for a run at ``ts`` under ``torque_limit``.

    Args:
        name: a registered name.
        model: any Furuta model.
        ts: the run's sample period [s] (``None``: the declared one, else one derived from the dynamics).
        torque_limit: the run's torque limit [N m] (``None``: the declared one).

    Raises:
        ControllerError: unknown name (the message lists the valid names).
    """
    try:
        entry = REGISTRY[name]
    except KeyError:
        raise ControllerError(
            f"unknown controller {name!r}; valid names: {', '.join(controller_names())}"
        ) from None
    return entry.factory(model, RigScales.of(model, ts, torque_limit))


#: Controllers that take a horizon [samples] (``python -m furuta_pin.sim --horizon H``).
HORIZON_FACTORIES: Mapping[str, Callable[[FurutaModel, RigScales, int], Controller]] = MappingProxyType(
    {"optimal": _optimal, "nmpc": _nmpc}
)
