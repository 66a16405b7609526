"""A named simulation scenario: rig, controller, start, timing, sensors; run it and summarise.

This is the library behind ``python -m furuta_pin.sim``. The default scenario takes any rig
(a preset or a URDF) hanging at rest with a small offset, ``x0 = (0, pi - 0.1, 0, 0)``, for
15 s, and decides for the rig (docs/simulation.md, "What the run decides"):

* the sample period: ``Scenario.ts`` if given (the stabiliser is then designed at it), else the
  rig's, else one derived from the dynamics (:func:`~furuta_pin.controllers.scales.derived_ts`);
* the sensors: the rig's encoders where it declares them, else exact angles; rates by
  backward difference;
* the actuator: the rig's torque limit (none declared: :data:`ASSUMED_REQUIRED` times
  :func:`required_torque`, reported as assumed); a voltage-driven rig (``Rig.drive = "voltage"``, the
  QUBE-Servo 2) is driven through its motor model (:class:`~furuta_pin.plant.drive.VoltageMotor`,
  back-EMF, the amplifier's voltage limit) and the controller's torque becomes a voltage
  (:class:`~furuta_pin.controllers.voltage_drive.VoltageCommand`);
* the controller: ``auto`` (:func:`~furuta_pin.controllers.registry.auto_controller`), refused with
  the torque it would need when the rig's limit is below :func:`required_torque`;
* friction: the components the rig declares (its arm law, joint damping), and the LuGre
  compensation (Acosta Fig. 4, on the EKF of the rates with encoders) where the arm law is LuGre.

Every decision is in :meth:`RunResult.summary` (the ``--json`` object) and in the text summary.
All the facts a model declares are read through one accessor,
:func:`furuta_pin.model.declared.declared`.

"Balanced" means ``|theta_pend - p*(theta_arm)|`` wrapped to ``[-pi, pi)`` stays below 0.05 rad
over the last 2 s of the run, ``p*`` the pendulum angle of the highest centre of mass at that arm
angle (:func:`upright_angle`: zero on a level base, moving with the arm on a tilted mount).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from furuta_pin.controllers.base import Controller, innermost
from furuta_pin.controllers.friction_compensation import FrictionCompensated
from furuta_pin.controllers.registry import DEFAULT_CONTROLLER, HORIZON_FACTORIES, make_controller
from furuta_pin.controllers.scales import RigScales, derived_ts
from furuta_pin.controllers.supervisor import Supervisor
from furuta_pin.controllers.swingup_textbook import TextbookSwingUp
from furuta_pin.controllers.voltage_drive import VoltageCommand
from furuta_pin.description.rig import DEFAULT_RIG
from furuta_pin.errors import ControllerError, SimulationError
from furuta_pin.model.declared import Declared, declared
from furuta_pin.model.dynamics import FurutaModel, load_model
from furuta_pin.model.friction import CoulombViscous, LuGreParams
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.drive import VoltageMotor
from furuta_pin.plant.friction import ArmFriction, PendulumDamping, PendulumFriction
from furuta_pin.plant.sensors import SensorConfig
from furuta_pin.sim.log import SimLog
from furuta_pin.sim.simulator import Plant, SimConfig, Simulator

__all__ = [
    "ASSUMED_REQUIRED",
    "BALANCE_TOL",
    "BALANCE_WINDOW",
    "DEFAULT_X0",
    "REQUIRED_NATURAL",
    "REQUIRED_REACTION",
    "Decisions",
    "RunResult",
    "Scenario",
    "balanced",
    "build",
    "decide",
    "plant_components",
    "required_torque",
    "run_scenario",
    "supervisor_of",
    "upright_angle",
]

logger = logging.getLogger(__name__)

DEFAULT_X0: tuple[float, float, float, float] = (0.0, math.pi - 0.1, 0.0, 0.0)
BALANCE_TOL = 0.05  # [rad]
BALANCE_WINDOW = 2.0  # [s]
REQUIRED_NATURAL = 1.5  # [-] the refused torque limits are below this many natural torques
REQUIRED_REACTION = 1.0 / 0.6  # [-] ... or below this many of the pendulum's largest reaction on the arm
#: A torque-driven rig that declares no limit is run with this many times its required torque
#: (:func:`required_torque`) as its limit, and the summary says so: a real actuator has one, and an
#: unlimited swing-up pumps so hard on a long pendulum that it cannot shed the surplus (a 1.5 m,
#: 0.3 kg pendulum on the textbook arm: peak 26 N m, never caught). 4 is inside the family's
#: feasible range (4/3 to 20/3 times, tests/urdf_family.py), all of which catch.
ASSUMED_REQUIRED = 4.0  # [-]


@dataclass(frozen=True)
class Scenario:
    """What to simulate.

    Attributes:
        rig: preset name or URDF path.
        controller: a name of :mod:`furuta_pin.controllers.registry`.
        x0: initial state (package order) [rad, rad/s].
        duration: simulated time [s].
        ts: control period [s] (``None``: the rig's, else one derived from its dynamics).
        saturation: torque limit [N m]; ``"rig"`` for the rig's, ``math.inf`` for none.
        quantise: model the rig's encoders (where it declares them).
        noise: angle noise standard deviation [rad].
        seed: noise seed.
        velocity: ``"backward"``, ``"filter"`` or ``"exact"``.
        delay: input delay [samples].
        substep: largest RK4 step [s] (never longer than the sample period).
        friction: compose the friction the rig declares (arm law, joint damping).
        compensation: add the LuGre observer's friction estimate (Acosta Fig. 4) to the torque;
            ``None``: on where the rig declares a LuGre arm law and ``friction`` is on.
        drive: ``"rig"`` (a voltage-driven rig through its motor) or ``"torque"`` (the torque directly).
        horizon: the horizon [samples] of a controller that takes one (``optimal``, ``nmpc``).
        gravity: the gravity vector of a URDF's world [m/s^2] (``None``: ``(0, 0, -9.81)``, Z-up); the
            loader decides the conventions against it and records it in them.
    """

    rig: str = DEFAULT_RIG
    controller: str = DEFAULT_CONTROLLER
    x0: tuple[float, float, float, float] = DEFAULT_X0  # [rad, rad, rad/s, rad/s]
    duration: float = 15.0  # [s]
    ts: float | None = None  # [s]
    saturation: float | str = "rig"  # [N m]
    quantise: bool = True
    noise: float = 0.0  # [rad]
    seed: int = 0
    velocity: str = "backward"
    delay: int = 0  # [samples]
    substep: float = 1e-3  # [s]
    friction: bool = True
    compensation: bool | None = None
    drive: str = "rig"
    engine: str = "compiled"  # the simulator engine (SimConfig.engine)
    horizon: int | None = None  # [samples]
    gravity: tuple[float, float, float] | None = None  # [m/s^2]


@dataclass(frozen=True)
class Decisions:
    """What the run chose for the rig, and why (the summary's record).

    Attributes:
        ts: the sample period [s].
        ts_source: ``"given"``, ``"rig"`` or ``"derived"`` (from the dynamics).
        sensors: ``"encoders"`` or ``"exact"``.
        counts_per_rev: the encoders' counts per revolution (arm, pendulum), ``None`` for exact angles.
        torque_limit: the torque limit the controller was designed for [N m] (``math.inf``: none).
        drive: ``"torque"`` or ``"voltage"``.
        saturation: the simulator's limit on the command (N m, or V under voltage drive).
        compensation: the LuGre compensation is on.
        declared: the model's declared facts.
        torque_limit_source: ``"rig"`` (declared, or none under voltage drive), ``"given"``
            (``Scenario.saturation``) or ``"assumed"`` (none declared: :data:`ASSUMED_REQUIRED` times
            :func:`required_torque`).
    """

    ts: float  # [s]
    ts_source: str
    sensors: str
    counts_per_rev: tuple[int, int] | None
    torque_limit: float  # [N m]
    drive: str
    saturation: float  # [N m] or [V]
    compensation: bool
    declared: Declared
    torque_limit_source: str = "rig"


@dataclass
class RunResult:
    """A finished run and its summary."""

    scenario: Scenario
    log: SimLog
    model: FurutaModel
    controller: Controller
    config: SimConfig
    caught: bool
    t_catch: float | None  # [s]
    balanced: bool
    files: dict[str, str] = field(default_factory=dict)
    components: tuple[PlantComponent, ...] = ()
    decisions: Decisions | None = None

    @property
    def final_state(self) -> np.ndarray:
        """The last logged state."""
        last: np.ndarray = self.log.x[-1]
        return last

    def _motor(self) -> VoltageMotor | None:
        return next((c for c in self.components if isinstance(c, VoltageMotor)), None)

    @property
    def max_abs_torque(self) -> float:
        """Peak applied arm torque [N m] (``km`` times the peak current under voltage drive)."""
        motor = self._motor()
        if motor is not None:
            return motor.motor.km * motor.peak_current
        return float(np.max(np.abs(self.log.tau)))

    def summary(self) -> dict[str, object]:
        """The JSON summary of ``python -m furuta_pin.sim --json``."""
        sc = self.scenario
        d = self.decisions
        motor = self._motor()
        limit = d.torque_limit if d is not None else self.config.saturation
        out: dict[str, Any] = {
            "rig": self.model.rig.name if self.model.rig is not None else sc.rig,
            "controller": sc.controller,
            "duration": float(self.log.t[-1]),
            "ts": self.config.ts,
            "ts_source": d.ts_source if d is not None else "given",
            "saturation": None if math.isinf(self.config.saturation) else self.config.saturation,
            "saturation_unit": "V" if motor is not None else "N m",
            "torque_limit": None if math.isinf(limit) else limit,
            "torque_limit_source": d.torque_limit_source if d is not None else "given",
            "drive": d.drive if d is not None else "torque",
            "quantise": sc.quantise,
            "sensors": d.sensors if d is not None else ("encoders" if sc.quantise else "exact"),
            "counts_per_rev": list(d.counts_per_rev) if d is not None and d.counts_per_rev else None,
            "velocity": sc.velocity,
            "noise": sc.noise,
            "seed": sc.seed,
            "x0": list(sc.x0),
            "friction": [c.name for c in self.components if not isinstance(c, VoltageMotor)],
            "compensation": d.compensation if d is not None else bool(sc.compensation),
            "engine": self.log.meta.get("engine"),
            "conventions": d.declared.conventions if d is not None else {},
            "caught": self.caught,
            "t_catch": self.t_catch,
            "balanced": self.balanced,
            "final_state": [float(v) for v in self.final_state],
            "max_abs_torque": self.max_abs_torque,
            "files": dict(self.files),
            **_report(self.controller),
        }
        if motor is not None:
            out["max_abs_voltage"] = float(np.max(np.abs(self.log.tau)))
            out["max_abs_current"] = motor.peak_current
        return out


def _report(controller: Controller) -> dict[str, object]:
    """``{"controller_report": ...}`` of a controller that reports on its run (plan, solve times)."""
    report = getattr(innermost(controller), "report", None)
    return {"controller_report": report()} if callable(report) else {}


def balanced(
    log: SimLog, tol: float = BALANCE_TOL, window: float = BALANCE_WINDOW, model: FurutaModel | None = None
) -> bool:
    """``|theta_pend - p*(theta_arm)|`` wrapped to ``[-pi, pi)`` stays below ``tol`` over the last ``window`` s.

    ``p*`` is :func:`upright_angle` of ``model`` (zero without a model, and on a level base).
    """
    last = log.t >= log.t[-1] - window - 1e-12
    up = 0.0 if model is None else upright_angle(model, log.x[last, 0])
    e = (log.x[last, 1] - up + math.pi) % (2.0 * math.pi) - math.pi
    return bool(np.all(np.abs(e) < tol))


def upright_angle(model: FurutaModel, theta_arm: np.ndarray) -> np.ndarray | float:
    """The pendulum angle of the highest pendulum centre of mass at each arm angle [rad].

    For any two-joint chain ``V(a, p) = A(a) cos p + B(a) sin p + C(a)`` (:mod:`controllers.lumped`),
    so the top is ``p* = atan2(B, A)`` with ``A = (V(a, 0) - V(a, pi)) / 2`` and
    ``B = V(a, pi/2) - (V(a, 0) + V(a, pi)) / 2``. On a level base ``V`` does not depend on ``a``
    and ``p* = 0`` (the loader's zero); on a tilted mount the upright moves with the arm (a 10 deg
    tilt: 0.14 rad at an arm angle of -1.38 rad), and so does the balance it is held in.
    """

    def terms(a: float) -> tuple[float, float]:
        v0, v90, v180 = (model.potential_energy(np.array((a, p))) for p in (0.0, 0.5 * math.pi, math.pi))
        return 0.5 * (v0 - v180), v90 - 0.5 * (v0 + v180)

    a0, b0 = terms(0.0)
    a1, b1 = terms(0.5 * math.pi)
    scale = abs(a0) or 1.0
    if abs(a1 - a0) <= 1e-12 * scale and abs(b1 - b0) <= 1e-12 * scale:  # level: V independent of the arm
        return 0.0
    arms = np.asarray(theta_arm, dtype=float)
    return np.array([math.atan2(*reversed(terms(float(a)))) for a in arms])


def _breakaway(law: object) -> float:
    """The arm's largest static friction torque of a declared law [N m] (0 for none)."""
    if law is None:
        return 0.0
    if isinstance(law, LuGreParams):
        return float(max(law.tau_s))  # type: ignore[arg-type]  # tau_s is the (+, -) pair once built
    return float(max(law.breakaway(1.0), law.breakaway(-1.0)))  # type: ignore[attr-defined]  # the other declared laws have breakaway()


def required_torque(scales: RigScales, breakaway: float = 0.0) -> float:
    """The torque limit below which the default swing-up and catch are refused [N m].

    :data:`REQUIRED_NATURAL` times the rig's natural torque
    (:attr:`~furuta_pin.controllers.scales.RigScales.natural_torque`, the torque that
    accelerates the pivot at ``g`` with the pendulum hanging), plus the arm's breakaway
    friction. The factor is measured, not derived: the default run (rig encoders, 15 s) on the
    textbook rig catches and balances at 1.5, 2, 2.5 and 3 times its natural torque (0.0263 N m)
    and not at 1; on kasahara at 2, 2.5 and 3 times, not at 1.5; the QUBE-Servo 2's own stall
    torque is 1.57 times its natural torque, and it catches. Between 1.5 and 2 a rig may
    therefore run and not catch within 15 s; the summary says so.

    The limit must also exceed :data:`REQUIRED_REACTION` times the pendulum's largest reaction on
    the arm, ``R = (M12 / M22) m1 g l1`` (the torque that holds the arm still under the pendulum
    at 90 deg): where the arm's effective inertia is small next to the coupling
    (``M12^2 / M22 >> M11 - M12^2 / M22``), R exceeds the natural torque and the swing-up's
    partial feedback linearisation spends the limit holding the arm. Measured with the default
    run on the generated URDF family (tests/urdf_family.py): every rig with ``R`` above 0.72
    of its limit failed to swing up (9 of 9), every one below 0.36 caught; the textbook rig at
    1.5 natural torques has ``R`` = 0.57 of its limit and catches. The bound is ``R <= 0.6 limit``.
    """
    return max(REQUIRED_NATURAL * scales.natural_torque, REQUIRED_REACTION * reaction(scales)) + breakaway


def reaction(scales: RigScales) -> float:
    """The pendulum's largest reaction torque on a still arm, ``(M12 / M22) m1 g l1`` [N m]."""
    return scales.m12 / scales.m22 * scales.mgl


def decide(sc: Scenario, model: FurutaModel) -> Decisions:
    """The sample period, sensors, actuator and compensation of a scenario on ``model``.

    Raises:
        SimulationError: a voltage drive asked of a rig without a motor, or an unknown drive.
    """
    facts = declared(model)
    if sc.ts is not None:
        ts, source = float(sc.ts), "given"
    elif facts.ts is not None:
        ts, source = facts.ts, "rig"
    else:
        ts, source = derived_ts(model), "derived"
    if sc.drive not in ("rig", "torque"):
        raise SimulationError(f"Scenario field 'drive' must be 'rig' or 'torque', got {sc.drive!r}")
    voltage = sc.drive == "rig" and facts.motor is not None
    limit_source = "rig"
    if sc.saturation == "rig":
        limit = facts.torque_limit
        if math.isinf(limit) and facts.motor is None:  # none declared: assume one, and say so
            stick = (
                _breakaway(facts.arm_friction) if facts.arm_friction is not None else facts.joint_friction[0]
            )
            need = required_torque(RigScales.of(model, ts, math.inf), stick if sc.friction else 0.0)
            limit, limit_source = ASSUMED_REQUIRED * need, "assumed"
        sat = facts.motor.voltage_limit if voltage and facts.motor is not None else limit
    else:
        limit_source = "given"
        limit = sat = float(sc.saturation)
        if voltage and facts.motor is not None:
            sat = min(facts.motor.voltage_limit, limit * facts.motor.r / facts.motor.km)
    counts = facts.counts_per_rev if sc.quantise else None
    lugre = isinstance(facts.arm_friction, LuGreParams) and sc.friction
    compensation = lugre if sc.compensation is None else bool(sc.compensation)
    return Decisions(
        ts=ts,
        ts_source=source,
        sensors="encoders" if counts is not None else "exact",
        counts_per_rev=counts,
        torque_limit=limit,
        drive="voltage" if voltage else "torque",
        saturation=sat,
        compensation=compensation,
        declared=facts,
        torque_limit_source=limit_source,
    )


def build(sc: Scenario) -> tuple[FurutaModel, Controller, SimConfig, SensorConfig]:
    """Model, controller, timing and sensors of a scenario.

    Raises:
        RigError, URDFError, ControllerError, SimulationError: bad names or settings, or a rig
            whose torque limit no listed swing-up can work under (the message gives the torque).
    """
    model = load_model(sc.rig, gravity=sc.gravity)
    model, controller, config, sensors, _ = _build(sc, model)
    plant_components(sc, model)  # refuse declared friction the simulator cannot compose, before any work
    return model, controller, config, sensors


def _build(
    sc: Scenario, model: FurutaModel
) -> tuple[FurutaModel, Controller, SimConfig, SensorConfig, Decisions]:
    d = decide(sc, model)
    substep = min(sc.substep, d.ts)
    config = SimConfig(
        ts=d.ts,
        duration=sc.duration,
        substep=substep,
        saturation=d.saturation,
        delay=sc.delay,
        engine=sc.engine,  # type: ignore[arg-type]  # a str field, checked by SimConfig
    )
    sensors = SensorConfig(
        counts_per_rev=d.counts_per_rev,
        noise_std=sc.noise,
        velocity=sc.velocity,  # type: ignore[arg-type]  # a str field, checked by SensorConfig
        seed=sc.seed,
    )
    need = 0.0
    if math.isfinite(d.torque_limit):
        scales = RigScales.of(model, d.ts, d.torque_limit)
        arm_law = d.declared.arm_friction
        # the arm's breakaway: its friction law's, else the Coulomb level the file declares on the arm joint
        stick = _breakaway(arm_law) if arm_law is not None else d.declared.joint_friction[0]
        need = required_torque(scales, stick if sc.friction else 0.0)
    refused = ControllerError(
        f"rig {sc.rig!r}: no listed swing-up is feasible under its torque limit {d.torque_limit:.4g} N m; "
        f"it would need at least {need:.4g} N m"
    )
    try:
        if sc.horizon is None:
            controller = make_controller(sc.controller, model, ts=d.ts, torque_limit=d.torque_limit)
        elif sc.controller in HORIZON_FACTORIES:
            scales_h = RigScales.of(model, d.ts, d.torque_limit)
            controller = HORIZON_FACTORIES[sc.controller](model, scales_h, sc.horizon)
        else:
            raise SimulationError(
                f"a horizon applies to the controllers {', '.join(HORIZON_FACTORIES)}, not {sc.controller!r}"
            )
    except ControllerError:
        if d.torque_limit < need:  # the design failed because the limit is too small: say which torque
            raise refused from None
        raise
    if supervisor_of(controller) is not None and d.torque_limit < need:
        raise refused
    set_delay = getattr(controller, "set_delay", None)
    if callable(set_delay):  # a law that plans (optimal) predicts over the loop's delay
        set_delay(sc.delay)
    prepare = getattr(controller, "prepare", None)
    if callable(prepare):  # a plan from the start state: an unreachable horizon fails here, before the run
        prepare(np.array(sc.x0, dtype=float))
    if d.compensation:
        law = d.declared.arm_friction
        if not isinstance(law, LuGreParams):
            raise SimulationError(
                f"compensation needs the rig's arm friction law; rig {sc.rig!r} declares none"
            )
        if d.counts_per_rev is not None:
            # encoders: the compensation needs a rate far better than a 1-count difference
            # (6.1 rad/s steps at 1024 counts and 1 ms), so it runs on the EKF of the rates
            # and the bristle state (controllers/velocity_observer.py, docs/friction.md)
            controller = FrictionCompensated.with_observer(controller, model, law, d.ts)
        else:
            controller = FrictionCompensated(controller, law, d.ts)
    if d.drive == "voltage":
        assert d.declared.motor is not None
        controller = VoltageCommand(controller, d.declared.motor)
    return model, controller, config, sensors, d


def supervisor_of(controller: Controller) -> Supervisor | None:
    """The supervisor inside ``controller`` (itself, or the innermost law of a chain of wrappers)."""
    controller = innermost(controller)
    return controller if isinstance(controller, Supervisor) else None


def plant_components(sc: Scenario, model: FurutaModel) -> tuple[PlantComponent, ...]:
    """The actuator and the friction components the rig declares (friction only if ``sc.friction``).

    The arm's law (:attr:`Declared.arm_friction`) becomes an
    :class:`~furuta_pin.plant.friction.ArmFriction`; without one, the declared arm damping and
    Coulomb friction become an ``ArmFriction`` of :class:`~furuta_pin.model.friction.CoulombViscous`.
    The pendulum's Coulomb friction and damping become a
    :class:`~furuta_pin.plant.friction.PendulumFriction` of ``CoulombViscous`` (set-valued
    sticking, like the arm's); its damping alone a
    :class:`~furuta_pin.plant.friction.PendulumDamping` (Acosta (2.27)). Each declared
    coefficient enters exactly one component. A voltage-driven rig adds its
    :class:`~furuta_pin.plant.drive.VoltageMotor`.
    """
    d = decide(sc, model)
    out: list[PlantComponent] = []
    command_is_torque = d.drive == "torque"
    if d.drive == "voltage":
        assert d.declared.motor is not None
        out.append(VoltageMotor(d.declared.motor))
    if not sc.friction:
        return tuple(out)
    facts = d.declared
    arm_damping, pend_damping = facts.joint_damping
    arm_coulomb, pend_coulomb = facts.joint_friction
    if facts.arm_friction is not None:
        out.append(ArmFriction(model, facts.arm_friction, command_is_torque=command_is_torque))
    elif arm_damping > 0.0 or arm_coulomb > 0.0:
        law = CoulombViscous(tau_c=arm_coulomb, sigma2=arm_damping)
        out.append(ArmFriction(model, law, command_is_torque=command_is_torque))
    if pend_coulomb > 0.0:
        pend_law = CoulombViscous(tau_c=pend_coulomb, sigma2=pend_damping)
        out.append(PendulumFriction(model, pend_law, command_is_torque=command_is_torque))
    elif pend_damping > 0.0:
        out.append(PendulumDamping(pend_damping))
    return tuple(out)


def run_scenario(
    sc: Scenario, model: FurutaModel | None = None, extra: tuple[PlantComponent, ...] = ()
) -> RunResult:
    """Build and run a scenario (on ``model`` if given, else the model of ``sc.rig``).

    ``extra`` components join the rig's (an identified model's effects).

    Raises:
        SimulationError: non-finite torque or state during the run (names the time and state).
    """
    model = load_model(sc.rig, gravity=sc.gravity) if model is None else model
    model, controller, config, sensors, decisions = _build(sc, model)
    meta = {
        "rig": model.rig.name if model.rig is not None else sc.rig,
        "controller": sc.controller,
        "ts": f"{config.ts:g}",
        "saturation": f"{config.saturation:g}",
        "quantise": str(sc.quantise),
        "seed": str(sc.seed),
        "drive": decisions.drive,
    }
    components = plant_components(sc, model) + tuple(extra)
    meta["friction"] = ",".join(c.name for c in components if not isinstance(c, VoltageMotor)) or "none"
    plant = Plant(model, components)
    log = Simulator(plant, controller, config, sensors).run(np.array(sc.x0, dtype=float), meta=meta)
    sup = supervisor_of(controller)
    t_catch = sup.t_catch if sup is not None else None
    caught = t_catch is not None
    return RunResult(
        sc,
        log,
        model,
        controller,
        config,
        caught,
        t_catch,
        balanced(log, model=model),
        components=components,
        decisions=decisions,
    )


def swing_gains(controller: Controller) -> object | None:
    """The (15.10) gains of a supervisor's textbook swing-up, if any (for V in the figure)."""
    sup = supervisor_of(controller)
    if sup is not None and isinstance(sup.swing_up, TextbookSwingUp):
        return sup.swing_up.gains
    return None
