"""The input delay as a plant component: the command reaches the arm ``d = (n + f) Ts`` late.

With the command held over each sample (ZOH) and a delay of ``n`` whole samples plus a
fraction ``f`` in ``[0, 1)``, the torque applied during sample ``k`` is the command of
sample ``k - n - 1`` for its first ``f Ts`` and the command of sample ``k - n`` after;
its mean over the sample is exactly ``(1 - f) u_{k-n} + f u_{k-n-1}``, the identification's
``input_delay`` regression (:mod:`furuta_pin.identify.effects.input_delay`).

:class:`InputDelay` keeps its own queue of the last ``n + 1`` commands and the time
since the current sample started in its state (an implicit component), so it needs no
logged series and runs in a closed loop as in the open-loop replay of a log. Over a
substep that straddles the switch at ``f Ts`` it applies the time-weighted mean of the
two commands, so the delay is exact for any substep that divides the sample period. A
whole-sample delay alone is the same law as the simulator's controller-latency queue
(``SimConfig.delay``); a test checks that the two give the same run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from furuta_pin.plant.base import PlantComponent
from furuta_pin.validate import require_number

__all__ = ["MAX_DELAY_SAMPLES", "InputDelay", "delayed_mean"]

MAX_DELAY_SAMPLES = 1000  # [samples] the longest delay the queue holds
_TIME_TOL = 1e-9  # [-] relative to the sample period: a substep ending this close to a sample ends it


def delayed_mean(u: np.ndarray, samples: float, u0: float | None = None) -> np.ndarray:
    """Per-sample mean of the delayed command, ``(1 - f) u_{k-n} + f u_{k-n-1}`` [command unit].

    The law of :class:`InputDelay` over whole samples, for a series of held commands.

    Args:
        u: the held commands, one per sample.
        samples: the delay ``n + f`` in samples, ``>= 0``.
        u0: the command before the first sample (default ``u[0]``).
    """
    u = np.asarray(u, dtype=float)
    n = int(math.floor(samples))
    f = float(samples) - n
    first = float(u[0]) if u0 is None else float(u0)
    padded = np.concatenate((np.full(n + 1, first), u))
    cur = padded[1 : 1 + u.size]  # u_{k-n}
    prev = padded[: u.size]  # u_{k-n-1}
    return (1.0 - f) * cur + f * prev


class InputDelay(PlantComponent):
    """The command applied ``samples * ts`` seconds late (see the module docstring).

    State ``(t_in, h_last, q_1, ..., q_{n+1})``: the time since the current sample began
    [s], the length of the last substep [s] (0 before the first), and the commands of
    the ``n + 1`` previous samples, latest first. :meth:`forces` adds
    ``u_delayed - u`` to the arm.

    Args:
        samples: the delay in samples (whole plus fraction), ``>= 0``.
        ts: the sample period [s].
        history: the commands of the samples before the run, latest first [command unit]
            (a replay of a log starts with the log's own); missing ones repeat the earliest
            given, and 0 when none is given (a closed loop starts from no command).

    Raises:
        ValueError: a negative or non-finite delay or period, or a delay above
            :data:`MAX_DELAY_SAMPLES`.
    """

    name = "input_delay"
    implicit = True

    def __init__(self, samples: float, ts: float, history: Sequence[float] = ()) -> None:
        samples = require_number(
            "InputDelay field 'samples'", samples, bound="non_negative", error=ValueError
        )
        if samples > MAX_DELAY_SAMPLES:
            raise ValueError(f"InputDelay field 'samples' must be <= {MAX_DELAY_SAMPLES}, got {samples!r}")
        self.ts = require_number("InputDelay field 'ts'", ts, bound="positive", error=ValueError)
        self.samples = samples
        self.whole = int(math.floor(samples))
        self.fraction = samples - self.whole
        self.n_states = 2 + self.whole + 1
        given = [
            require_number("InputDelay field 'history'", u, bound="any", error=ValueError) for u in history
        ][: self.whole + 1]
        given += [given[-1] if given else 0.0] * (self.whole + 1 - len(given))
        self.history = tuple(given)

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """At the start of a sample, the queue holding :attr:`history`."""
        return np.concatenate(([0.0, 0.0], self.history))

    def _command(self, z: np.ndarray, u: float, back: int) -> float:
        """The command ``back`` samples before the current one (0: ``u``)."""
        return u if back == 0 else float(z[1 + back])

    def applied(self, z: np.ndarray, u: float) -> float:
        """The delayed command, averaged over the substep that starts at ``z[0]`` [command unit]."""
        new = self._command(z, u, self.whole)
        if self.fraction == 0.0:
            return new
        old = self._command(z, u, self.whole + 1)
        switch = self.fraction * self.ts
        t_in, h = float(z[0]), float(z[1])
        if h <= 0.0:
            w_old = 1.0 if t_in < switch else 0.0
        else:
            w_old = min(max((switch - t_in) / h, 0.0), 1.0)
        return w_old * old + (1.0 - w_old) * new

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """``(u_delayed - u, 0)`` [N m]."""
        return np.array([self.applied(z, u) - u, 0.0])

    def substep_update(
        self, x_old: np.ndarray, x_new: np.ndarray, z: np.ndarray, u: float, h: float
    ) -> np.ndarray:
        """Advance the clock; at the end of a sample push its command onto the queue."""
        out: np.ndarray = np.array(z, dtype=float)
        t_in = float(z[0]) + h
        out[1] = h
        if t_in >= self.ts * (1.0 - _TIME_TOL):
            out[3:] = z[2:-1]
            out[2] = u
            t_in = max(t_in - self.ts, 0.0)
        out[0] = t_in
        return out
