"""A run to draw: sample times, states, commanded torques and controller modes.

The views (:mod:`furuta_pin.viz.live`, :mod:`furuta_pin.viz.replay`) take a
:class:`Trajectory`. :meth:`Trajectory.from_log` accepts any object with the
simulator log's attributes (``t``, ``x`` and, optionally, ``tau`` and ``mode``),
so the views do not depend on the log's class.

Between samples the state is interpolated linearly, on *unwrapped* angles so
that a log that wraps the pendulum angle to [-pi, pi) does not draw a full turn
backwards at the wrap; torque and mode are held from the previous sample, as
the controller's zero-order hold does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from furuta_pin.errors import DataError

__all__ = ["Sample", "Trajectory"]


class Sample(NamedTuple):
    """One drawn instant.

    Attributes:
        t: time [s].
        x: state ``(theta_arm, theta_pend, dtheta_arm, dtheta_pend)`` [rad, rad, rad/s, rad/s].
        tau: commanded arm torque [N m], or None if not logged.
        mode: controller mode, or None if not logged.
    """

    t: float
    x: np.ndarray
    tau: float | None
    mode: str | None


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A logged run, validated.

    Attributes:
        t: sample times [s], shape (N,), finite and strictly increasing.
        x: states, shape (N, 4) [rad, rad, rad/s, rad/s].
        tau: commanded arm torque [N m], shape (N,), or None.
        mode: controller mode per sample, N strings, or None.
    """

    t: np.ndarray  # [s]
    x: np.ndarray  # [rad, rad, rad/s, rad/s]
    tau: np.ndarray | None = None  # [N m]
    mode: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        x = np.asarray(self.x, dtype=float)
        if t.size == 0:
            raise DataError("trajectory: t is empty (need at least one sample)")
        if not np.all(np.isfinite(t)):
            raise DataError("trajectory: t holds non-finite times")
        if t.size > 1 and not np.all(np.diff(t) > 0.0):
            raise DataError("trajectory: t must be strictly increasing")
        if x.ndim != 2 or x.shape != (t.size, 4):
            raise DataError(f"trajectory: x must have shape ({t.size}, 4), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise DataError("trajectory: x holds non-finite states")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "x", x)
        if self.tau is not None:
            tau = np.asarray(self.tau, dtype=float).reshape(-1)
            if tau.shape != t.shape or not np.all(np.isfinite(tau)):
                raise DataError(f"trajectory: tau must be {t.size} finite torques")
            object.__setattr__(self, "tau", tau)
        if self.mode is not None:
            mode = tuple(str(m) for m in self.mode)
            if len(mode) != t.size:
                raise DataError(f"trajectory: mode must hold {t.size} labels, got {len(mode)}")
            object.__setattr__(self, "mode", mode)
        # Continuous angles for interpolation (a wrapped log jumps by 2 pi).
        object.__setattr__(self, "_angles", np.unwrap(x[:, :2], axis=0))

    @classmethod
    def from_log(cls, log: Any) -> Trajectory:
        """A trajectory from any object with ``t``, ``x`` and optional ``tau``, ``mode``.

        The torque drawn is ``tau_cmd`` (the commanded torque of
        :class:`furuta_pin.sim.log.SimLog`) when the object has it, else ``tau``.

        Raises:
            DataError: an attribute is missing or has the wrong shape.
        """
        if isinstance(log, Trajectory):
            return log
        missing = [name for name in ("t", "x") if getattr(log, name, None) is None]
        if missing:
            raise DataError(f"a log to draw needs attributes t and x; missing: {', '.join(missing)}")
        mode = getattr(log, "mode", None)
        tau = getattr(log, "tau_cmd", None)  # the simulator's log: what the controller commanded
        if tau is None:
            tau = getattr(log, "tau", None)
        return cls(
            t=log.t,
            x=log.x,
            tau=tau,
            mode=None if mode is None else tuple(str(m) for m in mode),
        )

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return int(self.t.size)

    def _index(self, time: float) -> int:
        """Index of the last sample at or before ``time`` (clamped to the run)."""
        i = int(np.searchsorted(self.t, time, side="right")) - 1
        return min(max(i, 0), self.t.size - 1)

    def state_at(self, time: float) -> np.ndarray:
        """The state at ``time`` [s], linear between samples, clamped to the run."""
        angles = self._angles  # type: ignore[attr-defined]  # set in __post_init__
        q = [float(np.interp(time, self.t, angles[:, j])) for j in range(2)]
        v = [float(np.interp(time, self.t, self.x[:, j])) for j in (2, 3)]
        return np.array(q + v)

    def at(self, time: float) -> Sample:
        """The drawn instant at ``time`` [s]: interpolated state, held torque and mode."""
        i = self._index(time)
        return Sample(
            t=float(time),
            x=self.state_at(time),
            tau=None if self.tau is None else float(self.tau[i]),
            mode=None if self.mode is None else self.mode[i],
        )

    def frame_times(self, fps: float) -> np.ndarray:
        """Times [s] of the frames of an animation at ``fps`` covering the run (both ends)."""
        if not (math.isfinite(fps) and fps > 0.0):
            raise DataError(f"fps must be a positive number, got {fps}")
        n = int(math.floor(self.duration * fps + 1e-9)) + 1
        times = self.t[0] + np.arange(n) / fps
        if times[-1] < self.t[-1] - 1e-12:
            times = np.append(times, self.t[-1])
        out: np.ndarray = times
        return out

    def samples(self, times: Sequence[float] | np.ndarray) -> list[Sample]:
        """The instants at the given times."""
        return [self.at(float(time)) for time in times]
