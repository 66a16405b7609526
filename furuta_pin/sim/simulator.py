"""The sampled-data simulator: a Pinocchio plant under a digital controller.

One control sample of period ``Ts`` goes as on the bench rigs of the sources
(Hernández-Guzmán sections 15.8-15.10, Acosta Appendix A):

1. the sensors read the true state (encoder quantisation, optional noise) and
   estimate the rates (backward difference by default, as the C++ listing);
2. the controller computes a torque from the *measured* state;
3. the torque is clipped to the saturation, optionally delayed by whole samples,
   and held constant over the sample (zero-order hold);
4. the plant is integrated over ``Ts`` with ``n`` fixed RK4 substeps
   (``h = Ts / n <= substep``), or, as a reference for checks, with SciPy's
   adaptive DOP853 over each hold interval.

The true state is logged at every control sample (:class:`furuta_pin.sim.log.SimLog`).
The step is deterministic: the same inputs and seed give the same log.

Plant components
----------------
The rigid-body model is :class:`furuta_pin.model.dynamics.FurutaModel`. Everything else
a rig has (friction, a motor with its current loop, viscous damping) plugs in as
a :class:`PlantComponent`, without changing this module:

* a component owns ``n_states`` internal states ``z`` (LuGre's bristle state,
  the motor current...), initialised by :meth:`PlantComponent.initial_state`;
* :meth:`PlantComponent.forces` returns generalised torques ``(arm, pendulum)``
  [N m] added to the joint torques, as a function of ``(x, z, u)`` with ``u``
  the held command;
* :meth:`PlantComponent.derivative` returns ``dz/dt``; the simulator integrates
  the augmented state ``(x, z_1, z_2, ...)`` together in each RK4 substep;
* a component with ``implicit = True`` (a stiff state) is not integrated by
  RK4: its ``z`` is held over the substep and then replaced by
  :meth:`PlantComponent.substep_update` ``(x_old, x_new, z, u, h)`` (an implicit
  or semi-analytic update; operator splitting);
* at most one component is the *actuator* (``is_actuator = True``, e.g. the DC
  motor): it turns the command into torque itself, and the direct path
  "command = arm torque" is then off. Without one, the command is the arm torque.

Engines
-------
``SimConfig.engine`` chooses how a run is computed; every engine gives the same log to
rounding (``tests/test_engines.py`` checks 1e-10):

* ``"compiled"`` (default): for a plant whose every part has a compiled kernel (today: the
  rigid bodies, when :class:`furuta_pin.sim.compiled.FastDynamics` reproduces Pinocchio), a
  controller with a kernel (:mod:`furuta_pin.controllers.kernel`), exact sensors and no delay,
  the whole run is one compiled loop (:func:`furuta_pin.sim.compiled.rollout` on one state).
  Otherwise it falls back, per run, to the per-sample loop below with the compiled sample step,
  or to Pinocchio when a plant component has no kernel;
* ``"step"``: the per-sample loop in Python (sensors, the controller called from Python, delay),
  each sample's RK4 substeps one compiled call;
* ``"pinocchio"``: the per-sample loop with ``pinocchio.aba`` in the RK4 stages: the reference.

The engine that ran, and why when it is not the one asked for, is logged (logger ``info``)
and kept in ``SimLog.meta["engine"]``.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import kernel_of
from furuta_pin.errors import ControllerError, SimulationError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.integrate import rk4_step
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.sensors import Sensor, SensorConfig
from furuta_pin.sim.log import SimLog
from furuta_pin.validate import require_number

if TYPE_CHECKING:
    from furuta_pin.sim.compiled import FastDynamics

__all__ = [
    "Plant",
    "PlantComponent",
    "SimConfig",
    "Simulator",
    "integrate_closed_loop",
    "simulate",
]

logger = logging.getLogger(__name__)

Integrator = Literal["rk4", "adaptive"]
Engine = Literal["compiled", "step", "pinocchio"]
ENGINES = ("compiled", "step", "pinocchio")

#: How the message of a :class:`SimulationError` for a diverged state starts (a sweep counts such a
#: run as a failure of the closed loop, not as an error of the run).
DIVERGED = "the state left the floating-point range (non-finite)"


class Plant:
    """The rigid-body model plus components, as one ODE on the augmented state.

    Args:
        model: the rigid-body dynamics.
        components: friction, motor, damping... (see :class:`PlantComponent`).
    """

    def __init__(self, model: FurutaModel, components: Sequence[PlantComponent] = ()) -> None:
        self.model = model
        self.components = tuple(components)
        actuators = [c for c in self.components if c.is_actuator]
        if len(actuators) > 1:
            raise SimulationError(
                f"at most one actuator component, got {', '.join(c.name for c in actuators)}"
            )
        self.has_actuator = bool(actuators)
        self._slices: list[slice] = []
        start = 4
        for c in self.components:
            self._slices.append(slice(start, start + int(c.n_states)))
            start += int(c.n_states)
        self.n_states = start
        self._implicit = [i for i, c in enumerate(self.components) if c.implicit]
        self._tau = np.zeros(2)
        self._fast: FastDynamics | str | None = None

    def compiled_dynamics(self) -> tuple[FastDynamics | None, str]:
        """The compiled dynamics of :mod:`furuta_pin.sim.compiled` and ``""``, or ``None`` and the reason.

        Available for a plant whose every part has a kernel: the rigid bodies when numba is
        installed and the lumped closed form is exact for this model (checked against
        Pinocchio by :class:`furuta_pin.sim.compiled.FastDynamics`); plant components have
        no compiled kernel yet, so a plant with components runs on Pinocchio.
        """
        if self.components:
            names = ", ".join(repr(c.name) for c in self.components)
            return None, f"plant component(s) {names} have no compiled kernel"
        if self._fast is None:
            from furuta_pin.sim.compiled import dynamics_for, has_numba

            if not has_numba():
                self._fast = "numba is not installed"
            else:
                fast = dynamics_for(self.model)
                self._fast = (
                    fast if fast.exact else f"the closed form is not exact ({fast.max_rel_error:.3g})"
                )
        if isinstance(self._fast, str):
            return None, self._fast
        return self._fast, ""

    def fast_stepper(self) -> FastDynamics | None:
        """The compiled dynamics, or ``None`` (see :meth:`compiled_dynamics`)."""
        return self.compiled_dynamics()[0]

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """Augmented initial state ``(x0, z_1(0), ...)``."""
        parts = [np.asarray(x0, dtype=float).reshape(4)]
        parts += [
            np.asarray(c.initial_state(parts[0]), dtype=float).reshape(c.n_states) for c in self.components
        ]
        return np.concatenate(parts)

    def _qdd(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return self.model.aba(q, v, tau)

    def derivative(self, s: np.ndarray, u: float) -> np.ndarray:
        """``ds/dt`` of the augmented state under the held command ``u``."""
        x = s[:4]
        tau = self._tau
        tau[0] = 0.0 if self.has_actuator else u
        tau[1] = 0.0
        out = np.empty_like(s)
        for c, sl in zip(self.components, self._slices):
            z = s[sl]
            tau += c.forces(x, z, u)
            out[sl] = 0.0 if c.implicit else c.derivative(x, z, u)
        out[:2] = x[2:]
        out[2:4] = self._qdd(x[:2], x[2:], tau)
        return out

    def after_substep(self, s_old: np.ndarray, s_new: np.ndarray, u: float, h: float) -> None:
        """Apply the implicit components' updates to ``s_new`` in place."""
        for i in self._implicit:
            c, sl = self.components[i], self._slices[i]
            s_new[sl] = c.substep_update(s_old[:4], s_new[:4], s_old[sl], u, h)

    def advance(self, s: np.ndarray, u: float, h: float, m: int, compiled: bool = True) -> np.ndarray:
        """``m`` RK4 substeps of length ``h`` [s] under the held command ``u``, from ``s``.

        The implicit components (LuGre's bristle state) are updated after every
        substep; with ``compiled`` a plant with compiled dynamics takes one compiled call
        (:meth:`compiled_dynamics`), else the RK4 stages call Pinocchio.
        """
        fast = self.fast_stepper() if compiled else None
        if fast is not None:
            return fast.step(s, u, h, m)

        def f(y: np.ndarray) -> np.ndarray:
            return self.derivative(y, u)

        for _ in range(m):
            s_new = rk4_step(f, s, h)
            if self._implicit:
                self.after_substep(s, s_new, u, h)
            s = s_new
        return s


def _finite(name: str, value: float) -> None:
    require_number(f"SimConfig field '{name}'", value, bound="any", error=SimulationError)


@dataclass(frozen=True)
class SimConfig:
    """Timing, actuator and integration settings of a run.

    Attributes:
        ts: controller sample period [s].
        duration: simulated time [s].
        substep: largest RK4 step; each sample is split into ``ceil(ts / substep)`` substeps [s].
        saturation: torque limit ``|tau| <= saturation`` [N m] (``math.inf`` for none).
        delay: input delay in whole samples (the command of sample ``k`` acts from ``k + delay``).
        integrator: ``"rk4"`` (fixed step) or ``"adaptive"`` (DOP853 per hold interval, for checks).
        rtol: relative tolerance of the adaptive integrator.
        atol: absolute tolerance of the adaptive integrator.
        engine: ``"compiled"`` (default), ``"step"`` or ``"pinocchio"`` (see the module docstring).
    """

    ts: float  # [s]
    duration: float  # [s]
    substep: float = 1e-3  # [s]
    saturation: float = math.inf  # [N m]
    delay: int = 0  # [samples]
    integrator: Integrator = "rk4"
    rtol: float = 1e-10
    atol: float = 1e-12
    engine: Engine = "compiled"

    def __post_init__(self) -> None:
        for name in ("ts", "duration", "substep"):
            value = getattr(self, name)
            _finite(name, value)
            if value <= 0:
                raise SimulationError(f"SimConfig field '{name}' must be > 0 s, got {value!r}")
        if self.ts < self.substep * (1.0 - 1e-9):
            raise SimulationError(
                f"SimConfig field 'ts' ({self.ts:g} s) is shorter than the integration substep "
                f"({self.substep:g} s); choose ts >= substep"
            )
        if not (self.saturation > 0 and not math.isnan(self.saturation)):
            raise SimulationError(
                f"SimConfig field 'saturation' must be > 0 N m (math.inf for none), got {self.saturation!r}"
            )
        if int(self.delay) != self.delay or self.delay < 0:
            raise SimulationError(
                f"SimConfig field 'delay' must be a whole number of samples >= 0, got {self.delay!r}"
            )
        if self.integrator not in ("rk4", "adaptive"):
            raise SimulationError(
                f"SimConfig field 'integrator' must be 'rk4' or 'adaptive', got {self.integrator!r}"
            )
        if self.engine not in ENGINES:
            raise SimulationError(
                f"SimConfig field 'engine' must be one of {', '.join(ENGINES)}, got {self.engine!r}"
            )

    @property
    def n_samples(self) -> int:
        """Number of hold intervals in the run."""
        return max(1, int(round(self.duration / self.ts)))

    @property
    def n_substeps(self) -> int:
        """RK4 substeps per sample."""
        return max(1, math.ceil(self.ts / self.substep - 1e-9))


@dataclass
class Simulator:
    """A plant, a controller and their sampled-data loop.

    Attributes:
        plant: the dynamics (a :class:`Plant` or a bare model).
        controller: the control law, called once per sample on the measured state.
        config: timing, saturation, integration.
        sensors: the measurement chain (default: exact measurement).
    """

    plant: Plant | FurutaModel
    controller: Controller
    config: SimConfig
    sensors: SensorConfig = field(default_factory=SensorConfig.exact)

    def __post_init__(self) -> None:
        if isinstance(self.plant, FurutaModel):
            self.plant = Plant(self.plant)

    def run(self, x0: Sequence[float] | np.ndarray, meta: dict[str, str] | None = None) -> SimLog:
        """Simulate from the true state ``x0`` and return the log (one row per sample).

        Raises:
            SimulationError: the controller returned a non-finite torque, or the state
                became non-finite; the message names the time and the state.
            ControllerError: the controller's law is undefined at the state (a compiled law
                returns ``nan`` there, a per-sample one raises).
        """
        plant = self.plant
        assert isinstance(plant, Plant)
        cfg = self.config
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (4,) or not np.all(np.isfinite(x0)):
            raise SimulationError(f"initial state x0 must be 4 finite numbers, got {x0.tolist()}")
        engine, why = self.engine()
        if why:
            logger.info("engine %s (%s asked for: %s)", engine, cfg.engine, why)
        meta = {**(meta or {}), "engine": engine}
        if engine == "compiled":
            return self._run_compiled(x0, meta)
        compiled = engine == "step"
        n, m = cfg.n_samples, cfg.n_substeps
        h = cfg.ts / m
        sensor = Sensor(self.sensors, cfg.ts)
        sensor.reset(x0)
        self.controller.reset()
        s = plant.initial_state(x0)
        queue: deque[float] = deque([0.0] * cfg.delay)
        t_log = np.empty(n + 1)
        x_log = np.empty((n + 1, 4))
        xm_log = np.empty((n + 1, 4))
        tau_log = np.empty(n + 1)
        cmd_log = np.empty(n + 1)
        mode_log: list[str] = []
        lim = cfg.saturation
        for k in range(n + 1):
            t = k * cfg.ts
            x = s[:4]
            xm = sensor.measure(x)
            u = self.controller(t, xm)
            try:
                u = float(u)
            except (TypeError, ValueError):
                u = math.nan
            if not math.isfinite(u):
                raise SimulationError(
                    f"controller '{self.controller.name}' returned a non-finite torque ({u}) at "
                    f"t = {t:.4f} s, state x = {np.array2string(x, precision=4)} "
                    f"(measured {np.array2string(xm, precision=4)})"
                )
            ucmd = u
            u = min(max(u, -lim), lim)
            if cfg.delay:
                queue.append(u)
                u = queue.popleft()
            t_log[k], x_log[k], xm_log[k], tau_log[k], cmd_log[k] = t, x, xm, u, ucmd
            mode_log.append(self.controller.mode)
            if k == n:
                break
            try:
                s = self._advance(s, u, h, m, t, compiled)
            except (OverflowError, FloatingPointError):  # a friction law's exp or power overflowed
                s = np.full_like(s, math.inf)
            if not np.isfinite(s).all():
                raise SimulationError(
                    f"{DIVERGED} after t = {t:.4f} s (from x = "
                    f"{np.array2string(x, precision=4)}, torque {u:.4g} N m)"
                )
        fast = plant.fast_stepper() if compiled else None
        if fast is not None:
            energy = fast.energy_batch(x_log)
        else:
            energy = np.array([plant.model.energy(xi[:2], xi[2:]) for xi in x_log])
        return SimLog(
            t=t_log,
            x=x_log,
            tau=tau_log,
            tau_cmd=cmd_log,
            energy=energy,
            mode=np.array(mode_log),
            x_meas=xm_log,
            meta=meta,
        )

    def engine(self) -> tuple[str, str]:
        """The engine this run takes and, when it is not the one asked for, why (else ``""``)."""
        plant = self.plant
        assert isinstance(plant, Plant)
        cfg = self.config
        if cfg.engine == "pinocchio":
            return "pinocchio", ""
        if cfg.integrator == "adaptive":
            return "pinocchio", "the adaptive integrator evaluates the plant through Pinocchio"
        fast, why = plant.compiled_dynamics()
        if fast is None:
            return "pinocchio", why
        if cfg.engine == "step":
            return "step", ""
        sens = self.sensors
        if kernel_of(self.controller) is None:
            return "step", f"controller {self.controller.name!r} has no compiled kernel"
        if not (sens.counts_per_rev is None and sens.noise_std == 0 and sens.velocity == "exact"):
            return "step", "the sensors (encoders, noise or a rate estimator) run per sample in Python"
        if cfg.delay:
            return "step", "the input delay runs per sample in Python"
        return "compiled", ""

    def _run_compiled(self, x0: np.ndarray, meta: dict[str, str]) -> SimLog:
        """The whole run as one compiled loop (exact sensors, no delay; see the module docstring)."""
        from furuta_pin.controllers.kernel import initial_memory
        from furuta_pin.sim.compiled import rollout

        plant = self.plant
        assert isinstance(plant, Plant)
        cfg = self.config
        self.controller.reset()
        kernel = kernel_of(self.controller)
        assert kernel is not None
        fast = plant.fast_stepper()
        assert fast is not None  # the engine is "compiled" only with compiled dynamics
        res = rollout(
            fast,
            kernel,
            x0.reshape(1, 4),
            ts=cfg.ts,
            duration=cfg.n_samples * cfg.ts,
            substep=cfg.ts / cfg.n_substeps,
            saturation=cfg.saturation,
            record_every=1,
            memory=initial_memory(),
            on_error="report",
        )
        if kernel.restore is not None:
            kernel.restore(res.memory[0])
        if res.status[0]:
            k = int(round(res.t_error[0] / cfg.ts))
            x = np.array2string(res.x_error[0], precision=4)
            if res.status[0] == 1:
                raise ControllerError(
                    f"controller '{self.controller.name}' returned a non-finite torque at t = {k * cfg.ts:.4f} s, "
                    f"state x = {x} (its law is undefined there, e.g. the (15.10) denominator <= 0)"
                )
            raise SimulationError(f"{DIVERGED} after t = {k * cfg.ts:.4f} s (from x = {x})")
        x_log = res.x[0]
        modes = np.where(res.mode_log[0] == 1.0, kernel.modes[1], kernel.modes[0])
        return SimLog(
            t=res.t,
            x=x_log,
            tau=res.u[0],
            tau_cmd=res.u_cmd[0],
            energy=fast.energy_batch(x_log),
            mode=modes,
            x_meas=x_log.copy(),
            meta=meta,
        )

    def _advance(
        self, s: np.ndarray, u: float, h: float, m: int, t: float, compiled: bool = True
    ) -> np.ndarray:
        plant = self.plant
        assert isinstance(plant, Plant)
        if self.config.integrator == "adaptive":
            from scipy.integrate import solve_ivp

            sol = solve_ivp(
                lambda _t, y: plant.derivative(y, u),
                (0.0, self.config.ts),
                s,
                method="DOP853",
                rtol=self.config.rtol,
                atol=self.config.atol,
            )
            if not sol.success:
                raise SimulationError(f"adaptive integration failed at t = {t:.4f} s: {sol.message}")
            end: np.ndarray = sol.y[:, -1].copy()
            return end

        return plant.advance(s, u, h, m, compiled)


def simulate(
    model: FurutaModel | Plant,
    controller: Controller,
    x0: Sequence[float] | np.ndarray,
    config: SimConfig,
    sensors: SensorConfig | None = None,
    meta: dict[str, str] | None = None,
) -> SimLog:
    """Run one simulation (a shorthand for :class:`Simulator`)."""
    sim = Simulator(model, controller, config, sensors if sensors is not None else SensorConfig.exact())
    return sim.run(x0, meta=meta)


def integrate_closed_loop(
    model: FurutaModel,
    law: Callable[[float, np.ndarray], float],
    x0: Sequence[float] | np.ndarray,
    t_eval: np.ndarray,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> np.ndarray:
    """The continuous-time closed loop ``xdot = f(x, law(t, x))``, no sampling, no sensors.

    Integrated with adaptive DOP853 (for checks of continuous-time properties such as
    the Lyapunov function (15.12) of the textbook swing-up). Returns the states at
    ``t_eval``, shape (len(t_eval), 4).

    Raises:
        SimulationError: the law returned a non-finite torque or the integration failed.
    """
    from scipy.integrate import solve_ivp

    def f(t: float, x: np.ndarray) -> np.ndarray:
        u = float(law(t, x))
        if not math.isfinite(u):
            raise SimulationError(
                f"control law returned a non-finite torque at t = {t:.4f} s, state x = {x.tolist()}"
            )
        return model.dynamics(x, u)

    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(
        f,
        (float(t_eval[0]), float(t_eval[-1])),
        np.asarray(x0, float),
        "DOP853",
        t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise SimulationError(f"closed-loop integration failed: {sol.message}")
    states: np.ndarray = sol.y.T.copy()
    return states
