"""Synthetic identification logs: the simulator with effects the identification is not told about.

:func:`generate` runs :class:`furuta_pin.sim.simulator.Simulator` on a *true* rig (the
nominal rig with relative parameter errors), with the true effects as plant
components, encoder quantisation at the rig's resolution, and a rich excitation,
and returns the log an experimenter would record: time, the quantised angles, the
commanded torque (and the voltage when a motor is simulated). The nominal rig is
what the identification is given.

The excitation (:class:`Excitation`) keeps the pendulum hanging and drives the arm
with a PD loop to a multisine reference plus a multisine dither, so that the arm
sweeps a range of angles and velocity reversals and the pendulum swings.

The true effects are the simulator's own plant components, composed exactly as the
identification's replays and ``sim --model`` compose them
(:func:`furuta_pin.identify.effects.base.compose_components`): the arm's one friction law
(set-valued Coulomb, LuGre, viscous), the pendulum damping, the arm spring, the torque
gain, the input delay queue and the voltage-driven armature of :mod:`furuta_pin.plant`. A
motor is simulated in torque units (the command is the static torque ``km V / R``, the
logged voltage ``tau R / km``), which is the same armature as a voltage command. Torques outside the library
(cogging periodic in the arm angle, ``SyntheticSpec.ripple``, and any expression in
``SyntheticSpec.outside``) are the candidate effect's component (:mod:`.candidate`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.description.rig import Rig, get_rig
from furuta_pin.errors import DataError
from furuta_pin.identify.candidate import CandidateComponent, Expression, parse_candidate
from furuta_pin.identify.data import MeasuredLog
from furuta_pin.identify.effects import LIBRARY, Effect, SimContext, registry
from furuta_pin.identify.effects.base import compose_components
from furuta_pin.identify.simulate import tilt_gravity
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.plant.sensors import SensorConfig
from furuta_pin.sim.simulator import Plant, PlantComponent, SimConfig, Simulator

__all__ = [
    "STANDARD_PARAM_ERRORS",
    "Excitation",
    "SyntheticSpec",
    "generate",
    "true_rig",
]

#: The URDF-versus-true mismatch of the tests and the benchmark (+-10 % in mass, length and
#: inertia, docs/identification.md): the true rig has these relative errors against the URDF the tool is given.
STANDARD_PARAM_ERRORS: dict[str, float] = {
    "pend_mass": 0.10,
    "pend_com": -0.08,
    "pend_inertia": 0.10,
    "arm_inertia": -0.10,
    "arm_length": 0.05,
}

logger = logging.getLogger(__name__)

RIPPLE_PHASE = (
    0.3  # [rad] phase of the cogging torque ``A sin(n theta_arm + phase)`` of ``SyntheticSpec.ripple``
)


class Excitation(Controller):
    """PD on the arm angle to a multisine reference, plus a multisine dither; pendulum hanging.

    ``u = sat(kp (r(t) - theta_arm) - kd dtheta_arm + d(t))``; the dither amplitude is
    ``dither`` times the torque scale. All sines have seeded random phases.

    Args:
        inertia: the arm's effective inertia used to scale the gains [kg m^2].
        torque_scale: the largest command [N m].
        seed: seed of the phases.
        amplitude: reference amplitude [rad].
        dither: dither amplitude as a fraction of ``torque_scale``.
        bandwidth: closed-loop natural frequency of the PD [rad/s].
        gain: divide the output by this (to command a voltage ``u / gain``); 1 for a torque.
    """

    name = "excitation"

    def __init__(
        self,
        inertia: float,
        torque_scale: float,
        seed: int = 0,
        amplitude: float = 2.0,
        dither: float = 0.35,
        bandwidth: float = 12.0,
        gain: float = 1.0,
    ) -> None:
        rng = np.random.default_rng(seed)
        self.kp = inertia * bandwidth**2
        self.kd = 2.0 * 0.7 * inertia * bandwidth
        self.limit = float(torque_scale)
        self.gain = float(gain)
        self._ref_f = np.array([0.07, 0.19, 0.43, 0.9])  # [Hz]
        self._ref_a = amplitude * np.array([1.0, 0.6, 0.35, 0.2]) / 1.6
        self._ref_p = rng.uniform(0, 2 * np.pi, self._ref_f.size)
        self._dit_f = np.array([0.31, 0.73, 1.1, 1.7, 2.6, 3.9, 5.3, 7.1])  # [Hz]
        self._dit_a = dither * self.limit / np.sqrt(self._dit_f.size / 2.0) * np.ones(self._dit_f.size) / 2.0
        self._dit_p = rng.uniform(0, 2 * np.pi, self._dit_f.size)

    def __call__(self, t: float, x: np.ndarray) -> float:
        """The command (torque, or voltage when ``gain != 1``)."""
        w = 2 * np.pi * t
        r = float(np.sum(self._ref_a * np.sin(w * self._ref_f + self._ref_p)))
        d = float(np.sum(self._dit_a * np.sin(w * self._dit_f + self._dit_p)))
        u = self.kp * (r - x[0]) - self.kd * x[2] + d
        u = min(max(u, -self.limit), self.limit)
        out: float = u / self.gain
        return out


@dataclass(frozen=True)
class SyntheticSpec:
    """What a synthetic log contains.

    Attributes:
        rig: the nominal rig (preset name or :class:`Rig`).
        duration: length of the log [s].
        ts: sample period [s].
        effects: true effects, library name -> parameters (see :func:`generate`).
        ripple: ``(amplitude [N m], harmonic)`` of a torque ripple periodic in the arm angle, or None.
        param_errors: relative errors of the true rig: keys ``pend_mass``, ``pend_com``,
            ``pend_inertia``, ``arm_inertia``, ``arm_length``.
        counts_per_rev: encoder counts per revolution (arm, pendulum); None for the rig's.
        noise_std: additive angle noise [rad].
        torque_scale: largest command [N m]; None for 0.8 of the rig's limit (0.08 N m without one).
        seed: seed of the excitation phases and of the noise.
        substep: RK4 substep [s].
        outside: torques outside the library, as ``--candidate`` expressions in N m
            (``"arm: 2e-3*sin(24*theta_arm + 0.3)"``, :mod:`.candidate`).
        start: the true arm and pendulum angles at the start, added to the hanging ``(0, pi)``
            [rad]. The encoders are incremental, zeroed at the start pose, and the arm's PD pulls
            the arm back to its reference's path within about a second: a fraction of a count is
            another draw of the arm's quantisation on the same excitation (the undamped pendulum
            keeps a swing of a few tenths of its offset).
    """

    rig: str | Rig = "hernandez_guzman"
    duration: float = 12.0  # [s]
    ts: float = 0.005  # [s]
    effects: dict[str, dict[str, float]] = field(default_factory=dict)
    ripple: tuple[float, int] | None = None
    param_errors: dict[str, float] = field(default_factory=dict)
    counts_per_rev: tuple[int, int] | None = None
    noise_std: float = 0.0  # [rad]
    torque_scale: float | None = None  # [N m]
    seed: int = 0
    substep: float = 0.00125  # [s]
    outside: tuple[str, ...] = ()
    start: tuple[float, float] = (0.0, 0.0)  # [rad] arm, pendulum offsets of the initial angles

    def __post_init__(self) -> None:
        bad = sorted(set(self.effects) - set(LIBRARY))
        if bad:
            raise DataError(f"SyntheticSpec field 'effects': unknown effect(s) {', '.join(bad)}")
        badp = sorted(
            set(self.param_errors) - {"pend_mass", "pend_com", "pend_inertia", "arm_inertia", "arm_length"}
        )
        if badp:
            raise DataError(f"SyntheticSpec field 'param_errors': unknown key(s) {', '.join(badp)}")
        if len(self.start) != 2 or not all(math.isfinite(a) for a in self.start):
            raise DataError(f"SyntheticSpec field 'start' must be two finite angles, got {self.start!r}")


def _rig(spec: str | Rig) -> Rig:
    return spec if isinstance(spec, Rig) else get_rig(spec)


def true_rig(spec: SyntheticSpec) -> Rig:
    """The true rig: the nominal rig with the relative parameter errors applied."""
    rig = _rig(spec.rig)
    e = spec.param_errors
    changes: dict[str, object] = {}
    if "pend_mass" in e:
        changes["pend_mass"] = rig.pend_mass * (1 + e["pend_mass"])
    if "pend_com" in e:
        changes["pend_com"] = rig.pend_com * (1 + e["pend_com"])
    if "pend_inertia" in e:
        changes["pend_inertia"] = tuple(j * (1 + e["pend_inertia"]) for j in rig.pend_inertia)
    if "arm_inertia" in e:
        changes["arm_inertia"] = rig.arm_inertia * (1 + e["arm_inertia"])
    if "arm_length" in e:
        changes["arm_length"] = rig.arm_length * (1 + e["arm_length"])
        changes["arm_com"] = rig.arm_com * (1 + e["arm_length"])
    return rig.replace(**changes) if changes else rig


def _tilted(model: FurutaModel, tilt_x: float, tilt_y: float) -> FurutaModel:
    """A separate model whose gravity direction has the base-frame components ``(tilt_x, tilt_y)``."""
    out = FurutaModel(model.description, inertia_model=model.inertia_model, rig=model.rig)
    tilt_gravity(out, float(np.linalg.norm(model.pin_model.gravity.linear)), tilt_x, tilt_y)
    out.data = out.pin_model.createData()
    return out


def generate(spec: SyntheticSpec) -> MeasuredLog:
    """Simulate the log of ``spec``.

    Effect parameters (the names of :mod:`furuta_pin.identify.effects`):
    ``viscous_arm``: ``b``; ``coulomb_arm``: ``tau_pos``, ``tau_neg``; ``lugre_arm``:
    ``sigma0``, ``sigma1``, ``tau_c``, ``tau_s``, ``v_s``; ``viscous_pendulum``: ``b``;
    ``torque_gain``: ``gain``; ``input_delay``: ``samples`` (whole + fraction);
    ``arm_spring``: ``k``, ``theta_rest``; ``pendulum_offset``: ``offset`` (added to the
    logged pendulum angle); ``base_tilt``: ``tilt_x``, ``tilt_y``; ``motor_electrical``:
    ``km``, ``r``, ``l`` (the command is then a voltage, logged with ``tau = km V / r``).

    Returns:
        The measured log (quantised angles, commanded torque; ``voltage`` with a motor).
    """
    nominal = _rig(spec.rig)
    truth = true_rig(spec)
    model = FurutaModel.from_rig(truth)
    eff = spec.effects
    if "base_tilt" in eff:
        model = _tilted(model, eff["base_tilt"].get("tilt_x", 0.0), eff["base_tilt"].get("tilt_y", 0.0))
    # the true effects through the one composition of the identification's replays and ``sim --model``
    reg = registry()
    truths: list[tuple[Effect, dict[str, float]]] = []
    for name, p in eff.items():
        if name == "motor_electrical":
            # the voltage-driven armature, in the torque units of the other effects: the command is the
            # static torque km V / R, te = L / R and b_emf = km^2 / R (plant.drive.armature_lag)
            p = {"te": p["l"] / p["r"], "b_emf": p["km"] ** 2 / p["r"]}
        elif name == "arm_spring":
            p = {"theta_rest": 0.0, **p}
        truths.append((reg[name], dict(p)))
    sim = SimContext(model=model, tau=np.zeros(1), ts=spec.ts, start=0, logged=False)
    comps: list[PlantComponent] = compose_components(truths, sim)
    if spec.ripple is not None:
        # cogging is an expression torque: the candidate effect's component is its one implementation
        amplitude, periods = spec.ripple[0], int(spec.ripple[1])
        comps.append(
            CandidateComponent(Expression(f"sin({periods}*theta_arm + {RIPPLE_PHASE})"), "arm", amplitude)
        )
    for text in spec.outside:
        joint, expression = parse_candidate(text)
        comps.append(CandidateComponent(expression, joint, 1.0))
    limit = spec.torque_scale
    if limit is None:
        limit = 0.8 * nominal.torque_limit if math.isfinite(nominal.torque_limit) else 0.08
    inertia = nominal.arm_inertia + nominal.pend_mass * nominal.arm_length**2
    ctrl = Excitation(inertia, limit, seed=spec.seed)
    cpr = spec.counts_per_rev if spec.counts_per_rev is not None else nominal.counts_per_rev
    sensors = SensorConfig(counts_per_rev=cpr, noise_std=spec.noise_std, velocity="backward", seed=spec.seed)
    cfg = SimConfig(ts=spec.ts, duration=spec.duration, substep=spec.substep)
    x0 = np.array([spec.start[0], math.pi + spec.start[1], 0.0, 0.0])
    log = Simulator(Plant(model, comps), ctrl, cfg, sensors).run(x0)
    assert log.x_meas is not None
    theta = log.x_meas[:, :2].copy()
    # The encoder's count is the floor of the angle: centre it, so that the clean twin
    # carries no half-count pendulum offset (that bias is itself a ``pendulum_offset``).
    theta += np.pi / np.asarray(cpr, dtype=float)
    if "pendulum_offset" in eff:
        theta[:, 1] += eff["pendulum_offset"]["offset"]
    tau = log.tau_cmd
    voltage = None
    if "motor_electrical" in eff:
        voltage = tau * (eff["motor_electrical"]["r"] / eff["motor_electrical"]["km"])
    logger.info("generated a %.1f s synthetic log with effects %s", spec.duration, sorted(eff))
    return MeasuredLog(
        t=log.t,
        theta_arm=theta[:, 0],
        theta_pend=theta[:, 1],
        tau=tau,
        voltage=voltage,
        source=f"<synthetic {nominal.name}: {', '.join(sorted(eff)) or 'clean'}>",
    )
