"""What the controller sees: encoder quantisation, sensor noise and velocity estimates.

The rigs of the sources measure both angles with incremental encoders and
compute the rates in software:

* Hernández-Guzmán section 15.8 and the C++ listing of section 15.10: 400 (arm)
  and 1000 (pendulum) pulses per revolution with x4 decoding
  (``escb = pi / (2 pprb)``), and the rates by backward difference,
  ``theta0p = (theta0 - theta0_1) * iTs``;
* Acosta Appendix A: 1024 (arm) and 2000 (pendulum) pulses per revolution, and
  rates "obtained from suitable filters to the respective angular positions".

An incremental encoder counts from where it was powered up. :class:`Encoder`
therefore quantises the angle *relative to an origin* (the start pose, which
the rig's software knows, as the C++ program assumes ``theta1(0) = pi``):
``reading = origin + res * floor((theta - origin) / res)`` with
``res = 2 pi / counts_per_rev``.

:class:`Sensor` chains, per control sample: quantisation (optional), additive
Gaussian angle noise (optional, seeded) and a velocity estimator
(:class:`BackwardDifference`, :class:`FilteredDifference` or exact rates).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from furuta_pin.errors import SimulationError

__all__ = [
    "BackwardDifference",
    "Encoder",
    "FilteredDifference",
    "Sensor",
    "SensorConfig",
    "VelocityMode",
]

logger = logging.getLogger(__name__)

VelocityMode = Literal["backward", "filter", "exact"]


@dataclass(frozen=True)
class Encoder:
    """An incremental encoder: counts per revolution after decoding, and its zero.

    Attributes:
        counts_per_rev: counts per revolution (pulses per revolution x decoding factor).
        origin: the angle at which the count is zero [rad].
    """

    counts_per_rev: int  # [counts/rev]
    origin: float = 0.0  # [rad]

    def __post_init__(self) -> None:
        if int(self.counts_per_rev) != self.counts_per_rev or self.counts_per_rev <= 0:
            raise SimulationError(
                f"Encoder field 'counts_per_rev' must be a positive integer, got {self.counts_per_rev!r}"
            )
        if not math.isfinite(self.origin):
            raise SimulationError(f"Encoder field 'origin' must be finite, got {self.origin!r}")

    @property
    def resolution(self) -> float:
        """One count [rad]."""
        return 2.0 * math.pi / self.counts_per_rev

    def count(self, theta: float) -> int:
        """The integer count for the true angle ``theta`` [rad] (floor, as a counter does)."""
        return math.floor((theta - self.origin) / self.resolution)

    def read(self, theta: float) -> float:
        """The angle the software computes from the count [rad]."""
        return self.origin + self.resolution * self.count(theta)


class BackwardDifference:
    """Rate by backward difference ``(theta_k - theta_{k-1}) / Ts`` (C++ listing, section 15.10).

    The first sample returns 0, as the C++ program starts with ``theta0p = 0``.

    Args:
        ts: the sample period [s].
    """

    def __init__(self, ts: float) -> None:
        if not (math.isfinite(ts) and ts > 0):
            raise SimulationError(f"velocity estimator 'ts' must be > 0, got {ts!r}")
        self.ts = ts
        self._prev: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the previous sample."""
        self._prev = None

    def __call__(self, angles: np.ndarray) -> np.ndarray:
        """Rates [rad/s] from the current measured angles (2,)."""
        angles = np.asarray(angles, dtype=float)
        rate = np.zeros(2) if self._prev is None else (angles - self._prev) / self.ts
        self._prev = angles.copy()
        return rate


class FilteredDifference(BackwardDifference):
    """Backward difference through a first-order low-pass filter (a "dirty derivative").

    ``v_k = a v_{k-1} + (1 - a) (theta_k - theta_{k-1}) / Ts`` with ``a = exp(-Ts / tau)``,
    the exact discretisation of ``tau dv/dt + v = dtheta/dt`` for a piecewise-linear angle.

    Args:
        ts: the sample period [s].
        tau: the filter time constant [s] (``tau -> 0`` is the backward difference).
    """

    def __init__(self, ts: float, tau: float) -> None:
        super().__init__(ts)
        if not (math.isfinite(tau) and tau > 0):
            raise SimulationError(f"velocity filter 'tau' must be > 0 s, got {tau!r}")
        self.tau = tau
        self.a = math.exp(-ts / tau)
        self._v = np.zeros(2)

    def reset(self) -> None:
        """Forget the previous sample and the filter state."""
        super().reset()
        self._v = np.zeros(2)

    def __call__(self, angles: np.ndarray) -> np.ndarray:
        """Filtered rates [rad/s] from the current measured angles (2,)."""
        raw = super().__call__(angles)
        self._v = self.a * self._v + (1.0 - self.a) * raw
        out: np.ndarray = self._v.copy()
        return out


@dataclass(frozen=True)
class SensorConfig:
    """How the controller measures the state.

    Attributes:
        counts_per_rev: encoder counts per revolution (arm, pendulum), or ``None`` for exact angles.
        noise_std: standard deviation of additive Gaussian noise on each angle [rad].
        velocity: ``"backward"`` (the C++ listing), ``"filter"`` or ``"exact"`` (true rates).
        filter_tau: time constant of the ``"filter"`` estimator [s].
        seed: seed of the noise generator (a run is reproducible).
    """

    counts_per_rev: tuple[int, int] | None = None  # [counts/rev]
    noise_std: float = 0.0  # [rad]
    velocity: VelocityMode = "backward"
    filter_tau: float = 0.005  # [s]
    seed: int | None = 0

    def __post_init__(self) -> None:
        if self.counts_per_rev is not None:
            if len(self.counts_per_rev) != 2:
                raise SimulationError(
                    f"SensorConfig field 'counts_per_rev' must be two integers, got {self.counts_per_rev!r}"
                )
            for c in self.counts_per_rev:
                Encoder(c)
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise SimulationError(f"SensorConfig field 'noise_std' must be >= 0 rad, got {self.noise_std!r}")
        if self.velocity not in ("backward", "filter", "exact"):
            raise SimulationError(
                f"SensorConfig field 'velocity' must be 'backward', 'filter' or 'exact', got {self.velocity!r}"
            )
        if not (math.isfinite(self.filter_tau) and self.filter_tau > 0):
            raise SimulationError(f"SensorConfig field 'filter_tau' must be > 0 s, got {self.filter_tau!r}")

    @classmethod
    def exact(cls) -> SensorConfig:
        """Perfect measurement: exact angles and rates."""
        return cls(counts_per_rev=None, velocity="exact")


class Sensor:
    """The measurement chain of one run: encoders, noise, velocity estimator.

    Args:
        config: what to model.
        ts: the control sample period [s].
    """

    def __init__(self, config: SensorConfig, ts: float) -> None:
        self.config = config
        self.ts = ts
        self.encoders: tuple[Encoder, Encoder] | None = None
        self._rng = np.random.default_rng(config.seed)
        if config.velocity == "filter":
            self._velocity: BackwardDifference | None = FilteredDifference(ts, config.filter_tau)
        elif config.velocity == "backward":
            self._velocity = BackwardDifference(ts)
        else:
            self._velocity = None

    def reset(self, x0: np.ndarray) -> None:
        """Power up at the start state ``x0``: the encoders count from its angles."""
        cpr = self.config.counts_per_rev
        if cpr is not None:
            self.encoders = (Encoder(int(cpr[0]), float(x0[0])), Encoder(int(cpr[1]), float(x0[1])))
        self._rng = np.random.default_rng(self.config.seed)
        if self._velocity is not None:
            self._velocity.reset()

    def measure(self, x: np.ndarray) -> np.ndarray:
        """The measured state ``(theta_arm, theta_pend, rate_arm, rate_pend)`` for the true ``x``."""
        angles = np.array([x[0], x[1]], dtype=float)
        if self.encoders is not None:
            angles = np.array([self.encoders[0].read(angles[0]), self.encoders[1].read(angles[1])])
        if self.config.noise_std > 0:
            angles = angles + self._rng.normal(0.0, self.config.noise_std, size=2)
        rates = np.array(x[2:4], dtype=float) if self._velocity is None else self._velocity(angles)
        return np.array([angles[0], angles[1], rates[0], rates[1]])
