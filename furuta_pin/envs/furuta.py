"""The Furuta pendulum as a Gymnasium environment whose step is the simulator's sample.

:class:`FurutaEnv` drives the simulator's own pieces of one control sample
(:mod:`furuta_pin.sim.simulator`): the :class:`~furuta_pin.plant.sensors.Sensor` (encoders,
noise, backward-difference rates), the saturation, the input delay queue, and
:meth:`Plant.advance <furuta_pin.sim.simulator.Plant.advance>` (the RK4 substeps of the same
Pinocchio model and friction components, the compiled path on a bare plant). A run of the
environment and a :class:`~furuta_pin.sim.simulator.Simulator` run with the same torques give
the same states (``tests/test_envs.py`` checks 1e-12).

Spaces and conventions
----------------------
* action: ``Box(-1, 1, (1,), float32)``, the arm torque as a fraction of the limit
  ``torque = action * limit`` [N m]; ``limit`` is the rig's torque limit, or, for a rig with
  none, :data:`furuta_pin.controllers.optimal.UNLIMITED_BOX` ``* m1 g l1``;
* observation: ``Box(-max, max, (4,), float64)`` (``max`` the largest float64), the *measured* state the controller of the
  loop sees, ``(theta_arm, theta_pend, rate_arm, rate_pend)`` with ``theta_pend`` wrapped to
  ``[-pi, pi)`` (0 upright) [rad, rad/s];
* reward per sample, on the true state: ``cos(theta_pend) - 0.01 theta_arm^2 - 0.001
  dtheta_pend^2 - 0.01 action^2``; at most 1, upright at rest with no torque;
* ``terminated``: ``|theta_arm| > arm_limit`` (default 2 pi, a cable's turn), or, for the task
  ``"balance"``, the pendulum more than ``fall_angle`` (default 0.5 rad) from the upright;
* ``truncated``: by Gymnasium's ``TimeLimit`` of the registration (``max_episode_steps``,
  default 1000 samples), never by the environment itself;
* ``reset(seed=..., options={"x0": (4 numbers)})``: the start is ``options["x0"]`` or, drawn
  from the environment's generator, hanging (``"swing_up"``) or upright (``"balance"``) with
  the angles uniform within 0.1 rad and the rates within 0.1 rad/s; the sensor noise generator is
  seeded from the same generator, so a seeded episode is reproducible.

:class:`FurutaVectorEnv` steps ``num_envs`` bare plants at once on the batched compiled dynamics
(:class:`~furuta_pin.sim.compiled.FastDynamics`), with one sensor per environment and
Gymnasium's autoreset of the finished ones at the next step.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from furuta_pin.controllers.optimal import box_limit
from furuta_pin.errors import SimulationError
from furuta_pin.model.dynamics import FurutaModel, load_model
from furuta_pin.plant.sensors import Sensor, SensorConfig
from furuta_pin.sim.scenario import Scenario, plant_components
from furuta_pin.sim.simulator import Plant, SimConfig

__all__ = ["ENV_ID", "FurutaEnv", "FurutaVectorEnv", "register"]

logger = logging.getLogger(__name__)

ENV_ID = "furuta_pin/Furuta-v0"
TASKS = ("swing_up", "balance")


def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (once)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="furuta_pin.envs.furuta:FurutaEnv",
            vector_entry_point="furuta_pin.envs.furuta:FurutaVectorEnv",
            max_episode_steps=1000,
        )


def _wrap(a: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def _setup(
    rig: str | None, model: FurutaModel | None, ts: float | None, quantise: bool, friction: bool
) -> tuple[FurutaModel, float, tuple[int, int] | None, Plant]:
    if model is None:
        model = load_model(rig if rig is not None else "hernandez_guzman")
    elif rig is not None:
        raise SimulationError("give the environment a rig or a model, not both")
    if ts is None:
        if model.rig is None:
            raise SimulationError("a model without a rig has no sample period: pass ts [s]")
        ts = model.rig.ts
    counts = model.rig.counts_per_rev if (quantise and model.rig is not None) else None
    components = plant_components(Scenario(friction=friction), model)
    return model, float(ts), counts, Plant(model, components)


def _reward(x: np.ndarray, a: np.ndarray | float) -> np.ndarray | float:
    r: np.ndarray | float = (
        np.cos(x[..., 1]) - 0.01 * x[..., 0] ** 2 - 0.001 * x[..., 3] ** 2 - 0.01 * np.square(a)
    )
    return r


class FurutaEnv(gym.Env):
    """One Furuta rig in the simulator's sampled loop (see the module docstring).

    Args:
        rig: preset name or URDF path (default the textbook rig); or
        model: a :class:`FurutaModel` (a URDF or an identified model); not both.
        ts: control period [s] (default the rig's).
        task: ``"swing_up"`` (start hanging) or ``"balance"`` (start upright).
        quantise: model the rig's encoders.
        velocity: the rate estimator (``"backward"``, ``"filter"``, ``"exact"``).
        noise: angle noise standard deviation [rad].
        delay: input delay [samples].
        friction: compose the friction the rig declares.
        substep: largest RK4 step [s].
        arm_limit: ``terminated`` beyond this arm angle [rad].
        fall_angle: ``terminated`` beyond this pendulum error in the ``"balance"`` task [rad].
        torque_limit: the torque of ``action = 1`` [N m] (default the rig's).
        render_mode: not supported (``None``).

    Raises:
        RigError: an unknown preset name; URDFError: a bad URDF; SimulationError: bad settings.
    """

    metadata = {"render_modes": []}  # noqa: RUF012 - Gymnasium's class attribute

    def __init__(
        self,
        rig: str | None = None,
        model: FurutaModel | None = None,
        *,
        ts: float | None = None,
        task: str = "swing_up",
        quantise: bool = True,
        velocity: str = "backward",
        noise: float = 0.0,
        delay: int = 0,
        friction: bool = True,
        substep: float = 1e-3,
        arm_limit: float = 2.0 * math.pi,
        fall_angle: float = 0.5,
        torque_limit: float | None = None,
        render_mode: str | None = None,
    ) -> None:
        if task not in TASKS:
            raise SimulationError(f"task must be one of {', '.join(TASKS)}, got {task!r}")
        if render_mode is not None:
            raise SimulationError(f"render_mode {render_mode!r} is not supported (none is)")
        self.model, ts, counts, self.plant = _setup(rig, model, ts, quantise, friction)
        self.task = task
        self.limit = box_limit(self.model, torque_limit)
        sat = self.model.rig.torque_limit if self.model.rig is not None else math.inf
        self.config = SimConfig(ts=ts, duration=ts, substep=substep, saturation=sat, delay=delay)
        self.sensor_config = SensorConfig(counts_per_rev=counts, noise_std=noise, velocity=velocity)  # type: ignore[arg-type]
        self.arm_limit = float(arm_limit)
        self.fall_angle = float(fall_angle)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        big = np.finfo(np.float64).max  # unbounded, as classic_control's CartPole declares it
        self.observation_space = spaces.Box(-big, big, shape=(4,), dtype=np.float64)
        self._s: np.ndarray | None = None

    # ------------------------------------------------------------------ the loop
    @property
    def state(self) -> np.ndarray:
        """The true state ``x`` (package order) [rad, rad/s]."""
        if self._s is None:
            raise SimulationError("call reset() before reading the state")
        x: np.ndarray = self._s[:4].copy()
        return x

    def _observe(self) -> np.ndarray:
        assert self._s is not None
        xm = self._sensor.measure(self._s[:4])
        self._last_meas = xm
        obs: np.ndarray = xm.copy()
        obs[1] = _wrap(obs[1])
        return obs

    def _start(self, options: dict[str, Any] | None) -> np.ndarray:
        if options and "x0" in options:
            x0 = np.asarray(options["x0"], dtype=float).reshape(-1)
            if x0.shape != (4,) or not np.all(np.isfinite(x0)):
                raise SimulationError(f"options['x0'] must be 4 finite numbers, got {options['x0']!r}")
            return x0
        centre = math.pi if self.task == "swing_up" else 0.0
        d = self.np_random.uniform(-0.1, 0.1, size=4)
        return np.array([d[0], centre + d[1], d[2], d[3]])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; returns the first observation and ``{"x": true state}``."""
        super().reset(seed=seed)
        x0 = self._start(options)
        noise_seed = int(self.np_random.integers(2**31))
        cfg = SensorConfig(
            counts_per_rev=self.sensor_config.counts_per_rev,
            noise_std=self.sensor_config.noise_std,
            velocity=self.sensor_config.velocity,
            filter_tau=self.sensor_config.filter_tau,
            seed=noise_seed,
        )
        self._sensor = Sensor(cfg, self.config.ts)
        self._sensor.reset(x0)
        self._s = self.plant.initial_state(x0)
        self._queue: deque[float] = deque([0.0] * self.config.delay)
        return self._observe(), {"x": self.state}

    def torque(self, action: np.ndarray | float) -> float:
        """The commanded torque [N m] of an action (clipped to [-1, 1] first)."""
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        return a * self.limit

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control sample: saturate, delay and hold the torque, integrate, measure.

        Returns ``(observation, reward, terminated, truncated, info)``; ``info`` has the true
        state ``x`` and the applied torque ``tau`` [N m].
        """
        if self._s is None:
            raise SimulationError("call reset() before step()")
        cfg = self.config
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        u = min(max(a * self.limit, -cfg.saturation), cfg.saturation)
        if cfg.delay:
            self._queue.append(u)
            u = self._queue.popleft()
        m = cfg.n_substeps
        self._s = self.plant.advance(self._s, u, cfg.ts / m, m)
        if not np.isfinite(self._s).all():
            raise SimulationError(f"the state became non-finite (torque {u:.4g} N m)")
        x = self._s[:4]
        obs = self._observe()
        reward = float(_reward(x, a))
        terminated = bool(abs(x[0]) > self.arm_limit)
        if self.task == "balance":
            terminated = terminated or bool(abs(float(_wrap(x[1]))) > self.fall_angle)
        return obs, reward, terminated, False, {"x": x.copy(), "tau": u}


class FurutaVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` bare Furuta plants stepped together on the batched compiled dynamics.

    Same spaces, reward and termination as :class:`FurutaEnv`; the plant must have no
    components (no friction: :class:`~furuta_pin.sim.compiled.FastDynamics` is the rigid body),
    and the dynamics must be exact in the lumped form. Finished environments are reset at the
    next step (Gymnasium's ``next_step`` autoreset); ``max_episode_steps`` truncates.

    Args:
        num_envs: number of environments.
        rig: preset name or URDF path; or
        model: a :class:`FurutaModel`.
        max_episode_steps: truncation [samples].
        **kwargs: ``ts``, ``task``, ``quantise``, ``velocity``, ``noise``, ``substep``,
            ``arm_limit``, ``fall_angle``, ``torque_limit`` as for :class:`FurutaEnv`.
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}  # noqa: RUF012

    def __init__(
        self,
        num_envs: int = 1,
        rig: str | None = None,
        model: FurutaModel | None = None,
        max_episode_steps: int = 1000,
        **kwargs: Any,
    ) -> None:
        from furuta_pin.sim.compiled import FastDynamics

        if int(num_envs) != num_envs or num_envs < 1:
            raise SimulationError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        kwargs.setdefault("friction", False)
        if kwargs.get("delay", 0):
            raise SimulationError("the vector environment has no input delay; use FurutaEnv")
        self.envs = [FurutaEnv(rig, model, **kwargs) for _ in range(int(num_envs))]
        first = self.envs[0]
        if first.plant.components:
            raise SimulationError("the vector environment runs bare plants only (friction=False)")
        self.fast = FastDynamics(first.model)
        if not self.fast.exact:
            raise SimulationError(f"the lumped dynamics are not exact for {first.model!r}; use FurutaEnv")
        self.num_envs = int(num_envs)
        self.max_episode_steps = int(max_episode_steps)
        self.single_action_space = first.action_space
        self.single_observation_space = first.observation_space
        self.action_space = gym.vector.utils.batch_space(first.action_space, self.num_envs)
        self.observation_space = gym.vector.utils.batch_space(first.observation_space, self.num_envs)
        self._X = np.zeros((self.num_envs, 4))
        self._steps = np.zeros(self.num_envs, dtype=int)
        self._done = np.zeros(self.num_envs, dtype=bool)

    def _reset_one(self, i: int, seed: int | None, options: dict[str, Any] | None) -> np.ndarray:
        obs, _ = self.envs[i].reset(seed=seed, options=options)
        self._X[i] = self.envs[i].state
        self._steps[i] = 0
        self._done[i] = False
        return obs

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every environment; ``seed`` an int (``seed + i``) or one per environment."""
        seeds = (
            seed
            if isinstance(seed, list)
            else [None if seed is None else seed + i for i in range(self.num_envs)]
        )
        obs = np.array([self._reset_one(i, seeds[i], options) for i in range(self.num_envs)])
        return obs, {"x": self._X.copy()}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control sample of every environment (finished ones are reset instead)."""
        a = np.clip(np.asarray(actions, dtype=float).reshape(self.num_envs), -1.0, 1.0)
        env0 = self.envs[0]
        cfg = env0.config
        u = np.clip(a * env0.limit, -cfg.saturation, cfg.saturation)
        m = cfg.n_substeps
        h = cfg.ts / m
        X = self._X.copy()
        for _ in range(m):
            X = self.fast.rk4_step(X, u, h)
        obs = np.empty((self.num_envs, 4))
        rew = np.zeros(self.num_envs)
        term = np.zeros(self.num_envs, dtype=bool)
        trunc = np.zeros(self.num_envs, dtype=bool)
        for i, env in enumerate(self.envs):
            if self._done[i]:
                obs[i] = self._reset_one(i, None, None)
                continue
            env._s = X[i].copy()
            self._X[i] = X[i]
            obs[i] = env._observe()
            rew[i] = float(_reward(X[i], a[i]))
            term[i] = abs(X[i, 0]) > env.arm_limit or (
                env.task == "balance" and abs(float(_wrap(X[i, 1]))) > env.fall_angle
            )
            self._steps[i] += 1
            trunc[i] = self._steps[i] >= self.max_episode_steps
        if not np.isfinite(self._X).all():
            raise SimulationError("a state became non-finite")
        self._done = term | trunc
        return obs, rew, term, trunc, {"x": self._X.copy()}
